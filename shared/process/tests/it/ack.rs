//! Lockstep back-pressure between a reader and the cycle owner, over real iceoryx2
//! services: a reader that announced itself before the owner listened is still waited for
//! (the walk tests lost 1 700 cycles of a recording to that once), so is one that then stays
//! silent for many time-outs (a logger starved at the start of a CI run lost 1 360 cycles
//! to that, 2026-12-24), and a publisher on `ack` that never says a word holds the owner up
//! no longer than the gate's patience.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use stance_ipc::{Ipc, RunId};
use stance_msgs::Role;
use stance_process::{ACK_LAG, AckGate, AckPublisher, AckWait};

/// A reader in a thread of its own that announced itself before the owner's gate existed.
struct LateReader {
    acked: Arc<AtomicBool>,
    done: Arc<AtomicBool>,
    thread: std::thread::JoinHandle<()>,
}

impl LateReader {
    /// Whether it had acknowledged when this was called; then it stops.
    fn stop(self) -> bool {
        let acked = self.acked.load(Ordering::SeqCst);
        self.done.store(true, Ordering::SeqCst);
        self.thread.join().unwrap();
        acked
    }
}

/// A reader that announces itself (to nobody), then the owner's gate; once the gate listens
/// the reader spends a while in `until_ack` and then has read cycle 100. Returns the owner's
/// node (which outlives the gate), the gate and the reader.
fn gate_after_a_late_reader(
    label: &str,
    until_ack: fn(&mut AckPublisher),
) -> (Ipc, AckGate, LateReader) {
    let run = RunId::generate(label);
    let acked = Arc::new(AtomicBool::new(false));
    let done = Arc::new(AtomicBool::new(false));
    let (a, d) = (acked.clone(), done.clone());
    let (announced_tx, announced) = std::sync::mpsc::channel();
    let (listening, listening_rx) = std::sync::mpsc::channel();
    let reader_run = run.clone();
    let thread = std::thread::spawn(move || {
        let ipc = Ipc::open(&reader_run, "ack-reader").unwrap();
        let mut reader = AckPublisher::new(&ipc, Role::Logger).unwrap();
        // Before the gate exists: this announcement reaches nobody.
        reader.announce();
        announced_tx.send(()).unwrap();
        listening_rx.recv().unwrap();
        until_ack(&mut reader);
        a.store(true, Ordering::SeqCst);
        reader.ack(100);
        while !d.load(Ordering::SeqCst) {
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    announced.recv().unwrap();
    let owner_ipc = Ipc::open(&run, "ack-owner").unwrap();
    let gate = AckGate::new(&owner_ipc).unwrap();
    listening.send(()).unwrap();
    let reader = LateReader {
        acked,
        done,
        thread,
    };
    (owner_ipc, gate, reader)
}

#[test]
fn a_reader_that_announced_before_the_owner_listened_is_waited_for() {
    // A slow reader: it reminds the owner it exists for a while, then has read cycle 100.
    let (_owner, mut gate, reader) = gate_after_a_late_reader("ack-early", |reader| {
        for _ in 0..200 {
            reader.remind();
            std::thread::sleep(Duration::from_millis(1));
        }
    });
    // Cycle k may run only once the reader has everything up to k − 1 − ACK_LAG.
    let r = gate.wait(ACK_LAG + 8, 5_000_000_000);
    let waited_for_the_ack = reader.stop();
    assert_eq!(r, AckWait::Ready);
    assert!(
        waited_for_the_ack,
        "the owner ran ahead before the reader had acknowledged anything"
    );
    assert_eq!(gate.readers(), 1);
}

#[test]
fn a_reader_silent_for_many_time_outs_before_its_first_word_is_waited_for() {
    // Starved: not a word for ten of the owner's time-outs, then it has read cycle 100.
    let (_owner, mut gate, reader) = gate_after_a_late_reader("ack-starved", |_| {
        std::thread::sleep(Duration::from_millis(200))
    });
    // The first ACK_LAG + 1 cycles need nothing of the reader; the next one does.
    for k in 0..=ACK_LAG {
        assert_eq!(gate.wait(k, 20_000_000), AckWait::Ready, "cycle {k}");
    }
    let r = gate.wait(ACK_LAG + 1, 20_000_000);
    let waited_for_the_ack = reader.stop();
    assert_eq!(r, AckWait::Ready);
    assert!(
        waited_for_the_ack,
        "the owner ran ahead of a silent reader after one time-out"
    );
    assert_eq!(gate.readers(), 1);
}

#[test]
fn a_silent_publisher_on_ack_holds_the_owner_no_longer_than_its_patience() {
    let run = RunId::generate("ack-silent");
    let ipc = Ipc::open(&run, "ack-silent-reader").unwrap();
    // A reader that opened its publisher and never announces (hung before its first word).
    let _silent = AckPublisher::new(&ipc, Role::Logger).unwrap();
    let owner_ipc = Ipc::open(&run, "ack-owner").unwrap();
    let patience = Duration::from_millis(200);
    let mut gate = AckGate::new(&owner_ipc)
        .unwrap()
        .with_patience(patience.as_nanos() as u64);
    for k in 0..=ACK_LAG {
        assert_eq!(gate.wait(k, 20_000_000), AckWait::Ready, "cycle {k}");
    }
    // It is a reader from the start (its process lives: this one), waited for, then given up.
    assert_eq!(gate.readers(), 1);
    let t = std::time::Instant::now();
    assert_eq!(
        gate.wait(ACK_LAG + 1, 20_000_000),
        AckWait::GaveUp(std::process::id())
    );
    assert!(t.elapsed() >= patience, "given up before its patience");
    assert_eq!(gate.readers(), 0);
    // Never waited for again, even though its publisher is still there.
    for k in ACK_LAG + 2..ACK_LAG + 10 {
        assert_eq!(gate.wait(k, 20_000_000), AckWait::Ready, "cycle {k}");
    }
}

#[test]
fn a_restarted_owner_hears_its_readers_from_cycle_zero() {
    let run = RunId::generate("ack-restart");
    let ipc = Ipc::open(&run, "ack-reader").unwrap();
    let mut reader = AckPublisher::new(&ipc, Role::Logger).unwrap();
    reader.announce();
    {
        let owner = Ipc::open(&run, "ack-owner").unwrap();
        let mut gate = AckGate::new(&owner).unwrap();
        reader.ack(500);
        assert_eq!(gate.wait(500, 20_000_000), AckWait::Ready);
    }
    // The owner restarts and counts from 0 again; the reader has read its cycle 10.
    let owner = Ipc::open(&run, "ack-owner-restarted").unwrap();
    let mut gate = AckGate::new(&owner).unwrap().with_patience(200_000_000);
    reader.ack(10);
    assert_eq!(
        gate.wait(10 + ACK_LAG + 1, 20_000_000),
        AckWait::Ready,
        "the reader's acknowledgement of an earlier cycle than before was never sent"
    );
}

#[test]
fn an_owner_told_to_stop_stops_waiting_for_a_living_reader() {
    let run = RunId::generate("ack-stop");
    let ipc = Ipc::open(&run, "ack-stop-reader").unwrap();
    // A living reader that never acknowledges: without the stop it would be waited for for
    // the whole patience and then given up (`GaveUp`, not `Stopped`).
    let _silent = AckPublisher::new(&ipc, Role::Logger).unwrap();
    let owner_ipc = Ipc::open(&run, "ack-owner").unwrap();
    let mut gate = AckGate::new(&owner_ipc)
        .unwrap()
        .with_patience(5_000_000_000);
    let stop = Arc::new(AtomicBool::new(false));
    let s = stop.clone();
    let raiser = std::thread::spawn(move || {
        std::thread::sleep(Duration::from_millis(100));
        s.store(true, Ordering::SeqCst);
    });
    let r = gate.wait_unless(ACK_LAG + 1, 20_000_000, || stop.load(Ordering::SeqCst));
    raiser.join().unwrap();
    assert_eq!(r, AckWait::Stopped);
    // Still a reader: stopping is not giving up on it.
    assert_eq!(gate.readers(), 1);
}
