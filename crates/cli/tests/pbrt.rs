//! pbrt-v4 scenes: Bitterli's cornell-box and veach-mis render with the framing of their
//! Tungsten reference renders (the same objects at the same pixels), and malformed pbrt
//! input exits 1 with a located message.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::{repo, stderr, temp_dir, whitted};
use std::path::Path;

/// The primitive id seen through each pixel centre of `scene` at `w`×`h` (−1 on a miss).
fn prim_ids(scene: &Path, w: u32, h: u32, out_dir: &Path) -> Vec<f32> {
    let out = out_dir.join("prim.pfm");
    let size = format!("{w}x{h}");
    let args = [
        "render",
        scene.to_str().unwrap(),
        "--aov",
        "prim",
        "--size",
        &size,
        "--quiet",
        "-o",
        out.to_str().unwrap(),
    ];
    let o = whitted(&args, out_dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let (pw, ph, px) = whitted_formats::image_io::read_pfm(&out).unwrap();
    assert_eq!((pw, ph), (w, h));
    px.iter().map(|p| p.x).collect()
}

/// The reference render at `w`×`h`, as luminance in 0–255.
fn reference_luma(name: &str, w: u32, h: u32) -> Vec<f32> {
    let img = image::open(repo().join("scenes/pbrt").join(name).join("TungstenRender.png")).unwrap();
    let small = img.resize_exact(w, h, image::imageops::FilterType::Triangle).to_luma8();
    small.pixels().map(|p| f32::from(p.0[0])).collect()
}

/// The reference's edges: where the central-difference gradient of its luminance exceeds
/// `threshold`, widened by one pixel.
fn edges(luma: &[f32], w: usize, h: usize, threshold: f32) -> Vec<bool> {
    let at = |x: usize, y: usize| luma[y * w + x];
    let mut e = vec![false; w * h];
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            let gx = at(x + 1, y) - at(x - 1, y);
            let gy = at(x, y + 1) - at(x, y - 1);
            if gx.hypot(gy) > threshold {
                for (dx, dy) in [(0, 0), (1, 0), (0, 1), (2, 1), (1, 2)] {
                    let (xx, yy) = (x + dx - 1, y + dy - 1);
                    e[yy * w + xx] = true;
                }
            }
        }
    }
    e
}

/// The outline (pixels with a neighbour outside) of the pixels for which `inside` holds.
fn outline(ids: &[f32], w: usize, h: usize, inside: impl Fn(f32) -> bool) -> Vec<(usize, usize)> {
    let is = |x: usize, y: usize| inside(ids[y * w + x]);
    let mut out = Vec::new();
    for y in 1..h - 1 {
        for x in 1..w - 1 {
            if is(x, y) && (!is(x + 1, y) || !is(x - 1, y) || !is(x, y + 1) || !is(x, y - 1)) {
                out.push((x, y));
            }
        }
    }
    out
}

/// The fraction of `points`, moved by `f`, that fall on the reference's edges.
fn on_edges(
    points: &[(usize, usize)],
    e: &[bool],
    w: usize,
    h: usize,
    f: impl Fn(usize, usize) -> (usize, usize),
) -> f64 {
    let hits = points.iter().map(|&(x, y)| f(x, y)).filter(|&(x, y)| x < w && y < h && e[y * w + x]).count();
    hits as f64 / points.len().max(1) as f64
}

/// Our render puts the objects whose primitive ids satisfy `inside` where the reference
/// has their outlines: at least `min` of our outline pixels lie on the reference's edges,
/// and the same outline mirrored or moved by 4 pixels fits clearly worse (so the check can
/// tell a wrong framing).
fn check_framing(scene: &str, name: &str, w: u32, h: u32, inside: impl Fn(f32) -> bool, min: f64) {
    let dir = temp_dir(name);
    let ids = prim_ids(&repo().join(scene), w, h, &dir);
    let (wu, hu) = (w as usize, h as usize);
    let e = edges(&reference_luma(name, w, h), wu, hu, 6.0);
    let points = outline(&ids, wu, hu, inside);
    assert!(points.len() > 50, "{name}: {} outline pixels", points.len());
    let ours = on_edges(&points, &e, wu, hu, |x, y| (x, y));
    let mirrored = on_edges(&points, &e, wu, hu, |x, y| (wu - 1 - x, y));
    let shifted = on_edges(&points, &e, wu, hu, |x, y| (x + 4, y));
    let lowered = on_edges(&points, &e, wu, hu, |x, y| (x, y + 4));
    eprintln!(
        "{name}: outline on reference edges {ours:.3}; mirrored {mirrored:.3}, 4 px right {shifted:.3}, 4 px down {lowered:.3}"
    );
    assert!(ours >= min, "{name}: only {ours:.3} of the outline lies on the reference's edges");
    for (what, other) in [("mirrored", mirrored), ("moved right", shifted), ("moved down", lowered)] {
        assert!(
            ours - other >= 0.1,
            "{name}: the framing check cannot tell a {what} image ({other:.3} vs {ours:.3})"
        );
    }
}

#[test]
fn cornell_box_has_the_reference_framing() {
    // The two boxes: triangles 10–33 (after the floor, ceiling and three walls, two each).
    check_framing(
        "scenes/pbrt/cornell-box/scene-v4.pbrt",
        "cornell-box",
        128,
        128,
        |id| (10.0..=33.0).contains(&id),
        0.93,
    );
}

#[test]
fn veach_mis_has_the_reference_framing() {
    // The four plates: the first four meshes, 12 triangles each.
    check_framing(
        "scenes/pbrt/veach-mis/scene-v4.pbrt",
        "veach-mis",
        256,
        144,
        |id| (0.0..48.0).contains(&id),
        0.9,
    );
}

/// Runs `render FILE` at 8×8 on a malformed input (see `common::check_rejected`).
fn check_rejected(file: &Path, expected: &[&str]) {
    common::check_rejected(file, &["--size", "8x8"], expected);
}

#[test]
fn malformed_pbrt_exits_1_with_a_located_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/malformed/pbrt");
    let cases: &[(&str, &[&str])] = &[
        ("unterminated_string.pbrt", &["unterminated_string.pbrt:2:28", "unterminated string"]),
        (
            "wrong_param_type.pbrt",
            &[
                "wrong_param_type.pbrt:2:33",
                "expected numbers for \"float radius\", found the string \"one\"",
            ],
        ),
        ("unknown_statement.pbrt", &["unknown_statement.pbrt:2:1", "unknown statement \"Frobnicate\""]),
        ("cycle_a.pbrt", &["Include cycle", "cycle_a.pbrt", "cycle_b.pbrt"]),
        ("missing_ply.pbrt", &["missing_ply.pbrt:2:1", "missing.ply", "file not found"]),
        (
            "missing_normalmap.pbrt",
            &["missing_normalmap.pbrt:2:1", "Material normalmap", "missing.png", "file not found"],
        ),
        (
            "bad_normalmap.pbrt",
            &["bad_normalmap.pbrt:2:1", "Material normalmap", "not_an_image.png", "cannot decode"],
        ),
        ("bad_indices.pbrt", &["bad_indices.pbrt:2:1", "index 7 is out of range (the mesh has 3 vertices)"]),
        (
            "huge_resolution.pbrt",
            &["huge_resolution.pbrt:1:1", "resolution 1000000000x1000000000 is out of range"],
        ),
        ("short_positions.pbrt", &["short_positions.pbrt:2:1", "index 2 is out of range"]),
        (
            "missing_numbers.pbrt",
            &["missing_numbers.pbrt:2:1", "Translate: expected 3 numbers, found \"WorldBegin\""],
        ),
        (
            "unbalanced_attributes.pbrt",
            &["unbalanced_attributes.pbrt:2:1", "AttributeEnd without a matching AttributeBegin"],
        ),
        ("unknown_named_material.pbrt", &["unknown_named_material.pbrt:2:1", "no material named \"gold\""]),
        ("unterminated_list.pbrt", &["unterminated_list.pbrt:2:31", "unterminated value list"]),
        ("unknown_param_type.pbrt", &["unknown_param_type.pbrt:2:16", "unknown parameter type \"flaot\""]),
        ("degenerate_lookat.pbrt", &["degenerate_lookat.pbrt:1:1", "LookAt: eye and look-at point coincide"]),
        ("unknown_object.pbrt", &["unknown_object.pbrt:2:1", "no object named \"nothing\""]),
        ("negative_radius.pbrt", &["negative_radius.pbrt:2:1", "radius must be positive"]),
        ("ply_bad_face.pbrt", &["bad_face.ply", "face 0 uses vertex 5, but the file has 3 vertices"]),
        // Found by fuzzing: an escaped multi-byte character split a UTF-8 character.
        ("escaped_multibyte.pbrt", &["escaped_multibyte.pbrt:2:7", "unterminated string"]),
    ];
    for (file, expected) in cases {
        check_rejected(&dir.join(file), expected);
    }
}

#[test]
fn malformed_gltf_exits_1_with_a_clear_message() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/malformed/gltf");
    let cases: &[(&str, &[&str])] = &[
        ("not_json.gltf", &["not_json.gltf", "not a valid glTF 2.0 file", "line 1 column 30"]),
        ("bad_index.gltf", &["bad_index.gltf", "index 9 is out of range (the primitive has 3 vertices)"]),
        (
            "bad_accessor.gltf",
            &["meshes[0].primitives[0].attributes.POSITION = 7, but there are 2 accessors"],
        ),
        ("huge_count.gltf", &["huge_count.gltf", "1073741824 elements"]),
        ("missing_buffer.gltf", &["the buffer", "missing.bin", "file not found"]),
        ("truncated.glb", &["truncated.glb", "the GLB header says 1000 bytes, the file holds 22"]),
        ("wrong_version.gltf", &["glTF version \"1.0\" is not supported"]),
        // Found by fuzzing: float indices reach `unreachable!` inside the gltf crate.
        (
            "float_indices.gltf",
            &[
                "float_indices.gltf",
                "meshes[0].primitives[0].indices (accessor 1) must be unsigned integer SCALAR",
            ],
        ),
        // Found by fuzzing: the gltf crate unwraps an image's MIME type.
        (
            "image_without_mime_type.gltf",
            &["image_without_mime_type.gltf", "images[0] has a bufferView but no mimeType"],
        ),
    ];
    for (file, expected) in cases {
        check_rejected(&dir.join(file), expected);
    }
}

#[test]
fn unsupported_statements_warn_once_with_their_place() {
    let dir = temp_dir("warn");
    std::fs::write(
        dir.join("s.pbrt"),
        "Film \"rgb\" \"integer xresolution\" [ 16 ] \"integer yresolution\" [ 16 ]\nCamera \"realistic\"\nWorldBegin\n\
         MakeNamedMedium \"fog\" \"string type\" \"homogeneous\"\nShape \"curve\" \"point3 P\" [0 0 0 1 1 1 2 2 2 3 3 3]\n\
         Shape \"curve\" \"point3 P\" [0 0 0 1 1 1 2 2 2 3 3 3]\nLightSource \"point\" \"rgb I\" [1 1 1] \"float brightness\" 2\n",
    )
    .unwrap();
    let o = whitted(&["render", "s.pbrt", "-o", "x.png", "--quiet"], &dir);
    let err = stderr(&o);
    assert!(o.status.success(), "{err}");
    for w in [
        "s.pbrt:2:1: Camera \"realistic\" is not supported",
        "s.pbrt:4:1: MakeNamedMedium is not supported",
        "s.pbrt:5:1: Shape \"curve\" is not supported",
        "s.pbrt:7:37: LightSource: parameter \"float brightness\" is not used",
    ] {
        assert!(err.contains(w), "{w} missing from {err}");
    }
    assert_eq!(err.matches("Shape \"curve\"").count(), 1, "one warning per kind: {err}");
}

#[test]
fn warnings_made_before_an_error_are_printed_with_it() {
    let dir = temp_dir("warn-then-fail");
    std::fs::write(
        dir.join("s.pbrt"),
        "Camera \"realistic\"\nWorldBegin\nShape \"curve\" \"point3 P\" [0 0 0 1 1 1 2 2 2 3 3 3]\n\
         Shape \"sphere\" \"float radius\" [ 1\n",
    )
    .unwrap();
    let o = whitted(&["render", "s.pbrt", "-o", "x.png", "--quiet"], &dir);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let warned = err.find("warning: s.pbrt:3:1: Shape \"curve\" is not supported");
    let failed = err.find("error: ");
    assert!(warned.is_some() && failed.is_some(), "{err}");
    assert!(warned < failed, "the warnings come first: {err}");
    assert!(err.contains("s.pbrt:1:1: Camera \"realistic\" is not supported"), "{err}");
    assert!(!dir.join("x.png").exists());
}
