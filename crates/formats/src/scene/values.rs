//! Checked values of the TOML scene format: each rejects a bad value when it is read,
//! so the error carries the value's position.

use glam::{Affine3A, Mat4, Vec2, Vec3, Vec4};
use serde::de::{self, Deserialize, Deserializer, IgnoredAny, MapAccess, SeqAccess, Visitor};
use std::fmt;

/// A finite number.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Num(pub f32);

/// A finite number greater than zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Positive(pub f32);

/// A finite number of at least zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NonNegative(pub f32);

/// An integer of at least one.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Count(pub u32);

/// A point or vector: an array of three finite numbers.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct V3(pub Vec3);

/// A colour: one number (grey) or an array of three, all finite and ≥ 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Colour(pub Vec3);

/// A scale: one number (uniform) or an array of three, all finite and non-zero.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale3(pub Vec3);

/// A texture scale: one number or an array of two, all positive.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scale2(pub Vec2);

fn number<E: de::Error>(v: f64, check: fn(f64) -> bool, what: &str) -> Result<f32, E> {
    let x = v as f32;
    if v.is_finite() && x.is_finite() && check(x as f64) {
        Ok(x)
    } else {
        Err(E::custom(format!("expected {what}, found {v}")))
    }
}

macro_rules! number_visitor {
    ($ty:ident, $what:expr, $check:expr) => {
        impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct V;
                impl<'de> Visitor<'de> for V {
                    type Value = $ty;
                    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                        f.write_str($what)
                    }
                    fn visit_f64<E: de::Error>(self, v: f64) -> Result<$ty, E> {
                        number(v, $check, $what).map($ty)
                    }
                    fn visit_i64<E: de::Error>(self, v: i64) -> Result<$ty, E> {
                        self.visit_f64(v as f64)
                    }
                    fn visit_u64<E: de::Error>(self, v: u64) -> Result<$ty, E> {
                        self.visit_f64(v as f64)
                    }
                }
                d.deserialize_any(V)
            }
        }
    };
}

number_visitor!(Num, "a finite number", |_| true);
number_visitor!(Positive, "a positive number", |x| x > 0.0);
number_visitor!(NonNegative, "a number ≥ 0", |x| x >= 0.0);

impl<'de> Deserialize<'de> for Count {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = Count;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a positive integer")
            }
            fn visit_i64<E: de::Error>(self, v: i64) -> Result<Count, E> {
                match u32::try_from(v) {
                    Ok(n) if n >= 1 => Ok(Count(n)),
                    _ => Err(E::custom(format!("expected a positive integer, found {v}"))),
                }
            }
            fn visit_u64<E: de::Error>(self, v: u64) -> Result<Count, E> {
                self.visit_i64(i64::try_from(v).unwrap_or(i64::MAX))
            }
        }
        d.deserialize_any(V)
    }
}

/// Reads exactly `N` numbers from a sequence, each passing `check`.
fn fixed<'de, A: SeqAccess<'de>, const N: usize>(
    mut seq: A,
    what: &str,
    check: fn(f64) -> bool,
) -> Result<[f32; N], A::Error> {
    let mut out = [0.0f32; N];
    for (i, slot) in out.iter_mut().enumerate() {
        let v: f64 = seq
            .next_element()?
            .ok_or_else(|| de::Error::custom(format!("expected {what}, found only {i} values")))?;
        *slot = number(v, check, what)?;
    }
    if seq.next_element::<IgnoredAny>()?.is_some() {
        return Err(de::Error::custom(format!("expected {what}, found more than {N} values")));
    }
    Ok(out)
}

macro_rules! array_visitor {
    ($ty:ident, $what:expr, $check:expr, |$arr:ident| $from_seq:expr, |$x:ident| $from_num:expr) => {
        impl<'de> Deserialize<'de> for $ty {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                struct V;
                impl<'de> Visitor<'de> for V {
                    type Value = $ty;
                    fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                        f.write_str($what)
                    }
                    fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<$ty, A::Error> {
                        let $arr = fixed(seq, $what, $check)?;
                        Ok($from_seq)
                    }
                    fn visit_f64<E: de::Error>(self, v: f64) -> Result<$ty, E> {
                        let $x: Option<f32> = Some(number(v, $check, $what)?);
                        $from_num.ok_or_else(|| E::custom(format!("expected {}, found {v}", $what)))
                    }
                    fn visit_i64<E: de::Error>(self, v: i64) -> Result<$ty, E> {
                        self.visit_f64(v as f64)
                    }
                    fn visit_u64<E: de::Error>(self, v: u64) -> Result<$ty, E> {
                        self.visit_f64(v as f64)
                    }
                }
                d.deserialize_any(V)
            }
        }
    };
}

array_visitor!(V3, "an array of 3 finite numbers", |_| true, |a| V3(Vec3::from(a)), |_x| None::<V3>);
array_visitor!(
    Colour,
    "a colour (a number ≥ 0 or an array of 3)",
    |x| x >= 0.0,
    |a| Colour(Vec3::from(a)),
    |x| x.map(|g| Colour(Vec3::splat(g)))
);
array_visitor!(
    Scale3,
    "a non-zero scale (a number or an array of 3)",
    |x| x != 0.0,
    |a| Scale3(Vec3::from(a)),
    |x| x.map(|s| Scale3(Vec3::splat(s)))
);
array_visitor!(
    Scale2,
    "a positive scale (a number or an array of 2)",
    |x| x > 0.0,
    |a| Scale2(Vec2::from(a)),
    |x| x.map(|s| Scale2(Vec2::splat(s)))
);

/// One step of a transform list.
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
#[serde(rename_all = "lowercase", deny_unknown_fields)]
pub enum TransformStep {
    /// Move by a vector.
    Translate(V3),
    /// Turn about an axis through the origin.
    Rotate(RotateSpec),
    /// Scale about the origin.
    Scale(Scale3),
    /// An affine 4×4 matrix, row by row (the last row must be 0 0 0 1).
    Matrix(Matrix4),
}

/// A rotation by `degrees` about `axis` (right-handed: counter-clockwise looking down the axis).
#[derive(Clone, Copy, Debug, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RotateSpec {
    /// The axis (need not be unit, must not be zero).
    pub axis: V3,
    /// The angle.
    pub degrees: Num,
}

/// A 4×4 matrix, row by row.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Matrix4(pub Mat4);

impl<'de> Deserialize<'de> for Matrix4 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Matrix4;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("4 rows of 4 finite numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<Matrix4, A::Error> {
                let mut rows = [Vec4::ZERO; 4];
                for (i, row) in rows.iter_mut().enumerate() {
                    let r: Row4 = seq
                        .next_element()?
                        .ok_or_else(|| de::Error::custom(format!("expected 4 rows, found {i}")))?;
                    *row = r.0;
                }
                if seq.next_element::<IgnoredAny>()?.is_some() {
                    return Err(de::Error::custom("expected 4 rows, found more"));
                }
                Ok(Matrix4(Mat4::from_cols(rows[0], rows[1], rows[2], rows[3]).transpose()))
            }
        }
        d.deserialize_seq(V)
    }
}

struct Row4(Vec4);

impl<'de> Deserialize<'de> for Row4 {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Row4;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("a row of 4 finite numbers")
            }
            fn visit_seq<A: SeqAccess<'de>>(self, seq: A) -> Result<Row4, A::Error> {
                Ok(Row4(Vec4::from(fixed::<A, 4>(seq, "a row of 4 finite numbers", |_| true)?)))
            }
        }
        d.deserialize_seq(V)
    }
}

/// world_from_object for a list of steps applied in the order listed: the first step acts
/// on the object first, so world_from_object = Tₙ ∘ … ∘ T₁.
///
/// # Errors
/// A zero rotation axis, a matrix whose last row is not 0 0 0 1, or a singular result.
pub fn compose(steps: &[TransformStep]) -> Result<Affine3A, String> {
    let mut m = Affine3A::IDENTITY;
    for step in steps {
        let t = match *step {
            TransformStep::Translate(V3(v)) => Affine3A::from_translation(v),
            TransformStep::Rotate(RotateSpec { axis: V3(axis), degrees: Num(deg) }) => {
                let axis = axis.try_normalize().ok_or("rotate: the axis must not be zero")?;
                Affine3A::from_axis_angle(axis, deg.to_radians())
            }
            TransformStep::Scale(Scale3(s)) => Affine3A::from_scale(s),
            TransformStep::Matrix(Matrix4(mat)) => {
                if mat.row(3) != Vec4::new(0.0, 0.0, 0.0, 1.0) {
                    return Err("matrix: the last row must be [0, 0, 0, 1] (only affine transforms)".into());
                }
                Affine3A::from_mat4(mat)
            }
        };
        m = t * m;
    }
    let det = m.matrix3.determinant();
    if !(det.is_finite() && det != 0.0) {
        return Err("the transform is singular (it flattens the object)".into());
    }
    Ok(m)
}

/// A value that must be a string from a fixed list; the error lists them.
pub fn one_of<'a, E: de::Error>(s: &str, options: &[&'a str]) -> Result<&'a str, E> {
    options.iter().copied().find(|o| *o == s).ok_or_else(|| {
        E::custom(format!(
            "expected one of {}, found \"{s}\"",
            options.iter().map(|o| format!("\"{o}\"")).collect::<Vec<_>>().join(", ")
        ))
    })
}

/// Deserializes a map by handing it to `T`'s own `Deserialize` (used by visitors that take
/// either a short form or a table).
pub fn from_map<'de, A: MapAccess<'de>, T: Deserialize<'de>>(map: A) -> Result<T, A::Error> {
    T::deserialize(de::value::MapAccessDeserializer::new(map))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(serde::Deserialize, Debug)]
    struct T {
        n: Option<Num>,
        p: Option<Positive>,
        v: Option<V3>,
        c: Option<Colour>,
        k: Option<Count>,
        t: Option<Vec<TransformStep>>,
    }

    fn parse(s: &str) -> Result<T, String> {
        toml::from_str::<T>(s).map_err(|e| e.message().to_owned())
    }

    #[test]
    fn good_values() {
        let t = parse("n = 3\np = 0.5\nv = [1, 2.5, -3]\nc = 0.25\nk = 7").unwrap();
        assert_eq!(t.n, Some(Num(3.0)));
        assert_eq!(t.v, Some(V3(Vec3::new(1.0, 2.5, -3.0))));
        assert_eq!(t.c, Some(Colour(Vec3::splat(0.25))));
        assert_eq!(t.k, Some(Count(7)));
        assert_eq!(t.p, Some(Positive(0.5)));
        assert_eq!(parse("c = [0.1, 0.2, 0.3]").unwrap().c, Some(Colour(Vec3::new(0.1, 0.2, 0.3))));
    }

    #[test]
    fn bad_values_say_what_was_expected() {
        let cases = [
            ("n = nan", "expected a finite number, found NaN"),
            ("n = inf", "expected a finite number, found inf"),
            ("n = \"wide\"", "invalid type: string \"wide\", expected a finite number"),
            ("p = 0", "expected a positive number, found 0"),
            ("p = -2", "expected a positive number, found -2"),
            ("v = [1, 2]", "expected an array of 3 finite numbers, found only 2 values"),
            ("v = [1, 2, 3, 4]", "found more than 3 values"),
            ("v = [1, nan, 3]", "expected an array of 3 finite numbers, found NaN"),
            ("c = -1", "found -1"),
            ("k = 0", "expected a positive integer, found 0"),
            ("k = 1.5", "expected a positive integer"),
        ];
        for (src, expected) in cases {
            let e = parse(src).unwrap_err();
            assert!(e.contains(expected), "{src}: {e:?}");
        }
    }

    #[test]
    fn transforms_apply_in_listed_order() {
        let t = parse(
            "t = [{ scale = 2 }, { translate = [1, 0, 0] }, { rotate = { axis = [0, 0, 1], degrees = 90 } }]",
        )
        .unwrap();
        let m = compose(&t.t.unwrap()).unwrap();
        // (1,0,0) → scale → (2,0,0) → translate → (3,0,0) → rotate 90° about z → (0,3,0).
        assert!((m.transform_point3(Vec3::X) - Vec3::new(0.0, 3.0, 0.0)).length() < 1e-5);
        let t = parse("t = [{ matrix = [[1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]] }]").unwrap();
        assert_eq!(compose(&t.t.unwrap()).unwrap().transform_point3(Vec3::ZERO), Vec3::new(5.0, 0.0, 0.0));
        let t = parse("t = [{ matrix = [[1, 0, 0, 5], [0, 1, 0, 0], [0, 0, 1, 0], [1, 0, 0, 1]] }]").unwrap();
        assert!(compose(&t.t.unwrap()).unwrap_err().contains("affine"));
        let t = parse("t = [{ rotate = { axis = [0, 0, 0], degrees = 9 } }]").unwrap();
        assert!(compose(&t.t.unwrap()).is_err());
        assert!(parse("t = [{ scale = 0 }]").is_err());
        assert!(parse("t = [{ shear = 1 }]").unwrap_err().contains("unknown variant"));
    }
}
