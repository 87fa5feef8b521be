//! A killed logger spoils neither the loop nor the recording.
//!
//! - The main job in lockstep (deterministic, so two runs of the same seed give the same
//!   numbers) once with its logger alive to the end and once with the logger killed with
//!   SIGKILL mid-run. The killed run still completes every cycle, the launcher goes on (the
//!   logger is not critical), and the loop's outcome — cycles, deadline misses, every walking
//!   metric — is identical to the undisturbed run's.
//! - The main job in real time with the logger killed mid-run: the launcher repairs the
//!   file, which then opens with a seeking reader (the mcap crate's summary and chunk
//!   indexes; and the Python `mcap` package's `make_reader` where it is installed), holds
//!   every cycle up to one second before the kill, and the summary says it ended early.
//! - The main job in lockstep with the logger stopped (SIGSTOP) for 2.5 s as the cycle owner
//!   starts, before it has said a word to it: the owner waits, and the recording still holds
//!   every cycle (a logger starved at the start of a CI run lost its first 1 360 cycles
//!   silently, 2026-12-24).
//! - The main job in lockstep, stopped (SIGTERM to the launcher) while its logger is stopped
//!   too: the cycle owner, which is waiting for the logger, ends its run by itself instead
//!   of waiting on and being killed by the launcher 3 s later.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::{Health, Role, SimTruth};
use stance_tests::{bin, pid_of, scratch_dir};

/// Simulated seconds: long enough that the kill lands mid-run on a fast machine too.
const SIMULATED_S: u32 = 60;

/// In real time the logger is killed once the plant has run this many cycles (2.5 s of a
/// 6 s walk at 1 kHz).
const KILL_AFTER_CYCLES: u64 = 2500;

/// Waits until the plant of `run_id` reports `cycles` cycles in its health sample, or
/// `timeout` (the run's own assertions then say what went wrong).
fn wait_for_plant_cycles(run_id: &str, cycles: u64, timeout: Duration) {
    let ipc = Ipc::open(&RunId::new(run_id).unwrap(), "logger-kill-watch").unwrap();
    let mut health = ipc.subscriber::<Health>(512, WaitStrategy::Spin).unwrap();
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        while let Ok(Some(h)) = health.try_next() {
            if h.header.role() == Some(Role::SimPlant) && h.cycles >= cycles {
                return;
            }
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}

/// What a run did.
struct Ran {
    summary: serde_json::Value,
    /// CLOCK_MONOTONIC ns just before the logger was killed.
    killed_at_ns: Option<u64>,
}

/// A started `stance run` of the shipped `config/sim.toml`.
struct Started {
    child: std::process::Child,
    run_id: String,
    json: std::path::PathBuf,
    mcap: std::path::PathBuf,
}

/// Starts run `name` under `dir`, recording into `<name>.mcap` and summing up into
/// `<name>.json`: in lockstep for `lockstep_s` simulated seconds (with waits no loaded
/// machine outlasts), else 6 s in real time; `extra` are further `--set`s.
fn start(dir: &std::path::Path, name: &str, lockstep_s: Option<u32>, extra: &[&str]) -> Started {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let json = dir.join(format!("{name}.json"));
    let mcap = dir.join(format!("{name}.mcap"));
    let run_id = format!("lk{name}{}", std::process::id());
    let mut sets = match lockstep_s {
        Some(s) => vec![
            "sim.clock=lockstep".to_string(),
            format!("sim.stop_after_s={s}"),
            "controller.force_wait_us=200000".into(),
            "controller.qp.time_limit_us=1000000".into(),
        ],
        None => vec!["sim.stop_after_s=6".to_string()],
    };
    sets.push(format!("record.out={:?}", mcap.display().to_string()));
    sets.extend(extra.iter().map(|s| s.to_string()));
    let child = Command::new(bin("stance"))
        .args(["run", config, "--run-id", &run_id, "--summary-json"])
        .arg(&json)
        .args(sets.iter().flat_map(|s| ["--set", s.as_str()]))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("start stance run");
    Started {
        child,
        run_id,
        json,
        mcap,
    }
}

/// Waits for a started run, which must succeed: its summary and its standard output.
fn finished(run: Started, name: &str) -> (serde_json::Value, String) {
    let out = run.child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{name}: stance run failed: {}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let s = serde_json::from_str(&std::fs::read_to_string(&run.json).unwrap()).unwrap();
    (s, stdout)
}

fn run(dir: &std::path::Path, name: &str, kill_logger: bool, lockstep: bool) -> Ran {
    let started = start(dir, name, lockstep.then_some(SIMULATED_S), &[]);
    let run_id = started.run_id.clone();
    let mcap = started.mcap.clone();
    let mut killed = false;
    let mut killed_at_ns = None;
    if kill_logger {
        // Once the cycle owner is up and the loop walking, kill the logger.
        let end = Instant::now() + Duration::from_secs(60);
        while Instant::now() < end && pid_of("stance-sim-plant", &run_id).is_none() {
            std::thread::sleep(Duration::from_millis(5));
        }
        if lockstep {
            std::thread::sleep(Duration::from_millis(500));
        } else {
            // In real time, once the plant has walked 2.5 s: the file must then hold the
            // cycles up to 1 s before the kill (> 1000), however long the start-up took on
            // a loaded machine (a fixed sleep after the plant's start once left only 912).
            wait_for_plant_cycles(&run_id, KILL_AFTER_CYCLES, Duration::from_secs(60));
        }
        if let Some(pid) = pid_of("stance-logger", &run_id) {
            killed_at_ns = Some(stance_rt::MonotonicClock::now());
            // SAFETY: kill(2) on the logger this test's launcher started.
            killed = unsafe { libc::kill(pid, libc::SIGKILL) } == 0;
        }
        // The run must still be going, or the kill was not mid-run.
        assert!(
            pid_of("stance-sim-plant", &run_id).is_some(),
            "{name}: the run ended before the kill: make SIMULATED_S longer"
        );
    }
    let (s, stdout) = finished(started, name);
    if kill_logger {
        assert!(
            killed,
            "{name}: the logger was never found to kill\n{stdout}"
        );
        let logger = &s["processes"][0];
        assert_eq!(logger["role"], "logger");
        let exits = logger["exits"].to_string();
        assert!(
            exits.contains("SIGKILL") || exits.contains("signal 9"),
            "{name}: the logger's exit is not the kill: {exits}"
        );
        // The launcher repaired the file and says so.
        let early = &s["recording"]["ended_early"];
        assert_eq!(early["repaired"], true, "{name}: {early}");
        assert!(
            early["cause"].as_str().unwrap().contains("SIGKILL"),
            "{name}: {early}"
        );
        assert!(stdout.contains("ENDED EARLY"), "{name}: {stdout}");
    } else {
        assert!(s["recording"]["ended_early"].is_null(), "{name}");
    }
    let file = std::fs::File::open(&mcap).unwrap();
    assert!(
        stance_record::is_finished(file).unwrap(),
        "{name}: the recording has no footer"
    );
    Ran {
        summary: s,
        killed_at_ns,
    }
}

#[test]
fn a_logger_killed_mid_run_changes_nothing_in_the_loop() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("logger-kill");
    let whole = run(&dir, "whole", false, true).summary;
    let killed = run(&dir, "killed", true, true).summary;
    let cycles = u64::from(SIMULATED_S) * 1000;
    for (name, s) in [("whole", &whole), ("killed", &killed)] {
        assert_eq!(s["cycles"].as_u64(), Some(cycles), "{name}");
        assert_eq!(s["deadline_misses"], 0, "{name}");
    }
    // Same seed in lockstep: every walking metric is the same, number for number (except
    // the solver's wall-clock solve times).
    let walk = |s: &serde_json::Value| {
        let mut w = s["walk"].clone();
        let m = w.as_object_mut().expect("a walking section");
        m.remove("qp_solve_max_us");
        m.remove("qp_solve_mean_us");
        w
    };
    // The launcher's observer is an ordinary thread: on a loaded machine a free-running
    // lockstep walk can outrun its buffers, and then its metrics cover what it saw (counted).
    let missed = |s: &serde_json::Value| s["observer_missed"].as_u64().unwrap();
    if missed(&whole) == 0 && missed(&killed) == 0 {
        assert_eq!(walk(&whole), walk(&killed));
    } else {
        eprintln!(
            "observer missed {} / {} samples: walking metrics not compared",
            missed(&whole),
            missed(&killed)
        );
    }
    assert!(whole["walk"]["strides"].as_u64().unwrap() > 20);
    // The killed run's file is still readable (the logger test checks it chunk by chunk).
    let report = Command::new(bin("stance"))
        .args(["report", dir.join("killed.mcap").to_str().unwrap()])
        .output()
        .unwrap();
    assert!(
        report.status.success(),
        "{}",
        String::from_utf8_lossy(&report.stderr)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `sim/truth` through the summary and chunk indexes, as a seeking reader takes it:
/// (log time, cycle) of every message.
fn indexed_truth(file: &[u8]) -> Vec<(u64, u64)> {
    let summary = mcap::Summary::read(file)
        .expect("the summary section reads")
        .expect("the file has a summary");
    let mut out = Vec::new();
    for index in &summary.chunk_indexes {
        for m in summary.stream_chunk(file, index).unwrap() {
            let m = m.unwrap();
            if m.channel.topic == stance_msgs::topic::SIM_TRUTH {
                let t: SimTruth = stance_record::decode(&m.data).unwrap();
                out.push((m.log_time, t.header.seq));
            }
        }
    }
    out.sort_unstable();
    out
}

#[test]
fn a_logger_killed_in_a_real_time_walk_leaves_a_file_every_reader_opens() {
    let _machine = stance_tests::machine::alone();
    let dir = scratch_dir("logger-kill-rt");
    let ran = run(&dir, "rt", true, false);
    let path = dir.join("rt.mcap");
    let bytes = std::fs::read(&path).unwrap();
    // The file's times are on the run's time base (Unix epoch): the kill's monotonic time
    // moves onto it with the offset the file stores.
    let rec = stance_record::Recording::read(std::io::Cursor::new(&bytes)).unwrap();
    let offset: i64 =
        rec.metadata("time_base").expect("time_base record")["unix_minus_monotonic_ns"]
            .parse()
            .unwrap();
    let killed_at = (ran.killed_at_ns.unwrap() as i128 + offset as i128) as u64;
    let truth = indexed_truth(&bytes);
    assert!(!truth.is_empty());
    // Every cycle from the first recorded one up to one second before the kill.
    let horizon = killed_at - 1_000_000_000;
    let upto: Vec<u64> = truth
        .iter()
        .filter(|(t, _)| *t <= horizon)
        .map(|&(_, k)| k)
        .collect();
    let last = truth.last().unwrap();
    assert!(
        last.0 >= horizon,
        "the file ends {:.3} s before the kill",
        (killed_at - last.0) as f64 * 1e-9
    );
    assert!(
        upto.len() > 1000,
        "{} cycles before the horizon",
        upto.len()
    );
    let missing: Vec<u64> = upto
        .windows(2)
        .filter(|w| w[1] != w[0] + 1)
        .map(|w| w[0])
        .collect();
    assert!(
        missing.is_empty(),
        "sim/truth has gaps after cycles {missing:?}"
    );
    eprintln!(
        "kept {} sim/truth cycles; the file ends {:.3} s before the kill",
        truth.len(),
        (killed_at - last.0) as f64 * 1e-9
    );
    // The file says it ended early.
    let rec = stance_record::Recording::read(std::io::Cursor::new(&bytes)).unwrap();
    assert!(rec.complete);
    let recovery = rec.metadata(stance_record::RECOVERY_RECORD).unwrap();
    assert_eq!(recovery["ended_early"], "true");
    assert!(recovery["cause"].contains("SIGKILL"), "{recovery:?}");
    let report = Command::new(bin("stance"))
        .args(["report", path.to_str().unwrap()])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&report.stdout);
    assert!(
        report.status.success() && text.contains("ENDED EARLY"),
        "{text}"
    );
    // The Python package's standard reader, where it is installed (not by the README).
    let python = Command::new("python3")
        .args([
            "-c",
            "import sys\nfrom mcap.reader import make_reader\n\
             r = make_reader(open(sys.argv[1], 'rb'))\n\
             print(sum(1 for _ in r.iter_messages(topics=['sim/truth'])))",
        ])
        .arg(&path)
        .output();
    match python {
        Ok(out) if out.status.success() => {
            let n: usize = String::from_utf8_lossy(&out.stdout).trim().parse().unwrap();
            assert_eq!(n, truth.len(), "the Python mcap reader");
        }
        Ok(out) if String::from_utf8_lossy(&out.stderr).contains("No module named") => {
            eprintln!("python mcap package not installed: checked with the mcap crate only")
        }
        Ok(out) => panic!(
            "the Python mcap reader failed: {}",
            String::from_utf8_lossy(&out.stderr)
        ),
        Err(e) => eprintln!("no python3 ({e}): checked with the mcap crate only"),
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_logger_starved_as_the_lockstep_owner_starts_still_records_every_cycle() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("logger-starved");
    let started = start(&dir, "starved", Some(6), &["bridge.foxglove=off"]);
    let (run_id, mcap) = (started.run_id.clone(), started.mcap.clone());
    // The launcher starts the logger first and the cycle owner last: stop the logger as soon
    // as the owner exists, for longer than the owner's 1 s wait time-out.
    let end = Instant::now() + Duration::from_secs(60);
    while Instant::now() < end && pid_of("stance-sim-plant", &run_id).is_none() {
        std::thread::sleep(Duration::from_millis(1));
    }
    let logger = pid_of("stance-logger", &run_id).expect("the logger runs");
    let paused = stance_tests::Paused::pause(logger);
    std::thread::sleep(Duration::from_millis(2500));
    paused.resume();
    let (s, stdout) = finished(started, "starved");
    assert_eq!(s["cycles"], 6000, "{stdout}");
    assert_eq!(s["recording"]["dropped_samples"], 0, "{stdout}");
    assert!(s["recording"]["ended_early"].is_null(), "{stdout}");
    let report_json = dir.join("starved-report.json");
    let report = Command::new(bin("stance"))
        .args(["report", mcap.to_str().unwrap(), "--json"])
        .arg(&report_json)
        .output()
        .unwrap();
    assert!(
        report.status.success(),
        "{}",
        String::from_utf8_lossy(&report.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&report_json).unwrap()).unwrap();
    for topic in ["sensors/raw", "state", "force", "command", "sim/truth"] {
        assert_eq!(r["messages"][topic], 6000, "{topic}: {}", r["messages"]);
        assert_eq!(r["dropped"][topic], "0", "{topic}: {}", r["dropped"]);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_lockstep_owner_told_to_stop_while_its_logger_lags_exits_by_itself() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("logger-lags-at-stop");
    let started = start(&dir, "lags", Some(SIMULATED_S), &["bridge.foxglove=off"]);
    let run_id = started.run_id.clone();
    let end = Instant::now() + Duration::from_secs(60);
    while Instant::now() < end && pid_of("stance-sim-plant", &run_id).is_none() {
        std::thread::sleep(Duration::from_millis(5));
    }
    let resume = stance_tests::pause_the_logger_until_the_owner_waits(&run_id, Role::SimPlant);
    assert!(
        pid_of("stance-sim-plant", &run_id).is_some(),
        "the run ended before the stop: make SIMULATED_S longer"
    );
    // SAFETY: kill(2) on the launcher this test started.
    assert_eq!(
        unsafe { libc::kill(started.child.id() as i32, libc::SIGTERM) },
        0
    );
    // Let the logger go on once the owner is gone (the launcher stops it last).
    let cont_end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < cont_end && pid_of("stance-sim-plant", &run_id).is_some() {
        std::thread::sleep(Duration::from_millis(5));
    }
    resume.resume();
    let (s, stdout) = finished(started, "lags");
    let plant = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["role"] == "sim-plant")
        .unwrap_or_else(|| panic!("no sim-plant in the summary: {s}"));
    assert_eq!(
        plant["exits"],
        serde_json::json!(["exit status 0"]),
        "the cycle owner did not end its run by itself (killed after waiting for the stopped logger?)\n{stdout}"
    );
    assert!(
        s["reason"].as_str().unwrap_or("").contains("signal"),
        "{}\n{stdout}",
        s["reason"]
    );
    let _ = std::fs::remove_dir_all(&dir);
}
