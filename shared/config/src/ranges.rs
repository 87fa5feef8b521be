//! The range checks every section uses, written once: a number inside its allowed range, or
//! an error naming the file, the line, the field and the range allowed.

use toml::Spanned;

use crate::ConfigError;
use crate::source::Source;

fn out_of_range(
    x: impl core::fmt::Display,
    lo: impl core::fmt::Display,
    hi: impl core::fmt::Display,
    unit: &str,
) -> String {
    if unit.is_empty() {
        format!("{x} is out of range: allowed {lo}..={hi}")
    } else {
        format!("{x} is out of range: allowed {lo}..={hi} {unit}")
    }
}

/// An integer in `lo..=hi` (`unit` for the message, may be empty).
pub(crate) fn int_in(
    src: &Source<'_>,
    v: &Spanned<i64>,
    field: &str,
    (lo, hi): (i64, i64),
    unit: &str,
) -> Result<i64, ConfigError> {
    let x = *v.get_ref();
    if !(lo..=hi).contains(&x) {
        return Err(src.error_at(v.span(), field, out_of_range(x, lo, hi, unit)));
    }
    Ok(x)
}

/// [`int_in`] for a range of counts or durations (lo ≥ 0), as `u64`.
pub(crate) fn uint_in(
    src: &Source<'_>,
    v: &Spanned<i64>,
    field: &str,
    (lo, hi): (u64, u64),
    unit: &str,
) -> Result<u64, ConfigError> {
    let range = (
        i64::try_from(lo).unwrap_or(i64::MAX),
        i64::try_from(hi).unwrap_or(i64::MAX),
    );
    int_in(src, v, field, range, unit).map(|x| x.unsigned_abs())
}

/// [`int_in`] for an optional field: `default` when it is absent.
pub(crate) fn opt_int(
    src: &Source<'_>,
    v: &Option<Spanned<i64>>,
    field: &str,
    range: (i64, i64),
    default: i64,
    unit: &str,
) -> Result<i64, ConfigError> {
    match v {
        Some(v) => int_in(src, v, field, range, unit),
        None => Ok(default),
    }
}
