//! The controlled outputs y = q_joint − y_d(τ(q)) of the knee and the ankle, with the
//! derivatives the QP needs.
//!
//! With a state-based phase τ(q), the desired value depends on q through τ, so
//!
//! ```text
//! ẏ = J_y q̇,                 J_y = E − h'(τ) ∂τ/∂q           (E picks the joint rows)
//! ÿ = J_y q̈ + J̇_y q̇,        J̇_y q̇ = −(h''(τ) τ̇² + h'(τ) q̇ᵀ∇²τ q̇) = −y_ddot_bias
//! ```
//!
//! (the gait crate returns `y_ddot_bias` and ∂τ/∂q). A half-sine bump b(τ) = a sin(π τ) per
//! output (the extra swing ankle dorsiflexion for toe clearance) is added to h(τ) with its
//! derivatives, so it enters ẏ_d, J_y and J̇_y q̇ like the curve itself. It vanishes at both
//! ends of the domain: the foot lands in the reference's heel-strike posture (a constant
//! offset made the stance reference step by its amplitude at every heel strike).

use nalgebra::{SMatrix, SVector};
use stance_gait::{DesiredOutput, DomainReference, EvalError, Phase};

use crate::{N_DOF, N_OUT};

/// The outputs at one state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OutputState {
    /// y = actual − desired, knee and ankle (rad).
    pub y: SVector<f64, N_OUT>,
    /// ẏ (rad/s).
    pub y_dot: SVector<f64, N_OUT>,
    /// Desired angles y_d (rad).
    pub desired: SVector<f64, N_OUT>,
    /// Desired rates ẏ_d (rad/s).
    pub desired_dot: SVector<f64, N_OUT>,
    /// J_y = ∂y/∂q (2 × 5).
    pub jacobian: SMatrix<f64, N_OUT, N_DOF>,
    /// J̇_y q̇ (rad/s²).
    pub jdot_qdot: SVector<f64, N_OUT>,
    /// The phase the reference was evaluated at.
    pub phase: Phase,
}

/// Why the outputs could not be evaluated.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OutputError {
    /// The reference rejected the state (non-finite, overflow).
    Reference(EvalError),
    /// The reference does not drive exactly the knee and the ankle.
    WrongOutputs,
}

/// Evaluates the outputs of `reference` at (q, q̇), with the half-sine bump of amplitude
/// `bump` (rad, per output: a sin(π τ)) added to y_d. Allocation-free.
pub fn evaluate_outputs(
    reference: &DomainReference,
    q: &SVector<f64, N_DOF>,
    qd: &SVector<f64, N_DOF>,
    bump: &[f64; N_OUT],
) -> Result<OutputState, OutputError> {
    let phase = reference
        .phase()
        .evaluate(q.as_slice(), qd.as_slice())
        .map_err(|e| OutputError::Reference(e.into()))?;
    evaluate_outputs_at(reference, &phase, q, qd, bump)
}

/// The outputs of `reference` at (q, q̇) with the desired values taken at `phase` (one
/// computed elsewhere, e.g. swing's terminal clock, where ∂τ/∂q = 0). Allocation-free.
pub fn evaluate_outputs_at(
    reference: &DomainReference,
    phase: &Phase,
    q: &SVector<f64, N_DOF>,
    qd: &SVector<f64, N_DOF>,
    bump: &[f64; N_OUT],
) -> Result<OutputState, OutputError> {
    let outputs = reference.outputs();
    if outputs.len() != N_OUT {
        return Err(OutputError::WrongOutputs);
    }
    let phase = *phase;
    let mut desired = [DesiredOutput::default(); N_OUT];
    reference
        .evaluate_at(&phase, &mut desired)
        .map_err(OutputError::Reference)?;
    let mut s = OutputState {
        y: SVector::zeros(),
        y_dot: SVector::zeros(),
        desired: SVector::zeros(),
        desired_dot: SVector::zeros(),
        jacobian: SMatrix::zeros(),
        jdot_qdot: SVector::zeros(),
        phase,
    };
    for (o, d) in outputs.iter().zip(desired.iter()) {
        // Output rows are ordered knee, ankle whatever the file's order.
        let j = o.joint.index();
        let Some(row) = j.checked_sub(N_DOF - N_OUT).filter(|r| *r < N_OUT) else {
            return Err(OutputError::WrongOutputs);
        };
        let mut d = *d;
        let a = bump[row];
        if a != 0.0 {
            let pi = core::f64::consts::PI;
            let (sn, cs) = (pi * phase.tau).sin_cos();
            let (b1, b2) = (a * pi * cs, -a * pi * pi * sn);
            d.y += a * sn;
            d.dy_dtau += b1;
            d.d2y_dtau2 += b2;
            d.y_dot += b1 * phase.tau_dot;
            d.y_ddot_bias += b2 * phase.tau_dot * phase.tau_dot + b1 * phase.tau_ddot_bias;
        }
        s.desired[row] = d.y;
        s.desired_dot[row] = d.y_dot;
        s.y[row] = q[j] - d.y;
        s.y_dot[row] = qd[j] - d.y_dot;
        for c in 0..N_DOF {
            s.jacobian[(row, c)] = -d.dy_dtau * phase.dtau_dq[c];
        }
        s.jacobian[(row, j)] += 1.0;
        s.jdot_qdot[row] = -d.y_ddot_bias;
    }
    Ok(s)
}
