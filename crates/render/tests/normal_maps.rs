//! Tangent-space normal maps on a Lambertian plane lit by a directional light: a constant
//! map's tilted normal changes the pixel by the ratio of the cosines (Lambert's law) in
//! the frame of ∂p/∂u, the handedness of the uv or the mesh's own tangents; shadow rays
//! still leave along the geometric normal; instanced and flattened copies under a
//! mirroring transform agree; renders are the same on one thread and two; and a square
//! normal-mapped with the normals of a dome shades as the dome (a synthetic
//! NormalTangentTest / NormalTangentMirrorTest: upright, mirrored, with tangents).
#![allow(clippy::unwrap_used, reason = "a test fails by panicking")]

use glam::{Affine3A, Vec4};
use std::sync::Arc;
use whitted_accel::{AccelKind, BuildParams};
use whitted_geom::Vec3;
use whitted_render::{
    Bitangent, Camera, Image, Light, Material, Mesh, NormalMap, Projection, RenderOptions, Scene,
    SceneBuilder, render,
};

/// A one-texel map of the unit normal `n` (RGB = (n + 1)/2), with pbrt's bitangent.
fn constant_map(n: Vec3) -> NormalMap {
    NormalMap::new(Arc::new(Image::new(1, 1, vec![(n.normalize() + Vec3::ONE) * 0.5]).unwrap()))
}

/// The same with glTF's bitangent (a mesh tangent's sign, else the uv's handedness).
fn handed(n: Vec3) -> NormalMap {
    NormalMap { bitangent: Bitangent::Handed, ..constant_map(n) }
}

/// Toward the light.
fn to_light() -> Vec3 {
    Vec3::new(0.5, 0.3, 1.0).normalize()
}

/// A white Lambertian square z = 0, |x|, |y| ≤ 2, uv (x, y)/4 + ½ (or `mirrored` in u),
/// under a directional light of irradiance 1 arriving from `to_light`, seen from above by
/// an orthographic camera that sees only the square.
fn plane(map: Option<NormalMap>, mirrored: bool, tangents: Vec<Vec4>, light: Vec3) -> SceneBuilder {
    let mut b = SceneBuilder::new();
    b.film.width = 4;
    b.film.height = 4;
    b.film.samples_per_pixel = 1;
    b.settings.ambient = Vec3::ZERO;
    let mat = b.add_material(Material { normal_map: map, ..Material::matte("white", Vec3::ONE) });
    let mut quad =
        Mesh::quad(Vec3::new(-2.0, -2.0, 0.0), Vec3::new(4.0, 0.0, 0.0), Vec3::new(0.0, 4.0, 0.0), mat);
    if mirrored {
        for uv in &mut quad.uvs {
            uv.x = 1.0 - uv.x;
        }
    }
    quad.tangents = tangents;
    b.add_mesh(quad).unwrap();
    b.add_light(Light::Directional { direction: -light, irradiance: Vec3::ONE }).unwrap();
    let camera =
        Camera::new(Vec3::new(0.0, 0.0, 5.0), Vec3::ZERO, Vec3::Y, Projection::Orthographic { size: 1.0 });
    b.set_camera(camera.unwrap());
    b
}

fn pixels(scene: &Scene) -> Vec<Vec3> {
    let accel = scene.build_accel(AccelKind::Bvh, &BuildParams::default());
    let (film, _) = render(scene, accel.as_ref(), &RenderOptions::default(), &|_| {}).unwrap();
    film.pixels().to_vec()
}

/// The radiance of the square's centre pixel.
fn radiance(b: SceneBuilder) -> f32 {
    pixels(&b.build().unwrap())[5].x
}

#[test]
fn a_tilted_constant_map_shades_as_lambert_predicts() {
    let flat = radiance(plane(None, false, Vec::new(), to_light()));
    // Lambert: k_d/π · E · cos θ.
    let want = to_light().z / std::f32::consts::PI;
    assert!((flat - want).abs() < 1e-4 * want, "{flat} against {want}");
    // A flat map changes nothing (to rounding).
    let same = radiance(plane(Some(constant_map(Vec3::Z)), false, Vec::new(), to_light()));
    assert!((same - flat).abs() < 1e-5 * flat, "{same} against {flat}");
    for tilt in [Vec3::new(0.6, 0.0, 0.8), Vec3::new(-0.6, 0.0, 0.8), Vec3::new(0.0, 0.6, 0.8)] {
        // T = ∂p/∂u = x, B = z × x = y: the map's normal is the world's.
        let got = radiance(plane(Some(constant_map(tilt)), false, Vec::new(), to_light()));
        let want = flat * tilt.dot(to_light()) / to_light().z;
        assert!((got - want).abs() < 1e-3 * want, "{tilt}: {got} against {want}");
    }
}

#[test]
fn mirrored_uv_and_mesh_tangents_set_the_frame() {
    let tilt = Vec3::new(0.6, 0.0, 0.8);
    let flat = radiance(plane(None, false, Vec::new(), to_light()));
    let expect = |n: Vec3| flat * n.dot(to_light()) / to_light().z;
    // u runs along −x: T = −x, and the bitangent stays +y (the handedness is −1).
    let got = radiance(plane(Some(handed(tilt)), true, Vec::new(), to_light()));
    assert!((got - expect(Vec3::new(-0.6, 0.0, 0.8))).abs() < 1e-3 * flat, "{got}");
    let up = Vec3::new(0.0, 0.6, 0.8);
    let got = radiance(plane(Some(handed(up)), true, Vec::new(), to_light()));
    assert!((got - expect(up)).abs() < 1e-3 * flat, "{got}");
    // pbrt's bitangent is N × T = −y there: the map's y turns over.
    let got = radiance(plane(Some(constant_map(up)), true, Vec::new(), to_light()));
    assert!((got - expect(Vec3::new(0.0, -0.6, 0.8))).abs() < 1e-3 * flat, "{got}");
    // A mesh tangent along y (w = 1): B = z × y = −x.
    let tangents = vec![Vec4::new(0.0, 1.0, 0.0, 1.0); 4];
    let got = radiance(plane(Some(handed(tilt)), false, tangents.clone(), to_light()));
    assert!((got - expect(Vec3::new(0.0, 0.6, 0.8))).abs() < 1e-3 * flat, "{got}");
    let got = radiance(plane(Some(handed(up)), false, tangents, to_light()));
    assert!((got - expect(Vec3::new(-0.6, 0.0, 0.8))).abs() < 1e-3 * flat, "{got}");
    // w = −1 flips the bitangent.
    let flipped = vec![Vec4::new(0.0, 1.0, 0.0, -1.0); 4];
    let got = radiance(plane(Some(handed(up)), false, flipped, to_light()));
    assert!((got - expect(Vec3::new(0.6, 0.0, 0.8))).abs() < 1e-3 * flat, "{got}");
}

#[test]
fn a_normal_map_wins_over_a_bump_map() {
    let tilt = Vec3::new(0.6, 0.0, 0.8);
    let alone = radiance(plane(Some(constant_map(tilt)), false, Vec::new(), to_light()));
    let mut b = plane(Some(constant_map(tilt)), false, Vec::new(), to_light());
    // A steep ramp of heights in u, which alone would tilt the normal the other way.
    let ramp = Image::new(2, 1, vec![Vec3::ONE, Vec3::ZERO]).unwrap();
    let bump =
        whitted_render::Texture::Image { image: Arc::new(ramp), tint: Vec3::ONE, scale: glam::Vec2::ONE };
    let mat = b.add_material(Material {
        bump: Some(bump),
        normal_map: Some(constant_map(tilt)),
        ..Material::matte("both", Vec3::ONE)
    });
    b.add_mesh(Mesh::quad(
        Vec3::new(-2.0, -2.0, 0.01),
        Vec3::new(4.0, 0.0, 0.0),
        Vec3::new(0.0, 4.0, 0.0),
        mat,
    ))
    .unwrap();
    let both = radiance(b);
    assert!((both - alone).abs() < 1e-5 * alone, "{both} against {alone}");
}

#[test]
fn scale_scales_the_tilt() {
    let tilt = Vec3::new(0.6, 0.0, 0.8);
    let flat = radiance(plane(None, false, Vec::new(), to_light()));
    let half = NormalMap { scale: 0.5, ..constant_map(tilt) };
    let got = radiance(plane(Some(half), false, Vec::new(), to_light()));
    let n = Vec3::new(0.3, 0.0, 0.8).normalize();
    let want = flat * n.dot(to_light()) / to_light().z;
    assert!((got - want).abs() < 1e-3 * want, "{got} against {want}");
}

#[test]
fn shadow_rays_leave_along_the_geometric_normal() {
    // Light from just below the plane: the mapped normal faces it, the surface does not.
    let below = Vec3::new(1.0, 0.0, -0.05).normalize();
    let got = radiance(plane(Some(constant_map(Vec3::new(0.9, 0.0, 0.44))), false, Vec::new(), below));
    assert_eq!(got, 0.0);
    // An occluder between the plane and the light darkens a mapped plane as a flat one.
    for map in [None, Some(constant_map(Vec3::new(0.6, 0.0, 0.8)))] {
        let mut b = plane(map, false, Vec::new(), to_light());
        let m = b.add_material(Material::matte("block", Vec3::ONE));
        b.add_mesh(Mesh::quad(
            Vec3::new(-3.0, -3.0, 1.0),
            Vec3::new(6.0, 0.0, 0.0),
            Vec3::new(0.0, 6.0, 0.0),
            m,
        ))
        .unwrap();
        b.set_camera(
            Camera::new(
                Vec3::new(0.0, 0.0, 0.5),
                Vec3::ZERO,
                Vec3::Y,
                Projection::Orthographic { size: 1.0 },
            )
            .unwrap(),
        );
        assert_eq!(radiance(b), 0.0);
    }
}

#[test]
fn instances_under_a_mirror_agree_with_their_flattened_copies_and_threads_do_not_matter() {
    let scene = |flatten: bool, tangents: Vec<Vec4>, map: NormalMap| {
        let mut b = plane(None, false, Vec::new(), to_light());
        b.film.width = 16;
        b.film.height = 16;
        b.flatten_instances = flatten;
        let mat =
            b.add_material(Material { normal_map: Some(map.clone()), ..Material::matte("m", Vec3::ONE) });
        let mut quad =
            Mesh::quad(Vec3::new(-1.0, -1.0, 0.0), Vec3::new(2.0, 0.0, 0.0), Vec3::new(0.0, 2.0, 0.0), mat);
        quad.tangents = tangents;
        let object = b.add_prototype(vec![quad]).unwrap();
        // Mirrored in x, turned a little, raised above the plane.
        let t = Affine3A::from_translation(Vec3::new(0.0, 0.0, 0.5))
            * Affine3A::from_rotation_z(0.4)
            * Affine3A::from_scale(Vec3::new(-0.4, 0.4, 1.0));
        b.add_instance(object, t).unwrap();
        b.build().unwrap()
    };
    let n = Vec3::new(0.5, 0.3, 0.81);
    let tangent = Vec4::new(1.0, 0.2, 0.0, 1.0).normalize();
    for (tangents, map) in
        [(Vec::new(), constant_map(n)), (Vec::new(), handed(n)), (vec![tangent; 4], handed(n))]
    {
        let a = pixels(&scene(false, tangents.clone(), map.clone()));
        let b = pixels(&scene(true, tangents, map.clone()));
        for (p, q) in a.iter().zip(&b) {
            assert!((*p - *q).abs().max_element() < 1e-4, "{p} against {q}");
        }
        let one = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
        let two = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
        let s = scene(false, Vec::new(), map);
        assert_eq!(one.install(|| pixels(&s)), two.install(|| pixels(&s)));
    }
}

/// A spherical cap of radius 1.2 over the disc r ≤ 0.8 of the square |x|, |y| ≤ 1 (flat
/// outside), at height z, and its unit normal.
fn dome(x: f32, y: f32) -> (f32, Vec3) {
    let (r, r2) = (1.2f32, x * x + y * y);
    if r2 >= 0.64 {
        return (0.0, Vec3::Z);
    }
    let z = (r * r - r2).sqrt();
    (z - (r * r - 0.64).sqrt(), Vec3::new(x, y, z) / r)
}

/// A `n` × `n` grid over the square, its vertices at `at(x, y)` (position, normal), uv
/// (x + 1)/2, (y + 1)/2, or mirrored in u.
fn grid(
    n: u32,
    mirrored: bool,
    at: impl Fn(f32, f32) -> (Vec3, Vec3),
    mat: whitted_render::MaterialId,
) -> Mesh {
    let mut m = Mesh { materials: vec![mat], ..Mesh::default() };
    for j in 0..=n {
        for i in 0..=n {
            let (x, y) = (i as f32 / n as f32 * 2.0 - 1.0, j as f32 / n as f32 * 2.0 - 1.0);
            let (p, normal) = at(x, y);
            m.positions.push(p);
            m.normals.push(normal);
            let u = (x + 1.0) / 2.0;
            m.uvs.push(glam::Vec2::new(if mirrored { 1.0 - u } else { u }, (y + 1.0) / 2.0));
        }
    }
    for j in 0..n {
        for i in 0..n {
            let a = j * (n + 1) + i;
            m.indices.push([a, a + 1, a + n + 2]);
            m.indices.push([a, a + n + 2, a + n + 1]);
        }
    }
    m
}

#[test]
fn a_normal_mapped_square_shades_as_the_dome_its_map_was_baked_from() {
    // The map: the dome's normals at 64 × 64 texel centres (row 0 the top, v = 1).
    let side = 64;
    let texels = (0..side * side)
        .map(|k| {
            let (i, j) = (k % side, k / side);
            let (x, y) =
                ((i as f32 + 0.5) / side as f32 * 2.0 - 1.0, 1.0 - (j as f32 + 0.5) / side as f32 * 2.0);
            (dome(x, y).1 + Vec3::ONE) * 0.5
        })
        .collect();
    let image = Arc::new(Image::new(side, side, texels).unwrap());
    let light = Vec3::new(-0.2, 0.25, 1.0).normalize();
    let render_one = |mesh: &dyn Fn(whitted_render::MaterialId) -> Mesh, map: Option<NormalMap>| {
        let mut b = SceneBuilder::new();
        b.film.width = 32;
        b.film.height = 32;
        b.film.samples_per_pixel = 1;
        b.settings.ambient = Vec3::ZERO;
        let mat = b.add_material(Material { normal_map: map, ..Material::matte("m", Vec3::ONE) });
        b.add_mesh(mesh(mat)).unwrap();
        b.add_light(Light::Directional { direction: -light, irradiance: Vec3::ONE }).unwrap();
        let camera = Camera::new(
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            Projection::Orthographic { size: 2.0 },
        );
        b.set_camera(camera.unwrap());
        pixels(&b.build().unwrap())
    };
    let real =
        render_one(&|m| grid(96, false, |x, y| (Vec3::new(x, y, dome(x, y).0), dome(x, y).1), m), None);
    let flat = |x: f32, y: f32| (Vec3::new(x, y, 0.0), Vec3::Z);
    let handed = NormalMap { bitangent: Bitangent::Handed, ..NormalMap::new(image.clone()) };
    // Upright uv, pbrt's and glTF's frames alike; mirrored uv with glTF's (the uv's
    // handedness, or tangents along −x with w = −1, NormalTangentMirrorTest's case).
    let mirrored_with_tangents = |m| {
        let mut g = grid(1, true, flat, m);
        g.tangents = vec![Vec4::new(-1.0, 0.0, 0.0, -1.0); 4];
        g
    };
    let cases: [(&str, Vec<Vec3>); 4] = [
        ("upright, pbrt", render_one(&|m| grid(1, false, flat, m), Some(NormalMap::new(image.clone())))),
        ("upright, glTF", render_one(&|m| grid(1, false, flat, m), Some(handed.clone()))),
        ("mirrored, glTF", render_one(&|m| grid(1, true, flat, m), Some(handed.clone()))),
        ("mirrored with tangents", render_one(&|m| mirrored_with_tangents(m), Some(handed.clone()))),
    ];
    let inside = |k: usize| {
        let (x, y) = ((k % 32) as f32 / 16.0 - 1.0 + 1.0 / 32.0, 1.0 - (k / 32) as f32 / 16.0 - 1.0 / 32.0);
        x * x + y * y < 0.7 * 0.7
    };
    for (name, got) in &cases {
        let (mut diff, mut sum, mut n) = (0.0, 0.0, 0);
        for k in (0..real.len()).filter(|&k| inside(k)) {
            diff += (got[k].x - real[k].x).abs();
            sum += real[k].x;
            n += 1;
        }
        // Bilinear texels against interpolated vertex normals: within 2 % on average.
        assert!(
            diff < 0.02 * sum,
            "{name}: mean difference {} of a mean {}",
            diff / n as f32,
            sum / n as f32
        );
    }
    // A flat square, or the mirrored one under pbrt's frame, does not look like the dome.
    for (name, got) in [
        ("flat", render_one(&|m| grid(1, false, flat, m), None)),
        ("mirrored, pbrt", render_one(&|m| grid(1, true, flat, m), Some(NormalMap::new(image.clone())))),
    ] {
        let diff: f32 = (0..real.len()).filter(|&k| inside(k)).map(|k| (got[k].x - real[k].x).abs()).sum();
        let sum: f32 = (0..real.len()).filter(|&k| inside(k)).map(|k| real[k].x).sum();
        assert!(diff > 0.05 * sum, "{name}: {diff} of {sum}");
    }
}
