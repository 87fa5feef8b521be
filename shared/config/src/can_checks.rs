//! `[can.checks]` and `[can] safe_torque_max`: what a drive reply must satisfy to be
//! believed, and the most safe mode may push. Every field is optional; the defaults suit
//! the simulated leg and a walking human (measured: `README.md`, "Drive replies are
//! checked").
//!
//! ```toml
//! [can]
//! safe_torque_max = [10.0, 10.0]   # knee, ankle: |τ| safe mode sends at most (N·m, ≤ torque_limit)
//!
//! [can.checks]
//! max_velocity = [20.0, 20.0]      # |q̇| a joint can reach (rad/s)
//! max_acceleration = [20000.0, 20000.0] # |q̈| a joint can reach, heel strike included (rad/s²)
//! range_margin = 0.3               # angles believed up to this far outside the joint's range (rad)
//! position_tolerance = 0.001       # encoder resolution and noise per reading (rad)
//! velocity_tolerance = 1.0         # drive velocity noise per reading (rad/s)
//! reject_limit = 5                 # this many readings not believed ...
//! reject_window_cycles = 100       # ... within this many cycles: safe mode, naming the drive
//! ```

use serde::Deserialize;
use stance_msgs::N_JOINTS;
use toml::Spanned;

use crate::ConfigError;
use crate::can::{ReplyChecks, real};
use crate::ranges::opt_int;
use crate::source::Source;

/// Largest `reject_limit` (can-io keeps that many recent rejections per drive).
const MAX_REJECT_LIMIT: i64 = 64;

/// `[can.checks]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawReplyChecks {
    /// Per joint (rad/s).
    pub max_velocity: Option<Spanned<Vec<f64>>>,
    /// Per joint (rad/s²).
    pub max_acceleration: Option<Spanned<Vec<f64>>>,
    /// rad.
    pub range_margin: Option<Spanned<f64>>,
    /// rad.
    pub position_tolerance: Option<Spanned<f64>>,
    /// rad/s.
    pub velocity_tolerance: Option<Spanned<f64>>,
    /// Rejections.
    pub reject_limit: Option<Spanned<i64>>,
    /// Cycles.
    pub reject_window_cycles: Option<Spanned<i64>>,
}

/// `[knee, ankle]`, each finite and allowed by `ok`.
pub(crate) fn pair(
    src: &Source<'_>,
    v: &Option<Spanned<Vec<f64>>>,
    field: &str,
    default: [f64; N_JOINTS],
    ok: impl Fn(usize, f64) -> bool,
    allowed: &str,
) -> Result<[f64; N_JOINTS], ConfigError> {
    let Some(v) = v else { return Ok(default) };
    let x = v.get_ref();
    let good = x.len() == N_JOINTS
        && x.iter()
            .enumerate()
            .all(|(j, x)| x.is_finite() && ok(j, *x));
    if !good {
        return Err(src.error_at(
            v.span(),
            field,
            format!("{x:?} is not allowed: give [knee, ankle], {allowed}"),
        ));
    }
    Ok([x[0], x[1]])
}

/// An optional real, checked by `can.rs`'s rule when given.
fn real_or(
    src: &Source<'_>,
    v: &Option<Spanned<f64>>,
    field: &str,
    default: f64,
    ok: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<f64, ConfigError> {
    v.as_ref()
        .map_or(Ok(default), |v| real(src, v, field, ok, allowed))
}

/// Validates `[can.checks]` (absent: the defaults).
pub(crate) fn validate_checks(
    src: &Source<'_>,
    raw: Option<&RawReplyChecks>,
) -> Result<ReplyChecks, ConfigError> {
    let d = ReplyChecks::default();
    let Some(raw) = raw else { return Ok(d) };
    Ok(ReplyChecks {
        max_velocity: pair(
            src,
            &raw.max_velocity,
            "can.checks.max_velocity",
            d.max_velocity,
            |_, x| x > 0.0,
            "each > 0 rad/s",
        )?,
        max_acceleration: pair(
            src,
            &raw.max_acceleration,
            "can.checks.max_acceleration",
            d.max_acceleration,
            |_, x| x > 0.0,
            "each > 0 rad/s²",
        )?,
        range_margin: real_or(
            src,
            &raw.range_margin,
            "can.checks.range_margin",
            d.range_margin,
            |x| x >= 0.0,
            "give a margin >= 0 rad",
        )?,
        position_tolerance: real_or(
            src,
            &raw.position_tolerance,
            "can.checks.position_tolerance",
            d.position_tolerance,
            |x| x >= 0.0,
            "give a tolerance >= 0 rad",
        )?,
        velocity_tolerance: real_or(
            src,
            &raw.velocity_tolerance,
            "can.checks.velocity_tolerance",
            d.velocity_tolerance,
            |x| x >= 0.0,
            "give a tolerance >= 0 rad/s",
        )?,
        reject_limit: opt_int(
            src,
            &raw.reject_limit,
            "can.checks.reject_limit",
            (1, MAX_REJECT_LIMIT),
            i64::from(d.reject_limit),
            "rejections",
        )? as u32,
        reject_window_cycles: opt_int(
            src,
            &raw.reject_window_cycles,
            "can.checks.reject_window_cycles",
            (1, 100_000),
            i64::from(d.reject_window_cycles),
            "cycles",
        )? as u32,
    })
}
