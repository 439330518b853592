//! Golden images: small renders of every shipped scene, compared with the committed
//! references in `tests/golden/`, and bit-identical for 1 and 2 threads.
//!
//! Tolerance: in 8-bit sRGB, at most 0.5 % of the channel values may differ from the
//! reference by more than 2 codes, and the mean absolute difference must stay under 0.25
//! codes. (Renders are deterministic, so on the machine that made the references the
//! difference is zero; the tolerance absorbs libm differences between platforms.)
//!
//! To accept a deliberate change: `WHITTED_BLESS=1 cargo test --release --test golden`,
//! then look at the new images before committing them.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

use std::path::{Path, PathBuf};
use whitted_accel::{BuildParams, build};
use whitted_formats::image_io::{read_png_rgb8, srgb8_bytes};
use whitted_formats::{load_scene, write_image};
use whitted_render::{Film, RenderOptions, render};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Renders `scene` at `width` pixels wide (the height keeps the scene's aspect ratio) with
/// `spp` samples on a pool of `threads`.
fn render_small(scene: &str, width: u32, spp: u32, threads: usize) -> Film {
    let loaded = load_scene(&repo().join("scenes").join(scene)).unwrap();
    let mut b = loaded.builder;
    let aspect = b.film.height as f32 / b.film.width as f32;
    b.film.width = width;
    b.film.height = ((width as f32 * aspect).round() as u32).max(1);
    b.film.samples_per_pixel = spp;
    let scene = b.build().unwrap();
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| {
        let accel = build(scene.settings.accel, scene.primitives().clone(), &BuildParams::default());
        render(&scene, accel.as_ref(), &RenderOptions { crop: None, tile_size: 8 }, &|_| {}).unwrap().0
    })
}

fn check_golden(scene: &str, width: u32, spp: u32) {
    let one = render_small(scene, width, spp, 1);
    let two = render_small(scene, width, spp, 2);
    assert!(one.pixels() == two.pixels(), "{scene}: 1 and 2 threads differ");

    let reference = repo().join("crates/cli/tests/golden").join(Path::new(scene).with_extension("png"));
    if std::env::var_os("WHITTED_BLESS").is_some() {
        write_image(&reference, one.width(), one.height(), one.pixels(), 0.0).unwrap();
        return;
    }
    let (w, h, expected) =
        read_png_rgb8(&reference).unwrap_or_else(|e| panic!("{e} (run with WHITTED_BLESS=1 to create it)"));
    assert_eq!((w, h), (one.width(), one.height()), "{scene}: size differs from the reference");
    let actual = srgb8_bytes(one.pixels(), 0.0);
    let diffs: Vec<u32> = actual.iter().zip(&expected).map(|(a, b)| u32::from(a.abs_diff(*b))).collect();
    let big = diffs.iter().filter(|&&d| d > 2).count();
    let mean = diffs.iter().sum::<u32>() as f64 / diffs.len() as f64;
    if big * 200 > diffs.len() || mean > 0.25 {
        let out = std::env::temp_dir().join(Path::new(scene).with_extension("actual.png"));
        write_image(&out, one.width(), one.height(), one.pixels(), 0.0).unwrap();
        panic!(
            "{scene}: {big} of {} channel values differ by more than 2 codes, mean difference {mean:.3}; \
             this render is at {}",
            diffs.len(),
            out.display()
        );
    }
}

#[test]
fn whitted_scene_matches_its_reference() {
    check_golden("whitted.toml", 96, 4);
}

#[test]
fn cornell_scene_matches_its_reference() {
    check_golden("cornell.toml", 64, 2);
}

#[test]
fn bunny_scene_matches_its_reference() {
    check_golden("bunny.toml", 80, 1);
}

#[test]
fn teapot_scene_matches_its_reference() {
    check_golden("teapot.toml", 80, 1);
}
