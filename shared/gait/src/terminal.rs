//! Terminal swing on a clock: the swing phase after the knee's peak flexion.
//!
//! **Why.** A thigh-only swing phase cannot carry terminal swing: in Winter's data the thigh
//! reaches its heel-strike angle at ~80 % of the stride, peaks at ~87 % and falls back ~3°,
//! while the knee extends from its 65° peak (72 %) to 2–4° (97–100 %). With τ = 1 at the
//! heel-strike thigh angle, the whole extension had to happen in ~0.1 s: the reference's knee
//! ran at −11.8 rad/s (the knee is rated for 10) and stopped within a few milliseconds, and
//! the simulated knee hit its extension stop at the end of every swing at 4–6 rad/s
//! (`stance compare`, 2026-12-24). A prosthesis knee decelerating into extension on a
//! schedule is what minimum-jerk swing control does (Lenzi, Hargrove, Sensinger, "Minimum
//! jerk swing control allows variable cadence in powered transfemoral prostheses", IEEE
//! EMBC 2014): the extension lasts a time set by the stride, not by the thigh.
//!
//! **What.** The swing phase is the thigh's τ(q) until it first reaches `from_tau` (the
//! reference's knee peak, where the knee's desired rate is zero, so the switch does not step
//! the knee's desired velocity). From there τ runs on a clock to 1:
//! τ(t) = τ_h + (1 − τ_h) (t − t_h) / T, with τ_h, t_h the phase and time of the handover.
//! T is what is left until the next heel strike is due if the cadence holds (the last heel
//! strike plus the last stride, minus t_h: the walker's rhythm, as the minimum-jerk
//! controller above takes its duration from the previous strides); before two heel strikes
//! have been seen, `duration_ratio` × the time this swing took from toe-off to the handover
//! (the gait data's ratio between the two parts, 28 % / 12 % of the stride for Winter's).
//! T is kept within [[`MIN_DURATION_S`], [`MAX_DURATION_S`]]. On the clock τ no longer
//! depends on q: ∂τ/∂q = 0, τ̇ = (1 − τ_h)/T, and 0 once τ = 1.
//!
//! **Status: experimental, off by default** (`[gait] terminal_clock`). Measured with
//! `stance compare config/sim.toml --controllers pd,id-clf-qp,id-clf-qp-exact,
//! id-clf-qp-estimated,id-clf-qp-sensed --duration 12 --seeds 1,2,3 --set
//! gait.reference=gait/winter_gait_angles.csv --set gait.terminal_clock=true` (2026-12-24):
//! once the walk has settled, the QP controllers' knee touches its stop at 0.5–1 rad/s
//! instead of slamming into it at 5 rad/s, and the swing knee tracks to 1.9° RMS instead of
//! 3.3°; but the walk is less robust. Four to five stop entries a run remain, two in the
//! first strides at 5–6 rad/s; the exact-force stance knee is 1.05° against 0.79°, F̂ 1.97 ±
//! 1.43° against 0.93°, and PD falls into an irregular gait (17 ± 2 heel strikes for 9,
//! early-swing scuffs, landings with the knee 18–40° flexed after a swing the human cut
//! short). The knee now extends when the clock says, not when the human's thigh says, and
//! the simulated human lands its foot when its own stride rhythm and the leg's length say:
//! a long stance makes the human cut the next swing short, the foot lands before the clock
//! has extended the knee, and the next stance is long again. The thigh-only phase extends
//! the knee early and waits, which is robust; making the clock as robust is open.
//!
//! Time comes in as an argument (the state's stamp); nothing here reads a clock.

use crate::phase::{PHASE_COORDS, Phase, Saturation};
use thiserror::Error;

/// The shortest terminal extension (s), whatever the first part of the swing took.
pub const MIN_DURATION_S: f64 = 0.15;
/// The longest terminal extension (s): a swing that began very slowly (a hesitant step)
/// still extends the knee within this.
pub const MAX_DURATION_S: f64 = 1.0;

/// Where and how fast the swing phase goes over to the clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerminalClock {
    from_tau: f64,
    duration_ratio: f64,
}

/// Why a terminal clock's parameters were rejected.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TerminalClockError {
    /// `from_tau` is not inside (0, 1).
    #[error("terminal_clock.from_tau = {0} must lie strictly between 0 and 1")]
    FromTau(f64),
    /// `duration_ratio` is not a positive finite number.
    #[error("terminal_clock.duration_ratio = {0} must be a positive finite number")]
    Ratio(f64),
}

impl TerminalClock {
    /// Hands over at thigh phase `from_tau` ∈ (0, 1); the clock part lasts `duration_ratio`
    /// times the first part.
    pub fn new(from_tau: f64, duration_ratio: f64) -> Result<Self, TerminalClockError> {
        if !(from_tau > 0.0 && from_tau < 1.0) {
            return Err(TerminalClockError::FromTau(from_tau));
        }
        if !(duration_ratio.is_finite() && duration_ratio > 0.0) {
            return Err(TerminalClockError::Ratio(duration_ratio));
        }
        Ok(Self {
            from_tau,
            duration_ratio,
        })
    }

    /// The thigh phase at which the clock takes over.
    pub fn from_tau(&self) -> f64 {
        self.from_tau
    }

    /// The clock part's duration over the thigh part's.
    pub fn duration_ratio(&self) -> f64 {
        self.duration_ratio
    }
}

/// A stride shorter than this (s) is not a stride (a bounce at heel strike, a stumble).
pub const MIN_STRIDE_S: f64 = 0.3;
/// A stride longer than this (s) is a pause, not a rhythm.
pub const MAX_STRIDE_S: f64 = 3.0;

/// One swing's clock (when it started and handed over) and the walker's last stride.
/// `Copy`, allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TerminalTimer {
    /// Time (s) of the first cycle of this swing.
    start_s: Option<f64>,
    /// Handover: (τ_h, t_h in s, T in s).
    handover: Option<(f64, f64, f64)>,
    /// The last heel strike (s) and the stride before it (s).
    last_hs: Option<f64>,
    stride: Option<f64>,
    in_stance: bool,
}

impl TerminalTimer {
    /// Forgets the swing, keeps the stride (the next swing starts afresh).
    pub fn reset(&mut self) {
        self.start_s = None;
        self.handover = None;
    }

    /// A stance cycle at `t_s`: the first after a swing is a heel strike.
    pub fn stance(&mut self, t_s: f64) {
        self.reset();
        if !self.in_stance {
            if let Some(prev) = self.last_hs {
                let stride = t_s - prev;
                self.stride =
                    (stride.is_finite() && stride > 0.3 && stride < 3.0).then_some(stride);
            }
            self.last_hs = Some(t_s);
        }
        self.in_stance = true;
    }

    /// Whether the clock has taken over in this swing.
    pub fn on_clock(&self) -> bool {
        self.handover.is_some()
    }

    /// The swing phase at time `t_s` (s) given the thigh's phase `thigh` of this cycle.
    /// The first call after [`Self::reset`] starts the swing. A time that is not finite or
    /// runs backwards leaves τ where the clock last put it (never ahead).
    pub fn phase(&mut self, clock: &TerminalClock, t_s: f64, thigh: Phase) -> Phase {
        self.in_stance = false;
        let start = *self.start_s.get_or_insert(t_s);
        if self.handover.is_none() && thigh.tau >= clock.from_tau {
            let first = (t_s - start).max(0.0);
            let by_rhythm = match (self.last_hs, self.stride) {
                (Some(hs), Some(stride)) => Some(hs + stride - t_s),
                _ => None,
            };
            let duration = match by_rhythm {
                Some(d) if d.is_finite() => d.clamp(MIN_DURATION_S, MAX_DURATION_S),
                _ if first.is_finite() => {
                    (clock.duration_ratio * first).clamp(MIN_DURATION_S, MAX_DURATION_S)
                }
                _ => MAX_DURATION_S,
            };
            self.handover = Some((thigh.tau, t_s, duration));
        }
        let Some((tau_h, t_h, duration)) = self.handover else {
            return thigh;
        };
        let elapsed = if (t_s - t_h).is_finite() {
            (t_s - t_h).max(0.0)
        } else {
            0.0
        };
        let tau_raw = tau_h + (1.0 - tau_h) * elapsed / duration;
        let rate = (1.0 - tau_h) / duration;
        let done = tau_raw >= 1.0;
        Phase {
            tau: tau_raw.min(1.0),
            tau_dot: if done { 0.0 } else { rate },
            tau_raw,
            tau_dot_raw: rate,
            dtau_dq: [0.0; PHASE_COORDS],
            tau_ddot_bias: 0.0,
            saturation: if done {
                Saturation::High
            } else {
                Saturation::None
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn thigh(tau: f64, tau_dot: f64) -> Phase {
        Phase {
            tau,
            tau_dot,
            tau_raw: tau,
            tau_dot_raw: tau_dot,
            dtau_dq: [0.0, 0.0, 2.0, 0.0, 0.0],
            ..Phase::default()
        }
    }

    #[test]
    fn parameters_are_checked() {
        assert!(TerminalClock::new(0.7, 2.0).is_ok());
        for t in [0.0, 1.0, -0.1, f64::NAN] {
            assert!(matches!(
                TerminalClock::new(t, 2.0),
                Err(TerminalClockError::FromTau(_))
            ));
        }
        for r in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            assert!(matches!(
                TerminalClock::new(0.7, r),
                Err(TerminalClockError::Ratio(_))
            ));
        }
    }

    #[test]
    fn before_the_handover_the_thigh_phase_passes_through() {
        let c = TerminalClock::new(0.7, 2.0).unwrap();
        let mut t = TerminalTimer::default();
        for (k, tau) in [0.0, 0.2, 0.5, 0.69].into_iter().enumerate() {
            let p = thigh(tau, 3.0);
            assert_eq!(t.phase(&c, 10.0 + 0.05 * k as f64, p), p);
        }
        assert!(!t.on_clock());
    }

    #[test]
    fn after_the_handover_tau_is_linear_in_time_over_the_ratio_times_the_first_part() {
        // Swing starts at t = 10 s; the thigh reaches 0.72 at 10.2 s: T = 2.5 × 0.2 = 0.5 s,
        // τ = 0.72 + 0.28 (t − 10.2)/0.5, whatever the thigh does after.
        let c = TerminalClock::new(0.7, 2.5).unwrap();
        let mut t = TerminalTimer::default();
        t.phase(&c, 10.0, thigh(0.0, 3.0));
        let h = t.phase(&c, 10.2, thigh(0.72, 3.0));
        assert!(t.on_clock());
        assert_eq!(h.tau, 0.72);
        assert!((h.tau_dot - 0.28 / 0.5).abs() < 1e-12);
        assert_eq!(h.dtau_dq, [0.0; PHASE_COORDS]);
        // The thigh saturates and even turns back: the clock does not care.
        let p = t.phase(&c, 10.45, thigh(1.0, 0.0));
        assert!((p.tau - (0.72 + 0.28 * 0.25 / 0.5)).abs() < 1e-12);
        assert_eq!(p.saturation, Saturation::None);
        let p = t.phase(&c, 10.6, thigh(0.9, -1.0));
        assert!((p.tau - (0.72 + 0.28 * 0.4 / 0.5)).abs() < 1e-12);
        // At T and after: τ = 1, no rate, saturated.
        let p = t.phase(&c, 10.71, thigh(0.9, -1.0));
        assert_eq!(
            (p.tau, p.tau_dot, p.saturation),
            (1.0, 0.0, Saturation::High)
        );
    }

    #[test]
    fn the_duration_is_bounded_and_reset_starts_a_new_swing() {
        let c = TerminalClock::new(0.5, 2.0).unwrap();
        let mut t = TerminalTimer::default();
        // Handover in the very first cycle: T is the shortest allowed.
        let p = t.phase(&c, 1.0, thigh(0.6, 3.0));
        assert!((p.tau_dot - 0.4 / MIN_DURATION_S).abs() < 1e-12);
        t.reset();
        assert!(!t.on_clock());
        // A hesitant swing (5 s to the handover): the longest allowed.
        t.phase(&c, 2.0, thigh(0.0, 0.0));
        let p = t.phase(&c, 7.0, thigh(0.5, 0.1));
        assert!((p.tau_dot - 0.5 / MAX_DURATION_S).abs() < 1e-12);
    }

    #[test]
    fn with_a_stride_seen_the_clock_ends_when_the_next_heel_strike_is_due() {
        let c = TerminalClock::new(0.7, 2.0).unwrap();
        let mut t = TerminalTimer::default();
        // Heel strikes at 10.0 s and 11.2 s (every stance cycle calls `stance`; only the
        // first after a swing is a heel strike), a swing in between.
        for k in 0..5 {
            t.stance(10.0 + 0.001 * k as f64);
        }
        t.phase(&c, 10.7, thigh(0.0, 3.0));
        t.stance(11.2);
        t.stance(11.201);
        // Toe-off at 11.9 s, handover at 12.0 s: T = 11.2 + 1.2 − 12.0 = 0.4 s, not the
        // ratio's 2 × 0.1 s.
        t.phase(&c, 11.9, thigh(0.05, 3.0));
        let p = t.phase(&c, 12.0, thigh(0.7, 3.0));
        assert!((p.tau_dot - 0.3 / 0.4).abs() < 1e-9, "{p:?}");
        // A stride outside the plausible range (a pause) is forgotten: the ratio again.
        t.stance(20.0);
        t.phase(&c, 20.5, thigh(0.0, 3.0));
        let p = t.phase(&c, 20.7, thigh(0.7, 3.0));
        assert!((p.tau_dot - 0.3 / 0.4).abs() < 1e-9, "{p:?}");
        assert!(t.stride.is_none());
    }

    #[test]
    fn a_time_running_backwards_or_broken_never_moves_tau_ahead() {
        let c = TerminalClock::new(0.7, 2.0).unwrap();
        let mut t = TerminalTimer::default();
        t.phase(&c, 5.0, thigh(0.1, 1.0));
        t.phase(&c, 5.1, thigh(0.75, 1.0));
        let back = t.phase(&c, 5.0, thigh(0.8, 1.0));
        assert_eq!(back.tau, 0.75);
        let nan = t.phase(&c, f64::NAN, thigh(0.8, 1.0));
        assert_eq!(nan.tau, 0.75);
        assert!(nan.tau.is_finite() && nan.tau_dot.is_finite());
    }
}
