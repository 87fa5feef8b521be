//! The safety authority: the last thing between a controller's command and the drives.
//!
//! Pure and allocation-free. Each cycle it gets this cycle's number k, the command that
//! arrived for it (if any), what the drives reported and the bus state, and returns the
//! joint torques to send. Rules (DESIGN.md, "Safety"):
//!
//! - a command is accepted only if every number in it is finite, its `seq` is k, its
//!   source is the controller role and its mode is known (damping gains ≥ 0);
//! - a missing or rejected command is bridged by holding the last accepted one for at most
//!   M cycles ([`CommandGate`]), then safe mode;
//! - a drive fault, an over-temperature, a drive that stopped answering, or bus-off enter
//!   safe mode at once, and keep it while they last;
//! - safe mode is left only after R consecutive accepted commands with no fault;
//! - safe-mode damping uses only believed readings (see [`crate::plausibility`]) and is
//!   clamped to `safe_torque_max` per joint;
//! - whatever is sent (applied, held or safe) is clamped to the joint's torque limit, and
//!   a torque that pushes a joint further beyond its range is cut to zero.

use stance_msgs::{Command, CommandMode, HealthDetail, N_JOINTS, ProcessState, Role};
use stance_rt::{CommandGate, GateDecision};

/// Per-joint limits the authority enforces (model joint coordinates).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointLimits {
    /// Largest |torque| sent (N·m, > 0).
    pub torque_limit: f64,
    /// Lower end of the allowed joint range (rad).
    pub position_min: f64,
    /// Upper end of the allowed joint range (rad).
    pub position_max: f64,
}

/// What safe mode sends.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum SafeMode {
    /// τ = −d q̇ per joint (N·m·s/rad, ≥ 0); zero torque where the velocity is unknown.
    Damping([f64; N_JOINTS]),
    /// τ = 0.
    ZeroTorque,
}

/// The authority's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyConfig {
    /// Knee (0) and ankle (1).
    pub joints: [JointLimits; N_JOINTS],
    /// What safe mode sends.
    pub safe_mode: SafeMode,
    /// Per joint, the largest |torque| safe mode sends (N·m, ≥ 0), whatever the velocity
    /// it damps: no reading can make safe mode push harder.
    pub safe_torque_max: [f64; N_JOINTS],
    /// M: cycles the last command may be held.
    pub hold_cycles: u32,
    /// R: consecutive accepted commands needed to leave safe mode (≥ 1).
    pub rearm_cycles: u32,
}

/// What one drive reported this cycle, in joint coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointFeedback {
    /// Joint angle (rad), `None` when no valid reading arrived.
    pub position: Option<f64>,
    /// Joint velocity (rad/s), `None` when no valid reading arrived.
    pub velocity: Option<f64>,
    /// The drive reports a fault.
    pub fault: bool,
    /// The drive is over its temperature limit.
    pub over_temperature: bool,
    /// The drive has not answered for too long (the cycle decides how long).
    pub lost: bool,
    /// While this cycle's reading is missing but the drive is not lost: its last valid
    /// (position, velocity), at most a few cycles old. Only safe mode uses it (its position,
    /// for the range limit), so a reply that was late (e.g. to a command sent at the
    /// deadline) does not lose the limit; a command's torque still needs this cycle's
    /// position.
    pub last_reading: Option<(f64, f64)>,
    /// The velocity safe-mode damping uses (rad/s): the rate of the believed positions
    /// ([`crate::plausibility::ReplyChecker::damping_velocity`]); without it, no damping.
    /// Never the drive's velocity field: the checks bound how far a believed position can
    /// be off, not its velocity (a reading may change it by q̈_max·dt, 20 rad/s per cycle),
    /// and a forged reply that got believed right after a re-anchor, when there is no rate
    /// yet, had safe mode push the ankle at safe_torque_max on a velocity of its own
    /// (1 in 5 runs of the forged-replies test, 2026-12-24).
    pub damping_velocity: Option<f64>,
    /// Too many of the drive's readings were not believed lately
    /// ([`crate::plausibility`]): a fault.
    pub implausible: bool,
}

/// Everything the authority decides on, for cycle k.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SafetyInput<'a> {
    /// The cycle number k.
    pub seq: u64,
    /// The command that arrived for this cycle, if any (not yet checked).
    pub command: Option<&'a Command>,
    /// Drive feedback per joint.
    pub joints: [JointFeedback; N_JOINTS],
    /// The bus is off (the controller stopped taking part in bus traffic).
    pub bus_off: bool,
}

/// Why a command was not accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rejection {
    /// A NaN or infinite number.
    NotFinite,
    /// `seq` is not this cycle's.
    Stale,
    /// Not published by the controller role.
    WrongSource,
    /// Unknown mode, or negative damping.
    BadMode,
}

/// How this cycle's torque came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Applied {
    /// This cycle's command.
    Fresh,
    /// The last accepted command, held.
    Held,
    /// Safe mode.
    Safe,
}

/// The authority's mode, for transition counting.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Applying fresh commands.
    Armed,
    /// Holding the last command.
    Holding,
    /// Safe mode.
    Safe,
}

/// The result of one cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SafetyOutput {
    /// Joint torques to send (N·m), finite, within limits.
    pub torque: [f64; N_JOINTS],
    /// How they came about.
    pub applied: Applied,
    /// Why this cycle's command was rejected, when one arrived and was.
    pub rejected: Option<Rejection>,
    /// Per joint: the torque was clamped to its limit or cut at a range end.
    pub limited: [bool; N_JOINTS],
}

/// Counters since start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct SafetyCounters {
    /// Commands rejected.
    pub rejected: u64,
    /// Cycles without an accepted command.
    pub missing: u64,
    /// Mode changes (armed / holding / safe).
    pub transitions: u64,
    /// Entries into safe mode (the initial safe state does not count).
    pub safe_entries: u64,
    /// Cycles a torque was clamped or cut.
    pub limited: u64,
}

/// The authority.
#[derive(Debug, Clone)]
pub struct SafetyAuthority {
    cfg: SafetyConfig,
    gate: CommandGate<[f64; N_JOINTS]>,
    mode: Mode,
    reason: HealthDetail,
    counters: SafetyCounters,
    /// The last cycle brought an accepted command and no fault (a re-arm is counting).
    last_fresh_clean: bool,
}

impl SafetyAuthority {
    /// Starts in safe mode: nothing is applied before a command stream exists.
    pub fn new(cfg: SafetyConfig) -> Self {
        Self {
            gate: CommandGate::new(cfg.hold_cycles, cfg.rearm_cycles),
            cfg,
            mode: Mode::Safe,
            reason: HealthDetail::NoController,
            counters: SafetyCounters::default(),
            last_fresh_clean: false,
        }
    }

    /// Checks a command for cycle `seq`: finite, fresh, from the controller, known mode.
    pub fn check(cmd: &Command, seq: u64) -> Result<CommandMode, Rejection> {
        if !cmd.is_finite() {
            return Err(Rejection::NotFinite);
        }
        if cmd.header.seq != seq {
            return Err(Rejection::Stale);
        }
        if cmd.header.role() != Some(Role::Controller) {
            return Err(Rejection::WrongSource);
        }
        match cmd.mode() {
            Some(CommandMode::Damping) if cmd.damping.iter().any(|d| *d < 0.0) => {
                Err(Rejection::BadMode)
            }
            Some(m) => Ok(m),
            None => Err(Rejection::BadMode),
        }
    }

    /// One cycle.
    pub fn on_cycle(&mut self, input: &SafetyInput<'_>) -> SafetyOutput {
        let mut rejected = None;
        // The joint torque the accepted command asks for, before limits.
        let fresh = match input.command {
            Some(cmd) => match Self::check(cmd, input.seq) {
                Ok(mode) => Some(requested(cmd, mode, &input.joints)),
                Err(r) => {
                    rejected = Some(r);
                    self.counters.rejected += 1;
                    None
                }
            },
            None => None,
        };
        if fresh.is_none() {
            self.counters.missing += 1;
        }
        let fault = fault_reason(input);
        let decision = match fault {
            Some(why) => {
                self.reason = why;
                self.gate.force_safe();
                GateDecision::Safe
            }
            None => {
                let was_safe = self.gate.is_safe();
                let d = self.gate.on_cycle(fresh);
                if !was_safe && self.gate.is_safe() {
                    self.reason = HealthDetail::SafeCommandTimeout;
                }
                d
            }
        };
        self.last_fresh_clean = fresh.is_some() && fault.is_none();
        let (raw, applied, mode) = match decision {
            GateDecision::Apply(t) => (t, Applied::Fresh, Mode::Armed),
            GateDecision::Hold(t) => (t, Applied::Held, Mode::Holding),
            GateDecision::Safe => (self.safe_torque(&input.joints), Applied::Safe, Mode::Safe),
        };
        if mode != self.mode {
            self.counters.transitions += 1;
            if mode == Mode::Safe {
                self.counters.safe_entries += 1;
            }
            self.mode = mode;
        }
        let mut torque = [0.0; N_JOINTS];
        let mut limited = [false; N_JOINTS];
        for j in 0..N_JOINTS {
            let fb = &input.joints[j];
            let position = match applied {
                Applied::Safe => fb.position.or(fb.last_reading.map(|r| r.0)),
                Applied::Fresh | Applied::Held => fb.position,
            };
            let (t, l) = limit(raw[j], &self.cfg.joints[j], position);
            torque[j] = t;
            limited[j] = l;
        }
        if limited.iter().any(|l| *l) {
            self.counters.limited += 1;
        }
        SafetyOutput {
            torque,
            applied,
            rejected,
            limited,
        }
    }

    fn safe_torque(&self, joints: &[JointFeedback; N_JOINTS]) -> [f64; N_JOINTS] {
        match self.cfg.safe_mode {
            SafeMode::ZeroTorque => [0.0; N_JOINTS],
            SafeMode::Damping(d) => {
                let mut t = [0.0; N_JOINTS];
                for j in 0..N_JOINTS {
                    // Only believed readings reach here (the cycle drops the others).
                    let fb = &joints[j];
                    let v = fb.damping_velocity;
                    let m = self.cfg.safe_torque_max[j].max(0.0);
                    t[j] = v.map_or(0.0, |v| (-d[j] * v).clamp(-m, m));
                }
                t
            }
        }
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Counters since start.
    pub fn counters(&self) -> SafetyCounters {
        self.counters
    }

    /// The settings.
    pub fn config(&self) -> &SafetyConfig {
        &self.cfg
    }

    /// State and detail for `health`: `Safe` with the reason it was entered (or
    /// `Rearming` while a fresh stream is being counted), `Degraded` while holding,
    /// `Running` when armed.
    pub fn health_state(&self, last: &SafetyOutput) -> (ProcessState, HealthDetail) {
        match self.mode {
            Mode::Safe if self.last_fresh_clean => (ProcessState::Safe, HealthDetail::Rearming),
            Mode::Safe => (ProcessState::Safe, self.reason),
            Mode::Holding => (ProcessState::Degraded, HealthDetail::HoldingLastCommand),
            Mode::Armed if last.rejected.is_some() => {
                (ProcessState::Running, HealthDetail::CommandRejected)
            }
            Mode::Armed => (ProcessState::Running, HealthDetail::None),
        }
    }
}

/// The fault that forces safe mode this cycle, if any (most severe first).
fn fault_reason(input: &SafetyInput<'_>) -> Option<HealthDetail> {
    if input.bus_off {
        return Some(HealthDetail::SafeBusOff);
    }
    if input.joints.iter().any(|j| j.fault || j.lost) {
        return Some(HealthDetail::SafeDriveFault);
    }
    if input.joints.iter().any(|j| j.implausible) {
        return Some(HealthDetail::SafeImplausibleReply);
    }
    if input.joints.iter().any(|j| j.over_temperature) {
        return Some(HealthDetail::SafeOverTemperature);
    }
    None
}

/// The joint torques an accepted command asks for.
fn requested(
    cmd: &Command,
    mode: CommandMode,
    joints: &[JointFeedback; N_JOINTS],
) -> [f64; N_JOINTS] {
    match mode {
        CommandMode::Torque => cmd.torque,
        CommandMode::ZeroTorque => [0.0; N_JOINTS],
        CommandMode::Damping => {
            let mut t = [0.0; N_JOINTS];
            for j in 0..N_JOINTS {
                t[j] = joints[j].velocity.map_or(0.0, |v| -cmd.damping[j] * v);
            }
            t
        }
    }
}

/// Clamps to the torque limit and cuts a torque that pushes further beyond the range.
/// Without a position reading the range cannot be checked: the torque is cut to zero.
/// Returns the torque and whether it was changed.
pub fn limit(t: f64, lim: &JointLimits, position: Option<f64>) -> (f64, bool) {
    if !t.is_finite() {
        return (0.0, true);
    }
    let c = t.clamp(-lim.torque_limit, lim.torque_limit);
    let cut = match position {
        Some(q) if q.is_finite() => {
            (q >= lim.position_max && c > 0.0) || (q <= lim.position_min && c < 0.0)
        }
        _ => c != 0.0,
    };
    if cut { (0.0, true) } else { (c, c != t) }
}
