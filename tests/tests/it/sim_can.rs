//! The full set with can-io in the loop (`config/sim-can.toml`): sim-plant emulates the MIT
//! drives and DBC sensors on the virtual bus, can-io owns the cycle. The walk tracks like
//! the direct simulation; killing the controller puts can-io in safe mode within M + 1
//! cycles and nothing of the dead controller is applied (checked from the torques the
//! emulated drives applied, `sim/truth.applied_torque`); the restarted controller gets
//! control back after the re-arm condition; a drive that goes silent is named and the
//! leg goes to safe mode; forged and garbage replies (and random load cell frames) from a
//! second node on the bus are named, put the leg in safe mode while they come, and never
//! make safe mode push past its bound; `safe_torque_max` and `[can.checks]` are validated;
//! in lockstep, can-io told to stop while its logger lags ends its run by itself.

use std::path::{Path, PathBuf};
use std::process::{Child, Command as Proc, Stdio};
use std::time::{Duration, Instant};

use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::{Command, Health, ProcessState, Role, SimTruth};
use stance_tests::{bin, scratch_dir};

/// The summary's entry of the process named `name`.
fn process_named<'a>(summary: &'a serde_json::Value, name: &str) -> &'a serde_json::Value {
    summary["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == name)
        .unwrap_or_else(|| panic!("no process {name:?} in {summary}"))
}

fn config_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../config")
}

fn built() {
    for b in [
        "stance",
        "stance-sim-plant",
        "stance-can-io",
        "stance-fusion",
        "stance-force-est",
        "stance-controller",
    ] {
        bin(b);
    }
}

/// `config/sim-can.toml` with `edit` applied, written to `dir` with its relative file
/// paths made absolute.
fn variant(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let cfg = config_dir();
    let text = std::fs::read_to_string(cfg.join("sim-can.toml")).unwrap();
    let abs = |t: String, key: &str, sub: &str| {
        t.replace(
            &format!("{key} = \"{sub}/"),
            &format!("{key} = \"{}/{sub}/", cfg.display()),
        )
    };
    let text = abs(
        abs(abs(text, "model", "model"), "gait", "gait"),
        "dbc",
        "can",
    );
    let path = dir.join("sim-can-variant.toml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn stance(args: &[&str]) -> Child {
    Proc::new(bin("stance"))
        .args(args)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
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

/// Runs a config with `extra` arguments and returns its summary (asserting a clean run).
fn run_summary(
    config: &Path,
    extra: &[&str],
    dir: &Path,
    name: &str,
) -> (serde_json::Value, String) {
    let json = dir.join(format!("{name}.json"));
    let rec = format!("record.out={}", dir.join(format!("{name}.mcap")).display());
    let mut args = vec![
        "run",
        config.to_str().unwrap(),
        "--summary-json",
        json.to_str().unwrap(),
        "--set",
        &rec,
    ];
    args.extend_from_slice(extra);
    let child = stance(&args);
    let (code, stdout, stderr) = finish(child);
    assert_eq!(code, 0, "{name}: stdout: {stdout}\nstderr: {stderr}");
    (summary(&json), stdout)
}

/// The overrides of a lockstep walk (as `stance compare` sets them): no deadline, so both
/// runs are the same every time, whatever the machine is doing.
const LOCKSTEP: [&str; 8] = [
    "--set",
    "sim.clock=lockstep",
    "--set",
    "sim.stop_after_s=6",
    "--set",
    "controller.force_wait_us=200000",
    "--set",
    "controller.qp.time_limit_us=1000000",
];

#[test]
fn the_full_set_over_the_virtual_bus_walks_like_the_direct_simulation() {
    let _machine = stance_tests::machine::shared();
    built();
    let dir = scratch_dir("sim-can-walk");
    let rms = |s: &serde_json::Value, d: &str, j: &str| s["walk"][d][j].as_f64().unwrap();
    let measures = [
        ("stance", "knee_rms"),
        ("swing", "knee_rms"),
        ("swing", "ankle_rms"),
    ];
    // Per measure, per seed: (direct, over CAN).
    let mut errors = vec![Vec::new(); measures.len()];
    for seed in ["1", "2", "3"] {
        let set_seed = format!("sim.seed={seed}");
        let mut args = LOCKSTEP.to_vec();
        args.extend(["--set", &set_seed]);
        let (direct, _) = run_summary(
            &config_dir().join("sim.toml"),
            &args,
            &dir,
            &format!("direct-{seed}"),
        );
        let (can, stdout) = run_summary(
            &config_dir().join("sim-can.toml"),
            &args,
            &dir,
            &format!("can-{seed}"),
        );
        assert!(stdout.contains("walking:"), "no walking section:\n{stdout}");
        assert_eq!(can["cycle_owner"], "can-io", "{can}");
        let names: Vec<&str> = can["processes"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| p["name"].as_str().unwrap())
            .collect();
        assert_eq!(
            names,
            [
                "logger",
                "bridge",
                "fusion",
                "force-est",
                "controller",
                "plant",
                "can-io"
            ]
        );
        // can-io ended the run after 6 s of simulated time, every cycle with its command
        // and every drive's reply (can-io's dropped samples are missing replies).
        assert_eq!(can["cycles"], 6000, "{can}");
        assert_eq!(can["deadline_misses"], 0, "{can}");
        let can_io = process_named(&can, "can-io");
        assert_eq!(can_io["dropped_samples"], 0, "{can_io}");
        // can-io leaves safe mode once (the re-arm at start) and never enters it again.
        assert_eq!(can["safe_entries"].as_u64().unwrap(), 0, "{can}");
        let strides = can["walk"]["strides"].as_u64().unwrap();
        assert!(strides >= 4, "seed {seed}: {strides} strides in 6 s");
        // The force estimate has its truth beside it over CAN too (the truth is numbered
        // by can-io's cycles).
        assert!(
            can["walk"]["force"]["samples"].as_u64().unwrap() > 4000,
            "{}",
            can["walk"]
        );
        for (e, (domain, joint)) in errors.iter_mut().zip(measures) {
            e.push((rms(&direct, domain, joint), rms(&can, domain, joint)));
        }
    }
    for (e, (domain, joint)) in errors.iter().zip(measures) {
        let median = |pick: fn(&(f64, f64)) -> f64| {
            let mut v: Vec<f64> = e.iter().map(pick).collect();
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let (d, c) = (median(|p| p.0), median(|p| p.1));
        eprintln!(
            "{domain} {joint} (seeds 1–3 {e:?}): median direct {d:.4} rad, over CAN {c:.4} rad"
        );
        // Over CAN the loop sees 16-bit position and 12-bit velocity counts, the DBC
        // sensors' counts and 12-bit torque commands: small perturbations of a walk whose
        // errors are a few hundredths of a radian, but a walk is chaotic and one seed can
        // stumble either way, hence the median over three seeds. "Close" is within 30 % of
        // the direct median, or 0.01 rad (0.6°); a mapping or timing bug (a sign, a gear
        // ratio, a reading one cycle off, a lost sensor) gives tenths of a radian.
        assert!(
            (c - d).abs() <= (0.3 * d).max(0.01),
            "{domain} {joint}: median over CAN {c:.4} rad vs direct {d:.4} rad ({e:?})"
        );
    }
}

/// The same set with CiA 402 drives (knee and ankle, CST over PDOs) walks over the virtual
/// bus: can-io maps the emulated drives' PDOs over SDO, enables them and drives them with
/// RPDO + SYNC every cycle, in lockstep so the run does not depend on the machine.
#[test]
fn cia402_drives_over_the_virtual_bus_walk_too() {
    let _machine = stance_tests::machine::shared();
    built();
    let dir = scratch_dir("sim-can-cia402");
    let cfg = variant(&dir, |t| {
        let t = t.replace(
            "protocol = \"mit\"\nnode_id = 1\nmodel = \"AK10-9\"",
            "protocol = \"cia402\"\nnode_id = 1\ncounts_per_rev = 16384",
        );
        t.replace(
            "protocol = \"mit\"\nnode_id = 2\nmodel = \"AK10-9\"",
            "protocol = \"cia402\"\nnode_id = 2\ncounts_per_rev = 16384",
        )
    });
    let text = std::fs::read_to_string(&cfg).unwrap();
    assert_eq!(text.matches("protocol = \"cia402\"").count(), 2, "{text}");
    let mut args = LOCKSTEP.to_vec();
    args[3] = "sim.stop_after_s=4";
    let (can, stdout) = run_summary(&cfg, &args, &dir, "cia402");
    assert!(stdout.contains("walking:"), "no walking section:\n{stdout}");
    assert_eq!(can["cycle_owner"], "can-io", "{can}");
    assert_eq!(can["cycles"], 4000, "{can}");
    assert_eq!(can["deadline_misses"], 0, "{can}");
    assert_eq!(
        process_named(&can, "can-io")["dropped_samples"],
        0,
        "{}",
        process_named(&can, "can-io")
    );
    assert_eq!(can["safe_entries"].as_u64().unwrap(), 0, "{can}");
    assert!(
        can["walk"]["strides"].as_u64().unwrap() >= 2,
        "{}",
        can["walk"]
    );
    // PD-like swing tracking over CiA 402 as over MIT: a wrong scaling (per mille of rated
    // torque, counts per revolution) or sign gives tenths of a radian.
    let swing = can["walk"]["swing"]["knee_rms"].as_f64().unwrap();
    assert!(swing < 0.2, "swing knee RMS {swing:.3} rad over CiA 402");
}

/// Everything the observer collected, with the time it saw each sample.
#[derive(Default)]
struct Seen {
    truth: Vec<SimTruth>,
    /// Fusion's `state`.
    states: Vec<stance_msgs::State>,
    commands: Vec<Command>,
    can_io: Vec<Health>,
    controller_pid: Option<u32>,
    /// can-io's frames to the MIT drives on the bus (ids 1 and 2), as they were sent.
    drive_frames: Vec<stance_msgs::CanFrame>,
    /// Steps the emulating plant took on its own time-out (its last health sample).
    plant_timeout_steps: u64,
}

struct Observer {
    truth: stance_ipc::Subscriber<SimTruth>,
    states: stance_ipc::Subscriber<stance_msgs::State>,
    commands: stance_ipc::Subscriber<Command>,
    health: stance_ipc::Subscriber<Health>,
    frames: stance_ipc::Subscriber<stance_msgs::CanFrame>,
    /// In lockstep the cycle owner waits for this reader's acknowledgements too, so that it
    /// sees every sample (a normal-priority test thread next to a SCHED_FIFO lockstep chain).
    acks: stance_process::AckPublisher,
    seen: Seen,
    /// The node the subscribers belong to (dropped after them).
    _ipc: Ipc,
}

impl Observer {
    fn open(run_id: &str) -> Self {
        let ipc = Ipc::open(&RunId::new(run_id).unwrap(), "observer").unwrap();
        Self {
            truth: ipc.subscriber::<SimTruth>(512, WaitStrategy::Spin).unwrap(),
            states: ipc
                .subscriber::<stance_msgs::State>(512, WaitStrategy::Spin)
                .unwrap(),
            commands: ipc.subscriber::<Command>(512, WaitStrategy::Spin).unwrap(),
            health: ipc.subscriber::<Health>(512, WaitStrategy::Spin).unwrap(),
            frames: ipc
                .subscriber_on::<stance_msgs::CanFrame>("can/leg0", 512, WaitStrategy::Spin)
                .unwrap(),
            acks: {
                let mut a = stance_process::AckPublisher::new(&ipc, Role::Unknown).unwrap();
                a.announce();
                a
            },
            seen: Seen::default(),
            _ipc: ipc,
        }
    }

    fn drain(&mut self) {
        let mut newest = None;
        while let Ok(Some(t)) = self.truth.try_next() {
            newest = Some(t.header.seq);
            self.seen.truth.push(t);
        }
        while let Ok(Some(c)) = self.commands.try_next() {
            self.seen.commands.push(c);
        }
        while let Ok(Some(x)) = self.states.try_next() {
            self.seen.states.push(x);
        }
        while let Ok(Some(h)) = self.health.try_next() {
            match h.header.role() {
                Some(Role::CanIo) => self.seen.can_io.push(h),
                Some(Role::Controller) => self.seen.controller_pid = Some(h.pid),
                Some(Role::SimPlant) => self.seen.plant_timeout_steps = h.deadline_misses,
                _ => {}
            }
        }
        while let Ok(Some(f)) = self.frames.try_next() {
            if f.header.role() == Some(Role::CanIo) && (f.id == 1 || f.id == 2) && f.len == 8 {
                self.seen.drive_frames.push(f);
            }
        }
        match newest {
            Some(k) => self.acks.ack(k),
            None => self.acks.remind(),
        }
    }

    /// Waits for can-io's first health sample that is `first`, then until it has cycled
    /// `cycles` more; returns that sample, or `None` if that did not happen within `within`
    /// (the run ended first).
    fn try_walk_from(
        &mut self,
        first: impl Fn(&Health) -> bool,
        cycles: u64,
        within: Duration,
    ) -> Option<Health> {
        let end = Instant::now() + within;
        let armed = loop {
            self.drain();
            if let Some(h) = self.seen.can_io.iter().find(|h| first(h)) {
                break *h;
            }
            if Instant::now() >= end {
                return None;
            }
            std::thread::sleep(Duration::from_millis(1));
        };
        while self
            .seen
            .can_io
            .last()
            .is_none_or(|h| h.header.seq < armed.header.seq + cycles)
        {
            self.for_a_while(Duration::from_millis(5));
            if Instant::now() >= end {
                return None;
            }
        }
        Some(armed)
    }

    fn for_a_while(&mut self, d: Duration) {
        let end = Instant::now() + d;
        while Instant::now() < end {
            self.drain();
            std::thread::sleep(Duration::from_micros(500));
        }
    }
}

fn is_state(h: &Health, s: ProcessState) -> bool {
    h.state() == Some(s)
}

/// The controller killed with SIGKILL mid-stride (in lockstep hung with SIGSTOP first, then
/// killed): can-io enters safe mode within M + 1 cycles of its last command and the drives
/// get nothing beyond damping from then on; in lockstep (`lockstep`) the restarted
/// controller also gets control back after R fresh commands. The lockstep run checks the whole sequence whatever the machine does (every wait
/// is for a sample, none for a deadline); the real-time run checks what holds under any load
/// (on a loaded 2-CPU machine a debug-build set misses deadlines, and whether R fresh
/// commands come in a row depends on the load, not on can-io).
fn kill_the_controller(lockstep: bool) -> Option<serde_json::Value> {
    built();
    let dir = scratch_dir(if lockstep {
        "sim-can-kill-lockstep"
    } else {
        "sim-can-kill"
    });
    // The shipped file as it is: its controller restarts on failure (at most 3 times).
    let cfg = variant(&dir, |t| t);
    let json = dir.join("summary.json");
    // In real time the walk must first be armed for 2.5 s. A debug build on a slow host has
    // drive replies come a cycle late now and then, which can-io rightly rejects as
    // duplicates and answers with safe mode (2026-12-24: never armed for 2.5 s in one of
    // five suite runs, with ppoll overshooting 14 µs p50, 315 µs p99): such a run tests
    // nothing here and is run again, at most three times, each attempt reported.
    let attempts = if lockstep { 1 } else { 3 };
    let mut armed_run = None;
    for attempt in 1..=attempts {
        let run_id = format!(
            "simcankill{}{}{attempt}",
            std::process::id(),
            u8::from(lockstep)
        );
        let mut args = vec![
            "run",
            cfg.to_str().unwrap(),
            "--run-id",
            &run_id,
            "--duration",
            if lockstep { "30" } else { "9" },
            "--set",
            "record.enabled=false",
            "--summary-json",
            json.to_str().unwrap(),
        ];
        if lockstep {
            // A cycle without its command waits up to the lockstep time-out (1 s), never a
            // deadline: M + 1 of them take M + 1 s (11 s with sim-can.toml's M = 10).
            args.extend([
                "--set",
                "sim.clock=lockstep",
                "--set",
                "controller.force_wait_us=200000",
            ]);
            args.extend(["--set", "controller.qp.time_limit_us=1000000"]);
        }
        let child = stance(&args);
        let mut o = Observer::open(&run_id);
        // Walk until can-io is running (armed) for 2.5 s: mid-stride of the third stride.
        let within = Duration::from_secs(if lockstep { 30 } else { 12 });
        if o.try_walk_from(|h| is_state(h, ProcessState::Running), 2500, within)
            .is_some()
        {
            armed_run = Some((child, o));
            break;
        }
        let (code, _, stderr) = finish(child);
        let states: Vec<&str> = stderr
            .lines()
            .filter(|l| l.contains("can-io: cycle") || l.contains("receive errors"))
            .take(6)
            .collect();
        eprintln!(
            "attempt {attempt}: can-io not armed for 2.5 s in the run (exit {code}); its first reports:\n  {}",
            states.join("\n  ")
        );
    }
    let (child, mut o) =
        armed_run.unwrap_or_else(|| panic!("can-io never armed for 2.5 s in {attempts} runs"));
    let pid = o.seen.controller_pid.expect("the controller's health");
    if lockstep {
        // A lockstep cycle without its command waits 1 s, so a restart (~1 s) would come
        // back within the M hold cycles and safe mode would never be needed: hang the
        // controller first (SIGSTOP), let can-io go safe, then kill it.
        // SAFETY: kill has no memory-safety preconditions; pid is the controller's own.
        assert_eq!(unsafe { libc::kill(pid as i32, libc::SIGSTOP) }, 0);
        let until = Instant::now() + Duration::from_secs(20);
        while !o
            .seen
            .can_io
            .last()
            .is_some_and(|h| is_state(h, ProcessState::Safe))
        {
            o.for_a_while(Duration::from_millis(10));
            assert!(
                Instant::now() < until,
                "can-io never went safe with the controller hung"
            );
        }
        // A few safe cycles before the kill (each waits the 1 s time-out).
        o.for_a_while(Duration::from_secs(2));
    }
    // Every command published before this instant is the old controller's (in lockstep it
    // has been stopped since long before; the restart comes only after the kill).
    let kill_ns = stance_rt::MonotonicClock::now();
    // SAFETY: kill has no memory-safety preconditions; pid is the controller's own.
    assert_eq!(unsafe { libc::kill(pid as i32, libc::SIGKILL) }, 0);
    // Lockstep: the restart (~1 s), then R cycles to re-arm.
    o.for_a_while(Duration::from_secs(if lockstep { 8 } else { 4 }));
    let (code, stdout, stderr) = finish(child);
    o.drain();
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");

    let seen = &o.seen;
    // The dead controller's last command: published before the kill (a command published
    // in the microseconds the signal takes is still its own; a restarted controller needs
    // far longer to load its model and publish).
    let last_dead = seen
        .commands
        .iter()
        .filter(|c| c.header.publish_ns < kill_ns + 200_000)
        .map(|c| c.header.seq)
        .max()
        .expect("commands before the kill");
    // The first safe-mode sample of can-io after it: the transition is published during
    // the cycle it happens in, before that cycle's number is written (hence + 1).
    let safe = seen
        .can_io
        .iter()
        .find(|h| h.header.seq + 1 >= last_dead && is_state(h, ProcessState::Safe))
        .expect("can-io entered safe mode");
    let k_safe = safe.header.seq + 1;
    let shipped_loop = load_variant(|t| t).unwrap().loop_;
    let (m, rearm) = (
        u64::from(shipped_loop.hold_cycles),
        u64::from(shipped_loop.rearm_cycles),
    );
    eprintln!(
        "last command of the dead controller: cycle {last_dead}; can-io safe at cycle {k_safe} ({} cycles later)",
        k_safe - last_dead
    );
    assert!(
        k_safe <= last_dead + m + 1,
        "safe mode at cycle {k_safe}, last command {last_dead}, M = {m}"
    );
    // Back to control (lockstep): can-io runs again after the restarted controller's re-arm.
    let rearmed = seen
        .can_io
        .iter()
        .find(|h| h.header.seq > k_safe && is_state(h, ProcessState::Running));
    if lockstep {
        let rearmed = rearmed.expect("can-io back to control after the restart");
        let first_new = seen
            .commands
            .iter()
            .filter(|c| c.header.publish_ns > kill_ns + 200_000)
            .map(|c| c.header.seq)
            .min()
            .expect("commands of the restarted controller");
        assert!(
            rearmed.header.seq + 1 >= first_new + rearm - 1,
            "re-armed at {} before {rearm} fresh commands from {first_new}",
            rearmed.header.seq
        );
    }
    // What the drives applied between the safe entry and the re-arm (or the end): can-io's
    // damping (−d q̇ with d = [2, 1] N·m·s/rad), never a command. Allowance: the drives'
    // measured velocity (sensor noise 0.01 rad/s, one 12-bit count) times d, plus one torque
    // count.
    // By cycle: sim/truth k is the step that applied cycle k's commands (see the emulator),
    // from the cycle after the safe entry to the one before the re-arm (whose commands are
    // the controller's again).
    let safe_from = k_safe + 1;
    let safe_to = rearmed.map_or(u64::MAX, |h| h.header.seq);
    let window: Vec<&SimTruth> = seen
        .truth
        .iter()
        .filter(|t| t.header.seq >= safe_from && t.header.seq < safe_to)
        .collect();
    // The safe window lasts at least until R fresh commands of the restarted controller
    // came (R, [loop] rearm_cycles): in lockstep the restart's few cycles (each waits the 1 s
    // time-out) and the R re-arm cycles; in real time the restart (tens of ms, as fast as the
    // machine spawns the controller and loads its model) and the R cycles.
    let least = (rearm - 1) as usize;
    assert!(
        window.len() > least,
        "{} truth samples in safe mode",
        window.len()
    );
    let d: [f64; 2] = [2.0, 1.0]; // can.safe_damping
    let dead_torque = seen
        .commands
        .iter()
        .find(|c| c.header.seq == last_dead)
        .map(|c| c.torque);
    // Safe mode sends −d q̇ with q̇ the rate of the believed positions over the last 4–8
    // cycles, the newest up to lost_after = 3 cycles old (can-io's plausibility module), or
    // zero torque for a lost drive. On a loaded machine which readings those were cannot be
    // told from outside, so the check is the bound every such torque obeys and no
    // controller's command does: |τ| ≤ d · (max |q̇| + the rate's resolution) over the safe
    // window and the 12 cycles before, plus a torque count of slack.
    //
    // In lockstep by cycle number; in real time by publication time: there the emulating
    // plant takes steps of its own on its time-out, which repeat the number of the cycle
    // whose commands the drives hold, so a window by number says little about time. (Until
    // 2026-12-24 it numbered them one past the last, and its numbers ran ahead of can-io's.)
    let first_seq = window.iter().map(|t| t.header.seq).min().unwrap_or(0);
    let safe_entry_ns = safe.header.publish_ns;
    let rearm_ns = rearmed.map_or(u64::MAX, |r| r.header.publish_ns);
    let rates: Vec<&SimTruth> = seen
        .truth
        .iter()
        .filter(|t| {
            if lockstep {
                t.header.seq + 12 >= first_seq && t.header.seq < safe_to
            } else {
                t.header.publish_ns + 12_000_000 >= safe_entry_ns && t.header.publish_ns <= rearm_ns
            }
        })
        .collect();
    // 14-bit joint positions differenced over at least 4 ms: about 0.1 rad/s, doubled.
    let rate_resolution = 0.2;
    // What can-io sent the drives from the safe entry on (the frames of a cycle go out before
    // its health sample): never more than damping. This is the safety authority's own
    // output, whatever the bus and the emulated drives then make of it.
    let codec = stance_can::mit::MitRanges::for_model_name("AK10-9").unwrap();
    let gear = 2.0; // can.<joint>.gear_ratio
    // A cycle's frames go out before its health sample: the safe frames are those after the
    // first safe sample and before the last health sample ahead of the re-arm (the re-arm
    // cycle's own frames carry the controller's command again).
    let safe_sent_from = safe_entry_ns;
    let safe_sent_to = rearmed.map_or(u64::MAX, |r| {
        seen.can_io
            .iter()
            .filter(|h| h.header.seq < r.header.seq)
            .map(|h| h.header.publish_ns)
            .max()
            .unwrap_or(0)
    });
    let sent: Vec<&stance_msgs::CanFrame> = seen
        .drive_frames
        .iter()
        .filter(|f| f.header.publish_ns > safe_sent_from && f.header.publish_ns < safe_sent_to)
        .collect();
    assert!(
        sent.len() > 2 * least,
        "{} frames to the drives in safe mode",
        sent.len()
    );
    for f in &sent {
        let j = (f.id - 1) as usize;
        let frame = stance_can::CanFrame::new_standard(f.id, &f.data[..8]).unwrap();
        let req = stance_can::mit::MitCodec::new(f.id as u8, codec)
            .decode_request(&frame)
            .unwrap();
        let stance_can::mit::MitRequest::Command(c) = req else {
            continue; // enter / exit motor mode, zero position
        };
        let peak_rate = rates.iter().map(|t| t.qd[3 + j].abs()).fold(0.0, f64::max);
        // can-io differences believed positions over at least MIN_RATE_SPAN (4) cycles. In
        // real time the emulated plant steps on its own time-out when a can-io cycle comes
        // late (a loaded machine), so those readings can hold one step more of motion than
        // the cycles they span: 5 steps over 4 periods. (Lockstep never steps on a time-out.)
        let span = 4.0; // MIN_RATE_SPAN, processes/can-io/src/plausibility.rs
        let extra_step = if lockstep { 1.0 } else { (span + 1.0) / span };
        // One torque count at the joint is 130 N·m / 2048 ≈ 0.06 N·m.
        let bound = d[j] * (peak_rate * extra_step + rate_resolution) + 0.2;
        assert!(
            c.kp == 0.0 && (c.torque * gear).abs() <= bound,
            "can-io sent joint {j} {:.3} N·m (kp {}) in safe mode, more than damping ({bound:.3} N·m; the plant took {} time-out steps in the run)",
            c.torque * gear,
            c.kp,
            seen.plant_timeout_steps
        );
    }
    // What the drives applied (lockstep: every step applies the frames of its own cycle, the
    // emulator replies at once and never steps on a time-out): damping only. In real time a
    // drive applies its last frame until the next one reaches it, and a step the emulator
    // takes on its time-out (can-io late on a loaded machine) still applies the held command
    // right after the safe entry; which frame a step applied cannot be told from the truth
    // there, so the frames above are the check.
    if lockstep {
        for (j, dj) in d.iter().enumerate() {
            let peak_rate = rates.iter().map(|t| t.qd[3 + j].abs()).fold(0.0, f64::max);
            let bound = dj * (peak_rate + rate_resolution) + 0.1;
            for t in &window {
                let applied = t.applied_torque[j];
                assert!(
                    applied.abs() <= bound,
                    "joint {j} applied {applied:.3} N·m in safe mode (cycle {}), more than damping can give ({bound:.3} N·m; dead command {dead_torque:?})",
                    t.header.seq
                );
            }
        }
    }
    Some(summary(&json))
}

#[test]
fn killing_the_controller_puts_can_io_in_safe_mode_in_real_time() {
    let _machine = stance_tests::machine::alone();
    let s = kill_the_controller(false).unwrap();
    assert!(s["safe_entries"].as_u64().unwrap() >= 1, "{s}");
}

#[test]
fn killing_the_controller_in_lockstep_gives_safe_mode_and_a_restart_rearms_it() {
    let _machine = stance_tests::machine::shared();
    let s = kill_the_controller(true).unwrap();
    let ctl = s["processes"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "controller")
        .unwrap();
    assert_eq!(ctl["restarts"], 1, "{ctl}");
    assert!(s["safe_entries"].as_u64().unwrap() >= 1, "{s}");
}

/// can-io (the cycle owner) stalled for 8 ms mid-run (SIGSTOP): the emulated drives step on
/// their 2 ms time-out meanwhile, and afterwards the truth of cycle k is still the step of
/// cycle k: fusion's knee of cycle k and the true knee of cycle k agree to the encoder's
/// resolution (median 0.0001–0.0002 rad in 4 runs, 0.0012–0.0015 against the next cycle's).
/// When the plant counted its steps instead, every time-out step put the truth's numbers one
/// further ahead of can-io's: 0.0144 rad (37 time-out steps; 2026-12-24). The stall also puts
/// can-io in safe mode (the backlog of replies reads as duplicates: `safe-implausible-reply`)
/// for the rest of the run, which this test does not judge; fusion goes on either way.
#[test]
fn a_stalled_cycle_owner_leaves_the_truth_numbered_by_its_cycles() {
    let _machine = stance_tests::machine::alone();
    built();
    let dir = scratch_dir("sim-can-stall");
    let cfg = variant(&dir, |t| t);
    let run_id = format!("simcanstall{}", std::process::id());
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--run-id",
        &run_id,
        "--duration",
        "7",
        "--set",
        "record.enabled=false",
    ]);
    let mut o = Observer::open(&run_id);
    // Armed or not: a debug build on a slow host has can-io's replies come a cycle late now
    // and then, which reads as duplicates and safe mode (2026-12-24: armed for 2 cycles of
    // 7 s, with ppoll overshooting 12 µs p50, 306 µs p99), and the numbering is the same.
    let armed = o
        .try_walk_from(|h| h.header.seq > 0, 2000, Duration::from_secs(30))
        .expect("can-io did not cycle 2000 cycles within 30 s");
    let timeouts_before = o.seen.plant_timeout_steps;
    // SAFETY: kill has no memory-safety preconditions; the pid is can-io's own.
    assert_eq!(unsafe { libc::kill(armed.pid as i32, libc::SIGSTOP) }, 0);
    std::thread::sleep(Duration::from_millis(8));
    // SAFETY: as above.
    assert_eq!(unsafe { libc::kill(armed.pid as i32, libc::SIGCONT) }, 0);
    let resumed_ns = stance_rt::MonotonicClock::now();
    o.for_a_while(Duration::from_secs(3));
    let (code, stdout, stderr) = finish(child);
    o.drain();
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    assert!(
        o.seen.plant_timeout_steps > timeouts_before,
        "the plant took no time-out step during the stall ({timeouts_before} before, {} after): the test saw nothing",
        o.seen.plant_timeout_steps
    );
    // The first truth of each cycle (the plant's further steps before can-io's next cycle
    // repeat its number).
    let mut truth = std::collections::BTreeMap::new();
    for t in &o.seen.truth {
        truth.entry(t.header.seq).or_insert(*t);
    }
    // From 100 ms after the stall on (can-io may be in safe mode by then: fusion goes on).
    let median_apart = |lag: u64| {
        let mut apart: Vec<f64> = o
            .seen
            .states
            .iter()
            .filter(|x| {
                x.header.publish_ns > resumed_ns + 100_000_000
                    && x.valid & stance_msgs::state_valid::JOINTS != 0
            })
            .filter_map(|x| {
                truth
                    .get(&(x.header.seq + lag))
                    .map(|t| (t.q[3] - x.q[3]).abs())
            })
            .collect();
        assert!(apart.len() > 1_000, "{} cycles compared", apart.len());
        apart.sort_by(f64::total_cmp);
        apart[apart.len() / 2]
    };
    let (same, next) = (median_apart(0), median_apart(1));
    eprintln!(
        "{} time-out steps in the stall; fused − true knee, median: truth of the same cycle {same:.5} rad, of the next {next:.5}",
        o.seen.plant_timeout_steps - timeouts_before
    );
    assert!(
        same <= 0.0005,
        "the truth of cycle k is {same:.5} rad (median) off cycle k's fused knee after the stall (the next cycle's truth: {next:.5})"
    );
}

#[test]
fn a_drive_that_stops_answering_puts_the_leg_in_safe_mode_and_is_named() {
    let _machine = stance_tests::machine::alone();
    built();
    let dir = scratch_dir("sim-can-silent");
    let cfg = variant(&dir, |t| {
        t.replace(
            "\n[force]",
            "\n[[sim.fault]]\nkind = \"drive-silent\"\njoint = \"ankle\"\nstart_s = 2.0\nduration_s = 60.0\n\n[force]",
        )
    });
    let run_id = format!("simcansilent{}", std::process::id());
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--run-id",
        &run_id,
        "--duration",
        "6",
        "--set",
        "record.enabled=false",
    ]);
    let mut o = Observer::open(&run_id);
    o.for_a_while(Duration::from_secs(5));
    let (code, stdout, stderr) = finish(child);
    o.drain();
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    assert!(
        stderr.contains("ankle drive (MIT, CAN id 0x02) stopped answering"),
        "no report naming the ankle drive:\n{stderr}"
    );
    let safe = o
        .seen
        .can_io
        .iter()
        .find(|h| is_state(h, ProcessState::Safe) && h.header.seq > 100);
    assert!(safe.is_some(), "can-io never entered safe mode");
    // The knee keeps stepping the plant alone: simulated time (the truth's stamp) goes on
    // past the fault's start at 2 s.
    let sim_s = |t: &SimTruth| t.header.stamp_ns as f64 * 1e-9;
    let after: Vec<&SimTruth> = o.seen.truth.iter().filter(|t| sim_s(t) > 2.2).collect();
    assert!(after.len() > 100, "the plant stopped with the silent drive");
    // The silent ankle drive (its watchdog is 20 ms) applies nothing once it expired.
    let late: Vec<&SimTruth> = o.seen.truth.iter().filter(|t| sim_s(t) > 2.1).collect();
    assert!(!late.is_empty());
    assert!(late.iter().all(|t| t.applied_torque[1] == 0.0));
}

/// A panic in can-io's cycle (injected at cycle 2500, 2.5 s of simulated time) still sends
/// every drive its shutdown frames — zero torque, then "exit motor mode" — before can-io
/// exits with an error naming the panic. can-io is made non-critical here so that the plant
/// goes on stepping (on its time-out) after it: every step after the frames applies zero.
#[test]
fn a_panic_in_the_can_io_cycle_still_sends_every_drive_its_shutdown_frames() {
    let _machine = stance_tests::machine::alone();
    built();
    let dir = scratch_dir("sim-can-panic");
    const PANIC_AT: u64 = 2500;
    let cfg = variant(&dir, |t| {
        let head = "name = \"can-io\"\nrole = \"can-io\"\nbinary = \"stance-can-io\"\n";
        assert!(t.contains(head));
        t.replace(
            head,
            &format!(
                "{head}args = [\"--inject-panic-at-cycle\", \"{PANIC_AT}\"]\ncritical = false\n"
            ),
        )
    });
    let run_id = format!("simcanpanic{}", std::process::id());
    let mut child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--run-id",
        &run_id,
        "--duration",
        "4",
        "--set",
        "record.enabled=false",
    ]);
    let mut o = Observer::open(&run_id);
    let end = Instant::now() + Duration::from_secs(30);
    while child.try_wait().unwrap().is_none() && Instant::now() < end {
        o.for_a_while(Duration::from_millis(50));
    }
    let (code, stdout, stderr) = finish(child);
    o.drain();
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    assert!(
        stdout.contains("exit status 1"),
        "can-io's exit in the summary:\n{stdout}"
    );
    assert!(
        stderr.contains(&format!("the cycle panicked in cycle {PANIC_AT}"))
            && stderr.contains("were sent to every drive"),
        "{stderr}"
    );
    // The last frames can-io sent each drive: a zero-torque command, then exit motor mode,
    // well inside the drives' own 20 ms time-out after its last regular command.
    let mut shutdown_sent_ns = 0u64;
    for id in [1u32, 2] {
        let sent: Vec<&stance_msgs::CanFrame> =
            o.seen.drive_frames.iter().filter(|f| f.id == id).collect();
        assert!(sent.len() > 2000, "drive {id}: {} frames seen", sent.len());
        let n = sent.len();
        let (last, zero, regular) = (sent[n - 1], sent[n - 2], sent[n - 3]);
        assert_eq!(
            last.data[..8],
            [0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFD],
            "drive {id}"
        );
        // MIT torque command with kp = kd = 0 and t = 0: the 12-bit torque at mid-range
        // (0x7FF of 0xFFF for a symmetric range), kp and kd counts zero.
        let t12 = (u16::from(zero.data[6] & 0x0F) << 8) | u16::from(zero.data[7]);
        let kp = (u16::from(zero.data[3] & 0x0F) << 8) | u16::from(zero.data[4]);
        let kd = (u16::from(zero.data[5]) << 4) | u16::from(zero.data[6] >> 4);
        assert_eq!((kp, kd), (0, 0), "drive {id}: {:02x?}", &zero.data[..8]);
        assert!(
            (2046..=2048).contains(&t12),
            "drive {id}: torque count {t12}"
        );
        let delay_ms = (zero.header.publish_ns - regular.header.publish_ns) as f64 * 1e-6;
        eprintln!("drive {id}: shutdown frames {delay_ms:.3} ms after the last regular command");
        assert!(delay_ms < 20.0, "drive {id}: {delay_ms} ms");
        shutdown_sent_ns = shutdown_sent_ns.max(last.header.publish_ns);
    }
    // The plant: torque until the panic; every step it took after the shutdown frames were
    // out (its clock: `origin_ns` of a step without can-io's cycle is when it stepped)
    // applies zero. Before they arrive a drive holds its last command, as it would for any
    // late cycle: on a loaded machine that is a time-out step or two.
    // The windows are by can-io's cycle (the truth's number: cycle k's step and its repeats
    // on the plant's time-out), not by simulated time: a cycle can-io skips (a stall of the
    // host) costs the plant one time-out step per 2 ms instead of one step per cycle, so the
    // simulated time at cycle 2500 falls behind 2.5 s — by more than 0.1 s after a long stall,
    // and then a window in simulated time before 2.5 s held the zero torques after the
    // shutdown frames (its precondition failed once in CI, 2026-12-25 02:39).
    let sim_s = |t: &SimTruth| t.header.stamp_ns as f64 * 1e-9;
    let before: Vec<&SimTruth> = o
        .seen
        .truth
        .iter()
        .filter(|t| (PANIC_AT - 100..PANIC_AT - 1).contains(&t.header.seq))
        .collect();
    // What the observer saw, for a failure to say why: how many steps of the window's 99
    // cycles it holds, the largest torque among them, and the longest gap in the truth's
    // numbers (cycles can-io skipped, or samples the observer lost).
    let max_torque = before
        .iter()
        .flat_map(|t| t.applied_torque)
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let longest_gap = o
        .seen
        .truth
        .windows(2)
        .map(|w| w[1].header.seq.saturating_sub(w[0].header.seq))
        .max()
        .unwrap_or(0);
    let panic_sim_s = o
        .seen
        .truth
        .iter()
        .find(|t| t.header.seq >= PANIC_AT - 1)
        .map(sim_s);
    let report = format!(
        "{} truth samples in the 99 cycles before the panic, largest |torque| {max_torque:.2} N·m; \
         {} seen in all, the last regular cycle's at {panic_sim_s:?} s simulated, longest gap \
         in the numbers {longest_gap}",
        before.len(),
        o.seen.truth.len()
    );
    eprintln!("{report}");
    assert!(
        before.iter().any(|t| t.applied_torque != [0.0, 0.0]),
        "the leg was under torque before the panic: {report}; can-io's last states: {:?}",
        o.seen
            .can_io
            .iter()
            .rev()
            .take(3)
            .map(|h| h.state())
            .collect::<Vec<_>>()
    );
    // From the last regular cycle on: its step, and the plant's time-out steps after it.
    let after: Vec<&SimTruth> = o
        .seen
        .truth
        .iter()
        .filter(|t| t.header.seq >= PANIC_AT - 1)
        .collect();
    let held = after
        .iter()
        .filter(|t| t.header.origin_ns <= shutdown_sent_ns)
        .count();
    let late: Vec<&&SimTruth> = after
        .iter()
        .filter(|t| t.header.origin_ns > shutdown_sent_ns)
        .collect();
    eprintln!(
        "plant steps from the last regular cycle on: {held} before the shutdown frames, {} after",
        late.len()
    );
    assert!(
        !late.is_empty(),
        "no plant step after the shutdown frames: the test cannot see what they did"
    );
    // Zero as the MIT encoding has it: the zero-torque command is the 12-bit count nearest
    // the middle of ±65 N·m (AK10-9), half a count off, times the 2:1 gear: 0.032 N·m (exit
    // motor mode then makes it exactly 0).
    let count = 130.0 / 4095.0 * 2.0;
    for t in late {
        assert!(
            t.applied_torque.iter().all(|x| x.abs() <= count),
            "{:.3} s: {:?} N·m after the shutdown frames",
            sim_s(t),
            t.applied_torque
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The shipped sim-can file with `edit` applied, validated (binaries pointed at /bin/true).
fn load_variant(edit: impl Fn(String) -> String) -> Result<stance_config::RunConfig, String> {
    let path = config_dir().join("sim-can.toml");
    let text = stance_testkit::with_stand_in_binaries(
        &std::fs::read_to_string(&path).unwrap(),
        "/bin/true",
    );
    let bins = stance_config::BinarySearch { dirs: vec![] };
    stance_config::load_str(&path, &edit(text), &bins).map_err(|e| e.to_string())
}

#[test]
fn sim_devices_is_validated_and_makes_can_io_the_cycle_owner() {
    let _machine = stance_tests::machine::shared();
    let cfg = load_variant(|t| t).unwrap();
    assert_eq!(cfg.cycle_owner().unwrap().name, "can-io");
    let sim = cfg.sim.unwrap();
    assert_eq!(sim.devices, stance_config::SimDevices::Can);
    assert_eq!(sim.emulation.reply_delay_ns, (100_000, 300_000));
    // The direct simulation with a can-io beside it has two cycle owners: refused.
    let err = load_variant(|t| t.replace("devices = \"can\"", "devices = \"direct\"")).unwrap_err();
    // (refused by [sim.emulation] first, or by the second cycle owner once that is removed).
    assert!(err.contains("sim.emulation"), "{err}");
    let err = load_variant(|t| {
        t.replace("devices = \"can\"", "devices = \"direct\"")
            .replace("[sim.emulation]", "[sim.unused]")
    })
    .unwrap_err();
    assert!(
        err.contains("a second cycle owner") || err.contains("unused"),
        "{err}"
    );
    let err = load_variant(|t| t.replace("devices = \"can\"", "devices = \"cann\"")).unwrap_err();
    assert!(
        err.contains("sim-can.toml") && err.contains("sim.devices") && err.contains("\"direct\""),
        "{err}"
    );
    // Lockstep is can-io's to pace: it stays the cycle owner.
    let lockstep =
        load_variant(|t| t.replace("clock = \"realtime\"", "clock = \"lockstep\"")).unwrap();
    assert_eq!(lockstep.cycle_owner().unwrap().name, "can-io");
    assert_eq!(
        lockstep.sim.unwrap().clock,
        stance_config::SimClock::Lockstep
    );
    let err =
        load_variant(|t| t.replace("reply_delay_us = [100, 300]", "reply_delay_us = [300, 100]"))
            .unwrap_err();
    assert!(err.contains("sim.emulation.reply_delay_us"), "{err}");
    let err = load_variant(|t| t.replace("backend = \"virtual\"", "backend = \"socketcan\""))
        .unwrap_err();
    assert!(
        err.contains("sim.devices") && err.contains("virtual"),
        "{err}"
    );
}

/// Sends `frames` on `bus` (`can/leg0` seen from a second node), one every `gap`, and
/// returns when each went out (monotonic ns). Frames go in bursts of `burst`, so that a
/// thread a loaded machine wakes late still sends its share. A forger's or a faulty node's
/// view of the bus.
fn inject(
    bus: &mut stance_ipc::Publisher<stance_msgs::CanFrame>,
    gap: Duration,
    burst: u64,
    mut frames: impl FnMut(u64) -> stance_can::CanFrame,
    n: u64,
) -> Vec<u64> {
    let mut sent = Vec::with_capacity(n as usize);
    for i in 0..n {
        // The virtual bus's wire form (shared/canbus/src/virtual_bus.rs): classic data
        // frames only here.
        let f = frames(i);
        let mut w = stance_msgs::CanFrame {
            header: stance_msgs::Header::new(i, stance_rt::MonotonicClock::now(), Role::Unknown),
            id: f.id(),
            len: f.len() as u32,
            ..Default::default()
        };
        w.data[..f.len()].copy_from_slice(f.data());
        if bus.publish(&w).is_ok() {
            sent.push(stance_rt::MonotonicClock::now());
        }
        if (i + 1) % burst == 0 {
            std::thread::sleep(gap);
        }
    }
    sent
}

#[test]
fn forged_and_garbage_replies_are_named_and_never_make_safe_mode_push_past_its_bound() {
    let _machine = stance_tests::machine::alone();
    built();
    let dir = scratch_dir("sim-can-forged");
    let cfg = variant(&dir, |t| t);
    let run_id = format!("simcanforged{}", std::process::id());
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--run-id",
        &run_id,
        // Long enough for a forger a loaded machine slows down; stopped with SIGTERM below.
        "--duration",
        "60",
        "--set",
        "record.enabled=false",
    ]);
    let mut o = Observer::open(&run_id);
    // The forger's node and publisher are set up before the walk settles, so that what the
    // clock below measures is can-io's detector and not iceoryx2 connecting a new
    // publisher to can-io's subscriber (the forger is a normal-priority thread that a
    // loaded machine holds back).
    let (ready_tx, ready_rx) = std::sync::mpsc::channel::<()>();
    let (go_tx, go_rx) = std::sync::mpsc::channel::<()>();
    // Forged knee replies on the drives' reply id: well formed, in range, fault 0, jumping
    // by 1 rad at the joint (2 rad at the drive) every frame, at about twice the cycle rate;
    // then garbage (any bytes) for both drives, and random load cell frames.
    let ranges = stance_can::mit::MitRanges::for_model_name("AK10-9").unwrap();
    let knee = stance_can::mit::MitCodec::new(1, ranges);
    let forger = {
        let run_id = run_id.clone();
        std::thread::spawn(move || {
            let ipc = Ipc::open(&RunId::new(&run_id).unwrap(), "forger").unwrap();
            let mut bus = ipc
                .publisher_on::<stance_msgs::CanFrame>("can/leg0")
                .unwrap();
            ready_tx.send(()).unwrap();
            go_rx.recv().unwrap();
            let forged = inject(
                &mut bus,
                Duration::from_micros(800),
                2,
                |i| {
                    let r = stance_can::mit::MitReply {
                        motor_id: 1,
                        position: if i % 2 == 0 { -1.0 } else { -3.0 },
                        velocity: 0.5,
                        torque: 0.0,
                        temperature: Some(30),
                        fault: Some(stance_can::mit::MitFault::None),
                    };
                    knee.encode_reply(&r, 0).unwrap().0
                },
                4_000,
            );
            let mut x: u64 = 0x2545_F491_4F6C_DD1D;
            let garbage = inject(
                &mut bus,
                Duration::from_micros(600),
                4,
                |i| {
                    x ^= x << 13;
                    x ^= x >> 7;
                    x ^= x << 17;
                    let mut b = x.to_le_bytes();
                    if i % 3 == 2 {
                        // A random load cell force frame (LoadCell_Force, 0x110).
                        return stance_can::CanFrame::new_standard(0x110, &b).unwrap();
                    }
                    b[0] = 1 + (i % 2) as u8;
                    stance_can::CanFrame::new_standard(0, &b).unwrap()
                },
                7_000,
            );
            (forged, garbage, stance_rt::MonotonicClock::now())
        })
    };
    ready_rx.recv().unwrap();
    o.for_a_while(Duration::from_secs(3));
    go_tx.send(()).unwrap();
    while !forger.is_finished() {
        o.for_a_while(Duration::from_millis(50));
    }
    let (forged_ns, garbage_ns, stopped_ns) = forger.join().unwrap();
    let (forged, garbage) = (forged_ns.len(), garbage_ns.len());
    let started_ns = forged_ns[0];
    o.for_a_while(Duration::from_secs(1));
    // SAFETY: kill has no memory-safety preconditions; the pid is the launcher's own.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let (code, stdout, stderr) = finish(child);
    o.drain();
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    assert!(
        forged + garbage >= 10_000,
        "{forged} forged + {garbage} garbage frames sent"
    );
    // Named.
    assert!(
        stderr.contains("knee drive (MIT, CAN id 0x01) sends replies that cannot be believed"),
        "no report naming the knee drive:\n{stderr}"
    );
    // Random load cell frames: full-scale values are not believed, and counted.
    assert!(
        !stderr.contains(" 0 sensor values out of range"),
        "no load cell value was out of range:\n{stderr}"
    );
    // Detected within 20 of can-io's cycles (its commands to the knee drive) of the forged
    // frame that makes `reject_limit` of them: no detector can act on fewer, and a forger
    // thread (normal priority beside a SCHED_FIFO chain) the scheduler holds back between its
    // first frames must not count against can-io. Counted in cycles, not wall time, which a
    // loaded machine stretches.
    let reject_limit = load_variant(|t| t)
        .unwrap()
        .can
        .expect("sim-can.toml has [can]")
        .checks
        .reject_limit as usize;
    let limit_ns = forged_ns[reject_limit - 1];
    let during: Vec<&Health> = o
        .seen
        .can_io
        .iter()
        .filter(|h| h.header.publish_ns > started_ns && h.header.publish_ns < stopped_ns)
        .collect();
    let implausible = |h: &Health| {
        is_state(h, ProcessState::Safe)
            && stance_msgs::HealthDetail::from_raw(h.detail)
                == Some(stance_msgs::HealthDetail::SafeImplausibleReply)
    };
    let first = during
        .iter()
        .find(|h| implausible(h))
        .expect("can-io never entered safe mode on the forged replies");
    // Safe in time is what the leg needs; the health detail says which check spoke first. A
    // can-io already in safe mode for another reason when the forgery reaches its 5th frame
    // (drives that missed 3 replies in a row on a slow host: the CI of 13ac52a, 2026-12-24,
    // Safe/SafeDriveFault for the 21 cycles before the detail named the forgery) is safe in
    // time: the cycles count to the start of the safe run that the naming ends.
    let all = &o.seen.can_io;
    let named_at = all
        .iter()
        .position(|h| h.header.publish_ns == first.header.publish_ns)
        .unwrap();
    let safe_from = all[..=named_at]
        .iter()
        .rposition(|h| !is_state(h, ProcessState::Safe))
        .map_or(0, |i| i + 1);
    let safe_ns = all[safe_from].header.publish_ns;
    // can-io numbers every frame it puts on the bus (two drive commands a cycle), so the
    // numbers count the cycles even where the observer missed frames.
    let numbers: Vec<u64> = o
        .seen
        .drive_frames
        .iter()
        .filter(|f| f.id == 1 && f.header.publish_ns >= limit_ns && f.header.publish_ns < safe_ns)
        .map(|f| f.header.seq)
        .collect();
    let cycles = match (numbers.iter().min(), numbers.iter().max()) {
        (Some(lo), Some(hi)) => (hi - lo) / 2 + 1,
        _ => 0,
    };
    // When it fails: when the first forged frames went out (ms after the first), to tell a
    // forger that stalled from a detector that was slow.
    let first_sent: Vec<String> = forged_ns
        .iter()
        .take(12)
        .map(|t| format!("{:.1}", (t - started_ns) as f64 * 1e-6))
        .collect();
    // And what can-io said in between (its health, run by run, and its reports), to tell a
    // detector that was slow from one that never got the frames.
    let mut said: Vec<(String, usize)> = Vec::new();
    for h in during.iter().filter(|h| {
        h.header.publish_ns >= limit_ns && h.header.publish_ns <= first.header.publish_ns
    }) {
        let what = format!(
            "{:?}/{:?}",
            h.state(),
            stance_msgs::HealthDetail::from_raw(h.detail)
        );
        match said.last_mut() {
            Some((w, n)) if *w == what => *n += 1,
            _ => said.push((what, 1)),
        }
    }
    let said: Vec<String> = said.iter().map(|(w, n)| format!("{w} ×{n}")).collect();
    let reports: Vec<&str> = stderr
        .lines()
        .filter(|l| l.contains("can-io: cycle"))
        .collect();
    assert!(
        cycles <= 20,
        "safe mode {cycles} cycles ({:.1} ms) after forged frame {reject_limit} (the forgery named {:.1} ms after it); the first 12 went out at {} ms; can-io's health in between: {}; its reports:\n{}",
        safe_ns.saturating_sub(limit_ns) as f64 * 1e-6,
        (first.header.publish_ns - limit_ns) as f64 * 1e-6,
        first_sent.join(", "),
        said.join(", "),
        reports.join("\n")
    );
    // Safe whenever the bus carried 8 or more forged replies over the last 95 ms (each is a
    // rejection, a duplicate or a jump; 5 within 100 cycles are the limit). A forger a
    // loaded machine starves for longer than that lets the leg re-arm, as it should.
    let forged_in =
        |from: u64, to: u64| forged_ns.iter().filter(|t| **t > from && **t < to).count();
    let last_forged = *forged_ns.last().unwrap();
    let mut must_be_safe = 0;
    for h in o.seen.can_io.iter().filter(|h| {
        h.header.publish_ns > started_ns + 20_000_000
            && h.header.publish_ns < last_forged + 2_000_000
    }) {
        let t = h.header.publish_ns;
        if forged_in(t.saturating_sub(95_000_000), t.saturating_sub(2_000_000)) >= 8 {
            must_be_safe += 1;
            assert!(
                is_state(h, ProcessState::Safe),
                "cycle {}: can-io not in safe mode with {} forged replies in the last 95 ms",
                h.header.seq,
                forged_in(t.saturating_sub(95_000_000), t.saturating_sub(2_000_000))
            );
        }
    }
    assert!(
        must_be_safe > 1_000,
        "{must_be_safe} cycles under a steady forger"
    );
    // Every frame can-io sent the drives between two safe health samples from the first safe
    // entry on: damping of the true velocity at most, and never more than safe_torque_max
    // (10 N·m). The damping velocity is the rate of believed positions, which one believed
    // bad reading moves by at most 5.25 rad/s (processes/can-io/tests/it/plausibility.rs).
    let gear = 2.0;
    let d: [f64; 2] = [2.0, 1.0];
    let safe_torque_max = 10.0;
    let health = &o.seen.can_io;
    // Judged only where the observer saw it all: it is a normal-priority thread, and a
    // loaded machine can hold it back past its subscribers' 512 samples (the bus carries
    // about 10 frames a cycle: 50 ms). A frame was sent in safe mode if the can-io health
    // samples just before and after it are consecutive (the same cycle's number or the next:
    // a cycle that waits publishes its health again) and both safe (a frame that fell
    // between two safe samples with the re-armed ones between them unseen failed this once
    // in about 40 runs beside two `yes` loops, 2026-12-24, when the gap was not checked; not
    // proven the cause, its message was lost); its bound needs every truth sample of the
    // 20 ms before it. What could not be judged is counted and reported.
    let safe_around = |t: u64| -> Option<bool> {
        let i = health.partition_point(|h| h.header.publish_ns < t);
        let (before, after) = (health.get(i.checked_sub(1)?)?, health.get(i)?);
        (after.header.seq <= before.header.seq + 1)
            .then(|| is_state(before, ProcessState::Safe) && is_state(after, ProcessState::Safe))
    };
    let end_ns = stopped_ns.max(*garbage_ns.last().unwrap());
    let mut unseen_health = 0;
    let sent: Vec<&stance_msgs::CanFrame> = o
        .seen
        .drive_frames
        .iter()
        .filter(|f| f.header.publish_ns > first.header.publish_ns && f.header.publish_ns < end_ns)
        .filter(|f| match safe_around(f.header.publish_ns) {
            Some(safe) => safe,
            None => {
                unseen_health += 1;
                false
            }
        })
        .collect();
    assert!(sent.len() > 1_000, "{} frames in safe mode", sent.len());
    let truth: Vec<&SimTruth> = o
        .seen
        .truth
        .iter()
        .filter(|t| {
            t.header.publish_ns + 20_000_000 > first.header.publish_ns
                && t.header.publish_ns < end_ns
        })
        .collect();
    let mut worst = [0.0f64; 2];
    let (mut judged, mut unseen_truth) = (0, 0);
    for f in &sent {
        let j = (f.id - 1) as usize;
        let frame = stance_can::CanFrame::new_standard(f.id, &f.data[..8]).unwrap();
        let stance_can::mit::MitRequest::Command(c) =
            stance_can::mit::MitCodec::new(f.id as u8, ranges)
                .decode_request(&frame)
                .unwrap()
        else {
            continue;
        };
        // The true velocity over the 20 ms before the frame, from every step in it (the
        // emulating plant's time-out steps repeat a number).
        let t_ns = f.header.publish_ns;
        let window = &truth[truth.partition_point(|t| t.header.publish_ns + 20_000_000 <= t_ns)
            ..truth.partition_point(|t| t.header.publish_ns <= t_ns)];
        let whole = window.len() >= 15
            && window
                .windows(2)
                .all(|w| w[1].header.seq <= w[0].header.seq + 1);
        if !whole {
            unseen_truth += 1;
            continue;
        }
        judged += 1;
        let peak = window.iter().map(|t| t.qd[3 + j].abs()).fold(0.0, f64::max);
        let tau = (c.torque * gear).abs();
        worst[j] = worst[j].max(tau);
        let bound = (d[j] * (peak + 5.25)).min(safe_torque_max) + 0.2;
        assert!(
            c.kp == 0.0 && tau <= bound,
            "can-io sent joint {j} {tau:.3} N·m (kp {}) in safe mode with forged replies on the bus, bound {bound:.3} N·m (true |q̇| ≤ {peak:.3} rad/s over {} truth samples, cycles {}–{}); the frame {:.1} ms after the first safe sample, frame number {}",
            c.kp,
            window.len(),
            window[0].header.seq,
            window[window.len() - 1].header.seq,
            (t_ns - first.header.publish_ns) as f64 * 1e-6,
            f.header.seq
        );
    }
    assert!(
        judged > 1_000,
        "{judged} safe frames judged ({unseen_truth} with truth samples unseen)"
    );
    // What the drives applied deep inside safe mode: every can-io health sample from 6 ms
    // before the step's truth to 1 ms after it, and the one before those, safe. The emulated
    // drive applies the last frame that reached it and reads the bus before every step, its
    // own time-out steps included, so 6 ms into safe mode that frame is a safe one: no more
    // than safe_torque_max. Judged by publication time, not by cycle number: the emulating
    // plant used to number a step it took on its own time-out one past the last
    // (processes/sim-plant/src/emulated.rs), so on a loaded machine its numbers ran ahead of
    // can-io's, and by number the steps of the controller's last cycles before the entry were
    // judged deep in safe mode (−19 and −29 N·m in 2 of 10 runs beside a build, 2026-12-17;
    // 80 N·m once, 2026-12-24): why this was only reported until then. Its time-out steps
    // now repeat the held cycle's number; time is still what says how deep in safe mode. Where the knee went
    // during the whole attack is asserted too: nowhere the leg should not.
    let deep_safe = |t_ns: u64| {
        let from = health.partition_point(|h| h.header.publish_ns < t_ns.saturating_sub(6_000_000));
        let to = health.partition_point(|h| h.header.publish_ns <= t_ns + 1_000_000);
        from > 0
            && to > from
            && health[from - 1..to]
                .iter()
                .all(|h| is_state(h, ProcessState::Safe))
            && health[from - 1..to]
                .windows(2)
                .all(|w| w[1].header.seq <= w[0].header.seq + 1)
    };
    let health_gaps = health
        .windows(2)
        .filter(|w| w[1].header.seq > w[0].header.seq + 1)
        .count();
    let mut applied_checked = 0;
    let mut applied_max = [0.0f64; 2];
    let mut peak_knee: f64 = 0.0;
    for t in &truth {
        if deep_safe(t.header.publish_ns) {
            applied_checked += 1;
            for (j, (m, a)) in applied_max.iter_mut().zip(t.applied_torque).enumerate() {
                *m = m.max(a.abs());
                assert!(
                    a.abs() <= safe_torque_max + 0.2,
                    "joint {j}: the drive applied {a:.3} N·m deep in safe mode (cycle {} of the plant), more than safe_torque_max {safe_torque_max} N·m",
                    t.header.seq
                );
            }
        }
        peak_knee = peak_knee.max(t.qd[3].abs());
    }
    // Where the knee went during the whole attack: nowhere the leg should not. Past a URDF
    // limit the plant's stop is a spring (stance_plant::plant::STOP_STIFFNESS, 1000 N·m/rad),
    // so "inside its stops" means within what the stop holds. An excursion past a stop is
    // judged run by run, because who holds the knee can change inside one: a knee the
    // controller (or the first 6 ms of safe mode) had past its stop near heel strike can go
    // on into deep safe mode limp and sag further under the stance load (0.053 rad "held"
    // once, 2026-12-24, when the whole excursion was judged by its first owner).
    // - Where the software holds it (not deep in safe mode, or at the truth window's start):
    //   0.05 rad past the stop, as in tests/it/faults.rs, or no deeper than the limp run
    //   before it in the same excursion could go.
    // - Deep in safe mode the knee is limp (the drive's torque is bounded above): the spring
    //   takes what the knee brings into the run (its depth p₀ past the stop and its kinetic
    //   energy E₀ = ½·D₃₃(q)·q̇², the model's inertia about the knee, at the sample before
    //   the run) plus the work of the most that may push it on (F: safe_torque_max, gravity,
    //   the ground's and the wearer's load): ½·k·(p² − p₀²) = E₀ + F·(p − p₀). A limp shank at
    //   the end of swing hits at up to 5–6 rad/s, 1.5 J, more than 0.05 rad of the spring
    //   holds (−0.065 rad once in 21 runs, 2026-12-24). 0.01 rad is for the hip's motion,
    //   which the base-fixed inertia leaves out. An approximation, not a bound proved: it
    //   leaves out the thigh's inertial coupling and the stop's damping, and counts safe
    //   damping as pushing on.
    let model =
        stance_model::Model::<{ stance_msgs::N_DOF }>::from_urdf_str(stance_chain::URDF).unwrap();
    let k_stop = stance_plant::plant::STOP_STIFFNESS;
    let (lower, upper) = (0.0, 2.094);
    let inside = |t: &&SimTruth| (lower..=upper).contains(&t.q[3]);
    let deep_at = |k: usize| k > 0 && deep_safe(truth[k].header.publish_ns);
    let (mut deepest_held, mut deepest_limp, mut limp_holds) = (0.0f64, 0.0f64, 0.0f64);
    let mut i = 0;
    while i < truth.len() {
        if inside(&truth[i]) {
            i += 1;
            continue;
        }
        let below = truth[i].q[3] < lower;
        let stop = if below { lower } else { upper };
        let depth = |t: &SimTruth| if below { stop - t.q[3] } else { t.q[3] - stop }.max(0.0);
        let into = |tau: f64| if below { -tau } else { tau };
        let end = i + truth[i..]
            .iter()
            .position(inside)
            .unwrap_or(truth.len() - i);
        // (first, past the last, deep, deepest, allowed, what it was judged by)
        let mut runs: Vec<(usize, usize, bool, f64, f64, String)> = Vec::new();
        let mut s = i;
        while s < end {
            let deep = deep_at(s);
            let e = (s..end).find(|&k| deep_at(k) != deep).unwrap_or(end);
            let past = truth[s..e].iter().map(|t| depth(t)).fold(0.0, f64::max);
            let (allowed, why) = if deep {
                let before = truth[s - 1];
                let q = stance_model::Coords::<{ stance_msgs::N_DOF }>::from(before.q);
                let inertia = model.mass_matrix(&q).unwrap()[(3, 3)];
                let energy = 0.5 * inertia * before.qd[3] * before.qd[3];
                let p0 = depth(before);
                let pushing = truth[s - 1..e]
                    .iter()
                    .map(|t| {
                        let q = stance_model::Coords::<{ stance_msgs::N_DOF }>::from(t.q);
                        let gravity = -model.generalized_gravity(&q).unwrap()[3];
                        into(gravity + t.contact_joint[3] + t.interaction_joint[3])
                    })
                    .fold(0.0, f64::max);
                let push = safe_torque_max + 0.2 + pushing;
                let room = ((push - k_stop * p0).powi(2) + 2.0 * k_stop * energy).sqrt();
                let holds = (push + room) / k_stop + 0.01;
                if past > deepest_limp {
                    (deepest_limp, limp_holds) = (past, holds);
                }
                (
                    holds,
                    format!(
                        "limp from {p0:.3} rad at {:.2} rad/s ({energy:.2} J), pushed on by up to {push:.1} N·m",
                        before.qd[3]
                    ),
                )
            } else {
                deepest_held = deepest_held.max(past);
                let after_limp = runs.iter().rev().find(|r| r.2).map_or(0.0, |r| r.4);
                (0.05f64.max(after_limp), "held by the software".to_string())
            };
            runs.push((s, e, deep, past, allowed, why));
            s = e;
        }
        if let Some(r) = runs.iter().find(|r| r.3 > r.4) {
            let described: Vec<String> = runs
                .iter()
                .map(|r| {
                    format!(
                        "cycles {}–{}: {:.3} rad past, {:.3} allowed, {}",
                        truth[r.0].header.seq,
                        truth[r.1 - 1].header.seq,
                        r.3,
                        r.4,
                        r.5
                    )
                })
                .collect();
            panic!(
                "the true knee {:.3} rad past its stop from cycle {} ({}), more than the {:.3} rad allowed; the excursion run by run:\n{}",
                r.3,
                truth[r.0].header.seq,
                if r.2 {
                    "limp deep in safe mode"
                } else {
                    "with the software holding it"
                },
                r.4,
                described.join("\n")
            );
        }
        i = end;
    }
    assert!(
        applied_checked > 1_000,
        "{applied_checked} truth samples deep in safe mode"
    );
    eprintln!(
        "{forged} forged + {garbage} garbage frames; safe {:.1} ms after the first; {must_be_safe} cycles under a steady forger; {} safe frames ({judged} judged; unseen by the observer: health around {unseen_health}, truth before {unseen_truth}), largest |τ| knee {:.2} / ankle {:.2} N·m; applied deep in safe mode up to {:.2} / {:.2} N·m; true knee up to {peak_knee:.1} rad/s, past its stops by up to {deepest_held:.3} rad held, {deepest_limp:.3} rad limp (the stop holds {limp_holds:.3} there); {health_gaps} gaps in can-io's health as seen",
        (first.header.publish_ns - started_ns) as f64 * 1e-6,
        sent.len(),
        worst[0],
        worst[1],
        applied_max[0],
        applied_max[1]
    );
}

#[test]
fn safe_torque_max_and_the_reply_checks_are_validated_naming_the_field() {
    let _machine = stance_tests::machine::shared();
    let cfg = load_variant(|t| t).unwrap();
    let can = cfg.can.unwrap();
    assert_eq!(can.safe_torque_max, [10.0, 10.0]);
    assert_eq!(can.checks, stance_config::ReplyChecks::default());
    let bad = |edit: &str| {
        load_variant(|t| t.replace("safe_torque_max = [10.0, 10.0]", edit)).unwrap_err()
    };
    let e = bad("safe_torque_max = [90.0, 10.0]");
    assert!(
        e.contains("can.safe_torque_max")
            && e.contains("at most the joint's torque_limit (80 / 120 N·m)"),
        "{e}"
    );
    let e = bad("safe_torque_max = [5.0]");
    assert!(
        e.contains("can.safe_torque_max") && e.contains("[knee, ankle]"),
        "{e}"
    );
    let checks = |body: &str| {
        load_variant(|t| {
            t.replace(
                "\n[can.knee]",
                &format!("\n[can.checks]\n{body}\n\n[can.knee]"),
            )
        })
        .unwrap_err()
    };
    let e = checks("reject_limit = 0");
    assert!(
        e.contains("can.checks.reject_limit") && e.contains("allowed 1..=64"),
        "{e}"
    );
    let e = checks("max_velocity = [20.0, -1.0]");
    assert!(
        e.contains("can.checks.max_velocity") && e.contains("each > 0 rad/s"),
        "{e}"
    );
    let e = checks("max_jerk = 1.0");
    assert!(e.contains("max_jerk"), "{e}");
    // A DBC signal's physical range: default per field, or given, and then checked.
    let fz = |c: &stance_config::RunConfig| {
        let s = &c.can.as_ref().unwrap().sensors.as_ref().unwrap().signals;
        s.iter().find(|s| s.field == "load_cell.fz").unwrap().range
    };
    assert_eq!(fz(&load_variant(|t| t).unwrap()), (-2500.0, 2500.0));
    let with = |r: &str| {
        load_variant(|t| {
            t.replace(
                "field = \"load_cell.fz\"",
                &format!("field = \"load_cell.fz\"\nrange = {r}"),
            )
        })
    };
    assert_eq!(fz(&with("[-900.0, 100.0]").unwrap()), (-900.0, 100.0));
    let e = with("[100.0, -900.0]").unwrap_err();
    assert!(
        e.contains("can.sensors.signal.range") && e.contains("min < max"),
        "{e}"
    );
}

/// In lockstep can-io owns the cycle and waits for the logger's acknowledgements. Told to
/// stop (SIGTERM to the launcher) while the logger lags (SIGSTOP), it ends its run by itself
/// at the gate's next time-out, through the loop's end that sends every drive its shutdown
/// frames; before 2026-12-24 it kept waiting for the living logger and the launcher killed
/// it with SIGKILL 3 s later, frames unsent.
#[test]
fn can_io_told_to_stop_while_its_logger_lags_exits_by_itself() {
    let _machine = stance_tests::machine::shared();
    built();
    let dir = scratch_dir("sim-can-logger-lags");
    let run_id = format!("simcanlags{}", std::process::id());
    let json = dir.join("lags.json");
    let rec = format!("record.out={}", dir.join("lags.mcap").display());
    let cfg = config_dir().join("sim-can.toml");
    let child = stance(&[
        "run",
        cfg.to_str().unwrap(),
        "--run-id",
        &run_id,
        "--summary-json",
        json.to_str().unwrap(),
        "--set",
        &rec,
        "--set",
        "sim.clock=lockstep",
        "--set",
        "sim.stop_after_s=60",
        "--set",
        "controller.force_wait_us=200000",
        "--set",
        "controller.qp.time_limit_us=1000000",
        "--set",
        "bridge.foxglove=off",
    ]);
    let end = Instant::now() + Duration::from_secs(60);
    while Instant::now() < end && stance_tests::pid_of("stance-can-io", &run_id).is_none() {
        std::thread::sleep(Duration::from_millis(5));
    }
    let resume = stance_tests::pause_the_logger_until_the_owner_waits(&run_id, Role::CanIo);
    // SAFETY: kill(2) on the launcher this test started.
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let gone = Instant::now() + Duration::from_secs(30);
    while Instant::now() < gone && stance_tests::pid_of("stance-can-io", &run_id).is_some() {
        std::thread::sleep(Duration::from_millis(5));
    }
    resume.resume();
    let (code, stdout, stderr) = finish(child);
    assert_eq!(code, 0, "stdout: {stdout}\nstderr: {stderr}");
    let s = summary(&json);
    assert_eq!(
        process_named(&s, "can-io")["exits"],
        serde_json::json!(["exit status 0"]),
        "can-io did not end its run by itself (killed after waiting for the stopped logger?)\n{stdout}\n{stderr}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
