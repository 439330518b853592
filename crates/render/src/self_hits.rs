//! Self-intersection probes: secondary rays leaving sampled surface points along the
//! directions the integrator spawns (reflected, refracted, toward a light), from origins
//! offset as the integrator offsets them (`whitted_geom::spawn_ray`, Wächter & Binder 2019),
//! must never meet the surface they left again (as pbrt-v4's `Triangle, Reintersect`
//! and `Sphere, Reintersect` tests in `src/pbrt/shapes_test.cpp` check one primitive at a
//! time; here through whole structures).

use crate::optics::{reflect, refract};
use rayon::prelude::*;
use whitted_accel::audit::SplitMix;
use whitted_accel::{Accel, Primitive, PrimitiveSet};
use whitted_geom::triangle::is_degenerate;
use whitted_geom::{Vec3, spawn_ray, spawn_ray_to};

/// How many secondary rays of each kind met the primitive they left.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SelfHits {
    /// Surface points sampled (three secondary rays each, two under total internal
    /// reflection).
    pub points: u64,
    /// Secondary rays traced.
    pub rays: u64,
    /// Mirror rays that hit their own primitive.
    pub reflected: u64,
    /// Refracted rays that hit their own triangle, or their own sphere closer than half
    /// the chord they must travel through it.
    pub refracted: u64,
    /// Rays toward a point in front of the surface that hit their own primitive.
    pub shadow: u64,
}

impl SelfHits {
    /// Every self-intersection.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.reflected + self.refracted + self.shadow
    }
}

/// Hemisphere directions from the audit's SplitMix64 streams, one per sample.
trait Hemisphere {
    fn hemisphere(&mut self, n: Vec3, min_cos: f32) -> Vec3;
}

impl Hemisphere for SplitMix {
    /// A unit vector in the hemisphere about `n`, at least `min_cos` from the plane.
    fn hemisphere(&mut self, n: Vec3, min_cos: f32) -> Vec3 {
        loop {
            let v = self.direction();
            let v = if v.dot(n) < 0.0 { -v } else { v };
            if v.dot(n) >= min_cos {
                return v;
            }
        }
    }
}

/// A surface point of primitive `id`: the point, its unit geometric normal, and the
/// primitive's size (a triangle's longest edge, a sphere's radius). `None` for a triangle
/// of zero area in `f32`, which has no normal to offset along.
fn surface_point(prims: &PrimitiveSet, id: u32, rng: &mut SplitMix) -> Option<(Vec3, Vec3, f32)> {
    match prims.primitive(id) {
        Primitive::Triangle([a, b, c]) => {
            if is_degenerate(a, b, c) {
                return None;
            }
            let (u, v) = (rng.f32(), rng.f32());
            let (u, v) = if u + v > 1.0 { (1.0 - u, 1.0 - v) } else { (u, v) };
            let p = whitted_geom::triangle::barycentric_point(a, b, c, u, v);
            let size = a.distance(b).max(b.distance(c)).max(c.distance(a));
            Some((p, (b - a).cross(c - a).normalize(), size))
        }
        Primitive::Sphere(s) => {
            let n = rng.direction();
            Some((s.center + n * s.radius, n, s.radius))
        }
    }
}

/// Traces `points` samples, each a random point on a random finite primitive of `prims`
/// lit from a random direction in front of it (at least `min_cos` from grazing), and
/// counts the secondary rays that meet the primitive they left.
#[must_use]
pub fn count_self_hits(
    accel: &dyn Accel,
    prims: &PrimitiveSet,
    points: u64,
    min_cos: f32,
    seed: u64,
) -> SelfHits {
    if prims.is_empty() {
        return SelfHits::default();
    }
    (0..points)
        .into_par_iter()
        .map(|i| {
            let mut rng = SplitMix(seed ^ i.wrapping_mul(0xD1B5_4A32_D192_ED03));
            let id = (rng.f32() as f64 * prims.len() as f64) as u32 % prims.len() as u32;
            let mut out = SelfHits::default();
            let Some((p, n, size)) = surface_point(prims, id, &mut rng).filter(|_| prims.is_finite(id))
            else {
                return out;
            };
            let is_sphere = id as usize >= prims.triangle_count();
            out.points = 1;
            let d = -rng.hemisphere(n, min_cos);
            let own = |ray: &whitted_geom::Ray, closer_than: f32| {
                accel.closest_hit(ray).is_some_and(|h| h.prim == id && h.t * ray.dir.length() < closer_than)
            };
            out.rays += 2;
            out.reflected += u64::from(own(&spawn_ray(p, n, reflect(d, n)), f32::INFINITY));
            let light = p + size * (1.0 + 100.0 * rng.f32()) * rng.hemisphere(n, min_cos);
            out.shadow += u64::from(own(&spawn_ray_to(p, n, light), f32::INFINITY));
            if let Some(t) = refract(d, n, 1.0 / 1.5) {
                out.rays += 1;
                // Into a sphere, the ray must cross it: a chord of 2R·cos θₜ.
                let limit = if is_sphere { size * (-t.normalize().dot(n)) } else { f32::INFINITY };
                out.refracted += u64::from(own(&spawn_ray(p, n, t), limit));
            }
            out
        })
        .reduce(SelfHits::default, |a, b| SelfHits {
            points: a.points + b.points,
            rays: a.rays + b.rays,
            reflected: a.reflected + b.reflected,
            refracted: a.refracted + b.refracted,
            shadow: a.shadow + b.shadow,
        })
}
