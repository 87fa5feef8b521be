//! The `scheduled` wait against a publisher thread with a scripted cycle: it learns where in
//! the cycle the input comes and takes it by spinning, and it falls back without losing a
//! sample when the input is late, missing, or comes from a publisher that restarted at
//! another phase with its sequence from 0.
//!
//! The assertions are about samples and counters, never about how long a wait took: the
//! cycle is long (4 ms, input 300 µs into it, the deadline 3.5 ms) so that a publisher thread
//! woken milliseconds late on a loaded machine still makes its deadline, and how a wait was
//! counted (early, on time, fallback) is checked against its input's own publication time
//! and the window the test reads from the learned offset, not against how many inputs the
//! host let the publisher thread publish inside the 200 µs margin and 400 µs spin window.
//! Both threads run SCHED_FIFO where they may (as root), the tests run one at a time (four
//! tests' threads on two CPUs once delayed a publication by 3.5 ms), and the cycles whose
//! outcome is not under test wait oldest-first with a deadline a second out, so a stall of the
//! host (up to 8 cycles: the buffer's depth) delays them but loses nothing.

use std::sync::{Mutex, mpsc};
use std::thread;
use std::time::Duration;

use stance_ipc::{Deadline, Ipc, ReceiveStats, RunId, Subscriber, WaitStrategy};
use stance_msgs::{CanFrame, Header, Role, SensorsRaw};
use stance_rt::MonotonicClock;

const PERIOD_NS: u64 = 4_000_000;
const ON_TIME_NS: u64 = 300_000;
const MARGIN_NS: u64 = 200_000;
const SPIN_NS: u64 = 400_000;
/// Past the spin window (300 + 400 µs) but before the deadline.
const LATE_NS: u64 = 1_500_000;
/// The deadline of the waits whose outcome is not under test: host stalls of 10 ms and more
/// were seen under load.
const FAR_NS: u64 = 1_000_000_000;
/// The subscriber's deadline within a cycle.
const DEADLINE_NS: u64 = 3_500_000;

const STRATEGY: WaitStrategy = WaitStrategy::Scheduled {
    period_ns: PERIOD_NS,
    margin_ns: MARGIN_NS,
    spin_ns: SPIN_NS,
};

/// One cycle of the publisher's script.
#[derive(Clone, Copy)]
enum Step {
    /// Publish cycle `seq` this long after its start.
    At { seq: u64, delay_ns: u64 },
    /// Publish nothing this cycle.
    Skip,
    /// Drop the publisher and open a new one, shifted by `phase_ns`; publish nothing.
    Restart { phase_ns: u64 },
}

/// One test at a time (see the module docs).
static ONE_AT_A_TIME: Mutex<()> = Mutex::new(());

/// SCHED_FIFO for the calling thread where permitted; the normal scheduler otherwise.
fn try_fifo() {
    let p = libc::sched_param { sched_priority: 50 };
    // SAFETY: plain system call on the calling thread with a valid parameter block.
    let _ = unsafe { libc::sched_setscheduler(0, libc::SCHED_FIFO, &p) };
}

fn sleep_until(t_ns: u64) {
    let now = MonotonicClock::now();
    if t_ns > now {
        thread::sleep(Duration::from_nanos(t_ns - now));
    }
}

/// A publisher thread running its script. It closes its publisher (at a restart and at the
/// end) only once the subscriber has released it, so that the subscriber's last waits never
/// meet a closed publisher: two runs (of about twenty under load) once failed with "cycle
/// 100 (136): no input within a second" near the end of the script. The cause was not found:
/// iceoryx2 0.10 keeps a closed publisher's undelivered samples for its subscribers
/// (`prepare_connection_removal`), so it is not that. With the release the tests still
/// failed 3 times in about 130 runs beside two busy loops (2026-12-25 12:20–12:30; both
/// failures captured were the restart test's; none in 640 runs since): its subscriber slept
/// through the new incarnation's 60 cycles in one blocking wait (it then took the newest 8,
/// buffer depth 8), as if none of the new publisher's notifications reached it. Open.
struct Scripted {
    thread: Option<thread::JoinHandle<()>>,
    release: Option<mpsc::Sender<()>>,
}

impl Scripted {
    /// Lets the publisher close (at its next restart step) once the samples before it were
    /// received.
    fn release(&self) {
        if let Some(r) = &self.release {
            let _ = r.send(());
        }
    }

    /// Lets the publisher close at the end of its script and waits for its thread (its
    /// panic, if it had one; `Ok` when already stopped).
    fn stop(&mut self) -> thread::Result<()> {
        drop(self.release.take());
        self.thread.take().map_or(Ok(()), thread::JoinHandle::join)
    }

    /// [`Self::stop`], failing the test on a publisher that panicked.
    fn finish(mut self) {
        self.stop().unwrap();
    }
}

impl Drop for Scripted {
    /// A test that failed still stops its publisher thread before the next test takes the
    /// machine (a detached SCHED_FIFO publisher would run on beside it).
    fn drop(&mut self) {
        let _ = self.stop();
    }
}

/// Runs `script` from `t0_ns` on its own thread (its own node, as another process would).
fn publisher(run: &RunId, t0_ns: u64, script: Vec<Step>) -> Scripted {
    let run = run.clone();
    let (release, released) = mpsc::channel();
    let thread = thread::spawn(move || {
        try_fifo();
        let ipc = Ipc::open(&run, "publisher").unwrap();
        let mut publisher = Some(ipc.publisher::<SensorsRaw>().unwrap());
        let mut phase = 0;
        for (k, step) in script.into_iter().enumerate() {
            let origin = t0_ns + phase + k as u64 * PERIOD_NS;
            match step {
                Step::At { seq, delay_ns } => {
                    sleep_until(origin + delay_ns);
                    let mut raw = SensorsRaw {
                        header: Header::new(seq, origin, Role::BenchCycle),
                        ..SensorsRaw::default()
                    };
                    raw.header.publish_ns = MonotonicClock::now();
                    publisher.as_mut().unwrap().publish(&raw).unwrap();
                }
                Step::Skip => sleep_until(origin + PERIOD_NS / 2),
                Step::Restart { phase_ns } => {
                    // At the cycle's start: opening a publisher takes milliseconds at times.
                    let _ = released.recv();
                    drop(publisher.take());
                    phase += phase_ns;
                    publisher = Some(ipc.publisher::<SensorsRaw>().unwrap());
                }
            }
        }
        // Disconnected: the test received everything (or failed).
        let _ = released.recv();
        drop(publisher);
    });
    Scripted {
        thread: Some(thread),
        release: Some(release),
    }
}

/// Cycles without input in the missing-input test.
const SKIPPED: u64 = 3;

/// Cycles before anything is looked at: enough for the schedule to learn.
const WARM_UP: u64 = 40;

fn on_time(from: u64, to: u64) -> impl Iterator<Item = Step> {
    (from..to).map(|seq| Step::At {
        seq,
        delay_ns: ON_TIME_NS,
    })
}

/// Receives the inputs of cycles `from..to` (their start shifted by `shift_ns`) oldest first,
/// each with a deadline a second after its cycle's start: what each wait returned.
fn receive(
    sub: &mut Subscriber<SensorsRaw>,
    t0_ns: u64,
    from: u64,
    to: u64,
    shift_ns: u64,
) -> Vec<Option<SensorsRaw>> {
    (from..to)
        .map(|k| {
            sub.wait_next(Deadline::At(t0_ns + shift_ns + k * PERIOD_NS + FAR_NS))
                .unwrap()
        })
        .collect()
}

fn setup(label: &str) -> (RunId, Ipc, Subscriber<SensorsRaw>, u64) {
    let run = RunId::generate(label);
    let ipc = Ipc::open(&run, "subscriber").unwrap();
    let sub = ipc.subscriber::<SensorsRaw>(8, STRATEGY).unwrap();
    try_fifo();
    let t0 = MonotonicClock::now() + 50_000_000;
    (run, ipc, sub, t0)
}

/// The one wait between `before` and `after` counted as a fallback, if it was scheduled at
/// all: a stall of the host (milliseconds, seen on this VM) can make the wait start with its
/// input already overdue, and then it waits like `event` and counts nothing. Which of the
/// three a scheduled input is counted as is the unit tests' and `on_time…`'s business.
fn assert_scheduled_wait_fell_back(before: &ReceiveStats, after: &ReceiveStats) {
    let counted = |s: &ReceiveStats| s.early_inputs + s.on_time_inputs + s.fallbacks;
    match counted(after) - counted(before) {
        0 => {}
        1 => assert_eq!(
            after.fallbacks,
            before.fallbacks + 1,
            "{before:?} → {after:?}"
        ),
        n => panic!("one wait counted {n} times: {before:?} → {after:?}"),
    }
}

fn seqs(got: &[Option<SensorsRaw>]) -> Vec<Option<u64>> {
    got.iter().map(|s| s.map(|s| s.header.seq)).collect()
}

/// The cycle start a received sample teaches the schedule, as the subscriber's learner takes
/// it: only from a sample published within its own period.
fn learned_origin(h: &Header) -> Option<u64> {
    (h.publish_ns >= h.origin_ns && h.publish_ns - h.origin_ns < PERIOD_NS).then_some(h.origin_ns)
}

/// How the `scheduled` waits of [`receive_checked`] were counted.
#[derive(Debug, Default)]
struct Counted {
    /// Waits that ran a schedule (counted once as early, on time or fallback).
    scheduled: u64,
    on_time: u64,
}

/// [`receive`], checking each scheduled wait's count against the test's own reading of the
/// window: due at the newest cycle start seen + one period + the offset learned before the
/// wait, woken `MARGIN_NS` before, spinning until `SPIN_NS` after. An input published before
/// the wake-up is early, inside the window on time, after it a fallback. The count depends
/// on when the publisher thread ran (the host decides), the agreement with the input's own
/// publication time does not.
fn receive_checked(
    sub: &mut Subscriber<SensorsRaw>,
    t0_ns: u64,
    from: u64,
    to: u64,
    shift_ns: u64,
    newest_origin_ns: &mut Option<u64>,
) -> (Vec<Option<SensorsRaw>>, Counted) {
    let mut counted = Counted::default();
    let got = (from..to)
        .map(|k| {
            let offset = sub.arrival_offset_ns();
            let before = *sub.stats();
            let got = sub
                .wait_next(Deadline::At(t0_ns + shift_ns + k * PERIOD_NS + FAR_NS))
                .unwrap();
            let after = *sub.stats();
            let delta = |f: fn(&ReceiveStats) -> u64| f(&after) - f(&before);
            let (early, on_time, fallback) = (
                delta(|s| s.early_inputs),
                delta(|s| s.on_time_inputs),
                delta(|s| s.fallbacks),
            );
            let Some(sample) = got else {
                panic!("cycle {k}: no input within a second")
            };
            let h = sample.header;
            match early + on_time + fallback {
                0 => {}
                1 => {
                    let (Some(offset), Some(newest)) = (offset, *newest_origin_ns) else {
                        panic!("cycle {k}: scheduled before anything was learned: {after:?}")
                    };
                    let due = newest + PERIOD_NS + offset;
                    let expected = if h.publish_ns < due - MARGIN_NS {
                        (1, 0, 0)
                    } else if h.publish_ns < due + SPIN_NS {
                        (0, 1, 0)
                    } else {
                        (0, 0, 1)
                    };
                    assert_eq!(
                        (early, on_time, fallback),
                        expected,
                        "cycle {k} (early, on time, fallback): published {} ns after the \
                         due time {due} ns (offset {offset} ns)",
                        h.publish_ns as i128 - due as i128
                    );
                    counted.scheduled += 1;
                    counted.on_time += on_time;
                }
                n => panic!("cycle {k}: one wait counted {n} times: {before:?} → {after:?}"),
            }
            if let Some(origin) = learned_origin(&h) {
                *newest_origin_ns = Some(newest_origin_ns.map_or(origin, |o| o.max(origin)));
            }
            got
        })
        .collect();
    (got, counted)
}

#[test]
fn on_time_inputs_are_learned_and_taken_by_spinning() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (run, _ipc, mut sub, t0) = setup("sched-on-time");
    let n = WARM_UP + 100;
    let p = publisher(&run, t0, on_time(0, n).collect());
    // Before t0 the first wait blocks like `event` (nothing learned).
    let (got, counted) = receive_checked(&mut sub, t0, 0, n, 0, &mut None);
    p.finish();
    assert_eq!(seqs(&got), (0..n).map(Some).collect::<Vec<_>>());
    let s = *sub.stats();
    assert_eq!(s.seq_gaps, 0);
    let offset = sub.arrival_offset_ns().expect("an offset is learned");
    assert!(
        (ON_TIME_NS..PERIOD_NS).contains(&offset),
        "learned offset {offset} ns, published {ON_TIME_NS} ns into the cycle"
    );
    // The waits after the first learned samples are scheduled, except those a late
    // subscriber (the host, under load) starts with its input already there or overdue: at
    // least half of them, to have something to count. Each was counted by its input's
    // publication time (checked in `receive_checked`); how many the publisher thread
    // published inside their window is the host's business, but a window that never took an
    // input would be no schedule at all.
    assert!(
        counted.scheduled >= (n - WARM_UP) / 2,
        "{counted:?} of {n} waits: {s:?}"
    );
    assert!(
        counted.on_time > 0,
        "no input came inside its window: {s:?}"
    );
}

#[test]
fn a_late_input_falls_back_to_the_event_wait_and_is_taken() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (run, _ipc, mut sub, t0) = setup("sched-late");
    let mut script: Vec<Step> = on_time(0, WARM_UP).collect();
    script.push(Step::At {
        seq: WARM_UP,
        delay_ns: LATE_NS,
    });
    script.extend(on_time(WARM_UP + 1, WARM_UP + 20));
    let n = script.len() as u64;
    let p = publisher(&run, t0, script);
    let first = receive(&mut sub, t0, 0, WARM_UP, 0);
    let before = *sub.stats();
    // Oldest first: the late input is the next one whenever it comes.
    let late = sub
        .wait_next(Deadline::At(t0 + WARM_UP * PERIOD_NS + FAR_NS))
        .unwrap();
    let after = *sub.stats();
    let rest = receive(&mut sub, t0, WARM_UP + 1, n, 0);
    p.finish();
    assert_eq!(seqs(&first), (0..WARM_UP).map(Some).collect::<Vec<_>>());
    assert_eq!(
        late.map(|s| s.header.seq),
        Some(WARM_UP),
        "the late input is taken"
    );
    assert_scheduled_wait_fell_back(&before, &after);
    assert_eq!(seqs(&rest), (WARM_UP + 1..n).map(Some).collect::<Vec<_>>());
    assert_eq!(sub.stats().seq_gaps, 0);
}

#[test]
fn a_missing_input_times_out_at_the_deadline_and_the_next_is_taken() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (run, _ipc, mut sub, t0) = setup("sched-missing");
    // Three cycles without input, so that the next input comes 8.8 ms after the deadline
    // under test and no stall of the host can bring it inside.
    let mut script: Vec<Step> = on_time(0, WARM_UP).collect();
    script.extend([Step::Skip; SKIPPED as usize]);
    script.extend(on_time(WARM_UP + SKIPPED, WARM_UP + 20));
    let n = script.len() as u64;
    let p = publisher(&run, t0, script);
    let got = receive(&mut sub, t0, 0, WARM_UP, 0);
    let before = *sub.stats();
    let missing = sub
        .wait_next(Deadline::At(t0 + WARM_UP * PERIOD_NS + DEADLINE_NS))
        .unwrap();
    let after = *sub.stats();
    let rest = receive(&mut sub, t0, WARM_UP + SKIPPED, n, 0);
    p.finish();
    assert_eq!(seqs(&got), (0..WARM_UP).map(Some).collect::<Vec<_>>());
    assert!(missing.is_none(), "nothing was published for the cycle");
    assert_scheduled_wait_fell_back(&before, &after);
    assert_eq!(
        seqs(&rest),
        (WARM_UP + SKIPPED..n).map(Some).collect::<Vec<_>>()
    );
    // The skipped sequence numbers, nothing else.
    assert_eq!(sub.stats().seq_gaps, SKIPPED);
}

#[test]
fn a_restarted_publisher_is_followed_at_its_new_phase() {
    let _one = ONE_AT_A_TIME.lock().unwrap_or_else(|e| e.into_inner());
    let (run, _ipc, mut sub, t0) = setup("sched-restart");
    const SHIFT_NS: u64 = 700_000;
    let mut script: Vec<Step> = on_time(0, WARM_UP).collect();
    script.push(Step::Restart { phase_ns: SHIFT_NS });
    // Two cycles more without input, so that the restart cycle's deadline is 9.5 ms before
    // the new incarnation's first input.
    script.extend([Step::Skip; 2]);
    // The new incarnation counts from 0 again.
    script.extend(on_time(0, 60));
    let n = script.len() as u64;
    let p = publisher(&run, t0, script);
    let got = receive(&mut sub, t0, 0, WARM_UP, 0);
    p.release();
    let gap = sub
        .wait_next(Deadline::At(t0 + WARM_UP * PERIOD_NS + DEADLINE_NS))
        .unwrap();
    assert_eq!(seqs(&got), (0..WARM_UP).map(Some).collect::<Vec<_>>());
    assert!(gap.is_none(), "nothing was published in the restart cycle");
    let before = *sub.stats();
    // The newest cycle start the subscriber has learned from: of the old incarnation.
    let mut newest = got
        .iter()
        .flatten()
        .filter_map(|s| learned_origin(&s.header))
        .max();
    let (rest, counted) = receive_checked(&mut sub, t0, WARM_UP + 3, n, SHIFT_NS, &mut newest);
    p.finish();
    let after = *sub.stats();
    assert_eq!(seqs(&rest), (0..60).map(Some).collect::<Vec<_>>());
    assert_eq!(after.seq_resets, 1);
    // After the first input of the new phase the windows follow it again: each scheduled
    // wait was counted against a window at the new incarnation's cycle starts (checked in
    // `receive_checked`; a schedule left at the old phase would put every new input 0.3 ms
    // past its spin window, all fallbacks). At least a third of the 60 waits scheduled, and
    // some input inside its window, to have something to count.
    assert!(
        counted.scheduled >= 20 && counted.on_time > 0,
        "after the restart: {counted:?} ({before:?} → {after:?})"
    );
}

#[test]
fn samples_without_a_cycle_origin_wait_like_event() {
    let run = RunId::generate("sched-can");
    let ipc = Ipc::open(&run, "subscriber").unwrap();
    let frames = ipc
        .subscriber_on::<CanFrame>("can/bus0", 8, STRATEGY)
        .unwrap();
    assert_eq!(frames.strategy(), WaitStrategy::Event);
    let raw = ipc.subscriber::<SensorsRaw>(1, STRATEGY).unwrap();
    assert_eq!(raw.strategy(), STRATEGY);
}
