//! The sensed force F = J_socketᵀ w against a hand-computed Jacobian and the virtual work.

use proptest::prelude::*;
use stance_estimate::{load_cell_to_world, sensed_force};
use stance_model::{Coords, Model};

fn model() -> Model<5> {
    Model::from_urdf_str(include_str!("../../../../config/model/prosthesis.urdf")).unwrap()
}

/// The socket frame is 0.24 m below the hip on the thigh (URDF `socket_mount`), so at
/// pitch p it sits at (x + 0.24 sin p, z − 0.24 cos p) with angle p; the knee and ankle do
/// not move it: Jᵀ w = (wx, wz, 0.24 (cos p wx + sin p wz) + M, 0, 0).
#[test]
fn matches_the_hand_computed_jacobian_transpose() {
    let m = model();
    let socket = m.frame("socket").unwrap();
    for (p, w) in [
        (0.0, [10.0, -600.0, 5.0]),
        (0.3, [-20.0, -500.0, -12.0]),
        (-0.4, [3.0, 40.0, 1.0]),
    ] {
        let q = Coords::<5>::from([0.7, 0.95, p, 0.5, -0.2]);
        let f = sensed_force(&m, socket, &q, &w).unwrap();
        let expect = [
            w[0],
            w[1],
            0.24 * (p.cos() * w[0] + p.sin() * w[1]) + w[2],
            0.0,
            0.0,
        ];
        for i in 0..5 {
            assert!(
                (f[i] - expect[i]).abs() < 1e-12,
                "pitch {p}: {f} vs {expect:?}"
            );
        }
    }
}

#[test]
fn load_cell_rotation_by_hand() {
    // Thigh pitched forward 90°: the socket x axis points up, its z axis backwards.
    let w = load_cell_to_world(
        &[1.0, 99.0, 2.0, 99.0, 3.0, 99.0],
        core::f64::consts::FRAC_PI_2,
    );
    assert!((w[0] + 2.0).abs() < 1e-12 && (w[1] - 1.0).abs() < 1e-12 && (w[2] + 3.0).abs() < 1e-12);
    assert_eq!(
        load_cell_to_world(&[1.0, 0.0, 2.0, 0.0, 3.0, 0.0], 0.0),
        [1.0, 2.0, -3.0]
    );
}

#[test]
fn bad_input_is_an_error() {
    let m = model();
    let socket = m.frame("socket").unwrap();
    let q = Coords::<5>::from([0.0, 0.9, f64::NAN, 0.0, 0.0]);
    assert!(sensed_force(&m, socket, &q, &[0.0; 3]).is_err());
    let q = Coords::<5>::zeros();
    assert!(sensed_force(&m, socket, &q, &[f64::INFINITY, 0.0, 0.0]).is_err());
}

proptest! {
    /// δW = wᵀ δp_socket = Fᵀ δq, with δp from central differences of the socket pose.
    #[test]
    fn equals_the_virtual_work_of_the_wrench(
        x in -1.0..1.0f64, z in 0.5..1.2f64, p in -0.8..0.8f64,
        k in 0.0..2.0f64, a in -0.5..0.3f64,
        wx in -300.0..300.0f64, wz in -900.0..100.0f64, mm in -50.0..50.0f64,
    ) {
        let m = model();
        let socket = m.frame("socket").unwrap();
        let q = Coords::<5>::from([x, z, p, k, a]);
        let w = [wx, wz, mm];
        let f = sensed_force(&m, socket, &q, &w).unwrap();
        let h = 1e-6;
        for i in 0..5 {
            let mut qp = q;
            let mut qm = q;
            qp[i] += h;
            qm[i] -= h;
            let pp = m.frame_pose(&qp, socket).unwrap();
            let pm = m.frame_pose(&qm, socket).unwrap();
            let dw = (w[0] * (pp.x - pm.x) + w[1] * (pp.z - pm.z) + w[2] * (pp.angle - pm.angle)) / (2.0 * h);
            prop_assert!((dw - f[i]).abs() < 1e-6 * (1.0 + f[i].abs()), "coord {i}: {dw} vs {}", f[i]);
        }
    }
}
