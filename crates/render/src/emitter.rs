//! An emitting set of triangles: the area light of any mesh (pbrt's `AreaLightSource`
//! on triangle meshes, PLY meshes, disks and bilinear patches).
//!
//! A point is sampled uniformly in area over the whole set, in two steps: a triangle is
//! chosen from the discrete distribution of the triangles' areas (inverting the
//! cumulative sum with a binary search, pbrt-v4 §2.3.1 "Discrete Case"),
//! then a point uniformly in it (Turk 1990, "Generating Random Points in Triangles",
//! *Graphics Gems*; pbrt-v3 §13.6.5 `UniformSampleTriangle`). Triangle i is chosen with
//! probability A_i / A and its point has density 1 / A_i, so every point of the set has
//! density 1 / A, converted to solid angle by cos θ_l / d² (dω = cos θ_l dA / d²: pbrt-v3
//! §5.5.3, pbrt-v4 §4.2.3, integrals over area).

use crate::error::SceneError;
use crate::light::{LambertSample, LightSample};
use crate::mesh::Mesh;
use crate::sampling::uniform_triangle;
use glam::{Vec2, Vec3};

/// The triangles of an emitting mesh, in world space, with what sampling them by area
/// needs: each one's emitting normal and the cumulative distribution of their areas.
#[derive(Clone, Debug, PartialEq)]
pub struct TriangleEmitter {
    triangles: Vec<[Vec3; 3]>,
    /// The unit normal on each triangle's emitting side (zero for a degenerate triangle,
    /// which is never chosen).
    normals: Vec<Vec3>,
    /// cdf[i] = (A_0 + … + A_{i−1}) / A, with cdf[0] = 0 and cdf[n] = 1.
    cdf: Vec<f32>,
    area: f32,
    radiance: Vec3,
    two_sided: bool,
}

impl TriangleEmitter {
    /// The triangles of `mesh` (already in world space) emitting `radiance` from their
    /// front faces, or from both sides if `two_sided`. The front is the side the shading
    /// normals are on when the mesh has them, else the winding's (pbrt-v4 §6.5.3), as for
    /// the surface the camera sees (`Scene::interaction`).
    ///
    /// # Errors
    /// No triangle of positive area, a vertex that is not finite, an index out of range,
    /// or a radiance that is negative or not finite.
    pub fn from_mesh(mesh: &Mesh, radiance: Vec3, two_sided: bool) -> Result<Self, SceneError> {
        mesh.validate()?;
        if !(radiance.is_finite() && radiance.min_element() >= 0.0) {
            return Err(SceneError::Light(format!(
                "emitting mesh radiance must be finite and non-negative, got {radiance}"
            )));
        }
        let n = mesh.indices.len();
        let (mut triangles, mut normals, mut cdf) =
            (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n + 1));
        // The running sum in f64, so that a million small triangles keep their share.
        let mut sum = 0.0f64;
        let mut sums = Vec::with_capacity(n + 1);
        sums.push(0.0);
        for t in &mesh.indices {
            let [a, b, c] = t.map(|i| mesh.positions[i as usize]);
            if !(a.is_finite() && b.is_finite() && c.is_finite()) {
                return Err(SceneError::Light("emitting mesh has a vertex that is not finite".into()));
            }
            let cross = (b - a).cross(c - a);
            let twice_area = cross.length();
            let mut normal = if twice_area > 0.0 { cross / twice_area } else { Vec3::ZERO };
            if !mesh.normals.is_empty() {
                let ns: Vec3 = t.iter().map(|&i| mesh.normals[i as usize]).sum();
                if ns.dot(normal) < 0.0 {
                    normal = -normal;
                }
            }
            triangles.push([a, b, c]);
            normals.push(normal);
            sum += 0.5 * f64::from(twice_area);
            sums.push(sum);
        }
        if !(sum > 0.0 && sum.is_finite()) {
            return Err(SceneError::Light(format!(
                "emitting mesh must have a positive, finite area, got {sum}"
            )));
        }
        cdf.extend(sums.iter().map(|&s| (s / sum) as f32));
        cdf[n] = 1.0;
        Ok(Self { triangles, normals, cdf, area: sum as f32, radiance, two_sided })
    }

    /// The emitted radiance.
    #[must_use]
    pub fn radiance(&self) -> Vec3 {
        self.radiance
    }

    /// Whether both sides emit.
    #[must_use]
    pub fn two_sided(&self) -> bool {
        self.two_sided
    }

    /// The total area.
    #[must_use]
    pub fn area(&self) -> f32 {
        self.area
    }

    /// The number of triangles.
    #[must_use]
    pub fn len(&self) -> usize {
        self.triangles.len()
    }

    /// Whether there are no triangles (never, for an emitter built by `from_mesh`).
    #[must_use]
    pub fn is_empty(&self) -> bool {
        self.triangles.is_empty()
    }

    /// The area-weighted centroid.
    #[must_use]
    pub fn centroid(&self) -> Vec3 {
        let mut c = Vec3::ZERO;
        for (i, t) in self.triangles.iter().enumerate() {
            c += (self.cdf[i + 1] - self.cdf[i]) * (t[0] + t[1] + t[2]) / 3.0;
        }
        c
    }

    /// The triangle that `u` ∈ [0, 1) falls in under the area distribution, and `u`
    /// rescaled to [0, 1) within that triangle's share, so a stratified `u` stays
    /// stratified (pbrt-v4 §2.3.1: `SampleDiscrete` returns the remapped sample the same way).
    fn pick(&self, u: f32) -> (usize, f32) {
        let n = self.triangles.len();
        // The triangles whose share ends at or before u are skipped: a zero-area one has
        // an empty share and is never chosen.
        let i = self.cdf[1..].partition_point(|&c| c <= u).min(n - 1);
        let (lo, hi) = (self.cdf[i], self.cdf[i + 1]);
        let rest = if hi > lo { (u - lo) / (hi - lo) } else { 0.0 };
        (i, rest.clamp(0.0, 1.0 - f32::EPSILON / 2.0))
    }

    /// The triangle and the point of it that `u` ∈ [0, 1)² picks, uniform in area over
    /// the set.
    #[inline]
    fn point(&self, u: Vec2) -> (usize, Vec3) {
        let (i, ux) = self.pick(u.x);
        let [a, b, c] = self.triangles[i];
        let (b0, b1) = uniform_triangle(Vec2::new(ux, u.y));
        (i, b0 * a + b1 * b + (1.0 - b0 - b1) * c)
    }

    /// The cosine at triangle `i` of the direction `toward` it from a receiver, on its
    /// emitting side (either side for a two-sided emitter); `toward`'s length scales it.
    #[inline]
    fn cos_emitted(&self, i: usize, toward: Vec3) -> f32 {
        let cos = -toward.dot(self.normals[i]);
        if self.two_sided { cos.abs() } else { cos }
    }

    /// A point of the set uniform in area, as seen from `p`, with `u` ∈ [0, 1)². `None`
    /// when the point's emitting side faces away from `p`.
    #[must_use]
    pub fn sample(&self, p: Vec3, u: Vec2) -> Option<LightSample> {
        let (i, y) = self.point(u);
        let to = y - p;
        let d2 = to.length_squared();
        let wi = to.try_normalize()?;
        let cos_l = self.cos_emitted(i, wi);
        (cos_l > 0.0).then(|| LightSample {
            wi,
            target: Some(y),
            weight: self.radiance * (cos_l * self.area / d2),
        })
    }

    /// The point [`TriangleEmitter::sample`] takes for `u`, for a Lambertian receiver at
    /// `p` with unit shading and geometric normals `ns` and `ng`, without normalising the
    /// direction (as a rectangle light's `sample_lambert`): for w = y − p, the irradiance
    /// L·A·cos θ·cos θ_l / d² is L·A·(n_s·w)(∓n_l·w) / |w|⁴. `None` where that sample is
    /// `None` or the point is below either normal.
    #[must_use]
    pub fn sample_lambert(&self, p: Vec3, ns: Vec3, ng: Vec3, u: Vec2) -> Option<LambertSample> {
        let (i, y) = self.point(u);
        let w = y - p;
        let (cos_s, cos_g, cos_l) = (ns.dot(w), ng.dot(w), self.cos_emitted(i, w));
        // Each cosine's sign is its unnormalised product's; NaN fails them all.
        if !(cos_s > 0.0 && cos_g > 0.0 && cos_l > 0.0) {
            return None;
        }
        // 1/|w|² once, applied to each product, so |w|⁴ is never formed.
        let r = 1.0 / w.length_squared();
        let weight = self.radiance * (self.area * (cos_l * r) * (cos_s * r));
        Some(LambertSample { toward: w, target: Some(y), weight, cos: 1.0 })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::MaterialId;
    use crate::sampling::Rng;
    use std::f32::consts::PI;

    /// A square of side 2·half at y = height, its front (x × z = −y) facing down.
    fn quad_facing_down(height: f32, half: f32) -> Mesh {
        Mesh::quad(
            Vec3::new(-half, height, -half),
            Vec3::new(2.0 * half, 0.0, 0.0),
            Vec3::new(0.0, 0.0, 2.0 * half),
            MaterialId(0),
        )
    }

    /// The Monte Carlo irradiance at the origin, facing +y.
    fn irradiance(e: &TriangleEmitter, n: u32, seed: u64) -> f32 {
        let mut rng = Rng::new(seed, 9);
        (0..n)
            .filter_map(|_| e.sample(Vec3::ZERO, rng.next_vec2()))
            .map(|s| s.weight.x * s.wi.y.max(0.0))
            .sum::<f32>()
            / n as f32
    }

    #[test]
    fn points_are_uniform_in_area_over_unequal_triangles() {
        // A big triangle (area 8) and a small one (area 0.5), disjoint in x.
        let mesh = Mesh {
            positions: vec![
                Vec3::ZERO,
                Vec3::new(4.0, 0.0, 0.0),
                Vec3::new(0.0, 0.0, -4.0),
                Vec3::new(10.0, 0.0, 0.0),
                Vec3::new(11.0, 0.0, 0.0),
                Vec3::new(10.0, 0.0, -1.0),
            ],
            indices: vec![[0, 1, 2], [3, 4, 5]],
            materials: vec![MaterialId(0)],
            ..Mesh::default()
        };
        let e = TriangleEmitter::from_mesh(&mesh, Vec3::ONE, false).unwrap();
        assert_eq!(e.area(), 8.5);
        let mut rng = Rng::new(1, 2);
        let n = 100_000;
        let mut small = 0;
        for _ in 0..n {
            let s = e.sample(Vec3::new(5.0, 3.0, -1.0), rng.next_vec2()).unwrap();
            let y = s.target.unwrap();
            assert!(y.y.abs() < 1e-6);
            if y.x >= 10.0 {
                small += 1;
                assert!(y.x <= 11.0 && y.z <= 0.0 && (y.x - 10.0) - y.z <= 1.0 + 1e-5);
            } else {
                assert!(y.x >= 0.0 && y.z <= 0.0 && y.x - y.z <= 4.0 + 1e-5);
            }
        }
        let share = small as f32 / n as f32;
        assert!((share - 0.5 / 8.5).abs() < 0.003, "{share}");
    }

    #[test]
    fn a_small_emitter_approaches_a_point_source() {
        // E ≈ L·A/h² for a small square facing the receiver (the area form of the solid angle,
        // pbrt-v3 §5.5.3).
        let e = TriangleEmitter::from_mesh(&quad_facing_down(2.0, 0.01), Vec3::ONE, false).unwrap();
        let exact = 0.02 * 0.02 / 4.0;
        let est = irradiance(&e, 100_000, 3);
        assert!((est - exact).abs() < exact * 0.01, "{est} vs {exact}");
    }

    #[test]
    fn a_large_square_matches_the_closed_form() {
        // A square of side 2a at height h, centred above the receiver:
        // E = L · 4 · (a/√(a²+h²)) · atan(a/√(a²+h²)) (π times the configuration factor
        // from a plane element to a parallel rectangle at one of its corners, Howell,
        // "A Catalog of Radiation Heat Transfer Configuration Factors", summed over the
        // four quadrants).
        let (a, h) = (1.0f32, 1.0f32);
        let e = TriangleEmitter::from_mesh(&quad_facing_down(h, a), Vec3::ONE, false).unwrap();
        let s = (a * a + h * h).sqrt();
        let exact = 4.0 * (a / s) * (a / s).atan();
        let est = irradiance(&e, 400_000, 5);
        assert!((est - exact).abs() < exact * 0.01, "{est} vs {exact} (π·F = {})", exact / PI);
    }

    #[test]
    fn one_sided_emitters_send_nothing_behind_them_and_two_sided_ones_do() {
        let mut up = quad_facing_down(2.0, 0.5);
        for t in &mut up.indices {
            t.swap(1, 2);
        }
        let one = TriangleEmitter::from_mesh(&up, Vec3::ONE, false).unwrap();
        assert_eq!(irradiance(&one, 1000, 1), 0.0);
        let two = TriangleEmitter::from_mesh(&up, Vec3::ONE, true).unwrap();
        let down = TriangleEmitter::from_mesh(&quad_facing_down(2.0, 0.5), Vec3::ONE, false).unwrap();
        // The same irradiance (to the noise: the reversed winding places the samples
        // differently).
        let (a, b) = (irradiance(&two, 20_000, 1), irradiance(&down, 20_000, 1));
        assert!(a > 0.0 && (a - b).abs() < 0.01 * b, "{a} vs {b}");
        // Vertex normals decide the front: pointing down, they make `up` emit downward.
        up.normals = vec![Vec3::NEG_Y; 4];
        let by_normals = TriangleEmitter::from_mesh(&up, Vec3::ONE, false).unwrap();
        assert!(irradiance(&by_normals, 1000, 1) > 0.0);
    }

    #[test]
    fn zero_area_triangles_are_never_chosen() {
        let mut m = quad_facing_down(1.0, 1.0);
        m.positions.push(Vec3::new(5.0, 5.0, 5.0));
        m.uvs.clear();
        m.indices.insert(0, [4, 4, 4]);
        m.indices.push([4, 4, 4]);
        let e = TriangleEmitter::from_mesh(&m, Vec3::ONE, false).unwrap();
        for u in [0.0, 0.25, 0.5, 1.0 - f32::EPSILON] {
            let s = e.sample(Vec3::ZERO, Vec2::new(u, 0.5)).unwrap();
            assert!((s.target.unwrap().y - 1.0).abs() < 1e-6);
        }
    }

    #[test]
    fn bad_emitters_are_refused() {
        let flat = Mesh {
            positions: vec![Vec3::ZERO, Vec3::X, Vec3::X],
            indices: vec![[0, 1, 2]],
            materials: vec![MaterialId(0)],
            ..Mesh::default()
        };
        assert!(TriangleEmitter::from_mesh(&flat, Vec3::ONE, false).is_err());
        let empty = Mesh { materials: vec![MaterialId(0)], ..Mesh::default() };
        assert!(TriangleEmitter::from_mesh(&empty, Vec3::ONE, false).is_err());
        let mut nan = quad_facing_down(1.0, 1.0);
        nan.positions[0].x = f32::NAN;
        assert!(TriangleEmitter::from_mesh(&nan, Vec3::ONE, false).is_err());
        let q = quad_facing_down(1.0, 1.0);
        assert!(TriangleEmitter::from_mesh(&q, Vec3::new(-1.0, 0.0, 0.0), false).is_err());
        let mut out = q.clone();
        out.indices[0][0] = 9;
        assert!(TriangleEmitter::from_mesh(&out, Vec3::ONE, false).is_err());
    }
}
