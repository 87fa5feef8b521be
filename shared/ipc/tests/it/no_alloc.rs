//! Receiving and waiting allocate nothing once the ports exist, in every wait strategy, and
//! publishing allocates exactly what iceoryx2 itself allocates (a counting global allocator
//! proves it).
//!
//! iceoryx2 0.10 allocates one `Rc` per loan (`SampleMutUninit::new` →
//! `ChunkMutSharedState::new` → `SingleThreaded::new`, a ~100-byte block freed again when the
//! sample is sent); every publication goes through a loan, so a publish costs exactly one
//! allocation that stance cannot avoid without patching iceoryx2. The tests pin that number:
//! any allocation stance's own code adds fails them.

use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::{Command, Header, Role, SensorsRaw};
use stance_rt::MonotonicClock;

use stance_testkit::allocations_in;

/// Allocations iceoryx2 makes per publication (see the module docs).
const ICEORYX2_ALLOCS_PER_PUBLISH: u64 = 1;
/// Publications per simulated cycle: `sensors/raw` and `command`.
const PUBLISHES_PER_CYCLE: u64 = 2;
const CYCLES: u64 = 2000;

fn loop_allocations(strategy: WaitStrategy) -> u64 {
    let run = RunId::generate("noalloc");
    let ipc = Ipc::open(&run, "noalloc").unwrap();
    let mut sensors = ipc.publisher::<SensorsRaw>().unwrap();
    let mut sensors_in = ipc.subscriber::<SensorsRaw>(1, strategy).unwrap();
    let mut commands = ipc.publisher::<Command>().unwrap();
    let mut commands_in = ipc.subscriber::<Command>(4, strategy).unwrap();
    let mut raw = SensorsRaw::default();
    let mut cmd = Command::default();
    let mut cycle = |k: u64| {
        raw.header = Header::new(k, MonotonicClock::now(), Role::BenchCycle);
        sensors.publish(&raw).unwrap();
        let got = sensors_in
            .wait_latest(MonotonicClock::now() + 100_000_000)
            .unwrap()
            .unwrap();
        cmd.header = got.header;
        commands.publish(&cmd).unwrap();
        let c = commands_in
            .wait_until(MonotonicClock::now() + 100_000_000, |c| c.header.seq == k)
            .unwrap();
        assert!(c.is_some());
        // A wait that times out must not allocate either.
        assert!(
            sensors_in
                .wait_latest(MonotonicClock::now() + 20_000)
                .unwrap()
                .is_none()
        );
    };
    for k in 0..100 {
        cycle(k); // warm-up: lazily created state inside iceoryx2
    }
    allocations_in(|| {
        for k in 100..100 + CYCLES {
            cycle(k);
        }
    })
}

#[test]
fn event_loop_allocates_only_iceoryx2s_loans() {
    assert_eq!(
        loop_allocations(WaitStrategy::Event),
        CYCLES * PUBLISHES_PER_CYCLE * ICEORYX2_ALLOCS_PER_PUBLISH
    );
}

#[test]
fn spin_loop_allocates_only_iceoryx2s_loans() {
    assert_eq!(
        loop_allocations(WaitStrategy::Spin),
        CYCLES * PUBLISHES_PER_CYCLE * ICEORYX2_ALLOCS_PER_PUBLISH
    );
}

#[test]
fn hybrid_loop_allocates_only_iceoryx2s_loans() {
    assert_eq!(
        loop_allocations(WaitStrategy::Hybrid { spin_ns: 5_000 }),
        CYCLES * PUBLISHES_PER_CYCLE * ICEORYX2_ALLOCS_PER_PUBLISH
    );
}

#[test]
fn scheduled_loop_allocates_only_iceoryx2s_loans() {
    // Cycles back to back: every wait after the first learned samples is scheduled a period
    // ahead and woken early by its input, and the timed-out wait ends while it sleeps.
    assert_eq!(
        loop_allocations(WaitStrategy::Scheduled {
            period_ns: 1_000_000,
            margin_ns: 20_000,
            spin_ns: 20_000,
        }),
        CYCLES * PUBLISHES_PER_CYCLE * ICEORYX2_ALLOCS_PER_PUBLISH
    );
}

#[test]
fn receiving_and_timing_out_allocate_nothing() {
    let run = RunId::generate("noalloc-rx");
    let ipc = Ipc::open(&run, "noalloc-rx").unwrap();
    let mut publisher = ipc.publisher::<SensorsRaw>().unwrap();
    let mut subs = [
        ipc.subscriber::<SensorsRaw>(8, WaitStrategy::Event)
            .unwrap(),
        ipc.subscriber::<SensorsRaw>(8, WaitStrategy::Spin).unwrap(),
        ipc.subscriber::<SensorsRaw>(8, WaitStrategy::Hybrid { spin_ns: 3_000 })
            .unwrap(),
        ipc.subscriber::<SensorsRaw>(
            8,
            WaitStrategy::Scheduled {
                period_ns: 1_000_000,
                margin_ns: 20_000,
                spin_ns: 20_000,
            },
        )
        .unwrap(),
    ];
    let raw = SensorsRaw::default();
    for _ in 0..50 {
        publisher.publish(&raw).unwrap();
        for s in &mut subs {
            s.wait_latest(MonotonicClock::now() + 1_000_000).unwrap();
        }
    }
    for _ in 0..200 {
        publisher.publish(&raw).unwrap(); // outside the counted section
    }
    let n = allocations_in(|| {
        for s in &mut subs {
            while s
                .wait_next(MonotonicClock::now() + 50_000)
                .unwrap()
                .is_some()
            {}
            for _ in 0..100 {
                assert!(
                    s.wait_latest(MonotonicClock::now() + 30_000)
                        .unwrap()
                        .is_none()
                );
                assert!(s.try_next().unwrap().is_none());
            }
        }
    });
    assert_eq!(n, 0);
}

#[test]
fn the_counter_sees_allocations() {
    assert!(allocations_in(|| drop(core::hint::black_box(vec![0u8; 32]))) >= 1);
}
