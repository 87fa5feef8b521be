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
        truth += f.truth_valid as usize;
    }
    let usable = by_seq
        .values()
        .filter(|s| s.valid & state_valid::FOR_CONTROL == state_valid::FOR_CONTROL)
        .count();
    eprintln!(
        "{} forces, {matched} matched to a state, {valid} valid, {truth} with truth; {usable} of {} states usable",
        got.len(),
        by_seq.len()
    );
    // Every force answers a state of the same cycle (the test may miss a few states when its
    // buffer overflows, never most of them).
    assert!(matched * 10 >= got.len() * 9, "{matched} of {}", got.len());
    // Once fusion has anchored the base, force-est estimates nearly every cycle, and the
    // plant's truth of the cycle referred to is beside it.
    // When it fails, what fusion said at exit (its gaps over max_dt restart the filters,
    // and the base waits for the next flat foot). 1 750 of 2 000 valid in every run alone,
    // beside four `yes` loops or beside one lockstep walk.
    let fusion_said: Vec<&str> = stderr.lines().filter(|l| l.contains("fusion:")).collect();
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
}
