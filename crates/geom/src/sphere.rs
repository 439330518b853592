//! Ray–sphere intersection in a numerically stable form.

#![allow(
    clippy::neg_cmp_op_on_partial_ord,
    reason = "negated comparisons are how these kernels make NaN a miss"
)]

use crate::ray::Ray;
use glam::Vec3;

/// A sphere |p − center| = radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sphere {
    /// The centre c.
    pub center: Vec3,
    /// The radius R (positive for a valid sphere).
    pub radius: f32,
}

/// The nearest root of a ray–sphere intersection.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SphereHit {
    /// The ray parameter of the hit.
    pub t: f32,
}

impl Sphere {
    /// The sphere of `radius` about `center`.
    #[inline]
    #[must_use]
    pub const fn new(center: Vec3, radius: f32) -> Self {
        Self { center, radius }
    }

    /// Whether the centre and radius are finite and the radius is positive.
    #[inline]
    #[must_use]
    pub fn is_valid(&self) -> bool {
        self.center.is_finite() && self.radius.is_finite() && self.radius > 0.0
    }

    /// The box around the sphere.
    #[inline]
    #[must_use]
    pub fn bounds(&self) -> crate::Aabb {
        crate::Aabb::new(self.center - Vec3::splat(self.radius), self.center + Vec3::splat(self.radius))
    }

    /// The smallest root t of |o + t·d − c|² = R² with t in [ray.t_min, t_max], if any.
    ///
    /// With f = o − c, the quadratic is a·t² + 2β·t + γ = 0 with a = d·d, β = f·d and
    /// γ = f·f − R². Its quarter discriminant β² − aγ is evaluated as
    /// a·(R² − |f − (β/a)·d|²), which has no catastrophic cancellation for far or
    /// grazing rays (Hearn & Baker, *Computer Graphics*, 2004; Haines, Günther &
    /// Akenine-Möller, *Ray Tracing Gems*, 2019, ch. 7, eq. 10), and the roots come
    /// from q = −(β + sign(β)·√(β² − aγ)) as t₀ = γ/q and t₁ = q/a (Press et al.,
    /// *Numerical Recipes*, §5.6), so neither root subtracts nearly equal numbers.
    #[inline]
    #[must_use]
    pub fn intersect(&self, ray: &Ray, t_max: f32) -> Option<SphereHit> {
        let f = ray.origin - self.center;
        let a = ray.dir.length_squared();
        let beta = f.dot(ray.dir);
        let r2 = self.radius * self.radius;
        let l = f - (beta / a) * ray.dir;
        let quarter_disc = r2 - l.length_squared();
        // Written so that NaN (a NaN ray, a zero direction) is a miss.
        if !(quarter_disc >= 0.0) {
            return None;
        }
        let gamma = f.length_squared() - r2;
        let q = -(beta + (a * quarter_disc).sqrt().copysign(beta));
        let (mut t0, mut t1) = (gamma / q, q / a);
        if t0 > t1 {
            std::mem::swap(&mut t0, &mut t1);
        }
        // q = 0 only for a tangent ray whose tangent point is the origin: both roots are 0.
        if q == 0.0 {
            t0 = 0.0;
        }
        if t0 >= ray.t_min && t0 <= t_max {
            Some(SphereHit { t: t0 })
        } else if t1 >= ray.t_min && t1 <= t_max {
            Some(SphereHit { t: t1 })
        } else {
            None
        }
    }

    /// The hit point of a ray at parameter `t`, projected back onto the surface, and the
    /// outward unit normal there.
    ///
    /// o + t·d carries the rounding of t; re-projecting onto the sphere removes it, which
    /// is what makes the robust ray offset valid (pbrt-v4, §6.8.5, "Refining the
    /// intersection point").
    #[inline]
    #[must_use]
    pub fn surface_point(&self, ray: &Ray, t: f32) -> (Vec3, Vec3) {
        let rel = ray.at(t) - self.center;
        let len = rel.length();
        let n = if len > 0.0 { rel / len } else { Vec3::Y };
        (self.center + n * self.radius, n)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit() -> Sphere {
        Sphere::new(Vec3::ZERO, 1.0)
    }

    #[test]
    fn head_on_hit_is_at_the_near_surface() {
        let r = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z);
        assert_eq!(unit().intersect(&r, f32::INFINITY).unwrap().t, 4.0);
    }

    #[test]
    fn unnormalised_direction_measures_t_in_its_own_units() {
        let r = Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::new(0.0, 0.0, 2.0));
        assert_eq!(unit().intersect(&r, f32::INFINITY).unwrap().t, 2.0);
    }

    #[test]
    fn origin_inside_hits_the_far_surface() {
        let r = Ray::new(Vec3::new(0.0, 0.0, 0.25), Vec3::Z);
        assert_eq!(unit().intersect(&r, f32::INFINITY).unwrap().t, 0.75);
        let r = Ray::new(Vec3::ZERO, Vec3::new(0.6, 0.8, 0.0));
        let t = unit().intersect(&r, f32::INFINITY).unwrap().t;
        assert!((t - 1.0).abs() < 1e-6);
    }

    #[test]
    fn sphere_behind_the_ray_misses() {
        let r = Ray::new(Vec3::new(0.0, 0.0, 5.0), Vec3::Z);
        assert!(unit().intersect(&r, f32::INFINITY).is_none());
    }

    #[test]
    fn tangent_ray_touches_once() {
        let r = Ray::new(Vec3::new(1.0, 0.0, -5.0), Vec3::Z);
        let t = unit().intersect(&r, f32::INFINITY).unwrap().t;
        assert!((t - 5.0).abs() < 1e-3, "{t}");
        let r = Ray::new(Vec3::new(1.0001, 0.0, -5.0), Vec3::Z);
        assert!(unit().intersect(&r, f32::INFINITY).is_none());
    }

    #[test]
    fn t_interval_limits_the_roots() {
        let r = Ray::with_interval(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, 0.0, 3.9);
        assert!(unit().intersect(&r, r.t_max).is_none());
        let r = Ray::with_interval(Vec3::new(0.0, 0.0, -5.0), Vec3::Z, 4.5, 10.0);
        assert_eq!(unit().intersect(&r, r.t_max).unwrap().t, 6.0);
    }

    #[test]
    fn far_small_sphere_is_hit_accurately() {
        // A naive b² − 4ac loses every digit here; the stable form keeps them.
        let s = Sphere::new(Vec3::new(0.0, 0.0, 1e5), 1.0);
        let r = Ray::new(Vec3::new(0.5, 0.0, 0.0), Vec3::Z);
        let t = s.intersect(&r, f32::INFINITY).unwrap().t;
        let expected = 1e5 - (1.0f64 - 0.25).sqrt();
        assert!((t as f64 - expected).abs() < 0.02, "{t} vs {expected}");
        let miss = Ray::new(Vec3::new(1.01, 0.0, 0.0), Vec3::Z);
        assert!(s.intersect(&miss, f32::INFINITY).is_none());
    }

    #[test]
    fn nan_and_zero_rays_miss() {
        let s = unit();
        assert!(s.intersect(&Ray::new(Vec3::NAN, Vec3::Z), f32::INFINITY).is_none());
        assert!(s.intersect(&Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::ZERO), f32::INFINITY).is_none());
        let nan_radius = Sphere::new(Vec3::ZERO, f32::NAN);
        assert!(nan_radius.intersect(&Ray::new(Vec3::new(0.0, 0.0, -5.0), Vec3::Z), f32::INFINITY).is_none());
        assert!(!nan_radius.is_valid());
    }

    #[test]
    fn surface_point_lies_on_the_sphere() {
        let s = Sphere::new(Vec3::new(3.0, -2.0, 7.0), 2.5);
        let r = Ray::new(Vec3::new(0.1, 0.2, 0.3), Vec3::new(3.0, -2.2, 5.9));
        let t = s.intersect(&r, f32::INFINITY).unwrap().t;
        let (p, n) = s.surface_point(&r, t);
        assert!(((p - s.center).length() - s.radius).abs() < 1e-5);
        assert!((n.length() - 1.0).abs() < 1e-6);
        assert!(n.dot(r.dir) < 0.0);
    }
}
