//! `sensors/raw`: what the hardware (or the simulator standing in for it) read this cycle.

use crate::{Actuation, INSOLE_CELLS, N_JOINTS, ZeroCopySend, header::Header};
use serde::{Deserialize, Serialize};

/// Validity bits of [`SensorsRaw::valid`]. A reading whose bit is clear is missing, stale or
/// malformed: consumers must not use its numbers.
pub mod sensor_valid {
    /// Joint j position (bit `JOINT_POSITION << j`).
    pub const JOINT_POSITION: u32 = 1 << 0;
    /// Joint j velocity (bit `JOINT_VELOCITY << j`).
    pub const JOINT_VELOCITY: u32 = 1 << 2;
    /// Joint j torque / current (bit `JOINT_TORQUE << j`).
    pub const JOINT_TORQUE: u32 = 1 << 4;
    /// Joint j temperature (bit `JOINT_TEMPERATURE << j`).
    pub const JOINT_TEMPERATURE: u32 = 1 << 6;
    /// IMU orientation.
    pub const IMU_ORIENTATION: u32 = 1 << 8;
    /// IMU angular rate.
    pub const IMU_GYRO: u32 = 1 << 9;
    /// IMU linear acceleration.
    pub const IMU_ACCEL: u32 = 1 << 10;
    /// Socket load cell.
    pub const LOAD_CELL: u32 = 1 << 11;
    /// Insole cells and total.
    pub const INSOLE: u32 = 1 << 12;

    /// Every joint bit of joint `j` (position, velocity, torque, temperature).
    pub const fn joint_all(j: usize) -> u32 {
        (JOINT_POSITION | JOINT_VELOCITY | JOINT_TORQUE | JOINT_TEMPERATURE) << j
    }
}

/// One actuated joint as its drive reports it, in model joint coordinates (after gear ratio,
/// direction and zero offset).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::JointReading")]
pub struct JointReading {
    /// Joint angle (rad).
    pub position: f64,
    /// Joint angular velocity (rad/s).
    pub velocity: f64,
    /// Joint torque measured or derived from current (N·m).
    pub torque: f64,
    /// Drive temperature (°C).
    pub temperature: f64,
    /// Drive fault bits as reported by the drive (protocol specific; 0 = no fault).
    pub fault_bits: u32,
    /// Padding, zero.
    pub _reserved: u32,
}

/// Thigh IMU.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::ImuReading")]
pub struct ImuReading {
    /// Orientation quaternion (w, x, y, z) of the IMU frame in the world frame (unitless).
    pub orientation: [f64; 4],
    /// Angular rate in the IMU frame (rad/s).
    pub angular_rate: [f64; 3],
    /// Specific force (linear acceleration minus gravity) in the IMU frame (m/s²).
    pub linear_acceleration: [f64; 3],
}

/// Pressure insole under the prosthetic foot.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::InsoleReading")]
pub struct InsoleReading {
    /// Normal force per cell, heel (0) to toe (last) (N).
    pub cells: [f64; INSOLE_CELLS],
    /// Sum of the cells as the insole reports it (N).
    pub total: f64,
}

/// Raw readings of cycle k.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend, Serialize, Deserialize)]
#[type_name("stance::SensorsRaw")]
pub struct SensorsRaw {
    /// Common header; `seq` is the cycle number k, `origin_ns` the cycle time t_k.
    pub header: Header,
    /// Knee (0) and ankle (1).
    pub joints: [JointReading; N_JOINTS],
    /// Thigh IMU.
    pub imu: ImuReading,
    /// Socket load cell wrench in the socket frame: Fx, Fy, Fz (N), Mx, My, Mz (N·m). The
    /// sagittal plane uses Fx, Fz and My; all six axes are kept.
    pub load_cell: [f64; 6],
    /// Insole.
    pub insole: InsoleReading,
    /// Validity bits, see [`sensor_valid`].
    pub valid: u32,
    /// Padding, zero.
    pub _reserved: u32,
    /// What the cycle owner applied during [t_k−1, t_k) (absent from older recordings:
    /// unreported).
    #[serde(default)]
    pub applied: Actuation,
}
