//! `diag/controller`: what the controller did this cycle and why.

use crate::{N_DOF, N_JOINTS, ZeroCopySend, header::Header, wire_enum};
use serde::{Deserialize, Serialize};

wire_enum! {
    /// Outcome of the QP this cycle.
    QpStatus {
        /// No QP this cycle (PD, swing controller, or fallback).
        NotRun = 0 => "not-run",
        /// Solved to tolerance.
        Solved = 1 => "solved",
        /// Solved to reduced tolerance.
        AlmostSolved = 2 => "almost-solved",
        /// Iteration cap reached.
        MaxIterations = 3 => "max-iterations",
        /// Time budget exceeded.
        TimeLimit = 4 => "time-limit",
        /// Infeasible.
        Infeasible = 5 => "infeasible",
        /// Numerical failure.
        NumericalError = 6 => "numerical-error",
        /// Input rejected before solving (non-finite, stale, invalid).
        InvalidInput = 7 => "invalid-input",
    }
}

wire_enum! {
    /// Why the controller published its safe command (joint damping) this cycle.
    SafeReason {
        /// It did not: the command is the control law's.
        None = 0 => "none",
        /// The fused domain is unknown (no valid contact sensing).
        DomainUnknown = 1 => "domain-unknown",
        /// The state lacks joints, phase or domain (`ControllerDiag::missing_state` says which).
        StateInvalid = 2 => "state-invalid",
        /// The outputs could not be evaluated (non-finite reference or phase).
        Outputs = 3 => "outputs",
        /// The law's torque was not finite.
        NonFinite = 4 => "non-finite",
        /// The QP failed and the configured fallback is damping.
        QpFallback = 5 => "qp-fallback",
    }
}

/// Controller diagnostics of cycle k.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::ControllerDiag")]
pub struct ControllerDiag {
    /// Header carrying the `seq` and `origin_ns` of the cycle.
    pub header: Header,
    /// Outputs y = actual − desired, knee and ankle (rad).
    pub y: [f64; N_JOINTS],
    /// ẏ (rad/s).
    pub y_dot: [f64; N_JOINTS],
    /// Desired joint angles from the reference (rad).
    pub desired: [f64; N_JOINTS],
    /// Desired joint velocities (rad/s).
    pub desired_dot: [f64; N_JOINTS],
    /// Commanded torque before safety clamping (N·m).
    pub torque: [f64; N_JOINTS],
    /// Phase variable τ used (unitless).
    pub tau: f64,
    /// CLF value V_ε (unitless).
    pub v: f64,
    /// V̇_ε at the solution (1/s).
    pub v_dot: f64,
    /// CLF bound −γ/ε V_ε (1/s).
    pub bound: f64,
    /// Relaxation ζ ≥ 0 (1/s).
    pub zeta: f64,
    /// QP solve time (ns).
    pub solve_ns: u64,
    /// QP iterations.
    pub iterations: u32,
    /// Raw [`QpStatus`].
    pub qp_status: u32,
    /// Raw controller kind that produced the command (`stance_msgs::ControllerKind`).
    pub controller: u32,
    /// Raw domain used (`stance_msgs::Domain`).
    pub domain: u32,
    /// 1 if the fallback (or the safe command) was published instead of the stance law.
    pub fallback: u32,
    /// Raw force source the QP used this cycle (`stance_msgs::ForceSource`); `none` when it
    /// ran without a force term (also when the variant's force was missing or invalid).
    pub force_source: u32,
    /// Raw [`SafeReason`]: why the safe command was published (`none` otherwise).
    pub safe_reason: u32,
    /// With `state-invalid`: the `state_valid` bits the law needed that the state lacked.
    pub missing_state: u32,
    /// The QP's external force, J_cᵀλ + F (F the force term it used), per model DoF
    /// (N, N, N·m, N·m, N·m): the study's Fig. 7.3b quantity, against the truth's
    /// `contact_joint + interaction_joint`. NaN when no QP solution was used this cycle.
    pub external_force: [f64; N_DOF],
    /// The torque limits the law clamps to, knee and ankle (N·m; 0 in recordings made
    /// before the field existed).
    #[serde(default)]
    pub torque_limit: [f64; N_JOINTS],
}
