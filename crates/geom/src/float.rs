//! Floating-point error bounds and neighbours.
//!
//! γₙ = nε/(1 − nε) bounds the relative error of n successive roundings, with ε the
//! unit roundoff 2⁻²⁴ (Higham, *Accuracy and Stability of Numerical Algorithms*,
//! 2002, §3.1; used for ray tracing in Pharr, Jakob & Humphreys, *pbrt-v4*, §6.8.1).

/// Unit roundoff of `f32` (half the machine epsilon), 2⁻²⁴.
pub const UNIT_ROUNDOFF: f32 = f32::EPSILON * 0.5;

/// γₙ = nε/(1 − nε): the bound on the relative error of n roundings (Higham 2002, eq. 3.8).
#[inline]
#[must_use]
pub const fn gamma(n: i32) -> f32 {
    let ne = n as f32 * UNIT_ROUNDOFF;
    ne / (1.0 - ne)
}

/// The smallest `f32` greater than `x` (`x` itself for +∞ and NaN).
#[inline]
#[must_use]
pub fn next_up(x: f32) -> f32 {
    x.next_up()
}

/// The largest `f32` smaller than `x` (`x` itself for −∞ and NaN).
#[inline]
#[must_use]
pub fn next_down(x: f32) -> f32 {
    x.next_down()
}

/// `max(a, b)` that returns `b` when either operand is NaN.
///
/// This is the semantics of the x86 `maxss` instruction, so it compiles to one
/// instruction; the slab test relies on it to discard the NaN of 0·∞ (Ize 2013, §3).
#[inline(always)]
#[must_use]
pub fn max_or_second(a: f32, b: f32) -> f32 {
    if a > b { a } else { b }
}

/// `min(a, b)` that returns `b` when either operand is NaN (the semantics of `minss`).
#[inline(always)]
#[must_use]
pub fn min_or_second(a: f32, b: f32) -> f32 {
    if a < b { a } else { b }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gamma_matches_its_definition() {
        let e = f32::EPSILON as f64 / 2.0;
        for n in 1..8 {
            let exact = n as f64 * e / (1.0 - n as f64 * e);
            assert!((gamma(n) as f64 - exact).abs() <= exact * 1e-6);
        }
        assert!(gamma(3) > 3.0 * UNIT_ROUNDOFF);
    }

    #[test]
    fn nan_aware_min_max_discard_nan_first_operand() {
        assert_eq!(max_or_second(f32::NAN, 2.0), 2.0);
        assert_eq!(min_or_second(f32::NAN, 2.0), 2.0);
        assert_eq!(max_or_second(3.0, 2.0), 3.0);
        assert_eq!(min_or_second(1.0, 2.0), 1.0);
    }

    #[test]
    fn neighbours_are_adjacent() {
        assert!(next_up(1.0) > 1.0);
        assert!(next_down(1.0) < 1.0);
        assert_eq!(next_up(0.0), f32::from_bits(1));
        assert_eq!(next_down(next_up(5.0)), 5.0);
    }
}
