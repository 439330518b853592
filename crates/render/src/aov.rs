//! Arbitrary output variables: per-pixel depth, normal, primitive id and traversal cost
//! instead of radiance.

use crate::error::SceneError;
use crate::film::{CropWindow, FilterSampler};
use crate::integrator::{CountedQueries, RayCounts, Whitted};
use crate::sampling::{PixelStreams, Strata};
use crate::scene::Scene;
use crate::tiles::{RenderOptions, render_tiles};
use glam::{Vec2, Vec3};
use std::str::FromStr;
use whitted_accel::{Accel, TraversalCounters};

/// What to write per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// The distance along the camera ray through the pixel centre to the first hit (+∞ on
    /// a miss).
    Depth,
    /// The unit shading normal there (tilted by a bump or normal map), facing the camera (zero
    /// on a miss).
    Normal,
    /// The id of the primitive hit there (none on a miss).
    Prim,
    /// The index of the object instance hit there, in the order the instances were placed
    /// (none on a miss or on one of the world's own primitives; see
    /// [`Scene::instance_of`]).
    Instance,
    /// The traversal work of all the pixel's rays, camera, shadow, reflected and refracted,
    /// over all its samples: nodes (or cells) visited plus primitives tested.
    Cost,
}

impl Aov {
    /// The name on the command line.
    #[must_use]
    pub const fn name(self) -> &'static str {
        match self {
            Self::Depth => "depth",
            Self::Normal => "normal",
            Self::Prim => "prim",
            Self::Instance => "instance",
            Self::Cost => "cost",
        }
    }
}

impl FromStr for Aov {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        [Self::Depth, Self::Normal, Self::Prim, Self::Instance, Self::Cost]
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| format!("expected depth, normal, prim, instance or cost, found \"{s}\""))
    }
}

/// The values of an AOV, row by row from the top of its window.
#[derive(Clone, Debug, PartialEq)]
pub enum AovData {
    /// Distances.
    Depth(Vec<f32>),
    /// Normals.
    Normal(Vec<Vec3>),
    /// Primitive ids, `u32::MAX` on a miss.
    Prim(Vec<u32>),
    /// Instance indices, `u32::MAX` on a miss or a world primitive.
    Instance(Vec<u32>),
    /// Work counts.
    Cost(Vec<u64>),
}

/// An AOV over a rectangle of the image.
#[derive(Clone, Debug, PartialEq)]
pub struct AovImage {
    /// The pixels it covers.
    pub window: CropWindow,
    /// The values.
    pub data: AovData,
}

/// Several AOVs of one pass over the same rectangle; the ones not asked for are `None`.
#[derive(Clone, Debug, PartialEq)]
pub struct AovLayers {
    /// The pixels they cover.
    pub window: CropWindow,
    /// Distances (+∞ on a miss).
    pub depth: Option<Vec<f32>>,
    /// Unit shading normals facing the camera (zero on a miss).
    pub normal: Option<Vec<Vec3>>,
    /// Primitive ids, `u32::MAX` on a miss.
    pub prim: Option<Vec<u32>>,
    /// Instance indices, `u32::MAX` on a miss or one of the world's own primitives.
    pub instance: Option<Vec<u32>>,
    /// Traversal work of all the pixel's rays: nodes (or cells) visited and primitives tested.
    pub cost: Option<Vec<TraversalCounters>>,
    /// The image itself, when asked for: bit-identical to [`render`](crate::render)'s.
    pub image: Option<Vec<Vec3>>,
    /// Samples of the image whose radiance was not finite and were counted as black.
    pub non_finite_samples: u64,
}

/// The values of every AOV at one pixel (those not asked for stay at their default).
#[derive(Clone, Copy, Default)]
struct PixelAovs {
    depth: f32,
    normal: Vec3,
    prim: u32,
    instance: u32,
    cost: TraversalCounters,
    radiance: Vec3,
    non_finite: u32,
}

/// Renders `aov` of `scene`. Depth, normal and primitive id come from one camera ray
/// through each pixel centre; the cost counts the work of the full Whitted render of each
/// pixel, all samples included, so it is deterministic like the image.
///
/// # Errors
/// A crop window outside the image.
pub fn render_aov(
    scene: &Scene,
    accel: &dyn Accel,
    aov: Aov,
    options: &RenderOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(AovImage, RayCounts), SceneError> {
    let (layers, counts) = render_aovs(scene, accel, &[aov], false, options, progress)?;
    let data = match aov {
        Aov::Depth => AovData::Depth(layers.depth.unwrap_or_default()),
        Aov::Normal => AovData::Normal(layers.normal.unwrap_or_default()),
        Aov::Prim => AovData::Prim(layers.prim.unwrap_or_default()),
        Aov::Instance => AovData::Instance(layers.instance.unwrap_or_default()),
        Aov::Cost => {
            AovData::Cost(layers.cost.unwrap_or_default().iter().map(TraversalCounters::total).collect())
        }
    };
    Ok((AovImage { window: layers.window, data }, counts))
}

/// Renders every AOV in `aovs`, and the image too when `with_image` holds, in one pass
/// over the pixels, as [`render_aov`] renders one: the camera ray through each pixel
/// centre is traced once for depth, normal and id, and the image's samples are traced
/// once, counting their work when the cost is asked for (Mitsuba's `aov` integrator does
/// the same alongside its image).
///
/// # Errors
/// A crop window outside the image.
pub fn render_aovs(
    scene: &Scene,
    accel: &dyn Accel,
    aovs: &[Aov],
    with_image: bool,
    options: &RenderOptions,
    progress: &(dyn Fn(u64) + Sync),
) -> Result<(AovLayers, RayCounts), SceneError> {
    let window = options.crop.unwrap_or_else(|| scene.film.full_window());
    scene.film.check_crop(&window)?;
    let wants = |a| aovs.contains(&a);
    let centre_hit = [Aov::Depth, Aov::Normal, Aov::Prim, Aov::Instance].into_iter().any(wants);
    let (want_normal, want_cost) = (wants(Aov::Normal), wants(Aov::Cost));
    let film = scene.film;
    let (w, h, spp, seed) = (film.width, film.height, film.samples_per_pixel, scene.settings.seed);
    let strata = Strata::new(spp);
    let camera = scene.camera.film_rays(w, h);
    let integrator = Whitted::new(scene, accel);
    let filter = FilterSampler::new(film.filter);
    let (px, counts) = render_tiles(window, options.tile_size, progress, |x, y, counts| {
        let mut out =
            PixelAovs { depth: f32::INFINITY, prim: u32::MAX, instance: u32::MAX, ..PixelAovs::default() };
        if centre_hit {
            counts.camera += 1;
            let r = scene.camera.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), w, h);
            if let Some(hit) = accel.closest_hit(&r) {
                out.depth = hit.t * r.dir.length();
                out.prim = hit.prim;
                out.instance = scene.instance_of(hit.prim).map_or(u32::MAX, |(k, _)| k as u32);
                if want_normal {
                    // The normal the integrator shades with: tilted under a bump or
                    // normal map (of the material a mix chooses there).
                    let si = scene.interaction(&r, &hit);
                    let material = if scene.has_mixes() {
                        scene.shading_material(si.material, si.uv, si.p, [hit.u, hit.v], hit.prim)
                    } else {
                        si.material
                    };
                    let mat = scene.material(material);
                    let n = if mat.tilts_normal() { scene.shading_normal(mat, hit, si) } else { si.ns };
                    out.normal = if n.dot(r.dir) > 0.0 { -n } else { n };
                }
            }
        }
        if want_cost || with_image {
            // The samples of `render`, in the same order with the same streams, so the
            // image is the same to the bit; counted queries find the same hits.
            let mut q = CountedQueries::default();
            let mut sum = Vec3::ZERO;
            let streams = PixelStreams::new(x, y, seed);
            for (s, stratum) in (0..spp).zip(strata.walk()) {
                let mut rng = streams.sample(s);
                let u = strata.cell_at(stratum, rng.next_vec2());
                let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + filter.sample_offset(u);
                let ray = camera.sample_ray(p, || rng.next_vec2());
                let l = if want_cost {
                    integrator.radiance_with(&ray, &mut rng, counts, &mut q)
                } else {
                    integrator.radiance(&ray, &mut rng, counts)
                };
                if l.is_finite() {
                    sum += l;
                } else {
                    out.non_finite += 1;
                }
            }
            out.cost = q.0;
            out.radiance = sum / spp as f32;
        }
        out
    });
    let layers = AovLayers {
        window,
        depth: wants(Aov::Depth).then(|| px.iter().map(|p| p.depth).collect()),
        normal: wants(Aov::Normal).then(|| px.iter().map(|p| p.normal).collect()),
        prim: wants(Aov::Prim).then(|| px.iter().map(|p| p.prim).collect()),
        instance: wants(Aov::Instance).then(|| px.iter().map(|p| p.instance).collect()),
        cost: wants(Aov::Cost).then(|| px.iter().map(|p| p.cost).collect()),
        image: with_image.then(|| px.iter().map(|p| p.radiance).collect()),
        non_finite_samples: px.iter().map(|p| u64::from(p.non_finite)).sum(),
    };
    Ok((layers, counts))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::material::Material;
    use crate::scene::SceneBuilder;
    use whitted_accel::{AccelKind, BuildParams, build};
    use whitted_geom::Sphere;

    fn scene() -> Scene {
        let mut b = SceneBuilder::new();
        b.film.width = 20;
        b.film.height = 10;
        let m = b.add_material(Material::default());
        b.add_sphere(Sphere::new(Vec3::ZERO, 1.0), m).unwrap();
        b.build().unwrap()
    }

    #[test]
    fn depth_normal_prim_and_cost_of_a_sphere() {
        let s = scene();
        let accel = build(AccelKind::Bvh, s.primitives().clone(), &BuildParams::default());
        let opts = RenderOptions::default();
        let get = |a| render_aov(&s, accel.as_ref(), a, &opts, &|_| {}).unwrap().0.data;
        // The centre pixels see the sphere 4 units away (camera at z = 5), the corners miss.
        let centre = 5 * 20 + 10;
        let AovData::Depth(d) = get(Aov::Depth) else { panic!() };
        assert!((d[centre] - 4.0).abs() < 0.05 && d[0] == f32::INFINITY, "{}", d[centre]);
        let AovData::Normal(n) = get(Aov::Normal) else { panic!() };
        assert!(n[centre].z > 0.95 && n[0] == Vec3::ZERO, "{} {}", n[centre], n[0]);
        let AovData::Prim(p) = get(Aov::Prim) else { panic!() };
        assert_eq!((p[centre], p[0]), (0, u32::MAX));
        let AovData::Cost(c) = get(Aov::Cost) else { panic!() };
        assert!(c[centre] > c[0] && c[0] > 0, "{} {}", c[centre], c[0]);
        assert_eq!("cost".parse::<Aov>(), Ok(Aov::Cost));
        assert!("albedo".parse::<Aov>().is_err());
    }

    #[test]
    fn the_normal_aov_is_the_bumped_normal() {
        use crate::texture::{CheckerSpace, Texture};
        // A unit sphere at 200 × 100 pixels, bumped (or not) by a checker of heights 0 and
        // 0.5 with `cells` cells per unit of u and v.
        let normals = |cells: Option<f32>| {
            let mut b = SceneBuilder::new();
            b.film.width = 200;
            b.film.height = 100;
            let bump = cells.map(|scale| Texture::Checker {
                even: Vec3::ZERO,
                odd: Vec3::splat(0.5),
                scale,
                space: CheckerSpace::Uv,
            });
            let m = b.add_material(Material { bump, ..Material::default() });
            b.add_sphere(Sphere::new(Vec3::ZERO, 1.0), m).unwrap();
            let s = b.build().unwrap();
            let accel = build(AccelKind::Bvh, s.primitives().clone(), &BuildParams::default());
            let opts = RenderOptions::default();
            let AovData::Normal(n) =
                render_aov(&s, accel.as_ref(), Aov::Normal, &opts, &|_| {}).unwrap().0.data
            else {
                panic!()
            };
            n
        };
        let plain = normals(None);
        // One cell per unit: its walls are the seam u = 0 (at −z, unseen) and the poles,
        // so the normals are the sphere's, bit for bit.
        assert_eq!(normals(Some(1.0)), plain);
        // Eight: walls in view, and the pixel centres within a step (0.0005) of one tilt.
        let fine = normals(Some(8.0));
        let hits = plain.iter().filter(|n| **n != Vec3::ZERO).count();
        let tilted = fine.iter().zip(&plain).filter(|(a, b)| a != b).count();
        assert!(tilted > 0 && tilted * 20 < hits, "{tilted} of {hits}");
        assert!(fine.iter().all(|n| *n == Vec3::ZERO || (n.length() - 1.0).abs() < 1e-5));
    }

    #[test]
    fn the_normal_aov_is_the_normal_mapped_normal() {
        // A square facing the camera (uv along x and y) under a one-texel map of n.
        let n = Vec3::new(0.6, 0.0, 0.8);
        let mut b = SceneBuilder::new();
        b.film.width = 8;
        b.film.height = 8;
        let image = crate::texture::Image::new(1, 1, vec![(n + Vec3::ONE) * 0.5]).unwrap();
        let map = crate::NormalMap::new(std::sync::Arc::new(image));
        let m = b.add_material(Material { normal_map: Some(map), ..Material::default() });
        let quad = crate::Mesh::quad(
            Vec3::new(-4.0, -4.0, 0.0),
            Vec3::new(8.0, 0.0, 0.0),
            Vec3::new(0.0, 8.0, 0.0),
            m,
        );
        b.add_mesh(quad).unwrap();
        let s = b.build().unwrap();
        let accel = build(AccelKind::Bvh, s.primitives().clone(), &BuildParams::default());
        let AovData::Normal(normals) =
            render_aov(&s, accel.as_ref(), Aov::Normal, &RenderOptions::default(), &|_| {}).unwrap().0.data
        else {
            panic!()
        };
        assert!(normals.iter().all(|got| (*got - n).length() < 1e-5), "{normals:?}");
    }

    #[test]
    fn one_pass_of_every_aov_equals_one_pass_each() {
        let s = scene();
        let accel = build(AccelKind::Bvh, s.primitives().clone(), &BuildParams::default());
        let opts = RenderOptions { crop: Some(CropWindow { x0: 3, y0: 2, x1: 17, y1: 9 }), tile_size: 5 };
        let all = [Aov::Depth, Aov::Normal, Aov::Prim, Aov::Cost];
        let (layers, _) = render_aovs(&s, accel.as_ref(), &all, true, &opts, &|_| {}).unwrap();
        let one = |a| render_aov(&s, accel.as_ref(), a, &opts, &|_| {}).unwrap().0.data;
        assert_eq!(AovData::Depth(layers.depth.clone().unwrap()), one(Aov::Depth));
        assert_eq!(AovData::Normal(layers.normal.unwrap()), one(Aov::Normal));
        assert_eq!(AovData::Prim(layers.prim.unwrap()), one(Aov::Prim));
        let cost = layers.cost.unwrap();
        assert_eq!(AovData::Cost(cost.iter().map(TraversalCounters::total).collect()), one(Aov::Cost));
        assert!(cost.iter().all(|c| c.nodes > 0) && cost.iter().any(|c| c.primitives > 0));
        let (only_depth, _) = render_aovs(&s, accel.as_ref(), &[Aov::Depth], false, &opts, &|_| {}).unwrap();
        assert!(only_depth.normal.is_none() && only_depth.cost.is_none() && only_depth.image.is_none());
        assert_eq!(only_depth.depth, layers.depth);
        // The image of the same pass is the image of `render`, to the bit.
        let (film, _) = crate::render(&s, accel.as_ref(), &opts, &|_| {}).unwrap();
        assert_eq!(layers.image.as_deref(), Some(film.pixels()));
    }
}
