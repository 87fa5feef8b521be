//! Contact and terrain sanity, sensor noise / bias / delay, every fault type as it shows in
//! the published readings, torque clamping and the interaction-force projection.

#![allow(clippy::needless_range_loop)]

use crate::common;

use common::*;
use stance_msgs::{SensorsRaw, sensor_valid};
use stance_plant::Plant;
use stance_plant::config::{
    FaultConfig, FaultJoint, FaultKind, SensorGroup, SensorNoise, SimConfig, TerrainKind,
};
use stance_plant::sensors::{ALL_VALID, group_bits};

/// Runs standing with locked joints for `n` cycles, returning readings and plant.
fn stand(cfg: &SimConfig, n: usize) -> (Vec<SensorsRaw>, Plant) {
    let mut p = plant(cfg);
    let mut out = Vec::with_capacity(n);
    for _ in 0..n {
        out.push(p.sense().unwrap());
        let tau = lock(&p, [0.0, 0.0]);
        p.step(tau).unwrap();
    }
    (out, p)
}

#[test]
fn sand_sinks_deeper_than_the_rigid_floor_under_the_same_load() {
    let depth = |t: TerrainKind| {
        let (_, p) = stand(&standing(t), 2500);
        let d = p.penetration();
        d[0].max(d[1])
    };
    let (rigid, sand) = (depth(TerrainKind::Rigid), depth(TerrainKind::Sand));
    // The floor's contact is the shoe's sole on concrete: a few millimetres.
    assert!(rigid > 0.0 && rigid < 4e-3, "rigid floor sinkage {rigid} m");
    assert!(sand > 5.0 * rigid, "sand {sand} m vs rigid {rigid} m");
}

fn mean_std(xs: &[f64]) -> (f64, f64) {
    let m = xs.iter().sum::<f64>() / xs.len() as f64;
    let v = xs.iter().map(|x| (x - m).powi(2)).sum::<f64>() / xs.len() as f64;
    (m, v.sqrt())
}

#[test]
fn noise_and_bias_have_the_configured_statistics() {
    let mut cfg = standing(TerrainKind::Rigid);
    cfg.sensors.groups[SensorGroup::JointVelocity.index()] = SensorNoise {
        noise: 0.1,
        bias: 0.05,
        delay_cycles: 0,
    };
    let mut p = plant(&cfg);
    let mut err = Vec::new();
    for _ in 0..20_000 {
        let r = p.sense().unwrap();
        let (_, qd) = p.state();
        err.push(r.joints[0].velocity - qd[3]);
        let tau = lock(&p, [0.0, 0.0]);
        p.step(tau).unwrap();
    }
    let (m, s) = mean_std(&err);
    assert!((m - 0.05).abs() < 0.005, "bias {m}");
    assert!((s - 0.1).abs() < 0.005, "noise {s}");
}

#[test]
fn encoders_are_quantised_to_14_bits_per_revolution() {
    let cfg = walking();
    let mut p = plant(&cfg);
    let step = std::f64::consts::TAU / 16384.0;
    for _ in 0..500 {
        let r = p.sense().unwrap();
        let (q, _) = p.state();
        for j in 0..2 {
            let x = r.joints[j].position / step;
            assert!((x - x.round()).abs() < 1e-6, "{x} not a whole count");
            assert!((r.joints[j].position - q[3 + j]).abs() <= 0.5 * step + 1e-12);
        }
        p.step([0.0; 2]).unwrap();
    }
}

#[test]
fn a_delayed_group_reads_what_the_undelayed_one_read_d_cycles_earlier() {
    let base = walking();
    let mut delayed = base.clone();
    delayed.sensors.groups[SensorGroup::LoadCell.index()].delay_cycles = 5;
    let (mut a, mut b) = (plant(&base), plant(&delayed));
    let (mut ra, mut rb) = (Vec::new(), Vec::new());
    for _ in 0..200 {
        ra.push(a.sense().unwrap());
        rb.push(b.sense().unwrap());
        a.step([0.0; 2]).unwrap();
        b.step([0.0; 2]).unwrap();
    }
    for k in 0..5 {
        assert_eq!(rb[k].valid & sensor_valid::LOAD_CELL, 0, "cycle {k}");
    }
    for k in 5..200 {
        assert_eq!(rb[k].load_cell, ra[k - 5].load_cell, "cycle {k}");
        assert_eq!(rb[k].joints, ra[k].joints, "other groups are not delayed");
        assert_eq!(rb[k].valid, ALL_VALID);
    }
}

fn with_fault(kind: FaultKind) -> SimConfig {
    let mut cfg = walking();
    cfg.faults = vec![FaultConfig {
        kind,
        start_s: 0.2,
        duration_s: 0.1,
    }];
    cfg
}

/// Readings of the faulty run and of the same run without faults (same seed).
fn paired(kind: FaultKind, n: usize) -> (Vec<SensorsRaw>, Vec<SensorsRaw>, Vec<[f64; 5]>) {
    let (mut f, mut c) = (plant(&with_fault(kind)), plant(&walking()));
    let pd = PdHarness::new();
    let (mut rf, mut rc, mut qf) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..n {
        rf.push(f.sense().unwrap());
        rc.push(c.sense().unwrap());
        let (tf, tc) = (pd.torque(&f), pd.torque(&c));
        qf.push(f.step(tf).unwrap().q);
        c.step(tc).unwrap();
    }
    (rf, rc, qf)
}

fn in_window(k: usize) -> bool {
    (200..300).contains(&k)
}

#[test]
fn dropout_clears_the_validity_bit_only_in_its_window() {
    let (rf, _, _) = paired(FaultKind::Dropout(SensorGroup::Gyro), 400);
    for (k, r) in rf.iter().enumerate() {
        let valid = r.valid & group_bits(SensorGroup::Gyro) != 0;
        assert_eq!(valid, !in_window(k), "cycle {k}");
        assert_eq!(r.valid | group_bits(SensorGroup::Gyro), ALL_VALID);
    }
}

#[test]
fn a_nan_burst_reads_nan_in_its_window() {
    let (rf, rc, _) = paired(FaultKind::NanBurst(SensorGroup::LoadCell), 400);
    for (k, (f, c)) in rf.iter().zip(&rc).enumerate() {
        if in_window(k) {
            assert!(f.load_cell.iter().all(|x| x.is_nan()), "cycle {k}");
        } else {
            assert_eq!(f.load_cell, c.load_cell, "cycle {k}");
        }
    }
}

#[test]
fn a_zero_reading_reads_zero_and_stays_valid_in_its_window() {
    let (rf, rc, _) = paired(FaultKind::ZeroReading(SensorGroup::Insole), 400);
    for (k, (f, c)) in rf.iter().zip(&rc).enumerate() {
        assert_eq!(f.valid, ALL_VALID, "cycle {k}: the bits are the sensor's");
        if in_window(k) {
            assert!(f.insole.cells.iter().all(|x| *x == 0.0), "cycle {k}");
            assert_eq!(f.insole.total, 0.0, "cycle {k}");
            assert_eq!(
                f.load_cell, c.load_cell,
                "cycle {k}: other groups untouched"
            );
        } else {
            assert_eq!(f.insole, c.insole, "cycle {k}");
        }
    }
    // The walk loads the insole in the window: the fault changed something.
    assert!(rc[200..300].iter().any(|c| c.insole.total > 100.0));
}

#[test]
fn a_stuck_encoder_holds_while_the_joint_moves() {
    let (rf, rc, qf) = paired(FaultKind::StuckEncoder(FaultJoint::Knee), 400);
    let held = rf[200].joints[0].position;
    assert_eq!(held, rf[199].joints[0].position);
    for k in 200..300 {
        assert_eq!(rf[k].joints[0].position, held, "cycle {k}");
    }
    let moved = qf[200..300]
        .iter()
        .map(|q| q[3])
        .fold(0.0f64, |m, x| m.max((x - qf[200][3]).abs()));
    assert!(moved > 0.01, "the knee moved {moved} rad while stuck");
    // Unstuck afterwards: the ankle was never affected.
    assert_eq!(rf[350].joints[1].position, rc[350].joints[1].position);
}

#[test]
fn a_load_cell_offset_is_the_fraction_of_its_minimum() {
    let (rf, rc, _) = paired(FaultKind::LoadCellOffset { fraction: -0.1 }, 400);
    // Minimum of each axis over the readings up to the one the fault starts at (the running
    // minimum takes each reading before the offset is frozen; both runs agree there).
    let mut lo = [f64::INFINITY; 6];
    for r in &rc[..=200] {
        for i in 0..6 {
            lo[i] = lo[i].min(r.load_cell[i]);
        }
    }
    for i in [0, 2, 4] {
        let offset = rf[250].load_cell[i] - rc[250].load_cell[i];
        assert!(
            (offset - (-0.1 * lo[i])).abs() < 1e-9 * (1.0 + lo[i].abs()),
            "axis {i}: {offset} vs {}",
            -0.1 * lo[i]
        );
        assert_eq!(rf[350].load_cell[i], rc[350].load_cell[i]);
    }
}

#[test]
fn a_torque_disturbance_moves_the_joint_but_not_the_reported_motor_torque() {
    let mut cfg = standing(TerrainKind::Rigid);
    let window = FaultConfig {
        kind: FaultKind::TorqueDisturbance {
            joint: FaultJoint::Knee,
            torque: 30.0,
        },
        start_s: 1.0,
        duration_s: 0.5,
    };
    let (_, calm) = stand(&cfg, 1400);
    cfg.faults = vec![window];
    let (_, pushed) = stand(&cfg, 1400);
    // 30 N·m of flexion against a 400 N·m/rad lock: at most 0.075 rad more flexion if the
    // lock alone resisted; the grounded foot and the human's impedance take a share.
    let dq = pushed.state().0[3] - calm.state().0[3];
    assert!(dq > 0.02 && dq < 0.1, "knee flexed {dq} rad more");
    let applied = pushed.truth().applied_torque[0];
    let (q, qd) = pushed.state();
    assert!(
        (applied - (400.0 * -q[3] - 3.0 * qd[3])).abs() < 5.0,
        "{applied}"
    );
}

#[test]
fn commands_are_clamped_to_the_urdf_effort_limits() {
    let mut p = plant(&walking());
    assert_eq!(p.effort_limits(), [80.0, 120.0]);
    p.sense().unwrap();
    let t = p.step([1000.0, -1000.0]).unwrap();
    assert_eq!(t.applied_torque, [80.0, -120.0]);
    p.sense().unwrap();
    let t = p.step([f64::NAN, 12.5]).unwrap();
    assert_eq!(t.applied_torque, [0.0, 12.5]);
}

#[test]
fn the_interaction_force_is_the_socket_wrench_through_the_socket_jacobian() {
    let mut p = plant(&walking());
    let socket = p.model().frame("socket").unwrap();
    for _ in 0..300 {
        p.sense().unwrap();
        let t = *p.step([0.0; 2]).unwrap();
        let q = stance_model::Coords::<5>::from(t.q);
        let j = p.model().frame_jacobian(&q, socket).unwrap();
        let w = nalgebra::Vector3::from(t.interaction_wrench);
        let jt = j.transpose() * w;
        for i in 0..5 {
            assert!((jt[i] - t.interaction_joint[i]).abs() < 1e-9 * (1.0 + jt[i].abs()));
        }
        // The socket is on the thigh: the human exerts no torque at the knee or ankle.
        assert_eq!(t.interaction_joint[3], 0.0);
        assert_eq!(t.interaction_joint[4], 0.0);
    }
}

#[test]
fn a_plant_built_in_code_is_held_to_the_rules_of_the_file() {
    use stance_plant::SetupError;
    use stance_plant::config::limits::SimTable;
    // A frictionless floor is a file's value away (friction 0 is allowed); a negative one is
    // not, from a file or from code.
    let mut cfg = common::walking();
    cfg.terrains[TerrainKind::Rigid.index()].friction = -0.1;
    match Plant::from_texts(common::URDF, common::GAIT, &cfg, common::PERIOD_NS) {
        Err(SetupError::Limit(e)) => {
            assert_eq!(e.table, SimTable::Terrain(TerrainKind::Rigid));
            assert_eq!(e.error.field, "friction");
        }
        Err(other) => panic!("refused for another reason: {other}"),
        Ok(_) => panic!("a negative friction coefficient was accepted"),
    }
    cfg.terrains[TerrainKind::Rigid.index()].friction = 0.0;
    assert!(Plant::from_texts(common::URDF, common::GAIT, &cfg, common::PERIOD_NS).is_ok());
}
