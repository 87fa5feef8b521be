//! The foot's contact as the ID-CLF-QP models it: which points are fixed (flat, rolling over
//! the heel or the toe, from the foot's angle), their rows J_c and J̇_c q̇, and the two maps
//! the force term needs under that contact: κ (a force error to q̈) and the contact-free part
//! of a force.

use nalgebra::{SMatrix, SVector};
use stance_model::ModelTerms;

use crate::N_DOF;
use crate::idclf::N_CONTACT;

/// The foot's angle to the ground (rad) beyond which it rolls over the heel (> 0) or the toe
/// (< 0) instead of lying flat.
pub const ROLL_ANGLE: f64 = 0.035;

/// How the foot meets the ground, from its angle.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FootContact {
    /// Flat: the heel point and the foot's angle are fixed (3 constraints).
    Flat,
    /// Rolling over the heel (toe up): the heel point is fixed, the foot turns (2).
    Heel,
    /// Rolling over the toe (heel up): the toe point is fixed, the foot turns (2).
    Toe,
}

impl FootContact {
    /// The contact of a foot at angle `angle` (rad, toe up positive).
    pub fn of_angle(angle: f64) -> Self {
        if angle > ROLL_ANGLE {
            FootContact::Heel
        } else if angle < -ROLL_ANGLE {
            FootContact::Toe
        } else {
            FootContact::Flat
        }
    }
}

/// J_c and J̇_c q̇ of the contact the foot's angle says: the heel frame's (x, z, angle) rows
/// when flat; the heel's or the toe's (x, z) rows and a zero third row (its λ then acts on
/// nothing and costs nothing) when the foot rolls.
pub fn contact_rows(
    terms: &ModelTerms<N_DOF>,
) -> (SMatrix<f64, N_CONTACT, N_DOF>, nalgebra::Vector3<f64>) {
    let (mut j, mut jd) = match FootContact::of_angle(terms.heel.pose.angle) {
        FootContact::Flat | FootContact::Heel => (terms.heel.jacobian, terms.heel.jdot_qdot),
        FootContact::Toe => (terms.toe.jacobian, terms.toe.jdot_qdot),
    };
    if FootContact::of_angle(terms.heel.pose.angle) != FootContact::Flat {
        j.row_mut(2).fill(0.0);
        jd[2] = 0.0;
    }
    (j, jd)
}

/// J_c D⁻¹ J_cᵀ with a unit diagonal where J_c has a zero row (a rolling foot's free angle),
/// so that it stays invertible and that row's multiplier is zero.
fn contact_gram(
    jc: &SMatrix<f64, N_CONTACT, N_DOF>,
    d_inv_jct: &SMatrix<f64, N_DOF, N_CONTACT>,
) -> SMatrix<f64, N_CONTACT, N_CONTACT> {
    let mut a = jc * d_inv_jct;
    for r in 0..N_CONTACT {
        if jc.row(r).iter().all(|v| *v == 0.0) {
            a[(r, r)] = 1.0;
        }
    }
    a
}

fn finite(s: &[f64]) -> bool {
    s.iter().all(|v| v.is_finite())
}

/// κ = D⁻¹ − D⁻¹J_cᵀ(J_c D⁻¹ J_cᵀ)⁻¹J_c D⁻¹.
pub(crate) fn constrained_inverse(
    d: &SMatrix<f64, N_DOF, N_DOF>,
    jc: &SMatrix<f64, N_CONTACT, N_DOF>,
) -> Option<SMatrix<f64, N_DOF, N_DOF>> {
    let d_inv = d.cholesky()?.inverse();
    let a = contact_gram(jc, &(d_inv * jc.transpose()));
    let a_inv = a.cholesky()?.inverse();
    let k = d_inv - d_inv * jc.transpose() * a_inv * jc * d_inv;
    finite(k.as_slice()).then_some(k)
}

/// The part of a joint-space force that moves the system under the contact:
/// P F = F − J_cᵀ (J_c D⁻¹ J_cᵀ)⁻¹ J_c D⁻¹ F. The rest lies in range(J_cᵀ), where λ takes it
/// and it cannot change q̈ (κ P F = κ F). Removing it matters for the residual estimate F̂,
/// which carries J_cᵀ(λ_true − λ_used): fed back unprojected, λ would integrate that
/// difference from cycle to cycle.
pub(crate) fn contact_free_part(
    d: &SMatrix<f64, N_DOF, N_DOF>,
    jc: &SMatrix<f64, N_CONTACT, N_DOF>,
    f: &SVector<f64, N_DOF>,
) -> Option<SVector<f64, N_DOF>> {
    let chol = d.cholesky()?;
    let d_inv_f = chol.solve(f);
    let d_inv_jct = chol.solve(&jc.transpose());
    let a = contact_gram(jc, &d_inv_jct);
    let mu = a.cholesky()?.solve(&(jc * d_inv_f));
    let p = f - jc.transpose() * mu;
    finite(p.as_slice()).then_some(p)
}
