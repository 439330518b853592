//! The tables of the TOML scene format, as read. `docs/scene-format.md` documents every
//! key; unknown keys are errors.

use super::values::{Colour, Count, NonNegative, Num, Positive, Scale2, TransformStep, V3, from_map, one_of};
use serde::Deserialize;
use serde::de::{self, Deserializer, MapAccess, Visitor};
use std::fmt;
use toml::Spanned;

/// `[camera]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CameraSpec {
    pub projection: Option<Spanned<String>>,
    pub eye: V3,
    pub look_at: V3,
    pub up: Option<V3>,
    pub fov: Option<Positive>,
    pub size: Option<Positive>,
    pub aperture: Option<NonNegative>,
    pub focus_distance: Option<Positive>,
}

/// `[film]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FilmSpec {
    pub width: Option<Count>,
    pub height: Option<Count>,
    pub samples: Option<Count>,
    pub filter: Option<FilterSpec>,
    pub exposure: Option<Num>,
    pub output: Option<String>,
}

/// `filter = "box"`, `"gaussian"`, or a table with `type`, `radius` and `sigma`.
#[derive(Debug, PartialEq)]
pub enum FilterSpec {
    Box { radius: f32 },
    Gaussian { radius: f32, sigma: f32 },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FilterTable {
    #[serde(rename = "type")]
    kind: String,
    radius: Option<Positive>,
    sigma: Option<Positive>,
}

impl FilterSpec {
    fn from_parts<E: de::Error>(kind: &str, radius: Option<f32>, sigma: Option<f32>) -> Result<Self, E> {
        match one_of::<E>(kind, &["box", "gaussian"])? {
            "box" => {
                if sigma.is_some() {
                    return Err(E::custom("a box filter has no sigma"));
                }
                Ok(Self::Box { radius: radius.unwrap_or(0.5) })
            }
            _ => Ok(Self::Gaussian { radius: radius.unwrap_or(1.5), sigma: sigma.unwrap_or(0.5) }),
        }
    }
}

impl<'de> Deserialize<'de> for FilterSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = FilterSpec;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("\"box\", \"gaussian\" or a filter table")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<FilterSpec, E> {
                FilterSpec::from_parts(s, None, None)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<FilterSpec, A::Error> {
                let t: FilterTable = from_map(map)?;
                FilterSpec::from_parts(&t.kind, t.radius.map(|r| r.0), t.sigma.map(|s| s.0))
            }
        }
        d.deserialize_any(V)
    }
}

/// `[render]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RenderSpec {
    pub max_depth: Option<Spanned<u32>>,
    pub min_throughput: Option<NonNegative>,
    pub background: Option<Colour>,
    pub ambient: Option<Colour>,
    pub accelerator: Option<Spanned<String>>,
    pub triangle_test: Option<Spanned<String>>,
    pub seed: Option<u64>,
}

/// `[materials.NAME]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialSpec {
    pub ambient: Option<Colour>,
    pub diffuse: Option<TextureSpec>,
    pub specular: Option<Colour>,
    pub exponent: Option<NonNegative>,
    pub mirror: Option<Colour>,
    pub fresnel: Option<Spanned<String>>,
    pub ior: Option<Positive>,
    pub transmit: Option<Colour>,
    pub absorption: Option<Colour>,
    pub emission: Option<Colour>,
    pub bump: Option<TextureSpec>,
    pub normal_map: Option<Spanned<String>>,
    pub normal_map_scale: Option<Num>,
}

/// A colour, or a table with `type = "checker"` or `type = "image"`.
#[derive(Debug)]
pub enum TextureSpec {
    Constant(Colour),
    Table(TextureTable),
}

/// The table form of a texture.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TextureTable {
    #[serde(rename = "type")]
    pub kind: Spanned<String>,
    pub even: Option<Colour>,
    pub odd: Option<Colour>,
    pub scale: Option<Scale2>,
    pub space: Option<Spanned<String>>,
    pub file: Option<Spanned<String>>,
    pub tint: Option<Colour>,
}

impl<'de> Deserialize<'de> for TextureSpec {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = TextureSpec;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a colour or a texture table")
            }
            fn visit_f64<E: de::Error>(self, v: f64) -> Result<TextureSpec, E> {
                Colour::deserialize(de::IntoDeserializer::<E>::into_deserializer(v))
                    .map(TextureSpec::Constant)
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<TextureSpec, E> {
                self.visit_f64(v as f64)
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<TextureSpec, E> {
                self.visit_f64(v as f64)
            }
            fn visit_seq<A: de::SeqAccess<'de>>(self, seq: A) -> Result<TextureSpec, A::Error> {
                Colour::deserialize(de::value::SeqAccessDeserializer::new(seq)).map(TextureSpec::Constant)
            }
            fn visit_map<A: MapAccess<'de>>(self, map: A) -> Result<TextureSpec, A::Error> {
                from_map(map).map(TextureSpec::Table)
            }
        }
        d.deserialize_any(V)
    }
}

/// `[[lights]]` with `type = "point"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub position: V3,
    pub intensity: Colour,
}

/// `[[lights]]` with `type = "directional"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DirectionalSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub direction: V3,
    pub irradiance: Colour,
}

/// `[[lights]]` with `type = "spot"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpotSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub position: V3,
    pub look_at: Option<V3>,
    pub direction: Option<V3>,
    pub intensity: Colour,
    pub cone_angle: Option<Positive>,
    pub falloff_start: Option<NonNegative>,
}

/// `[[lights]]` with `type = "rect"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RectLightSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub corner: V3,
    pub edge_u: V3,
    pub edge_v: V3,
    pub radiance: Colour,
    pub samples: Option<Count>,
    pub visible: Option<bool>,
    #[serde(default)]
    pub transform: Vec<TransformStep>,
}

/// `[[lights]]` with `type = "sphere"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereLightSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub center: V3,
    pub radius: Positive,
    pub radiance: Colour,
    pub samples: Option<Count>,
    pub visible: Option<bool>,
    #[serde(default)]
    pub transform: Vec<TransformStep>,
}

/// `[[objects]]` with `type = "sphere"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub center: Option<V3>,
    pub radius: Option<Positive>,
    pub material: Option<Spanned<String>>,
    #[serde(default)]
    pub transform: Vec<TransformStep>,
}

/// `[[objects]]` with `type = "box"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub min: V3,
    pub max: V3,
    pub material: Option<Spanned<String>>,
    #[serde(default)]
    pub transform: Vec<TransformStep>,
}

/// `[[objects]]` with `type = "quad"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct QuadSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub corner: V3,
    pub edge_u: V3,
    pub edge_v: V3,
    pub material: Option<Spanned<String>>,
    #[serde(default)]
    pub transform: Vec<TransformStep>,
}

/// `[[objects]]` with `type = "mesh"`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSpec {
    #[serde(rename = "type")]
    pub _kind: String,
    pub file: Spanned<String>,
    pub material: Option<Spanned<String>>,
    pub smooth: Option<bool>,
    #[serde(default)]
    pub transform: Vec<TransformStep>,
}
