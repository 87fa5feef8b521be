//! Command frames (host → motor), the special frames, and the codec bound to one motor.

use super::scale::{self, Range};
use super::{FIELD_BITS, MitRanges, MitReply, P_BITS};
use crate::{CanFrame, CodecError};

/// One MIT-mode command. The drive computes `τ = kp (p_des − p) + kd (v_des − v) + t_ff`;
/// with `kp = kd = 0` the frame is a pure torque command.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct MitCommand {
    /// Desired position, rad.
    pub position: f64,
    /// Desired velocity, rad/s.
    pub velocity: f64,
    /// Position gain, N·m/rad.
    pub kp: f64,
    /// Velocity gain, N·m·s/rad.
    pub kd: f64,
    /// Feed-forward torque, N·m.
    pub torque: f64,
}

impl MitCommand {
    /// A pure torque command (`kp = kd = 0`), N·m.
    pub fn torque(torque: f64) -> Self {
        Self {
            torque,
            ..Self::default()
        }
    }
}

/// Which fields an encoder had to change to make the frame: clamped to their range, or
/// (`avoided_special`) the position nudged down one count because the frame would
/// otherwise have read as a special frame (`FF … FF FC/FD/FE`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub struct Clamped {
    /// Position was outside its range.
    pub position: bool,
    /// Velocity was outside its range.
    pub velocity: bool,
    /// Position gain was outside its range (commands only).
    pub kp: bool,
    /// Velocity gain was outside its range (commands only).
    pub kd: bool,
    /// Torque was outside its range.
    pub torque: bool,
    /// The command was moved one position count off a special-frame bit pattern.
    pub avoided_special: bool,
}

impl Clamped {
    /// True if any field was changed.
    pub fn any(&self) -> bool {
        self.position || self.velocity || self.kp || self.kd || self.torque || self.avoided_special
    }
}

/// The special frames: data `FF FF FF FF FF FF FF xx`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SpecialCommand {
    /// `FC`: enter motor (MIT) mode.
    EnterMotorMode,
    /// `FD`: exit motor mode (the motor goes limp).
    ExitMotorMode,
    /// `FE`: take the current position as zero.
    SetZero,
}

impl SpecialCommand {
    /// The last data byte of the frame.
    pub fn code(self) -> u8 {
        match self {
            Self::EnterMotorMode => 0xFC,
            Self::ExitMotorMode => 0xFD,
            Self::SetZero => 0xFE,
        }
    }

    /// The eight data bytes.
    pub fn bytes(self) -> [u8; 8] {
        let mut b = [0xFF; 8];
        b[7] = self.code();
        b
    }

    fn from_bytes(b: &[u8; 8]) -> Option<Self> {
        if b[..7].iter().any(|&x| x != 0xFF) {
            return None;
        }
        match b[7] {
            0xFC => Some(Self::EnterMotorMode),
            0xFD => Some(Self::ExitMotorMode),
            0xFE => Some(Self::SetZero),
            _ => None,
        }
    }
}

/// What a motor receives: a command or a special frame (drive side, for emulators).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum MitRequest {
    /// An impedance / torque command.
    Command(MitCommand),
    /// A special frame.
    Special(SpecialCommand),
}

/// The MIT codec of one motor: its CAN id and its scaling ranges.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MitCodec {
    motor_id: u8,
    ranges: MitRanges,
}

fn finite(x: f64) -> Result<f64, CodecError> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(CodecError::NotFinite)
    }
}

fn enc(x: f64, r: Range, bits: u32, flag: &mut bool) -> Result<u32, CodecError> {
    let (u, c) = scale::encode(finite(x)?, r, bits);
    *flag = c;
    Ok(u)
}

impl MitCodec {
    /// A codec for the motor whose CAN id is `motor_id` (commands are sent to this
    /// 11-bit id; replies carry it in byte 0).
    pub fn new(motor_id: u8, ranges: MitRanges) -> Self {
        Self { motor_id, ranges }
    }

    /// The motor's CAN id.
    pub fn motor_id(&self) -> u8 {
        self.motor_id
    }

    /// The scaling ranges.
    pub fn ranges(&self) -> &MitRanges {
        &self.ranges
    }

    /// Packs a command. Values outside their range are clamped to it and reported in
    /// [`Clamped`]; a NaN or infinite value is an error (no frame is built).
    pub fn encode_command(&self, cmd: &MitCommand) -> Result<(CanFrame, Clamped), CodecError> {
        let r = &self.ranges;
        let mut c = Clamped::default();
        let mut p = enc(cmd.position, r.position, P_BITS, &mut c.position)?;
        let v = enc(cmd.velocity, r.velocity, FIELD_BITS, &mut c.velocity)?;
        let kp = enc(cmd.kp, r.kp, FIELD_BITS, &mut c.kp)?;
        let kd = enc(cmd.kd, r.kd, FIELD_BITS, &mut c.kd)?;
        let t = enc(cmd.torque, r.torque, FIELD_BITS, &mut c.torque)?;
        let mut b = pack_command(p, v, kp, kd, t);
        if SpecialCommand::from_bytes(&b).is_some() {
            // All fields saturated high: the drive would read a mode change. Move the
            // position one count (25/65535 rad) down so the frame stays a command.
            p -= 1;
            c.avoided_special = true;
            b = pack_command(p, v, kp, kd, t);
        }
        Ok((CanFrame::standard_known(u32::from(self.motor_id), &b), c))
    }

    /// A special frame for this motor.
    pub fn special(&self, which: SpecialCommand) -> CanFrame {
        // An 8-bit id always fits 11 bits and 8 bytes always fit a classic frame.
        CanFrame::standard_known(u32::from(self.motor_id), &which.bytes())
    }

    /// Unpacks a reply. Byte 0 must be this motor's id (the reply's CAN id is the
    /// host's "master" id, configurable on the drive, so it is not checked). Accepts the
    /// 8-byte AK reply and the 6-byte reply of older firmware without temperature and
    /// error code.
    pub fn decode_reply(&self, frame: &CanFrame) -> Result<MitReply, CodecError> {
        let d = frame.standard_data()?;
        let reply = MitReply::unpack(d, &self.ranges)?;
        if reply.motor_id != self.motor_id {
            return Err(CodecError::WrongId {
                expected: u32::from(self.motor_id),
                got: u32::from(reply.motor_id),
            });
        }
        Ok(reply)
    }

    /// Drive side: unpacks a frame sent to this motor (command or special frame).
    pub fn decode_request(&self, frame: &CanFrame) -> Result<MitRequest, CodecError> {
        let b: [u8; 8] = frame.standard_array()?;
        if frame.id() != u32::from(self.motor_id) {
            return Err(CodecError::WrongId {
                expected: u32::from(self.motor_id),
                got: frame.id(),
            });
        }
        if let Some(s) = SpecialCommand::from_bytes(&b) {
            return Ok(MitRequest::Special(s));
        }
        let p = u32::from(b[0]) << 8 | u32::from(b[1]);
        let v = u32::from(b[2]) << 4 | u32::from(b[3] >> 4);
        let kp = u32::from(b[3] & 0x0F) << 8 | u32::from(b[4]);
        let kd = u32::from(b[5]) << 4 | u32::from(b[6] >> 4);
        let t = u32::from(b[6] & 0x0F) << 8 | u32::from(b[7]);
        let r = &self.ranges;
        Ok(MitRequest::Command(MitCommand {
            position: scale::decode(p, r.position, P_BITS),
            velocity: scale::decode(v, r.velocity, FIELD_BITS),
            kp: scale::decode(kp, r.kp, FIELD_BITS),
            kd: scale::decode(kd, r.kd, FIELD_BITS),
            torque: scale::decode(t, r.torque, FIELD_BITS),
        }))
    }

    /// Drive side: packs this motor's 8-byte reply, sent on `reply_can_id` (the host's
    /// master id). Clamping is reported like for commands.
    pub fn encode_reply(
        &self,
        reply: &MitReply,
        reply_can_id: u32,
    ) -> Result<(CanFrame, Clamped), CodecError> {
        let r = &self.ranges;
        let mut c = Clamped::default();
        let p = enc(reply.position, r.position, P_BITS, &mut c.position)?;
        let v = enc(reply.velocity, r.velocity, FIELD_BITS, &mut c.velocity)?;
        let i = enc(reply.torque, r.torque, FIELD_BITS, &mut c.torque)?;
        let b = [
            self.motor_id,
            (p >> 8) as u8,
            p as u8,
            (v >> 4) as u8,
            ((v & 0x0F) << 4) as u8 | (i >> 8) as u8,
            i as u8,
            reply.temperature.unwrap_or(0),
            reply.fault.map_or(0, |f| f.code()),
        ];
        let f = CanFrame::new_standard(reply_can_id, &b)?;
        Ok((f, c))
    }
}

/// Packs counts (already within their bit widths) per the byte table.
fn pack_command(p: u32, v: u32, kp: u32, kd: u32, t: u32) -> [u8; 8] {
    [
        (p >> 8) as u8,
        p as u8,
        (v >> 4) as u8,
        ((v & 0x0F) << 4) as u8 | (kp >> 8) as u8,
        kp as u8,
        (kd >> 4) as u8,
        ((kd & 0x0F) << 4) as u8 | (t >> 8) as u8,
        t as u8,
    ]
}
