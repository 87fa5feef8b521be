//! The Clarabel back end: built once from a [`QpProblem`], updated in place every cycle.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSolver, IPSolver, SolverStatus, SupportedConeT::NonnegativeConeT,
    SupportedConeT::ZeroConeT,
};
use thiserror::Error;

use crate::problem::QpProblem;
use crate::settings::QpSettings;

/// Builds Clarabel's solver for the data as it is now.
fn build_solver(
    problem: &QpProblem,
    settings: QpSettings,
) -> Result<DefaultSolver<f64>, QpSetupError> {
    if !problem.all_finite() {
        return Err(QpSetupError::NonFinite);
    }
    let (n, m) = (problem.n(), problem.m_total());
    let p = CscMatrix::new(
        n,
        n,
        problem.p_colptr.clone(),
        problem.p_rowval.clone(),
        problem.p_nz.clone(),
    );
    let a = CscMatrix::new(
        m,
        n,
        problem.a_colptr.clone(),
        problem.a_rowval.clone(),
        problem.a_nz.clone(),
    );
    let mut cones = Vec::with_capacity(2);
    if problem.m_eq() > 0 {
        cones.push(ZeroConeT(problem.m_eq()));
    }
    if m > problem.m_eq() {
        cones.push(NonnegativeConeT(m - problem.m_eq()));
    }
    let solver = DefaultSolver::new(
        &p,
        &problem.q,
        &a,
        &problem.b,
        &cones,
        settings.to_clarabel(),
    )
    .map_err(|e| QpSetupError::Clarabel(e.to_string()))?;
    if !solver.is_data_update_allowed() {
        return Err(QpSetupError::UpdatesNotAllowed);
    }
    Ok(solver)
}

/// Clarabel 0.11.1 takes "solve time" — both the reported `solve_time` and the value
/// compared with `time_limit` — as the total of *all* its timers (`Info::update`,
/// "solve time so far (includes setup)"). Only the "solve" timer is reset per solve; the
/// "setup" timer of `new()` and the top-level "post-process" timer keep accumulating over
/// re-solves, so a solver updated in place reports ever larger times and, with a finite
/// `time_limit`, eventually stops every solve at iteration 0 with `MaxTime` (seen in the
/// bench: after a few thousand solves, all of them). Resetting those two timers before
/// each solve makes the time this solve's own. Neither key allocates once it exists.
fn reset_accumulating_timers(s: &mut DefaultSolver<f64>) {
    if let Some(t) = s.timers.as_mut() {
        t.reset_timer("setup");
        t.reset_timer("post-process");
    }
}

/// Solver outcome.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpStatus {
    /// Converged to the requested accuracy.
    Solved,
    /// Converged to the reduced accuracy only.
    AlmostSolved,
    /// Iteration cap reached.
    MaxIterations,
    /// Time limit reached.
    TimeLimit,
    /// Constraints cannot be met (certificate found, possibly at reduced accuracy).
    PrimalInfeasible,
    /// Objective unbounded below (certificate found, possibly at reduced accuracy).
    DualInfeasible,
    /// The KKT factorisation or step computation failed.
    NumericalError,
    /// No progress (Clarabel's `InsufficientProgress`).
    InsufficientProgress,
    /// Any other Clarabel status (not solved, callback-terminated).
    Other,
}

impl QpStatus {
    /// Whether the solution may be used (solved, or almost solved).
    pub fn is_usable(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }

    fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => QpStatus::Solved,
            SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
            SolverStatus::MaxIterations => QpStatus::MaxIterations,
            SolverStatus::MaxTime => QpStatus::TimeLimit,
            SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
                QpStatus::PrimalInfeasible
            }
            SolverStatus::DualInfeasible | SolverStatus::AlmostDualInfeasible => {
                QpStatus::DualInfeasible
            }
            SolverStatus::NumericalError => QpStatus::NumericalError,
            SolverStatus::InsufficientProgress => QpStatus::InsufficientProgress,
            _ => QpStatus::Other,
        }
    }
}

/// What one solve reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct QpResult {
    /// Outcome.
    pub status: QpStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Solve time as measured by Clarabel's timers for this solve (update excluded), s.
    pub solve_time_s: f64,
    /// Primal objective ½xᵀPx + qᵀx (NaN when infeasible).
    pub objective: f64,
}

/// Why the back end could not be built.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum QpSetupError {
    /// The set-up data holds NaN or infinity.
    #[error("QP set-up data holds a non-finite value; P, q, A, b must be finite")]
    NonFinite,
    /// Clarabel rejected the problem or the settings.
    #[error("Clarabel rejected the QP at set-up: {0}")]
    Clarabel(String),
    /// Clarabel reduced the problem (presolve) so that in-place updates are refused.
    #[error("Clarabel would refuse in-place updates for this QP (presolve removed rows)")]
    UpdatesNotAllowed,
}

/// Why a per-cycle solve did not run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum QpSolveError {
    /// The data holds NaN or infinity (only possible through set-up data; writers refuse it).
    NonFinite,
    /// Clarabel refused an in-place update (cannot happen for a structure built here).
    UpdateRejected,
}

/// A fixed-structure QP and its Clarabel solver, updated in place.
pub struct DenseQp {
    problem: QpProblem,
    solver: DefaultSolver<f64>,
    x: Vec<f64>,
    settings: QpSettings,
}

impl DenseQp {
    /// Builds the solver from `problem` as it is now. Clarabel equilibrates (scales) the
    /// data once here and re-applies that scaling to every update, so the values written
    /// before this call should be representative of the cycles to come.
    pub fn new(problem: QpProblem, settings: QpSettings) -> Result<Self, QpSetupError> {
        let solver = build_solver(&problem, settings)?;
        Ok(Self {
            x: vec![f64::NAN; problem.n()],
            problem,
            solver,
            settings,
        })
    }

    /// Rebuilds Clarabel's solver from the current data so that its equilibration fits
    /// that data again (measured: a stale equilibration can cost convergence with
    /// Clarabel's defaults). Allocates — for set-up moments such as a change of domain,
    /// not for the loop. On error the previous solver is kept.
    pub fn rebuild(&mut self) -> Result<(), QpSetupError> {
        self.solver = build_solver(&self.problem, self.settings)?;
        Ok(())
    }

    /// The data, to read.
    pub fn problem(&self) -> &QpProblem {
        &self.problem
    }

    /// The data, to write the next cycle's values into (structure is fixed).
    pub fn problem_mut(&mut self) -> &mut QpProblem {
        &mut self.problem
    }

    /// The settings this solver runs with.
    pub fn settings(&self) -> QpSettings {
        self.settings
    }

    /// Pushes the current P, q, A, b into Clarabel in place and solves. The solution is
    /// copied into [`DenseQp::solution`] when usable; otherwise that buffer is set to NaN so
    /// a stale or garbage x can never pass a finiteness check downstream.
    pub fn solve(&mut self) -> Result<QpResult, QpSolveError> {
        if !self.problem.all_finite() {
            return Err(QpSolveError::NonFinite);
        }
        let pr = &self.problem;
        let s = &mut self.solver;
        s.update_P(&pr.p_nz)
            .map_err(|_| QpSolveError::UpdateRejected)?;
        s.update_q(&pr.q)
            .map_err(|_| QpSolveError::UpdateRejected)?;
        s.update_A(&pr.a_nz)
            .map_err(|_| QpSolveError::UpdateRejected)?;
        s.update_b(&pr.b)
            .map_err(|_| QpSolveError::UpdateRejected)?;
        reset_accumulating_timers(s);
        s.solve();
        let sol = &s.solution;
        let status = QpStatus::from_clarabel(sol.status);
        if status.is_usable() && sol.x.len() == self.x.len() {
            self.x.copy_from_slice(&sol.x);
        } else {
            self.x.fill(f64::NAN);
        }
        Ok(QpResult {
            status,
            iterations: sol.iterations,
            solve_time_s: sol.solve_time,
            objective: sol.obj_val,
        })
    }

    /// The last usable solution x (length n), NaN after a failed solve.
    pub fn solution(&self) -> &[f64] {
        &self.x
    }
}
