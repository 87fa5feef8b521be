//! The per-cycle calls allocate nothing after the model is loaded: a counting global
//! allocator counts allocations made on this thread while the measured section runs.

use crate::common;

use std::hint::black_box;

use stance_model::{Coords, EvalError, TermFrames};

use stance_testkit::allocations_in;

#[test]
fn counter_sees_allocations() {
    // The measuring tool works: a Vec allocates.
    assert!(allocations_in(|| drop(black_box(vec![1u8; 16]))) >= 1);
}

#[test]
fn per_cycle_calls_do_not_allocate() {
    let model = common::prosthesis();
    let frames = TermFrames::lookup(&model).unwrap();
    let q = Coords::<5>::from([0.1, 0.9, 0.2, 0.6, -0.1]);
    let qd = Coords::<5>::from([1.0, -0.2, 1.5, -3.0, 2.0]);
    let qdd = Coords::<5>::from([0.5, 3.0, -2.0, 10.0, -5.0]);
    let bad = Coords::<5>::from([f64::NAN, 0.0, 0.0, 0.0, 0.0]);
    let n = allocations_in(|| {
        for _ in 0..100 {
            let k = model.kinematics(black_box(&q), black_box(&qd)).unwrap();
            black_box(k.mass_matrix());
            black_box(k.nonlinear_effects().unwrap());
            black_box(k.generalized_gravity());
            black_box(k.inverse_dynamics(&qdd).unwrap());
            for id in [frames.heel, frames.toe, frames.socket] {
                black_box(k.frame_pose(id).unwrap());
                black_box(k.frame_jacobian(id).unwrap());
                black_box(k.point_jacobian(id).unwrap());
                black_box(k.frame_jdot_qdot(id).unwrap());
            }
            black_box(k.center_of_mass());
            black_box(model.mass_matrix(&q).unwrap());
            black_box(model.nonlinear_effects(&q, &qd).unwrap());
            black_box(model.frame_jacobian(&q, frames.toe).unwrap());
            black_box(model.frame_jdot_qdot(&q, &qd, frames.heel).unwrap());
            black_box(model.terms(black_box(&q), black_box(&qd), &frames).unwrap());
            // Error paths allocate nothing either.
            assert_eq!(
                model.kinematics(&bad, &qd).unwrap_err(),
                EvalError::NonFiniteInput
            );
        }
    });
    assert_eq!(n, 0, "per-cycle calls allocated {n} times");
}
