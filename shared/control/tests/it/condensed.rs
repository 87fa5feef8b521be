//! The condensation (q̈ eliminated through the equality rows) on random problems of the
//! ID-CLF-QP's shape, against the full problem solved as it is: the same minimiser (the
//! elimination is exact, so the two solvers' answers differ only by their accuracy), the
//! same status; the exact solution (the dense active-set solver on the condensed problem)
//! certified optimal for the full problem by its own KKT conditions; and Clarabel on either
//! form reaching the same objective.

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
    #![proptest_config(ProptestConfig::with_cases(256))]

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
        // The exact solution: the active-set solver on the condensed problem, recovered.
        let exact = condensed::solve_active_set(small_qp.problem()).unwrap();
        let xa = e.full_solution(exact.x.as_slice()).unwrap();
        // Certified optimal for the FULL problem, independently of the condensation: it meets
        // the eliminated rows and the bounds, and P x + q is a combination of the equality
        // rows (any sign) and the active inequality rows (non-negative) to rounding.
        let scale = xa.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        for r in 0..N_DOF {
            let ax: f64 = (0..N_VARS).map(|c| full.a_eq(r, c).unwrap() * xa[c]).sum();
            let b = full.b_eq(r).unwrap();
            prop_assert!((ax - b).abs() <= 1e-9 * b.abs().max(1.0) * scale);
        }
        let mut rows: Vec<Vec<f64>> = (0..N_DOF)
            .map(|r| (0..N_VARS).map(|c| full.a_eq(r, c).unwrap()).collect())
            .collect();
        let n_eq = rows.len();
        // Condensed rows in order: the CLF row, u upper (2), u lower (2), ζ lower.
        let unit = |i: usize, sign: f64| {
            let mut v = vec![0.0; N_VARS];
            v[i] = sign;
            v
        };
        let full_rows = [
            (0..N_VARS).map(|c| full.a_ineq(0, c).unwrap()).collect::<Vec<_>>(),
            unit(N_DOF, 1.0),
            unit(N_DOF + 1, 1.0),
            unit(N_DOF, -1.0),
            unit(N_DOF + 1, -1.0),
            unit(N_VARS - 1, -1.0),
        ];
        for (k, row) in full_rows.iter().enumerate() {
            if exact.active & (1 << k) != 0 {
                rows.push(row.clone());
            }
        }
        let grad: Vec<f64> = (0..N_VARS)
            .map(|i| {
                (0..N_VARS).map(|j| full.p(i, j).unwrap() * xa[j]).sum::<f64>() + full.q(i).unwrap()
            })
            .collect();
        let g = nalgebra::DMatrix::from_fn(N_VARS, rows.len(), |i, k| rows[k][i]);
        let minus_grad = nalgebra::DVector::from_iterator(N_VARS, grad.iter().map(|v| -v));
        let mult = g.clone().svd(true, true).solve(&minus_grad, 1e-12).unwrap();
        let residual = (&g * &mult - &minus_grad).amax();
        let gscale = grad.iter().fold(1.0f64, |m, v| m.max(v.abs()));
        prop_assert!(residual <= 1e-8 * gscale, "stationarity residual {}", residual);
        for k in n_eq..rows.len() {
            prop_assert!(mult[k] >= -1e-8 * gscale, "active row multiplier {}", mult[k]);
        }
        // Clarabel on either form lands on the same point to its accuracy (its 1e-8 gap
        // test bounds the objective, not x: on these random problems its x was off by up
        // to 1.7e-5 relative, the full form's more than the condensed one's).
        let f = |x: &[f64]| -> f64 {
            let mut v = 0.0;
            for i in 0..N_VARS {
                for j in 0..N_VARS {
                    v += 0.5 * x[i] * full.p(i, j).unwrap() * x[j];
                }
                v += full.q(i).unwrap() * x[i];
            }
            v
        };
        let x_cond = e.full_solution(small_qp.solution()).unwrap();
        let f_a = f(&xa);
        // Clarabel's gap test is relative to the objective it minimised. The condensed one
        // differs from the full one by a constant (the eliminated q̈ terms) and on these
        // problems is up to 125 times larger: a condensed solve met its 1e-8 gap with the
        // full objective off by 2.5e-6 relative (f_small 122.6, f_full 0.845).
        let (sp, xs) = (small_qp.problem(), small_qp.solution());
        let mut f_small = 0.0;
        for i in 0..xs.len() {
            for j in 0..xs.len() {
                f_small += 0.5 * xs[i] * sp.p(i, j).unwrap() * xs[j];
            }
            f_small += sp.q(i).unwrap() * xs[i];
        }
        let solved = [
            ("full", full_qp.solution(), f_a.abs()),
            ("condensed", &x_cond[..], f_a.abs().max(f_small.abs())),
        ];
        for (what, xc, minimised) in solved {
            let fc = f(xc);
            prop_assert!(
                (fc - f_a).abs() <= 1e-6 * minimised.max(1.0),
                "{} Clarabel objective {} vs exact {} (its own objective's scale {})",
                what, fc, f_a, minimised
            );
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
