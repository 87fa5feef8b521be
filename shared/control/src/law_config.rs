//! The control law's parameters ([`LawConfig`]), its fallback choice and its set-up errors:
//! what [`crate::law::ControlLaw`] is built from, apart from the law itself so that the
//! config loader and the law's readers see the parameters in one place.

use stance_msgs::{ControllerKind, ForceSource};

use crate::N_OUT;
use crate::idclf::{IdClfQpConfig, IdClfSetupError};
use crate::swing_landing::LandingConfig;

/// What to publish when the QP gives no usable solution.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fallback {
    /// PD on the outputs with the stance gains.
    Pd,
    /// The last torque published, for one cycle: a second failure in a row gets the PD.
    Hold,
    /// Joint damping (safe mode).
    Damping,
}

/// Joint-level PD gains: u = −K_p y − K_d ẏ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointPd {
    /// K_p per joint (N·m/rad).
    pub kp: [f64; N_OUT],
    /// K_d per joint (N·m·s/rad).
    pub kd: [f64; N_OUT],
}

/// The largest |`State::ground_angle`| (rad) the law accepts: fusion's own bound on the
/// sole's tilt (`[fusion.pitch] level_max`) can be at most this.
pub const MAX_GROUND_ANGLE: f64 = 0.5;

/// The control law's parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LawConfig {
    /// The stance controller (Pd or an ID-CLF-QP variant).
    pub kind: ControllerKind,
    /// PD gains in stance (the PD controller and the PD fallback).
    pub stance_pd: JointPd,
    /// PD gains in swing.
    pub swing_pd: JointPd,
    /// Amplitude of the half-sine bump `a sin(π τ)` added to the swing ankle reference
    /// (rad): powered ankles dorsiflex through swing for toe clearance; zero at toe-off and
    /// at the end of swing.
    pub swing_ankle_offset: f64,
    /// Stance runs the QP only from this many cycles after the fused heel strike (the PD
    /// before). From heel strike (0, the study's) the knee lags its reference through the
    /// loading response under the QP's softer output law (stance knee 1.85° against 0.87° with
    /// the exact force, README "The study's formulation, tried as the default").
    pub qp_after_cycles: u32,
    /// Fallback after a failed QP.
    pub fallback: Fallback,
    /// Damping of the safe command (N·m·s/rad).
    pub safe_damping: [f64; N_OUT],
    /// ID-CLF-QP weights, gains and limits (the RES-CLF is also evaluated for PD, for the
    /// diagnostics).
    pub idclf: IdClfQpConfig,
    /// The force source of `id-clf-qp-ess`: its margin makes the CLF robust to the error of
    /// whichever force it is given (the study's ch. 6: the exact force plus an offset; on
    /// hardware F̂). The config loader sets it from `[force] source`.
    pub ess_force: ForceSource,
    /// The swing knee's landing ([`crate::swing_landing`]): the desired knee angle extends
    /// at a bounded rate and brakes to the reference's end posture; `None`: the reference
    /// as it is (the study's).
    pub swing_landing: Option<LandingConfig>,
}

impl Default for LawConfig {
    fn default() -> Self {
        Self {
            kind: ControllerKind::IdClfQpEstimated,
            stance_pd: JointPd {
                kp: [250.0, 250.0],
                kd: [6.0, 4.0],
            },
            // The knee stiffer than in stance: at the end of swing the thigh's deceleration
            // throws the shank forward, and with the stance gains the knee ran past the
            // landing's end posture into its stop (9 of 9 strides at 1.5 rad/s; none at
            // these on any terrain, 2026-12-24, `stance compare`, seeds 1–3). Stiffer (kp
            // 400) pushed the recovery scenario's swing (10° × kp) into a toe strike.
            swing_pd: JointPd {
                kp: [350.0, 250.0],
                kd: [8.0, 4.0],
            },
            swing_ankle_offset: 0.3,
            qp_after_cycles: 20,
            fallback: Fallback::Pd,
            safe_damping: [2.0, 2.0],
            idclf: IdClfQpConfig::default(),
            ess_force: ForceSource::Estimated,
            swing_landing: Some(LandingConfig::default()),
        }
    }
}

impl LawConfig {
    /// The force source the stance law needs (`None` for none).
    pub fn force_source(&self) -> ForceSource {
        match self.kind {
            ControllerKind::IdClfQpExact => ForceSource::Exact,
            ControllerKind::IdClfQpEstimated => ForceSource::Estimated,
            ControllerKind::IdClfQpEss => self.ess_force,
            ControllerKind::IdClfQpSensed => ForceSource::Sensed,
            _ => ForceSource::None,
        }
    }

    /// Whether stance runs the QP.
    pub fn uses_qp(&self) -> bool {
        matches!(
            self.kind,
            ControllerKind::IdClfQp
                | ControllerKind::IdClfQpExact
                | ControllerKind::IdClfQpEstimated
                | ControllerKind::IdClfQpSensed
                | ControllerKind::IdClfQpEss
        )
    }
}

/// Why the law could not be built.
#[derive(Debug, thiserror::Error)]
pub enum LawSetupError {
    /// The kind cannot run as a stance controller.
    #[error(
        "controller kind {0} cannot run in stance (allowed: pd, id-clf-qp, id-clf-qp-exact, id-clf-qp-estimated, id-clf-qp-sensed, id-clf-qp-ess)"
    )]
    Kind(ControllerKind),
    /// A number outside what [`crate::limits`] allows.
    #[error("controller.{0}")]
    Limit(#[from] crate::limits::LimitError),
    /// The model lacks the heel, toe or socket frame.
    #[error("model: {0}")]
    Frame(#[from] stance_model::FrameNotFound),
    /// The QP could not be built.
    #[error("{0}")]
    Qp(#[from] IdClfSetupError),
    /// The representative set-up state could not be evaluated.
    #[error("the set-up state could not be evaluated: {0}")]
    SetupState(&'static str),
}
