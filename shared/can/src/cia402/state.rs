//! The drive state machine seen from the host: statusword → state, and the controlword
//! that moves a drive one step towards operation enabled.

use super::controlword as cw;
use crate::CodecError;

/// The states of the CiA 402 power state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DriveState {
    /// Initialising; the drive leaves it by itself.
    NotReadyToSwitchOn,
    /// High voltage may be on, power stage off; the state after power-up and fault reset.
    SwitchOnDisabled,
    /// Ready; waits for "switch on".
    ReadyToSwitchOn,
    /// Power stage on, no torque.
    SwitchedOn,
    /// Power stage on, following the target (torque applied).
    OperationEnabled,
    /// Stopping with the quick-stop function.
    QuickStopActive,
    /// A fault was detected; the drive reacts and then enters `Fault`.
    FaultReactionActive,
    /// Faulted, power stage off; leaves only by fault reset.
    Fault,
}

/// (mask, value, state) of `shared/PROTOCOLS.md`; the patterns are mutually exclusive.
const TABLE: [(u16, u16, DriveState); 8] = [
    (0x4F, 0x00, DriveState::NotReadyToSwitchOn),
    (0x4F, 0x40, DriveState::SwitchOnDisabled),
    (0x6F, 0x21, DriveState::ReadyToSwitchOn),
    (0x6F, 0x23, DriveState::SwitchedOn),
    (0x6F, 0x27, DriveState::OperationEnabled),
    (0x6F, 0x07, DriveState::QuickStopActive),
    (0x4F, 0x0F, DriveState::FaultReactionActive),
    (0x4F, 0x08, DriveState::Fault),
];

impl DriveState {
    /// The (mask, value) pair of this state's statusword pattern.
    pub fn pattern(self) -> (u16, u16) {
        TABLE
            .iter()
            .find(|(_, _, s)| *s == self)
            .map_or((0x4F, 0x08), |(m, v, _)| (*m, *v))
    }

    /// True when the drive applies the commanded torque.
    pub fn is_enabled(self) -> bool {
        self == Self::OperationEnabled
    }
}

/// Decodes the statusword 0x6041 into the drive state.
pub fn decode_statusword(sw: u16) -> Result<DriveState, CodecError> {
    TABLE
        .iter()
        .find(|(m, v, _)| sw & m == *v)
        .map(|(_, _, s)| *s)
        .ok_or(CodecError::UnknownStatusword(sw))
}

/// The controlword that moves a drive in `state` one step towards operation enabled,
/// given the controlword sent last (`previous`, needed for the fault-reset edge).
///
/// - switch on disabled → shutdown 0x06; ready to switch on → switch on 0x07;
///   switched on → enable operation 0x0F; operation enabled → 0x0F (hold).
/// - not ready to switch on, fault reaction active → 0x00 (wait; the drive moves by itself,
///   and bit 7 is kept low so that the reset edge can follow).
/// - quick stop active → disable voltage 0x00 (→ switch on disabled, then up again).
/// - fault → fault reset as a rising edge of bit 7: 0x80 if bit 7 was low in `previous`,
///   else 0x00 first. A fault that persists alternates 0x00 / 0x80; the caller decides
///   how often to retry.
pub fn next_controlword(state: DriveState, previous: u16) -> u16 {
    match state {
        DriveState::NotReadyToSwitchOn | DriveState::FaultReactionActive => cw::DISABLE_VOLTAGE,
        DriveState::SwitchOnDisabled => cw::SHUTDOWN,
        DriveState::ReadyToSwitchOn => cw::SWITCH_ON,
        DriveState::SwitchedOn | DriveState::OperationEnabled => cw::ENABLE_OPERATION,
        DriveState::QuickStopActive => cw::DISABLE_VOLTAGE,
        DriveState::Fault => {
            if previous & cw::FAULT_RESET_BIT == 0 {
                cw::FAULT_RESET
            } else {
                cw::DISABLE_VOLTAGE
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn patterns_are_exclusive() {
        // Every statusword decodes to at most one state.
        for sw in 0..=u16::MAX {
            let n = TABLE.iter().filter(|(m, v, _)| sw & m == *v).count();
            assert!(n <= 1, "statusword {sw:#06x} matches {n} states");
        }
    }
}
