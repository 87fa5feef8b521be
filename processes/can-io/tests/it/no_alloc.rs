//! The cycle (sense + act, with DBC sensors, faults, rejections and safe mode) allocates
//! nothing after construction.

use crate::common;

use common::{FakeBus, FakeDrive, REPLY_ID};
use stance_can::CanFrame;
use stance_can::joint::JointMap;
use stance_can::mit::{AkModel, MitCodec, MitRanges};
use stance_can_io::cycle::{CanCycle, CycleSettings};
use stance_can_io::drive::MitDrive;
use stance_can_io::safety::{JointLimits, SafeMode, SafetyAuthority, SafetyConfig};
use stance_can_io::sensors::{SensorField, SensorMapping, SensorSet};
use stance_msgs::{Command, CommandMode, Header, Role};

#[test]
fn a_cycle_allocates_nothing_after_construction() {
    let dbc = include_str!("../../../../config/can/sensors.dbc");
    let mapping = [
        ("LoadCell_Force", "Fx", "load_cell.fx"),
        ("ThighImu_Gyro", "GyroX", "imu.gx"),
    ]
    .iter()
    .map(|(m, s, f)| SensorMapping {
        message: m.to_string(),
        signal: s.to_string(),
        field: SensorField::from_name(f).unwrap(),
        scale: 1.0,
        range: stance_config::can::default_sensor_range(f),
    })
    .collect::<Vec<_>>();
    let drive = |id, model| MitDrive {
        codec: MitCodec::new(id, MitRanges::for_model(model)),
        map: JointMap::IDENTITY,
        max_temperature_c: 80.0,
    };
    let mut c = CanCycle::new(
        FakeBus::new(vec![
            FakeDrive::new(1, AkModel::Ak10_9),
            FakeDrive::new(2, AkModel::Ak80_9),
        ]),
        [drive(1, AkModel::Ak10_9), drive(2, AkModel::Ak80_9)],
        CycleSettings {
            host_watch: None,
            reply_id: REPLY_ID,
            lost_after: 3,
            plausibility: stance_can_io::setup::plausibility(
                &stance_config::ReplyChecks::default(),
                [(-2.0, 2.0); 2],
                1_000_000,
                3,
            ),
        },
        Some(SensorSet::new(dbc, &mapping).unwrap()),
        SafetyAuthority::new(SafetyConfig {
            joints: [JointLimits {
                torque_limit: 20.0,
                position_min: -1.0,
                position_max: 1.0,
            }; 2],
            safe_mode: SafeMode::Damping([1.0, 1.0]),
            safe_torque_max: [1000.0; 2],
            hold_cycles: 2,
            rearm_cycles: 3,
        }),
    );
    let lc = CanFrame::new_standard(272, &[1, 0, 0, 0, 0, 0, 0, 0]).unwrap();
    let junk = CanFrame::new_standard(0x555, &[1]).unwrap();
    let run = |c: &mut CanCycle<FakeBus>, k: u64| {
        c.bus_mut().inject(lc);
        c.bus_mut().inject(junk);
        if k % 50 == 10 {
            c.bus_mut().drives[1].answering = false;
        }
        if k % 50 == 20 {
            c.bus_mut().drives[1].answering = true;
        }
        std::hint::black_box(c.sense(k, k * 1000, k * 1000 + 500));
        let mut cmd = Command {
            header: Header::new(k, 0, Role::Controller),
            torque: [5.0, -50.0],
            mode: CommandMode::Torque.to_raw(),
            ..Command::default()
        };
        if k.is_multiple_of(7) {
            cmd.torque[0] = f64::NAN;
        }
        let present = k % 30 < 25;
        std::hint::black_box(c.act(k, present.then_some(&cmd)));
    };
    for k in 0..20 {
        run(&mut c, k);
    }
    let n = stance_testkit::allocations_in(|| {
        for k in 20..400 {
            run(&mut c, k);
        }
    });
    assert_eq!(n, 0, "the cycle allocated {n} times");
    assert!(c.authority().counters().safe_entries > 0);
}

#[test]
fn recording_every_frame_allocates_nothing_in_the_cycle() {
    use stance_canbus::frame_log::{FrameLog, LoggingBus};
    let drive = |id, model| MitDrive {
        codec: MitCodec::new(id, MitRanges::for_model(model)),
        map: JointMap::IDENTITY,
        max_temperature_c: 80.0,
    };
    // The writer runs on its own thread (not counted); only the cycle's pushes are.
    let (log, rec) = FrameLog::spawn(std::io::sink(), "can0", 64, 0).unwrap();
    let bus = LoggingBus::new(
        FakeBus::new(vec![
            FakeDrive::new(1, AkModel::Ak10_9),
            FakeDrive::new(2, AkModel::Ak80_9),
        ]),
        Some(rec),
    );
    let mut c = CanCycle::new(
        bus,
        [drive(1, AkModel::Ak10_9), drive(2, AkModel::Ak80_9)],
        CycleSettings {
            host_watch: None,
            reply_id: REPLY_ID,
            lost_after: 3,
            plausibility: stance_can_io::setup::plausibility(
                &stance_config::ReplyChecks::default(),
                [(-2.0, 2.0); 2],
                1_000_000,
                3,
            ),
        },
        None,
        SafetyAuthority::new(SafetyConfig {
            joints: [JointLimits {
                torque_limit: 20.0,
                position_min: -1.0,
                position_max: 1.0,
            }; 2],
            safe_mode: SafeMode::ZeroTorque,
            safe_torque_max: [1000.0; 2],
            hold_cycles: 2,
            rearm_cycles: 3,
        }),
    );
    let err = CanFrame::from_parts(0x40, false, false, true, false, &[0; 8]).unwrap();
    let junk = CanFrame::new_standard(0x555, &[1]).unwrap();
    let run = |c: &mut CanCycle<LoggingBus<FakeBus>>, k: u64| {
        c.bus_mut().inner_mut().inject(junk);
        if k.is_multiple_of(10) {
            c.bus_mut().inner_mut().inject(err);
        }
        std::hint::black_box(c.sense(k, k * 1000, k * 1000 + 500));
        let cmd = Command {
            header: Header::new(k, 0, Role::Controller),
            torque: [1.0, -1.0],
            mode: CommandMode::Torque.to_raw(),
            ..Command::default()
        };
        std::hint::black_box(c.act(k, Some(&cmd)));
    };
    for k in 0..20 {
        run(&mut c, k);
    }
    // Enough frames to overrun the 64-frame queue at times: dropping must not allocate
    // either.
    let n = stance_testkit::allocations_in(|| {
        for k in 20..2000 {
            run(&mut c, k);
        }
    });
    assert_eq!(n, 0, "the cycle with a frame log allocated {n} times");
    let s = log.finish();
    // Every frame of the measured cycles was either written or counted as dropped.
    assert!(s.written + s.dropped >= 1980 * 5, "{s:?}");
    assert_eq!(s.error, None);
}

#[test]
fn a_cia402_cycle_allocates_nothing_after_construction() {
    use common::canopen::{CanOpenBus, Node};
    use stance_can::canopen::NodeId;
    use stance_can::cia402::TorqueScale;
    use stance_can_io::drive::{Cia402Drive, Drive};
    // A mixed set: MIT-less, two CiA 402 drives; heartbeats, EMCY, junk, a drive that goes
    // silent and one that faults on the way.
    let drive = |n| {
        Drive::Cia402(Cia402Drive {
            node: NodeId::new(n).unwrap(),
            map: JointMap::IDENTITY,
            counts_per_rev: 4096,
            torque: Some(TorqueScale::new(2500).unwrap()),
        })
    };
    let mut c = CanCycle::new(
        CanOpenBus::new(vec![Node::new(1), Node::new(2)]),
        [drive(1), drive(2)],
        CycleSettings {
            host_watch: None,
            reply_id: REPLY_ID,
            lost_after: 3,
            plausibility: stance_can_io::setup::plausibility(
                &stance_config::ReplyChecks::default(),
                [(-2.0, 2.0); 2],
                1_000_000,
                3,
            ),
        },
        None,
        SafetyAuthority::new(SafetyConfig {
            joints: [JointLimits {
                torque_limit: 2.0,
                position_min: -1.0,
                position_max: 1.0,
            }; 2],
            safe_mode: SafeMode::Damping([1.0, 1.0]),
            safe_torque_max: [1000.0; 2],
            hold_cycles: 2,
            rearm_cycles: 3,
        }),
    );
    let hb = CanFrame::new_standard(0x701, &[0x05]).unwrap();
    let emcy = CanFrame::new_standard(0x082, &[0x10, 0x23, 1, 0, 0, 0, 0, 0]).unwrap();
    let junk = CanFrame::new_standard(0x555, &[1]).unwrap();
    let run = |c: &mut CanCycle<CanOpenBus>, k: u64| {
        c.bus_mut().inject(hb);
        c.bus_mut().inject(junk);
        if k % 50 == 5 {
            c.bus_mut().inject(emcy);
        }
        if k % 50 == 10 {
            c.bus_mut().nodes[0].answering = false;
        }
        if k % 50 == 20 {
            c.bus_mut().nodes[0].answering = true;
        }
        if k == 300 {
            c.bus_mut().nodes[1].statusword = 0x0218;
        }
        std::hint::black_box(c.sense(k, k * 1000, k * 1000 + 500));
        let cmd = Command {
            header: Header::new(k, 0, Role::Controller),
            torque: [0.5, -3.0],
            mode: CommandMode::Torque.to_raw(),
            ..Command::default()
        };
        std::hint::black_box(c.act(k, (k % 30 < 25).then_some(&cmd)));
    };
    for k in 0..20 {
        run(&mut c, k);
    }
    let n = stance_testkit::allocations_in(|| {
        for k in 20..400 {
            run(&mut c, k);
        }
    });
    assert_eq!(n, 0, "the CiA 402 cycle allocated {n} times");
    assert!(c.authority().counters().safe_entries > 0);
    assert!(c.status(1).unwrap().latched_off);
    assert!(c.counters().emcy >= 7 && c.counters().heartbeats >= 380);
}
