//! Command-line arguments.

use clap::{Args, Parser, Subcommand};
use std::path::PathBuf;
use whitted_accel::AccelKind;
use whitted_geom::TriangleTest;
use whitted_render::CropWindow;

/// whitted: a Whitted-style CPU ray tracer with exchangeable acceleration structures.
#[derive(Debug, Parser)]
#[command(name = "whitted", version, about, propagate_version = true)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Command,
    /// The memory reading an input may take, e.g. 2G, 512M or a byte count (default: the
    /// available memory, within `ulimit -v`); larger inputs are refused with an error.
    #[arg(long, global = true, value_name = "SIZE", value_parser = parse_bytes)]
    pub memory_limit: Option<u64>,
}

/// A byte count with an optional K, M, G or T suffix (powers of 1024).
pub fn parse_bytes(s: &str) -> Result<u64, String> {
    let t = s.trim();
    let (digits, shift) = match t.char_indices().last() {
        Some((i, c)) if c.is_ascii_alphabetic() => {
            let shift = match c.to_ascii_uppercase() {
                'K' => 10,
                'M' => 20,
                'G' => 30,
                'T' => 40,
                _ => return Err(format!("expected a size such as 2G or 512M, found \"{s}\"")),
            };
            (&t[..i], shift)
        }
        _ => (t, 0),
    };
    let n: u64 =
        digits.trim().parse().map_err(|_| format!("expected a size such as 2G or 512M, found \"{s}\""))?;
    n.checked_mul(1 << shift)
        .filter(|&b| b > 0)
        .ok_or_else(|| format!("the size must be positive and below 2⁶⁴, found \"{s}\""))
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Render a scene (the built-in 1980 Whitted scene when none is given) to an image.
    Render(RenderArgs),
    /// Describe a scene and the acceleration structures built over it.
    Info(InfoArgs),
    /// Compare the acceleration structures on the same rays: build cost, memory, Mrays/s.
    Bench(BenchArgs),
    /// Answer ray queries from a .npy file (closest hits or occlusion) into a .npy file.
    Trace(TraceArgs),
    /// Check a mesh or scene: open and non-manifold edges, degenerate triangles, rays that
    /// leak through shared edges and vertices in each structure, self-intersections.
    Audit(AuditArgs),
}

#[derive(Debug, Args)]
pub struct AuditArgs {
    /// A mesh (.obj, .ply, .gz) or a scene file (.toml, .pbrt, .gltf, .glb).
    pub input: PathBuf,
    /// Leak probes per structure: rays aimed at shared edges and vertices.
    #[arg(long, value_name = "N", default_value_t = 1_000_000, value_parser = clap::value_parser!(u64).range(1..=(1 << 32)))]
    pub rays: u64,
    /// The structures to audit: `all`, or a comma-separated list (brute force tests every
    /// triangle for every ray: slow on big meshes).
    #[arg(long, value_name = "all|LIST", default_value = "bvh,kdtree,grid")]
    pub accel: String,
    /// Print the report as JSON on stdout instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
    /// No progress bar.
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct RenderArgs {
    /// A scene file (.toml) or a mesh (.obj, .ply, .gz); without it, the built-in scene.
    pub scene: Option<PathBuf>,
    /// The output image: .png (sRGB), .exr or .pfm (linear float).
    #[arg(short, long, value_name = "OUT")]
    pub output: Option<PathBuf>,
    /// The acceleration structure.
    #[arg(long, value_name = "NAME", value_parser = parse_accel)]
    pub accel: Option<AccelKind>,
    /// Samples per pixel.
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u32).range(1..))]
    pub spp: Option<u32>,
    /// Image size, e.g. 640x480.
    #[arg(long, value_name = "WxH", value_parser = parse_size)]
    pub size: Option<(u32, u32)>,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
    /// The deepest chain of reflection and refraction rays.
    #[arg(long, value_name = "N")]
    pub max_depth: Option<u32>,
    /// Render only the pixels [X0, X1) × [Y0, Y1) of the full image.
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = parse_crop)]
    pub crop: Option<CropWindow>,
    /// The ray–triangle test.
    #[arg(long, value_name = "TEST", value_parser = parse_triangle_test)]
    pub triangle_test: Option<TriangleTest>,
    /// Exposure in stops for PNG output (overrides the scene's).
    #[arg(long, value_name = "EV", allow_hyphen_values = true)]
    pub exposure: Option<f32>,
    /// Write an arbitrary output variable instead of the image: depth, normal, prim (the
    /// primitive id) or cost (traversal work of the pixel's rays).
    #[arg(long, value_name = "NAME", value_parser = |s: &str| s.parse::<whitted_render::Aov>())]
    pub aov: Option<whitted_render::Aov>,
    /// The value drawn at the top of the cost colour scale (default: the image's maximum),
    /// to put several renders on one scale.
    #[arg(long, value_name = "MAX", requires = "aov")]
    pub cost_scale: Option<f64>,
    /// Tile side in pixels.
    #[arg(long, value_name = "N", default_value_t = 16, value_parser = clap::value_parser!(u32).range(1..=4096))]
    pub tile_size: u32,
    /// A build setting NAME=VALUE, e.g. bvh.leaf_size=4 or kdtree.t_isect=5 (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// No progress bar and no summary.
    #[arg(short, long)]
    pub quiet: bool,
}

#[derive(Debug, Args)]
pub struct InfoArgs {
    /// A scene file (.toml) or a mesh (.obj, .ply, .gz); without it, the built-in scene.
    pub scene: Option<PathBuf>,
    /// The structure to build and describe, or `all`.
    #[arg(long, value_name = "NAME|all", default_value = "all")]
    pub accel: String,
    /// Worker threads for the builds (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
    /// A build setting NAME=VALUE, e.g. bvh.leaf_size=4 or kdtree.t_isect=5 (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
}

pub fn parse_accel(s: &str) -> Result<AccelKind, String> {
    s.parse::<AccelKind>().map_err(|e| e.to_string())
}

pub fn parse_triangle_test(s: &str) -> Result<TriangleTest, String> {
    match s {
        "watertight" => Ok(TriangleTest::Watertight),
        "moller-trumbore" => Ok(TriangleTest::MollerTrumbore),
        _ => Err(format!("expected \"watertight\" or \"moller-trumbore\", found \"{s}\"")),
    }
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WIDTHxHEIGHT such as 640x480, found \"{s}\""))?;
    let w: u32 = w.trim().parse().map_err(|_| format!("expected a positive width, found \"{w}\""))?;
    let h: u32 = h.trim().parse().map_err(|_| format!("expected a positive height, found \"{h}\""))?;
    if w == 0 || h == 0 {
        return Err(format!("the size must be positive, found {w}x{h}"));
    }
    Ok((w, h))
}

pub fn parse_crop(s: &str) -> Result<CropWindow, String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [x0, y0, x1, y1] = parts[..] else {
        return Err(format!("expected X0,Y0,X1,Y1 such as 0,0,320,240, found \"{s}\""));
    };
    let n = |v: &str| v.parse::<u32>().map_err(|_| format!("expected a pixel coordinate, found \"{v}\""));
    let (x0, y0, x1, y1) = (n(x0)?, n(y0)?, n(x1)?, n(y1)?);
    if x0 >= x1 || y0 >= y1 {
        return Err(format!("the crop must have X0 < X1 and Y0 < Y1, found {s}"));
    }
    Ok(CropWindow { x0, y0, x1, y1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn byte_sizes() {
        assert_eq!(parse_bytes("512M"), Ok(512 << 20));
        assert_eq!(parse_bytes("2g"), Ok(2 << 30));
        assert_eq!(parse_bytes("1000"), Ok(1000));
        assert!(parse_bytes("0").is_err() && parse_bytes("2X").is_err() && parse_bytes("G").is_err());
        assert!(parse_bytes("99999999999T").is_err());
    }

    #[test]
    fn sizes_and_crops() {
        assert_eq!(parse_size("640x480"), Ok((640, 480)));
        assert!(parse_size("640").is_err() && parse_size("0x5").is_err() && parse_size("-3x5").is_err());
        assert_eq!(parse_crop("1,2,3,4"), Ok(CropWindow { x0: 1, y0: 2, x1: 3, y1: 4 }));
        assert!(parse_crop("1,2,3").is_err() && parse_crop("3,2,1,4").is_err());
    }
}

#[derive(Debug, Args)]
pub struct BenchArgs {
    /// A scene file (.toml) or a mesh (.obj, .ply, .gz); without it, the built-in scene.
    pub input: Option<PathBuf>,
    /// The structures to compare: `all`, or a comma-separated list.
    #[arg(long, value_name = "all|LIST", default_value = "all")]
    pub accel: String,
    /// The ray sets, comma-separated: primary, incoherent, shadow.
    #[arg(long, value_name = "LIST", default_value = "primary,incoherent,shadow")]
    pub rays: String,
    /// Threads for the multi-threaded runs (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
    /// Timed repetitions of each measurement (the median is reported, with min and max).
    #[arg(long, value_name = "K", default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=1000))]
    pub repeat: u32,
    /// Primary rays: a square image of this many pixels per side.
    #[arg(long, value_name = "N", default_value_t = 1024, value_parser = clap::value_parser!(u32).range(1..=8192))]
    pub primary_size: u32,
    /// The number of incoherent rays.
    #[arg(long, value_name = "N", default_value_t = 1 << 20, value_parser = clap::value_parser!(u64).range(1..=(1 << 26)))]
    pub incoherent: u64,
    /// Skip the single-threaded runs (or, with --single-only, the multi-threaded ones).
    #[arg(long, conflicts_with = "single_only")]
    pub threads_only: bool,
    /// Only single-threaded runs.
    #[arg(long)]
    pub single_only: bool,
    /// A build setting NAME=VALUE, e.g. bvh.leaf_size=4 or kdtree.t_isect=5 (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// Write the results as JSON (schema in docs/bench.md).
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Write a bar chart of the results as SVG.
    #[arg(long, value_name = "FILE.svg")]
    pub plot: Option<PathBuf>,
    /// Write the ray sets as (N, 8) float32 .npy files, and the triangles as a (T, 3, 3)
    /// float32 triangles.npy, into this folder, and stop.
    #[arg(long, value_name = "DIR")]
    pub export_rays: Option<PathBuf>,
    /// Read the ray sets from DIR/primary.npy, DIR/incoherent.npy, DIR/shadow.npy instead
    /// of generating them.
    #[arg(long, value_name = "DIR", conflicts_with = "export_rays")]
    pub rays_dir: Option<PathBuf>,
    /// Write each structure's cost heatmap of the primary rays (one common scale, PNG and
    /// EXR) and its ratio to the BVH's into this folder.
    #[arg(long, value_name = "DIR")]
    pub heatmaps: Option<PathBuf>,
}

#[derive(Debug, Args)]
pub struct TraceArgs {
    /// A scene file (.toml) or a bare mesh (.obj, .ply, optionally .gz).
    pub input: PathBuf,
    /// The rays: a float32 .npy array of shape (N, 8), rows `ox oy oz tmin dx dy dz tmax`.
    #[arg(long, value_name = "RAYS.npy")]
    pub rays: PathBuf,
    /// The output: (N, 4) float64 `t u v prim`, or with --occluded (N,) uint8.
    #[arg(short, long, value_name = "HITS.npy")]
    pub output: PathBuf,
    /// The acceleration structure.
    #[arg(long, value_name = "NAME", value_parser = parse_accel, default_value = "bvh")]
    pub accel: AccelKind,
    /// Answer "is anything in [tmin, tmax]?" instead of finding the closest hit.
    #[arg(long)]
    pub occluded: bool,
    /// Worker threads (default: one per core).
    #[arg(long, value_name = "N", value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: Option<u16>,
    /// The ray–triangle test.
    #[arg(long, value_name = "TEST", value_parser = parse_triangle_test)]
    pub triangle_test: Option<TriangleTest>,
    /// A build setting NAME=VALUE, e.g. bvh.leaf_size=4 or kdtree.t_isect=5 (repeatable).
    #[arg(long = "param", value_name = "NAME=VALUE")]
    pub params: Vec<String>,
    /// No summary on stderr.
    #[arg(short, long)]
    pub quiet: bool,
}

/// Build settings from `--param NAME=VALUE` options.
pub fn build_params(assignments: &[String]) -> anyhow::Result<whitted_accel::BuildParams> {
    let mut p = whitted_accel::BuildParams::default();
    for a in assignments {
        p.set(a)?;
    }
    Ok(p)
}

/// The structures named by `all` or a comma-separated list.
pub fn parse_accel_list(s: &str) -> Result<Vec<AccelKind>, String> {
    if s == "all" {
        return Ok(AccelKind::ALL.to_vec());
    }
    s.split(',').map(|k| parse_accel(k.trim())).collect()
}
