//! The swing knee's landing: the desired knee angle the swing PD tracks follows the phase
//! reference, but extends no faster than a bound and brakes, at a bounded deceleration, so
//! that it arrives at the reference's end (the heel-strike posture) at rest.
//!
//! Why: the thigh-only swing phase reaches τ = 1 at ~80 % of the stride, while the knee of
//! normal gait extends until ~97 %. Squeezed into τ, the reference's knee extension peaks at
//! ~12 rad/s (Winter's knee: 5.9 rad/s) and stops dead at τ = 1, and in simulation the
//! tracking knee ran past the end posture into its extension stop at ~5 rad/s in every
//! stride. The follower spends the ~0.14 s the phase leaves before heel strike: it lags
//! the reference in terminal swing and lands softly. It also bounds how fast any swing
//! reference (a phase that jumps, a noisy thigh) can make the desired knee extend.
//!
//! The rule, each cycle of length dt, for the follower r with target y_d (rate ẏ_d):
//!
//! - on a swing's first cycle r = y_d, ṙ = ẏ_d (it starts on the reference);
//! - the rate that reaches the reference this cycle, (y_d − r)/dt, bounded below by
//!   −v_max (extension is the knee's negative direction) and by −√(2 a_max (r − y_end))
//!   while above the end angle y_end (0 at or below it): from any rate it can still stop
//!   at y_end with the deceleration a_max;
//! - r ← r + rate·dt. Where no bound acts, r = y_d and ṙ = ẏ_d exactly; r only ever lags
//!   the reference on the extension side, and, the reference being continuous, it meets
//!   it again without a jump.
//!
//! Flexion is not bounded: the reference's flexion after toe-off is its foot clearance.
//! Pure, allocation-free, written by hand: a few lines of this project's policy.
//!
//! The defaults: v_max = 6 rad/s, Winter's fastest knee extension (5.9 rad/s in
//! `config/gait/winter_gait_angles.csv`); a_max = 60 rad/s², about Winter's deceleration
//! from that to rest at heel strike (~5.9 rad/s in ~0.1 s).

/// The landing's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LandingConfig {
    /// Fastest extension of the desired knee angle (rad/s, > 0).
    pub max_extension_rate: f64,
    /// Deceleration towards the end angle (rad/s², > 0).
    pub max_deceleration: f64,
}

impl Default for LandingConfig {
    fn default() -> Self {
        Self {
            max_extension_rate: 6.0,
            max_deceleration: 60.0,
        }
    }
}

/// Longest cycle the follower integrates over (s): a longer gap (a stalled loop) is
/// integrated as this, so a late cycle cannot move r far.
pub const MAX_STEP_S: f64 = 0.005;

/// The follower's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SwingLanding {
    /// (r, ṙ, time of the last step) once a swing has started.
    state: Option<(f64, f64, f64)>,
}

impl SwingLanding {
    /// Forgets the swing: the next step starts on the reference.
    pub fn reset(&mut self) {
        self.state = None;
    }

    /// One cycle at time `t_s` (s) towards the reference `target` (rad) with rate
    /// `target_rate` (rad/s), landing at `end` (rad): returns (r, ṙ). A non-finite input
    /// returns the reference unchanged and restarts from it; time that does not advance
    /// holds r.
    pub fn step(
        &mut self,
        cfg: &LandingConfig,
        target: f64,
        target_rate: f64,
        end: f64,
        t_s: f64,
    ) -> (f64, f64) {
        if ![target, target_rate, end, t_s]
            .iter()
            .all(|v| v.is_finite())
        {
            self.state = None;
            return (target, target_rate);
        }
        let Some((r, _, t_last)) = self.state else {
            self.state = Some((target, target_rate, t_s));
            return (target, target_rate);
        };
        if t_s <= t_last {
            self.state = Some((r, 0.0, t_last));
            return (r, 0.0);
        }
        let dt = (t_s - t_last).min(MAX_STEP_S);
        let free = (target - r) / dt;
        let above = r - end;
        let braking = if above > 0.0 {
            -(2.0 * cfg.max_deceleration * above).sqrt()
        } else {
            0.0
        };
        let bound = braking.max(-cfg.max_extension_rate);
        let (next, rate) = if free >= bound {
            (target, target_rate)
        } else if r >= end && r + bound * dt < end {
            // The last braking step lands on the end angle, not past it.
            (end, (end - r) / dt)
        } else {
            (r + bound * dt, bound)
        };
        self.state = Some((next, rate, t_s));
        (next, rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.001;

    /// Runs the follower on y_d(t) for `n` cycles, returning (t, r, ṙ, y_d) per cycle.
    fn run(
        cfg: &LandingConfig,
        end: f64,
        n: usize,
        yd: impl Fn(f64) -> (f64, f64),
    ) -> Vec<(f64, f64, f64, f64)> {
        let mut l = SwingLanding::default();
        (0..n)
            .map(|i| {
                let t = i as f64 * DT;
                let (y, v) = yd(t);
                let (r, rd) = l.step(cfg, y, v, end, t);
                (t, r, rd, y)
            })
            .collect()
    }

    #[test]
    fn a_slow_reference_is_followed_exactly() {
        // 0.3 rad amplitude at 1 Hz: at most 1.9 rad/s, far from every bound.
        let cfg = LandingConfig::default();
        let w = 2.0 * std::f64::consts::PI;
        let out = run(&cfg, -1.0, 2000, |t| {
            (0.6 + 0.3 * (w * t).sin(), 0.3 * w * (w * t).cos())
        });
        for (_, r, _, y) in out {
            assert_eq!(r, y);
        }
    }

    #[test]
    fn a_step_to_full_extension_lands_at_the_end_at_rest_within_the_bounds() {
        // The reference jumps from 1.1 rad to the end angle 0.07 and stays there: the
        // follower must extend at ≤ v_max, decelerate at ≈ a_max, never pass the end, and
        // arrive (analytically: d = v²/2a of braking after the cruise).
        let cfg = LandingConfig::default();
        let end = 0.07;
        let out = run(&cfg, end, 600, |t| {
            if t < 0.0005 { (1.1, 0.0) } else { (end, 0.0) }
        });
        let mut prev_rate = 0.0;
        for &(t, r, rd, _) in &out {
            assert!(r >= end - 1e-12, "passed the end at t = {t}: {r}");
            assert!(
                rd >= -cfg.max_extension_rate - 1e-9,
                "too fast at t = {t}: {rd}"
            );
            if t > 0.01 {
                // Deceleration. The discrete √ law changes |v| by
                // |v| (1 − √(1 − 2 a_max dt / |v|)): a_max (1 + a_max dt / 2|v| + …) while
                // fast, at most 2 a_max while |v| ≥ 2 a_max dt. The last step lands on the
                // end from |v| ≤ (1 + √5) a_max dt (it lands once d ≤ 2 a_max dt²).
                if rd > prev_rate {
                    let a = (rd - prev_rate) / DT;
                    let allowed = if rd == 0.0 {
                        1.0 + 5f64.sqrt()
                    } else if prev_rate.abs() >= 1.0 {
                        1.05
                    } else {
                        2.0
                    };
                    assert!(
                        a <= allowed * cfg.max_deceleration + 1e-6,
                        "{a} rad/s² at t = {t} from {prev_rate} rad/s"
                    );
                }
            }
            prev_rate = rd;
        }
        let cruise = (1.1 - end) / cfg.max_extension_rate;
        let braking = cfg.max_extension_rate / cfg.max_deceleration;
        let arrived = out.iter().find(|o| (o.1 - end).abs() < 1e-9).unwrap().0;
        // Cruise + braking, the latter half of it covered at the average speed: between
        // the time at v_max and that plus the braking time.
        assert!(
            arrived > cruise && arrived < cruise + braking + 0.01,
            "{arrived}"
        );
        assert!(out.last().unwrap().2.abs() < 1e-12);
    }

    #[test]
    fn flexion_is_not_bounded_and_a_reference_below_the_end_is_not_followed_past_it() {
        let cfg = LandingConfig::default();
        // A fast flexion at 20 rad/s: followed exactly.
        let out = run(&cfg, 0.0, 50, |t| (0.2 + 20.0 * t, 20.0));
        assert!(out.iter().all(|o| o.1 == o.3 && o.2 == 20.0));
        // A reference that goes below the end angle: r stops at the end.
        let out = run(&cfg, 0.1, 1000, |t| (0.3 - 0.5 * t, -0.5));
        assert!(out.iter().all(|o| o.1 >= 0.1 - 1e-12));
        assert!((out.last().unwrap().1 - 0.1).abs() < 1e-9);
    }

    #[test]
    fn bad_input_and_stalled_time_do_not_move_it() {
        let cfg = LandingConfig::default();
        let mut l = SwingLanding::default();
        assert_eq!(l.step(&cfg, 1.0, 0.0, 0.07, 0.0), (1.0, 0.0));
        // Time goes back: held at rest.
        assert_eq!(l.step(&cfg, 0.07, 0.0, 0.07, -1.0), (1.0, 0.0));
        // A 10 s gap counts as MAX_STEP_S.
        let (r, _) = l.step(&cfg, 0.07, 0.0, 0.07, 10.0);
        assert!(
            (1.0 - r) <= cfg.max_extension_rate * MAX_STEP_S + 1e-12,
            "{r}"
        );
        // NaN: the reference passes through, the follower restarts on it.
        let (r, rd) = l.step(&cfg, f64::NAN, 0.0, 0.07, 10.001);
        assert!(r.is_nan() && rd == 0.0);
        assert_eq!(l.step(&cfg, 0.5, 1.0, 0.07, 10.002), (0.5, 1.0));
    }
}
