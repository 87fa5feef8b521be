//! `stance report` on a recording gives the same walking metrics as the run summary computed
//! in-process from the live samples (both use stance-metrics; here the samples come from the
//! MCAP file instead of shared memory).

use std::process::Command;

use stance_tests::{bin, scratch_dir};

#[test]
fn report_of_a_recorded_lockstep_walk_equals_the_live_summary() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("report");
    // The shipped simulation plus a logger, with the plant's files made absolute so the copy
    // can live in the scratch directory.
    let text = stance_tests::shipped_sim_toml().replace(
            "# Start order: the estimators and the controller first, the cycle owner last.",
            &format!(
                "[[process]]\nname = \"logger\"\nrole = \"logger\"\nbinary = \"stance-logger\"\nargs = [\"--out\", \"{}\"]\nwait = \"event\"\n",
                dir.join("run.mcap").display()
            ),
        );
    let config = dir.join("sim-logged.toml");
    std::fs::write(&config, text).unwrap();
    let summary = dir.join("summary.json");
    let out = Command::new(bin("stance"))
        .arg("run")
        .arg(&config)
        .args([
            "--set",
            "sim.clock=lockstep",
            "--set",
            "sim.stop_after_s=3",
            "--set",
            "controller.force_wait_us=200000",
            "--set",
            "controller.qp.time_limit_us=1000000",
            "--summary-json",
        ])
        .arg(&summary)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "stance run: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let report = dir.join("report.json");
    let out = Command::new(bin("stance"))
        .arg("report")
        .arg(dir.join("run.mcap"))
        .arg("--json")
        .arg(&report)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "stance report: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let read = |p: &std::path::Path| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(p).unwrap()).unwrap()
    };
    let (s, r) = (read(&summary), read(&report));
    assert!(
        s["observer_missed"].as_u64().unwrap_or(0) <= 1,
        "the live observer missed samples"
    );
    assert!(
        r["complete"].as_bool().unwrap(),
        "the logger did not finish the file"
    );
    assert!(r["walk"]["cycles"].as_u64().unwrap() > 1500);
    assert_eq!(s["walk"], r["walk"], "report and live summary differ");
    assert_eq!(s["cycles"], r["cycles"]);
    assert_eq!(s["deadline_misses"], r["deadline_misses"]);
    for (topic, n) in r["dropped"].as_object().unwrap() {
        assert_eq!(n.as_str(), Some("0"), "logger dropped samples on {topic}");
    }
}

/// `stance repair` on a file a killed writer left (the recording crate's fixture): finished
/// afterwards with every complete chunk's message (the Python mcap reader saw 52 in the
/// fixture's own repair), a second repair has nothing to do, and a file that is not a
/// recording is refused.
#[test]
fn stance_repair_finishes_a_killed_writers_file_and_refuses_other_files() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("repair");
    let fixture = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../shared/record/tests/fixtures/killed.mcap"
    );
    let file = dir.join("killed.mcap");
    std::fs::copy(fixture, &file).unwrap();
    let repair = |path: &std::path::Path| {
        let out = Command::new(bin("stance"))
            .arg("repair")
            .arg(path)
            .output()
            .unwrap();
        (
            out.status.code(),
            String::from_utf8_lossy(&out.stdout).into_owned()
                + &String::from_utf8_lossy(&out.stderr),
        )
    };
    let (code, text) = repair(&file);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("repaired: 52 messages"), "{text}");
    assert!(stance_record::is_finished(std::fs::File::open(&file).unwrap()).unwrap());
    let rec = stance_record::Recording::read(std::fs::File::open(&file).unwrap()).unwrap();
    assert!(rec.complete);
    assert_eq!(
        rec.metadata(stance_record::RECOVERY_RECORD).unwrap()["cause"],
        "repaired by stance repair"
    );
    let (code, text) = repair(&file);
    assert_eq!(code, Some(0), "{text}");
    assert!(text.contains("finished already"), "{text}");
    let readme = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../README.md"));
    let (code, text) = repair(readme);
    assert_eq!(code, Some(1), "{text}");
    assert!(text.contains("not an MCAP recording"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
