//! `[sim]`: the simulated plant — clock, seed, model and gait files, terrain presets, the
//! human, sensor imperfections and fault injection. The raw form (stage one) is in
//! `sim_raw.rs`, the validated types and their rules are the plant's own
//! (`stance_plant::config`, `…::config::limits`); this file checks the shape and choices of
//! the one, builds the other, and reports a breach of the plant's rules at the field's line
//! (`run.rs` calls [`validate_sim`]).

use std::collections::BTreeMap;
use std::path::Path;

use toml::Spanned;

pub use stance_plant::config::*;

use stance_plant::config::limits::{Limit, SimLimitError, SimTable};

use crate::ConfigError;
use crate::run::one_of;
pub use crate::sim_raw::{RawEmulation, RawFault, RawHuman, RawSensor, RawSim, RawTerrain};
use crate::source::Source;
use crate::written::Written;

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
    let mut written = SimWritten::new();
    let emulation = match &raw.emulation {
        Some(e) => validate_emulation(src, &mut written.emulation, e.get_ref())?,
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
    let w = &mut written.sim;
    let substeps = w.int(
        src,
        &raw.substeps,
        ("substeps", limits::SUBSTEPS),
        d.substeps,
    )?;
    let stop_after_s = raw
        .stop_after_s
        .as_ref()
        .map(|s| w.required_real(s, "stop_after_s"));
    let mut terrains = d.terrains;
    for (key, t) in &raw.terrains {
        let kind = key_of(src, key, t.span(), "sim.terrains", &terrain_names())?;
        let mut w = Written::new(format!("sim.terrains.{key}"));
        let p = &mut terrains[kind.index()];
        let r = t.get_ref();
        p.stiffness = w.real(&r.stiffness, "stiffness", p.stiffness);
        p.exponent = w.real(&r.exponent, "exponent", p.exponent);
        p.dissipation = w.real(&r.dissipation, "dissipation", p.dissipation);
        p.friction = w.real(&r.friction, "friction", p.friction);
        p.friction_velocity = w.real(
            &r.friction_velocity,
            "friction_velocity",
            p.friction_velocity,
        );
        p.recovery = w.real(&r.recovery, "recovery", p.recovery);
        written.tables.push((SimTable::Terrain(kind), w));
    }
    let human = validate_human(src, &mut written.human, &raw.human)?;
    let sensors = validate_sensors(src, &mut written, &raw.sensors)?;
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
    let mut faults = Vec::with_capacity(raw.fault.len());
    for (i, f) in raw.fault.iter().enumerate() {
        let mut w = Written::new("sim.fault");
        faults.push(validate_fault(src, &mut w, f)?);
        written.tables.push((SimTable::Fault(i), w));
    }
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
    let sim = SimConfig {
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
    };
    sim.check_limits().map_err(|e| written.report(src, e))?;
    Ok(sim)
}

/// The numbers `[sim]` wrote, table by table, for reporting a breach of the plant's rules.
struct SimWritten {
    sim: Written,
    emulation: Written,
    human: Written,
    /// Terrain presets, sensor groups and faults, as written.
    tables: Vec<(SimTable, Written)>,
}

impl SimWritten {
    fn new() -> Self {
        Self {
            sim: Written::new("sim"),
            emulation: Written::new("sim.emulation"),
            human: Written::new("sim.human"),
            tables: Vec::new(),
        }
    }

    fn report(&self, src: &Source<'_>, e: SimLimitError) -> ConfigError {
        let w = match e.table {
            SimTable::Sim => Some(&self.sim),
            SimTable::Emulation => Some(&self.emulation),
            SimTable::Human => Some(&self.human),
            table => self
                .tables
                .iter()
                .find(|(t, _)| *t == table)
                .map(|(_, w)| w),
        };
        match w {
            Some(w) => w.report(src, e.error),
            // A table the file did not write breaching a rule (a default; not expected).
            None => src.error(e.table.to_string(), format!("{} (default value)", e.error)),
        }
    }
}

fn validate_emulation(
    src: &Source<'_>,
    w: &mut Written,
    raw: &RawEmulation,
) -> Result<EmulationConfig, ConfigError> {
    let d = EmulationConfig::default();
    let reply_delay_ns = match &raw.reply_delay_us {
        None => d.reply_delay_ns,
        Some(v) => match v.get_ref().as_slice() {
            [lo, hi] if 0 <= *lo && lo <= hi => {
                w.push(
                    "reply_delay_us",
                    v.span(),
                    format!("{:?}", v.get_ref()),
                    Some(2),
                );
                (us_to_ns(*lo), us_to_ns(*hi))
            }
            other => {
                return Err(src.error_at(
                    v.span(),
                    w.key("reply_delay_us"),
                    format!(
                        "{other:?} is not allowed: give [min, max] µs with 0 <= min <= max <= {}",
                        limits::REPLY_DELAY_US.hi
                    ),
                ));
            }
        },
    };
    let step_timeout_us: u64 = w.int(
        src,
        &raw.step_timeout_us,
        ("step_timeout_us", limits::STEP_TIMEOUT_US),
        d.step_timeout_ns / 1000,
    )?;
    let drive_watchdog_us: u64 = w.int(
        src,
        &raw.drive_watchdog_us,
        ("drive_watchdog_us", limits::DRIVE_WATCHDOG_US),
        d.drive_watchdog_ns / 1000,
    )?;
    Ok(EmulationConfig {
        reply_delay_ns,
        step_timeout_ns: step_timeout_us.saturating_mul(1000),
        drive_watchdog_ns: drive_watchdog_us.saturating_mul(1000),
        deadline_floor_ns: d.deadline_floor_ns,
    })
}

/// µs as written (≥ 0) in ns; one too large to hold is held as the largest, which the rules
/// refuse.
fn us_to_ns(us: i64) -> u64 {
    us.unsigned_abs().saturating_mul(1000)
}

fn validate_human(
    src: &Source<'_>,
    w: &mut Written,
    raw: &RawHuman,
) -> Result<HumanConfig, ConfigError> {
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
            w.key("speed_mps"),
            "is not used by mode = \"walk\": the walking human's speed follows from the reference's stride and cadence_spm (remove it, or set mode = \"walk-clock\")",
        ));
    }
    Ok(HumanConfig {
        mode,
        speed_mps: w.real(&raw.speed_mps, "speed_mps", d.speed_mps),
        cadence_spm: w.real(&raw.cadence_spm, "cadence_spm", d.cadence_spm),
        hip_height_m: w.real(&raw.hip_height_m, "hip_height_m", d.hip_height_m),
        vertical_excursion_m: w.real(
            &raw.vertical_excursion_m,
            "vertical_excursion_m",
            d.vertical_excursion_m,
        ),
        stiffness: w.array(
            src,
            &raw.stiffness,
            ("stiffness", limits::HUMAN_STIFFNESS),
            d.stiffness,
        )?,
        damping: w.array(
            src,
            &raw.damping,
            ("damping", limits::HUMAN_DAMPING),
            d.damping,
        )?,
        body_mass_kg: w.real(&raw.body_mass_kg, "body_mass_kg", d.body_mass_kg),
        weight_share: w.real(&raw.weight_share, "weight_share", d.weight_share),
    })
}

fn validate_sensors(
    src: &Source<'_>,
    written: &mut SimWritten,
    raw: &BTreeMap<String, Spanned<RawSensor>>,
) -> Result<SensorsConfig, ConfigError> {
    let mut out = SensorsConfig::default();
    for (key, s) in raw {
        let group = key_of(src, key, s.span(), "sim.sensors", &sensor_names())?;
        let mut w = Written::new(format!("sim.sensors.{key}"));
        let r = s.get_ref();
        let g = &mut out.groups[group.index()];
        g.noise = w.real(&r.noise, "noise", 0.0);
        g.bias = w.real(&r.bias, "bias", 0.0);
        g.delay_cycles = w.int(
            src,
            &r.delay_cycles,
            ("delay_cycles", limits::SENSOR_DELAY),
            0,
        )?;
        if let Some(b) = &r.resolution_bits {
            if group != SensorGroup::Encoder {
                return Err(src.error_at(
                    b.span(),
                    w.key("resolution_bits"),
                    "resolution_bits is only allowed in [sim.sensors.encoder]",
                ));
            }
            out.encoder_bits = w.required_int(src, b, ("resolution_bits", limits::ENCODER_BITS))?;
        }
        written.tables.push((SimTable::Sensor(group), w));
    }
    Ok(out)
}

fn validate_fault(
    src: &Source<'_>,
    w: &mut Written,
    raw: &RawFault,
) -> Result<FaultConfig, ConfigError> {
    #[derive(Clone, Copy)]
    enum K {
        Dropout,
        Nan,
        Zero,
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
            ("zero-reading", K::Zero),
            ("stuck-encoder", K::Stuck),
            ("load-cell-offset", K::Offset),
            ("torque-disturbance", K::Torque),
            ("drive-silent", K::Silent),
            ("swing-knee-push", K::SwingPush),
        ],
    )?;
    let start_s = w.required_real(&raw.start_s, "start_s");
    let duration_s = w.required_real(&raw.duration_s, "duration_s");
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
    let mut value = |limit: Limit| -> Result<f64, ConfigError> {
        match &raw.value {
            Some(v) => Ok(w.required_real(v, "value")),
            None => Err(src.error_at(
                kind_span.clone(),
                "sim.fault.value",
                format!(
                    "fault kind {:?} needs `value` ({limit})",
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
        K::Zero => FaultKind::ZeroReading(sensor()?),
        K::Stuck => FaultKind::StuckEncoder(joint(&raw.joint)?),
        K::Offset => FaultKind::LoadCellOffset {
            fraction: value(limits::LOAD_CELL_OFFSET)?,
        },
        K::Torque => FaultKind::TorqueDisturbance {
            joint: joint(&raw.joint)?,
            torque: value(limits::FAULT_TORQUE)?,
        },
        K::Silent => FaultKind::DriveSilent(joint(&raw.joint)?),
        K::SwingPush => FaultKind::SwingKneePush {
            torque: value(limits::FAULT_TORQUE)?,
        },
    };
    Ok(FaultConfig {
        kind,
        start_s,
        duration_s,
    })
}
