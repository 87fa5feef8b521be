//! `[force]`: where force-est takes the interaction-force term from, and the residual
//! estimator's settings (`stance_estimate::ResidualConfig`).
//!
//! ```toml
//! [force]
//! source = "estimated"   # estimated (residual dynamics) | sensed (load cell) | exact (sim only)
//!                        # | exact-offset (sim only: exact + offset × offset_scale, the
//!                        # study's ESS experiment, ch. 6)
//! window = 1             # N of the moving average, 1..=64 (1 in simulation, ~10 on hardware)
//! fit = "mean"           # mean (the study's eq. 7.3: lags (N − 1)/2 cycles) | ramp (the
//!                        # least-noise weights that pass a ramp without lag and cancel a
//!                        # cycle-to-cycle alternation; N ≥ 3)
//! max_dt_s = 0.02        # longest accepted gap between states (s); longer restarts the history
//! min_dt_s = 0.00025     # shortest (s): closer stamps are refused (not two cycles)
//! applied_cutoff_hz = 25 # low-pass on the model side (Hz; 0 = off); default: the fusion's
//!                        # joint-velocity cut-off, so both sides of the residual lag alike
//! offset = [-16.0, -62.0, -5.0, 0.0, 0.0]  # exact-offset only: added to the exact force,
//!                        # rows base x (N), base z (N), base pitch (N·m), knee, ankle (N·m);
//!                        # default the study's −16 N, −62 N, −5 N·m (10 % of its minimum)
//! offset_scale = 1.0     # exact-offset only: multiplies the offset, 0..=100 (ch. 6: 5× stays
//!                        # stable, 10× goes unstable)
//! ```
//!
//! Every field is optional (defaults: estimated, the estimate crate's `ResidualConfig`).
//! `exact` reads the simulator's truth and is only allowed in a file with `[sim]`.

use serde::Deserialize;
use stance_estimate::{ResidualConfig, WindowFit};
use stance_msgs::{ForceSource, N_DOF};
use toml::Spanned;

use crate::ConfigError;
use crate::run::one_of;
use crate::source::Source;

/// `[force]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawForce {
    /// `estimated`, `sensed` or `exact`.
    pub source: Option<Spanned<String>>,
    /// N of the moving average.
    pub window: Option<Spanned<i64>>,
    /// How the window's estimates combine: `mean` or `ramp`.
    pub fit: Option<Spanned<String>>,
    /// Longest accepted gap (s).
    pub max_dt_s: Option<Spanned<f64>>,
    /// Shortest accepted gap (s).
    pub min_dt_s: Option<Spanned<f64>>,
    /// Model-side low-pass (Hz, 0 = off).
    pub applied_cutoff_hz: Option<Spanned<f64>>,
    /// Offset of `exact-offset`, per model DoF (N, N, N·m, N·m, N·m).
    pub offset: Option<Spanned<Vec<f64>>>,
    /// Scale of that offset.
    pub offset_scale: Option<Spanned<f64>>,
}

/// The study's constant force error of ch. 6 (−16 N, −62 N, −5 N·m on the rows of the
/// human's hip force; 10 % of the minimum it saw), per model DoF: base x (N), base z (N),
/// base pitch (N·m), knee and ankle (N·m, none).
pub const STUDY_FORCE_OFFSET: [f64; N_DOF] = [-16.0, -62.0, -5.0, 0.0, 0.0];

/// The largest |offset| component accepted (N or N·m): far beyond any walk's force.
const MAX_OFFSET: f64 = 10_000.0;
/// The largest offset scale accepted.
const MAX_OFFSET_SCALE: f64 = 100.0;

/// `[force]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForceConfig {
    /// Estimated, sensed or exact (never `None`).
    pub source: ForceSource,
    /// The residual estimator's window and gap limit (used by `estimated`).
    pub residual: ResidualConfig,
    /// `applied_cutoff_hz` was not written: it follows `[fusion] joints.velocity_cutoff_hz`
    /// (resolved by the loader once both sections are validated).
    pub cutoff_follows_fusion: bool,
    /// What `exact-offset` adds to the exact force: `offset × offset_scale`, per model DoF
    /// (N, N, N·m, N·m, N·m); zeros for every other source.
    pub offset: [f64; N_DOF],
}

impl Default for ForceConfig {
    /// Estimated, with the estimate crate's residual defaults.
    fn default() -> Self {
        Self {
            source: ForceSource::Estimated,
            residual: ResidualConfig::default(),
            cutoff_follows_fusion: true,
            offset: [0.0; N_DOF],
        }
    }
}

pub(crate) fn validate_force(
    src: &Source<'_>,
    raw: Option<&RawForce>,
    has_sim: bool,
) -> Result<ForceConfig, ConfigError> {
    let d = ForceConfig::default();
    let Some(raw) = raw else { return Ok(d) };
    let source = match &raw.source {
        Some(s) => {
            let v = one_of(
                src,
                s,
                "force.source",
                &[
                    ("estimated", ForceSource::Estimated),
                    ("sensed", ForceSource::Sensed),
                    ("exact", ForceSource::Exact),
                    ("exact-offset", ForceSource::ExactOffset),
                ],
            )?;
            if matches!(v, ForceSource::Exact | ForceSource::ExactOffset) && !has_sim {
                return Err(src.error_at(
                    s.span(),
                    "force.source",
                    format!(
                        "\"{}\" reads the simulator's truth and is only allowed with a [sim] section: use \"estimated\" or \"sensed\"",
                        v.name()
                    ),
                ));
            }
            v
        }
        None => d.source,
    };
    let window = match &raw.window {
        Some(w) => {
            let x = *w.get_ref();
            if !(1..=stance_estimate::MAX_WINDOW as i64).contains(&x) {
                return Err(src.error_at(
                    w.span(),
                    "force.window",
                    format!(
                        "{x} is out of range: allowed 1..={} samples",
                        stance_estimate::MAX_WINDOW
                    ),
                ));
            }
            x as usize
        }
        None => d.residual.window,
    };
    let fit = match &raw.fit {
        Some(f) => {
            let v = one_of(src, f, "force.fit", &WindowFit::ALL.map(|w| (w.name(), w)))?;
            if v == WindowFit::Ramp && window < 3 {
                return Err(src.error_at(
                    f.span(),
                    "force.fit",
                    format!(
                        "\"ramp\" needs force.window of 3 or more (it is {window}): use \"mean\" or a longer window"
                    ),
                ));
            }
            v
        }
        None => d.residual.fit,
    };
    let residual = ResidualConfig {
        window,
        fit,
        max_dt: raw
            .max_dt_s
            .as_ref()
            .map_or(d.residual.max_dt, |v| *v.get_ref()),
        min_dt: raw
            .min_dt_s
            .as_ref()
            .map_or(d.residual.min_dt, |v| *v.get_ref()),
        applied_cutoff_hz: None,
    };
    let (applied_cutoff_hz, cutoff_follows_fusion) = match &raw.applied_cutoff_hz {
        Some(v) => {
            let hz = *v.get_ref();
            if !(hz.is_finite() && (0.0..=10_000.0).contains(&hz)) {
                return Err(src.error_at(
                    v.span(),
                    "force.applied_cutoff_hz",
                    format!("{hz} is out of range: allowed 0..=10000 Hz (0 = no filter)"),
                ));
            }
            ((hz > 0.0).then_some(hz), false)
        }
        None => (None, true),
    };
    let residual = ResidualConfig {
        applied_cutoff_hz,
        ..residual
    };
    if let Err(stance_estimate::ConfigError::OutOfRange {
        field,
        value,
        allowed,
    }) = residual.validate()
    {
        // Only the gaps are left to fail: the window and the cut-off were checked above.
        let (v, name) = if field == "residual.min_dt" {
            (&raw.min_dt_s, "force.min_dt_s")
        } else {
            (&raw.max_dt_s, "force.max_dt_s")
        };
        let span = v.as_ref().map_or(0..0, |v| v.span());
        return Err(src.error_at(span, name, format!("{value} is not allowed: {allowed}")));
    }
    let offset = validate_offset(src, raw, source)?;
    Ok(ForceConfig {
        source,
        residual,
        cutoff_follows_fusion,
        offset,
    })
}

/// `offset × offset_scale` for `exact-offset`; zeros for the other sources, which refuse
/// the two fields (they would do nothing there).
fn validate_offset(
    src: &Source<'_>,
    raw: &RawForce,
    source: ForceSource,
) -> Result<[f64; N_DOF], ConfigError> {
    if source != ForceSource::ExactOffset {
        for (given, field) in [
            (raw.offset.as_ref().map(|v| v.span()), "force.offset"),
            (
                raw.offset_scale.as_ref().map(|v| v.span()),
                "force.offset_scale",
            ),
        ] {
            if let Some(span) = given {
                return Err(src.error_at(
                    span,
                    field,
                    format!(
                        "only used with source = \"exact-offset\" (this file has \"{}\"): remove it or set force.source = \"exact-offset\"",
                        source.name()
                    ),
                ));
            }
        }
        return Ok([0.0; N_DOF]);
    }
    let offset = match &raw.offset {
        Some(v) => {
            let values = v.get_ref();
            let ok = values.len() == N_DOF
                && values
                    .iter()
                    .all(|x| x.is_finite() && x.abs() <= MAX_OFFSET);
            if !ok {
                return Err(src.error_at(
                    v.span(),
                    "force.offset",
                    format!(
                        "{values:?} is not allowed: {N_DOF} finite numbers within ±{MAX_OFFSET} (base x N, base z N, base pitch N·m, knee N·m, ankle N·m)"
                    ),
                ));
            }
            core::array::from_fn(|i| values[i])
        }
        None => STUDY_FORCE_OFFSET,
    };
    let scale = match &raw.offset_scale {
        Some(v) => {
            let x = *v.get_ref();
            if !(x.is_finite() && (0.0..=MAX_OFFSET_SCALE).contains(&x)) {
                return Err(src.error_at(
                    v.span(),
                    "force.offset_scale",
                    format!("{x} is out of range: allowed 0..={MAX_OFFSET_SCALE}"),
                ));
            }
            x
        }
        None => 1.0,
    };
    Ok(offset.map(|o| o * scale))
}
