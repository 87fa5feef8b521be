//! Evaluating phase variables and references allocates nothing (counting global allocator).

use stance_gait::{BuildOptions, DesiredOutput, build_from_gait_csv};

use stance_testkit::allocations_in;

#[test]
fn evaluation_allocates_nothing() {
    let csv = include_str!("../../../../config/gait/winter_gait_angles.csv");
    let (r, _) = build_from_gait_csv(csv, &BuildOptions::default()).unwrap();
    let mut out = [DesiredOutput::default(); 2];
    // The counter works: set-up allocates.
    assert!(allocations_in(|| drop(build_from_gait_csv(csv, &BuildOptions::default()))) > 0);
    let mut acc = 0.0;
    let n = allocations_in(|| {
        for i in 0..1000 {
            let t = i as f64 / 1000.0;
            let q = [0.0, 0.9, 0.4 - 0.6 * t, 0.1 + 0.6 * t, 0.0, 0.0];
            let qd = [1.0, 0.0, -0.6, 0.6, 0.1, 0.0];
            for d in [&r.stance, &r.swing] {
                let p = d.evaluate(&q, &qd, &mut out).unwrap();
                acc += p.tau + out[0].y + out[1].y_dot;
                acc += d.phase().evaluate(&q, &qd).unwrap().tau_dot;
            }
            // Error paths allocate nothing either.
            let bad = [f64::NAN; 5];
            acc += r.stance.evaluate(&bad, &qd, &mut out).is_err() as u8 as f64;
            acc += r.stance.evaluate(&q, &qd, &mut out[..1]).is_err() as u8 as f64;
            acc += r.stance.outputs()[0].curve.eval(t).unwrap().d2;
        }
    });
    assert_eq!(n, 0, "evaluation allocated {n} times");
    assert!(acc.is_finite());
}
