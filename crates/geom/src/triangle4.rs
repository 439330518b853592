//! The watertight test on four triangles at once, in 4-lane SIMD (glam's `Vec4`: SSE on
//! x86-64, scalar elsewhere).
//!
//! Lane for lane it performs the same `f32` operations in the same order as
//! [`WatertightRay::intersect`](crate::triangle::WatertightRay::intersect), so it returns
//! bit-identical hits, the t error bound and the front test included; the one rare step
//! that needs more than 4-lane arithmetic (the `f64` re-evaluation of an edge function that
//! came out exactly zero) runs per lane in scalar code on the lanes that need it.

use crate::float::gamma;
use crate::ray::Ray;
use crate::triangle::{TriangleHit, WatertightRay};
use glam::{Vec3, Vec4};

/// Four triangles in structure-of-arrays form: per vertex, the x, y and z of all four.
/// Lanes past `count` repeat the last triangle and are never reported.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub struct Triangle4 {
    /// `v[k][axis]` holds coordinate `axis` of vertex k of the four triangles.
    v: [[Vec4; 3]; 3],
    count: u32,
    /// The lanes that can be hit: those below `count` (degenerate triangles included, as
    /// in the scalar test).
    live: u32,
}

impl Triangle4 {
    /// Packs up to four triangles.
    ///
    /// # Panics
    /// If `tris` is empty or holds more than four.
    #[must_use]
    pub fn new(tris: &[[Vec3; 3]]) -> Self {
        assert!((1..=4).contains(&tris.len()), "1 to 4 triangles");
        let lane = |i: usize| tris[i.min(tris.len() - 1)];
        let mut v = [[Vec4::ZERO; 3]; 3];
        for (k, vk) in v.iter_mut().enumerate() {
            for (axis, va) in vk.iter_mut().enumerate() {
                *va = Vec4::new(lane(0)[k][axis], lane(1)[k][axis], lane(2)[k][axis], lane(3)[k][axis]);
            }
        }
        let live = (1u32 << tris.len()) - 1;
        Self { v, count: tris.len() as u32, live }
    }

    /// The triangles packed.
    #[must_use]
    pub fn count(&self) -> usize {
        self.count as usize
    }

    /// Triangle `i`'s vertices.
    #[must_use]
    pub fn triangle(&self, i: usize) -> [Vec3; 3] {
        let v = &self.v;
        // `to_array` then an index: indexing a `Vec4` by a run-time lane is a `match`, which
        // compiles to a jump table whose indirect branch mispredicts on every other call.
        [0, 1, 2].map(|k| Vec3::new(v[k][0].to_array()[i], v[k][1].to_array()[i], v[k][2].to_array()[i]))
    }
}

impl WatertightRay {
    /// The watertight test against the four triangles of `tris`: a bit mask of the lanes
    /// hit within [t_min, t_max] and, per lane, the hit (valid where the mask is set).
    /// The hits stay in registers until a lane is read: as an array they were stored,
    /// zeroed, on every block that was missed.
    ///
    /// The axis permutation is applied by indexing the vertex rows with the ray's axes
    /// (kx, ky, kz) rather than by a `match` on kz: that branch changed with every ray and
    /// mispredicted at about one leaf test in three (callgrind --branch-sim, incoherent
    /// rays on the bunny).
    #[inline(always)]
    #[must_use]
    pub fn intersect4(&self, tris: &Triangle4, t_max: f32) -> (u32, Hits4) {
        let e = self.sheared(tris);
        let mut u = e.cx * e.by - e.cy * e.bx;
        let mut v = e.ax * e.cy - e.ay * e.cx;
        let mut w = e.bx * e.ay - e.by * e.ax;
        let zero = Vec4::ZERO;
        let lanes = tris.live;
        let any_zero = (u.cmpeq(zero) | v.cmpeq(zero) | w.cmpeq(zero)).bitmask() & lanes;
        // The lanes whose edge functions do not have both signs, and whose sum (the
        // determinant) is not zero.
        let inside = if any_zero != 0 {
            (u, v, w) = self.edges_f64(tris, any_zero, (u, v, w));
            let neg = u.cmplt(zero) | v.cmplt(zero) | w.cmplt(zero);
            let pos = u.cmpgt(zero) | v.cmpgt(zero) | w.cmpgt(zero);
            !(neg & pos).bitmask() & (u + v + w).cmpne(zero).bitmask()
        } else {
            // No edge function is zero: a lane is inside when the three share a sign bit,
            // and then their sum is not zero (same-signed terms neither cancel nor
            // underflow). A NaN lane's sign bit means nothing, but its sum is NaN, which
            // the finiteness test below rejects, as the comparisons above would have.
            let (su, sv, sw) = (u.is_negative_bitmask(), v.is_negative_bitmask(), w.is_negative_bitmask());
            !((su ^ sv) | (su ^ sw))
        };
        let det = u + v + w;
        let finite = det.abs().cmplt(Vec4::INFINITY);
        let mut mask = inside & finite.bitmask() & lanes;
        let none = Hits4 { t: zero, u: zero, v: zero };
        if mask == 0 {
            return (0, none);
        }
        let sz = Vec4::splat(self.shear().2);
        let (az, bz, cz) = (sz * e.a2, sz * e.b2, sz * e.c2);
        let t_scaled = u * az + v * bz + w * cz;
        // The scalar test accepts only t > 0 (t > δt ≥ 0, or a triangle in front), and
        // t = t_scaled / det is positive only where t_scaled and det have one strict sign:
        // lanes behind the origin leave before the division and the bound. This is exact,
        // not an approximation (pbrt-v4 §6.5.3, "Ray–Triangle Intersection", likewise tests the signs before it divides),
        // and it is what rejects the surface a shadow or secondary ray leaves: its
        // origin lies on the far side of the offset, behind the ray.
        let ahead = (t_scaled.cmpgt(zero) & det.cmpgt(zero)) | (t_scaled.cmplt(zero) & det.cmplt(zero));
        mask &= ahead.bitmask();
        if mask == 0 {
            return (0, none);
        }
        let inv_det = Vec4::ONE / det;
        let t = t_scaled * inv_det;
        let in_range = t.cmpge(Vec4::splat(self.t_min())) & t.cmple(Vec4::splat(t_max));
        // `triangle::in_front`: every vertex ahead of the origin, the bound not needed.
        let front = t.cmpgt(zero) & az.cmpgt(zero) & bz.cmpgt(zero) & cz.cmpgt(zero);
        let mut accept = (in_range & front).bitmask();
        // The error bound only for lanes that need it (in range but not wholly in front):
        // rare once the lanes behind the origin are gone.
        let bound = mask & in_range.bitmask() & !front.bitmask();
        if bound != 0 {
            accept |= bound & self.beyond_t_bound(tris, (u, v, w), t, inv_det);
        }
        mask &= accept;
        if mask == 0 {
            return (0, none);
        }
        (mask, Hits4 { t, u: v * inv_det, v: w * inv_det })
    }

    /// The vertices relative to the origin, permuted and sheared (Woop et al. 2013,
    /// fig. 5 lines 17–28): x and y sheared, z (a2, b2, c2) not yet scaled.
    #[inline(always)]
    fn sheared(&self, tris: &Triangle4) -> Sheared {
        let [kx, ky, kz] = self.axes();
        let [o0, o1, o2] = self.origin_permuted().map(Vec4::splat);
        let (sx, sy, _) = self.shear();
        let (sx, sy) = (Vec4::splat(sx), Vec4::splat(sy));
        let rel = |k: usize| {
            let v = &tris.v[k];
            (v[kx] - o0, v[ky] - o1, v[kz] - o2)
        };
        let (a0, a1, a2) = rel(0);
        let (b0, b1, b2) = rel(1);
        let (c0, c1, c2) = rel(2);
        Sheared {
            ax: a0 - sx * a2,
            ay: a1 - sy * a2,
            bx: b0 - sx * b2,
            by: b1 - sy * b2,
            cx: c0 - sx * c2,
            cy: c1 - sy * c2,
            a2,
            b2,
            c2,
        }
    }

    /// The edge functions again in `f64` on the lanes of `lanes` (one of theirs came out
    /// exactly zero), as the scalar test does. Out of line and made from the triangles
    /// again: the sheared vertices it needs, kept for it, were six stores per block.
    #[cold]
    #[inline(never)]
    fn edges_f64(&self, tris: &Triangle4, lanes: u32, (u, v, w): (Vec4, Vec4, Vec4)) -> (Vec4, Vec4, Vec4) {
        let e = self.sheared(tris);
        let [ax, ay, bx, by, cx, cy] = [e.ax, e.ay, e.bx, e.by, e.cx, e.cy].map(|x| x.to_array());
        let (mut uu, mut vv, mut ww) = (u.to_array(), v.to_array(), w.to_array());
        for i in 0..4 {
            if lanes & (1 << i) != 0 {
                let (ax, ay, bx, by, cx, cy) =
                    (ax[i] as f64, ay[i] as f64, bx[i] as f64, by[i] as f64, cx[i] as f64, cy[i] as f64);
                uu[i] = (cx * by - cy * bx) as f32;
                vv[i] = (ax * cy - ay * cx) as f32;
                ww[i] = (bx * ay - by * ax) as f32;
            }
        }
        (Vec4::from_array(uu), Vec4::from_array(vv), Vec4::from_array(ww))
    }

    /// The lanes whose t exceeds the t error bound of the scalar test (`t_error_bound`),
    /// in the same operations lane for lane. On the lanes it is asked about every input
    /// is finite, so SIMD max and `f32::max` agree. Out of line and made from the
    /// triangles again, for the reason given at [`edges_f64`](Self::edges_f64).
    #[cold]
    #[inline(never)]
    fn beyond_t_bound(&self, tris: &Triangle4, (u, v, w): (Vec4, Vec4, Vec4), t: Vec4, inv_det: Vec4) -> u32 {
        let e = self.sheared(tris);
        let sz = Vec4::splat(self.shear().2);
        let (az, bz, cz) = (sz * e.a2, sz * e.b2, sz * e.c2);
        let max3 = |a: Vec4, b: Vec4, c: Vec4| a.abs().max(b.abs()).max(c.abs());
        let (max_xt, max_yt, max_zt, max_e) =
            (max3(e.ax, e.bx, e.cx), max3(e.ay, e.by, e.cy), max3(az, bz, cz), max3(u, v, w));
        let (g2, g3, g5) = (Vec4::splat(gamma(2)), Vec4::splat(gamma(3)), Vec4::splat(gamma(5)));
        let delta_z = g3 * max_zt;
        let max_z = max_zt / sz.abs();
        let delta_x = g5 * (max_xt + max_z);
        let delta_y = g5 * (max_yt + max_z);
        let delta_e = Vec4::splat(2.0) * (g2 * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let delta_t =
            Vec4::splat(3.0) * (g3 * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        t.cmpgt(delta_t).bitmask()
    }
}

/// The hits of [`WatertightRay::intersect4`], lane by lane.
#[derive(Clone, Copy, Debug)]
pub struct Hits4 {
    t: Vec4,
    u: Vec4,
    v: Vec4,
}

impl Hits4 {
    /// Lane `i`'s hit (meaningful where the test's mask has bit `i`).
    #[inline(always)]
    #[must_use]
    pub fn lane(&self, i: usize) -> TriangleHit {
        // Lanes as arrays: indexing a `Vec4` by a run-time lane is a jump table.
        let (t, u, v) = (self.t.to_array(), self.u.to_array(), self.v.to_array());
        TriangleHit { t: t[i], u: u[i], v: v[i] }
    }
}

/// The vertices of four triangles in the ray's sheared frame (see
/// [`WatertightRay::sheared`]).
struct Sheared {
    ax: Vec4,
    ay: Vec4,
    bx: Vec4,
    by: Vec4,
    cx: Vec4,
    cy: Vec4,
    a2: Vec4,
    b2: Vec4,
    c2: Vec4,
}

/// The watertight test on four triangles for one ray (prepare the ray once with
/// [`WatertightRay::new`] when it meets many).
#[must_use]
pub fn watertight4(ray: &Ray, tris: &Triangle4, t_max: f32) -> (u32, Hits4) {
    WatertightRay::new(ray).intersect4(tris, t_max)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64, for seeded tests.
    struct Rng(u64);
    impl Rng {
        fn f32(&mut self) -> f32 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 40) as f32 / (1u64 << 24) as f32 * 2.0 - 1.0
        }
        fn v(&mut self) -> Vec3 {
            Vec3::new(self.f32(), self.f32(), self.f32())
        }
    }

    #[test]
    fn four_lanes_match_the_scalar_test_bit_for_bit() {
        let mut rng = Rng(99);
        let mut hits = 0;
        for i in 0..100_000 {
            let n = 1 + i % 4;
            let centre = rng.v();
            let tris: Vec<[Vec3; 3]> = (0..n)
                .map(|k| {
                    if i % 50 == 0 && k == 1 {
                        // A degenerate lane and a lane sharing an edge with lane 0.
                        [centre, centre, centre]
                    } else {
                        [centre + rng.v() * 0.5, centre + rng.v() * 0.5, centre + rng.v() * 0.5]
                    }
                })
                .collect();
            let origin = rng.v() * 3.0;
            let mut dir = centre + rng.v() * 0.3 - origin;
            if i % 7 == 0 {
                dir[i % 3] = 0.0;
            }
            let t_max = if i % 3 == 0 { rng.f32().abs() * 4.0 } else { f32::INFINITY };
            let ray = Ray::with_interval(origin, dir, 0.0, t_max);
            let wt = WatertightRay::new(&ray);
            let (mask, got) = wt.intersect4(&Triangle4::new(&tris), t_max);
            for (k, t) in tris.iter().enumerate() {
                let expected = wt.intersect(t[0], t[1], t[2], t_max);
                let lane = (mask & (1 << k) != 0).then_some(got.lane(k));
                assert_eq!(lane, expected, "case {i}, lane {k}");
                hits += usize::from(expected.is_some());
            }
            assert_eq!(mask >> n, 0, "no lane past the count");
        }
        assert!(hits > 20_000, "{hits}");
    }

    #[test]
    fn exact_edge_hits_use_the_f64_path() {
        // Two triangles sharing the edge x = y; the ray hits the edge exactly.
        let a = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(1.0, 1.0, 0.0), Vec3::new(1.0, 0.0, 0.0)];
        let b = [Vec3::new(0.0, 0.0, 0.0), Vec3::new(0.0, 1.0, 0.0), Vec3::new(1.0, 1.0, 0.0)];
        let ray = Ray::new(Vec3::new(0.5, 0.5, -1.0), Vec3::Z);
        let (mask, _) = watertight4(&ray, &Triangle4::new(&[a, b]), f32::INFINITY);
        assert_ne!(mask, 0, "the edge belongs to at least one of them");
    }
}
