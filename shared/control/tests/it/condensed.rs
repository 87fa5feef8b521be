//! The condensation (q̈ eliminated through the equality rows) on random problems of the
//! ID-CLF-QP's shape, against the full problem solved as it is: the same minimiser (the
//! elimination is exact, so the two solvers' answers differ only by their accuracy), the
//! same status, and the recovered q̈ satisfies the eliminated rows; and the dense
//! active-set solver against Clarabel on the same condensed problems.

use nalgebra::{SMatrix, SVector};
use proptest::prelude::*;
use stance_control::N_DOF;
use stance_control::condensed::{self, N_KEPT};
use stance_control::idclf::N_VARS;
use stance_qp::{DensePattern, DenseQp, QpProblem, QpSettings, QpStatus, QpStructure};

/// The full structure: P dense, 5 dense equality rows, 1 dense inequality row, bounds on
/// the kept variables u (both sides) and ζ (below), none on q̈.
fn full_structure() -> QpStructure {
    let mut lower = vec![false; N_VARS];
    let mut upper = vec![false; N_VARS];
    for i in N_DOF..N_DOF + 2 {
        lower[i] = true;
        upper[i] = true;
    }
    lower[N_VARS - 1] = true;
    QpStructure {
        n: N_VARS,
        p: DensePattern::full(N_VARS, N_VARS),
        a_eq: DensePattern::full(N_DOF, N_VARS),
        a_ineq: DensePattern::full(1, N_VARS),
        lower_bounded: lower,
        upper_bounded: upper,
    }
}

/// A random instance from `v` (values in [−1, 1]): P = LLᵀ + 0.1 I (positive definite),
/// the equality block D = MMᵀ + I (a mass matrix), E and b free, one inequality row,
/// |u| ≤ `limit`, ζ ≥ 0.
fn instance(v: &[f64], limit: f64) -> QpProblem {
    let mut it = v.iter().copied().cycle();
    let mut next = move || it.next().unwrap_or(0.0);
    let l = SMatrix::<f64, N_VARS, N_VARS>::from_fn(|_, _| next());
    let p = l * l.transpose() + SMatrix::<f64, N_VARS, N_VARS>::identity() * 0.1;
    let m = SMatrix::<f64, N_DOF, N_DOF>::from_fn(|_, _| next());
    let d = m * m.transpose() + SMatrix::<f64, N_DOF, N_DOF>::identity();
    let e = SMatrix::<f64, N_DOF, N_KEPT>::from_fn(|_, _| 3.0 * next());
    let b = SVector::<f64, N_DOF>::from_fn(|_, _| 10.0 * next());
    let q = SVector::<f64, N_VARS>::from_fn(|_, _| 5.0 * next());
    let a = SVector::<f64, N_VARS>::from_fn(|_, _| next());
    let rhs = next();
    let mut pr = QpProblem::new(&full_structure()).unwrap();
    pr.fill_p(|i, j| p[(i, j)]).unwrap();
    pr.set_q_all(q.as_slice()).unwrap();
    pr.fill_a_eq(|r, c| {
        if c < N_DOF {
            d[(r, c)]
        } else {
            e[(r, c - N_DOF)]
        }
    })
    .unwrap();
    pr.set_b_eq_all(b.as_slice()).unwrap();
    pr.fill_a_ineq(|_, c| a[c]).unwrap();
    pr.set_b_ineq(0, rhs).unwrap();
    for i in N_DOF..N_DOF + 2 {
        pr.set_lower(i, -limit).unwrap();
        pr.set_upper(i, limit).unwrap();
    }
    pr.set_lower(N_VARS - 1, 0.0).unwrap();
    pr
}

fn settings() -> QpSettings {
    QpSettings::Tuned {
        max_iter: 200,
        time_limit_s: f64::INFINITY,
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    #[test]
    fn condensed_and_full_problems_have_the_same_minimiser(
        v in prop::collection::vec(-1.0f64..1.0, 211),
        limit in 0.05f64..5.0,
    ) {
        let full = instance(&v, limit);
        let mut full_qp = DenseQp::new(full.clone(), settings()).unwrap();
        let full_res = full_qp.solve().unwrap();
        let mut small = QpProblem::new(&condensed::structure(&full_structure())).unwrap();
        let e = condensed::condense(&full, &mut small).unwrap();
        let mut small_qp = DenseQp::new(small, settings()).unwrap();
        let small_res = small_qp.solve().unwrap();
        prop_assert_eq!(full_res.status, QpStatus::Solved);
        prop_assert_eq!(small_res.status, QpStatus::Solved);
        let x = e.full_solution(small_qp.solution()).unwrap();
        let xf = full_qp.solution();
        // Both solve to Clarabel's 1e-8 tolerances on a problem curved by ≥ 0.1: 1e-5 on
        // O(1..10) variables leaves a wide margin over the solvers' difference and none for
        // a wrong elimination (a sign or a dropped term moves x by O(1)).
        let scale = xf.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for i in 0..N_VARS {
            prop_assert!(
                (x[i] - xf[i]).abs() <= 1e-5 * scale,
                "x[{}]: condensed {} vs full {}", i, x[i], xf[i]
            );
        }
        // The active-set solver on the same condensed problem: the same point.
        let exact = condensed::solve_active_set(small_qp.problem()).unwrap();
        let xa = e.full_solution(exact.x.as_slice()).unwrap();
        for i in 0..N_VARS {
            prop_assert!(
                (xa[i] - xf[i]).abs() <= 1e-5 * scale,
                "x[{}]: active set {} vs full {}", i, xa[i], xf[i]
            );
        }
        // The recovered q̈ satisfies the eliminated rows exactly (up to rounding).
        for r in 0..N_DOF {
            let ax: f64 = (0..N_VARS).map(|c| full.a_eq(r, c).unwrap() * x[c]).sum();
            let b = full.b_eq(r).unwrap();
            prop_assert!((ax - b).abs() <= 1e-9 * b.abs().max(1.0) * scale);
        }
    }
}

#[test]
fn a_problem_of_another_shape_is_refused() {
    let full = instance(&[0.3, -0.2, 0.5, 0.1], 1.0);
    // Wrong output structure: the full one instead of the condensed one.
    let mut wrong = QpProblem::new(&full_structure()).unwrap();
    assert_eq!(
        condensed::condense(&full, &mut wrong),
        Err(condensed::CondenseError::Shape)
    );
}

#[test]
fn a_singular_equality_block_is_refused() {
    let mut full = instance(&[0.3, -0.2, 0.5, 0.1], 1.0);
    full.fill_a_eq(|r, c| if c < N_DOF && r == 0 { 0.0 } else { 1.0 })
        .unwrap();
    let mut small = QpProblem::new(&condensed::structure(&full_structure())).unwrap();
    assert_eq!(
        condensed::condense(&full, &mut small),
        Err(condensed::CondenseError::Singular)
    );
}
