//! Real two-process tests of the transport: every wire type round-trips bit for bit; two runs
//! never see each other; a publisher killed with SIGKILL and started again recovers without
//! manual clean-up.
//!
//! The second process is this test binary itself, re-executed with `STANCE_IPC_CHILD` set:
//! the `child_entry` test then plays the requested part and exits.

use std::process::{Child, Command};
use std::time::{Duration, Instant};

use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::{
    CanFrame, Command as Cmd, ControllerDiag, Force, Health, Sample, SensorsRaw, SimTruth, State,
    topic,
};
use stance_rt::MonotonicClock;

const CHILD_VAR: &str = "STANCE_IPC_CHILD";
const CAN_TOPIC: &str = "can/bus0";

fn spawn_child(part: &str, run: &RunId, extra: &str) -> Child {
    Command::new(std::env::current_exe().unwrap())
        .args([
            "--exact",
            "two_process::child_entry",
            "--nocapture",
            "--test-threads=1",
        ])
        .env(CHILD_VAR, format!("{part}:{}:{extra}", run.as_str()))
        .spawn()
        .expect("re-executing the test binary")
}

fn fresh_run(label: &str) -> RunId {
    RunId::generate(label)
}

/// A sample of `T` whose bytes are a deterministic pseudo-random pattern. Sound because every
/// field of every wire type is an integer or a float, for which any bit pattern is valid.
fn patterned<T: Sample>(seed: u64) -> T {
    let mut value = T::default();
    let size = core::mem::size_of::<T>();
    // SAFETY: T is a plain-old-data repr(C) type (integers and floats only); writing bytes
    // keeps it a valid value.
    let bytes =
        unsafe { core::slice::from_raw_parts_mut((&mut value as *mut T).cast::<u8>(), size) };
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    for b in bytes.iter_mut() {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        *b = x as u8;
    }
    value
}

fn bytes_of<T: Sample>(v: &T) -> Vec<u8> {
    // SAFETY: reading the bytes of a repr(C) value without padding (checked by the size test in
    // stance-msgs).
    unsafe { core::slice::from_raw_parts((v as *const T).cast::<u8>(), core::mem::size_of::<T>()) }
        .to_vec()
}

/// The child: echoes every type from `<topic>` to `echo/<topic>` until killed or done.
fn echo_child(run: &RunId) {
    let ipc = Ipc::open(run, "echo-child").unwrap();
    macro_rules! pair {
        ($t:ty, $topic:expr) => {
            (
                ipc.subscriber_on::<$t>($topic, 8, WaitStrategy::Spin)
                    .unwrap(),
                ipc.publisher_on::<$t>(&format!("echo/{}", $topic)).unwrap(),
            )
        };
    }
    let mut p1 = pair!(SensorsRaw, topic::SENSORS_RAW);
    let mut p2 = pair!(State, topic::STATE);
    let mut p3 = pair!(Force, topic::FORCE);
    let mut p4 = pair!(Cmd, topic::COMMAND);
    let mut p5 = pair!(ControllerDiag, topic::DIAG_CONTROLLER);
    let mut p6 = pair!(SimTruth, topic::SIM_TRUTH);
    let mut p7 = pair!(Health, topic::HEALTH);
    let mut p8 = pair!(CanFrame, CAN_TOPIC);
    let end = Instant::now() + Duration::from_secs(30);
    while Instant::now() < end {
        macro_rules! echo {
            ($p:expr) => {
                while let Some(s) = $p.0.try_next().unwrap() {
                    $p.1.publish(&s).unwrap();
                }
            };
        }
        echo!(p1);
        echo!(p2);
        echo!(p3);
        echo!(p4);
        echo!(p5);
        echo!(p6);
        echo!(p7);
        echo!(p8);
        std::thread::sleep(Duration::from_micros(200));
    }
}

/// The child: publishes `Health` samples with `instance = marker` and increasing seq forever.
fn publisher_child(run: &RunId, marker: u32) {
    let ipc = Ipc::open(run, "pub-child").unwrap();
    let mut publisher = ipc.publisher::<Health>().unwrap();
    let mut h = Health::default();
    h.header.instance = marker;
    h.pid = std::process::id();
    for seq in 0.. {
        h.header.seq = seq;
        h.header.publish_ns = MonotonicClock::now();
        publisher.publish(&h).unwrap();
        std::thread::sleep(Duration::from_millis(1));
        if seq > 60_000 {
            break;
        }
    }
}

#[test]
fn child_entry() {
    let Ok(spec) = std::env::var(CHILD_VAR) else {
        return;
    };
    let mut parts = spec.splitn(3, ':');
    let (part, run, extra) = (
        parts.next().unwrap(),
        parts.next().unwrap(),
        parts.next().unwrap_or(""),
    );
    let run = RunId::new(run).unwrap();
    match part {
        "echo" => echo_child(&run),
        "publish" => publisher_child(&run, extra.parse().unwrap()),
        other => panic!("unknown child part {other}"),
    }
}

fn round_trip<T: Sample>(ipc: &Ipc, topic: &str, seed: u64) {
    let mut echo = ipc
        .subscriber_on::<T>(&format!("echo/{topic}"), 8, WaitStrategy::Event)
        .unwrap();
    let mut publisher = ipc.publisher_on::<T>(topic).unwrap();
    let sent: T = patterned(seed);
    let end = Instant::now() + Duration::from_secs(20);
    // The child may not have subscribed yet: resend until the echo comes back.
    loop {
        publisher.publish(&sent).unwrap();
        let got = echo.wait_next(MonotonicClock::now() + 20_000_000).unwrap();
        if let Some(got) = got {
            assert_eq!(
                bytes_of(&got),
                bytes_of(&sent),
                "{topic}: bytes changed across processes"
            );
            assert_eq!(got.header(), sent.header(), "{topic}: header changed");
            return;
        }
        assert!(
            Instant::now() < end,
            "{topic}: no echo from the child process"
        );
    }
}

#[test]
fn every_wire_type_round_trips_across_two_processes() {
    let run = fresh_run("roundtrip");
    let ipc = Ipc::open(&run, "parent").unwrap();
    let mut child = spawn_child("echo", &run, "");
    round_trip::<SensorsRaw>(&ipc, topic::SENSORS_RAW, 1);
    round_trip::<State>(&ipc, topic::STATE, 2);
    round_trip::<Force>(&ipc, topic::FORCE, 3);
    round_trip::<Cmd>(&ipc, topic::COMMAND, 4);
    round_trip::<ControllerDiag>(&ipc, topic::DIAG_CONTROLLER, 5);
    round_trip::<SimTruth>(&ipc, topic::SIM_TRUTH, 6);
    round_trip::<Health>(&ipc, topic::HEALTH, 7);
    round_trip::<CanFrame>(&ipc, CAN_TOPIC, 8);
    child.kill().unwrap();
    child.wait().unwrap();
}

/// Collects the markers seen on `Health` for `dur`.
fn markers_seen(ipc: &Ipc, dur: Duration) -> std::collections::BTreeSet<u32> {
    let mut sub = ipc.subscriber::<Health>(64, WaitStrategy::Event).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    let end = Instant::now() + dur;
    while Instant::now() < end {
        if let Some(h) = sub.wait_next(MonotonicClock::now() + 10_000_000).unwrap() {
            seen.insert(h.header.instance);
        }
    }
    seen
}

#[test]
fn two_runs_in_parallel_do_not_see_each_other() {
    let (run_a, run_b) = (fresh_run("iso-a"), fresh_run("iso-b"));
    let mut a = spawn_child("publish", &run_a, "111");
    let mut b = spawn_child("publish", &run_b, "222");
    let ipc_a = Ipc::open(&run_a, "observer-a").unwrap();
    let ipc_b = Ipc::open(&run_b, "observer-b").unwrap();
    let seen_a = markers_seen(&ipc_a, Duration::from_millis(1500));
    let seen_b = markers_seen(&ipc_b, Duration::from_millis(500));
    for c in [&mut a, &mut b] {
        c.kill().unwrap();
        c.wait().unwrap();
    }
    assert_eq!(
        seen_a.into_iter().collect::<Vec<_>>(),
        vec![111],
        "run A saw other samples"
    );
    assert_eq!(
        seen_b.into_iter().collect::<Vec<_>>(),
        vec![222],
        "run B saw other samples"
    );
}

#[test]
fn a_publisher_killed_with_sigkill_and_restarted_recovers() {
    let run = fresh_run("sigkill");
    let ipc = Ipc::open(&run, "observer").unwrap();
    let mut sub = ipc.subscriber::<Health>(64, WaitStrategy::Event).unwrap();
    // More incarnations than the service has publisher slots: without dead-node clean-up the
    // later ones could not create their publisher.
    for incarnation in 0..(stance_ipc::MAX_PUBLISHERS as u32 + 2) {
        let marker = 1000 + incarnation;
        let mut child = spawn_child("publish", &run, &marker.to_string());
        let end = Instant::now() + Duration::from_secs(20);
        let pid = loop {
            if let Some(h) = sub.wait_next(MonotonicClock::now() + 10_000_000).unwrap()
                && h.header.instance == marker
            {
                break h.pid;
            }
            assert!(
                Instant::now() < end,
                "incarnation {incarnation} never published"
            );
        };
        assert_eq!(pid, child.id());
        // SIGKILL: no destructor runs, the node's resources stay behind.
        child.kill().unwrap();
        child.wait().unwrap();
    }
    // A fresh process of the same run starts without manual clean-up and sees a new publisher.
    let mut child = spawn_child("publish", &run, "4242");
    let seen = markers_seen(&ipc, Duration::from_millis(1500));
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(
        seen.contains(&4242),
        "the run did not recover: saw {seen:?}"
    );
}
