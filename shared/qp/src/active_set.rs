//! An exact dense solver for small strictly convex QPs with a handful of inequality rows:
//!
//! ```text
//! min ½ xᵀHx + gᵀx   s.t.   C x ≤ d        (H ≻ 0, N variables, M ≤ 8 rows)
//! ```
//!
//! Written by hand because no maintained crate solves this size allocation-free in a few
//! microseconds: Clarabel (the reference and the fallback) runs ~10 interior-point
//! iterations of ~3 µs each on the condensed ID-CLF-QP; OSQP-style ADMM is inexact; the
//! `quadprog`-type dual active-set codes allocate. With M ≤ 8 rows the KKT point can be
//! found by trying active sets in order of size: for a set S, the equality-constrained
//! problem gives x_S = x_u − Y_S μ_S with Y = H⁻¹Cᵀ, x_u = −H⁻¹g, and
//! (C_S Y_S) μ_S = C_S x_u − d_S. The first S whose x_S meets every row and whose μ_S ≥ 0 is
//! the optimum (the KKT conditions are sufficient, and for H ≻ 0 the optimum is unique).
//! Most cycles stop at S = ∅ or a single row. A set whose rows are dependent (a variable's
//! lower and upper bound together, a zero row) gives a singular system and is skipped: the
//! same point is reached by a smaller set.
//!
//! Nothing allocates (fixed-size matrices); no clock, no panic. When no set qualifies
//! (numerical trouble, or no feasible point) it says so and the caller falls back.

use nalgebra::{SMatrix, SVector};

/// Rows at most (2^M sets are tried at worst).
pub const MAX_ROWS: usize = 8;

/// Why no KKT point was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ActiveSetError {
    /// H is not positive definite.
    NotPositiveDefinite,
    /// The data is not finite.
    NonFinite,
    /// No active set gave a point meeting every row with non-negative multipliers (no
    /// feasible point, or the rows are too ill-conditioned for this method).
    NoKktPoint,
}

/// The solution of one solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ActiveSetSolution<const N: usize, const M: usize> {
    /// The minimiser.
    pub x: SVector<f64, N>,
    /// Multipliers of the rows (0 for inactive rows).
    pub multipliers: SVector<f64, M>,
    /// The active rows, one bit per row.
    pub active: u32,
    /// Active sets tried.
    pub sets_tried: u32,
    /// ½xᵀHx + gᵀx.
    pub objective: f64,
}

/// Relative tolerance of the feasibility and sign tests.
const TOL: f64 = 1e-9;

/// Solves min ½xᵀHx + gᵀx s.t. Cx ≤ d exactly (to rounding).
pub fn solve<const N: usize, const M: usize>(
    h: &SMatrix<f64, N, N>,
    g: &SVector<f64, N>,
    c: &SMatrix<f64, M, N>,
    d: &SVector<f64, M>,
) -> Result<ActiveSetSolution<N, M>, ActiveSetError> {
    if M > MAX_ROWS {
        return Err(ActiveSetError::NoKktPoint);
    }
    let finite = |s: &[f64]| s.iter().all(|v| v.is_finite());
    if !(finite(h.as_slice())
        && finite(g.as_slice())
        && finite(c.as_slice())
        && finite(d.as_slice()))
    {
        return Err(ActiveSetError::NonFinite);
    }
    let chol = h.cholesky().ok_or(ActiveSetError::NotPositiveDefinite)?;
    let x_u = -chol.solve(g);
    let y = chol.solve(&c.transpose()); // N × M, column i = H⁻¹ cᵢ
    let cy = c * y;
    let cx_u = c * x_u;
    // Per-row scales for the feasibility test.
    let row_scale =
        SVector::<f64, M>::from_fn(|i, _| c.row(i).abs().max().max(d[i].abs()).max(1.0));
    let mut tried = 0u32;
    let max_k = M.min(N);
    for k in 0..=max_k {
        for mask in 0u32..(1u32 << M) {
            if mask.count_ones() as usize != k {
                continue;
            }
            tried += 1;
            let Some((x, mu)) = candidate(&x_u, &y, &cy, &cx_u, d, mask) else {
                continue;
            };
            // Primal feasibility of every row, dual sign of the active ones.
            let cx = c * x;
            let feasible = (0..M).all(|i| cx[i] <= d[i] + TOL * row_scale[i].max(cx[i].abs()));
            let mu_scale = mu.amax().max(1.0);
            let signs = (0..M).all(|i| mu[i] >= -TOL * mu_scale);
            if feasible && signs {
                let objective = 0.5 * (x.transpose() * h * x)[0] + g.dot(&x);
                return Ok(ActiveSetSolution {
                    x,
                    multipliers: mu.map(|v| v.max(0.0)),
                    active: mask,
                    sets_tried: tried,
                    objective,
                });
            }
        }
    }
    Err(ActiveSetError::NoKktPoint)
}

/// x_S and μ (zero off S) of active set `mask`, `None` when its rows are dependent.
fn candidate<const N: usize, const M: usize>(
    x_u: &SVector<f64, N>,
    y: &SMatrix<f64, N, M>,
    cy: &SMatrix<f64, M, M>,
    cx_u: &SVector<f64, M>,
    d: &SVector<f64, M>,
    mask: u32,
) -> Option<(SVector<f64, N>, SVector<f64, M>)> {
    // The active rows, compacted: (C Y)_SS μ_S = (C x_u − d)_S.
    let mut idx = [0usize; MAX_ROWS];
    let mut k = 0;
    for i in 0..M {
        if mask & (1 << i) != 0 {
            idx[k] = i;
            k += 1;
        }
    }
    let mut a = [[0.0f64; MAX_ROWS]; MAX_ROWS];
    let mut b = [0.0f64; MAX_ROWS];
    for r in 0..k {
        for c in 0..k {
            a[r][c] = cy[(idx[r], idx[c])];
        }
        b[r] = cx_u[idx[r]] - d[idx[r]];
    }
    let sol = solve_dense(&mut a, &mut b, k)?;
    let mut mu = SVector::<f64, M>::zeros();
    for r in 0..k {
        mu[idx[r]] = sol[r];
    }
    let x = x_u - y * mu;
    (x.iter().all(|v| v.is_finite()) && mu.iter().all(|v| v.is_finite())).then_some((x, mu))
}

/// Solves the leading k × k system by Gaussian elimination with partial pivoting; `None`
/// when a pivot is negligible against the matrix's size (dependent rows).
fn solve_dense(
    a: &mut [[f64; MAX_ROWS]; MAX_ROWS],
    b: &mut [f64; MAX_ROWS],
    k: usize,
) -> Option<[f64; MAX_ROWS]> {
    let scale = (0..k)
        .flat_map(|r| (0..k).map(move |c| (r, c)))
        .fold(0.0f64, |m, (r, c)| m.max(a[r][c].abs()));
    if k > 0 && !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    for col in 0..k {
        let piv = (col..k).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[piv][col].abs() <= 1e-12 * scale {
            return None;
        }
        a.swap(col, piv);
        b.swap(col, piv);
        let pivot_row = a[col];
        for r in col + 1..k {
            let f = a[r][col] / pivot_row[col];
            for (x, p) in a[r][col..k].iter_mut().zip(&pivot_row[col..k]) {
                *x -= f * p;
            }
            b[r] -= f * b[col];
        }
    }
    let mut x = [0.0f64; MAX_ROWS];
    for r in (0..k).rev() {
        let mut v = b[r];
        for c in r + 1..k {
            v -= a[r][c] * x[c];
        }
        x[r] = v / a[r][r];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unconstrained_minimiser_when_no_row_binds() {
        let h = SMatrix::<f64, 2, 2>::new(2.0, 0.0, 0.0, 4.0);
        let g = SVector::<f64, 2>::new(-2.0, -4.0);
        let c = SMatrix::<f64, 1, 2>::new(1.0, 1.0);
        let d = SVector::<f64, 1>::new(10.0);
        let s = solve(&h, &g, &c, &d).unwrap();
        assert!((s.x - SVector::<f64, 2>::new(1.0, 1.0)).amax() < 1e-14);
        assert_eq!(s.active, 0);
    }

    #[test]
    fn a_binding_row_gives_the_projection_with_its_multiplier() {
        // min ½‖x − (1, 1)‖² s.t. x₀ + x₁ ≤ 1: x = (½, ½), μ = ½.
        let h = SMatrix::<f64, 2, 2>::identity();
        let g = SVector::<f64, 2>::new(-1.0, -1.0);
        let c = SMatrix::<f64, 1, 2>::new(1.0, 1.0);
        let d = SVector::<f64, 1>::new(1.0);
        let s = solve(&h, &g, &c, &d).unwrap();
        assert!((s.x - SVector::<f64, 2>::new(0.5, 0.5)).amax() < 1e-14);
        assert!((s.multipliers[0] - 0.5).abs() < 1e-14);
        assert_eq!(s.active, 1);
    }

    #[test]
    fn opposite_bounds_of_one_variable_are_never_active_together() {
        // min ½(x − 3)² s.t. −1 ≤ x ≤ 2 (rows x ≤ 2, −x ≤ 1): x = 2 at the upper bound.
        let h = SMatrix::<f64, 1, 1>::new(1.0);
        let g = SVector::<f64, 1>::new(-3.0);
        let c = SMatrix::<f64, 2, 1>::new(1.0, -1.0);
        let d = SVector::<f64, 2>::new(2.0, 1.0);
        let s = solve(&h, &g, &c, &d).unwrap();
        assert!((s.x[0] - 2.0).abs() < 1e-14);
        assert_eq!(s.active, 0b01);
        assert!((s.multipliers[0] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn no_feasible_point_is_reported() {
        // x ≤ −1 and −x ≤ −1 (x ≥ 1): empty.
        let h = SMatrix::<f64, 1, 1>::new(1.0);
        let g = SVector::<f64, 1>::new(0.0);
        let c = SMatrix::<f64, 2, 1>::new(1.0, -1.0);
        let d = SVector::<f64, 2>::new(-1.0, -1.0);
        assert_eq!(solve(&h, &g, &c, &d), Err(ActiveSetError::NoKktPoint));
    }

    #[test]
    fn indefinite_or_non_finite_data_is_refused() {
        let h = SMatrix::<f64, 1, 1>::new(-1.0);
        let g = SVector::<f64, 1>::new(0.0);
        let c = SMatrix::<f64, 1, 1>::new(1.0);
        let d = SVector::<f64, 1>::new(1.0);
        assert_eq!(
            solve(&h, &g, &c, &d),
            Err(ActiveSetError::NotPositiveDefinite)
        );
        let h = SMatrix::<f64, 1, 1>::new(1.0);
        let d = SVector::<f64, 1>::new(f64::NAN);
        assert_eq!(solve(&h, &g, &c, &d), Err(ActiveSetError::NonFinite));
    }
}
