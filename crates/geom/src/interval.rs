//! Closed intervals of the ray parameter t.

/// The closed interval [lo, hi] of ray parameters. Empty when `lo > hi` or either end is NaN.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// Lower end.
    pub lo: f32,
    /// Upper end.
    pub hi: f32,
}

impl Interval {
    /// The interval [0, +∞).
    pub const POSITIVE: Self = Self { lo: 0.0, hi: f32::INFINITY };
    /// An interval that contains nothing.
    pub const EMPTY: Self = Self { lo: f32::INFINITY, hi: f32::NEG_INFINITY };

    /// [lo, hi].
    #[inline]
    #[must_use]
    pub const fn new(lo: f32, hi: f32) -> Self {
        Self { lo, hi }
    }

    /// Whether lo ≤ t ≤ hi (false for NaN t).
    #[inline]
    #[must_use]
    pub fn contains(self, t: f32) -> bool {
        t >= self.lo && t <= self.hi
    }

    /// Whether the interval holds no value (also when an end is NaN).
    #[inline]
    #[must_use]
    pub fn is_empty(self) -> bool {
        self.lo.partial_cmp(&self.hi).is_none_or(|o| o.is_gt())
    }

    /// [max(lo, other.lo), min(hi, other.hi)].
    #[inline]
    #[must_use]
    pub fn intersect(self, other: Self) -> Self {
        Self { lo: self.lo.max(other.lo), hi: self.hi.min(other.hi) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn containment_and_emptiness() {
        let i = Interval::new(1.0, 2.0);
        assert!(i.contains(1.0) && i.contains(2.0) && !i.contains(2.5));
        assert!(!i.contains(f32::NAN));
        assert!(Interval::EMPTY.is_empty());
        assert!(Interval::new(f32::NAN, 1.0).is_empty());
        assert!(!Interval::POSITIVE.is_empty());
        assert_eq!(i.intersect(Interval::new(1.5, 3.0)), Interval::new(1.5, 2.0));
        assert!(i.intersect(Interval::new(3.0, 4.0)).is_empty());
    }
}
