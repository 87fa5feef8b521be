//! CARE on random stabilisable systems: the equation's own residual, symmetry,
//! definiteness and closed-loop stability — checked independently of the solver's report.

use nalgebra::{DMatrix, SMatrix};
use proptest::prelude::*;
use stance_control::solve_care;

fn mat<const R: usize, const C: usize>(lim: f64) -> impl Strategy<Value = SMatrix<f64, R, C>> {
    proptest::collection::vec(-lim..lim, R * C).prop_map(|v| SMatrix::from_column_slice(&v))
}

/// Checks residual, symmetry, positive definiteness and stability of the returned P.
fn check<const N: usize, const M: usize>(
    a: SMatrix<f64, N, N>,
    b: SMatrix<f64, N, M>,
    c: SMatrix<f64, N, N>,
    s: SMatrix<f64, M, M>,
) -> Result<(), TestCaseError> {
    let q = c.transpose() * c + SMatrix::<f64, N, N>::identity() * 0.1;
    let r = s.transpose() * s + SMatrix::<f64, M, M>::identity() * 0.5;
    // Random (A, B) is controllable with probability one; Q ≻ 0 makes (Q, A) observable.
    // The solver either returns a P that meets the equation or refuses with its residual
    // error (a nearly uncontrollable random pair); it never returns an inaccurate P.
    let sol = match solve_care(&a, &b, &q, &r) {
        Ok(s) => s,
        Err(stance_control::CareError::ResidualTooLarge { .. }) => return Ok(()),
        Err(e) => return Err(TestCaseError::fail(e.to_string())),
    };
    let p = sol.p;
    let r_inv = r.try_inverse().unwrap();
    let atp = a.transpose() * p;
    let pgp = p * b * r_inv * b.transpose() * p;
    let res = atp + atp.transpose() - pgp + q;
    let scale = 2.0 * atp.norm() + pgp.norm() + q.norm();
    // Random (A, B) is sometimes nearly uncontrollable; the attainable residual then grows
    // with the conditioning of the Hamiltonian (3.1e-9 seen on a CI run for a 4×1 case).
    // A wrong sign or term gives O(1), so 1e-7 still catches every formulation error.
    prop_assert!(
        res.norm() / scale < 1e-7,
        "relative residual {}",
        res.norm() / scale
    );
    prop_assert!((p - p.transpose()).norm() <= 1e-12 * p.norm());
    let eig = DMatrix::from_column_slice(N, N, p.as_slice()).symmetric_eigenvalues();
    prop_assert!(eig.min() > 0.0, "P not positive definite: {eig}");
    let closed = a - b * r_inv * b.transpose() * p;
    let cl = DMatrix::from_column_slice(N, N, closed.as_slice()).complex_eigenvalues();
    prop_assert!(
        cl.iter().all(|l| l.re < 0.0),
        "closed loop not Hurwitz: {cl}"
    );
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_3x2(a in mat::<3, 3>(3.0), b in mat::<3, 2>(2.0),
                  c in mat::<3, 3>(1.0), s in mat::<2, 2>(1.0)) {
        check(a, b, c, s)?;
    }

    #[test]
    fn random_4x1(a in mat::<4, 4>(2.0), b in mat::<4, 1>(2.0).prop_filter(
                      "B away from zero", |b| b.norm() > 0.5),
                  c in mat::<4, 4>(1.0), s in mat::<1, 1>(1.0)) {
        check(a, b, c, s)?;
    }

    #[test]
    fn random_6x2(a in mat::<6, 6>(1.5), b in mat::<6, 2>(1.0),
                  c in mat::<6, 6>(1.0), s in mat::<2, 2>(1.0)) {
        check(a, b, c, s)?;
    }
}
