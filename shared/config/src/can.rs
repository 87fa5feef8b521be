//! `[can]`: the hardware set of `can-io` — back end, bus, one drive per joint, safe mode,
//! and DBC-described sensors. The hold (M) and re-arm (R) cycles of the safety authority
//! are `[loop] hold_cycles` / `rearm_cycles`, shared with every cycle owner.
//!
//! ```toml
//! [can]
//! backend = "virtual"          # virtual (can/<bus> over shared memory) | socketcan
//! bus = "leg0"                 # virtual bus name, or the SocketCAN interface (can0, vcan0)
//! reply_id = 0                 # CAN id MIT drives reply on (the host's "master" id)
//! startup_timeout_ms = 100     # per drive, for "enter motor mode"
//! reply_window_us = 300        # replies and sensor frames are read until t_k + this
//! lost_after_cycles = 3        # a drive silent this many cycles counts as lost → safe mode
//! safe_mode = "damping"        # damping | zero-torque
//! safe_damping = [2.0, 1.0]    # knee, ankle (N·m·s/rad), with damping
//! safe_torque_max = [10.0, 10.0] # |τ| safe mode sends at most (N·m); see can_checks.rs
//!                              # for [can.checks], what a drive reply must satisfy, and
//!                              # can_watchdog.rs for [can.watchdog], the drives' own time-out
//! log = "runs/{run_id}.candump" # candump -l record of every frame sent / received;
//!                              # omit for none; relative to the working directory
//! log_queue = 8192             # frames in flight to the log writer before drops count
//!
//! [can.knee]                   # and [can.ankle]
//! protocol = "mit"             # mit | cia402
//! node_id = 1                  # MIT motor id 1..=255 / CANopen node id 1..=127
//! model = "AK10-9"             # MIT: AK80-9, AK10-9, AK70-10, AK60-6, AK80-6, AK80-64
//! gear_ratio = 1.0             # drive shaft : joint (> 0)
//! direction = 1                # 1 or -1
//! zero_offset = 0.0            # joint angle at drive zero (rad)
//! torque_limit = 40.0          # |τ| sent at most (N·m, joint side)
//! range = [-0.1, 2.0]          # allowed joint range (rad)
//! max_temperature_c = 80       # over-temperature threshold (°C)
//! counts_per_rev = 16384       # CiA 402 only (required there): position increments per
//!                              # drive shaft revolution (0x6064; 0x606C in increments/s)
//!
//! [can.sensors]
//! dbc = "can/sensors.dbc"      # relative to this file
//! [[can.sensors.signal]]
//! message = "LoadCell_Force"
//! signal = "Fx"
//! field = "load_cell.fx"       # see SENSOR_FIELDS
//! scale = 1.0                  # stored value = DBC physical value · scale
//! range = [-2500.0, 2500.0]    # stored values outside are not believed (counted, the
//!                              # group is invalid that cycle); default per field, see
//!                              # default_sensor_range
//! ```

use serde::Deserialize;
use stance_can::mit::AkModel;
use stance_msgs::N_JOINTS;
use toml::Spanned;

pub use stance_can::config::*;

use crate::ConfigError;
pub use crate::can_checks::RawReplyChecks;
use crate::can_checks::{pair, validate_checks};
pub use crate::can_watchdog::RawWatchdog;
use crate::can_watchdog::validate_watchdog;
use crate::ranges::opt_int;
use crate::run::one_of;
use crate::source::Source;

/// `[can]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawCan {
    /// `virtual` or `socketcan`.
    pub backend: Spanned<String>,
    /// Bus / interface name.
    pub bus: Spanned<String>,
    /// MIT reply id.
    pub reply_id: Option<Spanned<i64>>,
    /// Per-drive start-up time-out (ms).
    pub startup_timeout_ms: Option<Spanned<i64>>,
    /// Reply window after t_k (µs).
    pub reply_window_us: Option<Spanned<i64>>,
    /// Silent cycles before a drive counts as lost.
    pub lost_after_cycles: Option<Spanned<i64>>,
    /// `damping` or `zero-torque`.
    pub safe_mode: Spanned<String>,
    /// Damping per joint (N·m·s/rad).
    pub safe_damping: Option<Spanned<Vec<f64>>>,
    /// Most |torque| safe mode sends, per joint (N·m).
    pub safe_torque_max: Option<Spanned<Vec<f64>>>,
    /// What a drive reply must satisfy to be believed.
    pub checks: Option<RawReplyChecks>,
    /// `[can.watchdog]`.
    pub watchdog: Option<RawWatchdog>,
    /// Frame log path template (`{run_id}` is replaced).
    pub log: Option<Spanned<String>>,
    /// Frame log queue capacity (frames).
    pub log_queue: Option<Spanned<i64>>,
    /// Knee drive.
    pub knee: Option<RawJoint>,
    /// Ankle drive.
    pub ankle: Option<RawJoint>,
    /// DBC sensors.
    pub sensors: Option<RawSensors>,
}

/// `[can.knee]` / `[can.ankle]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawJoint {
    /// `mit` or `cia402`.
    pub protocol: Spanned<String>,
    /// Motor / node id.
    pub node_id: Spanned<i64>,
    /// MIT model name.
    pub model: Option<Spanned<String>>,
    /// Gear ratio.
    pub gear_ratio: Option<Spanned<f64>>,
    /// 1 or −1.
    pub direction: Option<Spanned<i64>>,
    /// Zero offset (rad).
    pub zero_offset: Option<Spanned<f64>>,
    /// Torque limit (N·m).
    pub torque_limit: Spanned<f64>,
    /// Joint range [min, max] (rad).
    pub range: Spanned<Vec<f64>>,
    /// Over-temperature threshold (°C).
    pub max_temperature_c: Option<Spanned<f64>>,
    /// CiA 402: position increments per drive shaft revolution.
    pub counts_per_rev: Option<Spanned<i64>>,
}

/// `[can.sensors]` as written.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSensors {
    /// DBC file.
    pub dbc: Spanned<String>,
    /// Signal mapping rows.
    #[serde(default)]
    pub signal: Vec<RawSignal>,
}

/// One `[[can.sensors.signal]]`.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawSignal {
    /// DBC message name.
    pub message: Spanned<String>,
    /// DBC signal name.
    pub signal: Spanned<String>,
    /// Target field.
    pub field: Spanned<String>,
    /// Scale.
    pub scale: Option<Spanned<f64>>,
    /// Physical range of the stored value.
    pub range: Option<Spanned<Vec<f64>>>,
}

pub(crate) fn real(
    src: &Source<'_>,
    v: &Spanned<f64>,
    field: &str,
    ok: impl Fn(f64) -> bool,
    allowed: &str,
) -> Result<f64, ConfigError> {
    let x = *v.get_ref();
    if !(x.is_finite() && ok(x)) {
        return Err(src.error_at(v.span(), field, format!("{x} is not allowed: {allowed}")));
    }
    Ok(x)
}

pub(crate) fn validate_can(
    src: &Source<'_>,
    raw: Option<&RawCan>,
    loop_period_ns: u64,
) -> Result<Option<CanConfig>, ConfigError> {
    let Some(raw) = raw else { return Ok(None) };
    let backend = one_of(
        src,
        &raw.backend,
        "can.backend",
        &[
            ("virtual", CanBackend::Virtual),
            ("socketcan", CanBackend::SocketCan),
        ],
    )?;
    let bus = raw.bus.get_ref().clone();
    let bus_ok = !bus.is_empty()
        && bus.len() <= 15
        && bus
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if !bus_ok {
        return Err(src.error_at(
            raw.bus.span(),
            "can.bus",
            format!("{bus:?} is not allowed: 1-15 characters of a-z, A-Z, 0-9, '_' or '-' (e.g. \"can0\", \"vcan0\", \"leg0\")"),
        ));
    }
    let reply_id = opt_int(
        src,
        &raw.reply_id,
        "can.reply_id",
        (0, 0x7FF),
        0,
        "(11-bit CAN id)",
    )? as u32;
    let startup_timeout_ms = opt_int(
        src,
        &raw.startup_timeout_ms,
        "can.startup_timeout_ms",
        (1, 60_000),
        100,
        "ms",
    )? as u64;
    let period_us = (loop_period_ns / 1000) as i64;
    let reply_window_us = opt_int(
        src,
        &raw.reply_window_us,
        "can.reply_window_us",
        (1, (period_us - 1).max(1)),
        (period_us * 3 / 10).max(1),
        "µs (less than the loop period)",
    )?;
    let lost_after_cycles = opt_int(
        src,
        &raw.lost_after_cycles,
        "can.lost_after_cycles",
        (1, 1000),
        3,
        "cycles",
    )? as u32;
    let mode = one_of(
        src,
        &raw.safe_mode,
        "can.safe_mode",
        &[("damping", true), ("zero-torque", false)],
    )?;
    let safe_mode = match (mode, &raw.safe_damping) {
        (true, Some(_)) => CanSafeMode::Damping(pair(
            src,
            &raw.safe_damping,
            "can.safe_damping",
            [0.0; N_JOINTS],
            |_, x| x >= 0.0,
            "each finite and >= 0 N·m·s/rad",
        )?),
        (true, None) => {
            return Err(src.error_at(
                raw.safe_mode.span(),
                "can.safe_damping",
                "safe_mode = \"damping\" needs safe_damping = [knee, ankle] (N·m·s/rad)",
            ));
        }
        (false, Some(d)) => {
            return Err(src.error_at(
                d.span(),
                "can.safe_damping",
                "safe_damping is only used with safe_mode = \"damping\": remove it",
            ));
        }
        (false, None) => CanSafeMode::ZeroTorque,
    };
    let knee = validate_joint(src, raw.knee.as_ref(), "knee", reply_id)?;
    let ankle = validate_joint(src, raw.ankle.as_ref(), "ankle", reply_id)?;
    if knee.node_id == ankle.node_id
        && let Some(a) = &raw.ankle
    {
        return Err(src.error_at(
            a.node_id.span(),
            "can.ankle.node_id",
            format!(
                "{} is the knee's node id too: every drive needs its own",
                ankle.node_id
            ),
        ));
    }
    let limits = [knee.torque_limit, ankle.torque_limit];
    let safe_torque_max = pair(
        src,
        &raw.safe_torque_max,
        "can.safe_torque_max",
        limits.map(|l| l.min(DEFAULT_SAFE_TORQUE_MAX)),
        |j, x| x >= 0.0 && x <= limits[j],
        &format!(
            "each >= 0 N·m and at most the joint's torque_limit ({} / {} N·m)",
            limits[0], limits[1]
        ),
    )?;
    let checks = validate_checks(src, raw.checks.as_ref())?;
    let cia402_nodes: Vec<u8> = [&knee, &ankle]
        .iter()
        .filter(|j| j.protocol == DriveProtocol::Cia402)
        .map(|j| j.node_id)
        .collect();
    let watchdog = validate_watchdog(src, raw.watchdog.as_ref(), &cia402_nodes)?;
    let sensors = raw
        .sensors
        .as_ref()
        .map(|s| validate_sensors(src, s))
        .transpose()?;
    let log = validate_log(src, raw)?;
    Ok(Some(CanConfig {
        backend,
        bus,
        reply_id,
        startup_timeout_ms,
        reply_window_ns: reply_window_us as u64 * 1000,
        lost_after_cycles,
        safe_mode,
        safe_torque_max,
        checks,
        watchdog,
        joints: [knee, ankle],
        sensors,
        log,
    }))
}

fn validate_log(src: &Source<'_>, raw: &RawCan) -> Result<Option<CanLogConfig>, ConfigError> {
    let Some(p) = &raw.log else {
        if let Some(q) = &raw.log_queue {
            return Err(src.error_at(
                q.span(),
                "can.log_queue",
                "log_queue is only used with a frame log: set can.log = \"runs/{run_id}.candump\" or remove it",
            ));
        }
        return Ok(None);
    };
    let path = p.get_ref();
    // Braces only as the placeholder: a typo such as "{runid}" must not become a file name.
    let rest = path.replace(RUN_ID_PLACEHOLDER, "");
    if path.trim().is_empty() || rest.contains(['{', '}', '\0']) || path.ends_with('/') {
        return Err(src.error_at(
            p.span(),
            "can.log",
            format!(
                "{path:?} is not allowed: give a file path (relative to the working directory), optionally with {RUN_ID_PLACEHOLDER}, e.g. \"runs/{RUN_ID_PLACEHOLDER}.candump\"; omit can.log for no frame log"
            ),
        ));
    }
    let queue = opt_int(
        src,
        &raw.log_queue,
        "can.log_queue",
        (16, 1 << 20),
        DEFAULT_LOG_QUEUE as i64,
        "frames",
    )? as usize;
    Ok(Some(CanLogConfig {
        path: path.clone(),
        queue,
    }))
}

fn validate_joint(
    src: &Source<'_>,
    raw: Option<&RawJoint>,
    name: &str,
    reply_id: u32,
) -> Result<CanJoint, ConfigError> {
    let Some(raw) = raw else {
        return Err(src.error(
            format!("can.{name}"),
            format!("missing section [can.{name}]: every joint needs its drive (protocol, node_id, torque_limit, range)"),
        ));
    };
    let f = |s: &str| format!("can.{name}.{s}");
    let protocol = one_of(
        src,
        &raw.protocol,
        &f("protocol"),
        &[
            ("mit", DriveProtocol::Mit),
            ("cia402", DriveProtocol::Cia402),
        ],
    )?;
    let max_id = if protocol == DriveProtocol::Mit {
        255
    } else {
        127
    };
    let node_id = opt_int(
        src,
        &Some(raw.node_id.clone()),
        &f("node_id"),
        (1, max_id),
        1,
        "",
    )? as u8;
    if protocol == DriveProtocol::Mit && u32::from(node_id) == reply_id {
        return Err(src.error_at(
            raw.node_id.span(),
            f("node_id"),
            format!(
                "{node_id} is the reply id (can.reply_id): commands and replies need different ids"
            ),
        ));
    }
    let gear_ratio = match &raw.gear_ratio {
        Some(g) => real(
            src,
            g,
            &f("gear_ratio"),
            |x| x > 0.0,
            "the gear ratio must be > 0",
        )?,
        None => 1.0,
    };
    let (model, model_torque) = match (protocol, &raw.model) {
        (DriveProtocol::Mit, Some(m)) => {
            // The table is shared/can's (PROTOCOLS.md): one list of names and ranges.
            let Ok(model) = AkModel::from_name(m.get_ref()) else {
                let names: Vec<&str> = AkModel::ALL.iter().map(|m| m.name()).collect();
                return Err(src.error_at(
                    m.span(),
                    f("model"),
                    format!(
                        "unknown AK model {:?}: expected one of {}",
                        m.get_ref(),
                        names.join(", ")
                    ),
                ));
            };
            (Some(model.name().to_string()), Some(model.torque_span()))
        }
        (DriveProtocol::Mit, None) => {
            return Err(src.error_at(
                raw.protocol.span(),
                f("model"),
                "protocol \"mit\" needs model = \"AK..\" (its velocity and torque ranges)",
            ));
        }
        (DriveProtocol::Cia402, Some(m)) => {
            return Err(src.error_at(
                m.span(),
                f("model"),
                "model names MIT ranges and is not used with protocol \"cia402\": remove it",
            ));
        }
        (DriveProtocol::Cia402, None) => (None, None),
    };
    let counts_per_rev = match (protocol, &raw.counts_per_rev) {
        (DriveProtocol::Cia402, Some(c)) => Some(opt_int(
            src,
            &Some(c.clone()),
            &f("counts_per_rev"),
            (1, 1 << 30),
            1,
            "increments per drive shaft revolution",
        )? as u32),
        (DriveProtocol::Cia402, None) => {
            return Err(src.error_at(
                raw.protocol.span(),
                f("counts_per_rev"),
                "protocol \"cia402\" needs counts_per_rev = <position increments per drive shaft revolution> (e.g. 4096 for a 12-bit encoder; 0x606C is read in increments/s)",
            ));
        }
        (DriveProtocol::Mit, Some(c)) => {
            return Err(src.error_at(
                c.span(),
                f("counts_per_rev"),
                "counts_per_rev scales CiA 402 position and velocity and is not used with protocol \"mit\": remove it",
            ));
        }
        (DriveProtocol::Mit, None) => None,
    };
    let direction = match &raw.direction {
        Some(d) if *d.get_ref() == 1 || *d.get_ref() == -1 => *d.get_ref() as f64,
        Some(d) => {
            return Err(src.error_at(
                d.span(),
                f("direction"),
                format!("{} is not allowed: 1 or -1", d.get_ref()),
            ));
        }
        None => 1.0,
    };
    let zero_offset = match &raw.zero_offset {
        Some(z) => real(
            src,
            z,
            &f("zero_offset"),
            |x| x.abs() <= 2.0 * std::f64::consts::PI,
            "|zero_offset| <= 2π rad",
        )?,
        None => 0.0,
    };
    let max_joint = model_torque.map(|t| t * gear_ratio);
    let torque_limit = real(
        src,
        &raw.torque_limit,
        &f("torque_limit"),
        |x| x > 0.0 && max_joint.is_none_or(|m| x <= m),
        &match max_joint {
            Some(m) => {
                format!("> 0 and <= {m} N·m (the model's torque range times the gear ratio)")
            }
            None => "> 0 N·m".to_string(),
        },
    )?;
    let r = raw.range.get_ref();
    let range_ok = r.len() == 2 && r.iter().all(|x| x.is_finite()) && r[0] < r[1];
    if !range_ok {
        return Err(src.error_at(
            raw.range.span(),
            f("range"),
            format!("{r:?} is not allowed: give [min, max] in rad, finite, min < max"),
        ));
    }
    let max_temperature_c = match &raw.max_temperature_c {
        Some(t) => real(
            src,
            t,
            &f("max_temperature_c"),
            |x| (20.0..=150.0).contains(&x),
            "20..=150 °C",
        )?,
        None => 80.0,
    };
    Ok(CanJoint {
        protocol,
        node_id,
        model,
        gear_ratio,
        direction,
        zero_offset,
        torque_limit,
        range: (r[0], r[1]),
        max_temperature_c,
        counts_per_rev,
    })
}

fn validate_sensors(src: &Source<'_>, raw: &RawSensors) -> Result<CanSensors, ConfigError> {
    let dbc_path = crate::model::relative_path(src, &raw.dbc, "can.sensors.dbc")?;
    if raw.signal.is_empty() {
        return Err(src.error_at(
            raw.dbc.span(),
            "can.sensors.signal",
            "no [[can.sensors.signal]] rows: map at least one DBC signal to a field, or remove [can.sensors]",
        ));
    }
    let mut signals: Vec<CanSignal> = Vec::with_capacity(raw.signal.len());
    for s in &raw.signal {
        let field = s.field.get_ref();
        if !SENSOR_FIELDS.contains(&field.as_str()) {
            return Err(src.error_at(
                s.field.span(),
                "can.sensors.signal.field",
                format!(
                    "{field:?} is not a sensors/raw field: expected one of {}",
                    SENSOR_FIELDS.join(", ")
                ),
            ));
        }
        if signals.iter().any(|o| o.field == *field) {
            return Err(src.error_at(
                s.field.span(),
                "can.sensors.signal.field",
                format!("{field:?} is mapped twice: each field takes one signal"),
            ));
        }
        let scale = match &s.scale {
            Some(v) => real(
                src,
                v,
                "can.sensors.signal.scale",
                |x| x != 0.0,
                "a finite, non-zero factor",
            )?,
            None => 1.0,
        };
        let range = match &s.range {
            Some(r) => {
                let v = r.get_ref();
                if !(v.len() == 2 && v.iter().all(|x| x.is_finite()) && v[0] < v[1]) {
                    return Err(src.error_at(
                        r.span(),
                        "can.sensors.signal.range",
                        format!("{v:?} is not allowed: give [min, max], finite, min < max, in the field's units (after scale)"),
                    ));
                }
                (v[0], v[1])
            }
            None => default_sensor_range(field),
        };
        signals.push(CanSignal {
            message: s.message.get_ref().clone(),
            signal: s.signal.get_ref().clone(),
            field: field.clone(),
            scale,
            range,
        });
    }
    Ok(CanSensors { dbc_path, signals })
}
