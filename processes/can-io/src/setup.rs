//! From the validated `[can]` and `[loop]` sections to the cycle's parts: drives, safety
//! settings and the DBC sensor set. Set-up only; the caller reads the DBC file.

use stance_can::config::{DriveSpec, DriveSpecError};
use stance_can::dbc::DbcSetupError;
use stance_config::{CanConfig, CanSafeMode, LoopConfig, MissPolicy, ReplyChecks};
use stance_msgs::N_JOINTS;

use crate::cycle::CycleSettings;
use crate::drive::MitDrive;
use crate::drive::{Cia402Drive, Drive};
use crate::host_watch::HostWatch;
use crate::plausibility::{JointPlausibility, ReplyPlausibility};
use crate::safety::{JointLimits, SafeMode, SafetyConfig};
use crate::sensors::{SensorField, SensorMapping, SensorSet};

/// Why the configuration cannot make a cycle.
#[derive(Debug, thiserror::Error)]
pub enum SetupError {
    /// A `[can.<joint>]` that cannot make a drive (the config validation makes this
    /// unreachable from a file).
    #[error(transparent)]
    Drive(#[from] DriveSpecError),
    /// The DBC file and the signal mapping do not fit.
    #[error("can.sensors: {0}")]
    Dbc(#[from] DbcSetupError),
    /// A mapped field name the cycle does not know.
    #[error("can.sensors.signal.field: {0:?} is not a sensors/raw field")]
    Field(String),
    /// Sensors configured but no DBC text given.
    #[error("can.sensors: the DBC file was not read")]
    NoDbc,
}

/// The parts of a cycle.
#[derive(Debug, Clone)]
pub struct Parts {
    /// Knee and ankle drives.
    pub drives: [Drive; N_JOINTS],
    /// Cycle settings.
    pub settings: CycleSettings,
    /// Safety settings.
    pub safety: SafetyConfig,
    /// DBC sensors, if configured.
    pub sensors: Option<SensorSet>,
}

/// The reply checks of `[can.checks]` for joints with these allowed ranges (rad), a loop
/// period (ns) and `lost_after` (a reference older than that is dropped).
pub fn plausibility(
    checks: &ReplyChecks,
    ranges: [(f64, f64); N_JOINTS],
    period_ns: u64,
    lost_after: u32,
) -> ReplyPlausibility {
    ReplyPlausibility {
        joints: core::array::from_fn(|j| JointPlausibility {
            position_min: ranges[j].0 - checks.range_margin,
            position_max: ranges[j].1 + checks.range_margin,
            max_velocity: checks.max_velocity[j],
            max_acceleration: checks.max_acceleration[j],
        }),
        period_s: period_ns as f64 * 1e-9,
        position_tolerance: checks.position_tolerance,
        velocity_tolerance: checks.velocity_tolerance,
        reject_limit: checks.reject_limit,
        reject_window: checks.reject_window_cycles,
        reanchor_after: lost_after,
    }
}

/// Builds the parts; `dbc_text` is the content of `can.sensors.dbc` when configured.
pub fn build(
    can: &CanConfig,
    lp: &LoopConfig,
    dbc_text: Option<&str>,
) -> Result<Parts, SetupError> {
    let mut drives = Vec::with_capacity(N_JOINTS);
    let mut joints = [JointLimits {
        torque_limit: 0.0,
        position_min: 0.0,
        position_max: 0.0,
    }; N_JOINTS];
    for (j, (c, d)) in can.joints.iter().zip(can.drives()?).enumerate() {
        drives.push(match d.spec {
            DriveSpec::Mit(codec) => Drive::Mit(MitDrive {
                codec,
                map: d.map,
                max_temperature_c: c.max_temperature_c,
            }),
            DriveSpec::Cia402 {
                node,
                counts_per_rev,
            } => Drive::Cia402(Cia402Drive {
                node,
                map: d.map,
                counts_per_rev,
                torque: None,
            }),
        });
        joints[j] = JointLimits {
            torque_limit: c.torque_limit,
            position_min: c.range.0,
            position_max: c.range.1,
        };
    }
    let drives: [Drive; N_JOINTS] = [drives[0], drives[1]];
    let plausibility = plausibility(
        &can.checks,
        joints.map(|l| (l.position_min, l.position_max)),
        lp.period_ns,
        can.lost_after_cycles,
    );
    let sensors = match &can.sensors {
        None => None,
        Some(s) => {
            let text = dbc_text.ok_or(SetupError::NoDbc)?;
            let mapping = s
                .signals
                .iter()
                .map(|m| {
                    Ok(SensorMapping {
                        message: m.message.clone(),
                        signal: m.signal.clone(),
                        field: SensorField::from_name(&m.field)
                            .ok_or_else(|| SetupError::Field(m.field.clone()))?,
                        scale: m.scale,
                        range: m.range,
                    })
                })
                .collect::<Result<Vec<_>, SetupError>>()?;
            Some(SensorSet::new(text, &mapping)?)
        }
    };
    Ok(Parts {
        drives,
        settings: CycleSettings {
            reply_id: can.reply_id,
            lost_after: can.lost_after_cycles,
            plausibility,
            host_watch: drives
                .iter()
                .any(|d| matches!(d, Drive::Cia402(_)))
                .then(|| HostWatch::new(&can.watchdog, lp.period_ns))
                .flatten(),
        },
        safety: SafetyConfig {
            joints,
            safe_mode: match can.safe_mode {
                CanSafeMode::Damping(d) => SafeMode::Damping(d),
                CanSafeMode::ZeroTorque => SafeMode::ZeroTorque,
            },
            safe_torque_max: can.safe_torque_max,
            hold_cycles: match lp.miss_policy {
                MissPolicy::Hold => lp.hold_cycles,
                MissPolicy::Safe => 0,
            },
            rearm_cycles: lp.rearm_cycles,
        },
        sensors,
    })
}
