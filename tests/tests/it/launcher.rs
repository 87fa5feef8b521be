//! `stance run` with real processes: start in order, restart per policy, stop the run when a
//! critical process dies, shut down in reverse order on SIGTERM, exit codes as documented,
//! and no process outlives the launcher — even when the launcher is killed.

use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use stance_tests::{Event, assert_all_gone, bin, events, scratch_dir, wait_for_events};

/// One `[[process]]` of a generated configuration.
struct Proc {
    name: &'static str,
    mode: &'static str,
    extra: &'static str,
}

fn proc(name: &'static str, mode: &'static str, extra: &'static str) -> Proc {
    Proc { name, mode, extra }
}

/// Writes a run configuration of test processes; returns (config path, events path).
fn write_config(dir: &Path, launcher: &str, procs: &[Proc]) -> (PathBuf, PathBuf) {
    let events = dir.join("events.log");
    let mut text = format!(
        "[run]\nname = \"it\"\n\n[loop]\nperiod_us = 1000\n\n[launcher]\n{launcher}\n\n[rt]\nlock_memory = false\ndma_latency = false\n"
    );
    for p in procs {
        text.push_str(&format!(
            "\n[[process]]\nname = \"{}\"\nrole = \"bench-relay\"\nbinary = \"{}\"\nargs = [\"--events\", \"{}\", \"--mode\", \"{}\"]\n{}\n",
            p.name,
            bin("stance-test-proc").display(),
            events.display(),
            p.mode,
            p.extra
        ));
    }
    let cfg = dir.join("run.toml");
    std::fs::write(&cfg, text).unwrap();
    (cfg, events)
}

fn stance(args: &[&str]) -> Command {
    let mut c = Command::new(bin("stance"));
    c.args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    c
}

fn finish(child: Child) -> (i32, String, String) {
    let out = child.wait_with_output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn summary(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).expect("summary json")).unwrap()
}

fn pids(ev: &[Event]) -> Vec<u32> {
    ev.iter()
        .filter(|e| e.what == "start")
        .map(|e| e.pid)
        .collect()
}

fn count(ev: &[Event], what: &str, name: &str) -> usize {
    ev.iter()
        .filter(|e| e.what == what && e.name == name)
        .count()
}

const LAUNCH: &str = "startup_timeout_ms = 20000\nshutdown_timeout_ms = 3000";

#[test]
fn starts_in_order_and_stops_in_reverse_order_on_sigterm() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("order");
    let (cfg, ev_path) = write_config(
        &dir,
        LAUNCH,
        &[
            proc("a", "normal", ""),
            proc("b", "normal", "after = [\"c\"]"),
            proc("c", "normal", ""),
        ],
    );
    let json = dir.join("summary.json");
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--summary-json",
        json.to_str().unwrap(),
    ])
    .spawn()
    .unwrap();
    let pid = child.id();
    wait_for_events(
        &ev_path,
        Duration::from_secs(30),
        "three processes running",
        |e| ["a", "b", "c"].iter().all(|n| count(e, "running", n) == 1),
    );
    std::thread::sleep(Duration::from_millis(300));
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(pid as i32, libc::SIGTERM) };
    let (code, stdout, stderr) = finish(child);
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    let ev = events(&ev_path);
    let order = |what: &str| -> Vec<String> {
        let mut v: Vec<&Event> = ev.iter().filter(|e| e.what == what).collect();
        v.sort_by_key(|e| e.t_ns);
        v.iter().map(|e| e.name.clone()).collect()
    };
    // File order a, b, c, but b is after c.
    assert_eq!(order("running"), ["a", "c", "b"]);
    // Each process is told to stop only after the one started after it has stopped.
    assert_eq!(order("stop"), ["b", "c", "a"]);
    let s = summary(&json);
    assert_eq!(s["exit_code"], 0);
    assert!(s["reason"].as_str().unwrap().contains("signal"), "{s}");
    assert!(stdout.contains("stance run summary"), "{stdout}");
    assert_all_gone(&pids(&ev), Duration::from_secs(5));
}

#[test]
fn a_crashed_child_is_restarted_per_policy_and_the_run_goes_on() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("restart");
    let (cfg, ev_path) = write_config(
        &dir,
        LAUNCH,
        &[
            proc("a", "normal", ""),
            proc(
                "b",
                "crash-once-after-ms:200",
                "restart = \"on-failure\"\nmax_restarts = 2",
            ),
        ],
    );
    let json = dir.join("summary.json");
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--duration",
        "2",
        "--summary-json",
        json.to_str().unwrap(),
    ])
    .spawn()
    .unwrap();
    let (code, stdout, stderr) = finish(child);
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    let ev = events(&ev_path);
    assert_eq!(count(&ev, "crash", "b"), 1);
    assert_eq!(count(&ev, "start", "b"), 2, "{ev:?}");
    let s = summary(&json);
    let b = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "b")
        .unwrap();
    assert_eq!(b["restarts"], 1);
    assert!(b["exits"][0].as_str().unwrap().contains("signal 6"), "{b}");
    assert!(s["reason"].as_str().unwrap().contains("duration"), "{s}");
    assert_all_gone(&pids(&ev), Duration::from_secs(5));
}

#[test]
fn a_critical_child_that_uses_up_its_restarts_stops_the_run_with_exit_code_2() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("critical");
    let (cfg, ev_path) = write_config(
        &dir,
        LAUNCH,
        &[
            proc("a", "normal", ""),
            proc(
                "b",
                "crash-after-ms:150",
                "restart = \"on-failure\"\nmax_restarts = 2\ncritical = true",
            ),
        ],
    );
    let json = dir.join("summary.json");
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--duration",
        "30",
        "--summary-json",
        json.to_str().unwrap(),
    ])
    .spawn()
    .unwrap();
    let (code, _, stderr) = finish(child);
    assert_eq!(code, 2, "stderr: {stderr}");
    assert!(
        stderr.contains("critical process \"b\"") && stderr.contains("used up its 2 restarts"),
        "{stderr}"
    );
    let ev = events(&ev_path);
    assert_eq!(
        count(&ev, "crash", "b"),
        3,
        "first run + 2 restarts: {ev:?}"
    );
    assert_eq!(
        count(&ev, "stop", "a"),
        1,
        "the rest of the set is stopped cleanly"
    );
    assert_eq!(summary(&json)["restarts"], 2);
    assert_all_gone(&pids(&ev), Duration::from_secs(5));
}

#[test]
fn a_non_critical_child_that_exits_does_not_stop_the_run() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("noncritical");
    let (cfg, ev_path) = write_config(
        &dir,
        LAUNCH,
        &[
            proc("a", "normal", ""),
            proc("b", "exit-after-ms:100:3", "critical = false"),
        ],
    );
    let json = dir.join("summary.json");
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--duration",
        "1.5",
        "--summary-json",
        json.to_str().unwrap(),
    ])
    .spawn()
    .unwrap();
    let (code, _, stderr) = finish(child);
    assert_eq!(code, 0, "stderr: {stderr}");
    let s = summary(&json);
    let b = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "b")
        .unwrap();
    assert_eq!(b["exits"][0], "exit status 3");
    assert_eq!(count(&events(&ev_path), "stop", "a"), 1);
}

#[test]
fn a_process_that_never_reports_running_fails_start_up_naming_it() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("neverready");
    let (cfg, ev_path) = write_config(
        &dir,
        "startup_timeout_ms = 1000\nshutdown_timeout_ms = 2000",
        &[
            proc("a", "normal", ""),
            proc("slowpoke", "never-ready", ""),
            proc("c", "normal", ""),
        ],
    );
    let child = stance(&["run", cfg.to_str().unwrap()]).spawn().unwrap();
    let (code, _, stderr) = finish(child);
    assert_eq!(code, 3, "stderr: {stderr}");
    assert!(
        stderr.contains("process \"slowpoke\"")
            && stderr.contains("did not report running within 1000 ms"),
        "{stderr}"
    );
    let ev = events(&ev_path);
    assert_eq!(
        count(&ev, "start", "c"),
        0,
        "nothing after the failed process is started"
    );
    assert_all_gone(&pids(&ev), Duration::from_secs(5));
}

#[test]
fn a_child_that_ignores_sigterm_is_killed_after_the_shutdown_timeout() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("ignoreterm");
    let (cfg, ev_path) = write_config(
        &dir,
        "startup_timeout_ms = 20000\nshutdown_timeout_ms = 300",
        &[proc("a", "normal", ""), proc("stubborn", "ignore-term", "")],
    );
    let json = dir.join("summary.json");
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--duration",
        "0.5",
        "--summary-json",
        json.to_str().unwrap(),
    ])
    .spawn()
    .unwrap();
    let (code, _, stderr) = finish(child);
    assert_eq!(code, 0, "stderr: {stderr}");
    let s = summary(&json);
    let p = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "stubborn")
        .unwrap();
    assert!(p["exits"][0].as_str().unwrap().contains("signal 9"), "{p}");
    assert_all_gone(&pids(&events(&ev_path)), Duration::from_secs(5));
}

#[test]
fn a_stopped_heartbeat_is_reported() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("heartbeat");
    let (cfg, _) = write_config(
        &dir,
        "startup_timeout_ms = 20000\nheartbeat_timeout_ms = 200",
        &[proc("quiet", "stop-beating-after-ms:100", "")],
    );
    let child = stance(&["run", cfg.to_str().unwrap(), "--duration", "1.2"])
        .spawn()
        .unwrap();
    let (code, _, stderr) = finish(child);
    assert_eq!(code, 0, "stderr: {stderr}");
    assert!(
        stderr.contains("process \"quiet\"") && stderr.contains("heartbeat stopped"),
        "{stderr}"
    );
}

#[test]
fn no_child_outlives_a_launcher_killed_with_sigkill() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("orphans");
    let (cfg, ev_path) = write_config(
        &dir,
        LAUNCH,
        &[proc("a", "normal", ""), proc("b", "ignore-term", "")],
    );
    let mut child = stance(&["run", cfg.to_str().unwrap()]).spawn().unwrap();
    let ev = wait_for_events(&ev_path, Duration::from_secs(30), "both running", |e| {
        count(e, "running", "a") == 1 && count(e, "running", "b") == 1
    });
    child.kill().unwrap(); // SIGKILL: the launcher gets no chance to clean up
    child.wait().unwrap();
    assert_all_gone(&pids(&ev), Duration::from_secs(5));
}

#[test]
fn a_bad_configuration_exits_with_code_1_naming_the_file() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("badcfg");
    let cfg = dir.join("broken.toml");
    std::fs::write(&cfg, "[loop]\nperiod_us = 5\n").unwrap();
    let (code, _, stderr) = finish(stance(&["run", cfg.to_str().unwrap()]).spawn().unwrap());
    assert_eq!(code, 1);
    assert!(stderr.contains("broken.toml:2: loop.period_us"), "{stderr}");
}

/// Bad usage exits with 1, as `--help` documents (2 is a critical process death): a missing
/// argument, a value that does not parse, a file that is not a recording; `--help` is 0.
#[test]
fn bad_usage_exits_with_code_1_and_says_what_is_wrong() {
    let _machine = stance_tests::machine::shared();
    let cases: [(&[&str], &str); 4] = [
        (
            &["run"],
            "the following required arguments were not provided",
        ),
        (
            &["run", "x.toml", "--duration", "abc"],
            "invalid value 'abc' for '--duration",
        ),
        (&["plot", "x.mcap"], "--out"),
        (&["frobnicate"], "unrecognized subcommand"),
    ];
    for (args, says) in cases {
        let (code, _, stderr) = finish(stance(args).spawn().unwrap());
        assert_eq!(code, 1, "{args:?}: {stderr}");
        assert!(stderr.contains(says), "{args:?}: {stderr}");
    }
    let readme = concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md");
    for tool in ["report", "plot"] {
        let mut args = vec![tool, readme];
        if tool == "plot" {
            args.extend(["--out", "/tmp"]);
        }
        let (code, stdout, stderr) = finish(stance(&args).spawn().unwrap());
        assert_eq!(code, 1, "{tool}: {stdout}{stderr}");
        assert!(stderr.contains("not an MCAP recording"), "{tool}: {stderr}");
    }
    let (code, stdout, _) = finish(stance(&["--help"]).spawn().unwrap());
    assert_eq!(code, 0);
    assert!(stdout.contains("Usage: stance"));
}

/// A CPU the machine does not have, with real time required: start-up fails naming the
/// file, the process, the field and what the machine has.
#[test]
fn a_cpu_the_machine_lacks_is_named_with_the_file_and_the_fix() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("cpu-pin");
    let text = stance_tests::shipped_sim_toml()
        .replace("required = false", "required = true")
        .replace(
            "binary = \"stance-fusion\"\n",
            "binary = \"stance-fusion\"\ncpu = 64\n",
        );
    let cfg = dir.join("pinned.toml");
    std::fs::write(&cfg, text).unwrap();
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--set",
        "record.enabled=false",
        "--duration",
        "2",
    ])
    .spawn()
    .unwrap();
    let (code, _, stderr) = finish(child);
    assert_eq!(code, 3, "{stderr}");
    assert!(
        stderr.contains("pinned.toml: [[process]] \"fusion\": real-time settings")
            && stderr.contains("cannot pin to CPU 64")
            && stderr.contains("online CPUs, numbered from 0: set cpu to one of them"),
        "{stderr}"
    );
}

#[test]
fn a_second_run_with_a_running_run_id_is_refused_at_once_naming_the_first() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("run-id");
    let (cfg, ev_path) = write_config(&dir, LAUNCH, &[proc("a", "normal", "")]);
    let run_id = format!("dupid{}", std::process::id());
    let first = stance(&["run", cfg.to_str().unwrap(), "--run-id", &run_id])
        .spawn()
        .unwrap();
    let first_pid = first.id();
    wait_for_events(&ev_path, Duration::from_secs(30), "a running", |e| {
        count(e, "running", "a") == 1
    });
    let t0 = std::time::Instant::now();
    let second = stance(&["run", cfg.to_str().unwrap(), "--run-id", &run_id])
        .spawn()
        .unwrap();
    let (code, stdout, stderr) = finish(second);
    let took = t0.elapsed();
    assert_eq!(code, 1, "stdout: {stdout}\nstderr: {stderr}");
    assert!(
        stderr.contains(&format!("run id \"{run_id}\" is in use by another stance run (launcher pid {first_pid}, config {}", cfg.display())),
        "{stderr}"
    );
    // The second run started nothing: the first's process is still the only one.
    assert_eq!(count(&events(&ev_path), "start", "a"), 1);
    eprintln!(
        "second run refused after {:.0} ms",
        took.as_secs_f64() * 1e3
    );
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(first_pid as i32, libc::SIGTERM) };
    let (code, stdout, stderr) = finish(first);
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    // The id is free again once its run has ended.
    let lock = std::env::temp_dir()
        .join("stance-runs")
        .join(format!("{run_id}.lock"));
    assert!(!lock.exists(), "{} left behind", lock.display());
}

/// A run never overwrites an earlier run's recording: the second run with the same file
/// exits 1 before starting anything and leaves the file as it was; `--force` overwrites it.
#[test]
fn a_run_refuses_to_overwrite_a_recording_unless_forced() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("no-overwrite");
    let cfg = dir.join("sim.toml");
    std::fs::write(&cfg, stance_tests::shipped_sim_toml()).unwrap();
    let out = dir.join("walk.mcap");
    let record = format!("record.out={:?}", out.display().to_string());
    let run = |extra: &[&str]| {
        let mut args = vec![
            "run",
            cfg.to_str().unwrap(),
            "--set",
            "sim.clock=lockstep",
            "--set",
            "sim.stop_after_s=1",
            "--set",
            &record,
        ];
        args.extend_from_slice(extra);
        finish(stance(&args).spawn().unwrap())
    };
    let (code, _, stderr) = run(&[]);
    assert_eq!(code, 0, "{stderr}");
    let before = std::fs::read(&out).expect("the first run's recording");
    let (code, stdout, stderr) = run(&[]);
    assert_eq!(code, 1, "stdout: {stdout}\nstderr: {stderr}");
    assert!(
        stderr.contains(&format!(
            "{} exists (an earlier run's recording): stance run does not overwrite one",
            out.display()
        )) && stderr.contains("--force"),
        "{stderr}"
    );
    assert_eq!(std::fs::read(&out).unwrap(), before, "the file was touched");
    let (code, _, stderr) = run(&["--force"]);
    assert_eq!(code, 0, "{stderr}");
    assert_ne!(
        std::fs::read(&out).unwrap(),
        before,
        "--force wrote a new recording"
    );
}

/// `stance top <run-id> --once` prints one row per process of a running set from its
/// heartbeats; a run nobody is running is an error naming it (exit 1).
#[test]
fn top_shows_every_process_of_a_running_set_and_refuses_an_absent_run() {
    let _machine = stance_tests::machine::shared();
    let run_id = format!("top{}", std::process::id());
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let run = stance(&["run", config, "--run-id", &run_id, "--duration", "30"])
        .args(["--set", "record.enabled=false"])
        .args(["--set", "bridge.foxglove=off"])
        .spawn()
        .unwrap();
    let run_pid = run.id();
    let deadline = std::time::Instant::now() + Duration::from_secs(25);
    let table = loop {
        let out = Command::new(bin("stance"))
            .args(["top", &run_id, "--once", "--interval", "0.5"])
            .output()
            .unwrap();
        let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
        let rows = ["sim-plant", "fusion", "force-est", "controller"];
        if out.status.success() && rows.iter().all(|r| stdout.contains(&format!("  {r} "))) {
            break stdout;
        }
        assert!(
            std::time::Instant::now() < deadline,
            "top never showed the set: {}\n{stdout}\n{}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        std::thread::sleep(Duration::from_millis(200));
    };
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(run_pid as i32, libc::SIGTERM) };
    let (code, _, stderr) = finish(run);
    assert_eq!(code, 0, "{stderr}");
    assert!(
        table.contains(&format!("stance top — run {run_id} (4 processes)")),
        "{table}"
    );
    for line in table.lines().filter(|l| l.contains("running")) {
        let cycles: u64 = line.split_whitespace().nth(3).unwrap().parse().unwrap();
        assert!(cycles > 0, "{line}");
    }
    let out = Command::new(bin("stance"))
        .args(["top", &format!("{run_id}gone"), "--once"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains(&format!(
            "no process of run \"{run_id}gone\" has sent a heartbeat"
        )),
        "{stderr}"
    );
}

#[test]
fn echo_prints_a_running_sets_samples_as_json_lines_and_refuses_what_is_not_there() {
    let _machine = stance_tests::machine::shared();
    let run_id = format!("echo{}", std::process::id());
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let run = stance(&["run", config, "--run-id", &run_id, "--duration", "30"])
        .args(["--set", "record.enabled=false"])
        .args(["--set", "bridge.foxglove=off"])
        .spawn()
        .unwrap();
    let run_pid = run.id();
    let echo = |args: &[&str]| {
        let out = Command::new(bin("stance"))
            .arg("echo")
            .args(args)
            .output()
            .unwrap();
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stdout).into_owned(),
            String::from_utf8_lossy(&out.stderr).into_owned(),
        )
    };
    // The set needs a moment to come up: a silent topic is an error, so retry.
    let deadline = std::time::Instant::now() + Duration::from_secs(25);
    let (stdout, stderr) = loop {
        let (code, stdout, stderr) = echo(&[
            "state", "--run-id", &run_id, "--count", "20", "--every", "2",
        ]);
        if code == 0 {
            break (stdout, stderr);
        }
        assert!(std::time::Instant::now() < deadline, "{code}: {stderr}");
        std::thread::sleep(Duration::from_millis(200));
    };
    let lines: Vec<&str> = stdout.lines().collect();
    assert_eq!(lines.len(), 20, "{stdout}");
    let seqs: Vec<u64> = lines
        .iter()
        .map(|l| {
            let s: stance_msgs::State = stance_record::decode(l.as_bytes()).unwrap();
            s.header.seq
        })
        .collect();
    // One in two, in order (a gap is allowed only where the echo lost samples).
    assert!(seqs.windows(2).all(|w| w[1] > w[0]), "{seqs:?}");
    assert!(stderr.contains("20 samples printed of"), "{stderr}");

    let (code, _, stderr) = echo(&["stat", "--run-id", &run_id]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("unknown topic \"stat\""), "{stderr}");
    let (code, _, stderr) = echo(&["state", "--run-id", &format!("{run_id}gone")]);
    assert_eq!(code, 1, "{stderr}");
    assert!(stderr.contains("the run is not running"), "{stderr}");

    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(run_pid as i32, libc::SIGTERM) };
    let (code, _, stderr) = finish(run);
    assert_eq!(code, 0, "{stderr}");
}
