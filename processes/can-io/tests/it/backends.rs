//! The two real back ends: the virtual bus between two nodes of one run (each sees the
//! other's frames, never its own), and SocketCAN on `vcan0` where the kernel has it.

use stance_can::CanFrame;
use stance_canbus::bus::Bus;
use stance_canbus::virtual_bus::{VirtualBus, from_wire, to_wire};
use stance_ipc::{Ipc, RunId, WaitStrategy};
use stance_msgs::{Header, Role};
use stance_rt::MonotonicClock;

#[test]
fn virtual_bus_carries_frames_between_nodes_and_skips_its_own() {
    let run = RunId::generate("canvbus");
    let a_ipc = Ipc::open(&run, "can-io-test").unwrap();
    let b_ipc = Ipc::open(&run, "drive-test").unwrap();
    let mut a = VirtualBus::open(&a_ipc, "leg0", Role::CanIo, 0, WaitStrategy::Spin).unwrap();
    let mut b = VirtualBus::open(&b_ipc, "leg0", Role::SimPlant, 0, WaitStrategy::Spin).unwrap();
    let cmd = CanFrame::new_standard(0x001, &[1, 2, 3, 4, 5, 6, 7, 8]).unwrap();
    let fd = CanFrame::new_fd(0x130, false, &[9; 12]).unwrap();
    a.send(&cmd).unwrap();
    a.send(&fd).unwrap();
    let soon = || MonotonicClock::now() + 200_000_000;
    assert_eq!(b.recv_until(soon()).unwrap(), Some(cmd));
    assert_eq!(b.recv_until(soon()).unwrap(), Some(fd));
    // a does not hear itself.
    assert_eq!(
        a.recv_until(MonotonicClock::now() + 20_000_000).unwrap(),
        None
    );
    let reply = CanFrame::new_standard(0x000, &[1, 0x80, 0, 0x80, 0x08, 0, 30, 0]).unwrap();
    b.send(&reply).unwrap();
    assert_eq!(a.recv_until(soon()).unwrap(), Some(reply));
    assert_eq!(
        b.recv_until(MonotonicClock::now() + 20_000_000).unwrap(),
        None
    );
}

#[test]
fn wire_form_round_trips_and_rejects_corrupt_lengths() {
    let h = Header::new(3, 4, Role::CanIo);
    for f in [
        CanFrame::new_standard(0x7FF, &[]).unwrap(),
        CanFrame::new_extended(0x1FFF_FFFF, &[0xAA; 8]).unwrap(),
        CanFrame::new_remote(0x10, true, 4).unwrap(),
        CanFrame::new_fd(0x10, true, &[1; 64]).unwrap(),
        CanFrame::from_parts(0x40, false, false, true, false, &[0; 8]).unwrap(),
    ] {
        let w = to_wire(&f, h);
        assert_eq!(w.header, h);
        assert_eq!(from_wire(&w), Some(f));
    }
    let mut w = to_wire(&CanFrame::new_standard(1, &[1]).unwrap(), h);
    w.len = 9;
    assert_eq!(from_wire(&w), None);
    w.len = 1000;
    assert_eq!(from_wire(&w), None);
}

#[test]
fn socketcan_round_trip_on_vcan0() {
    if !std::path::Path::new("/sys/class/net/vcan0").exists() {
        println!(
            "SKIPPED socketcan_round_trip_on_vcan0: no vcan0 interface on this machine (needs the vcan kernel module: ip link add dev vcan0 type vcan && ip link set up vcan0)"
        );
        return;
    }
    use stance_canbus::socketcan_bus::SocketCanBus;
    let mut a = SocketCanBus::open("vcan0").unwrap();
    let mut b = SocketCanBus::open("vcan0").unwrap();
    let f = CanFrame::new_standard(0x123, &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap();
    a.send(&f).unwrap();
    let got = b.recv_until(MonotonicClock::now() + 200_000_000).unwrap();
    assert_eq!(got, Some(f));
}

/// The whole MIT cycle over the virtual bus, with a drive node on another thread (its own
/// iceoryx2 node) answering like an AK drive: start-up, readings and commands arrive.
#[test]
fn mit_cycle_runs_over_the_virtual_bus() {
    use stance_can::joint::JointMap;
    use stance_can::mit::{AkModel, MitCodec, MitRanges, MitReply, MitRequest};
    use stance_can_io::cycle::{CanCycle, CycleSettings};
    use stance_can_io::drive::MitDrive;
    use stance_can_io::drive::enter_motor_mode;
    use stance_can_io::safety::{JointLimits, SafeMode, SafetyAuthority, SafetyConfig};
    use stance_msgs::{Command, CommandMode, sensor_valid};
    use std::sync::Arc;
    use std::sync::atomic::{AtomicBool, Ordering};

    let run = RunId::generate("canvcycle");
    let codecs = [
        MitCodec::new(1, MitRanges::for_model(AkModel::Ak10_9)),
        MitCodec::new(2, MitRanges::for_model(AkModel::Ak80_9)),
    ];
    let stop = Arc::new(AtomicBool::new(false));
    let drive_node = {
        let (run, stop) = (run.clone(), stop.clone());
        std::thread::spawn(move || {
            let ipc = Ipc::open(&run, "drives-test").unwrap();
            let mut bus =
                VirtualBus::open(&ipc, "leg1", Role::SimPlant, 0, WaitStrategy::Spin).unwrap();
            let mut last_torque = [0.0f64; 2];
            let mut commands = 0u64;
            while !stop.load(Ordering::Relaxed) {
                let Some(f) = bus.recv_until(MonotonicClock::now() + 5_000_000).unwrap() else {
                    continue;
                };
                for (j, c) in codecs.iter().enumerate() {
                    let Ok(req) = c.decode_request(&f) else {
                        continue;
                    };
                    if let MitRequest::Command(cmd) = req {
                        last_torque[j] = cmd.torque;
                        commands += 1;
                    }
                    let r = MitReply {
                        motor_id: c.motor_id(),
                        position: 0.25 * (j as f64 + 1.0),
                        velocity: 0.0,
                        torque: last_torque[j],
                        temperature: Some(35),
                        fault: Some(stance_can::mit::MitFault::None),
                    };
                    bus.send(&c.encode_reply(&r, 0).unwrap().0).unwrap();
                }
            }
            (last_torque, commands)
        })
    };
    let ipc = Ipc::open(&run, "can-io-cycle-test").unwrap();
    let mut bus = VirtualBus::open(&ipc, "leg1", Role::CanIo, 0, WaitStrategy::Spin).unwrap();
    let drives = codecs.map(|codec| MitDrive {
        codec,
        map: JointMap::IDENTITY,
        max_temperature_c: 80.0,
    });
    // The drive node may still be joining the bus: retry start-up a few times.
    let mut up = Err(None);
    for _ in 0..50 {
        match enter_motor_mode(&mut bus, &drives, 0, 100_000_000) {
            Ok(r) => {
                up = Ok(r);
                break;
            }
            Err(e) => up = Err(Some(e)),
        }
    }
    let replies = up.unwrap();
    assert_eq!(replies[1].motor_id, 2);
    let mut c = CanCycle::new(
        bus,
        drives,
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
        None,
        SafetyAuthority::new(SafetyConfig {
            joints: [JointLimits {
                torque_limit: 10.0,
                position_min: -1.0,
                position_max: 1.0,
            }; 2],
            safe_mode: SafeMode::ZeroTorque,
            safe_torque_max: [1000.0; 2],
            hold_cycles: 2,
            rearm_cycles: 2,
        }),
    );
    for k in 0..10u64 {
        let t = MonotonicClock::now();
        let raw = *c.sense(k, t, t + 50_000_000);
        assert_eq!(
            raw.valid & (sensor_valid::JOINT_POSITION * 3),
            sensor_valid::JOINT_POSITION * 3,
            "cycle {k}"
        );
        assert!((raw.joints[1].position - 0.5).abs() < 1e-3);
        let cmd = Command {
            header: stance_msgs::Header::new(k, t, Role::Controller),
            torque: [2.0, -1.0],
            mode: CommandMode::Torque.to_raw(),
            ..Command::default()
        };
        c.act(k, Some(&cmd));
    }
    // Let the last commands arrive, then stop the drive node.
    c.sense(10, 0, MonotonicClock::now() + 50_000_000);
    stop.store(true, Ordering::Relaxed);
    let (torque, commands) = drive_node.join().unwrap();
    assert!(commands >= 20, "{commands}");
    assert!((torque[0] - 2.0).abs() < 130.0 / 4095.0);
    assert!((torque[1] + 1.0).abs() < 36.0 / 4095.0);
}
