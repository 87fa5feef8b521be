//! CiA 402 (drive profile for motion control): object indices, controlword commands,
//! statusword → state, the host's "next controlword" towards operation enabled, modes of
//! operation, torque scaling, and, for drive emulators, the drive side: its state machine
//! ([`drive`]) and its PDO set ([`drive_pdo`]).

pub mod drive;
pub mod drive_pdo;
mod state;
mod torque;

pub use state::{DriveState, decode_statusword, next_controlword};
pub use torque::{TorqueScale, TorqueScaleError};

/// Object indices of the profile.
pub mod object {
    /// Controlword (u16).
    pub const CONTROLWORD: u16 = 0x6040;
    /// Statusword (u16).
    pub const STATUSWORD: u16 = 0x6041;
    /// Modes of operation (i8).
    pub const MODES_OF_OPERATION: u16 = 0x6060;
    /// Modes of operation display (i8).
    pub const MODES_OF_OPERATION_DISPLAY: u16 = 0x6061;
    /// Position actual value (i32).
    pub const POSITION_ACTUAL: u16 = 0x6064;
    /// Velocity actual value (i32).
    pub const VELOCITY_ACTUAL: u16 = 0x606C;
    /// Target torque (i16, per mille of rated torque).
    pub const TARGET_TORQUE: u16 = 0x6071;
    /// Motor rated torque (u32, mN·m).
    pub const RATED_TORQUE: u16 = 0x6076;
    /// Torque actual value (i16, per mille of rated torque).
    pub const TORQUE_ACTUAL: u16 = 0x6077;
    /// Target position (i32).
    pub const TARGET_POSITION: u16 = 0x607A;
    /// Target velocity (i32).
    pub const TARGET_VELOCITY: u16 = 0x60FF;
    /// Error code (u16).
    pub const ERROR_CODE: u16 = 0x603F;
}

/// Controlword commands (bits 0–3 and 7 of 0x6040).
pub mod controlword {
    /// Shutdown: → ready to switch on.
    pub const SHUTDOWN: u16 = 0x06;
    /// Switch on (also "disable operation" from operation enabled): → switched on.
    pub const SWITCH_ON: u16 = 0x07;
    /// Enable operation: → operation enabled.
    pub const ENABLE_OPERATION: u16 = 0x0F;
    /// Quick stop: operation enabled → quick stop active.
    pub const QUICK_STOP: u16 = 0x02;
    /// Disable voltage: → switch on disabled.
    pub const DISABLE_VOLTAGE: u16 = 0x00;
    /// Fault reset, acting on the rising edge of bit 7 (send 0x00, then 0x80).
    pub const FAULT_RESET: u16 = 0x80;
    /// Bit 7, the fault-reset bit.
    pub const FAULT_RESET_BIT: u16 = 0x80;
}

/// Modes of operation (0x6060 / 0x6061).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ModeOfOperation {
    /// 1: profile position.
    ProfilePosition,
    /// 3: profile velocity.
    ProfileVelocity,
    /// 4: profile torque.
    ProfileTorque,
    /// 6: homing.
    Homing,
    /// 7: interpolated position.
    InterpolatedPosition,
    /// 8: cyclic synchronous position.
    CyclicSyncPosition,
    /// 9: cyclic synchronous velocity.
    CyclicSyncVelocity,
    /// 10: cyclic synchronous torque (CST), the mode of a torque-controlled joint.
    CyclicSyncTorque,
}

impl ModeOfOperation {
    /// The i8 value of the object.
    pub fn code(self) -> i8 {
        match self {
            Self::ProfilePosition => 1,
            Self::ProfileVelocity => 3,
            Self::ProfileTorque => 4,
            Self::Homing => 6,
            Self::InterpolatedPosition => 7,
            Self::CyclicSyncPosition => 8,
            Self::CyclicSyncVelocity => 9,
            Self::CyclicSyncTorque => 10,
        }
    }

    /// The mode of a value, or `None` (0 = no mode, negatives are manufacturer specific).
    pub fn from_code(c: i8) -> Option<Self> {
        match c {
            1 => Some(Self::ProfilePosition),
            3 => Some(Self::ProfileVelocity),
            4 => Some(Self::ProfileTorque),
            6 => Some(Self::Homing),
            7 => Some(Self::InterpolatedPosition),
            8 => Some(Self::CyclicSyncPosition),
            9 => Some(Self::CyclicSyncVelocity),
            10 => Some(Self::CyclicSyncTorque),
            _ => None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn modes_round_trip() {
        assert_eq!(ModeOfOperation::CyclicSyncTorque.code(), 10);
        for c in -128..=127i8 {
            if let Some(m) = ModeOfOperation::from_code(c) {
                assert_eq!(m.code(), c);
            }
        }
        assert_eq!(ModeOfOperation::from_code(0), None);
        assert_eq!(ModeOfOperation::from_code(2), None);
    }
}
