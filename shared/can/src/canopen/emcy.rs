//! Emergency (EMCY) messages: id 0x080 + n, 8 bytes — error code (u16, little endian),
//! error register (0x1001), five manufacturer-specific bytes.

use super::{NodeId, cob};
use crate::{CanFrame, CodecError};

/// One decoded emergency message.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Emcy {
    /// The node that sent it.
    pub node: NodeId,
    /// The CiA 301 / CiA 402 error code (0x0000: error reset or no error).
    pub error_code: u16,
    /// The error register (object 0x1001) at the time of the message.
    pub error_register: u8,
    /// Manufacturer-specific error field.
    pub manufacturer: [u8; 5],
}

/// The class of an error code (its upper byte), per CiA 301.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EmcyClass {
    /// 0x00xx: error reset or no error.
    NoError,
    /// 0x10xx: generic error.
    Generic,
    /// 0x2xxx: current.
    Current,
    /// 0x3xxx: voltage.
    Voltage,
    /// 0x4xxx: temperature.
    Temperature,
    /// 0x50xx: device hardware.
    DeviceHardware,
    /// 0x6xxx: device software.
    DeviceSoftware,
    /// 0x70xx: additional modules.
    AdditionalModules,
    /// 0x80xx: monitoring (communication, protocol).
    Monitoring,
    /// 0x90xx: external error.
    External,
    /// 0xF0xx: additional functions.
    AdditionalFunctions,
    /// 0xFFxx: device specific.
    DeviceSpecific,
    /// Any other code.
    Other,
}

impl EmcyClass {
    /// The class in words.
    pub fn text(self) -> &'static str {
        match self {
            Self::NoError => "error reset or no error",
            Self::Generic => "generic error",
            Self::Current => "current",
            Self::Voltage => "voltage",
            Self::Temperature => "temperature",
            Self::DeviceHardware => "device hardware",
            Self::DeviceSoftware => "device software",
            Self::AdditionalModules => "additional modules",
            Self::Monitoring => "monitoring",
            Self::External => "external error",
            Self::AdditionalFunctions => "additional functions",
            Self::DeviceSpecific => "device specific",
            Self::Other => "unclassified",
        }
    }
}

impl Emcy {
    /// Decodes an EMCY frame (id 0x081–0x0FF, 8 bytes).
    pub fn decode(frame: &CanFrame) -> Result<Self, CodecError> {
        let b = frame.standard_array::<8>()?;
        let id = frame.id();
        if !(0x081..=0x0FF).contains(&id) {
            return Err(CodecError::WrongId {
                expected: 0x080,
                got: id,
            });
        }
        Ok(Self {
            node: NodeId::new((id - 0x080) as u8)?,
            error_code: u16::from_le_bytes([b[0], b[1]]),
            error_register: b[2],
            manufacturer: [b[3], b[4], b[5], b[6], b[7]],
        })
    }

    /// Drive side: the frame of this message.
    pub fn encode(&self) -> CanFrame {
        let [lo, hi] = self.error_code.to_le_bytes();
        let m = self.manufacturer;
        CanFrame::standard_known(
            cob::emcy(self.node),
            &[lo, hi, self.error_register, m[0], m[1], m[2], m[3], m[4]],
        )
    }

    /// The class of the error code.
    pub fn class(&self) -> EmcyClass {
        match self.error_code >> 8 {
            0x00 => EmcyClass::NoError,
            0x10 => EmcyClass::Generic,
            0x20..=0x2F => EmcyClass::Current,
            0x30..=0x3F => EmcyClass::Voltage,
            0x40..=0x4F => EmcyClass::Temperature,
            0x50 => EmcyClass::DeviceHardware,
            0x60..=0x6F => EmcyClass::DeviceSoftware,
            0x70 => EmcyClass::AdditionalModules,
            0x80..=0x8F => EmcyClass::Monitoring,
            0x90 => EmcyClass::External,
            0xF0 => EmcyClass::AdditionalFunctions,
            0xFF => EmcyClass::DeviceSpecific,
            _ => EmcyClass::Other,
        }
    }
}
