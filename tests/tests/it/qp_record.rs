//! Records ID-CLF-QP instances from the one-thread closed loop, for the independent-solver
//! test of `stance-control` (`shared/control/tests/it/independent_solver.rs`).
//!
//! Not a test of anything by itself (hence `#[ignore]`): it regenerates the committed
//! fixture `shared/control/tests/fixtures/qp_instances.json`. Regenerate with
//!
//! ```text
//! cargo test -p stance-tests --test it qp_record:: -- --ignored
//! python3 scripts/qp_fixtures.py        # the reference solutions (needs cvxpy)
//! ```
//!
//! Per instance: the dense QP data exactly as the controller last wrote it (P as a full
//! symmetric matrix, q, A_eq, b_eq, A_ineq, b_ineq, per-variable bounds with `null` for
//! none), the controller's own solution x = (q̈, u, λ, ζ) from `last_solution()`, its status
//! and objective, and the state the QP was built at (q, q̇, the force term used) so that
//! other tests can rebuild the QP from the model. The law runs the controller's settings
//! without their wall-clock limit so that the run is deterministic.

use serde_json::{Value, json};
use stance_chain::{Chain, ChainOptions};
use stance_config::{SimClock, SimConfig};
use stance_control::idclf::IdClfQpConfig;
use stance_control::law::LawConfig;
use stance_msgs::{ControllerKind, ForceSource};
use stance_qp::{QpProblem, QpSettings, TUNED_MAX_ITER};

/// Walking time per variant (s): the loop settles into its gait after ~1 s.
const SECONDS: f64 = 8.0;
/// Skip the QP cycles of the first this many seconds (start-up transient).
const SKIP_S: f64 = 1.5;
/// Record every this many-th QP cycle.
const EVERY: usize = 20;
/// Instances per variant.
const PER_VARIANT: usize = 50;

fn dense(p: &QpProblem) -> Value {
    let n = p.n();
    let pm: Vec<Vec<f64>> = (0..n)
        .map(|i| (0..n).map(|j| p.p(i, j).unwrap_or(0.0)).collect())
        .collect();
    let a_eq: Vec<Vec<f64>> = (0..p.m_eq())
        .map(|r| (0..n).map(|c| p.a_eq(r, c).unwrap_or(0.0)).collect())
        .collect();
    let a_ineq: Vec<Vec<f64>> = (0..p.m_ineq())
        .map(|r| (0..n).map(|c| p.a_ineq(r, c).unwrap_or(0.0)).collect())
        .collect();
    json!({
        "n": n,
        "P": pm,
        "q": (0..n).map(|i| p.q(i).expect("q_i")).collect::<Vec<_>>(),
        "A_eq": a_eq,
        "b_eq": (0..p.m_eq()).map(|r| p.b_eq(r).expect("b_eq")).collect::<Vec<_>>(),
        "A_ineq": a_ineq,
        "b_ineq": (0..p.m_ineq()).map(|r| p.b_ineq(r).expect("b_ineq")).collect::<Vec<_>>(),
        "lower": (0..n).map(|i| p.lower(i)).collect::<Vec<_>>(),
        "upper": (0..n).map(|i| p.upper(i)).collect::<Vec<_>>(),
    })
}

fn record(kind: ControllerKind, source: ForceSource, out: &mut Vec<Value>) {
    let mut opts = ChainOptions::new(
        SimConfig {
            clock: SimClock::Lockstep,
            ..SimConfig::default()
        },
        LawConfig {
            kind,
            idclf: IdClfQpConfig {
                // The controller's settings without the wall-clock cap: with it, a solve
                // that loses the CPU for 0.5 ms fails, the law falls back and the run (and
                // so the fixture) depends on the machine's load.
                settings: QpSettings::Tuned {
                    max_iter: TUNED_MAX_ITER,
                    time_limit_s: f64::INFINITY,
                },
                // The committed fixture's rate form (shared/control/tests/it/independent_solver.rs
                // rebuilds its instances with it); change both together.
                rate_bound: stance_control::RateBound::LambdaMaxPEps,
                ess_eps_bar: (kind == ControllerKind::IdClfQpEss).then_some(1.0),
                ..IdClfQpConfig::default()
            },
            ..LawConfig::default()
        },
    );
    opts.force_source = source;
    // The shipped config/sim.toml's estimator: N = 2, joint velocities unfiltered.
    opts.residual.window = 2;
    opts.fusion.joints.velocity_cutoff_hz = 0.0;
    opts.residual.applied_cutoff_hz = None;
    let mut chain = Chain::new(&opts);
    let mut qp_cycles = 0usize;
    let mut taken = 0usize;
    let skip = (SKIP_S * 1000.0) as usize;
    for k in 0..(SECONDS * 1000.0) as usize {
        let r = chain.step();
        let law = chain.law();
        let Some(sol) = law.last_solution() else {
            continue;
        };
        if k < skip {
            continue;
        }
        qp_cycles += 1;
        if !qp_cycles.is_multiple_of(EVERY) || taken >= PER_VARIANT {
            continue;
        }
        taken += 1;
        let qp = law.qp().expect("the QP variant has a QP");
        let problem = qp.problem();
        let x: Vec<f64> = qp.raw_solution().to_vec();
        let force_used = (r.diag.force_source == source.to_raw()).then_some(r.force.joint_force);
        let mut inst = dense(problem);
        let obj = inst.as_object_mut().expect("object");
        obj.insert("variant".into(), json!(kind.to_string()));
        obj.insert("cycle".into(), json!(k));
        obj.insert("tau".into(), json!(r.diag.tau));
        obj.insert(
            "state".into(),
            // With the knee-only formulation the ankle torque (the ankle PD's) is an input of
            // the QP; the solution carries it unchanged.
            json!({ "q": r.state.q, "qd": r.state.qd, "force": force_used, "ankle_torque": sol.torque[1] }),
        );
        obj.insert(
            "rust".into(),
            json!({
                "x": x,
                "status": format!("{:?}", sol.qp.status),
                "objective": sol.qp.objective,
                "iterations": sol.qp.iterations,
                "v": sol.v,
                "v_dot": sol.v_dot,
                "bound": sol.bound,
                "ess_margin": sol.ess_margin,
            }),
        );
        out.push(inst);
    }
    println!(
        "{kind}: {qp_cycles} QP cycles after {SKIP_S} s, counters {:?}",
        chain.law().counters()
    );
    assert_eq!(
        taken, PER_VARIANT,
        "{kind}: only {taken} instances in {qp_cycles} QP cycles"
    );
}

/// The document with one instance per line (readable diffs, a few hundred kB).
fn one_instance_per_line(doc: &Value) -> String {
    let obj = doc.as_object().expect("object");
    let mut s = String::from("{\n");
    for (k, v) in obj.iter().filter(|(k, _)| *k != "instances") {
        s += &format!("  {}: {},\n", json!(k), v);
    }
    s += "  \"instances\": [\n";
    let list = obj["instances"].as_array().expect("array");
    for (i, inst) in list.iter().enumerate() {
        let sep = if i + 1 < list.len() { "," } else { "" };
        s += &format!("    {inst}{sep}\n");
    }
    s + "  ]\n}\n"
}

#[test]
#[ignore = "regenerates shared/control/tests/fixtures/qp_instances.json"]
fn record_qp_instances() {
    let _machine = stance_tests::machine::shared();
    let mut instances = Vec::new();
    record(
        ControllerKind::IdClfQpExact,
        ForceSource::Exact,
        &mut instances,
    );
    record(
        ControllerKind::IdClfQpEss,
        ForceSource::Estimated,
        &mut instances,
    );
    let doc = json!({
        "about": "ID-CLF-QP instances recorded from the one-thread closed loop (tests/tests/it/qp_record.rs); \
                  problem: min ½xᵀPx + qᵀx s.t. A_eq x = b_eq, A_ineq x ≤ b_ineq, lower ≤ x ≤ upper (null: none)",
        "regenerate": "cargo test -p stance-tests --test it qp_record:: -- --ignored",
        "variables": ["qdd_x", "qdd_z", "qdd_pitch", "qdd_knee", "qdd_ankle",
                      "u_knee", "u_ankle", "lambda_x", "lambda_z", "lambda_m", "zeta"],
        "every_qp_cycle": EVERY,
        "instances": instances,
    });
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../shared/control/tests/fixtures/qp_instances.json");
    std::fs::create_dir_all(path.parent().expect("dir")).expect("fixtures dir");
    std::fs::write(&path, one_instance_per_line(&doc)).expect("write fixture");
    println!("wrote {} instances to {}", PER_VARIANT * 2, path.display());
}
