//! `render --light-samples N`: every area light traces N shadow rays per shading point,
//! whatever the scene says.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::{repo, stderr, temp_dir, whitted};

/// The shadow rays the render summary reports, in millions.
fn shadow_rays(extra: &[&str]) -> f64 {
    let out = temp_dir("light_samples").join(format!("c{}.pfm", extra.len()));
    let mut args = vec!["render", "scenes/pbrt/cornell-box/scene-v4.pbrt", "--size", "128x128", "--spp", "4"];
    args.extend_from_slice(extra);
    args.extend_from_slice(&["-o", out.to_str().unwrap()]);
    let o = whitted(&args, &repo());
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let line =
        err.lines().find(|l| l.contains(" M shadow")).unwrap_or_else(|| panic!("no ray summary in {err}"));
    let before = line.split(" M shadow").next().unwrap();
    before.rsplit(['(', ',', ' ']).find(|s| !s.is_empty()).unwrap().parse().unwrap()
}

#[test]
fn light_samples_sets_the_shadow_rays_of_every_area_light() {
    // The Cornell box's one area light has 16 samples; 128x128 at 4 spp hits the box with
    // every camera ray, so 1 sample per hit traces a sixteenth of the shadow rays.
    let default = shadow_rays(&[]);
    let one = shadow_rays(&["--light-samples", "1"]);
    let four = shadow_rays(&["--light-samples", "4"]);
    assert!(one > 0.0 && default > 10.0 * one, "{default} vs {one}");
    assert!((four / one - 4.0).abs() < 0.1, "{four} vs {one}");
}

#[test]
fn light_samples_out_of_range_is_a_usage_error() {
    for n in ["0", "4097", "many"] {
        let o = whitted(&["render", "--light-samples", n, "-o", "x.png"], &repo());
        assert_eq!(o.status.code(), Some(2), "{n}: {}", stderr(&o));
        assert!(stderr(&o).contains("--light-samples"), "{}", stderr(&o));
    }
}
