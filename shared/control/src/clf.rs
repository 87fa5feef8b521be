//! Rapidly exponentially stabilising control Lyapunov function (RES-CLF) of the output
//! dynamics (Ames, Galloway, Sreenath, Grizzle, IEEE TAC 59(4), 2014).
//!
//! Outputs y ∈ ℝⁿʸ with η = (y, ẏ) ∈ ℝ²ⁿʸ obey the double integrators
//! `η̇ = F η + G μ`, `F = [[0, I], [0, 0]]`, `G = [[0], [I]]`, μ the ÿ-level input.
//! P solves the CARE `Fᵀ P + P F − P G Gᵀ P + Q = 0` (R = I) and, with
//! `I_ε = diag(I/ε, I)`,
//!
//! ```text
//! P_ε = I_ε P I_ε,   V_ε = ηᵀ P_ε η,
//! L_F V_ε = ηᵀ (Fᵀ P_ε + P_ε F) η,   L_G V_ε = 2 ηᵀ P_ε G   (a 1 × n_y row),
//! RES-CLF condition:  L_F V_ε + L_G V_ε μ ≤ −c V_ε.
//! ```
//!
//! # The rate c and where the ε comes from
//!
//! `I_ε F = F / ε` and `F I_ε = F`, `I_ε G = G`, so `P_ε F = I_ε P F I_ε / ε`, hence
//!
//! ```text
//! Fᵀ P_ε + P_ε F − (1/ε) P_ε G Gᵀ P_ε = −(1/ε) I_ε Q I_ε.
//! ```
//!
//! With μ = −(1/2ε) Gᵀ P_ε η this gives `V̇_ε = −(1/ε) (I_ε η)ᵀ Q (I_ε η)`, and since
//! `V_ε = (I_ε η)ᵀ P (I_ε η) ≤ λ_max(P) ‖I_ε η‖²`:
//! `V̇_ε ≤ −(1/ε) (λ_min(Q)/λ_max(P)) V_ε` — the bound of Ames 2014 (γ = λ_min(Q)/λ_max(P),
//! rate γ/ε, growing as ε → 0: that is the "rapid" part).
//!
//! This is also eq. 7.5 of the study stance follows, and the default. The stance brief once
//! asked for `c = λ_min(Q) / (ε λ_max(P_ε))`. For ε ≤ 1, `λ_max(P_ε) ≥ λ_max(P)` (I_ε ⪰ I),
//! so this c is smaller: a weaker condition, always satisfiable by the same μ, but
//! λ_max(P_ε) grows like 1/ε², so the guaranteed rate scales like ε and no longer grows as
//! ε → 0 (at ε = 0.2 it is 16× weaker). Both are offered by [`RateBound`]; the choice is
//! made in exactly one place, [`RateBound::default`].

use nalgebra::{DMatrix, RowSVector, SMatrix, SVector};
use thiserror::Error;

use crate::care::{CareError, CareSolution, solve_care};

/// Which decay rate the RES-CLF condition demands (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RateBound {
    /// `c = λ_min(Q) / (ε λ_max(P_ε))` — a weaker bound, 16× at ε = 0.2 (kept as an option:
    /// it is what the project used before 2026-12-17).
    LambdaMaxPEps,
    /// `c = λ_min(Q) / (ε λ_max(P))` — eq. 7.5 of the study, Ames et al. 2014 and
    /// `shared/DESIGN.md`.
    LambdaMaxP,
}

impl Default for RateBound {
    /// The single place where the project's rate form is chosen: the study's.
    fn default() -> Self {
        RateBound::LambdaMaxP
    }
}

/// Why a RES-CLF could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ResClfError {
    /// ε must lie in (0, 1].
    #[error("RES-CLF ε must be finite and in (0, 1] (got {0})")]
    BadEpsilon(f64),
    /// The CARE of the output dynamics failed.
    #[error("RES-CLF: CARE of the output dynamics failed: {0}")]
    Care(#[from] CareError),
    /// Q must be positive definite for an exponential rate (λ_min(Q) > 0).
    #[error("RES-CLF weight Q must be positive definite (λ_min(Q) = {0:e})")]
    QNotPositiveDefinite(f64),
    /// P must be positive definite for V to be a Lyapunov function.
    #[error("RES-CLF: CARE solution P is not positive definite (λ_min(P) = {0:e})")]
    PNotPositiveDefinite(f64),
    /// An eigen-decomposition failed.
    #[error("RES-CLF: eigenvalue computation failed for {0}")]
    Eigen(&'static str),
}

/// Per-cycle RES-CLF errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClfError {
    /// y, ẏ or μ held NaN or infinity.
    NonFiniteInput,
    /// A finite input overflowed to a non-finite result.
    NonFiniteOutput,
    /// A parameter passed per cycle (e.g. ε̄) is not finite and positive.
    BadParameter,
    /// The condition cannot be met: L_G V_ε = 0 while L_F V_ε exceeds the bound.
    Infeasible,
}

/// The RES-CLF of `NY` outputs, state dimension `NX = 2 NY` (checked at compile time).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResClf<const NY: usize, const NX: usize> {
    care: CareSolution<NX>,
    p_eps: SMatrix<f64, NX, NX>,
    /// Fᵀ P_ε + P_ε F.
    lf_form: SMatrix<f64, NX, NX>,
    /// 2 P_ε G, so that L_G V_ε = ηᵀ (2 P_ε G).
    lg_form: SMatrix<f64, NX, NY>,
    epsilon: f64,
    lambda_min_q: f64,
    lambda_max_p: f64,
    lambda_max_p_eps: f64,
    rate_bound: RateBound,
    rate: f64,
}

/// RES-CLF quantities at one state η.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClfEval<const NY: usize> {
    /// V_ε(η).
    pub v: f64,
    /// L_F V_ε(η).
    pub lf_v: f64,
    /// L_G V_ε(η), a row.
    pub lg_v: RowSVector<f64, NY>,
    /// Right-hand side −c V_ε of the RES-CLF condition.
    pub bound: f64,
}

impl<const NY: usize, const NX: usize> ResClf<NY, NX> {
    /// Builds the RES-CLF from the CARE weight `q` (NX × NX, symmetric positive definite),
    /// ε ∈ (0, 1] and the rate form. Set-up only (allocates).
    pub fn new(
        q: &SMatrix<f64, NX, NX>,
        epsilon: f64,
        rate_bound: RateBound,
    ) -> Result<Self, ResClfError> {
        const { assert!(NX == 2 * NY && NY > 0, "ResClf needs NX = 2 NY > 0") };
        if !(epsilon.is_finite() && epsilon > 0.0 && epsilon <= 1.0) {
            return Err(ResClfError::BadEpsilon(epsilon));
        }
        let (f, g) = output_dynamics::<NY, NX>();
        let care = solve_care(&f, &g, q, &SMatrix::<f64, NY, NY>::identity())?;
        let mut i_eps = SMatrix::<f64, NX, NX>::identity();
        for k in 0..NY {
            i_eps[(k, k)] = 1.0 / epsilon;
        }
        let p_eps = i_eps * care.p * i_eps;
        let lambda_min_q = sym_eigen_extreme(q, "Q")?.0;
        if !(lambda_min_q > 0.0) {
            return Err(ResClfError::QNotPositiveDefinite(lambda_min_q));
        }
        let (lambda_min_p, lambda_max_p) = sym_eigen_extreme(&care.p, "P")?;
        if !(lambda_min_p > 0.0) {
            return Err(ResClfError::PNotPositiveDefinite(lambda_min_p));
        }
        let lambda_max_p_eps = sym_eigen_extreme(&p_eps, "P_ε")?.1;
        let rate = match rate_bound {
            RateBound::LambdaMaxPEps => lambda_min_q / (epsilon * lambda_max_p_eps),
            RateBound::LambdaMaxP => lambda_min_q / (epsilon * lambda_max_p),
        };
        Ok(Self {
            care,
            p_eps,
            lf_form: f.transpose() * p_eps + p_eps * f,
            lg_form: p_eps * g * 2.0,
            epsilon,
            lambda_min_q,
            lambda_max_p,
            lambda_max_p_eps,
            rate_bound,
            rate,
        })
    }

    /// V_ε, L_F V_ε, L_G V_ε and the bound at η = (y, ẏ). Allocation-free, no panic.
    pub fn evaluate(
        &self,
        y: &SVector<f64, NY>,
        ydot: &SVector<f64, NY>,
    ) -> Result<ClfEval<NY>, ClfError> {
        if !(all_finite(y.as_slice()) && all_finite(ydot.as_slice())) {
            return Err(ClfError::NonFiniteInput);
        }
        let mut eta = SVector::<f64, NX>::zeros();
        eta.fixed_rows_mut::<NY>(0).copy_from(y);
        eta.fixed_rows_mut::<NY>(NY).copy_from(ydot);
        let v = eta.dot(&(self.p_eps * eta));
        let lf_v = eta.dot(&(self.lf_form * eta));
        let lg_v = eta.transpose() * self.lg_form;
        let bound = -self.rate * v;
        if !(v.is_finite() && lf_v.is_finite() && bound.is_finite() && all_finite(lg_v.as_slice()))
        {
            return Err(ClfError::NonFiniteOutput);
        }
        Ok(ClfEval {
            v,
            lf_v,
            lg_v,
            bound,
        })
    }

    /// The CARE solution P (of the unscaled output dynamics).
    pub fn p(&self) -> &SMatrix<f64, NX, NX> {
        &self.care.p
    }
    /// The CARE solve report (residual, closed-loop eigenvalue margin).
    pub fn care(&self) -> &CareSolution<NX> {
        &self.care
    }
    /// P_ε = I_ε P I_ε.
    pub fn p_eps(&self) -> &SMatrix<f64, NX, NX> {
        &self.p_eps
    }
    /// ε.
    pub fn epsilon(&self) -> f64 {
        self.epsilon
    }
    /// λ_min(Q).
    pub fn lambda_min_q(&self) -> f64 {
        self.lambda_min_q
    }
    /// λ_max(P).
    pub fn lambda_max_p(&self) -> f64 {
        self.lambda_max_p
    }
    /// λ_max(P_ε).
    pub fn lambda_max_p_eps(&self) -> f64 {
        self.lambda_max_p_eps
    }
    /// γ = λ_min(Q)/λ_max(P) of Ames 2014 (independent of the rate form chosen).
    pub fn gamma(&self) -> f64 {
        self.lambda_min_q / self.lambda_max_p
    }
    /// The rate form in use.
    pub fn rate_bound(&self) -> RateBound {
        self.rate_bound
    }
    /// The decay rate c of the condition V̇ ≤ −c V, 1/s.
    pub fn rate(&self) -> f64 {
        self.rate
    }
}

impl<const NY: usize> ClfEval<NY> {
    /// V̇_ε = L_F V_ε + L_G V_ε μ along η̇ = F η + G μ.
    pub fn vdot(&self, mu: &SVector<f64, NY>) -> Result<f64, ClfError> {
        if !all_finite(mu.as_slice()) {
            return Err(ClfError::NonFiniteInput);
        }
        let vdot = self.lf_v + (self.lg_v * mu)[0];
        vdot.is_finite()
            .then_some(vdot)
            .ok_or(ClfError::NonFiniteOutput)
    }

    /// Slack of the condition, `bound − V̇_ε(μ)`: ≥ 0 when μ satisfies it.
    pub fn slack(&self, mu: &SVector<f64, NY>) -> Result<f64, ClfError> {
        Ok(self.bound - self.vdot(mu)?)
    }

    /// Min-norm controller (Freeman & Kokotović): the smallest μ with
    /// `L_F V + L_G V μ ≤ bound − margin`, in closed form
    /// `ψ = L_F V − bound + margin`; `μ = 0` if ψ ≤ 0, else `μ = −ψ L_G Vᵀ / ‖L_G V‖²`
    /// (the condition then holds with equality). `margin ≥ 0` tightens the condition, e.g.
    /// by the ESS term of [`ess_term`]; pass 0 for the plain RES-CLF.
    pub fn min_norm_mu(&self, margin: f64) -> Result<SVector<f64, NY>, ClfError> {
        if !(margin.is_finite() && margin >= 0.0) {
            return Err(ClfError::BadParameter);
        }
        let psi = self.lf_v - self.bound + margin;
        if psi <= 0.0 {
            return Ok(SVector::zeros());
        }
        let norm_sq = self.lg_v.norm_squared();
        if !(norm_sq > 0.0) {
            return Err(ClfError::Infeasible);
        }
        let mu = self.lg_v.transpose() * (-psi / norm_sq);
        all_finite(mu.as_slice())
            .then_some(mu)
            .ok_or(ClfError::NonFiniteOutput)
    }
}

/// The estimate-to-state-stability (ESS) term `(1/ε̄) ‖L_G V_ε M‖²`, with M = J_y κ the map
/// from the force-estimate error d to the output dynamics (`η̇ = F η + G (μ + M d)`).
///
/// This is the input-to-state-stabilising CLF construction (Kolathaya, Reher, Hereid &
/// Ames, ACC 2018) with the disturbance taken to be the force-estimate error, which is
/// what the estimate-to-state-stable variant of the ID-CLF-QP adds. Demanding `L_F V + L_G V μ ≤ −c V − (1/ε̄)‖L_G V M‖²` gives, for any d, by Young's
/// inequality `ab − a²/ε̄ ≤ (ε̄/4) b²`,
/// `V̇ = L_F V + L_G V μ + L_G V M d ≤ −c V + (ε̄/4) ‖d‖²`:
/// V decays to a ball whose size is set by ε̄ and the estimate error.
pub fn ess_term<const NY: usize, const K: usize>(
    lg_v: &RowSVector<f64, NY>,
    m: &SMatrix<f64, NY, K>,
    eps_bar: f64,
) -> Result<f64, ClfError> {
    if !(eps_bar.is_finite() && eps_bar > 0.0) {
        return Err(ClfError::BadParameter);
    }
    if !(all_finite(lg_v.as_slice()) && all_finite(m.as_slice())) {
        return Err(ClfError::NonFiniteInput);
    }
    let term = (lg_v * m).norm_squared() / eps_bar;
    term.is_finite()
        .then_some(term)
        .ok_or(ClfError::NonFiniteOutput)
}

/// `F = [[0, I], [0, 0]]` and `G = [[0], [I]]` of the output double integrators.
pub fn output_dynamics<const NY: usize, const NX: usize>()
-> (SMatrix<f64, NX, NX>, SMatrix<f64, NX, NY>) {
    let mut f = SMatrix::<f64, NX, NX>::zeros();
    let mut g = SMatrix::<f64, NX, NY>::zeros();
    for k in 0..NY.min(NX.saturating_sub(NY)) {
        f[(k, NY + k)] = 1.0;
        g[(NY + k, k)] = 1.0;
    }
    (f, g)
}

fn all_finite(x: &[f64]) -> bool {
    x.iter().all(|v| v.is_finite())
}

fn sym_eigen_extreme<const N: usize>(
    m: &SMatrix<f64, N, N>,
    name: &'static str,
) -> Result<(f64, f64), ResClfError> {
    let d = DMatrix::from_column_slice(N, N, m.as_slice());
    let e = nalgebra::SymmetricEigen::try_new(d, f64::EPSILON, 10_000)
        .ok_or(ResClfError::Eigen(name))?;
    Ok((e.eigenvalues.min(), e.eigenvalues.max()))
}
