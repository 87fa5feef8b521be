//! `[sim]` as written (stage one of its validation, in `sim.rs`).

use std::collections::BTreeMap;

use serde::Deserialize;
use toml::Spanned;

/// `[sim]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSim {
    /// `realtime` or `lockstep`.
    pub clock: Option<Spanned<String>>,
    /// `direct` (the plant publishes `sensors/raw`) or `can` (it emulates the `[can]`
    /// devices behind the virtual bus).
    pub devices: Option<Spanned<String>>,
    /// `[sim.emulation]`: timing and watchdog of the emulated devices.
    pub emulation: Option<Spanned<RawEmulation>>,
    /// Seed of the sensor-noise generator.
    pub seed: Option<Spanned<i64>>,
    /// URDF of the leg, relative to the configuration file.
    pub model: Spanned<String>,
    /// Gait CSV (stride table), relative to the configuration file.
    pub gait: Spanned<String>,
    /// Selected terrain preset.
    pub terrain: Option<Spanned<String>>,
    /// Integration sub-steps per cycle.
    pub substeps: Option<Spanned<i64>>,
    /// Stop after this much simulated time (s).
    pub stop_after_s: Option<Spanned<f64>>,
    /// `[sim.terrains.<preset>]` parameter overrides.
    #[serde(default)]
    pub terrains: BTreeMap<String, Spanned<RawTerrain>>,
    /// `[sim.human]`.
    #[serde(default)]
    pub human: RawHuman,
    /// `[sim.sensors.<group>]`.
    #[serde(default)]
    pub sensors: BTreeMap<String, Spanned<RawSensor>>,
    /// `[[sim.fault]]`.
    #[serde(default)]
    pub fault: Vec<RawFault>,
}

/// `[sim.emulation]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawEmulation {
    /// [min, max] delay of a drive's reply after its command (µs).
    pub reply_delay_us: Option<Spanned<Vec<i64>>>,
    /// The plant steps without a full set of commands after this long (µs).
    pub step_timeout_us: Option<Spanned<i64>>,
    /// A drive without a command for this long applies zero torque (µs).
    pub drive_watchdog_us: Option<Spanned<i64>>,
}

/// `[sim.terrains.<preset>]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawTerrain {
    /// Hunt–Crossley stiffness k (N/mⁿ).
    pub stiffness: Option<Spanned<f64>>,
    /// Exponent n.
    pub exponent: Option<Spanned<f64>>,
    /// Hunt–Crossley dissipation α (s/m).
    pub dissipation: Option<Spanned<f64>>,
    /// Coulomb friction coefficient μ.
    pub friction: Option<Spanned<f64>>,
    /// Regularisation velocity of friction (m/s).
    pub friction_velocity: Option<Spanned<f64>>,
    /// Share of the sinkage given back on unloading, (0, 1].
    pub recovery: Option<Spanned<f64>>,
}

/// `[sim.human]`.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawHuman {
    /// `walk` or `stand`.
    pub mode: Option<Spanned<String>>,
    /// Walking speed (m/s).
    pub speed_mps: Option<Spanned<f64>>,
    /// Cadence (steps/min, two steps per stride).
    pub cadence_spm: Option<Spanned<f64>>,
    /// Mean hip height (m).
    pub hip_height_m: Option<Spanned<f64>>,
    /// Peak-to-peak vertical hip excursion (m).
    pub vertical_excursion_m: Option<Spanned<f64>>,
    /// Impedance stiffness on x (N/m), z (N/m), pitch (N·m/rad).
    pub stiffness: Option<Spanned<Vec<f64>>>,
    /// Impedance damping on x, z (N·s/m), pitch (N·m·s/rad).
    pub damping: Option<Spanned<Vec<f64>>>,
    /// Body mass (kg).
    pub body_mass_kg: Option<Spanned<f64>>,
    /// Share of body weight carried through prosthesis stance at the peak.
    pub weight_share: Option<Spanned<f64>>,
}

/// `[sim.sensors.<group>]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensor {
    /// Standard deviation of white noise (unit of the reading).
    pub noise: Option<Spanned<f64>>,
    /// Constant bias (unit of the reading).
    pub bias: Option<Spanned<f64>>,
    /// Delay (cycles).
    pub delay_cycles: Option<Spanned<i64>>,
    /// Encoder resolution (bits per revolution), encoder only.
    pub resolution_bits: Option<Spanned<i64>>,
}

/// One `[[sim.fault]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFault {
    /// `dropout`, `nan-burst`, `zero-reading`, `stuck-encoder`, `load-cell-offset`,
    /// `torque-disturbance`, `drive-silent`, `swing-knee-push`.
    pub kind: Spanned<String>,
    /// Start (s of simulated time).
    pub start_s: Spanned<f64>,
    /// Duration (s).
    pub duration_s: Spanned<f64>,
    /// Sensor group (dropout, nan-burst, zero-reading).
    pub sensor: Option<Spanned<String>>,
    /// `knee` or `ankle` (stuck-encoder, torque-disturbance).
    pub joint: Option<Spanned<String>>,
    /// Offset fraction (load-cell-offset) or torque (N·m, torque-disturbance,
    /// swing-knee-push).
    pub value: Option<Spanned<f64>>,
}

// ---------------------------------------------------------------- validation
