//! One sim cycle (sense + step, default 10 sub-steps) of the plant under a joint PD, and
//! the lockstep speed of the plant alone as a multiple of real time.

use std::time::Instant;

use criterion::{Criterion, criterion_group, criterion_main};
use stance_plant::Plant;
use stance_plant::config::SimConfig;

const URDF: &str = include_str!("../../../config/model/prosthesis.urdf");
const GAIT: &str = include_str!("../../../config/gait/winter_gait_angles.csv");

fn plant() -> Plant {
    Plant::from_texts(URDF, GAIT, &SimConfig::default(), 1_000_000).unwrap()
}

fn lock(p: &Plant) -> [f64; 2] {
    let (q, qd) = p.state();
    [
        300.0 * (0.1 - q[3]) - 5.0 * qd[3],
        300.0 * (0.0 - q[4]) - 5.0 * qd[4],
    ]
}

fn cycle(c: &mut Criterion) {
    let mut p = plant();
    c.bench_function("sim cycle (sense + step, 10 sub-steps)", |b| {
        b.iter(|| {
            let r = p.sense().unwrap();
            let tau = lock(&p);
            std::hint::black_box(r);
            std::hint::black_box(p.step(tau).unwrap());
        })
    });

    // Lockstep speed: 10 s of simulated time, plant alone (zero torque), as fast as it goes.
    let mut p = plant();
    let cycles = 10_000u64;
    let start = Instant::now();
    for _ in 0..cycles {
        let _ = std::hint::black_box(p.sense());
        let _ = std::hint::black_box(p.step([0.0; 2]));
    }
    let wall = start.elapsed().as_secs_f64();
    println!(
        "lockstep plant alone: {:.1} s simulated in {:.3} s wall = {:.0}x real time",
        cycles as f64 * 1e-3,
        wall,
        cycles as f64 * 1e-3 / wall
    );
}

criterion_group!(benches, cycle);
criterion_main!(benches);
