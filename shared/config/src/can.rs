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
use crate::can_checks::validate_checks;
pub use crate::can_watchdog::RawWatchdog;
use crate::can_watchdog::validate_watchdog;
use crate::can_written::{CanWritten, pair, pair_breach, safe_torque_breach};
use crate::run::one_of;
use crate::source::Source;
use crate::written::Written;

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

/// A real that must be finite and satisfy `ok` (a rule of the file's shape, not a limit).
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
    let mut written = CanWritten::new();
    let w = &mut written.can;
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
    let reply_id: u32 = w.int(src, &raw.reply_id, ("reply_id", limits::REPLY_ID), 0)?;
    let startup_timeout_ms: u64 = w.int(
        src,
        &raw.startup_timeout_ms,
        ("startup_timeout_ms", limits::STARTUP_TIMEOUT_MS),
        100,
    )?;
    let window = limits::reply_window_us(loop_period_ns);
    let reply_window_us: u64 = w.int(
        src,
        &raw.reply_window_us,
        ("reply_window_us", window),
        ((loop_period_ns / 1000) * 3 / 10).max(1),
    )?;
    let lost_after_cycles: u32 = w.int(
        src,
        &raw.lost_after_cycles,
        ("lost_after_cycles", limits::LOST_AFTER_CYCLES),
        3,
    )?;
    let mode = one_of(
        src,
        &raw.safe_mode,
        "can.safe_mode",
        &[("damping", true), ("zero-torque", false)],
    )?;
    let safe_mode = match (mode, &raw.safe_damping) {
        (true, Some(_)) => CanSafeMode::Damping(pair(
            src,
            w,
            &raw.safe_damping,
            "safe_damping",
            |t| pair_breach(t, &limits::SAFE_DAMPING),
            [0.0; N_JOINTS],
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
    let [wk, wa] = &mut written.joints;
    let knee = validate_joint(src, wk, raw.knee.as_ref(), "knee", reply_id)?;
    let ankle = validate_joint(src, wa, raw.ankle.as_ref(), "ankle", reply_id)?;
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
    let torque = [knee.torque_limit, ankle.torque_limit];
    let safe_torque_max = pair(
        src,
        &mut written.can,
        &raw.safe_torque_max,
        "safe_torque_max",
        |t| safe_torque_breach(t, torque),
        torque.map(|l| l.min(DEFAULT_SAFE_TORQUE_MAX)),
    )?;
    let checks = validate_checks(src, &mut written.checks, raw.checks.as_ref())?;
    let cia402_nodes: Vec<u8> = [&knee, &ankle]
        .iter()
        .filter(|j| j.protocol == DriveProtocol::Cia402)
        .map(|j| j.node_id)
        .collect();
    let watchdog = validate_watchdog(
        src,
        &mut written.watchdog,
        raw.watchdog.as_ref(),
        &cia402_nodes,
    )?;
    let sensors = raw
        .sensors
        .as_ref()
        .map(|s| validate_sensors(src, s))
        .transpose()?;
    let log = validate_log(src, &mut written.can, raw)?;
    let can = CanConfig {
        backend,
        bus,
        reply_id,
        startup_timeout_ms,
        reply_window_ns: reply_window_us.saturating_mul(1000),
        lost_after_cycles,
        safe_mode,
        safe_torque_max,
        checks,
        watchdog,
        joints: [knee, ankle],
        sensors,
        log,
    };
    can.check_limits(loop_period_ns)
        .map_err(|e| written.report(src, &can, e))?;
    Ok(Some(can))
}

fn validate_log(
    src: &Source<'_>,
    w: &mut Written,
    raw: &RawCan,
) -> Result<Option<CanLogConfig>, ConfigError> {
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
    let queue: usize = w.int(
        src,
        &raw.log_queue,
        ("log_queue", limits::LOG_QUEUE),
        DEFAULT_LOG_QUEUE,
    )?;
    Ok(Some(CanLogConfig {
        path: path.clone(),
        queue,
    }))
}

fn validate_joint(
    src: &Source<'_>,
    w: &mut Written,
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
    let id_limit = match protocol {
        DriveProtocol::Mit => limits::MIT_NODE_ID,
        DriveProtocol::Cia402 => limits::CANOPEN_NODE_ID,
    };
    let node_id: u8 = w.required_int_within(src, &raw.node_id, ("node_id", id_limit))?;
    if protocol == DriveProtocol::Mit && u32::from(node_id) == reply_id {
        return Err(src.error_at(
            raw.node_id.span(),
            f("node_id"),
            format!(
                "{node_id} is the reply id (can.reply_id): commands and replies need different ids"
            ),
        ));
    }
    let gear_ratio = w.real(&raw.gear_ratio, "gear_ratio", 1.0);
    let model = match (protocol, &raw.model) {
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
            Some(model.name().to_string())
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
        (DriveProtocol::Cia402, None) => None,
    };
    let counts_per_rev = match (protocol, &raw.counts_per_rev) {
        (DriveProtocol::Cia402, Some(c)) => {
            Some(w.required_int(src, c, ("counts_per_rev", limits::COUNTS_PER_REV))?)
        }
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
    let zero_offset = w.real(&raw.zero_offset, "zero_offset", 0.0);
    let torque_limit = w.required_real(&raw.torque_limit, "torque_limit");
    let r = raw.range.get_ref();
    let range_ok = r.len() == 2 && r.iter().all(|x| x.is_finite()) && r[0] < r[1];
    if !range_ok {
        return Err(src.error_at(
            raw.range.span(),
            f("range"),
            format!("{r:?} is not allowed: give [min, max] in rad, finite, min < max"),
        ));
    }
    let max_temperature_c = w.real(&raw.max_temperature_c, "max_temperature_c", 80.0);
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
