//! The bridge's two outputs, each started so that one that cannot start leaves the run
//! going without it: the Foxglove WebSocket server and the Zenoh session.

use stance_bridge::SERVER_NAME;
use stance_bridge::zenoh_out::{ZenohOut, in_config};

/// The Foxglove server, or `None` with a warning when it cannot listen (a live view that
/// cannot start must not stop the run).
pub fn foxglove_server(
    addr: std::net::SocketAddr,
    topics: usize,
    config: &str,
) -> Option<foxglove::WebSocketServerHandle> {
    match foxglove::WebSocketServer::new()
        .name(SERVER_NAME)
        .bind(addr.ip().to_string(), addr.port())
        .start_blocking()
    {
        Ok(s) => {
            tracing::info!(
                "bridge: serving {topics} topics on ws://{addr} (Foxglove: Open connection → Foxglove WebSocket)"
            );
            Some(s)
        }
        Err(e) => {
            tracing::warn!(
                "bridge: cannot serve on {addr} ({e}); bridge.foxglove in {config}: another run may hold the port, pick another with --set bridge.foxglove=127.0.0.1:<port> or turn it off with --set bridge.foxglove=off; the run goes on without a live view"
            );
            None
        }
    }
}

/// The Zenoh output of `[bridge] zenoh`, or `None` (with a warning) when its session cannot
/// open.
pub fn zenoh(
    zenoh: Option<&stance_config::ZenohConfig>,
    run_id: &str,
    declared: &[(String, stance_record::AnySample)],
    config: &str,
) -> Option<ZenohOut> {
    match zenoh {
        Some(z) => match in_config(ZenohOut::open(z, run_id, declared), config) {
            Ok(out) => {
                tracing::info!(
                    "bridge: publishing {} on Zenoh as stance/{}/<topic> ({}, listening on {:?}, connecting to {:?})",
                    z.topics.join(", "),
                    run_id,
                    z.mode.name(),
                    z.listen,
                    z.connect
                );
                Some(out)
            }
            Err(e) => {
                // Telemetry that cannot start must not stop the run.
                tracing::warn!(
                    "bridge: {e:#}; another run may hold the endpoint: pick another listen; the run goes on without Zenoh"
                );
                None
            }
        },
        None => None,
    }
}
