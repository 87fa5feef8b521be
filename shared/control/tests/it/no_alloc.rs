//! The per-cycle functions allocate nothing: a counting global allocator wraps the
//! system allocator and counts allocations made on this thread while armed.

use nalgebra::{Matrix4, SMatrix, Vector2};
use stance_control::{OutputPd, RateBound, ResClf2, ess_term};

use stance_testkit::allocations_in;

#[test]
fn per_cycle_calls_do_not_allocate() {
    let q = Matrix4::from_diagonal(&nalgebra::Vector4::new(4.0, 9.0, 1.0, 2.0));
    let clf = ResClf2::new(&q, 0.2, RateBound::default()).unwrap();
    let pd = OutputPd::diagonal(&Vector2::new(100.0, 80.0), &Vector2::new(20.0, 18.0)).unwrap();
    let m = SMatrix::<f64, 2, 5>::from_fn(|i, j| (i + 2 * j) as f64 * 0.1);
    // Sanity: the counter does see allocations.
    assert!(allocations_in(|| drop(std::hint::black_box(vec![1u8; 64]))) > 0);
    let mut acc = 0.0;
    let n = allocations_in(|| {
        for k in 0..1000 {
            let s = k as f64 * 1e-3;
            let (y, yd) = (Vector2::new(s, -s), Vector2::new(0.5 - s, s));
            let e = clf.evaluate(&y, &yd).unwrap();
            let ess = ess_term(&e.lg_v, &m, 0.5).unwrap();
            let mu = e.min_norm_mu(ess).unwrap();
            acc += e.vdot(&mu).unwrap() + e.slack(&mu).unwrap();
            acc += pd.nu(&y, &yd).unwrap().sum();
            acc += clf.evaluate(&Vector2::new(f64::NAN, 0.0), &yd).is_err() as u8 as f64;
        }
    });
    std::hint::black_box(acc);
    assert_eq!(n, 0, "per-cycle RES-CLF / PD calls allocated {n} times");
}
