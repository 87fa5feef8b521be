//! `[sim]`: the simulated plant — clock, seed, model and gait files, terrain presets, the
//! human, sensor imperfections and fault injection. The raw form (stage one) is in
//! `sim_raw.rs`, the validated types are the plant's own (`stance_plant::config`); this file
//! checks the one and builds the other (`run.rs` calls [`validate_sim`]).

use std::collections::BTreeMap;
use std::path::Path;

use toml::Spanned;

pub use stance_plant::config::*;

use crate::ConfigError;
use crate::ranges::{opt_real, real_in};
use crate::run::one_of;
pub use crate::sim_raw::{RawEmulation, RawFault, RawHuman, RawSensor, RawSim, RawTerrain};
use crate::source::Source;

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
        K::Zero => FaultKind::ZeroReading(sensor()?),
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
