//! Injected faults and their windows.

use super::SensorGroup;

/// Joints a fault can target (0 knee, 1 ankle — the wire's joint order).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum FaultJoint {
    /// Knee.
    Knee = 0,
    /// Ankle.
    Ankle = 1,
}

/// What a fault does.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultKind {
    /// The group's validity bits are cleared and its values zeroed.
    Dropout(SensorGroup),
    /// The group reads NaN (validity bits left as the sensor would: set).
    NanBurst(SensorGroup),
    /// The group reads zero with its validity bits set: a dropped frame decoded as zeros,
    /// which no range check can tell from a real zero (an unloaded insole reads 0 N).
    ZeroReading(SensorGroup),
    /// The joint's encoder holds its last value.
    StuckEncoder(FaultJoint),
    /// The load cell reads an offset of `fraction` × |its minimum so far| on every axis.
    LoadCellOffset {
        /// e.g. −0.1.
        fraction: f64,
    },
    /// An external torque (N·m) on the joint, on top of the motor's.
    TorqueDisturbance {
        /// Joint.
        joint: FaultJoint,
        /// Torque (N·m).
        torque: f64,
    },
    /// The joint's emulated drive is off the bus (`sim.devices = "can"` only): it neither
    /// receives nor replies; its watchdog decides what it applies.
    DriveSilent(FaultJoint),
    /// Stance starts off the trajectory (the study's recovery test, §7.4): from the first
    /// true toe-off inside the window to the next true heel strike, an external torque (N·m,
    /// positive flexes) pushes the knee, so that the leg lands with the knee off its
    /// reference and stance has to bring it back. Once per fault.
    SwingKneePush {
        /// N·m.
        torque: f64,
    },
}

/// One fault with its window.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultConfig {
    /// What.
    pub kind: FaultKind,
    /// Start (s of simulated time).
    pub start_s: f64,
    /// Duration (s).
    pub duration_s: f64,
}

/// Most faults in one run.
pub const MAX_FAULTS: usize = 32;
