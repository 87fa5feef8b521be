//! The chatter figure: the share of a record's power above a frequency, from its
//! periodogram (mean removed, no window: Parseval's split of the variance).

use rustfft::FftPlanner;
use rustfft::num_complex::Complex;

/// The share of the power of `x` (sampled every `dt` s) above `hz`: the periodogram of the
/// mean-removed record, Σ_{f > hz} |X(f)|² / Σ_{f > 0} |X(f)|² over the one-sided bins.
/// NaN for fewer than 4 samples or a constant record.
pub fn power_share_above(x: &[f32], dt: f64, hz: f64) -> f64 {
    let n = x.len();
    if n < 4 {
        return f64::NAN;
    }
    let mean = x.iter().map(|v| f64::from(*v)).sum::<f64>() / n as f64;
    let mut buf: Vec<Complex<f64>> = x
        .iter()
        .map(|v| Complex::new(f64::from(*v) - mean, 0.0))
        .collect();
    FftPlanner::new().plan_fft_forward(n).process(&mut buf);
    let (mut high, mut total) = (0.0, 0.0);
    for (k, c) in buf.iter().enumerate().take(n / 2 + 1).skip(1) {
        let p = c.norm_sqr();
        total += p;
        if k as f64 / (n as f64 * dt) > hz {
            high += p;
        }
    }
    if total > 0.0 { high / total } else { f64::NAN }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sine(n: usize, hz: f64, amp: f64) -> Vec<f64> {
        (0..n)
            .map(|i| amp * (2.0 * core::f64::consts::PI * hz * i as f64 * 1e-3).sin())
            .collect()
    }

    /// Two sines on exact bins: the share is their power ratio, as Parseval says.
    #[test]
    fn power_share_splits_two_tones_by_their_power() {
        let n = 10_000;
        let lo = sine(n, 1.0, 3.0);
        let hi = sine(n, 100.0, 1.0);
        let x: Vec<f32> = lo.iter().zip(&hi).map(|(a, b)| (a + b) as f32).collect();
        let s = power_share_above(&x, 1e-3, 40.0);
        assert!((s - 1.0 / 10.0).abs() < 1e-5, "{s}");
        assert!(power_share_above(&[1.0; 100], 1e-3, 40.0).is_nan());
    }
}
