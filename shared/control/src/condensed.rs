//! The condensed ID-CLF-QP: q̈ eliminated through the dynamics.
//!
//! The full QP of [`crate::idclf`] has x = (q̈, w) with w = (u, λ, ζ) and the dynamics as its
//! equality rows, D q̈ + E w = b (E = [−B, −J_cᵀ, 0]). D is the mass matrix, so
//! q̈ = T w + t with T = −D⁻¹E and t = D⁻¹b, and x = Z w + x₀ with Z = [T; I], x₀ = (t, 0).
//! Substituted, the same problem in w alone is
//!
//! ```text
//! min ½ wᵀ (ZᵀPZ) w + (Zᵀ(P x₀ + q))ᵀ w      s.t.  (A_ineq Z) w ≤ b_ineq − A_ineq x₀,  bounds on w
//! ```
//!
//! with no equality rows and 6 variables instead of 11 (q̈ had no bounds), handed to the
//! solver centred on its unconstrained minimiser (see [`condense`]). The minimiser is
//! the same point (the map w ↦ x is affine and onto the equality set), so u, λ and ζ agree
//! with the full formulation's to the solver's accuracy; q̈ is recovered as T w + t.
//!
//! The reduced Hessian ZᵀPZ keeps the full problem's curvature but not its equality rows,
//! so it needs the σ regularisations: with the shipped ones (1e-6, 1e-8) the recorded
//! instances solve as the full problem does; with σ ≤ 1e-10 (the analytic tests' nearly
//! hard constraints) it is too ill-conditioned for Clarabel, and `formulation = "full"`
//! is the one to use.
//!
//! The condensation works on the full problem's data as written (one source of truth for
//! the formulation), so it applies as well to the instances recorded from the loop.
//! Allocation-free: fixed-size matrices.

use nalgebra::{SMatrix, SVector};
use stance_qp::active_set::{self, ActiveSetError, ActiveSetSolution};
use stance_qp::{DensePattern, QpDataError, QpProblem, QpStructure};

use crate::N_DOF;
use crate::idclf::N_VARS;

/// The variables that remain: u (2), λ (3), ζ.
pub const N_KEPT: usize = N_VARS - N_DOF;

/// Why a full problem could not be condensed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CondenseError {
    /// The full problem is not the ID-CLF-QP's shape (11 variables, 5 equality rows, q̈
    /// unbounded).
    Shape,
    /// The q̈ block of the equality rows (the mass matrix) is singular.
    Singular,
    /// The condensed data is not finite.
    NonFinite,
    /// Writing the condensed data failed.
    Data(QpDataError),
}

impl From<QpDataError> for CondenseError {
    fn from(e: QpDataError) -> Self {
        CondenseError::Data(e)
    }
}

/// w = w_u + δ and q̈ = T w + t of one condensation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Elimination {
    t: SMatrix<f64, N_DOF, N_KEPT>,
    t0: SVector<f64, N_DOF>,
    w_u: SVector<f64, N_KEPT>,
}

impl Elimination {
    /// The full solution x = (q̈, w) of a condensed solution δ (the solver's variables).
    pub fn full_solution(&self, delta: &[f64]) -> Option<[f64; N_VARS]> {
        if delta.len() != N_KEPT {
            return None;
        }
        let w = SVector::<f64, N_KEPT>::from_column_slice(delta) + self.w_u;
        let qdd = self.t * w + self.t0;
        let mut x = [0.0; N_VARS];
        x[..N_DOF].copy_from_slice(qdd.as_slice());
        x[N_DOF..].copy_from_slice(w.as_slice());
        Some(x)
    }
}

/// The condensed problem's structure from the full one's: P and the inequality rows dense,
/// the kept variables' bounds.
pub fn structure(full: &QpStructure) -> QpStructure {
    let m_ineq = full.a_ineq.rows();
    QpStructure {
        n: N_KEPT,
        p: DensePattern::full(N_KEPT, N_KEPT),
        a_eq: DensePattern::empty(0, N_KEPT),
        a_ineq: DensePattern::full(m_ineq, N_KEPT),
        lower_bounded: full.lower_bounded[N_DOF..].to_vec(),
        upper_bounded: full.upper_bounded[N_DOF..].to_vec(),
    }
}

/// Writes the condensed data of `full` into `out` (built from [`structure`]) and returns
/// how q̈ follows from the condensed solution.
pub fn condense(full: &QpProblem, out: &mut QpProblem) -> Result<Elimination, CondenseError> {
    if full.n() != N_VARS
        || full.m_eq() != N_DOF
        || out.n() != N_KEPT
        || out.m_eq() != 0
        || out.m_ineq() != full.m_ineq()
        || (0..N_DOF).any(|i| full.lower(i).is_some() || full.upper(i).is_some())
    {
        return Err(CondenseError::Shape);
    }
    let get = |v: Option<f64>| v.unwrap_or(0.0);
    let d = SMatrix::<f64, N_DOF, N_DOF>::from_fn(|r, c| get(full.a_eq(r, c)));
    let e = SMatrix::<f64, N_DOF, N_KEPT>::from_fn(|r, c| get(full.a_eq(r, N_DOF + c)));
    let b = SVector::<f64, N_DOF>::from_fn(|r, _| get(full.b_eq(r)));
    let lu = d.lu();
    let t = -lu.solve(&e).ok_or(CondenseError::Singular)?;
    let t0 = lu.solve(&b).ok_or(CondenseError::Singular)?;
    if !(t.iter().all(|v| v.is_finite()) && t0.iter().all(|v| v.is_finite())) {
        return Err(CondenseError::NonFinite);
    }
    // Z = [T; I] and x₀ = (t, 0), so with P = [[P_aa, P_ab], [P_ba, P_bb]] (a: q̈, b: w):
    // ZᵀPZ = TᵀP_aaT + TᵀP_ab + P_baT + P_bb, and Zᵀ(P x₀ + q) = Tᵀ(P_aa t + q_a) + P_ba t + q_b.
    let pf = |i: usize, j: usize| get(full.p(i, j));
    let p_aa = SMatrix::<f64, N_DOF, N_DOF>::from_fn(pf);
    let p_ab = SMatrix::<f64, N_DOF, N_KEPT>::from_fn(|i, j| pf(i, N_DOF + j));
    let p_bb = SMatrix::<f64, N_KEPT, N_KEPT>::from_fn(|i, j| pf(N_DOF + i, N_DOF + j));
    let q_a = SVector::<f64, N_DOF>::from_fn(|i, _| get(full.q(i)));
    let q_b = SVector::<f64, N_KEPT>::from_fn(|i, _| get(full.q(N_DOF + i)));
    let cross = t.transpose() * p_ab;
    let h = t.transpose() * p_aa * t + cross + cross.transpose() + p_bb;
    let g = t.transpose() * (p_aa * t0 + q_a) + p_ab.transpose() * t0 + q_b;
    if !(h.iter().all(|v| v.is_finite()) && g.iter().all(|v| v.is_finite())) {
        return Err(CondenseError::NonFinite);
    }
    // Centred on the unconstrained minimiser w_u = −H⁻¹g: w = w_u + δ, and the objective in
    // δ is ½ δᵀHδ, what the constraints cost. Uncentred, the objective is the full one less
    // its value at w = 0 (x₀: the q̈ of zero torque and contact force), often 1e3× larger
    // than the full one, and Clarabel's relative gap test, made on it, stopped 1e-5 relative
    // short of the optimum on recorded instances (x off by 1e-4 on random ones).
    let w_u = -h.cholesky().ok_or(CondenseError::Singular)?.solve(&g);
    if !w_u.iter().all(|v| v.is_finite()) {
        return Err(CondenseError::NonFinite);
    }
    out.fill_p(|i, j| h[(i, j)])?;
    for i in 0..N_KEPT {
        out.set_q(i, 0.0)?;
    }
    for r in 0..full.m_ineq() {
        let a_a = SVector::<f64, N_DOF>::from_fn(|c, _| get(full.a_ineq(r, c)));
        let a_b = SVector::<f64, N_KEPT>::from_fn(|c, _| get(full.a_ineq(r, N_DOF + c)));
        let row = t.transpose() * a_a + a_b;
        let rhs = get(full.b_ineq(r)) - a_a.dot(&t0) - row.dot(&w_u);
        // The same row divided by its own size (see the full row's scaling in idclf).
        let scale = row.amax().max(rhs.abs()).max(1.0);
        if !(scale.is_finite() && row.iter().all(|v| v.is_finite())) {
            return Err(CondenseError::NonFinite);
        }
        for c in 0..N_KEPT {
            out.set_a_ineq(r, c, row[c] / scale)?;
        }
        out.set_b_ineq(r, rhs / scale)?;
    }
    for i in 0..N_KEPT {
        if let Some(lo) = full.lower(N_DOF + i) {
            out.set_lower(i, lo - w_u[i])?;
        }
        if let Some(hi) = full.upper(N_DOF + i) {
            out.set_upper(i, hi - w_u[i])?;
        }
    }
    Ok(Elimination { t, t0, w_u })
}

/// Rows of the condensed problem as the active-set solver takes them (C δ ≤ d): the CLF
/// row, the upper bounds of u (2), the lower bounds of u (2) and of ζ.
pub const N_ROWS: usize = 6;

/// Solves the condensed problem written in `p` (built from [`structure`]) with the dense
/// active-set solver. `Err` when its shape is not the ID-CLF-QP's or no KKT point was found
/// (the caller falls back to Clarabel).
pub fn solve_active_set(
    p: &QpProblem,
) -> Result<ActiveSetSolution<N_KEPT, N_ROWS>, ActiveSetError> {
    if p.n() != N_KEPT || p.m_eq() != 0 || p.m_ineq() != 1 {
        return Err(ActiveSetError::NoKktPoint);
    }
    let get = |v: Option<f64>| v.unwrap_or(0.0);
    let h = SMatrix::<f64, N_KEPT, N_KEPT>::from_fn(|i, j| get(p.p(i, j)));
    let g = SVector::<f64, N_KEPT>::from_fn(|i, _| get(p.q(i)));
    let mut c = SMatrix::<f64, N_ROWS, N_KEPT>::zeros();
    let mut d = SVector::<f64, N_ROWS>::zeros();
    for j in 0..N_KEPT {
        c[(0, j)] = get(p.a_ineq(0, j));
    }
    d[0] = get(p.b_ineq(0));
    let mut r = 1;
    for i in 0..N_KEPT {
        if let Some(hi) = p.upper(i) {
            if r >= N_ROWS {
                return Err(ActiveSetError::NoKktPoint);
            }
            c[(r, i)] = 1.0;
            d[r] = hi;
            r += 1;
        }
    }
    for i in 0..N_KEPT {
        if let Some(lo) = p.lower(i) {
            if r >= N_ROWS {
                return Err(ActiveSetError::NoKktPoint);
            }
            c[(r, i)] = -1.0;
            d[r] = -lo;
            r += 1;
        }
    }
    if r != N_ROWS {
        return Err(ActiveSetError::NoKktPoint);
    }
    active_set::solve(&h, &g, &c, &d)
}
