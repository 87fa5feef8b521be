//! stance-control: the control mathematics of stance, pure and free of I/O.
//!
//! - [`care`]: the continuous algebraic Riccati equation, solved once at set-up.
//! - [`clf`]: the rapidly exponentially stabilising CLF (RES-CLF) of the output dynamics,
//!   its Lie derivatives, bound, min-norm controller and the ESS term.
//! - [`pd`]: PD on the outputs, the model-independent baseline.
//! - [`outputs`]: y = q_joint − y_d(τ(q)) with J_y and J̇_y q̇ for a state-based phase.
//! - [`idclf`]: the ID-CLF-QP (inverse dynamics + RES-CLF condition + torque bounds) over
//!   `stance-qp`, built once and updated in place.
//! - [`law`]: one cycle of the controller: fused state (+ force) → command + diagnostics,
//!   stance law / swing PD / fallback / safe command.
//! - [`law_config`]: the law's parameters ([`law::LawConfig`]), fallback and set-up errors.
//! - [`limits`]: what every number of the law's parameters may be, one rule set for the
//!   config loader and for laws built in code.
//!
//! Set-up (`new`, `solve_care`) may allocate and fails with a `thiserror` enum; the
//! per-cycle functions take fixed-size nalgebra values, never allocate or panic, and
//! report non-finite input as a small `Copy` error.

// `!(x > 0.0)` is deliberate throughout: a NaN must fail every acceptance check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod care;
pub mod clf;
pub mod condensed;
mod contact;
pub mod idclf;
mod idclf_config;
pub mod law;
pub mod law_config;
pub mod limits;
pub mod outputs;
pub mod pd;
pub mod swing_landing;

/// Model coordinates: base x, z, pitch, knee, ankle.
pub const N_DOF: usize = stance_msgs::N_DOF;
/// Controlled outputs: knee, ankle.
pub const N_OUT: usize = stance_msgs::N_JOINTS;

pub use care::{CareError, CareSolution, solve_care};
pub use clf::{ClfError, ClfEval, RateBound, ResClf, ResClfError, ess_term, output_dynamics};
pub use pd::{OutputPd, PdError, PdGainError};

/// The RES-CLF of the prosthesis outputs (knee, ankle): n_y = 2, η ∈ ℝ⁴.
pub type ResClf2 = ResClf<2, 4>;
