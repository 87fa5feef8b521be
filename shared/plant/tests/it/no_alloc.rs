//! The per-cycle plant step (sense + step) allocates nothing after warm-up.

use stance_plant::Plant;
use stance_plant::config::{FaultConfig, FaultKind, SensorGroup, SimConfig};

#[test]
fn a_cycle_allocates_nothing_after_warm_up() {
    let mut cfg = SimConfig::default();
    cfg.sensors.groups[SensorGroup::Insole.index()].delay_cycles = 3;
    cfg.sensors.groups[SensorGroup::Gyro.index()].noise = 0.01;
    cfg.faults = vec![
        FaultConfig {
            kind: FaultKind::Dropout(SensorGroup::Accel),
            start_s: 0.05,
            duration_s: 0.1,
        },
        FaultConfig {
            kind: FaultKind::LoadCellOffset { fraction: -0.1 },
            start_s: 0.1,
            duration_s: 0.1,
        },
    ];
    let mut p = Plant::from_texts(
        include_str!("../../../../config/model/prosthesis.urdf"),
        include_str!("../../../../config/gait/winter_gait_angles.csv"),
        &cfg,
        1_000_000,
    )
    .unwrap();
    for _ in 0..10 {
        p.sense().unwrap();
        p.step([1.0, -1.0]).unwrap();
    }
    let n = stance_testkit::allocations_in(|| {
        for _ in 0..300 {
            std::hint::black_box(p.sense().unwrap());
            std::hint::black_box(p.step([1.0, -1.0]).unwrap());
        }
    });
    assert_eq!(n, 0, "allocations in 300 cycles");
}

/// The emulated devices' per-cycle path (frames in, step decision, torques, replies, sensor
/// frames) allocates nothing after construction.
#[test]
fn the_emulated_devices_allocate_nothing_per_cycle() {
    use stance_can::CanFrame;
    use stance_can::config::{
        CanBackend, CanConfig, CanJoint, CanSafeMode, CanSensors, CanSignal, DriveProtocol,
    };
    use stance_can::mit::{AkModel, MitCodec, MitCommand, MitRanges, SpecialCommand};
    use stance_msgs::{SensorsRaw, sensor_valid};
    use stance_plant::config::EmulationConfig;
    use stance_plant::emulation::Emulator;

    let joint = |id: u8, model: &str| CanJoint {
        protocol: DriveProtocol::Mit,
        node_id: id,
        model: Some(model.into()),
        gear_ratio: 2.0,
        direction: -1.0,
        zero_offset: 0.1,
        torque_limit: 50.0,
        range: (-1.0, 2.0),
        max_temperature_c: 80.0,
        counts_per_rev: None,
    };
    let signals = [
        ("LoadCell_Force", "Fz", "load_cell.fz"),
        ("ThighImu_Gyro", "GyroY", "imu.gy"),
        ("Insole_Total", "TotalForce", "insole.total"),
    ]
    .map(|(m, s, f)| CanSignal {
        message: m.into(),
        signal: s.into(),
        field: f.into(),
        scale: 1.0,
        range: stance_can::config::default_sensor_range(f),
    });
    let can = CanConfig {
        backend: CanBackend::Virtual,
        bus: "leg0".into(),
        reply_id: 0,
        startup_timeout_ms: 100,
        reply_window_ns: 100_000,
        lost_after_cycles: 3,
        safe_mode: CanSafeMode::ZeroTorque,
        safe_torque_max: [10.0; 2],
        checks: stance_can::config::ReplyChecks::default(),
        watchdog: Default::default(),
        joints: [joint(1, "AK10-9"), joint(2, "AK80-64")],
        sensors: Some(CanSensors {
            dbc_path: "x".into(),
            signals: signals.to_vec(),
        }),
        log: None,
    };
    let mut e = Emulator::new(
        &can,
        &EmulationConfig::default(),
        Some(include_str!("../../../../config/can/sensors.dbc")),
        1,
    )
    .unwrap();
    let codecs = [
        MitCodec::new(1, MitRanges::for_model(AkModel::Ak10_9)),
        MitCodec::new(2, MitRanges::for_model(AkModel::Ak80_64)),
    ];
    let mut raw = SensorsRaw {
        valid: sensor_valid::LOAD_CELL | sensor_valid::IMU_GYRO | sensor_valid::INSOLE,
        ..SensorsRaw::default()
    };
    raw.load_cell[2] = -500.0;
    for c in &codecs {
        e.on_frame(&c.special(SpecialCommand::EnterMotorMode), 0);
    }
    let cmd: Vec<CanFrame> = codecs
        .iter()
        .map(|c| c.encode_command(&MitCommand::torque(3.0)).unwrap().0)
        .collect();
    let mut t = 1_000_000u64;
    let cycle = |e: &mut Emulator, t: u64| {
        for f in &cmd {
            e.on_frame(f, t);
        }
        assert!(e.step_due(t));
        std::hint::black_box(e.take_step(t));
        e.set_reading(&raw);
        e.set_silent([false, false]);
        let mut n = 0;
        e.sensor_frames(&raw, |f| {
            std::hint::black_box(f);
            n += 1;
        });
        while let Some(f) = e.due_reply(t + 400_000) {
            std::hint::black_box(f);
        }
        std::hint::black_box((n, e.next_due()));
    };
    for _ in 0..10 {
        cycle(&mut e, t);
        t += 1_000_000;
    }
    let n = stance_testkit::allocations_in(|| {
        for _ in 0..300 {
            cycle(&mut e, t);
            t += 1_000_000;
        }
    });
    assert_eq!(n, 0, "allocations in 300 emulated cycles");
}

#[test]
fn the_cia402_emulation_allocates_nothing_per_frame() {
    use stance_can::CanFrame;
    use stance_can::canopen::{
        CST_RPDO_MAP, CstRpdo, NmtCommand, NodeId, PDO1, PDO2, PdoKind, cst_tpdo_maps, nmt_frame,
        remap_sequence, sdo, sync_frame,
    };
    use stance_can::config::{CanBackend, CanConfig, CanJoint, CanSafeMode, DriveProtocol};
    use stance_can::mit::{AkModel, MitCodec, MitCommand, MitRanges, SpecialCommand};
    use stance_msgs::SensorsRaw;
    use stance_plant::config::EmulationConfig;
    use stance_plant::emulation::Emulator;

    // Knee MIT, ankle CiA 402 (node 2).
    let knee = CanJoint {
        protocol: DriveProtocol::Mit,
        node_id: 1,
        model: Some("AK10-9".into()),
        gear_ratio: 2.0,
        direction: -1.0,
        zero_offset: 0.1,
        torque_limit: 50.0,
        range: (-1.0, 2.0),
        max_temperature_c: 80.0,
        counts_per_rev: None,
    };
    let ankle = CanJoint {
        protocol: DriveProtocol::Cia402,
        model: None,
        node_id: 2,
        counts_per_rev: Some(4096),
        ..knee.clone()
    };
    let can = CanConfig {
        backend: CanBackend::Virtual,
        bus: "leg0".into(),
        reply_id: 0,
        startup_timeout_ms: 100,
        reply_window_ns: 100_000,
        lost_after_cycles: 3,
        safe_mode: CanSafeMode::ZeroTorque,
        safe_torque_max: [10.0; 2],
        checks: stance_can::config::ReplyChecks::default(),
        watchdog: Default::default(),
        joints: [knee, ankle],
        sensors: None,
        log: None,
    };
    let mut e = Emulator::new(&can, &EmulationConfig::default(), None, 1).unwrap();
    let node = NodeId::new(2).unwrap();
    let mit = MitCodec::new(1, MitRanges::for_model(AkModel::Ak10_9));
    // Set-up (may allocate): motor mode, the CST map, mode 10, NMT start, enable.
    let mut setup = vec![mit.special(SpecialCommand::EnterMotorMode)];
    setup.extend(
        remap_sequence(node, PdoKind::Rpdo, PDO1, &CST_RPDO_MAP, Some(1))
            .unwrap()
            .iter()
            .map(|s| s.frame),
    );
    for (num, m) in [PDO1, PDO2].into_iter().zip(cst_tpdo_maps()) {
        setup.extend(
            remap_sequence(node, PdoKind::Tpdo, num, &m, Some(1))
                .unwrap()
                .iter()
                .map(|s| s.frame),
        );
    }
    setup.push(sdo::download_i8(node, 0x6060, 0, 10));
    setup.push(nmt_frame(NmtCommand::Start, Some(node)));
    for cw in [0x06, 0x0F] {
        setup.push(
            CstRpdo {
                controlword: cw,
                target_torque: 0,
            }
            .encode(node),
        );
    }
    let mut t = 1_000_000u64;
    for f in &setup {
        e.on_frame(f, t);
        while e.due_reply(t + 400_000).is_some() {}
        t += 10_000;
    }
    let mut raw = SensorsRaw::default();
    raw.joints[1].position = 0.2;
    raw.joints[1].velocity = -0.5;
    e.set_reading(&raw);
    let cmd = mit.encode_command(&MitCommand::torque(3.0)).unwrap().0;
    let rpdo = CstRpdo {
        controlword: 0x0F,
        target_torque: 100,
    }
    .encode(node);
    let upload: CanFrame = sdo::upload_request(node, 0x6041, 0);
    let cycle = |e: &mut Emulator, t: u64, i: u64| {
        e.on_frame(&cmd, t);
        e.on_frame(&rpdo, t);
        assert!(e.step_due(t));
        std::hint::black_box(e.take_step(t));
        e.on_frame(&sync_frame(), t);
        if i % 50 == 7 {
            e.on_frame(&upload, t);
        }
        e.set_reading(&raw);
        let mut n = 0;
        while let Some(f) = e.due_reply(t + 400_000) {
            std::hint::black_box(f);
            n += 1;
        }
        // MIT reply, TPDO1, TPDO2 (and the SDO answer now and then).
        assert!(n >= 3, "{n} frames");
        std::hint::black_box(e.next_due());
    };
    for i in 0..10 {
        cycle(&mut e, t, i);
        t += 1_000_000;
    }
    let n = stance_testkit::allocations_in(|| {
        for i in 0..300 {
            cycle(&mut e, t, i);
            t += 1_000_000;
        }
    });
    assert_eq!(
        n, 0,
        "allocations in 300 emulated cycles with a CiA 402 drive"
    );
    let a = e.drives()[1].as_cia402().unwrap();
    assert_eq!(a.statusword() & 0x6F, 0x27, "operation enabled throughout");
}
