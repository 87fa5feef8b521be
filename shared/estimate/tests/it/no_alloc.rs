//! The per-cycle calls allocate nothing (counting global allocator on this thread).

use crate::common;

use common::*;
use stance_estimate::{
    Applied, Fusion, ResidualConfig, ResidualEstimator, ResidualSample, WindowFit, sensed_force,
};
use stance_model::Coords;

use stance_testkit::allocations_in;

#[test]
fn per_cycle_calls_allocate_nothing() {
    let m = model();
    // The counter works: set-up allocates.
    assert!(allocations_in(|| drop(model())) > 0);
    let mut fusion = Fusion::new(&m, config()).unwrap();
    let mut residual = ResidualEstimator::new(ResidualConfig {
        window: 10,
        ..ResidualConfig::default()
    })
    .unwrap();
    let mut ramp = ResidualEstimator::new(ResidualConfig {
        window: 10,
        fit: WindowFit::Ramp,
        ..ResidualConfig::default()
    })
    .unwrap();
    let socket = m.frame("socket").unwrap();
    let mut acc = 0.0;
    let n = allocations_in(|| {
        for k in 0..2000u64 {
            let t = k as f64 * 1e-3;
            let p = 0.3 * (6.0 * t).sin();
            let load = if (k / 500) % 2 == 0 { 600.0 } else { 0.0 };
            let mut r = reading(
                k,
                [p, 0.2, 0.2 - p],
                [1.8 * (6.0 * t).cos(), 0.0, 0.0],
                load,
            );
            if k % 97 == 0 {
                r.joints[0].position = f64::NAN; // error paths too
            }
            let time = if k % 131 == 0 { t - 1.0 } else { t };
            let s = fusion.step(&m, &r, time);
            acc += s.q[0] + s.tau;
            let sample = ResidualSample {
                t,
                q: Coords::from(s.q),
                qd: Coords::from(s.qd),
            };
            let applied = Applied {
                torque: [1.0, -2.0],
                constraint: Coords::zeros(),
            };
            for est in [&mut residual, &mut ramp] {
                if let Ok(Some(e)) = est.step(&m, &sample, &applied) {
                    acc += e.force[1];
                }
            }
            if let Ok(f) = sensed_force(&m, socket, &sample.q, &s.socket_wrench) {
                acc += f[2];
            }
        }
    });
    assert_eq!(n, 0, "per-cycle calls allocated {n} times");
    assert!(acc.is_finite());
}
