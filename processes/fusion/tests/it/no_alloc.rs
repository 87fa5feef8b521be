//! `FusionStage::step` allocates nothing (counting global allocator on this thread), on good
//! and on corrupted input.

use crate::plant_common;

use stance_config::FusionSettings;
use stance_fusion::FusionStage;
use stance_gait::{BuildOptions, build_from_gait_csv};
use stance_model::Model;
use stance_testkit::allocations_in;

#[test]
fn a_fusion_step_allocates_nothing() {
    let mut plant = plant_common::plant(&plant_common::walking());
    let harness = plant_common::PdHarness::new();
    let mut raws = Vec::with_capacity(2000);
    for k in 0..2000u64 {
        let mut raw = plant.sense().unwrap();
        if k % 97 == 0 {
            raw.joints[1].position = f64::NAN;
        }
        if k % 131 == 0 {
            raw.header.stamp_ns = 0; // time going backwards
        }
        if (1500..1503).contains(&k) {
            raw.header.stamp_ns = 1; // a restarted cycle owner: the filters start afresh
        }
        raws.push(raw);
        let t = harness.torque(&plant);
        plant.step(t).unwrap();
    }
    let (gait, _) = build_from_gait_csv(plant_common::GAIT, &BuildOptions::default()).unwrap();
    let model = Model::from_urdf_str(plant_common::URDF).unwrap();
    // The counter works: set-up allocates.
    assert!(allocations_in(|| drop(Model::<5>::from_urdf_str(plant_common::URDF))) > 0);
    let mut stage = FusionStage::new(model, &gait, &FusionSettings::default()).unwrap();
    let mut acc = 0.0;
    let n = allocations_in(|| {
        for (i, raw) in raws.iter().enumerate() {
            let s = stage.step(raw, i as u64);
            acc += s.q[0] + s.tau;
        }
    });
    assert_eq!(n, 0, "fusion steps allocated {n} times");
    assert!(acc.is_finite());
    assert!(stage.counters().rejected_time > 0 && stage.counters().invalid_joints > 0);
    assert_eq!(stage.restarts(), 1);
}
