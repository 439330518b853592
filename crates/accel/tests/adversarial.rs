//! Adversarial inputs build in bounded time and memory, validate, and answer correctly.
//!
//! Limits stated and checked here, for every structure: the build takes under 30 seconds
//! (a generous bound on a shared 2-core machine; a build that loops never meets it) and
//! its structure holds at most 200 bytes per primitive plus 80 MiB. The KD-tree holds at
//! most 16 references per primitive.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::Rng;
use std::sync::Arc;
use std::time::{Duration, Instant};
use whitted_accel::{Accel, AccelKind, BuildParams, PrimitiveSet, build};
use whitted_geom::{Ray, Vec3};

const TIME_LIMIT: Duration = Duration::from_secs(30);

fn soup(tris: &[[Vec3; 3]]) -> PrimitiveSet {
    let mut p = PrimitiveSet::default();
    let v: Vec<Vec3> = tris.iter().flatten().copied().collect();
    let idx: Vec<[u32; 3]> = (0..tris.len() as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    p.add_mesh(&v, &idx).unwrap();
    p
}

/// Builds every structure over `prims`, checks the limits and validates; returns them.
fn build_all(name: &str, prims: PrimitiveSet) -> Vec<Box<dyn Accel>> {
    let prims = Arc::new(prims);
    let n = prims.len();
    AccelKind::ALL
        .iter()
        .map(|&kind| {
            let start = Instant::now();
            let a = build(kind, prims.clone(), &BuildParams::default());
            let took = start.elapsed();
            let s = a.stats();
            assert!(took < TIME_LIMIT, "{name}, {kind}: build took {took:?}");
            assert!(
                s.memory_bytes <= 200 * n + (80 << 20),
                "{name}, {kind}: {} bytes for {n} primitives",
                s.memory_bytes
            );
            if kind == AccelKind::KdTree {
                assert!(
                    s.primitive_references <= 16 * n.max(1),
                    "{name}: {} references",
                    s.primitive_references
                );
            }
            a.validate().unwrap_or_else(|e| panic!("{name}, {kind}: {e}"));
            a
        })
        .collect()
}

/// Every structure gives the same answer as brute force (the first) for `rays`.
fn agree(name: &str, accels: &[Box<dyn Accel>], rays: &[Ray]) {
    for r in rays {
        let expected = accels[0].closest_hit(r);
        for a in &accels[1..] {
            let got = a.closest_hit(r);
            let same = match (expected, got) {
                (None, None) => true,
                (Some(e), Some(g)) => e.prim == g.prim || (e.t - g.t).abs() <= 1e-5 * e.t.abs(),
                _ => false,
            };
            assert!(same, "{name}, {}: {r:?}: brute {expected:?}, got {got:?}", a.kind());
            assert_eq!(a.occluded(r), accels[0].occluded(r), "{name}, {}: {r:?}", a.kind());
        }
    }
}

fn random_rays(rng: &mut Rng, n: usize, spread: f32) -> Vec<Ray> {
    (0..n)
        .map(|_| {
            let o = rng.direction() * spread * 3.0;
            Ray::new(o, rng.vec3(-spread, spread) - o)
        })
        .collect()
}

#[test]
fn one_triangle_copied_100k_times() {
    let t = [Vec3::new(-1.0, -1.0, 0.0), Vec3::new(1.0, -1.0, 0.0), Vec3::new(0.0, 1.0, 0.0)];
    let accels = build_all("100k copies", soup(&vec![t; 100_000]));
    let r = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
    for a in &accels {
        let h = a.closest_hit(&r).unwrap();
        // Every copy ties at t = 5; the lowest id wins everywhere.
        assert_eq!((h.prim, h.t), (0, 5.0), "{}", a.kind());
    }
    agree("100k copies", &accels, &random_rays(&mut Rng(11), 200, 1.0));
}

#[test]
fn all_centroids_equal() {
    // Concentric triangles of growing size around the origin, and the same spheres.
    let tris: Vec<[Vec3; 3]> = (1..=5000)
        .map(|i| {
            let s = i as f32 * 1e-3;
            [Vec3::new(-s, -s, 0.0) * 1.5, Vec3::new(s, -s, 0.0) * 1.5, Vec3::new(0.0, 2.0 * s, 0.0) * 1.5]
        })
        .map(|[a, b, c]| {
            // Shift so the box centre is exactly the origin.
            let centre = 0.5 * (a.min(b).min(c) + a.max(b).max(c));
            [a - centre, b - centre, c - centre]
        })
        .collect();
    let mut p = soup(&tris);
    for i in 1..=1000 {
        p.add_sphere(whitted_geom::Sphere::new(Vec3::ZERO, i as f32 * 1e-3)).unwrap();
    }
    let accels = build_all("equal centroids", p);
    agree("equal centroids", &accels, &random_rays(&mut Rng(12), 500, 5.0));
}

#[test]
fn ten_thousand_huge_overlapping_triangles() {
    let mut rng = Rng(13);
    let tris: Vec<[Vec3; 3]> = (0..10_000)
        .map(|_| [rng.vec3(-100.0, 100.0), rng.vec3(-100.0, 100.0), rng.vec3(-100.0, 100.0)])
        .collect();
    let accels = build_all("huge triangles", soup(&tris));
    agree("huge triangles", &accels, &random_rays(&mut Rng(14), 100, 100.0));
}

#[test]
fn empty_scene_and_one_primitive() {
    let accels = build_all("empty", PrimitiveSet::default());
    let r = Ray::new(Vec3::ZERO, Vec3::Z);
    for a in &accels {
        assert!(a.closest_hit(&r).is_none() && !a.occluded(&r), "{}", a.kind());
    }
    let t = [Vec3::new(-1.0, -1.0, 2.0), Vec3::new(1.0, -1.0, 2.0), Vec3::new(0.0, 1.0, 2.0)];
    let accels = build_all("one triangle", soup(&[t]));
    for a in &accels {
        assert_eq!(a.closest_hit(&r).map(|h| h.t), Some(2.0), "{}", a.kind());
        assert_eq!(a.stats().primitive_references, 1);
    }
    agree("one triangle", &accels, &random_rays(&mut Rng(15), 500, 2.0));
}

#[test]
fn flat_coplanar_scene() {
    let mut rng = Rng(16);
    let tris: Vec<[Vec3; 3]> = (0..10_000)
        .map(|_| {
            let c = rng.vec3(-10.0, 10.0) * Vec3::new(1.0, 1.0, 0.0);
            [c, c + Vec3::new(rng.range(0.0, 0.5), 0.0, 0.0), c + Vec3::new(0.0, rng.range(0.0, 0.5), 0.0)]
        })
        .collect();
    let accels = build_all("flat", soup(&tris));
    let mut rays = random_rays(&mut Rng(17), 2000, 10.0);
    // Rays in the plane itself, and axis-aligned rays straight down.
    rays.extend((0..200).map(|i| Ray::new(Vec3::new(-20.0, i as f32 * 0.1 - 10.0, 0.0), Vec3::X)));
    rays.extend((0..200).map(|i| Ray::new(Vec3::new(i as f32 * 0.1 - 10.0, 0.37, 5.0), Vec3::NEG_Z)));
    agree("flat", &accels, &rays);
}

#[test]
fn non_finite_primitives_are_dropped_and_counted() {
    let mut rng = Rng(18);
    let mut tris: Vec<[Vec3; 3]> = (0..2000)
        .map(|_| {
            let c = rng.vec3(-1.0, 1.0);
            [c, c + rng.vec3(-0.1, 0.1), c + rng.vec3(-0.1, 0.1)]
        })
        .collect();
    for i in 0..100 {
        let bad = [f32::NAN, f32::INFINITY, f32::NEG_INFINITY][i % 3];
        tris.insert(i * 17, [Vec3::new(bad, 0.0, 0.0), Vec3::ONE, Vec3::ZERO]);
    }
    let mut p = soup(&tris);
    p.add_sphere(whitted_geom::Sphere::new(Vec3::ZERO, f32::NAN)).unwrap();
    p.add_sphere(whitted_geom::Sphere::new(Vec3::new(f32::INFINITY, 0.0, 0.0), 1.0)).unwrap();
    let accels = build_all("non-finite", p);
    for a in &accels {
        assert_eq!(a.stats().dropped_primitives, 102, "{}", a.kind());
        // Finite bounds: the NaN never reached them.
        assert!(a.stats().sah_cost.is_finite(), "{}", a.kind());
    }
    agree("non-finite", &accels, &random_rays(&mut Rng(19), 3000, 1.0));
}
