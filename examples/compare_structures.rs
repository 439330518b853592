//! Build every acceleration structure over one mesh and compare them: build time, size and
//! SAH cost, and the work each does for the same rays (which all must answer alike).
//!
//! ```sh
//! cargo run --release --example compare_structures                 # the shipped teapot
//! cargo run --release --example compare_structures -- mesh.ply.gz
//! ```

use std::path::PathBuf;
use std::sync::Arc;
use whitted_accel::{AccelKind, BuildParams, PrimitiveSet, TraversalCounters, build};
use whitted_formats::read_mesh_geometry;
use whitted_geom::{Aabb, Ray, Vec3};

/// Rays from a sphere around the bounds toward points inside them (a fixed sequence).
fn rays(bounds: &Aabb, n: usize) -> Vec<Ray> {
    let (centre, radius) = (bounds.centroid(), bounds.diagonal().length());
    let golden = 0.618_034_f32;
    (0..n)
        .map(|i| {
            let f = i as f32 + 0.5;
            let z = 1.0 - 2.0 * f / n as f32;
            let phi = std::f32::consts::TAU * (f * golden).fract();
            let r = (1.0 - z * z).sqrt();
            let origin = centre + Vec3::new(r * phi.cos(), r * phi.sin(), z) * radius;
            let k = (f * 0.754_877_7).fract() - 0.5;
            let target = centre + bounds.diagonal() * Vec3::new(k, (f * 0.569_840_3).fract() - 0.5, -k);
            Ray::new(origin, target - origin)
        })
        .collect()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args_os().nth(1).map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/meshes/teapot.obj")),
        PathBuf::from,
    );
    let mesh = read_mesh_geometry(&path)?;
    let mut prims = PrimitiveSet::default();
    prims.add_mesh(&mesh.positions, &mesh.indices)?;
    let prims = Arc::new(prims);
    let rays = rays(&Aabb::from_points(mesh.positions.iter().copied()), 20_000);
    println!("{}: {} triangles, {} rays", path.display(), prims.triangle_count(), rays.len());
    println!(
        "{:<8} {:>9} {:>9} {:>7} {:>11} {:>9} {:>9} {:>10}",
        "accel", "build ms", "nodes", "depth", "memory KiB", "SAH cost", "hits", "work/ray"
    );
    let mut answers = Vec::new();
    for kind in AccelKind::ALL {
        let accel = build(kind, prims.clone(), &BuildParams::default());
        accel.validate()?;
        let mut work = TraversalCounters::default();
        let hits: Vec<Option<u32>> =
            rays.iter().map(|r| accel.closest_hit_counted(r, &mut work).map(|h| h.prim)).collect();
        let s = accel.stats();
        println!(
            "{:<8} {:>9.2} {:>9} {:>7} {:>11.1} {:>9.2} {:>9} {:>10.1}",
            kind.name(),
            s.build_time.as_secs_f64() * 1e3,
            s.nodes,
            s.depth,
            s.memory_bytes as f64 / 1024.0,
            s.sah_cost,
            hits.iter().filter(|h| h.is_some()).count(),
            work.total() as f64 / rays.len() as f64
        );
        answers.push((kind, hits, work.total()));
    }
    let (_, brute, brute_work) = &answers[0];
    assert!(brute.iter().any(Option::is_some), "the rays must hit the mesh");
    for (kind, hits, work) in &answers[1..] {
        let same = hits.iter().zip(brute).filter(|(a, b)| a.is_some() == b.is_some()).count();
        assert_eq!(same, rays.len(), "{kind} and brute force disagree on which rays hit");
        assert!(work < brute_work, "{kind} does less work than testing every triangle");
    }
    println!("every structure finds the same hits as brute force, with less work");
    Ok(())
}
