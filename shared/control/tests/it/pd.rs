//! Output PD against the analytic solution of ÿ + k_d ẏ + k_p y = 0.

use approx::assert_relative_eq;
use nalgebra::Vector2;
use stance_control::{OutputPd, PdError, PdGainError};

#[test]
fn sign_convention_drives_outputs_to_zero() {
    // Critically damped: k_p = ω², k_d = 2ω ⇒ y(t) = (y0 + (ẏ0 + ω y0) t) e^{−ωt}.
    let w = Vector2::new(5.0, 12.0);
    let pd = OutputPd::diagonal(&w.component_mul(&w), &(w * 2.0)).unwrap();
    let (y0, yd0) = (Vector2::new(0.2, -0.1), Vector2::new(-1.0, 0.4));
    let (mut y, mut yd) = (y0, yd0);
    let dt = 1e-5;
    for k in 1..=100_000 {
        // Semi-implicit Euler is plenty at this step for a 1e-3 check.
        let nu = pd.nu(&y, &yd).unwrap();
        yd += nu * dt;
        y += yd * dt;
        if k % 10_000 == 0 {
            let t = k as f64 * dt;
            for i in 0..2 {
                let expect = (y0[i] + (yd0[i] + w[i] * y0[i]) * t) * (-w[i] * t).exp();
                assert!((y[i] - expect).abs() < 1e-3 * y0.amax(), "t {t} out {i}");
            }
        }
    }
}

#[test]
fn law_is_minus_kp_y_minus_kd_ydot() {
    let pd = OutputPd::diagonal(&Vector2::new(100.0, 50.0), &Vector2::new(20.0, 10.0)).unwrap();
    let nu = pd
        .nu(&Vector2::new(0.1, -0.2), &Vector2::new(1.0, 2.0))
        .unwrap();
    assert_relative_eq!(nu, Vector2::new(-100.0 * 0.1 - 20.0, 50.0 * 0.2 - 20.0));
}

#[test]
fn bad_gains_and_inputs() {
    assert!(matches!(
        OutputPd::diagonal(&Vector2::new(1.0, -1.0), &Vector2::zeros()),
        Err(PdGainError::Negative {
            which: "K_p",
            index: 1,
            ..
        })
    ));
    assert!(matches!(
        OutputPd::diagonal(&Vector2::zeros(), &Vector2::new(f64::INFINITY, 0.0)),
        Err(PdGainError::NonFinite { which: "K_d" })
    ));
    let pd = OutputPd::diagonal(&Vector2::new(1.0, 1.0), &Vector2::new(1.0, 1.0)).unwrap();
    assert_eq!(
        pd.nu(&Vector2::new(f64::NAN, 0.0), &Vector2::zeros()),
        Err(PdError::NonFiniteInput)
    );
}
