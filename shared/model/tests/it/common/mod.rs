//! Shared test helpers: the shipped URDF and states inside its joint ranges.
#![allow(dead_code)]

use stance_model::{Coords, Model};

/// The shipped prosthesis.
pub const PROSTHESIS: &str = include_str!("../../../../../config/model/prosthesis.urdf");
/// The feature-rich test chain (N = 6).
pub const GENERIC: &str = include_str!("../../fixtures/generic_chain.urdf");

pub fn prosthesis() -> Model<5> {
    Model::<5>::from_urdf_str(PROSTHESIS).expect("shipped URDF loads")
}

pub fn generic() -> Model<6> {
    Model::<6>::from_urdf_str(GENERIC).expect("generic test URDF loads")
}

/// Maps unit-interval numbers to a state: base inside a walking box, joints inside their
/// URDF ranges (±π for continuous joints), rates inside their limits.
pub fn state<const N: usize>(model: &Model<N>, u: &[f64], w: &[f64]) -> (Coords<N>, Coords<N>) {
    let base_q = [(-1.0, 1.0), (0.6, 1.1), (-0.6, 0.8)];
    let base_v = [2.0, 1.0, 5.0];
    let mut q = Coords::<N>::zeros();
    let mut qd = Coords::<N>::zeros();
    for i in 0..N {
        let (lo, hi, vmax) = if i < 3 {
            (base_q[i].0, base_q[i].1, base_v[i])
        } else {
            let l = model.joint_limits()[i];
            let (lo, hi) = if l.lower.is_finite() {
                (l.lower, l.upper)
            } else {
                (-std::f64::consts::PI, std::f64::consts::PI)
            };
            (
                lo,
                hi,
                if l.velocity.is_finite() {
                    l.velocity
                } else {
                    8.0
                },
            )
        };
        q[i] = lo + (hi - lo) * u[i];
        qd[i] = vmax * (2.0 * w[i] - 1.0);
    }
    (q, qd)
}
