//! Safety transitions leave the cycle without allocating, and every one is either logged by
//! the reporter thread or counted as dropped.

use stance_can::joint::JointMap;
use stance_can::mit::{AkModel, MitCodec, MitRanges};
use stance_can_io::cycle::{CycleSettings, DriveStatus};
use stance_can_io::drive::Drive;
use stance_can_io::drive::MitDrive;
use stance_can_io::transitions::{Transition, TransitionReporter};
use stance_msgs::{HealthDetail, ProcessState};

fn reporter() -> (
    TransitionReporter,
    stance_can_io::transitions::TransitionSender,
) {
    let drive = |id, model| {
        Drive::Mit(MitDrive {
            codec: MitCodec::new(id, MitRanges::for_model(model)),
            map: JointMap::IDENTITY,
            max_temperature_c: 80.0,
        })
    };
    TransitionReporter::start(
        [drive(1, AkModel::Ak10_9), drive(2, AkModel::Ak80_9)],
        CycleSettings {
            host_watch: None,
            reply_id: 0,
            lost_after: 3,
            plausibility: stance_can_io::setup::plausibility(
                &stance_config::ReplyChecks::default(),
                [(-2.0, 2.0); 2],
                1_000_000,
                3,
            ),
        },
    )
    .unwrap()
}

fn transition(k: u64) -> Transition {
    let lost = DriveStatus {
        missing_in_row: 3,
        lost: true,
        ..DriveStatus::default()
    };
    Transition {
        k,
        from: ProcessState::Running,
        to: ProcessState::Safe,
        detail: HealthDetail::SafeDriveFault,
        drives: [DriveStatus::default(), lost],
    }
}

#[test]
fn sending_a_transition_allocates_nothing() {
    let (rep, tx) = reporter();
    tx.send(transition(0));
    let n = stance_testkit::allocations_in(|| {
        for k in 1..200 {
            tx.send(transition(k));
        }
    });
    assert_eq!(n, 0, "sending allocated {n} times");
    let (logged, dropped) = rep.finish();
    assert_eq!(logged + dropped, 200);
}

#[test]
fn a_burst_beyond_the_queue_is_counted_never_lost_silently() {
    let (rep, tx) = reporter();
    for k in 0..5000 {
        tx.send(transition(k));
    }
    let (logged, dropped) = rep.finish();
    assert_eq!(logged + dropped, 5000, "logged {logged}, dropped {dropped}");
}
