//! Criterion benches of the per-cycle model calls on the shipped prosthesis (N = 5). Each
//! bench starts from (q, q̇), so the kinematics pass is inside the timed closure; model
//! loading and frame lookup are outside. Target: all model terms together under 2 µs.
//!
//! `cargo bench -p stance-model` (add `-- --quick` for a short run).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use stance_model::{Coords, Model, TermFrames};

const URDF: &str = include_str!("../../../config/model/prosthesis.urdf");

fn benches(c: &mut Criterion) {
    let model = Model::<5>::from_urdf_str(URDF).expect("shipped URDF loads");
    let f = TermFrames::lookup(&model).expect("heel, toe and socket frames");
    let q = Coords::<5>::from([0.1, 0.9, 0.2, 0.6, -0.1]);
    let qd = Coords::<5>::from([1.0, -0.2, 1.5, -3.0, 2.0]);

    c.bench_function("mass_matrix D(q)", |b| {
        b.iter(|| model.mass_matrix(black_box(&q)))
    });
    c.bench_function("nonlinear_effects H(q, qd)", |b| {
        b.iter(|| model.nonlinear_effects(black_box(&q), black_box(&qd)))
    });
    c.bench_function("contact_jacobians heel+toe", |b| {
        b.iter(|| {
            let k = model.kinematics(black_box(&q), black_box(&qd))?;
            Ok::<_, stance_model::EvalError>((k.frame_jacobian(f.heel)?, k.frame_jacobian(f.toe)?))
        })
    });
    c.bench_function("jdot_qdot heel+toe", |b| {
        b.iter(|| {
            let k = model.kinematics(black_box(&q), black_box(&qd))?;
            Ok::<_, stance_model::EvalError>((
                k.frame_jdot_qdot(f.heel)?,
                k.frame_jdot_qdot(f.toe)?,
            ))
        })
    });
    c.bench_function(
        "model_terms (D, H, G, heel/toe/socket J and Jdot qdot)",
        |b| b.iter(|| model.terms(black_box(&q), black_box(&qd), &f)),
    );
}

criterion_group!(model_benches, benches);
criterion_main!(model_benches);
