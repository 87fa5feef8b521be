//! The residual estimate against the simulator's truth in a noiseless walk.
//!
//! The plant walks under the sim-plant tests' PD harness. Each cycle k the stage gets a
//! `state` built from the plant's TRUE q, q̇ at t_k (no fusion, no sensor), and a `command`
//! of seq k holding the torque the plant applied over [t_k, t_k+1) and, as the constraint
//! force, the plant's own generalized force at t_k besides motor and human (ground contact,
//! joint friction; `Plant::environment_generalized`). The estimate F̂_k−1 published at k
//! must then be the true interaction force of cycle k−1: its mean over the cycle's
//! sub-steps (`Plant::interaction_generalized_mean`), which is what the velocity difference
//! over the cycle sees — `sim/truth`'s `interaction_joint` samples it at t_k, and the human's
//! force changes by tens of N within a cycle at heel strike.

use crate::plant_common;

use plant_common::{PdHarness, plant, walking};
use stance_config::ForceConfig;
use stance_force_est::ForceStage;
use stance_model::Model;
use stance_msgs::{Command, CommandMode, Header, N_DOF, Role, SimTruth, State, state_valid};

fn state_of(k: u64, q: [f64; N_DOF], qd: [f64; N_DOF]) -> State {
    let mut header = Header::new(k, 5_000_000_000 + k * 1_000_000, Role::Fusion);
    header.stamp_ns = k * plant_common::PERIOD_NS;
    State {
        header,
        q,
        qd,
        valid: state_valid::FOR_CONTROL,
        domain: stance_msgs::Domain::Stance.to_raw(),
        ..State::default()
    }
}

fn command_of(seq: u64, torque: [f64; 2], constraint: [f64; N_DOF]) -> Command {
    Command {
        header: Header::new(seq, 0, Role::Controller),
        torque,
        constraint_force: constraint,
        mode: CommandMode::Torque.to_raw(),
        ..Command::default()
    }
}

/// Per-DoF max |F̂ − F| and max |F| over a walk, for a stage fed commands labelled with
/// `seq + label_shift` (0: correct; 1: one cycle late).
fn walk(label_shift: u64, negate: bool) -> ([f64; N_DOF], [f64; N_DOF], [f64; N_DOF], usize) {
    let mut p = plant(&walking());
    let harness = PdHarness::new();
    let model = Model::from_urdf_str(plant_common::URDF).unwrap();
    let mut stage = ForceStage::new(model, &ForceConfig::default(), true).unwrap();
    let mut truths: Vec<[f64; N_DOF]> = Vec::new();
    let (mut err, mut mag, mut sq) = ([0.0f64; N_DOF], [0.0f64; N_DOF], [0.0f64; N_DOF]);
    let mut compared = 0;
    for k in 0..4000u64 {
        let (q, qd) = p.state();
        let force = stage.step(&state_of(k, q.into(), qd.into()), 0);
        assert_eq!(force.header.seq, k);
        if k >= 1 {
            assert_eq!(force.estimate_seq, k - 1);
        }
        if force.valid == 1 {
            let truth = &truths[force.estimate_seq as usize];
            for i in 0..N_DOF {
                // Skip the first 50 ms: the harness starts the leg off its reference.
                if k > 50 {
                    let e = (force.joint_force[i] - truth[i]).abs();
                    err[i] = err[i].max(e);
                    sq[i] += e * e;
                    mag[i] = mag[i].max(truth[i].abs());
                }
            }
            compared += 1;
        }
        let torque = harness.torque(&p);
        let truth: SimTruth = *p.step(torque).unwrap();
        truths.push(p.interaction_generalized_mean().into());
        let mut env: [f64; N_DOF] = p.environment_generalized().into();
        if negate {
            env.iter_mut().for_each(|v| *v = -*v);
        }
        stage.on_command(&command_of(k + label_shift, truth.applied_torque, env));
    }
    let rms = sq.map(|v| (v / (compared.max(51) - 50) as f64).sqrt());
    (err, mag, rms, compared)
}

/// Tolerances on the max and the RMS of |F̂ − F| per DoF (N, N, N·m, N·m, N·m).
///
/// Measured (4 s of walking, seed-free: no noise): max [1.1, 4.7, 1.2, 0.44, 0.15], RMS
/// [0.18, 0.38, 0.074, 0.018, 0.009], for true forces up to [184, 628, 117, 0, 0] (the human
/// acts on the base only: the joint rows are pure estimator error). What is left is the
/// residual's D(q) and H(q, q̇) taken at t_k where the plant's 10 sub-steps move through the
/// cycle. A one-cycle misalignment (command k paired with [t_k−1, t_k)) gives max [259, 289,
/// 307, 156, 21], RMS [9.2, 12, 9.4, 5.3, 0.96]; a negated constraint term is further off
/// still: both far outside.
const MAX_TOL: [f64; N_DOF] = [3.0, 10.0, 3.0, 1.0, 0.5];
const RMS_TOL: [f64; N_DOF] = [0.5, 1.0, 0.25, 0.05, 0.03];

fn within(err: &[f64; N_DOF], rms: &[f64; N_DOF]) -> bool {
    (0..N_DOF).all(|i| err[i] < MAX_TOL[i] && rms[i] < RMS_TOL[i])
}

#[test]
fn the_residual_estimate_is_the_true_interaction_force_in_a_noiseless_walk() {
    let (err, mag, rms, n) = walk(0, false);
    eprintln!("F̂ − F: max {err:.3?}, RMS {rms:.4?}; max |F| {mag:.1?}; {n} estimates");
    assert!(n >= 3990, "only {n} valid estimates");
    // The walk loads the base: a test against a zero force would prove nothing.
    assert!(mag[1] > 300.0 && mag[0] > 100.0, "{mag:?}");
    assert!(within(&err, &rms), "max {err:?}, RMS {rms:?}");
    // The tolerances catch the mistakes they are meant to catch.
    let (err1, _, rms1, _) = walk(1, false);
    assert!(!within(&err1, &rms1) && (0..3).all(|i| rms1[i] > 3.0 * RMS_TOL[i]));
    let (err2, _, rms2, _) = walk(0, true);
    assert!(!within(&err2, &rms2) && (0..3).all(|i| rms2[i] > 3.0 * RMS_TOL[i]));
}
