//! Parallel tiled rendering.
//!
//! The image is cut into square tiles rendered in parallel with rayon on the current
//! thread pool (install a local pool to choose the thread count). Each pixel's samples
//! draw from random streams seeded by the pixel and the sample index, so the image is
//! bit-identical for every thread count, tile size and crop.

use crate::error::SceneError;
use crate::film::{CropWindow, Film, FilterSampler};
use crate::integrator::{RayCounts, Whitted};
use crate::sampling::{PixelStreams, Strata};
use crate::scene::Scene;
use glam::{Vec2, Vec3};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};
use whitted_accel::Accel;

/// How to cut up and run a render.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct RenderOptions {
    /// Render only this rectangle of the full image.
    pub crop: Option<CropWindow>,
    /// Tile side in pixels.
    pub tile_size: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { crop: None, tile_size: 16 }
    }
}

/// What a render did.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RenderStats {
    /// Rays traced by kind.
    pub rays: RayCounts,
    /// Wall-clock time of the render (not of the acceleration structure build).
    pub elapsed: Duration,
    /// Pixels rendered.
    pub pixels: u64,
    /// Samples whose radiance was not finite and were counted as black.
    pub non_finite_samples: u64,
}

impl RenderStats {
    /// Rays per second over the render.
    #[must_use]
    pub fn rays_per_second(&self) -> f64 {
        let s = self.elapsed.as_secs_f64();
        if s > 0.0 { self.rays.total() as f64 / s } else { 0.0 }
    }
}

/// The tiles of `window`, row by row.
#[must_use]
pub fn tiles(window: CropWindow, tile_size: u32) -> Vec<CropWindow> {
    let ts = tile_size.max(1);
    let mut out = Vec::new();
    for y0 in (window.y0..window.y1).step_by(ts as usize) {
        for x0 in (window.x0..window.x1).step_by(ts as usize) {
            out.push(CropWindow { x0, y0, x1: (x0 + ts).min(window.x1), y1: (y0 + ts).min(window.y1) });
        }
    }
    out
}

/// Computes every pixel of `window` with `pixel(x, y, counts)` in parallel tiles; returns
/// the values row by row from the window's top-left corner, and the rays counted.
/// `progress` is called with the number of pixels finished so far.
pub fn render_tiles<T, F>(
    window: CropWindow,
    tile_size: u32,
    progress: &(dyn Fn(u64) + Sync),
    pixel: F,
) -> (Vec<T>, RayCounts)
where
    T: Copy + Default + Send,
    F: Fn(u32, u32, &mut RayCounts) -> T + Sync,
{
    let done = AtomicU64::new(0);
    let results: Vec<(CropWindow, Vec<T>, RayCounts)> = tiles(window, tile_size)
        .into_par_iter()
        .map(|tile| {
            let mut counts = RayCounts::default();
            let mut px = Vec::with_capacity(tile.width() as usize * tile.height() as usize);
            for y in tile.y0..tile.y1 {
                for x in tile.x0..tile.x1 {
                    px.push(pixel(x, y, &mut counts));
                }
            }
            let n = done.fetch_add(px.len() as u64, Ordering::Relaxed) + px.len() as u64;
            progress(n);
            (tile, px, counts)
        })
        .collect();
    let width = window.width() as usize;
    let mut out = vec![T::default(); width * window.height() as usize];
    let mut total = RayCounts::default();
    for (tile, px, counts) in results {
        total += counts;
        let tw = tile.width() as usize;
        for (row, chunk) in px.chunks(tw).enumerate() {
            let start = (tile.y0 - window.y0) as usize * width + row * width + (tile.x0 - window.x0) as usize;
            out[start..start + tw].copy_from_slice(chunk);
        }
    }
    (out, total)
}

/// [`render_tiles`] for colours, assembled into a film.
pub fn render_pixels<F>(
    window: CropWindow,
    tile_size: u32,
    progress: &(dyn Fn(u64) + Sync),
    pixel: F,
) -> (Film, RayCounts)
where
    F: Fn(u32, u32, &mut RayCounts) -> Vec3 + Sync,
{
    let (pixels, counts) = render_tiles(window, tile_size, progress, pixel);
    let film = Film::from_pixels(window, pixels).unwrap_or_else(|| Film::new(window));
    (film, counts)
}

/// Renders `scene` with the Whitted integrator, answering ray queries with `accel`.
///
/// # Errors
/// A crop window outside the image.
pub fn render(
    scene: &Scene,
    accel: &dyn Accel,
    options: &RenderOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(Film, RenderStats), SceneError> {
    let window = options.crop.unwrap_or_else(|| scene.film.full_window());
    scene.film.check_crop(&window)?;
    let start = Instant::now();
    let integrator = Whitted::new(scene, accel);
    let film_settings = scene.film;
    let filter = FilterSampler::new(film_settings.filter);
    let spp = film_settings.samples_per_pixel;
    let strata = Strata::new(spp);
    let camera = scene.camera.film_rays(film_settings.width, film_settings.height);
    let seed = scene.settings.seed;
    let non_finite = AtomicU64::new(0);
    let (film, rays) = render_pixels(window, options.tile_size, progress, |x, y, counts| {
        let mut sum = Vec3::ZERO;
        let streams = PixelStreams::new(x, y, seed);
        for (s, stratum) in (0..spp).zip(strata.walk()) {
            let mut rng = streams.sample(s);
            let u = strata.cell_at(stratum, rng.next_vec2());
            let film_point = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + filter.sample_offset(u);
            let ray = camera.sample_ray(film_point, || rng.next_vec2());
            let l = integrator.radiance(&ray, &mut rng, counts);
            if l.is_finite() {
                sum += l;
            } else {
                non_finite.fetch_add(1, Ordering::Relaxed);
            }
        }
        sum / spp as f32
    });
    let stats = RenderStats {
        rays,
        elapsed: start.elapsed(),
        pixels: u64::from(window.width()) * u64::from(window.height()),
        non_finite_samples: non_finite.into_inner(),
    };
    Ok((film, stats))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tiles_cover_the_window_once() {
        let w = CropWindow { x0: 3, y0: 2, x1: 40, y1: 19 };
        let ts = tiles(w, 16);
        let area: u32 = ts.iter().map(|t| t.width() * t.height()).sum();
        assert_eq!(area, w.width() * w.height());
        assert!(ts.iter().all(|t| t.x0 >= w.x0 && t.x1 <= w.x1 && t.y0 >= w.y0 && t.y1 <= w.y1));
    }

    #[test]
    fn pixels_land_where_they_belong() {
        let w = CropWindow { x0: 5, y0: 1, x1: 27, y1: 20 };
        let (film, _) = render_pixels(w, 7, &|_| {}, |x, y, _| Vec3::new(x as f32, y as f32, 0.0));
        for y in 0..film.height() {
            for x in 0..film.width() {
                assert_eq!(film.pixel(x, y), Vec3::new((x + 5) as f32, (y + 1) as f32, 0.0));
            }
        }
    }
}
