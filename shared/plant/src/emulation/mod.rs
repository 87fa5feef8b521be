//! Device emulation (`sim.devices = "can"`): the plant sits behind the virtual CAN bus as the
//! `[can]` set's drives — MIT ([`mit_drive`]) or CANopen CiA 402 ([`cia402_drive`]), per
//! joint — and DBC sensors ([`sensor_frames`]), so that can-io runs unchanged against it.
//!
//! **Who owns the clock.** can-io does, as on hardware: each period it reads the replies and
//! sensor frames, publishes `sensors/raw`, and sends every drive its command. The plant
//! steps its physics (one loop period) when every answering drive in motor mode (MIT) or NMT
//! operational (CiA 402) has received a command since the last step — the cycle's commands:
//! MIT command frames, CiA 402 RPDOs (the cycle's SYNC follows them) — or, when they do not come (can-io
//! dead, a cycle lost), `step_timeout` after the last step with what real drives would apply
//! on their own: an MIT drive its last command until its CAN time-out (set on the drive:
//! `sim.emulation.drive_watchdog_us`) expires, then zero torque; a CiA 402 drive its last
//! command until the RPDO deadline or heartbeat consumer time its host configured expires,
//! then what its 0x6007 says (can-io's `[can.watchdog]`; fault with EMCY 0x8250 by default),
//! and its last command for ever if the host configured none. Until the first full set of commands
//! (can-io's start-up zero torques) the plant does not move; that set releases the leg
//! without a step and the initial state's sensor frames go out, so can-io's cycle k reads
//! the state the direct plant's cycle k reads; the step time-out runs from the first
//! commanded step on.
//!
//! **Reply timing.** A drive replies to every frame addressed to it, `reply_delay` (uniform
//! in [min, max], seeded) after receiving it, with its reading at the time the reply leaves:
//! after the step the command triggered, i.e. the state at t_{k+1} that can-io reads in
//! cycle k+1 — the same one-cycle sense → act → sense loop as the direct simulation. A CiA
//! 402 drive answers each SDO request, and sends its TPDOs after each SYNC, with the same
//! delay (its TPDOs built when they leave). Its rated torque 0x6076 is the joint's torque
//! limit at the drive (torque_limit / gear_ratio), so 1000 ‰ is the limit. Sensor
//! frames leave right after each step. A drive silenced by a `drive-silent` fault neither
//! receives nor replies, and the plant steps without waiting for it.
//!
//! Pure: time (ns) and readings come in as arguments; no allocation after construction.

pub mod cia402_drive;
pub mod mit_drive;
pub mod sensor_frames;

use stance_can::CanFrame;
use stance_can::config::{CanConfig, DriveSpec, DriveSpecError};
use stance_msgs::{N_JOINTS, SensorsRaw};

use crate::config::EmulationConfig;
use crate::rng::Rng;
use cia402_drive::{Cia402DriveEmu, Cia402Effect};
use mit_drive::{FrameEffect, JointReading, MitDriveEmu};
use sensor_frames::{SensorFrames, SensorFramesError};

/// Why the `[can]` set cannot be emulated.
#[derive(Debug, thiserror::Error)]
pub enum EmulationSetupError {
    /// A `[can.<joint>]` that cannot make a drive (unreachable from a validated file).
    #[error(transparent)]
    Drive(#[from] DriveSpecError),
    /// The DBC sensor set.
    #[error(transparent)]
    Sensors(#[from] SensorFramesError),
    /// Sensors configured but no DBC text given.
    #[error("can.sensors: the DBC file was not read")]
    NoDbc,
}

/// Counters of the emulated bus side.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct EmulationCounters {
    /// Frames received.
    pub received: u64,
    /// Frames no emulated device takes (other nodes' traffic, sensor ids).
    pub not_mine: u64,
    /// Frames addressed to a drive that it could not decode.
    pub malformed: u64,
    /// Plant steps triggered by a full set of commands.
    pub commanded_steps: u64,
    /// Plant steps after the time-out (commands missing).
    pub timeout_steps: u64,
    /// Sensor messages withheld (a reading invalid or not finite).
    pub withheld_messages: u64,
}

/// One joint's emulated drive.
// Two of them, held inline: no heap behind the per-frame path.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum EmulatedDrive {
    /// An AK drive in MIT mode.
    Mit(MitDriveEmu),
    /// A CiA 402 drive in cyclic synchronous torque.
    Cia402(Cia402DriveEmu),
}

impl EmulatedDrive {
    /// Takes part in the cycle: in motor mode (MIT) or NMT operational (CiA 402).
    fn active(&self) -> bool {
        match self {
            Self::Mit(d) => d.in_motor_mode(),
            Self::Cia402(d) => d.active(),
        }
    }

    fn has_fresh_command(&self) -> bool {
        match self {
            Self::Mit(d) => d.has_fresh_command(),
            Self::Cia402(d) => d.has_fresh_command(),
        }
    }

    /// Marks the drive's command used (by a step, or by the release of the leg).
    fn consume(&mut self) {
        match self {
            Self::Mit(d) => d.consume(),
            Self::Cia402(d) => d.consume(),
        }
    }

    /// The MIT drive, if it is one.
    pub fn as_mit(&self) -> Option<&MitDriveEmu> {
        match self {
            Self::Mit(d) => Some(d),
            Self::Cia402(_) => None,
        }
    }

    /// The CiA 402 drive, if it is one.
    pub fn as_cia402(&self) -> Option<&Cia402DriveEmu> {
        match self {
            Self::Mit(_) => None,
            Self::Cia402(d) => Some(d),
        }
    }

    /// The CiA 402 drive, mutable (tests inject faults).
    pub fn as_cia402_mut(&mut self) -> Option<&mut Cia402DriveEmu> {
        match self {
            Self::Mit(_) => None,
            Self::Cia402(d) => Some(d),
        }
    }
}

/// The emulated device set.
#[derive(Debug, Clone)]
pub struct Emulator {
    drives: [EmulatedDrive; N_JOINTS],
    sensors: Option<SensorFrames>,
    reply_id: u32,
    cfg: EmulationConfig,
    rng: Rng,
    /// Per drive: when its owed reply leaves (ns).
    reply_due: [Option<u64>; N_JOINTS],
    silent: [bool; N_JOINTS],
    started: bool,
    /// The first full command set has been taken (see [`Emulator::release_if_first`]).
    released: bool,
    last_step_ns: u64,
    reading: [JointReading; N_JOINTS],
    counters: EmulationCounters,
}

impl Emulator {
    /// The devices of `can` (MIT drives; DBC sensors when `dbc_text` is given with
    /// `can.sensors`), with the emulation timing and a seed for the reply delays.
    pub fn new(
        can: &CanConfig,
        emu: &EmulationConfig,
        dbc_text: Option<&str>,
        seed: u64,
    ) -> Result<Self, EmulationSetupError> {
        let mut drives = Vec::with_capacity(N_JOINTS);
        for (c, d) in can.joints.iter().zip(can.drives()?) {
            drives.push(match d.spec {
                DriveSpec::Mit(codec) => {
                    EmulatedDrive::Mit(MitDriveEmu::new(codec, d.map, emu.drive_watchdog_ns))
                }
                DriveSpec::Cia402 {
                    node,
                    counts_per_rev,
                } => {
                    let rated = (c.torque_limit / c.gear_ratio * 1000.0).round().max(1.0) as u32;
                    EmulatedDrive::Cia402(Cia402DriveEmu::new(
                        node,
                        d.map,
                        counts_per_rev,
                        rated,
                        emu.deadline_floor_ns,
                    ))
                }
            });
        }
        let drives = [drives[0], drives[1]];
        let sensors = match &can.sensors {
            None => None,
            Some(s) => Some(SensorFrames::new(
                dbc_text.ok_or(EmulationSetupError::NoDbc)?,
                &s.signals,
            )?),
        };
        Ok(Self {
            drives,
            sensors,
            reply_id: can.reply_id,
            cfg: *emu,
            rng: Rng::new(seed ^ 0x0063_616e_5f65_6d75),
            reply_due: [None; N_JOINTS],
            silent: [false; N_JOINTS],
            started: false,
            released: false,
            last_step_ns: 0,
            reading: [JointReading::default(); N_JOINTS],
            counters: EmulationCounters::default(),
        })
    }

    /// The emulated drives.
    pub fn drives(&self) -> &[EmulatedDrive; N_JOINTS] {
        &self.drives
    }

    /// The emulated drives, mutable (tests inject faults).
    pub fn drives_mut(&mut self) -> &mut [EmulatedDrive; N_JOINTS] {
        &mut self.drives
    }

    /// Counters.
    pub fn counters(&self) -> EmulationCounters {
        self.counters
    }

    /// Whether the first command arrived (the plant runs from then on).
    pub fn started(&self) -> bool {
        self.started
    }

    /// Takes the drives off the bus (true) or back on it, per joint.
    pub fn set_silent(&mut self, silent: [bool; N_JOINTS]) {
        for j in 0..N_JOINTS {
            if silent[j] && !self.silent[j] {
                self.reply_due[j] = None;
                if let EmulatedDrive::Cia402(d) = &mut self.drives[j] {
                    d.clear_outbox();
                }
            }
        }
        self.silent = silent;
    }

    /// The joints' state as the drives measure it (from the plant's reading).
    pub fn set_reading(&mut self, raw: &SensorsRaw) {
        for (r, j) in self.reading.iter_mut().zip(raw.joints.iter()) {
            *r = JointReading {
                position: j.position,
                velocity: j.velocity,
                torque: j.torque,
            };
        }
    }

    fn delay(&mut self) -> u64 {
        let (lo, hi) = self.cfg.reply_delay_ns;
        lo + ((hi - lo) as f64 * self.rng.uniform()) as u64
    }

    /// Handles a frame received at `now_ns`.
    pub fn on_frame(&mut self, f: &CanFrame, now_ns: u64) {
        self.counters.received += 1;
        let mut taken = false;
        for j in 0..N_JOINTS {
            if self.silent[j] {
                continue;
            }
            let reading = self.reading[j];
            match &mut self.drives[j] {
                EmulatedDrive::Mit(d) => match d.on_frame(f, now_ns, &reading) {
                    FrameEffect::NotMine => continue,
                    FrameEffect::Malformed => {
                        self.counters.malformed += 1;
                        return;
                    }
                    effect => {
                        if effect == FrameEffect::Command {
                            self.start(now_ns);
                        }
                        if self.reply_due[j].is_none() {
                            let d = self.delay();
                            self.reply_due[j] = Some(now_ns.saturating_add(d));
                        }
                        return;
                    }
                },
                EmulatedDrive::Cia402(d) => {
                    if !d.addressed(f) {
                        continue;
                    }
                    // NMT and SYNC are broadcast: every CiA 402 drive sees them.
                    let delay = self.delay();
                    let EmulatedDrive::Cia402(d) = &mut self.drives[j] else {
                        continue;
                    };
                    match d.on_frame(f, now_ns, delay, &reading) {
                        Cia402Effect::NotMine => continue,
                        Cia402Effect::Malformed => self.counters.malformed += 1,
                        Cia402Effect::Rpdo => self.start(now_ns),
                        _ => {}
                    }
                    taken = true;
                }
            }
        }
        if !taken {
            self.counters.not_mine += 1;
        }
    }

    fn start(&mut self, now_ns: u64) {
        if !self.started {
            self.started = true;
            self.last_step_ns = now_ns;
        }
    }

    /// Whether the plant should step now: every answering drive in motor mode has its
    /// command (at least one does), or the time-out after the last step passed.
    pub fn step_due(&self, now_ns: u64) -> bool {
        if !self.started {
            return false;
        }
        let mut any = false;
        let mut all = true;
        for (d, silent) in self.drives.iter().zip(self.silent) {
            if silent || !d.active() {
                continue;
            }
            any |= d.has_fresh_command();
            all &= d.has_fresh_command();
        }
        // The time-out runs from can-io's first cycle on: between its start-up frames and
        // that cycle (real-time set-up, tens of ms) the leg waits, as it does before them.
        let timed_out = self.counters.commanded_steps > 0
            && now_ns >= self.last_step_ns.saturating_add(self.cfg.step_timeout_ns);
        (any && all) || timed_out
    }

    /// The first full set of commands (can-io's start-up zero torques) lets the leg go
    /// without a step, so can-io's cycle 0 reads the initial state, as the direct plant's
    /// cycle 0 does, and cycle k's commands make step k. Returns true (once) when `step_due`
    /// was that set: the commands are used up, the caller sends the sensor frames of the
    /// initial state instead of stepping.
    pub fn release_if_first(&mut self, now_ns: u64) -> bool {
        if self.released {
            return false;
        }
        self.released = true;
        for d in &mut self.drives {
            d.consume();
        }
        self.last_step_ns = now_ns;
        true
    }

    /// The joint torques (knee, ankle; N·m) the drives apply at `now_ns`. Marks the
    /// commands used and the step done: call once per plant step.
    pub fn take_step(&mut self, now_ns: u64) -> [f64; N_JOINTS] {
        let mut fresh = false;
        let mut out = [0.0; N_JOINTS];
        for j in 0..N_JOINTS {
            fresh |= self.drives[j].has_fresh_command();
            out[j] = match &mut self.drives[j] {
                EmulatedDrive::Mit(d) => {
                    d.consume();
                    d.joint_torque(now_ns, &self.reading[j])
                }
                EmulatedDrive::Cia402(d) => {
                    d.tick(now_ns);
                    d.consume();
                    d.joint_torque(now_ns)
                }
            };
        }
        if fresh {
            self.counters.commanded_steps += 1;
        } else {
            self.counters.timeout_steps += 1;
        }
        self.last_step_ns = now_ns;
        out
    }

    /// Encodes the plant's reading into the sensor frames (sent right after a step).
    pub fn sensor_frames(&mut self, raw: &SensorsRaw, send: impl FnMut(&CanFrame)) {
        if let Some(s) = &self.sensors {
            self.counters.withheld_messages += u64::from(s.encode(raw, send));
        }
    }

    /// The next reply due at or before `now_ns`, if any (call until `None`). A drive whose
    /// command still waits for its step replies after that step: its reply carries the
    /// state the command led to, as the module header says.
    pub fn due_reply(&mut self, now_ns: u64) -> Option<CanFrame> {
        for j in 0..N_JOINTS {
            // Held while the drive's command waits for its step (see the module header).
            let held = self.drives[j].has_fresh_command();
            match &mut self.drives[j] {
                EmulatedDrive::Mit(d) => {
                    if self.reply_due[j].is_some_and(|t| t <= now_ns) && !held {
                        self.reply_due[j] = None;
                        if let Some(f) = d.reply(&self.reading[j], self.reply_id) {
                            return Some(f);
                        }
                    }
                }
                EmulatedDrive::Cia402(d) => {
                    if self.silent[j] {
                        continue;
                    }
                    d.tick(now_ns);
                    if held {
                        continue;
                    }
                    if let Some(f) = d.pop_due(now_ns, &self.reading[j]) {
                        return Some(f);
                    }
                }
            }
        }
        None
    }

    /// When something is next due (a reply, a CiA 402 drive's heartbeat or watchdog, or
    /// the step time-out), or `None` when only a frame can wake the emulator.
    pub fn next_due(&self) -> Option<u64> {
        let step = (self.started && self.counters.commanded_steps > 0)
            .then(|| self.last_step_ns.saturating_add(self.cfg.step_timeout_ns));
        // A reply held for its step is not due before a frame (the step's other command)
        // or the time-out: waking for it would spin.
        let replies = self
            .reply_due
            .iter()
            .zip(&self.drives)
            .filter(|(_, d)| !d.has_fresh_command())
            .filter_map(|(t, _)| *t);
        let cia = self
            .drives
            .iter()
            .zip(self.silent)
            .filter(|(d, s)| !s && !d.has_fresh_command())
            .filter_map(|(d, _)| d.as_cia402().and_then(Cia402DriveEmu::next_due));
        replies.chain(cia).chain(step).min()
    }
}
