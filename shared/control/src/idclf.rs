//! The inverse-dynamics CLF-QP (ID-CLF-QP) of the prosthesis in stance.
//!
//! Decision variables Υ = (q̈ ∈ ℝ⁵, u ∈ ℝ², λ ∈ ℝ³, ζ ∈ ℝ), in that order. With the outputs
//! of [`crate::outputs`] (ÿ = J_y q̈ + J̇_y q̇) and the flat-foot contact J_c (heel point x, z
//! and the foot angle, J_c q̈ + J̇_c q̇ = 0 when the foot stays put):
//!
//! ```text
//! min   w_y ‖J_y q̈ + J̇_y q̇ − ν_pd‖² + w_c ‖J_c q̈ + J̇_c q̇‖²           (outputs; soft holonomic constraints)
//!       + σ_q̈ ‖q̈‖² + σ_u ‖u‖² + σ_λ ‖λ‖² + σ_ζ ζ² + ρ ζ            (σ W(Υ) + ρ ζ)
//! s.t.  D q̈ − B u − J_cᵀ λ = F − H                                  (dynamics, F the force term or 0)
//!       L_G V_ε J_y q̈ − ζ ≤ −c V_ε − L_F V_ε − L_G V_ε J̇_y q̇ − e     (RES-CLF, relaxed by ζ)
//!       −u_max ≤ u ≤ u_max,  ζ ≥ 0
//! ```
//!
//! with ν_pd = −K_p y − K_d ẏ, and e = (1/ε̄)‖L_G V_ε J_y κ‖² for the estimate-to-state-stable
//! variant (0 otherwise), κ the map from a force error d to q̈ under the contact:
//! κ = D⁻¹ − D⁻¹J_cᵀ(J_c D⁻¹ J_cᵀ)⁻¹J_c D⁻¹ (the force along the constrained directions is
//! taken by λ and cannot move the outputs). The QP is built once (Clarabel) and updated in
//! place; a solve that is not (almost) solved is an error the caller answers with its
//! fallback.

use nalgebra::{SMatrix, SVector};
use stance_model::ModelTerms;
use stance_qp::{
    DensePattern, DenseQp, QpDataError, QpProblem, QpResult, QpSetupError, QpSolveError, QpStatus,
    QpStructure, QpStructureError,
};
use thiserror::Error;

use crate::clf::{ClfError, ResClf, ResClfError, ess_term};
use crate::condensed;
pub use crate::contact::{FootContact, ROLL_ANGLE, contact_rows};
use crate::contact::{constrained_inverse, contact_free_part};
pub use crate::idclf_config::{IdClfQpConfig, QpFormulation, QpMethod, StanceOutputs};
use crate::outputs::OutputState;
use crate::{N_DOF, N_OUT};

/// Contact constraint rows (heel x, heel z, foot angle).
pub const N_CONTACT: usize = 3;
/// Decision variables.
pub const N_VARS: usize = N_DOF + N_OUT + N_CONTACT + 1;
const U0: usize = N_DOF;
const L0: usize = N_DOF + N_OUT;
const ZETA: usize = N_VARS - 1;

/// Why the ID-CLF-QP could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum IdClfSetupError {
    /// A weight, gain or limit outside what [`crate::limits`] allows (names the field).
    #[error("ID-CLF-QP: controller.{0}")]
    Limit(#[from] crate::limits::LimitError),
    /// The RES-CLF could not be built.
    #[error("ID-CLF-QP: {0}")]
    Clf(#[from] ResClfError),
    /// The QP structure was rejected (a bug here).
    #[error("ID-CLF-QP structure: {0}")]
    Structure(#[from] QpStructureError),
    /// Clarabel could not be set up.
    #[error("ID-CLF-QP solver: {0}")]
    Solver(#[from] QpSetupError),
    /// The representative state used for set-up did not give a solvable QP.
    #[error("ID-CLF-QP: the set-up state gave no usable data: {0:?}")]
    SetupState(IdClfError),
}

/// Why one cycle's QP gave no usable solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IdClfError {
    /// Model terms, outputs or the force hold NaN or infinity.
    NonFiniteInput,
    /// The CLF quantities could not be evaluated.
    Clf(ClfError),
    /// D or J_c D⁻¹ J_cᵀ is not positive definite (ESS term only).
    Singular,
    /// Writing the data failed (a bug here: structure mismatch).
    Data,
    /// The solver refused the data.
    Solve(QpSolveError),
    /// The solver ran but did not solve; the result says how.
    NotSolved(QpResult),
}

impl From<QpDataError> for IdClfError {
    fn from(_: QpDataError) -> Self {
        IdClfError::Data
    }
}

/// The solution of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdClfSolution {
    /// q̈ (m/s², m/s², rad/s², rad/s², rad/s²).
    pub qdd: SVector<f64, N_DOF>,
    /// Joint torques u, knee and ankle (N·m).
    pub torque: [f64; N_OUT],
    /// Contact wrench λ (heel Fx N, Fz N, foot moment N·m).
    pub lambda: SVector<f64, N_CONTACT>,
    /// J_cᵀ λ per model DoF.
    pub constraint_force: SVector<f64, N_DOF>,
    /// The external force of the solution, J_cᵀλ + F = D q̈ + H − B u (F as the QP used
    /// it: its part in range(J_cᵀ) is carried by λ, so only the sum means anything): the
    /// study's Fig. 7.3b quantity.
    pub external_force: SVector<f64, N_DOF>,
    /// CLF relaxation ζ ≥ 0 (1/s).
    pub zeta: f64,
    /// V_ε.
    pub v: f64,
    /// V̇_ε at the solution (1/s).
    pub v_dot: f64,
    /// −c V_ε (1/s).
    pub bound: f64,
    /// The ESS margin e subtracted from the bound (0 without ESS).
    pub ess_margin: f64,
    /// Solver report.
    pub qp: QpResult,
}

/// One cycle's data: model terms at (q, q̇), outputs, and the force term (joint space).
#[derive(Debug, Clone, Copy)]
pub struct IdClfInput<'a> {
    /// D, H and the heel frame Jacobian at (q, q̇).
    pub terms: &'a ModelTerms<N_DOF>,
    /// Outputs and their derivatives.
    pub outputs: &'a OutputState,
    /// F in D q̈ + H = B u + J_cᵀλ + F, or `None` for no force term.
    pub force: Option<&'a SVector<f64, N_DOF>>,
    /// The ankle torque (N·m) when the ankle is not an output ([`StanceOutputs::Knee`]): the
    /// ankle PD's, a known input of the dynamics (0 when `None`).
    pub ankle_torque: Option<f64>,
}

/// The ID-CLF-QP, built once.
pub struct IdClfQp {
    config: IdClfQpConfig,
    clf: ResClf<N_OUT, { 2 * N_OUT }>,
    /// The solver, on the full or the condensed problem.
    qp: DenseQp,
    /// Condensed: the full problem's data, written each cycle and condensed into `qp`.
    full: Option<QpProblem>,
    /// The last solution in the full layout (q̈, u, λ, ζ).
    x: [f64; N_VARS],
    /// Cycles the active-set solver found no KKT point and Clarabel solved instead.
    active_set_fallbacks: u64,
}

/// The fixed sparsity of the QP.
fn structure() -> QpStructure {
    let p = DensePattern::from_fn(N_VARS, N_VARS, |i, j| (i < N_DOF && j < N_DOF) || i == j);
    // Dynamics rows: D (dense), −B (joint rows), −J_cᵀ (dense).
    let a_eq = DensePattern::from_fn(N_DOF, N_VARS, |r, c| {
        c < N_DOF
            || ((U0..L0).contains(&c) && r == N_DOF - N_OUT + (c - U0))
            || (L0..ZETA).contains(&c)
    });
    let a_ineq = DensePattern::from_fn(1, N_VARS, |_, c| c < N_DOF || c == ZETA);
    let mut lower = vec![false; N_VARS];
    let mut upper = vec![false; N_VARS];
    for i in U0..L0 {
        lower[i] = true;
        upper[i] = true;
    }
    lower[ZETA] = true;
    QpStructure {
        n: N_VARS,
        p,
        a_eq,
        a_ineq,
        lower_bounded: lower,
        upper_bounded: upper,
    }
}

impl IdClfQp {
    /// Builds the QP and its solver. `representative` is a state like the ones to come (e.g.
    /// mid-stance): Clarabel scales the problem once from the data written before set-up.
    pub fn new(
        config: IdClfQpConfig,
        representative: IdClfInput<'_>,
    ) -> Result<Self, IdClfSetupError> {
        config.validate()?;
        let q = SMatrix::<f64, 4, 4>::from_diagonal(&SVector::from(config.clf_q));
        let clf = ResClf::new(&q, config.epsilon, config.rate_bound)?;
        let mut problem = QpProblem::new(&structure())?;
        for (j, lim) in config.torque_limit.iter().enumerate() {
            problem
                .set_upper(U0 + j, *lim)
                .and_then(|_| problem.set_lower(U0 + j, -*lim))
                .map_err(|_| IdClfSetupError::SetupState(IdClfError::Data))?;
        }
        problem
            .set_lower(ZETA, 0.0)
            .map_err(|_| IdClfSetupError::SetupState(IdClfError::Data))?;
        write_data(&config, &clf, &mut problem, &representative)
            .map_err(IdClfSetupError::SetupState)?;
        let (qp, full) = match config.formulation {
            QpFormulation::Full => (DenseQp::new(problem, config.settings)?, None),
            QpFormulation::Condensed => {
                let mut small = QpProblem::new(&condensed::structure(&structure()))?;
                condensed::condense(&problem, &mut small)
                    .map_err(|_| IdClfSetupError::SetupState(IdClfError::Singular))?;
                (DenseQp::new(small, config.settings)?, Some(problem))
            }
        };
        Ok(Self {
            config,
            clf,
            qp,
            full,
            x: [0.0; N_VARS],
            active_set_fallbacks: 0,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &IdClfQpConfig {
        &self.config
    }

    /// The RES-CLF.
    pub fn clf(&self) -> &ResClf<N_OUT, { 2 * N_OUT }> {
        &self.clf
    }

    /// Cycles where the active-set solver found no KKT point and Clarabel solved instead.
    pub fn active_set_fallbacks(&self) -> u64 {
        self.active_set_fallbacks
    }

    /// The full QP's data as last written (for recording instances and tests), whichever
    /// formulation the solver sees.
    pub fn problem(&self) -> &QpProblem {
        self.full.as_ref().unwrap_or_else(|| self.qp.problem())
    }

    /// The last solution x = (q̈, u, λ, ζ) in the full layout (condensed: q̈ recovered from
    /// the dynamics; with knee-only outputs the ankle's u is a free variable the dynamics do
    /// not see, ≈ 0; the torque applied is [`IdClfSolution::torque`]).
    pub fn raw_solution(&self) -> &[f64] {
        &self.x
    }

    /// Writes this cycle's data, solves, and returns the solution. `qp.iterations` counts
    /// the active sets tried when the active-set solver solved (`solve_time_s` is then 0:
    /// it has no clock). Allocation-free apart from what Clarabel does inside a solve (measured: see `shared/qp/tests/it/no_alloc.rs`).
    pub fn solve(&mut self, input: IdClfInput<'_>) -> Result<IdClfSolution, IdClfError> {
        let (w, elimination) = match self.full.as_mut() {
            None => (
                write_data(&self.config, &self.clf, self.qp.problem_mut(), &input)?,
                None,
            ),
            Some(full) => {
                let w = write_data(&self.config, &self.clf, full, &input)?;
                let e = condensed::condense(full, self.qp.problem_mut())
                    .map_err(|_| IdClfError::Singular)?;
                (w, Some(e))
            }
        };
        // The condensed problem by the active-set solver when it finds the KKT point;
        // Clarabel otherwise (and for the full formulation).
        let exact = match (&elimination, self.config.method) {
            (Some(e), QpMethod::ActiveSet) => {
                match condensed::solve_active_set(self.qp.problem()) {
                    Ok(s) => e.full_solution(s.x.as_slice()).map(|x| (x, s)),
                    Err(_) => None,
                }
            }
            _ => None,
        };
        let qp = match exact {
            Some((x, s)) => {
                self.x = x;
                QpResult {
                    status: QpStatus::Solved,
                    iterations: s.sets_tried,
                    solve_time_s: 0.0,
                    objective: s.objective,
                }
            }
            None => {
                if elimination.is_some() && self.config.method == QpMethod::ActiveSet {
                    self.active_set_fallbacks += 1;
                }
                let qp = self.qp.solve().map_err(IdClfError::Solve)?;
                if !qp.status.is_usable() {
                    return Err(IdClfError::NotSolved(qp));
                }
                let not_finite = IdClfError::NotSolved(QpResult {
                    status: QpStatus::NumericalError,
                    ..qp
                });
                let solved = self.qp.solution();
                match elimination {
                    None if solved.len() == N_VARS => self.x.copy_from_slice(solved),
                    Some(e) => self.x = e.full_solution(solved).ok_or(not_finite)?,
                    None => return Err(not_finite),
                }
                qp
            }
        };
        let not_finite = IdClfError::NotSolved(QpResult {
            status: QpStatus::NumericalError,
            ..qp
        });
        let x = &self.x;
        if !x.iter().all(|v| v.is_finite()) {
            return Err(not_finite);
        }
        let qdd = SVector::<f64, N_DOF>::from_fn(|i, _| x[i]);
        let lambda = SVector::<f64, N_CONTACT>::from_fn(|i, _| x[L0 + i]);
        let (jc, _) = contact_rows(input.terms);
        let mu = input.outputs.jacobian * qdd + input.outputs.jdot_qdot;
        let v_dot = w.lf_v + (w.lg_v * mu)[0];
        let ankle = match self.config.outputs {
            StanceOutputs::Knee => w.ankle_torque,
            StanceOutputs::KneeAnkle => x[U0 + 1],
        };
        let t = input.terms;
        let mut external = t.mass_matrix * qdd + t.nonlinear_effects;
        external[N_DOF - 2] -= x[U0];
        external[N_DOF - 1] -= ankle;
        Ok(IdClfSolution {
            qdd,
            external_force: external,
            torque: [x[U0], ankle],
            lambda,
            constraint_force: jc.transpose() * lambda,
            zeta: x[ZETA].max(0.0),
            v: w.v,
            v_dot,
            bound: w.bound,
            ess_margin: w.ess,
            qp,
        })
    }
}

/// CLF quantities of one cycle, kept for the report.
struct Written {
    /// The ankle torque given to the dynamics (knee-only outputs), N·m.
    ankle_torque: f64,
    v: f64,
    lf_v: f64,
    lg_v: nalgebra::RowSVector<f64, N_OUT>,
    bound: f64,
    ess: f64,
}

fn finite(s: &[f64]) -> bool {
    s.iter().all(|v| v.is_finite())
}

/// Writes P, q, A, b of one cycle.
fn write_data(
    cfg: &IdClfQpConfig,
    clf: &ResClf<N_OUT, { 2 * N_OUT }>,
    p: &mut QpProblem,
    input: &IdClfInput<'_>,
) -> Result<Written, IdClfError> {
    let t = input.terms;
    let o = input.outputs;
    let zero_force = SVector::<f64, N_DOF>::zeros();
    let raw_force = input.force.unwrap_or(&zero_force);
    if !(finite(t.mass_matrix.as_slice())
        && finite(t.nonlinear_effects.as_slice())
        && finite(t.heel.jacobian.as_slice())
        && finite(t.heel.jdot_qdot.as_slice())
        && finite(t.toe.jacobian.as_slice())
        && finite(t.toe.jdot_qdot.as_slice())
        && t.heel.pose.angle.is_finite()
        && finite(o.jacobian.as_slice())
        && finite(o.jdot_qdot.as_slice())
        && finite(raw_force.as_slice()))
    {
        return Err(IdClfError::NonFiniteInput);
    }
    let (jc, jcdqd) = contact_rows(t);
    let force = match input.force {
        Some(f) => contact_free_part(&t.mass_matrix, &jc, f).ok_or(IdClfError::Singular)?,
        None => zero_force,
    };
    // Outputs not in the QP have their rows zeroed: they enter neither the cost nor the CLF
    // (whose P is block-diagonal per output for a diagonal Q, so V is then the knee's V).
    let mask = SVector::<f64, N_OUT>::from(cfg.outputs.mask());
    let y = o.y.component_mul(&mask);
    let y_dot = o.y_dot.component_mul(&mask);
    let mut jy = o.jacobian;
    for r in 0..N_OUT {
        jy.row_mut(r).scale_mut(mask[r]);
    }
    let jy_dqd = o.jdot_qdot.component_mul(&mask);
    let ankle_torque = match cfg.outputs {
        StanceOutputs::Knee => input.ankle_torque.unwrap_or(0.0),
        StanceOutputs::KneeAnkle => 0.0,
    };
    if !ankle_torque.is_finite() {
        return Err(IdClfError::NonFiniteInput);
    }
    let eval = clf.evaluate(&y, &y_dot).map_err(IdClfError::Clf)?;
    let kp = SVector::<f64, N_OUT>::from(cfg.kp);
    let kd = SVector::<f64, N_OUT>::from(cfg.kd);
    let nu = -(kp.component_mul(&y)) - kd.component_mul(&y_dot);
    let by = jy_dqd - nu;

    // Cost: ½ xᵀPx + qᵀx with P = 2(w_y J_yᵀJ_y + w_c J_cᵀJ_c + σ I), q = 2(...)ᵀ b.
    let pqq = (jy.transpose() * jy) * (2.0 * cfg.output_weight)
        + (jc.transpose() * jc) * (2.0 * cfg.contact_weight);
    let qq = (jy.transpose() * by) * (2.0 * cfg.output_weight)
        + (jc.transpose() * jcdqd) * (2.0 * cfg.contact_weight);
    // A variable nothing else sees (the ankle's u with knee-only outputs, the angle row's λ
    // of a rolling foot) sits at 0 either way; a unit weight keeps its curvature in scale
    // with the rest instead of σ (a 1e-8 curvature on a free direction stalled Clarabel).
    let decoupled = |i: usize| {
        (i == U0 + 1 && cfg.outputs == StanceOutputs::Knee)
            || (i == L0 + 2 && jc.row(2).iter().all(|v| *v == 0.0))
    };
    p.fill_p(|i, j| {
        if i < N_DOF && j < N_DOF {
            pqq[(i, j)]
                + if i == j {
                    2.0 * cfg.qdd_regularization
                } else {
                    0.0
                }
        } else if i != j {
            0.0
        } else if decoupled(i) {
            2.0
        } else if i < L0 {
            2.0 * cfg.torque_regularization
        } else if i < ZETA {
            2.0 * cfg.lambda_regularization
        } else {
            2.0 * cfg.relaxation_quadratic
        }
    })?;
    for i in 0..N_VARS {
        let v = if i < N_DOF {
            qq[i]
        } else if i == ZETA {
            cfg.relaxation_penalty
        } else {
            0.0
        };
        p.set_q(i, v)?;
    }

    // Dynamics: D q̈ − B u − J_cᵀ λ = F − H (+ B_a u_a, the known ankle torque, with the
    // ankle's u column zeroed when the ankle is not an output).
    let d = &t.mass_matrix;
    let ankle_in_qp = cfg.outputs == StanceOutputs::KneeAnkle;
    p.fill_a_eq(|r, c| {
        if c < N_DOF {
            d[(r, c)]
        } else if c < L0 {
            if c == U0 + 1 && !ankle_in_qp {
                0.0
            } else {
                -1.0
            }
        } else {
            -jc[(c - L0, r)]
        }
    })?;
    for r in 0..N_DOF {
        let known = if r == N_DOF - 1 { ankle_torque } else { 0.0 };
        p.set_b_eq(r, force[r] - t.nonlinear_effects[r] + known)?;
    }

    // RES-CLF row.
    let ess = match cfg.ess_eps_bar {
        Some(eps_bar) => {
            let kappa = constrained_inverse(d, &jc).ok_or(IdClfError::Singular)?;
            let m = jy * kappa;
            ess_term(&eval.lg_v, &m, eps_bar).map_err(IdClfError::Clf)?
        }
        None => 0.0,
    };
    let row = eval.lg_v * jy;
    let rhs = eval.bound - eval.lf_v - (eval.lg_v * jy_dqd)[0] - ess;
    if !rhs.is_finite() {
        return Err(IdClfError::NonFiniteInput);
    }
    // The row is divided by its own size (same constraint, same ζ): with a large ESS margin
    // the right-hand side reaches 1e5..1e9 and Clarabel's relative infeasibility test then
    // declared this always-feasible QP infeasible (seen on recorded instances at ε̄ ≤ 0.01).
    let scale = row.abs().max().max(rhs.abs()).max(1.0);
    p.fill_a_ineq(|_, c| {
        if c < N_DOF {
            row[c] / scale
        } else {
            -1.0 / scale
        }
    })?;
    p.set_b_ineq(0, rhs / scale)?;
    Ok(Written {
        ankle_torque,
        v: eval.v,
        lf_v: eval.lf_v,
        lg_v: eval.lg_v,
        bound: eval.bound,
        ess,
    })
}
