//! glTF files as viewers show them, on small synthetic files: a file without lights gets
//! the default lighting (only when asked), a rough metal shows its base colour texture,
//! and `COLOR_0` multiplies the base colour (a colour accessor of the wrong type is an error).
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

use glam::Vec3;
use std::path::Path;
use whitted_accel::{AccelKind, BuildParams, build};
use whitted_formats::gltf::parse_gltf;
mod common;
use common::base64;
use whitted_render::{AlphaMask, Film, Light, Material, Mesh, RenderOptions, SceneBuilder, Texture, render};

/// A 2×1 PNG: the left texel `left`, the right `right` (sRGB bytes).
fn png(left: [u8; 3], right: [u8; 3]) -> Vec<u8> {
    let mut img = image::RgbImage::new(2, 1);
    img.put_pixel(0, 0, image::Rgb(left));
    img.put_pixel(1, 0, image::Rgb(right));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// A 2×1 RGBA PNG: red and opaque on the left, blue and fully transparent on the right.
fn png_half_transparent() -> Vec<u8> {
    let mut img = image::RgbaImage::new(2, 1);
    img.put_pixel(0, 0, image::Rgba([255, 0, 0, 255]));
    img.put_pixel(1, 0, image::Rgba([0, 0, 255, 0]));
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// A glTF document of one square facing +z (side 2, at the origin), seen by a camera at
/// z = 3, with `TEXCOORD_0` running left to right across it and `TEXCOORD_1` right to
/// left, the material `material` (JSON), and `COLOR_0` if given (one RGBA per corner);
/// `extra` is merged into the top level.
fn square(material: &str, colours: Option<[[f32; 4]; 4]>, extra: &str) -> Vec<u8> {
    let positions: [[f32; 3]; 4] = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let uvs: [[f32; 2]; 4] = [[0.0, 0.5], [1.0, 0.5], [1.0, 0.5], [0.0, 0.5]];
    let mut buf: Vec<u8> = Vec::new();
    positions.iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
    uvs.iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
    [0u16, 1, 2, 0, 2, 3].iter().for_each(|i| buf.extend(i.to_le_bytes()));
    buf.extend([0, 0]);
    let offset = buf.len();
    uvs.iter().flat_map(|[u, v]| [1.0 - u, *v]).for_each(|x| buf.extend(x.to_le_bytes()));
    let mut attributes = r#""POSITION": 0, "TEXCOORD_0": 1, "TEXCOORD_1": 3"#.to_owned();
    let mut views = r#"{"buffer": 0, "byteOffset": 0, "byteLength": 48},
        {"buffer": 0, "byteOffset": 48, "byteLength": 32},
        {"buffer": 0, "byteOffset": 80, "byteLength": 12}"#
        .to_owned()
        + &format!(r#", {{"buffer": 0, "byteOffset": {offset}, "byteLength": 32}}"#);
    let mut accessors = r#"{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
            "min": [-1, -1, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC2"},
        {"bufferView": 2, "componentType": 5123, "count": 6, "type": "SCALAR"},
        {"bufferView": 3, "componentType": 5126, "count": 4, "type": "VEC2"}"#
        .to_owned();
    if let Some(c) = colours {
        let offset = buf.len();
        c.iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
        attributes += r#", "COLOR_0": 4"#;
        views += &format!(r#", {{"buffer": 0, "byteOffset": {offset}, "byteLength": 64}}"#);
        accessors += r#", {"bufferView": 4, "componentType": 5126, "count": 4, "type": "VEC4"}"#;
    }
    let texture = base64(&png([255, 0, 0], [0, 0, 255]));
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0, 1]}}],
        "nodes": [{{"mesh": 0}}, {{"camera": 0, "translation": [0, 0, 3]}}],
        "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.9, "aspectRatio": 1.0, "znear": 0.1}}}}],
        "meshes": [{{"primitives": [{{"attributes": {{{attributes}}}, "indices": 2, "material": 0}}]}}],
        "materials": [{material}],
        "textures": [{{"source": 0}}],
        "images": [{{"uri": "data:image/png;base64,{texture}"}}],
        "accessors": [{accessors}], "bufferViews": [{views}],
        "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}]{extra}}}"#,
        buf.len(),
        base64(&buf)
    )
    .into_bytes()
}

/// Renders `b` at 32×32 with one sample per pixel.
fn render_small(mut b: SceneBuilder) -> Film {
    b.film.width = 32;
    b.film.height = 32;
    b.film.samples_per_pixel = 1;
    let scene = b.build().unwrap();
    let accel = build(AccelKind::Bvh, scene.primitives().clone(), &BuildParams::default());
    render(&scene, accel.as_ref(), &RenderOptions::default(), &|_| {}).unwrap().0
}

/// The mean of the film's pixels in columns `x0..x1` of the middle rows.
fn mean(film: &Film, x0: u32, x1: u32) -> Vec3 {
    let mut sum = Vec3::ZERO;
    for y in 12..20 {
        for x in x0..x1 {
            sum += film.pixel(x, y);
        }
    }
    sum / (8 * (x1 - x0)) as f32
}

const ROUGH_TEXTURED_METAL: &str = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}"#;

#[test]
fn a_file_without_lights_offers_default_lighting_and_one_with_lights_does_not() {
    let path = Path::new("square.gltf");
    let mut loaded = parse_gltf(&square(ROUGH_TEXTURED_METAL, None, ""), path).unwrap();
    assert!(loaded.builder.lights().is_empty(), "nothing is added until asked");
    let unlit = render_small(parse_gltf(&square(ROUGH_TEXTURED_METAL, None, ""), path).unwrap().builder);
    let note = loaded.use_default_lighting().unwrap().unwrap();
    assert!(note.contains("--no-default-light"), "{note}");
    assert!(matches!(loaded.builder.lights(), [Light::Directional { .. }, Light::Directional { .. }]));
    assert_eq!(loaded.use_default_lighting().unwrap(), None, "only once");
    let lit = render_small(loaded.builder);
    assert!(mean(&lit, 4, 28).max_element() > 4.0 * mean(&unlit, 4, 28).max_element());

    let with_light = r#", "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {"KHR_lights_punctual": {"lights": [{"type": "directional", "intensity": 2}]}}"#;
    let doc = String::from_utf8(square(ROUGH_TEXTURED_METAL, None, with_light)).unwrap();
    let doc = doc.replacen(
        r#"{"mesh": 0}"#,
        r#"{"mesh": 0, "extensions": {"KHR_lights_punctual": {"light": 0}}}"#,
        1,
    );
    let mut loaded = parse_gltf(doc.as_bytes(), path).unwrap();
    assert_eq!(loaded.builder.lights().len(), 1);
    assert_eq!(loaded.use_default_lighting().unwrap(), None);
}

#[test]
fn a_rough_metal_shows_its_base_colour_texture() {
    // glTF's defaults: metallic 1, roughness 1. The texture is red on the left, blue on the right.
    let mut loaded = parse_gltf(&square(ROUGH_TEXTURED_METAL, None, ""), Path::new("m.gltf")).unwrap();
    loaded.use_default_lighting().unwrap();
    let film = render_small(loaded.builder);
    let (left, right) = (mean(&film, 9, 14), mean(&film, 18, 23));
    assert!(left.x > 0.1 && left.x > 4.0 * left.z, "red on the left: {left}");
    assert!(right.z > 0.1 && right.z > 4.0 * right.x, "blue on the right: {right}");
}

#[test]
fn a_smooth_metal_mirrors_and_a_rough_one_does_not() {
    let metal = |roughness: f32| {
        let m = format!(
            r#"{{"pbrMetallicRoughness": {{"baseColorFactor": [1, 0.8, 0.4, 1], "roughnessFactor": {roughness}}}}}"#
        );
        let mut loaded = parse_gltf(&square(&m, None, ""), Path::new("m.gltf")).unwrap();
        loaded.use_default_lighting().unwrap();
        // A bright background: a mirror facing the camera shows it, tinted.
        loaded.builder.settings.background = Vec3::ONE;
        loaded.builder.settings.ambient = Vec3::ZERO;
        mean(&render_small(loaded.builder), 6, 26)
    };
    let (smooth, rough) = (metal(0.0), metal(1.0));
    assert!(smooth.x > 0.9 && smooth.z < 0.6, "a gold mirror of the white background: {smooth}");
    assert!(rough.x < 0.6 * smooth.x, "a rough metal does not mirror: {rough} vs {smooth}");
}

#[test]
fn vertex_colours_multiply_the_base_colour() {
    // Red corners on the left, blue on the right, on a white dielectric.
    let (red, blue) = ([1.0, 0.0, 0.0, 1.0], [0.0, 0.0, 1.0, 1.0]);
    let white = r#"{"pbrMetallicRoughness": {"metallicFactor": 0}}"#;
    let doc = square(white, Some([red, blue, blue, red]), "");
    let mut loaded = parse_gltf(&doc, Path::new("c.gltf")).unwrap();
    loaded.use_default_lighting().unwrap();
    let film = render_small(loaded.builder);
    let (left, right) = (mean(&film, 6, 10), mean(&film, 22, 26));
    assert!(left.x > 0.1 && left.x > 3.0 * left.z, "red on the left: {left}");
    assert!(right.z > 0.1 && right.z > 3.0 * right.x, "blue on the right: {right}");

    // Without COLOR_0 the same square is white.
    let mut plain = parse_gltf(&square(white, None, ""), Path::new("c.gltf")).unwrap();
    plain.use_default_lighting().unwrap();
    let c = mean(&render_small(plain.builder), 6, 10);
    assert!((c.x - c.z).abs() < 0.05 * c.x, "white: {c}");
}

#[test]
fn a_colour_accessor_of_the_wrong_type_is_refused_not_panicked_on() {
    let doc = String::from_utf8(square("{}", Some([[1.0; 4]; 4]), "")).unwrap();
    let bad = doc.replacen(r#""count": 4, "type": "VEC4""#, r#""count": 4, "type": "VEC2""#, 1);
    assert_ne!(bad, doc);
    let e = parse_gltf(bad.as_bytes(), Path::new("c.gltf")).unwrap_err().to_string();
    assert!(e.contains("COLOR_0") && e.contains("VEC3 or VEC4"), "{e}");
}

/// Whether the square shows red on the left and blue on the right (true), the other way
/// round (false), or neither (a panic).
fn red_on_the_left(material: &str) -> bool {
    let mut loaded = parse_gltf(&square(material, None, ""), Path::new("t.gltf")).unwrap();
    loaded.use_default_lighting().unwrap();
    let film = render_small(loaded.builder);
    let (left, right) = (mean(&film, 9, 14), mean(&film, 18, 23));
    let red = |c: Vec3| c.x > 0.1 && c.x > 4.0 * c.z;
    let blue = |c: Vec3| c.z > 0.1 && c.z > 4.0 * c.x;
    match (red(left) && blue(right), blue(left) && red(right)) {
        (true, false) => true,
        (false, true) => false,
        _ => panic!("{material}: left {left}, right {right}"),
    }
}

#[test]
fn tex_coord_sets_and_texture_transforms_choose_the_coordinates() {
    let textured = |info: &str| format!(r#"{{"pbrMetallicRoughness": {{"baseColorTexture": {info}}}}}"#);
    assert!(red_on_the_left(&textured(r#"{"index": 0}"#)));
    assert!(!red_on_the_left(&textured(r#"{"index": 0, "texCoord": 1}"#)), "TEXCOORD_1 runs right to left");
    // u' = 1 − u mirrors the texture (KHR_texture_transform: offset 1, scale −1).
    let mirrored =
        r#"{"index": 0, "extensions": {"KHR_texture_transform": {"offset": [1, 0], "scale": [-1, 1]}}}"#;
    assert!(!red_on_the_left(&textured(mirrored)));
    // The extension's texCoord overrides the texture's: mirrored twice.
    let both = r#"{"index": 0, "texCoord": 0, "extensions": {"KHR_texture_transform": {"offset": [1, 0], "scale": [-1, 1], "texCoord": 1}}}"#;
    assert!(red_on_the_left(&textured(both)));
}

#[test]
fn alpha_mask_cuts_holes_that_camera_rays_pass_through() {
    let render_with = |material: &str, png: Option<Vec<u8>>| {
        let mut doc = String::from_utf8(square(material, None, "")).unwrap();
        if let Some(png) = png {
            let start = doc.find("data:image/png;base64,").unwrap() + "data:image/png;base64,".len();
            let end = start + doc[start..].find('"').unwrap();
            doc.replace_range(start..end, &base64(&png));
        }
        let mut loaded = parse_gltf(doc.as_bytes(), Path::new("a.gltf")).unwrap();
        loaded.use_default_lighting().unwrap();
        loaded.builder.settings.background = Vec3::new(0.0, 1.0, 0.0);
        let film = render_small(loaded.builder);
        (mean(&film, 9, 14), mean(&film, 18, 23))
    };
    let green = |c: Vec3| c.y > 0.9 && c.x < 0.05 && c.z < 0.05;
    // The texture's alpha: the left half stays (red), the right half is a hole (the background).
    let textured = r#"{"alphaMode": "MASK", "pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}"#;
    let (left, right) = render_with(textured, Some(png_half_transparent()));
    assert!(left.x > 0.1 && !green(left), "{left}");
    assert!(green(right), "the background through the hole: {right}");
    // The same texture without MASK is opaque.
    let opaque = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}}"#;
    let (_, right) = render_with(opaque, Some(png_half_transparent()));
    assert!(!green(right), "{right}");
    // The factor's alpha against the cutoff.
    let faint = |cutoff: f32| {
        format!(
            r#"{{"alphaMode": "MASK", "alphaCutoff": {cutoff}, "pbrMetallicRoughness": {{"baseColorFactor": [1, 1, 1, 0.3]}}}}"#
        )
    };
    assert!(green(render_with(&faint(0.5), None).0));
    assert!(!green(render_with(&faint(0.2), None).0));
}

#[test]
fn shadow_rays_pass_through_holes_too() {
    // The square (white) lit by the default key light, and in front of it a smaller square,
    // a cut-out that is all hole, or opaque.
    let white = r#"{"pbrMetallicRoughness": {"metallicFactor": 0}}"#;
    let with_screen = |mask: Option<f32>| {
        let mut loaded = parse_gltf(&square(white, None, ""), Path::new("s.gltf")).unwrap();
        loaded.use_default_lighting().unwrap();
        loaded.builder.settings.ambient = Vec3::ZERO;
        if let Some(alpha) = mask {
            let m = loaded.builder.add_material(Material {
                alpha_mask: Some(AlphaMask { alpha: Texture::Constant(Vec3::splat(alpha)), cutoff: 0.5 }),
                ..Material::matte("screen", Vec3::ONE)
            });
            let corner = Vec3::new(-0.3, -0.3, 0.8);
            loaded.builder.add_mesh(Mesh::quad(corner, Vec3::X * 0.6, Vec3::Y * 0.6, m)).unwrap();
        }
        let film = render_small(loaded.builder);
        // The screen's shadow falls down and to the right of it, off the camera's view of it.
        (film.pixel(22, 25), film.pixel(16, 16))
    };
    let (lit, _) = with_screen(None);
    let (through_holes, centre) = with_screen(Some(0.0));
    assert!((through_holes - lit).abs().max_element() < 1e-3 * lit.max_element(), "{through_holes} vs {lit}");
    assert!(centre.max_element() > 0.1, "the square seen through the holes: {centre}");
    let (shadowed, _) = with_screen(Some(1.0));
    assert!(
        shadowed.max_element() < 0.8 * lit.max_element(),
        "an opaque screen's shadow: {shadowed} vs {lit}"
    );
}

/// The square with a black base colour and an emissive texture `info` (JSON) at factor
/// 1, without lights: what the camera sees is the emission alone. Returns whether red is
/// on the left (and blue on the right) and the file's warnings.
fn emits_red_on_the_left(info: &str) -> (bool, Vec<String>) {
    let material = format!(
        r#"{{"pbrMetallicRoughness": {{"baseColorFactor": [0, 0, 0, 1]}}, "emissiveFactor": [1, 1, 1], "emissiveTexture": {info}}}"#
    );
    let loaded = parse_gltf(&square(&material, None, ""), Path::new("e.gltf")).unwrap();
    let warnings = loaded.warnings.0.clone();
    let film = render_small(loaded.builder);
    let (left, right) = (mean(&film, 9, 14), mean(&film, 18, 23));
    let red = |c: Vec3| c.x > 0.5 && c.x > 4.0 * c.z;
    let blue = |c: Vec3| c.z > 0.5 && c.z > 4.0 * c.x;
    match (red(left) && blue(right), blue(left) && red(right)) {
        (true, false) => (true, warnings),
        (false, true) => (false, warnings),
        _ => panic!("{info}: left {left}, right {right}"),
    }
}

#[test]
fn an_emissive_texture_shows_through_its_own_transform() {
    // glTF 2.0 §3.9.2: emission = emissiveFactor × the texture (red left, blue right).
    let (red_left, warnings) = emits_red_on_the_left(r#"{"index": 0}"#);
    assert!(red_left && warnings.is_empty(), "{warnings:?}");
    let mirrored =
        r#"{"index": 0, "extensions": {"KHR_texture_transform": {"offset": [1, 0], "scale": [-1, 1]}}}"#;
    assert!(!emits_red_on_the_left(mirrored).0, "its KHR_texture_transform applies");
    // Another set than the base colour's (here none: set 0) is read as the second set:
    // TEXCOORD_1 runs right to left, and its transform applies on it.
    let (red_left, warnings) = emits_red_on_the_left(r#"{"index": 0, "texCoord": 1}"#);
    assert!(!red_left && warnings.is_empty(), "TEXCOORD_1 is read: {warnings:?}");
    let second_mirrored = r#"{"index": 0, "texCoord": 1, "extensions": {"KHR_texture_transform": {"offset": [1, 0], "scale": [-1, 1]}}}"#;
    assert!(emits_red_on_the_left(second_mirrored).0, "mirrored twice");
    // A base colour texture on set 0 and an emission on set 1: each reads its own.
    let both = r#"{"pbrMetallicRoughness": {"baseColorTexture": {"index": 0}}, "emissiveFactor": [1, 1, 1], "emissiveTexture": {"index": 0, "texCoord": 1}}"#;
    let loaded = parse_gltf(&square(both, None, ""), Path::new("b.gltf")).unwrap();
    assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings);
    // No light: what is seen is the emission, which reads set 1 (blue on the left).
    let film = render_small(loaded.builder);
    let (left, right) = (mean(&film, 9, 14), mean(&film, 18, 23));
    assert!(
        left.z > 0.5 && left.z > 4.0 * left.x && right.x > 0.5 && right.x > 4.0 * right.z,
        "{left} {right}"
    );
}
