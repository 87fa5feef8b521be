//! `ModelTerms`: the combined evaluation equals the individual calls, its JSON has the
//! shape the CLI prints, the model's names and masses match the URDF, and bad per-cycle
//! input gives an error value, never NaN.

use crate::common;

use nalgebra::Vector2;
use stance_model::{Coords, EvalError, TermFrames};

#[test]
fn names_limits_and_mass_come_from_the_urdf() {
    let model = common::prosthesis();
    assert_eq!(model.n_dof(), 5);
    assert_eq!(
        model.joint_names(),
        &["base_x", "base_z", "base_pitch", "knee", "ankle"]
    );
    let frames: Vec<&str> = model.frame_names().collect();
    for f in [
        "thigh",
        "socket",
        "knee_unit",
        "shank",
        "foot",
        "heel",
        "toe",
    ] {
        assert!(frames.contains(&f), "frame {f} in {frames:?}");
    }
    assert_eq!(model.root_link(), "thigh");
    // 3.1 + 0.8 + 1.7 + 1.8 + 0.6 kg as written in the URDF.
    assert!((model.total_mass() - 8.0).abs() < 1e-12);
    let knee = model.joint_limits()[3];
    assert_eq!((knee.lower, knee.upper, knee.effort), (0.0, 2.0944, 80.0));
    let ankle = model.joint_limits()[4];
    // 30° plantarflexion and 20° dorsiflexion as written (rounded) in the URDF.
    assert!((ankle.lower + 30f64.to_radians()).abs() < 1e-4);
    assert!((ankle.upper - 20f64.to_radians()).abs() < 1e-4);
    assert_eq!(ankle.effort, 120.0);
    assert!(model.joint_limits()[0].effort.is_infinite());
}

#[test]
fn zero_pose_geometry_follows_winter() {
    // All angles zero: thigh vertical, leg straight, foot flat. Heel and toe are on the
    // sole, 0.4165 + 0.4182 + 0.0663 m (= 0.530 H with H = 1.70 m) below the hip.
    let model = common::prosthesis();
    let f = TermFrames::lookup(&model).unwrap();
    let q = Coords::<5>::from([0.3, 0.901, 0.0, 0.0, 0.0]);
    let heel = model.frame_pose(&q, f.heel).unwrap();
    let toe = model.frame_pose(&q, f.toe).unwrap();
    assert!((heel.z - (0.901 - 0.901)).abs() < 1e-12);
    assert!((toe.z - heel.z).abs() < 1e-12);
    assert!((toe.x - heel.x - 0.152 * 1.70).abs() < 1e-12);
    // Knee flexion moves the heel backwards; dorsiflexion lifts the toe; hip flexion moves
    // the foot forwards.
    let bent = model
        .frame_pose(&Coords::<5>::from([0.3, 0.901, 0.0, 0.5, 0.0]), f.heel)
        .unwrap();
    assert!(bent.x < heel.x);
    let up = model
        .frame_pose(&Coords::<5>::from([0.3, 0.901, 0.0, 0.0, 0.2]), f.toe)
        .unwrap();
    assert!(up.z > toe.z);
    let fwd = model
        .frame_pose(&Coords::<5>::from([0.3, 0.901, 0.3, 0.0, 0.0]), f.heel)
        .unwrap();
    assert!(fwd.x > heel.x);
    // A point 0.1 m ahead of the heel on the sole.
    let p = model
        .point_position(&q, f.heel, &Vector2::new(0.1, 0.0))
        .unwrap();
    assert!((p - Vector2::new(heel.x + 0.1, heel.z)).norm() < 1e-12);
}

#[test]
fn combined_terms_equal_individual_calls_and_serialize_as_rows() {
    let model = common::prosthesis();
    let f = TermFrames::lookup(&model).unwrap();
    let q = Coords::<5>::from([0.1, 0.9, 0.2, 0.6, -0.1]);
    let qd = Coords::<5>::from([1.0, -0.2, 1.5, -3.0, 2.0]);
    let t = model.terms(&q, &qd, &f).unwrap();
    assert_eq!(t.mass_matrix, model.mass_matrix(&q).unwrap());
    assert_eq!(
        t.nonlinear_effects,
        model.nonlinear_effects(&q, &qd).unwrap()
    );
    assert_eq!(t.gravity, model.generalized_gravity(&q).unwrap());
    assert_eq!(t.toe.jacobian, model.frame_jacobian(&q, f.toe).unwrap());
    assert_eq!(
        t.heel.jdot_qdot,
        model.frame_jdot_qdot(&q, &qd, f.heel).unwrap()
    );

    let json = serde_json::to_value(t).unwrap();
    let d = json["D"].as_array().unwrap();
    assert_eq!(d.len(), 5);
    assert_eq!(d[1].as_array().unwrap().len(), 5);
    assert_eq!(d[3][4].as_f64(), Some(t.mass_matrix[(3, 4)]));
    assert_eq!(json["H"].as_array().unwrap().len(), 5);
    assert_eq!(json["G"][2].as_f64(), Some(t.gravity[2]));
    assert_eq!(json["toe"]["J"].as_array().unwrap().len(), 3);
    assert_eq!(
        json["toe"]["J"][1][3].as_f64(),
        Some(t.toe.jacobian[(1, 3)])
    );
    assert_eq!(json["socket"]["Jdot_qdot"].as_array().unwrap().len(), 3);
    assert!(json["heel"]["pose"]["angle"].is_number());
    assert_eq!(json["q"][1].as_f64(), Some(0.9));
}

#[test]
fn bad_input_is_an_error_value() {
    let model = common::prosthesis();
    let f = TermFrames::lookup(&model).unwrap();
    let q = Coords::<5>::from([0.1, 0.9, 0.2, 0.6, -0.1]);
    let mut nan = q;
    nan[3] = f64::NAN;
    let inf = Coords::<5>::from([0.0, 0.0, f64::INFINITY, 0.0, 0.0]);
    assert_eq!(
        model.mass_matrix(&nan).unwrap_err(),
        EvalError::NonFiniteInput
    );
    assert_eq!(
        model.terms(&q, &inf, &f).unwrap_err(),
        EvalError::NonFiniteInput
    );
    let mut qdd = Coords::<5>::zeros();
    qdd[0] = f64::NAN;
    assert_eq!(
        model.inverse_dynamics(&q, &q, &qdd).unwrap_err(),
        EvalError::NonFiniteInput
    );
    // Finite but absurd rates overflow: an error, not an infinite H.
    let huge = Coords::<5>::from([0.0, 0.0, 1e200, 1e200, 0.0]);
    assert_eq!(
        model.nonlinear_effects(&q, &huge).unwrap_err(),
        EvalError::NonFiniteResult
    );
    // A handle from another model is refused.
    let other = common::prosthesis();
    let foreign = other.frame("toe").unwrap();
    assert_eq!(
        model.frame_jacobian(&q, foreign).unwrap_err(),
        EvalError::BadFrame
    );
    assert_eq!(model.frame_name(foreign), None);
    // Clones keep their handles valid.
    let clone = model.clone();
    assert!(clone.frame_jacobian(&q, f.toe).is_ok());
}
