//! The TOML scene format's `normal_map` material key: a square facing an orthographic
//! camera, lit by a directional light at 45°, with a one-texel 16-bit normal map. Its
//! diffuse shading scales by the mapped normal's cosine to the light over the flat one's,
//! with the map's +x along the surface's u and +y along its v (glTF's convention); an OBJ
//! quad whose u runs the other way gets MikkTSpace tangents with w = −1, and its tilt
//! turns with them. A missing file or a bad value is an error at its line.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

use glam::{Vec3, Vec4};
use std::path::{Path, PathBuf};
use whitted_accel::{AccelKind, BuildParams};
use whitted_formats::load_scene;
use whitted_render::{RenderOptions, render};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("whitted-toml-nm-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Writes the 1×1 16-bit PNG of the unit normal `n`, (n + 1)/2, as `file` in `dir`.
fn write_normal_png(dir: &Path, file: &str, n: Vec3) {
    let c = ((n.normalize() + Vec3::ONE) * 0.5 * 65535.0).round();
    image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(1, 1, vec![c.x as u16, c.y as u16, c.z as u16])
        .unwrap()
        .save(dir.join(file))
        .unwrap();
}

/// The scene: the square |x|, |y| ≤ 1 at z = 0 (a `quad`, or the OBJ `quad.obj` if
/// `obj`), filling the view of an orthographic camera on +z, diffuse, with the material
/// keys `keys`, lit by a directional light arriving from `to_light`, without ambient.
fn scene_text(keys: &str, to_light: Vec3, obj: bool) -> String {
    let d = -to_light;
    let object = if obj {
        "type = \"mesh\"\nfile = \"quad.obj\"\nmaterial = \"m\"".to_owned()
    } else {
        "type = \"quad\"\ncorner = [-1, -1, 0]\nedge_u = [2, 0, 0]\nedge_v = [0, 2, 0]\nmaterial = \"m\""
            .to_owned()
    };
    format!(
        "[camera]\nprojection = \"orthographic\"\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nsize = 2\n\
         [film]\nwidth = 16\nheight = 16\nsamples = 1\n\
         [render]\nambient = 0\nbackground = 0\n\
         [materials.m]\ndiffuse = 0.8\n{keys}\n\
         [[lights]]\ntype = \"directional\"\ndirection = [{}, {}, {}]\nirradiance = 1\n\
         [[objects]]\n{object}\n",
        d.x, d.y, d.z
    )
}

/// The middle 8×8 pixels' red channel of the scene `text` written as `dir/name.toml`.
fn middle(dir: &Path, name: &str, text: &str) -> Vec<f32> {
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    let scene = load_scene(&path).unwrap().builder.build().unwrap();
    let accel = scene.build_accel(AccelKind::Bvh, &BuildParams::default());
    let film = render(&scene, accel.as_ref(), &RenderOptions::default(), &|_| {}).unwrap().0;
    (4..12).flat_map(|y| (4..12).map(move |x| (x, y))).map(|(x, y)| film.pixel(x, y).x).collect()
}

/// Checks that every pixel of `mapped` over its `flat` one is `ratio`.
fn assert_ratio(mapped: &[f32], flat: &[f32], ratio: f32, what: &str) {
    for (m, f) in mapped.iter().zip(flat) {
        assert!(*f > 0.01, "{what}: the flat square is lit: {f}");
        assert!((m / f - ratio).abs() < 2e-3, "{what}: {m} / {f} against {ratio}");
    }
}

#[test]
fn a_normal_map_tilts_a_quads_shading_along_u_and_v() {
    let dir = temp_dir("quad");
    let right = Vec3::new(0.6, 0.0, 0.8);
    let up = Vec3::new(0.0, 0.6, 0.8);
    write_normal_png(&dir, "right.png", right);
    write_normal_png(&dir, "up.png", up);
    for (file, tilt, light) in
        [("right.png", right, Vec3::new(1.0, 0.0, 1.0)), ("up.png", up, Vec3::new(0.0, 1.0, 1.0))]
    {
        let l = light.normalize();
        let flat = middle(&dir, "flat", &scene_text("", light, false));
        let keys = format!("normal_map = \"{file}\"");
        let mapped = middle(&dir, "mapped", &scene_text(&keys, light, false));
        // The mapped normal is the map's: T = +x (u), B = +y (v), N = +z.
        assert_ratio(&mapped, &flat, tilt.dot(l) / Vec3::Z.dot(l), file);
        // From the other side, the tilt turns away from the light.
        let away = Vec3::new(-light.x, -light.y, light.z);
        let flat_away = middle(&dir, "flat_away", &scene_text("", away, false));
        let mapped_away = middle(&dir, "mapped_away", &scene_text(&keys, away, false));
        assert_ratio(
            &mapped_away,
            &flat_away,
            tilt.dot(away.normalize()) / Vec3::Z.dot(away.normalize()),
            file,
        );
        // normal_map_scale = 0 flattens the map's x and y.
        let none = middle(&dir, "none", &scene_text(&format!("{keys}\nnormal_map_scale = 0"), light, false));
        assert_ratio(&none, &flat, 1.0, "scale 0");
    }
}

#[test]
fn an_obj_quad_with_mirrored_u_gets_mikktspace_tangents_and_its_tilt_turns_with_them() {
    let dir = temp_dir("obj");
    let right = Vec3::new(0.6, 0.0, 0.8);
    write_normal_png(&dir, "right.png", right);
    // u runs along −x, v along +y; no normals in the file (the scene computes them).
    std::fs::write(
        dir.join("quad.obj"),
        "v -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 1 0\nvt 0 0\nvt 0 1\nvt 1 1\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    let light = Vec3::new(1.0, 0.0, 1.0);
    let keys = "normal_map = \"right.png\"";
    let path = dir.join("tangents.toml");
    std::fs::write(&path, scene_text(keys, light, true)).unwrap();
    let scene = load_scene(&path).unwrap().builder.build().unwrap();
    // T = −x, and B = +y = −(N × T): w = −1.
    for t in &scene.meshes()[0].tangents {
        assert!((*t - Vec4::new(-1.0, 0.0, 0.0, -1.0)).abs().max_element() < 1e-5, "{t}");
    }
    let flat = middle(&dir, "obj_flat", &scene_text("", light, true));
    let mapped = middle(&dir, "obj_mapped", &scene_text(keys, light, true));
    // The map's +x is the surface's −x: the normal (−0.6, 0, 0.8) turns from the light.
    let l = light.normalize();
    assert_ratio(&mapped, &flat, Vec3::new(-0.6, 0.0, 0.8).dot(l) / Vec3::Z.dot(l), "mirrored OBJ");
}

#[test]
fn a_missing_normal_map_or_a_bad_value_is_an_error_at_its_line() {
    let dir = temp_dir("errors");
    let light = Vec3::new(1.0, 0.0, 1.0);
    let line_of = |text: &str, key: &str| 1 + text.lines().position(|l| l.starts_with(key)).unwrap();
    let cases = [
        ("normal_map = \"nowhere/missing.png\"", "normal_map", "missing.png"),
        ("normal_map = 3", "normal_map", "normal_map"),
        ("normal_map = \"x.png\"\nnormal_map_scale = \"big\"", "normal_map_scale", "normal_map_scale"),
        ("normal_map_scale = 0.5", "[materials.m]", "needs `normal_map`"),
    ];
    write_normal_png(&dir, "x.png", Vec3::Z);
    for (keys, at, names) in cases {
        let text = scene_text(keys, light, false);
        let path = dir.join("bad.toml");
        std::fs::write(&path, &text).unwrap();
        let e = load_scene(&path).err().unwrap_or_else(|| panic!("{keys}: no error")).to_string();
        let line = line_of(&text, at);
        assert!(e.contains(&format!("bad.toml:{line}:")), "{keys}: {e} (expected line {line})");
        assert!(e.contains(names), "{keys}: {e}");
    }
    // `bump` and `normal_map` together are refused.
    let text = scene_text("normal_map = \"x.png\"\nbump = { type = \"checker\", odd = 0.1 }", light, false);
    std::fs::write(dir.join("both.toml"), &text).unwrap();
    let e = load_scene(&dir.join("both.toml")).err().unwrap().to_string();
    assert!(e.contains("do not go together"), "{e}");
}
