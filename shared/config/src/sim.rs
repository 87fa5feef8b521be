//! `[sim]`: the simulated plant — clock, seed, model and gait files, terrain presets, the
//! human, sensor imperfections and fault injection. Raw form (stage one) and validated form
//! (stage two) live together here; `run.rs` calls [`validate_sim`].

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::ConfigError;
use crate::ranges::{opt_real, real_in};
use crate::run::one_of;
use crate::source::Source;

// ---------------------------------------------------------------- raw (as written)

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
    /// `dropout`, `nan-burst`, `stuck-encoder`, `load-cell-offset`, `torque-disturbance`,
    /// `drive-silent`, `swing-knee-push`.
    pub kind: Spanned<String>,
    /// Start (s of simulated time).
    pub start_s: Spanned<f64>,
    /// Duration (s).
    pub duration_s: Spanned<f64>,
    /// Sensor group (dropout, nan-burst).
    pub sensor: Option<Spanned<String>>,
    /// `knee` or `ankle` (stuck-encoder, torque-disturbance).
    pub joint: Option<Spanned<String>>,
    /// Offset fraction (load-cell-offset) or torque (N·m, torque-disturbance,
    /// swing-knee-push).
    pub value: Option<Spanned<f64>>,
}

// ---------------------------------------------------------------- validated

/// How the simulated cycle is clocked (by the plant, or by can-io when the plant emulates
/// the CAN devices).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimClock {
    /// CLOCK_MONOTONIC, absolute-deadline periodic loop at the loop period.
    Realtime,
    /// Advance as soon as the command of the cycle arrives (or at once without controller).
    Lockstep,
}

impl SimClock {
    /// In lockstep there is no deadline, but a wait for an input still gives up after this
    /// long (ns), so a dead process cannot hang the chain.
    pub const LOCKSTEP_TIMEOUT_NS: u64 = 1_000_000_000;
}

/// How the plant meets the rest of the set.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SimDevices {
    /// The plant owns the cycle and publishes `sensors/raw`, takes `command`.
    Direct,
    /// The plant emulates the `[can]` drives and DBC sensors on the virtual bus; can-io owns
    /// the cycle.
    Can,
}

/// Timing and watchdog of the emulated CAN devices (`sim.devices = "can"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EmulationConfig {
    /// Shortest and longest delay of a drive's reply after its command (ns); each reply
    /// draws uniformly in between (seeded).
    pub reply_delay_ns: (u64, u64),
    /// Without a command from every answering drive, the plant steps this long (ns) after
    /// its last step with what the drives apply on their own.
    pub step_timeout_ns: u64,
    /// An MIT drive that received no command for this long (ns) applies zero torque; until
    /// then it keeps applying its last command (as AK firmware does with its CAN time-out
    /// set on the drive). A CiA 402 drive instead honours the deadline and heartbeat
    /// consumer time its host configured (`[can.watchdog]`), and none if it configured none.
    pub drive_watchdog_ns: u64,
    /// The shortest CiA 402 deadline the emulated drives honour (ns): 0 in real time; in
    /// lockstep the lockstep time-out, as a slow cycle there is not a dead host. Not read
    /// from the file.
    pub deadline_floor_ns: u64,
}

impl Default for EmulationConfig {
    /// Replies 100–300 µs after the command, step time-out 2 ms, drive watchdog 20 ms.
    fn default() -> Self {
        Self {
            reply_delay_ns: (100_000, 300_000),
            step_timeout_ns: 2_000_000,
            drive_watchdog_ns: 20_000_000,
            deadline_floor_ns: 0,
        }
    }
}

/// Terrain presets. The discriminant is the terrain id on the wire (0 = unknown).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum TerrainKind {
    /// Concrete-like floor.
    Rigid = 1,
    /// Rubber mat.
    Rubber = 2,
    /// Grass on soil.
    Grass = 3,
    /// Sand-like granular ground: soft and lossy.
    Sand = 4,
}

impl TerrainKind {
    /// Every preset, in id order.
    pub const ALL: [TerrainKind; 4] = [Self::Rigid, Self::Rubber, Self::Grass, Self::Sand];

    /// Name in configuration files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Rigid => "rigid",
            Self::Rubber => "rubber",
            Self::Grass => "grass",
            Self::Sand => "sand",
        }
    }

    /// Terrain id on the wire.
    pub const fn id(self) -> u32 {
        self as u32
    }

    /// Index into per-preset arrays.
    pub const fn index(self) -> usize {
        self as usize - 1
    }
}

/// Contact parameters of one terrain: normal force F = k δⁿ (1 + 1.5 α δ̇) ≥ 0 (Hunt–Crossley
/// with Marhefka–Orin's damping form), friction F_t = −μ F_n tanh(v_t / v_ε).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainParams {
    /// k (N/mⁿ).
    pub stiffness: f64,
    /// n (1..=3).
    pub exponent: f64,
    /// α (s/m).
    pub dissipation: f64,
    /// μ.
    pub friction: f64,
    /// v_ε (m/s).
    pub friction_velocity: f64,
    /// r ∈ (0, 1]: the share of its sinkage the ground gives back when a point rises (1:
    /// elastic; sand keeps most of its footprint). Below its deepest sinkage δ_max the
    /// ground pushes k δ_maxⁿ ((δ − h) / (δ_max − h))ⁿ from the footprint's bottom
    /// h = (1 − r) δ_max.
    pub recovery: f64,
}

impl TerrainParams {
    /// Built-in values of a preset. The contact is the shoe's sole on the ground in series:
    /// a shoe's heel and forefoot compress a few millimetres under body weight, so even the
    /// rigid floor sinks ≈ 3 mm under 600 N at a 1.5 exponent; rubber ≈ 4.5 mm, grass ≈ 7 mm,
    /// sand ≈ 15 mm. α is large enough that a heel strike does not bounce (restitution
    /// e ≈ 1 − α v, ≈ 0.5 at 0.3 m/s on the floor) and small enough that the damping
    /// 1.5 α F_n stays within what the 100 µs sub-step integrates stably on the light foot.
    /// (A 0.5 mm floor with α = 0.3 made every heel strike bounce and ring.)
    pub const fn preset(kind: TerrainKind) -> Self {
        match kind {
            TerrainKind::Rigid => Self {
                stiffness: 4.0e6,
                exponent: 1.5,
                dissipation: 1.5,
                friction: 0.9,
                friction_velocity: 0.03,
                recovery: 1.0,
            },
            TerrainKind::Rubber => Self {
                stiffness: 2.0e6,
                exponent: 1.5,
                dissipation: 2.0,
                friction: 1.0,
                friction_velocity: 0.03,
                recovery: 1.0,
            },
            TerrainKind::Grass => Self {
                stiffness: 1.0e6,
                exponent: 1.5,
                dissipation: 2.0,
                friction: 0.6,
                friction_velocity: 0.03,
                recovery: 1.0,
            },
            TerrainKind::Sand => Self {
                stiffness: 3.3e5,
                exponent: 1.5,
                dissipation: 2.5,
                friction: 0.5,
                friction_velocity: 0.03,
                recovery: 0.25,
            },
        }
    }
}

/// What the simulated human does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HumanMode {
    /// Walks the prosthesis reference's gait: in stance the hip goes where the reference and
    /// the stance foot put it, the stride phase follows the leg's state (the default).
    Walk,
    /// Walks a hip path from the gait data on a clock, independently of the prosthesis
    /// reference (a disturbance scenario: the human does not wait for the leg).
    WalkClock,
    /// Stands still, the thigh vertical, carrying `weight_share` of body weight.
    Stand,
}

/// `[sim.human]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanConfig {
    /// Walk or stand.
    pub mode: HumanMode,
    /// Walking speed (m/s) of the clock-driven human (`walk-clock`); the walking human's
    /// speed follows from the reference's stride and the cadence.
    pub speed_mps: f64,
    /// Cadence (steps/min).
    pub cadence_spm: f64,
    /// Mean hip height (m).
    pub hip_height_m: f64,
    /// Peak-to-peak vertical excursion (m).
    pub vertical_excursion_m: f64,
    /// Stiffness on x, z (N/m), pitch (N·m/rad).
    pub stiffness: [f64; 3],
    /// Damping on x, z (N·s/m), pitch (N·m·s/rad).
    pub damping: [f64; 3],
    /// Body mass (kg).
    pub body_mass_kg: f64,
    /// Peak share of body weight through the prosthesis.
    pub weight_share: f64,
}

impl Default for HumanConfig {
    /// A slow prosthetic gait (transfemoral users walk ~0.8–1.0 m/s) of the 62 kg user.
    fn default() -> Self {
        Self {
            mode: HumanMode::Walk,
            speed_mps: 0.9,
            cadence_spm: 100.0,
            hip_height_m: 0.90,
            vertical_excursion_m: 0.03,
            stiffness: [3000.0, 10000.0, 1000.0],
            damping: [300.0, 1000.0, 40.0],
            body_mass_kg: 62.0,
            weight_share: 0.8,
        }
    }
}

/// Sensor groups with their own noise, bias and delay.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SensorGroup {
    /// Joint encoders (rad).
    Encoder = 0,
    /// Joint velocity (rad/s).
    JointVelocity = 1,
    /// Joint torque (N·m).
    JointTorque = 2,
    /// IMU orientation (rad, applied to the pitch angle).
    Orientation = 3,
    /// IMU gyro (rad/s).
    Gyro = 4,
    /// IMU accelerometer (m/s²).
    Accel = 5,
    /// Socket load cell (N, N·m).
    LoadCell = 6,
    /// Insole cells (N).
    Insole = 7,
}

impl SensorGroup {
    /// Every group, in index order.
    pub const ALL: [SensorGroup; 8] = [
        Self::Encoder,
        Self::JointVelocity,
        Self::JointTorque,
        Self::Orientation,
        Self::Gyro,
        Self::Accel,
        Self::LoadCell,
        Self::Insole,
    ];

    /// Name in configuration files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Encoder => "encoder",
            Self::JointVelocity => "joint-velocity",
            Self::JointTorque => "joint-torque",
            Self::Orientation => "orientation",
            Self::Gyro => "gyro",
            Self::Accel => "accel",
            Self::LoadCell => "load-cell",
            Self::Insole => "insole",
        }
    }

    /// Index into per-group arrays.
    pub const fn index(self) -> usize {
        self as usize
    }
}

/// Longest configurable sensor delay (cycles).
pub const MAX_SENSOR_DELAY: u32 = 50;

/// Imperfection of one sensor group.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SensorNoise {
    /// Standard deviation of white Gaussian noise.
    pub noise: f64,
    /// Constant bias.
    pub bias: f64,
    /// Delay (cycles, ≤ [`MAX_SENSOR_DELAY`]).
    pub delay_cycles: u32,
}

/// `[sim.sensors]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorsConfig {
    /// Per group, indexed by [`SensorGroup::index`].
    pub groups: [SensorNoise; 8],
    /// Encoder resolution (bits per revolution).
    pub encoder_bits: u32,
}

impl Default for SensorsConfig {
    /// Ideal sensors except a 14-bit encoder.
    fn default() -> Self {
        Self {
            groups: [SensorNoise::default(); 8],
            encoder_bits: 14,
        }
    }
}

impl SensorsConfig {
    /// The imperfections of `group`.
    pub fn group(&self, group: SensorGroup) -> &SensorNoise {
        &self.groups[group.index()]
    }
}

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

/// `[sim]`, validated.
#[derive(Debug, Clone, PartialEq)]
pub struct SimConfig {
    /// Clock.
    pub clock: SimClock,
    /// Direct or behind the virtual CAN bus.
    pub devices: SimDevices,
    /// Emulated-device timing (used with [`SimDevices::Can`]).
    pub emulation: EmulationConfig,
    /// Noise seed.
    pub seed: u64,
    /// URDF path (resolved against the configuration file's directory).
    pub model_path: PathBuf,
    /// Gait CSV path (resolved likewise).
    pub gait_path: PathBuf,
    /// The selected terrain.
    pub terrain: TerrainKind,
    /// Parameters of every preset, indexed by [`TerrainKind::index`].
    pub terrains: [TerrainParams; 4],
    /// Sub-steps per cycle.
    pub substeps: u32,
    /// Stop after this much simulated time (s).
    pub stop_after_s: Option<f64>,
    /// The human.
    pub human: HumanConfig,
    /// Sensors.
    pub sensors: SensorsConfig,
    /// Faults, in file order.
    pub faults: Vec<FaultConfig>,
}

impl Default for SimConfig {
    /// Real time, seed 1, the shipped model and gait paths (relative), rigid floor, 10
    /// sub-steps, default human and ideal sensors, no faults.
    fn default() -> Self {
        Self {
            clock: SimClock::Realtime,
            devices: SimDevices::Direct,
            emulation: EmulationConfig::default(),
            seed: 1,
            model_path: PathBuf::from("model/prosthesis.urdf"),
            gait_path: PathBuf::from("gait/winter_gait_angles.csv"),
            terrain: TerrainKind::Rigid,
            terrains: TerrainKind::ALL.map(TerrainParams::preset),
            substeps: 10,
            stop_after_s: None,
            human: HumanConfig::default(),
            sensors: SensorsConfig::default(),
            faults: Vec::new(),
        }
    }
}

impl SimConfig {
    /// Parameters of the selected terrain.
    pub fn terrain_params(&self) -> &TerrainParams {
        &self.terrains[self.terrain.index()]
    }

    /// The window (s, [start, end)) of the first `swing-knee-push` fault: the walking metrics
    /// watch the stance after the first true toe-off in it for the recovery.
    pub fn recovery_window_s(&self) -> Option<(f64, f64)> {
        self.faults
            .iter()
            .find(|f| matches!(f.kind, FaultKind::SwingKneePush { .. }))
            .map(|f| (f.start_s, f.start_s + f.duration_s))
    }
}

// ---------------------------------------------------------------- validation

fn triple(
    src: &Source<'_>,
    v: &Option<Spanned<Vec<f64>>>,
    field: &str,
    hi: f64,
    default: [f64; 3],
) -> Result<[f64; 3], ConfigError> {
    let Some(v) = v else { return Ok(default) };
    match v.get_ref().as_slice() {
        [a, b, c]
            if [a, b, c]
                .iter()
                .all(|x| x.is_finite() && **x >= 0.0 && **x <= hi) =>
        {
            Ok([*a, *b, *c])
        }
        other => Err(src.error_at(
            v.span(),
            field,
            format!("{other:?} is not allowed: expected 3 numbers [x, z, pitch], each in 0..={hi}"),
        )),
    }
}

fn terrain_names() -> Vec<(&'static str, TerrainKind)> {
    TerrainKind::ALL.iter().map(|t| (t.name(), *t)).collect()
}

fn sensor_names() -> Vec<(&'static str, SensorGroup)> {
    SensorGroup::ALL.iter().map(|g| (g.name(), *g)).collect()
}

/// A key of a `[sim.<table>.<key>]` map, with the span of its value for the error.
fn key_of<T: Copy>(
    src: &Source<'_>,
    key: &str,
    span: core::ops::Range<usize>,
    field: &str,
    options: &[(&'static str, T)],
) -> Result<T, ConfigError> {
    src.choice(key, span, field, options)
}

pub(crate) fn validate_sim(src: &Source<'_>, raw: &RawSim) -> Result<SimConfig, ConfigError> {
    let d = SimConfig::default();
    let clock = match &raw.clock {
        Some(c) => one_of(
            src,
            c,
            "sim.clock",
            &[
                ("realtime", SimClock::Realtime),
                ("lockstep", SimClock::Lockstep),
            ],
        )?,
        None => d.clock,
    };
    let devices = match &raw.devices {
        Some(v) => one_of(
            src,
            v,
            "sim.devices",
            &[("direct", SimDevices::Direct), ("can", SimDevices::Can)],
        )?,
        None => d.devices,
    };
    let emulation = match &raw.emulation {
        Some(e) => validate_emulation(src, e.get_ref())?,
        None => d.emulation,
    };
    if raw.emulation.is_some() && devices != SimDevices::Can {
        let span = raw.emulation.as_ref().map(|e| e.span()).unwrap_or_default();
        return Err(src.error_at(
            span,
            "sim.emulation",
            "[sim.emulation] is only used with sim.devices = \"can\": set it or remove the table",
        ));
    }
    let seed = match &raw.seed {
        Some(s) if *s.get_ref() >= 0 => *s.get_ref() as u64,
        Some(s) => {
            return Err(src.error_at(
                s.span(),
                "sim.seed",
                format!("{} is not allowed: the seed must be ≥ 0", s.get_ref()),
            ));
        }
        None => d.seed,
    };
    let base = src.path.parent().unwrap_or(Path::new("."));
    let path_of = |v: &Spanned<String>, field: &str| {
        if v.get_ref().trim().is_empty() {
            Err(src.error_at(
                v.span(),
                field,
                "an empty path is not allowed: give a file path relative to the configuration file",
            ))
        } else {
            Ok(base.join(v.get_ref()))
        }
    };
    let model_path = path_of(&raw.model, "sim.model")?;
    let gait_path = path_of(&raw.gait, "sim.gait")?;
    let terrain = match &raw.terrain {
        Some(t) => one_of(src, t, "sim.terrain", &terrain_names())?,
        None => d.terrain,
    };
    let substeps = match &raw.substeps {
        Some(s) => {
            let x = *s.get_ref();
            if !(1..=1000).contains(&x) {
                return Err(src.error_at(
                    s.span(),
                    "sim.substeps",
                    format!("{x} is out of range: allowed 1..=1000 sub-steps per cycle"),
                ));
            }
            x as u32
        }
        None => d.substeps,
    };
    let stop_after_s = match &raw.stop_after_s {
        Some(s) => Some(real_in(src, s, "sim.stop_after_s", (0.001, 1.0e6), "s")?),
        None => None,
    };
    let mut terrains = d.terrains;
    for (key, t) in &raw.terrains {
        let kind = key_of(src, key, t.span(), "sim.terrains", &terrain_names())?;
        let f = |name: &str| format!("sim.terrains.{key}.{name}");
        let p = &mut terrains[kind.index()];
        let r = t.get_ref();
        p.stiffness = opt_real(
            src,
            &r.stiffness,
            &f("stiffness"),
            (1.0e3, 1.0e10),
            "N/m^n",
            p.stiffness,
        )?;
        p.exponent = opt_real(src, &r.exponent, &f("exponent"), (1.0, 3.0), "", p.exponent)?;
        p.dissipation = opt_real(
            src,
            &r.dissipation,
            &f("dissipation"),
            (0.0, 20.0),
            "s/m",
            p.dissipation,
        )?;
        p.friction = opt_real(src, &r.friction, &f("friction"), (0.0, 3.0), "", p.friction)?;
        p.friction_velocity = opt_real(
            src,
            &r.friction_velocity,
            &f("friction_velocity"),
            (1.0e-4, 1.0),
            "m/s",
            p.friction_velocity,
        )?;
        p.recovery = opt_real(
            src,
            &r.recovery,
            &f("recovery"),
            (0.05, 1.0),
            "(share of the sinkage)",
            p.recovery,
        )?;
    }
    let human = validate_human(src, &raw.human)?;
    let sensors = validate_sensors(src, &raw.sensors)?;
    if raw.fault.len() > MAX_FAULTS {
        return Err(src.error_at(
            raw.fault[MAX_FAULTS].kind.span(),
            "sim.fault",
            format!(
                "{} faults are too many: at most {MAX_FAULTS}",
                raw.fault.len()
            ),
        ));
    }
    let faults = raw
        .fault
        .iter()
        .map(|f| validate_fault(src, f))
        .collect::<Result<Vec<_>, _>>()?;
    if devices == SimDevices::Direct
        && let Some(f) = raw
            .fault
            .iter()
            .find(|f| f.kind.get_ref() == "drive-silent")
    {
        return Err(src.error_at(
            f.kind.span(),
            "sim.fault.kind",
            "\"drive-silent\" silences an emulated drive: it needs sim.devices = \"can\"",
        ));
    }
    Ok(SimConfig {
        clock,
        devices,
        emulation,
        seed,
        model_path,
        gait_path,
        terrain,
        terrains,
        substeps,
        stop_after_s,
        human,
        sensors,
        faults,
    })
}

fn validate_emulation(
    src: &Source<'_>,
    raw: &RawEmulation,
) -> Result<EmulationConfig, ConfigError> {
    let d = EmulationConfig::default();
    let us = |v: &Option<Spanned<i64>>, field: &str, lo: i64, hi: i64, default: u64| match v {
        None => Ok(default),
        Some(x) if (lo..=hi).contains(x.get_ref()) => Ok(*x.get_ref() as u64 * 1000),
        Some(x) => Err(src.error_at(
            x.span(),
            field,
            format!("{} is out of range: allowed {lo}..={hi} µs", x.get_ref()),
        )),
    };
    let reply_delay_ns = match &raw.reply_delay_us {
        None => d.reply_delay_ns,
        Some(v) => match v.get_ref().as_slice() {
            [lo, hi] if 0 <= *lo && lo <= hi && *hi <= 100_000 => {
                (*lo as u64 * 1000, *hi as u64 * 1000)
            }
            other => {
                return Err(src.error_at(
                    v.span(),
                    "sim.emulation.reply_delay_us",
                    format!("{other:?} is not allowed: give [min, max] µs with 0 <= min <= max <= 100000"),
                ));
            }
        },
    };
    let step_timeout_ns = us(
        &raw.step_timeout_us,
        "sim.emulation.step_timeout_us",
        100,
        1_000_000,
        d.step_timeout_ns,
    )?;
    let drive_watchdog_ns = us(
        &raw.drive_watchdog_us,
        "sim.emulation.drive_watchdog_us",
        100,
        10_000_000,
        d.drive_watchdog_ns,
    )?;
    Ok(EmulationConfig {
        reply_delay_ns,
        step_timeout_ns,
        drive_watchdog_ns,
        deadline_floor_ns: d.deadline_floor_ns,
    })
}

fn validate_human(src: &Source<'_>, raw: &RawHuman) -> Result<HumanConfig, ConfigError> {
    let d = HumanConfig::default();
    let mode = match &raw.mode {
        Some(m) => one_of(
            src,
            m,
            "sim.human.mode",
            &[
                ("walk", HumanMode::Walk),
                ("walk-clock", HumanMode::WalkClock),
                ("stand", HumanMode::Stand),
            ],
        )?,
        None => d.mode,
    };
    if let (HumanMode::Walk, Some(v)) = (mode, &raw.speed_mps) {
        return Err(src.error_at(
            v.span(),
            "sim.human.speed_mps",
            "is not used by mode = \"walk\": the walking human's speed follows from the reference's stride and cadence_spm (remove it, or set mode = \"walk-clock\")",
        ));
    }
    Ok(HumanConfig {
        mode,
        speed_mps: opt_real(
            src,
            &raw.speed_mps,
            "sim.human.speed_mps",
            (0.1, 3.0),
            "m/s",
            d.speed_mps,
        )?,
        cadence_spm: opt_real(
            src,
            &raw.cadence_spm,
            "sim.human.cadence_spm",
            (40.0, 180.0),
            "steps/min",
            d.cadence_spm,
        )?,
        hip_height_m: opt_real(
            src,
            &raw.hip_height_m,
            "sim.human.hip_height_m",
            (0.5, 1.2),
            "m",
            d.hip_height_m,
        )?,
        vertical_excursion_m: opt_real(
            src,
            &raw.vertical_excursion_m,
            "sim.human.vertical_excursion_m",
            (0.0, 0.15),
            "m",
            d.vertical_excursion_m,
        )?,
        stiffness: triple(
            src,
            &raw.stiffness,
            "sim.human.stiffness",
            1.0e6,
            d.stiffness,
        )?,
        damping: triple(src, &raw.damping, "sim.human.damping", 1.0e5, d.damping)?,
        body_mass_kg: opt_real(
            src,
            &raw.body_mass_kg,
            "sim.human.body_mass_kg",
            (20.0, 200.0),
            "kg",
            d.body_mass_kg,
        )?,
        weight_share: opt_real(
            src,
            &raw.weight_share,
            "sim.human.weight_share",
            (0.0, 1.5),
            "(of body weight)",
            d.weight_share,
        )?,
    })
}

fn validate_sensors(
    src: &Source<'_>,
    raw: &BTreeMap<String, Spanned<RawSensor>>,
) -> Result<SensorsConfig, ConfigError> {
    let mut out = SensorsConfig::default();
    for (key, s) in raw {
        let group = key_of(src, key, s.span(), "sim.sensors", &sensor_names())?;
        let f = |name: &str| format!("sim.sensors.{key}.{name}");
        let r = s.get_ref();
        let g = &mut out.groups[group.index()];
        g.noise = opt_real(
            src,
            &r.noise,
            &f("noise"),
            (0.0, 1.0e4),
            "(standard deviation, unit of the reading)",
            0.0,
        )?;
        g.bias = opt_real(
            src,
            &r.bias,
            &f("bias"),
            (-1.0e4, 1.0e4),
            "(unit of the reading)",
            0.0,
        )?;
        if let Some(dl) = &r.delay_cycles {
            let x = *dl.get_ref();
            if !(0..=i64::from(MAX_SENSOR_DELAY)).contains(&x) {
                return Err(src.error_at(
                    dl.span(),
                    f("delay_cycles"),
                    format!("{x} is out of range: allowed 0..={MAX_SENSOR_DELAY} cycles"),
                ));
            }
            g.delay_cycles = x as u32;
        }
        if let Some(b) = &r.resolution_bits {
            let x = *b.get_ref();
            if group != SensorGroup::Encoder {
                return Err(src.error_at(
                    b.span(),
                    f("resolution_bits"),
                    "resolution_bits is only allowed in [sim.sensors.encoder]",
                ));
            }
            if !(4..=32).contains(&x) {
                return Err(src.error_at(
                    b.span(),
                    f("resolution_bits"),
                    format!("{x} is out of range: allowed 4..=32 bits per revolution"),
                ));
            }
            out.encoder_bits = x as u32;
        }
    }
    Ok(out)
}

fn validate_fault(src: &Source<'_>, raw: &RawFault) -> Result<FaultConfig, ConfigError> {
    #[derive(Clone, Copy)]
    enum K {
        Dropout,
        Nan,
        Stuck,
        Offset,
        Torque,
        Silent,
        SwingPush,
    }
    let k = one_of(
        src,
        &raw.kind,
        "sim.fault.kind",
        &[
            ("dropout", K::Dropout),
            ("nan-burst", K::Nan),
            ("stuck-encoder", K::Stuck),
            ("load-cell-offset", K::Offset),
            ("torque-disturbance", K::Torque),
            ("drive-silent", K::Silent),
            ("swing-knee-push", K::SwingPush),
        ],
    )?;
    let start_s = real_in(src, &raw.start_s, "sim.fault.start_s", (0.0, 1.0e6), "s")?;
    let duration_s = real_in(
        src,
        &raw.duration_s,
        "sim.fault.duration_s",
        (0.0, 1.0e6),
        "s",
    )?;
    let kind_span = raw.kind.span();
    fn need<'a>(
        src: &Source<'_>,
        raw: &RawFault,
        v: &'a Option<Spanned<String>>,
        field: &str,
        what: &str,
    ) -> Result<&'a Spanned<String>, ConfigError> {
        v.as_ref().ok_or_else(|| {
            src.error_at(
                raw.kind.span(),
                field,
                format!("fault kind {:?} needs `{what}`", raw.kind.get_ref()),
            )
        })
    }
    let joint = |v: &Option<Spanned<String>>| -> Result<FaultJoint, ConfigError> {
        let j = need(
            src,
            raw,
            v,
            "sim.fault.joint",
            "joint = \"knee\" or \"ankle\"",
        )?;
        one_of(
            src,
            j,
            "sim.fault.joint",
            &[("knee", FaultJoint::Knee), ("ankle", FaultJoint::Ankle)],
        )
    };
    let value = |lo: f64, hi: f64, unit: &str| -> Result<f64, ConfigError> {
        match &raw.value {
            Some(v) => real_in(src, v, "sim.fault.value", (lo, hi), unit),
            None => Err(src.error_at(
                kind_span.clone(),
                "sim.fault.value",
                format!(
                    "fault kind {:?} needs `value` ({lo}..={hi} {unit})",
                    raw.kind.get_ref()
                ),
            )),
        }
    };
    let sensor = || -> Result<SensorGroup, ConfigError> {
        let s = need(
            src,
            raw,
            &raw.sensor,
            "sim.fault.sensor",
            "sensor (a sensor group)",
        )?;
        one_of(src, s, "sim.fault.sensor", &sensor_names())
    };
    let kind = match k {
        K::Dropout => FaultKind::Dropout(sensor()?),
        K::Nan => FaultKind::NanBurst(sensor()?),
        K::Stuck => FaultKind::StuckEncoder(joint(&raw.joint)?),
        K::Offset => FaultKind::LoadCellOffset {
            fraction: value(-1.0, 1.0, "(fraction of the minimum)")?,
        },
        K::Torque => FaultKind::TorqueDisturbance {
            joint: joint(&raw.joint)?,
            torque: value(-500.0, 500.0, "N·m")?,
        },
        K::Silent => FaultKind::DriveSilent(joint(&raw.joint)?),
        K::SwingPush => FaultKind::SwingKneePush {
            torque: value(-500.0, 500.0, "N·m")?,
        },
    };
    Ok(FaultConfig {
        kind,
        start_s,
        duration_s,
    })
}
