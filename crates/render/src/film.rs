//! The film: image size, samples per pixel, the reconstruction filter, and the linear
//! float pixels a render accumulates.

use crate::error::SceneError;
use crate::sampling::{erf, erf_inv};
use glam::{Vec2, Vec3};

/// The largest width or height accepted.
pub const MAX_IMAGE_SIDE: u32 = 32_768;
/// The largest pixel count accepted (16384²): refused before anything is allocated.
pub const MAX_IMAGE_PIXELS: u64 = 1 << 28;
/// The largest number of samples per pixel accepted.
pub const MAX_SAMPLES_PER_PIXEL: u32 = 1 << 16;

/// The pixel reconstruction filter.
///
/// Filters are applied by importance sampling (pbrt-v4 §8.8.2): each sample's position
/// about the pixel centre is drawn from the filter's own distribution, so every sample
/// carries the same weight and contributes to its own pixel only. Tiles therefore need
/// no borders and a crop is exactly the same pixels as the full image.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Filter {
    /// Uniform over a square of half-width `radius` (0.5 covers the pixel exactly).
    Box {
        /// Half-width in pixels.
        radius: f32,
    },
    /// A Gaussian of standard deviation `sigma`, truncated at `radius`.
    Gaussian {
        /// Truncation radius in pixels.
        radius: f32,
        /// Standard deviation in pixels.
        sigma: f32,
    },
}

impl Default for Filter {
    fn default() -> Self {
        Self::Box { radius: 0.5 }
    }
}

impl std::fmt::Display for Filter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Box { radius } => write!(f, "box (radius {radius})"),
            Self::Gaussian { radius, sigma } => write!(f, "gaussian (radius {radius}, sigma {sigma})"),
        }
    }
}

impl Filter {
    /// Checks that radius and sigma are positive and at most 8 pixels.
    ///
    /// # Errors
    /// A value out of range.
    pub fn validate(&self) -> Result<(), SceneError> {
        let ok = |x: f32| x.is_finite() && x > 0.0 && x <= 8.0;
        match *self {
            Self::Box { radius } if !ok(radius) => {
                Err(SceneError::Film(format!("box filter radius must be in (0, 8], got {radius}")))
            }
            Self::Gaussian { radius, sigma } if !(ok(radius) && ok(sigma)) => Err(SceneError::Film(format!(
                "gaussian filter radius and sigma must be in (0, 8], got {radius} and {sigma}"
            ))),
            _ => Ok(()),
        }
    }

    /// The offset from the pixel centre of a sample drawn from the filter with
    /// u ∈ [0, 1)², by inversion of each axis' distribution (the filter is separable).
    #[must_use]
    pub fn sample_offset(&self, u: Vec2) -> Vec2 {
        match *self {
            Self::Box { radius } => (2.0 * u - Vec2::ONE) * radius,
            Self::Gaussian { radius, sigma } => {
                // The truncated normal's inverse CDF: x = σ√2·erf⁻¹(e₀ + u(e₁ − e₀)) with
                // e₁ = −e₀ = erf(r/(σ√2)).
                let s = sigma * std::f32::consts::SQRT_2;
                let e = erf(radius / s);
                let inv = |u: f32| (s * erf_inv(e * (2.0 * u - 1.0))).clamp(-radius, radius);
                Vec2::new(inv(u.x), inv(u.y))
            }
        }
    }
}

/// Intervals of the tabulated inverse CDF of a Gaussian filter: cubic Hermite
/// interpolation between its 2049 exact values and slopes (16 KiB) places a sample within
/// 2e-5 pixels of the exact inversion (the test below measures it; 1025 values gave
/// 1.8e-4, 4097 gave 3e-6). The table was 8193 values interpolated linearly (1.3e-4), 32
/// KiB: the whole of a first-level data cache, so the lookups of the camera samples
/// missed it (cachegrind, the Cornell box at 128², 16 spp: 0.83 first-level misses per
/// camera sample with that table, 0.26 with this one).
const FILTER_TABLE: usize = 2048;

/// A filter prepared for sampling once per render: the Gaussian's inverse CDF is
/// tabulated from the exact inversion and interpolated, instead of an `erf` and an
/// `erf⁻¹` per sample and axis (pbrt-v4 §8.8 tabulates its filters for sampling the
/// same way). The table depends only on the filter, so every thread, tile and machine
/// draws the same offsets.
#[derive(Clone, Debug)]
pub struct FilterSampler {
    filter: Filter,
    /// For i = 0 ..= FILTER_TABLE, x(uᵢ) and h·x′(uᵢ) at uᵢ = i·h, h = 1 / FILTER_TABLE,
    /// interleaved, so an interval's four values are adjacent (empty for a box filter).
    inverse_cdf: Vec<[f32; 2]>,
}

impl FilterSampler {
    /// The sampler of `filter`.
    #[must_use]
    pub fn new(filter: Filter) -> Self {
        let inverse_cdf = match filter {
            Filter::Box { .. } => Vec::new(),
            Filter::Gaussian { radius, sigma } => {
                // x = s·erf⁻¹(e·(2u − 1)), s = σ√2, e = erf(r/s) (`Filter::sample_offset`),
                // so x′(u) = 2e·s·(√π/2)·exp((x/s)²) (d/dz erf⁻¹(z) = (√π/2)·exp(erf⁻¹(z)²)).
                let s = f64::from(sigma) * std::f64::consts::SQRT_2;
                let e = f64::from(erf((f64::from(radius) / s) as f32));
                let h = 1.0 / FILTER_TABLE as f64;
                (0..=FILTER_TABLE)
                    .map(|i| {
                        let x = filter.sample_offset(Vec2::splat(i as f32 / FILTER_TABLE as f32)).x;
                        let slope = e * s * std::f64::consts::PI.sqrt() * (f64::from(x) / s).powi(2).exp();
                        [x, (h * slope) as f32]
                    })
                    .collect()
            }
        };
        Self { filter, inverse_cdf }
    }

    /// [`Filter::sample_offset`], from the table.
    #[must_use]
    #[inline(always)]
    pub fn sample_offset(&self, u: Vec2) -> Vec2 {
        if self.inverse_cdf.is_empty() {
            return self.filter.sample_offset(u);
        }
        let axis = |u: f32| {
            let t = u.clamp(0.0, 1.0) * FILTER_TABLE as f32;
            // Through `u32`: the same index for t in [0, FILTER_TABLE] (and NaN), where a
            // saturating conversion to `usize` takes a dozen instructions on x86-64.
            let i = (t as u32 as usize).min(FILTER_TABLE - 1);
            let f = t - i as f32;
            let ([a, ma], [b, mb]) = (self.inverse_cdf[i], self.inverse_cdf[i + 1]);
            // The cubic Hermite polynomial through (0, a) and (1, b) with slopes ma and
            // mb, in Horner form.
            let c2 = 3.0 * (b - a) - 2.0 * ma - mb;
            let c3 = 2.0 * (a - b) + ma + mb;
            a + f * (ma + f * (c2 + f * c3))
        };
        Vec2::new(axis(u.x), axis(u.y))
    }
}

/// A rectangle of pixels [x0, x1) × [y0, y1) of the full image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct CropWindow {
    /// First column.
    pub x0: u32,
    /// First row.
    pub y0: u32,
    /// One past the last column.
    pub x1: u32,
    /// One past the last row.
    pub y1: u32,
}

impl CropWindow {
    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.x1 - self.x0
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.y1 - self.y0
    }
}

/// Image size, sampling and filtering.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FilmSettings {
    /// Width of the full image in pixels.
    pub width: u32,
    /// Height of the full image in pixels.
    pub height: u32,
    /// Camera samples per pixel, stratified.
    pub samples_per_pixel: u32,
    /// The reconstruction filter.
    pub filter: Filter,
}

impl Default for FilmSettings {
    fn default() -> Self {
        Self { width: 640, height: 480, samples_per_pixel: 4, filter: Filter::default() }
    }
}

impl FilmSettings {
    /// Checks sizes against [`MAX_IMAGE_SIDE`] and [`MAX_IMAGE_PIXELS`], the sample count
    /// and the filter.
    ///
    /// # Errors
    /// A value out of range.
    pub fn validate(&self) -> Result<(), SceneError> {
        let (w, h) = (self.width, self.height);
        if w == 0 || h == 0 {
            return Err(SceneError::Film(format!("image size must be positive, got {w}x{h}")));
        }
        if w > MAX_IMAGE_SIDE || h > MAX_IMAGE_SIDE || u64::from(w) * u64::from(h) > MAX_IMAGE_PIXELS {
            return Err(SceneError::Film(format!(
                "image size {w}x{h} is too large (at most {MAX_IMAGE_SIDE} per side and {MAX_IMAGE_PIXELS} pixels)"
            )));
        }
        if self.samples_per_pixel == 0 || self.samples_per_pixel > MAX_SAMPLES_PER_PIXEL {
            return Err(SceneError::Film(format!(
                "samples per pixel must be between 1 and {MAX_SAMPLES_PER_PIXEL}, got {}",
                self.samples_per_pixel
            )));
        }
        self.filter.validate()
    }

    /// Checks that `crop` is a non-empty rectangle inside the image.
    ///
    /// # Errors
    /// A crop outside the image or empty.
    pub fn check_crop(&self, crop: &CropWindow) -> Result<(), SceneError> {
        if crop.x0 >= crop.x1 || crop.y0 >= crop.y1 || crop.x1 > self.width || crop.y1 > self.height {
            return Err(SceneError::Film(format!(
                "crop {},{},{},{} must be a non-empty rectangle inside the {}x{} image",
                crop.x0, crop.y0, crop.x1, crop.y1, self.width, self.height
            )));
        }
        Ok(())
    }

    /// The whole image as a crop window.
    #[must_use]
    pub fn full_window(&self) -> CropWindow {
        CropWindow { x0: 0, y0: 0, x1: self.width, y1: self.height }
    }
}

/// Linear RGB pixels of a rectangle of the image, row by row from the top.
#[derive(Clone, Debug, PartialEq)]
pub struct Film {
    window: CropWindow,
    pixels: Vec<Vec3>,
}

impl Film {
    /// A black film covering `window`.
    #[must_use]
    pub fn new(window: CropWindow) -> Self {
        Self { window, pixels: vec![Vec3::ZERO; window.width() as usize * window.height() as usize] }
    }

    /// A film from pixels, `None` when the count does not match the window.
    #[must_use]
    pub fn from_pixels(window: CropWindow, pixels: Vec<Vec3>) -> Option<Self> {
        (pixels.len() == window.width() as usize * window.height() as usize)
            .then_some(Self { window, pixels })
    }

    /// The rectangle of the full image this film holds.
    #[must_use]
    pub fn window(&self) -> CropWindow {
        self.window
    }

    /// Width in pixels.
    #[must_use]
    pub fn width(&self) -> u32 {
        self.window.width()
    }

    /// Height in pixels.
    #[must_use]
    pub fn height(&self) -> u32 {
        self.window.height()
    }

    /// The pixels, row by row from the top.
    #[must_use]
    pub fn pixels(&self) -> &[Vec3] {
        &self.pixels
    }

    /// Mutable pixels, row by row from the top.
    pub fn pixels_mut(&mut self) -> &mut [Vec3] {
        &mut self.pixels
    }

    /// The pixel at (x, y) relative to the window's corner.
    ///
    /// # Panics
    /// Outside the film.
    #[must_use]
    pub fn pixel(&self, x: u32, y: u32) -> Vec3 {
        self.pixels[y as usize * self.width() as usize + x as usize]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn oversized_and_empty_images_are_refused() {
        let huge = FilmSettings { width: 100_000, height: 100_000, ..FilmSettings::default() };
        assert!(huge.validate().unwrap_err().to_string().contains("too large"));
        let wide = FilmSettings { width: 40_000, height: 1, ..FilmSettings::default() };
        assert!(wide.validate().is_err());
        let empty = FilmSettings { width: 0, height: 10, ..FilmSettings::default() };
        assert!(empty.validate().is_err());
        let zero_spp = FilmSettings { samples_per_pixel: 0, ..FilmSettings::default() };
        assert!(zero_spp.validate().is_err());
        FilmSettings::default().validate().unwrap();
    }

    #[test]
    fn crops_must_lie_inside() {
        let f = FilmSettings { width: 10, height: 8, ..FilmSettings::default() };
        f.check_crop(&CropWindow { x0: 2, y0: 0, x1: 10, y1: 8 }).unwrap();
        assert!(f.check_crop(&CropWindow { x0: 2, y0: 0, x1: 11, y1: 8 }).is_err());
        assert!(f.check_crop(&CropWindow { x0: 2, y0: 3, x1: 2, y1: 8 }).is_err());
    }

    #[test]
    fn the_table_samples_the_gaussian_as_the_exact_inversion_does() {
        let f = Filter::Gaussian { radius: 1.5, sigma: 0.5 };
        let table = FilterSampler::new(f);
        let mut worst = 0.0f32;
        for i in 0..10_000 {
            let u = Vec2::new((i as f32 + 0.37) / 10_000.0, 1.0 - (i as f32 + 0.61) / 10_000.0);
            worst = worst.max((table.sample_offset(u) - f.sample_offset(u)).abs().max_element());
        }
        assert!(worst < 4e-5, "{worst}");
        assert!(worst > 0.0, "the table is used");
        assert_eq!(table.sample_offset(Vec2::ZERO), f.sample_offset(Vec2::ZERO));
        let b = Filter::Box { radius: 0.5 };
        assert_eq!(
            FilterSampler::new(b).sample_offset(Vec2::new(0.25, 0.75)),
            b.sample_offset(Vec2::new(0.25, 0.75))
        );
    }

    #[test]
    fn gaussian_samples_follow_the_truncated_normal() {
        let f = Filter::Gaussian { radius: 1.5, sigma: 0.5 };
        let n = 10_000;
        let xs: Vec<f32> =
            (0..n).map(|i| f.sample_offset(Vec2::splat((i as f32 + 0.5) / n as f32)).x).collect();
        assert!(xs.iter().all(|x| x.abs() <= 1.5));
        let mean = xs.iter().sum::<f32>() / n as f32;
        let var = xs.iter().map(|x| x * x).sum::<f32>() / n as f32;
        assert!(mean.abs() < 1e-3, "{mean}");
        // Truncation at 3σ removes little: the variance is just under σ² = 0.25.
        assert!((var - 0.2425).abs() < 0.005, "{var}");
        let b = Filter::Box { radius: 0.5 };
        assert_eq!(b.sample_offset(Vec2::ZERO), Vec2::splat(-0.5));
    }
}
