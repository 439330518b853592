//! The watertight test leaks no ray aimed at the shared edges and vertices of a closed
//! mesh, at the origin and 1e5 away from it; Möller–Trumbore's leaks are counted too.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::{Rng, edges, icosphere};
use std::sync::Arc;
use whitted_accel::{Accel, Bvh, BvhParams, PrimitiveSet};
use whitted_geom::{Ray, TriangleTest, Vec3};

/// Rays toward points on the edges and at the vertices of the closed icosphere, from
/// inside it or from outside at a distance of `outside` radii; returns (rays, leaks), a
/// leak being a ray whose first hit is not at the aimed-at point (t = 1, to within the
/// 0.05 units that rounding the target to `f32` far from the origin can move it; a ray
/// that slips through the near surface meets the far side two radii later, or nothing).
fn count_leaks(test: TriangleTest, offset: Vec3, outside: f32) -> (usize, usize) {
    let (v, f) = icosphere(3);
    let v: Vec<Vec3> = v.iter().map(|&p| p + offset).collect();
    let mut prims = PrimitiveSet::new(test);
    prims.add_mesh(&v, &f).unwrap();
    let accel = Bvh::new(Arc::new(prims), &BvhParams::default());
    let mut rng = Rng(0x1EA4 ^ offset.x.to_bits() as u64);
    let mut targets = Vec::new();
    for (a, b) in edges(&f) {
        let (pa, pb) = (v[a as usize], v[b as usize]);
        for k in 0..50 {
            // Points along the edge, its midpoint among them.
            let s = if k == 0 { 0.5 } else { rng.f32() };
            targets.push(pa + s * (pb - pa));
        }
    }
    for &p in &v {
        for _ in 0..20 {
            targets.push(p);
        }
    }
    let mut leaks = 0;
    for &target in &targets {
        let origin = if outside > 0.0 {
            // From the side the target faces, so nothing else is in the way.
            let out = (target - offset).normalize();
            let d = (out + 0.5 * rng.direction()).normalize();
            target + d * outside * if d.dot(out) > 0.0 { 1.0 } else { -1.0 }
        } else {
            offset + rng.direction() * rng.range(0.0, 0.5)
        };
        let ray = Ray::new(origin, target - origin);
        let dist = ray.dir.length();
        if accel.closest_hit(&ray).is_none_or(|h| (h.t - 1.0).abs() * dist > 0.05) {
            leaks += 1;
        }
    }
    (targets.len(), leaks)
}

#[test]
fn watertight_test_leaks_no_ray_at_shared_edges_and_vertices() {
    for offset in [Vec3::ZERO, Vec3::splat(1e5)] {
        for outside in [0.0, 3.0, 1000.0] {
            let (rays, leaks) = count_leaks(TriangleTest::Watertight, offset, outside);
            assert!(rays >= 100_000, "{rays} rays");
            assert_eq!(
                leaks, 0,
                "{leaks} of {rays} rays leaked at offset {offset}, origin distance {outside}"
            );
        }
    }
}

#[test]
fn the_leak_count_catches_moller_trumbore() {
    // Möller–Trumbore is not watertight: rays at shared vertices slip through all the
    // triangles around them. Seeing its leaks shows the count above can fail.
    let (rays, leaks) = count_leaks(TriangleTest::MollerTrumbore, Vec3::ZERO, 0.0);
    eprintln!("Möller–Trumbore: {leaks} of {rays} rays leaked");
    assert!(leaks > 1000, "{leaks} of {rays}");
}
