//! stance-qp: the Clarabel back end of stance's controller QPs.
//!
//! A controller describes its QP once — dimensions and which entries of P (upper
//! triangle) and A may ever be non-zero ([`QpStructure`]) — and gets preallocated data
//! ([`QpProblem`]) with index-checked writers. [`DenseQp`] builds Clarabel's solver once
//! from it; each cycle the controller writes new values and calls [`DenseQp::solve`],
//! which hands P, q, A, b to Clarabel's in-place `update_*` functions and solves.
//! Structural zeros stay in the sparse matrices, so updates never change the sparsity.
//!
//! Problem form: `min ½xᵀPx + qᵀx` s.t. `A_eq x = b_eq`, `A_ineq x ≤ b_ineq`,
//! `lo ≤ x ≤ hi` on the variables that have bounds.
//!
//! [`active_set`] solves the small dense problems without equality rows exactly (the
//! condensed ID-CLF-QP), with Clarabel as the reference and the fallback.

pub mod active_set;
mod problem;
mod settings;
mod solver;
mod structure;

pub use problem::{QpDataError, QpProblem};
pub use settings::{QpSettings, TUNED_MAX_ITER, TUNED_TIME_LIMIT_S};
pub use solver::{DenseQp, QpResult, QpSetupError, QpSolveError, QpStatus};
pub use structure::{DensePattern, QpStructure, QpStructureError};
