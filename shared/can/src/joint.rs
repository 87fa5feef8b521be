//! Joint ↔ motor coordinates: gear ratio, direction and zero offset.
//!
//! q = direction · q_motor / gear + zero_offset, q̇ = direction · q̇_motor / gear,
//! τ = direction · gear · τ_motor (ideal transmission). Here "motor" is what the drive
//! reports and is commanded in (for an AK module: its output shaft, gearbox included).

/// The mapping of one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointMap {
    /// Transmission ratio between the drive's shaft and the joint (> 0; 1 = direct).
    pub gear_ratio: f64,
    /// +1 or −1: the drive's positive sense is the joint's (or the opposite).
    pub direction: f64,
    /// Joint angle when the drive reads zero (rad).
    pub zero_offset: f64,
}

impl JointMap {
    /// The identity mapping.
    pub const IDENTITY: Self = Self {
        gear_ratio: 1.0,
        direction: 1.0,
        zero_offset: 0.0,
    };

    /// Joint angle (rad) from the drive's position (rad).
    pub fn position(&self, motor: f64) -> f64 {
        self.direction * motor / self.gear_ratio + self.zero_offset
    }

    /// Joint velocity (rad/s) from the drive's velocity (rad/s).
    pub fn velocity(&self, motor: f64) -> f64 {
        self.direction * motor / self.gear_ratio
    }

    /// Joint torque (N·m) from the drive's torque (N·m).
    pub fn torque(&self, motor: f64) -> f64 {
        self.direction * self.gear_ratio * motor
    }

    /// The drive's torque (N·m) for a joint torque (N·m).
    pub fn motor_torque(&self, joint: f64) -> f64 {
        self.direction * joint / self.gear_ratio
    }
}

/// The joints' names in the order of every two-joint array (`[can.knee]`, `[can.ankle]`).
pub const JOINT_NAMES: [&str; 2] = ["knee", "ankle"];
