//! Sensor faults of `[[sim.fault]]` against the shipped walk (`config/sim.toml`), judged by
//! the simulator's truth: a stuck knee encoder is refused by fusion before the stuck
//! reading is far from the truth, the controller then sends no torque command while it
//! stays stuck, and the true knee stays inside its stops; every other kind is refused or
//! ridden through. First in the in-process chain (plant → fusion → force term → law,
//! `stance_chain`), then with the real process set (`stance run`, lockstep,
//! recorded), read back from the recording.

use std::collections::BTreeMap;
use std::process::Command as Proc;

use stance_chain::{Chain, ChainOptions};
use stance_msgs::{Command, CommandMode, SimTruth, State, state_valid};
use stance_record::Recording;
use stance_tests::{bin, scratch_dir};

fn shipped_with(extra: &str) -> stance_config::RunConfig {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/sim.toml");
    let text = stance_testkit::with_stand_in_binaries(
        &std::fs::read_to_string(&path).unwrap(),
        "/bin/true",
    );
    let text = text.replace("\n[force]", &format!("\n{extra}\n[force]"));
    let bins = stance_config::BinarySearch { dirs: vec![] };
    stance_config::load_str(&path, &text, &bins).unwrap()
}

/// One stuck-knee-encoder run from `start` (s) for 1.5 s: (ms to refusal, how far the stuck
/// reading was from the truth by then (rad), the true knee speed at the onset (rad/s)).
fn stuck_knee(start: f64) -> (u64, f64, f64) {
    let dur = 1.5;
    let run = shipped_with(&format!(
        "[[sim.fault]]\nkind = \"stuck-encoder\"\njoint = \"knee\"\nstart_s = {start}\nduration_s = {dur}\n"
    ));
    let mut chain = Chain::new(&ChainOptions::from_run(&run).unwrap());
    let onset = (start * 1000.0).round() as u64;
    let end = ((start + dur) * 1000.0).round() as u64;
    let mut stuck_at = None;
    let mut refused_at = None;
    let mut worst_off: f64 = 0.0;
    let mut speed = 0.0;
    let (lo, hi) = (0.0, 2.094); // the knee's stops (URDF)
    for k in 0..(end + 500) {
        let c = chain.step();
        let q_true = c.truth.q[3];
        let valid = c.state.valid & state_valid::JOINTS != 0;
        if k == onset {
            speed = c.truth.qd[3].abs();
        }
        if (onset..end).contains(&k) {
            let held = *stuck_at.get_or_insert(c.raw.joints[0].position);
            if refused_at.is_none() {
                worst_off = worst_off.max((q_true - held).abs());
                if !valid {
                    refused_at = Some(k);
                }
            }
            if let Some(r) = refused_at {
                // Refused and no torque command while the encoder stays stuck.
                assert!(
                    !valid,
                    "{start} s, cycle {k}: the stuck knee was taken again ({r})"
                );
                assert_ne!(
                    c.command.mode(),
                    Some(CommandMode::Torque),
                    "{start} s, cycle {k}: torque commanded on a stuck encoder"
                );
            }
        }
        assert!(
            (lo - 0.05..=hi + 0.05).contains(&q_true),
            "{start} s, cycle {k}: the true knee at {q_true:.3} rad, past its stops"
        );
    }
    let r = refused_at.unwrap_or_else(|| panic!("{start} s: the stuck encoder was never refused"));
    (r - onset, worst_off, speed)
}

/// Onsets across the stride (the walk's stride is about 1.2 s): wherever it sticks, the
/// reading is refused before it is 0.03 rad (1.7°) from the truth (the agreement tolerance,
/// 0.02 rad, plus a cycle's motion), which takes at most 20 ms when it sticks with the knee
/// moving at 2 rad/s or faster; a slow or turning knee takes longer to fall that far behind
/// (measured up to 82 ms at a turnaround).
#[test]
fn a_stuck_knee_encoder_is_refused_and_the_knee_stays_inside_its_stops() {
    let _machine = stance_tests::machine::shared();
    for start in [3.0, 3.3, 3.5, 3.7, 3.9, 4.1, 4.3, 4.6] {
        let (ms, off, speed) = stuck_knee(start);
        eprintln!(
            "stuck at {start} s (true knee {speed:.2} rad/s): refused after {ms} ms, the reading then {off:.4} rad off"
        );
        assert!(
            off < 0.03,
            "{start} s: the stuck reading was {off} rad off when refused"
        );
        if speed >= 2.0 {
            assert!(
                ms <= 20,
                "{start} s: refused {ms} ms after it stuck at {speed} rad/s"
            );
        }
    }
}

#[test]
fn the_walk_without_faults_never_has_encoder_and_velocity_disagree() {
    let _machine = stance_tests::machine::shared();
    let run = shipped_with("");
    let mut chain = Chain::new(&ChainOptions::from_run(&run).unwrap());
    for k in 0..8_000u64 {
        let c = chain.step();
        if k > 10 {
            assert_ne!(
                c.state.valid & state_valid::JOINTS,
                0,
                "cycle {k}: joints invalid without a fault"
            );
        }
    }
}

/// One insole sample that reads zero with its bits set (a dropped frame decoded as zeros;
/// no range check tells it from an unloaded foot), 30 times 123 ms apart over the walk:
/// where the leg truly stands, fused stance holds through the sample and the next 12 (a
/// false toe-off would start the swing law, which flexes a loaded knee at its torque
/// limit), each is counted as a flicker, and the walk takes as many steps as without them.
#[test]
fn a_zero_insole_sample_of_a_standing_leg_is_not_taken_for_toe_off() {
    let _machine = stance_tests::machine::shared();
    let starts: Vec<u64> = (0..30).map(|i| 2_000 + 123 * i).collect();
    let faults: String = starts
        .iter()
        .map(|ms| {
            format!(
                "[[sim.fault]]\nkind = \"zero-reading\"\nsensor = \"insole\"\nstart_s = {:.3}\nduration_s = 0.001\n",
                *ms as f64 * 1e-3
            )
        })
        .collect();
    let stance = stance_msgs::Domain::Stance.to_raw();
    let toe_offs = |extra: &str| {
        let mut chain = Chain::new(&ChainOptions::from_run(&shipped_with(extra)).unwrap());
        let (mut domains, mut truth, mut toe_offs) = (Vec::new(), Vec::new(), 0);
        for k in 0..7_000usize {
            let c = chain.step();
            if k > 0 && domains[k - 1] == stance && c.state.domain != stance {
                toe_offs += 1;
            }
            domains.push(c.state.domain);
            truth.push(c.truth);
        }
        (domains, truth, toe_offs, chain.fusion_counters())
    };
    let (domains, truth, steps, counters) = toe_offs(&faults);
    let (_, _, clean_steps, clean_counters) = toe_offs("");
    let mut tested = 0;
    for &k in &starts {
        let k = k as usize;
        // The leg truly stands from 20 ms before the sample to 20 ms after, and fusion had
        // it in stance before.
        let standing = truth[k - 20..k + 20].iter().all(|t| t.domain == stance);
        if !(standing && domains[k - 1] == stance) {
            continue;
        }
        tested += 1;
        for (j, d) in domains[k..k + 13].iter().enumerate() {
            assert_eq!(
                *d,
                stance,
                "cycle {}: one zero insole sample at cycle {k} ended fused stance on a standing leg",
                k + j
            );
        }
    }
    assert!(tested >= 10, "only {tested} samples fell in a true stance");
    assert!(
        counters.domain_flickers >= tested as u64,
        "{} flickers counted for {tested} zero samples in stance",
        counters.domain_flickers
    );
    assert_eq!(
        steps, clean_steps,
        "toe-offs with the zero samples and without"
    );
    eprintln!(
        "{tested} zero samples in a true stance, {} flickers counted ({} without the faults), {steps} toe-offs as without them",
        counters.domain_flickers, clean_counters.domain_flickers
    );
}

/// One lost sample of all contact sensing (insole and load cell together), 16 times 263 ms
/// apart over the walk, at every phase of the stride: fusion holds the domain over it
/// (`[fusion.domain] invalid_hold`, 5 ms), never publishes `Unknown`, and the true walk takes
/// the same heel strikes as without the faults. Without the hold (`invalid_hold = 0`) the
/// same samples make `Unknown` (the controller's safe command) for one cycle each: the next
/// valid load resumes the stance or swing the loss interrupted. (Before the resume, a
/// stance restarted from the load band: one in late stance cost 40 ms of safe damping at
/// toe-off and 3 extra true heel strikes in the seed-1 walk, 2026-12-25.) A loss one cycle
/// past the hold (6 ms) is resumed and walks like the clean walk; a 20 ms loss is
/// `Unknown` from 6 ms on, and no longer than it lasts.
#[test]
fn a_lost_contact_sample_is_held_over_and_a_longer_loss_is_unknown() {
    let _machine = stance_tests::machine::shared();
    // 16 (the fault list holds 32, two per loss), 263 ms apart: every phase of the stride.
    let starts: Vec<u64> = (0..16).map(|i| 2_000 + 263 * i).collect();
    let dropouts = |dur_s: f64| -> String {
        starts
            .iter()
            .flat_map(|ms| {
                ["insole", "load-cell"].map(|sensor| {
                    format!(
                        "[[sim.fault]]\nkind = \"dropout\"\nsensor = \"{sensor}\"\nstart_s = {:.3}\nduration_s = {dur_s}\n",
                        *ms as f64 * 1e-3
                    )
                })
            })
            .collect()
    };
    let unknown = stance_msgs::Domain::Unknown.to_raw();
    let stance = stance_msgs::Domain::Stance.to_raw();
    let walk = |extra: &str| {
        let mut chain = Chain::new(&ChainOptions::from_run(&shipped_with(extra)).unwrap());
        let (mut domains, mut heel_strikes, mut last_true) = (Vec::new(), 0, None);
        for _ in 0..7_000usize {
            let c = chain.step();
            if last_true.is_some_and(|d| d != stance) && c.truth.domain == stance {
                heel_strikes += 1;
            }
            last_true = Some(c.truth.domain);
            domains.push(c.state.domain);
        }
        (domains, heel_strikes, chain.fusion_counters())
    };
    let (clean_domains, clean_strikes, _) = walk("");
    let first_known = clean_domains.iter().position(|d| *d != unknown).unwrap();
    let (domains, strikes, counters) = walk(&dropouts(0.001));
    let unknown_after_start = |ds: &[u32]| {
        ds.iter()
            .enumerate()
            .skip(first_known + 1)
            .filter(|(_, d)| **d == unknown)
            .map(|(k, _)| k)
            .collect::<Vec<_>>()
    };
    assert_eq!(
        unknown_after_start(&domains),
        Vec::<usize>::new(),
        "cycles published Unknown over one lost contact sample"
    );
    assert_eq!(counters.domain_held, 16, "{counters:?}");
    assert_eq!(
        strikes, clean_strikes,
        "true heel strikes with the lost samples and without"
    );
    // Without the hold: Unknown at every lost sample, and the walk is not the same.
    let (domains, strikes_no_hold, _) = walk(&format!(
        "{}[fusion.domain]\ninvalid_hold = 0.0\n",
        dropouts(0.001)
    ));
    let no_hold_unknown = unknown_after_start(&domains);
    assert!(
        starts
            .iter()
            .all(|k| no_hold_unknown.contains(&(*k as usize))),
        "without the hold a lost sample is Unknown at once"
    );
    // A loss past the hold: Unknown from the first sample after it (5 ms after the last
    // valid one), for as long as it lasts.
    // Without the hold each is Unknown for its one cycle only: the next valid load resumes
    // the stance or swing it interrupted.
    assert_eq!(no_hold_unknown.len(), starts.len(), "{no_hold_unknown:?}");
    // 6 ms: one cycle past the hold, then resumed: the clean walk's heel strikes (11 before
    // the resume, when the first load after Unknown had to be confirmed from the band).
    let (_, strikes_6ms, _) = walk(&dropouts(0.006));
    assert_eq!(strikes_6ms, clean_strikes, "6 ms losses");
    let (domains, strikes_20ms, _) = walk(&dropouts(0.02));
    for &k in &starts {
        let k = k as usize;
        assert!(
            domains[k..k + 5].iter().all(|d| *d != unknown),
            "cycle {k}: Unknown inside the hold"
        );
        assert!(
            domains[k + 6..k + 20].iter().all(|d| *d == unknown),
            "cycle {k}: a 20 ms loss not Unknown past the hold: {:?}",
            &domains[k..k + 20]
        );
        // The first valid load after it resumes the interrupted domain.
        assert_ne!(
            domains[k + 20],
            unknown,
            "cycle {k}: not resumed after the loss"
        );
    }
    eprintln!(
        "true heel strikes: {clean_strikes} clean, {strikes} with 16 lost contact samples held \
         over, {strikes_no_hold} without the hold ({} Unknown cycles), {strikes_6ms} with 6 ms \
         losses, {strikes_20ms} with 20 ms losses",
        no_hold_unknown.len()
    );
}

/// Every other sensor and actuator fault kind of `[[sim.fault]]`, 0.5 s from 3.0 s in the
/// shipped walk: a faulted joint reading is refused in the cycle it arrives (no torque
/// command on it), other faults are ridden through, no command is non-finite or past a
/// torque limit, and the true joints stay inside their stops (0.05 rad of slack).
#[test]
fn each_fault_kind_is_refused_or_ridden_through_inside_the_stops() {
    let _machine = stance_tests::machine::shared();
    let cases: [(&str, bool); 8] = [
        ("kind = \"dropout\"\nsensor = \"encoder\"", true),
        ("kind = \"nan-burst\"\nsensor = \"encoder\"", true),
        // Fusion differentiates the angle while the drive velocity is NaN.
        ("kind = \"nan-burst\"\nsensor = \"joint-velocity\"", false),
        ("kind = \"dropout\"\nsensor = \"gyro\"", false),
        ("kind = \"dropout\"\nsensor = \"load-cell\"", false),
        ("kind = \"nan-burst\"\nsensor = \"insole\"", false),
        ("kind = \"load-cell-offset\"\nvalue = 0.1", false),
        (
            "kind = \"torque-disturbance\"\njoint = \"knee\"\nvalue = 20.0",
            false,
        ),
    ];
    let stops = [(0.0, 2.094), (-0.524, 0.349)]; // URDF knee, ankle
    let limits = [80.0, 120.0];
    for (fault, joint_reading) in cases {
        let run = shipped_with(&format!(
            "[[sim.fault]]\n{fault}\nstart_s = 3.0\nduration_s = 0.5\n"
        ));
        let mut chain = Chain::new(&ChainOptions::from_run(&run).unwrap());
        let mut torque_cmds_in_fault = 0;
        for k in 0..5_000u64 {
            let c = chain.step();
            let in_fault = (3_000..3_500).contains(&k);
            if in_fault && joint_reading {
                assert_eq!(
                    c.state.valid & state_valid::JOINTS,
                    0,
                    "{fault}: cycle {k}: the faulted joint reading was used"
                );
            }
            if in_fault && c.command.mode() == Some(CommandMode::Torque) {
                torque_cmds_in_fault += 1;
            }
            for j in 0..2 {
                let t = c.command.torque[j];
                assert!(
                    t.is_finite() && t.abs() <= limits[j] + 1e-9,
                    "{fault}: cycle {k}: joint {j} commanded {t} N·m"
                );
                let q = c.truth.q[3 + j];
                assert!(
                    (stops[j].0 - 0.05..=stops[j].1 + 0.05).contains(&q),
                    "{fault}: cycle {k}: true joint {j} at {q:.3} rad, past its stops"
                );
            }
        }
        if joint_reading {
            assert_eq!(
                torque_cmds_in_fault, 0,
                "{fault}: torque commanded on a faulted joint reading"
            );
        }
        eprintln!(
            "{}: {torque_cmds_in_fault} torque commands of 500 in the fault",
            fault.replace('\n', ", ")
        );
    }
}

/// A recorded cycle: its state, command and truth (each absent if not recorded).
type Cycle = (Option<State>, Option<Command>, Option<SimTruth>);

/// One lockstep run of the real process set (`config/sim.toml`) with `fault` added, 4 s of
/// simulated time, recorded: (state, command, truth) by cycle.
fn run_processes(dir: &std::path::Path, name: &str, fault: &str) -> BTreeMap<u64, Cycle> {
    let text = stance_tests::shipped_sim_toml()
        .replace("\n[force]", &format!("\n[[sim.fault]]\n{fault}\n\n[force]"));
    let config = dir.join(format!("{name}.toml"));
    std::fs::write(&config, text).unwrap();
    let mcap = dir.join(format!("{name}.mcap"));
    let out = Proc::new(bin("stance"))
        .arg("run")
        .arg(&config)
        .args(["--run-id", &format!("faults{name}{}", std::process::id())])
        .args([
            "--set",
            "sim.clock=lockstep",
            "--set",
            "sim.stop_after_s=4",
            "--set",
            "controller.force_wait_us=200000",
            "--set",
            "controller.qp.time_limit_us=1000000",
            "--set",
        ])
        .arg(format!("record.out={:?}", mcap.display().to_string()))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{name}: stance run: {}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let rec = Recording::read(std::fs::File::open(&mcap).unwrap()).unwrap();
    assert!(rec.complete, "{name}: recording not finished");
    let mut by_cycle: BTreeMap<u64, Cycle> = BTreeMap::new();
    for s in rec.samples::<State>().unwrap() {
        by_cycle.entry(s.sample.header.seq).or_default().0 = Some(s.sample);
    }
    for c in rec.samples::<Command>().unwrap() {
        by_cycle.entry(c.sample.header.seq).or_default().1 = Some(c.sample);
    }
    for t in rec.samples::<SimTruth>().unwrap() {
        by_cycle.entry(t.sample.header.seq).or_default().2 = Some(t.sample);
    }
    let _ = std::fs::remove_file(&mcap);
    by_cycle
}

/// The real process set, each fault kind 0.5 s from 3.0 s (the stuck encoder from 3.3 s,
/// mid-swing): a faulted joint reading is refused — a dropped or NaN encoder in the cycle it
/// arrives, a stuck one within 20 ms here (the knee is fast at 3.3 s; the in-process test
/// covers the whole stride) — and no torque is commanded on it afterwards; every command is
/// finite and inside its torque limit; the true joints stay inside their stops. Every cycle
/// of the run is in the recording with its state, command and truth.
#[test]
fn each_fault_kind_with_the_real_process_set() {
    let _machine = stance_tests::machine::shared();
    let dir = scratch_dir("faults-processes");
    let cases: [(&str, &str, bool); 9] = [
        (
            "stuck",
            "kind = \"stuck-encoder\"\njoint = \"knee\"\nstart_s = 3.3\nduration_s = 0.5",
            true,
        ),
        (
            "dropout-encoder",
            "kind = \"dropout\"\nsensor = \"encoder\"",
            true,
        ),
        (
            "nan-encoder",
            "kind = \"nan-burst\"\nsensor = \"encoder\"",
            true,
        ),
        (
            "nan-velocity",
            "kind = \"nan-burst\"\nsensor = \"joint-velocity\"",
            false,
        ),
        (
            "dropout-gyro",
            "kind = \"dropout\"\nsensor = \"gyro\"",
            false,
        ),
        (
            "dropout-load-cell",
            "kind = \"dropout\"\nsensor = \"load-cell\"",
            false,
        ),
        (
            "nan-insole",
            "kind = \"nan-burst\"\nsensor = \"insole\"",
            false,
        ),
        (
            "load-cell-offset",
            "kind = \"load-cell-offset\"\nvalue = 0.1",
            false,
        ),
        (
            "torque-disturbance",
            "kind = \"torque-disturbance\"\njoint = \"knee\"\nvalue = 20.0",
            false,
        ),
    ];
    let stops = [(0.0, 2.094), (-0.524, 0.349)]; // URDF knee, ankle
    let limits = [80.0, 120.0];
    for (name, fault, joint_reading) in cases {
        let fault = if fault.contains("start_s") {
            fault.to_string()
        } else {
            format!("{fault}\nstart_s = 3.0\nduration_s = 0.5")
        };
        let onset: u64 = if name == "stuck" { 3_300 } else { 3_000 };
        let cycles = run_processes(&dir, name, &fault);
        let missing = (0..4_000u64)
            .filter(|k| {
                cycles
                    .get(k)
                    .is_none_or(|(s, c, t)| s.is_none() || c.is_none() || t.is_none())
            })
            .count();
        assert_eq!(missing, 0, "{name}: cycles missing from the recording");
        let mut refused_at = None;
        let mut torque_in_fault = 0;
        for (&k, (s, c, t)) in cycles.range(..4_000) {
            let (s, c, t) = (s.unwrap(), c.unwrap(), t.unwrap());
            let in_fault = (onset..onset + 500).contains(&k);
            let valid = s.valid & state_valid::JOINTS != 0;
            if in_fault && joint_reading && refused_at.is_none() && !valid {
                refused_at = Some(k);
            }
            if in_fault && c.mode() == Some(CommandMode::Torque) {
                torque_in_fault += 1;
                if let Some(r) = refused_at {
                    assert!(
                        !joint_reading,
                        "{name}: cycle {k}: torque commanded on the faulted joint (refused at {r})"
                    );
                }
            }
            if in_fault && joint_reading && refused_at.is_some() {
                assert!(
                    !valid,
                    "{name}: cycle {k}: the faulted reading was taken again"
                );
            }
            for j in 0..2 {
                let tau = c.torque[j];
                assert!(
                    tau.is_finite() && tau.abs() <= limits[j] + 1e-9,
                    "{name}: cycle {k}: joint {j} commanded {tau} N·m"
                );
                let q = t.q[3 + j];
                assert!(
                    (stops[j].0 - 0.05..=stops[j].1 + 0.05).contains(&q),
                    "{name}: cycle {k}: true joint {j} at {q:.3} rad, past its stops"
                );
            }
        }
        if joint_reading {
            let r = refused_at.unwrap_or_else(|| panic!("{name}: never refused"));
            let ms = r - onset;
            let bound = if name == "stuck" { 20 } else { 0 };
            assert!(ms <= bound, "{name}: refused {ms} ms after the onset");
            eprintln!(
                "{name}: refused {ms} ms after the onset, {torque_in_fault} torque commands in the fault before"
            );
        } else {
            eprintln!(
                "{name}: ridden through, {torque_in_fault} torque commands of 500 in the fault"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
