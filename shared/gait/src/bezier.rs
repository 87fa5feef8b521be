//! Bézier polynomials in Bernstein form with a fixed maximum degree.
//!
//! y(s) = Σ_{k=0}^{M} α_k C(M,k) s^k (1−s)^{M−k}, s ∈ [0, 1].
//!
//! Storage is a fixed array of [`MAX_DEGREE`] + 1 coefficients with a runtime degree, so a
//! curve is `Copy`, lives inline in a reference, and evaluates without touching the heap.
//! Degree 12 is ample: gait references in the literature use 4–9 (FROST exports 5–7), and
//! past ~12 the Bernstein least-squares problem on sampled gait data becomes ill-conditioned.

use thiserror::Error;

/// Largest supported degree M (so at most 13 coefficients).
pub const MAX_DEGREE: usize = 12;

/// Binomial coefficients C(n, k) for n, k ≤ MAX_DEGREE (Pascal's triangle at compile time).
const BINOMIAL: [[f64; MAX_DEGREE + 1]; MAX_DEGREE + 1] = {
    let mut t = [[0.0; MAX_DEGREE + 1]; MAX_DEGREE + 1];
    let mut n = 0;
    while n <= MAX_DEGREE {
        t[n][0] = 1.0;
        let mut k = 1;
        while k <= n {
            t[n][k] = t[n - 1][k - 1] + if k < n { t[n - 1][k] } else { 0.0 };
            k += 1;
        }
        n += 1;
    }
    t
};

/// C(n, k) as f64 for n, k ≤ [`MAX_DEGREE`] (0 outside the triangle).
pub fn binomial(n: usize, k: usize) -> f64 {
    BINOMIAL
        .get(n)
        .and_then(|row| row.get(k))
        .copied()
        .unwrap_or(0.0)
}

/// Value and first two derivatives of a curve at one parameter value.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BezierPoint {
    /// y(s), in the unit of the coefficients (rad for joint references).
    pub value: f64,
    /// dy/ds.
    pub d1: f64,
    /// d²y/ds².
    pub d2: f64,
}

/// Why a curve could not be built.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum BezierError {
    /// No coefficients: a curve needs at least α_0 (degree 0).
    #[error("a Bézier curve needs at least 1 coefficient (degree 0), got none")]
    Empty,
    /// More coefficients than the fixed storage holds.
    #[error("{got} coefficients means degree {}, but the largest allowed degree is {MAX_DEGREE} ({} coefficients)", got - 1, MAX_DEGREE + 1)]
    TooManyCoefficients {
        /// Number of coefficients given.
        got: usize,
    },
    /// A coefficient is NaN or infinite.
    #[error(
        "coefficient α_{index} is not finite ({value}); all coefficients must be finite numbers"
    )]
    NonFinite {
        /// Index k of α_k.
        index: usize,
        /// The offending value.
        value: f64,
    },
}

/// Evaluation error: the parameter (or the result) is NaN or infinite.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
#[error("Bézier parameter or result is not finite")]
pub struct NonFiniteParameter;

/// A Bézier polynomial of runtime degree M ≤ [`MAX_DEGREE`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bezier {
    coeffs: [f64; MAX_DEGREE + 1],
    degree: usize,
}

impl Bezier {
    /// Builds a curve from α_0..α_M (M = `coeffs.len() − 1`).
    pub fn new(coeffs: &[f64]) -> Result<Self, BezierError> {
        if coeffs.is_empty() {
            return Err(BezierError::Empty);
        }
        if coeffs.len() > MAX_DEGREE + 1 {
            return Err(BezierError::TooManyCoefficients { got: coeffs.len() });
        }
        if let Some((index, &value)) = coeffs.iter().enumerate().find(|(_, c)| !c.is_finite()) {
            return Err(BezierError::NonFinite { index, value });
        }
        let mut c = [0.0; MAX_DEGREE + 1];
        c[..coeffs.len()].copy_from_slice(coeffs);
        Ok(Self {
            coeffs: c,
            degree: coeffs.len() - 1,
        })
    }

    /// Degree M.
    pub fn degree(&self) -> usize {
        self.degree
    }

    /// The coefficients α_0..α_M.
    pub fn coefficients(&self) -> &[f64] {
        &self.coeffs[..=self.degree]
    }

    /// The same polynomial written with degree `degree` (degree elevation, exact up to
    /// rounding). Returns `self` unchanged when `degree` is not above the current degree
    /// or above [`MAX_DEGREE`].
    pub fn elevated(&self, degree: usize) -> Self {
        let mut out = *self;
        while out.degree < degree.min(MAX_DEGREE) {
            // α'_k = (k/(M+1)) α_{k−1} + (1 − k/(M+1)) α_k, k = 0..=M+1.
            let m1 = (out.degree + 1) as f64;
            let mut next = [0.0; MAX_DEGREE + 1];
            for (k, slot) in next.iter_mut().enumerate().take(out.degree + 2) {
                let w = k as f64 / m1;
                let prev = if k > 0 { out.coeffs[k - 1] } else { 0.0 };
                let cur = if k <= out.degree { out.coeffs[k] } else { 0.0 };
                *slot = w * prev + (1.0 - w) * cur;
            }
            out.coeffs = next;
            out.degree += 1;
        }
        out
    }

    /// Value and derivatives at `s`. The polynomial is evaluated as written for any finite
    /// `s` (callers clamp to [0, 1] where the reference must saturate); a non-finite `s`,
    /// or a result that overflows, is an error. Allocation-free.
    pub fn eval(&self, s: f64) -> Result<BezierPoint, NonFiniteParameter> {
        if !s.is_finite() {
            return Err(NonFiniteParameter);
        }
        let p = self.eval_finite(s);
        if p.value.is_finite() && p.d1.is_finite() && p.d2.is_finite() {
            Ok(p)
        } else {
            Err(NonFiniteParameter)
        }
    }

    /// [`Bezier::eval`] without checks, for callers that validated `s` already.
    pub(crate) fn eval_finite(&self, s: f64) -> BezierPoint {
        let m = self.degree;
        let u = 1.0 - s;
        // Powers s^k and (1−s)^k, k = 0..=M, on the stack.
        let mut ps = [1.0; MAX_DEGREE + 1];
        let mut pu = [1.0; MAX_DEGREE + 1];
        for k in 1..=m {
            ps[k] = ps[k - 1] * s;
            pu[k] = pu[k - 1] * u;
        }
        let a = &self.coeffs;
        // Bernstein basis of degree n at index k: C(n,k) s^k (1−s)^(n−k).
        let basis = |n: usize, k: usize| BINOMIAL[n][k] * ps[k] * pu[n - k];

        let mut value = 0.0;
        for (k, ak) in a.iter().enumerate().take(m + 1) {
            value += ak * basis(m, k);
        }
        // dy/ds = M Σ (α_{k+1} − α_k) B_{k,M−1}.
        let mut d1 = 0.0;
        if m >= 1 {
            for k in 0..m {
                d1 += (a[k + 1] - a[k]) * basis(m - 1, k);
            }
            d1 *= m as f64;
        }
        // d²y/ds² = M(M−1) Σ (α_{k+2} − 2α_{k+1} + α_k) B_{k,M−2}.
        let mut d2 = 0.0;
        if m >= 2 {
            for k in 0..m - 1 {
                d2 += (a[k + 2] - 2.0 * a[k + 1] + a[k]) * basis(m - 2, k);
            }
            d2 *= (m * (m - 1)) as f64;
        }
        BezierPoint { value, d1, d2 }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pascal_triangle_matches_known_rows() {
        assert_eq!(binomial(4, 2), 6.0);
        assert_eq!(binomial(12, 6), 924.0);
        assert_eq!(binomial(12, 0), 1.0);
        assert_eq!(binomial(3, 4), 0.0);
        assert_eq!(binomial(13, 1), 0.0);
    }

    #[test]
    fn endpoints_interpolate_first_and_last_coefficient() {
        let b = Bezier::new(&[1.0, -2.0, 5.0, 3.0]).unwrap();
        assert_eq!(b.eval(0.0).unwrap().value, 1.0);
        assert_eq!(b.eval(1.0).unwrap().value, 3.0);
        // End tangents: M (α_1 − α_0) and M (α_M − α_{M−1}).
        assert_eq!(b.eval(0.0).unwrap().d1, 3.0 * (-3.0));
        assert_eq!(b.eval(1.0).unwrap().d1, 3.0 * (3.0 - 5.0));
    }

    #[test]
    fn degree_elevation_keeps_the_polynomial() {
        let b = Bezier::new(&[0.3, -1.0, 2.0]).unwrap();
        let e = b.elevated(5);
        assert_eq!(e.degree(), 5);
        for i in 0..=10 {
            let s = i as f64 / 10.0;
            let (p, q) = (b.eval(s).unwrap(), e.eval(s).unwrap());
            assert!((p.value - q.value).abs() < 1e-14);
            assert!((p.d1 - q.d1).abs() < 1e-12);
            assert!((p.d2 - q.d2).abs() < 1e-11);
        }
        assert_eq!(b.elevated(1), b);
        assert_eq!(b.eval(f64::NAN), Err(NonFiniteParameter));
        assert_eq!(b.eval(f64::INFINITY), Err(NonFiniteParameter));
        // Finite but overflowing: 1e200² is infinite.
        assert_eq!(b.eval(1e200), Err(NonFiniteParameter));
    }

    #[test]
    fn rejects_bad_coefficient_lists() {
        assert_eq!(Bezier::new(&[]), Err(BezierError::Empty));
        assert!(matches!(
            Bezier::new(&[0.0; 14]),
            Err(BezierError::TooManyCoefficients { got: 14 })
        ));
        assert!(matches!(
            Bezier::new(&[0.0, f64::NAN]),
            Err(BezierError::NonFinite { index: 1, .. })
        ));
    }
}
