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
//! fit puts it at the data's knee peak, where the knee's slope in τ is small, so the switch
//! from the thigh's τ̇ to the clock's barely steps the knee's desired velocity; nothing
//! enforces that for a `from_tau` read from a file). From there τ runs on a clock to 1:
//! τ(t) = τ_h + (1 − τ_h) (t − t_h) / T, with τ_h, t_h the phase and time of the handover.
//! T is what is left until the next heel strike is due if the cadence holds: the last heel
//! strike plus the last stride, minus t_h
//! — the walker's rhythm, as the minimum-jerk controller above takes its duration from the
//! previous strides — kept within [[`MIN_DURATION_S`], [`MAX_DURATION_S`]]. Until two heel
//! strikes have given a stride, the swing stays on the thigh's phase to the end. On the
//! clock τ no longer depends on q: ∂τ/∂q = 0, τ̇ = (1 − τ_h)/T, and 0 once τ = 1.
//!
//! **Status: experimental, off by default** (`[gait] terminal_clock`). Measured 2026-12-24
//! with `stance compare config/sim.toml --controllers pd,id-clf-qp,id-clf-qp-exact,
//! id-clf-qp-estimated,id-clf-qp-sensed --duration 12 --seeds 1,2,3 --set
//! gait.reference=gait/winter_gait_angles.csv --set gait.terminal_clock=true`, against the
//! same command without the two `--set`s:
//! - once the walk has settled (from the fourth swing on), the QP controllers' knee touches
//!   its stop 0–4 times a run at ≤ 1 rad/s instead of slamming into it at ~5 rad/s in every
//!   swing; the swing knee tracks to 1.84–1.91° RMS instead of 3.26–3.41°;
//! - the first three swings still hit it at 1.2–5.9 rad/s: the first is on the thigh (no
//!   stride yet), the next two are timed by the start's short first stride;
//! - stance knee RMS: exact force 1.01° (0.79° without the clock), F̂ 1.02° (0.93°), sensed
//!   1.13° (1.06°), no force 3.58° (3.81°);
//! - PD walks regularly on seeds 1 and 2 but not on 3 (11 ± 2 heel strikes for 9, stance
//!   knee 3.35 ± 2.12° against 2.00°): its first stance is cut short when fusion switches to
//!   swing at τ 0.69 on a dip of the ground force to 44 N, and the gait does not recover
//!   (early-swing scuffs, landings with the knee 18–40° flexed after a swing the simulated
//!   human cut short to keep its cadence).
//!
//! The knee extends when the clock says, not when the human's thigh says, while the
//! simulated human lands its foot when its own rhythm and the leg's length say; the
//! thigh-only phase extends the knee early and waits, which is robust. Making the clock as
//! robust (and the fused domain immune to a mid-stance load dip) is open.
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
}

/// Why a terminal clock's parameters were rejected.
#[derive(Debug, Clone, Copy, PartialEq, Error)]
pub enum TerminalClockError {
    /// `from_tau` is not inside (0, 1).
    #[error("terminal_clock.from_tau = {0} must lie strictly between 0 and 1")]
    FromTau(f64),
}

impl TerminalClock {
    /// Hands over at thigh phase `from_tau` ∈ (0, 1).
    pub fn new(from_tau: f64) -> Result<Self, TerminalClockError> {
        if !(from_tau > 0.0 && from_tau < 1.0) {
            return Err(TerminalClockError::FromTau(from_tau));
        }
        Ok(Self { from_tau })
    }

    /// The thigh phase at which the clock takes over.
    pub fn from_tau(&self) -> f64 {
        self.from_tau
    }
}

/// A stride shorter than this (s) is not a stride (a bounce at heel strike, a stumble).
pub const MIN_STRIDE_S: f64 = 0.3;
/// A stride longer than this (s) is a pause, not a rhythm.
pub const MAX_STRIDE_S: f64 = 3.0;

/// One swing's clock (when it handed over) and the walker's stride. `Copy`,
/// allocation-free.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TerminalTimer {
    /// Handover: (τ_h, t_h in s, T in s).
    handover: Option<(f64, f64, f64)>,
    /// The furthest time on the clock so far (s after t_h): τ never goes back.
    elapsed: f64,
    /// The last heel strike (s) and the stride before it (s).
    last_hs: Option<f64>,
    stride: Option<f64>,
    in_stance: bool,
}

impl TerminalTimer {
    /// Forgets the swing, keeps the stride (the next swing starts afresh).
    pub fn reset(&mut self) {
        self.handover = None;
        self.elapsed = 0.0;
    }

    /// A swing cycle that could not be stepped (the law answered it with the safe command
    /// before evaluating the outputs): the stance is over all the same.
    pub fn swing(&mut self) {
        self.in_stance = false;
    }

    /// A stance cycle at `t_s` (s): the first after a swing is a heel strike, and the time
    /// since the previous one the stride (one outside [[`MIN_STRIDE_S`], [`MAX_STRIDE_S`]],
    /// a bounce or a pause, is forgotten: the next swing then stays on the thigh).
    pub fn stance(&mut self, t_s: f64) {
        self.reset();
        if !self.in_stance {
            if let Some(prev) = self.last_hs {
                let stride = t_s - prev;
                self.stride = (MIN_STRIDE_S..=MAX_STRIDE_S)
                    .contains(&stride)
                    .then_some(stride);
            }
            self.last_hs = Some(t_s).filter(|t| t.is_finite());
        }
        self.in_stance = true;
    }

    /// Whether the clock has taken over in this swing.
    pub fn on_clock(&self) -> bool {
        self.handover.is_some()
    }

    /// The swing phase at time `t_s` (s) given the thigh's phase `thigh` of this cycle. A
    /// time that is not finite or runs backwards holds τ where the clock last put it, with
    /// τ̇ = 0 (never ahead, never back).
    pub fn phase(&mut self, clock: &TerminalClock, t_s: f64, thigh: Phase) -> Phase {
        self.swing();
        if let (None, Some(hs), Some(stride)) = (self.handover, self.last_hs, self.stride)
            && thigh.tau >= clock.from_tau
            && t_s.is_finite()
        {
            let left = hs + stride - t_s;
            let duration = if left.is_finite() {
                left.clamp(MIN_DURATION_S, MAX_DURATION_S)
            } else {
                MAX_DURATION_S
            };
            self.handover = Some((thigh.tau, t_s, duration));
            self.elapsed = 0.0;
        }
        let Some((tau_h, t_h, duration)) = self.handover else {
            return thigh;
        };
        let now = t_s - t_h;
        let moving = now.is_finite() && now >= self.elapsed;
        if moving {
            self.elapsed = now;
        }
        let tau_raw = tau_h + (1.0 - tau_h) * self.elapsed / duration;
        let rate = if moving {
            (1.0 - tau_h) / duration
        } else {
            0.0
        };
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

    /// Heel strikes at `hs` (every stance cycle calls `stance`; only the first after a swing
    /// is a heel strike), a swing cycle between each.
    fn walked(hs: &[f64]) -> TerminalTimer {
        let c = TerminalClock::new(0.7).unwrap();
        let mut t = TerminalTimer::default();
        for &h in hs {
            t.stance(h);
            t.stance(h + 0.001);
            t.phase(&c, h + 0.7, thigh(0.1, 3.0));
        }
        t
    }

    #[test]
    fn the_handover_point_is_checked() {
        assert!(TerminalClock::new(0.7).is_ok());
        for t in [0.0, 1.0, -0.1] {
            assert_eq!(TerminalClock::new(t), Err(TerminalClockError::FromTau(t)));
        }
        assert!(matches!(
            TerminalClock::new(f64::NAN),
            Err(TerminalClockError::FromTau(_))
        ));
    }

    #[test]
    fn without_a_stride_the_thigh_phase_passes_through_to_the_end() {
        let c = TerminalClock::new(0.7).unwrap();
        let mut t = walked(&[10.0]);
        for (k, tau) in [0.0, 0.5, 0.8, 1.0].into_iter().enumerate() {
            let p = thigh(tau, 3.0);
            assert_eq!(t.phase(&c, 10.8 + 0.05 * k as f64, p), p);
        }
        assert!(!t.on_clock());
    }

    #[test]
    fn after_the_handover_tau_runs_to_one_when_the_next_heel_strike_is_due() {
        // Heel strikes at 10.0 and 11.2 s: stride 1.2 s. Handover at 12.0 s with τ_h = 0.72:
        // T = 11.2 + 1.2 − 12.0 = 0.4 s, τ = 0.72 + 0.28 (t − 12.0)/0.4, whatever the thigh does.
        let c = TerminalClock::new(0.7).unwrap();
        let mut t = walked(&[10.0, 11.2]);
        assert_eq!(t.phase(&c, 11.95, thigh(0.5, 3.0)).tau, 0.5);
        let h = t.phase(&c, 12.0, thigh(0.72, 3.0));
        assert!(t.on_clock());
        assert_eq!(h.tau, 0.72);
        assert!((h.tau_dot - 0.28 / 0.4).abs() < 1e-9);
        assert_eq!(h.dtau_dq, [0.0; PHASE_COORDS]);
        let p = t.phase(&c, 12.1, thigh(1.0, 0.0));
        assert!((p.tau - (0.72 + 0.28 * 0.25)).abs() < 1e-9);
        assert_eq!(p.saturation, Saturation::None);
        let p = t.phase(&c, 12.3, thigh(0.9, -1.0));
        assert!((p.tau - (0.72 + 0.28 * 0.75)).abs() < 1e-9);
        let p = t.phase(&c, 12.41, thigh(0.9, -1.0));
        assert_eq!(
            (p.tau, p.tau_dot, p.saturation),
            (1.0, 0.0, Saturation::High)
        );
    }

    #[test]
    fn the_last_stride_sets_the_rhythm_and_implausible_strides_are_forgotten() {
        // Strides 1.2 then 1.0 s: T = 12.2 + 1.0 − 12.9 = 0.3 s.
        let c = TerminalClock::new(0.7).unwrap();
        let mut t = walked(&[10.0, 11.2, 12.2]);
        let p = t.phase(&c, 12.9, thigh(0.7, 3.0));
        assert!((p.tau_dot - 0.3 / 0.3).abs() < 1e-9, "{p:?}");
        // A pause (8 s to the next heel strike) is not a stride: back on the thigh.
        let mut t = walked(&[10.0, 11.2, 20.0]);
        let p = thigh(0.8, 3.0);
        assert_eq!(t.phase(&c, 20.8, p), p);
    }

    #[test]
    fn the_duration_is_bounded() {
        let c = TerminalClock::new(0.5).unwrap();
        // The next heel strike is already overdue: the shortest extension.
        let mut t = walked(&[10.0, 11.0]);
        let p = t.phase(&c, 12.5, thigh(0.6, 3.0));
        assert!((p.tau_dot - 0.4 / MIN_DURATION_S).abs() < 1e-9);
        // A slow walker (2.8 s strides) handing over early: the longest.
        let mut t = walked(&[10.0, 12.8]);
        let p = t.phase(&c, 13.0, thigh(0.5, 0.1));
        assert!((p.tau_dot - 0.5 / MAX_DURATION_S).abs() < 1e-9);
    }

    #[test]
    fn a_time_running_backwards_or_broken_holds_tau() {
        let c = TerminalClock::new(0.7).unwrap();
        let mut t = walked(&[10.0, 11.2]);
        t.phase(&c, 12.0, thigh(0.75, 1.0));
        let ahead = t.phase(&c, 12.2, thigh(0.8, 1.0));
        assert!((ahead.tau - (0.75 + 0.25 * 0.5)).abs() < 1e-9);
        for bad in [12.1, 11.0, f64::NAN, f64::NEG_INFINITY] {
            let p = t.phase(&c, bad, thigh(0.8, 1.0));
            assert_eq!((p.tau, p.tau_dot), (ahead.tau, 0.0), "t = {bad}");
        }
        // Time resumes: the clock goes on from where it stood.
        let p = t.phase(&c, 12.3, thigh(0.8, 1.0));
        assert!((p.tau - (0.75 + 0.25 * 0.75)).abs() < 1e-9 && p.tau_dot > 0.0);
        // No handover on a broken time: the thigh's phase passes through.
        let mut t = walked(&[10.0, 11.2]);
        let p = thigh(0.9, 1.0);
        assert_eq!(t.phase(&c, f64::NAN, p), p);
    }
}
