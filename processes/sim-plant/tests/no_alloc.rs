//! The per-cycle plant step (sense + step) allocates nothing after warm-up.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

use stance_config::{FaultConfig, FaultKind, SensorGroup, SimConfig};
use stance_sim_plant::Plant;

struct Counting;

thread_local! {
    static COUNT: Cell<u64> = const { Cell::new(0) };
}

// SAFETY: forwards to the system allocator; only counts on the current thread.
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        COUNT.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: same contract as the caller's.
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        COUNT.with(|c| c.set(c.get() + 1));
        // SAFETY: same contract as the caller's.
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static ALLOC: Counting = Counting;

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
    let before = COUNT.with(Cell::get);
    for _ in 0..300 {
        std::hint::black_box(p.sense().unwrap());
        std::hint::black_box(p.step([1.0, -1.0]).unwrap());
    }
    let after = COUNT.with(Cell::get);
    assert_eq!(after - before, 0, "allocations in 300 cycles");
}
