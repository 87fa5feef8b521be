//! Continuous algebraic Riccati equation (CARE), solved once at set-up:
//!
//! ```text
//! Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q = 0,   A − B R⁻¹ Bᵀ P Hurwitz.
//! ```
//!
//! # Method
//!
//! Matrix-sign-function method on the Hamiltonian (Roberts 1971 / Byers 1987, with
//! determinant scaling), polished by Newton–Kleinman steps (Kleinman 1968):
//!
//! 1. `H = [[A, −B R⁻¹ Bᵀ], [−Q, −Aᵀ]]`. Its stable invariant subspace is spanned by
//!    `[I; P]` exactly when (A, B) is stabilisable and (Q, A) detectable, i.e. when H has
//!    no eigenvalue on the imaginary axis.
//! 2. `W = sign(H)` by the scaled Newton iteration `Z ← (Z/c + c Z⁻¹)/2`,
//!    `c = |det Z|^(1/2n)`. It needs only inverses, converges quadratically, and fails
//!    (singular Z or no convergence) precisely in the non-stabilisable / non-detectable
//!    cases we must reject.
//! 3. `(W + I)[I; P] = 0` gives the over-determined `[W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁]`,
//!    solved in the least-squares sense (SVD).
//! 4. A few Newton–Kleinman steps — each a Lyapunov equation
//!    `A_kᵀ P + P A_k = −(Q + K_kᵀ R K_k)`, `A_k = A − B K_k`, `K_k = R⁻¹ Bᵀ P_k`,
//!    solved through its Kronecker form — take the residual to rounding level. Newton
//!    needs a stabilising start, which step 3 provides.
//!
//! Why not the alternatives: the Schur (Laub) method needs an *ordered* real Schur form,
//! which nalgebra does not provide; Newton–Kleinman alone needs a stabilising gain that a
//! general (A, B) does not come with. The sizes here are tiny (n ≤ ~8), so the dynamic
//! matrices and O(n⁶) Kronecker solves cost microseconds, once.

use nalgebra::{DMatrix, SMatrix};
use thiserror::Error;

/// Maximum number of sign-function iterations before giving up.
const SIGN_MAX_ITER: usize = 100;
/// Relative change of the sign iterate below which it is taken as converged.
const SIGN_TOL: f64 = 1e-13;
/// Maximum number of Newton–Kleinman polishing steps.
const NEWTON_MAX_STEPS: usize = 4;
/// Relative symmetry / definiteness tolerance on the inputs Q and R.
const INPUT_TOL: f64 = 1e-10;
/// A returned solution must have a relative residual below this.
const MAX_RELATIVE_RESIDUAL: f64 = 1e-8;

/// A solution of the CARE.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CareSolution<const N: usize> {
    /// The stabilising solution P (symmetric, positive semi-definite).
    pub p: SMatrix<f64, N, N>,
    /// ‖Aᵀ P + P A − P B R⁻¹ Bᵀ P + Q‖_F (absolute residual).
    pub residual: f64,
    /// Residual relative to ‖AᵀP‖_F + ‖PA‖_F + ‖PBR⁻¹BᵀP‖_F + ‖Q‖_F.
    pub relative_residual: f64,
    /// Largest real part of the closed-loop eigenvalues of A − B R⁻¹ Bᵀ P (< 0), 1/s.
    pub closed_loop_max_real: f64,
    /// Sign-function iterations used.
    pub sign_iterations: usize,
    /// Newton–Kleinman steps used.
    pub newton_steps: usize,
}

/// Why the CARE could not be solved.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum CareError {
    /// The problem has no state (N = 0) or no input (M = 0).
    #[error("CARE needs at least one state and one input (got N = {n}, M = {m})")]
    EmptyDimension {
        /// State dimension.
        n: usize,
        /// Input dimension.
        m: usize,
    },
    /// An input matrix holds NaN or infinity.
    #[error("CARE input matrix {matrix} holds a non-finite entry; all entries must be finite")]
    NonFinite {
        /// Which of A, B, Q, R.
        matrix: &'static str,
    },
    /// Q or R is not symmetric.
    #[error("CARE weight {matrix} is not symmetric (relative asymmetry {asymmetry:e})")]
    NotSymmetric {
        /// Q or R.
        matrix: &'static str,
        /// max |M − Mᵀ| / max |M|.
        asymmetry: f64,
    },
    /// Q has a negative eigenvalue.
    #[error("CARE state weight Q must be positive semi-definite (smallest eigenvalue {min_eig:e})")]
    QNotPositiveSemiDefinite {
        /// Smallest eigenvalue of Q.
        min_eig: f64,
    },
    /// R is not positive definite.
    #[error("CARE input weight R must be positive definite (Cholesky failed)")]
    RNotPositiveDefinite,
    /// The Hamiltonian has eigenvalues on (or numerically near) the imaginary axis.
    #[error(
        "CARE Hamiltonian has eigenvalues on or near the imaginary axis: (A, B) is not \
         stabilisable or (Q, A) is not detectable"
    )]
    NotStabilisable,
    /// A linear solve or decomposition failed numerically.
    #[error("CARE numerical failure: {stage}")]
    Numerical {
        /// Where it failed.
        stage: &'static str,
    },
    /// The result does not stabilise A − B R⁻¹ Bᵀ P.
    #[error("CARE solution does not stabilise the closed loop (max real part {max_real:e})")]
    ClosedLoopUnstable {
        /// Largest closed-loop real part.
        max_real: f64,
    },
    /// The result does not satisfy the equation accurately enough.
    #[error("CARE residual too large: relative {relative:e} (allowed {MAX_RELATIVE_RESIDUAL:e})")]
    ResidualTooLarge {
        /// Relative residual reached.
        relative: f64,
    },
}

/// Solves the CARE for the stabilising P. Set-up only (allocates).
pub fn solve_care<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SMatrix<f64, N, M>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Result<CareSolution<N>, CareError> {
    if N == 0 || M == 0 {
        return Err(CareError::EmptyDimension { n: N, m: M });
    }
    let a = DMatrix::from_column_slice(N, N, a.as_slice());
    let b = DMatrix::from_column_slice(N, M, b.as_slice());
    let q = DMatrix::from_column_slice(N, N, q.as_slice());
    let r = DMatrix::from_column_slice(M, M, r.as_slice());
    for (name, m) in [("A", &a), ("B", &b), ("Q", &q), ("R", &r)] {
        if m.iter().any(|x| !x.is_finite()) {
            return Err(CareError::NonFinite { matrix: name });
        }
    }
    let q = symmetric_checked(&q, "Q")?;
    let r = symmetric_checked(&r, "R")?;
    let q_min = nalgebra::SymmetricEigen::try_new(q.clone(), f64::EPSILON, 1000)
        .ok_or(CareError::Numerical {
            stage: "eigenvalues of Q",
        })?
        .eigenvalues
        .min();
    if q_min < -INPUT_TOL * q.amax().max(f64::MIN_POSITIVE) {
        return Err(CareError::QNotPositiveSemiDefinite { min_eig: q_min });
    }
    let r_chol = r
        .clone()
        .cholesky()
        .ok_or(CareError::RNotPositiveDefinite)?;
    // G = B R⁻¹ Bᵀ, symmetric positive semi-definite.
    let r_inv_bt = r_chol.solve(&b.transpose());
    let g = symmetrize(&(&b * &r_inv_bt));

    let (w, sign_iterations) = sign_of_hamiltonian(&a, &g, &q)?;
    let mut p = invariant_subspace_solution(&w)?;
    let mut res = residual(&a, &g, &q, &p);
    let mut newton_steps = 0;
    for _ in 0..NEWTON_MAX_STEPS {
        if res.relative < 1e-15 {
            break;
        }
        let Some(candidate) = newton_kleinman_step(&a, &g, &q, &p) else {
            break;
        };
        let cand_res = residual(&a, &g, &q, &candidate);
        if !(cand_res.relative < res.relative) {
            break; // rounding level reached: keep the better iterate
        }
        p = candidate;
        res = cand_res;
        newton_steps += 1;
    }

    let closed = &a - &g * &p;
    let max_real = nalgebra::Schur::try_new(closed, f64::EPSILON, 10_000)
        .ok_or(CareError::Numerical {
            stage: "closed-loop eigenvalues",
        })?
        .complex_eigenvalues()
        .iter()
        .map(|l| l.re)
        .fold(f64::NEG_INFINITY, f64::max);
    if !(max_real < 0.0) {
        return Err(CareError::ClosedLoopUnstable { max_real });
    }
    if !(res.relative <= MAX_RELATIVE_RESIDUAL) {
        return Err(CareError::ResidualTooLarge {
            relative: res.relative,
        });
    }
    Ok(CareSolution {
        p: SMatrix::from_column_slice(p.as_slice()),
        residual: res.absolute,
        relative_residual: res.relative,
        closed_loop_max_real: max_real,
        sign_iterations,
        newton_steps,
    })
}

fn symmetrize(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

fn symmetric_checked(m: &DMatrix<f64>, name: &'static str) -> Result<DMatrix<f64>, CareError> {
    let scale = m.amax().max(f64::MIN_POSITIVE);
    let asymmetry = (m - m.transpose()).amax() / scale;
    if asymmetry > INPUT_TOL {
        return Err(CareError::NotSymmetric {
            matrix: name,
            asymmetry,
        });
    }
    Ok(symmetrize(m))
}

/// sign(H) for H = [[A, −G], [−Q, −Aᵀ]] by the determinant-scaled Newton iteration.
fn sign_of_hamiltonian(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, usize), CareError> {
    let n = a.nrows();
    let mut z = DMatrix::zeros(2 * n, 2 * n);
    z.view_mut((0, 0), (n, n)).copy_from(a);
    z.view_mut((0, n), (n, n)).copy_from(&(-g));
    z.view_mut((n, 0), (n, n)).copy_from(&(-q));
    z.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));
    for k in 1..=SIGN_MAX_ITER {
        let lu = z.clone().lu();
        let det = lu.determinant();
        let inv = lu.try_inverse().ok_or(CareError::NotStabilisable)?;
        if !(det.is_finite() && det != 0.0) || inv.iter().any(|x| !x.is_finite()) {
            return Err(CareError::NotStabilisable);
        }
        let c = det.abs().powf(1.0 / (2 * n) as f64);
        let next = (&z / c + inv * c) * 0.5;
        let change = (&next - &z).norm() / next.norm();
        z = next;
        if change < SIGN_TOL {
            return Ok((z, k));
        }
    }
    Err(CareError::NotStabilisable)
}

/// P from `(W + I)[I; P] = 0`: `[W₁₂; W₂₂ + I] P = −[W₁₁ + I; W₂₁]` (least squares).
fn invariant_subspace_solution(w: &DMatrix<f64>) -> Result<DMatrix<f64>, CareError> {
    let n = w.nrows() / 2;
    let mut lhs = DMatrix::zeros(2 * n, n);
    let mut rhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + DMatrix::identity(n, n)));
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + DMatrix::identity(n, n))));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));
    let svd = lhs.svd(true, true);
    // Rank deficiency here means the stable subspace is not a graph [I; P].
    let smax = svd.singular_values.max();
    if !(svd.singular_values.min() > 1e-12 * smax) {
        return Err(CareError::NotStabilisable);
    }
    let p = svd.solve(&rhs, 0.0).map_err(|_| CareError::Numerical {
        stage: "least-squares solve for P",
    })?;
    Ok(symmetrize(&p))
}

/// One Newton–Kleinman step from `p`: solve `A_kᵀ X + X A_k = −(Q + P G P)`,
/// `A_k = A − G P` (note `K_kᵀ R K_k = P G P`).
fn newton_kleinman_step(
    a: &DMatrix<f64>,
    g: &DMatrix<f64>,
    q: &DMatrix<f64>,
    p: &DMatrix<f64>,
) -> Option<DMatrix<f64>> {
    let n = a.nrows();
    let ak = a - g * p;
    let rhs = -(q + p * g * p);
    // vec(A_kᵀ X + X A_k) = (I ⊗ A_kᵀ + A_kᵀ ⊗ I) vec(X), column-major vec.
    let akt = ak.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    let lyap = eye.kronecker(&akt) + akt.kronecker(&eye);
    let vec_rhs = DMatrix::from_column_slice(n * n, 1, rhs.as_slice());
    let x = lyap.lu().solve(&vec_rhs)?;
    let x = DMatrix::from_column_slice(n, n, x.as_slice());
    x.iter().all(|v| v.is_finite()).then(|| symmetrize(&x))
}

struct Residual {
    absolute: f64,
    relative: f64,
}

fn residual(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, p: &DMatrix<f64>) -> Residual {
    let atp = a.transpose() * p;
    let pa = p * a;
    let pgp = p * g * p;
    let absolute = (&atp + &pa - &pgp + q).norm();
    let scale = atp.norm() + pa.norm() + pgp.norm() + q.norm();
    Residual {
        absolute,
        relative: absolute / scale.max(f64::MIN_POSITIVE),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix1, Matrix2, Matrix4, SMatrix};

    /// Scalar double integrator ẍ = u, A = [[0, 1], [0, 0]], B = [0; 1],
    /// Q = diag(q1, q2), R = r, P = [[p1, p2], [p2, p3]]. The CARE entries read
    ///   (1,1): q1 − p2²/r = 0           ⇒ p2 = √(q1 r)          (p2 > 0 for stability)
    ///   (1,2): p1 − p2 p3 / r = 0       ⇒ p1 = p2 p3 / r
    ///   (2,2): 2 p2 + q2 − p3²/r = 0    ⇒ p3 = √(r (q2 + 2 p2))
    /// For q1 = q2 = r = 1: P = [[√3, 1], [1, √3]].
    fn double_integrator_closed_form(q1: f64, q2: f64, r: f64) -> Matrix2<f64> {
        let p2 = (q1 * r).sqrt();
        let p3 = (r * (q2 + 2.0 * p2)).sqrt();
        let p1 = p2 * p3 / r;
        Matrix2::new(p1, p2, p2, p3)
    }

    #[test]
    fn double_integrator_unit_weights_is_sqrt3() {
        let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
        let b = SMatrix::<f64, 2, 1>::new(0.0, 1.0);
        let s = solve_care(&a, &b, &Matrix2::identity(), &Matrix1::new(1.0)).unwrap();
        let three = 3.0_f64.sqrt();
        assert_relative_eq!(s.p, Matrix2::new(three, 1.0, 1.0, three), epsilon = 1e-12);
        assert!(s.relative_residual < 1e-14);
    }

    #[test]
    fn double_integrator_matches_closed_form_over_weights() {
        let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
        let b = SMatrix::<f64, 2, 1>::new(0.0, 1.0);
        for &(q1, q2, r) in &[
            (1.0, 1.0, 1.0),
            (100.0, 1.0, 0.1),
            (0.01, 3.0, 2.0),
            (1e3, 0.0, 1.0),
        ] {
            let q = Matrix2::new(q1, 0.0, 0.0, q2);
            let s = solve_care(&a, &b, &q, &Matrix1::new(r)).unwrap();
            let expect = double_integrator_closed_form(q1, q2, r);
            assert_relative_eq!(s.p, expect, max_relative = 1e-10);
        }
    }

    #[test]
    fn two_output_double_integrator_decouples_per_output() {
        // η = (y1, y2, ẏ1, ẏ2): output i sees weights (Q[i][i], Q[i+2][i+2]).
        let mut a = Matrix4::zeros();
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        let b = SMatrix::<f64, 4, 2>::new(0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 1.0);
        let q = Matrix4::from_diagonal(&nalgebra::Vector4::new(4.0, 9.0, 1.0, 2.0));
        let s = solve_care(&a, &b, &q, &Matrix2::identity()).unwrap();
        for (i, (q1, q2)) in [(4.0, 1.0), (9.0, 2.0)].into_iter().enumerate() {
            let e = double_integrator_closed_form(q1, q2, 1.0);
            assert_relative_eq!(s.p[(i, i)], e[(0, 0)], max_relative = 1e-11);
            assert_relative_eq!(s.p[(i, i + 2)], e[(0, 1)], max_relative = 1e-11);
            assert_relative_eq!(s.p[(i + 2, i + 2)], e[(1, 1)], max_relative = 1e-11);
        }
        assert_relative_eq!(s.p[(0, 1)], 0.0, epsilon = 1e-11);
        assert_relative_eq!(s.p[(0, 3)], 0.0, epsilon = 1e-11);
    }

    #[test]
    fn uncontrollable_unstable_mode_is_rejected() {
        // ẋ1 = x1 (unstable, no input), ẋ2 = u: not stabilisable.
        let a = Matrix2::new(1.0, 0.0, 0.0, 0.0);
        let b = SMatrix::<f64, 2, 1>::new(0.0, 1.0);
        let err = solve_care(&a, &b, &Matrix2::identity(), &Matrix1::new(1.0)).unwrap_err();
        assert_eq!(err, CareError::NotStabilisable);
    }

    #[test]
    fn undetectable_marginal_mode_is_rejected() {
        // Double integrator with Q = 0: the Hamiltonian has eigenvalues at 0.
        let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
        let b = SMatrix::<f64, 2, 1>::new(0.0, 1.0);
        let err = solve_care(&a, &b, &Matrix2::zeros(), &Matrix1::new(1.0)).unwrap_err();
        assert_eq!(err, CareError::NotStabilisable);
    }

    #[test]
    fn bad_inputs_are_named() {
        let a = Matrix2::new(0.0, 1.0, 0.0, 0.0);
        let b = SMatrix::<f64, 2, 1>::new(0.0, 1.0);
        let q = Matrix2::identity();
        let r = Matrix1::new(1.0);
        let mut bad_a = a;
        bad_a[(1, 0)] = f64::NAN;
        assert_eq!(
            solve_care(&bad_a, &b, &q, &r).unwrap_err(),
            CareError::NonFinite { matrix: "A" }
        );
        assert_eq!(
            solve_care(&a, &b, &q, &Matrix1::new(-1.0)).unwrap_err(),
            CareError::RNotPositiveDefinite
        );
        assert!(matches!(
            solve_care(&a, &b, &Matrix2::new(1.0, 0.5, 0.0, 1.0), &r).unwrap_err(),
            CareError::NotSymmetric { matrix: "Q", .. }
        ));
        assert!(matches!(
            solve_care(&a, &b, &Matrix2::new(1.0, 0.0, 0.0, -1.0), &r).unwrap_err(),
            CareError::QNotPositiveSemiDefinite { .. }
        ));
    }
}
