//! Which texture coordinates a material's textures read: the base colour texture's
//! `texCoord` set and `KHR_texture_transform` (or, without one, the normal texture's),
//! applied to a primitive's coordinates as they are read; and the normal texture's map
//! from those coordinates to its own.

use glam::{Affine2, Mat2, Vec2};

/// The coordinate set and affine map of a texture (identity on set 0 without).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct UvMap {
    /// The `TEXCOORD_n` set read.
    pub(crate) set: u32,
    /// Rows of the 2×3 affine map T·R·S.
    row_u: [f32; 3],
    row_v: [f32; 3],
}

impl Default for UvMap {
    fn default() -> Self {
        Self { set: 0, row_u: [1.0, 0.0, 0.0], row_v: [0.0, 1.0, 0.0] }
    }
}

impl UvMap {
    /// The map a primitive of material `m` reads its coordinates through: its base colour
    /// texture's, else its normal texture's, else the identity on set 0.
    pub(crate) fn of(m: &gltf::Material<'_>) -> Self {
        match m.pbr_metallic_roughness().base_color_texture() {
            Some(info) => Self::of_info(&info),
            None => m.normal_texture().map_or_else(Self::default, |n| Self::of_normal(&n)),
        }
    }

    /// The identity on `TEXCOORD_set`: how a mesh's second coordinate set is stored
    /// (`Mesh::uvs1`), for a texture to map through its own transform.
    pub(crate) fn identity(set: u32) -> Self {
        Self { set, ..Self::default() }
    }

    /// The second set the primitives hold (`Mesh::uvs1`) besides their own (`of`): the
    /// one the material's emissive texture reads when it is another, else the one its
    /// normal texture reads when that is another. (A material whose textures read three
    /// sets has its normal texture read the primitives' own, with a warning.)
    pub(crate) fn second_set(m: &gltf::Material<'_>) -> Option<u32> {
        let own = Self::of(m).set;
        let emissive = m.emissive_texture().map(|e| Self::of_info(&e).set);
        let normal = m.normal_texture().map(|n| Self::of_normal(&n).set);
        [emissive, normal].into_iter().flatten().find(|&set| set != own)
    }

    /// What a texture of material `m` on `TEXCOORD_set` reads its coordinates from, and
    /// whether that is the primitives' second set: their own coordinates (`of`), or the
    /// second set they hold (`second_set`, stored untransformed: the identity map);
    /// `None` for a set they do not hold (a third).
    pub(crate) fn source(m: &gltf::Material<'_>, set: u32) -> Option<(Self, bool)> {
        let own = Self::of(m);
        if set == own.set {
            Some((own, false))
        } else if Self::second_set(m) == Some(set) {
            Some((Self::identity(set), true))
        } else {
            None
        }
    }

    /// The map of a texture info (a base colour or an emissive texture): its `texCoord`
    /// and its `KHR_texture_transform`.
    pub(crate) fn of_info(info: &gltf::texture::Info<'_>) -> Self {
        let mut map = Self { set: info.tex_coord(), ..Self::default() };
        if let Some(t) = info.texture_transform() {
            map = Self::transform(t.offset(), t.rotation(), t.scale());
            // The extension's texCoord overrides the texture's (KHR_texture_transform).
            map.set = t.tex_coord().unwrap_or(info.tex_coord());
        }
        map
    }

    /// The map of a normal texture: its `texCoord` and its `KHR_texture_transform` (read
    /// from the extension's JSON: the `gltf` crate offers the transform of texture infos
    /// only); members that are missing or not numbers are the identity's.
    pub(crate) fn of_normal(n: &gltf::material::NormalTexture<'_>) -> Self {
        let Some(t) = n.extension_value("KHR_texture_transform") else {
            return Self { set: n.tex_coord(), ..Self::default() };
        };
        let num = |v: Option<&serde_json::Value>, d: f32| {
            v.and_then(serde_json::Value::as_f64).map_or(d, |x| x as f32)
        };
        let pair = |key: &str, d: f32| {
            let v = t.get(key);
            [num(v.and_then(|v| v.get(0)), d), num(v.and_then(|v| v.get(1)), d)]
        };
        let mut map = Self::transform(pair("offset", 0.0), num(t.get("rotation"), 0.0), pair("scale", 1.0));
        map.set = t
            .get("texCoord")
            .and_then(serde_json::Value::as_u64)
            .and_then(|s| u32::try_from(s).ok())
            .unwrap_or(n.tex_coord());
        map
    }

    /// The map as an affine map of glTF's uv.
    fn affine(&self) -> Affine2 {
        let (a, b) = (self.row_u, self.row_v);
        Affine2::from_cols(Vec2::new(a[0], b[0]), Vec2::new(a[1], b[1]), Vec2::new(a[2], b[2]))
    }

    /// `self`'s coordinates from those `mesh` gave a primitive, both as whitted's (v
    /// flipped): F·A_self·A_mesh⁻¹·F with F(u, v) = (u, 1 − v). The identity where the
    /// two maps are equal or `mesh`'s has no inverse.
    pub(crate) fn relative_to(&self, mesh: &Self) -> Affine2 {
        let (a, m) = (self.affine(), mesh.affine());
        let det = m.matrix2.determinant();
        if a == m || det.is_nan() || det.abs() <= 1e-12 {
            return Affine2::IDENTITY;
        }
        let flip =
            Affine2::from_mat2_translation(Mat2::from_diagonal(Vec2::new(1.0, -1.0)), Vec2::new(0.0, 1.0));
        flip * a * m.inverse() * flip
    }

    /// uv' = T·R·S·uv (KHR_texture_transform, "Overview": T the offset, R the rotation
    /// counter-clockwise in uv space by `rotation` radians, S the scale); non-finite values
    /// are the identity's. R's rows are (c, s) and (−s, c): counter-clockwise with v running
    /// down, as the sample model TextureTransformTest, three.js and Blender have it; the
    /// extension's GLSL listing has the transpose, an error in the listing
    /// (KhronosGroup/glTF issue #1563).
    fn transform(offset: [f32; 2], rotation: f32, scale: [f32; 2]) -> Self {
        let fin = |x: f32, d: f32| if x.is_finite() { x } else { d };
        let (ox, oy) = (fin(offset[0], 0.0), fin(offset[1], 0.0));
        let (sx, sy) = (fin(scale[0], 1.0), fin(scale[1], 1.0));
        let (s, c) = fin(rotation, 0.0).sin_cos();
        Self { set: 0, row_u: [c * sx, s * sy, ox], row_v: [-s * sx, c * sy, oy] }
    }

    /// glTF coordinates `uv` mapped, then as whitted's (v flipped: glTF's v runs down the
    /// image, whitted's up).
    pub(crate) fn apply(&self, [u, v]: [f32; 2]) -> Vec2 {
        let (a, b) = (self.row_u, self.row_v);
        let tu = a[0] * u + a[1] * v + a[2];
        let tv = b[0] * u + b[1] * v + b[2];
        Vec2::new(tu, 1.0 - tv)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_transform_offsets_rotates_and_scales() {
        assert_eq!(UvMap::default().apply([0.25, 0.75]), Vec2::new(0.25, 0.25));
        let shift = UvMap::transform([0.5, 0.0], 0.0, [2.0, 1.0]);
        assert_eq!(shift.apply([0.25, 0.5]), Vec2::new(1.0, 0.5));
        // A quarter turn: (1, 0) → (0, −1) in glTF's uv (R's rows are (c, s) and (−s, c)).
        let turn = UvMap::transform([0.0, 0.0], std::f32::consts::FRAC_PI_2, [1.0, 1.0]);
        let p = turn.apply([1.0, 0.0]);
        assert!((p - Vec2::new(0.0, 2.0)).length() < 1e-6, "{p}");
        assert_eq!(UvMap::transform([f32::NAN, 0.0], f32::INFINITY, [1.0, f32::NAN]), UvMap::default());
    }

    #[test]
    fn a_normal_textures_coordinates_follow_from_the_meshs() {
        let mesh = UvMap::transform([0.5, 0.25], 0.3, [2.0, 3.0]);
        let normal = UvMap::transform([0.1, 0.0], -0.7, [0.5, 1.5]);
        let rel = normal.relative_to(&mesh);
        for g in [[0.2, 0.3], [0.9, -0.4], [1.5, 0.75]] {
            let via = rel.transform_point2(mesh.apply(g));
            assert!((via - normal.apply(g)).length() < 1e-5, "{via} against {}", normal.apply(g));
        }
        assert_eq!(mesh.relative_to(&mesh), Affine2::IDENTITY);
    }
}
