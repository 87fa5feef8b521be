//! A function of u ∈ [0, 1] sampled on a uniform grid and read back with cubic Hermite
//! (Catmull–Rom) interpolation: value and slope continuous, so a target built from it has
//! no steps in its rate. Built at set-up (allocates once), evaluated allocation-free.

/// Samples of f at u_i = i / (n − 1), n ≥ 2.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    values: Vec<f64>,
}

impl Table {
    /// The table of `f` on `n` (≥ 2) uniform samples of [0, 1].
    pub fn sample(n: usize, mut f: impl FnMut(f64) -> f64) -> Self {
        let n = n.max(2);
        let step = 1.0 / (n - 1) as f64;
        Self {
            values: (0..n).map(|i| f(i as f64 * step)).collect(),
        }
    }

    /// The samples.
    pub fn values(&self) -> &[f64] {
        &self.values
    }

    fn slope_at(&self, i: usize, h: f64) -> f64 {
        let v = &self.values;
        let last = v.len() - 1;
        if i == 0 {
            (v[1] - v[0]) / h
        } else if i == last {
            (v[last] - v[last - 1]) / h
        } else {
            (v[i + 1] - v[i - 1]) / (2.0 * h)
        }
    }

    /// f(u) and df/du, u clamped to [0, 1] (zero slope outside).
    pub fn eval(&self, u: f64) -> (f64, f64) {
        let v = &self.values;
        let last = v.len() - 1;
        let h = 1.0 / last as f64;
        // NaN lands on the first sample.
        if u.is_nan() || u <= 0.0 {
            return (v[0], 0.0);
        }
        if u >= 1.0 {
            return (v[last], 0.0);
        }
        let i = ((u / h) as usize).min(last - 1);
        let s = (u - i as f64 * h) / h;
        let (p0, p1) = (v[i], v[i + 1]);
        let (m0, m1) = (self.slope_at(i, h) * h, self.slope_at(i + 1, h) * h);
        let (s2, s3) = (s * s, s * s * s);
        let value = (2.0 * s3 - 3.0 * s2 + 1.0) * p0
            + (s3 - 2.0 * s2 + s) * m0
            + (-2.0 * s3 + 3.0 * s2) * p1
            + (s3 - s2) * m1;
        let ds = (6.0 * s2 - 6.0 * s) * p0
            + (3.0 * s2 - 4.0 * s + 1.0) * m0
            + (-6.0 * s2 + 6.0 * s) * p1
            + (3.0 * s2 - 2.0 * s) * m1;
        (value, ds / h)
    }

    /// Whether the samples strictly increase.
    pub fn strictly_increasing(&self) -> bool {
        self.values.windows(2).all(|w| w[1] > w[0])
    }

    /// For a strictly increasing table: the u with f(u) = y, clamped to [0, 1] (bisection on
    /// the samples, then Newton on the interpolant within the segment).
    pub fn inverse(&self, y: f64) -> f64 {
        let v = &self.values;
        let last = v.len() - 1;
        if y.is_nan() || y <= v[0] {
            return 0.0;
        }
        if y >= v[last] {
            return 1.0;
        }
        let h = 1.0 / last as f64;
        let i = v
            .partition_point(|&x| x <= y)
            .saturating_sub(1)
            .min(last - 1);
        let (lo, hi) = (i as f64 * h, (i + 1) as f64 * h);
        let mut u = lo + h * (y - v[i]) / (v[i + 1] - v[i]);
        for _ in 0..3 {
            let (f, df) = self.eval(u);
            if df.abs() < 1e-12 {
                break;
            }
            u = (u - (f - y) / df).clamp(lo, hi);
        }
        u
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cubic_interpolation_is_exact_for_quadratics_inside_and_continuous() {
        let t = Table::sample(11, |u| 3.0 * u * u - u + 2.0);
        // Catmull–Rom reproduces quadratics away from the ends.
        for &u in &[0.25, 0.5, 0.63, 0.77] {
            let (v, d) = t.eval(u);
            assert!((v - (3.0 * u * u - u + 2.0)).abs() < 1e-12, "{u}: {v}");
            assert!((d - (6.0 * u - 1.0)).abs() < 1e-9, "{u}: {d}");
        }
        // Value and slope agree from both sides of a sample.
        let e = 1e-9;
        let (a, da) = t.eval(0.4 - e);
        let (b, db) = t.eval(0.4 + e);
        assert!((a - b).abs() < 1e-8 && (da - db).abs() < 1e-6);
    }

    #[test]
    fn inverse_undoes_eval_on_a_monotone_table() {
        let t = Table::sample(21, |u| u + 0.3 * u * u * u);
        assert!(t.strictly_increasing());
        for i in 0..=50 {
            let u = i as f64 / 50.0;
            let (y, _) = t.eval(u);
            assert!((t.inverse(y) - u).abs() < 1e-9, "{u}");
        }
        assert_eq!(t.inverse(-5.0), 0.0);
        assert_eq!(t.inverse(5.0), 1.0);
    }
}
