//! The per-cycle plant step (sense + step) allocates nothing after warm-up.

use stance_config::{FaultConfig, FaultKind, SensorGroup, SimConfig};
use stance_sim_plant::Plant;

#[global_allocator]
static GLOBAL: stance_testkit::CountingAllocator = stance_testkit::CountingAllocator;

#[test]
fn a_cycle_allocates_nothing_after_warm_up() {
    let mut cfg = SimConfig::default();
    cfg.sensors.groups[SensorGroup::Insole.index()].delay_cycles = 3;
    cfg.sensors.groups[SensorGroup::Gyro.index()].noise = 0.01;
    cfg.faults = vec![
        FaultConfig {
            kind: FaultKind::Dropout(SensorGroup::Accel),
            start_s: 0.05,
            duration_s: 0.1,
        },
        FaultConfig {
            kind: FaultKind::LoadCellOffset { fraction: -0.1 },
            start_s: 0.1,
            duration_s: 0.1,
        },
    ];
    let mut p = Plant::from_texts(
        include_str!("../../../config/model/prosthesis.urdf"),
        include_str!("../../../config/gait/winter_gait_angles.csv"),
        &cfg,
        1_000_000,
    )
    .unwrap();
    for _ in 0..10 {
        p.sense().unwrap();
        p.step([1.0, -1.0]).unwrap();
    }
    let n = stance_testkit::allocations_in(|| {
        for _ in 0..300 {
            std::hint::black_box(p.sense().unwrap());
            std::hint::black_box(p.step([1.0, -1.0]).unwrap());
        }
    });
    assert_eq!(n, 0, "allocations in 300 cycles");
}
