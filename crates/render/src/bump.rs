//! Bump mapping: the shading normal tilted by the gradient of a float displacement
//! texture over the surface (Blinn 1978, "Simulation of Wrinkled Surfaces"; computed as
//! pbrt-v4's `Bump` in `src/pbrt/materials.h` computes it, by finite differences of the
//! texture in u and v).

use crate::surface::SurfaceInteraction;
use crate::texture::Texture;
use glam::{Vec2, Vec3};

/// The step in u and v over which the displacement is differenced. pbrt-v4's `Bump`
/// takes half the pixel footprint in uv from the ray differentials, and 0.0005 when
/// there are none (rays from lights); whitted's rays carry no differentials, so it is
/// always pbrt's 0.0005: small against a texture's features in uv (a 1024-texel image's
/// texel is 0.001), large against f32's resolution near uv = 1 (6·10⁻⁸), so the
/// differences are not rounding noise.
pub(crate) const BUMP_STEP: f32 = 0.0005;

/// The shading normal of `si` bumped by the float texture `displacement` (a height along
/// the shading normal, in scene units), where ∂p/∂u and ∂p/∂v are `dpdu` and `dpdv` (for
/// the same uv that textures see). With h the displacement and n the shading normal, the
/// bumped tangents are ∂p/∂u + (∂h/∂u)·n and ∂p/∂v + (∂h/∂v)·n (pbrt-v4 `Bump`, without
/// its h·∂n/∂u terms: whitted keeps no normal derivatives, and they vanish on flat
/// surfaces), the tangents first projected onto the plane of n so that a flat
/// displacement leaves n as it is; the bumped normal is their cross product, on n's side.
/// A displacement that does not change over the step returns `si.ns` unchanged, bit for
/// bit; degenerate tangents (a zero cross product, or anything not finite) also do.
#[must_use]
pub(crate) fn bumped_normal(displacement: &Texture, si: &SurfaceInteraction, dpdu: Vec3, dpdv: Vec3) -> Vec3 {
    let n = si.ns;
    let d = BUMP_STEP;
    let h = displacement.evaluate_float(si.uv, si.p);
    let hu = displacement.evaluate_float(si.uv + Vec2::new(d, 0.0), si.p + d * dpdu);
    let hv = displacement.evaluate_float(si.uv + Vec2::new(0.0, d), si.p + d * dpdv);
    if hu == h && hv == h {
        return n;
    }
    let tangent = |t: Vec3| t - t.dot(n) * n;
    let du = tangent(dpdu) + (hu - h) / d * n;
    let dv = tangent(dpdv) + (hv - h) / d * n;
    match du.cross(dv).try_normalize() {
        Some(b) if b.dot(n) < 0.0 => -b,
        Some(b) => b,
        None => n,
    }
}

/// ∂p/∂u and ∂p/∂v of a triangle with vertices `p` and texture coordinates `uv` (pbrt-v4
/// `Triangle::InteractionFromIntersection`, src/pbrt/shapes.h: the 2×2 system of the
/// edges p0 − p2, p1 − p2 in uv). Where the uv are degenerate (a zero determinant, or
/// tangents whose cross product vanishes), any two unit tangents perpendicular to the
/// geometric normal `ng`, as pbrt's `CoordinateSystem` gives.
#[must_use]
pub(crate) fn triangle_derivatives(p: [Vec3; 3], uv: [Vec2; 3], ng: Vec3) -> [Vec3; 2] {
    let (duv02, duv12) = (uv[0] - uv[2], uv[1] - uv[2]);
    let (dp02, dp12) = (p[0] - p[2], p[1] - p[2]);
    let det = duv02.x * duv12.y - duv02.y * duv12.x;
    if det.abs() >= 1e-9 {
        let inv = 1.0 / det;
        let dpdu = (duv12.y * dp02 - duv02.y * dp12) * inv;
        let dpdv = (duv02.x * dp12 - duv12.x * dp02) * inv;
        let cross = dpdu.cross(dpdv);
        if cross.is_finite() && cross.length_squared() > 0.0 {
            return [dpdu, dpdv];
        }
    }
    let (s, t) = ng.any_orthonormal_pair();
    [s, t]
}

/// ∂p/∂u and ∂p/∂v of a sphere of `radius` at the unit outward normal `n`, for whitted's
/// sphere uv (u = ½ + atan2(n.x, n.z)/2π around the y axis, v = ½ + asin(n.y)/π from the
/// bottom pole): with φ = 2π(u − ½) and the latitude θ = π(v − ½), p = c + r·(sin φ cos θ,
/// sin θ, cos φ cos θ), so ∂p/∂u = 2πr·(n.z, 0, −n.x) and ∂p/∂v = πr·(−n.x n.y / cos θ,
/// cos θ, −n.z n.y / cos θ), cos θ = |(n.x, n.z)|. At a pole (cos θ = 0) u is undefined:
/// two unit tangents perpendicular to n.
#[must_use]
pub(crate) fn sphere_derivatives(radius: f32, n: Vec3) -> [Vec3; 2] {
    use std::f32::consts::PI;
    let cos_lat = n.x.hypot(n.z);
    // NaN (a normal that is not finite) takes this branch too.
    if cos_lat.is_nan() || cos_lat <= 1e-6 {
        let (s, t) = n.any_orthonormal_pair();
        return [s, t];
    }
    let dpdu = 2.0 * PI * radius * Vec3::new(n.z, 0.0, -n.x);
    let dpdv = PI * radius * Vec3::new(-n.x * n.y / cos_lat, cos_lat, -n.z * n.y / cos_lat);
    [dpdu, dpdv]
}

/// A point of the z = 0 plane at `uv`, facing +z: the surface of the bump and normal
/// map tests.
#[cfg(test)]
pub(crate) fn plane_point(uv: Vec2) -> SurfaceInteraction {
    SurfaceInteraction {
        p: uv.extend(0.0),
        ng: Vec3::Z,
        ns: Vec3::Z,
        uv,
        uv1: uv,
        colour: Vec3::ONE,
        material: crate::material::MaterialId(0),
        prim: 0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::texture::Image;
    use std::sync::Arc;

    use super::plane_point;

    #[test]
    fn a_ramp_tilts_the_normal_by_its_slope() {
        // Two texels 0 and 1: bilinear between the texel centres u = 0.25 and 0.75, so a
        // height of slope 2 per unit u there, times the texture's tint 0.1: slope 0.2.
        let ramp = Image::new(2, 1, vec![Vec3::ZERO, Vec3::ONE]).unwrap();
        let tex = Texture::Image { image: Arc::new(ramp), tint: Vec3::splat(0.1), scale: Vec2::ONE };
        // On the plane z = 0 with p = (u, v, 0): ∂p/∂u = x, ∂p/∂v = y.
        let n = bumped_normal(&tex, &plane_point(Vec2::new(0.4, 0.5)), Vec3::X, Vec3::Y);
        // The height field z = 0.2u has the normal (−0.2, 0, 1)/|…|.
        let expected = Vec3::new(-0.2, 0.0, 1.0).normalize();
        assert!((n - expected).length() < 1e-3, "{n} against {expected}");
        // A surface whose u runs twice as fast in space (∂p/∂u = 2x) has half the slope.
        let n = bumped_normal(&tex, &plane_point(Vec2::new(0.4, 0.5)), 2.0 * Vec3::X, Vec3::Y);
        let expected = Vec3::new(-0.1, 0.0, 1.0).normalize();
        assert!((n - expected).length() < 1e-3, "{n} against {expected}");
    }

    #[test]
    fn a_checker_tilts_only_at_its_edges_and_a_constant_never() {
        let checker = Texture::Checker {
            even: Vec3::ZERO,
            odd: Vec3::splat(0.01),
            scale: 2.0,
            space: crate::texture::CheckerSpace::Uv,
        };
        // Inside a square: no change, bit for bit.
        for uv in [Vec2::new(0.2, 0.2), Vec2::new(0.7, 0.3)] {
            assert_eq!(bumped_normal(&checker, &plane_point(uv), Vec3::X, Vec3::Y), Vec3::Z);
        }
        // Within one step of the edge u = 0.5 (height 0 → 0.01 across it): a slope of
        // 0.01 / 0.0005 = 20 in u, the normal (−20, 0, 1)/|…|.
        let n = bumped_normal(&checker, &plane_point(Vec2::new(0.4998, 0.2)), Vec3::X, Vec3::Y);
        let expected = Vec3::new(-20.0, 0.0, 1.0).normalize();
        assert!((n - expected).length() < 1e-3, "{n} against {expected}");
        let constant = Texture::Constant(Vec3::splat(0.3));
        let si =
            SurfaceInteraction { ns: Vec3::new(0.3, 0.1, 1.0).normalize(), ..plane_point(Vec2::splat(0.5)) };
        assert_eq!(bumped_normal(&constant, &si, Vec3::X, Vec3::Y), si.ns);
    }

    #[test]
    fn degenerate_uv_give_finite_tangents_and_normals() {
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y];
        // Every vertex at the same uv, and uv along a line: no 2×2 inverse.
        for uv in [[Vec2::ZERO; 3], [Vec2::ZERO, Vec2::X, 2.0 * Vec2::X]] {
            let [du, dv] = triangle_derivatives(p, uv, Vec3::Z);
            assert!(du.is_finite() && dv.is_finite() && du.cross(dv).length() > 0.5, "{du} {dv}");
            let ramp = Image::new(2, 1, vec![Vec3::ZERO, Vec3::ONE]).unwrap();
            let tex = Texture::Image { image: Arc::new(ramp), tint: Vec3::ONE, scale: Vec2::ONE };
            let n = bumped_normal(&tex, &plane_point(Vec2::new(0.4, 0.5)), du, dv);
            assert!(n.is_finite() && (n.length() - 1.0).abs() < 1e-5, "{n}");
        }
        // Whitted's default uv (barycentric): ∂p/∂u = p1 − p0, ∂p/∂v = p2 − p0.
        let [du, dv] = triangle_derivatives(p, [Vec2::ZERO, Vec2::X, Vec2::Y], Vec3::Z);
        assert_eq!((du, dv), (Vec3::X, Vec3::Y));
        // A pole of a sphere.
        let [du, dv] = sphere_derivatives(2.0, Vec3::Y);
        assert!(du.is_finite() && dv.is_finite() && du.cross(dv).length() > 0.5);
    }

    #[test]
    fn sphere_derivatives_are_the_derivatives_of_its_uv_map() {
        // Finite differences of p(u, v) against the analytic ∂p/∂u, ∂p/∂v.
        let r = 1.5;
        let point = |u: f64, v: f64| {
            let (phi, lat) = (std::f64::consts::TAU * (u - 0.5), std::f64::consts::PI * (v - 0.5));
            glam::DVec3::new(phi.sin() * lat.cos(), lat.sin(), phi.cos() * lat.cos()) * r
        };
        for (u, v) in [(0.3, 0.6), (0.8, 0.2), (0.55, 0.9)] {
            let n = (point(u, v) / r).as_vec3();
            let [du, dv] = sphere_derivatives(r as f32, n);
            let h = 1e-6;
            let fu = ((point(u + h, v) - point(u - h, v)) / (2.0 * h)).as_vec3();
            let fv = ((point(u, v + h) - point(u, v - h)) / (2.0 * h)).as_vec3();
            assert!((du - fu).length() < 1e-3 * fu.length() && (dv - fv).length() < 1e-3 * fv.length());
            // Outward: ∂p/∂u × ∂p/∂v along n.
            assert!(du.cross(dv).normalize().dot(n) > 0.999);
        }
    }
}
