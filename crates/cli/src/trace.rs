//! `whitted trace`: ray queries from a .npy file for other programs.

use crate::args::{TraceArgs, build_params};
use crate::output::check_writable;
use crate::scene_input::{load, pool};
use crate::text::count;
use anyhow::{Context, Result};
use rayon::prelude::*;
use std::io::{Read, Write};
use std::path::Path;
use std::time::Instant;
use whitted_formats::npy::{self, RayDtype};
use whitted_geom::Ray;

/// Whether `path` is `-`: standard input or output.
fn is_std(path: &Path) -> bool {
    path.as_os_str() == "-"
}

/// The rays of `path`, or of standard input for `-`, with a note when they were float64.
fn read_rays(path: &Path, quiet: bool) -> Result<Vec<Ray>> {
    let (name, bytes) = if is_std(path) {
        let mut bytes = Vec::new();
        std::io::stdin()
            .lock()
            .read_to_end(&mut bytes)
            .context("cannot read the rays from standard input")?;
        (Path::new("<stdin>"), bytes)
    } else {
        (path, std::fs::read(path).map_err(|e| whitted_formats::FormatError::io(path, &e))?)
    };
    let (rays, dtype) = npy::parse_rays(&bytes, name)?;
    if dtype == RayDtype::F64 && !quiet {
        eprintln!("note: {} holds float64 rays; whitted traces them rounded to float32", name.display());
    }
    Ok(rays)
}

/// Writes the answers to standard output when `path` is `-` (with `to_stdout`), else to
/// the file (with `to_file`).
fn write_output(
    path: &Path,
    to_stdout: impl FnOnce(&mut dyn Write) -> Result<(), whitted_formats::FormatError>,
    to_file: impl FnOnce() -> Result<(), whitted_formats::FormatError>,
) -> Result<()> {
    if is_std(path) {
        let mut out = std::io::stdout().lock();
        to_stdout(&mut out)?;
        out.flush()?;
    } else {
        to_file()?;
    }
    Ok(())
}

/// Rays per batch query: the BVH walks each batch two rays at a time.
const CHUNK: usize = 1024;

pub fn run(a: &TraceArgs) -> Result<()> {
    let params = build_params(&a.params)?;
    if !is_std(&a.output) {
        check_writable(&a.output)?;
    }
    let rays = read_rays(&a.rays, a.quiet)?;
    let loaded = load(Some(&a.input))?;
    let mut b = loaded.builder;
    if let Some(t) = a.triangle_test {
        b.settings.triangle_test = t;
    }
    let scene = crate::scene_input::build_scene(b, a.flatten_instances, &[a.accel])?;
    let pool = pool(a.threads)?;
    let start = Instant::now();
    let accel = pool.install(|| scene.build_accel(a.accel, &params));
    let built = start.elapsed();
    let start = Instant::now();
    let out_name = if is_std(&a.output) { Path::new("<stdout>") } else { a.output.as_path() };
    let hits = if a.occluded {
        let mut occ = vec![0u8; rays.len()];
        pool.install(|| {
            occ.par_chunks_mut(CHUNK).zip(rays.par_chunks(CHUNK)).for_each(|(out, rays)| {
                let mut found = [false; CHUNK];
                let found = &mut found[..rays.len()];
                accel.occluded_many(rays, found);
                for (o, &f) in out.iter_mut().zip(found.iter()) {
                    *o = u8::from(f);
                }
            });
        });
        write_output(
            &a.output,
            |out| npy::write_occluded_to(out, out_name, &occ),
            || npy::write_occluded(&a.output, &occ),
        )?;
        occ.iter().filter(|&&o| o == 1).count()
    } else {
        // The instance column: the index of the instance hit (as `--aov instance` has
        // it), −1 for a primitive of the world's own and on a miss.
        let instance = |prim: u32| scene.instance_of(prim).map_or(-1.0, |(k, _)| k as f64);
        let mut rows = vec![[0.0f64; 5]; rays.len()];
        pool.install(|| {
            rows.par_chunks_mut(CHUNK).zip(rays.par_chunks(CHUNK)).for_each(|(out, rays)| {
                let mut hits = [None; CHUNK];
                let hits = &mut hits[..rays.len()];
                accel.closest_hits(rays, hits);
                for (o, h) in out.iter_mut().zip(hits.iter()) {
                    *o = match h {
                        Some(h) => [
                            f64::from(h.t),
                            f64::from(h.u),
                            f64::from(h.v),
                            f64::from(h.prim),
                            instance(h.prim),
                        ],
                        None => [f64::INFINITY, 0.0, 0.0, -1.0, -1.0],
                    };
                }
            });
        });
        write_output(
            &a.output,
            |out| npy::write_hits_to(out, out_name, &rows),
            || npy::write_hits(&a.output, &rows),
        )?;
        rows.iter().filter(|r| r[3] >= 0.0).count()
    };
    let traced = start.elapsed();
    if !a.quiet {
        eprintln!(
            "{}, {} {} with {} ({}, built in {:.3} s) in {:.3} s on {}: {:.2} M rays/s; wrote {}",
            count(rays.len() as u64, "ray", "rays"),
            hits,
            if a.occluded { "occluded" } else { "hit" },
            a.accel,
            crate::scene_input::describe_primitives(&scene),
            built.as_secs_f64(),
            traced.as_secs_f64(),
            count(pool.current_num_threads() as u64, "thread", "threads"),
            rays.len() as f64 / traced.as_secs_f64().max(1e-9) * 1e-6,
            out_name.display()
        );
    }
    Ok(())
}
