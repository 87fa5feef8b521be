//! The ID-CLF-QP's solutions against an independent solver, on QP instances recorded from
//! the closed loop (`fixtures/qp_instances.json`, 50 instances of id-clf-qp-exact and 50 of
//! id-clf-qp-ess spread over stance; recorder: `tests/tests/it/qp_record.rs` of stance-tests).
//!
//! The reference (`fixtures/qp_reference.json`, `scripts/qp_fixtures.py`) is the KKT point
//! on the active set found by OSQP (ADMM + polish) and cross-checked by HiGHS (active set),
//! solved directly with LAPACK and certified optimal (stationarity, feasibility and the
//! multiplier signs to ~1e-14): neither algorithm shares code or method with Clarabel's
//! interior point.
//!
//! Checked here, per instance:
//! - the back end: a `QpProblem` filled with the recorded dense data (full patterns, not the
//!   controller's) and solved by a fresh `DenseQp`, with the controller's tuned settings
//!   (without the wall-clock limit) and with Clarabel's defaults;
//! - the controller's own solution as recorded (`last_solution()` in the loop: the solver
//!   set up once at mid-stance and updated in place);
//! - the formulation: `IdClfQp` rebuilt from the recorded state (model terms, outputs, force
//!   term) writes the recorded data, and its solution matches the reference too;
//! - that the comparison can fail: a perturbed instance is told apart.

// Dense matrix and index-matched arrays read best with explicit indices here.
#![allow(clippy::needless_range_loop)]

use crate::common;

use common::{load, mat, num, opt_vec, setup, vec};
use serde_json::Value;
use stance_control::condensed;
use stance_control::idclf::{
    IdClfInput, IdClfQp, IdClfQpConfig, N_CONTACT, N_VARS, QpFormulation, StanceOutputs,
};
use stance_control::outputs::evaluate_outputs;
use stance_control::{N_DOF, RateBound};
use stance_qp::{
    DensePattern, DenseQp, QpProblem, QpSettings, QpStatus, QpStructure, TUNED_MAX_ITER,
};

/// Objective: |f − f*| ≤ OBJ_REL · max(1, |f*|). Clarabel stops ("Solved") at a duality
/// gap ≤ tol_gap_abs + tol_gap_rel·|f| with both 1e-8 (its defaults, also in the tuned
/// set), so the objective is within ~1e-8 relative; 1e-7 leaves a factor 10 for the
/// stopping test being made on the equilibrated problem (measured worst: 3.5e-9). A
/// formulation or back-end error (a wrong sign, a dropped row) moves f by far more.
const OBJ_REL: f64 = 1e-7;

/// x, per block (q̈, u, λ, ζ — their units and sizes differ by up to 5 decades, so one
/// global scale would hide errors in the small blocks): |x_i − x*_i| ≤ X_REL ·
/// max(1, ‖x*_block‖∞). On the well-curved directions the 1e-8 residual tolerances give
/// x to ~1e-8 relative; the nearly flat directions (curvature down to the σ
/// regularisations, 2e-8, with the equalities pinning them) loosen that to the measured
/// worst of 1e-6 (u, tuned settings). 1e-5 keeps a 10× margin over it.
const X_REL: f64 = 1e-5;

/// Clarabel's gap tolerances (absolute and relative, defaults in both settings sets).
const GAP_TOL: f64 = 1e-8;

/// Feasibility, per row: residual ≤ FEAS_REL · max(1, |b_r|, Σ_c |A_rc x_c|). Clarabel's
/// primal tolerance is 1e-8 relative (tol_feas); 1e-7 allows for the equilibration.
const FEAS_REL: f64 = 1e-7;

/// One recorded QP in dense form.
struct Dense {
    n: usize,
    p: Vec<Vec<f64>>,
    q: Vec<f64>,
    a_eq: Vec<Vec<f64>>,
    b_eq: Vec<f64>,
    a_ineq: Vec<Vec<f64>>,
    b_ineq: Vec<f64>,
    lower: Vec<Option<f64>>,
    upper: Vec<Option<f64>>,
}

impl Dense {
    fn from_json(v: &Value) -> Self {
        let d = Self {
            n: num(&v["n"]) as usize,
            p: mat(&v["P"]),
            q: vec(&v["q"]),
            a_eq: mat(&v["A_eq"]),
            b_eq: vec(&v["b_eq"]),
            a_ineq: mat(&v["A_ineq"]),
            b_ineq: vec(&v["b_ineq"]),
            lower: opt_vec(&v["lower"]),
            upper: opt_vec(&v["upper"]),
        };
        assert_eq!(d.n, N_VARS);
        assert!(d.p.iter().all(|r| r.len() == d.n) && d.p.len() == d.n);
        for i in 0..d.n {
            for j in 0..d.n {
                assert_eq!(d.p[i][j], d.p[j][i], "P not symmetric");
            }
        }
        d
    }

    /// Full patterns (every entry structural) of this data's shape.
    fn structure(&self) -> QpStructure {
        let n = self.n;
        QpStructure {
            n,
            p: DensePattern::full(n, n),
            a_eq: DensePattern::full(self.a_eq.len(), n),
            a_ineq: DensePattern::full(self.a_ineq.len(), n),
            lower_bounded: self.lower.iter().map(Option::is_some).collect(),
            upper_bounded: self.upper.iter().map(Option::is_some).collect(),
        }
    }

    /// A `QpProblem` with full patterns holding this data.
    fn problem(&self) -> QpProblem {
        let n = self.n;
        let mut p = QpProblem::new(&self.structure()).expect("structure");
        p.fill_p(|i, j| self.p[i][j]).unwrap();
        p.set_q_all(&self.q).unwrap();
        p.fill_a_eq(|r, c| self.a_eq[r][c]).unwrap();
        p.fill_a_ineq(|r, c| self.a_ineq[r][c]).unwrap();
        p.set_b_eq_all(&self.b_eq).unwrap();
        p.set_b_ineq_all(&self.b_ineq).unwrap();
        for i in 0..n {
            if let Some(lo) = self.lower[i] {
                p.set_lower(i, lo).unwrap();
            }
            if let Some(hi) = self.upper[i] {
                p.set_upper(i, hi).unwrap();
            }
        }
        p
    }

    fn objective(&self, x: &[f64]) -> f64 {
        let mut f = 0.0;
        for i in 0..self.n {
            f += self.q[i] * x[i];
            for j in 0..self.n {
                f += 0.5 * x[i] * self.p[i][j] * x[j];
            }
        }
        f
    }

    /// Asserts A_eq x = b_eq, A_ineq x ≤ b_ineq and the bounds, to FEAS_REL per row.
    fn assert_feasible(&self, x: &[f64], what: &str) {
        let row = |a: &[f64], b: f64| {
            let ax: f64 = a.iter().zip(x).map(|(a, x)| a * x).sum();
            let scale = a
                .iter()
                .zip(x)
                .map(|(a, x)| (a * x).abs())
                .sum::<f64>()
                .max(b.abs())
                .max(1.0);
            (ax - b, FEAS_REL * scale)
        };
        for (r, (a, b)) in self.a_eq.iter().zip(&self.b_eq).enumerate() {
            let (res, tol) = row(a, *b);
            assert!(
                res.abs() <= tol,
                "{what}: equality row {r} residual {res:e} > {tol:e}"
            );
        }
        for (r, (a, b)) in self.a_ineq.iter().zip(&self.b_ineq).enumerate() {
            let (res, tol) = row(a, *b);
            assert!(
                res <= tol,
                "{what}: inequality row {r} violated by {res:e} > {tol:e}"
            );
        }
        for i in 0..self.n {
            if let Some(lo) = self.lower[i] {
                let tol = FEAS_REL * lo.abs().max(1.0);
                assert!(x[i] >= lo - tol, "{what}: x[{i}] = {} < lower {lo}", x[i]);
            }
            if let Some(hi) = self.upper[i] {
                let tol = FEAS_REL * hi.abs().max(1.0);
                assert!(x[i] <= hi + tol, "{what}: x[{i}] = {} > upper {hi}", x[i]);
            }
        }
    }
}

/// The variable blocks q̈, u, λ, ζ.
fn block_of(i: usize) -> std::ops::Range<usize> {
    let (u0, l0, z) = (N_DOF, N_VARS - 1 - N_CONTACT, N_VARS - 1);
    match i {
        i if i < u0 => 0..u0,
        i if i < l0 => u0..l0,
        i if i < z => l0..z,
        _ => z..N_VARS,
    }
}

/// Per-variable tolerance on x (see X_REL). A variable held at a bound in the reference
/// may sit off it by the interior point's complementarity x_i z_i ≲ gap, i.e. by
/// gap / z with z the bound's multiplier (ζ at 0 with z = ρ: measured ≤ 0.24 of this).
fn x_tolerance(reference: &Value, f_star: f64, x_star: &[f64], i: usize) -> f64 {
    let scale = x_star[block_of(i)]
        .iter()
        .fold(1.0f64, |m, v| m.max(v.abs()));
    let gap = GAP_TOL * (1.0 + f_star.abs());
    let mult = &reference["multipliers"];
    let z = [format!("lower{i}"), format!("upper{i}")]
        .iter()
        .filter_map(|k| mult.get(k).and_then(Value::as_f64))
        .fold(0.0f64, f64::max);
    X_REL * scale + if z > 0.0 { gap / z } else { 0.0 }
}

/// Whether x matches the reference: the largest error/tolerance ratio (objective, x), or
/// the first mismatch as an error message.
fn compare(d: &Dense, reference: &Value, x: &[f64]) -> Result<[f64; 2], String> {
    compare_on_scale(d, reference, x, 1.0)
}

/// [`compare`] with the objective's error measured against max(1, |f*|, `solver_scale`):
/// the size of the objective the solver itself stopped on (its relative gap test is made on
/// that), when it solved another form of the same problem.
fn compare_on_scale(
    d: &Dense,
    reference: &Value,
    x: &[f64],
    solver_scale: f64,
) -> Result<[f64; 2], String> {
    let x_star = vec(&reference["x"]);
    let f_star = num(&reference["objective"]);
    let f = d.objective(x);
    let obj_err = (f - f_star).abs() / f_star.abs().max(solver_scale.abs()).max(1.0);
    if obj_err > OBJ_REL {
        return Err(format!("objective {f} vs {f_star} (rel {obj_err:e})"));
    }
    let mut worst_x = 0.0f64;
    for i in 0..d.n {
        let tol = x_tolerance(reference, f_star, &x_star, i);
        let err = (x[i] - x_star[i]).abs();
        if err > tol {
            return Err(format!(
                "x[{i}] = {} vs {} (|Δ| {err:e} > {tol:e})",
                x[i], x_star[i]
            ));
        }
        worst_x = worst_x.max(err / tol);
    }
    Ok([obj_err / OBJ_REL, worst_x])
}

/// The objective the condensed solver stopped on, at the optimum: the full one less its
/// value at the condensed problem's centre (δ = 0, the unconstrained minimiser), ≥ 0.
fn condensed_objective_scale(d: &Dense, reference: &Value, e: &condensed::Elimination) -> f64 {
    let centre = e.full_solution(&[0.0; condensed::N_KEPT]).expect("size");
    num(&reference["objective"]) - d.objective(&centre)
}

/// Element-wise maximum, for reporting how close to the tolerances a run came.
fn worst(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0].max(b[0]), a[1].max(b[1])]
}

fn label(inst: &Value) -> String {
    format!("{} cycle {}", inst["variant"], inst["cycle"])
}

fn no_time_limit() -> QpSettings {
    QpSettings::Tuned {
        max_iter: TUNED_MAX_ITER,
        time_limit_s: f64::INFINITY,
    }
}

#[test]
fn reference_is_feasible_and_consistent() {
    let (inst, refs) = load();
    assert_eq!(inst.len(), 100);
    for (i, r) in inst.iter().zip(&refs) {
        let d = Dense::from_json(i);
        let x = vec(&r["x"]);
        d.assert_feasible(&x, &format!("reference, {}", label(i)));
        let f = d.objective(&x);
        let f_star = num(&r["objective"]);
        assert!((f - f_star).abs() <= 1e-12 * f_star.abs().max(1.0));
    }
}

#[test]
fn back_end_matches_independent_solver() {
    let (inst, refs) = load();
    for settings in [no_time_limit(), QpSettings::ClarabelDefaults] {
        let mut w = [0.0; 2];
        for (i, r) in inst.iter().zip(&refs) {
            let what = format!("{} ({})", label(i), settings.name());
            let d = Dense::from_json(i);
            let mut qp = DenseQp::new(d.problem(), settings).expect("set-up");
            let res = qp.solve().expect("solve");
            assert_eq!(res.status, QpStatus::Solved, "{what}: {res:?}");
            let x = qp.solution().to_vec();
            d.assert_feasible(&x, &what);
            w = worst(
                w,
                compare(&d, r, &x).unwrap_or_else(|e| panic!("{what}: {e}")),
            );
            // Clarabel's reported objective is the same ½xᵀPx + qᵀx.
            let f = d.objective(&x);
            assert!(
                (res.objective - f).abs() <= 1e-9 * f.abs().max(1.0),
                "{what}"
            );
        }
        println!(
            "{}: worst error/tolerance: objective {:.2e}, x {:.2e}",
            settings.name(),
            w[0],
            w[1]
        );
    }
}

#[test]
fn recorded_controller_solutions_match_independent_solver() {
    let (inst, refs) = load();
    let mut w = [0.0; 2];
    for (i, r) in inst.iter().zip(&refs) {
        let what = format!("controller, {}", label(i));
        let d = Dense::from_json(i);
        assert_eq!(i["rust"]["status"], "Solved", "{what}");
        let x = vec(&i["rust"]["x"]);
        d.assert_feasible(&x, &what);
        w = worst(
            w,
            compare(&d, r, &x).unwrap_or_else(|e| panic!("{what}: {e}")),
        );
    }
    println!(
        "controller: worst error/tolerance: objective {:.2e}, x {:.2e}",
        w[0], w[1]
    );
}

#[test]
fn formulation_from_recorded_state_matches_independent_solver() {
    for formulation in [QpFormulation::Full, QpFormulation::Condensed] {
        formulation_matches_independent_solver(formulation);
    }
}

fn formulation_matches_independent_solver(formulation: QpFormulation) {
    let (model, frames, reference) = setup();
    let (inst, refs) = load();
    let mut w = [0.0; 2];
    for (i, r) in inst.iter().zip(&refs) {
        let what = format!("reformulated, {}", label(i));
        let st = &i["state"];
        let (q, qd) = (common::dof(&st["q"]), common::dof(&st["qd"]));
        let force = (!st["force"].is_null()).then(|| common::dof(&st["force"]));
        let terms = model.terms(&q, &qd, &frames).expect("terms");
        let outputs = evaluate_outputs(&reference.stance, &q, &qd, &[0.0; 2]).expect("outputs");
        // The law's configuration for the variant (LawConfig::default(): ε̄ = 1 for ESS).
        // Knee output, the ankle PD's torque (recorded) a known input.
        // The instances were recorded (2026-12-17, before eq. 7.5 became the default) with the
        // CLF rate λ_min(Q)/(ε λ_max(P_ε)): the same formulation is that rate's.
        let cfg = IdClfQpConfig {
            ess_eps_bar: (i["variant"] == "id-clf-qp-ess").then_some(1.0),
            settings: no_time_limit(),
            rate_bound: RateBound::LambdaMaxPEps,
            formulation,
            ..IdClfQpConfig::default()
        };
        assert_eq!(cfg.outputs, StanceOutputs::Knee);
        let ankle = num(&st["ankle_torque"]);
        let input = IdClfInput {
            terms: &terms,
            outputs: &outputs,
            force: force.as_ref(),
            ankle_torque: Some(ankle),
        };
        let mut qp = IdClfQp::new(cfg, input).expect("set-up");
        let sol = qp.solve(input).expect("solve");
        assert_eq!(
            sol.torque[1], ankle,
            "{what}: the ankle torque is the input"
        );
        // The data written is the recorded data (same state, same formulation).
        let d = Dense::from_json(i);
        let p = qp.problem();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0);
        for r in 0..d.n {
            assert!(close(p.q(r).unwrap(), d.q[r]), "{what}: q[{r}]");
            for c in 0..d.n {
                assert!(close(p.p(r, c).unwrap_or(0.0), d.p[r][c]), "{what}: P");
            }
        }
        for (row, b) in d.b_eq.iter().enumerate() {
            assert!(close(p.b_eq(row).unwrap(), *b), "{what}: b_eq[{row}]");
            for c in 0..d.n {
                let a = p.a_eq(row, c).unwrap_or(0.0);
                assert!(close(a, d.a_eq[row][c]), "{what}: A_eq");
            }
        }
        assert!(close(p.b_ineq(0).unwrap(), d.b_ineq[0]), "{what}: b_ineq");
        for c in 0..d.n {
            let a = p.a_ineq(0, c).unwrap_or(0.0);
            assert!(close(a, d.a_ineq[0][c]), "{what}: A_ineq");
        }
        let x: Vec<f64> = qp.raw_solution().to_vec();
        assert_eq!(
            x[N_DOF], sol.torque[0],
            "{what}: the knee torque is the QP's"
        );
        d.assert_feasible(&x, &what);
        // The condensed solver stopped on the condensed objective: its scale, from the same
        // (recorded) data condensed here.
        let scale = match formulation {
            QpFormulation::Full => 1.0,
            QpFormulation::Condensed => {
                let mut small =
                    QpProblem::new(&condensed::structure(&d.structure())).expect("structure");
                let e = condensed::condense(&d.problem(), &mut small).expect("condense");
                condensed_objective_scale(&d, r, &e)
            }
        };
        w = worst(
            w,
            compare_on_scale(&d, r, &x, scale).unwrap_or_else(|e| panic!("{what}: {e}")),
        );
    }
    println!(
        "reformulated ({formulation:?}): worst error/tolerance: objective {:.2e}, x {:.2e}",
        w[0], w[1]
    );
}

/// The condensed problem (q̈ eliminated through the dynamics) against the full one, both
/// solved by Clarabel from the recorded data, and the condensed one by the dense
/// active-set solver too, against the reference's exact KKT point:
/// the same status; u within `U_TOL` N·m of the reference (the figure); x within
/// the same per-block tolerance as the full solver's, and the objective within the same
/// relative tolerance of the objective Clarabel stopped on (the condensed one, see
/// [`condensed_objective_scale`]).
#[test]
fn condensed_and_full_problems_give_the_same_solution_on_recorded_instances() {
    // 1e-6 N·m: the acceptance figure for the torque (u is 10..80 N·m, so this is
    // 1e-8..1e-7 relative, Clarabel's stopping accuracy on the well-curved directions).
    const U_TOL: f64 = 1e-6;
    let (inst, refs) = load();
    let mut worst_u = [0.0f64; 3];
    let mut w = [0.0; 2];
    let mut w_active = [0.0; 2];
    let mut sets_tried = 0u64;
    let mut iterations = [0u64; 2];
    let mut failures = Vec::new();
    for (i, r) in inst.iter().zip(&refs) {
        let what = format!("condensed, {}", label(i));
        let d = Dense::from_json(i);
        let full = d.problem();
        let mut full_qp = DenseQp::new(full.clone(), no_time_limit()).expect("set-up");
        let full_res = full_qp.solve().expect("solve full");
        let mut small = QpProblem::new(&condensed::structure(&d.structure())).expect("structure");
        let e = condensed::condense(&full, &mut small).expect("condense");
        let mut small_qp = DenseQp::new(small, no_time_limit()).expect("set-up");
        let small_res = small_qp.solve().expect("solve condensed");
        assert_eq!(small_res.status, full_res.status, "{what}: status");
        assert_eq!(small_res.status, QpStatus::Solved, "{what}");
        iterations[0] += u64::from(full_res.iterations);
        iterations[1] += u64::from(small_res.iterations);
        let x = e.full_solution(small_qp.solution()).expect("size");
        d.assert_feasible(&x, &what);
        let solver_scale = condensed_objective_scale(&d, r, &e);
        match compare_on_scale(&d, r, &x, solver_scale) {
            Ok(e) => w = worst(w, e),
            Err(err) => failures.push(format!("{what}: {err}")),
        }
        // The dense active-set solver on the same condensed problem.
        let xa = match condensed::solve_active_set(small_qp.problem()) {
            Ok(s) => {
                sets_tried += u64::from(s.sets_tried);
                let xa = e.full_solution(s.x.as_slice()).expect("size");
                d.assert_feasible(&xa, &format!("{what} (active set)"));
                match compare_on_scale(&d, r, &xa, solver_scale) {
                    Ok(e) => w_active = worst(w_active, e),
                    Err(err) => failures.push(format!("{what} (active set): {err}")),
                }
                xa
            }
            Err(err) => {
                failures.push(format!(
                    "{what}: the active-set solver found no KKT point: {err:?}"
                ));
                continue;
            }
        };
        let x_star = vec(&r["x"]);
        for (k, sol) in [full_qp.solution(), &x[..], &xa[..]]
            .into_iter()
            .enumerate()
        {
            for j in 0..2 {
                let err = (sol[N_DOF + j] - x_star[N_DOF + j]).abs();
                worst_u[k] = worst_u[k].max(err);
            }
        }
    }
    println!(
        "condensed: worst |u − u*| full {:.2e} N·m, condensed {:.2e} N·m, active set {:.2e} N·m; error/tolerance objective {:.2e} / {:.2e}, x {:.2e} / {:.2e} (Clarabel / active set); Clarabel iterations full {} condensed {}, active sets tried {} (100 instances)",
        worst_u[0],
        worst_u[1],
        worst_u[2],
        w[0],
        w_active[0],
        w[1],
        w_active[1],
        iterations[0],
        iterations[1],
        sets_tried
    );
    assert!(failures.is_empty(), "{}", failures.join("\n"));
    assert!(
        worst_u[1] <= U_TOL && worst_u[2] <= U_TOL,
        "condensed u off the reference by {:.2e} (Clarabel), {:.2e} (active set) N·m",
        worst_u[1],
        worst_u[2]
    );
}

#[test]
fn comparison_tells_a_perturbed_instance_apart() {
    // The tolerances are tight enough to notice a small formulation error: shift one
    // dynamics row by 1 N (noticed on every instance), or scale the CLF row's right-hand
    // side by 1 % (noticed wherever that row is active in the reference), solve, compare.
    let (inst, refs) = load();
    let mut noticed = [0, 0];
    let mut clf_active = 0;
    for (i, r) in inst.iter().zip(&refs) {
        let active = r["active"].as_array().expect("active");
        let clf_row_active = active.iter().any(|a| a == "ineq0");
        clf_active += usize::from(clf_row_active);
        for perturb in 0..2 {
            let mut d = Dense::from_json(i);
            match perturb {
                0 => d.b_eq[0] += 1.0,
                _ => d.b_ineq[0] *= 1.01,
            }
            let mut qp = DenseQp::new(d.problem(), no_time_limit()).expect("set-up");
            assert_eq!(qp.solve().expect("solve").status, QpStatus::Solved);
            let original = Dense::from_json(i);
            let differs = compare(&original, r, qp.solution()).is_err();
            noticed[perturb] += usize::from(differs);
            if perturb == 0 || clf_row_active {
                assert!(differs, "{}: perturbation {perturb} not noticed", label(i));
            }
        }
    }
    println!(
        "perturbations noticed: {noticed:?} of 100 each ({clf_active} with the CLF row active)"
    );
    assert!(
        clf_active >= 15,
        "the instances should exercise an active CLF row"
    );
}
