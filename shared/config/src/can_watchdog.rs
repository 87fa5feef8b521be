//! `[can.watchdog]`: the drives' own watch on can-io, so that a can-io that dies (killed,
//! hung, its computer off) costs at most a configured time. Every field is optional.
//!
//! ```toml
//! [can.watchdog]
//! rpdo_timeout_ms = 20          # CiA 402: RPDO1 deadline (0x1400 sub 5): no command this long → on_timeout
//! heartbeat_ms = 10             # CiA 402: can-io's heartbeat 0x700 + host_node_id, this often
//! heartbeat_timeout_ms = 50     # CiA 402: the drive's consumer time for it (0x1016 sub 1), ≥ 2 heartbeats
//! host_node_id = 127            # can-io's heartbeat node id (not a drive's)
//! on_timeout = "fault"          # CiA 402 0x6007: fault | disable-voltage | quick-stop
//! ```
//!
//! CiA 402 drives get these at start-up over SDO, each write checked. MIT (AK) drives have
//! no CAN object for their time-out: it is set on the drive over its serial set-up menu
//! (`set_can_time_out`, in the drive's control cycles; 0 = none, the factory setting), and
//! can-io says so at start-up.

use serde::Deserialize;
use toml::Spanned;

use crate::ConfigError;
use crate::can::limits;
use crate::can::{DriveTimeoutReaction, DriveWatchdog};
use crate::source::Source;
use crate::written::Written;

/// `[can.watchdog]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawWatchdog {
    /// ms.
    pub rpdo_timeout_ms: Option<Spanned<i64>>,
    /// ms.
    pub heartbeat_ms: Option<Spanned<i64>>,
    /// ms.
    pub heartbeat_timeout_ms: Option<Spanned<i64>>,
    /// Node id.
    pub host_node_id: Option<Spanned<i64>>,
    /// fault | disable-voltage | quick-stop.
    pub on_timeout: Option<Spanned<String>>,
}

/// Validates `[can.watchdog]` (absent: the defaults); `drive_nodes` are the CiA 402
/// joints' node ids, which can-io's heartbeat id must not take.
pub(crate) fn validate_watchdog(
    src: &Source<'_>,
    w: &mut Written,
    raw: Option<&RawWatchdog>,
    drive_nodes: &[u8],
) -> Result<DriveWatchdog, ConfigError> {
    let d = DriveWatchdog::default();
    let Some(raw) = raw else {
        if drive_nodes.contains(&d.host_node_id) {
            return Err(src.error(
                "can.watchdog.host_node_id",
                format!(
                    "the default {} is a drive's node id: set [can.watchdog] host_node_id to a free node id 1..=127",
                    d.host_node_id
                ),
            ));
        }
        return Ok(d);
    };
    let rpdo_timeout_ms: u16 = w.int(
        src,
        &raw.rpdo_timeout_ms,
        ("rpdo_timeout_ms", limits::RPDO_TIMEOUT_MS),
        d.rpdo_timeout_ms,
    )?;
    // Checked at once: the time-out's limit follows from it.
    let heartbeat_ms: u16 = w.int_within(
        src,
        &raw.heartbeat_ms,
        ("heartbeat_ms", limits::HEARTBEAT_MS),
        d.heartbeat_ms,
    )?;
    let heartbeat_timeout_ms: u16 = w.int(
        src,
        &raw.heartbeat_timeout_ms,
        (
            "heartbeat_timeout_ms",
            limits::heartbeat_timeout_ms(heartbeat_ms),
        ),
        d.heartbeat_timeout_ms.max(heartbeat_ms.saturating_mul(2)),
    )?;
    let host_node_id: u8 = w.int(
        src,
        &raw.host_node_id,
        ("host_node_id", limits::HOST_NODE_ID),
        d.host_node_id,
    )?;
    if drive_nodes.contains(&host_node_id) {
        let span = raw.host_node_id.as_ref().map(Spanned::span);
        let msg = format!(
            "{host_node_id} is a CiA 402 drive's node id ({drive_nodes:?}): can-io's heartbeat needs a free node id 1..=127"
        );
        return Err(match span {
            Some(s) => src.error_at(s, "can.watchdog.host_node_id", msg),
            None => src.error("can.watchdog.host_node_id", msg),
        });
    }
    let on_timeout = match &raw.on_timeout {
        None => d.on_timeout,
        Some(v) => match v.get_ref().as_str() {
            "fault" => DriveTimeoutReaction::Fault,
            "disable-voltage" => DriveTimeoutReaction::DisableVoltage,
            "quick-stop" => DriveTimeoutReaction::QuickStop,
            other => {
                return Err(src.error_at(
                    v.span(),
                    "can.watchdog.on_timeout",
                    format!("{other:?} is not allowed: fault | disable-voltage | quick-stop"),
                ));
            }
        },
    };
    Ok(DriveWatchdog {
        rpdo_timeout_ms,
        heartbeat_ms,
        heartbeat_timeout_ms,
        host_node_id,
        on_timeout,
    })
}
