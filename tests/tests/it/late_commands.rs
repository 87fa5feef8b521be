//! A stalled controller, in the in-process chain (`stance_chain`) with the cycle owner's
//! hold-then-safe gate: what the owner applied while the commands were late (an earlier
//! command held, then its safe zero torque, then the re-arm) must be what the residual
//! estimate differences, or F̂ carries the torque the leg never got into the commands after
//! the stall. Judged by the simulator's truth.

use stance_chain::{Chain, ChainOptions};
use stance_metrics::truth::{TruthMetrics, TruthWalk, WalkSettings};

fn shipped() -> stance_config::RunConfig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/sim.toml");
    let text = stance_testkit::with_stand_in_binaries(
        &std::fs::read_to_string(&path).unwrap(),
        "/bin/true",
    );
    let bins = stance_config::BinarySearch { dirs: vec![] };
    stance_config::load_str(&path, &text, &bins).unwrap()
}

struct Run {
    walk: TruthWalk,
    /// RMS of the QP's external force (knee row) against the truth's J_cᵀλ_true + J_fᵀF_f
    /// over the `after` cycles following each watched stall's re-arm (N·m).
    knee_force_after: f64,
}

/// The walk with the commands of `late` cycles too late for the owner, reported or not.
fn run(
    late: &[std::ops::Range<u64>],
    watch: &[std::ops::Range<u64>],
    report: bool,
    cycles: u64,
    after: u64,
) -> Run {
    run_with_hold(late, watch, report, cycles, after, None)
}

/// [`run`] with the gate's `hold_cycles` replaced (`Some`), or the shipped one.
fn run_with_hold(
    late: &[std::ops::Range<u64>],
    watch: &[std::ops::Range<u64>],
    report: bool,
    cycles: u64,
    after: u64,
    hold_cycles: Option<u32>,
) -> Run {
    let run_cfg = shipped();
    let mut opts = ChainOptions::from_run(&run_cfg).unwrap();
    opts.late_commands = late.to_vec();
    opts.report_applied = report;
    if let Some(m) = hold_cycles {
        opts.hold_cycles = m;
    }
    let rearm = u64::from(opts.rearm_cycles);
    let mut chain = Chain::new(&opts);
    let settings = WalkSettings {
        cadence_spm: None,
        ..WalkSettings::default()
    };
    let mut m = TruthMetrics::new(settings, 1_000_000_000);
    let (mut sq, mut n) = (0.0, 0usize);
    let mut prev_truth = stance_msgs::SimTruth::default();
    for k in 0..cycles {
        let c = chain.step();
        m.push_truth(&c.truth);
        m.push_state(&c.state);
        m.push_diag(&c.diag);
        let watched = watch
            .iter()
            .any(|r| k >= r.end + rearm && k < r.end + rearm + after);
        if watched && c.diag.external_force.iter().all(|v| v.is_finite()) {
            // The Fig. 7.3b sum of this cycle's QP against the truth of the cycle before
            // (what F̂ of k refers to).
            let t = &prev_truth;
            let e = c.diag.external_force[3] - (t.contact_joint[3] + t.interaction_joint[3]);
            sq += e * e;
            n += 1;
        }
        prev_truth = c.truth;
    }
    Run {
        walk: m.summary(),
        knee_force_after: (sq / n.max(1) as f64).sqrt(),
    }
}

/// Stalls of the controller every 613 ms from 2 s (every phase of the stride), the shipped
/// walk (`config/sim.toml`, F̂ with N = 2), 9 s.
fn stalls(len: u64) -> Vec<std::ops::Range<u64>> {
    (0..10)
        .map(|i| 2_000 + 613 * i)
        .map(|s| s..s + len)
        .collect()
}

/// Late commands up to `hold_cycles` (M, 10 in `config/sim.toml`) are held and cost the walk
/// nothing. A longer stall puts the owner in safe mode (zero torque, then the re-arm): what
/// the joints got then must be what F̂ differences, so the owner reports it. With the report,
/// the QP's external force J_cᵀλ + F̂ (the study's Fig. 7.3b sum) in the 5 cycles after each
/// re-arm is under 0.6× its error without (measured 2026-12-25: 13.5 against 28.3 N·m, knee
/// row). The walk stumbles after such a stall either way: 19 ms of zero
/// torque in stance (10 past the hold, 9 of the re-arm) do that, not F̂; so did the M-cycle
/// stalls when M was 3 (printed).
#[test]
fn after_a_stall_the_force_estimate_differences_what_the_owner_applied() {
    let _machine = stance_tests::machine::shared();
    let cycles = 9_000;
    let m = u64::from(shipped().loop_.hold_cycles);
    assert!(m >= 4, "the shipped hold bridges a 4 ms stall (M = {m})");
    // The gate with no late command (empty stalls; its start-up re-arm as in every run).
    let clean = run(&stalls(0), &stalls(20), true, cycles, 5);
    let held = run(&stalls(m), &stalls(m), true, cycles, 5);
    assert_eq!(
        held.walk.heel_strikes, clean.walk.heel_strikes,
        "holds only"
    );
    assert!(
        held.walk.stance.knee_rms <= clean.walk.stance.knee_rms + 0.05_f64.to_radians(),
        "holds only: stance knee {:.3}° against {:.3}° clean",
        held.walk.stance.knee_rms.to_degrees(),
        clean.walk.stance.knee_rms.to_degrees()
    );
    // The same stalls with the hold M = 3 had before 2026-12-25.
    let short_hold = run_with_hold(&stalls(m), &stalls(m), true, cycles, 5, Some(3));
    let reported = run(&stalls(20), &stalls(20), true, cycles, 5);
    let unreported = run(&stalls(20), &stalls(20), false, cycles, 5);
    assert!(
        reported.knee_force_after < 0.6 * unreported.knee_force_after,
        "Fig. 7.3b knee error after the re-arm: {:.1} N·m reported, {:.1} N·m unreported",
        reported.knee_force_after,
        unreported.knee_force_after
    );
    let (held_name, short_name) = (
        format!("{m}-cycle stalls (held)"),
        format!("{m}-cycle stalls, M = 3"),
    );
    for (name, r) in [
        ("clean", &clean),
        (held_name.as_str(), &held),
        (short_name.as_str(), &short_hold),
        ("20-cycle stalls, reported", &reported),
        ("20-cycle stalls, unreported", &unreported),
    ] {
        eprintln!(
            "{name}: {} true heel strikes, stance knee {:.2}°, {:.2} % at a torque limit, \
             Fig. 7.3b knee error after the re-arm {:.1} N·m",
            r.walk.heel_strikes,
            r.walk.stance.knee_rms.to_degrees(),
            100.0 * r.walk.torque_at_limit_share,
            r.knee_force_after
        );
    }
}
