//! QPs with closed-form solutions: equality-constrained least squares (KKT system),
//! a box-constrained separable QP (clamp), an inequality active or inactive (projection),
//! and an infeasible set.

use crate::common;

use common::{BOTH, tol};
use nalgebra::{DMatrix, DVector};
use stance_qp::{DensePattern, DenseQp, QpProblem, QpStatus, QpStructure};

fn assert_close(x: &[f64], expect: &[f64], tol: f64) {
    for (i, (a, e)) in x.iter().zip(expect).enumerate() {
        assert!(
            (a - e).abs() <= tol * (1.0 + e.abs()),
            "x[{i}] = {a}, expected {e}"
        );
    }
}

#[test]
fn equality_constrained_least_squares_matches_kkt() {
    // min ½‖C x − d‖² s.t. E x = f:  P = CᵀC, q = −Cᵀd; KKT [[P, Eᵀ], [E, 0]] [x; λ] = [−q; f].
    let c = DMatrix::from_row_slice(4, 3, &[1., 2., 0., 0., 1., 1., 3., 0., 1., 1., 1., 1.]);
    let d = DVector::from_column_slice(&[1., -2., 0.5, 3.]);
    let e = DMatrix::from_row_slice(2, 3, &[1., 1., 1., 1., -1., 2.]);
    let f = DVector::from_column_slice(&[1., 0.5]);
    let p = c.transpose() * &c;
    let q = -(c.transpose() * &d);
    let mut kkt = DMatrix::zeros(5, 5);
    kkt.view_mut((0, 0), (3, 3)).copy_from(&p);
    kkt.view_mut((0, 3), (3, 2)).copy_from(&e.transpose());
    kkt.view_mut((3, 0), (2, 3)).copy_from(&e);
    let mut rhs = DVector::zeros(5);
    rhs.rows_mut(0, 3).copy_from(&(-&q));
    rhs.rows_mut(3, 2).copy_from(&f);
    let sol = kkt.lu().solve(&rhs).unwrap();

    for settings in BOTH {
        let s = QpStructure {
            n: 3,
            p: DensePattern::full(3, 3),
            a_eq: DensePattern::full(2, 3),
            a_ineq: DensePattern::empty(0, 3),
            lower_bounded: vec![false; 3],
            upper_bounded: vec![false; 3],
        };
        let mut prob = QpProblem::new(&s).unwrap();
        prob.fill_p(|i, j| p[(i, j)]).unwrap();
        prob.set_q_all(q.as_slice()).unwrap();
        prob.fill_a_eq(|r, c| e[(r, c)]).unwrap();
        prob.set_b_eq_all(f.as_slice()).unwrap();
        let mut qp = DenseQp::new(prob, settings).unwrap();
        let r = qp.solve().unwrap();
        assert!(r.status.is_usable(), "{settings:?}: {r:?}");
        assert_close(qp.solution(), &sol.as_slice()[..3], tol(r.status));
    }
}

#[test]
fn box_constrained_separable_qp_is_a_clamp() {
    // min Σ ½ p_i x_i² + q_i x_i  s.t. lo ≤ x ≤ hi  ⇒  x_i = clamp(−q_i / p_i, lo_i, hi_i).
    let pd: [f64; 4] = [2.0, 1.0, 4.0, 0.5];
    let q = [-6.0, 1.0, 2.0, -0.25];
    let lo = [-1.0, -0.5, -0.25, -10.0];
    let hi = [1.0, 0.5, 10.0, 10.0];
    let expect: Vec<f64> = (0..4)
        .map(|i| (-q[i] / pd[i]).clamp(lo[i], hi[i]))
        .collect();
    assert_eq!(expect, vec![1.0, -0.5, -0.25, 0.5]);
    for settings in BOTH {
        let mut s = QpStructure::unconstrained(DensePattern::diagonal(4));
        s.lower_bounded = vec![true; 4];
        s.upper_bounded = vec![true; 4];
        let mut prob = QpProblem::new(&s).unwrap();
        for i in 0..4 {
            prob.set_p(i, i, pd[i]).unwrap();
            prob.set_lower(i, lo[i]).unwrap();
            prob.set_upper(i, hi[i]).unwrap();
        }
        prob.set_q_all(&q).unwrap();
        let mut qp = DenseQp::new(prob, settings).unwrap();
        let r = qp.solve().unwrap();
        assert!(r.status.is_usable(), "{settings:?}: {r:?}");
        assert_close(qp.solution(), &expect, tol(r.status));
    }
}

#[test]
fn single_inequality_active_and_inactive_is_a_projection() {
    // min ½‖x − c‖² s.t. aᵀx ≤ β  ⇒  x = c if aᵀc ≤ β, else c − (aᵀc − β)/‖a‖² a.
    let a = [1.0, 2.0, -1.0];
    let c = [1.0, 1.0, 0.0];
    let ac: f64 = a.iter().zip(&c).map(|(a, c)| a * c).sum(); // = 3
    let aa: f64 = a.iter().map(|a| a * a).sum();
    for settings in BOTH {
        let s = QpStructure {
            n: 3,
            p: DensePattern::diagonal(3),
            a_eq: DensePattern::empty(0, 3),
            a_ineq: DensePattern::full(1, 3),
            lower_bounded: vec![false; 3],
            upper_bounded: vec![false; 3],
        };
        let mut prob = QpProblem::new(&s).unwrap();
        prob.fill_p(|_, _| 1.0).unwrap();
        prob.set_q_all(&c.map(|v| -v)).unwrap();
        prob.fill_a_ineq(|_, j| a[j]).unwrap();
        prob.set_b_ineq(0, 10.0).unwrap();
        let mut qp = DenseQp::new(prob, settings).unwrap();
        for beta in [10.0, 3.5, 1.0, -2.0] {
            qp.problem_mut().set_b_ineq(0, beta).unwrap();
            let r = qp.solve().unwrap();
            assert!(r.status.is_usable(), "{settings:?} β {beta}: {r:?}");
            let shift = ((ac - beta) / aa).max(0.0);
            let expect: Vec<f64> = (0..3).map(|i| c[i] - shift * a[i]).collect();
            assert_close(qp.solution(), &expect, tol(r.status));
        }
    }
}

#[test]
fn infeasible_bounds_are_reported_and_solution_is_nan() {
    // x ≤ −1 (inequality row) and x ≥ 1 (lower bound): empty set.
    for settings in BOTH {
        let mut s = QpStructure::unconstrained(DensePattern::diagonal(2));
        s.a_ineq = DensePattern::full(1, 2).clone();
        s.lower_bounded = vec![true, false];
        let mut prob = QpProblem::new(&s).unwrap();
        prob.fill_p(|_, _| 1.0).unwrap();
        prob.fill_a_ineq(|_, j| if j == 0 { 1.0 } else { 0.0 })
            .unwrap();
        prob.set_b_ineq(0, -1.0).unwrap();
        prob.set_lower(0, 1.0).unwrap();
        let mut qp = DenseQp::new(prob, settings).unwrap();
        let r = qp.solve().unwrap();
        assert_eq!(r.status, QpStatus::PrimalInfeasible, "{settings:?}");
        assert!(qp.solution().iter().all(|x| x.is_nan()));
        // Make it feasible again in place: the same solver recovers.
        qp.problem_mut().set_b_ineq(0, 2.0).unwrap();
        let r = qp.solve().unwrap();
        assert!(r.status.is_usable(), "{settings:?}: {r:?}");
        assert_close(qp.solution(), &[1.0, 0.0], tol(r.status));
    }
}

#[test]
fn writers_refuse_non_finite_values() {
    let s = QpStructure::unconstrained(DensePattern::diagonal(1));
    let mut prob = QpProblem::new(&s).unwrap();
    assert!(prob.set_q(0, f64::NAN).is_err());
    prob.set_p(0, 0, 1.0).unwrap();
    assert!(DenseQp::new(prob, common::TUNED_NO_TIME_LIMIT).is_ok());
}
