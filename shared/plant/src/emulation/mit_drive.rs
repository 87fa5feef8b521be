//! One emulated CubeMars / T-Motor AK drive in MIT mode (PROTOCOLS.md), seen from the
//! drive's side of the bus: it answers "enter motor mode", "exit motor mode" and "set zero",
//! and turns a command frame into a motor torque τ_m = kp (p_des − p) + kd (v_des − v) + τ_ff
//! (clamped to the model's torque range), applied at the joint through the `[can]` mapping
//! q = direction · q_m / gear + zero_offset, τ = direction · gear · τ_m. Every frame
//! addressed to it earns one reply (position, velocity, torque of the model's ranges,
//! temperature, error code). A drive that receives no command keeps applying its last one
//! — as AK firmware does — until its watchdog expires, then applies zero torque.
//!
//! Pure and allocation-free: time comes in as an argument (ns).

use stance_can::CanFrame;
use stance_can::joint::JointMap;
use stance_can::mit::{MitCodec, MitCommand, MitFault, MitReply, MitRequest, SpecialCommand};

/// What a frame did to the drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FrameEffect {
    /// Not addressed to this drive.
    NotMine,
    /// Addressed to it but not a valid MIT request (wrong length, non-standard id).
    Malformed,
    /// A special frame (motor mode entered or left, zero set).
    Special(SpecialCommand),
    /// A command taken (in motor mode).
    Command,
    /// A command received outside motor mode: ignored.
    Ignored,
}

/// The joint reading a drive reports (joint side, SI).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct JointReading {
    /// Angle (rad).
    pub position: f64,
    /// Rate (rad/s).
    pub velocity: f64,
    /// Torque applied (N·m).
    pub torque: f64,
}

/// An emulated MIT drive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MitDriveEmu {
    codec: MitCodec,
    map: JointMap,
    watchdog_ns: u64,
    motor_mode: bool,
    /// Drive position (rad) subtracted from every reading since the last "set zero".
    zero_shift: f64,
    last: Option<(MitCommand, u64)>,
    fresh: bool,
    temperature_c: u8,
}

impl MitDriveEmu {
    /// A drive with `codec`'s id and ranges, the joint mapping and its watchdog (ns).
    pub fn new(codec: MitCodec, map: JointMap, watchdog_ns: u64) -> Self {
        Self {
            codec,
            map,
            watchdog_ns,
            motor_mode: false,
            zero_shift: 0.0,
            last: None,
            fresh: false,
            temperature_c: 30,
        }
    }

    /// The codec (id and ranges).
    pub fn codec(&self) -> &MitCodec {
        &self.codec
    }

    /// The mapping.
    pub fn mapping(&self) -> &JointMap {
        &self.map
    }

    /// Whether the drive is in motor mode.
    pub fn in_motor_mode(&self) -> bool {
        self.motor_mode
    }

    /// Whether a command arrived since [`Self::consume`].
    pub fn has_fresh_command(&self) -> bool {
        self.fresh
    }

    /// Marks the fresh command as used by a plant step.
    pub fn consume(&mut self) {
        self.fresh = false;
    }

    /// Handles a frame received at `now_ns`; `reading` is the joint now (for "set zero").
    pub fn on_frame(&mut self, f: &CanFrame, now_ns: u64, reading: &JointReading) -> FrameEffect {
        if f.is_error() || f.is_extended() || f.id() != u32::from(self.codec.motor_id()) {
            return FrameEffect::NotMine;
        }
        match self.codec.decode_request(f) {
            Err(_) => FrameEffect::Malformed,
            Ok(MitRequest::Special(s)) => {
                match s {
                    SpecialCommand::EnterMotorMode => self.motor_mode = true,
                    SpecialCommand::ExitMotorMode => {
                        self.motor_mode = false;
                        self.last = None;
                        self.fresh = false;
                    }
                    SpecialCommand::SetZero => {
                        self.zero_shift = self.map.motor_position(reading.position);
                    }
                }
                FrameEffect::Special(s)
            }
            Ok(MitRequest::Command(c)) if self.motor_mode => {
                self.last = Some((c, now_ns));
                self.fresh = true;
                FrameEffect::Command
            }
            Ok(MitRequest::Command(_)) => FrameEffect::Ignored,
        }
    }

    /// The drive's position reading (rad, drive side) of a joint angle.
    fn reported_position(&self, q: f64) -> f64 {
        self.map.motor_position(q) - self.zero_shift
    }

    /// The joint torque (N·m) the drive applies at `now_ns` with the joint at `reading`:
    /// zero outside motor mode, without a command, or once the watchdog expired.
    pub fn joint_torque(&self, now_ns: u64, reading: &JointReading) -> f64 {
        let Some((c, at)) = self.last else {
            return 0.0;
        };
        if !self.motor_mode || now_ns.saturating_sub(at) > self.watchdog_ns {
            return 0.0;
        }
        let p = self.reported_position(reading.position);
        let v = self.map.motor_velocity(reading.velocity);
        let t = c.kp * (c.position - p) + c.kd * (c.velocity - v) + c.torque;
        let r = self.codec.ranges().torque;
        let t = if t.is_finite() {
            t.clamp(r.min(), r.max())
        } else {
            0.0
        };
        self.map.torque(t)
    }

    /// The reply frame for the joint at `reading`, on the host's `reply_id`; `None` when a
    /// value is not finite (a broken encoder sends nothing).
    pub fn reply(&self, reading: &JointReading, reply_id: u32) -> Option<CanFrame> {
        let r = MitReply {
            motor_id: self.codec.motor_id(),
            position: self.reported_position(reading.position),
            velocity: self.map.motor_velocity(reading.velocity),
            torque: self.map.motor_torque(reading.torque),
            temperature: Some(self.temperature_c),
            fault: Some(MitFault::None),
        };
        self.codec.encode_reply(&r, reply_id).ok().map(|(f, _)| f)
    }
}
