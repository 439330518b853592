//! Axis-aligned bounding boxes and the conservative slab test.

use crate::float::{gamma, max_or_second, min_or_second};
use crate::interval::Interval;
use crate::ray::Ray;
use glam::{BVec3A, Vec3, Vec3A};

/// An axis-aligned box [min, max]. The empty box has min = +∞ and max = −∞, so that
/// the union with any box is that box.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Aabb {
    /// The corner with the smallest coordinates.
    pub min: Vec3,
    /// The corner with the largest coordinates.
    pub max: Vec3,
}

impl Default for Aabb {
    fn default() -> Self {
        Self::EMPTY
    }
}

impl Aabb {
    /// The box that contains nothing.
    pub const EMPTY: Self = Self { min: Vec3::INFINITY, max: Vec3::NEG_INFINITY };

    /// The box [min, max].
    #[inline]
    #[must_use]
    pub const fn new(min: Vec3, max: Vec3) -> Self {
        Self { min, max }
    }

    /// The box holding one point.
    #[inline]
    #[must_use]
    pub const fn from_point(p: Vec3) -> Self {
        Self { min: p, max: p }
    }

    /// The smallest box holding all `points`.
    #[must_use]
    pub fn from_points(points: impl IntoIterator<Item = Vec3>) -> Self {
        points.into_iter().fold(Self::EMPTY, Self::including)
    }

    /// Whether the box holds no point (min > max on some axis, or a NaN corner).
    #[inline]
    #[must_use]
    pub fn is_empty(&self) -> bool {
        !(self.min.x <= self.max.x && self.min.y <= self.max.y && self.min.z <= self.max.z)
    }

    /// The smallest box holding `self` and `p`.
    #[inline]
    #[must_use]
    pub fn including(self, p: Vec3) -> Self {
        Self { min: self.min.min(p), max: self.max.max(p) }
    }

    /// The smallest box holding both boxes.
    #[inline]
    #[must_use]
    pub fn union(self, other: Self) -> Self {
        Self { min: self.min.min(other.min), max: self.max.max(other.max) }
    }

    /// The overlap of both boxes (possibly empty).
    #[inline]
    #[must_use]
    pub fn intersection(self, other: Self) -> Self {
        Self { min: self.min.max(other.min), max: self.max.min(other.max) }
    }

    /// max − min (zero for the empty box).
    #[inline]
    #[must_use]
    pub fn diagonal(&self) -> Vec3 {
        if self.is_empty() { Vec3::ZERO } else { self.max - self.min }
    }

    /// (min + max) / 2.
    #[inline]
    #[must_use]
    pub fn centroid(&self) -> Vec3 {
        0.5 * (self.min + self.max)
    }

    /// S = 2(dx·dy + dy·dz + dz·dx), zero for the empty box.
    #[inline]
    #[must_use]
    pub fn surface_area(&self) -> f32 {
        let d = self.diagonal();
        2.0 * (d.x * d.y + d.y * d.z + d.z * d.x)
    }

    /// The axis (0 = x, 1 = y, 2 = z) of largest extent; ties go to the lower axis.
    #[inline]
    #[must_use]
    pub fn largest_axis(&self) -> usize {
        let d = self.diagonal();
        if d.x >= d.y && d.x >= d.z {
            0
        } else if d.y >= d.z {
            1
        } else {
            2
        }
    }

    /// Whether `p` lies in the closed box.
    #[inline]
    #[must_use]
    pub fn contains(&self, p: Vec3) -> bool {
        p.cmpge(self.min).all() && p.cmple(self.max).all()
    }

    /// Whether `other` lies in the closed box (the empty box lies in every box).
    #[inline]
    #[must_use]
    pub fn contains_box(&self, other: &Self) -> bool {
        other.is_empty() || (self.contains(other.min) && self.contains(other.max))
    }

    /// Whether all corners are finite numbers.
    #[inline]
    #[must_use]
    pub fn is_finite(&self) -> bool {
        self.min.is_finite() && self.max.is_finite()
    }

    /// The slab test (Kay & Kajiya 1986) for a ray prepared once with [`BoxRay::new`]:
    /// the t-interval in which the ray is inside the box, clipped to [t_min, t_max],
    /// or `None` when it misses. See [`BoxRay::hit_interval`].
    #[inline]
    #[must_use]
    pub fn intersect(&self, ray: &Ray) -> Option<Interval> {
        BoxRay::new(ray).hit_interval(self, ray.t_max)
    }
}

/// A ray prepared for many slab tests: 1/d per axis and which slab plane is entered first.
///
/// An invalid ray (see [`Ray::is_valid`]) is prepared with t_min = NaN, which makes every
/// slab test miss.
#[derive(Clone, Copy, Debug)]
pub struct BoxRay {
    /// The ray origin.
    pub origin: Vec3A,
    /// 1/d per axis; ±∞ for a direction component of ±0.
    pub inv_dir: Vec3A,
    /// Per axis, whether the direction's sign bit is set (the ray enters through `max`).
    neg: BVec3A,
    /// Per axis, 1 when the direction's sign bit is set.
    pub dir_is_neg: [usize; 3],
    /// The start of the ray interval.
    pub t_min: f32,
}

/// 1 + 2γ₃: the factor that makes t_far conservative (Ize 2013, "Robust BVH Ray
/// Traversal", JCGT 2(2), §3, eq. 6).
pub const SLAB_FAR_SCALE: f32 = 1.0 + 2.0 * gamma(3);

impl BoxRay {
    /// Prepares `ray` for slab tests.
    #[inline]
    #[must_use]
    pub fn new(ray: &Ray) -> Self {
        let inv_dir = ray.dir.recip();
        let dir_is_neg = [
            ray.dir.x.is_sign_negative() as usize,
            ray.dir.y.is_sign_negative() as usize,
            ray.dir.z.is_sign_negative() as usize,
        ];
        let neg = BVec3A::new(dir_is_neg[0] == 1, dir_is_neg[1] == 1, dir_is_neg[2] == 1);
        let t_min = if ray.is_valid() { ray.t_min } else { f32::NAN };
        Self { origin: ray.origin.into(), inv_dir: inv_dir.into(), neg, dir_is_neg, t_min }
    }

    /// The slab test: the parameter interval [t_near, t_far] of the ray inside `b`,
    /// clipped to [t_min, t_max], or `None` on a miss.
    ///
    /// The entry plane of each slab is chosen by the direction's sign, so a direction
    /// component of ±0 gives ±∞ (the slab either holds the ray everywhere or nowhere)
    /// and an origin on the plane of a parallel slab gives 0·∞ = NaN, which the
    /// NaN-discarding min/max treat as "this slab does not constrain the ray": the box
    /// is closed. t_far is widened by 1 + 2γ₃ so that rounding never loses a hit
    /// (Ize 2013, eq. 6).
    #[inline(always)]
    #[must_use]
    pub fn hit_interval(&self, b: &Aabb, t_max: f32) -> Option<Interval> {
        let (t_near, t_far) = self.slabs(b, t_max);
        if t_near <= t_far { Some(Interval::new(t_near, t_far)) } else { None }
    }

    /// The entry t of the slab test, or +∞ when the ray misses the box within
    /// [t_min, t_max]: the form traversal loops use to order children.
    #[inline(always)]
    #[must_use]
    pub fn entry(&self, b: &Aabb, t_max: f32) -> f32 {
        let (t_near, t_far) = self.slabs(b, t_max);
        if t_near <= t_far { t_near } else { f32::INFINITY }
    }

    /// The three slabs at once, in SIMD lanes. NaN lanes (0·∞) are dropped by taking
    /// `lanes.max(splat(t_min))` and `lanes.min(splat(t_max))`: with a NaN in `self`, both
    /// the SSE instruction (`maxps` returns its second operand) and the scalar fallback
    /// (`f32::max` returns the number) give the non-NaN bound. A NaN t_min (an invalid
    /// ray) propagates under SSE; the scalar path checks validity instead.
    #[inline(always)]
    fn slabs(&self, b: &Aabb, t_max: f32) -> (f32, f32) {
        let (min, max) = (Vec3A::from(b.min), Vec3A::from(b.max));
        let near = Vec3A::select(self.neg, max, min);
        let far = Vec3A::select(self.neg, min, max);
        let t_near = ((near - self.origin) * self.inv_dir).max(Vec3A::splat(self.t_min)).max_element();
        let t_far =
            ((far - self.origin) * self.inv_dir * SLAB_FAR_SCALE).min(Vec3A::splat(t_max)).min_element();
        if self.t_min.is_nan() {
            return (f32::INFINITY, f32::NEG_INFINITY);
        }
        (t_near, t_far)
    }

    /// The slab test one axis at a time, in plain scalar code: the reference the SIMD
    /// [`BoxRay::hit_interval`] is tested against.
    #[must_use]
    pub fn hit_interval_scalar(&self, b: &Aabb, t_max: f32) -> Option<Interval> {
        let corners = [b.min, b.max];
        let (o, inv) = (Vec3::from(self.origin), Vec3::from(self.inv_dir));
        let mut t_near = self.t_min;
        let mut t_far = f32::INFINITY;
        for a in 0..3 {
            let near = (corners[self.dir_is_neg[a]][a] - o[a]) * inv[a];
            let far = (corners[1 - self.dir_is_neg[a]][a] - o[a]) * inv[a];
            // The accumulator is the second operand, so a NaN slab value is discarded.
            t_near = max_or_second(near, t_near);
            t_far = min_or_second(far, t_far);
        }
        let t_far = min_or_second(t_far * SLAB_FAR_SCALE, t_max);
        if t_near <= t_far { Some(Interval::new(t_near, t_far)) } else { None }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn unit_box() -> Aabb {
        Aabb::new(Vec3::ZERO, Vec3::ONE)
    }

    #[test]
    fn surface_area_uses_all_three_sides() {
        // Sides that all differ: a formula that mixes up two sides gives another value.
        let b = Aabb::new(Vec3::new(1.0, 2.0, 3.0), Vec3::new(2.0, 4.0, 6.0));
        assert_eq!(b.surface_area(), 2.0 * (1.0 * 2.0 + 2.0 * 3.0 + 3.0 * 1.0));
        assert_eq!(Aabb::EMPTY.surface_area(), 0.0);
        assert_eq!(b.largest_axis(), 2);
        assert_eq!(b.centroid(), Vec3::new(1.5, 3.0, 4.5));
    }

    #[test]
    fn union_and_containment() {
        let a = Aabb::from_points([Vec3::new(0.0, 1.0, 2.0), Vec3::new(-1.0, 3.0, 0.5)]);
        assert_eq!(a, Aabb::new(Vec3::new(-1.0, 1.0, 0.5), Vec3::new(0.0, 3.0, 2.0)));
        assert_eq!(Aabb::EMPTY.union(a), a);
        assert!(a.contains_box(&Aabb::EMPTY));
        assert!(Aabb::EMPTY.is_empty() && !a.is_empty());
        assert!(a.union(unit_box()).contains_box(&a));
        assert!(!a.contains(Vec3::splat(5.0)));
    }

    #[test]
    fn ray_through_the_middle_hits_at_entry_and_exit() {
        let r = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z);
        let i = unit_box().intersect(&r).unwrap();
        assert_eq!(i.lo, 1.0);
        assert!(i.hi >= 2.0 && i.hi < 2.0 + 1e-5);
    }

    #[test]
    fn origin_inside_enters_at_t_min() {
        let r = Ray::new(Vec3::splat(0.5), Vec3::new(0.3, -0.2, 0.9));
        assert_eq!(unit_box().intersect(&r).unwrap().lo, 0.0);
    }

    #[test]
    fn box_behind_the_ray_misses() {
        let r = Ray::new(Vec3::new(0.5, 0.5, 2.0), Vec3::Z);
        assert!(unit_box().intersect(&r).is_none());
    }

    #[test]
    fn finite_t_max_cuts_the_ray_short() {
        let r = Ray::with_interval(Vec3::new(0.5, 0.5, -1.0), Vec3::Z, 0.0, 0.99);
        assert!(unit_box().intersect(&r).is_none());
        let r = Ray::with_interval(Vec3::new(0.5, 0.5, -1.0), Vec3::Z, 0.0, 1.0);
        assert!(unit_box().intersect(&r).is_some());
    }

    #[test]
    fn positive_and_negative_zero_direction_components() {
        for zero in [0.0f32, -0.0] {
            // Parallel to the x and y slabs, inside them: hits.
            let r = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::new(zero, zero, 1.0));
            assert!(unit_box().intersect(&r).is_some(), "inside slabs, zero = {zero}");
            // Parallel to the x slab but outside it: misses, whatever the sign of zero.
            let r = Ray::new(Vec3::new(1.5, 0.5, -1.0), Vec3::new(zero, 0.0, 1.0));
            assert!(unit_box().intersect(&r).is_none(), "outside x slab, zero = {zero}");
            let r = Ray::new(Vec3::new(-0.5, 0.5, -1.0), Vec3::new(zero, 0.0, 1.0));
            assert!(unit_box().intersect(&r).is_none(), "outside x slab, zero = {zero}");
        }
    }

    #[test]
    fn origin_on_a_slab_plane() {
        // Parallel to the x slab and lying in its planes x = 0 and x = 1: the box is closed.
        for x in [0.0f32, 1.0] {
            for zero in [0.0f32, -0.0] {
                let r = Ray::new(Vec3::new(x, 0.5, -1.0), Vec3::new(zero, 0.0, 1.0));
                let i = unit_box().intersect(&r).unwrap();
                assert_eq!(i.lo, 1.0, "x = {x}, zero = {zero}");
            }
        }
        // Starting on the entry plane and going in: enters at t = 0.
        let r = Ray::new(Vec3::new(0.0, 0.5, 0.5), Vec3::X);
        assert_eq!(unit_box().intersect(&r).unwrap().lo, 0.0);
        // Starting on the exit plane and going out: the exit is at t = 0 (touching).
        let r = Ray::new(Vec3::new(1.0, 0.5, 0.5), Vec3::X);
        let i = unit_box().intersect(&r).unwrap();
        assert_eq!(i.lo, 0.0);
    }

    #[test]
    fn nan_rays_never_hit() {
        let b = unit_box();
        let nan_rays = [
            Ray::new(Vec3::new(f32::NAN, 0.5, -1.0), Vec3::Z),
            Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::new(f32::NAN, 0.0, 1.0)),
            Ray::new(Vec3::splat(f32::NAN), Vec3::splat(f32::NAN)),
            Ray::with_interval(Vec3::new(0.5, 0.5, -1.0), Vec3::Z, f32::NAN, 10.0),
            Ray::with_interval(Vec3::new(0.5, 0.5, -1.0), Vec3::Z, 0.0, f32::NAN),
            Ray::new(Vec3::splat(0.5), Vec3::ZERO),
        ];
        for r in nan_rays {
            assert!(b.intersect(&r).is_none(), "{r:?}");
        }
    }

    #[test]
    fn ray_entering_through_an_edge_far_from_the_origin_hits() {
        let b = Aabb::new(Vec3::new(1e5, 1e5, 1e5), Vec3::new(1e5 + 1.0, 1e5 + 1.0, 1e5 + 1.0));
        let o = Vec3::new(1e5 - 3.0, 1e5 - 3.0, 1e5 + 0.5);
        let target = Vec3::new(1e5, 1e5, 1e5 + 0.5);
        let r = Ray::new(o, target - o);
        assert!(b.intersect(&r).is_some());
    }

    #[test]
    fn simd_slab_test_matches_the_scalar_reference() {
        // Seeded boxes and rays, with zero direction components and origins on planes.
        let mut state = 0x5EEDu64;
        let mut next = || {
            state = state.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((state >> 40) as f32 / (1u64 << 24) as f32) * 4.0 - 2.0
        };
        for i in 0..200_000 {
            let a = Vec3::new(next(), next(), next());
            let b = a + Vec3::new(next().abs(), next().abs(), next().abs()) * 0.5;
            let bx = Aabb::new(a, b);
            let mut o = Vec3::new(next(), next(), next()) * 2.0;
            let mut d = Vec3::new(next(), next(), next());
            if i % 5 == 0 {
                d[i % 3] = if i % 2 == 0 { 0.0 } else { -0.0 };
            }
            if i % 7 == 0 {
                o[(i / 7) % 3] = if i % 2 == 0 { a[(i / 7) % 3] } else { b[(i / 7) % 3] };
            }
            let t_max = if i % 3 == 0 { next().abs() * 3.0 } else { f32::INFINITY };
            let r = BoxRay::new(&Ray::with_interval(o, d, 0.0, t_max));
            assert_eq!(r.hit_interval(&bx, t_max), r.hit_interval_scalar(&bx, t_max), "{o} {d} {bx:?}");
        }
    }

    #[test]
    fn entry_of_a_miss_is_infinite() {
        let r = BoxRay::new(&Ray::new(Vec3::new(5.0, 5.0, 5.0), Vec3::X));
        assert_eq!(r.entry(&unit_box(), f32::INFINITY), f32::INFINITY);
    }
}
