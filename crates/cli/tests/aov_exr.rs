//! `render --aov …` with an `.exr` output: the image and every AOV in one file, read back
//! with the `exr` crate on a scene whose depth, normals and ids are known.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

mod common;

use common::{stderr, temp_dir, whitted};
use exr::prelude::{FlatSamples, ReadChannels, ReadLayers};
use std::collections::HashMap;
use std::path::Path;

/// An orthographic camera 4 units in front of the plane z = 0, which a quad covers on the
/// left half of the 8×6 image (x from −2 to 0; the pixel centres are at x = ±1/6 … ±7/6):
/// the left half sees the quad at depth 4 with normal +z, the right half misses.
const SCENE: &str = r#"
[camera]
projection = "orthographic"
eye = [0, 0, 4]
look_at = [0, 0, 0]
size = 2

[film]
width = 8
height = 6
samples = 2

[render]
background = [0.1, 0.2, 0.3]

[[objects]]
type = "quad"
corner = [-2, -2, 0]
edge_u = [2, 0, 0]
edge_v = [0, 4, 0]

[[lights]]
type = "point"
position = [0, 0, 3]
intensity = 10
"#;

/// Every channel of the first layer of an EXR file, by name.
fn channels(path: &Path) -> HashMap<String, FlatSamples> {
    let image = exr::prelude::read()
        .no_deep_data()
        .largest_resolution_level()
        .all_channels()
        .first_valid_layer()
        .all_attributes()
        .from_file(path)
        .unwrap();
    assert_eq!(image.layer_data.size.width(), 8);
    assert_eq!(image.layer_data.size.height(), 6);
    image.layer_data.channel_data.list.into_iter().map(|c| (c.name.to_string(), c.sample_data)).collect()
}

fn f32s(c: &HashMap<String, FlatSamples>, name: &str) -> Vec<f32> {
    match c.get(name) {
        Some(FlatSamples::F32(v)) => v.clone(),
        other => panic!("{name}: expected float32 samples, found {other:?}"),
    }
}

fn u32s(c: &HashMap<String, FlatSamples>, name: &str) -> Vec<u32> {
    match c.get(name) {
        Some(FlatSamples::U32(v)) => v.clone(),
        other => panic!("{name}: expected uint32 samples, found {other:?}"),
    }
}

#[test]
fn every_aov_and_the_image_in_one_exr() {
    let dir = temp_dir("aov-exr");
    std::fs::write(dir.join("plane.toml"), SCENE).unwrap();
    let o = whitted(&["render", "plane.toml", "--aov", "depth,normal,prim,cost", "-o", "all.exr"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("with AOVs depth, normal, prim, cost in the same file"), "{}", stderr(&o));
    let o = whitted(&["render", "plane.toml", "-o", "image.pfm", "--quiet"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));

    let c = channels(&dir.join("all.exr"));
    let mut names: Vec<&str> = c.keys().map(String::as_str).collect();
    names.sort_unstable();
    let expected =
        ["B", "G", "R", "cost.nodes", "cost.prims", "depth.Z", "normal.X", "normal.Y", "normal.Z", "prim.id"];
    assert_eq!(names, expected);

    // The image channels are the image, bit for bit.
    let (_, _, image) = whitted_formats::image_io::read_pfm(&dir.join("image.pfm")).unwrap();
    let (r, g, b) = (f32s(&c, "R"), f32s(&c, "G"), f32s(&c, "B"));
    for (i, p) in image.iter().enumerate() {
        assert_eq!((r[i], g[i], b[i]), (p.x, p.y, p.z), "pixel {i}");
    }

    let (depth, nx, ny, nz) =
        (f32s(&c, "depth.Z"), f32s(&c, "normal.X"), f32s(&c, "normal.Y"), f32s(&c, "normal.Z"));
    let (prim, nodes, prims) = (u32s(&c, "prim.id"), u32s(&c, "cost.nodes"), u32s(&c, "cost.prims"));
    let mut ids = std::collections::BTreeSet::new();
    for y in 0..6 {
        for x in 0..8 {
            let i = y * 8 + x;
            assert!(nodes[i] > 0, "({x}, {y}): every pixel's rays visit nodes");
            if x < 4 {
                assert!((depth[i] - 4.0).abs() < 1e-5, "({x}, {y}): depth {}", depth[i]);
                assert_eq!((nx[i], ny[i], nz[i]), (0.0, 0.0, 1.0), "({x}, {y})");
                assert!(prim[i] <= 1, "({x}, {y}): id {}", prim[i]);
                assert!(prims[i] > 0, "({x}, {y}): a hit tests a primitive");
                ids.insert(prim[i]);
                assert!(r[i] > 0.1 && (r[i], g[i], b[i]) != (0.1, 0.2, 0.3), "({x}, {y}) is lit");
            } else {
                assert_eq!(depth[i], f32::INFINITY, "({x}, {y})");
                assert_eq!((nx[i], ny[i], nz[i]), (0.0, 0.0, 0.0), "({x}, {y})");
                assert_eq!(prim[i], u32::MAX, "({x}, {y})");
                assert_eq!((r[i], g[i], b[i]), (0.1, 0.2, 0.3), "({x}, {y}) is background");
            }
        }
    }
    assert_eq!(ids.into_iter().collect::<Vec<_>>(), vec![0, 1], "both triangles of the quad are seen");
}

#[test]
fn one_aov_to_exr_holds_the_image_too_and_several_need_exr() {
    let dir = temp_dir("aov-one");
    std::fs::write(dir.join("plane.toml"), SCENE).unwrap();
    let o = whitted(&["render", "plane.toml", "--aov", "depth", "-o", "d.exr", "--quiet"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = channels(&dir.join("d.exr")).into_keys().collect();
    names.sort_unstable();
    assert_eq!(names, ["B", "G", "R", "depth.Z"]);
    // A PNG holds one picture: several AOVs are a usage error, caught before the render.
    let o = whitted(&["render", "plane.toml", "--aov", "depth,cost", "-o", "x.png"], &dir);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("several AOVs need an .exr output"), "{}", stderr(&o));
    assert!(!dir.join("x.png").exists());
    // Without -o, several AOVs go to <scene>-aovs.exr.
    let o = whitted(&["render", "plane.toml", "--aov", "normal,prim", "--quiet"], &dir);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = channels(&dir.join("plane-aovs.exr")).into_keys().collect();
    names.sort_unstable();
    assert_eq!(names, ["B", "G", "R", "normal.X", "normal.Y", "normal.Z", "prim.id"]);
}
