//! The CiA 402 power state machine as a drive runs it: what a drive does on a
//! controlword, on a fault and with time. Pure and allocation-free; drive emulators
//! (the simulator's CAN devices) and tests of the host side use it.
//!
//! Transition numbers follow the CiA 402 state diagram. Simplifications, stated so a test
//! can rely on them: the automatic transitions (0/1 power-up, 12 quick stop complete,
//! 14 fault reaction complete) take one [`DriveModel::tick`]; quick stop behaves like
//! quick-stop option codes 1–3 (it ends in switch on disabled, no transition 16);
//! "enable operation" from ready to switch on performs 3 and 4 at once, as common drives
//! do.

use super::DriveState;

/// Bit 4 of the statusword: voltage enabled.
const SW_VOLTAGE_ENABLED: u16 = 0x0010;
/// Bit 5 of the statusword: quick stop (active low: 1 = not quick-stopping).
const SW_QUICK_STOP: u16 = 0x0020;
/// Bit 7 of the statusword: warning.
const SW_WARNING: u16 = 0x0080;
/// Bit 9 of the statusword: remote (controlled over the network).
const SW_REMOTE: u16 = 0x0200;

/// A device-control command, decoded from bits 0–3 of the controlword.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command {
    /// `x x 0 x`: disable voltage.
    DisableVoltage,
    /// `x 0 1 x`: quick stop.
    QuickStop,
    /// `x 1 1 0`: shutdown.
    Shutdown,
    /// `0 1 1 1`: switch on, or disable operation from operation enabled.
    SwitchOn,
    /// `1 1 1 1`: switch on + enable operation.
    EnableOperation,
}

impl Command {
    /// Decodes bits 0 (switch on), 1 (enable voltage), 2 (quick stop, active low) and
    /// 3 (enable operation). Every controlword decodes to exactly one command.
    pub fn from_controlword(cw: u16) -> Self {
        if cw & 0x02 == 0 {
            Self::DisableVoltage
        } else if cw & 0x04 == 0 {
            Self::QuickStop
        } else if cw & 0x01 == 0 {
            Self::Shutdown
        } else if cw & 0x08 == 0 {
            Self::SwitchOn
        } else {
            Self::EnableOperation
        }
    }
}

/// One emulated drive's power state machine.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct DriveModel {
    state: DriveState,
    last_controlword: u16,
    fault_present: bool,
    warning: bool,
    mode: i8,
}

impl Default for DriveModel {
    fn default() -> Self {
        Self::new()
    }
}

impl DriveModel {
    /// A drive just powered: not ready to switch on, no fault, no mode.
    pub fn new() -> Self {
        Self {
            state: DriveState::NotReadyToSwitchOn,
            last_controlword: 0,
            fault_present: false,
            warning: false,
            mode: 0,
        }
    }

    /// The current state.
    pub fn state(&self) -> DriveState {
        self.state
    }

    /// True when the drive applies the target torque (operation enabled).
    pub fn torque_enabled(&self) -> bool {
        self.state.is_enabled()
    }

    /// True while the fault's cause is present (a reset cannot clear it).
    pub fn fault_present(&self) -> bool {
        self.fault_present
    }

    /// The statusword 0x6041: the state's pattern plus voltage-enabled (bit 4),
    /// quick stop (bit 5, low only in quick stop active), warning (bit 7) and remote (bit 9).
    pub fn statusword(&self) -> u16 {
        let (_, value) = self.state.pattern();
        let voltage = matches!(
            self.state,
            DriveState::ReadyToSwitchOn
                | DriveState::SwitchedOn
                | DriveState::OperationEnabled
                | DriveState::QuickStopActive
                | DriveState::FaultReactionActive
        );
        let mut sw = value | SW_REMOTE;
        if voltage {
            sw |= SW_VOLTAGE_ENABLED;
        }
        if self.state != DriveState::QuickStopActive {
            sw |= SW_QUICK_STOP;
        }
        if self.warning {
            sw |= SW_WARNING;
        }
        sw
    }

    /// Applies a controlword (object 0x6040, usually from RPDO1) and returns the new state.
    pub fn on_controlword(&mut self, cw: u16) -> DriveState {
        use Command as C;
        use DriveState as S;
        let rising_reset = cw & 0x80 != 0 && self.last_controlword & 0x80 == 0;
        self.last_controlword = cw;
        let cmd = Command::from_controlword(cw);
        self.state = match (self.state, cmd) {
            // 15: fault reset on the rising edge of bit 7, once the cause is gone.
            (S::Fault, _) if rising_reset && !self.fault_present => S::SwitchOnDisabled,
            (S::Fault, _) => S::Fault,
            // The drive leaves these by itself (see `tick`).
            (S::NotReadyToSwitchOn | S::FaultReactionActive, _) => self.state,
            // 2
            (S::SwitchOnDisabled, C::Shutdown) => S::ReadyToSwitchOn,
            (S::SwitchOnDisabled, _) => S::SwitchOnDisabled,
            // 3, 3+4, 7
            (S::ReadyToSwitchOn, C::SwitchOn) => S::SwitchedOn,
            (S::ReadyToSwitchOn, C::EnableOperation) => S::OperationEnabled,
            (S::ReadyToSwitchOn, C::DisableVoltage | C::QuickStop) => S::SwitchOnDisabled,
            (S::ReadyToSwitchOn, C::Shutdown) => S::ReadyToSwitchOn,
            // 4, 6, 10
            (S::SwitchedOn, C::EnableOperation) => S::OperationEnabled,
            (S::SwitchedOn, C::Shutdown) => S::ReadyToSwitchOn,
            (S::SwitchedOn, C::DisableVoltage | C::QuickStop) => S::SwitchOnDisabled,
            (S::SwitchedOn, C::SwitchOn) => S::SwitchedOn,
            // 5, 8, 9, 11
            (S::OperationEnabled, C::SwitchOn) => S::SwitchedOn,
            (S::OperationEnabled, C::Shutdown) => S::ReadyToSwitchOn,
            (S::OperationEnabled, C::DisableVoltage) => S::SwitchOnDisabled,
            (S::OperationEnabled, C::QuickStop) => S::QuickStopActive,
            (S::OperationEnabled, C::EnableOperation) => S::OperationEnabled,
            // 12 (by command); otherwise the quick stop runs to completion in `tick`.
            (S::QuickStopActive, C::DisableVoltage) => S::SwitchOnDisabled,
            (S::QuickStopActive, _) => S::QuickStopActive,
        };
        self.state
    }

    /// Lets time pass: the automatic transitions 0/1 (initialisation done → switch on
    /// disabled), 12 (quick stop complete → switch on disabled) and 14 (fault reaction
    /// complete → fault). Returns the new state.
    pub fn tick(&mut self) -> DriveState {
        self.state = match self.state {
            DriveState::NotReadyToSwitchOn | DriveState::QuickStopActive => {
                DriveState::SwitchOnDisabled
            }
            DriveState::FaultReactionActive => DriveState::Fault,
            s => s,
        };
        self.state
    }

    /// A fault occurs (13): from any state but fault, the drive enters fault reaction
    /// active. The cause stays present until [`Self::clear_fault`].
    pub fn raise_fault(&mut self) {
        self.fault_present = true;
        if self.state != DriveState::Fault {
            self.state = DriveState::FaultReactionActive;
        }
    }

    /// The fault's cause has gone; a fault reset can now succeed.
    pub fn clear_fault(&mut self) {
        self.fault_present = false;
    }

    /// Sets or clears the warning bit.
    pub fn set_warning(&mut self, on: bool) {
        self.warning = on;
    }

    /// Modes of operation 0x6060 written by the host.
    pub fn set_mode(&mut self, mode: i8) {
        self.mode = mode;
    }

    /// Modes of operation display 0x6061.
    pub fn mode_display(&self) -> i8 {
        self.mode
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cia402::decode_statusword;

    #[test]
    fn statusword_decodes_to_own_state() {
        let mut d = DriveModel::new();
        let states = [
            DriveState::NotReadyToSwitchOn,
            DriveState::SwitchOnDisabled,
            DriveState::ReadyToSwitchOn,
            DriveState::SwitchedOn,
            DriveState::OperationEnabled,
            DriveState::QuickStopActive,
            DriveState::FaultReactionActive,
            DriveState::Fault,
        ];
        for s in states {
            for w in [false, true] {
                d.state = s;
                d.set_warning(w);
                assert_eq!(decode_statusword(d.statusword()), Ok(s));
            }
        }
    }

    #[test]
    fn command_table() {
        assert_eq!(Command::from_controlword(0x06), Command::Shutdown);
        assert_eq!(Command::from_controlword(0x07), Command::SwitchOn);
        assert_eq!(Command::from_controlword(0x0F), Command::EnableOperation);
        assert_eq!(Command::from_controlword(0x02), Command::QuickStop);
        assert_eq!(Command::from_controlword(0x0B), Command::QuickStop);
        assert_eq!(Command::from_controlword(0x00), Command::DisableVoltage);
        assert_eq!(Command::from_controlword(0x0D), Command::DisableVoltage);
        assert_eq!(Command::from_controlword(0x0E), Command::Shutdown);
    }
}
