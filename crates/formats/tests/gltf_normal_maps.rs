//! glTF `normalTexture` on a small synthetic file: a square facing the camera, its
//! texture upright (glTF's v down the image), lit by one directional light, and a one-texel
//! PNG normal map, embedded. A tilt toward the light brightens the square and one away from
//! it darkens it, with +x the image's right and +y its top (glTF 2.0 spec, §3.9.3: the
//! OpenGL convention); `scale` scales the tilt; a `TANGENT` attribute turns the frame; the
//! normal texture's own `KHR_texture_transform` turns it too; the image is read linear.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

use glam::Vec3;
use std::path::Path;
use whitted_accel::{AccelKind, BuildParams};
use whitted_formats::gltf::parse_gltf;
mod common;
use common::base64;
use whitted_render::{RenderOptions, SceneBuilder, render};

/// A 1×1 PNG of the unit normal `n` as 8-bit RGB, (n + 1)/2 · 255 rounded.
fn normal_png(n: Vec3) -> Vec<u8> {
    let c = ((n.normalize() + Vec3::ONE) * 0.5 * 255.0).round();
    let img = image::RgbImage::from_raw(1, 1, vec![c.x as u8, c.y as u8, c.z as u8]).unwrap();
    let mut out = std::io::Cursor::new(Vec::new());
    img.write_to(&mut out, image::ImageFormat::Png).unwrap();
    out.into_inner()
}

/// The square |x|, |y| ≤ 1 at z = 0 facing +z, uv upright (glTF: (0, 0) the top left), a
/// camera at z = 3, a directional light arriving from `to_light`, the material `normal`
/// (the `normalTexture` JSON, or none) with the normal map of `tilt`, and a `TANGENT` on
/// every vertex if given.
fn square(normal: Option<&str>, tilt: Vec3, tangent: Option<[f32; 4]>, to_light: Vec3) -> Vec<u8> {
    square_with(normal, &normal_png(tilt), tangent, to_light, UPRIGHT)
}

/// The square's glTF uv, upright: (0, 0) the top left.
const UPRIGHT: [[f32; 2]; 4] = [[0.0, 1.0], [1.0, 1.0], [1.0, 0.0], [0.0, 0.0]];
/// The square's uv mirrored left to right: u runs along −x.
const MIRRORED: [[f32; 2]; 4] = [[1.0, 1.0], [0.0, 1.0], [0.0, 0.0], [1.0, 0.0]];

/// [`square`] with the normal map's PNG `png` and the vertices' glTF uv `uvs` (corners
/// (−1, −1), (1, −1), (1, 1), (−1, 1)).
fn square_with(
    normal: Option<&str>,
    png: &[u8],
    tangent: Option<[f32; 4]>,
    to_light: Vec3,
    uvs: [[f32; 2]; 4],
) -> Vec<u8> {
    square_sets(normal, png, tangent, to_light, uvs, None)
}

/// [`square_with`] with a second coordinate set `uvs1` (`TEXCOORD_1`) if given.
fn square_sets(
    normal: Option<&str>,
    png: &[u8],
    tangent: Option<[f32; 4]>,
    to_light: Vec3,
    uvs: [[f32; 2]; 4],
    uvs1: Option<[[f32; 2]; 4]>,
) -> Vec<u8> {
    let positions: [[f32; 3]; 4] = [[-1.0, -1.0, 0.0], [1.0, -1.0, 0.0], [1.0, 1.0, 0.0], [-1.0, 1.0, 0.0]];
    let mut buf: Vec<u8> = Vec::new();
    positions.iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
    [[0.0f32, 0.0, 1.0]; 4].iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
    uvs.iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
    [0u16, 1, 2, 0, 2, 3].iter().for_each(|i| buf.extend(i.to_le_bytes()));
    buf.extend([0, 0]);
    let mut attributes = r#""POSITION": 0, "NORMAL": 1, "TEXCOORD_0": 2"#.to_owned();
    let mut views = r#"{"buffer": 0, "byteOffset": 0, "byteLength": 48},
        {"buffer": 0, "byteOffset": 48, "byteLength": 48},
        {"buffer": 0, "byteOffset": 96, "byteLength": 32},
        {"buffer": 0, "byteOffset": 128, "byteLength": 12}"#
        .to_owned();
    let mut accessors = r#"{"bufferView": 0, "componentType": 5126, "count": 4, "type": "VEC3",
            "min": [-1, -1, 0], "max": [1, 1, 0]},
        {"bufferView": 1, "componentType": 5126, "count": 4, "type": "VEC3"},
        {"bufferView": 2, "componentType": 5126, "count": 4, "type": "VEC2"},
        {"bufferView": 3, "componentType": 5123, "count": 6, "type": "SCALAR"}"#
        .to_owned();
    if let Some(t) = tangent {
        let offset = buf.len();
        [t; 4].iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
        attributes += r#", "TANGENT": 4"#;
        views += &format!(r#", {{"buffer": 0, "byteOffset": {offset}, "byteLength": 64}}"#);
        accessors += r#", {"bufferView": 4, "componentType": 5126, "count": 4, "type": "VEC4"}"#;
    }
    if let Some(uvs1) = uvs1 {
        let (offset, index) = (buf.len(), 4 + usize::from(tangent.is_some()));
        uvs1.iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
        attributes += &format!(r#", "TEXCOORD_1": {index}"#);
        views += &format!(r#", {{"buffer": 0, "byteOffset": {offset}, "byteLength": 32}}"#);
        accessors +=
            &format!(r#", {{"bufferView": {index}, "componentType": 5126, "count": 4, "type": "VEC2"}}"#);
    }
    let normal = normal.map_or(String::new(), |n| format!(r#", "normalTexture": {n}"#));
    // The light's node turns −z (the light's direction) to −to_light: a rotation of +z
    // onto to_light, about their cross product.
    let l = to_light.normalize();
    let axis = Vec3::Z.cross(l).normalize_or(Vec3::Y);
    let q = glam::Quat::from_axis_angle(axis, Vec3::Z.dot(l).clamp(-1.0, 1.0).acos());
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": [0, 1, 2]}}],
        "extensionsUsed": ["KHR_lights_punctual"],
        "extensions": {{"KHR_lights_punctual": {{"lights": [{{"type": "directional", "intensity": 3}}]}}}},
        "nodes": [{{"mesh": 0}}, {{"camera": 0, "translation": [0, 0, 3]}},
            {{"rotation": [{}, {}, {}, {}], "extensions": {{"KHR_lights_punctual": {{"light": 0}}}}}}],
        "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.5, "aspectRatio": 1.0, "znear": 0.1}}}}],
        "meshes": [{{"primitives": [{{"attributes": {{{attributes}}}, "indices": 3, "material": 0}}]}}],
        "materials": [{{"pbrMetallicRoughness": {{"metallicFactor": 0, "roughnessFactor": 1}}{normal}}}],
        "textures": [{{"source": 0}}],
        "images": [{{"uri": "data:image/png;base64,{}"}}],
        "accessors": [{accessors}], "bufferViews": [{views}],
        "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}]}}"#,
        q.x,
        q.y,
        q.z,
        q.w,
        base64(png),
        buf.len(),
        base64(&buf)
    )
    .into_bytes()
}

/// The mean red of the middle 8×8 pixels (all on the square) of a 16×16 render.
fn brightness(doc: &[u8]) -> f32 {
    let p = pixels(doc);
    (4..12).flat_map(|y| (4..12).map(move |x| (x, y))).map(|(x, y)| p[16 * y + x].x).sum::<f32>() / 64.0
}

const RIGHT: Vec3 = Vec3::new(0.6, 0.0, 0.8);
const UP: Vec3 = Vec3::new(0.0, 0.6, 0.8);
const MAP: &str = r#"{"index": 0}"#;

fn from(x: f32, y: f32) -> Vec3 {
    Vec3::new(x, y, 1.0)
}

#[test]
fn a_normal_texture_tilts_toward_the_images_right_and_top() {
    for (light, tilt) in [(from(1.0, 0.0), RIGHT), (from(0.0, 1.0), UP)] {
        let flat = brightness(&square(None, tilt, None, light));
        let toward = brightness(&square(Some(MAP), tilt, None, light));
        let away = brightness(&square(Some(MAP), tilt, None, -light + 2.0 * Vec3::Z));
        let flat_away = brightness(&square(None, tilt, None, -light + 2.0 * Vec3::Z));
        assert!(toward > 1.1 * flat, "{tilt} lit from {light}: {toward} against flat {flat}");
        assert!(away < 0.9 * flat_away, "{tilt} lit from the other side: {away} against flat {flat_away}");
    }
}

#[test]
fn scale_multiplies_the_tilt() {
    let light = from(1.0, 0.0);
    let flat = brightness(&square(None, RIGHT, None, light));
    let full = brightness(&square(Some(MAP), RIGHT, None, light));
    let half = brightness(&square(Some(r#"{"index": 0, "scale": 0.5}"#), RIGHT, None, light));
    let none = brightness(&square(Some(r#"{"index": 0, "scale": 0}"#), RIGHT, None, light));
    assert!((none - flat).abs() < 1e-4 * flat, "{none} against {flat}");
    assert!(flat < half && half < full, "{flat} < {half} < {full}");
}

#[test]
fn tangents_and_the_normal_textures_transform_turn_the_frame() {
    // A tangent along +y (w = 1): the map's x points up, B = n × t = −x.
    let up = from(0.0, 1.0);
    let flat = brightness(&square(None, RIGHT, None, up));
    let turned = brightness(&square(Some(MAP), RIGHT, Some([0.0, 1.0, 0.0, 1.0]), up));
    assert!(turned > 1.1 * flat, "{turned} against {flat}");
    let left = from(-1.0, 0.0);
    let flat_left = brightness(&square(None, UP, None, left));
    let green = brightness(&square(Some(MAP), UP, Some([0.0, 1.0, 0.0, 1.0]), left));
    assert!(green > 1.1 * flat_left, "{green} against {flat_left}");
    // w = −1 flips the bitangent: the map's y points right.
    let right = from(1.0, 0.0);
    let flipped = brightness(&square(Some(MAP), UP, Some([0.0, 1.0, 0.0, -1.0]), right));
    assert!(flipped > 1.1 * brightness(&square(None, UP, None, right)), "{flipped}");
    // A quarter turn of the normal texture's coordinates (u' = v, v' = −u): its u runs
    // down the square, so its x tilt faces −y.
    let turn = r#"{"index": 0, "extensions": {"KHR_texture_transform": {"rotation": 1.5707964}}}"#;
    let down = from(0.0, -1.0);
    let rotated = brightness(&square(Some(turn), RIGHT, None, down));
    assert!(rotated > 1.1 * brightness(&square(None, RIGHT, None, down)), "{rotated}");
}

#[test]
fn the_normal_texture_is_read_linear_and_a_bad_tangent_accessor_is_an_error() {
    let doc = square(Some(r#"{"index": 0, "scale": 0.75}"#), RIGHT, None, from(1.0, 0.0));
    let loaded = parse_gltf(&doc, Path::new("n.gltf")).unwrap();
    assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
    let map = loaded.builder.materials()[0].normal_map.as_ref().unwrap();
    assert_eq!(map.scale, 0.75);
    // (0.6, 0, 0.8) → bytes 204, 128, 230: over 255, without sRGB decoding.
    let want = Vec3::new(204.0, 128.0, 230.0) / 255.0;
    assert!((map.image.texels()[0] - want).abs().max_element() < 1e-6, "{:?}", map.image.texels());
    // A normal texture on a third coordinate set (the base colour's on 0, the emissive
    // texture's on 1, the second the primitives hold) reads the base colour's, with a
    // warning.
    let doc = String::from_utf8(square_sets(
        Some(r#"{"index": 0, "texCoord": 2}"#),
        &normal_png(RIGHT),
        None,
        from(1.0, 0.0),
        UPRIGHT,
        Some(MIRRORED),
    ))
    .unwrap();
    let doc =
        doc.replace(r#""metallicFactor": 0,"#, r#""baseColorTexture": {"index": 0}, "metallicFactor": 0,"#);
    let doc = doc.replace(
        r#""pbrMetallicRoughness""#,
        r#""emissiveFactor": [0.1, 0.1, 0.1], "emissiveTexture": {"index": 0, "texCoord": 1}, "pbrMetallicRoughness""#,
    );
    let loaded = parse_gltf(doc.as_bytes(), Path::new("n.gltf")).unwrap();
    let w: Vec<String> = loaded.warnings.0.iter().map(ToString::to_string).collect();
    assert!(w.iter().any(|w| w.contains("TEXCOORD_2 is not read")), "{w:?}");
    let m = &loaded.builder.materials()[0];
    assert!(m.normal_map.as_ref().is_some_and(|n| !n.second_set));
    assert!(m.emission_map.as_ref().is_some_and(|e| e.second_set));
    // A TANGENT that is not a float VEC4.
    let doc =
        String::from_utf8(square(Some(MAP), RIGHT, Some([1.0, 0.0, 0.0, 1.0]), from(1.0, 0.0))).unwrap();
    let bad = doc.replace(r#""count": 4, "type": "VEC4""#, r#""count": 4, "type": "VEC3""#);
    let e = parse_gltf(bad.as_bytes(), Path::new("n.gltf")).err().unwrap().to_string();
    assert!(e.contains("TANGENT"), "{e}");
}

/// A 16×16 render of `doc`, its pixels row by row.
fn pixels(doc: &[u8]) -> Vec<Vec3> {
    let mut b: SceneBuilder = parse_gltf(doc, Path::new("n.gltf")).unwrap().builder;
    b.film.width = 16;
    b.film.height = 16;
    b.film.samples_per_pixel = 1;
    let scene = b.build().unwrap();
    let accel = scene.build_accel(AccelKind::Bvh, &BuildParams::default());
    let film = render(&scene, accel.as_ref(), &RenderOptions::default(), &|_| {}).unwrap().0;
    (0..16).flat_map(|y| (0..16).map(move |x| (x, y))).map(|(x, y)| film.pixel(x, y)).collect()
}

/// The tangents of the first mesh of the scene `doc` makes.
fn built_tangents(doc: &[u8]) -> Vec<glam::Vec4> {
    let scene = parse_gltf(doc, Path::new("n.gltf")).unwrap().builder.build().unwrap();
    scene.meshes()[0].tangents.clone()
}

#[test]
fn a_normal_texture_without_tangent_gets_mikktspace_tangents_at_load() {
    // The square's u runs along +x and its v (glTF's, down the image) along −y: T = +x,
    // and B = N × T = +y is the image's top, so w = +1 (glTF 2.0 spec, §3.7.2.1).
    let light = from(1.0, 0.0);
    let tangents = built_tangents(&square(Some(MAP), RIGHT, None, light));
    assert_eq!(tangents.len(), 4);
    for t in tangents {
        assert!((t - glam::Vec4::new(1.0, 0.0, 0.0, 1.0)).abs().max_element() < 1e-5, "{t}");
    }
    // Mirrored uv: u along −x, the image's top still +y = −(N × T): w = −1.
    let mirrored = square_with(Some(MAP), &normal_png(RIGHT), None, light, MIRRORED);
    for t in built_tangents(&mirrored) {
        assert!((t - glam::Vec4::new(-1.0, 0.0, 0.0, -1.0)).abs().max_element() < 1e-5, "{t}");
    }
    // Without a normal texture, no tangents are made.
    assert!(built_tangents(&square(None, RIGHT, None, light)).is_empty());
}

#[test]
fn a_given_tangent_is_kept_as_it_is() {
    let given = [0.0, 0.6, 0.8, -1.0];
    let tangents = built_tangents(&square(Some(MAP), RIGHT, Some(given), from(1.0, 0.0)));
    assert_eq!(tangents, vec![glam::Vec4::from(given); 4]);
}

#[test]
fn computed_tangents_render_as_the_same_tangents_given() {
    for (uvs, tangent) in [(UPRIGHT, [1.0, 0.0, 0.0, 1.0]), (MIRRORED, [-1.0, 0.0, 0.0, -1.0])] {
        for tilt in [RIGHT, UP] {
            let light = from(1.0, 0.5);
            let given = pixels(&square_with(Some(MAP), &normal_png(tilt), Some(tangent), light, uvs));
            let computed = pixels(&square_with(Some(MAP), &normal_png(tilt), None, light, uvs));
            let flat = pixels(&square_with(None, &normal_png(tilt), None, light, uvs));
            let most = |a: &[Vec3], b: &[Vec3]| {
                a.iter().zip(b).map(|(x, y)| (*x - *y).abs().max_element()).fold(0.0, f32::max)
            };
            assert!(most(&given, &computed) < 1e-4, "{tilt}: {}", most(&given, &computed));
            // The map does change the image: the comparison is not of two flat squares.
            assert!(most(&given, &flat) > 0.05, "{tilt}: {}", most(&given, &flat));
        }
    }
}

#[test]
fn a_16_bit_normal_texture_keeps_its_16_bits() {
    // 0.50001 in 16 bits is 32768/65535 = 0.5000076; in 8 bits it would be 128/255 = 0.50196.
    let x = 0.50001f32;
    let c = (x * 65535.0).round() as u16;
    let img = image::ImageBuffer::<image::Rgb<u16>, _>::from_raw(1, 1, vec![c, c, 65535]).unwrap();
    let mut png = std::io::Cursor::new(Vec::new());
    img.write_to(&mut png, image::ImageFormat::Png).unwrap();
    let doc = square_with(Some(MAP), png.get_ref(), None, from(1.0, 0.0), UPRIGHT);
    let loaded = parse_gltf(&doc, Path::new("n.gltf")).unwrap();
    assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
    let texel = loaded.builder.materials()[0].normal_map.as_ref().unwrap().image.texels()[0];
    assert!((texel.x - x).abs() < 1e-5 && (texel.y - x).abs() < 1e-5, "{texel}");
    assert_eq!(texel.z, 1.0);
}

#[test]
fn a_normal_texture_on_the_second_coordinate_set_reads_it() {
    // The base colour texture (one texel: its coordinates do not matter) on TEXCOORD_0,
    // upright; the normal texture on TEXCOORD_1, mirrored. It must shade as the same
    // normal texture on a lone TEXCOORD_0 that is mirrored, with tangents computed from
    // that set: its T runs along −x, so the map's +x tilt turns to −x.
    let base = |doc: Vec<u8>| {
        String::from_utf8(doc)
            .unwrap()
            .replace(r#""metallicFactor": 0,"#, r#""baseColorTexture": {"index": 0}, "metallicFactor": 0,"#)
    };
    let light = from(1.0, 0.5);
    for tilt in [RIGHT, UP] {
        let png = normal_png(tilt);
        let second = base(square_sets(
            Some(r#"{"index": 0, "texCoord": 1}"#),
            &png,
            None,
            light,
            UPRIGHT,
            Some(MIRRORED),
        ));
        let loaded = parse_gltf(second.as_bytes(), Path::new("n.gltf")).unwrap();
        assert!(loaded.warnings.0.is_empty(), "{:?}", loaded.warnings.0);
        assert!(loaded.builder.materials()[0].normal_map.as_ref().is_some_and(|n| n.second_set));
        let mirrored = base(square_with(Some(MAP), &png, None, light, MIRRORED));
        let upright = base(square_with(Some(MAP), &png, None, light, UPRIGHT));
        let (got, want, other) =
            (pixels(second.as_bytes()), pixels(mirrored.as_bytes()), pixels(upright.as_bytes()));
        let most = |a: &[Vec3], b: &[Vec3]| {
            a.iter().zip(b).map(|(x, y)| (*x - *y).abs().max_element()).fold(0.0, f32::max)
        };
        assert!(most(&got, &want) < 1e-6, "{tilt}: {}", most(&got, &want));
        // Reading the first set instead would give the upright square's image, which
        // differs for the tilt along u (mirroring u leaves the tilt along v as it is).
        if tilt == RIGHT {
            assert!(most(&got, &other) > 0.05, "{tilt}: {}", most(&got, &other));
        }
    }
    // An emissive texture on the base colour's set keeps reading it when the normal
    // texture's set is the second the primitives hold.
    let both = base(square_sets(
        Some(r#"{"index": 0, "texCoord": 1}"#),
        &normal_png(RIGHT),
        None,
        light,
        UPRIGHT,
        Some(MIRRORED),
    ))
    .replace(
        r#""pbrMetallicRoughness""#,
        r#""emissiveFactor": [0.1, 0.1, 0.1], "emissiveTexture": {"index": 0}, "pbrMetallicRoughness""#,
    );
    let loaded = parse_gltf(both.as_bytes(), Path::new("n.gltf")).unwrap();
    let m = &loaded.builder.materials()[0];
    assert!(m.normal_map.as_ref().is_some_and(|n| n.second_set));
    assert!(m.emission_map.as_ref().is_some_and(|e| !e.second_set));
    // A primitive without the set the normal texture reads reads its own, with a warning.
    let missing = base(square(Some(r#"{"index": 0, "texCoord": 1}"#), RIGHT, None, light));
    let loaded = parse_gltf(missing.as_bytes(), Path::new("n.gltf")).unwrap();
    let w: Vec<String> = loaded.warnings.0.iter().map(ToString::to_string).collect();
    assert!(w.iter().any(|w| w.contains("has no TEXCOORD_1")), "{w:?}");
}
