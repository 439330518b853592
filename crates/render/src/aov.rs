//! Arbitrary output variables: per-pixel depth, normal, primitive id and traversal cost
//! instead of radiance.

use crate::error::SceneError;
use crate::film::{CropWindow, FilterSampler};
use crate::integrator::{CountedQueries, RayCounts, Whitted};
use crate::sampling::{Rng, stratified};
use crate::scene::Scene;
use crate::tiles::{RenderOptions, render_tiles};
use glam::{Vec2, Vec3};
use std::str::FromStr;
use whitted_accel::Accel;

/// What to write per pixel.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Aov {
    /// The distance along the camera ray through the pixel centre to the first hit (+∞ on
    /// a miss).
    Depth,
    /// The unit shading normal there, facing the camera (zero on a miss).
    Normal,
    /// The id of the primitive hit there (none on a miss).
    Prim,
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
            Self::Cost => "cost",
        }
    }
}

impl FromStr for Aov {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        [Self::Depth, Self::Normal, Self::Prim, Self::Cost]
            .into_iter()
            .find(|a| a.name() == s)
            .ok_or_else(|| format!("expected depth, normal, prim or cost, found \"{s}\""))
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
    let window = options.crop.unwrap_or_else(|| scene.film.full_window());
    scene.film.check_crop(&window)?;
    let (w, h) = (scene.film.width, scene.film.height);
    let centre_ray =
        |x: u32, y: u32| scene.camera.generate_ray(Vec2::new(x as f32 + 0.5, y as f32 + 0.5), w, h);
    let ts = options.tile_size;
    let (data, counts) = match aov {
        Aov::Depth => {
            let (v, c) = render_tiles(window, ts, progress, |x, y, counts| {
                counts.camera += 1;
                let r = centre_ray(x, y);
                accel.closest_hit(&r).map_or(f32::INFINITY, |hit| hit.t * r.dir.length())
            });
            (AovData::Depth(v), c)
        }
        Aov::Normal => {
            let (v, c) = render_tiles(window, ts, progress, |x, y, counts| {
                counts.camera += 1;
                let r = centre_ray(x, y);
                accel.closest_hit(&r).map_or(Vec3::ZERO, |hit| {
                    let n = scene.interaction(&r, &hit).ns;
                    if n.dot(r.dir) > 0.0 { -n } else { n }
                })
            });
            (AovData::Normal(v), c)
        }
        Aov::Prim => {
            let (v, c) = render_tiles(window, ts, progress, |x, y, counts| {
                counts.camera += 1;
                accel.closest_hit(&centre_ray(x, y)).map_or(u32::MAX, |hit| hit.prim)
            });
            (AovData::Prim(v), c)
        }
        Aov::Cost => {
            let integrator = Whitted::new(scene, accel);
            let film = scene.film;
            let spp = film.samples_per_pixel;
            let seed = scene.settings.seed;
            let filter = FilterSampler::new(film.filter);
            let (v, c) = render_tiles(window, ts, progress, |x, y, counts| {
                let mut q = CountedQueries::default();
                for s in 0..spp {
                    let mut rng = Rng::for_pixel_sample(x, y, s, seed);
                    let u = stratified(s, spp, rng.next_vec2());
                    let p = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + filter.sample_offset(u);
                    let ray = scene.camera.generate_ray(p, w, h);
                    let _ = integrator.radiance_with(&ray, &mut rng, counts, &mut q);
                }
                q.0.total()
            });
            (AovData::Cost(v), c)
        }
    };
    Ok((AovImage { window, data }, counts))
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
}
