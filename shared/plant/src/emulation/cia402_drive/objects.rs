//! The object dictionary of the emulated CiA 402 drive, as its SDO server and its RPDOs
//! read and write it: identity, error register, heartbeat, the host watch (0x1016, 0x6007),
//! the drive profile's objects of cyclic synchronous torque, and (through
//! `stance_can::cia402::drive_pdo`) the PDO parameters.

use stance_can::canopen::SdoAbortCode;
use stance_can::canopen::server::ObjectDictionary;
use stance_can::canopen::watchdog::{ABORT_CONNECTION, AbortConnection, CONSUMER_HEARTBEAT};
use stance_can::cia402::{DriveState, object};

use super::{CST, Cia402DriveEmu, DEVICE_TYPE};
use crate::emulation::mit_drive::JointReading;

/// The drive's dictionary as its SDO server sees it: at `now_ns` (a controlword written
/// through it may send an EMCY), with the joint's reading (for the actual values).
pub(super) struct SdoView<'a> {
    pub drive: &'a mut Cia402DriveEmu,
    pub now_ns: u64,
    pub reading: &'a JointReading,
}

impl ObjectDictionary for SdoView<'_> {
    fn read(&self, index: u16, sub: u8) -> Result<(u32, u8), SdoAbortCode> {
        self.drive.read_object(index, sub, self.reading)
    }

    fn write(&mut self, index: u16, sub: u8, data: [u8; 4], len: u8) -> Result<(), SdoAbortCode> {
        self.drive
            .write_object(index, sub, data, len, self.now_ns, false)
    }
}

impl Cia402DriveEmu {
    pub(super) fn counts(&self, rad: f64) -> Option<i32> {
        let c = (rad * f64::from(self.counts_per_rev) / core::f64::consts::TAU).round();
        c.is_finite()
            .then(|| c.clamp(f64::from(i32::MIN), f64::from(i32::MAX)) as i32)
    }

    pub(super) fn per_mille(&self, nm: f64) -> Option<i16> {
        let pm = (nm * 1.0e6 / f64::from(self.rated_mnm)).round();
        pm.is_finite()
            .then(|| pm.clamp(f64::from(i16::MIN), f64::from(i16::MAX)) as i16)
    }

    /// The value (zero-extended) and size in bytes of `index:sub`, or the abort code.
    pub(super) fn read_object(
        &self,
        index: u16,
        sub: u8,
        reading: &JointReading,
    ) -> Result<(u32, u8), SdoAbortCode> {
        use SdoAbortCode as A;
        if let Some(r) = self.pdos.read(index, sub) {
            return r;
        }
        let one = |v: u32, len: u8| {
            if sub == 0 {
                Ok((v, len))
            } else {
                Err(A::NoSubindex)
            }
        };
        let enabled = self.model.torque_enabled();
        match index {
            CONSUMER_HEARTBEAT => match sub {
                0 => Ok((1, 1)),
                1 => Ok((self.consumer_heartbeat, 4)),
                _ => Err(A::NoSubindex),
            },
            ABORT_CONNECTION => one(u32::from(self.abort_connection as u16), 2),
            0x1000 => one(DEVICE_TYPE, 4),
            0x1001 => one(u32::from(self.model.state() == DriveState::Fault), 1),
            0x1017 => one(u32::from(self.heartbeat_ms), 2),
            object::ERROR_CODE => one(u32::from(self.error_code), 2),
            object::CONTROLWORD => one(0, 2),
            object::STATUSWORD => one(u32::from(self.model.statusword()), 2),
            object::MODES_OF_OPERATION | object::MODES_OF_OPERATION_DISPLAY => {
                one(u32::from(self.model.mode_display() as u8), 1)
            }
            object::POSITION_ACTUAL => one(
                self.counts(self.map.motor_position(reading.position))
                    .ok_or(A::HardwareError)? as u32,
                4,
            ),
            object::VELOCITY_ACTUAL => one(
                self.counts(self.map.motor_velocity(reading.velocity))
                    .ok_or(A::HardwareError)? as u32,
                4,
            ),
            object::TARGET_TORQUE => one(u32::from(self.target_torque as u16), 2),
            object::RATED_TORQUE => one(self.rated_mnm, 4),
            object::TORQUE_ACTUAL => {
                let t = if enabled {
                    self.per_mille(self.map.motor_torque(reading.torque))
                        .ok_or(A::HardwareError)?
                } else {
                    0
                };
                one(u32::from(t as u16), 2)
            }
            _ => Err(A::NoObject),
        }
    }

    /// Writes `len` bytes to `index:sub` (from an SDO download, or from an RPDO when
    /// `pdo`, where the map already fixed the length).
    pub(super) fn write_object(
        &mut self,
        index: u16,
        sub: u8,
        data: [u8; 4],
        len: u8,
        now_ns: u64,
        pdo: bool,
    ) -> Result<(), SdoAbortCode> {
        use SdoAbortCode as A;
        let v = u32::from_le_bytes(data);
        if let Some(r) = self.pdos.write(index, sub, v, len) {
            return r;
        }
        if index == CONSUMER_HEARTBEAT && !pdo {
            return match sub {
                0 => Err(A::ReadOnly),
                1 if len > 4 => Err(A::LengthTooHigh),
                1 if len < 4 => Err(A::LengthTooLow),
                1 => {
                    self.consumer_heartbeat = v;
                    // Monitoring starts with the first heartbeat after the change.
                    self.last_host_heartbeat_ns = None;
                    Ok(())
                }
                _ => Err(A::NoSubindex),
            };
        }
        let (writable, size) = match index {
            ABORT_CONNECTION => (true, 2),
            0x1000 => (false, 4),
            0x1001 => (false, 1),
            0x1017 => (true, 2),
            object::CONTROLWORD => (true, 2),
            object::MODES_OF_OPERATION => (true, 1),
            object::TARGET_TORQUE => (true, 2),
            object::ERROR_CODE
            | object::STATUSWORD
            | object::MODES_OF_OPERATION_DISPLAY
            | object::TORQUE_ACTUAL => (false, 2),
            object::POSITION_ACTUAL | object::VELOCITY_ACTUAL | object::RATED_TORQUE => (false, 4),
            _ => return Err(A::NoObject),
        };
        if sub != 0 {
            return Err(A::NoSubindex);
        }
        if !writable {
            return Err(A::ReadOnly);
        }
        if !pdo {
            match len.cmp(&size) {
                core::cmp::Ordering::Greater => return Err(A::LengthTooHigh),
                core::cmp::Ordering::Less => return Err(A::LengthTooLow),
                core::cmp::Ordering::Equal => {}
            }
        }
        match index {
            0x1017 => {
                self.heartbeat_ms = v as u16;
                self.heartbeat_next = (self.heartbeat_ms > 0)
                    .then(|| now_ns.saturating_add(u64::from(self.heartbeat_ms) * 1_000_000));
            }
            ABORT_CONNECTION => {
                let code = v as u16 as i16;
                if AbortConnection::from_code(code).is_none() {
                    return Err(A::ValueRange);
                }
                self.abort_connection = code;
            }
            object::CONTROLWORD => self.set_controlword(v as u16, now_ns),
            object::MODES_OF_OPERATION => {
                if v as u8 as i8 != CST {
                    return Err(A::ValueRange);
                }
                self.model.set_mode(CST);
            }
            _ => self.target_torque = v as u16 as i16,
        }
        Ok(())
    }
}
