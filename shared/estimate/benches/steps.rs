//! One fusion step and one force-estimate step (residual with N = 10, and sensed).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use stance_estimate::{
    Applied, Fusion, FusionConfig, ResidualConfig, ResidualEstimator, ResidualSample, sensed_force,
};
use stance_gait::{PhaseKind, PhaseVariable};
use stance_model::{Coords, Model};
use stance_msgs::{Header, Role, SensorsRaw};

fn reading(k: u64) -> SensorsRaw {
    let t = k as f64 * 1e-3;
    let p = 0.3 * (6.0 * t).sin();
    let mut r = SensorsRaw {
        header: Header::new(k, k * 1_000_000, Role::SimPlant),
        ..SensorsRaw::default()
    };
    r.joints[0].position = 0.2;
    r.joints[1].position = 0.2 - p;
    r.imu.angular_rate = [0.0, -1.8 * (6.0 * t).cos(), 0.0];
    r.imu.linear_acceleration = [9.81 * p.sin(), 0.0, 9.81 * p.cos()];
    r.load_cell = [0.0, 0.0, -600.0, 0.0, 0.0, 0.0];
    r.insole.cells = [75.0; 8];
    r.insole.total = 600.0;
    r.valid = (1 << 13) - 1;
    r
}

fn steps(c: &mut Criterion) {
    let m =
        Model::<5>::from_urdf_str(include_str!("../../../config/model/prosthesis.urdf")).unwrap();
    let stance = PhaseVariable::new(
        PhaseKind::HipOverAnkle {
            thigh_length: 0.4165,
            shank_length: 0.4182,
        },
        -0.25,
        0.3,
    )
    .unwrap();
    let swing = PhaseVariable::new(PhaseKind::ThighAngle, -0.2, 0.4).unwrap();
    let mut fusion = Fusion::new(&m, FusionConfig::new(stance, swing)).unwrap();
    let mut k = 0u64;
    c.bench_function("fusion_step", |b| {
        b.iter(|| {
            k += 1;
            let r = reading(k % 10_000 + (k / 10_000) * 10_000);
            black_box(fusion.step(&m, black_box(&r), k as f64 * 1e-3))
        })
    });
    let mut est = ResidualEstimator::new(ResidualConfig {
        window: 10,
        ..ResidualConfig::default()
    })
    .unwrap();
    let applied = Applied {
        torque: [10.0, -20.0],
        constraint: Coords::zeros(),
    };
    let mut j = 0u64;
    c.bench_function("residual_step_n10", |b| {
        b.iter(|| {
            j += 1;
            let t = j as f64 * 1e-3;
            let s = ResidualSample {
                t,
                q: Coords::from([0.0, 0.9, 0.3 * t.sin(), 0.4, 0.1]),
                qd: Coords::from([1.0, 0.0, 0.3 * t.cos(), 0.5, -0.2]),
            };
            black_box(est.step(&m, black_box(&s), &applied))
        })
    });
    let socket = m.frame("socket").unwrap();
    let q = Coords::from([0.0, 0.9, 0.2, 0.4, 0.1]);
    c.bench_function("sensed_step", |b| {
        b.iter(|| {
            black_box(sensed_force(
                &m,
                socket,
                black_box(&q),
                &[10.0, -600.0, 3.0],
            ))
        })
    });
}

criterion_group!(benches, steps);
criterion_main!(benches);
