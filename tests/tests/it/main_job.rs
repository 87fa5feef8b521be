//! The main job's configuration walks in real time under `stance run`: every process comes up,
//! the controller answers, the summary has the walking section, and the run is recorded to
//! the file the summary names.

use std::process::Command;

use stance_tests::{bin, scratch_dir};

#[test]
fn the_shipped_simulation_walks_in_real_time() {
    let _machine = stance_tests::machine::alone();
    let dir = scratch_dir("main-job");
    let json = dir.join("summary.json");
    let mcap = dir.join("main.mcap");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let out = Command::new(bin("stance"))
        .args(["run", config, "--duration", "4", "--summary-json"])
        .arg(&json)
        .arg("--set")
        .arg(format!("record.out={:?}", mcap.display().to_string()))
        .output()
        .expect("run stance");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "stance run failed: {}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(stdout.contains("walking:"), "no walking section:\n{stdout}");
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    // Six processes (the logger [record] adds, first, then the live view [bridge] adds),
    // none restarted, all ended cleanly.
    let procs = s["processes"].as_array().unwrap();
    assert_eq!(procs.len(), 6);
    assert_eq!(procs[0]["role"], "logger");
    assert_eq!(procs[1]["role"], "bridge");
    for p in procs {
        assert_eq!(p["restarts"], 0, "{}", p["name"]);
    }
    // A debug build on a loaded 2-CPU machine skips periods and misses deadlines (counted);
    // this test checks that the set keeps cycling and the controller answers, not how well
    // or how fast (the lockstep compare test checks the walking, the benches the timing).
    let cycles = s["cycles"].as_u64().unwrap();
    assert!(cycles > 1000, "only {cycles} cycles in 4 s");
    let observed = s["observed_diag_samples"].as_u64().unwrap();
    assert!(
        observed > cycles / 2,
        "{observed} diagnostics for {cycles} cycles"
    );
    let walk = &s["walk"];
    assert!(
        walk["stance"]["cycles"].as_u64().unwrap() + walk["swing"]["cycles"].as_u64().unwrap() > 0
    );
    assert!(
        walk["force"]["samples"].as_u64().unwrap() > 0,
        "no force estimate with its truth"
    );
    // The summary names the recording; it holds the run (stance report reads it).
    assert_eq!(s["recording"]["path"], mcap.display().to_string());
    assert!(stdout.contains(&format!("recording:        {}", mcap.display())));
    assert!(s["recording"]["bytes"].as_u64().unwrap() > 0);
    assert!(s["recording"]["dropped_samples"].is_u64());
    let report = Command::new(bin("stance"))
        .args(["report", mcap.to_str().unwrap(), "--json"])
        .arg(dir.join("report.json"))
        .output()
        .expect("run stance report");
    assert!(
        report.status.success(),
        "{}",
        String::from_utf8_lossy(&report.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert!(r["walk"]["stance"]["cycles"].as_u64().unwrap() > 0, "{r}");
    // The cycle owner publishes every cycle: the logger took every one of its samples. (Other
    // topics may have gaps on a loaded machine: a late controller skips to the newest state.)
    assert_eq!(r["dropped"]["sensors/raw"], "0", "{}", r["dropped"]);
    assert_eq!(r["dropped"]["sim/truth"], "0", "{}", r["dropped"]);
}

/// `stance run` with a controller kind alone: the launcher gives the run the force source
/// the kind needs and says so (without it the controller would ignore the estimated force
/// and run the QP without a force term). The exact source's force is the truth itself.
#[test]
fn a_controller_kind_gets_the_force_source_it_needs() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("force-source");
    let json = dir.join("summary.json");
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let out = Command::new(bin("stance"))
        .args(["run", config, "--summary-json"])
        .arg(&json)
        .args(["--set", "controller.kind=id-clf-qp-exact"])
        .args(["--set", "sim.clock=lockstep", "--set", "sim.stop_after_s=3"])
        .args(["--set", "record.enabled=false"])
        .env_remove("STANCE_LOG")
        .output()
        .expect("run stance");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{}\n{stderr}", out.status);
    assert!(
        stderr.contains("controller.kind = id-clf-qp-exact needs force.source = exact"),
        "no note on the force source:\n{stderr}"
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let force = &s["walk"]["force"];
    assert!(force["samples"].as_u64().unwrap() > 1000, "{force}");
    for (i, e) in force["rmse"].as_array().unwrap().iter().enumerate() {
        assert!(
            e.as_f64().unwrap() < 1e-6,
            "force row {i}: RMSE {e} against the truth: not the exact force"
        );
    }
}

/// Both set, and they disagree: refused before anything starts, naming both fields.
#[test]
fn a_force_source_against_the_controller_kind_is_refused() {
    let _machine = stance_tests::machine::shared();
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let out = Command::new(bin("stance"))
        .args(["run", config, "--duration", "1"])
        .args(["--set", "controller.kind=id-clf-qp-sensed"])
        .args(["--set", "force.source=estimated"])
        .output()
        .expect("run stance");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("controller.kind = id-clf-qp-sensed needs force.source = sensed")
            && stderr.contains("--set force.source=estimated"),
        "{stderr}"
    );
    assert!(!stderr.contains("started"), "a process started:\n{stderr}");
}
