//! The true knee past full extension: how often the leg drives it into its extension stop,
//! how fast and how deep. Full extension is q_knee = 0 by the project's convention (knee
//! flexion positive; the shipped URDF's lower knee limit, a mechanical stop). A knee that
//! reaches it moving fast hits the stop (the terminal impact a user feels at the end of
//! swing); the tracking errors, which compare with the desired angle, do not show it.

use serde::Serialize;

/// The knee angle of full extension (rad): past it (below) the knee is in its stop.
pub const KNEE_FULL_EXTENSION: f64 = 0.0;

/// The true knee's visits past full extension.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct StopHits {
    /// Times the knee went from full extension or flexion to past it.
    pub entries: u64,
    /// Cycles it spent past full extension.
    pub cycles: u64,
    /// Largest extension speed at an entry: |q̇| of the first cycle past the stop (rad/s; 0
    /// without an entry).
    pub peak_entry_speed: f64,
    /// Deepest it went past full extension (rad, ≥ 0).
    pub deepest: f64,
}

/// Counts [`StopHits`] from the true knee angle and rate, cycle by cycle.
#[derive(Debug, Clone, Copy, Default)]
pub struct StopWatch {
    hits: StopHits,
    /// Whether the previous cycle's knee was past full extension (`None` before the first).
    was_past: Option<bool>,
}

impl StopWatch {
    /// One cycle's true knee angle (rad) and rate (rad/s). A run that starts past the stop
    /// counts no entry for it.
    pub fn push(&mut self, knee: f64, knee_rate: f64) {
        if !(knee.is_finite() && knee_rate.is_finite()) {
            return;
        }
        let past = knee < KNEE_FULL_EXTENSION;
        if past {
            self.hits.cycles += 1;
            self.hits.deepest = self.hits.deepest.max(KNEE_FULL_EXTENSION - knee);
            if self.was_past == Some(false) {
                self.hits.entries += 1;
                self.hits.peak_entry_speed = self.hits.peak_entry_speed.max(knee_rate.abs());
            }
        }
        self.was_past = Some(past);
    }

    /// The counts so far.
    pub fn hits(&self) -> StopHits {
        self.hits
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn entries_speed_and_depth_of_two_visits() {
        let mut w = StopWatch::default();
        // Flexed, then in at −3 rad/s for 3 cycles (down to −0.02), out, in again at −5.
        for (q, qd) in [
            (0.10, -4.0),
            (0.01, -3.5),
            (-0.005, -3.0),
            (-0.02, -1.0),
            (-0.01, 0.5),
            (0.02, 0.5),
            (-0.001, -5.0),
            (0.003, 1.0),
        ] {
            w.push(q, qd);
        }
        let h = w.hits();
        assert_eq!(h.entries, 2);
        assert_eq!(h.cycles, 4);
        assert_eq!(h.peak_entry_speed, 5.0);
        assert!((h.deepest - 0.02).abs() < 1e-15);
    }

    #[test]
    fn a_run_that_starts_in_the_stop_counts_no_entry_and_nan_is_skipped() {
        let mut w = StopWatch::default();
        w.push(-0.01, -2.0);
        w.push(f64::NAN, -9.0);
        w.push(-0.02, -1.0);
        let h = w.hits();
        assert_eq!(h.entries, 0);
        assert_eq!(h.cycles, 2);
        assert_eq!(h.peak_entry_speed, 0.0);
        assert!((h.deepest - 0.02).abs() < 1e-15);
    }

    #[test]
    fn exactly_at_full_extension_is_not_past_it() {
        let mut w = StopWatch::default();
        for q in [0.1, 0.0, 0.0, 0.1] {
            w.push(q, -1.0);
        }
        assert_eq!(w.hits(), StopHits::default());
    }
}
