//! The leg walks like a leg, judged against the simulator's truth, with real processes: the
//! shipped `config/sim.toml` in lockstep, 12 s with a 2 s warm-up, for PD, ID-CLF-QP + exact
//! F and ID-CLF-QP + F̂ (seeds 1–3 on the rigid floor, seed 1 on rubber, grass and sand),
//! through `stance compare --record`:
//!
//! - true heel strikes within ±1 of what the human's cadence implies (a bounce or a stumble
//!   adds some, a stall removes some), and as many fused heel strikes (the fused domain
//!   changes once per heel strike and once per toe-off);
//! - true stance share 55–65 % (level walking: ~60 %) on the rigid floor, 50–70 % elsewhere
//!   (soft ground holds the foot longer or lets it go sooner);
//! - no safe command and no torque at a limit on more than 1 % of cycles;
//! - the knee never driven into its extension stop faster than 0.5 rad/s;
//! - under 5 % of the true knee and ankle velocity's power above 40 Hz (no chatter);
//! - fused joint velocities within 0.3 rad/s RMS of the truth; fused pitch within 0.02 rad
//!   of it on every terrain (soft ground tilts the standing foot: fusion finds that tilt
//!   from gravity over the strides, stance_estimate::level);
//! - every recording complete (no sequence gap on any topic), and `stance report` of it
//!   equal to the run's live summary, number for number.

use std::path::Path;
use std::process::Command;

use serde_json::Value;
use stance_tests::{bin, scratch_dir};

const CONTROLLERS: &str = "pd,id-clf-qp-exact,id-clf-qp-estimated";

fn compare(dir: &Path, terrain: &str, seeds: &str) -> Value {
    let json = dir.join(format!("{terrain}.json"));
    let rec = dir.join(terrain);
    let config = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/sim.toml");
    let out = Command::new(bin("stance"))
        .args(["compare", config, "--controllers", CONTROLLERS])
        .args(["--duration", "12", "--warmup", "2", "--seeds", seeds])
        .args(["--set", &format!("sim.terrain={terrain}")])
        .arg("--record")
        .arg(&rec)
        .arg("--json")
        .arg(&json)
        .output()
        .expect("run stance compare");
    assert!(
        out.status.success(),
        "stance compare on {terrain} failed: {}\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap()
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

/// Checks one run's walk against the acceptance figures; returns the failures.
fn check(name: &str, walk: &Value, terrain: &str) -> Vec<String> {
    let mut bad = Vec::new();
    let t = &walk["truth"];
    let mut want = |ok: bool, what: String| {
        if !ok {
            bad.push(format!("{name}: {what}"));
        }
    };
    let hs = f(&t["heel_strikes"]);
    let expected = f(&t["expected_heel_strikes"]);
    let fused = f(&walk["strides"]);
    want(
        (hs - expected).abs() <= 1.0,
        format!("{hs} true heel strikes, the cadence implies {expected:.2}"),
    );
    // The fused domain changes once per heel strike (and so once per toe-off between them):
    // its heel strikes are the truth's.
    want(
        (fused - expected).abs() <= 1.0 && hs == fused,
        format!("{fused} fused heel strikes for {hs} true ones"),
    );
    let share = 100.0 * f(&t["stance_share"]);
    let (lo, hi) = if terrain == "rigid" {
        (55.0, 65.0)
    } else {
        (50.0, 70.0)
    };
    want(
        (lo..=hi).contains(&share),
        format!("true stance share {share:.1} % (allowed {lo}–{hi} %)"),
    );
    let safe = walk["safe_commands"].as_u64().unwrap();
    want(safe == 0, format!("{safe} safe commands"));
    let lim = 100.0 * f(&t["torque_at_limit_share"]);
    want(
        lim < 1.0,
        format!("{lim:.2} % of cycles with a torque at a limit"),
    );
    for (j, joint) in ["knee", "ankle"].iter().enumerate() {
        let c = 100.0 * f(&t["chatter"][j]);
        want(
            c < 5.0,
            format!("{c:.1} % of the {joint} velocity's power above 40 Hz"),
        );
        let v = f(&t["fused_velocity_rms"][j]);
        want(
            v < 0.3,
            format!("fused {joint} velocity {v:.3} rad/s RMS off"),
        );
    }
    // The knee lands: at the end of swing it comes to rest near full extension and is not
    // driven into its stop (with the thigh-only phase and the reference as it is, it was, at
    // 4.6–5.5 rad/s in every stride).
    let stop = &t["knee_past_extension"];
    let entry = f(&stop["peak_entry_speed"]);
    want(
        entry <= 0.5,
        format!(
            "the true knee entered its extension stop at up to {entry:.2} rad/s ({} times; allowed 0.5 rad/s)",
            stop["entries"]
        ),
    );
    let pitch = f(&t["fused_pitch_max"]);
    want(
        pitch < 0.02,
        format!("fused pitch up to {pitch:.4} rad off (allowed 0.02)"),
    );
    bad
}

/// Every run: the figures; every recording: complete and reported as the live summary.
fn check_terrain(dir: &Path, terrain: &str, seeds: &str) {
    let report = compare(dir, terrain, seeds);
    let mut bad = Vec::new();
    let rows = report["rows"].as_array().unwrap();
    let runs = report["runs"].as_array().unwrap();
    assert_eq!(rows.len(), runs.len());
    for (row, run) in rows.iter().zip(runs) {
        let name = format!(
            "{terrain} {} seed {}",
            row["controller"].as_str().unwrap(),
            row["seed"]
        );
        assert_eq!(row["exit_code"], 0, "{name}: {}", row["reason"]);
        bad.extend(check(&name, &row["walk"], terrain));
        // The recording holds every sample, and its report is the live summary.
        let rec = &run["recording"];
        assert_eq!(rec["dropped_samples"], 0, "{name}: recording gaps {rec}");
        assert!(
            rec["ended_early"].is_null(),
            "{name}: the recording ended early {rec}"
        );
        let mcap = rec["path"].as_str().unwrap();
        let out_json = dir.join(format!("{terrain}-report.json"));
        let out = Command::new(bin("stance"))
            .args(["report", mcap, "--warmup", "2", "--json"])
            .arg(&out_json)
            .output()
            .expect("run stance report");
        assert!(
            out.status.success(),
            "{name}: stance report: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        let r: Value = serde_json::from_str(&std::fs::read_to_string(&out_json).unwrap()).unwrap();
        for (topic, n) in r["dropped"].as_object().unwrap() {
            assert_eq!(n, "0", "{name}: {topic} has gaps in the file");
        }
        assert_eq!(
            r["walk"], row["walk"],
            "{name}: the report of the recording differs from the live summary"
        );
    }
    assert!(
        bad.is_empty(),
        "not walking like a leg:\n  {}",
        bad.join("\n  ")
    );
}

#[test]
fn the_leg_walks_on_the_rigid_floor_against_the_truth() {
    let _machine = stance_tests::machine::shared();
    check_terrain(&scratch_dir("walk-rigid"), "rigid", "1,2,3");
}

#[test]
fn the_leg_walks_on_rubber_grass_and_sand_against_the_truth() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("walk-terrains");
    for terrain in ["rubber", "grass", "sand"] {
        check_terrain(&dir, terrain, "1");
    }
}
