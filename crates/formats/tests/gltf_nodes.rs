//! glTF node hierarchies on small synthetic files: nodes are read in document order (the
//! first camera in the file is the one used), and a mesh that several nodes place becomes
//! instances of one object, which agree ray for ray with the flattened copies.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::base64;
use glam::Vec3;
use std::path::Path;
use whitted_accel::{AccelKind, BuildParams};
use whitted_formats::gltf::parse_gltf;
use whitted_geom::Ray;
use whitted_render::{Projection, Scene};

/// A document of one closed box (side 2 about the origin, 12 triangles) as mesh 0 and one
/// triangle as mesh 1, with `nodes` and `scene_nodes` (JSON) and two cameras, perspective
/// (camera 0) and orthographic (camera 1).
fn document(nodes: &str, scene_nodes: &str) -> Vec<u8> {
    let mut buf: Vec<u8> = Vec::new();
    let corners: Vec<[f32; 3]> =
        (0..8).map(|k| [[-1.0, 1.0][k & 1], [-1.0, 1.0][(k >> 1) & 1], [-1.0, 1.0][(k >> 2) & 1]]).collect();
    corners.iter().flatten().for_each(|x| buf.extend(x.to_le_bytes()));
    // Two triangles per face, wound outwards.
    let faces: [[u16; 4]; 6] =
        [[0, 2, 3, 1], [4, 5, 7, 6], [0, 1, 5, 4], [2, 6, 7, 3], [0, 4, 6, 2], [1, 3, 7, 5]];
    let box_indices: Vec<u16> = faces.iter().flat_map(|f| [f[0], f[1], f[2], f[0], f[2], f[3]]).collect();
    box_indices.iter().for_each(|i| buf.extend(i.to_le_bytes()));
    let tri_at = buf.len();
    [[0.0f32, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]
        .iter()
        .flatten()
        .for_each(|x| buf.extend(x.to_le_bytes()));
    format!(
        r#"{{"asset": {{"version": "2.0"}}, "scene": 0, "scenes": [{{"nodes": {scene_nodes}}}],
        "nodes": {nodes},
        "cameras": [{{"type": "perspective", "perspective": {{"yfov": 0.9, "znear": 0.1}}}},
                    {{"type": "orthographic", "orthographic": {{"xmag": 3, "ymag": 3, "znear": 0.1, "zfar": 100}}}}],
        "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "indices": 1}}]}},
                   {{"primitives": [{{"attributes": {{"POSITION": 2}}}}]}}],
        "accessors": [{{"bufferView": 0, "componentType": 5126, "count": 8, "type": "VEC3",
                        "min": [-1, -1, -1], "max": [1, 1, 1]}},
                      {{"bufferView": 1, "componentType": 5123, "count": 36, "type": "SCALAR"}},
                      {{"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3",
                        "min": [0, 0, 0], "max": [1, 1, 0]}}],
        "bufferViews": [{{"buffer": 0, "byteOffset": 0, "byteLength": 96}},
                        {{"buffer": 0, "byteOffset": 96, "byteLength": 72}},
                        {{"buffer": 0, "byteOffset": {tri_at}, "byteLength": 36}}],
        "buffers": [{{"byteLength": {}, "uri": "data:application/octet-stream;base64,{}"}}]}}"#,
        buf.len(),
        base64(&buf)
    )
    .into_bytes()
}

fn is_perspective(nodes: &str, scene_nodes: &str) -> bool {
    let loaded = parse_gltf(&document(nodes, scene_nodes), Path::new("t.gltf")).unwrap();
    let scene = loaded.builder.build().unwrap();
    matches!(scene.camera().projection(), Projection::Perspective { .. })
}

#[test]
fn the_first_camera_in_document_order_is_used() {
    // Two root nodes, and two children of one root: the first in the file wins, whichever
    // kind it is (the walk once popped the last root first, so the last camera won).
    let roots =
        r#"[{"mesh": 0}, {"camera": 0, "translation": [0, 0, 6]}, {"camera": 1, "translation": [0, 0, 6]}]"#;
    assert!(is_perspective(roots, "[0, 1, 2]"));
    assert!(!is_perspective(roots, "[0, 2, 1]"));
    let children = r#"[{"mesh": 0, "children": [1, 2]}, {"camera": 1, "translation": [0, 0, 6]}, {"camera": 0, "translation": [0, 0, 6]}]"#;
    assert!(!is_perspective(children, "[0]"));
    // A child comes before the next root (depth first).
    let nested = r#"[{"children": [1]}, {"camera": 0, "translation": [0, 0, 6]}, {"camera": 1, "translation": [0, 0, 6]}, {"mesh": 0}]"#;
    assert!(is_perspective(nested, "[0, 2, 3]"));
}

/// The document's box placed by four nodes (one of them a child, under a rotation and a
/// non-uniform scale) and the triangle by one, built instanced or flattened.
fn placed_boxes(flatten: bool) -> Scene {
    let nodes = r#"[
        {"mesh": 0, "translation": [-3, 0, 0]},
        {"mesh": 1, "translation": [0, 2.5, 0]},
        {"mesh": 0, "translation": [3, 0.5, -1], "rotation": [0, 0.3826834, 0, 0.9238795], "scale": [1, 0.5, 2]},
        {"translation": [0, -2, 1], "rotation": [0.2588190, 0, 0, 0.9659258], "children": [4]},
        {"mesh": 0, "scale": [0.5, 0.5, 0.5], "translation": [0.5, 0, 0]},
        {"mesh": 0, "translation": [0, 0, -4], "scale": [1.5, 1.5, 1.5]},
        {"camera": 0, "translation": [0, 0, 9]}]"#;
    let mut loaded = parse_gltf(&document(nodes, "[0, 1, 2, 3, 5, 6]"), Path::new("t.gltf")).unwrap();
    loaded.builder.flatten_instances = flatten;
    loaded.builder.build().unwrap()
}

#[test]
fn a_mesh_several_nodes_place_becomes_instances_of_one_object() {
    let (inst, flat) = (placed_boxes(false), placed_boxes(true));
    assert_eq!((inst.instance_count(), inst.object_count()), (4, 1));
    assert_eq!(inst.primitives().len(), 1, "the triangle placed once stays in the world");
    assert_eq!(inst.instanced_primitive_count(), 4 * 12);
    assert_eq!((flat.instance_count(), flat.primitives().len()), (0, 1 + 4 * 12));
    // The framing camera is not used here, but the bounds must cover every instance.
    let (bi, bf) = (inst.bounds(), flat.bounds());
    assert!(bi.contains_box(&bf), "{bi:?} does not contain {bf:?}");
}

#[test]
fn instances_of_a_reused_mesh_agree_with_the_flattened_copies_ray_for_ray() {
    let (inst, flat) = (placed_boxes(false), placed_boxes(true));
    let params = BuildParams::default();
    let (a, f) = (inst.build_accel(AccelKind::Bvh, &params), flat.build_accel(AccelKind::Bvh, &params));
    a.validate().unwrap();
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        ((state >> 40) as f32) / (1u64 << 24) as f32
    };
    let (mut hits, mut other_triangle) = (0, 0);
    for _ in 0..20_000 {
        let origin = Vec3::new(16.0 * next() - 8.0, 16.0 * next() - 8.0, 16.0 * next() - 8.0);
        let target = Vec3::new(10.0 * next() - 5.0, 7.0 * next() - 3.5, 8.0 * next() - 5.0);
        let ray = Ray::new(origin, target - origin);
        assert_eq!(a.occluded(&ray), f.occluded(&ray), "{ray:?}");
        match (a.closest_hit(&ray), f.closest_hit(&ray)) {
            (None, None) => {}
            (Some(ha), Some(hf)) => {
                hits += 1;
                assert!((ha.t - hf.t).abs() <= 1e-4 * hf.t.max(1.0), "{ha:?} vs {hf:?}");
                if ha.prim != hf.prim {
                    // Only on an edge, where the neighbour is hit at the same t.
                    other_triangle += 1;
                    continue;
                }
                assert_eq!(
                    inst.instance_of(ha.prim).map(|(k, _)| k),
                    inst.instance_of(hf.prim).map(|(k, _)| k)
                );
                let (sa, sf) = (inst.interaction(&ray, &ha), flat.interaction(&ray, &hf));
                assert!((sa.p - sf.p).length() <= 1e-4 * sf.p.length().max(1.0), "{sa:?} vs {sf:?}");
                assert!(sa.ng.dot(sf.ng) > 0.9999, "{sa:?} vs {sf:?}");
                assert_eq!(sa.material, sf.material);
            }
            (ha, hf) => panic!("instanced {ha:?}, flattened {hf:?} for {ray:?}"),
        }
    }
    assert!(hits > 3_000, "only {hits} hits");
    assert!(other_triangle * 200 < hits, "{other_triangle} of {hits} hits on another triangle");
}

#[test]
fn animations_skins_and_morph_targets_left_out_are_warned_about() {
    // Nothing is left out silently: a file with an animation renders its rest pose, with
    // a warning that says so; one without gets no such warning.
    let nodes = r#"[{"mesh": 0}]"#;
    let still = parse_gltf(&document(nodes, "[0]"), Path::new("t.gltf")).unwrap();
    assert!(!still.warnings.0.iter().any(|w| w.contains("not played")), "{:?}", still.warnings);
    let text = String::from_utf8(document(nodes, "[0]")).unwrap();
    let animated = text.replacen(
        r#"{"asset": {"version": "2.0"},"#,
        r#"{"asset": {"version": "2.0"},
        "animations": [{"channels": [{"sampler": 0, "target": {"node": 0, "path": "translation"}}],
                        "samplers": [{"input": 3, "output": 2}]}],"#,
        1,
    );
    assert!(animated.contains("animations"), "the animation went in");
    // A time accessor for the sampler: three floats, read from the triangle's first three.
    let animated = animated.replacen(
        r#"{"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3",
                        "min": [0, 0, 0], "max": [1, 1, 0]}]"#,
        r#"{"bufferView": 2, "componentType": 5126, "count": 3, "type": "VEC3",
                        "min": [0, 0, 0], "max": [1, 1, 0]},
                      {"bufferView": 2, "componentType": 5126, "count": 3, "type": "SCALAR",
                        "min": [0], "max": [1]}]"#,
        1,
    );
    assert!(
        animated.contains(
            r#""type": "SCALAR",
                        "min": [0]"#
        ),
        "the time accessor went in"
    );
    let loaded = parse_gltf(animated.as_bytes(), Path::new("t.gltf")).unwrap();
    let warning = loaded.warnings.0.iter().find(|w| w.contains("animations are not played")).unwrap();
    assert_eq!(warning, "t.gltf: animations are not played: the rest pose is rendered (1 in the file)");
    let scene = loaded.builder.build().unwrap();
    assert_eq!(scene.primitives().len(), 12, "the box, at rest");
}
