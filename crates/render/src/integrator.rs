//! The Whitted integrator (Whitted 1980, "An Improved Illumination Model for Shaded
//! Display", CACM 23(6), eq. 1): at each hit, the local Phong term for every light that a
//! shadow ray finds unblocked, plus k_r times the radiance along the mirror direction, plus
//! k_t times the radiance along the refracted direction, recursively up to a depth limit.

use crate::material::Material;
use crate::metal_rough::Lobes;
use crate::optics::{fresnel_dielectric, reflect, refract};
use crate::sampling::Rng;
use crate::scene::{Scene, SurfaceInteraction};
use glam::{Vec3, Vec3A};
use std::f32::consts::PI;
use std::ops::AddAssign;
use whitted_accel::{Accel, Hit, TraversalCounters};
use whitted_geom::{Ray, SpawnPoint, spawn_ray, spawn_ray_to};

/// The most cut-out holes a ray passes through before it is taken as lost (camera and
/// secondary rays: hit nothing) or blocked (shadow rays); whitted's bound on the work.
const MAX_HOLES: u32 = 256;

/// How the integrator asks its ray queries: plainly, or counting the traversal work. The
/// integrator is generic over this, so the plain path has no counting code in it at all.
pub trait Queries {
    /// The closest hit of `ray`.
    fn closest_hit(&mut self, accel: &dyn Accel, ray: &Ray) -> Option<Hit>;
    /// Whether anything blocks `ray`.
    fn occluded(&mut self, accel: &dyn Accel, ray: &Ray) -> bool;
}

/// Queries that count nothing.
#[derive(Clone, Copy, Debug, Default)]
pub struct PlainQueries;

impl Queries for PlainQueries {
    #[inline(always)]
    fn closest_hit(&mut self, accel: &dyn Accel, ray: &Ray) -> Option<Hit> {
        accel.closest_hit(ray)
    }
    #[inline(always)]
    fn occluded(&mut self, accel: &dyn Accel, ray: &Ray) -> bool {
        accel.occluded(ray)
    }
}

/// Queries that add their traversal work (nodes or cells visited, primitives tested) to
/// the counters: the measure of the cost heatmaps.
#[derive(Clone, Copy, Debug, Default)]
pub struct CountedQueries(pub TraversalCounters);

impl Queries for CountedQueries {
    #[inline(always)]
    fn closest_hit(&mut self, accel: &dyn Accel, ray: &Ray) -> Option<Hit> {
        accel.closest_hit_counted(ray, &mut self.0)
    }
    #[inline(always)]
    fn occluded(&mut self, accel: &dyn Accel, ray: &Ray) -> bool {
        accel.occluded_counted(ray, &mut self.0)
    }
}

/// Rays traced, by kind.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct RayCounts {
    /// Camera rays.
    pub camera: u64,
    /// Shadow rays (any-hit queries).
    pub shadow: u64,
    /// Mirror reflection rays.
    pub reflection: u64,
    /// Refraction rays.
    pub refraction: u64,
}

impl RayCounts {
    /// All rays.
    #[must_use]
    pub fn total(&self) -> u64 {
        self.camera + self.shadow + self.reflection + self.refraction
    }
}

impl AddAssign for RayCounts {
    fn add_assign(&mut self, o: Self) {
        self.camera += o.camera;
        self.shadow += o.shadow;
        self.reflection += o.reflection;
        self.refraction += o.refraction;
    }
}

/// Whitted's recursive ray tracer over one scene and one acceleration structure.
pub struct Whitted<'a> {
    scene: &'a Scene,
    accel: &'a dyn Accel,
}

impl<'a> Whitted<'a> {
    /// The integrator for `scene`, answering ray queries with `accel` (which must have
    /// been built over `scene.primitives()`).
    #[must_use]
    pub fn new(scene: &'a Scene, accel: &'a dyn Accel) -> Self {
        Self { scene, accel }
    }

    /// The radiance arriving along the camera ray `ray`.
    pub fn radiance(&self, ray: &Ray, rng: &mut Rng, counts: &mut RayCounts) -> Vec3 {
        self.radiance_with(ray, rng, counts, &mut PlainQueries)
    }

    /// [`Whitted::radiance`], asking every ray query through `q`.
    pub fn radiance_with<Q: Queries>(
        &self,
        ray: &Ray,
        rng: &mut Rng,
        counts: &mut RayCounts,
        q: &mut Q,
    ) -> Vec3 {
        counts.camera += 1;
        self.trace(ray, 0, Vec3::ONE, &mut Path { rng, counts, q })
    }

    fn trace<Q: Queries>(&self, ray: &Ray, depth: u32, throughput: Vec3, path: &mut Path<'_, Q>) -> Vec3 {
        let settings = &self.scene.settings;
        // The two paths join on the hit and the ray alone, and the surface data is made
        // after the join, once: joined with the cut-out path's result in memory, the
        // surface data was written field by field and copied 16 bytes at a time, a
        // store-forwarding stall (the copy's first wide load: 3–4 % of a Cornell box
        // render's perf samples in the ninth session, 5.6 % again in the thirteenth, when
        // the ray was copied the same way; a cut-out scene makes the surface data of its
        // last hit twice).
        let past_holes;
        let (hit, ray) = if self.scene.has_cutouts() {
            let Some((h, r)) = self.closest_past_holes(ray, path) else {
                return self.scene.background(ray.dir);
            };
            past_holes = r;
            (h, &past_holes)
        } else {
            let Some(h) = path.q.closest_hit(self.accel, ray) else {
                return self.scene.background(ray.dir);
            };
            (h, ray)
        };
        let si = self.scene.interaction(ray, &hit);
        // A mix is one of its materials at each point (without mixes, `si`'s own).
        // The arguments by value: `&si` here cost 54 instructions per Cornell box camera
        // sample in this untaken branch (callgrind), by value 4.
        let material = if self.scene.has_mixes() {
            self.scene.shading_material(si.material, si.uv, si.p, [hit.u, hit.v], hit.prim)
        } else {
            si.material
        };
        let mat = self.scene.material(material);
        // The front face is the side the geometric normal points to: the sign of
        // dir·n_g, which normalising the direction changes only by rounding at grazing
        // incidence. The unit direction is made only where shading needs it (highlights,
        // mirrors, refraction), not for every diffuse hit (a square root and a division).
        let front = ray.dir.dot(si.ng) < 0.0;
        // A bump or normal map tilts the shading normal (only shading: shadow rays leave
        // along the geometric normal); a roughness texture sets the exponent here.
        let ns = if mat.tilts_normal() { self.scene.shading_normal(mat, hit, si) } else { si.ns };
        let exponent = mat.roughness.as_ref().map_or(mat.exponent, |r| r.exponent(si.uv, si.p));
        // Both normals turned toward the viewer.
        let (ng, ns) = if front { (si.ng, ns) } else { (-si.ng, -ns) };
        let sp = ShadingPoint { si, mat, dir: ray.dir, front, ng, ns, exponent };

        let mut l = Vec3::ZERO;
        if front || mat.emission_two_sided {
            l += match &mat.emission_map {
                Some(map) => map.evaluate(si.uv, si.uv1, si.p),
                None => mat.emission,
            };
        }
        // The vertex colour (1 without) multiplies the diffuse texture (glTF's base colour).
        let lobes = Lobes::of(mat, mat.diffuse.evaluate(si.uv, si.p) * si.colour);
        l += settings.ambient * mat.ambient * lobes.ambient;
        if lobes.kd != Vec3::ZERO || lobes.ks != Vec3::ZERO {
            l += self.direct_light(&sp, &lobes, path);
        }

        if depth < settings.max_depth && (mat.dielectric.is_some() || lobes.can_mirror()) {
            l += self.secondary(&sp, &lobes, depth, throughput, path);
        }

        // Beer–Lambert: a ray leaving through a back face travelled inside the medium.
        if let Some(diel) = &mat.dielectric
            && !front
            && diel.absorption != Vec3::ZERO
        {
            let distance = hit.t * ray.dir.length();
            l *= (-diel.absorption * distance).exp();
        }
        l
    }

    /// The closest hit of `ray` that is not in a cut-out's hole and the ray that found
    /// it: past a hole, the ray goes on from the hole (at most
    /// `MAX_HOLES` times; then it is lost, as if it hit nothing). Only for scenes with
    /// cut-outs (out of line: the others never call it).
    #[inline(never)]
    fn closest_past_holes<Q: Queries>(&self, ray: &Ray, path: &mut Path<'_, Q>) -> Option<(Hit, Ray)> {
        let mut ray = *ray;
        for _ in 0..=MAX_HOLES {
            let hit = path.q.closest_hit(self.accel, &ray)?;
            let si = self.scene.interaction(&ray, &hit);
            match &self.scene.material(si.material).alpha_mask {
                Some(mask) if mask.is_hole(si.uv, si.p) => {
                    // Leave from the far side of the surface, along the same direction.
                    ray = spawn_ray(si.p, si.ng, ray.dir.normalize());
                }
                _ => return Some((hit, ray)),
            }
        }
        None
    }

    /// Whether anything but a cut-out's hole blocks the shadow ray `shadow` (toward
    /// `target`, or along its direction to infinity). Without cut-outs in the scene, the
    /// any-hit query; with them, closest hits stepped through holes (at most `MAX_HOLES`;
    /// then the light counts as blocked).
    #[inline(always)]
    fn occluded<Q: Queries>(&self, shadow: &Ray, target: Option<Vec3>, path: &mut Path<'_, Q>) -> bool {
        if !self.scene.has_cutouts() {
            return path.q.occluded(self.accel, shadow);
        }
        let mut ray = *shadow;
        for _ in 0..=MAX_HOLES {
            let Some(hit) = path.q.closest_hit(self.accel, &ray) else { return false };
            let si = self.scene.interaction(&ray, &hit);
            match &self.scene.material(si.material).alpha_mask {
                Some(mask) if mask.is_hole(si.uv, si.p) => {
                    ray = match target {
                        Some(y) => spawn_ray_to(si.p, si.ng, y),
                        None => spawn_ray(si.p, si.ng, ray.dir.normalize()),
                    };
                }
                _ => return true,
            }
        }
        true
    }

    /// Σ over lights and their samples of the Phong term times unoccluded incident
    /// radiance: (k_d/π + k_s·(n+2)/(2π)·max(0, r·ω_o)ⁿ)·L_i·cos θ, with r the mirror of
    /// ω_i about the shading normal (Phong 1975, "Illumination for Computer Generated
    /// Pictures", CACM 18(6); normalised by (n+2)/(2π) as in Lafortune & Willems 1994,
    /// "Using the Modified Phong Reflectance Model for Physically Based Rendering").
    /// The highlight's colour is k_s, or Schlick's Fresnel of it for glTF's model (`Lobes`).
    #[inline(always)]
    fn direct_light<Q: Queries>(&self, sp: &ShadingPoint<'_>, lobes: &Lobes, path: &mut Path<'_, Q>) -> Vec3 {
        let ShadingPoint { si, ng, ns, exponent, .. } = *sp;
        let diffuse = div_lanes(lobes.kd, PI);
        // The highlight's ω_o and normalisation only for a lobe that has one (a square
        // root and two divisions per diffuse hit otherwise).
        let (wo, spec_norm) = if lobes.ks != Vec3::ZERO {
            (-sp.dir.normalize(), (exponent + 2.0) / (2.0 * PI))
        } else {
            (Vec3::ZERO, 0.0)
        };
        let mut l = Vec3::ZERO;
        // Every shadow ray leaves the same point: its offset origin is computed once.
        let origin = SpawnPoint::new(si.p, ng);
        for prepared in self.scene.prepared_lights() {
            let light = prepared.light();
            let n = light.sample_count();
            let strata = prepared.strata();
            let mut sum = Vec3::ZERO;
            for stratum in strata.walk().take(n as usize) {
                let u = if light.is_area() {
                    strata.cell_at(stratum, path.rng.next_vec2())
                } else {
                    Default::default()
                };
                // Without a highlight the surface needs only the sample's irradiance,
                // which rectangle and triangle lights give without a unit direction.
                let s = if lobes.ks == Vec3::ZERO {
                    prepared.sample_lambert(si.p, ns, ng, u)
                } else {
                    prepared.sample(si.p, u).and_then(|s| s.facing(ns, ng))
                };
                let Some(s) = s else { continue };
                let shadow = match s.target {
                    Some(y) => origin.ray_to(y),
                    None => origin.ray(s.toward),
                };
                path.counts.shadow += 1;
                if self.occluded(&shadow, s.target, path) {
                    continue;
                }
                let mut f = diffuse;
                if lobes.ks != Vec3::ZERO {
                    // Here `toward` is the sample's unit direction.
                    let r = reflect(-s.toward, ns);
                    f += lobes.highlight(s.toward, wo) * (spec_norm * r.dot(wo).max(0.0).powf(exponent));
                }
                sum += f * s.weight * s.cos;
            }
            // One sample (every delta light, and area lights at `--light-samples 1`): the
            // mean is the sample itself, without a division on the path's critical chain.
            l += if n == 1 { sum } else { div_lanes(sum, n as f32) };
        }
        l
    }

    /// k_r·L(reflected) + k_t·L(refracted). For a dielectric, k_r is the exact Fresnel
    /// reflectance and k_t = (1 − k_r)·tint; past the critical angle all is reflected.
    #[inline(always)]
    fn secondary<Q: Queries>(
        &self,
        sp: &ShadingPoint<'_>,
        lobes: &Lobes,
        depth: u32,
        throughput: Vec3,
        path: &mut Path<'_, Q>,
    ) -> Vec3 {
        let ShadingPoint { si, mat, dir, front, ng, ns, .. } = *sp;
        let d = dir.normalize();
        let min_throughput = self.scene.settings.min_throughput;
        let worth = |k: Vec3| (throughput * k).max_element() >= min_throughput && k.max_element() > 0.0;
        let cos_i = ns.dot(-d).clamp(0.0, 1.0);
        let mut l = Vec3::ZERO;

        let (kr, refracted) = match &mat.dielectric {
            Some(diel) => {
                let (eta_i, eta_t) = if front { (1.0, diel.ior) } else { (diel.ior, 1.0) };
                // Refract about the shading normal unless that sends the ray back out of
                // the geometric surface; then about the geometric normal.
                let t = refract(d, ns, eta_i / eta_t)
                    .filter(|t| t.dot(ng) < 0.0)
                    .or_else(|| refract(d, ng, eta_i / eta_t));
                match t {
                    Some(t) => {
                        let f = fresnel_dielectric(cos_i, eta_i, eta_t);
                        (Vec3::splat(f), Some((t, (1.0 - f) * diel.transmit)))
                    }
                    None => (Vec3::ONE, None),
                }
            }
            None => (lobes.mirror(cos_i), None),
        };

        if worth(kr) {
            let mut r = reflect(d, ns);
            if r.dot(ng) <= 0.0 {
                r = reflect(d, ng);
            }
            path.counts.reflection += 1;
            l += kr * self.trace(&spawn_ray(si.p, ng, r), depth + 1, throughput * kr, path);
        }
        if let Some((t, kt)) = refracted
            && worth(kt)
        {
            path.counts.refraction += 1;
            l += kt * self.trace(&spawn_ray(si.p, ng, t.normalize()), depth + 1, throughput * kt, path);
        }
        l
    }
}

/// `v / s` as one 4-lane division: each lane is the IEEE quotient that `Vec3`'s division
/// gives, which is three scalar divisions (a shading point's k_d/π and a light's mean of
/// several samples; the divider is the scalar path's bottleneck).
#[inline(always)]
fn div_lanes(v: Vec3, s: f32) -> Vec3 {
    Vec3::from(Vec3A::from(v) / Vec3A::splat(s))
}

/// What one camera path carries down the recursion: its random stream, its ray counts and
/// the way it asks ray queries.
struct Path<'p, Q> {
    rng: &'p mut Rng,
    counts: &'p mut RayCounts,
    q: &'p mut Q,
}

/// A shading point: the hit's surface data and material, the ray's direction (as the ray
/// has it: not necessarily unit), whether
/// the ray meets the front face, both normals turned toward the viewer (the shading
/// normal tilted where the material has a bump or normal map), and the highlight's exponent there.
#[derive(Clone, Copy)]
struct ShadingPoint<'s> {
    si: SurfaceInteraction,
    mat: &'s Material,
    dir: Vec3,
    front: bool,
    ng: Vec3,
    ns: Vec3,
    exponent: f32,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_four_lane_quotient_is_the_scalar_quotient_to_the_bit() {
        let mut rng = Rng::new(3, 9);
        let specials = [0.0, -0.0, 1.0, PI, 16.0, 3.0, f32::MIN_POSITIVE, 1e-42, 3e38, f32::INFINITY];
        for i in 0..20_000 {
            let mut r = || f32::from_bits(rng.next_u32());
            let v = Vec3::new(r(), r(), r());
            let s = if i < specials.len() { specials[i] } else { r() };
            let (got, want) = (div_lanes(v, s), v / s);
            for (g, w) in got.to_array().into_iter().zip(want.to_array()) {
                assert!(
                    g.to_bits() == w.to_bits() || (g.is_nan() && w.is_nan()),
                    "{v} / {s}: {got} for {want}"
                );
            }
        }
    }
}
