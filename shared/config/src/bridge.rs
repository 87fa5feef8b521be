//! `[bridge]`: the live view. With `foxglove` set, the launcher starts `stance-bridge`,
//! which serves every topic of the run over the Foxglove WebSocket protocol.
//!
//! ```toml
//! [bridge]
//! foxglove = "127.0.0.1:8765"   # host:port to listen on; "off" for none
//! cpu = 1                       # optional: pin the bridge (default: not pinned)
//! ```
//!
//! The bridge runs like the logger: after it in the start order, without a real-time
//! priority, never critical and never restarted — a live view that stops must not stop the
//! leg. Without the section (or with `foxglove = "off"`) nothing is added.

use std::net::SocketAddr;

use serde::Deserialize;
use toml::Spanned;

use crate::source::Source;
use crate::{BinarySearch, ConfigError, ProcessConfig, RestartPolicy, RtDefaults, Wait};

/// Name of the bridge process the launcher adds.
pub const BRIDGE_NAME: &str = "bridge";

/// The value of `foxglove` that turns the live view off.
pub const OFF: &str = "off";

/// `[bridge]` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawBridge {
    /// `host:port` of the Foxglove WebSocket server, or `"off"`.
    pub foxglove: Option<Spanned<String>>,
    /// CPU to pin the added bridge to.
    pub cpu: Option<Spanned<i64>>,
}

/// `[bridge]`, validated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BridgeConfig {
    /// Where the Foxglove WebSocket server listens (`None`: off).
    pub foxglove: Option<SocketAddr>,
    /// CPU of the added bridge.
    pub cpu: Option<usize>,
}

pub(crate) fn validate_bridge(
    src: &Source<'_>,
    raw: Option<&RawBridge>,
) -> Result<Option<BridgeConfig>, ConfigError> {
    let Some(raw) = raw else { return Ok(None) };
    let foxglove = match &raw.foxglove {
        Some(v) if v.get_ref().trim() == OFF => None,
        Some(v) => Some(v.get_ref().trim().parse::<SocketAddr>().map_err(|_| {
            src.error_at(
                v.span(),
                "bridge.foxglove",
                format!(
                    "{:?} is not allowed: an IP address and port, e.g. \"127.0.0.1:8765\" (\"0.0.0.0:8765\" for every interface), or \"off\"",
                    v.get_ref()
                ),
            )
        })?),
        None => None,
    };
    let cpu = match &raw.cpu {
        Some(c) if (0..=1023).contains(c.get_ref()) => Some(*c.get_ref() as usize),
        Some(c) => {
            return Err(src.error_at(
                c.span(),
                "bridge.cpu",
                format!("{} is not allowed: a CPU number 0..=1023", c.get_ref()),
            ));
        }
        None => None,
    };
    Ok(Some(BridgeConfig { foxglove, cpu }))
}

/// The bridge process `[bridge]` adds (no real-time priority, not critical, never restarted).
pub(crate) fn bridge_process(
    src: &Source<'_>,
    bridge: &BridgeConfig,
    rt: &RtDefaults,
    binaries: &BinarySearch,
) -> Result<ProcessConfig, ConfigError> {
    let binary = binaries.resolve("stance-bridge", src.path).map_err(|m| {
        src.error(
            "bridge",
            format!("the live view: {m}; or set bridge.foxglove = \"off\""),
        )
    })?;
    Ok(ProcessConfig {
        name: BRIDGE_NAME.into(),
        role: stance_msgs::Role::Bridge,
        owns_cycle: false,
        binary,
        args: Vec::new(),
        priority: None,
        cpu: bridge.cpu,
        wait: Wait::Event,
        restart: RestartPolicy::Never,
        max_restarts: 0,
        critical: false,
        after: Vec::new(),
        lock_memory: rt.lock_memory,
        dma_latency: false,
        rt_required: false,
    })
}
