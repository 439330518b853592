//! The agreement oracle: on seeded random scenes and at least 100k rays per scene, every
//! structure returns what brute force returns: the same closest primitive (or, on a tie,
//! an equal t within 1e-5 relative), the same any-hit answer, and the same any-hit answer
//! for the ray cut short just before its hit (as in tinybvh's differential test). Every
//! build is validated first.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::{Rng, read_obj, structures};
use rayon::prelude::*;
use std::sync::Arc;
use whitted_accel::{Accel, BruteForce, Hit, Primitive, PrimitiveSet};
use whitted_geom::{Aabb, Ray, Sphere, Vec3};

/// A random point on a random primitive: rays aimed there hit something, often near an
/// edge or a silhouette.
fn point_on_a_primitive(prims: &PrimitiveSet, rng: &mut Rng) -> Vec3 {
    loop {
        let id = rng.below(prims.len()) as u32;
        if !prims.is_finite(id) {
            continue;
        }
        return match prims.primitive(id) {
            Primitive::Triangle([a, b, c]) => {
                let (u, v) = (rng.f32(), rng.f32());
                let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
                a + u * (b - a) + v * (c - a)
            }
            Primitive::Sphere(s) => s.center + rng.direction() * s.radius,
        };
    }
}

/// The rays of the test: from outside toward points inside the bounds and toward points
/// on primitives, from inside in random directions, axis-aligned, one in eight with a zero
/// direction component, and one in sixteen with a finite t_max.
fn rays(prims: &PrimitiveSet, bounds: &Aabb, n: usize, seed: u64) -> Vec<Ray> {
    let mut rng = Rng(seed);
    let c = bounds.centroid();
    let radius = 0.5 * bounds.diagonal().length().max(1e-3);
    let inside =
        |rng: &mut Rng| bounds.min + (bounds.max - bounds.min) * Vec3::new(rng.f32(), rng.f32(), rng.f32());
    (0..n)
        .map(|i| {
            let (origin, mut dir) = match i % 4 {
                0 => {
                    let o = c + rng.direction() * radius * rng.range(1.0, 3.0);
                    (o, inside(&mut rng) - o)
                }
                1 => {
                    let o = c + rng.direction() * radius * rng.range(1.0, 3.0);
                    (o, point_on_a_primitive(prims, &mut rng) - o)
                }
                2 if i % 8 == 2 => (inside(&mut rng), rng.direction()),
                2 => {
                    let o = inside(&mut rng);
                    (o, point_on_a_primitive(prims, &mut rng) - o)
                }
                _ => {
                    let mut d = Vec3::ZERO;
                    d[rng.below(3)] = if rng.f32() < 0.5 { -1.0 } else { 1.0 };
                    (inside(&mut rng), d)
                }
            };
            if i % 8 == 5 {
                dir[rng.below(3)] = 0.0;
                if dir == Vec3::ZERO {
                    dir = Vec3::X;
                }
            }
            let t_max = if i % 16 == 7 { rng.range(0.0, 2.0) * radius / dir.length() } else { f32::INFINITY };
            Ray::with_interval(origin, dir, 0.0, t_max)
        })
        .collect()
}

fn same(a: Option<Hit>, b: Option<Hit>) -> bool {
    match (a, b) {
        (None, None) => true,
        (Some(a), Some(b)) => a.prim == b.prim || (a.t - b.t).abs() <= 1e-5 * a.t.abs().max(1e-30),
        _ => false,
    }
}

fn check_scene(name: &str, prims: PrimitiveSet, n_rays: usize) {
    let prims = Arc::new(prims);
    let brute = BruteForce::new(prims.clone());
    let bounds = prims.finite_bounds();
    let rays = rays(&prims, &bounds, n_rays, name.len() as u64 * 7919);
    let expected: Vec<(Option<Hit>, bool, bool)> = rays
        .par_iter()
        .map(|r| {
            let h = brute.closest_hit(r);
            let cut = h.map(|h| Ray { t_max: h.t * (1.0 - 1e-4), ..*r });
            (h, brute.occluded(r), cut.is_some_and(|c| brute.occluded(&c)))
        })
        .collect();
    let hits = expected.iter().filter(|e| e.0.is_some()).count();
    assert!(
        hits > n_rays / 10 && hits < n_rays,
        "{name}: {hits} of {n_rays} rays hit: the test needs both hits and misses"
    );
    for (sname, accel) in structures(&prims) {
        let mismatches: Vec<String> = rays
            .par_iter()
            .zip(&expected)
            .enumerate()
            .filter_map(|(i, (r, &(h, occ, cut_occ)))| {
                let got = accel.closest_hit(r);
                let cut = h.map(|h| Ray { t_max: h.t * (1.0 - 1e-4), ..*r });
                let got_cut = cut.is_some_and(|c| accel.occluded(&c));
                (!same(h, got) || accel.occluded(r) != occ || got_cut != cut_occ).then(|| {
                    format!(
                        "ray {i} {r:?}: brute {h:?} / {occ} / {cut_occ}, {sname} {got:?} / {} / {got_cut}",
                        accel.occluded(r)
                    )
                })
            })
            .collect();
        assert!(
            mismatches.is_empty(),
            "{name}, {sname}: {} mismatches, first: {}",
            mismatches.len(),
            mismatches[0]
        );
        check_batches(name, &sname, accel.as_ref(), &rays);
    }
}

/// The batch queries answer each ray exactly as the one-ray queries do, whatever the
/// batch's length (odd, one, none) and with invalid rays among valid ones.
fn check_batches(name: &str, sname: &str, accel: &dyn Accel, rays: &[Ray]) {
    let mut rays = rays.to_vec();
    let nan = Ray { t_max: f32::NAN, ..rays[0] };
    rays.insert(rays.len() / 2, nan);
    rays.insert(1, Ray { t_min: 2.0, t_max: 1.0, ..rays[0] });
    let mut start = 0usize;
    for len in [0, 1, 2, 3, 7, 64, 1023, usize::MAX].into_iter().cycle() {
        let batch = &rays[start..(start.saturating_add(len)).min(rays.len())];
        // Every answer must be written, hit or miss: the Python package hands the batch
        // queries reused buffers. So each query runs twice, over buffers filled with an
        // answer that a missing write of a hit and of a miss would leave behind.
        let stale = Some(Hit { t: -1.0, u: 0.5, v: 0.5, prim: u32::MAX - 1 });
        for (old_hit, old_occ) in [(None, false), (stale, true)] {
            let mut hits = vec![old_hit; batch.len()];
            let mut occ = vec![old_occ; batch.len()];
            accel.closest_hits(batch, &mut hits);
            accel.occluded_many(batch, &mut occ);
            for (k, r) in batch.iter().enumerate() {
                let i = start + k;
                assert_eq!(hits[k], accel.closest_hit(r), "{name}, {sname}: batch closest of ray {i} {r:?}");
                assert_eq!(occ[k], accel.occluded(r), "{name}, {sname}: batch any-hit of ray {i} {r:?}");
            }
        }
        start += batch.len();
        if start == rays.len() {
            break;
        }
    }
    // An any-hit batch takes one child order for all its rays, near first when none of
    // them has an end: a batch of only those, in both fillings, against the one-ray answers.
    let open: Vec<Ray> = rays.iter().filter(|r| r.t_max == f32::INFINITY).copied().collect();
    assert!(open.len() > 64, "{name}, {sname}: rays without an end to batch");
    for old_occ in [false, true] {
        let mut occ = vec![old_occ; open.len()];
        accel.occluded_many(&open, &mut occ);
        for (i, r) in open.iter().enumerate() {
            assert_eq!(occ[i], accel.occluded(r), "{name}, {sname}: open batch any-hit of ray {i} {r:?}");
        }
    }
}

fn random_triangle(rng: &mut Rng, centre: Vec3, size: f32) -> [Vec3; 3] {
    [centre + rng.vec3(-size, size), centre + rng.vec3(-size, size), centre + rng.vec3(-size, size)]
}

fn soup(tris: &[[Vec3; 3]]) -> PrimitiveSet {
    let mut p = PrimitiveSet::default();
    let v: Vec<Vec3> = tris.iter().flatten().copied().collect();
    let idx: Vec<[u32; 3]> = (0..tris.len() as u32).map(|i| [3 * i, 3 * i + 1, 3 * i + 2]).collect();
    p.add_mesh(&v, &idx).unwrap();
    p
}

#[test]
fn structures_agree_on_a_triangle_soup() {
    let mut rng = Rng(1);
    let tris: Vec<[Vec3; 3]> = (0..3000)
        .map(|_| {
            let c = rng.vec3(-1.0, 1.0);
            let s = rng.range(0.02, 0.2);
            random_triangle(&mut rng, c, s)
        })
        .collect();
    check_scene("soup", soup(&tris), 100_000);
}

#[test]
fn structures_agree_on_spheres_mixed_with_triangles() {
    let mut rng = Rng(2);
    let tris: Vec<[Vec3; 3]> = (0..1000)
        .map(|_| {
            let c = rng.vec3(-1.0, 1.0);
            random_triangle(&mut rng, c, 0.15)
        })
        .collect();
    let mut p = soup(&tris);
    for _ in 0..1000 {
        p.add_sphere(Sphere::new(rng.vec3(-1.0, 1.0), rng.range(0.005, 0.08))).unwrap();
    }
    check_scene("spheres and triangles", p, 100_000);
}

#[test]
fn structures_agree_on_long_thin_triangles() {
    let mut rng = Rng(3);
    let tris: Vec<[Vec3; 3]> = (0..2000)
        .map(|_| {
            let a = rng.vec3(-1.0, 1.0);
            let along = rng.direction() * 2.0;
            let across = rng.direction() * 1e-3;
            [a, a + along, a + along * 0.5 + across]
        })
        .collect();
    check_scene("thin triangles", soup(&tris), 100_000);
}

#[test]
fn structures_agree_on_a_dense_cluster_in_a_sparse_shell() {
    let mut rng = Rng(4);
    let mut tris: Vec<[Vec3; 3]> = (0..2000)
        .map(|_| {
            let c = rng.vec3(-0.01, 0.01);
            random_triangle(&mut rng, c, 0.002)
        })
        .collect();
    for _ in 0..500 {
        let c = rng.direction() * 100.0;
        tris.push(random_triangle(&mut rng, c, 5.0));
    }
    let mut p = soup(&tris);
    // Rays aimed at the whole bounds would mostly miss the cluster; add spheres near it.
    for _ in 0..200 {
        p.add_sphere(Sphere::new(rng.vec3(-0.02, 0.02), 0.001)).unwrap();
    }
    check_scene("cluster in a shell", p, 100_000);
}

#[test]
fn structures_agree_on_the_bunny_and_the_teapot() {
    for name in ["bunny.obj", "teapot.obj"] {
        let (v, f) = read_obj(name);
        let mut p = PrimitiveSet::default();
        p.add_mesh(&v, &f).unwrap();
        check_scene(name, p, 100_000);
    }
}

/// `positions` rotated about an oblique axis, scaled by `scale` and moved by `offset`, in
/// `f64` and rounded once to `f32` (as a scene's transform would place them).
fn transformed(positions: &[Vec3], scale: f64, offset: [f64; 3]) -> Vec<Vec3> {
    let rotation = glam::DQuat::from_axis_angle(glam::DVec3::new(1.0, 2.0, -0.5).normalize(), 0.7);
    positions
        .iter()
        .map(|p| (rotation * (scale * p.as_dvec3()) + glam::DVec3::from(offset)).as_vec3())
        .collect()
}

#[test]
fn structures_agree_on_transformed_meshes() {
    // Rotated, scaled by 37 and moved from 10³ to 10⁶ away from the origin, where rounding
    // to f32 leaves few bits for the mesh's detail.
    for (name, offset) in [
        ("bunny.obj", [1e3, -2e3, 5e2]),
        ("teapot.obj", [4.1e4, 1.3e4, -2.2e4]),
        ("bunny.obj", [-3e5, 7.5e4, 1e6]),
        ("teapot.obj", [1e6, 1e6, -1e6]),
    ] {
        let (v, f) = read_obj(name);
        let mut p = PrimitiveSet::default();
        p.add_mesh(&transformed(&v, 37.0, offset), &f).unwrap();
        check_scene(&format!("{name} at {offset:?}"), p, 40_000);
    }
}
