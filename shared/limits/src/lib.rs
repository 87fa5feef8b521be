//! What a configured number may be, as one type that every domain crate states its rules in
//! (`stance_control::limits`, `stance_plant::config::limits`, `stance_can::config::limits`,
//! `stance_gait::normative`).
//! The domain checks its validated types by these rules — so a value built in code is refused
//! like one read from a file — and the config loader reports a breach at the field's line,
//! with the value as written. Field names are those of the file, relative to the domain's
//! section or table; limits are in the file's units.

use core::fmt;

/// The allowed values of one number (or of each element of an array): finite, in
/// `lo..=hi`, and above `lo` when `lo_open`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limit {
    /// Lowest value.
    pub lo: f64,
    /// Highest value.
    pub hi: f64,
    /// `lo` itself is not allowed.
    pub lo_open: bool,
    /// The unit, or for an array what its elements are and their unit (may be empty).
    pub unit: &'static str,
}

impl Limit {
    /// `lo..=hi`.
    pub const fn closed(lo: f64, hi: f64, unit: &'static str) -> Self {
        Self {
            lo,
            hi,
            lo_open: false,
            unit,
        }
    }

    /// `> lo` and `≤ hi`.
    pub const fn above(lo: f64, hi: f64, unit: &'static str) -> Self {
        Self {
            lo,
            hi,
            lo_open: true,
            unit,
        }
    }

    /// `≥ lo`, no upper bound.
    pub const fn at_least(lo: f64, unit: &'static str) -> Self {
        Self::closed(lo, f64::INFINITY, unit)
    }

    /// `> 0`, no upper bound.
    pub const fn positive(unit: &'static str) -> Self {
        Self::above(0.0, f64::INFINITY, unit)
    }

    /// Any finite number.
    pub const fn finite(unit: &'static str) -> Self {
        Self::closed(f64::NEG_INFINITY, f64::INFINITY, unit)
    }

    /// Whether the limit is `lo..=hi` with both ends finite (the plain range).
    pub fn is_closed_range(&self) -> bool {
        !self.lo_open && self.hi.is_finite()
    }

    /// The bounds without the unit: `lo..=hi`, `> lo and ≤ hi`, `> lo` or `≥ lo`.
    pub fn bounds(&self) -> String {
        let (lo, hi) = (self.lo, self.hi);
        if lo == f64::NEG_INFINITY {
            return "finite".to_string();
        }
        match (self.lo_open, hi.is_finite()) {
            (false, true) => format!("{lo}..={hi}"),
            (true, true) => format!("> {lo} and ≤ {hi}"),
            (true, false) => format!("> {lo}"),
            (false, false) => format!("≥ {lo}"),
        }
    }

    /// Whether `x` is allowed.
    pub fn allows(&self, x: f64) -> bool {
        x.is_finite()
            && x <= self.hi
            && if self.lo_open {
                x > self.lo
            } else {
                x >= self.lo
            }
    }
}

impl fmt::Display for Limit {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.bounds())?;
        if self.unit.is_empty() {
            Ok(())
        } else {
            write!(f, " {}", self.unit)
        }
    }
}

/// A number outside its [`Limit`].
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{field} = {value} is not allowed: {limit}")]
pub struct LimitError {
    /// The field, as the file names it within the domain's section (`qp.epsilon`,
    /// `stiffness`, …).
    pub field: &'static str,
    /// The value refused (for an array, the first element refused).
    pub value: f64,
    /// What is allowed.
    pub limit: Limit,
}

/// `value` within `limit`, or the breach of `field`.
pub fn check(field: &'static str, limit: Limit, value: f64) -> Result<(), LimitError> {
    if limit.allows(value) {
        Ok(())
    } else {
        Err(LimitError {
            field,
            value,
            limit,
        })
    }
}

/// Every element of `values` within `limit`, or the first breach.
pub fn check_all(field: &'static str, limit: Limit, values: &[f64]) -> Result<(), LimitError> {
    values.iter().try_for_each(|v| check(field, limit, *v))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_open_lower_bound_refuses_the_bound_and_a_closed_one_takes_it() {
        let open = Limit::above(0.0, 1.0, "(unitless)");
        let closed = Limit::closed(0.0, 1e9, "");
        assert!(!open.allows(0.0));
        assert!(open.allows(1.0));
        assert!(!open.allows(1.0 + 1e-12));
        assert!(closed.allows(0.0));
        assert!(!closed.allows(f64::NAN));
        assert!(!closed.allows(f64::INFINITY));
        assert!(!closed.allows(f64::NEG_INFINITY));
        assert_eq!(open.to_string(), "> 0 and ≤ 1 (unitless)");
        assert_eq!(Limit::closed(0.0, 10_000.0, "").to_string(), "0..=10000");
    }

    #[test]
    fn a_limit_without_an_upper_bound_takes_any_finite_value_above_it() {
        let ratio = Limit::positive("");
        assert!(ratio.allows(1e300) && !ratio.allows(0.0) && !ratio.allows(f64::INFINITY));
        assert_eq!(ratio.to_string(), "> 0");
        let margin = Limit::at_least(0.0, "rad");
        assert!(margin.allows(0.0) && !margin.allows(-1e-300));
        assert_eq!(margin.to_string(), "≥ 0 rad");
        assert!(!margin.is_closed_range() && Limit::closed(0.0, 1.0, "").is_closed_range());
        let any = Limit::finite("rad");
        assert!(any.allows(-1e300) && !any.allows(f64::NAN) && !any.allows(f64::NEG_INFINITY));
        assert_eq!(any.to_string(), "finite rad");
    }

    #[test]
    fn the_first_element_refused_is_the_one_reported() {
        let l = Limit::closed(0.0, 10.0, "N");
        assert_eq!(check_all("kp", l, &[1.0, 2.0]), Ok(()));
        let e = check_all("kp", l, &[1.0, 11.0, -1.0]).unwrap_err();
        assert_eq!((e.field, e.value), ("kp", 11.0));
        assert_eq!(e.to_string(), "kp = 11 is not allowed: 0..=10 N");
    }
}
