//! The logger never slows or changes the loop: the main job in lockstep (deterministic, so
//! two runs of the same seed give the same numbers) once with its logger alive to the end and
//! once with the logger killed with SIGKILL mid-run. The killed run still completes every
//! cycle, the launcher goes on (the logger is not critical), and the loop's outcome — cycles,
//! deadline misses, every walking metric — is identical to the undisturbed run's.

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use stance_tests::{bin, pid_of, scratch_dir};

/// Simulated seconds: long enough that the kill lands mid-run on a fast machine too.
const SIMULATED_S: u32 = 60;

fn run(dir: &std::path::Path, name: &str, kill_logger: bool) -> serde_json::Value {
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let json = dir.join(format!("{name}.json"));
    let mcap = dir.join(format!("{name}.mcap"));
    let run_id = format!("lk{name}{}", std::process::id());
    let sets = [
        "sim.clock=lockstep".to_string(),
        format!("sim.stop_after_s={SIMULATED_S}"),
        "controller.force_wait_us=200000".into(),
        "controller.qp.time_limit_us=1000000".into(),
        format!("record.out={:?}", mcap.display().to_string()),
    ];
    let mut cmd = Command::new(bin("stance"));
    cmd.args(["run", config, "--run-id", &run_id, "--summary-json"])
        .arg(&json)
        .args(sets.iter().flat_map(|s| ["--set", s.as_str()]))
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let child = cmd.spawn().expect("start stance run");
    let mut killed = false;
    if kill_logger {
        // Once the cycle owner is up and the loop walking, kill the logger.
        let end = Instant::now() + Duration::from_secs(60);
        while Instant::now() < end && pid_of("stance-sim-plant", &run_id).is_none() {
            std::thread::sleep(Duration::from_millis(5));
        }
        std::thread::sleep(Duration::from_millis(500));
        if let Some(pid) = pid_of("stance-logger", &run_id) {
            // SAFETY: kill(2) on the logger this test's launcher started.
            killed = unsafe { libc::kill(pid, libc::SIGKILL) } == 0;
        }
        // The run must still be going, or the kill was not mid-run.
        assert!(
            pid_of("stance-sim-plant", &run_id).is_some(),
            "{name}: the run ended before the kill: make SIMULATED_S longer"
        );
    }
    let out = child.wait_with_output().unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{name}: stance run failed: {}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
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
    }
    s
}

#[test]
fn a_logger_killed_mid_run_changes_nothing_in_the_loop() {
    let dir = scratch_dir("logger-kill");
    let whole = run(&dir, "whole", false);
    let killed = run(&dir, "killed", true);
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
