//! Trace rays against a mesh with the library: read an OBJ or PLY file, build a BVH over
//! its triangles, shoot a fan of rays at it, and check every answer against brute force.
//!
//! ```sh
//! cargo run --release --example trace_mesh                       # the shipped bunny
//! cargo run --release --example trace_mesh -- path/to/mesh.ply   # any OBJ or PLY (.gz too)
//! ```

use std::path::PathBuf;
use std::sync::Arc;
use whitted_accel::{Accel, AccelKind, BruteForce, BuildParams, PrimitiveSet, build};
use whitted_formats::read_mesh_geometry;
use whitted_geom::{Aabb, Ray, Vec3};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args_os().nth(1).map_or_else(
        || PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../scenes/meshes/bunny.obj")),
        PathBuf::from,
    );
    let mesh = read_mesh_geometry(&path)?;
    let mut prims = PrimitiveSet::default();
    prims.add_mesh(&mesh.positions, &mesh.indices)?;
    let prims = Arc::new(prims);
    let bvh = build(AccelKind::Bvh, prims.clone(), &BuildParams::default());
    let oracle = BruteForce::new(prims.clone());

    // A 64×64 fan of rays from in front of the mesh's box toward points across it.
    let bounds = Aabb::from_points(mesh.positions.iter().copied());
    let (centre, size) = (bounds.centroid(), bounds.diagonal());
    let eye = centre + Vec3::new(0.0, 0.0, 2.0 * size.length());
    let n = 64;
    let mut hits = 0;
    for j in 0..n {
        for i in 0..n {
            let (s, t) = ((i as f32 + 0.5) / n as f32 - 0.5, (j as f32 + 0.5) / n as f32 - 0.5);
            let target = centre + Vec3::new(s * size.x, t * size.y, 0.0);
            let ray = Ray::new(eye, target - eye);
            let hit = bvh.closest_hit(&ray);
            let expected = oracle.closest_hit(&ray);
            assert_eq!(hit.map(|h| (h.prim, h.t)), expected.map(|h| (h.prim, h.t)), "ray ({i}, {j})");
            assert_eq!(bvh.occluded(&ray), expected.is_some(), "ray ({i}, {j})");
            hits += usize::from(hit.is_some());
        }
    }
    assert!(hits > 0, "the fan must hit the mesh");
    println!(
        "{}: {} triangles; {hits} of {} rays hit, every answer equal to brute force",
        path.display(),
        prims.triangle_count(),
        n * n
    );
    Ok(())
}
