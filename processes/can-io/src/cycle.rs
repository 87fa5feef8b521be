//! One cycle on hardware, MIT drives: collect replies and sensor frames until the reply
//! deadline and build `sensors/raw` ([`CanCycle::sense`]); then let the safety authority
//! decide on the controller's command and send every drive its frame ([`CanCycle::act`]).
//! Allocation-free after construction; bus trouble is counted, never fatal.

use stance_can::CanFrame;
use stance_can::mit::{MitCodec, MitCommand, MitFault, MitReply};
use stance_msgs::{Command, Header, N_JOINTS, Role, SensorsRaw, sensor_valid};

use crate::bus::{Bus, BusError};
use crate::joint::JointMap;
use crate::safety::{JointFeedback, SafetyAuthority, SafetyInput, SafetyOutput};
use crate::sensors::SensorSet;

/// SocketCAN error class bit of a bus-off error frame (`CAN_ERR_BUSOFF`, linux/can/error.h).
pub const CAN_ERR_BUSOFF: u32 = 0x40;

/// Joint names, by index, for reports.
pub const JOINT_NAMES: [&str; N_JOINTS] = ["knee", "ankle"];

/// One MIT drive and its joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MitDrive {
    /// Codec: the motor's CAN id and scaling ranges.
    pub codec: MitCodec,
    /// Joint ↔ drive coordinates.
    pub map: JointMap,
    /// Temperature at or above which the drive counts as over-temperature (°C).
    pub max_temperature_c: f64,
}

/// Settings of the cycle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleSettings {
    /// The CAN id MIT drives reply on (the host's "master" id).
    pub reply_id: u32,
    /// Consecutive cycles without a valid reply after which a drive counts as lost.
    pub lost_after: u32,
}

/// Bus counters since start.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct BusCounters {
    /// Frames received.
    pub received: u64,
    /// CAN error frames received.
    pub error_frames: u64,
    /// Frames with an identifier no configured device uses.
    pub unknown_ids: u64,
    /// Frames of a known device that could not be decoded.
    pub malformed: u64,
    /// Sends that failed.
    pub send_errors: u64,
    /// Cycles spent bus-off.
    pub bus_off_cycles: u64,
    /// Valid drive replies missing (one per drive and cycle).
    pub missing_replies: u64,
}

/// What the cycle knows of one drive.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveStatus {
    /// Consecutive cycles without a valid reply.
    pub missing_in_row: u32,
    /// The drive counts as lost (missing for `lost_after` cycles).
    pub lost: bool,
    /// Last fault code reported.
    pub fault: Option<MitFault>,
    /// Last temperature reported (°C).
    pub temperature: Option<u8>,
}

/// The cycle: bus, drives, sensors and the safety authority.
#[derive(Debug)]
pub struct CanCycle<B: Bus> {
    bus: B,
    drives: [MitDrive; N_JOINTS],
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
}

impl<B: Bus> CanCycle<B> {
    /// A cycle over `bus` (the drives must already be in motor mode, see
    /// [`crate::startup`]).
    pub fn new(
        bus: B,
        drives: [MitDrive; N_JOINTS],
        settings: CycleSettings,
        sensors: Option<SensorSet>,
        authority: SafetyAuthority,
    ) -> Self {
        Self {
            bus,
            drives,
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
        }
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
        self.feedback = [JointFeedback::default(); N_JOINTS];
        self.bus_off = false;
        if let Some(s) = self.sensors.as_mut() {
            s.begin();
        }
        let mut got = [false; N_JOINTS];
        let mut deadline = reply_deadline_ns;
        loop {
            match self.bus.recv_until(deadline) {
                Ok(Some(f)) => {
                    self.counters.received += 1;
                    self.on_frame(&f, &mut got);
                    // Complete: take what is already queued (an error frame, a late
                    // sensor frame), wait no longer.
                    if got.iter().all(|g| *g)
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
                Err(_) => break,
            }
        }
        for (j, g) in got.iter().enumerate() {
            let s = &mut self.status[j];
            let fb = &mut self.feedback[j];
            if *g {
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
        }
        if let Some(s) = &self.sensors {
            self.raw.valid |= s.valid_bits();
        }
        &self.raw
    }

    fn on_frame(&mut self, f: &CanFrame, got: &mut [bool; N_JOINTS]) {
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
        if f.is_extended() || f.id() != self.settings.reply_id {
            self.counters.unknown_ids += 1;
            return;
        }
        let Some(&motor) = f.data().first() else {
            self.counters.malformed += 1;
            return;
        };
        let Some(j) = self.drives.iter().position(|d| d.codec.motor_id() == motor) else {
            self.counters.unknown_ids += 1;
            return;
        };
        match self.drives[j].codec.decode_reply(f) {
            Ok(r) => {
                self.on_reply(j, &r);
                got[j] = true;
            }
            Err(_) => self.counters.malformed += 1,
        }
    }

    fn on_reply(&mut self, j: usize, r: &MitReply) {
        let d = &self.drives[j];
        let m = &d.map;
        let jr = &mut self.raw.joints[j];
        jr.position = m.position(r.position);
        jr.velocity = m.velocity(r.velocity);
        jr.torque = m.torque(r.torque);
        self.raw.valid |= (sensor_valid::JOINT_POSITION
            | sensor_valid::JOINT_VELOCITY
            | sensor_valid::JOINT_TORQUE)
            << j;
        let fb = &mut self.feedback[j];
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
        let s = &mut self.status[j];
        s.fault = r.fault;
        s.temperature = r.temperature;
    }

    /// Decides on cycle `k`'s command (if one arrived) with the feedback of the last
    /// [`Self::sense`], and sends every drive its torque frame.
    pub fn act(&mut self, k: u64, command: Option<&Command>) -> SafetyOutput {
        let out = self.authority.on_cycle(&SafetyInput {
            seq: k,
            command,
            joints: self.feedback,
            bus_off: self.bus_off,
        });
        if self.bus_off {
            self.counters.bus_off_cycles += 1;
        }
        for (d, t) in self.drives.iter().zip(out.torque) {
            let frame = d
                .codec
                .encode_command(&MitCommand::torque(d.map.motor_torque(t)));
            let sent = match frame {
                Ok((f, _)) => self.bus.send(&f),
                Err(_) => Err(BusError::Io(0)),
            };
            match sent {
                Ok(()) => {}
                Err(BusError::BusOff) => {
                    self.counters.send_errors += 1;
                    self.bus_off = true;
                }
                Err(_) => self.counters.send_errors += 1,
            }
        }
        out
    }

    /// The safety authority.
    pub fn authority(&self) -> &SafetyAuthority {
        &self.authority
    }

    /// Bus counters.
    pub fn counters(&self) -> BusCounters {
        self.counters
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
    pub fn drives(&self) -> &[MitDrive; N_JOINTS] {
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

/// A report naming every drive in trouble (lost, faulted, hot) from the drives' status, or
/// `None`. Allocates: for logs, off the cycle thread.
pub fn drive_report(
    drives: &[MitDrive; N_JOINTS],
    settings: &CycleSettings,
    status: &[DriveStatus; N_JOINTS],
) -> Option<String> {
    let mut lines = Vec::new();
    for (j, (d, s)) in drives.iter().zip(status).enumerate() {
        let name = JOINT_NAMES.get(j).copied().unwrap_or("joint");
        let id = d.codec.motor_id();
        if s.lost {
            lines.push(format!(
                "{name} drive (MIT, CAN id {id:#04x}) stopped answering: no valid reply on id {:#05x} for {} cycles (expected one per cycle)",
                settings.reply_id, s.missing_in_row
            ));
        }
        if let Some(f) = s.fault.filter(|f| f.is_fault()) {
            lines.push(format!(
                "{name} drive (MIT, CAN id {id:#04x}) reports fault {}: {}",
                f.code(),
                f.meaning()
            ));
        }
        if let Some(t) = s.temperature
            && f64::from(t) >= d.max_temperature_c
        {
            lines.push(format!(
                "{name} drive (MIT, CAN id {id:#04x}) at {t} °C, limit {} °C",
                d.max_temperature_c
            ));
        }
    }
    (!lines.is_empty()).then(|| lines.join("; "))
}
