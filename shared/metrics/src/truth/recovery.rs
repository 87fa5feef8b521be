//! The recovery figure (the study's §7.4 start off the trajectory): how the knee came back
//! to its reference in the stance after a pushed swing, from the true heel strike to the
//! first cycle from which it stays within 1°.

use serde::Serialize;
use stance_msgs::Domain;

/// How the knee came back to its reference in the stance that started off it. Its cycles run
/// from the true heel strike to the true toe-off or to the controller's switch to swing,
/// whichever is first: from the switch the desired is the swing reference's, and what the knee
/// does against it in the last cycles of true stance is not the stance law's recovery.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq)]
pub struct Recovery {
    /// The heel strike that ended the pushed swing (s of simulated time).
    pub heel_strike_s: f64,
    /// |true knee − desired| at that heel strike (the first stance cycle; rad).
    pub initial_error: f64,
    /// Largest |true knee − desired| in that stance (rad).
    pub peak_error: f64,
    /// From the heel strike to the first cycle with the error inside [`RECOVERY_BAND_RAD`]
    /// (s); `None` when it never came inside in that stance.
    pub first_inside_s: Option<f64>,
    /// From the heel strike to the first cycle from which the error stays below
    /// [`RECOVERY_BAND_RAD`] to the end of the stance (s); `None` when it was still outside
    /// at the stance's end (or the run ended first).
    pub settle_s: Option<f64>,
    /// The stance's length (s; to the end of the run when it ended in stance).
    pub stance_s: f64,
}

/// The error band of the recovery figure: 1° (rad).
pub const RECOVERY_BAND_RAD: f64 = 1.0 * core::f64::consts::PI / 180.0;

/// The stance being watched for the recovery.
#[derive(Debug, Clone)]
pub(super) struct RecoveryWatch {
    pub(super) heel_strike_seq: u64,
    /// First watched seq (the heel strike's).
    pub(super) start_seq: u64,
    /// First seq of the swing after it, once seen.
    pub(super) end_seq: Option<u64>,
    /// (seq, |true knee − desired| in rad, the controller's domain) of each watched cycle, in
    /// the order they paired (not always seq order: kept and sorted at the end).
    pub(super) cycles: Vec<(u64, f64, Option<Domain>)>,
}

/// At most this many watched cycles are kept (60 s at 1 kHz; a stance is under 1 s).
pub(super) const RECOVERY_MAX_CYCLES: usize = 60_000;

impl RecoveryWatch {
    /// The recovery figures of the watched stance, at `period_s` per cycle, the newest
    /// truth sample being `last_truth_seq`.
    pub(super) fn recovery(&self, period_s: f64, last_truth_seq: Option<u64>) -> Recovery {
        let w = self;
        let p = period_s;
        let end = w.end_seq.or(last_truth_seq.map(|s| s + 1));
        let mut cycles = w.cycles.clone();
        cycles.sort_by_key(|c| c.0);
        cycles.dedup_by_key(|c| c.0);
        // The controller's switch to swing after its first stance cycle ends the count.
        let stance_from = cycles
            .iter()
            .find(|c| c.2 == Some(Domain::Stance))
            .map(|c| c.0);
        let left = stance_from.and_then(|s| {
            cycles
                .iter()
                .find(|c| c.0 > s && c.2 == Some(Domain::Swing))
                .map(|c| c.0)
        });
        cycles.retain(|c| left.is_none_or(|l| c.0 < l));
        let outside = |c: &&(u64, f64, Option<Domain>)| c.1 >= RECOVERY_BAND_RAD;
        let last_above = cycles.iter().rev().find(outside).map(|c| c.0);
        let first_inside = cycles.iter().find(|c| !outside(c)).map(|c| c.0);
        let last_seq = cycles.last().map(|c| c.0);
        // Settled when the last counted cycle is inside the band; from the cycle after the
        // last one outside it (the first watched one when none was).
        let settled = last_seq.is_some() && last_above != last_seq && w.end_seq.is_some();
        Recovery {
            heel_strike_s: w.heel_strike_seq as f64 * p,
            initial_error: cycles.first().map_or(f64::NAN, |c| c.1),
            peak_error: cycles.iter().fold(0.0, |m, c| m.max(c.1)),
            first_inside_s: first_inside.map(|f| (f - w.start_seq) as f64 * p),
            settle_s: settled
                .then(|| (last_above.map_or(w.start_seq, |a| a + 1) - w.start_seq) as f64 * p),
            stance_s: end.map_or(f64::NAN, |e| e.saturating_sub(w.start_seq) as f64 * p),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::truth::tests::truth;
    use crate::truth::{TruthMetrics, WalkSettings};
    use stance_msgs::ControllerDiag;

    /// A walk of stance 0–4, swing 5–9 (toe-off at 5 ms), stance 10–29, swing 30–39 with
    /// the recovery window `window`; the true knee − desired is `error(seq)`.
    fn recovery_walk(window: (f64, f64), error: impl Fn(u64) -> f64) -> Option<Recovery> {
        recovery_walk_with(window, error, |_| None)
    }

    /// [`recovery_walk`] with the controller's domain of cycle k given (`None`: unknown, as
    /// a diagnostic without one).
    fn recovery_walk_with(
        window: (f64, f64),
        error: impl Fn(u64) -> f64,
        controller: impl Fn(u64) -> Option<Domain>,
    ) -> Option<Recovery> {
        recovery_walk_ordered(window, error, controller, false)
    }

    /// [`recovery_walk_with`], the diagnostics pushed after every truth sample, newest first
    /// when `reversed` (each pairs with its truth as it arrives).
    fn recovery_walk_ordered(
        window: (f64, f64),
        error: impl Fn(u64) -> f64,
        controller: impl Fn(u64) -> Option<Domain>,
        reversed: bool,
    ) -> Option<Recovery> {
        let settings = WalkSettings {
            recovery_window_s: Some(window),
            ..WalkSettings::default()
        };
        let mut m = TruthMetrics::new(settings, 0);
        let mut diags = Vec::new();
        for k in 0..40u64 {
            let domain = if (5..10).contains(&k) || k >= 30 {
                Domain::Swing
            } else {
                Domain::Stance
            };
            let mut t = truth(k, domain, 0.0, [0.0; 2]);
            t.q[3] = error(k);
            let mut d = ControllerDiag::default();
            d.header.seq = k;
            d.header.stamp_ns = k * 1_000_000;
            d.desired = [0.0, 0.0];
            d.domain = controller(k).map_or(0, Domain::to_raw);
            m.push_truth(&t);
            if reversed {
                diags.push(d);
            } else {
                m.push_diag(&d);
            }
        }
        for d in diags.iter().rev() {
            m.push_diag(d);
        }
        m.summary().recovery
    }

    /// The recovery: the stance after the first toe-off in the window, from its heel strike
    /// to the first cycle from which the knee stays within 1° to the end of that stance.
    #[test]
    fn the_recovery_is_timed_from_the_heel_strike_to_staying_inside_one_degree() {
        // 0.17 rad at the heel strike (10), falling by 0.017 rad per cycle: 18 is 1.95°, 19
        // is 0.97°, 20 on 0; a 2° blip in the swing after does not count.
        let falling = |k: u64| match k {
            10..=20 => 0.017 * (20 - k) as f64,
            35 => 0.035,
            _ => 0.0,
        };
        let r = recovery_walk((0.005, 1.0), falling).expect("watched");
        assert!((r.heel_strike_s - 0.010).abs() < 1e-12);
        assert!((r.initial_error - 0.17).abs() < 1e-12);
        assert!((r.peak_error - 0.17).abs() < 1e-12);
        assert!(
            (r.settle_s.unwrap() - 0.009).abs() < 1e-12,
            "{:?}",
            r.settle_s
        );
        assert!((r.first_inside_s.unwrap() - 0.009).abs() < 1e-12);
        assert!((r.stance_s - 0.020).abs() < 1e-12);
        // Outside 1° again at the last stance cycle: not settled.
        let late = |k: u64| if k == 29 { 0.02 } else { falling(k) };
        let r = recovery_walk((0.005, 1.0), late).unwrap();
        assert_eq!(r.settle_s, None);
        assert!(
            (r.first_inside_s.unwrap() - 0.009).abs() < 1e-12,
            "it did come inside"
        );
        // Inside throughout: settled at once.
        let calm = |_| 0.001;
        assert_eq!(
            recovery_walk((0.005, 1.0), calm).unwrap().settle_s,
            Some(0.0)
        );
        // The controller in stance from 12 and in swing from 28, two cycles before the true
        // toe-off: a blip against the swing desired in those two cycles does not count, one
        // before them does.
        let controller = |k: u64| {
            Some(if (12..28).contains(&k) {
                Domain::Stance
            } else {
                Domain::Swing
            })
        };
        let swing_blip = |k: u64| if k == 28 { 0.03 } else { falling(k) };
        let r = recovery_walk_with((0.005, 1.0), swing_blip, controller).unwrap();
        assert!((r.settle_s.unwrap() - 0.009).abs() < 1e-12, "{r:?}");
        assert!(
            (r.stance_s - 0.020).abs() < 1e-12,
            "the stance is the true one"
        );
        let stance_blip = |k: u64| if k == 27 { 0.03 } else { falling(k) };
        let r = recovery_walk_with((0.005, 1.0), stance_blip, controller).unwrap();
        assert_eq!(r.settle_s, None);
        // The same, the diagnostics pairing newest first.
        let r = recovery_walk_ordered((0.005, 1.0), swing_blip, controller, true).unwrap();
        assert!((r.settle_s.unwrap() - 0.009).abs() < 1e-12, "{r:?}");
        assert!((r.initial_error - 0.17).abs() < 1e-12, "{r:?}");
        let r = recovery_walk_ordered((0.005, 1.0), stance_blip, controller, true).unwrap();
        assert_eq!(r.settle_s, None);
        // An unknown domain after stance does not end the count.
        let unknown_late = |k: u64| if k >= 28 { None } else { controller(k) };
        let r = recovery_walk_with((0.005, 1.0), swing_blip, unknown_late).unwrap();
        assert!(
            (r.settle_s.unwrap() - 0.019).abs() < 1e-12,
            "the blip at 28 counts: settled from 29, {r:?}"
        );
        // The first toe-off in the window is at 30 ms, with no heel strike after it; none in
        // [0, 5 ms): nothing watched.
        assert_eq!(recovery_walk((0.006, 1.0), falling), None);
        assert_eq!(recovery_walk((0.0, 0.005), falling), None);
    }
}
