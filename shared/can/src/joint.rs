//! Joint ↔ motor coordinates: gear ratio, direction and zero offset.
//!
//! q = direction · q_motor / gear + zero_offset, q̇ = direction · q̇_motor / gear,
//! τ = direction · gear · τ_motor (ideal transmission). Here "motor" is what the drive
//! reports and is commanded in (for an AK module: its output shaft, gearbox included).
//! One mapping for both directions: can-io reads joints from drives, the emulated drives of
//! `stance-plant` report drives from joints.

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

    /// The drive's position (rad) at a joint angle (rad): the inverse of
    /// [`Self::position`] (the emulated drives report this).
    pub fn motor_position(&self, joint: f64) -> f64 {
        self.direction * self.gear_ratio * (joint - self.zero_offset)
    }

    /// The drive's velocity (rad/s) at a joint velocity (rad/s): the inverse of
    /// [`Self::velocity`].
    pub fn motor_velocity(&self, joint: f64) -> f64 {
        self.direction * self.gear_ratio * joint
    }
}

/// The joints' names in the order of every two-joint array (`[can.knee]`, `[can.ankle]`).
pub const JOINT_NAMES: [&str; 2] = ["knee", "ankle"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_direction_inverts_the_other() {
        let maps = [
            JointMap::IDENTITY,
            JointMap {
                gear_ratio: 9.0,
                direction: -1.0,
                zero_offset: 0.35,
            },
            JointMap {
                gear_ratio: 0.5,
                direction: 1.0,
                zero_offset: -1.2,
            },
        ];
        for m in maps {
            for x in [-3.0, -0.4, 0.0, 0.7, 2.5] {
                assert!((m.position(m.motor_position(x)) - x).abs() < 1e-12);
                assert!((m.motor_position(m.position(x)) - x).abs() < 1e-12);
                assert!((m.velocity(m.motor_velocity(x)) - x).abs() < 1e-12);
                assert!((m.torque(m.motor_torque(x)) - x).abs() < 1e-12);
            }
        }
        // A 9:1 reversed drive: the joint at its zero offset plus 0.1 rad reads −0.9 rad.
        let m = maps[1];
        assert!((m.motor_position(0.45) + 0.9).abs() < 1e-12);
        // and 1 N·m at the joint is −1/9 N·m at the drive.
        assert!((m.motor_torque(1.0) + 1.0 / 9.0).abs() < 1e-12);
    }
}
