//! What every number of `[sim]` may be, in one place: the config loader reports a breach at
//! the field's line in the file, and [`crate::plant::Plant::new`] refuses a configuration
//! built in code (tests, benches) by the same rules. Field names are those of the file within
//! their table; limits are in the file's units (µs for the emulation's times, which the
//! validated types hold in ns).

use core::fmt;

pub use stance_limits::{Limit, LimitError};
use stance_limits::{check, check_all};

use super::{
    EmulationConfig, FaultConfig, FaultKind, HumanConfig, MAX_FAULTS, MAX_SENSOR_DELAY,
    SensorGroup, SensorNoise, SimConfig, TerrainKind, TerrainParams,
};

/// `substeps`.
pub const SUBSTEPS: Limit = Limit::closed(1.0, 1000.0, "sub-steps per cycle");
/// `stop_after_s`.
pub const STOP_AFTER_S: Limit = Limit::closed(0.001, 1.0e6, "s");
/// `[sim.emulation] reply_delay_us`: each of [min, max].
pub const REPLY_DELAY_US: Limit = Limit::closed(0.0, 100_000.0, "µs");
/// `[sim.emulation] step_timeout_us`.
pub const STEP_TIMEOUT_US: Limit = Limit::closed(100.0, 1_000_000.0, "µs");
/// `[sim.emulation] drive_watchdog_us`.
pub const DRIVE_WATCHDOG_US: Limit = Limit::closed(100.0, 10_000_000.0, "µs");
/// `[sim.terrains.<preset>] stiffness`.
pub const TERRAIN_STIFFNESS: Limit = Limit::closed(1.0e3, 1.0e10, "N/m^n");
/// `[sim.terrains.<preset>] exponent`.
pub const TERRAIN_EXPONENT: Limit = Limit::closed(1.0, 3.0, "");
/// `[sim.terrains.<preset>] dissipation`.
pub const TERRAIN_DISSIPATION: Limit = Limit::closed(0.0, 20.0, "s/m");
/// `[sim.terrains.<preset>] friction`.
pub const TERRAIN_FRICTION: Limit = Limit::closed(0.0, 3.0, "");
/// `[sim.terrains.<preset>] friction_velocity`.
pub const TERRAIN_FRICTION_VELOCITY: Limit = Limit::closed(1.0e-4, 1.0, "m/s");
/// `[sim.terrains.<preset>] recovery`.
pub const TERRAIN_RECOVERY: Limit = Limit::closed(0.05, 1.0, "(share of the sinkage)");
/// `[sim.human] speed_mps`.
pub const HUMAN_SPEED: Limit = Limit::closed(0.1, 3.0, "m/s");
/// `[sim.human] cadence_spm`.
pub const HUMAN_CADENCE: Limit = Limit::closed(40.0, 180.0, "steps/min");
/// `[sim.human] hip_height_m`.
pub const HUMAN_HIP_HEIGHT: Limit = Limit::closed(0.5, 1.2, "m");
/// `[sim.human] vertical_excursion_m`.
pub const HUMAN_VERTICAL_EXCURSION: Limit = Limit::closed(0.0, 0.15, "m");
/// `[sim.human] stiffness`: x, z (N/m), pitch (N·m/rad).
pub const HUMAN_STIFFNESS: Limit = Limit::closed(0.0, 1.0e6, "x, z, pitch");
/// `[sim.human] damping`: x, z (N·s/m), pitch (N·m·s/rad).
pub const HUMAN_DAMPING: Limit = Limit::closed(0.0, 1.0e5, "x, z, pitch");
/// `[sim.human] body_mass_kg`.
pub const HUMAN_BODY_MASS: Limit = Limit::closed(20.0, 200.0, "kg");
/// `[sim.human] weight_share`.
pub const HUMAN_WEIGHT_SHARE: Limit = Limit::closed(0.0, 1.5, "(of body weight)");
/// `[sim.sensors.<group>] noise`.
pub const SENSOR_NOISE: Limit =
    Limit::closed(0.0, 1.0e4, "(standard deviation, unit of the reading)");
/// `[sim.sensors.<group>] bias`.
pub const SENSOR_BIAS: Limit = Limit::closed(-1.0e4, 1.0e4, "(unit of the reading)");
/// `[sim.sensors.<group>] delay_cycles`.
pub const SENSOR_DELAY: Limit = Limit::closed(0.0, MAX_SENSOR_DELAY as f64, "cycles");
/// `[sim.sensors.encoder] resolution_bits`.
pub const ENCODER_BITS: Limit = Limit::closed(4.0, 32.0, "bits per revolution");
/// `[[sim.fault]] start_s`, `duration_s`.
pub const FAULT_TIME_S: Limit = Limit::closed(0.0, 1.0e6, "s");
/// `[[sim.fault]] value` of a `load-cell-offset`.
pub const LOAD_CELL_OFFSET: Limit = Limit::closed(-1.0, 1.0, "(fraction of the minimum)");
/// `[[sim.fault]] value` of a `torque-disturbance` or `swing-knee-push`.
pub const FAULT_TORQUE: Limit = Limit::closed(-500.0, 500.0, "N·m");
/// The number of `[[sim.fault]]` tables.
pub const FAULT_COUNT: Limit = Limit::closed(0.0, MAX_FAULTS as f64, "faults");

/// The table of `[sim]` a breach is in.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimTable {
    /// `[sim]` itself.
    Sim,
    /// `[sim.emulation]`.
    Emulation,
    /// `[sim.terrains.<preset>]`.
    Terrain(TerrainKind),
    /// `[sim.human]`.
    Human,
    /// `[sim.sensors.<group>]`.
    Sensor(SensorGroup),
    /// The `[[sim.fault]]` at this index (file order).
    Fault(usize),
}

impl fmt::Display for SimTable {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Sim => write!(f, "sim"),
            Self::Emulation => write!(f, "sim.emulation"),
            Self::Terrain(t) => write!(f, "sim.terrains.{}", t.name()),
            Self::Human => write!(f, "sim.human"),
            Self::Sensor(g) => write!(f, "sim.sensors.{}", g.name()),
            Self::Fault(i) => write!(f, "sim.fault[{i}]"),
        }
    }
}

/// A number of `[sim]` outside its [`Limit`], with its table.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{table}.{error}")]
pub struct SimLimitError {
    /// Where.
    pub table: SimTable,
    /// What.
    pub error: LimitError,
}

impl EmulationConfig {
    /// Every time of the emulated devices within its [`Limit`], and the shortest reply delay
    /// not above the longest.
    pub fn check_limits(&self) -> Result<(), LimitError> {
        let us = |ns: u64| ns as f64 * 1e-3;
        let (lo, hi) = (us(self.reply_delay_ns.0), us(self.reply_delay_ns.1));
        check_all("reply_delay_us", REPLY_DELAY_US, &[lo, hi])?;
        let longest = Limit::closed(lo, REPLY_DELAY_US.hi, "µs (≥ the shortest)");
        check("reply_delay_us", longest, hi)?;
        check("step_timeout_us", STEP_TIMEOUT_US, us(self.step_timeout_ns))?;
        check(
            "drive_watchdog_us",
            DRIVE_WATCHDOG_US,
            us(self.drive_watchdog_ns),
        )
    }
}

impl TerrainParams {
    /// Every contact parameter within its [`Limit`].
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check("stiffness", TERRAIN_STIFFNESS, self.stiffness)?;
        check("exponent", TERRAIN_EXPONENT, self.exponent)?;
        check("dissipation", TERRAIN_DISSIPATION, self.dissipation)?;
        check("friction", TERRAIN_FRICTION, self.friction)?;
        check(
            "friction_velocity",
            TERRAIN_FRICTION_VELOCITY,
            self.friction_velocity,
        )?;
        check("recovery", TERRAIN_RECOVERY, self.recovery)
    }
}

impl HumanConfig {
    /// Every number of the human within its [`Limit`] (the speed also with `mode = "walk"`,
    /// where it is not used).
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check("speed_mps", HUMAN_SPEED, self.speed_mps)?;
        check("cadence_spm", HUMAN_CADENCE, self.cadence_spm)?;
        check("hip_height_m", HUMAN_HIP_HEIGHT, self.hip_height_m)?;
        check(
            "vertical_excursion_m",
            HUMAN_VERTICAL_EXCURSION,
            self.vertical_excursion_m,
        )?;
        check_all("stiffness", HUMAN_STIFFNESS, &self.stiffness)?;
        check_all("damping", HUMAN_DAMPING, &self.damping)?;
        check("body_mass_kg", HUMAN_BODY_MASS, self.body_mass_kg)?;
        check("weight_share", HUMAN_WEIGHT_SHARE, self.weight_share)
    }
}

impl SensorNoise {
    /// Noise, bias and delay of one sensor group within their [`Limit`]s.
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check("noise", SENSOR_NOISE, self.noise)?;
        check("bias", SENSOR_BIAS, self.bias)?;
        check("delay_cycles", SENSOR_DELAY, f64::from(self.delay_cycles))
    }
}

/// The encoder's resolution within [`ENCODER_BITS`] (a field of `[sim.sensors.encoder]`).
pub fn check_encoder_bits(bits: u32) -> Result<(), LimitError> {
    check("resolution_bits", ENCODER_BITS, f64::from(bits))
}

impl FaultKind {
    /// What this kind's `value` may be; `None` for a kind without one.
    pub fn value_limit(&self) -> Option<Limit> {
        match self {
            Self::LoadCellOffset { .. } => Some(LOAD_CELL_OFFSET),
            Self::TorqueDisturbance { .. } | Self::SwingKneePush { .. } => Some(FAULT_TORQUE),
            _ => None,
        }
    }

    fn value(&self) -> Option<f64> {
        match *self {
            Self::LoadCellOffset { fraction } => Some(fraction),
            Self::TorqueDisturbance { torque, .. } | Self::SwingKneePush { torque } => Some(torque),
            _ => None,
        }
    }
}

impl FaultConfig {
    /// The fault's window and value within their [`Limit`]s.
    pub fn check_limits(&self) -> Result<(), LimitError> {
        check("start_s", FAULT_TIME_S, self.start_s)?;
        check("duration_s", FAULT_TIME_S, self.duration_s)?;
        match (self.kind.value(), self.kind.value_limit()) {
            (Some(v), Some(limit)) => check("value", limit, v),
            _ => Ok(()),
        }
    }
}

impl SimConfig {
    /// Every number of `[sim]` within its [`Limit`], table by table.
    pub fn check_limits(&self) -> Result<(), SimLimitError> {
        let at = |table: SimTable| move |error: LimitError| SimLimitError { table, error };
        check("substeps", SUBSTEPS, f64::from(self.substeps)).map_err(at(SimTable::Sim))?;
        if let Some(s) = self.stop_after_s {
            check("stop_after_s", STOP_AFTER_S, s).map_err(at(SimTable::Sim))?;
        }
        check("fault", FAULT_COUNT, self.faults.len() as f64).map_err(at(SimTable::Sim))?;
        self.emulation
            .check_limits()
            .map_err(at(SimTable::Emulation))?;
        for kind in TerrainKind::ALL {
            self.terrains[kind.index()]
                .check_limits()
                .map_err(at(SimTable::Terrain(kind)))?;
        }
        self.human.check_limits().map_err(at(SimTable::Human))?;
        for group in SensorGroup::ALL {
            self.sensors
                .group(group)
                .check_limits()
                .map_err(at(SimTable::Sensor(group)))?;
        }
        check_encoder_bits(self.sensors.encoder_bits)
            .map_err(at(SimTable::Sensor(SensorGroup::Encoder)))?;
        for (i, f) in self.faults.iter().enumerate() {
            f.check_limits().map_err(at(SimTable::Fault(i)))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_defaults_and_every_preset_are_within_every_limit() {
        assert_eq!(SimConfig::default().check_limits(), Ok(()));
        for kind in TerrainKind::ALL {
            assert_eq!(
                TerrainParams::preset(kind).check_limits(),
                Ok(()),
                "{kind:?}"
            );
        }
    }

    #[test]
    fn a_breach_names_its_table_field_and_value() {
        let mut c = SimConfig::default();
        c.terrains[TerrainKind::Sand.index()].recovery = 0.0;
        let e = c.check_limits().unwrap_err();
        assert_eq!(e.table, SimTable::Terrain(TerrainKind::Sand));
        assert_eq!((e.error.field, e.error.value), ("recovery", 0.0));
        assert_eq!(
            e.to_string(),
            "sim.terrains.sand.recovery = 0 is not allowed: 0.05..=1 (share of the sinkage)"
        );

        let mut c = SimConfig::default();
        c.human.damping[2] = f64::NAN;
        assert_eq!(c.check_limits().unwrap_err().table, SimTable::Human);

        let mut c = SimConfig::default();
        c.sensors.groups[SensorGroup::Gyro.index()].delay_cycles = MAX_SENSOR_DELAY + 1;
        let e = c.check_limits().unwrap_err();
        assert_eq!(e.table, SimTable::Sensor(SensorGroup::Gyro));
        assert_eq!(e.error.field, "delay_cycles");

        let mut c = SimConfig::default();
        c.sensors.encoder_bits = 3;
        assert_eq!(c.check_limits().unwrap_err().error.field, "resolution_bits");

        let c = SimConfig {
            faults: vec![
                FaultConfig {
                    kind: FaultKind::SwingKneePush { torque: 10.0 },
                    start_s: 1.0,
                    duration_s: 1.0,
                },
                FaultConfig {
                    kind: FaultKind::SwingKneePush { torque: 900.0 },
                    start_s: 1.0,
                    duration_s: 1.0,
                },
            ],
            ..SimConfig::default()
        };
        let e = c.check_limits().unwrap_err();
        assert_eq!((e.table, e.error.field), (SimTable::Fault(1), "value"));
    }

    #[test]
    fn the_longest_reply_delay_may_not_be_below_the_shortest() {
        let mut e = EmulationConfig {
            reply_delay_ns: (300_000, 300_000),
            ..EmulationConfig::default()
        };
        assert_eq!(e.check_limits(), Ok(()));
        e.reply_delay_ns = (300_000, 299_000);
        let err = e.check_limits().unwrap_err();
        assert_eq!((err.field, err.value), ("reply_delay_us", 299.0));
        e.reply_delay_ns = (0, 100_001_000);
        assert_eq!(e.check_limits().unwrap_err().value, 100_001.0);
    }

    #[test]
    fn only_the_kinds_with_a_value_have_a_value_limit() {
        let push = FaultKind::SwingKneePush { torque: 1.0 };
        assert_eq!(push.value_limit(), Some(FAULT_TORQUE));
        let offset = FaultKind::LoadCellOffset { fraction: 0.1 };
        assert_eq!(offset.value_limit(), Some(LOAD_CELL_OFFSET));
        assert_eq!(FaultKind::Dropout(SensorGroup::Gyro).value_limit(), None);
    }
}
