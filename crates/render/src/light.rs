//! Lights: point, directional, spot, and area lights (rectangles, spheres and any set of
//! triangles) sampled with several shadow rays for soft shadows.

use crate::emitter::TriangleEmitter;
use crate::environment::Environment;
use crate::error::SceneError;
use crate::sampling::{Strata, uniform_cone};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;
use std::sync::Arc;
use whitted_geom::{Ray, Sphere};

/// A light source. Intensities are in radiometric units: a point light of intensity I
/// delivers irradiance I·cos θ / d² at distance d.
#[derive(Clone, Debug, PartialEq)]
pub enum Light {
    /// Emits `intensity` equally in all directions from `position`.
    Point {
        /// Where it is.
        position: Vec3,
        /// Radiant intensity per colour channel.
        intensity: Vec3,
    },
    /// Parallel light arriving from infinitely far away, like the sun.
    Directional {
        /// The unit direction the light travels in.
        direction: Vec3,
        /// Irradiance on a surface facing the light.
        irradiance: Vec3,
    },
    /// A point light restricted to a cone, with a smooth falloff at its edge.
    Spot {
        /// Where it is.
        position: Vec3,
        /// The unit direction of the cone's axis.
        direction: Vec3,
        /// Intensity on the axis.
        intensity: Vec3,
        /// cos of the cone's half-angle: no light outside it.
        cos_cone: f32,
        /// cos of the half-angle where the falloff starts: full intensity inside it.
        cos_falloff_start: f32,
    },
    /// A parallelogram `corner + s·edge_u + t·edge_v`, s, t ∈ [0, 1], emitting `radiance`
    /// from the side edge_u × edge_v points to.
    Rect {
        /// One corner.
        corner: Vec3,
        /// The first edge from the corner.
        edge_u: Vec3,
        /// The second edge from the corner.
        edge_v: Vec3,
        /// Emitted radiance.
        radiance: Vec3,
        /// Shadow rays per shading point.
        samples: u32,
    },
    /// A sphere emitting `radiance` outward from its whole surface.
    Sphere {
        /// The emitting sphere.
        sphere: Sphere,
        /// Emitted radiance.
        radiance: Vec3,
        /// Shadow rays per shading point.
        samples: u32,
    },
    /// Any set of triangles emitting from their front faces (or both sides), sampled
    /// uniformly in area (see [`TriangleEmitter`]).
    Triangles {
        /// The emitting triangles, shared by the light's clones.
        emitter: Arc<TriangleEmitter>,
        /// Shadow rays per shading point.
        samples: u32,
    },
    /// Radiance from infinitely far away in every direction (pbrt-v4's `infinite`
    /// light), importance-sampled; rays that leave the scene see it.
    Environment {
        /// The radiance and its sampling tables, shared by the light's clones.
        map: Arc<Environment>,
        /// Shadow rays per shading point.
        samples: u32,
    },
}

/// One sampled connection from a shading point to a light.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LightSample {
    /// The unit direction from the shading point toward the light.
    pub wi: Vec3,
    /// The point on the light the shadow ray ends at, or `None` for a light at infinity.
    pub target: Option<Vec3>,
    /// Incident radiance divided by the sample's density: multiplied by the BRDF and
    /// cos θ at the receiver, it is this sample's estimate of reflected radiance.
    pub weight: Vec3,
}

impl LightSample {
    /// This sample for a receiver with unit shading and geometric normals `ns` and `ng`,
    /// with its cosine n_s·ω_i: `None` where the light is below either normal (a light
    /// below the geometric surface is blocked by the surface itself).
    #[inline]
    #[must_use]
    pub fn facing(self, ns: Vec3, ng: Vec3) -> Option<LambertSample> {
        let cos = ns.dot(self.wi);
        if cos <= 0.0 || ng.dot(self.wi) <= 0.0 {
            return None;
        }
        Some(LambertSample { toward: self.wi, target: self.target, weight: self.weight, cos })
    }
}

/// One sampled connection from a shading point to a light, for a receiver that reflects
/// the same in every direction (a Lambertian one): what it needs is the irradiance the
/// sample brings, `weight · cos` (a [`LightSample`]'s weight times the cosine at the
/// receiver), not the unit direction ([`PreparedLight::sample_lambert`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LambertSample {
    /// The direction toward the light: for a light with a `target`, not necessarily unit.
    pub toward: Vec3,
    /// The point on the light the shadow ray ends at, or `None` for a light at infinity.
    pub target: Option<Vec3>,
    /// With `cos`, the sample's irradiance estimate `weight · cos`.
    pub weight: Vec3,
    /// The cosine at the receiver (1 where `weight` already holds it).
    pub cos: f32,
}

/// The smooth falloff of a spot light between the inner and outer cones (pbrt-v4 §12.2.1:
/// a smoothstep in cos θ).
fn smoothstep(x: f32, a: f32, b: f32) -> f32 {
    if a == b {
        return if x < a { 0.0 } else { 1.0 };
    }
    let t = ((x - a) / (b - a)).clamp(0.0, 1.0);
    t * t * (3.0 - 2.0 * t)
}

/// The most shadow rays an area light may take per shading point.
pub const MAX_LIGHT_SAMPLES: u32 = 4096;
const SAMPLES_RANGE: &str = "area light samples must be between 1 and 4096, got";

fn check(what: &str, ok: bool, detail: impl std::fmt::Display) -> Result<(), SceneError> {
    if ok { Ok(()) } else { Err(SceneError::Light(format!("{what} {detail}"))) }
}

fn is_colour(c: Vec3) -> bool {
    c.is_finite() && c.min_element() >= 0.0
}

impl Light {
    /// Checks that positions are finite, directions non-zero, colours non-negative, and
    /// sizes and sample counts positive.
    ///
    /// # Errors
    /// The first bad value.
    pub fn validate(&self) -> Result<(), SceneError> {
        match self {
            Self::Point { position, intensity } => {
                check("point light position must be finite, got", position.is_finite(), position)?;
                check(
                    "point light intensity must be finite and non-negative, got",
                    is_colour(*intensity),
                    intensity,
                )
            }
            Self::Directional { direction, irradiance } => {
                check("directional light direction must be unit, got", direction.is_normalized(), direction)?;
                check(
                    "directional light irradiance must be non-negative, got",
                    is_colour(*irradiance),
                    irradiance,
                )
            }
            Self::Spot { position, direction, intensity, cos_cone, cos_falloff_start } => {
                check("spot light position must be finite, got", position.is_finite(), position)?;
                check("spot light direction must be unit, got", direction.is_normalized(), direction)?;
                check("spot light intensity must be non-negative, got", is_colour(*intensity), intensity)?;
                check(
                    "spot light angles must satisfy 0 ≤ falloff start ≤ cone ≤ 180°, got cos values",
                    cos_cone.is_finite() && cos_falloff_start.is_finite() && cos_falloff_start >= cos_cone,
                    format!("{cos_falloff_start}, {cos_cone}"),
                )
            }
            Self::Rect { corner, edge_u, edge_v, radiance, samples } => {
                check("rect light corner must be finite, got", corner.is_finite(), corner)?;
                let n = edge_u.cross(*edge_v);
                check(
                    "rect light edges must be finite and span an area, got",
                    n.is_finite() && n != Vec3::ZERO,
                    format!("{edge_u}, {edge_v}"),
                )?;
                check("rect light radiance must be non-negative, got", is_colour(*radiance), radiance)?;
                check(SAMPLES_RANGE, (1..=MAX_LIGHT_SAMPLES).contains(samples), samples)
            }
            Self::Sphere { sphere, radiance, samples } => {
                check(
                    "sphere light must have a finite centre and positive radius, got",
                    sphere.is_valid(),
                    sphere.radius,
                )?;
                check("sphere light radiance must be non-negative, got", is_colour(*radiance), radiance)?;
                check(SAMPLES_RANGE, (1..=MAX_LIGHT_SAMPLES).contains(samples), samples)
            }
            // The emitter checked its triangles and radiance when it was made.
            Self::Triangles { samples, .. } | Self::Environment { samples, .. } => {
                check(SAMPLES_RANGE, (1..=MAX_LIGHT_SAMPLES).contains(samples), samples)
            }
        }
    }

    /// Sets an area light's shadow-ray count (point, directional and spot lights have one
    /// sample and keep it); `Light::validate` checks the count as it checks a scene's.
    pub fn set_sample_count(&mut self, n: u32) {
        if let Self::Rect { samples, .. }
        | Self::Sphere { samples, .. }
        | Self::Triangles { samples, .. }
        | Self::Environment { samples, .. } = self
        {
            *samples = n;
        }
    }

    /// Whether the light has an area (and takes stratified samples of it).
    #[must_use]
    pub fn is_area(&self) -> bool {
        matches!(
            self,
            Self::Rect { .. } | Self::Sphere { .. } | Self::Triangles { .. } | Self::Environment { .. }
        )
    }

    /// The shadow rays per shading point: the area lights' sample count, 1 for the others.
    #[must_use]
    pub fn sample_count(&self) -> u32 {
        match self {
            Self::Rect { samples, .. }
            | Self::Sphere { samples, .. }
            | Self::Triangles { samples, .. }
            | Self::Environment { samples, .. } => *samples,
            _ => 1,
        }
    }

    /// Samples the light as seen from `p`, with `u` ∈ [0, 1)² (ignored by delta lights).
    /// `None` when the light sends nothing toward `p`.
    #[must_use]
    pub fn sample(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        match *self {
            Self::Point { position, intensity } => {
                let to = position - p;
                let d2 = to.length_squared();
                let wi = to.try_normalize()?;
                Some(LightSample { wi, target: Some(position), weight: intensity / d2 })
            }
            Self::Directional { direction, irradiance } => {
                Some(LightSample { wi: -direction, target: None, weight: irradiance })
            }
            Self::Spot { position, direction, intensity, cos_cone, cos_falloff_start } => {
                let to = position - p;
                let d2 = to.length_squared();
                let wi = to.try_normalize()?;
                let falloff = smoothstep((-wi).dot(direction), cos_cone, cos_falloff_start);
                (falloff > 0.0).then(|| LightSample {
                    wi,
                    target: Some(position),
                    weight: intensity * falloff / d2,
                })
            }
            Self::Rect { corner, edge_u, edge_v, radiance, .. } => {
                RectFrame::new(corner, edge_u, edge_v, radiance).sample(p, u)
            }
            Self::Sphere { sphere, radiance, .. } => sample_sphere_light(&sphere, radiance, p, u),
            Self::Triangles { ref emitter, .. } => emitter.sample(p, u),
            Self::Environment { ref map, .. } => {
                map.sample(u).map(|(wi, weight)| LightSample { wi, target: None, weight })
            }
        }
    }
}

/// A rectangle light's parts, with its unit normal (the side it emits to) and area.
#[derive(Clone, Copy, Debug, PartialEq)]
struct RectFrame {
    corner: Vec3,
    edge_u: Vec3,
    edge_v: Vec3,
    normal: Vec3,
    area: f32,
    radiance: Vec3,
}

impl RectFrame {
    /// The rectangle `corner + s·edge_u + t·edge_v` emitting `radiance`.
    fn new(corner: Vec3, edge_u: Vec3, edge_v: Vec3, radiance: Vec3) -> Self {
        let n_area = edge_u.cross(edge_v);
        let area = n_area.length();
        Self { corner, edge_u, edge_v, normal: n_area / area, area, radiance }
    }

    /// The point of the rectangle at `u` ∈ [0, 1)².
    #[inline(always)]
    fn point(&self, u: Vec2) -> Vec3 {
        self.corner + u.x * self.edge_u + u.y * self.edge_v
    }

    /// A point of the rectangle, uniform in area: density 1/A, converted to solid angle
    /// by cos θ_l / d² (pbrt-v4 §6.1, area sampling converted to solid angle).
    #[inline]
    fn sample(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        let y = self.point(u);
        let to = y - p;
        let d2 = to.length_squared();
        let wi = to.try_normalize()?;
        let cos_l = -wi.dot(self.normal);
        (cos_l > 0.0).then(|| LightSample {
            wi,
            target: Some(y),
            weight: self.radiance * (cos_l * self.area / d2),
        })
    }

    /// [`RectFrame::sample`] for a Lambertian receiver at `p` with shading normal `ns` and
    /// geometric normal `ng`, without normalising the direction: for w = y − p, the cosines
    /// at the receiver and at the light are n_s·w / |w| and −n_l·w / |w|, so the
    /// irradiance L·A·cos θ·cos θ_l / d² is L·A·(n_s·w)(−n_l·w) / |w|⁴ (pbrt-v4 §6.1's area
    /// density converted to solid angle, as in `sample`), and the three sign tests need
    /// no division at all. No square root: the normalisation that `sample` makes was a
    /// square root and a division on the way from each hit to its shadow ray.
    #[inline(always)]
    fn sample_lambert(&self, [p, ns, ng]: [Vec3; 3], u: Vec2) -> Option<LambertSample> {
        let y = self.point(u);
        let w = y - p;
        let (cos_s, cos_g, cos_l) = (ns.dot(w), ng.dot(w), -self.normal.dot(w));
        // Each cosine's sign is its unnormalised product's; NaN fails them all.
        if !(cos_s > 0.0 && cos_g > 0.0 && cos_l > 0.0) {
            return None;
        }
        // 1/|w|² once, applied to each cosine's product, so |w|⁴ is never formed (it
        // would overflow for |w| beyond about 10¹⁹).
        let r = 1.0 / w.length_squared();
        let weight = self.radiance * (self.area * (cos_l * r) * (cos_s * r));
        Some(LambertSample { toward: w, target: Some(y), weight, cos: 1.0 })
    }
}

/// A light with what its sampling needs computed once, when the scene is built: for a
/// rectangle its unit normal and area, a cross product, a square root and a division that
/// [`Light::sample`] would repeat for every shadow ray (−2 % of the time of the pbrt
/// Cornell box at 512², 16 spp and its 16 light samples, three alternating runs). It
/// samples exactly as the light does.
#[derive(Clone, Debug, PartialEq)]
pub struct PreparedLight {
    light: Light,
    /// A rectangle's parts, normal and area.
    rect: Option<RectFrame>,
    /// The strata of the light's shadow rays, made once rather than per shading point (a
    /// square root, a rounding that is a library call without SSE4.1, and a division).
    strata: Strata,
}

impl PreparedLight {
    /// `light`, prepared.
    #[must_use]
    pub fn new(light: Light) -> Self {
        let rect = match light {
            Light::Rect { corner, edge_u, edge_v, radiance, .. } => {
                Some(RectFrame::new(corner, edge_u, edge_v, radiance))
            }
            _ => None,
        };
        Self { strata: Strata::new(light.sample_count()), light, rect }
    }

    /// The strata of the light's samples.
    #[inline]
    #[must_use]
    pub fn strata(&self) -> &Strata {
        &self.strata
    }

    /// The light.
    #[must_use]
    pub fn light(&self) -> &Light {
        &self.light
    }

    /// [`Light::sample`], with the rectangle's frame computed once.
    #[inline]
    #[must_use]
    pub fn sample(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        match &self.rect {
            Some(rect) => rect.sample(p, u),
            None => self.light.sample(p, u),
        }
    }

    /// The sample [`PreparedLight::sample`] takes for `u`, for a Lambertian receiver at
    /// `p` with shading normal `ns` and geometric normal `ng` (both unit, on the side the
    /// light is sampled from): `None` where that sample is `None` or the light is below
    /// either normal (cos ≤ 0: a light below the geometric surface is blocked by the
    /// surface itself). The irradiance of a rectangle or a set of emitting triangles is
    /// computed without a unit direction (`RectFrame::sample_lambert`,
    /// [`TriangleEmitter::sample_lambert`]: equal to `weight · cos` up to rounding); every
    /// other light returns its sample's weight and cosine as they are.
    ///
    /// The rectangle's sample is made inline, the others' out of line: as one function
    /// the compiler kept it out of line, and its 44-byte answer came back through memory
    /// (5 % of a Cornell box render's perf samples in that function).
    #[inline(always)]
    #[must_use]
    pub fn sample_lambert(&self, p: Vec3, ns: Vec3, ng: Vec3, u: Vec2) -> Option<LambertSample> {
        match &self.rect {
            Some(rect) => rect.sample_lambert([p, ns, ng], u),
            None => self.sample_lambert_other(p, ns, ng, u),
        }
    }

    /// [`PreparedLight::sample_lambert`] for every light but a rectangle.
    #[inline(never)]
    fn sample_lambert_other(&self, p: Vec3, ns: Vec3, ng: Vec3, u: Vec2) -> Option<LambertSample> {
        if let Light::Triangles { ref emitter, .. } = self.light {
            return emitter.sample_lambert(p, ns, ng, u);
        }
        self.light.sample(p, u)?.facing(ns, ng)
    }
}

/// Samples the cone of directions from `p` that the sphere subtends, uniformly in solid
/// angle (pbrt-v4 §6.2.4, "Sampling Spheres"): cos θmax = √(1 − R²/d²), density
/// 1/(2π(1 − cos θmax)). 1 − cos θmax is computed as sin²θmax/(1 + cos θmax), which keeps
/// its digits for distant, small spheres.
fn sample_sphere_light(sphere: &Sphere, radiance: Vec3, p: Vec3, u: Vec2) -> Option<LightSample> {
    let to_centre = sphere.center - p;
    let d2 = to_centre.length_squared();
    let r2 = sphere.radius * sphere.radius;
    if d2 <= r2 {
        // Inside the emitter: it surrounds the point, light from every direction.
        return None;
    }
    let axis = to_centre / d2.sqrt();
    let sin2_max = r2 / d2;
    let cos_max = (1.0 - sin2_max).max(0.0).sqrt();
    let one_minus_cos = sin2_max / (1.0 + cos_max);
    let wi = uniform_cone(axis, cos_max, u);
    // Where the sampled direction meets the sphere; for a grazing sample that rounding
    // pushed just outside, fall back to the closest point of the ray to the centre.
    let ray = Ray::new(p, wi);
    let t = sphere.intersect(&ray, f32::INFINITY).map_or_else(|| to_centre.dot(wi), |h| h.t);
    let target = sphere.surface_point(&ray, t).0;
    let pdf = 1.0 / (2.0 * PI * one_minus_cos);
    Some(LightSample { wi, target: Some(target), weight: radiance / pdf })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MaterialId;
    use crate::mesh::Mesh;
    use crate::sampling::Rng;

    /// A small rectangle light facing down from a ceiling at y = 1.98.
    fn ceiling_rect() -> Light {
        Light::Rect {
            corner: Vec3::new(-0.24, 1.98, -0.22),
            edge_u: Vec3::new(0.47, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 0.38),
            radiance: Vec3::new(17.0, 12.0, 4.0),
            samples: 16,
        }
    }

    /// A sphere light of radius 0.5 at y = 1.
    fn sphere_light() -> Light {
        Light::Sphere { sphere: Sphere::new(Vec3::Y, 0.5), radiance: Vec3::ONE, samples: 4 }
    }

    #[test]
    fn a_prepared_light_samples_as_the_light_does() {
        let (rect, sphere) = (ceiling_rect(), sphere_light());
        let mut rng = Rng::new(3, 5);
        for light in [rect, sphere] {
            let prepared = PreparedLight::new(light.clone());
            for _ in 0..1000 {
                let p = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() * 0.5, rng.next_f32() - 0.5);
                let u = rng.next_vec2();
                assert_eq!(prepared.sample(p, u), light.sample(p, u));
            }
        }
    }

    /// A Lambertian receiver's sample is the light's own sample with its cosine: the same
    /// decision (up to a sign that rounding could flip on a grazing light), the same
    /// target, and for a rectangle an irradiance within rounding of weight · cos.
    #[test]
    fn a_lambert_sample_is_the_light_sample_times_its_cosine() {
        let (rect, sphere) = (ceiling_rect(), sphere_light());
        let point = Light::Point { position: Vec3::new(0.3, 1.5, -0.2), intensity: Vec3::splat(3.0) };
        // Two triangles facing down and one, tilted, lit on both sides.
        let mesh = |two_sided| {
            let mut m = Mesh::quad(
                Vec3::new(-0.3, 1.9, -0.2),
                Vec3::new(0.6, 0.0, 0.0),
                Vec3::new(0.0, 0.0, 0.5),
                MaterialId(0),
            );
            m.positions.push(Vec3::new(0.4, 1.2, 0.3));
            m.uvs.clear();
            m.normals.clear();
            m.indices.push([0, 1, m.positions.len() as u32 - 1]);
            let emitter = TriangleEmitter::from_mesh(&m, Vec3::new(4.0, 3.0, 2.0), two_sided).unwrap();
            Light::Triangles { emitter: Arc::new(emitter), samples: 1 }
        };
        let mesh_area = {
            let [a, b, c] = [Vec3::new(-0.3, 1.9, -0.2), Vec3::new(0.3, 1.9, -0.2), Vec3::new(0.4, 1.2, 0.3)];
            0.3 + 0.5 * (b - a).cross(c - a).length()
        };
        let mut rng = Rng::new(11, 2);
        let unit = |rng: &mut Rng| {
            Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 0.5, rng.next_f32() - 0.5).normalize_or(Vec3::Y)
        };
        for (which, light) in [rect, mesh(false), mesh(true), sphere, point].into_iter().enumerate() {
            // The rectangle and the triangles compute their irradiance without a unit
            // direction; the others return their samples as they are.
            let unnormalised = which < 3;
            let prepared = PreparedLight::new(light);
            let (mut lit, mut tested) = (0, 0);
            for k in 0..20_000 {
                // Far below the light and far off to the side too, where |w|⁴ is large.
                let scale = [1.0, 1e3, 1e-3][k % 3];
                let p = Vec3::new(rng.next_f32() - 0.5, rng.next_f32() - 1.0, rng.next_f32() - 0.5) * scale;
                let ns = unit(&mut rng);
                let ng = (ns + 0.3 * unit(&mut rng)).normalize();
                let u = rng.next_vec2();
                let want = prepared.sample(p, u).and_then(|s| {
                    let cos = ns.dot(s.wi);
                    (cos > 0.0 && ng.dot(s.wi) > 0.0).then_some((s, cos))
                });
                let got = prepared.sample_lambert(p, ns, ng, u);
                match (got, want) {
                    (Some(g), Some((w, cos))) => {
                        lit += 1;
                        assert_eq!(g.target, w.target);
                        assert!(g.toward.normalize().abs_diff_eq(w.wi, 1e-5), "{g:?} {w:?}");
                        // Both cosines come from dot products that cancel at grazing angles,
                        // so the rounding allowed grows as the smaller cosine shrinks.
                        let cos_l = match which {
                            0 => -prepared.rect.unwrap().normal.dot(w.wi),
                            // weight = L·A·cos θ_l / d²
                            1 | 2 => {
                                w.weight.x * (w.target.unwrap() - p).length_squared() / (4.0 * mesh_area)
                            }
                            _ => 1.0,
                        };
                        let tolerance = 1e-6 + 4e-7 / cos.min(cos_l);
                        let (a, b) = (g.weight * g.cos, w.weight * cos);
                        assert!(
                            (a - b).abs().max_element() <= tolerance * b.max_element(),
                            "{a} against {b}"
                        );
                        if !unnormalised {
                            assert_eq!((g.weight, g.cos, g.toward), (w.weight, cos, w.wi));
                        }
                    }
                    (None, None) => {}
                    (g, w) => {
                        // Only a grazing sample may decide differently.
                        let (s, _) = w.unwrap_or_else(|| (prepared.sample(p, u).unwrap(), 0.0));
                        let grazing = ns.dot(s.wi).abs().min(ng.dot(s.wi).abs()) < 1e-6;
                        assert!(grazing, "{g:?} against {w:?}");
                    }
                }
                tested += 1;
            }
            assert!(lit > tested / 10, "{lit} of {tested} samples lit");
        }
    }

    #[test]
    fn point_light_falls_off_with_the_square_of_distance() {
        let l = Light::Point { position: Vec3::new(0.0, 2.0, 0.0), intensity: Vec3::splat(8.0) };
        let s = l.sample(Vec3::ZERO, Vec2::ZERO).unwrap();
        assert_eq!(s.weight, Vec3::splat(2.0));
        assert_eq!(s.wi, Vec3::Y);
    }

    #[test]
    fn spot_light_is_dark_outside_its_cone() {
        let l = Light::Spot {
            position: Vec3::new(0.0, 1.0, 0.0),
            direction: Vec3::NEG_Y,
            intensity: Vec3::ONE,
            cos_cone: 30f32.to_radians().cos(),
            cos_falloff_start: 20f32.to_radians().cos(),
        };
        l.validate().unwrap();
        assert_eq!(l.sample(Vec3::ZERO, Vec2::ZERO).unwrap().weight, Vec3::ONE);
        assert!(l.sample(Vec3::new(5.0, 0.0, 0.0), Vec2::ZERO).is_none());
    }

    /// Monte Carlo estimates of the irradiance at a point below an area light agree with
    /// the closed forms.
    #[test]
    fn area_light_estimates_converge_to_closed_forms() {
        let mut rng = Rng::new(7, 1);
        let n = 200_000;
        let p = Vec3::ZERO;
        let normal = Vec3::Y;
        let estimate = |l: &Light, rng: &mut Rng| -> f32 {
            (0..n)
                .filter_map(|_| l.sample(p, rng.next_vec2()))
                .map(|s| s.weight.x * s.wi.dot(normal).max(0.0))
                .sum::<f32>()
                / n as f32
        };
        // A sphere of radius R at height h: E = π·L·(R/h)² (pbrt-v4 §4.4.1).
        let sphere = Light::Sphere {
            sphere: Sphere::new(Vec3::new(0.0, 4.0, 0.0), 1.0),
            radiance: Vec3::ONE,
            samples: 1,
        };
        let e = estimate(&sphere, &mut rng);
        let exact = PI / 16.0;
        assert!((e - exact).abs() < exact * 0.01, "{e} vs {exact}");
        // A tiny square at height h facing down approaches a point source: E ≈ L·A/h².
        let rect = Light::Rect {
            corner: Vec3::new(-0.01, 2.0, -0.01),
            edge_u: Vec3::new(0.02, 0.0, 0.0),
            edge_v: Vec3::new(0.0, 0.0, 0.02),
            radiance: Vec3::ONE,
            samples: 1,
        };
        let e = estimate(&rect, &mut rng);
        let exact = 0.02 * 0.02 / 4.0;
        assert!((e - exact).abs() < exact * 0.01, "{e} vs {exact}");
        // Facing away: one-sided emission sends nothing down.
        let away = Light::Rect {
            corner: Vec3::new(-0.01, 2.0, -0.01),
            edge_u: Vec3::new(0.0, 0.0, 0.02),
            edge_v: Vec3::new(0.02, 0.0, 0.0),
            radiance: Vec3::ONE,
            samples: 1,
        };
        assert_eq!(estimate(&away, &mut rng), 0.0);
    }

    #[test]
    fn bad_lights_are_refused() {
        assert!(Light::Point { position: Vec3::NAN, intensity: Vec3::ONE }.validate().is_err());
        assert!(Light::Directional { direction: Vec3::ZERO, irradiance: Vec3::ONE }.validate().is_err());
        let flat = Light::Rect {
            corner: Vec3::ZERO,
            edge_u: Vec3::X,
            edge_v: Vec3::X,
            radiance: Vec3::ONE,
            samples: 4,
        };
        assert!(flat.validate().is_err());
        let none = Light::Sphere { sphere: Sphere::new(Vec3::ZERO, 1.0), radiance: Vec3::ONE, samples: 0 };
        assert!(none.validate().is_err());
    }
}
