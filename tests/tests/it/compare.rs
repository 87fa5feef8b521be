//! `stance compare` starts the real process set once per controller in lockstep; two
//! invocations with the same seed give the same walking metrics, number for number.

use std::process::Command;

use stance_tests::{bin, scratch_dir};

fn compare(json: &std::path::Path) -> serde_json::Value {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let out = Command::new(bin("stance"))
        .args([
            "compare",
            config,
            "--controllers",
            "pd,id-clf-qp-exact",
            "--duration",
            "3",
            "--warmup",
            "1",
            "--json",
        ])
        .arg(json)
        .output()
        .expect("run stance compare");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "stance compare failed: {}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        stdout.contains("id-clf-qp-exact"),
        "table lacks a row:\n{stdout}"
    );
    serde_json::from_str(&std::fs::read_to_string(json).unwrap()).unwrap()
}

#[test]
fn lockstep_compare_is_deterministic_and_walks() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("compare");
    let a = compare(&dir.join("a.json"));
    let b = compare(&dir.join("b.json"));
    let rows_a = a["rows"].as_array().unwrap();
    let rows_b = b["rows"].as_array().unwrap();
    assert_eq!(rows_a.len(), 2);
    for (ra, rb) in rows_a.iter().zip(rows_b) {
        let name = ra["controller"].as_str().unwrap();
        assert_eq!(ra["exit_code"], 0, "{name}: {}", ra["reason"]);
        // 3 s at 1 kHz: every cycle ran and the controller answered every one.
        assert_eq!(ra["cycles"], 3000, "{name}");
        assert_eq!(ra["deadline_misses"], 0, "{name}");
        let walk = &ra["walk"];
        assert!(
            walk["strides"].as_u64().unwrap() >= 1,
            "{name}: no heel strike in 2 s"
        );
        assert!(walk["stance"]["cycles"].as_u64().unwrap() > 200, "{name}");
        // Same seed, same lockstep chain: identical metrics (all but the solve times).
        let strip = |w: &serde_json::Value| {
            let mut w = w.clone();
            let o = w.as_object_mut().unwrap();
            o.remove("qp_solve_mean_us");
            o.remove("qp_solve_max_us");
            w
        };
        assert_eq!(
            strip(&ra["walk"]),
            strip(&rb["walk"]),
            "{name}: two runs differ"
        );
    }
    // The exact-force variant published the truth as its force: its fit is perfect.
    let exact = &rows_a[1]["walk"]["force"];
    assert!(exact["samples"].as_u64().unwrap() > 1000);
    assert!(exact["rmse"][1].as_f64().unwrap() < 1e-9);
}

#[test]
fn ctrl_c_stops_the_whole_comparison_with_exit_130_and_no_table() {
    let _machine = stance_tests::machine::shared();
    use std::io::BufReader;
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let mut child = spawn_compare(&[
        config,
        "--controllers",
        "pd,id-clf-qp-exact,id-clf-qp-estimated",
        "--duration",
        "60",
        "--seeds",
        "1,2",
    ]);
    // Interrupt once the first run has started walking.
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let seen = read_until(&mut err, "stance compare: run 1 of 6: pd — seed 1");
    std::thread::sleep(std::time::Duration::from_millis(1500));
    // SAFETY: kill has no memory-safety preconditions.
    unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let mut rest = String::new();
    std::io::Read::read_to_string(&mut err, &mut rest).unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(
        out.status.code(),
        Some(130),
        "stdout: {stdout}\nstderr: {seen}{rest}"
    );
    assert!(
        rest.contains("stance compare: interrupted during run 1 of 6 (pd — seed 1): no table"),
        "{rest}"
    );
    assert!(
        !rest.contains("id-clf-qp-exact — seed"),
        "a run started after Ctrl-C:\n{rest}"
    );
    assert!(!stdout.contains("heel"), "a table was printed:\n{stdout}");
}

/// `--sweep` runs every value as its own row; id-clf-qp-ess gets the study's force of ch. 6
/// (exact + offset) and the offset really reaches the controller: against the truth, its
/// force term is off by the offset's vertical −62 N (×2 at offset_scale 2).
#[test]
fn a_sweep_gives_one_row_per_value_and_ess_walks_on_the_exact_force_plus_its_offset() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("compare-sweep");
    let json = dir.join("sweep.json");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let out = Command::new(bin("stance"))
        .args(["compare", config, "--controllers", "id-clf-qp-ess"])
        .args(["--duration", "3", "--warmup", "1"])
        .args(["--sweep", "controller.qp.ess_eps_bar=none,1"])
        .args(["--sweep", "force.offset_scale=1,2"])
        .arg("--json")
        .arg(&json)
        .output()
        .expect("run stance compare");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    for label in [
        "id-clf-qp-ess ess_eps_bar=none offset_scale=1",
        "id-clf-qp-ess ess_eps_bar=1 offset_scale=2",
    ] {
        assert!(stdout.contains(label), "no row {label:?}:\n{stdout}");
    }
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let rows = report["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 4);
    let sweeps: Vec<&str> = rows.iter().map(|r| r["sweep"].as_str().unwrap()).collect();
    assert_eq!(
        sweeps,
        [
            "ess_eps_bar=none offset_scale=1",
            "ess_eps_bar=none offset_scale=2",
            "ess_eps_bar=1 offset_scale=1",
            "ess_eps_bar=1 offset_scale=2",
        ]
    );
    for r in rows {
        let what = r["sweep"].as_str().unwrap();
        assert_eq!(r["exit_code"], 0, "{what}: {}", r["reason"]);
        assert_eq!(r["force_source"], "exact-offset", "{what}");
        let scale = if what.ends_with("offset_scale=2") {
            2.0
        } else {
            1.0
        };
        // A constant error: its RMSE is the offset itself, exactly.
        let rmse = &r["walk"]["force"]["rmse"];
        for (row, offset) in [(0, 16.0), (1, 62.0), (2, 5.0)] {
            let e = rmse[row].as_f64().unwrap();
            assert!(
                (e - scale * offset).abs() < 1e-6,
                "{what}: row {row} RMSE {e}, offset {}",
                scale * offset
            );
        }
    }
    // The ESS margin relaxes the CLF row; without it the bound is met.
    let planned = |i: usize| rows[i]["walk"]["clf"]["planned"].as_f64().unwrap();
    assert!(planned(0) > planned(2), "{} vs {}", planned(0), planned(2));
}

/// `--recovery 10`: one swing is pushed so that the next stance starts with the knee off;
/// the truth says how far off it landed and when each controller brought it back.
#[test]
fn the_recovery_scenario_lands_the_knee_off_and_times_its_return() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("compare-recovery");
    let json = dir.join("recovery.json");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let out = Command::new(bin("stance"))
        .args(["compare", config, "--controllers", "pd,id-clf-qp-estimated"])
        .args(["--duration", "6", "--warmup", "1", "--recovery", "10"])
        .arg("--json")
        .arg(&json)
        .output()
        .expect("run stance compare");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("recovery: one swing pushed"), "{stdout}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for r in report["rows"].as_array().unwrap() {
        let name = r["controller"].as_str().unwrap();
        let rec = &r["walk"]["truth"]["recovery"];
        let heel_strike = rec["heel_strike_s"].as_f64().unwrap();
        // The push starts at the first toe-off after 3 s; the stance after it is watched.
        assert!((3.0..4.6).contains(&heel_strike), "{name}: {rec}");
        let off = rec["initial_error"].as_f64().unwrap().to_degrees();
        assert!(off > 5.0, "{name}: the knee landed only {off}° off");
        assert!(rec["peak_error"].as_f64().unwrap() >= rec["initial_error"].as_f64().unwrap());
        let first = rec["first_inside_s"].as_f64().expect("came back inside 1°");
        assert!(
            first > 0.0 && first < rec["stance_s"].as_f64().unwrap(),
            "{name}: {rec}"
        );
        assert_eq!(r["walk"]["safe_commands"], 0, "{name}");
    }
}

/// `stance compare ARGS` with its output piped, at the default log level (the tests read its
/// info lines).
fn spawn_compare(args: &[&str]) -> std::process::Child {
    Command::new(bin("stance"))
        .arg("compare")
        .args(args)
        .env_remove("STANCE_LOG")
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap()
}

/// `stance compare`'s stderr up to and with the first line that contains `what`.
fn read_until(err: &mut impl std::io::BufRead, what: &str) -> String {
    let mut seen = String::new();
    loop {
        let mut line = String::new();
        assert!(
            err.read_line(&mut line).unwrap() > 0,
            "compare ended before {what:?}:\n{seen}"
        );
        seen.push_str(&line);
        if line.contains(what) {
            return seen;
        }
    }
}

/// The scheduling policy of thread `tid` (field 41 of its `stat`), if it lives.
fn scheduling_policy(tid: u32) -> Option<i32> {
    let stat = std::fs::read_to_string(format!("/proc/{tid}/task/{tid}/stat")).ok()?;
    // Fields after the command name's closing parenthesis start at field 3.
    let after = &stat[stat.rfind(')')? + 1..];
    after.split_whitespace().nth(41 - 3)?.parse().ok()
}

/// The pid `stance run` printed when it started process `name`.
fn started_pid(log: &str, name: &str) -> u32 {
    let tag = format!("started \"{name}\" (pid ");
    let at = log
        .find(&tag)
        .unwrap_or_else(|| panic!("{name} not started:\n{log}"))
        + tag.len();
    log[at..].split(')').next().unwrap().parse().unwrap()
}

/// Occupies one CPU at SCHED_FIFO 1 for `for_how_long`: above every ordinary thread, below
/// every process of the loop and the launcher's supervisor.
fn starve_ordinary_threads(for_how_long: std::time::Duration) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let Ok(_fifo) = stance_rt::ThreadFifo::raise(1) else {
            return;
        };
        let end = std::time::Instant::now() + for_how_long;
        while std::time::Instant::now() < end {
            std::hint::spin_loop();
        }
    })
}

/// CI (2026-12-25): a lockstep run "failed" with "process \"plant\" ended during start-up
/// (exit status 0)": the cycle owner had walked its whole run, and the launcher looked at it
/// between two of its own steps (after taking the heartbeats, before reaping), so it took the
/// finished run for a failed start. An ordinary-priority supervisor beside a real-time load
/// that fills the CPUs runs only in the kernel's fair-server slices (50 ms in each second),
/// which makes such late looks likely. This test does not reproduce that race (it falls
/// between two instructions); it checks the remedy: with every CPU taken by a SCHED_FIFO
/// spinner from the moment the cycle owner is started, the supervisor runs above that load,
/// what it starts does not inherit its priority, and the run ends as a run with every cycle.
#[test]
fn under_a_real_time_load_the_supervisor_runs_above_it_and_the_run_ends_as_a_run() {
    let _machine = stance_tests::machine::alone();
    use std::io::{BufReader, Read};
    // Asked on a thread of its own: the guard's flag stays on the thread that raised it.
    let fifo_allowed = std::thread::spawn(|| stance_rt::ThreadFifo::raise(1).is_ok());
    if !fifo_allowed.join().unwrap() {
        eprintln!("SCHED_FIFO is refused here (not root): nothing to check");
        return;
    }
    let dir = scratch_dir("compare-starved");
    let json = dir.join("starved.json");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let json_arg = json.to_str().unwrap();
    let mut child = spawn_compare(&[
        config,
        "--controllers",
        "pd",
        "--duration",
        "2",
        "--warmup",
        "0.2",
        "--json",
        json_arg,
    ]);
    let mut err = BufReader::new(child.stderr.take().unwrap());
    // The supervisor's own line, written while it holds its priority; the plant's start-up
    // and run are still ahead.
    let seen = read_until(&mut err, "started \"plant\"");
    // The supervisor (the launcher's main thread) is above the spinners; what it started
    // is not: the bridge asks for no priority and must not have inherited one.
    assert_eq!(
        scheduling_policy(child.id()),
        Some(libc::SCHED_FIFO),
        "{seen}"
    );
    let bridge = started_pid(&seen, "bridge");
    assert_eq!(scheduling_policy(bridge), Some(libc::SCHED_OTHER), "{seen}");
    let cpus = std::thread::available_parallelism().map_or(2, |n| n.get());
    let spinners: Vec<_> = (0..cpus)
        .map(|_| starve_ordinary_threads(std::time::Duration::from_millis(1500)))
        .collect();
    for s in spinners {
        s.join().unwrap();
    }
    let mut rest = String::new();
    err.read_to_string(&mut rest).unwrap();
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}\n{seen}{rest}",
        out.status
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let row = &report["rows"][0];
    assert_eq!(row["exit_code"], 0, "{}", row["reason"]);
    assert_eq!(row["cycles"], 2000, "{stdout}\n{seen}{rest}");
}
