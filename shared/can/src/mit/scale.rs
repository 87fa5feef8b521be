//! Linear fixed-point scaling of the MIT protocol: a value in `[min, max]` ↔ an unsigned
//! integer of `bits` bits, `u = (x − min)·(2^bits − 1)/(max − min)`.

/// A closed value range `[min, max]` with `min < max`, both finite.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Range {
    min: f64,
    max: f64,
}

impl Range {
    /// A range, or `None` if the bounds are not finite or `min >= max`.
    pub fn new(min: f64, max: f64) -> Option<Self> {
        (min.is_finite() && max.is_finite() && min < max).then_some(Self { min, max })
    }

    /// A range from constants known to be valid (used for the model table).
    pub(crate) const fn known(min: f64, max: f64) -> Self {
        Self { min, max }
    }

    /// A range symmetric about zero, `[−half_span, half_span]`.
    pub fn symmetric(half_span: f64) -> Option<Self> {
        Self::new(-half_span, half_span)
    }

    /// Lower bound.
    pub fn min(&self) -> f64 {
        self.min
    }

    /// Upper bound.
    pub fn max(&self) -> f64 {
        self.max
    }

    /// One count of a `bits`-bit encoding of this range, in the range's unit.
    pub fn resolution(&self, bits: u32) -> f64 {
        (self.max - self.min) / f64::from(max_count(bits))
    }
}

/// Largest count of a `bits`-bit field (`2^bits − 1`).
pub(crate) const fn max_count(bits: u32) -> u32 {
    (1u32 << bits) - 1
}

/// Encodes a finite `x`: clamps to the range first, then scales and truncates toward zero
/// like the reference `float_to_uint` of the MIT Cheetah / CubeMars firmware examples.
/// Returns the count and whether `x` had to be clamped. The caller rejects non-finite `x`.
pub(crate) fn encode(x: f64, range: Range, bits: u32) -> (u32, bool) {
    let clamped = x < range.min || x > range.max;
    let x = x.clamp(range.min, range.max);
    let top = max_count(bits);
    let u = (x - range.min) * f64::from(top) / (range.max - range.min);
    // u ∈ [0, top] up to rounding; the float→int cast saturates and truncates.
    ((u as u32).min(top), clamped)
}

/// Decodes a count (masked to `bits` bits) back to the range, the inverse of [`encode`].
pub(crate) fn decode(u: u32, range: Range, bits: u32) -> f64 {
    let top = max_count(bits);
    f64::from(u & top) * (range.max - range.min) / f64::from(top) + range.min
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ends_map_to_ends() {
        let r = Range::new(-12.5, 12.5).unwrap();
        assert_eq!(encode(-12.5, r, 16), (0, false));
        assert_eq!(encode(12.5, r, 16), (65535, false));
        assert_eq!(encode(13.0, r, 16), (65535, true));
        assert_eq!(encode(-13.0, r, 16), (0, true));
        assert_eq!(decode(0, r, 16), -12.5);
        assert_eq!(decode(65535, r, 16), 12.5);
    }

    #[test]
    fn invalid_ranges_rejected() {
        assert!(Range::new(1.0, 1.0).is_none());
        assert!(Range::new(2.0, 1.0).is_none());
        assert!(Range::new(f64::NAN, 1.0).is_none());
        assert!(Range::new(0.0, f64::INFINITY).is_none());
    }
}
