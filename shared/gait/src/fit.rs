//! Least-squares fit of Bézier coefficients to samples (τ_i, y_i), set-up only.
//!
//! Solves min ‖A α − y‖₂ with A_ik = B_{k,M}(τ_i) by SVD (nalgebra `DMatrix`), after
//! eliminating the coefficients fixed by endpoint constraints: a value at τ = 0 fixes α_0,
//! a slope there fixes α_1 = α_0 + y'(0)/M (and symmetrically α_M, α_{M−1} at τ = 1).

use crate::bezier::{Bezier, BezierError, MAX_DEGREE, binomial};
use nalgebra::{DMatrix, DVector};
use thiserror::Error;

/// Constraint on one end of the fitted curve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Endpoint {
    /// Nothing imposed.
    #[default]
    Free,
    /// The curve passes exactly through this value.
    Value(f64),
    /// Exact value and slope dy/dτ.
    ValueSlope(f64, f64),
}

/// Result of a fit: the curve and its error on the fitted samples.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fit {
    /// The fitted curve.
    pub curve: Bezier,
    /// Root-mean-square of y(τ_i) − y_i over the samples (unit of y).
    pub rms: f64,
    /// Largest |y(τ_i) − y_i| over the samples (unit of y).
    pub max_abs: f64,
}

/// Why a fit failed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum FitError {
    /// Degree outside 0..=MAX_DEGREE.
    #[error("degree {degree} is not supported; allowed degrees are 0..={MAX_DEGREE}")]
    Degree {
        /// Requested degree.
        degree: usize,
    },
    /// τ and y have different lengths.
    #[error("{taus} τ samples but {ys} y samples; they must pair up one to one")]
    LengthMismatch {
        /// Number of τ values.
        taus: usize,
        /// Number of y values.
        ys: usize,
    },
    /// A sample is NaN or infinite.
    #[error("sample {index} is not finite (τ = {tau}, y = {y}); all samples must be finite")]
    NonFinite {
        /// Sample index.
        index: usize,
        /// Its τ.
        tau: f64,
        /// Its y.
        y: f64,
    },
    /// An endpoint constraint is NaN or infinite.
    #[error("an endpoint constraint is not finite; values and slopes must be finite")]
    NonFiniteConstraint,
    /// Constraints at both ends would fix the same coefficient.
    #[error(
        "degree {degree} is too low for these endpoint constraints (they fix {fixed} coefficients, some twice); use a degree of at least {needed}"
    )]
    ConstraintsNeedHigherDegree {
        /// Requested degree.
        degree: usize,
        /// Number of coefficients the constraints fix.
        fixed: usize,
        /// Smallest degree that separates them.
        needed: usize,
    },
    /// Too few or too clustered samples to determine the free coefficients.
    #[error(
        "the samples do not determine the {free} free coefficients ({samples} samples, numerical rank {rank}); add samples spread over τ or lower the degree"
    )]
    RankDeficient {
        /// Number of free coefficients.
        free: usize,
        /// Number of samples.
        samples: usize,
        /// Numerical rank of the reduced design matrix.
        rank: usize,
    },
    /// The solved coefficients did not form a valid curve.
    #[error(transparent)]
    Curve(#[from] BezierError),
}

/// Fits a degree-`degree` Bézier curve to the samples with optional endpoint constraints.
pub fn fit_bezier(
    taus: &[f64],
    ys: &[f64],
    degree: usize,
    start: Endpoint,
    end: Endpoint,
) -> Result<Fit, FitError> {
    if degree > MAX_DEGREE {
        return Err(FitError::Degree { degree });
    }
    if taus.len() != ys.len() {
        return Err(FitError::LengthMismatch {
            taus: taus.len(),
            ys: ys.len(),
        });
    }
    if let Some(index) = (0..taus.len()).find(|&i| !taus[i].is_finite() || !ys[i].is_finite()) {
        return Err(FitError::NonFinite {
            index,
            tau: taus[index],
            y: ys[index],
        });
    }
    let m = degree;
    let n_coef = m + 1;
    // Fixed coefficients from the constraints, as (index, value) pairs.
    let mf = m.max(1) as f64;
    let mut fixed: Vec<(usize, f64)> = Vec::new();
    match start {
        Endpoint::Free => {}
        Endpoint::Value(v) => fixed.push((0, v)),
        Endpoint::ValueSlope(v, d) => fixed.extend([(0, v), (1, v + d / mf)]),
    }
    // End constraints are expressed relative to α_M; resolved below.
    let end_fix: Vec<(usize, f64)> = match end {
        Endpoint::Free => vec![],
        Endpoint::Value(v) => vec![(m, v)],
        Endpoint::ValueSlope(v, d) => vec![(m, v), (m.wrapping_sub(1), v - d / mf)],
    };
    fixed.extend(end_fix);
    if fixed.iter().any(|(_, v)| !v.is_finite()) {
        return Err(FitError::NonFiniteConstraint);
    }
    let mut is_fixed = vec![false; n_coef];
    for &(k, _) in &fixed {
        if k >= n_coef || is_fixed[k] {
            let needed = fixed.len().saturating_sub(1).max(1);
            return Err(FitError::ConstraintsNeedHigherDegree {
                degree,
                fixed: fixed.len(),
                needed,
            });
        }
        is_fixed[k] = true;
    }
    let free: Vec<usize> = (0..n_coef).filter(|&k| !is_fixed[k]).collect();

    let design = DMatrix::from_fn(taus.len(), n_coef, |i, k| bernstein(m, k, taus[i]));
    let mut alpha = vec![0.0; n_coef];
    for &(k, v) in &fixed {
        alpha[k] = v;
    }
    if !free.is_empty() {
        // Right-hand side minus the fixed columns' contribution.
        let rhs = DVector::from_fn(taus.len(), |i, _| {
            ys[i] - fixed.iter().map(|&(k, v)| design[(i, k)] * v).sum::<f64>()
        });
        let reduced = DMatrix::from_fn(taus.len(), free.len(), |i, j| design[(i, free[j])]);
        let svd = reduced.svd(true, true);
        let smax = svd.singular_values.max();
        let tol = smax * 1e-10;
        let rank = svd.singular_values.iter().filter(|&&s| s > tol).count();
        if taus.len() < free.len() || rank < free.len() || smax <= 0.0 {
            return Err(FitError::RankDeficient {
                free: free.len(),
                samples: taus.len(),
                rank,
            });
        }
        let sol = svd.solve(&rhs, tol).map_err(|_| FitError::RankDeficient {
            free: free.len(),
            samples: taus.len(),
            rank,
        })?;
        for (j, &k) in free.iter().enumerate() {
            alpha[k] = sol[j];
        }
    }
    let curve = Bezier::new(&alpha)?;
    let (rms, max_abs) = fit_errors(&curve, taus, ys);
    Ok(Fit {
        curve,
        rms,
        max_abs,
    })
}

/// RMS and max |y(τ_i) − y_i| of `curve` over the samples (0, 0 for no samples).
pub fn fit_errors(curve: &Bezier, taus: &[f64], ys: &[f64]) -> (f64, f64) {
    let n = taus.len().min(ys.len());
    if n == 0 {
        return (0.0, 0.0);
    }
    let mut sq = 0.0;
    let mut max_abs: f64 = 0.0;
    for (t, y) in taus.iter().zip(ys) {
        let r = curve.eval_finite(*t).value - y;
        sq += r * r;
        max_abs = max_abs.max(r.abs());
    }
    ((sq / n as f64).sqrt(), max_abs)
}

/// Bernstein basis B_{k,M}(τ) = C(M,k) τ^k (1−τ)^(M−k).
fn bernstein(m: usize, k: usize, tau: f64) -> f64 {
    binomial(m, k) * tau.powi(k as i32) * (1.0 - tau).powi((m - k) as i32)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn straight_line_is_fitted_exactly_by_degree_one() {
        let taus = [0.0, 0.25, 0.5, 1.0];
        let ys = [1.0, 1.5, 2.0, 3.0];
        let f = fit_bezier(&taus, &ys, 1, Endpoint::Free, Endpoint::Free).unwrap();
        assert!((f.curve.coefficients()[0] - 1.0).abs() < 1e-12);
        assert!((f.curve.coefficients()[1] - 3.0).abs() < 1e-12);
        assert!(f.max_abs < 1e-12);
    }

    #[test]
    fn too_few_samples_is_rank_deficient() {
        let e = fit_bezier(&[0.1, 0.2], &[1.0, 2.0], 4, Endpoint::Free, Endpoint::Free);
        assert!(matches!(e, Err(FitError::RankDeficient { free: 5, .. })));
    }

    #[test]
    fn clashing_constraints_are_rejected() {
        let e = fit_bezier(
            &[0.5],
            &[1.0],
            2,
            Endpoint::ValueSlope(0.0, 1.0),
            Endpoint::ValueSlope(1.0, 0.0),
        );
        assert!(matches!(
            e,
            Err(FitError::ConstraintsNeedHigherDegree { degree: 2, .. })
        ));
    }
}
