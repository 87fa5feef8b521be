//! The ID-CLF-QP against its analytic solution, computed here with nalgebra directly from
//! the model terms and the outputs (not through the QP code).
//!
//! With five coordinates, two outputs and three contact rows (a flat foot), [J_y; J_c] is
//! square. When it has full rank, no torque bound binds and the CLF row is slack, the QP's
//! optimum (both outputs in the QP) is the hard-constrained inverse dynamics:
//!
//! ```text
//! [J_y; J_c] q̈ = [ν_pd − J̇_y q̇; −J̇_c q̇]        (both tracking terms exactly zero)
//! [B, J_cᵀ] [u; λ] = D q̈ + H − F,   B = [0; I₂]  (the dynamics, 5 equations, 5 unknowns)
//! ζ = 0                                          (ρ > 0 and the row is slack)
//! ```
//!
//! With the knee as the only output and the ankle torque u_a given (the study's form), the
//! unknowns are q̈, u_k and λ, and the equations the knee's tracking row, the contact rows
//! and the dynamics with B_a u_a moved to the right: 9 × 9, square again for a flat foot.
//!
//! The contact rows are those the foot's angle selects (`idclf::contact_rows`, tested
//! against the model's heel and toe frames below); the hard-constrained comparison is made
//! on the flat-foot states, where they are three.
//!
//! The QP adds σ(‖q̈‖² + ‖u‖² + ‖λ‖² + ζ²), which moves its optimum off that point; the
//! regularisations are set tiny here (see `analytic_config`). States: the recorded stance
//! states of `fixtures/qp_instances.json` (q, q̇ and the force term the law used).
//!
//! Also: V̇ at the QP solution (recomputed from P_ε and η̇ = (ẏ, J_y q̈ + J̇_y q̇)) obeys the
//! relaxed RES-CLF condition, and a large ESS term (small ε̄, the margin recomputed from the
//! constrained dynamics) tightens the row: V̇ − ζ drops to the new bound.

use crate::common;

use nalgebra::{SMatrix, SVector, Vector2};
use serde_json::Value;
use stance_control::idclf::{
    FootContact, IdClfInput, IdClfQp, IdClfQpConfig, IdClfSolution, QpFormulation, ROLL_ANGLE,
    StanceOutputs, contact_rows,
};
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
    /// The ankle PD's torque the law gave the knee-only QP (N·m).
    ankle_torque: f64,
}

impl Case {
    /// The contact rows of the state (J_c, J̇_c q̇), as the QP selects them.
    fn contact(&self) -> (SMatrix<f64, 3, N_DOF>, SVector<f64, 3>) {
        contact_rows(&self.terms)
    }

    fn flat(&self) -> bool {
        FootContact::of_angle(self.terms.heel.pose.angle) == FootContact::Flat
    }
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
                ankle_torque: common::num(&st["ankle_torque"]),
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
/// hard-constrained one up to the solver's accuracy (see `TOL`). The full formulation: with
/// σ ≤ 1e-10 the condensed one's reduced Hessian is too ill-conditioned for Clarabel
/// (`stance_control::condensed`); that the two give the same solution with the shipped σ is
/// checked on the recorded instances (`independent_solver`).
fn analytic_config() -> IdClfQpConfig {
    IdClfQpConfig {
        formulation: QpFormulation::Full,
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
    if !c.flat() {
        return None;
    }
    let (jc, jcd) = c.contact();
    let mut a = Mat5::zeros();
    a.fixed_rows_mut::<2>(0).copy_from(&o.jacobian);
    a.fixed_rows_mut::<3>(2).copy_from(&jc);
    let mut rhs = Vec5::zeros();
    rhs.fixed_rows_mut::<2>(0).copy_from(&(nu - o.jdot_qdot));
    rhs.fixed_rows_mut::<3>(2).copy_from(&(-jcd));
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

/// The knee-only hard-constrained inverse dynamics (q̈, u_k, λ) with the ankle torque given,
/// or `None` when the foot rolls or the 9 × 9 system is close to singular.
fn analytic_knee(cfg: &IdClfQpConfig, c: &Case) -> Option<(Vec5, f64, SVector<f64, 3>)> {
    if !c.flat() {
        return None;
    }
    let (o, t) = (&c.outputs, &c.terms);
    let (jc, jcd) = c.contact();
    let nu = -cfg.kp[0] * o.y[0] - cfg.kd[0] * o.y_dot[0];
    // Unknowns z = (q̈ (5), u_k, λ (3)); rows: dynamics (5), knee tracking (1), contact (3).
    let mut k = SMatrix::<f64, 9, 9>::zeros();
    let mut rhs = SVector::<f64, 9>::zeros();
    let f = c.force.unwrap_or_else(Vec5::zeros);
    let d_inv = t.mass_matrix.try_inverse()?;
    let a3 = jc * d_inv * jc.transpose();
    let pf = f - jc.transpose() * a3.try_inverse()? * (jc * d_inv * f);
    k.fixed_view_mut::<5, 5>(0, 0).copy_from(&t.mass_matrix);
    k[(N_DOF - 2, 5)] = -1.0; // −B_k u_k
    k.fixed_view_mut::<5, 3>(0, 6).copy_from(&(-jc.transpose()));
    let mut dyn_rhs = pf - t.nonlinear_effects;
    dyn_rhs[N_DOF - 1] += c.ankle_torque;
    rhs.fixed_rows_mut::<5>(0).copy_from(&dyn_rhs);
    k.fixed_view_mut::<1, 5>(5, 0).copy_from(&o.jacobian.row(0));
    rhs[5] = nu - o.jdot_qdot[0];
    k.fixed_view_mut::<3, 5>(6, 0).copy_from(&jc);
    rhs.fixed_rows_mut::<3>(6).copy_from(&(-jcd));
    let sv = k.singular_values();
    if sv.min() < 1e-9 * sv.max() {
        return None;
    }
    let z = k.lu().solve(&rhs)?;
    Some((
        z.fixed_rows::<5>(0).into_owned(),
        z[5],
        z.fixed_rows::<3>(6).into_owned(),
    ))
}

fn solve(cfg: IdClfQpConfig, c: &Case) -> (IdClfQp, IdClfSolution) {
    let input = IdClfInput {
        terms: &c.terms,
        outputs: &c.outputs,
        force: c.force.as_ref(),
        ankle_torque: Some(c.ankle_torque),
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
    // Outputs outside the QP (the ankle with knee-only outputs) are not in its V.
    let m = qp.config().outputs.mask();
    let mu = o.jacobian * qdd + o.jdot_qdot;
    let eta = SVector::<f64, 4>::new(
        o.y[0] * m[0],
        o.y[1] * m[1],
        o.y_dot[0] * m[0],
        o.y_dot[1] * m[1],
    );
    let eta_dot = SVector::<f64, 4>::new(
        o.y_dot[0] * m[0],
        o.y_dot[1] * m[1],
        mu[0] * m[0],
        mu[1] * m[1],
    );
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
        let jc_l = c.contact().0.transpose() * lambda;
        assert!(rel(&sol.constraint_force, &jc_l) <= TOL, "{}", c.name);
        // The external force is J_cᵀλ + F of the analytic solution, i.e. its D q̈ + H − B u
        // (the split between λ and F is the QP's; the sum is not).
        let t = &c.terms;
        let mut ext = t.mass_matrix * qdd + t.nonlinear_effects;
        ext[N_DOF - 2] -= u[0];
        ext[N_DOF - 1] -= u[1];
        assert!(
            rel(&sol.external_force, &ext) <= TOL,
            "{}: external force {} against the analytic {}",
            c.name,
            sol.external_force,
            ext
        );
    }
    println!("analytic comparison on {compared} states, worst relative error {worst:.2e}");
    assert!(compared >= 10, "only {compared} states qualified");
}

#[test]
fn knee_only_qp_equals_its_hard_constrained_inverse_dynamics() {
    let cfg = IdClfQpConfig {
        outputs: StanceOutputs::Knee,
        ..analytic_config()
    };
    let mut compared = 0;
    let mut worst = 0.0f64;
    for c in cases() {
        let Some((qdd, uk, lambda)) = analytic_knee(&cfg, &c) else {
            continue;
        };
        if uk.abs() >= cfg.torque_limit[0] - 1.0 {
            continue;
        }
        let (qp, sol) = solve(cfg, &c);
        // Only the knee's V: the ankle rows of η are zero.
        let o = &c.outputs;
        let mu = o.jacobian * qdd + o.jdot_qdot;
        let eta = SVector::<f64, 4>::new(o.y[0], 0.0, o.y_dot[0], 0.0);
        let eta_dot = SVector::<f64, 4>::new(o.y_dot[0], 0.0, mu[0], 0.0);
        let p = qp.clf().p_eps();
        let vdot = 2.0 * eta.dot(&(p * eta_dot));
        assert!(
            (sol.v - eta.dot(&(p * eta))).abs() <= 1e-9 * sol.v.max(1.0),
            "{}",
            c.name
        );
        if sol.bound - vdot <= 1e-3 * sol.bound.abs().max(1.0) {
            continue; // the CLF row binds at the analytic point
        }
        compared += 1;
        assert_eq!(
            sol.torque[1], c.ankle_torque,
            "{}: the ankle torque is the PD's",
            c.name
        );
        let errs = [
            rel(&sol.qdd, &qdd),
            rel(
                &SVector::<f64, 1>::new(sol.torque[0]),
                &SVector::<f64, 1>::new(uk),
            ),
            rel(&sol.lambda, &lambda),
        ];
        for (e, what) in errs.iter().zip(["q̈", "u_knee", "λ"]) {
            assert!(
                *e <= TOL,
                "{}: {what} off the analytic solution by {e:e}",
                c.name
            );
            worst = worst.max(*e);
        }
    }
    println!(
        "knee-only analytic comparison on {compared} states, worst relative error {worst:.2e}"
    );
    assert!(compared >= 10, "only {compared} states qualified");
}

/// The contact rows follow the foot: flat within the roll angle (the heel frame's x, z and
/// angle rows), over the heel when the toe is up and over the toe when the heel is up (that
/// point's x, z rows, no angle row) — checked against the model's frame Jacobians at posed
/// states.
#[test]
fn contact_rows_follow_the_rolling_foot() {
    let (model, frames, _) = common::setup();
    for (phi, want) in [
        (0.0, FootContact::Flat),
        (0.8 * ROLL_ANGLE, FootContact::Flat),
        (0.2, FootContact::Heel),
        (-0.3, FootContact::Toe),
    ] {
        // Thigh 0.1 rad, knee 0.3 rad, the ankle setting the foot's angle to φ.
        let (p, k) = (0.1, 0.3);
        let q = Vec5::from([0.0, 0.85, p, k, k - p + phi]);
        let qd = Vec5::from([1.0, 0.1, -0.5, 0.4, 0.2]);
        let t = model.terms(&q, &qd, &frames).unwrap();
        assert!((t.heel.pose.angle - phi).abs() < 1e-12);
        assert_eq!(FootContact::of_angle(t.heel.pose.angle), want);
        let (j, jd) = contact_rows(&t);
        let point = match want {
            FootContact::Toe => &t.toe,
            _ => &t.heel,
        };
        for c in 0..N_DOF {
            assert_eq!(j[(0, c)], point.jacobian[(0, c)]);
            assert_eq!(j[(1, c)], point.jacobian[(1, c)]);
            let angle_row = if want == FootContact::Flat {
                point.jacobian[(2, c)]
            } else {
                0.0
            };
            assert_eq!(j[(2, c)], angle_row);
        }
        assert_eq!((jd[0], jd[1]), (point.jdot_qdot[0], point.jdot_qdot[1]));
    }
}

#[test]
fn clf_condition_holds_at_the_solution() {
    // Default weights (the controller's), plain and with the ESS term, both output sets.
    for (ess, outputs) in [
        (None, StanceOutputs::Knee),
        (Some(1.0), StanceOutputs::Knee),
        (None, StanceOutputs::KneeAnkle),
        (Some(1.0), StanceOutputs::KneeAnkle),
    ] {
        for c in cases() {
            // A rolling foot has two contact rows: κ lets force errors reach the outputs
            // more, the ESS margin grows (to ~1e5 here) and Clarabel can hit its iteration
            // cap on the two-output form (the large-margin problem of
            // `large_ess_margin_is_still_solved`): the ESS rows are checked with a flat foot.
            if ess.is_some() && !c.flat() {
                continue;
            }
            let cfg = IdClfQpConfig {
                ess_eps_bar: ess,
                settings: settings(),
                outputs,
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
fn kappa(c: &Case) -> Mat5 {
    let t = &c.terms;
    let (jc, _) = c.contact();
    let mut k = SMatrix::<f64, 8, 8>::zeros();
    k.fixed_view_mut::<5, 5>(0, 0).copy_from(&t.mass_matrix);
    k.fixed_view_mut::<5, 3>(0, 5).copy_from(&(-jc.transpose()));
    k.fixed_view_mut::<3, 5>(5, 0).copy_from(&jc);
    // A rolling foot has no angle row: its multiplier is free of the dynamics, pin it to 0.
    if !c.flat() {
        k[(7, 7)] = 1.0;
    }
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
    let mut flat = 0;
    // Flat-foot states only: see `clf_condition_holds_at_the_solution`.
    for c in cases().into_iter().filter(Case::flat) {
        flat += 1;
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
        let e = (lg_v * o.jacobian * kappa(&c)).norm_squared() / eps_bar;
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
    println!("ESS ε̄ = {eps_bar}: row tightened on {tightened} of {flat} flat-foot states");
    assert!(flat >= 15, "only {flat} flat-foot states recorded");
    assert!(
        4 * tightened >= 3 * flat,
        "only {tightened} of {flat} states tightened"
    );
}

#[test]
#[ignore = "known problem: Clarabel reports PrimalInfeasible for this always-feasible QP when the ESS margin is large (ε̄ ≤ 0.01); see the qpfix report"]
fn large_ess_margin_is_still_solved() {
    // The QP is feasible for every data: q̈ is free (D invertible), u inside its box, λ free,
    // and ζ ≥ 0 unbounded above satisfies the CLF row. A primal-infeasibility certificate
    // would need y ≥ 0 on the CLF row and on ζ ≥ 0 with −y_clf − y_ζ = 0 (the ζ column),
    // so y_clf = 0: none exists. Yet with ε̄ = 0.01 / 0.001 (margins 1e5–1e9) Clarabel stops
    // with PrimalInfeasible on many of the recorded states (7–32 of 40 in an earlier fixture).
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
