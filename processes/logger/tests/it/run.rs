//! The real logger under `stance run` with the real simulated plant.
//!
//! - A lockstep run (`config/log-test.toml`, 400 cycles) read back: every topic sim-plant
//!   publishes has every cycle from 0 to 399, every message validates against its channel's
//!   JSON Schema (the `jsonschema` crate, an independent validator), the counts agree with the
//!   file's own statistics record (written by the mcap crate), no drops are recorded, and the
//!   configuration and versions are in the file.
//! - The logger killed with SIGKILL mid-run: the file, never finished, reads up to its last
//!   closed chunk, and every recovered message is well formed.
//!
//! The binaries of the other packages (`stance`, `stance-sim-plant`) must be built:
//! `cargo build --workspace --bins` (or `cargo test --workspace`).

use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use serde_json::Value;
use stance_msgs::{Health, Role, SensorsRaw, SimTruth, topic};
use stance_record::{RawMessage, Recording};

/// The directory cargo puts the workspace binaries in.
fn bin(name: &str) -> PathBuf {
    let exe = std::env::current_exe().unwrap();
    let p = exe.parent().unwrap().parent().unwrap().join(name);
    assert!(
        p.exists(),
        "{} is not built: run `cargo build --workspace --bins` first",
        p.display()
    );
    p
}

fn scratch(test: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("stance-logger-{test}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../config")
}

fn stance(cwd: &Path, args: &[&str]) -> Command {
    // The logger comes from this package's build, the launcher finds it beside itself.
    assert_eq!(
        Path::new(env!("CARGO_BIN_EXE_stance-logger")).parent(),
        bin("stance").parent()
    );
    let _ = bin("stance-sim-plant");
    let mut c = Command::new(bin("stance"));
    c.args(args)
        .current_dir(cwd)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn finish(child: Child) -> (Option<i32>, String) {
    let out = child.wait_with_output().unwrap();
    let text = format!(
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    (out.status.code(), text)
}

/// Validates every message on every channel against the channel's schema.
fn validate_all(rec: &Recording) {
    for (topic, ch) in &rec.channels {
        assert_eq!(ch.message_encoding, "json");
        assert_eq!(ch.schema_encoding, "jsonschema");
        let schema: Value = serde_json::from_slice(&ch.schema).unwrap();
        let v = jsonschema::validator_for(&schema).unwrap();
        for m in rec.raw(topic) {
            let doc: Value = serde_json::from_slice(&m.data).unwrap();
            if let Err(e) = v.validate(&doc) {
                panic!("{topic}: message {} does not validate: {e}", m.sequence);
            }
            m.decode_any().unwrap();
        }
    }
}

fn seqs(msgs: &[RawMessage]) -> Vec<u64> {
    msgs.iter()
        .map(|m| m.decode_any().unwrap().header().seq)
        .collect()
}

#[test]
fn a_lockstep_run_is_recorded_without_a_gap() {
    let dir = scratch("lockstep");
    let run_id = format!("logtest{}", std::process::id());
    let cfg = config_dir().join("log-test.toml");
    let child = stance(&dir, &["run", cfg.to_str().unwrap(), "--run-id", &run_id])
        .spawn()
        .unwrap();
    let (_code, out) = finish(child);
    let path = dir.join("runs").join(format!("{run_id}.mcap"));
    assert!(path.exists(), "no {}:\n{out}", path.display());
    assert!(
        out.contains(&path.display().to_string()),
        "the log names the file:\n{out}"
    );
    let bytes = std::fs::read(&path).unwrap();
    let rec = Recording::read(Cursor::new(&bytes)).unwrap();
    assert!(rec.complete, "{:?}\n{out}", rec.stopped_by);

    // 0.4 s of 1 ms cycles, from the configuration.
    let n = 400u64;
    let every: Vec<u64> = (0..n).collect();
    assert_eq!(
        seqs(rec.raw(topic::SENSORS_RAW)),
        every,
        "sensors/raw\n{out}"
    );
    assert_eq!(seqs(rec.raw(topic::SIM_TRUTH)), every, "sim/truth");
    let raw = rec.samples::<SensorsRaw>().unwrap();
    let truth = rec.samples::<SimTruth>().unwrap();
    for (r, t) in raw.iter().zip(&truth) {
        assert_eq!(r.sample.header.role(), Some(Role::SimPlant));
        assert_eq!(r.sample.header.origin_ns, t.sample.header.origin_ns);
        assert!(
            r.log_time <= t.log_time,
            "truth is published after the sensors"
        );
    }
    assert!(raw.windows(2).all(|w| w[0].log_time <= w[1].log_time));

    // One time base: log and publish times are the monotonic stamps plus the run's offset
    // (the launcher's, stored in the file), so the first message is a date within a minute
    // of now, and the samples keep their monotonic stamps.
    let base = rec.metadata("time_base").expect("time_base metadata");
    assert_eq!(base["source"], "run", "the launcher's offset: {base:?}");
    let offset: i64 = base["unix_minus_monotonic_ns"].parse().unwrap();
    for m in &raw {
        let h = &m.sample.header;
        assert_eq!(m.log_time as i128, h.publish_ns as i128 + offset as i128);
        assert_eq!(m.publish_time as i128, h.origin_ns as i128 + offset as i128);
    }
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_nanos() as u64;
    let first = raw[0].log_time;
    assert!(
        now.abs_diff(first) < 60_000_000_000,
        "first message at {first} ns, now {now} ns since 1970"
    );

    // Health: the plant's heartbeats in cycle order, the last one counting every cycle.
    let health = rec.samples::<Health>().unwrap();
    let plant: Vec<&Health> = health
        .iter()
        .map(|h| &h.sample)
        .filter(|h| h.header.role() == Some(Role::SimPlant))
        .collect();
    assert!(plant.windows(2).all(|w| w[0].header.seq <= w[1].header.seq));
    assert_eq!(plant.last().unwrap().cycles, n);
    assert!(
        health
            .iter()
            .any(|h| h.sample.header.role() == Some(Role::Logger)),
        "the logger records its own health"
    );

    validate_all(&rec);

    // The file's statistics record (the mcap crate's own count) agrees with what was read.
    let summary = mcap::Summary::read(&bytes).unwrap().expect("a summary");
    let stats = summary.stats.expect("statistics");
    let mut by_topic = BTreeMap::new();
    for (id, count) in &stats.channel_message_counts {
        by_topic.insert(summary.channels[id].topic.clone(), *count);
    }
    for (t, list) in &rec.messages {
        assert_eq!(by_topic[t], list.len() as u64, "{t}");
    }
    assert!(
        summary.channels.values().any(|c| c.topic == topic::STATE),
        "declared although nothing was published on it"
    );
    assert_eq!(by_topic.get(topic::STATE), None);

    let drops = rec.metadata("drops").expect("drops metadata");
    assert!(drops.values().all(|v| v == "0"), "{drops:?}");
    assert_eq!(drops.len(), 7, "every topic of the run: {drops:?}");
    assert_eq!(
        rec.metadata("versions").unwrap()["stance"],
        env!("CARGO_PKG_VERSION")
    );
    assert_eq!(rec.metadata("run").unwrap()["run_id"], run_id);
    let config = rec.attachment("log-test.toml").expect("config attachment");
    assert_eq!(config.data, std::fs::read(&cfg).unwrap());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The pid of this run's logger, found by its unique run id on its command line.
fn logger_pid(run_id: &str) -> Option<i32> {
    for entry in std::fs::read_dir("/proc").ok()? {
        let entry = entry.ok()?;
        let Ok(pid) = entry.file_name().to_string_lossy().parse::<i32>() else {
            continue;
        };
        let Ok(cmd) = std::fs::read(entry.path().join("cmdline")) else {
            continue;
        };
        let args: Vec<String> = cmd
            .split(|&b| b == 0)
            .map(|a| String::from_utf8_lossy(a).into_owned())
            .collect();
        let is_logger = args.first().is_some_and(|a| a.ends_with("stance-logger"));
        if is_logger && args.iter().any(|a| a == run_id) {
            return Some(pid);
        }
    }
    None
}

#[test]
fn a_logger_killed_with_sigkill_leaves_a_file_the_launcher_repairs_to_its_last_chunk() {
    let dir = scratch("sigkill");
    let run_id = format!("logkill{}", std::process::id());
    let root = config_dir();
    let out = dir.join("killed.mcap");
    let cfg = dir.join("kill.toml");
    std::fs::write(
        &cfg,
        format!(
            r#"
[run]
name = "log-kill"

[loop]
period_us = 1000

[launcher]
startup_timeout_ms = 20000
shutdown_timeout_ms = 3000

[rt]
lock_memory = false
dma_latency = false

[sim]
clock = "realtime"
model = "{}"
gait = "{}"

[[process]]
name = "logger"
role = "logger"
binary = "{}"
args = ["--out", "{}"]
critical = false
restart = "never"
wait = "event"

[[process]]
name = "plant"
role = "sim-plant"
binary = "{}"
after = ["logger"]
wait = "event"
"#,
            root.join("model/prosthesis.urdf").display(),
            root.join("gait/winter_gait_angles.csv").display(),
            env!("CARGO_BIN_EXE_stance-logger"),
            out.display(),
            bin("stance-sim-plant").display(),
        ),
    )
    .unwrap();
    let child = stance(
        &dir,
        &[
            "run",
            cfg.to_str().unwrap(),
            "--run-id",
            &run_id,
            "--duration",
            "30",
        ],
    )
    .spawn()
    .unwrap();
    // Once the logger has its file, let it record for more than three chunk periods.
    let start = Instant::now();
    let pid = loop {
        if let Some(pid) = logger_pid(&run_id)
            && out.exists()
        {
            break pid;
        }
        assert!(start.elapsed() < Duration::from_secs(25), "no logger found");
        std::thread::sleep(Duration::from_millis(50));
    };
    std::thread::sleep(Duration::from_millis(3500));
    // SAFETY: kill(2) on a pid this test's launcher started.
    assert_eq!(unsafe { libc::kill(pid, libc::SIGKILL) }, 0);
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: as above, the launcher this test started.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let (_code, text) = finish(child);

    let bytes = std::fs::read(&out).unwrap();
    let rec = Recording::read(Cursor::new(&bytes)).unwrap();
    // The logger left no footer; the launcher repaired the file when the run ended.
    assert!(rec.complete, "repaired: a footer\n{text}");
    let recovery = rec
        .metadata(stance_record::RECOVERY_RECORD)
        .expect("the repair's record");
    assert!(recovery["cause"].contains("SIGKILL"), "{recovery:?}");
    assert!(text.contains("ENDED EARLY"), "{text}");
    let raw = seqs(rec.raw(topic::SENSORS_RAW));
    assert!(
        raw.len() >= 1000,
        "over a second of 1 kHz cycles recovered, got {}\n{text}",
        raw.len()
    );
    // Recovered from closed chunks: consecutive cycles, no hole in the middle.
    assert!(raw.windows(2).all(|w| w[1] == w[0] + 1), "{raw:?}");
    validate_all(&rec);
    assert!(rec.attachment("kill.toml").is_some());
    assert!(rec.metadata("drops").is_none(), "written only at the end");
    let _ = std::fs::remove_dir_all(&dir);
}
