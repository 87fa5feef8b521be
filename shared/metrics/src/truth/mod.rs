//! The walk judged against the simulator's truth (`sim/truth`): what the leg really did,
//! whatever the fused state or the controller believed.
//!
//! Per truth sample (in cycle order): true heel strikes (true domain swing → stance), the
//! true stance share, cycles whose applied torque sits at a limit, and the true joint
//! velocities for the chatter figure — the share of their power above [`CHATTER_HZ`], from
//! the periodogram of the whole record (mean removed, no window: Parseval's split of the
//! variance). Paired by `seq` with the fused `state` of the same cycle: the fused joint
//! velocities' and pitch's errors; with `diag/controller`: the tracking error of the true
//! joint angles against the controller's desired ones, per true domain, and in true stance
//! the study's Fig. 7.3b comparison: the QP's external force J_cᵀλ + F against the truth's
//! J_cᵀλ_true + J_fᵀF_f (`contact_joint + interaction_joint`), per model DoF. And the
//! true knee's visits past full extension ([`stop`]): its stop hit, which no tracking error
//! shows.

use serde::Serialize;
use stance_msgs::{ControllerDiag, Domain, N_DOF, N_JOINTS, SimTruth, State, state_valid};

use crate::accumulate::{DomainErrors, ForceFit};
use crate::stats::{Moments, PairFit};

mod chatter;
mod recovery;
pub mod stop;

pub use chatter::power_share_above;
pub use recovery::{RECOVERY_BAND_RAD, Recovery};
use recovery::{RECOVERY_MAX_CYCLES, RecoveryWatch};
pub use stop::StopHits;
use stop::StopWatch;

/// The chatter figure counts power above this frequency (Hz).
pub const CHATTER_HZ: f64 = 40.0;
/// Samples kept for the chatter figure (per joint): 20 minutes at 1 kHz.
const MAX_SERIES: usize = 1_200_000;
/// Cycles remembered for pairing truth with state and diagnostics.
const RECENT: usize = 4096;

/// What the metrics need to know about the run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WalkSettings {
    /// The human's cadence (steps/min), for the heel strikes it implies.
    pub cadence_spm: Option<f64>,
    /// Torque limits, knee and ankle (N·m): a cycle at a limit applies at least this.
    pub torque_limit: [f64; N_JOINTS],
    /// Cycle period (s), for durations and the chatter figure's frequencies.
    pub period_s: f64,
    /// The window of a `swing-knee-push` fault (s of simulated time, [start, end)): the stance
    /// after the first true toe-off in it is watched for the recovery.
    pub recovery_window_s: Option<(f64, f64)>,
}

impl Default for WalkSettings {
    /// No cadence, the shipped leg's limits (80, 120 N·m), 1 kHz.
    fn default() -> Self {
        Self {
            cadence_spm: None,
            torque_limit: [80.0, 120.0],
            period_s: 1e-3,
            recovery_window_s: None,
        }
    }
}

/// The walk against the truth.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct TruthWalk {
    /// Truth samples after the warm-up.
    pub cycles: u64,
    /// Their span (s).
    pub duration_s: f64,
    /// True heel strikes (true domain swing → stance).
    pub heel_strikes: u64,
    /// Heel strikes the cadence implies over the span (`None` without a cadence).
    pub expected_heel_strikes: Option<f64>,
    /// Share of cycles in true stance, 0..1.
    pub stance_share: f64,
    /// Cycles whose applied torque sits at a limit (either joint).
    pub torque_at_limit: u64,
    /// Their share, 0..1.
    pub torque_at_limit_share: f64,
    /// Share of the true joint velocity's power above 40 Hz, knee and ankle, 0..1.
    pub chatter: [f64; N_JOINTS],
    /// How harsh the input is in true stance: RMS of the applied torque's change from one
    /// cycle to the next, knee and ankle (N·m per cycle; pairs of consecutive cycles both in
    /// stance).
    pub stance_torque_step_rms: [f64; N_JOINTS],
    /// Tracking of the true joint angles against the desired ones in true stance (rad).
    pub stance: DomainErrors,
    /// … in true swing (rad).
    pub swing: DomainErrors,
    /// Cycles with a fused state with valid joints and pitch to compare.
    pub fused_cycles: u64,
    /// RMS of fused − true joint velocity, knee and ankle (rad/s).
    pub fused_velocity_rms: [f64; N_JOINTS],
    /// Largest |fused − true| pitch (rad).
    pub fused_pitch_max: f64,
    /// RMS of fused − true pitch (rad).
    pub fused_pitch_rms: f64,
    /// In true stance, cycles the QP ran: its external force J_cᵀλ + F against the truth's
    /// J_cᵀλ_true + J_fᵀF_f (the study's Fig. 7.3b), per model DoF.
    pub stance_external_force: ForceFit,
    /// The stance that started off the trajectory (with a `swing-knee-push` fault).
    pub recovery: Option<Recovery>,
    /// The true knee past full extension (into its stop), in either domain.
    pub knee_past_extension: StopHits,
}

/// The parts of a truth sample the pairing keeps.
#[derive(Debug, Clone, Copy)]
struct TruthLite {
    seq: u64,
    pitch: f64,
    joints: [f64; N_JOINTS],
    rates: [f64; N_JOINTS],
    domain: Option<Domain>,
    /// J_cᵀλ_true + J_fᵀF_f.
    external: [f64; N_DOF],
}

/// What the pairing keeps of a diagnostics sample.
#[derive(Debug, Clone, Copy)]
struct DiagLite {
    seq: u64,
    desired: [f64; N_JOINTS],
    external: [f64; N_DOF],
    /// The controller's domain (its fused one).
    domain: Option<Domain>,
}

/// The accumulator.
#[derive(Debug, Clone)]
pub struct TruthMetrics {
    settings: WalkSettings,
    warmup_ns: u64,
    first_stamp: Option<u64>,
    first_counted: Option<u64>,
    last_counted: Option<u64>,
    cycles: u64,
    stance_cycles: u64,
    heel_strikes: u64,
    last_domain: Option<Domain>,
    at_limit: u64,
    /// Seq and applied torque of the newest truth sample, if it was in stance.
    last_stance_torque: Option<(u64, [f64; N_JOINTS])>,
    torque_step: [Moments; N_JOINTS],
    series: [Vec<f32>; N_JOINTS],
    /// Truth samples waiting for their state / diagnostics, by seq % RECENT.
    truths: Vec<Option<TruthLite>>,
    /// (seq, pitch, knee rate, ankle rate) of fused states whose joints and pitch are valid.
    states: Vec<Option<(u64, [f64; 3])>>,
    /// Diagnostics waiting for their truth.
    diags: Vec<Option<DiagLite>>,
    external: [PairFit; N_DOF],
    track: [[Moments; N_JOINTS]; 2],
    track_cycles: [u64; 2],
    fused_cycles: u64,
    fused_vel: [Moments; N_JOINTS],
    fused_pitch: Moments,
    fused_pitch_max: f64,
    recovery: Option<RecoveryWatch>,
    /// A toe-off inside the recovery window was seen: the next heel strike is watched.
    recovery_armed: bool,
    last_truth_seq: Option<u64>,
    knee_stop: StopWatch,
}

fn slot(seq: u64) -> usize {
    (seq % RECENT as u64) as usize
}

impl TruthMetrics {
    /// Nothing seen yet; samples stamped less than `warmup_ns` after the first are left out.
    pub fn new(settings: WalkSettings, warmup_ns: u64) -> Self {
        Self {
            settings,
            warmup_ns,
            first_stamp: None,
            first_counted: None,
            last_counted: None,
            cycles: 0,
            stance_cycles: 0,
            heel_strikes: 0,
            last_domain: None,
            at_limit: 0,
            last_stance_torque: None,
            torque_step: Default::default(),
            series: [Vec::new(), Vec::new()],
            truths: vec![None; RECENT],
            states: vec![None; RECENT],
            diags: vec![None; RECENT],
            external: Default::default(),
            track: Default::default(),
            track_cycles: [0; 2],
            fused_cycles: 0,
            fused_vel: Default::default(),
            fused_pitch: Moments::default(),
            fused_pitch_max: 0.0,
            recovery: None,
            recovery_armed: false,
            last_truth_seq: None,
            knee_stop: StopWatch::default(),
        }
    }

    /// The warm-up is counted from the first sample of any topic (they share the stamps of
    /// the cycle owner's measurement clock).
    fn warming_up(&mut self, stamp_ns: u64) -> bool {
        let first = *self.first_stamp.get_or_insert(stamp_ns);
        stamp_ns.saturating_sub(first) < self.warmup_ns
    }

    /// One `sim/truth` sample, in cycle order.
    pub fn push_truth(&mut self, t: &SimTruth) {
        if self.warming_up(t.header.stamp_ns) {
            return;
        }
        let seq = t.header.seq;
        // Over the emulated bus the plant's steps between two of can-io's cycles repeat the
        // cycle's number (processes/sim-plant/src/emulated.rs): the first is the cycle's own.
        let repeat = self.last_truth_seq == Some(seq);
        self.first_counted.get_or_insert(t.header.stamp_ns);
        self.last_counted = Some(t.header.stamp_ns);
        self.last_truth_seq = Some(seq);
        self.cycles += 1;
        let domain = Domain::from_raw(t.domain);
        if domain == Some(Domain::Stance) {
            self.stance_cycles += 1;
            if self.last_domain == Some(Domain::Swing) {
                self.heel_strikes += 1;
                if self.recovery_armed && self.recovery.is_none() {
                    self.recovery = Some(RecoveryWatch {
                        heel_strike_seq: seq,
                        start_seq: seq,
                        end_seq: None,
                        cycles: Vec::new(),
                    });
                }
            }
        }
        if domain == Some(Domain::Swing) && self.last_domain == Some(Domain::Stance) {
            // A toe-off: the swing-knee-push fault pushes from the first one in its window.
            let t = t.header.stamp_ns as f64 * 1e-9;
            if self
                .settings
                .recovery_window_s
                .is_some_and(|(a, b)| t >= a && t < b)
            {
                self.recovery_armed = true;
            }
            if let Some(w) = self.recovery.as_mut()
                && w.end_seq.is_none()
            {
                w.end_seq = Some(seq);
            }
        }
        if matches!(domain, Some(Domain::Stance | Domain::Swing)) {
            self.last_domain = domain;
        }
        let lim = &self.settings.torque_limit;
        if (0..N_JOINTS).any(|j| t.applied_torque[j].abs() >= lim[j] * (1.0 - 1e-9)) {
            self.at_limit += 1;
        }
        let torque = t.applied_torque;
        if domain == Some(Domain::Stance) {
            if let Some((s, prev)) = self.last_stance_torque
                && s + 1 == seq
            {
                for ((m, u), p) in self.torque_step.iter_mut().zip(torque).zip(prev) {
                    m.push(u - p);
                }
            }
            self.last_stance_torque = Some((seq, torque));
        } else {
            self.last_stance_torque = None;
        }
        for j in 0..N_JOINTS {
            if self.series[j].len() < MAX_SERIES {
                self.series[j].push(t.qd[3 + j] as f32);
            }
        }
        if !repeat {
            self.knee_stop.push(t.q[3], t.qd[3]);
        }
        let lite = TruthLite {
            seq,
            pitch: t.q[2],
            joints: [t.q[3], t.q[4]],
            rates: [t.qd[3], t.qd[4]],
            domain,
            external: core::array::from_fn(|i| t.contact_joint[i] + t.interaction_joint[i]),
        };
        if repeat {
            return;
        }
        self.truths[slot(seq)] = Some(lite);
        if let Some((s, v)) = self.states[slot(seq)]
            && s == seq
        {
            self.add_state(&lite, v);
        }
        if let Some(d) = self.diags[slot(seq)]
            && d.seq == seq
        {
            self.add_diag(&lite, &d);
        }
    }

    /// One fused `state` sample.
    pub fn push_state(&mut self, s: &State) {
        if self.warming_up(s.header.stamp_ns) {
            return;
        }
        let need = state_valid::JOINTS | state_valid::PITCH;
        if s.valid & need != need {
            return;
        }
        let seq = s.header.seq;
        let v = [s.q[2], s.qd[3], s.qd[4]];
        self.states[slot(seq)] = Some((seq, v));
        if let Some(t) = self.truths[slot(seq)].filter(|t| t.seq == seq) {
            self.add_state(&t, v);
        }
    }

    /// One `diag/controller` sample.
    pub fn push_diag(&mut self, d: &ControllerDiag) {
        if self.warming_up(d.header.stamp_ns) {
            return;
        }
        let seq = d.header.seq;
        // A safe command's desired values are not the law's: leave the cycle out.
        if d.safe_reason != stance_msgs::SafeReason::None.to_raw() {
            return;
        }
        let lite = DiagLite {
            seq,
            desired: d.desired,
            external: d.external_force,
            domain: Domain::from_raw(d.domain),
        };
        self.diags[slot(seq)] = Some(lite);
        if let Some(t) = self.truths[slot(seq)].filter(|t| t.seq == seq) {
            self.add_diag(&t, &lite);
        }
    }

    fn add_state(&mut self, t: &TruthLite, v: [f64; 3]) {
        self.fused_cycles += 1;
        let e = v[0] - t.pitch;
        self.fused_pitch.push(e);
        self.fused_pitch_max = self.fused_pitch_max.max(e.abs());
        for j in 0..N_JOINTS {
            self.fused_vel[j].push(v[1 + j] - t.rates[j]);
        }
    }

    fn add_diag(&mut self, t: &TruthLite, d: &DiagLite) {
        let i = match t.domain {
            Some(Domain::Stance) => 0,
            Some(Domain::Swing) => 1,
            _ => return,
        };
        self.track_cycles[i] += 1;
        for ((acc, q), want) in self.track[i].iter_mut().zip(t.joints).zip(d.desired) {
            acc.push(q - want);
        }
        if i == 0
            && let Some(w) = self.recovery.as_mut()
            && t.seq >= w.start_seq
            && w.end_seq.is_none_or(|e| t.seq < e)
            && w.cycles.len() < RECOVERY_MAX_CYCLES
        {
            let e = (t.joints[0] - d.desired[0]).abs();
            if e.is_finite() {
                w.cycles.push((t.seq, e, d.domain));
            }
        }
        // NaN when no QP solution was used (PD, fallback, the first cycles of stance).
        if i == 0 && d.external.iter().all(|v| v.is_finite()) {
            for (fit, (e, truth)) in self
                .external
                .iter_mut()
                .zip(d.external.iter().zip(t.external))
            {
                fit.push(*e, truth);
            }
        }
    }

    /// The figures so far.
    pub fn summary(&self) -> TruthWalk {
        let share = |n: u64| {
            if self.cycles == 0 {
                f64::NAN
            } else {
                n as f64 / self.cycles as f64
            }
        };
        let duration_s = self.cycles as f64 * self.settings.period_s;
        let errors = |i: usize| DomainErrors {
            cycles: self.track_cycles[i],
            knee_rms: self.track[i][0].rms(),
            ankle_rms: self.track[i][1].rms(),
        };
        TruthWalk {
            cycles: self.cycles,
            duration_s,
            heel_strikes: self.heel_strikes,
            expected_heel_strikes: self.settings.cadence_spm.map(|c| duration_s * c / 120.0),
            stance_share: share(self.stance_cycles),
            torque_at_limit: self.at_limit,
            torque_at_limit_share: share(self.at_limit),
            chatter: core::array::from_fn(|j| {
                power_share_above(&self.series[j], self.settings.period_s, CHATTER_HZ)
            }),
            stance_torque_step_rms: core::array::from_fn(|j| self.torque_step[j].rms()),
            stance: errors(0),
            swing: errors(1),
            fused_cycles: self.fused_cycles,
            fused_velocity_rms: core::array::from_fn(|j| self.fused_vel[j].rms()),
            fused_pitch_max: if self.fused_cycles == 0 {
                f64::NAN
            } else {
                self.fused_pitch_max
            },
            fused_pitch_rms: self.fused_pitch.rms(),
            recovery: self
                .recovery
                .as_ref()
                .map(|w| w.recovery(self.settings.period_s, self.last_truth_seq)),
            knee_past_extension: self.knee_stop.hits(),
            stance_external_force: ForceFit {
                samples: self.external[0].n,
                rmse: core::array::from_fn(|i| self.external[i].rmse()),
                r2: core::array::from_fn(|i| self.external[i].r2()),
            },
        }
    }
}

#[cfg(test)]
mod tests;
