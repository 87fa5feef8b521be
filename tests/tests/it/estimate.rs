//! `stance run config/estimate-only.toml` with the real processes (sim-plant in real time,
//! fusion, force-est): the test subscribes to the run and checks that `state` and `force`
//! arrive for the same cycles, with the cycle's origin and measurement stamps carried
//! through, finite numbers, and mostly valid estimates with the truth beside them.

use std::collections::HashMap;
use std::path::Path;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::{Force, ForceSource, State, state_valid};
use stance_tests::bin;

#[test]
fn state_and_force_samples_arrive_for_the_same_cycles() {
    // Alone: the chain runs on the wall clock and the test counts valid cycles. Beside two
    // lockstep walks (which run flat out at SCHED_FIFO) the real-time plant fell behind:
    // 463 cycles in 6 s, 70 gaps over max_dt, too few samples (2026-12-24, reproduced twice
    // of two; the 1 270-of-2 000 failure of a full test run was one such neighbour).
    let _machine = stance_tests::machine::alone();
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("../config/estimate-only.toml");
    let run_id = format!("estit{}", std::process::id());
    // The chain's binaries are looked up beside `stance`.
    for b in ["stance-sim-plant", "stance-fusion", "stance-force-est"] {
        bin(b);
    }
    let child = Command::new(bin("stance"))
        .args(["run", cfg.to_str().unwrap(), "--run-id", &run_id])
        .args(["--duration", "6"])
        .args(["--set", "record.enabled=false"])
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();

    let ipc = Ipc::open(&RunId::new(&run_id).unwrap(), "observer").unwrap();
    let mut states = ipc.subscriber::<State>(512, WaitStrategy::Spin).unwrap();
    let mut forces = ipc.subscriber::<Force>(512, WaitStrategy::Spin).unwrap();
    let mut by_seq: HashMap<u64, State> = HashMap::new();
    let mut got: Vec<Force> = Vec::new();
    let end = Instant::now() + Duration::from_secs(20);
    // Collect until 2 s worth of forces are in (or give up).
    while got.len() < 2000 && Instant::now() < end {
        while let Ok(Some(s)) = states.try_next() {
            by_seq.insert(s.header.seq, s);
        }
        while let Ok(Some(f)) = forces.try_next() {
            got.push(f);
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        out.status.success(),
        "stance run: {:?}\n{stderr}",
        out.status
    );
    assert!(
        got.len() >= 2000,
        "only {} force samples\n{stderr}",
        got.len()
    );

    let mut matched = 0;
    let mut valid = 0;
    let mut truth = 0;
    // Forces answering a usable state whose previous state was usable too (the residual
    // differences the two), and how many of them are valid.
    let (mut answerable, mut answered) = (0, 0);
    let usable_seq = |seq: u64| {
        by_seq
            .get(&seq)
            .is_some_and(|s| s.valid & state_valid::FOR_CONTROL == state_valid::FOR_CONTROL)
    };
    for f in &got {
        assert!(
            f.joint_force.iter().chain(&f.truth).all(|v| v.is_finite()),
            "{f:?}"
        );
        assert_eq!(f.source(), Some(ForceSource::Estimated));
        if let Some(s) = by_seq.get(&f.header.seq) {
            matched += 1;
            assert_eq!(
                (f.header.origin_ns, f.header.stamp_ns),
                (s.header.origin_ns, s.header.stamp_ns)
            );
            assert!(f.header.publish_ns >= s.header.publish_ns);
            assert!(s.q.iter().chain(&s.qd).all(|v| v.is_finite()), "{s:?}");
        }
        if f.valid == 1 {
            valid += 1;
            assert_eq!(f.estimate_seq + 1, f.header.seq);
        }
        if f.header.seq > 0 && usable_seq(f.header.seq) && usable_seq(f.header.seq - 1) {
            answerable += 1;
            answered += usize::from(f.valid == 1);
        }
        truth += f.truth_valid as usize;
    }
    let usable = by_seq
        .values()
        .filter(|s| s.valid & state_valid::FOR_CONTROL == state_valid::FOR_CONTROL)
        .count();
    eprintln!(
        "{} forces, {matched} matched to a state, {valid} valid, {truth} with truth; {usable} of {} states usable; {answered} of {answerable} forces on two usable states valid",
        got.len(),
        by_seq.len()
    );
    // Every force answers a state of the same cycle (the test may miss a few states when its
    // buffer overflows, never most of them).
    assert!(matched * 10 >= got.len() * 9, "{matched} of {}", got.len());
    let fusion_said: Vec<&str> = stderr.lines().filter(|l| l.contains("fusion:")).collect();
    // force-est estimates every cycle whose state and the one before are usable (a state
    // after a gap over max_dt restarts the residual: the few such cycles are the margin).
    assert!(
        answerable >= 1000 && answered * 100 >= answerable * 98,
        "{answered} of {answerable} forces on two usable states valid; fusion said:\n{}",
        fusion_said.join("\n")
    );
    // Once fusion has anchored the base, force-est estimates nearly every cycle, and the
    // plant's truth of the cycle referred to is beside it: 1 750 of 2 000 valid in every run
    // alone, beside four `yes` loops or beside one lockstep walk. A host that stops the
    // real-time plant for more than max_dt (20 ms) makes fusion restart its filters and wait
    // for the next flat foot, hundreds of unusable cycles each: 1 263 of 2 001 valid with 4
    // such gaps in a full test run on 2026-12-25 09:18, alone on the machine. That is the host,
    // not the chain, so the share is checked on runs whose fusion reports no gap (the check
    // above holds either way).
    let gaps: Option<u64> = fusion_said.iter().find_map(|l| {
        let (head, _) = l.split_once(" gaps over max_dt")?;
        head.rsplit(' ').next()?.parse().ok()
    });
    let gaps = gaps.unwrap_or_else(|| panic!("fusion's exit line has no gap count:\n{stderr}"));
    if gaps == 0 {
        assert!(
            valid * 10 >= got.len() * 8,
            "{valid} of {} valid; fusion said:\n{}",
            got.len(),
            fusion_said.join("\n")
        );
        assert!(
            truth * 10 >= got.len() * 8,
            "{truth} of {} with truth",
            got.len()
        );
    } else {
        eprintln!(
            "fusion reports {gaps} gap(s) over max_dt (the host stopped the real-time plant): the valid share is not checked; {valid} of {} valid",
            got.len()
        );
    }
}
