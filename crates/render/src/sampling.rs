//! Random numbers and sample warping.
//!
//! Every random stream is seeded from (pixel, sample index, scene seed), never from a
//! thread, so an image does not depend on the thread count or the tile size.

use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// A PCG32 generator (O'Neill 2014, "PCG: A Family of Simple Fast Space-Efficient
/// Statistically Good Algorithms for Random Number Generation", `pcg32`, XSH RR output).
#[derive(Clone, Debug)]
pub struct Rng {
    state: u64,
    inc: u64,
}

const PCG_MULT: u64 = 6364136223846793005;

/// The SplitMix64 finaliser (Steele, Lea & Flood 2014, "Fast Splittable Pseudorandom
/// Number Generators"): mixes a key into well-distributed bits.
#[inline]
#[must_use]
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

impl Rng {
    /// A generator on stream `stream` from `seed` (the `pcg32_srandom_r` procedure).
    #[inline]
    #[must_use]
    pub fn new(seed: u64, stream: u64) -> Self {
        let mut r = Self { state: 0, inc: (stream << 1) | 1 };
        r.next_u32();
        r.state = r.state.wrapping_add(seed);
        r.next_u32();
        r
    }

    /// The stream for sample `sample` of pixel (x, y) of a render seeded with `seed`.
    #[must_use]
    pub fn for_pixel_sample(x: u32, y: u32, sample: u32, seed: u64) -> Self {
        PixelStreams::new(x, y, seed).sample(sample)
    }

    /// The next 32 random bits.
    #[inline]
    pub fn next_u32(&mut self) -> u32 {
        let old = self.state;
        self.state = old.wrapping_mul(PCG_MULT).wrapping_add(self.inc);
        let xorshifted = (((old >> 18) ^ old) >> 27) as u32;
        let rot = (old >> 59) as u32;
        xorshifted.rotate_right(rot)
    }

    /// A uniform float in [0, 1).
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        // 24 random bits: every value is exactly representable and below 1.
        (self.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    /// A uniform point in [0, 1)².
    #[inline]
    pub fn next_vec2(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

/// The streams of one pixel's samples: [`Rng::for_pixel_sample`] with the pixel's part of
/// the seeding done once for all its samples.
#[derive(Clone, Copy, Debug)]
pub struct PixelStreams {
    pixel_seed: u64,
    stream_key: u64,
}

impl PixelStreams {
    /// The streams of pixel (x, y) of a render seeded with `seed`.
    #[inline]
    #[must_use]
    pub fn new(x: u32, y: u32, seed: u64) -> Self {
        let pixel = (u64::from(y) << 32) | u64::from(x);
        Self { pixel_seed: mix64(pixel ^ mix64(seed)), stream_key: seed.rotate_left(17) }
    }

    /// The stream of sample `sample`.
    #[inline]
    #[must_use]
    pub fn sample(&self, sample: u32) -> Rng {
        Rng::new(self.pixel_seed, mix64(u64::from(sample) ^ self.stream_key))
    }
}

/// A point of the unit disk for `u` ∈ [0, 1)², by the concentric map of Shirley & Chiu
/// 1997, "A Low Distortion Map Between Disk and Square", JGT 2(3) (as pbrt-v4 §A.5.1,
/// `SampleUniformDiskConcentric`): uniform over the disk, and nearby samples stay nearby.
#[must_use]
pub fn concentric_disk(u: Vec2) -> Vec2 {
    let o = 2.0 * u - Vec2::ONE;
    if o == Vec2::ZERO {
        return Vec2::ZERO;
    }
    let (r, theta) = if o.x.abs() > o.y.abs() {
        (o.x, std::f32::consts::FRAC_PI_4 * (o.y / o.x))
    } else {
        (o.y, std::f32::consts::FRAC_PI_2 - std::f32::consts::FRAC_PI_4 * (o.x / o.y))
    };
    r * Vec2::new(theta.cos(), theta.sin())
}

/// The cell of sample `i` among `n` stratified samples of the unit square, jittered by
/// `jitter` ∈ [0, 1)²: the first n cells of a ⌈√n⌉ × ⌈n/⌈√n⌉⌉ grid, row by row.
#[must_use]
pub fn stratified(i: u32, n: u32, jitter: Vec2) -> Vec2 {
    Strata::new(n).cell(i, jitter)
}

/// The grid of [`stratified`] for `n` samples, made once for a loop over them: its
/// square root and rounding (a library call without SSE4.1) were a fifth of the work per
/// shadow ray outside the traversal on the Cornell box (callgrind).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Strata {
    cols: u32,
    rows: u32,
    /// `cols` and `rows` as floats, converted once.
    cols_f: f32,
    rows_f: f32,
    /// (1/cols, 1/rows) when both are powers of two: then a product with them is the
    /// quotient to the bit (the reciprocal is exact, so both round the same exact value),
    /// and a multiplication is a fraction of a division's latency, which the camera ray
    /// and the light sample wait on (4 and 16 samples per pixel are 2 × 2 and 4 × 4).
    exact_reciprocal: Option<Vec2>,
}

impl Strata {
    /// The ⌈√n⌉ × ⌈n/⌈√n⌉⌉ grid for `n` samples (1 for 0).
    #[must_use]
    pub fn new(n: u32) -> Self {
        let n = n.max(1);
        let cols = (n as f32).sqrt().ceil() as u32;
        let rows = n.div_ceil(cols);
        let exact_reciprocal = (cols.is_power_of_two() && rows.is_power_of_two())
            .then(|| Vec2::new(1.0 / cols as f32, 1.0 / rows as f32));
        Self { cols, rows, cols_f: cols as f32, rows_f: rows as f32, exact_reciprocal }
    }

    /// [`stratified`]`(i, n, jitter)`.
    #[inline]
    #[must_use]
    pub fn cell(&self, i: u32, jitter: Vec2) -> Vec2 {
        let (cols, rows) = (self.cols, self.rows);
        self.cell_at(Stratum { col: i % cols, row: (i / cols).min(rows - 1) }, jitter)
    }

    /// The cell of `stratum`, jittered by `jitter`: the sample [`Strata::cell`] gives for
    /// the index that [`Strata::walk`] paired with it, to the bit.
    #[inline]
    #[must_use]
    pub fn cell_at(&self, stratum: Stratum, jitter: Vec2) -> Vec2 {
        let at = Vec2::new(stratum.col as f32 + jitter.x, stratum.row as f32 + jitter.y);
        let cell = match self.exact_reciprocal {
            Some(r) => at * r,
            None => at / Vec2::new(self.cols_f, self.rows_f),
        };
        cell.min(Vec2::splat(1.0 - f32::EPSILON / 2.0))
    }

    /// The strata of samples 0, 1, 2, … in order, row by row, stepped without the
    /// division per sample of [`Strata::cell`] (an integer division is a latency of tens
    /// of cycles that the light sample waits on). Sample indices beyond the grid stay in
    /// its last row, as in [`Strata::cell`].
    #[inline]
    #[must_use]
    pub fn walk(&self) -> StrataWalk {
        StrataWalk { next: Stratum { col: 0, row: 0 }, cols: self.cols, last_row: self.rows - 1 }
    }
}

/// A cell of a [`Strata`] grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Stratum {
    col: u32,
    row: u32,
}

/// The endless sequence of strata of [`Strata::walk`].
#[derive(Clone, Debug)]
pub struct StrataWalk {
    next: Stratum,
    cols: u32,
    last_row: u32,
}

impl Iterator for StrataWalk {
    type Item = Stratum;

    #[inline]
    fn next(&mut self) -> Option<Stratum> {
        let s = self.next;
        self.next.col += 1;
        if self.next.col == self.cols {
            self.next.col = 0;
            self.next.row = (self.next.row + 1).min(self.last_row);
        }
        Some(s)
    }
}

/// An orthonormal basis (t, b) completing unit `n` (Duff et al. 2017, "Building an
/// Orthonormal Basis, Revisited", JCGT 6(1), listing 3).
#[must_use]
pub fn orthonormal_basis(n: Vec3) -> (Vec3, Vec3) {
    let sign = 1.0f32.copysign(n.z);
    let a = -1.0 / (sign + n.z);
    let b = n.x * n.y * a;
    (Vec3::new(1.0 + sign * n.x * n.x * a, sign * b, -sign * n.x), Vec3::new(b, sign + n.y * n.y * a, -n.y))
}

/// A direction in the cone of half-angle θmax about unit `axis`, uniform in solid angle,
/// from u ∈ [0,1)²: cos θ = 1 − u₀(1 − cos θmax), φ = 2πu₁ (pbrt-v4 §A.5.4,
/// `SampleUniformCone`). Its density is 1 / (2π(1 − cos θmax)).
#[must_use]
pub fn uniform_cone(axis: Vec3, cos_theta_max: f32, u: Vec2) -> Vec3 {
    let cos_theta = 1.0 - u.x * (1.0 - cos_theta_max);
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    let phi = 2.0 * PI * u.y;
    let (t, b) = orthonormal_basis(axis);
    (t * (sin_theta * phi.cos()) + b * (sin_theta * phi.sin()) + axis * cos_theta).normalize()
}

/// Barycentrics (b₀, b₁) of a point uniform in area over a triangle, from u ∈ [0, 1)²:
/// b₀ = 1 − √u₀, b₁ = u₁·√u₀ (Turk 1990, "Generating Random Points in Triangles",
/// *Graphics Gems*; pbrt-v3 §13.6.5, `UniformSampleTriangle`). The point is b₀·p₀ + b₁·p₁ + (1 − b₀ − b₁)·p₂.
#[must_use]
pub fn uniform_triangle(u: Vec2) -> (f32, f32) {
    let su0 = u.x.sqrt();
    (1.0 - su0, u.y * su0)
}

/// The error function, to within 1.5·10⁻⁷ (Abramowitz & Stegun, *Handbook of
/// Mathematical Functions*, 1964, eq. 7.1.26).
#[must_use]
pub fn erf(x: f32) -> f32 {
    const P: f64 = 0.327_591_1;
    const A: [f64; 5] = [0.254_829_592, -0.284_496_736, 1.421_413_741, -1.453_152_027, 1.061_405_429];
    let z = f64::from(x).abs();
    let t = 1.0 / (1.0 + P * z);
    let poly = t * (A[0] + t * (A[1] + t * (A[2] + t * (A[3] + t * A[4]))));
    let y = 1.0 - poly * (-z * z).exp();
    (if x >= 0.0 { y } else { -y }) as f32
}

/// The inverse error function, by Giles' single-precision approximation (Giles 2010,
/// "Approximating the erfinv function", *GPU Computing Gems*, Jade ed., ch. 10),
/// polished with one Newton step on [`erf`].
#[must_use]
#[allow(clippy::excessive_precision, reason = "the coefficients as Giles published them")]
pub fn erf_inv(x: f32) -> f32 {
    let x = x.clamp(-0.999_999_9, 0.999_999_9);
    let mut w = -((1.0 - x) * (1.0 + x)).ln();
    let p = if w < 5.0 {
        w -= 2.5;
        let mut p = 2.810_226_36e-08;
        for c in [
            3.432_739_39e-07,
            -3.523_387_7e-06,
            -4.391_506_54e-06,
            0.000_218_580_87,
            -0.001_253_725_03,
            -0.004_177_681_64,
            0.246_640_727,
            1.501_409_41,
        ] {
            p = c + p * w;
        }
        p
    } else {
        w = w.sqrt() - 3.0;
        let mut p = -0.000_200_214_257;
        for c in [
            0.000_100_950_558,
            0.001_349_343_22,
            -0.003_673_428_44,
            0.005_739_507_73,
            -0.007_622_461_3,
            0.009_438_870_47,
            1.001_674_06,
            2.832_976_82,
        ] {
            p = c + p * w;
        }
        p
    };
    let y = p * x;
    // One Newton step: y ← y − (erf(y) − x) / (2/√π · e^(−y²)).
    let dy = (erf(y) - x) / (std::f32::consts::FRAC_2_SQRT_PI * (-y * y).exp());
    if dy.is_finite() { y - dy } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rng_is_deterministic_and_uniform() {
        let mut a = Rng::for_pixel_sample(3, 4, 5, 0);
        let mut b = Rng::for_pixel_sample(3, 4, 5, 0);
        let xs: Vec<f32> = (0..10_000).map(|_| a.next_f32()).collect();
        assert!(xs.iter().all(|&x| (0.0..1.0).contains(&x) && x == b.next_f32()));
        let mean = xs.iter().sum::<f32>() / xs.len() as f32;
        assert!((mean - 0.5).abs() < 0.01, "{mean}");
        let mut c = Rng::for_pixel_sample(4, 3, 5, 0);
        assert_ne!(xs[0], c.next_f32(), "pixels (3,4) and (4,3) differ");
    }

    #[test]
    fn stratified_samples_fill_distinct_cells() {
        for n in [1u32, 2, 4, 5, 9, 16] {
            let cells: std::collections::HashSet<(u32, u32)> = (0..n)
                .map(|i| {
                    let p = stratified(i, n, Vec2::splat(0.5));
                    assert!(p.x < 1.0 && p.y < 1.0 && p.x >= 0.0 && p.y >= 0.0);
                    ((p.x * 100.0) as u32, (p.y * 100.0) as u32)
                })
                .collect();
            assert_eq!(cells.len(), n as usize);
        }
    }

    #[test]
    fn a_cell_is_the_quotient_by_the_grid_to_the_bit() {
        let mut r = Rng::new(11, 5);
        let edges = [0.0, f32::MIN_POSITIVE, 0.5, 1.0 - f32::EPSILON, 1.0 - f32::EPSILON / 2.0];
        for n in [1u32, 2, 3, 4, 5, 9, 16, 17, 32, 64, 256, 1000] {
            let strata = Strata::new(n);
            let (cols, rows) = (strata.cols as f32, strata.rows as f32);
            for i in 0..n {
                for k in 0..40 {
                    let jitter = if k < 25 { Vec2::new(edges[k % 5], edges[k / 5]) } else { r.next_vec2() };
                    let (col, row) =
                        ((i % strata.cols) as f32, (i / strata.cols).min(strata.rows - 1) as f32);
                    let want = Vec2::new((col + jitter.x) / cols, (row + jitter.y) / rows)
                        .min(Vec2::splat(1.0 - f32::EPSILON / 2.0));
                    let got = strata.cell(i, jitter);
                    assert_eq!(
                        (got.x.to_bits(), got.y.to_bits()),
                        (want.x.to_bits(), want.y.to_bits()),
                        "n {n}, i {i}"
                    );
                }
            }
        }
    }

    #[test]
    fn the_strata_walk_gives_the_cells_of_their_indices_to_the_bit() {
        let mut r = Rng::new(7, 3);
        for n in 1u32..=70 {
            let strata = Strata::new(n);
            for (i, stratum) in (0..2 * n + 3).zip(strata.walk()) {
                let jitter = r.next_vec2();
                let (a, b) = (strata.cell(i, jitter), strata.cell_at(stratum, jitter));
                assert_eq!((a.x.to_bits(), a.y.to_bits()), (b.x.to_bits(), b.y.to_bits()), "n {n}, i {i}");
            }
        }
    }

    #[test]
    fn cone_samples_stay_in_the_cone() {
        let axis = Vec3::new(0.3, -0.5, 0.8).normalize();
        let mut r = Rng::new(1, 2);
        for _ in 0..1000 {
            let d = uniform_cone(axis, 0.9, r.next_vec2());
            assert!((d.length() - 1.0).abs() < 1e-5 && d.dot(axis) >= 0.9 - 1e-5);
        }
        let (t, b) = orthonormal_basis(axis);
        assert!(t.dot(axis).abs() < 1e-6 && b.dot(axis).abs() < 1e-6 && t.dot(b).abs() < 1e-6);
    }

    #[test]
    fn erf_and_its_inverse() {
        // Reference values of erf (Abramowitz & Stegun, table 7.1).
        for (x, e) in [
            (0.0f32, 0.0f32),
            (0.5, 0.520_499_9),
            (1.0, 0.842_700_8),
            (2.0, 0.995_322_3),
            (-1.0, -0.842_700_8),
        ] {
            assert!((erf(x) - e).abs() < 3e-7, "erf({x}) = {}", erf(x));
        }
        for x in [-0.99f32, -0.5, 0.0, 0.1, 0.7, 0.999] {
            assert!((erf(erf_inv(x)) - x).abs() < 1e-5, "{x}");
        }
    }
}
