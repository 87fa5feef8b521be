//! `[controller]`: which control law runs and its gains, weights and limits. Every field is
//! optional; the defaults are `stance_control::law::LawConfig::default()` and what each number
//! may be is `stance_control::limits` (one source each: the law applies the same rules to a
//! law built in code). This file reads the section, checks its types, list lengths and
//! choices, and reports a breach of the law's rules at the field's line.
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

use stance_control::limits::{self, LimitError};

use crate::ConfigError;
use crate::ranges::opt_int;
use crate::source::Source;
use crate::written::Written;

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

/// A breach of the law's rules, at its line; ε̄'s message also says that "none" is allowed.
fn report(w: &Written, src: &Source<'_>, e: LimitError) -> ConfigError {
    match w.written(e.field) {
        Some((span, text)) if e.field == "qp.ess_eps_bar" => src.error_at(
            span,
            w.key(e.field),
            format!(
                "{text} is out of range: allowed a number in (0, 1e9], or \"none\" for no ESS margin"
            ),
        ),
        _ => w.report(src, e),
    }
}

/// ε̄ of the ESS margin: a number (its range is the law's rule) or `"none"` (no margin);
/// default 1.
fn eps_bar(
    src: &Source<'_>,
    w: &mut Written,
    v: &Option<Spanned<EpsBar>>,
) -> Result<Option<f64>, ConfigError> {
    const FIELD: &str = "qp.ess_eps_bar";
    let Some(v) = v else { return Ok(Some(1.0)) };
    match v.get_ref() {
        EpsBar::Value(x) => {
            w.push(FIELD, v.span(), x.to_string(), None);
            Ok(Some(*x))
        }
        EpsBar::Word(word) if word == "none" => Ok(None),
        EpsBar::Word(word) => Err(src.error_at(
            v.span(),
            w.key(FIELD),
            format!("{word:?} is not allowed: a number in (0, 1e9], or \"none\" for no ESS margin"),
        )),
    }
}

/// `[controller.swing_landing]`: `None` when disabled; its numbers are held to the law's
/// rules either way (a file is never half-checked).
fn landing(
    src: &Source<'_>,
    w: &mut Written,
    raw: &RawLanding,
) -> Result<Option<LandingConfig>, ConfigError> {
    let d = LandingConfig::default();
    let cfg = LandingConfig {
        max_extension_rate: w.real(
            &raw.max_extension_rate,
            "swing_landing.max_extension_rate",
            d.max_extension_rate,
        ),
        max_deceleration: w.real(
            &raw.max_deceleration,
            "swing_landing.max_deceleration",
            d.max_deceleration,
        ),
    };
    cfg.check_limits().map_err(|e| report(w, src, e))?;
    Ok(raw.enabled.unwrap_or(true).then_some(cfg))
}

fn pd(
    src: &Source<'_>,
    w: &mut Written,
    raw: &RawPd,
    (kp, kd): (&'static str, &'static str),
    default: JointPd,
) -> Result<JointPd, ConfigError> {
    Ok(JointPd {
        kp: w.array(src, &raw.kp, (kp, limits::PD_KP), default.kp)?,
        kd: w.array(src, &raw.kd, (kd, limits::PD_KD), default.kd)?,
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
    let mut w = Written::new("controller");
    let (default_iter, default_limit_us) = match dq.settings {
        QpSettings::Tuned {
            max_iter,
            time_limit_s,
        } => (max_iter, (time_limit_s * 1e6) as u32),
        QpSettings::ClarabelDefaults => (200, 500),
    };
    let max_iter: u32 = w.int(
        src,
        &q.max_iter,
        ("qp.max_iter", limits::MAX_ITER),
        default_iter,
    )?;
    let time_limit_us: u32 = w.int(
        src,
        &q.time_limit_us,
        ("qp.time_limit_us", limits::TIME_LIMIT_US),
        default_limit_us,
    )?;
    let tuned = match &q.solver {
        Some(s) => src.choice(
            s.get_ref(),
            s.span(),
            "controller.qp.solver",
            &[("tuned", true), ("clarabel-defaults", false)],
        )?,
        None => true,
    };
    // Under Clarabel's defaults the two are unused, but a value written is still held to
    // the rule (a file is never half-checked).
    if !tuned {
        for (field, limit, v) in [
            ("qp.max_iter", limits::MAX_ITER, max_iter),
            ("qp.time_limit_us", limits::TIME_LIMIT_US, time_limit_us),
        ] {
            if !limit.allows(f64::from(v)) {
                return Err(report(
                    &w,
                    src,
                    LimitError {
                        field,
                        value: f64::from(v),
                        limit,
                    },
                ));
            }
        }
    }
    let settings = if tuned {
        QpSettings::Tuned {
            max_iter,
            time_limit_s: f64::from(time_limit_us) * 1e-6,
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
    let ess = eps_bar(src, &mut w, &q.ess_eps_bar)?;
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
        epsilon: w.real(&q.epsilon, "qp.epsilon", dq.epsilon),
        clf_q: w.array(src, &q.clf_q, ("qp.clf_q", limits::CLF_Q), dq.clf_q)?,
        rate_bound,
        kp: w.array(src, &q.kp, ("qp.kp", limits::QP_KP), dq.kp)?,
        kd: w.array(src, &q.kd, ("qp.kd", limits::QP_KD), dq.kd)?,
        output_weight: w.real(&q.output_weight, "qp.output_weight", dq.output_weight),
        contact_weight: w.real(&q.contact_weight, "qp.contact_weight", dq.contact_weight),
        qdd_regularization: w.real(
            &q.qdd_regularization,
            "qp.qdd_regularization",
            dq.qdd_regularization,
        ),
        torque_regularization: w.real(
            &q.torque_regularization,
            "qp.torque_regularization",
            dq.torque_regularization,
        ),
        lambda_regularization: w.real(
            &q.lambda_regularization,
            "qp.lambda_regularization",
            dq.lambda_regularization,
        ),
        relaxation_penalty: w.real(
            &q.relaxation_penalty,
            "qp.relaxation_penalty",
            dq.relaxation_penalty,
        ),
        relaxation_quadratic: w.real(
            &q.relaxation_quadratic,
            "qp.relaxation_quadratic",
            dq.relaxation_quadratic,
        ),
        torque_limit: w.array(
            src,
            &q.torque_limit,
            ("qp.torque_limit", limits::TORQUE_LIMIT),
            dq.torque_limit,
        )?,
        ess_eps_bar: ess,
        settings,
        formulation,
        method,
    };
    let law = LawConfig {
        kind,
        stance_pd: pd(
            src,
            &mut w,
            &raw.stance_pd,
            ("stance_pd.kp", "stance_pd.kd"),
            dl.stance_pd,
        )?,
        swing_pd: pd(
            src,
            &mut w,
            &raw.swing_pd,
            ("swing_pd.kp", "swing_pd.kd"),
            dl.swing_pd,
        )?,
        swing_ankle_offset: w.real(
            &raw.swing_ankle_offset_rad,
            "swing_ankle_offset_rad",
            dl.swing_ankle_offset,
        ),
        qp_after_cycles: w.int(
            src,
            &raw.qp_after_cycles,
            ("qp_after_cycles", limits::QP_AFTER_CYCLES),
            dl.qp_after_cycles,
        )?,
        fallback,
        safe_damping: w.array(
            src,
            &raw.safe_damping,
            ("safe_damping", limits::SAFE_DAMPING),
            dl.safe_damping,
        )?,
        idclf,
        // Set by the loader from [force] source.
        ess_force: dl.ess_force,
        swing_landing: landing(src, &mut w, &raw.swing_landing)?,
    };
    // The law's own rules, the ones ControlLaw::new applies again to a law built in code.
    law.check_limits().map_err(|e| report(&w, src, e))?;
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
