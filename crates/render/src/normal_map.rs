//! Tangent-space normal mapping: the shading normal replaced by an image's normal,
//! expressed in a frame of the surface's tangent, bitangent and normal.
//!
//! The map's RGB in [0, 1] is a unit vector in [−1, 1]³ (x = 2r − 1, y = 2g − 1,
//! z = 2b − 1), and the shading normal is normalize(x·T + y·B + z·N) (pbrt-v4 book, 4th
//! ed., §10.5.3 "Normal Mapping", `NormalMap()` in `src/pbrt/materials.h`; glTF 2.0
//! §3.9.3 `normalTexture`, whose `scale` multiplies x and y). T is ∂p/∂u (of the map's
//! coordinates) made perpendicular to the shading normal N, or a mesh's own tangent
//! (glTF `TANGENT`, or the MikkTSpace tangents a scene computes for a mesh without,
//! `tangents.rs`); B = N × T for pbrt (`Frame::FromXZ`), or for glTF ±N × T: a mesh
//! tangent's w (glTF §3.7.2.1), else the handedness of the uv mapping (+1 where
//! N × ∂p/∂u points along ∂p/∂v, MikkTSpace's bitangent sign, so mirrored uv keep their
//! bumps' direction).

use crate::surface::SurfaceInteraction;
use crate::texture::Image;
use glam::{Affine2, Vec2, Vec3};
use std::sync::Arc;

/// How a normal map's bitangent follows from the normal N and the tangent T.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Bitangent {
    /// B = N × T always (pbrt-v4's `NormalMap()`, whose frame is `Frame::FromXZ(T, N)`).
    #[default]
    NormalCrossTangent,
    /// B = ±N × T, the sign a mesh tangent's w, else the handedness of the uv mapping
    /// (glTF, MikkTSpace): −1 where uv are mirrored.
    Handed,
}

/// A tangent-space normal map (pbrt-v4's `normalmap`, glTF's `normalTexture`).
#[derive(Clone, Debug, PartialEq)]
pub struct NormalMap {
    /// The normals, as linear RGB in [0, 1] (no sRGB decoding).
    pub image: Arc<Image>,
    /// A factor on the tangent-space normal's x and y (glTF's `scale`; 1 for pbrt).
    pub scale: f32,
    /// The map's coordinates from the surface's uv (identity, or the difference between
    /// a glTF normal texture's `KHR_texture_transform` and the mesh's uv's).
    pub uv_from_surface: Affine2,
    /// The bitangent's rule.
    pub bitangent: Bitangent,
    /// Whether the map reads the surface's second coordinate set
    /// ([`SurfaceInteraction::uv1`], `Mesh::uvs1`: a glTF normal texture on another
    /// `TEXCOORD_n` than the base colour texture's) rather than its first (`uv`).
    pub second_set: bool,
}

impl NormalMap {
    /// A map read at the surface's own uv, with `scale` 1 and pbrt's bitangent.
    #[must_use]
    pub fn new(image: Arc<Image>) -> Self {
        Self {
            image,
            scale: 1.0,
            uv_from_surface: Affine2::IDENTITY,
            bitangent: Bitangent::NormalCrossTangent,
            second_set: false,
        }
    }

    /// The tangent-space normal (not normalised) at surface coordinates `uv`:
    /// ((2r − 1)·scale, (2g − 1)·scale, 2b − 1).
    #[must_use]
    pub fn local_normal(&self, uv: Vec2) -> Vec3 {
        let c = self.image.bilinear(self.uv_from_surface.transform_point2(uv)) * 2.0 - Vec3::ONE;
        Vec3::new(c.x * self.scale, c.y * self.scale, c.z)
    }

    /// ∂p/∂u and ∂p/∂v of the map's coordinates from those of the surface's: with
    /// uv' = L·uv + o, [∂p/∂u' ∂p/∂v'] = [∂p/∂u ∂p/∂v]·L⁻¹ (unchanged where L has no
    /// inverse).
    #[must_use]
    pub(crate) fn map_derivatives(&self, [dpdu, dpdv]: [Vec3; 2]) -> [Vec3; 2] {
        let l = self.uv_from_surface.matrix2;
        if l == glam::Mat2::IDENTITY {
            return [dpdu, dpdv];
        }
        let det = l.determinant();
        if !(det.is_finite() && det.abs() > 1e-12) {
            return [dpdu, dpdv];
        }
        let inv = l.inverse();
        [dpdu * inv.x_axis.x + dpdv * inv.x_axis.y, dpdu * inv.y_axis.x + dpdv * inv.y_axis.y]
    }
}

/// The handedness of the uv mapping at shading normal `n`: +1 where n × ∂p/∂u points
/// along ∂p/∂v (a mapping seen unmirrored from the front), −1 where uv are mirrored.
#[must_use]
pub(crate) fn handedness(n: Vec3, dpdu: Vec3, dpdv: Vec3) -> f32 {
    if n.cross(dpdu).dot(dpdv) < 0.0 { -1.0 } else { 1.0 }
}

/// The shading normal of `si` (its `ns` the normal N of the frame) under normal map `map`,
/// with tangent `tangent` (any length, not necessarily perpendicular to N: Gram–Schmidt
/// makes it so) and bitangent sign `sign`: normalize(x·T + y·B + z·N), B = sign·N × T.
/// A tangent along N (or not finite) or a zero mapped normal leaves `si.ns` as it is.
#[must_use]
pub(crate) fn mapped_normal(map: &NormalMap, si: &SurfaceInteraction, tangent: Vec3, sign: f32) -> Vec3 {
    let n = si.ns;
    let Some(t) = (tangent - n.dot(tangent) * n).try_normalize() else { return n };
    let b = sign * n.cross(t);
    let local = map.local_normal(if map.second_set { si.uv1 } else { si.uv });
    (local.x * t + local.y * b + local.z * n).try_normalize().unwrap_or(n)
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::bump::plane_point;

    /// A one-texel map of the unit normal `n` (as RGB = (n + 1)/2).
    pub(crate) fn constant_map(n: Vec3) -> NormalMap {
        NormalMap::new(Arc::new(Image::new(1, 1, vec![(n.normalize() + Vec3::ONE) * 0.5]).unwrap()))
    }

    #[test]
    fn a_flat_map_keeps_the_normal_and_a_tilted_one_turns_it_in_the_tangent_frame() {
        let si = plane_point(Vec2::splat(0.5));
        let flat = constant_map(Vec3::Z);
        assert!((mapped_normal(&flat, &si, Vec3::X, 1.0) - Vec3::Z).length() < 1e-6);
        let tilt = Vec3::new(0.6, 0.0, 0.8);
        let map = constant_map(tilt);
        // T = x, B = z × x = y: the map's x is the world's x.
        let n = mapped_normal(&map, &si, Vec3::X, 1.0);
        assert!((n - tilt).length() < 1e-5, "{n}");
        // A tangent along y turns the frame a quarter: the map's x is the world's y.
        let n = mapped_normal(&map, &si, Vec3::new(0.0, 2.0, 0.5), 1.0);
        assert!((n - Vec3::new(0.0, 0.6, 0.8)).length() < 1e-5, "{n}");
        // The map's y follows the bitangent's sign.
        let up = constant_map(Vec3::new(0.0, 0.6, 0.8));
        assert!((mapped_normal(&up, &si, Vec3::X, 1.0) - Vec3::new(0.0, 0.6, 0.8)).length() < 1e-5);
        assert!((mapped_normal(&up, &si, Vec3::X, -1.0) - Vec3::new(0.0, -0.6, 0.8)).length() < 1e-5);
        // A degenerate tangent keeps the normal, bit for bit.
        assert_eq!(mapped_normal(&map, &si, Vec3::Z, 1.0), Vec3::Z);
        assert_eq!(mapped_normal(&map, &si, Vec3::NAN, 1.0), Vec3::Z);
    }

    #[test]
    fn scale_multiplies_x_and_y_only() {
        let si = plane_point(Vec2::splat(0.5));
        let map = NormalMap { scale: 0.5, ..constant_map(Vec3::new(0.6, 0.0, 0.8)) };
        let n = mapped_normal(&map, &si, Vec3::X, 1.0);
        let want = Vec3::new(0.3, 0.0, 0.8).normalize();
        assert!((n - want).length() < 1e-3, "{n} against {want}");
        let none = NormalMap { scale: 0.0, ..map };
        assert!((mapped_normal(&none, &si, Vec3::X, 1.0) - Vec3::Z).length() < 1e-6);
    }

    #[test]
    fn handedness_and_uv_transforms_give_the_maps_own_derivatives() {
        assert_eq!(handedness(Vec3::Z, Vec3::X, Vec3::Y), 1.0);
        assert_eq!(handedness(Vec3::Z, Vec3::X, -Vec3::Y), -1.0);
        // uv' = 2u, v' = v: p moves half as far per unit of u'.
        let map =
            NormalMap { uv_from_surface: Affine2::from_scale(Vec2::new(2.0, 1.0)), ..constant_map(Vec3::Z) };
        assert_eq!(map.map_derivatives([Vec3::X, Vec3::Y]), [0.5 * Vec3::X, Vec3::Y]);
        // A quarter turn of the map's coordinates turns its tangent a quarter.
        let turn = NormalMap {
            uv_from_surface: Affine2::from_angle(std::f32::consts::FRAC_PI_2),
            ..constant_map(Vec3::Z)
        };
        let [du, dv] = turn.map_derivatives([Vec3::X, Vec3::Y]);
        assert!((du - Vec3::NEG_Y).length() < 1e-6 && (dv - Vec3::X).length() < 1e-6, "{du} {dv}");
    }
}
