//! Reply frames (motor → host): position, velocity, torque estimate, temperature, fault.

use super::scale;
use super::{FIELD_BITS, MitRanges, P_BITS};
use crate::CodecError;

/// The fault code of byte 7 of an AK reply.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MitFault {
    /// 0: no fault.
    None,
    /// 1: motor over-temperature.
    OverTemperature,
    /// 2: over-current.
    OverCurrent,
    /// 3: over-voltage.
    OverVoltage,
    /// 4: under-voltage.
    UnderVoltage,
    /// 5: encoder fault.
    Encoder,
    /// 6: phase-current unbalance (the hardware may be damaged).
    PhaseCurrentUnbalance,
    /// A code the AK manuals do not define; treat it as a fault.
    Unknown(u8),
}

impl MitFault {
    /// Decodes byte 7.
    pub fn from_code(code: u8) -> Self {
        match code {
            0 => Self::None,
            1 => Self::OverTemperature,
            2 => Self::OverCurrent,
            3 => Self::OverVoltage,
            4 => Self::UnderVoltage,
            5 => Self::Encoder,
            6 => Self::PhaseCurrentUnbalance,
            c => Self::Unknown(c),
        }
    }

    /// The byte-7 code.
    pub fn code(self) -> u8 {
        match self {
            Self::None => 0,
            Self::OverTemperature => 1,
            Self::OverCurrent => 2,
            Self::OverVoltage => 3,
            Self::UnderVoltage => 4,
            Self::Encoder => 5,
            Self::PhaseCurrentUnbalance => 6,
            Self::Unknown(c) => c,
        }
    }

    /// True for every code but 0.
    pub fn is_fault(self) -> bool {
        self != Self::None
    }

    /// What the code means, in words.
    pub fn meaning(self) -> &'static str {
        match self {
            Self::None => "no fault",
            Self::OverTemperature => "motor over-temperature",
            Self::OverCurrent => "over-current",
            Self::OverVoltage => "over-voltage",
            Self::UnderVoltage => "under-voltage",
            Self::Encoder => "encoder fault",
            Self::PhaseCurrentUnbalance => "phase-current unbalance (hardware may be damaged)",
            Self::Unknown(_) => "unknown fault code",
        }
    }
}

/// One decoded reply.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MitReply {
    /// The motor's id (byte 0).
    pub motor_id: u8,
    /// Position, rad.
    pub position: f64,
    /// Velocity, rad/s.
    pub velocity: f64,
    /// The drive's torque estimate (from its q-axis current), N·m.
    pub torque: f64,
    /// Temperature byte, °C as the drive reports it; `None` in a 6-byte reply.
    pub temperature: Option<u8>,
    /// Fault code; `None` in a 6-byte reply.
    pub fault: Option<MitFault>,
}

impl MitReply {
    /// Unpacks 6 or 8 reply bytes.
    pub(crate) fn unpack(d: &[u8], r: &MitRanges) -> Result<Self, CodecError> {
        let (b, extra) = match d {
            [b0, b1, b2, b3, b4, b5] => ([*b0, *b1, *b2, *b3, *b4, *b5], None),
            [b0, b1, b2, b3, b4, b5, b6, b7] => ([*b0, *b1, *b2, *b3, *b4, *b5], Some((*b6, *b7))),
            _ => {
                return Err(CodecError::WrongLength {
                    expected: 8,
                    got: d.len() as u8,
                });
            }
        };
        let p = u32::from(b[1]) << 8 | u32::from(b[2]);
        let v = u32::from(b[3]) << 4 | u32::from(b[4] >> 4);
        let i = u32::from(b[4] & 0x0F) << 8 | u32::from(b[5]);
        Ok(Self {
            motor_id: b[0],
            position: scale::decode(p, r.position, P_BITS),
            velocity: scale::decode(v, r.velocity, FIELD_BITS),
            torque: scale::decode(i, r.torque, FIELD_BITS),
            temperature: extra.map(|(t, _)| t),
            fault: extra.map(|(_, e)| MitFault::from_code(e)),
        })
    }
}
