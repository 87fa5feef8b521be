//! Non-finite or stale raw samples give a state with cleared bits and zeros, never a
//! non-finite number, and are counted; the header is carried through.

use crate::plant_common;

use stance_config::FusionSettings;
use stance_fusion::{FusionStage, is_usable};
use stance_gait::{BuildOptions, build_from_gait_csv};
use stance_model::Model;
use stance_msgs::{Role, State, state_valid};

fn all_finite(s: &State) -> bool {
    s.q.iter()
        .chain(&s.qd)
        .chain(&s.ground_reaction)
        .chain(&s.socket_wrench)
        .chain([&s.tau, &s.tau_dot])
        .all(|v| v.is_finite())
}

#[test]
fn nan_and_stale_samples_clear_bits_and_are_counted() {
    let mut plant = plant_common::plant(&plant_common::walking());
    let harness = plant_common::PdHarness::new();
    let (gait, _) = build_from_gait_csv(plant_common::GAIT, &BuildOptions::default()).unwrap();
    let model = Model::from_urdf_str(plant_common::URDF).unwrap();
    let mut stage = FusionStage::new(model, &gait, &FusionSettings::default()).unwrap();
    let mut usable = 0;
    for k in 0..400u64 {
        let mut raw = plant.sense().unwrap();
        raw.header.origin_ns = 1_000_000_000 + k;
        let corrupt = k >= 300 && k % 10 == 0;
        if corrupt {
            raw.imu.angular_rate[1] = f64::NAN;
            raw.joints[0].velocity = f64::INFINITY;
        }
        let s = stage.step(&raw, 77);
        assert!(all_finite(&s), "cycle {k}: {s:?}");
        // The header: the raw sample's seq, origin and stamp, fusion's role, our publish time.
        assert_eq!(
            (s.header.seq, s.header.origin_ns, s.header.stamp_ns),
            (raw.header.seq, raw.header.origin_ns, raw.header.stamp_ns)
        );
        assert_eq!(
            (s.header.role(), s.header.publish_ns),
            (Some(Role::Fusion), 77)
        );
        if corrupt {
            assert_eq!(s.valid & state_valid::PITCH, 0, "cycle {k}");
            assert!(!is_usable(&s));
            assert_eq!(s.q[2], 0.0);
        }
        usable += u32::from(is_usable(&s));
        // The base is anchored after the first stance dwell (80 ms); from then on every
        // clean sample gives a usable state.
        if k >= 100 && !corrupt {
            assert!(is_usable(&s), "cycle {k}: {:#x}", s.valid);
        }
        let t = harness.torque(&plant);
        plant.step(t).unwrap();
    }
    assert!(usable >= 290, "only {usable} usable states");
    let before = stage.unusable();
    assert!(before >= 10, "{before}");
    // A repeated sample (same stamp) is rejected whole.
    let raw = plant.sense().unwrap();
    let _ = stage.step(&raw, 0);
    let again = stage.step(&raw, 0);
    assert_eq!(again.valid, 0);
    assert!(all_finite(&again));
    assert_eq!(stage.counters().rejected_time, 1);
    assert_eq!(stage.unusable(), before + 1);
}

#[test]
fn a_restarted_cycle_owner_is_followed_after_a_few_stale_samples() {
    let (gait, _) = build_from_gait_csv(plant_common::GAIT, &BuildOptions::default()).unwrap();
    let model = Model::from_urdf_str(plant_common::URDF).unwrap();
    let mut stage = FusionStage::new(model, &gait, &FusionSettings::default()).unwrap();
    let harness = plant_common::PdHarness::new();
    let run = |stage: &mut FusionStage, cycles: u64| -> Vec<State> {
        let mut plant = plant_common::plant(&plant_common::walking());
        (0..cycles)
            .map(|_| {
                let s = stage.step(&plant.sense().unwrap(), 0);
                let t = harness.torque(&plant);
                plant.step(t).unwrap();
                s
            })
            .collect()
    };
    let first = run(&mut stage, 300);
    assert!(is_usable(&first[299]));
    // The same plant again from t = 0: the first samples do not advance, then fusion starts
    // afresh and follows the new run.
    let second = run(&mut stage, 300);
    assert_eq!(stage.restarts(), 1);
    assert_eq!(
        stage.counters().rejected_time,
        u64::from(stance_fusion::RESTART_AFTER)
    );
    assert!(second[..2].iter().all(|s| s.valid == 0));
    assert!(is_usable(&second[299]));
}
