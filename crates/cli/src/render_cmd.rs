//! `whitted render`.

use crate::args::{RenderArgs, build_params};
use crate::scene_input::{default_output, load, pool};
use anyhow::{Context, Result};
use std::time::Instant;
use whitted_accel::build;
use whitted_formats::{ImageFormat, write_image};
use whitted_render::{RenderOptions, render, render_aov};

pub fn run(a: &RenderArgs) -> Result<()> {
    let params = build_params(&a.params)?;
    let loaded = load(a.scene.as_deref())?;
    let mut b = loaded.builder;
    if let Some(spp) = a.spp {
        b.film.samples_per_pixel = spp;
    }
    if let Some((w, h)) = a.size {
        b.film.width = w;
        b.film.height = h;
    }
    if let Some(d) = a.max_depth {
        b.settings.max_depth = d;
    }
    if let Some(k) = a.accel {
        b.settings.accel = k;
    }
    if let Some(t) = a.triangle_test {
        b.settings.triangle_test = t;
    }
    let scene = b.build()?;
    if let Some(crop) = &a.crop {
        scene.film.check_crop(crop)?;
    }
    let exposure = a.exposure.unwrap_or(loaded.exposure);
    if !exposure.is_finite() {
        anyhow::bail!("the exposure must be a finite number of stops, got {exposure}");
    }
    let mut out =
        a.output.clone().unwrap_or_else(|| default_output(a.scene.as_deref(), loaded.output.as_deref()));
    if let (Some(aov), None) = (a.aov, &a.output) {
        // whitted.png → whitted-cost.png
        let stem = out.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
        out.set_file_name(format!("{stem}-{}.png", aov.name()));
    }
    if let Some(scale) = a.cost_scale
        && !(scale > 0.0 && scale.is_finite())
    {
        anyhow::bail!("the cost scale must be a positive number, got {scale}");
    }
    ImageFormat::from_path(&out)?;

    let pool = pool(a.threads)?;
    let build_start = Instant::now();
    let accel = pool.install(|| build(scene.settings.accel, scene.primitives().clone(), &params));
    let build_time = build_start.elapsed();

    let window = a.crop.unwrap_or_else(|| scene.film.full_window());
    let pixels = u64::from(window.width()) * u64::from(window.height());
    let bar = crate::progress::bar(pixels, "rendering", a.quiet);
    let options = RenderOptions { crop: a.crop, tile_size: a.tile_size };
    if let Some(aov) = a.aov {
        let start = Instant::now();
        let (image, counts) = pool
            .install(|| render_aov(&scene, accel.as_ref(), aov, &options, &|done| bar.set_position(done)))?;
        bar.finish_and_clear();
        whitted_formats::heatmap::write_aov(&out, &image, a.cost_scale).context("cannot write the image")?;
        if !a.quiet {
            eprintln!(
                "{} of {}x{} with {} in {:.3} s ({:.3} M rays); wrote {}",
                aov.name(),
                image.window.width(),
                image.window.height(),
                accel.kind(),
                start.elapsed().as_secs_f64(),
                counts.total() as f64 * 1e-6,
                out.display()
            );
        }
        return Ok(());
    }
    let (film, stats) =
        pool.install(|| render(&scene, accel.as_ref(), &options, &|done| bar.set_position(done)))?;
    bar.finish_and_clear();

    write_image(&out, film.width(), film.height(), film.pixels(), exposure)
        .context("cannot write the image")?;
    if !a.quiet {
        let r = stats.rays;
        eprintln!(
            "rendered {}x{} at {} spp with {} ({} primitives, built in {:.3} s) on {} threads in {:.3} s",
            film.width(),
            film.height(),
            scene.film.samples_per_pixel,
            accel.kind(),
            scene.primitives().len(),
            build_time.as_secs_f64(),
            pool.current_num_threads(),
            stats.elapsed.as_secs_f64(),
        );
        eprintln!(
            "{:.3} M rays ({:.3} M camera, {:.3} M shadow, {:.3} M reflected, {:.3} M refracted): {:.2} M rays/s",
            r.total() as f64 * 1e-6,
            r.camera as f64 * 1e-6,
            r.shadow as f64 * 1e-6,
            r.reflection as f64 * 1e-6,
            r.refraction as f64 * 1e-6,
            stats.rays_per_second() * 1e-6,
        );
        if stats.non_finite_samples > 0 {
            eprintln!(
                "warning: {} samples had non-finite radiance and were counted as black",
                stats.non_finite_samples
            );
        }
        eprintln!("wrote {}", out.display());
    }
    Ok(())
}
