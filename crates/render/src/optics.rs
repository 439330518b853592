//! Reflection, refraction and Fresnel: the optics of a Whitted ray tracer.
//!
//! Directions point along the ray: `d` arrives at the surface, the normal `n` is unit
//! and faces against `d` (n·d ≤ 0).

use glam::Vec3;

/// The mirror direction r = d − 2(d·n)n (law of reflection).
#[inline]
#[must_use]
pub fn reflect(d: Vec3, n: Vec3) -> Vec3 {
    d - 2.0 * d.dot(n) * n
}

/// The refracted direction for the relative index η = ηᵢ/ηₜ, or `None` under total
/// internal reflection. With cos θᵢ = −n·d and sin²θₜ = η²(1 − cos²θᵢ) (Snell's law),
/// t = η·d + (η·cos θᵢ − cos θₜ)·n (Heckbert, in Glassner (ed.), *An Introduction to
/// Ray Tracing*, 1989, §5.2; pbrt-v4 eq. 9.4). `d` must be unit for `t` to be unit.
#[inline]
#[must_use]
pub fn refract(d: Vec3, n: Vec3, eta: f32) -> Option<Vec3> {
    let cos_i = (-n.dot(d)).min(1.0);
    let sin2_t = eta * eta * (1.0 - cos_i * cos_i).max(0.0);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(eta * d + (eta * cos_i - cos_t) * n)
}

/// cos θₜ from cos θᵢ by Snell's law, or `None` under total internal reflection.
#[inline]
fn cos_transmitted(cos_i: f32, eta_i: f32, eta_t: f32) -> Option<f32> {
    let sin_i2 = (1.0 - cos_i * cos_i).max(0.0);
    let sin_t2 = (eta_i / eta_t).powi(2) * sin_i2;
    if sin_t2 >= 1.0 { None } else { Some((1.0 - sin_t2).sqrt()) }
}

/// The exact Fresnel reflectance of a dielectric interface for unpolarised light:
/// F = (r∥² + r⊥²)/2 with r∥ = (ηₜcos θᵢ − ηᵢcos θₜ)/(ηₜcos θᵢ + ηᵢcos θₜ) and
/// r⊥ = (ηᵢcos θᵢ − ηₜcos θₜ)/(ηᵢcos θᵢ + ηₜcos θₜ) (Born & Wolf, *Principles of
/// Optics*, §1.5.2; pbrt-v4 eq. 9.5). 1 under total internal reflection.
#[inline]
#[must_use]
pub fn fresnel_dielectric(cos_i: f32, eta_i: f32, eta_t: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let Some(cos_t) = cos_transmitted(cos_i, eta_i, eta_t) else {
        return 1.0;
    };
    let r_par = (eta_t * cos_i - eta_i * cos_t) / (eta_t * cos_i + eta_i * cos_t);
    let r_perp = (eta_i * cos_i - eta_t * cos_t) / (eta_i * cos_i + eta_t * cos_t);
    let f = 0.5 * (r_par * r_par + r_perp * r_perp);
    if f.is_finite() { f.min(1.0) } else { 1.0 }
}

/// The Fresnel transmittance T = (ηₜcos θₜ)/(ηᵢcos θᵢ)·(t∥² + t⊥²)/2, from the
/// transmission amplitudes t∥ = 2ηᵢcos θᵢ/(ηₜcos θᵢ + ηᵢcos θₜ) and
/// t⊥ = 2ηᵢcos θᵢ/(ηᵢcos θᵢ + ηₜcos θₜ) (Born & Wolf §1.5.3). Energy conservation makes
/// it 1 − [`fresnel_dielectric`]; it is computed independently so tests can check that.
#[must_use]
pub fn fresnel_dielectric_transmittance(cos_i: f32, eta_i: f32, eta_t: f32) -> f32 {
    let cos_i = cos_i.clamp(0.0, 1.0);
    let Some(cos_t) = cos_transmitted(cos_i, eta_i, eta_t) else {
        return 0.0;
    };
    let t_par = 2.0 * eta_i * cos_i / (eta_t * cos_i + eta_i * cos_t);
    let t_perp = 2.0 * eta_i * cos_i / (eta_i * cos_i + eta_t * cos_t);
    (eta_t * cos_t) / (eta_i * cos_i) * 0.5 * (t_par * t_par + t_perp * t_perp)
}

/// Schlick's approximation F₀ + (1 − F₀)(1 − cos θ)⁵ (Schlick 1994, "An Inexpensive BRDF
/// Model for Physically-based Rendering", eq. 24), per colour channel: the tint of a metal.
#[inline]
#[must_use]
pub fn schlick(f0: Vec3, cos_theta: f32) -> Vec3 {
    let m = (1.0 - cos_theta.clamp(0.0, 1.0)).powi(5);
    f0 + (Vec3::ONE - f0) * m
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn unit(x: f32, y: f32, z: f32) -> Option<Vec3> {
        Vec3::new(x, y, z).try_normalize()
    }

    /// A unit direction d and a unit normal n facing against it.
    fn facing_pair() -> impl Strategy<Value = (Vec3, Vec3)> {
        (-1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0, -1.0f32..1.0).prop_filter_map(
            "non-zero, non-grazing",
            |(a, b, c, x, y, z)| {
                let d = unit(a, b, c)?;
                let mut n = unit(x, y, z)?;
                if n.dot(d) > 0.0 {
                    n = -n;
                }
                (n.dot(d) < -1e-3).then_some((d, n))
            },
        )
    }

    proptest! {
        #[test]
        fn reflection_is_unit_and_obeys_the_law_of_reflection((d, n) in facing_pair()) {
            let r = reflect(d, n);
            prop_assert!((r.length() - 1.0).abs() < 1e-5);
            // Angle of incidence equals angle of reflection, on the other side.
            prop_assert!((r.dot(n) + d.dot(n)).abs() < 1e-5);
            // r lies in the plane of d and n.
            prop_assert!(r.dot(d.cross(n)).abs() < 1e-5);
        }

        #[test]
        fn refraction_is_unit_and_obeys_snell((d, n) in facing_pair(), eta_i in 1.0f32..2.5, eta_t in 1.0f32..2.5) {
            let eta = eta_i / eta_t;
            let sin_i = d.cross(n).length();
            match refract(d, n, eta) {
                Some(t) => {
                    prop_assert!((t.length() - 1.0).abs() < 1e-4);
                    let sin_t = t.cross(n).length();
                    prop_assert!((eta_i * sin_i - eta_t * sin_t).abs() < 1e-4, "{} vs {}", eta_i * sin_i, eta_t * sin_t);
                    // Coplanar with d and n, and continuing through the surface.
                    prop_assert!(t.dot(d.cross(n)).abs() < 1e-4);
                    prop_assert!(t.dot(n) < 0.0);
                }
                None => prop_assert!(eta * sin_i >= 1.0 - 1e-5, "TIR only beyond the critical angle"),
            }
        }

        #[test]
        fn fresnel_reflectance_plus_transmittance_is_one(cos_i in 0.01f32..1.0, eta_i in 1.0f32..2.5, eta_t in 1.0f32..2.5) {
            let r = fresnel_dielectric(cos_i, eta_i, eta_t);
            let t = fresnel_dielectric_transmittance(cos_i, eta_i, eta_t);
            prop_assert!((0.0..=1.0).contains(&r));
            prop_assert!((r + t - 1.0).abs() < 1e-4, "R = {r}, T = {t}");
        }
    }

    #[test]
    fn fresnel_at_normal_incidence_and_tir() {
        // ((1 − 1.5)/(1 + 1.5))² = 0.04.
        assert!((fresnel_dielectric(1.0, 1.0, 1.5) - 0.04).abs() < 1e-6);
        assert_eq!(fresnel_dielectric(0.1, 1.5, 1.0), 1.0);
        assert_eq!(fresnel_dielectric_transmittance(0.1, 1.5, 1.0), 0.0);
        assert!(refract(Vec3::new(0.995, -0.0998, 0.0).normalize(), Vec3::Y, 1.5).is_none());
    }

    #[test]
    fn schlick_goes_from_f0_to_white() {
        let f0 = Vec3::new(0.9, 0.6, 0.2);
        assert_eq!(schlick(f0, 1.0), f0);
        assert_eq!(schlick(f0, 0.0), Vec3::ONE);
    }
}
