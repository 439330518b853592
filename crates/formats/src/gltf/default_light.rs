//! The lighting a glTF file without lights gets, as viewers light such files: a key light
//! from over the camera's shoulder, a weaker fill light from the other side, and a uniform
//! ambient term for what neither reaches. Added by the caller (`whitted render` unless
//! `--no-default-light`), through [`crate::LoadedScene::use_default_lighting`].

use crate::loaded::DefaultLighting;
use glam::Vec3;
use whitted_render::{Camera, Light};

/// Irradiance of the key light: a white Lambertian surface facing it reflects
/// E/π ≈ 0.8 (radiance = ρ·E/π for a Lambertian surface, Pharr et al. 2023, §9.2).
const KEY_IRRADIANCE: f32 = 2.5;
/// Irradiance of the fill light, a third of the key's (whitted's choice: the 3:1
/// key-to-fill ratio common in portrait lighting).
const FILL_IRRADIANCE: f32 = KEY_IRRADIANCE / 3.0;
/// Uniform ambient radiance, reflected by every surface whether lit or not (whitted's
/// choice: enough that faces neither light reaches are not black).
const AMBIENT: f32 = 0.12;

/// The default lighting for a scene seen by `camera`.
pub(crate) fn default_lighting(camera: &Camera) -> DefaultLighting {
    let (f, u, r) = (camera.forward(), camera.up(), camera.right());
    // Directions toward the lights: the key from behind the camera, above and to its
    // left; the fill from the right, level with the camera.
    let to_key = (-f + 1.2 * u - 0.7 * r).normalize();
    let to_fill = (-0.3 * f + 0.1 * u + r).normalize();
    let lights = vec![
        Light::Directional { direction: -to_key, irradiance: Vec3::splat(KEY_IRRADIANCE) },
        Light::Directional { direction: -to_fill, irradiance: Vec3::splat(FILL_IRRADIANCE) },
    ];
    DefaultLighting {
        lights,
        ambient: Vec3::splat(AMBIENT),
        note:
            "the glTF file has no lights: it is lit by a default key light (over the camera's shoulder), a fill \
               light and ambient light (--no-default-light turns them off)"
                .to_owned(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use whitted_render::Projection;

    #[test]
    fn the_key_light_comes_from_behind_and_above_the_camera() {
        let cam = Camera::new(
            Vec3::new(0.0, 0.0, 5.0),
            Vec3::ZERO,
            Vec3::Y,
            Projection::Perspective { fov_degrees: 40.0 },
        )
        .unwrap();
        let d = default_lighting(&cam);
        assert_eq!(d.lights.len(), 2);
        for l in &d.lights {
            l.validate().unwrap();
        }
        let Light::Directional { direction, .. } = d.lights[0] else { panic!("not directional") };
        // Travelling away from the camera (−z) and down.
        assert!(direction.z < 0.0 && direction.y < 0.0);
    }
}
