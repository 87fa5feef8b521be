//! The Zenoh publisher: the selected topics on a Zenoh session as `stance/<run-id>/<topic>`,
//! each sample the recording's JSON with encoding `application/json;stance.<Type>`. Zenoh's
//! `put` drops under congestion instead of waiting (its default for puts), and it runs on
//! its own thread fed by a bounded queue, so a slow network never reaches the reader.

use anyhow::Context;
use crossbeam::channel::Receiver;
use stance_config::ZenohConfig;
use stance_record::AnySample;
use zenoh::Wait;
use zenoh::bytes::Encoding;
use zenoh::pubsub::Publisher;

/// The session and one publisher per selected topic, indexed like the taps' topics.
pub struct ZenohOut {
    // Kept open for the publishers' lifetime.
    _session: zenoh::Session,
    publishers: Vec<Option<Publisher<'static>>>,
}

impl core::fmt::Debug for ZenohOut {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("ZenohOut")
            .field(
                "topics",
                &self.publishers.iter().filter(|p| p.is_some()).count(),
            )
            .finish()
    }
}

/// The Zenoh configuration of `cfg`: its mode and endpoints, multicast scouting off.
pub fn session_config(cfg: &ZenohConfig) -> anyhow::Result<zenoh::Config> {
    let mut config = zenoh::Config::default();
    let set = |config: &mut zenoh::Config, key: &str, value: serde_json::Value| {
        config
            .insert_json5(key, &value.to_string())
            .map_err(|e| anyhow::anyhow!("zenoh configuration {key} = {value}: {e}"))
    };
    set(&mut config, "mode", cfg.mode.name().into())?;
    set(&mut config, "listen/endpoints", cfg.listen.clone().into())?;
    // An endpoint that cannot be listened on fails the open (the bridge then says so),
    // instead of a session that nobody can reach.
    set(&mut config, "listen/exit_on_failure", true.into())?;
    set(&mut config, "connect/endpoints", cfg.connect.clone().into())?;
    set(&mut config, "scouting/multicast/enabled", false.into())?;
    Ok(config)
}

impl ZenohOut {
    /// Opens the session and declares a publisher for each topic of `declared` that `cfg`
    /// selects.
    pub fn open(
        cfg: &ZenohConfig,
        run_id: &str,
        declared: &[(String, AnySample)],
    ) -> anyhow::Result<Self> {
        let session = zenoh::open(session_config(cfg)?).wait().map_err(|e| {
            anyhow::anyhow!("opening the Zenoh session (listen {:?}): {e}", cfg.listen)
        })?;
        let mut publishers = Vec::with_capacity(declared.len());
        for (topic, like) in declared {
            if !cfg.topics.contains(topic) {
                publishers.push(None);
                continue;
            }
            let key = stance_config::bridge::zenoh_key(run_id, topic);
            let publisher = session
                .declare_publisher(key.clone())
                .encoding(Encoding::APPLICATION_JSON.with_schema(like.schema_name()))
                .wait()
                .map_err(|e| anyhow::anyhow!("declaring the Zenoh publisher {key}: {e}"))?;
            publishers.push(Some(publisher));
        }
        Ok(Self {
            _session: session,
            publishers,
        })
    }

    /// Which taps' topics are published.
    pub fn selected(&self) -> Vec<bool> {
        self.publishers.iter().map(Option::is_some).collect()
    }

    /// Publishes what arrives on `rx` until the reader is gone. Returns (published, failed).
    pub fn forward(&self, rx: &Receiver<(u16, AnySample)>) -> (u64, u64) {
        let (mut published, mut failed) = (0, 0);
        while let Ok((i, sample)) = rx.recv() {
            let Some(Some(publisher)) = self.publishers.get(usize::from(i)) else {
                continue;
            };
            let mut buf = Vec::with_capacity(1024);
            let sent = sample.encode_json(&mut buf).is_ok() && publisher.put(buf).wait().is_ok();
            if sent {
                published += 1;
            } else {
                failed += 1;
            }
        }
        (published, failed)
    }
}

/// Context for an error of the Zenoh side, naming the field to change.
pub fn in_config<T>(r: anyhow::Result<T>, config: &str) -> anyhow::Result<T> {
    r.with_context(|| format!("bridge.zenoh in {config}"))
}
