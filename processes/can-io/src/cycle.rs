//! One cycle on hardware, MIT and CiA 402 drives: collect replies (MIT) or TPDOs (CiA 402)
//! and sensor frames until the reply deadline and build `sensors/raw`
//! ([`CanCycle::sense`]); then let the safety authority decide on the controller's command
//! and send every drive its frame — MIT command, or CiA 402 RPDO1 followed by one SYNC for
//! the cycle ([`CanCycle::act`]). A CiA 402 drive whose statusword leaves "operation
//! enabled" (fault, quick stop, disabled) or whose heartbeat leaves "operational" is a
//! drive fault for the safety authority and is held disabled (controlword "disable
//! voltage", zero torque) until can-io restarts: the cycle never resets a fault.
//! Allocation-free after construction; bus trouble is counted, never fatal.

use stance_can::CanFrame;
use stance_can::canopen::{
    CstTpdo1, CstTpdo2, Emcy, NmtState, decode_heartbeat, heartbeat_frame, sync_frame,
};
use stance_can::cia402::{DriveState, controlword, decode_statusword};
use stance_can::mit::{MitCommand, MitFault, MitReply};
use stance_msgs::{
    Actuation, ActuationSource, Command, Header, N_JOINTS, Role, SensorsRaw, sensor_valid,
};

pub use crate::cycle_state::{BusCounters, CycleSettings, DriveStatus};
use crate::drive::{Cia402Drive, Drive, MitDrive};
pub use crate::drive_report::drive_report;
use crate::plausibility::ReplyChecker;
use crate::safety::{Applied, JointFeedback, SafetyAuthority, SafetyInput, SafetyOutput};
use crate::sensors::SensorSet;
use stance_canbus::bus::{Bus, BusError};

/// SocketCAN error class bit of a bus-off error frame (`CAN_ERR_BUSOFF`, linux/can/error.h).
pub const CAN_ERR_BUSOFF: u32 = 0x40;

/// Joint names, by index, for reports.
pub use stance_can::joint::JOINT_NAMES;

/// What of a drive's feedback arrived this cycle (MIT: the reply is both parts).
const TPDO1_IN: u8 = 1;
const TPDO2_IN: u8 = 2;
const COMPLETE: u8 = TPDO1_IN | TPDO2_IN;

/// The cycle: bus, drives, sensors and the safety authority.
#[derive(Debug)]
pub struct CanCycle<B: Bus> {
    bus: B,
    drives: [Drive; N_JOINTS],
    settings: CycleSettings,
    sensors: Option<SensorSet>,
    authority: SafetyAuthority,
    counters: BusCounters,
    status: [DriveStatus; N_JOINTS],
    feedback: [JointFeedback; N_JOINTS],
    raw: SensorsRaw,
    bus_off: bool,
    /// Per drive: the last valid (position, velocity) reading (joint coordinates).
    last_reading: [Option<(f64, f64)>; N_JOINTS],
    /// The drives' replies are the last frames of a cycle (see [`CanCycle::set_replies_end_cycle`]).
    replies_end_cycle: bool,
    /// Replies are checked before they are believed.
    checker: ReplyChecker,
    /// The cycle being sensed.
    k: u64,
    /// What [`Self::act`] sent the drives, reported with the next `sensors/raw`.
    applied: Actuation,
    /// The cycle of the last command the authority took (whose torque a hold repeats).
    last_taken: u64,
    /// When the last [`Self::act_at`] sent its frames (s, on the caller's clock), `None`
    /// after [`Self::act`] (the nominal clock): the drives measure the replies read in the
    /// next cycle then.
    sent_s: Option<f64>,
}

impl<B: Bus> CanCycle<B> {
    /// A cycle over `bus` (the drives must already be up, see [`crate::drive::bring_up`]).
    pub fn new<D: Into<Drive>>(
        bus: B,
        drives: [D; N_JOINTS],
        settings: CycleSettings,
        sensors: Option<SensorSet>,
        authority: SafetyAuthority,
    ) -> Self {
        Self {
            bus,
            drives: drives.map(Into::into),
            settings,
            sensors,
            authority,
            counters: BusCounters::default(),
            status: [DriveStatus::default(); N_JOINTS],
            feedback: [JointFeedback::default(); N_JOINTS],
            raw: SensorsRaw::default(),
            bus_off: false,
            last_reading: [None; N_JOINTS],
            replies_end_cycle: false,
            checker: ReplyChecker::new(settings.plausibility),
            k: 0,
            applied: Actuation::own(ActuationSource::Safe, [0.0; N_JOINTS]),
            last_taken: 0,
            sent_s: None,
        }
    }

    /// When the drives measured the replies read in cycle `k` (s): the time the last
    /// command went out if the caller gave it, else cycle k on the nominal clock.
    fn reading_t(&self, k: u64) -> f64 {
        self.sent_s
            .unwrap_or(k as f64 * self.checker.config().period_s)
    }

    /// Declares the drives' replies the last frames of a cycle: once all are in, nothing
    /// more is waited for, even if a sensor message did not come (the device emulator sends
    /// its sensor frames before the replies and withholds a message whose reading is invalid,
    /// e.g. a delayed channel before its first sample). On hardware sensors keep their own
    /// rate, so the default (false) waits for every configured signal or the window.
    pub fn set_replies_end_cycle(&mut self, yes: bool) {
        self.replies_end_cycle = yes;
    }

    /// Collects frames until every drive replied and every configured sensor signal
    /// arrived (then only what is already queued), or until `reply_deadline_ns`, and returns `sensors/raw` of cycle `k`
    /// (stamped `t_k`). A reading that did not arrive is flagged invalid and left zero.
    /// Stopping once complete keeps the window off the cycle's latency: on time, the
    /// replies to the last commands are in before t_k.
    pub fn sense(&mut self, k: u64, t_k: u64, reply_deadline_ns: u64) -> &SensorsRaw {
        self.raw = SensorsRaw::default();
        self.raw.header = Header::new(k, t_k, Role::CanIo);
        self.raw.applied = self.applied;
        self.k = k;
        self.feedback = [JointFeedback::default(); N_JOINTS];
        self.bus_off = false;
        if let Some(s) = self.sensors.as_mut() {
            s.begin();
        }
        let mut got = [0u8; N_JOINTS];
        let mut deadline = reply_deadline_ns;
        loop {
            match self.bus.recv_until(deadline) {
                Ok(Some(f)) => {
                    self.counters.received += 1;
                    self.on_frame(&f, &mut got);
                    // Complete: take what is already queued (an error frame, a late
                    // sensor frame), wait no longer.
                    if got.iter().all(|g| *g == COMPLETE)
                        && (self.replies_end_cycle
                            || self.sensors.as_ref().is_none_or(SensorSet::complete))
                    {
                        deadline = 0;
                    }
                }
                Ok(None) => break,
                Err(BusError::BusOff) => {
                    self.bus_off = true;
                    break;
                }
                Err(_) => {
                    self.counters.receive_errors += 1;
                    break;
                }
            }
        }
        // CiA 402: position (TPDO1) and velocity (TPDO2) are checked together, once both
        // are in (MIT replies were checked as they came).
        for (j, g) in got.iter_mut().enumerate() {
            if *g == COMPLETE
                && matches!(self.drives.get(j), Some(Drive::Cia402(_)))
                && let (Some(q), Some(v)) = (self.feedback[j].position, self.feedback[j].velocity)
                && self
                    .checker
                    .check_at(j, k, self.reading_t(k), q, v)
                    .is_err()
            {
                self.disbelieve(j);
                *g = 0;
            }
        }
        let implausible = self.checker.end_cycle(k);
        for (j, g) in got.iter().enumerate() {
            let s = &mut self.status[j];
            let fb = &mut self.feedback[j];
            s.implausible = implausible[j];
            s.rejections = self.checker.counts(j);
            fb.implausible = implausible[j];
            fb.damping_velocity = self.checker.damping_velocity(j, k);
            if *g == COMPLETE {
                s.missing_in_row = 0;
                s.lost = false;
                if let (Some(q), Some(v)) = (fb.position, fb.velocity) {
                    self.last_reading[j] = Some((q, v));
                }
            } else {
                self.counters.missing_replies += 1;
                s.missing_in_row = s.missing_in_row.saturating_add(1);
                s.lost = s.missing_in_row >= self.settings.lost_after;
                // Safe-mode damping may use the last reading while the drive is late but
                // not yet lost (at most `lost_after` cycles old); sensors/raw still says
                // the reading is missing.
                fb.last_reading = if s.lost { None } else { self.last_reading[j] };
            }
            fb.lost = s.lost;
            // A CiA 402 drive held disabled stays a fault, readings or not.
            fb.fault |= s.latched_off;
        }
        if let Some(s) = &self.sensors {
            self.raw.valid |= s.valid_bits();
        }
        &self.raw
    }

    /// Takes back drive `j`'s reading of this cycle: not in `sensors/raw`, not feedback.
    fn disbelieve(&mut self, j: usize) {
        let bits = (sensor_valid::JOINT_POSITION
            | sensor_valid::JOINT_VELOCITY
            | sensor_valid::JOINT_TORQUE
            | sensor_valid::JOINT_TEMPERATURE)
            << j;
        self.raw.valid &= !bits;
        if let Some(jr) = self.raw.joints.get_mut(j) {
            *jr = Default::default();
        }
        if let Some(fb) = self.feedback.get_mut(j) {
            fb.position = None;
            fb.velocity = None;
        }
    }

    fn on_frame(&mut self, f: &CanFrame, got: &mut [u8; N_JOINTS]) {
        if f.is_error() {
            self.counters.error_frames += 1;
            if f.id() & CAN_ERR_BUSOFF != 0 {
                self.bus_off = true;
            }
            return;
        }
        if let Some(s) = self.sensors.as_mut()
            && s.knows(f)
        {
            if !s.on_frame(f, &mut self.raw) {
                self.counters.malformed += 1;
            }
            return;
        }
        if f.is_extended() {
            self.counters.unknown_ids += 1;
            return;
        }
        if f.id() == self.settings.reply_id
            && self.drives.iter().any(|d| matches!(d, Drive::Mit(_)))
        {
            self.on_mit_frame(f, got);
            return;
        }
        self.on_canopen_frame(f, got);
    }

    fn on_mit_frame(&mut self, f: &CanFrame, got: &mut [u8; N_JOINTS]) {
        let Some(&motor) = f.data().first() else {
            self.counters.malformed += 1;
            return;
        };
        let found = self.drives.iter().enumerate().find_map(|(j, d)| match d {
            Drive::Mit(m) if m.codec.motor_id() == motor => Some((j, *m)),
            _ => None,
        });
        let Some((j, m)) = found else {
            self.counters.unknown_ids += 1;
            return;
        };
        match m.codec.decode_reply(f) {
            Ok(r) => {
                let q = m.map.position(r.position);
                let v = m.map.velocity(r.velocity);
                // Not believed: neither its reading nor its fault bits are used (the
                // checker counts it; too many are a fault of their own).
                let t = self.reading_t(self.k);
                if self.checker.check_at(j, self.k, t, q, v).is_ok() {
                    self.on_reply(j, &m, &r);
                    if let Some(g) = got.get_mut(j) {
                        *g = COMPLETE;
                    }
                }
            }
            Err(_) => self.counters.malformed += 1,
        }
    }

    /// TPDO1 / TPDO2, EMCY, heartbeat or a late SDO response of a CiA 402 drive.
    fn on_canopen_frame(&mut self, f: &CanFrame, got: &mut [u8; N_JOINTS]) {
        let id = f.id();
        let node = (id & 0x7F) as u8;
        let found = self.drives.iter().enumerate().find_map(|(j, d)| match d {
            Drive::Cia402(c) if c.node.get() == node => Some((j, *c)),
            _ => None,
        });
        let (Some((j, c)), Some(g)) = (found, found.and_then(|(j, _)| got.get_mut(j))) else {
            self.counters.unknown_ids += 1;
            return;
        };
        // A second TPDO of the same kind in one cycle: a forged or replayed stream (or a
        // late one); the first stands, the second is counted.
        let part = match id & !0x7F {
            0x180 => TPDO1_IN,
            0x280 => TPDO2_IN,
            _ => 0,
        };
        if part != 0 && *g & part != 0 {
            self.checker.reject_duplicate(j, self.k);
            return;
        }
        match id & !0x7F {
            0x180 => match CstTpdo1::decode(f, c.node) {
                Ok(t) => {
                    self.on_tpdo1(j, &c, &t);
                    *g |= TPDO1_IN;
                }
                Err(_) => self.counters.malformed += 1,
            },
            0x280 => match CstTpdo2::decode(f, c.node) {
                Ok(t) => {
                    self.on_tpdo2(j, &c, &t);
                    *g |= TPDO2_IN;
                }
                Err(_) => self.counters.malformed += 1,
            },
            0x080 => match Emcy::decode(f) {
                Ok(e) => {
                    self.counters.emcy += 1;
                    if let Some(s) = self.status.get_mut(j) {
                        let n = s.emcy.map_or(0, |(_, n)| n);
                        s.emcy = Some((e, n.saturating_add(1)));
                    }
                }
                Err(_) => self.counters.malformed += 1,
            },
            0x700 => match decode_heartbeat(f) {
                Ok((_, state)) => {
                    self.counters.heartbeats += 1;
                    if let Some(s) = self.status.get_mut(j) {
                        s.nmt = Some(state);
                        if state != NmtState::Operational {
                            s.latched_off = true;
                        }
                    }
                }
                Err(_) => self.counters.malformed += 1,
            },
            // An SDO response after start-up (a late answer): nothing to do.
            0x580 => {}
            _ => self.counters.unknown_ids += 1,
        }
    }

    fn on_tpdo1(&mut self, j: usize, c: &Cia402Drive, t: &CstTpdo1) {
        let (Some(jr), Some(fb), Some(s)) = (
            self.raw.joints.get_mut(j),
            self.feedback.get_mut(j),
            self.status.get_mut(j),
        ) else {
            return;
        };
        jr.position = c.joint_position(t);
        self.raw.valid |= sensor_valid::JOINT_POSITION << j;
        fb.position = Some(jr.position);
        let state = decode_statusword(t.statusword).ok();
        s.statusword = Some((t.statusword, state));
        if state != Some(DriveState::OperationEnabled) {
            s.latched_off = true;
        }
        jr.fault_bits = if s.latched_off {
            u32::from(t.statusword)
        } else {
            0
        };
        fb.fault |= s.latched_off;
    }

    fn on_tpdo2(&mut self, j: usize, c: &Cia402Drive, t: &CstTpdo2) {
        let (Some(jr), Some(fb)) = (self.raw.joints.get_mut(j), self.feedback.get_mut(j)) else {
            return;
        };
        let (v, tau) = c.joint_velocity_torque(t);
        jr.velocity = v;
        fb.velocity = Some(v);
        self.raw.valid |= sensor_valid::JOINT_VELOCITY << j;
        if let Some(tau) = tau {
            jr.torque = tau;
            self.raw.valid |= sensor_valid::JOINT_TORQUE << j;
        }
    }

    fn on_reply(&mut self, j: usize, d: &MitDrive, r: &MitReply) {
        let m = &d.map;
        let (Some(jr), Some(fb), Some(s)) = (
            self.raw.joints.get_mut(j),
            self.feedback.get_mut(j),
            self.status.get_mut(j),
        ) else {
            return;
        };
        jr.position = m.position(r.position);
        jr.velocity = m.velocity(r.velocity);
        jr.torque = m.torque(r.torque);
        self.raw.valid |= (sensor_valid::JOINT_POSITION
            | sensor_valid::JOINT_VELOCITY
            | sensor_valid::JOINT_TORQUE)
            << j;
        fb.position = Some(jr.position);
        fb.velocity = Some(jr.velocity);
        if let Some(t) = r.temperature {
            jr.temperature = f64::from(t);
            self.raw.valid |= sensor_valid::JOINT_TEMPERATURE << j;
            fb.over_temperature = f64::from(t) >= d.max_temperature_c;
        }
        if let Some(fault) = r.fault {
            jr.fault_bits = u32::from(fault.code());
            match fault {
                MitFault::None => {}
                MitFault::OverTemperature => fb.over_temperature = true,
                _ => fb.fault = true,
            }
        }
        s.fault = r.fault;
        s.temperature = r.temperature;
    }

    /// [`Self::act`] at `sent_s` (s, a monotonic clock): the replies the next
    /// [`Self::sense`] reads are checked as measured then (the real-time loop, where a host
    /// stall between two cycles is time the joints moved in).
    pub fn act_at(&mut self, k: u64, command: Option<&Command>, sent_s: f64) -> SafetyOutput {
        let out = self.act(k, command);
        self.sent_s = Some(sent_s);
        out
    }

    /// Decides on cycle `k`'s command (if one arrived) with the feedback of the last
    /// [`Self::sense`], and sends every drive its torque frame. The replies are checked on
    /// the nominal clock (lockstep; see [`Self::act_at`]).
    pub fn act(&mut self, k: u64, command: Option<&Command>) -> SafetyOutput {
        self.sent_s = None;
        let out = self.authority.on_cycle(&SafetyInput {
            seq: k,
            command,
            joints: self.feedback,
            bus_off: self.bus_off,
        });
        if self.bus_off {
            self.counters.bus_off_cycles += 1;
        }
        if out.applied == Applied::Fresh {
            self.last_taken = k;
        }
        // What the joints get: a CiA 402 drive latched off is sent a disable, not the torque.
        let mut got = out.torque;
        for ((g, d), s) in got.iter_mut().zip(&self.drives).zip(&self.status) {
            if matches!(d, Drive::Cia402(_)) && s.latched_off {
                *g = 0.0;
            }
        }
        self.applied = match out.applied {
            Applied::Fresh => Actuation::of_command(ActuationSource::Command, k, got),
            Applied::Held => Actuation::of_command(ActuationSource::Held, self.last_taken, got),
            Applied::Safe => Actuation::own(ActuationSource::Safe, got),
        };
        let mut sync = false;
        for ((d, t), s) in self.drives.iter().zip(out.torque).zip(&self.status) {
            let frame = match d {
                Drive::Mit(m) => m
                    .codec
                    .encode_command(&MitCommand::torque(m.map.motor_torque(t)))
                    .map(|(f, _)| f)
                    .ok(),
                Drive::Cia402(c) => {
                    sync = true;
                    Some(if s.latched_off {
                        c.rpdo(controlword::DISABLE_VOLTAGE, 0.0)
                    } else {
                        c.rpdo(controlword::ENABLE_OPERATION, t)
                    })
                }
            };
            let sent = match frame {
                Some(f) => self.bus.send(&f),
                None => Err(BusError::Io(0)),
            };
            count_send(sent, &mut self.counters, &mut self.bus_off);
        }
        // One SYNC per cycle, after every RPDO: the drives take their targets and answer
        // with TPDO1 and TPDO2.
        if sync {
            let sent = self.bus.send(&sync_frame());
            count_send(sent, &mut self.counters, &mut self.bus_off);
        }
        // can-io's heartbeat, which the CiA 402 drives' consumer watches: it stops with can-io.
        if let Some(w) = self.settings.host_watch
            && w.heartbeat_due(k)
        {
            let hb = heartbeat_frame(w.host_node, NmtState::Operational);
            let sent = self.bus.send(&hb);
            count_send(sent, &mut self.counters, &mut self.bus_off);
        }
        out
    }

    /// The reply checks.
    pub fn checker(&self) -> &ReplyChecker {
        &self.checker
    }

    /// The safety authority.
    pub fn authority(&self) -> &SafetyAuthority {
        &self.authority
    }

    /// Bus counters (with the reply checker's and the sensors' counts).
    pub fn counters(&self) -> BusCounters {
        BusCounters {
            rejected_replies: self.checker.total(),
            sensor_out_of_range: self.sensors.as_ref().map_or(0, SensorSet::out_of_range),
            ..self.counters
        }
    }

    /// What the cycle knows of drive `j`.
    pub fn status(&self, j: usize) -> Option<DriveStatus> {
        self.status.get(j).copied()
    }

    /// What the cycle knows of every drive.
    pub fn statuses(&self) -> [DriveStatus; N_JOINTS] {
        self.status
    }

    /// The drives.
    pub fn drives(&self) -> &[Drive; N_JOINTS] {
        &self.drives
    }

    /// The bus (tests script it).
    pub fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// A report naming every drive in trouble (lost, faulted, hot), or `None`. Allocates:
    /// for logs at a transition, not for every cycle.
    pub fn drive_report(&self) -> Option<String> {
        drive_report(&self.drives, &self.settings, &self.status)
    }
}

fn count_send(sent: Result<(), BusError>, counters: &mut BusCounters, bus_off: &mut bool) {
    match sent {
        Ok(()) => {}
        Err(BusError::BusOff) => {
            counters.send_errors += 1;
            *bus_off = true;
        }
        Err(_) => counters.send_errors += 1,
    }
}
