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
use toml::Spanned;

use crate::ConfigError;
use crate::can::{ReplyChecks, limits};
use crate::can_written::{pair, pair_breach};
use crate::source::Source;
use crate::written::Written;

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

/// Validates `[can.checks]` (absent: the defaults); the CAN crate's rules check the numbers.
pub(crate) fn validate_checks(
    src: &Source<'_>,
    w: &mut Written,
    raw: Option<&RawReplyChecks>,
) -> Result<ReplyChecks, ConfigError> {
    let d = ReplyChecks::default();
    let Some(raw) = raw else { return Ok(d) };
    Ok(ReplyChecks {
        max_velocity: pair(
            src,
            w,
            &raw.max_velocity,
            "max_velocity",
            |t| pair_breach(t, &limits::MAX_VELOCITY),
            d.max_velocity,
        )?,
        max_acceleration: pair(
            src,
            w,
            &raw.max_acceleration,
            "max_acceleration",
            |t| pair_breach(t, &limits::MAX_ACCELERATION),
            d.max_acceleration,
        )?,
        range_margin: w.real(&raw.range_margin, "range_margin", d.range_margin),
        position_tolerance: w.real(
            &raw.position_tolerance,
            "position_tolerance",
            d.position_tolerance,
        ),
        velocity_tolerance: w.real(
            &raw.velocity_tolerance,
            "velocity_tolerance",
            d.velocity_tolerance,
        ),
        reject_limit: w.int(
            src,
            &raw.reject_limit,
            ("reject_limit", limits::REJECT_LIMIT),
            d.reject_limit,
        )?,
        reject_window_cycles: w.int(
            src,
            &raw.reject_window_cycles,
            ("reject_window_cycles", limits::REJECT_WINDOW_CYCLES),
            d.reject_window_cycles,
        )?,
    })
}
