//! What every number of `[can]` may be, in one place: the config loader reports a breach at
//! the field's line in the file, and [`CanJoint::drive`] (the one builder of a drive from its
//! section) and [`CanConfig::check_limits`] refuse a section built in code by the same rules.
//! Field names are those of the file within their table; limits are in the file's units.
//! Some limits follow from other fields (the torque limit from the MIT model and the gear
//! ratio, the reply window from the loop period, the heartbeat time-out from the heartbeat):
//! those are functions here. The shape of the file — list lengths, choices, a range's
//! `min < max`, distinct node ids — is the loader's to check. The lists are `[knee, ankle]`,
//! each element held to the limit.

use core::fmt;

pub use stance_limits::{Limit, LimitError};
use stance_limits::{check, check_all};

use super::{CanConfig, CanJoint, CanSafeMode, DriveProtocol, DriveWatchdog, ReplyChecks};
use crate::joint::JOINT_NAMES;
use crate::mit::AkModel;

/// `reply_id`.
pub const REPLY_ID: Limit = Limit::closed(0.0, 2047.0, "(11-bit CAN id)");
/// `startup_timeout_ms`.
pub const STARTUP_TIMEOUT_MS: Limit = Limit::closed(1.0, 60_000.0, "ms");
/// `lost_after_cycles`.
pub const LOST_AFTER_CYCLES: Limit = Limit::closed(1.0, 1000.0, "cycles");
/// `safe_damping` (with `safe_mode = "damping"`).
pub const SAFE_DAMPING: Limit = Limit::at_least(0.0, "N·m·s/rad");
/// `log_queue`.
pub const LOG_QUEUE: Limit = Limit::closed(16.0, (1u32 << 20) as f64, "frames");
/// `[can.<joint>] node_id` of an MIT drive (its motor id).
pub const MIT_NODE_ID: Limit = Limit::closed(1.0, 255.0, "");
/// `[can.<joint>] node_id` of a CiA 402 drive.
pub const CANOPEN_NODE_ID: Limit = Limit::closed(1.0, 127.0, "");
/// `[can.watchdog] host_node_id`: can-io's own node id for its heartbeat.
pub const HOST_NODE_ID: Limit = Limit::closed(1.0, 127.0, "(a CANopen node id)");
/// `[can.<joint>] gear_ratio` (drive shaft : joint).
pub const GEAR_RATIO: Limit = Limit::positive("(the gear ratio, drive shaft : joint)");
/// `[can.<joint>] zero_offset`: within a turn either way.
pub const ZERO_OFFSET: Limit = Limit::closed(
    -core::f64::consts::TAU,
    core::f64::consts::TAU,
    "rad (|zero_offset| ≤ 2π)",
);
/// `[can.<joint>] torque_limit` of a CiA 402 drive (an MIT drive's is
/// [`mit_torque_limit`]).
pub const TORQUE_LIMIT: Limit = Limit::positive("N·m");
/// `[can.<joint>] max_temperature_c`.
pub const MAX_TEMPERATURE_C: Limit = Limit::closed(20.0, 150.0, "°C");
/// `[can.<joint>] counts_per_rev` (CiA 402).
pub const COUNTS_PER_REV: Limit = Limit::closed(
    1.0,
    (1u32 << 30) as f64,
    "increments per drive shaft revolution",
);
/// `[can.checks] max_velocity`.
pub const MAX_VELOCITY: Limit = Limit::positive("rad/s");
/// `[can.checks] max_acceleration`.
pub const MAX_ACCELERATION: Limit = Limit::positive("rad/s²");
/// `[can.checks] range_margin`, `position_tolerance`.
pub const ANGLE_TOLERANCE: Limit = Limit::at_least(0.0, "rad");
/// `[can.checks] velocity_tolerance`.
pub const VELOCITY_TOLERANCE: Limit = Limit::at_least(0.0, "rad/s");
/// `[can.checks] reject_limit` (can-io keeps that many recent rejections per drive).
pub const REJECT_LIMIT: Limit = Limit::closed(1.0, 64.0, "rejections");
/// `[can.checks] reject_window_cycles`.
pub const REJECT_WINDOW_CYCLES: Limit = Limit::closed(1.0, 100_000.0, "cycles");
/// `[can.watchdog] rpdo_timeout_ms`.
pub const RPDO_TIMEOUT_MS: Limit = Limit::closed(1.0, 1000.0, "ms");
/// `[can.watchdog] heartbeat_ms`.
pub const HEARTBEAT_MS: Limit = Limit::closed(1.0, 1000.0, "ms");

/// `reply_window_us`: replies are read until t_k + this, within the cycle of `loop_period_ns`.
pub fn reply_window_us(loop_period_ns: u64) -> Limit {
    let period_us = (loop_period_ns / 1000) as f64;
    Limit::closed(
        1.0,
        (period_us - 1.0).max(1.0),
        "µs (less than the loop period)",
    )
}

/// `[can.<joint>] torque_limit` of an MIT drive: what the model's torque range gives at the
/// joint through the gear ratio.
pub fn mit_torque_limit(model: AkModel, gear_ratio: f64) -> Limit {
    Limit::above(
        0.0,
        model.torque_span() * gear_ratio,
        "N·m (the model's torque range times the gear ratio)",
    )
}

/// `safe_torque_max` of one joint: at most what the joint's drive may send.
pub fn safe_torque_max(torque_limit: f64) -> Limit {
    Limit::closed(0.0, torque_limit, "N·m (at most the joint's torque_limit)")
}

/// `[can.watchdog] heartbeat_timeout_ms`: at least two of can-io's heartbeats.
pub fn heartbeat_timeout_ms(heartbeat_ms: u16) -> Limit {
    Limit::closed(
        2.0 * f64::from(heartbeat_ms),
        10_000.0,
        "ms (at least two of can-io's heartbeats, can.watchdog.heartbeat_ms)",
    )
}

/// The table of `[can]` a breach is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CanTable {
    /// `[can]` itself.
    Can,
    /// `[can.knee]` (0) or `[can.ankle]` (1).
    Joint(usize),
    /// `[can.checks]`.
    Checks,
    /// `[can.watchdog]`.
    Watchdog,
}

impl fmt::Display for CanTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Can => write!(f, "can"),
            Self::Joint(j) => write!(f, "can.{}", JOINT_NAMES.get(*j).unwrap_or(&"joint")),
            Self::Checks => write!(f, "can.checks"),
            Self::Watchdog => write!(f, "can.watchdog"),
        }
    }
}

/// A number of `[can]` outside its [`Limit`], with its table.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{table}.{error}")]
pub struct CanLimitError {
    /// Where.
    pub table: CanTable,
    /// What.
    pub error: LimitError,
}

impl CanJoint {
    /// Every number of the drive's section within its [`Limit`]. An MIT model the table does
    /// not know bounds nothing here: [`CanJoint::drive`] refuses it.
    pub fn check_limits(&self) -> Result<(), LimitError> {
        let (node_id, torque) = match self.protocol {
            DriveProtocol::Mit => {
                let model = self
                    .model
                    .as_deref()
                    .and_then(|m| AkModel::from_name(m).ok());
                let torque = model.map_or(TORQUE_LIMIT, |m| mit_torque_limit(m, self.gear_ratio));
                (MIT_NODE_ID, torque)
            }
            DriveProtocol::Cia402 => (CANOPEN_NODE_ID, TORQUE_LIMIT),
        };
        check("node_id", node_id, f64::from(self.node_id))?;
        check("gear_ratio", GEAR_RATIO, self.gear_ratio)?;
        check("zero_offset", ZERO_OFFSET, self.zero_offset)?;
        check("torque_limit", torque, self.torque_limit)?;
        let (lo, hi) = self.range;
        check("range", Limit::finite("rad"), lo)?;
        check(
            "range",
            Limit::above(lo, f64::INFINITY, "rad (min < max)"),
            hi,
        )?;
        check(
            "max_temperature_c",
            MAX_TEMPERATURE_C,
            self.max_temperature_c,
        )?;
        if let Some(c) = self.counts_per_rev {
            check("counts_per_rev", COUNTS_PER_REV, f64::from(c))?;
        }
        Ok(())
    }
}

impl ReplyChecks {
    /// Every bound a drive reply is held to within its [`Limit`].
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check_all("max_velocity", MAX_VELOCITY, &self.max_velocity)?;
        check_all("max_acceleration", MAX_ACCELERATION, &self.max_acceleration)?;
        check("range_margin", ANGLE_TOLERANCE, self.range_margin)?;
        check(
            "position_tolerance",
            ANGLE_TOLERANCE,
            self.position_tolerance,
        )?;
        check(
            "velocity_tolerance",
            VELOCITY_TOLERANCE,
            self.velocity_tolerance,
        )?;
        check("reject_limit", REJECT_LIMIT, f64::from(self.reject_limit))?;
        check(
            "reject_window_cycles",
            REJECT_WINDOW_CYCLES,
            f64::from(self.reject_window_cycles),
        )
    }
}

impl DriveWatchdog {
    /// The drives' own time-outs and can-io's heartbeat id within their [`Limit`]s.
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check(
            "rpdo_timeout_ms",
            RPDO_TIMEOUT_MS,
            f64::from(self.rpdo_timeout_ms),
        )?;
        check("heartbeat_ms", HEARTBEAT_MS, f64::from(self.heartbeat_ms))?;
        check(
            "heartbeat_timeout_ms",
            heartbeat_timeout_ms(self.heartbeat_ms),
            f64::from(self.heartbeat_timeout_ms),
        )?;
        check("host_node_id", HOST_NODE_ID, f64::from(self.host_node_id))
    }
}

impl CanConfig {
    /// Every number of `[can]` within its [`Limit`], table by table, for a cycle of
    /// `loop_period_ns`.
    pub fn check_limits(&self, loop_period_ns: u64) -> Result<(), CanLimitError> {
        let at = |table: CanTable| move |error: LimitError| CanLimitError { table, error };
        let top = at(CanTable::Can);
        check("reply_id", REPLY_ID, f64::from(self.reply_id)).map_err(top)?;
        check(
            "startup_timeout_ms",
            STARTUP_TIMEOUT_MS,
            self.startup_timeout_ms as f64,
        )
        .map_err(top)?;
        check(
            "reply_window_us",
            reply_window_us(loop_period_ns),
            self.reply_window_ns as f64 * 1e-3,
        )
        .map_err(top)?;
        check(
            "lost_after_cycles",
            LOST_AFTER_CYCLES,
            f64::from(self.lost_after_cycles),
        )
        .map_err(top)?;
        if let CanSafeMode::Damping(d) = self.safe_mode {
            check_all("safe_damping", SAFE_DAMPING, &d).map_err(top)?;
        }
        for (j, joint) in self.joints.iter().enumerate() {
            joint.check_limits().map_err(at(CanTable::Joint(j)))?;
            check(
                "safe_torque_max",
                safe_torque_max(joint.torque_limit),
                self.safe_torque_max[j],
            )
            .map_err(top)?;
        }
        if let Some(log) = &self.log {
            check("log_queue", LOG_QUEUE, log.queue as f64).map_err(top)?;
        }
        self.checks.check_limits().map_err(at(CanTable::Checks))?;
        self.watchdog.check_limits().map_err(at(CanTable::Watchdog))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_are_within_every_limit() {
        assert_eq!(ReplyChecks::default().check_limits(), Ok(()));
        assert_eq!(DriveWatchdog::default().check_limits(), Ok(()));
    }

    #[test]
    fn the_limits_that_follow_from_other_fields_follow_them() {
        assert_eq!(reply_window_us(1_000_000).hi, 999.0);
        assert_eq!(reply_window_us(500).hi, 1.0);
        assert_eq!(mit_torque_limit(AkModel::Ak80_9, 2.0).hi, 36.0);
        assert!(!mit_torque_limit(AkModel::Ak80_9, 2.0).allows(0.0));
        let mut w = DriveWatchdog {
            heartbeat_ms: 30,
            heartbeat_timeout_ms: 59,
            ..DriveWatchdog::default()
        };
        let e = w.check_limits().unwrap_err();
        assert_eq!(
            (e.field, e.value, e.limit.lo),
            ("heartbeat_timeout_ms", 59.0, 60.0)
        );
        w.heartbeat_timeout_ms = 60;
        assert_eq!(w.check_limits(), Ok(()));
    }

    #[test]
    fn a_reversed_or_broken_joint_range_is_refused() {
        let mut j = CanJoint {
            protocol: DriveProtocol::Cia402,
            node_id: 5,
            model: None,
            gear_ratio: 1.0,
            direction: 1.0,
            zero_offset: 0.0,
            torque_limit: 40.0,
            range: (-0.1, 2.0),
            max_temperature_c: 80.0,
            counts_per_rev: Some(4096),
        };
        assert_eq!(j.check_limits(), Ok(()));
        for range in [
            (2.0, -0.1),
            (1.0, 1.0),
            (f64::NAN, 1.0),
            (0.0, f64::INFINITY),
        ] {
            j.range = range;
            assert_eq!(j.check_limits().unwrap_err().field, "range", "{range:?}");
        }
    }
}
