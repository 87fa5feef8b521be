//! Per-frame encode and decode allocate nothing: a counting global allocator watches the
//! current thread while every per-cycle function runs (after set-up and one warm-up).

use stance_can::CanFrame;
use stance_can::canopen::nmt::{decode_heartbeat, heartbeat_frame, nmt_frame, sync_frame};
use stance_can::canopen::pdo::{CstRpdo, CstTpdo1, CstTpdo2};
use stance_can::canopen::sdo::{self, parse_request, parse_response};
use stance_can::canopen::{Emcy, NmtCommand, NmtState, NodeId};
use stance_can::cia402::drive::DriveModel;
use stance_can::cia402::{TorqueScale, decode_statusword, next_controlword};
use stance_can::dbc::{Binding, SensorCodec};
use stance_can::mit::{AkModel, MitCodec, MitCommand, MitRanges, SpecialCommand};

use stance_testkit::allocations_in;

#[test]
fn counter_sees_allocations() {
    // The instrument itself works: a Vec allocates.
    let n = allocations_in(|| {
        std::hint::black_box(vec![1u8; 16]);
    });
    assert!(n >= 1);
}

const DBC: &str = include_str!("../../../../config/can/sensors.dbc");

#[test]
fn per_frame_paths_do_not_allocate() {
    // Set-up (may allocate).
    let mit = MitCodec::new(1, MitRanges::for_model(AkModel::Ak80_9));
    let node = NodeId::new(5).unwrap();
    let scale = TorqueScale::new(2500).unwrap();
    let dbc = SensorCodec::from_dbc_text(
        DBC,
        &[
            Binding::by_name("LoadCell_Force", "Fx", 0u8),
            Binding::by_name("LoadCell_Force", "Fz", 1),
            Binding::by_name("ThighImu_Gyro", "GyroX", 2),
            Binding::by_name("Insole_Pressure", "Cell1", 3),
            Binding::by_name("Insole_Pressure", "Cell8", 4),
        ],
    )
    .unwrap();
    let lc = dbc.message_by_name("LoadCell_Force").unwrap();
    let mut drive = DriveModel::new();
    let reply = CanFrame::new_standard(0, &[1, 0x80, 0, 0x80, 0x08, 0, 30, 0]).unwrap();
    let sdo_resp = CanFrame::new_standard(0x585, &[0x4B, 0x41, 0x60, 0, 0x37, 0x02, 0, 0]).unwrap();
    let tpdo1 = CanFrame::new_standard(0x185, &[0x37, 0x02, 1, 2, 3, 4]).unwrap();
    let tpdo2 = CanFrame::new_standard(0x285, &[1, 2, 3, 4, 5, 6]).unwrap();
    let emcy = CanFrame::new_standard(0x085, &[0x10, 0x23, 1, 0, 0, 0, 0, 0]).unwrap();
    let gyro = CanFrame::new_standard(0x120, &[0x04, 0xD2, 0xFE, 0x0C, 0, 1]).unwrap();
    let insole = CanFrame::new_fd(0x130, false, &[0x23; 12]).unwrap();

    let cycle = |drive: &mut DriveModel, k: u32| {
        let t = f64::from(k % 37) - 18.0;
        let (f, _) = mit.encode_command(&MitCommand::torque(t)).unwrap();
        std::hint::black_box(mit.decode_request(&f).unwrap());
        std::hint::black_box(mit.decode_reply(&reply).unwrap());
        std::hint::black_box(mit.special(SpecialCommand::EnterMotorMode));
        std::hint::black_box(nmt_frame(NmtCommand::Start, Some(node)));
        std::hint::black_box(sync_frame());
        std::hint::black_box(
            decode_heartbeat(&heartbeat_frame(node, NmtState::Operational)).unwrap(),
        );
        std::hint::black_box(Emcy::decode(&emcy).unwrap());
        let req = sdo::download_u16(node, 0x6040, 0, 0x0F);
        std::hint::black_box(parse_request(&req, node).unwrap());
        std::hint::black_box(parse_response(&sdo_resp, node, 0x6041, 0).unwrap());
        let st1 = CstTpdo1::decode(&tpdo1, node).unwrap();
        std::hint::black_box(CstTpdo2::decode(&tpdo2, node).unwrap());
        let state = decode_statusword(drive.statusword()).unwrap();
        let cw = next_controlword(state, 0);
        drive.on_controlword(cw);
        drive.tick();
        std::hint::black_box(decode_statusword(st1.statusword).unwrap());
        let (pm, _) = scale.to_per_mille(t).unwrap();
        std::hint::black_box(scale.to_nm(pm));
        let rx = CstRpdo {
            controlword: cw,
            target_torque: pm,
        }
        .encode(node);
        std::hint::black_box(CstRpdo::decode(&rx, node).unwrap());
        let d = dbc.decode(&gyro).unwrap();
        std::hint::black_box(d.get(2));
        std::hint::black_box(dbc.decode(&insole).unwrap());
        let e = dbc.encode(lc, &[(0, t), (1, 700.0)]).unwrap();
        std::hint::black_box(dbc.decode(&e.frame).unwrap());
    };

    cycle(&mut drive, 0); // warm-up
    let n = allocations_in(|| {
        for k in 0..1000 {
            cycle(&mut drive, k);
        }
    });
    assert_eq!(n, 0, "per-frame codecs allocated {n} times in 1000 cycles");
}
