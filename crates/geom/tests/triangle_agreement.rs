//! Möller–Trumbore and the watertight test agree on a million seeded random rays, except
//! for rays that pass within a hair of an edge, where the two may round differently, and
//! rays that graze the triangle's plane, where both are ill-conditioned.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

use whitted_geom::triangle::{moller_trumbore, watertight};
use whitted_geom::{Ray, Vec3};

/// SplitMix64 (Steele et al. 2014): a tiny seeded generator for tests.
struct Rng(u64);

impl Rng {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn f32(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.f32()
    }
    fn vec3(&mut self, lo: f32, hi: f32) -> Vec3 {
        Vec3::new(self.range(lo, hi), self.range(lo, hi), self.range(lo, hi))
    }
}

/// The smallest barycentric coordinate of the point where the ray meets the triangle's
/// plane, in f64: how close the ray passes to an edge (negative outside).
fn edge_distance(ray: &Ray, p: [Vec3; 3]) -> f64 {
    let [p0, p1, p2] = p.map(|v| v.as_dvec3());
    let (o, d) = (ray.origin.as_dvec3(), ray.dir.as_dvec3());
    let e1 = p1 - p0;
    let e2 = p2 - p0;
    let s = d.cross(e2);
    let det = e1.dot(s);
    if det.abs() < 1e-30 {
        return 0.0;
    }
    let t = o - p0;
    let u = t.dot(s) / det;
    let v = d.dot(t.cross(e1)) / det;
    u.min(v).min(1.0 - u - v)
}

#[test]
fn moller_trumbore_and_watertight_agree_away_from_edges() {
    let mut rng = Rng(0x5EED_0001);
    let n = 1_000_000;
    let (mut hits, mut near_edge, mut compared) = (0u32, 0u32, 0u32);
    for i in 0..n {
        let p = [rng.vec3(-1.0, 1.0), rng.vec3(-1.0, 1.0), rng.vec3(-1.0, 1.0)];
        // Aim at a point near the triangle (inside or just outside), from a random origin.
        let (a, b) = (rng.range(-0.2, 1.2), rng.range(-0.2, 1.2));
        let target = p[0] + a * (p[1] - p[0]) + b * (p[2] - p[0]) * (1.0 - a).max(0.0);
        let origin = rng.vec3(-4.0, 4.0);
        // One ray in eight has a zero direction component (tinybvh's differential test).
        let mut dir = target - origin;
        if i % 8 == 0 {
            dir[i / 8 % 3] = 0.0;
        }
        let ray = Ray::new(origin, dir);
        let mt = moller_trumbore(&ray, p[0], p[1], p[2], f32::INFINITY);
        let wt = watertight(&ray, p[0], p[1], p[2], f32::INFINITY);
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        let cos = n.dot(dir).abs() / (n.length() * dir.length());
        if edge_distance(&ray, p).abs() < 1e-4 || cos.is_nan() || cos < 1e-3 {
            near_edge += 1;
            continue;
        }
        compared += 1;
        match (mt, wt) {
            (Some(m), Some(w)) => {
                hits += 1;
                // Both are accurate to a few ulps, amplified by grazing incidence (1/cos) and
                // by thin triangles (|e₁||e₂| / |e₁ × e₂|).
                let (e1, e2) = (p[1] - p[0], p[2] - p[0]);
                let thinness = e1.length() * e2.length() / e1.cross(e2).length();
                let tol = 2e-6 * thinness / cos;
                let scale = 1.0 + ray.origin.length() + m.t * dir.length();
                assert!(
                    (m.t - w.t).abs() * dir.length() < tol * scale,
                    "ray {i}: t {} vs {} (tol {tol})",
                    m.t,
                    w.t
                );
                let du = (m.u - w.u).abs().max((m.v - w.v).abs());
                assert!(du < tol * scale, "ray {i}: {m:?} vs {w:?} (tol {tol})");
            }
            (None, None) => {}
            (m, w) => panic!("ray {i} ({ray:?}, {p:?}): Möller–Trumbore {m:?}, watertight {w:?}"),
        }
    }
    // The comparison is meaningful: most rays are compared and a good share hit.
    assert!(compared > 990_000, "{compared} compared, {near_edge} near an edge or grazing");
    assert!(hits > 300_000, "{hits} hits");
}
