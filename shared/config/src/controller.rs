//! `[controller]`: which control law runs and its gains, weights and limits. Every field is
//! optional; the defaults are `stance_control::law::LawConfig::default()` (one source).
//!
//! ```toml
//! [controller]
//! kind = "id-clf-qp-estimated"   # pd | id-clf-qp | id-clf-qp-exact | id-clf-qp-estimated | id-clf-qp-sensed | id-clf-qp-ess
//! fallback = "pd"                # pd | hold | damping: what a failed QP publishes
//! swing_ankle_offset_rad = 0.3   # extra swing dorsiflexion (toe clearance)
//! qp_after_cycles = 20           # PD for the first cycles after heel strike
//! safe_damping = [2.0, 2.0]      # N·m·s/rad, knee and ankle
//! force_wait_us = 300            # how long to wait for the force sample after the state
//! [controller.stance_pd]         # also the PD fallback
//! kp = [250.0, 250.0]            # N·m/rad
//! kd = [6.0, 4.0]                # N·m·s/rad
//! [controller.swing_pd]
//! kp = [350.0, 250.0]            # the knee stiffer than in stance: it brakes the shank that
//! kd = [8.0, 4.0]                # the thigh throws forward at the end of swing
//! [controller.swing_landing]     # the swing knee lands at rest (stance_control::swing_landing)
//! enabled = true                 # false: the swing reference as it is (the study's): the
//!                                # thigh phase ends at ~80 % of the stride and the knee
//!                                # then hit its stop at ~5 rad/s in every simulated stride
//! max_extension_rate = 6.0       # rad/s: the desired knee extends no faster (Winter: 5.9)
//! max_deceleration = 60.0        # rad/s²: and brakes to the end posture at this
//! [controller.qp]
//! outputs = "knee"               # the study's: knee output, ankle PD toward its reference;
//!                                # or "knee-ankle" (both in the QP and the CLF)
//! epsilon = 0.2                  # RES-CLF ε in (0, 1]
//! clf_q = [1.0, 1.0, 1.0, 1.0]   # CARE weight diagonal (y_knee, y_ankle, ẏ_knee, ẏ_ankle)
//! rate_bound = "lambda-max-p"   # λ_min(Q)/(ε λ_max(P)), eq. 7.5; or "lambda-max-p-eps", 16× weaker
//! kp = [100.0, 100.0]            # ν_pd gains, 1/s²
//! kd = [20.0, 20.0]              # 1/s
//! torque_limit = [80.0, 120.0]   # N·m
//! ess_eps_bar = 1.0              # id-clf-qp-ess only: ε̄ of the ESS margin (> 0), or "none"
//!                                # for no margin (the study's sweep starts there)
//! solver = "tuned"               # or "clarabel-defaults"
//! formulation = "condensed"      # q̈ eliminated through the dynamics (6 variables); or "full"
//!                                # (q̈, u, λ, ζ with the dynamics as equality rows, 11)
//! method = "active-set"          # condensed only: the exact dense solver, Clarabel when it
//!                                # finds no KKT point; or "clarabel" (the reference)
//! max_iter = 50
//! time_limit_us = 500
//! ```

use serde::Deserialize;
use stance_control::RateBound;
use stance_control::idclf::{QpFormulation, QpMethod, StanceOutputs};
use stance_control::law::{Fallback, JointPd, LawConfig};
use stance_control::swing_landing::LandingConfig;
use stance_msgs::ControllerKind;
use stance_qp::QpSettings;
use toml::Spanned;

use crate::ConfigError;
use crate::ranges::{opt_int, opt_real as real};
use crate::source::Source;

/// `[controller]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawController {
    /// Stance law.
    pub kind: Option<Spanned<String>>,
    /// Fallback after a failed QP.
    pub fallback: Option<Spanned<String>>,
    /// Swing ankle offset (rad).
    pub swing_ankle_offset_rad: Option<Spanned<f64>>,
    /// QP from this many cycles after heel strike.
    pub qp_after_cycles: Option<Spanned<i64>>,
    /// Safe-command damping (N·m·s/rad).
    pub safe_damping: Option<Spanned<Vec<f64>>>,
    /// Wait for the force sample (µs).
    pub force_wait_us: Option<Spanned<i64>>,
    /// Stance PD gains.
    #[serde(default)]
    pub stance_pd: RawPd,
    /// Swing PD gains.
    #[serde(default)]
    pub swing_pd: RawPd,
    /// The swing knee's landing.
    #[serde(default)]
    pub swing_landing: RawLanding,
    /// The ID-CLF-QP.
    #[serde(default)]
    pub qp: RawQp,
}

/// PD gains as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawPd {
    /// N·m/rad.
    pub kp: Option<Spanned<Vec<f64>>>,
    /// N·m·s/rad.
    pub kd: Option<Spanned<Vec<f64>>>,
}

/// `[controller.swing_landing]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawLanding {
    pub enabled: Option<bool>,
    pub max_extension_rate: Option<Spanned<f64>>,
    pub max_deceleration: Option<Spanned<f64>>,
}

/// `[controller.qp]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
#[allow(missing_docs)]
pub struct RawQp {
    pub outputs: Option<Spanned<String>>,
    pub epsilon: Option<Spanned<f64>>,
    pub clf_q: Option<Spanned<Vec<f64>>>,
    pub rate_bound: Option<Spanned<String>>,
    pub kp: Option<Spanned<Vec<f64>>>,
    pub kd: Option<Spanned<Vec<f64>>>,
    pub output_weight: Option<Spanned<f64>>,
    pub contact_weight: Option<Spanned<f64>>,
    pub qdd_regularization: Option<Spanned<f64>>,
    pub torque_regularization: Option<Spanned<f64>>,
    pub lambda_regularization: Option<Spanned<f64>>,
    pub relaxation_penalty: Option<Spanned<f64>>,
    pub relaxation_quadratic: Option<Spanned<f64>>,
    pub torque_limit: Option<Spanned<Vec<f64>>>,
    pub ess_eps_bar: Option<Spanned<EpsBar>>,
    pub solver: Option<Spanned<String>>,
    pub formulation: Option<Spanned<String>>,
    pub method: Option<Spanned<String>>,
    pub max_iter: Option<Spanned<i64>>,
    pub time_limit_us: Option<Spanned<i64>>,
}

/// `controller.qp.ess_eps_bar` as written: a number or a word (only `"none"` is allowed).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
#[allow(missing_docs)]
pub enum EpsBar {
    Value(f64),
    Word(String),
}

/// The validated `[controller]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControllerConfig {
    /// The control law's parameters.
    pub law: LawConfig,
    /// How long the controller waits for the force sample of its cycle (ns).
    pub force_wait_ns: u64,
}

impl Default for ControllerConfig {
    fn default() -> Self {
        Self {
            law: LawConfig::default(),
            force_wait_ns: 300_000,
        }
    }
}

/// The stance laws by their names in files.
pub const KINDS: [ControllerKind; 6] = [
    ControllerKind::Pd,
    ControllerKind::IdClfQp,
    ControllerKind::IdClfQpExact,
    ControllerKind::IdClfQpEstimated,
    ControllerKind::IdClfQpSensed,
    ControllerKind::IdClfQpEss,
];

/// A stance law by its file name (`pd`, `id-clf-qp-estimated`, …).
pub fn controller_kind(name: &str) -> Option<ControllerKind> {
    KINDS.iter().copied().find(|k| k.name() == name)
}

/// ε̄ of the ESS margin: a number in (0, 1e9] or `"none"` (no margin); default 1.
fn eps_bar(src: &Source<'_>, v: &Option<Spanned<EpsBar>>) -> Result<Option<f64>, ConfigError> {
    const FIELD: &str = "controller.qp.ess_eps_bar";
    let Some(v) = v else { return Ok(Some(1.0)) };
    match v.get_ref() {
        EpsBar::Value(x) if x.is_finite() && *x > 0.0 && *x <= 1e9 => Ok(Some(*x)),
        EpsBar::Word(w) if w == "none" => Ok(None),
        EpsBar::Value(x) => Err(src.error_at(
            v.span(),
            FIELD,
            format!(
                "{x} is out of range: allowed a number in (0, 1e9], or \"none\" for no ESS margin"
            ),
        )),
        EpsBar::Word(w) => Err(src.error_at(
            v.span(),
            FIELD,
            format!("{w:?} is not allowed: a number in (0, 1e9], or \"none\" for no ESS margin"),
        )),
    }
}

fn strictly_positive(
    src: &Source<'_>,
    v: &Option<Spanned<f64>>,
    field: &str,
    hi: f64,
    unit: &str,
    default: f64,
) -> Result<f64, ConfigError> {
    let x = real(src, v, field, (0.0, hi), unit, default)?;
    match v {
        Some(s) if x <= 0.0 => Err(src.error_at(
            s.span(),
            field,
            format!("{x} is not allowed: must be > 0 and ≤ {hi} {unit}"),
        )),
        _ => Ok(x),
    }
}

/// `[controller.swing_landing]`: `None` when disabled.
fn landing(src: &Source<'_>, raw: &RawLanding) -> Result<Option<LandingConfig>, ConfigError> {
    let d = LandingConfig::default();
    let cfg = LandingConfig {
        max_extension_rate: strictly_positive(
            src,
            &raw.max_extension_rate,
            "controller.swing_landing.max_extension_rate",
            100.0,
            "rad/s",
            d.max_extension_rate,
        )?,
        max_deceleration: strictly_positive(
            src,
            &raw.max_deceleration,
            "controller.swing_landing.max_deceleration",
            10_000.0,
            "rad/s²",
            d.max_deceleration,
        )?,
    };
    Ok(raw.enabled.unwrap_or(true).then_some(cfg))
}

fn array<const N: usize>(
    src: &Source<'_>,
    v: &Option<Spanned<Vec<f64>>>,
    field: &str,
    (lo, hi): (f64, f64),
    what: &str,
    default: [f64; N],
) -> Result<[f64; N], ConfigError> {
    let Some(v) = v else { return Ok(default) };
    let ok = v.get_ref().len() == N
        && v.get_ref()
            .iter()
            .all(|x| x.is_finite() && *x >= lo && *x <= hi);
    if !ok {
        return Err(src.error_at(
            v.span(),
            field,
            format!(
                "{:?} is not allowed: expected {N} numbers ({what}), each in {lo}..={hi}",
                v.get_ref()
            ),
        ));
    }
    Ok(core::array::from_fn(|i| v.get_ref()[i]))
}

fn pd(
    src: &Source<'_>,
    raw: &RawPd,
    prefix: &str,
    default: JointPd,
) -> Result<JointPd, ConfigError> {
    Ok(JointPd {
        kp: array(
            src,
            &raw.kp,
            &format!("{prefix}.kp"),
            (0.0, 1e4),
            "knee, ankle in N·m/rad",
            default.kp,
        )?,
        kd: array(
            src,
            &raw.kd,
            &format!("{prefix}.kd"),
            (0.0, 1e3),
            "knee, ankle in N·m·s/rad",
            default.kd,
        )?,
    })
}

/// Validates `[controller]` (absent: every default).
pub(crate) fn validate_controller(
    src: &Source<'_>,
    raw: &RawController,
) -> Result<ControllerConfig, ConfigError> {
    let d = ControllerConfig::default();
    let dl = d.law;
    let kinds: Vec<(&str, ControllerKind)> = KINDS.iter().map(|k| (k.name(), *k)).collect();
    let kind = match &raw.kind {
        Some(k) => src.choice(k.get_ref(), k.span(), "controller.kind", &kinds)?,
        None => dl.kind,
    };
    let fallback = match &raw.fallback {
        Some(f) => src.choice(
            f.get_ref(),
            f.span(),
            "controller.fallback",
            &[
                ("pd", Fallback::Pd),
                ("hold", Fallback::Hold),
                ("damping", Fallback::Damping),
            ],
        )?,
        None => dl.fallback,
    };
    let q = &raw.qp;
    let dq = dl.idclf;
    let rate_bound = match &q.rate_bound {
        Some(r) => src.choice(
            r.get_ref(),
            r.span(),
            "controller.qp.rate_bound",
            &[
                ("lambda-max-p-eps", RateBound::LambdaMaxPEps),
                ("lambda-max-p", RateBound::LambdaMaxP),
            ],
        )?,
        None => dq.rate_bound,
    };
    let (default_iter, default_limit_us) = match dq.settings {
        QpSettings::Tuned {
            max_iter,
            time_limit_s,
        } => (i64::from(max_iter), (time_limit_s * 1e6) as i64),
        QpSettings::ClarabelDefaults => (200, 500),
    };
    let max_iter = opt_int(
        src,
        &q.max_iter,
        "controller.qp.max_iter",
        (1, 1000),
        default_iter,
        "",
    )?;
    let time_limit_us = opt_int(
        src,
        &q.time_limit_us,
        "controller.qp.time_limit_us",
        (10, 1_000_000),
        default_limit_us,
        "",
    )?;
    let settings = match &q.solver {
        Some(s) => src.choice(
            s.get_ref(),
            s.span(),
            "controller.qp.solver",
            &[("tuned", true), ("clarabel-defaults", false)],
        )?,
        None => true,
    };
    let settings = if settings {
        QpSettings::Tuned {
            max_iter: max_iter as u32,
            time_limit_s: time_limit_us as f64 * 1e-6,
        }
    } else {
        QpSettings::ClarabelDefaults
    };
    let formulation = match &q.formulation {
        Some(f) => src.choice(
            f.get_ref(),
            f.span(),
            "controller.qp.formulation",
            &[
                ("condensed", QpFormulation::Condensed),
                ("full", QpFormulation::Full),
            ],
        )?,
        None => dq.formulation,
    };
    let method = match &q.method {
        Some(m) => src.choice(
            m.get_ref(),
            m.span(),
            "controller.qp.method",
            &[
                ("active-set", QpMethod::ActiveSet),
                ("clarabel", QpMethod::Clarabel),
            ],
        )?,
        None => dq.method,
    };
    let ess = eps_bar(src, &q.ess_eps_bar)?;
    let outputs = match &q.outputs {
        Some(o) => src.choice(
            o.get_ref(),
            o.span(),
            "controller.qp.outputs",
            &[
                ("knee", StanceOutputs::Knee),
                ("knee-ankle", StanceOutputs::KneeAnkle),
            ],
        )?,
        None => dq.outputs,
    };
    let idclf = stance_control::idclf::IdClfQpConfig {
        outputs,
        epsilon: strictly_positive(
            src,
            &q.epsilon,
            "controller.qp.epsilon",
            1.0,
            "(unitless)",
            dq.epsilon,
        )?,
        clf_q: array(
            src,
            &q.clf_q,
            "controller.qp.clf_q",
            (1e-9, 1e9),
            "CARE weight diagonal, > 0",
            dq.clf_q,
        )?,
        rate_bound,
        kp: array(
            src,
            &q.kp,
            "controller.qp.kp",
            (1e-9, 1e7),
            "knee, ankle in 1/s²",
            dq.kp,
        )?,
        kd: array(
            src,
            &q.kd,
            "controller.qp.kd",
            (1e-9, 1e5),
            "knee, ankle in 1/s",
            dq.kd,
        )?,
        output_weight: strictly_positive(
            src,
            &q.output_weight,
            "controller.qp.output_weight",
            1e9,
            "",
            dq.output_weight,
        )?,
        contact_weight: real(
            src,
            &q.contact_weight,
            "controller.qp.contact_weight",
            (0.0, 1e9),
            "",
            dq.contact_weight,
        )?,
        qdd_regularization: strictly_positive(
            src,
            &q.qdd_regularization,
            "controller.qp.qdd_regularization",
            1e9,
            "",
            dq.qdd_regularization,
        )?,
        torque_regularization: strictly_positive(
            src,
            &q.torque_regularization,
            "controller.qp.torque_regularization",
            1e9,
            "",
            dq.torque_regularization,
        )?,
        lambda_regularization: strictly_positive(
            src,
            &q.lambda_regularization,
            "controller.qp.lambda_regularization",
            1e9,
            "",
            dq.lambda_regularization,
        )?,
        relaxation_penalty: real(
            src,
            &q.relaxation_penalty,
            "controller.qp.relaxation_penalty",
            (0.0, 1e12),
            "",
            dq.relaxation_penalty,
        )?,
        relaxation_quadratic: strictly_positive(
            src,
            &q.relaxation_quadratic,
            "controller.qp.relaxation_quadratic",
            1e9,
            "",
            dq.relaxation_quadratic,
        )?,
        torque_limit: array(
            src,
            &q.torque_limit,
            "controller.qp.torque_limit",
            (1e-3, 1e3),
            "knee, ankle in N·m, > 0",
            dq.torque_limit,
        )?,
        ess_eps_bar: ess,
        settings,
        formulation,
        method,
    };
    let law = LawConfig {
        kind,
        stance_pd: pd(src, &raw.stance_pd, "controller.stance_pd", dl.stance_pd)?,
        swing_pd: pd(src, &raw.swing_pd, "controller.swing_pd", dl.swing_pd)?,
        swing_ankle_offset: real(
            src,
            &raw.swing_ankle_offset_rad,
            "controller.swing_ankle_offset_rad",
            (-0.5, 0.5),
            "rad",
            dl.swing_ankle_offset,
        )?,
        qp_after_cycles: opt_int(
            src,
            &raw.qp_after_cycles,
            "controller.qp_after_cycles",
            (0, 10_000),
            i64::from(dl.qp_after_cycles),
            "",
        )? as u32,
        fallback,
        safe_damping: array(
            src,
            &raw.safe_damping,
            "controller.safe_damping",
            (0.0, 100.0),
            "knee, ankle in N·m·s/rad",
            dl.safe_damping,
        )?,
        idclf,
        // Set by the loader from [force] source.
        ess_force: dl.ess_force,
        swing_landing: landing(src, &raw.swing_landing)?,
    };
    let force_wait_us = opt_int(
        src,
        &raw.force_wait_us,
        "controller.force_wait_us",
        (0, 1_000_000),
        (d.force_wait_ns / 1000) as i64,
        "",
    )?;
    Ok(ControllerConfig {
        law,
        force_wait_ns: force_wait_us as u64 * 1000,
    })
}
