//! Fusion against the simulator's truth: the shipped plant walks under the sim-plant tests'
//! PD harness with the shipped configuration's sensor noise, bias and delay, and the fused
//! base (x, z, pitch) is compared with `sim/truth` of the same cycle.

use crate::plant_common;

use std::path::Path;

use plant_common::{GAIT, PERIOD_NS, PdHarness, URDF};
use stance_config::{BinarySearch, FusionSettings, SimConfig};
use stance_fusion::FusionStage;
use stance_gait::{BuildOptions, build_from_gait_csv};
use stance_model::Model;
use stance_msgs::{Domain, state_valid};
use stance_plant::Plant;

/// `[sim]` of the shipped `config/sim.toml`: realistic sensors (noise, bias, delay).
fn shipped_sim() -> SimConfig {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config");
    // Every process binary stands in as /bin/sh and nothing is recorded: only [sim] is wanted.
    let text = stance_testkit::with_stand_in_binaries(
        &std::fs::read_to_string(dir.join("sim.toml")).unwrap(),
        "/bin/sh",
    );
    let cfg =
        stance_config::load_str(&dir.join("sim.toml"), &text, &BinarySearch::default()).unwrap();
    cfg.sim.unwrap()
}

#[test]
fn fused_base_tracks_the_truth_over_a_walk() {
    let sim = shipped_sim();
    assert!(sim.sensors.groups.iter().any(|g| g.noise > 0.0));

    let mut plant = Plant::from_texts(URDF, GAIT, &sim, PERIOD_NS).unwrap();
    let harness = PdHarness::new();
    let (gait, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
    let model = Model::from_urdf_str(URDF).unwrap();
    let mut stage = FusionStage::new(model, &gait, &FusionSettings::default()).unwrap();
    // Per cycle: (fused − true) x, z, pitch, and whether the true foot is flat on the ground
    // in a stance both agree on.
    let mut errs: Vec<([f64; 3], bool)> = vec![];
    for _ in 0..6000 {
        let raw = plant.sense().unwrap();
        let state = stage.step(&raw, 0);
        let torque = harness.torque(&plant);
        let truth = *plant.step(torque).unwrap();
        assert_eq!(state.header.seq, truth.header.seq);
        assert_eq!(state.header.stamp_ns, truth.header.stamp_ns);
        if state.valid & state_valid::BASE_POSITION == 0 {
            continue;
        }
        let stance = Domain::Stance.to_raw();
        let foot_angle = truth.q[2] - truth.q[3] + truth.q[4];
        let flat = state.domain == stance && truth.domain == stance && foot_angle.abs() < 0.05;
        errs.push((
            [
                state.q[0] - truth.q[0],
                state.q[1] - truth.q[1],
                state.q[2] - truth.q[2],
            ],
            flat,
        ));
    }
    let pitch = errs.iter().map(|e| e.0[2].abs()).fold(0.0, f64::max);
    let z_flat = errs
        .iter()
        .filter(|e| e.1)
        .map(|e| e.0[1].abs())
        .fold(0.0, f64::max);
    // x is relative (re-anchored under the estimate at every heel strike): compare its
    // change over each flat-foot segment.
    let mut x_flat: f64 = 0.0;
    let mut start = None;
    for e in &errs {
        match (e.1, start) {
            (true, None) => start = Some(e.0[0]),
            (true, Some(s)) => x_flat = x_flat.max((e.0[0] - s).abs()),
            (false, _) => start = None,
        }
    }
    let n_flat = errs.iter().filter(|e| e.1).count();
    // Measured (seed 1, 6 s, 2026-12-17): pitch 0.0080 rad, z 0.0043 m, x 0.0054 m over 1966
    // flat-foot cycles of 5919. In flat-foot stance the encoders give the pitch exactly; the
    // rest is the gyro carrying it through the rockers and swing, and the sole's ~3 mm
    // compression, which the kinematics (a rigid sole on level ground) do not know: it
    // shows in z. The bounds: the 0.02 rad for the pitch; a sinkage-sized 1 cm for z
    // and x. (With the accelerometer correcting while walking, as before the flat-foot
    // kinematics, the pitch was 0.114 rad off; a pitch sign error or a base off by the
    // ankle-to-hip offset breaks these by far.)
    eprintln!(
        "fused − true: pitch {pitch:.4} rad; flat-foot stance: z {z_flat:.4} m, x change {x_flat:.4} m ({n_flat} of {} cycles)",
        errs.len()
    );
    assert!(
        errs.len() > 5900,
        "base valid in only {} cycles",
        errs.len()
    );
    // A third of the cycles: the flat part of ~60 % stance.
    assert!(n_flat > 1800, "only {n_flat} flat-foot stance cycles");
    assert!(pitch < 0.02, "pitch error {pitch} rad");
    assert!(z_flat < 0.01, "z error in flat-foot stance {z_flat} m");
    assert!(x_flat < 0.01, "x drift within flat-foot stance {x_flat} m");
}
