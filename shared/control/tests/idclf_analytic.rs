//! The ID-CLF-QP against its analytic solution, computed here with nalgebra directly from
//! the model terms and the outputs (not through the QP code).
//!
//! With five coordinates, two outputs and three contact rows, [J_y; J_c] is square. When it
//! has full rank, no torque bound binds and the CLF row is slack, the QP's optimum is the
//! hard-constrained inverse dynamics:
//!
//! ```text
//! [J_y; J_c] q̈ = [ν_pd − J̇_y q̇; −J̇_c q̇]        (both tracking terms exactly zero)
//! [B, J_cᵀ] [u; λ] = D q̈ + H − F,   B = [0; I₂]  (the dynamics, 5 equations, 5 unknowns)
//! ζ = 0                                          (ρ > 0 and the row is slack)
//! ```
//!
//! The QP adds σ(‖q̈‖² + ‖u‖² + ‖λ‖² + ζ²), which moves its optimum off that point; the
//! regularisations are set tiny here (see `analytic_config`). States: the recorded stance
//! states of `fixtures/qp_instances.json` (q, q̇ and the force term the law used).
//!
//! Also: V̇ at the QP solution (recomputed from P_ε and η̇ = (ẏ, J_y q̈ + J̇_y q̇)) obeys the
//! relaxed RES-CLF condition, and a large ESS term (small ε̄, the margin recomputed from the
//! constrained dynamics) tightens the row: V̇ − ζ drops to the new bound.

mod common;

use nalgebra::{SMatrix, SVector, Vector2};
use serde_json::Value;
use stance_control::idclf::{IdClfInput, IdClfQp, IdClfQpConfig, IdClfSolution, StanceOutputs};
use stance_control::outputs::{OutputState, evaluate_outputs};
use stance_control::{N_DOF, N_OUT};
use stance_model::ModelTerms;
use stance_qp::{QpSettings, QpStatus};

type Mat5 = SMatrix<f64, N_DOF, N_DOF>;
type Vec5 = SVector<f64, N_DOF>;

/// One recorded stance state with its model terms and outputs.
struct Case {
    name: String,
    terms: ModelTerms<N_DOF>,
    outputs: OutputState,
    force: Option<Vec5>,
}

fn cases() -> Vec<Case> {
    let (model, frames, reference) = common::setup();
    let (inst, _) = common::load();
    inst.iter()
        .map(|i: &Value| {
            let st = &i["state"];
            let (q, qd) = (common::dof(&st["q"]), common::dof(&st["qd"]));
            Case {
                name: format!("{} cycle {}", i["variant"], i["cycle"]),
                terms: model.terms(&q, &qd, &frames).expect("terms"),
                outputs: evaluate_outputs(&reference.stance, &q, &qd, &[0.0; N_OUT])
                    .expect("outputs"),
                force: (!st["force"].is_null()).then(|| common::dof(&st["force"])),
            }
        })
        .collect()
}

fn settings() -> QpSettings {
    // Clarabel's defaults (iterative refinement on, no time limit): the most accurate set.
    // (The tuned set, without refinement, loses accuracy on this deliberately
    // ill-conditioned P — measured up to 5e-4 relative in u at w_c = 1e4, σ = 1e-10 —
    // which says nothing about the formulation.)
    QpSettings::ClarabelDefaults
}

/// Tiny regularisations and a large contact weight, so that the QP's optimum is the
/// hard-constrained one up to the solver's accuracy (see `TOL`).
fn analytic_config() -> IdClfQpConfig {
    IdClfQpConfig {
        output_weight: 1.0,
        contact_weight: 1e3,
        qdd_regularization: 1e-10,
        torque_regularization: 1e-10,
        lambda_regularization: 1e-12,
        relaxation_quadratic: 1e-6,
        settings: settings(),
        outputs: StanceOutputs::KneeAnkle,
        ..IdClfQpConfig::default()
    }
}

/// The hard-constrained inverse dynamics (q̈, u, λ), or `None` when [J_y; J_c] is close to
/// singular.
fn analytic(cfg: &IdClfQpConfig, c: &Case) -> Option<(Vec5, Vector2<f64>, SVector<f64, 3>)> {
    let (o, t) = (&c.outputs, &c.terms);
    let kp = Vector2::from(cfg.kp);
    let kd = Vector2::from(cfg.kd);
    let nu = -kp.component_mul(&o.y) - kd.component_mul(&o.y_dot);
    let jc = t.heel.jacobian;
    let mut a = Mat5::zeros();
    a.fixed_rows_mut::<2>(0).copy_from(&o.jacobian);
    a.fixed_rows_mut::<3>(2).copy_from(&jc);
    let mut rhs = Vec5::zeros();
    rhs.fixed_rows_mut::<2>(0).copy_from(&(nu - o.jdot_qdot));
    rhs.fixed_rows_mut::<3>(2).copy_from(&(-t.heel.jdot_qdot));
    let sv = a.singular_values();
    if sv.min() < 1e-6 * sv.max() {
        return None;
    }
    let qdd = a.lu().solve(&rhs)?;
    // [B, J_cᵀ] with B = [0; I₂] (the joints are the last two coordinates).
    let mut m = Mat5::zeros();
    m[(N_DOF - 2, 0)] = 1.0;
    m[(N_DOF - 1, 1)] = 1.0;
    m.fixed_columns_mut::<3>(2).copy_from(&jc.transpose());
    // The QP takes only the part of F that moves the system under the contact,
    // P F = F − J_cᵀ (J_c D⁻¹ J_cᵀ)⁻¹ J_c D⁻¹ F (the rest is λ's): recomputed here.
    let f = c.force.unwrap_or_else(Vec5::zeros);
    let d_inv = t.mass_matrix.try_inverse()?;
    let a3 = jc * d_inv * jc.transpose();
    let pf = f - jc.transpose() * a3.try_inverse()? * (jc * d_inv * f);
    let ul = m
        .lu()
        .solve(&(t.mass_matrix * qdd + t.nonlinear_effects - pf))?;
    // The torque does not depend on that split: u from F itself is the same.
    let ul_raw = m
        .lu()
        .solve(&(t.mass_matrix * qdd + t.nonlinear_effects - f))?;
    let du = (ul[0] - ul_raw[0]).abs().max((ul[1] - ul_raw[1]).abs());
    assert!(
        du <= 1e-9 * ul.amax().max(1.0),
        "{}: u depends on the split ({du:e})",
        c.name
    );
    Some((
        qdd,
        Vector2::new(ul[0], ul[1]),
        SVector::<f64, 3>::new(ul[2], ul[3], ul[4]),
    ))
}

fn solve(cfg: IdClfQpConfig, c: &Case) -> (IdClfQp, IdClfSolution) {
    let input = IdClfInput {
        terms: &c.terms,
        outputs: &c.outputs,
        force: c.force.as_ref(),
        ankle_torque: None,
    };
    let mut qp = IdClfQp::new(cfg, input).expect("set-up");
    let sol = qp
        .solve(input)
        .unwrap_or_else(|e| panic!("{}: {e:?}", c.name));
    assert_eq!(sol.qp.status, QpStatus::Solved, "{}", c.name);
    (qp, sol)
}

/// V̇_ε = 2 ηᵀ P_ε η̇ with η̇ = (ẏ, J_y q̈ + J̇_y q̇), from P_ε directly; and V_ε.
fn v_and_vdot(qp: &IdClfQp, c: &Case, qdd: &Vec5) -> (f64, f64) {
    let o = &c.outputs;
    let mu = o.jacobian * qdd + o.jdot_qdot;
    let eta = SVector::<f64, 4>::new(o.y[0], o.y[1], o.y_dot[0], o.y_dot[1]);
    let eta_dot = SVector::<f64, 4>::new(o.y_dot[0], o.y_dot[1], mu[0], mu[1]);
    let p = qp.clf().p_eps();
    (eta.dot(&(p * eta)), 2.0 * eta.dot(&(p * eta_dot)))
}

/// Relative error per block, scaled by max(1, ‖block‖∞).
fn rel<const R: usize>(a: &SVector<f64, R>, b: &SVector<f64, R>) -> f64 {
    (a - b).amax() / b.amax().max(1.0)
}

/// Tolerance of the analytic comparison (relative per block, scaled by max(1, ‖block‖∞)).
/// The σ terms pull the optimum off the hard solution in proportion to σ: measured 1e-4 at
/// σ = 1e-6, but the same ~2e-6 worst at σ = 1e-8 and at σ = 1e-10 — below 1e-8 the σ bias
/// is gone and what is left is Clarabel's stopping accuracy (relative gap 1e-8) along the
/// weakly curved directions (u and λ enter the cost only through the dynamics). Measured
/// worst over the 21 qualifying states: q̈ 1e-6, u 2.5e-6, λ 2.1e-6; 2e-5 keeps a margin of
/// ~8 and is far below what a wrong sign, row or Jacobian would give (O(1)).
const TOL: f64 = 2e-5;

#[test]
fn qp_equals_hard_constrained_inverse_dynamics_where_nothing_binds() {
    let cfg = analytic_config();
    let mut compared = 0;
    let mut worst = 0.0f64;
    for c in cases() {
        let Some((qdd, u, lambda)) = analytic(&cfg, &c) else {
            continue;
        };
        // Only where no torque bound binds and the CLF row is slack at the analytic point.
        let free = (0..N_OUT).all(|j| u[j].abs() < cfg.torque_limit[j] - 1.0);
        let (qp, sol) = solve(cfg, &c);
        let (_, vdot) = v_and_vdot(&qp, &c, &qdd);
        let slack = sol.bound - vdot; // the ESS margin is 0 here (ess_eps_bar: None)
        if !(free && slack > 1e-3 * sol.bound.abs().max(1.0)) {
            continue;
        }
        compared += 1;
        let errs = [
            rel(&sol.qdd, &qdd),
            rel(&Vector2::from(sol.torque), &u),
            rel(&sol.lambda, &lambda),
        ];
        for (e, what) in errs.iter().zip(["q̈", "u", "λ"]) {
            assert!(
                *e <= TOL,
                "{}: {what} off the analytic solution by {e:e}",
                c.name
            );
            worst = worst.max(*e);
        }
        // ζ: the row is slack, so its optimum is 0; an interior point stops with
        // ζ·ρ ≲ its duality gap, 1e-8 (1 + |f|) (f the objective, up to ~1e7 with w_c = 1e3).
        let zeta_tol = 10.0 * 1e-8 * (1.0 + sol.qp.objective.abs()) / cfg.relaxation_penalty;
        assert!(
            sol.zeta <= zeta_tol,
            "{}: ζ = {} > {zeta_tol:e}",
            c.name,
            sol.zeta
        );
        // λ is the full constraint force: J_cᵀλ reported.
        let jc_l = c.terms.heel.jacobian.transpose() * lambda;
        assert!(rel(&sol.constraint_force, &jc_l) <= TOL, "{}", c.name);
    }
    println!("analytic comparison on {compared} states, worst relative error {worst:.2e}");
    assert!(compared >= 10, "only {compared} states qualified");
}

#[test]
fn clf_condition_holds_at_the_solution() {
    // Default weights (the controller's), plain and with the ESS term.
    for ess in [None, Some(1.0)] {
        for c in cases() {
            let cfg = IdClfQpConfig {
                ess_eps_bar: ess,
                settings: settings(),
                outputs: StanceOutputs::KneeAnkle,
                ..IdClfQpConfig::default()
            };
            let (qp, sol) = solve(cfg, &c);
            let (v, vdot) = v_and_vdot(&qp, &c, &sol.qdd);
            let scale = vdot.abs().max(sol.bound.abs()).max(sol.ess_margin).max(1.0);
            assert!((v - sol.v).abs() <= 1e-9 * v.max(1.0), "{}", c.name);
            assert!((vdot - sol.v_dot).abs() <= 1e-9 * scale, "{}", c.name);
            let bound = -qp.clf().rate() * v;
            assert!((bound - sol.bound).abs() <= 1e-9 * scale, "{}", c.name);
            assert!(sol.zeta >= 0.0);
            let excess = vdot - (bound - sol.ess_margin + sol.zeta);
            assert!(
                excess <= 1e-7 * scale,
                "{} (ε̄ {ess:?}): V̇ = {vdot} > bound {bound} − e {} + ζ {}",
                c.name,
                sol.ess_margin,
                sol.zeta
            );
        }
    }
}

/// κ, the q̈ response to a joint-space force under the contact, from the constrained
/// dynamics [D −J_cᵀ; J_c 0][q̈; λ] = [d; 0] solved column by column.
fn kappa(t: &ModelTerms<N_DOF>) -> Mat5 {
    let mut k = SMatrix::<f64, 8, 8>::zeros();
    k.fixed_view_mut::<5, 5>(0, 0).copy_from(&t.mass_matrix);
    k.fixed_view_mut::<5, 3>(0, 5)
        .copy_from(&(-t.heel.jacobian.transpose()));
    k.fixed_view_mut::<3, 5>(5, 0).copy_from(&t.heel.jacobian);
    let lu = k.lu();
    Mat5::from_fn(|r, col| {
        let mut rhs = SVector::<f64, 8>::zeros();
        rhs[col] = 1.0;
        lu.solve(&rhs).expect("constrained dynamics")[r]
    })
}

#[test]
fn large_ess_term_tightens_the_clf_row() {
    // 3× the term of the law's default (ε̄ = 1); at 0.1 one recorded state already hits the
    // infeasibility misreport of `large_ess_margin_is_still_solved`.
    let eps_bar = 0.3;
    let mut tightened = 0;
    for c in cases() {
        let base = IdClfQpConfig {
            settings: settings(),
            outputs: StanceOutputs::KneeAnkle,
            ..IdClfQpConfig::default()
        };
        let (qp_plain, plain) = solve(base, &c);
        let (qp_ess, ess) = solve(
            IdClfQpConfig {
                ess_eps_bar: Some(eps_bar),
                ..base
            },
            &c,
        );
        // The margin, recomputed: e = (1/ε̄) ‖L_G V_ε J_y κ‖², L_G V_ε = 2 ηᵀ P_ε G.
        let o = &c.outputs;
        let eta = SVector::<f64, 4>::new(o.y[0], o.y[1], o.y_dot[0], o.y_dot[1]);
        let p = qp_plain.clf().p_eps();
        let lg_v = (eta.transpose() * p).fixed_columns::<2>(2) * 2.0;
        let e = (lg_v * o.jacobian * kappa(&c.terms)).norm_squared() / eps_bar;
        assert!(
            (ess.ess_margin - e).abs() <= 1e-8 * e.max(1.0),
            "{}: ESS margin {} vs {e}",
            c.name,
            ess.ess_margin
        );
        // The row's right-hand side drops by exactly e. The row is written divided by its
        // size; ζ's coefficient −1/scale gives the scale back.
        let unscaled = |qp: &stance_control::idclf::IdClfQp| {
            let pr = qp.problem();
            pr.b_ineq(0).unwrap() / -pr.a_ineq(0, 10).unwrap()
        };
        let (b_plain, b_ess) = (unscaled(&qp_plain), unscaled(&qp_ess));
        assert!(((b_plain - b_ess) - e).abs() <= 1e-9 * e.max(b_plain.abs()).max(1.0));
        // Where the plain solution violates the tightened row, the ESS solution has moved
        // V̇ − ζ down to the new bound: V̇ decreased or ζ grew by at least the violation.
        let g_plain = plain.v_dot - plain.zeta;
        let g_ess = ess.v_dot - ess.zeta;
        let new_bound = ess.bound - ess.ess_margin;
        let scale = e.max(g_plain.abs()).max(1.0);
        assert!(g_ess <= new_bound + 1e-7 * scale, "{}", c.name);
        let violation = g_plain - new_bound;
        if violation > 1e-6 * scale {
            tightened += 1;
            assert!(
                g_plain - g_ess >= violation - 1e-7 * scale,
                "{}: V̇ − ζ only {} → {}",
                c.name,
                g_plain,
                g_ess
            );
            assert!(
                ess.v_dot < plain.v_dot || ess.zeta > plain.zeta,
                "{}",
                c.name
            );
        }
    }
    println!("ESS ε̄ = {eps_bar}: row tightened on {tightened} states");
    assert!(tightened >= 30, "only {tightened} of 40 states tightened");
}

#[test]
#[ignore = "known problem: Clarabel reports PrimalInfeasible for this always-feasible QP when the ESS margin is large (ε̄ ≤ 0.01); see the qpfix report"]
fn large_ess_margin_is_still_solved() {
    // The QP is feasible for every data: q̈ is free (D invertible), u inside its box, λ free,
    // and ζ ≥ 0 unbounded above satisfies the CLF row. A primal-infeasibility certificate
    // would need y ≥ 0 on the CLF row and on ζ ≥ 0 with −y_clf − y_ζ = 0 (the ζ column),
    // so y_clf = 0: none exists. Yet with ε̄ = 0.01 / 0.001 (margins 1e5–1e9) Clarabel stops
    // with PrimalInfeasible on 7–32 of the 40 recorded states (tuned and default settings).
    for eps_bar in [0.01, 1e-3] {
        for c in cases() {
            let cfg = IdClfQpConfig {
                ess_eps_bar: Some(eps_bar),
                settings: settings(),
                outputs: StanceOutputs::KneeAnkle,
                ..IdClfQpConfig::default()
            };
            solve(cfg, &c);
        }
    }
}
