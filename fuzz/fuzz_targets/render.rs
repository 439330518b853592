//! Parse a TOML scene, then render it at 6×4 with one sample: whatever a scene file says,
//! the renderer does not panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use std::path::Path;
use whitted_accel::{AccelKind, BuildParams, build};
use whitted_render::{RenderOptions, render};

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else { return };
    let Ok(loaded) = whitted_formats::parse_scene(text, Path::new("/nonexistent/fuzz.toml")) else { return };
    let mut b = loaded.builder;
    b.film.width = 6;
    b.film.height = 4;
    b.film.samples_per_pixel = 1;
    b.settings.max_depth = b.settings.max_depth.min(4);
    let Ok(scene) = b.build() else { return };
    // Keep the work per input bounded: scenes with many area-light samples are cut down.
    if scene.primitives().len() > 10_000 || scene.lights().iter().map(|l| u64::from(l.sample_count())).sum::<u64>() > 256 {
        return;
    }
    for kind in [AccelKind::Bvh, AccelKind::KdTree, AccelKind::Grid] {
        let accel = build(kind, scene.primitives().clone(), &BuildParams::default());
        let _ = render(&scene, accel.as_ref(), &RenderOptions::default(), &|_| {});
    }
});
