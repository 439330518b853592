//! Whitted's surface model: Phong shading plus mirror reflection and dielectric refraction.

use crate::error::SceneError;
use crate::metal_rough::MetalRough;
use crate::normal_map::NormalMap;
use crate::texture::Texture;
use glam::{Affine2, Vec2, Vec3};

/// The index of a material in a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct MaterialId(pub u32);

/// How the mirror reflectance varies with the angle of incidence.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MirrorFresnel {
    /// The same reflectance at every angle (Whitted's k_r).
    #[default]
    None,
    /// Schlick's approximation with the reflectance as F₀: a tinted metal that turns
    /// white at grazing angles.
    Schlick,
}

/// A cut-out (glTF's `alphaMode` `MASK`): where `alpha` (its first channel) is below
/// `cutoff`, every ray (camera, mirror, refraction and shadow rays) passes through the
/// surface as if it were not there.
#[derive(Clone, Debug, PartialEq)]
pub struct AlphaMask {
    /// The coverage, in its first channel.
    pub alpha: Texture,
    /// Coverage below this is a hole (glTF `alphaCutoff`, default 0.5).
    pub cutoff: f32,
}

impl AlphaMask {
    /// Whether the surface has a hole at (`uv`, `p`).
    #[inline]
    #[must_use]
    pub fn is_hole(&self, uv: glam::Vec2, p: Vec3) -> bool {
        self.alpha.evaluate(uv, p).x < self.cutoff
    }
}

/// pbrt's `mix` material: at each point of a surface, one of two materials, the second
/// with probability `amount` (its channels' mean; pbrt-v4's `MixMaterial`, which chooses
/// by a hash of the point rather than blending, so each choice is a whole material).
#[derive(Clone, Debug, PartialEq)]
pub struct Mix {
    /// The two materials.
    pub materials: [MaterialId; 2],
    /// The probability of the second, a float texture (the mean of the texture's channels).
    pub amount: Texture,
}

impl Mix {
    /// The material at (`uv`, `p`) for the hash `key` of the point: the first where the
    /// amount is 0 or less, the second where it is 1 or more, else the second when the
    /// key's uniform number in [0, 1) is below the amount.
    #[inline]
    #[must_use]
    pub fn choose(&self, uv: glam::Vec2, p: Vec3, key: u64) -> MaterialId {
        let amount = self.amount.evaluate(uv, p).dot(Vec3::splat(1.0 / 3.0));
        // The top 24 bits of the key as a float in [0, 1).
        let u = (key >> 40) as f32 * (1.0 / (1u32 << 24) as f32);
        self.materials[usize::from(u < amount)]
    }
}

/// The Phong exponent n of a microfacet roughness: α = √r with `remap` (pbrt's
/// `remaproughness`, `TrowbridgeReitzDistribution::RoughnessToAlpha`), else α = r, at
/// least `min_alpha` (and 10⁻⁴), then n = 2/α² − 2 (Walter et al. 2007, "Microfacet
/// Models for Refraction through Rough Surfaces", eq. 30, the Phong exponent equivalent
/// to a Beckmann roughness α), clamped to [1, 10000]. A negative or NaN roughness is 0.
#[must_use]
pub fn roughness_exponent(r: f32, remap: bool, min_alpha: f32) -> f32 {
    let r = r.max(0.0);
    let alpha = if remap { r.sqrt() } else { r }.max(1e-4).max(min_alpha);
    (2.0 / (alpha * alpha) - 2.0).clamp(1.0, 10_000.0)
}

/// A roughness that varies over a surface (pbrt's `roughness`, or `uroughness` and
/// `vroughness`, given as float textures): the highlight's exponent at each point is
/// [`roughness_exponent`] of the mean of the two, so a texture equal everywhere to a
/// constant gives the constant's exponent bit for bit.
#[derive(Clone, Debug, PartialEq)]
pub struct Roughness {
    /// The roughness along u (`roughness` itself when it is given).
    pub u: Texture,
    /// The roughness along v (`roughness` itself when it is given).
    pub v: Texture,
    /// Whether α = √roughness (pbrt's `remaproughness`, default true).
    pub remap: bool,
    /// The smallest α (the material kind's floor, as for a constant roughness).
    pub min_alpha: f32,
}

impl Roughness {
    /// The Phong exponent at (`uv`, `p`).
    #[inline]
    #[must_use]
    pub fn exponent(&self, uv: glam::Vec2, p: Vec3) -> f32 {
        let r = 0.5 * (self.u.evaluate_float(uv, p) + self.v.evaluate_float(uv, p));
        roughness_exponent(r, self.remap, self.min_alpha)
    }
}

/// A transparent interface with an index of refraction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Dielectric {
    /// The index of refraction inside (outside is 1, vacuum).
    pub ior: f32,
    /// A tint applied to the refracted light.
    pub transmit: Vec3,
    /// Beer–Lambert absorption coefficient per unit distance travelled inside, per channel.
    pub absorption: Vec3,
}

/// A surface: the Phong terms of Whitted's shading model (ambient, diffuse, specular with
/// an exponent), mirror reflectance, an optional dielectric, and emission.
///
/// Radiance leaving a point toward the viewer is (see `integrator.rs`)
/// L = L_e + k_a·k_d·L_ambient + Σ_lights (k_d/π + k_s·(n+2)/(2π)·cos^n α)·L_i·cos θ
///   + k_r·L(reflected) + k_t·L(refracted).
#[derive(Clone, Debug, PartialEq)]
pub struct Material {
    /// The material's name, for messages.
    pub name: String,
    /// k_a: the fraction of the scene's ambient light reflected, relative to the diffuse colour.
    pub ambient: Vec3,
    /// k_d: the diffuse colour.
    pub diffuse: Texture,
    /// k_s: the specular (highlight) colour.
    pub specular: Vec3,
    /// n: the Phong exponent; larger is a smaller, sharper highlight (where `roughness`
    /// is set, it decides instead, point by point).
    pub exponent: f32,
    /// A roughness texture that sets the Phong exponent at each point, if any.
    pub roughness: Option<Roughness>,
    /// A bump map: a float texture of heights along the shading normal, in scene units
    /// (pbrt's `displacement`), which tilts the shading normal (see `bump.rs`).
    pub bump: Option<Texture>,
    /// A tangent-space normal map (pbrt's `normalmap`, glTF's `normalTexture`), which
    /// replaces the shading normal (see `normal_map.rs`); with it, `bump` is not used
    /// (as in pbrt-v4).
    pub normal_map: Option<NormalMap>,
    /// k_r: the mirror reflectance (ignored for a dielectric, whose Fresnel term decides).
    pub mirror: Vec3,
    /// Whether `mirror` is F₀ of Schlick's approximation.
    pub mirror_fresnel: MirrorFresnel,
    /// A transparent interface, if any.
    pub dielectric: Option<Dielectric>,
    /// Emitted radiance, from the front face.
    pub emission: Vec3,
    /// A texture of emitted radiance that replaces `emission` where it is set (glTF's
    /// `emissiveTexture`, tinted by the emissive factor and strength), read at the
    /// surface's uv through `uv_from_surface`. What camera and specular rays see: an
    /// emissive glTF material lights nothing (as in viewers without global illumination).
    pub emission_map: Option<EmissionMap>,
    /// Whether `emission` also leaves the back face (pbrt's `twosided` area lights).
    pub emission_two_sided: bool,
    /// glTF's metallic-roughness model: when set, the diffuse texture is the base colour
    /// and k_d, k_s, k_r and the ambient term follow from it (see `metal_rough.rs`);
    /// `specular`, `mirror` and `mirror_fresnel` are not used.
    pub metal_rough: Option<MetalRough>,
    /// A cut-out, if any.
    pub alpha_mask: Option<AlphaMask>,
    /// When set, the surface is one of two other materials at each point and this
    /// material's own terms are not used (see [`Mix`]).
    pub mix: Option<Mix>,
}

/// An emission texture and where it reads the surface's coordinates (see
/// [`Material::emission_map`]).
#[derive(Clone, Debug, PartialEq)]
pub struct EmissionMap {
    /// The emitted radiance: the texture times its tint.
    pub texture: Texture,
    /// The texture's coordinates from the surface's uv (of the second set with
    /// `second_set`).
    pub uv_from_surface: Affine2,
    /// Whether the texture reads the surface's second set of coordinates (`Mesh::uvs1`).
    pub second_set: bool,
}

impl EmissionMap {
    /// The emitted radiance at a point with coordinates `uv` and `uv1` (the two sets) and
    /// position `p`.
    #[must_use]
    pub fn evaluate(&self, uv: Vec2, uv1: Vec2, p: Vec3) -> Vec3 {
        let at = if self.second_set { uv1 } else { uv };
        self.texture.evaluate(self.uv_from_surface.transform_point2(at), p)
    }
}

impl Default for Material {
    /// Matte light grey.
    fn default() -> Self {
        Self {
            name: "default".into(),
            ambient: Vec3::ONE,
            diffuse: Texture::Constant(Vec3::splat(0.7)),
            specular: Vec3::ZERO,
            exponent: 1.0,
            roughness: None,
            bump: None,
            normal_map: None,
            mirror: Vec3::ZERO,
            mirror_fresnel: MirrorFresnel::None,
            dielectric: None,
            emission: Vec3::ZERO,
            emission_map: None,
            emission_two_sided: false,
            metal_rough: None,
            alpha_mask: None,
            mix: None,
        }
    }
}

fn check_colour(name: &str, what: &str, c: Vec3) -> Result<(), SceneError> {
    if c.is_finite() && c.min_element() >= 0.0 {
        Ok(())
    } else {
        Err(SceneError::Material(format!("{name}: {what} must be finite and non-negative, got {c}")))
    }
}

impl Material {
    /// A matte material of colour `kd`.
    #[must_use]
    pub fn matte(name: &str, kd: Vec3) -> Self {
        Self { name: name.into(), diffuse: Texture::Constant(kd), ..Self::default() }
    }

    /// A perfect mirror with reflectance `kr`.
    #[must_use]
    pub fn mirror(name: &str, kr: Vec3) -> Self {
        Self {
            name: name.into(),
            diffuse: Texture::Constant(Vec3::ZERO),
            specular: Vec3::ONE,
            exponent: 200.0,
            mirror: kr,
            ..Self::default()
        }
    }

    /// Clear glass of index `ior` with a sharp highlight.
    #[must_use]
    pub fn glass(name: &str, ior: f32) -> Self {
        Self {
            name: name.into(),
            ambient: Vec3::ZERO,
            diffuse: Texture::Constant(Vec3::ZERO),
            specular: Vec3::ONE,
            exponent: 300.0,
            dielectric: Some(Dielectric { ior, transmit: Vec3::ONE, absorption: Vec3::ZERO }),
            ..Self::default()
        }
    }

    /// A material that only emits `radiance`.
    #[must_use]
    pub fn emitter(name: &str, radiance: Vec3) -> Self {
        Self {
            name: name.into(),
            ambient: Vec3::ZERO,
            diffuse: Texture::Constant(Vec3::ZERO),
            emission: radiance,
            ..Self::default()
        }
    }

    /// Whether a bump or normal map tilts the shading normal.
    #[inline]
    #[must_use]
    pub fn tilts_normal(&self) -> bool {
        self.bump.is_some() || self.normal_map.is_some()
    }

    /// Checks that every coefficient is finite and non-negative and the index positive.
    ///
    /// # Errors
    /// The first value out of range, naming the material.
    pub fn validate(&self) -> Result<(), SceneError> {
        let n = &self.name;
        check_colour(n, "ambient", self.ambient)?;
        check_colour(n, "specular", self.specular)?;
        check_colour(n, "mirror", self.mirror)?;
        check_colour(n, "emission", self.emission)?;
        match &self.diffuse {
            Texture::Constant(c) => check_colour(n, "diffuse", *c)?,
            Texture::Checker { even, odd, scale, .. } => {
                check_colour(n, "checker colour", *even)?;
                check_colour(n, "checker colour", *odd)?;
                if !(scale.is_finite() && *scale > 0.0) {
                    return Err(SceneError::Material(format!(
                        "{n}: checker scale must be positive, got {scale}"
                    )));
                }
            }
            Texture::Image { tint, scale, .. } => {
                check_colour(n, "texture tint", *tint)?;
                if !(scale.is_finite() && scale.min_element() > 0.0) {
                    return Err(SceneError::Material(format!(
                        "{n}: texture scale must be positive, got {scale}"
                    )));
                }
            }
        }
        if !(self.exponent.is_finite() && self.exponent >= 0.0) {
            return Err(SceneError::Material(format!(
                "{n}: exponent must be finite and ≥ 0, got {}",
                self.exponent
            )));
        }
        if let Some(mr) = &self.metal_rough
            && !mr.is_valid()
        {
            return Err(SceneError::Material(format!(
                "{n}: metallic and roughness must be in [0, 1], got {} and {}",
                mr.metallic, mr.roughness
            )));
        }
        if let Some(m) = &self.normal_map
            && !m.scale.is_finite()
        {
            return Err(SceneError::Material(format!(
                "{n}: normal map scale must be finite, got {}",
                m.scale
            )));
        }
        if let Some(m) = &self.mix
            && let Texture::Constant(c) = m.amount
            && !c.is_finite()
        {
            return Err(SceneError::Material(format!("{n}: mix amount must be finite, got {c}")));
        }
        if let Some(a) = &self.alpha_mask
            && !a.cutoff.is_finite()
        {
            return Err(SceneError::Material(format!("{n}: alpha cutoff must be finite, got {}", a.cutoff)));
        }
        if let Some(d) = &self.dielectric {
            if !(d.ior.is_finite() && d.ior > 0.0) {
                return Err(SceneError::Material(format!("{n}: ior must be positive, got {}", d.ior)));
            }
            check_colour(n, "transmit", d.transmit)?;
            check_colour(n, "absorption", d.absorption)?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn presets_are_valid_and_bad_values_are_named() {
        for m in [Material::default(), Material::mirror("m", Vec3::ONE), Material::glass("g", 1.5)] {
            m.validate().unwrap();
        }
        let bad = Material { exponent: f32::NAN, ..Material::matte("wall", Vec3::ONE) };
        assert!(bad.validate().unwrap_err().to_string().contains("wall: exponent"));
        let bad = Material::glass("g", -1.0);
        assert!(bad.validate().is_err());
        let bad = Material::matte("neg", Vec3::new(0.5, -0.1, 0.0));
        assert!(bad.validate().is_err());
    }

    #[test]
    fn a_mix_chooses_its_second_material_with_probability_amount() {
        let mix = |amount: f32| Mix {
            materials: [MaterialId(1), MaterialId(2)],
            amount: Texture::Constant(Vec3::splat(amount)),
        };
        let p = glam::Vec2::ZERO;
        for (amount, expected) in [(0.0, 0.0), (0.25, 0.25), (0.7, 0.7), (1.0, 1.0), (-1.0, 0.0), (2.0, 1.0)]
        {
            let n = 100_000;
            let second = (0..n)
                .filter(|&i| mix(amount).choose(p, Vec3::ZERO, crate::sampling::mix64(i)) == MaterialId(2))
                .count();
            let share = second as f32 / n as f32;
            // 100,000 Bernoulli draws: 4.5 standard deviations is below 0.0071.
            assert!((share - expected).abs() < 0.0071, "{amount}: {share}");
        }
        let bad = Material { mix: Some(mix(f32::NAN)), ..Material::default() };
        assert!(bad.validate().is_err());
    }
}
