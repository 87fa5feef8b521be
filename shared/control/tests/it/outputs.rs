//! The outputs' Jacobian and its derivative against central finite differences of y(q), on
//! states where the stance and swing phase variables are not saturated.

use nalgebra::SVector;
use stance_control::outputs::evaluate_outputs;
use stance_gait::{BuildOptions, build_from_gait_csv};

const GAIT: &str = include_str!("../../../../config/gait/winter_gait_angles.csv");

type V5 = SVector<f64, 5>;

#[test]
fn jacobian_and_its_derivative_match_finite_differences() {
    let (reference, _) = build_from_gait_csv(GAIT, &BuildOptions::default()).unwrap();
    let states = [
        (
            V5::from([0.1, 0.88, 0.05, 0.2, 0.05]),
            V5::from([0.9, 0.01, -0.6, 0.3, 0.4]),
        ),
        (
            V5::from([0.0, 0.86, -0.1, 0.1, 0.12]),
            V5::from([1.0, -0.02, -0.8, -0.5, 0.2]),
        ),
        (
            V5::from([0.3, 0.90, 0.25, 0.9, 0.0]),
            V5::from([1.1, 0.05, 1.5, -3.0, 0.5]),
        ),
    ];
    let offsets = [[0.0, 0.0], [0.0, 0.3]];
    let mut checked = 0;
    for domain in [&reference.stance, &reference.swing] {
        for bump in &offsets {
            for (q, qd) in &states {
                let o = evaluate_outputs(domain, q, qd, bump).unwrap();
                if o.phase.saturation != stance_gait::Saturation::None {
                    continue;
                }
                checked += 1;
                let y = |q: &V5| evaluate_outputs(domain, q, qd, bump).unwrap().y;
                let h = 1e-6;
                for c in 0..5 {
                    let mut e = V5::zeros();
                    e[c] = h;
                    let fd = (y(&(q + e)) - y(&(q - e))) / (2.0 * h);
                    for r in 0..2 {
                        let a = o.jacobian[(r, c)];
                        assert!(
                            (fd[r] - a).abs() <= 1e-6 * (1.0 + a.abs()),
                            "J_y[{r},{c}] {a} vs {fd}"
                        );
                    }
                }
                // ẏ = J_y q̇.
                assert!((o.y_dot - o.jacobian * qd).amax() <= 1e-9 * (1.0 + o.y_dot.amax()));
                // J̇_y q̇ = d/dt (J_y(q(t)) q̇) along q(t) = q + t q̇.
                let jqd = |t: f64| {
                    let qt = q + qd * t;
                    evaluate_outputs(domain, &qt, qd, bump).unwrap().jacobian * qd
                };
                let h = 1e-5;
                let fd = (jqd(h) - jqd(-h)) / (2.0 * h);
                assert!(
                    (fd - o.jdot_qdot).amax() <= 1e-4 * (1.0 + fd.amax()),
                    "J̇_y q̇ {:?} vs {:?}",
                    o.jdot_qdot,
                    fd
                );
            }
        }
    }
    assert!(checked >= 4, "only {checked} unsaturated states checked");
}
