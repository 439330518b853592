//! An OBJ whose MTL gives an image texture (`map_Kd`): the scene reads it, and a render
//! shows the texture's colours where the camera sees them.
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

use glam::Vec3;
use std::path::PathBuf;
use whitted_accel::{AccelKind, BuildParams, build};
use whitted_formats::{load_scene, write_image};
use whitted_render::{RenderOptions, Texture, render};

fn temp_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("whitted-mtl-{}", std::process::id()));
    std::fs::create_dir_all(d.join("materials/tex")).unwrap();
    d
}

#[test]
fn map_kd_textures_a_mesh() {
    let dir = temp_dir();
    // A 2×1 texture: red on the left (u < 0.5), blue on the right, stored as sRGB PNG.
    write_image(
        &dir.join("materials/tex/rb.png"),
        2,
        1,
        &[Vec3::new(1.0, 0.0, 0.0), Vec3::new(0.0, 0.0, 1.0)],
        0.0,
    )
    .unwrap();
    // The MTL sits in a subfolder; its map_Kd path is relative to the MTL.
    std::fs::write(dir.join("materials/quad.mtl"), "newmtl painted\nKd 1 1 1\nmap_Kd -s 1 1 1 tex/rb.png\n")
        .unwrap();
    std::fs::write(
        dir.join("quad.obj"),
        "mtllib materials/quad.mtl\nv -1 -1 0\nv 1 -1 0\nv 1 1 0\nv -1 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\nusemtl painted\nf 1/1 2/2 3/3 4/4\n",
    )
    .unwrap();
    std::fs::write(
        dir.join("scene.toml"),
        "[camera]\neye = [0, 0, 3]\nlook_at = [0, 0, 0]\nfov = 40\n[film]\nwidth = 32\nheight = 32\nsamples = 1\n\
         [render]\nambient = 1\n[[objects]]\ntype = \"mesh\"\nfile = \"quad.obj\"\n",
    )
    .unwrap();
    let scene = load_scene(&dir.join("scene.toml")).unwrap().builder.build().unwrap();
    let textured = scene.materials().iter().find(|m| m.name == "painted").unwrap();
    assert!(matches!(textured.diffuse, Texture::Image { .. }));
    let accel = build(AccelKind::Bvh, scene.primitives().clone(), &BuildParams::default());
    let (film, _) = render(&scene, accel.as_ref(), &RenderOptions::default(), &|_| {}).unwrap();
    // The texel centres, u = 1/4 and 3/4, fall near pixels 9 and 23; the lookup is
    // bilinear and repeats, so the colours blend toward the quad's edges.
    let (left, right) = (film.pixel(9, 16), film.pixel(23, 16));
    assert!(left.x > 0.5 && left.x > 5.0 * left.z && left.y < 0.05, "left half red: {left}");
    assert!(right.z > 0.5 && right.z > 5.0 * right.x && right.y < 0.05, "right half blue: {right}");
}
