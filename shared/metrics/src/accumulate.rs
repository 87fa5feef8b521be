//! The accumulator of a run's walking metrics and its summary.

use serde::Serialize;
use stance_msgs::{
    ControllerDiag, Domain, Force, N_DOF, N_JOINTS, QpStatus, SafeReason, SimTruth, State,
};

use crate::stats::{Moments, PairFit};
use crate::truth::{TruthMetrics, TruthWalk, WalkSettings};

/// Recent diagnostics remembered for matching force samples to their domain (and force
/// samples waiting for theirs): a reader that falls this many cycles behind on one topic
/// still matches every pair.
const RECENT: usize = 4096;

/// Relaxation below this (absolute, 1/s) plus a relative part counts as "bound met".
const ZETA_TOLERANCE: f64 = 1e-6;

/// RMS tracking error of knee and ankle in one domain (rad).
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct DomainErrors {
    /// Cycles in the domain.
    pub cycles: u64,
    /// RMS of y, knee (rad).
    pub knee_rms: f64,
    /// RMS of y, ankle (rad).
    pub ankle_rms: f64,
}

/// Shares of stance cycles meeting the RES-CLF bound.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct ClfShare {
    /// QP cycles in stance.
    pub qp_cycles: u64,
    /// Share of those whose solution needed no relaxation (ζ ≈ 0), 0..1 (NaN without QP).
    pub planned: f64,
    /// Stance cycle pairs with V measured on both.
    pub measured_cycles: u64,
    /// Share whose measured V̇ = ΔV/Δt was ≤ the bound −c V of the earlier cycle (NaN when
    /// none).
    pub measured: f64,
}

/// The force estimate against the truth, per model DoF.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct ForceFit {
    /// Valid estimate / truth pairs.
    pub samples: u64,
    /// RMSE per DoF: x (N), z (N), pitch (N·m), knee (N·m), ankle (N·m).
    pub rmse: [f64; N_DOF],
    /// R² per DoF (NaN where the truth is constant, e.g. the joint rows).
    pub r2: [f64; N_DOF],
}

/// Safe commands by reason.
#[derive(Debug, Clone, Copy, Default, Serialize, PartialEq, Eq)]
pub struct SafeCounts {
    /// The fused domain was unknown.
    pub domain_unknown: u64,
    /// The state lacked joints, phase or domain.
    pub state_invalid: u64,
    /// The outputs could not be evaluated.
    pub outputs: u64,
    /// The law's torque was not finite.
    pub non_finite: u64,
    /// The QP failed and the fallback is damping.
    pub qp_fallback: u64,
}

impl SafeCounts {
    /// Every safe command.
    pub fn total(&self) -> u64 {
        self.domain_unknown + self.state_invalid + self.outputs + self.non_finite + self.qp_fallback
    }

    /// (name, count) of the reasons that occurred.
    pub fn nonzero(&self) -> Vec<(&'static str, u64)> {
        [
            (SafeReason::DomainUnknown.name(), self.domain_unknown),
            (SafeReason::StateInvalid.name(), self.state_invalid),
            (SafeReason::Outputs.name(), self.outputs),
            (SafeReason::NonFinite.name(), self.non_finite),
            (SafeReason::QpFallback.name(), self.qp_fallback),
        ]
        .into_iter()
        .filter(|(_, n)| *n > 0)
        .collect()
    }
}

/// What a run's samples say about its walking.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct WalkSummary {
    /// Heel strikes (fused swing → stance switches seen by the controller).
    pub strides: u64,
    /// Cycles with a controller diagnostic.
    pub cycles: u64,
    /// Stance tracking.
    pub stance: DomainErrors,
    /// Swing tracking.
    pub swing: DomainErrors,
    /// Peak |torque| commanded, knee and ankle (N·m).
    pub peak_torque: [f64; N_JOINTS],
    /// The CLF bound in stance.
    pub clf: ClfShare,
    /// Force estimate against the truth over all cycles (zero samples without a truth).
    pub force: ForceFit,
    /// The same over swing only: no ground contact, so the residual holds the interaction
    /// force alone. In stance it also holds the difference between the true ground
    /// reaction and the one the controller's model assumed (J_cᵀλ), which lies in the
    /// directions the contact constrains and does not move the joints.
    pub force_swing: ForceFit,
    /// Cycles where a QP ran and failed (the fallback was published).
    pub qp_failures: u64,
    /// Cycles answered with the safe command (invalid input).
    pub safe_commands: u64,
    /// The same by reason.
    pub safe_by_reason: SafeCounts,
    /// The walk against the simulator's truth (`None` without `sim/truth` samples).
    pub truth: Option<TruthWalk>,
    /// Mean QP solve time over cycles that ran one (µs).
    pub qp_solve_mean_us: f64,
    /// Longest QP solve (µs).
    pub qp_solve_max_us: f64,
}

/// The accumulator.
#[derive(Debug, Clone)]
pub struct WalkMetrics {
    warmup_ns: u64,
    first_stamp: Option<u64>,
    cycles: u64,
    strides: u64,
    last_domain: Option<Domain>,
    err: [[Moments; N_JOINTS]; 2],
    domain_cycles: [u64; 2],
    peak: [f64; N_JOINTS],
    qp_cycles: u64,
    qp_met: u64,
    measured_cycles: u64,
    measured_met: u64,
    last_stance: Option<(u64, f64, f64, f64)>,
    force: [PairFit; N_DOF],
    force_samples: u64,
    force_swing: [PairFit; N_DOF],
    force_swing_samples: u64,
    /// (seq, domain) of the last diagnostics, by seq % RECENT.
    recent: Vec<Option<(u64, Option<Domain>)>>,
    /// Force samples waiting for the diagnostics of the cycle they refer to.
    pending: Vec<Option<Force>>,
    qp_failures: u64,
    safe_commands: u64,
    safe_by_reason: SafeCounts,
    truth: TruthMetrics,
    truth_samples: u64,
    solve_sum_ns: f64,
    solve_runs: u64,
    solve_max_ns: u64,
}

fn solved(status: u32) -> bool {
    status == QpStatus::Solved.to_raw() || status == QpStatus::AlmostSolved.to_raw()
}

impl Default for WalkMetrics {
    fn default() -> Self {
        Self {
            warmup_ns: 0,
            first_stamp: None,
            cycles: 0,
            strides: 0,
            last_domain: None,
            err: Default::default(),
            domain_cycles: [0; 2],
            peak: [0.0; N_JOINTS],
            qp_cycles: 0,
            qp_met: 0,
            measured_cycles: 0,
            measured_met: 0,
            last_stance: None,
            force: Default::default(),
            force_samples: 0,
            force_swing: Default::default(),
            force_swing_samples: 0,
            recent: vec![None; RECENT],
            pending: vec![None; RECENT],
            qp_failures: 0,
            safe_commands: 0,
            safe_by_reason: SafeCounts::default(),
            truth: TruthMetrics::new(WalkSettings::default(), 0),
            truth_samples: 0,
            solve_sum_ns: 0.0,
            solve_runs: 0,
            solve_max_ns: 0,
        }
    }
}

impl WalkMetrics {
    /// Nothing seen yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// Ignores samples stamped less than `warmup_ns` after the first one seen (start-up
    /// transients).
    pub fn with_warmup(warmup_ns: u64) -> Self {
        Self::with_settings(WalkSettings::default(), warmup_ns)
    }

    /// With the run's cadence, torque limits and period (for the truth figures), and a
    /// warm-up.
    pub fn with_settings(settings: WalkSettings, warmup_ns: u64) -> Self {
        Self {
            warmup_ns,
            truth: TruthMetrics::new(settings, warmup_ns),
            ..Self::default()
        }
    }

    /// One `sim/truth` sample, in cycle order.
    pub fn push_truth(&mut self, t: &SimTruth) {
        self.truth_samples += 1;
        self.truth.push_truth(t);
    }

    /// One fused `state` sample.
    pub fn push_state(&mut self, s: &State) {
        self.truth.push_state(s);
    }

    fn warming_up(&mut self, stamp_ns: u64) -> bool {
        let first = *self.first_stamp.get_or_insert(stamp_ns);
        stamp_ns.saturating_sub(first) < self.warmup_ns
    }

    /// One `diag/controller` sample, in cycle order.
    pub fn push_diag(&mut self, d: &ControllerDiag) {
        self.truth.push_diag(d);
        if self.warming_up(d.header.stamp_ns) {
            return;
        }
        self.cycles += 1;
        let domain = Domain::from_raw(d.domain);
        let seq = d.header.seq;
        self.recent[(seq % RECENT as u64) as usize] = Some((seq, domain));
        // A force sample of the next cycle estimates this one: it takes this domain.
        let slot = ((seq + 1) % RECENT as u64) as usize;
        if let Some(f) = self.pending[slot].filter(|f| f.header.seq == seq + 1) {
            self.pending[slot] = None;
            self.add_force(&f, domain);
        }
        if domain == Some(Domain::Stance) && self.last_domain == Some(Domain::Swing) {
            self.strides += 1;
        }
        if matches!(domain, Some(Domain::Stance | Domain::Swing)) {
            self.last_domain = domain;
        }
        let idx = match domain {
            Some(Domain::Stance) => Some(0),
            Some(Domain::Swing) => Some(1),
            _ => None,
        };
        let safe = d.safe_reason != SafeReason::None.to_raw();
        if let Some(i) = idx.filter(|_| !safe) {
            self.domain_cycles[i] += 1;
            for j in 0..N_JOINTS {
                self.err[i][j].push(d.y[j]);
            }
        }
        for j in 0..N_JOINTS {
            if d.torque[j].is_finite() {
                self.peak[j] = self.peak[j].max(d.torque[j].abs());
            }
        }
        if safe {
            self.safe_commands += 1;
            let c = &mut self.safe_by_reason;
            match SafeReason::from_raw(d.safe_reason) {
                Some(SafeReason::DomainUnknown) => c.domain_unknown += 1,
                Some(SafeReason::Outputs) => c.outputs += 1,
                Some(SafeReason::NonFinite) => c.non_finite += 1,
                Some(SafeReason::QpFallback) => c.qp_fallback += 1,
                // State-invalid, and samples from before the reason was on the wire.
                _ => c.state_invalid += 1,
            }
        }
        // A QP that ran (or was refused its input) and was answered by the fallback; a
        // damping fallback is also a safe command.
        let qp_failed = d.fallback == 1
            && d.qp_status != QpStatus::NotRun.to_raw()
            && (!safe || d.safe_reason == SafeReason::QpFallback.to_raw());
        if qp_failed {
            self.qp_failures += 1;
        }
        if d.qp_status != QpStatus::NotRun.to_raw()
            && d.qp_status != QpStatus::InvalidInput.to_raw()
        {
            self.solve_runs += 1;
            self.solve_sum_ns += d.solve_ns as f64;
            self.solve_max_ns = self.solve_max_ns.max(d.solve_ns);
        }
        if domain == Some(Domain::Stance) && !safe {
            if solved(d.qp_status) && d.fallback == 0 {
                self.qp_cycles += 1;
                if d.zeta <= ZETA_TOLERANCE * (1.0 + d.bound.abs()) {
                    self.qp_met += 1;
                }
            }
            let t = d.header.stamp_ns as f64 * 1e-9;
            if let Some((seq, t0, v0, bound0)) = self.last_stance
                && seq + 1 == d.header.seq
                && t > t0
            {
                self.measured_cycles += 1;
                if (d.v - v0) / (t - t0) <= bound0 {
                    self.measured_met += 1;
                }
            }
            self.last_stance =
                (d.v.is_finite() && d.bound.is_finite()).then_some((d.header.seq, t, d.v, d.bound));
        } else {
            self.last_stance = None;
        }
    }

    /// One `force` sample: counted when both the estimate and the truth are valid, in the
    /// domain of the cycle before (the cycle the residual estimate and its truth refer to),
    /// whichever of the two samples arrives first.
    pub fn push_force(&mut self, f: &Force) {
        if self.warming_up(f.header.stamp_ns) || f.valid != 1 || f.truth_valid != 1 {
            return;
        }
        let Some(prev) = f.header.seq.checked_sub(1) else {
            return;
        };
        match self.recent[(prev % RECENT as u64) as usize] {
            Some((seq, domain)) if seq == prev => self.add_force(f, domain),
            _ => self.pending[(f.header.seq % RECENT as u64) as usize] = Some(*f),
        }
    }

    fn add_force(&mut self, f: &Force, domain: Option<Domain>) {
        self.force_samples += 1;
        let swing = domain == Some(Domain::Swing);
        if swing {
            self.force_swing_samples += 1;
        }
        for i in 0..N_DOF {
            self.force[i].push(f.joint_force[i], f.truth[i]);
            if swing {
                self.force_swing[i].push(f.joint_force[i], f.truth[i]);
            }
        }
    }

    /// The summary so far.
    pub fn summary(&self) -> WalkSummary {
        let errors = |i: usize| DomainErrors {
            cycles: self.domain_cycles[i],
            knee_rms: self.err[i][0].rms(),
            ankle_rms: self.err[i][1].rms(),
        };
        let share = |met: u64, n: u64| {
            if n == 0 {
                f64::NAN
            } else {
                met as f64 / n as f64
            }
        };
        WalkSummary {
            strides: self.strides,
            cycles: self.cycles,
            stance: errors(0),
            swing: errors(1),
            peak_torque: self.peak,
            clf: ClfShare {
                qp_cycles: self.qp_cycles,
                planned: share(self.qp_met, self.qp_cycles),
                measured_cycles: self.measured_cycles,
                measured: share(self.measured_met, self.measured_cycles),
            },
            force: fit(self.force_samples, &self.force),
            force_swing: fit(self.force_swing_samples, &self.force_swing),
            qp_failures: self.qp_failures,
            safe_commands: self.safe_commands,
            safe_by_reason: self.safe_by_reason,
            truth: (self.truth_samples > 0).then(|| self.truth.summary()),
            qp_solve_mean_us: if self.solve_runs == 0 {
                f64::NAN
            } else {
                self.solve_sum_ns / self.solve_runs as f64 * 1e-3
            },
            qp_solve_max_us: self.solve_max_ns as f64 * 1e-3,
        }
    }
}

fn fit(samples: u64, f: &[PairFit; N_DOF]) -> ForceFit {
    ForceFit {
        samples,
        rmse: core::array::from_fn(|i| f[i].rmse()),
        r2: core::array::from_fn(|i| f[i].r2()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use stance_msgs::ForceSource;

    fn diag(seq: u64, domain: Domain, y: [f64; 2]) -> ControllerDiag {
        let mut d = ControllerDiag {
            y,
            domain: domain.to_raw(),
            qp_status: QpStatus::NotRun.to_raw(),
            ..ControllerDiag::default()
        };
        d.header.seq = seq;
        d.header.stamp_ns = seq * 1_000_000;
        d
    }

    #[test]
    fn strides_and_rms_per_domain() {
        let mut m = WalkMetrics::new();
        // swing, stance ×2, swing, stance: two heel strikes.
        let seq = [
            (Domain::Swing, [0.1, 0.0]),
            (Domain::Stance, [0.3, -0.4]),
            (Domain::Stance, [0.4, 0.3]),
            (Domain::Swing, [0.1, 0.0]),
            (Domain::Stance, [0.0, 0.0]),
        ];
        for (k, (d, y)) in seq.iter().enumerate() {
            m.push_diag(&diag(k as u64, *d, *y));
        }
        let s = m.summary();
        assert_eq!(s.strides, 2);
        assert_eq!((s.stance.cycles, s.swing.cycles), (3, 2));
        assert!((s.stance.knee_rms - ((0.09 + 0.16) / 3.0f64).sqrt()).abs() < 1e-12);
        assert!((s.stance.ankle_rms - ((0.16 + 0.09) / 3.0f64).sqrt()).abs() < 1e-12);
        assert!((s.swing.knee_rms - 0.1).abs() < 1e-12);
    }

    #[test]
    fn clf_shares_count_relaxation_and_measured_decay() {
        let mut m = WalkMetrics::new();
        // V halves each ms: V̇ ≈ −500 V-units/s; bound −c V with c = 100 → met.
        let mut v = 1.0;
        for k in 0..4u64 {
            let mut d = diag(k, Domain::Stance, [0.0; 2]);
            d.qp_status = QpStatus::Solved.to_raw();
            d.v = v;
            d.bound = -100.0 * v;
            d.zeta = if k == 3 { 0.5 } else { 0.0 };
            m.push_diag(&d);
            v *= 0.5;
        }
        let s = m.summary().clf;
        assert_eq!((s.qp_cycles, s.measured_cycles), (4, 3));
        assert!((s.planned - 0.75).abs() < 1e-12);
        assert!((s.measured - 1.0).abs() < 1e-12);
        // Growing V never meets a negative bound.
        let mut m = WalkMetrics::new();
        for k in 0..3u64 {
            let mut d = diag(k, Domain::Stance, [0.0; 2]);
            d.v = 1.0 + k as f64;
            d.bound = -1.0;
            m.push_diag(&d);
        }
        assert_eq!(m.summary().clf.measured, 0.0);
    }

    #[test]
    fn warmup_skips_the_first_samples() {
        let mut m = WalkMetrics::with_warmup(2_000_000);
        for k in 10..15u64 {
            m.push_diag(&diag(k, Domain::Stance, [1.0, 1.0]));
        }
        // Stamps 10, 11 ms are within 2 ms of the first: 3 of 5 counted.
        assert_eq!(m.summary().cycles, 3);
    }

    #[test]
    fn force_fit_needs_estimate_and_truth() {
        let mut m = WalkMetrics::new();
        let mut f = Force {
            source: ForceSource::Estimated.to_raw(),
            valid: 1,
            truth_valid: 1,
            ..Force::default()
        };
        for k in 0..10 {
            f.header.seq = k + 1;
            f.truth = [k as f64, 0.0, 0.0, 0.0, 0.0];
            f.joint_force = [k as f64 + 1.0, 0.0, 0.0, 0.0, 0.0];
            m.push_force(&f);
            // The diagnostics of the cycle the estimate refers to may come after it.
            m.push_diag(&diag(k, Domain::Swing, [0.0; 2]));
        }
        f.valid = 0;
        m.push_force(&f);
        let s = m.summary().force;
        assert_eq!(s.samples, 10);
        assert_eq!(m.summary().force_swing.samples, 10);
        assert!((s.rmse[0] - 1.0).abs() < 1e-12);
        assert!(s.r2[0] < 1.0 && s.r2[0] > 0.8);
        assert!(s.r2[3].is_nan());
    }
}
