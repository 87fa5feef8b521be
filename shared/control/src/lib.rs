//! stance-control: the control mathematics of stance, pure and free of I/O.
//!
//! - [`care`]: the continuous algebraic Riccati equation, solved once at set-up.
//! - [`clf`]: the rapidly exponentially stabilising CLF (RES-CLF) of the output dynamics,
//!   its Lie derivatives, bound, min-norm controller and the ESS term.
//! - [`pd`]: PD on the outputs, the model-independent baseline.
//!
//! Set-up (`new`, `solve_care`) may allocate and fails with a `thiserror` enum; the
//! per-cycle functions take fixed-size nalgebra values, never allocate or panic, and
//! report non-finite input as a small `Copy` error.

// `!(x > 0.0)` is deliberate throughout: a NaN must fail every acceptance check.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod care;
pub mod clf;
pub mod pd;

pub use care::{CareError, CareSolution, solve_care};
pub use clf::{ClfError, ClfEval, RateBound, ResClf, ResClfError, ess_term, output_dynamics};
pub use pd::{OutputPd, PdError, PdGainError};

/// The RES-CLF of the prosthesis outputs (knee, ankle): n_y = 2, η ∈ ℝ⁴.
pub type ResClf2 = ResClf<2, 4>;
