//! The ramp fit's weights ([`crate::WindowFit::Ramp`]): the least-noise combination of a
//! window's N residual estimates that passes a ramp without lag and cancels an alternation
//! from one cycle to the next. Apart from the estimator, whose source is kept free of any
//! factorisation (its D is only ever multiplied), because this one solves a 3 × 3 system once
//! at set-up.

use crate::residual::MAX_WINDOW;

/// The least-norm weights over `n` ≥ 3 samples with Σw = 1 (a constant passes), Σ j w_j = 0
/// (a ramp passes without lag) and Σ (−1)^j w_j = 0 (an alternation from one cycle to the
/// next cancels), as their coefficients (a, b, c): w_j = a + b j + c (−1)^j, j = 0 the newest
/// (w = Aᵀ(AAᵀ)⁻¹ e₁, A the three rows 1, j, (−1)^j). `None` for n < 3 or n > [`MAX_WINDOW`].
pub fn ramp_coefficients(n: usize) -> Option<[f64; 3]> {
    if !(3..=MAX_WINDOW).contains(&n) {
        return None;
    }
    let gram: nalgebra::Matrix3<f64> = (0..n).map(|j| row(j) * row(j).transpose()).sum();
    let y = gram.lu().solve(&nalgebra::Vector3::new(1.0, 0.0, 0.0))?;
    y.iter().all(|v| v.is_finite()).then(|| [y[0], y[1], y[2]])
}

/// The weight of the j-th newest sample under the coefficients of [`ramp_coefficients`].
pub fn ramp_weight(coefficients: &[f64; 3], j: usize) -> f64 {
    nalgebra::Vector3::from(*coefficients).dot(&row(j))
}

/// The weights themselves, newest first, zero past `n`.
pub fn ramp_weights(n: usize) -> Option<[f64; MAX_WINDOW]> {
    let c = ramp_coefficients(n)?;
    let mut w = [0.0; MAX_WINDOW];
    for (j, slot) in w.iter_mut().enumerate().take(n) {
        *slot = ramp_weight(&c, j);
    }
    Some(w)
}

/// A's column j: (1, j, (−1)^j).
fn row(j: usize) -> nalgebra::Vector3<f64> {
    let sign = if j.is_multiple_of(2) { 1.0 } else { -1.0 };
    nalgebra::Vector3::new(1.0, j as f64, sign)
}
