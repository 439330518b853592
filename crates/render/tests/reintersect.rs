//! pbrt-v4-style re-intersection tests (after `Triangle, Reintersect` and `Sphere,
//! Reintersect` in pbrt-v4's `src/pbrt/shapes_test.cpp`), through every structure: rays
//! leaving sampled surface points along reflected, refracted and shadow directions never
//! meet the surface they left, for triangles and spheres at scales from 1e-8 to 1e8 and
//! up to 1e6 from the origin; and rays arriving at grazing angles still hit.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

use std::sync::Arc;
use whitted_accel::audit::SplitMix;
use whitted_accel::{AccelKind, BuildParams, PrimitiveSet, build};
use whitted_geom::{Ray, Sphere, Vec3};
use whitted_render::self_hits::count_self_hits;

/// Seeded points for the scenes.
fn point(rng: &mut SplitMix, centre: [f64; 3], scale: f64) -> Vec3 {
    let [x, y, z] = centre;
    let mut c = || scale * (2.0 * rng.f64() - 1.0);
    Vec3::new((x + c()) as f32, (y + c()) as f32, (z + c()) as f32)
}

/// 600 triangles of about a tenth of `scale` and 60 spheres within `scale` of `centre`,
/// placed in f64 and rounded once to f32.
fn scene(centre: [f64; 3], scale: f64, seed: u64) -> PrimitiveSet {
    let mut rng = SplitMix(seed);
    let mut v = Vec::new();
    for _ in 0..600 {
        let c = point(&mut rng, centre, scale);
        let c = [f64::from(c.x), f64::from(c.y), f64::from(c.z)];
        v.extend([
            point(&mut rng, c, 0.1 * scale),
            point(&mut rng, c, 0.1 * scale),
            point(&mut rng, c, 0.1 * scale),
        ]);
    }
    let idx: Vec<[u32; 3]> = (0..600u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    let mut p = PrimitiveSet::default();
    p.add_mesh(&v, &idx).unwrap();
    for _ in 0..60 {
        let r = (0.02 + 0.05 * rng.f64()) * scale;
        p.add_sphere(Sphere::new(point(&mut rng, centre, scale), r as f32)).unwrap();
    }
    p
}

/// The (centre, scale) pairs: every scale at the origin, and far from it the scales whose
/// smallest primitives (spheres of radius 0.02·scale) span more than 4096 ULPs there: the
/// offset along the normal is 256 ULPs (Wächter & Binder 2019), so a smaller sphere would
/// be crossed by the offset alone.
fn placements() -> Vec<([f64; 3], f64)> {
    let mut out = Vec::new();
    for centre in [[0.0f64, 0.0, 0.0], [1e3, -2e3, 5e2], [-3e5, 7.5e4, 1e6]] {
        let far = centre.iter().fold(0.0f64, |m, &c| m.max(c.abs()));
        for scale in [1e-8, 1e-4, 1e-1, 1.0, 37.0, 1e4, 1e5, 1e8] {
            if far == 0.0 || 0.02 * scale >= 4096.0 * f64::from(f32::EPSILON) * far {
                out.push((centre, scale));
            }
        }
    }
    out
}

#[test]
fn secondary_rays_never_meet_the_surface_they_leave() {
    for (centre, scale) in placements() {
        let prims = Arc::new(scene(centre, scale, 7));
        for kind in [AccelKind::Bvh, AccelKind::KdTree, AccelKind::Grid] {
            let accel = build(kind, prims.clone(), &BuildParams::default());
            let s = count_self_hits(accel.as_ref(), &prims, 20_000, 1e-3, 5);
            assert!(s.points > 15_000 && s.rays > 2 * s.points, "{s:?}");
            assert_eq!(s.total(), 0, "{kind} at {centre:?}, scale {scale}: {s:?}");
        }
    }
}

#[test]
fn the_self_hit_count_catches_unoffset_rays() {
    // Without the offset (a ray from the hit point itself, ε = 0), the kernels' own t
    // bound keeps most rays off the surface; the count must still see that a ray started
    // just behind its surface, as rounding puts it half the time, hits it.
    let prims = Arc::new(scene([1e5, 0.0, 0.0], 10.0, 3));
    let accel = build(AccelKind::Bvh, prims.clone(), &BuildParams::default());
    let mut hits = 0;
    for id in 0..600u32 {
        let [a, b, c] = prims.triangle(id);
        let n = (b - a).cross(c - a).normalize();
        let p = (a + b + c) / 3.0;
        // Behind the surface by a few ULPs, leaving toward the front.
        let o = p - n * 4.0 * (1e5f32.next_up() - 1e5);
        hits += u32::from(accel.closest_hit(&Ray::new(o, n)).is_some_and(|h| h.prim == id));
    }
    assert!(hits > 500, "{hits}");
}

#[test]
fn grazing_rays_still_hit() {
    // Rays 0.06° to 6° above a triangle's plane, aimed at a point well inside it, hit it
    // (or something in front of it) in every structure. Regression: with a short
    // direction (here 0.05·scale), the t error bound mixed scaled and unscaled z and
    // rejected such hits (487 of 600 lost at scale 1e-8).
    for (centre, scale) in placements() {
        let prims = Arc::new(scene(centre, scale, 11));
        for kind in [AccelKind::Brute, AccelKind::Bvh, AccelKind::KdTree, AccelKind::Grid] {
            let accel = build(kind, prims.clone(), &BuildParams::default());
            let mut rng = SplitMix(13);
            let mut lost = 0;
            for id in 0..600u32 {
                let [a, b, c] = prims.triangle(id);
                let Some(n) = (b - a).cross(c - a).try_normalize() else { continue };
                let (u, v) = (0.2 + 0.3 * rng.f64() as f32, 0.2 + 0.3 * rng.f64() as f32);
                let p = a + u * (b - a) + v * (c - a);
                let along = (b - a).normalize();
                let sin = 1e-3 + 0.1 * rng.f64() as f32;
                let side = if rng.f64() < 0.5 { -1.0 } else { 1.0 };
                let d = (along * (1.0 - sin * sin).sqrt() + side * sin * n).normalize();
                let o = p - d * (0.05 * scale) as f32;
                let ray = Ray::new(o, p - o);
                // The target is rounded off the plane, which at a grazing angle moves the
                // hit along the ray: any hit on the triangle counts.
                if accel.closest_hit(&ray).is_none_or(|h| h.prim != id && h.t > 1.0 + 1e-3) {
                    lost += 1;
                }
            }
            assert_eq!(lost, 0, "{kind} at {centre:?}, scale {scale}");
        }
    }
}
