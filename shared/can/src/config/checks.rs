//! `[can.checks]`, validated: what a drive reply must satisfy to be believed.

use stance_msgs::N_JOINTS;

/// `[can.checks]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReplyChecks {
    /// Largest believable |q̇| per joint (rad/s, > 0).
    pub max_velocity: [f64; N_JOINTS],
    /// Largest believable |q̈| per joint (rad/s², > 0).
    pub max_acceleration: [f64; N_JOINTS],
    /// Angles are believed up to this far outside `can.<joint>.range` (rad, ≥ 0).
    pub range_margin: f64,
    /// Position noise per reading (rad, ≥ 0).
    pub position_tolerance: f64,
    /// Velocity noise per reading (rad/s, ≥ 0).
    pub velocity_tolerance: f64,
    /// Rejections within the window that put the leg in safe mode (1..=64).
    pub reject_limit: u32,
    /// The window (cycles, ≥ 1).
    pub reject_window_cycles: u32,
}

impl Default for ReplyChecks {
    fn default() -> Self {
        Self {
            max_velocity: [20.0; N_JOINTS],
            max_acceleration: [20_000.0; N_JOINTS],
            range_margin: 0.3,
            position_tolerance: 0.001,
            velocity_tolerance: 1.0,
            reject_limit: 5,
            reject_window_cycles: 100,
        }
    }
}
