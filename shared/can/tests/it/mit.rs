//! MIT mode against the byte table and scaling formula of `shared/PROTOCOLS.md`.

use proptest::prelude::*;
use stance_can::CanFrame;
use stance_can::mit::{
    AkModel, MitCodec, MitCommand, MitFault, MitRanges, MitReply, MitRequest, SpecialCommand,
};

fn ak80_9() -> MitCodec {
    MitCodec::new(1, MitRanges::for_model_name("AK80-9").unwrap())
}

#[test]
fn zero_command_ak80_9_hand_bytes() {
    // u = (x − min)·(2^bits − 1)/(max − min), truncated:
    // p = 0 in ±12.5, 16 bit: 12.5·65535/25 = 32767.5 → 32767 = 0x7FFF
    // v = 0 in ±50, 12 bit:   50·4095/100  = 2047.5 → 2047 = 0x7FF
    // kp = 0 in 0–500 → 0x000; kd = 0 in 0–5 → 0x000
    // t = 0 in ±18, 12 bit:   18·4095/36   = 2047.5 → 2047 = 0x7FF
    // bytes: p[15:8]=7F, p[7:0]=FF, v[11:4]=7F, v[3:0]<<4|kp[11:8]=F0, kp[7:0]=00,
    //        kd[11:4]=00, kd[3:0]<<4|t[11:8]=07, t[7:0]=FF
    let (f, c) = ak80_9().encode_command(&MitCommand::default()).unwrap();
    assert_eq!(f.id(), 1);
    assert!(!f.is_extended());
    assert_eq!(f.data(), &[0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x07, 0xFF]);
    assert!(!c.any());
}

#[test]
fn extremes_ak80_9_hand_bytes() {
    // p = −12.5 → 0x0000; v = +50 → 0xFFF; kp = 500 → 0xFFF;
    // kd = 2.5: 2.5·4095/5 = 2047.5 → 0x7FF; t = −18 → 0x000
    // bytes: 00 00 | FF | F·F = FF | FF | 7F | F<<4|0 = F0 | 00
    let cmd = MitCommand {
        position: -12.5,
        velocity: 50.0,
        kp: 500.0,
        kd: 2.5,
        torque: -18.0,
    };
    let (f, c) = ak80_9().encode_command(&cmd).unwrap();
    assert_eq!(f.data(), &[0x00, 0x00, 0xFF, 0xFF, 0xFF, 0x7F, 0xF0, 0x00]);
    assert!(!c.any());
}

#[test]
fn torque_command_ak80_6_hand_bytes() {
    // AK80-6: v ±76, τ ±12. t = 1 N·m: (1 + 12)·4095/24 = 2218.125 → 2218 = 0x8AA
    // v = 0: 76·4095/152 = 2047.5 → 0x7FF. bytes: 7F FF 7F F0 00 00 08 AA
    let codec = MitCodec::new(0x21, MitRanges::for_model(AkModel::Ak80_6));
    let (f, _) = codec.encode_command(&MitCommand::torque(1.0)).unwrap();
    assert_eq!(f.id(), 0x21);
    assert_eq!(f.data(), &[0x7F, 0xFF, 0x7F, 0xF0, 0x00, 0x00, 0x08, 0xAA]);
}

#[test]
fn special_frames() {
    let c = ak80_9();
    let ff = [0xFF; 7];
    for (s, last) in [
        (SpecialCommand::EnterMotorMode, 0xFC),
        (SpecialCommand::ExitMotorMode, 0xFD),
        (SpecialCommand::SetZero, 0xFE),
    ] {
        let f = c.special(s);
        assert_eq!(f.id(), 1);
        assert_eq!(&f.data()[..7], &ff);
        assert_eq!(f.data()[7], last);
        assert_eq!(c.decode_request(&f), Ok(MitRequest::Special(s)));
    }
}

#[test]
fn saturated_command_never_reads_as_special() {
    // t = 17.98 on ±18: (35.98)·4095/36 = 4092.7 → 0xFFC; with p, v, kp, kd at their maxima
    // the bytes would be FF FF FF FF FF FF FF FC = "enter motor mode".
    let cmd = MitCommand {
        position: 12.5,
        velocity: 50.0,
        kp: 500.0,
        kd: 5.0,
        torque: 17.98,
    };
    let (f, c) = ak80_9().encode_command(&cmd).unwrap();
    assert!(c.avoided_special);
    assert_eq!(f.data(), &[0xFF, 0xFE, 0xFF, 0xFF, 0xFF, 0xFF, 0xFF, 0xFC]);
    assert!(matches!(
        ak80_9().decode_request(&f),
        Ok(MitRequest::Command(_))
    ));
}

#[test]
fn clamping_is_reported() {
    let cmd = MitCommand {
        position: 20.0,
        velocity: -60.0,
        kp: 600.0,
        kd: -1.0,
        torque: 0.0,
    };
    let (f, c) = ak80_9().encode_command(&cmd).unwrap();
    assert!(c.position && c.velocity && c.kp && c.kd && !c.torque);
    // p → 0xFFFF, v → 0x000, kp → 0xFFF, kd → 0x000
    assert_eq!(&f.data()[..6], &[0xFF, 0xFF, 0x00, 0x0F, 0xFF, 0x00]);
}

#[test]
fn non_finite_is_an_error() {
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        let cmd = MitCommand::torque(bad);
        assert_eq!(
            ak80_9().encode_command(&cmd),
            Err(stance_can::CodecError::NotFinite)
        );
    }
}

#[test]
fn reply_hand_decode_ak80_9() {
    // [id 01][p 80 00][v 80][v 0 | i 8][i 00][temp 28][err 00]
    // p = 0x8000 = 32768 → 32768·25/65535 − 12.5 = 12.5/65535 rad
    // v = 0x800 = 2048 → 2048·100/4095 − 50 = 50/4095 rad/s
    // i = 0x800 = 2048 → 2048·36/4095 − 18 = 18/4095 N·m
    let f = CanFrame::new_standard(0, &[0x01, 0x80, 0x00, 0x80, 0x08, 0x00, 0x28, 0x00]).unwrap();
    let r = ak80_9().decode_reply(&f).unwrap();
    assert_eq!(r.motor_id, 1);
    assert!((r.position - 12.5 / 65535.0).abs() < 1e-12);
    assert!((r.velocity - 50.0 / 4095.0).abs() < 1e-12);
    assert!((r.torque - 18.0 / 4095.0).abs() < 1e-12);
    assert_eq!(r.temperature, Some(40));
    assert_eq!(r.fault, Some(MitFault::None));
}

#[test]
fn reply_fault_codes_and_short_reply() {
    let meanings = [
        (0, "no fault"),
        (1, "motor over-temperature"),
        (2, "over-current"),
        (3, "over-voltage"),
        (4, "under-voltage"),
        (5, "encoder fault"),
        (6, "phase-current unbalance (hardware may be damaged)"),
    ];
    for (code, text) in meanings {
        let f = CanFrame::new_standard(0, &[1, 0, 0, 0, 0, 0, 25, code]).unwrap();
        let fault = ak80_9().decode_reply(&f).unwrap().fault.unwrap();
        assert_eq!(fault.code(), code);
        assert_eq!(fault.meaning(), text);
        assert_eq!(fault.is_fault(), code != 0);
    }
    let f = CanFrame::new_standard(0, &[1, 0, 0, 0, 0, 0, 25, 9]).unwrap();
    assert_eq!(
        ak80_9().decode_reply(&f).unwrap().fault,
        Some(MitFault::Unknown(9))
    );
    // 6-byte reply of older firmware: no temperature, no fault code.
    let f = CanFrame::new_standard(0, &[1, 0x7F, 0xFF, 0x7F, 0xF7, 0xFF]).unwrap();
    let r = ak80_9().decode_reply(&f).unwrap();
    assert_eq!((r.temperature, r.fault), (None, None));
    // Wrong motor id, wrong lengths.
    let f = CanFrame::new_standard(0, &[2, 0, 0, 0, 0, 0, 0, 0]).unwrap();
    assert!(matches!(
        ak80_9().decode_reply(&f),
        Err(stance_can::CodecError::WrongId { .. })
    ));
    for n in [0usize, 5, 7] {
        let f = CanFrame::new_standard(0, &vec![1; n]).unwrap();
        assert!(matches!(
            ak80_9().decode_reply(&f),
            Err(stance_can::CodecError::WrongLength { .. })
        ));
    }
}

fn any_model() -> impl Strategy<Value = AkModel> {
    (0..AkModel::ALL.len()).prop_map(|i| AkModel::ALL[i])
}

/// A value inside `[min, max]`, by fraction.
fn within(min: f64, max: f64, frac: f64) -> f64 {
    min + (max - min) * frac
}

proptest! {
    #[test]
    fn command_round_trip_within_one_count(
        model in any_model(),
        fr in prop::array::uniform5(0.0f64..=1.0),
    ) {
        let r = MitRanges::for_model(model);
        let codec = MitCodec::new(3, r);
        let cmd = MitCommand {
            position: within(r.position.min(), r.position.max(), fr[0]),
            velocity: within(r.velocity.min(), r.velocity.max(), fr[1]),
            kp: within(r.kp.min(), r.kp.max(), fr[2]),
            kd: within(r.kd.min(), r.kd.max(), fr[3]),
            torque: within(r.torque.min(), r.torque.max(), fr[4]),
        };
        let (f, c) = codec.encode_command(&cmd).unwrap();
        prop_assume!(!c.avoided_special);
        prop_assert!(!c.any());
        let MitRequest::Command(d) = codec.decode_request(&f).unwrap() else {
            return Err(TestCaseError::fail("decoded as special"));
        };
        let checks = [
            (cmd.position, d.position, r.position.resolution(16)),
            (cmd.velocity, d.velocity, r.velocity.resolution(12)),
            (cmd.kp, d.kp, r.kp.resolution(12)),
            (cmd.kd, d.kd, r.kd.resolution(12)),
            (cmd.torque, d.torque, r.torque.resolution(12)),
        ];
        for (x, y, one) in checks {
            prop_assert!((x - y).abs() <= one * (1.0 + 1e-9), "x {} decoded {} count {}", x, y, one);
        }
    }

    #[test]
    fn reply_round_trip_within_one_count(
        model in any_model(),
        fr in prop::array::uniform3(0.0f64..=1.0),
        temp in any::<u8>(),
        code in 0u8..=6,
    ) {
        let r = MitRanges::for_model(model);
        let codec = MitCodec::new(9, r);
        let reply = MitReply {
            motor_id: 9,
            position: within(r.position.min(), r.position.max(), fr[0]),
            velocity: within(r.velocity.min(), r.velocity.max(), fr[1]),
            torque: within(r.torque.min(), r.torque.max(), fr[2]),
            temperature: Some(temp),
            fault: Some(MitFault::from_code(code)),
        };
        let (f, c) = codec.encode_reply(&reply, 0).unwrap();
        prop_assert!(!c.any());
        let d = codec.decode_reply(&f).unwrap();
        prop_assert!((d.position - reply.position).abs() <= r.position.resolution(16) * (1.0 + 1e-9));
        prop_assert!((d.velocity - reply.velocity).abs() <= r.velocity.resolution(12) * (1.0 + 1e-9));
        prop_assert!((d.torque - reply.torque).abs() <= r.torque.resolution(12) * (1.0 + 1e-9));
        prop_assert_eq!(d.temperature, Some(temp));
        prop_assert_eq!(d.fault.map(|f| f.code()), Some(code));
    }

    #[test]
    fn out_of_range_clamps_to_ends(model in any_model(), excess in 1e-6f64..1e6, high in any::<bool>()) {
        let r = MitRanges::for_model(model);
        let codec = MitCodec::new(1, r);
        let pick = |rg: stance_can::mit::Range| if high { rg.max() + excess } else { rg.min() - excess };
        let end = |rg: stance_can::mit::Range| if high { rg.max() } else { rg.min() };
        let cmd = MitCommand {
            position: pick(r.position),
            velocity: pick(r.velocity),
            kp: pick(r.kp),
            kd: pick(r.kd),
            torque: 0.0,
        };
        let (f, c) = codec.encode_command(&cmd).unwrap();
        prop_assert!(c.position && c.velocity && c.kp && c.kd && !c.torque);
        let MitRequest::Command(d) = codec.decode_request(&f).unwrap() else {
            return Err(TestCaseError::fail("decoded as special"));
        };
        prop_assert!((d.position - end(r.position)).abs() < 1e-9);
        prop_assert!((d.velocity - end(r.velocity)).abs() < 1e-9);
        prop_assert!((d.kp - end(r.kp)).abs() < 1e-9);
        prop_assert!((d.kd - end(r.kd)).abs() < 1e-9);
    }
}
