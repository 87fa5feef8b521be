//! The live view: a simulated set with `stance-bridge` on a free port, and WebSocket clients
//! written here from the Foxglove WebSocket protocol's published description
//! (<https://github.com/foxglove/ws-protocol/blob/main/docs/spec.md>: subprotocol
//! `foxglove.sdk.v1`, `serverInfo` and `advertise` text messages, `subscribe`, binary
//! message data = opcode 0x01, subscription id u32 LE, log time u64 LE, payload), not from
//! the `foxglove` crate the bridge uses.
//!
//! One client subscribes to every channel and reads; a second subscribes to every channel
//! and never reads (a stalled viewer). Checked against the run's own MCAP recording: every
//! topic is advertised with the recording's schema name, encodings and schema text; every
//! live message decodes, arrives in order, and is byte for byte a message of the recording
//! with the same log time, unless the logger lost that cycle and counted it (the run is in
//! real time: on a loaded machine the logger drops rather than waits); the first log time is
//! within a minute of the wall clock.

use std::collections::{BTreeMap, HashMap, HashSet};
use std::net::TcpStream;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use stance_record::{AnySample, Recording};
use stance_tests::{bin, scratch_dir};
use tungstenite::client::IntoClientRequest;
use tungstenite::stream::MaybeTlsStream;
use tungstenite::{Message, WebSocket};

type Ws = WebSocket<MaybeTlsStream<TcpStream>>;

/// The topics every simulated set publishes (stance-msgs).
const TOPICS: [&str; 7] = [
    "sensors/raw",
    "state",
    "force",
    "command",
    "diag/controller",
    "sim/truth",
    "health",
];

/// A port nobody listens on now.
fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

/// Connects with the Foxglove subprotocol, retrying while the bridge starts.
fn connect(port: u16, run: &mut Child) -> Ws {
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        let mut req = format!("ws://127.0.0.1:{port}")
            .into_client_request()
            .unwrap();
        req.headers_mut()
            .insert("Sec-WebSocket-Protocol", "foxglove.sdk.v1".parse().unwrap());
        match tungstenite::connect(req) {
            Ok((ws, resp)) => {
                let proto = resp.headers().get("Sec-WebSocket-Protocol").cloned();
                assert_eq!(
                    proto.as_ref().and_then(|p| p.to_str().ok()),
                    Some("foxglove.sdk.v1")
                );
                if let MaybeTlsStream::Plain(s) = ws.get_ref() {
                    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
                }
                return ws;
            }
            Err(e) => {
                assert!(
                    run.try_wait().unwrap().is_none(),
                    "the run ended before its bridge accepted a connection ({e})"
                );
                assert!(Instant::now() < deadline, "no bridge on port {port}: {e}");
                std::thread::sleep(Duration::from_millis(100));
            }
        }
    }
}

/// An advertised channel.
#[derive(Debug, Clone)]
struct Advertised {
    id: u64,
    encoding: String,
    schema_name: String,
    schema: String,
    schema_encoding: String,
}

/// Reads text messages until every topic of [`TOPICS`] is advertised.
fn advertised(ws: &mut Ws) -> BTreeMap<String, Advertised> {
    let mut channels = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while !TOPICS.iter().all(|t| channels.contains_key(*t)) {
        assert!(Instant::now() < deadline, "advertised only {channels:?}");
        let Message::Text(text) = ws.read().unwrap() else {
            continue;
        };
        let v: serde_json::Value = serde_json::from_str(&text).unwrap();
        if v["op"] != "advertise" {
            continue;
        }
        for c in v["channels"].as_array().unwrap() {
            let s = |k: &str| c[k].as_str().unwrap_or_default().to_owned();
            channels.insert(
                s("topic"),
                Advertised {
                    id: c["id"].as_u64().unwrap(),
                    encoding: s("encoding"),
                    schema_name: s("schemaName"),
                    schema: s("schema"),
                    schema_encoding: s("schemaEncoding"),
                },
            );
        }
    }
    channels
}

/// Subscribes to every channel, subscription id = index + 1; returns id → topic.
fn subscribe_all(ws: &mut Ws, channels: &BTreeMap<String, Advertised>) -> HashMap<u32, String> {
    let subs: Vec<serde_json::Value> = channels
        .values()
        .enumerate()
        .map(|(i, c)| serde_json::json!({"id": i + 1, "channelId": c.id}))
        .collect();
    ws.send(Message::Text(
        serde_json::json!({"op": "subscribe", "subscriptions": subs})
            .to_string()
            .into(),
    ))
    .unwrap();
    channels
        .keys()
        .enumerate()
        .map(|(i, t)| (i as u32 + 1, t.clone()))
        .collect()
}

/// One live message.
#[derive(Debug, Clone)]
struct Live {
    log_time: u64,
    payload: Vec<u8>,
    sample: AnySample,
}

#[test]
fn a_websocket_client_gets_every_topic_with_the_recordings_schemas_and_messages() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("bridge");
    let mcap = dir.join("live.mcap");
    let port = free_port();
    let mut run = Command::new(bin("stance"))
        .args([
            "run",
            concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml"),
        ])
        .args(["--duration", "10"])
        .args(["--set", &format!("bridge.foxglove=\"127.0.0.1:{port}\"")])
        .args([
            "--set",
            &format!("record.out={:?}", mcap.display().to_string()),
        ])
        .args(["--run-id", &format!("bridge{}", std::process::id())])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut ws = connect(port, &mut run);
    let channels = advertised(&mut ws);
    let by_sub = subscribe_all(&mut ws, &channels);
    // A viewer that subscribes and never reads.
    let mut stalled = connect(port, &mut run);
    let stalled_channels = advertised(&mut stalled);
    let _ = subscribe_all(&mut stalled, &stalled_channels);

    let mut live: BTreeMap<String, Vec<Live>> = BTreeMap::new();
    let deadline = Instant::now() + Duration::from_secs(20);
    while TOPICS
        .iter()
        .any(|t| live.get(*t).map_or(0, |v| v.len()) < 500)
    {
        assert!(
            Instant::now() < deadline,
            "in 20 s: {:?}",
            live.iter().map(|(t, v)| (t, v.len())).collect::<Vec<_>>()
        );
        let Message::Binary(data) = ws.read().unwrap() else {
            continue;
        };
        assert_eq!(data[0], 0x01, "binary opcode");
        let sub = u32::from_le_bytes(data[1..5].try_into().unwrap());
        let log_time = u64::from_le_bytes(data[5..13].try_into().unwrap());
        let topic = by_sub[&sub].clone();
        let payload = data[13..].to_vec();
        let sample = AnySample::decode(&channels[&topic].schema_name, &payload)
            .unwrap_or_else(|e| panic!("{topic}: {e}"));
        live.entry(topic).or_default().push(Live {
            log_time,
            payload,
            sample,
        });
    }
    drop(ws);
    drop(stalled);
    let out = run.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}\n{stderr}", out.status);
    assert!(
        stderr.contains("samples taken,") && stderr.contains("served to viewers"),
        "the bridge's last line is missing:\n{stderr}"
    );

    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let rec =
        Recording::read(std::io::BufReader::new(std::fs::File::open(&mcap).unwrap())).unwrap();
    for topic in TOPICS {
        let adv = &channels[topic];
        let ch = &rec.channels[topic];
        assert_eq!(adv.encoding, ch.message_encoding, "{topic}");
        assert_eq!(adv.schema_name, ch.schema_name, "{topic}");
        assert_eq!(adv.schema_encoding, ch.schema_encoding, "{topic}");
        assert_eq!(
            adv.schema.as_bytes(),
            &ch.schema[..],
            "{topic}: schema text"
        );

        let msgs = &live[topic];
        let first = msgs[0].log_time;
        assert!(
            now.abs_diff(first) < 60_000_000_000,
            "{topic}: first log time {first}, now {now}"
        );
        // In order: per publisher (health has one per process, whose seq is its last cycle
        // and may repeat), publish times strictly increasing; on the cycle's topics the
        // cycle number too.
        let mut last: HashMap<(u32, u32), (u64, u64)> = HashMap::new();
        for m in msgs {
            let h = m.sample.header();
            if let Some((seq, t)) = last.insert((h.source, h.instance), (h.seq, h.publish_ns)) {
                assert!(
                    h.publish_ns > t,
                    "{topic}: published at {} after {t}",
                    h.publish_ns
                );
                if topic != "health" {
                    assert!(h.seq > seq, "{topic}: seq {} after {seq}", h.seq);
                }
            }
        }
        // Byte for byte in the recording, at the same log time.
        let recorded: HashSet<(u64, &[u8])> = rec.messages[topic]
            .iter()
            .map(|m| (m.log_time, &m.data[..]))
            .collect();
        // A live message the recording lacks must be one the logger lost and counted (in
        // real time on a loaded machine it drops rather than waits): no message of its
        // publisher and cycle in the file, and no more of them than the file's `drops` record
        // says for the topic (health's losses are not counted, so none is allowed there).
        let cycles: HashSet<(u32, u32, u64)> = rec.messages[topic]
            .iter()
            .map(|m| {
                let h = *AnySample::decode(&ch.schema_name, &m.data)
                    .unwrap()
                    .header();
                (h.source, h.instance, h.seq)
            })
            .collect();
        let missing: Vec<_> = msgs
            .iter()
            .filter(|m| !recorded.contains(&(m.log_time, &m.payload[..])))
            .collect();
        for m in &missing {
            let h = m.sample.header();
            assert!(
                !cycles.contains(&(h.source, h.instance, h.seq)),
                "{topic}: live message of cycle {} differs from the recording's",
                h.seq
            );
        }
        let dropped: usize = rec
            .metadata("drops")
            .and_then(|d| d.get(topic))
            .map_or(0, |n| n.parse().unwrap());
        let allowed = if topic == "health" { 0 } else { dropped };
        assert!(
            missing.len() <= allowed,
            "{topic}: {} of {} live messages are not in the recording, which counts {dropped} lost",
            missing.len(),
            msgs.len()
        );
    }
}

/// The schema text of `topic`'s type, as the bridge advertises it.
fn schema_of_topic(topic: &str) -> serde_json::Value {
    use stance_msgs::{Command, ControllerDiag, Force, Health, SensorsRaw, SimTruth, State};
    let like: AnySample = match topic {
        "sensors/raw" => SensorsRaw::default().into(),
        "state" => State::default().into(),
        "force" => Force::default().into(),
        "command" => Command::default().into(),
        "diag/controller" => ControllerDiag::default().into(),
        "sim/truth" => SimTruth::default().into(),
        "health" => Health::default().into(),
        other => panic!("the layout names topic {other:?}, which stance does not publish"),
    };
    serde_json::from_slice(&like.schema_json().unwrap()).unwrap()
}

/// Follows `field.sub[3].x` through a JSON Schema; panics naming what is missing.
fn resolve(schema: &serde_json::Value, path: &str, whole: &str) {
    let mut at = schema;
    for part in path.split('.') {
        let (name, index) = match part.split_once('[') {
            Some((n, i)) => (n, Some(i.trim_end_matches(']').parse::<u64>().unwrap())),
            None => (part, None),
        };
        at = at["properties"]
            .get(name)
            .unwrap_or_else(|| panic!("{whole}: no field {name:?}"));
        if let Some(i) = index {
            let len = at["maxItems"]
                .as_u64()
                .unwrap_or_else(|| panic!("{whole}: {name} is not an array"));
            assert!(i < len, "{whole}: index {i} past {name}'s {len} items");
            at = &at["items"];
        }
    }
    assert!(
        at.get("properties").is_none(),
        "{whole}: names a structure, not a number"
    );
}

#[test]
fn every_path_of_the_shipped_foxglove_layout_names_a_published_field() {
    let _machine = stance_tests::machine::shared();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../config/foxglove-layout.json"
    ))
    .unwrap();
    let layout: serde_json::Value = serde_json::from_str(&text).unwrap();
    let panels = layout["configById"].as_object().unwrap();
    let mut n = 0;
    for (id, panel) in panels {
        for p in panel["paths"].as_array().unwrap_or(&Vec::new()) {
            let path = p["value"].as_str().unwrap();
            // topic, then an optional `{field==value}` filter, then `.field…`.
            let split = path.find(['.', '{']).unwrap();
            let (topic, mut rest) = path.split_at(split);
            let schema = schema_of_topic(topic);
            if let Some(filter) = rest.strip_prefix('{') {
                let (cond, after) = filter.split_once('}').unwrap();
                let (field, value) = cond.split_once("==").unwrap();
                value
                    .parse::<u64>()
                    .unwrap_or_else(|_| panic!("{path}: filter value"));
                resolve(&schema, field, path);
                rest = after;
            }
            resolve(&schema, rest.strip_prefix('.').unwrap(), path);
            n += 1;
        }
        assert!(
            layout["layout"].to_string().contains(&format!("\"{id}\"")),
            "panel {id} is not placed in the layout"
        );
    }
    assert!(n >= 15, "{n} paths");
}

#[test]
fn a_zenoh_subscriber_in_another_process_gets_the_topics_it_asked_for_in_order() {
    let _machine = stance_tests::machine::shared();
    let port = free_port();
    let run_id = format!("zenoh{}", std::process::id());
    let endpoint = format!("tcp/127.0.0.1:{port}");
    let run = Command::new(bin("stance"))
        .args([
            "run",
            concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml"),
        ])
        .args(["--duration", "30", "--run-id", &run_id])
        .args([
            "--set",
            "record.enabled=false",
            "--set",
            "bridge.foxglove=off",
        ])
        .args([
            "--set",
            &format!(
                "bridge.zenoh={{ listen = \"{endpoint}\", topics = [\"state\", \"command\"] }}"
            ),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let run_pid = run.id();
    let echo = |topic: &str, count: &str| {
        let out = Command::new(bin("stance"))
            .args(["echo", topic, "--zenoh", "--connect", &endpoint])
            .args(["--run-id", &run_id, "--count", count])
            .output()
            .unwrap();
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    // The bridge comes up with the set: retry until the subscriber gets its samples.
    let deadline = Instant::now() + Duration::from_secs(25);
    let (stdout, stderr) = loop {
        let (code, stdout, stderr) = echo("state", "300");
        if code == 0 {
            break (stdout, stderr);
        }
        assert!(Instant::now() < deadline, "{code}: {stderr}");
        std::thread::sleep(Duration::from_millis(300));
    };
    let seqs: Vec<u64> = stdout
        .lines()
        .map(|l| {
            let s: stance_msgs::State = stance_record::decode(l.as_bytes()).unwrap();
            s.header.seq
        })
        .collect();
    assert_eq!(seqs.len(), 300, "{stderr}");
    assert!(
        seqs.windows(2).all(|w| w[1] > w[0]),
        "out of order: {seqs:?}"
    );
    // What the subscriber says it lost is what is missing between the numbers it printed.
    let gaps: u64 = seqs.windows(2).map(|w| w[1] - w[0] - 1).sum();
    assert!(
        stderr.contains(&format!(
            "300 samples printed of 300 received on stance/{run_id}/state, {gaps} lost"
        )),
        "{stderr}"
    );
    // A topic the bridge was not asked to publish never arrives.
    let (code, _, stderr) = echo("force", "1");
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("no sample on stance/"), "{stderr}");

    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(run_pid as i32, libc::SIGTERM) };
    let out = run.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}\n{stderr}", out.status);
    let line = stderr
        .lines()
        .find(|l| l.contains("published on Zenoh"))
        .unwrap_or_else(|| panic!("no bridge summary line:\n{stderr}"));
    assert!(!line.contains(" 0 published on Zenoh"), "{line}");
}
