//! `[bridge]`: the live view and the telemetry to other machines. With `foxglove` or `zenoh`
//! set, the launcher starts `stance-bridge`, which serves every topic of the run over the
//! Foxglove WebSocket protocol and publishes the selected topics on a Zenoh session as
//! `stance/<run-id>/<topic>` (JSON, the recording's encoding).
//!
//! ```toml
//! [bridge]
//! foxglove = "127.0.0.1:8765"   # host:port to listen on; "off" for none
//! zenoh = { mode = "peer", listen = "tcp/127.0.0.1:7447", topics = ["state", "command"] }
//! cpu = 1                       # optional: pin the bridge (default: not pinned)
//! ```
//!
//! `zenoh`: `mode` `peer` (default) or `client`; `listen` the endpoint other machines connect
//! to (default `tcp/127.0.0.1:7447`; `tcp/0.0.0.0:7447` for every interface), `connect`
//! endpoints to connect to (a router or another peer), `topics` the topics to publish
//! (default all). Multicast scouting is off: peers find each other through the endpoints.
//! This build has the TCP transport only.
//!
//! The bridge runs like the logger: after it in the start order, without a real-time
//! priority, never critical and never restarted — a live view that stops must not stop the
//! leg. Without the section (or with `foxglove = "off"` and no `zenoh`) nothing is added.

use std::net::SocketAddr;

use serde::Deserialize;
use toml::Spanned;

use crate::source::Source;
use crate::{BinarySearch, ConfigError, ProcessConfig, RtDefaults};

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
    /// The Zenoh publisher.
    pub zenoh: Option<Spanned<RawZenoh>>,
    /// CPU to pin the added bridge to.
    pub cpu: Option<Spanned<i64>>,
}

/// `[bridge] zenoh` as written.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawZenoh {
    /// `peer` or `client`.
    pub mode: Option<Spanned<String>>,
    /// The endpoint to listen on.
    pub listen: Option<Spanned<String>>,
    /// Endpoints to connect to.
    pub connect: Option<Vec<Spanned<String>>>,
    /// Topics to publish.
    pub topics: Option<Vec<Spanned<String>>>,
}

/// How the bridge's Zenoh session takes part in the network.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ZenohMode {
    /// A peer: talks to other peers directly.
    Peer,
    /// A client: goes through the router it connects to.
    Client,
}

impl ZenohMode {
    /// The name Zenoh's configuration uses.
    pub fn name(self) -> &'static str {
        match self {
            ZenohMode::Peer => "peer",
            ZenohMode::Client => "client",
        }
    }
}

/// `[bridge] zenoh`, validated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ZenohConfig {
    /// Peer or client.
    pub mode: ZenohMode,
    /// Endpoints to listen on (`tcp/<ip>:<port>`).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Topics published, as `stance/<run-id>/<topic>`.
    pub topics: Vec<String>,
}

/// The endpoint the bridge listens on when `listen` is not written.
pub const DEFAULT_ZENOH_LISTEN: &str = "tcp/127.0.0.1:7447";

/// The Zenoh key of `topic` in run `run_id`.
pub fn zenoh_key(run_id: &str, topic: &str) -> String {
    format!("stance/{run_id}/{topic}")
}

/// The topics a bridge can publish (`can/<bus>` besides).
const KNOWN_TOPICS: [&str; 7] = [
    stance_msgs::topic::SENSORS_RAW,
    stance_msgs::topic::STATE,
    stance_msgs::topic::FORCE,
    stance_msgs::topic::COMMAND,
    stance_msgs::topic::DIAG_CONTROLLER,
    stance_msgs::topic::SIM_TRUTH,
    stance_msgs::topic::HEALTH,
];

/// `[bridge]`, validated.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct BridgeConfig {
    /// Where the Foxglove WebSocket server listens (`None`: off).
    pub foxglove: Option<SocketAddr>,
    /// The Zenoh publisher (`None`: off).
    pub zenoh: Option<ZenohConfig>,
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
    let cpu = crate::record::cpu_field(src, raw.cpu.as_ref(), "bridge.cpu")?;
    let zenoh = raw
        .zenoh
        .as_ref()
        .map(|z| validate_zenoh(src, z))
        .transpose()?;
    Ok(Some(BridgeConfig {
        foxglove,
        zenoh,
        cpu,
    }))
}

impl BridgeConfig {
    /// Whether the bridge has anything to do.
    pub fn is_on(&self) -> bool {
        self.foxglove.is_some() || self.zenoh.is_some()
    }
}

fn endpoint(src: &Source<'_>, v: &Spanned<String>, field: &str) -> Result<String, ConfigError> {
    let text = v.get_ref().trim();
    match text.strip_prefix("tcp/").map(str::parse::<SocketAddr>) {
        Some(Ok(_)) => Ok(text.to_owned()),
        _ => Err(src.error_at(
            v.span(),
            field,
            format!(
                "{text:?} is not allowed: a TCP endpoint tcp/<ip>:<port>, e.g. {DEFAULT_ZENOH_LISTEN:?} (this build has Zenoh's TCP transport only)"
            ),
        )),
    }
}

fn validate_zenoh(src: &Source<'_>, z: &Spanned<RawZenoh>) -> Result<ZenohConfig, ConfigError> {
    let raw = z.get_ref();
    let mode = match raw.mode.as_ref() {
        None => ZenohMode::Peer,
        Some(m) => match m.get_ref().as_str() {
            "peer" => ZenohMode::Peer,
            "client" => ZenohMode::Client,
            other => {
                return Err(src.error_at(
                    m.span(),
                    "bridge.zenoh.mode",
                    format!("{other:?} is not allowed: \"peer\" or \"client\""),
                ));
            }
        },
    };
    let connect = raw
        .connect
        .iter()
        .flatten()
        .map(|c| endpoint(src, c, "bridge.zenoh.connect"))
        .collect::<Result<Vec<_>, _>>()?;
    let listen = match (&raw.listen, mode) {
        (Some(l), _) => vec![endpoint(src, l, "bridge.zenoh.listen")?],
        (None, ZenohMode::Peer) => vec![DEFAULT_ZENOH_LISTEN.to_owned()],
        (None, ZenohMode::Client) => Vec::new(),
    };
    if mode == ZenohMode::Client && connect.is_empty() {
        return Err(src.error_at(
            z.span(),
            "bridge.zenoh.connect",
            "a client needs the router to connect to: connect = [\"tcp/<ip>:<port>\"], or mode = \"peer\"",
        ));
    }
    let topics = match &raw.topics {
        None => KNOWN_TOPICS.iter().map(|t| (*t).to_owned()).collect(),
        Some(list) => {
            let mut topics = Vec::with_capacity(list.len());
            for t in list {
                let name = t.get_ref().trim();
                let known = KNOWN_TOPICS.contains(&name)
                    || name
                        .strip_prefix(stance_msgs::topic::CAN_PREFIX)
                        .is_some_and(|bus| !bus.is_empty());
                if !known {
                    return Err(src.error_at(
                        t.span(),
                        "bridge.zenoh.topics",
                        format!(
                            "{name:?} is not allowed: one of {}, or can/<bus>",
                            KNOWN_TOPICS.join(", ")
                        ),
                    ));
                }
                if !topics.iter().any(|x: &String| x == name) {
                    topics.push(name.to_owned());
                }
            }
            topics
        }
    };
    Ok(ZenohConfig {
        mode,
        listen,
        connect,
        topics,
    })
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
    Ok(crate::record::off_loop_process(
        BRIDGE_NAME,
        stance_msgs::Role::Bridge,
        binary,
        bridge.cpu,
        rt,
    ))
}
