//! # stance-force-est — `state` (+ `command`, `sim/truth`) → `force`
//!
//! The per-cycle logic of the force-est process, testable without processes. On `state` k,
//! [`ForceStage::step`] gives the `force` sample of cycle k (same `seq`, `origin_ns`,
//! `stamp_ns`) from the configured source:
//!
//! * **estimated**: the residual-dynamics estimate F̂_k−1 (averaged over N,
//!   `stance_estimate::ResidualEstimator`) from states k−1, k and what was applied during
//!   [t_k−1, t_k), as the cycle owner reported it in `sensors/raw` k (fusion passes it on in
//!   `state.applied`): the torque the owner applied (after its limits) and the constraint
//!   force J_cᵀλ of the command it names — the command of k−1 on time, an earlier one it
//!   held, or none behind its own safe torque (zero or damping), when the ground then sits
//!   in the residual. Held and safe cycles are counted. Without a report (`unreported`: an
//!   owner that does not fill it) the command with seq k−1 is taken as applied (torque
//!   mode: its torque; damping mode: −d q̇_k−1; zero-torque: 0; no controller in the set:
//!   zero), as before the report existed. `estimate_seq = k − 1`. A missing command for k−1, an unusable state or a rejected
//!   step give `valid = 0` (never numbers from a guess), are counted, and restart the
//!   history at k so that the next estimate pairs k, k+1 with command k;
//! * **sensed**: the socket wrench of state k through the socket Jacobian transpose,
//!   `estimate_seq = k`;
//! * **exact** (simulation only): the truth's `interaction_joint` of cycle k−1 — the truth of
//!   k is only published after the plant took command k, so waiting for it would deadlock
//!   the lockstep chain. `estimate_seq = k − 1`;
//! * **exact-offset** (simulation only): the same plus `[force] offset × offset_scale`, a
//!   constant error (the study's ESS experiment, ch. 6). `truth` stays the unbiased truth.
//!
//! In every mode, when the truth of the cycle the estimate refers to (`estimate_seq`) is in
//! hand, it fills `truth` with `truth_valid = 1` and `truth_seq`. For **sensed** that cycle
//! is k, whose truth does not exist until the plant took command k; the truth beside it is
//! the newest complete one, of cycle k−1 (`truth_seq = k − 1`: one period apart, the same
//! age as the load cell's own one-cycle delay in the simulator).
//!
//! A state that is not newer than the previous one (seq or stamp) is stale: `valid = 0`,
//! counted. [`RESTART_AFTER`] stale states in a row mean the cycle owner restarted; the
//! stage then forgets its history, commands and truths and starts afresh.
//!
//! Commands and truths arrive through [`ForceStage::on_command`] / [`ForceStage::on_truth`]
//! into small fixed rings. Nothing per cycle allocates, panics or outputs a non-finite
//! number.

use stance_config::ForceConfig;
use stance_estimate::{
    Applied, Reported, ResidualEstimator, ResidualSample, force_sample, sensed_force,
};
use stance_model::{Coords, FrameId, Model};
use stance_msgs::{
    ActuationSource, Command, CommandMode, Force, ForceSource, Header, N_DOF, N_JOINTS, Role,
    SimTruth, State, state_valid,
};

/// Commands and truths kept, newest first out (a few cycles of slack).
const RING: usize = 8;

/// Consecutive stale states after which the cycle owner is taken to have restarted (its
/// `seq` and clock begin again): the stage forgets everything and starts afresh.
pub const RESTART_AFTER: u32 = 3;

/// Why the stage could not be set up.
#[derive(Debug, thiserror::Error)]
pub enum ForceSetupError {
    /// The residual configuration was rejected.
    #[error(transparent)]
    Config(#[from] stance_estimate::ConfigError),
    /// The model has no `socket` frame (the sensed force projects through it).
    #[error("the model has no frame `socket` (the sensed force needs it)")]
    MissingSocket,
    /// `source = none` is not a force-est mode.
    #[error("force source `none` is not a force-est mode: use estimated, sensed or exact")]
    NoSource,
}

/// What force-est could not use, since construction.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct ForceCounters {
    /// States handled.
    pub cycles: u64,
    /// States that were invalid for the source (missing bits, non-finite numbers).
    pub invalid_state: u64,
    /// States not newer than the previous one (seq or stamp not increasing).
    pub stale: u64,
    /// Estimated: the command applied during [t_k−1, t_k) was not in hand (or not usable),
    /// or the owner's report of it was corrupt.
    pub missing_command: u64,
    /// Exact (and exact-offset): the truth of cycle k−1 was not in hand.
    pub missing_truth: u64,
    /// Steps the estimator or the projection rejected.
    pub rejected: u64,
    /// Samples published with `valid = 1`.
    pub valid: u64,
    /// Fresh starts after [`RESTART_AFTER`] stale states in a row.
    pub restarts: u64,
    /// Estimated: cycles the owner reported an earlier command held (its torque differenced).
    pub held_applied: u64,
    /// Estimated: cycles the owner reported its own safe torque (differenced as applied,
    /// with no constraint wrench).
    pub safe_applied: u64,
    /// Estimated: cycles the owner did not report what it applied (the command of k−1
    /// taken as applied).
    pub unreported: u64,
    /// Estimated: reports that could not be used (a command not in hand or not one it
    /// could have applied, a torque past the joints' limits, an unknown source); also
    /// counted in `missing_command`.
    pub bad_report: u64,
}

impl ForceCounters {
    /// Everything counted as a rejected input in `health`.
    pub fn rejected_inputs(&self) -> u64 {
        self.invalid_state + self.stale + self.missing_command + self.missing_truth + self.rejected
    }
}

/// A fixed ring of the newest samples, found by `seq`.
#[derive(Debug, Clone, Copy)]
struct Ring<T: Copy + Default> {
    items: [Option<T>; RING],
    next: usize,
}

impl<T: Copy + Default> Ring<T> {
    fn new() -> Self {
        Self {
            items: [None; RING],
            next: 0,
        }
    }

    fn push(&mut self, item: T) {
        if let Some(slot) = self.items.get_mut(self.next) {
            *slot = Some(item);
        }
        self.next = (self.next + 1) % RING;
    }

    fn find(&self, pred: impl Fn(&T) -> bool) -> Option<T> {
        self.items.iter().flatten().find(|t| pred(t)).copied()
    }

    fn clear(&mut self) {
        self.items = [None; RING];
    }
}

/// The force-est stage.
#[derive(Debug, Clone)]
pub struct ForceStage {
    model: Model<N_DOF>,
    socket: FrameId,
    source: ForceSource,
    /// Added to the exact force by `exact-offset` (zeros otherwise).
    offset: [f64; N_DOF],
    residual: ResidualEstimator,
    /// The joints' effort limits (N·m): a reported torque past them is refused.
    max_torque: [f64; N_JOINTS],
    has_controller: bool,
    commands: Ring<Command>,
    truths: Ring<SimTruth>,
    /// Seq of the last truth kept.
    last_truth_seq: Option<u64>,
    last: Option<(u64, u64)>,
    prev_qd: Option<(u64, [f64; N_DOF])>,
    history: bool,
    stale_run: u32,
    counters: ForceCounters,
}

impl ForceStage {
    /// Set-up: the model, the `[force]` section, and whether the set has a controller (when
    /// it has none, the cycle owner applies zero torque).
    pub fn new(
        model: Model<N_DOF>,
        config: &ForceConfig,
        has_controller: bool,
    ) -> Result<Self, ForceSetupError> {
        if config.source == ForceSource::None {
            return Err(ForceSetupError::NoSource);
        }
        let socket = model
            .frame("socket")
            .map_err(|_| ForceSetupError::MissingSocket)?;
        let limits = model.joint_limits();
        let max_torque = [
            limits[N_DOF - N_JOINTS].effort,
            limits[N_DOF - N_JOINTS + 1].effort,
        ];
        Ok(Self {
            max_torque,
            model,
            socket,
            source: config.source,
            offset: config.offset,
            residual: ResidualEstimator::new(config.residual)?,
            has_controller,
            commands: Ring::new(),
            truths: Ring::new(),
            last_truth_seq: None,
            last: None,
            prev_qd: None,
            history: false,
            stale_run: 0,
            counters: ForceCounters::default(),
        })
    }

    /// The source.
    pub fn source(&self) -> ForceSource {
        self.source
    }

    /// The model.
    pub fn model(&self) -> &Model<N_DOF> {
        &self.model
    }

    /// The counters.
    pub fn counters(&self) -> ForceCounters {
        self.counters
    }

    /// Keeps a command (the newest few, by seq).
    pub fn on_command(&mut self, command: &Command) {
        self.commands.push(*command);
    }

    /// Keeps a truth sample of the simulator (the newest few, by seq). A repeat of the seq
    /// just kept is dropped: over the emulated bus the plant's further steps before can-io's
    /// next cycle repeat its number, and the first is the cycle's own.
    pub fn on_truth(&mut self, truth: &SimTruth) {
        if self.last_truth_seq == Some(truth.header.seq) {
            return;
        }
        self.last_truth_seq = Some(truth.header.seq);
        self.truths.push(*truth);
    }

    /// The `force` sample of state k, stamped `publish_ns`. Allocation-free.
    pub fn step(&mut self, state: &State, publish_ns: u64) -> Force {
        self.counters.cycles += 1;
        let k = state.header.seq;
        let mut header = Header::new(k, state.header.origin_ns, Role::ForceEst);
        header.stamp_ns = state.header.stamp_ns;
        header.publish_ns = publish_ns;
        let stamp = state.header.stamp_ns;
        let mut stale = self.last.is_some_and(|(seq, st)| k <= seq || stamp <= st);
        if stale {
            self.stale_run += 1;
            if self.stale_run >= RESTART_AFTER {
                self.reset();
                self.counters.restarts += 1;
                stale = false;
            }
        }
        if !stale {
            self.stale_run = 0;
        }
        let (estimate_seq, force, window) = if stale {
            self.counters.stale += 1;
            (k.saturating_sub(1), None, 1)
        } else {
            self.last = Some((k, stamp));
            match self.source {
                ForceSource::Sensed => (k, self.sensed(state), 1),
                ForceSource::Exact => {
                    let f = self.exact(k);
                    (k.saturating_sub(1), f, 1)
                }
                ForceSource::ExactOffset => {
                    let offset = Coords::from(self.offset);
                    let f = self.exact(k).map(|f| f + offset);
                    (k.saturating_sub(1), f, 1)
                }
                _ => {
                    let (f, n) = self.estimated(state);
                    (k.saturating_sub(1), f, n)
                }
            }
        };
        if !stale {
            self.prev_qd = Some((k, state.qd));
        }
        let mut out = force_sample(header, estimate_seq, force.as_ref(), window, self.source);
        if out.valid == 1 {
            self.counters.valid += 1;
        }
        let truth_seq = match self.source {
            ForceSource::Sensed => k.checked_sub(1),
            _ => Some(estimate_seq),
        };
        let truth = truth_seq
            .and_then(|want| self.truths.find(|t| t.header.seq == want))
            .filter(|t| t.interaction_joint.iter().all(|v| v.is_finite()));
        if let Some(t) = truth
            && !stale
        {
            out.truth = t.interaction_joint;
            out.truth_seq = t.header.seq;
            out.truth_valid = 1;
        }
        out
    }

    fn sensed(&mut self, state: &State) -> Option<Coords<N_DOF>> {
        // The socket Jacobian needs the pitch and the joint angles; the wrench its own bit.
        let need = state_valid::PITCH | state_valid::JOINTS | state_valid::SOCKET_WRENCH;
        if state.valid & need != need {
            self.counters.invalid_state += 1;
            return None;
        }
        match sensed_force(
            &self.model,
            self.socket,
            &Coords::from(state.q),
            &state.socket_wrench,
        ) {
            Ok(f) => Some(f),
            Err(_) => {
                self.counters.rejected += 1;
                None
            }
        }
    }

    fn exact(&mut self, k: u64) -> Option<Coords<N_DOF>> {
        let want = k.checked_sub(1)?;
        match self.truths.find(|t| t.header.seq == want) {
            Some(t) => Some(Coords::from(t.interaction_joint)),
            None => {
                self.counters.missing_truth += 1;
                None
            }
        }
    }

    /// What the cycle owner applied during [t_k−1, t_k): its report in `state` when it made
    /// one (held and safe cycles counted), else the command of k−1 taken as applied.
    fn applied(&mut self, state: &State) -> Option<Applied> {
        let report = &state.applied;
        let named = self.commands.find(|c| c.header.seq == report.command_seq);
        match Reported::of(report, named.as_ref(), state.header.seq, self.max_torque) {
            Reported::Applied(a) => {
                match report.source() {
                    Some(ActuationSource::Held) => self.counters.held_applied += 1,
                    Some(ActuationSource::Safe) => self.counters.safe_applied += 1,
                    _ => {}
                }
                Some(a)
            }
            Reported::Unusable => {
                self.counters.bad_report += 1;
                None
            }
            Reported::Unreported => {
                self.counters.unreported += 1;
                self.assumed_applied(state.header.seq)
            }
        }
    }

    /// The command of k−1 taken as applied (a cycle owner that does not report).
    fn assumed_applied(&self, k: u64) -> Option<Applied> {
        if !self.has_controller {
            return Some(Applied::zero());
        }
        let want = k.checked_sub(1)?;
        let cmd = self.commands.find(|c| c.header.seq == want)?;
        if !cmd.is_finite() {
            return None;
        }
        let torque = match cmd.mode() {
            Some(CommandMode::Torque) => cmd.torque,
            Some(CommandMode::ZeroTorque) => [0.0; N_JOINTS],
            Some(CommandMode::Damping) => {
                let (seq, qd) = self.prev_qd?;
                if seq != want {
                    return None;
                }
                let first = N_DOF - N_JOINTS;
                [-cmd.damping[0] * qd[first], -cmd.damping[1] * qd[first + 1]]
            }
            None => return None,
        };
        Some(Applied {
            torque,
            constraint: Coords::from(cmd.constraint_force),
        })
    }

    fn estimated(&mut self, state: &State) -> (Option<Coords<N_DOF>>, u32) {
        let Some(sample) = ResidualSample::from_state(state) else {
            self.counters.invalid_state += 1;
            self.residual.reset();
            self.history = false;
            return (None, 1);
        };
        if !self.history {
            // First sample of a history: nothing to difference, the applied force unused.
            let _ = self.seed(&sample);
            if !self.history {
                self.counters.rejected += 1;
            }
            return (None, 1);
        }
        let Some(applied) = self.applied(state) else {
            self.counters.missing_command += 1;
            return (self.restart(&sample), 1);
        };
        match self.residual.step(&self.model, &sample, &applied) {
            Ok(Some(e)) => (Some(e.force), e.count as u32),
            Ok(None) => (None, 1),
            // The estimator restarted its history at this sample itself (a gap), or kept the
            // previous one (a stamp too close to it: not the next cycle).
            Err(stance_estimate::ResidualError::Gap | stance_estimate::ResidualError::TooSoon) => {
                self.counters.rejected += 1;
                (None, 1)
            }
            Err(_) => {
                self.counters.rejected += 1;
                (self.restart(&sample), 1)
            }
        }
    }

    /// Restarts the history at `sample`: the next estimate pairs it with the next state and
    /// the command of its cycle, instead of differencing across a cycle without estimate.
    fn restart(&mut self, sample: &ResidualSample) -> Option<Coords<N_DOF>> {
        self.residual.reset();
        self.seed(sample)
    }

    /// Gives the estimator its first sample (always `None`: no estimate yet).
    fn seed(&mut self, sample: &ResidualSample) -> Option<Coords<N_DOF>> {
        self.history = self
            .residual
            .step(&self.model, sample, &Applied::zero())
            .is_ok();
        None
    }

    /// Forgets commands, truths and the estimator's history (e.g. after a restart upstream).
    pub fn reset(&mut self) {
        self.commands.clear();
        self.truths.clear();
        self.last_truth_seq = None;
        self.residual.reset();
        self.history = false;
        self.stale_run = 0;
        self.last = None;
        self.prev_qd = None;
    }
}
