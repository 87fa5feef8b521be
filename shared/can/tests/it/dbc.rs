//! DBC-described sensor frames: the shipped `config/can/sensors.dbc` decoded against bytes
//! computed by hand, and random layouts checked against an independent bit-by-bit
//! extractor written from the DBC definition of both byte orders.

use proptest::prelude::*;
use stance_can::dbc::{Binding, DbcSetupError, MAX_SIGNALS_PER_MESSAGE, MessageRef, SensorCodec};
use stance_can::{CanFrame, CodecError};

const SENSORS: &str = include_str!("../../../../config/can/sensors.dbc");

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum F {
    Fx,
    Fy,
    Fz,
    Mx,
    My,
    Mz,
    Gyro(u8),
    Acc(u8),
    Quat(u8),
    Cell(u8),
    Total,
    CopX,
    Counter,
}

fn sensors() -> SensorCodec<F> {
    let mut b = vec![
        Binding::by_name("LoadCell_Force", "Fx", F::Fx),
        Binding::by_name("LoadCell_Force", "Fy", F::Fy),
        Binding::by_name("LoadCell_Force", "Fz", F::Fz),
        Binding::by_id(0x111, "Mx", F::Mx),
        Binding::by_id(0x111, "My", F::My),
        Binding::by_id(0x111, "Mz", F::Mz),
        Binding::by_name("Insole_Total", "TotalForce", F::Total),
        Binding::by_name("Insole_Total", "CopX", F::CopX),
        Binding::by_name("Insole_Total", "Counter", F::Counter),
    ];
    for (i, a) in ["X", "Y", "Z"].iter().enumerate() {
        b.push(Binding::by_name(
            "ThighImu_Gyro",
            &format!("Gyro{a}"),
            F::Gyro(i as u8),
        ));
        b.push(Binding::by_name(
            "ThighImu_Accel",
            &format!("Acc{a}"),
            F::Acc(i as u8),
        ));
    }
    for (i, a) in ["W", "X", "Y", "Z"].iter().enumerate() {
        b.push(Binding::by_name(
            "ThighImu_Quat",
            &format!("Quat{a}"),
            F::Quat(i as u8),
        ));
    }
    for i in 1..=8u8 {
        b.push(Binding::by_name(
            "Insole_Pressure",
            &format!("Cell{i}"),
            F::Cell(i),
        ));
    }
    SensorCodec::from_dbc_text(SENSORS, &b).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

#[test]
fn load_cell_intel_hand_bytes() {
    // Fx = −12.3 N → −123 = 0xFF85 → [85 FF]; Fy = 0; Fz = 750 N → 7500 = 0x1D4C → [4C 1D];
    // Counter = 7 at byte 6, Status = 0 at byte 7 (not bound).
    let f =
        CanFrame::new_standard(0x110, &[0x85, 0xFF, 0x00, 0x00, 0x4C, 0x1D, 0x07, 0x00]).unwrap();
    let c = sensors();
    let d = c.decode(&f).unwrap();
    assert_eq!(d.len(), 3);
    assert!(close(d.get(F::Fx).unwrap().value, -12.3));
    assert!(close(d.get(F::Fy).unwrap().value, 0.0));
    assert!(close(d.get(F::Fz).unwrap().value, 750.0));
    assert!(d.values().all(|v| v.valid));
    // The encoder gives the same bytes back (Counter and Status are unbound → 0).
    let h = c.message_by_name("LoadCell_Force").unwrap();
    let e = c
        .encode(h, &[(F::Fx, -12.3), (F::Fy, 0.0), (F::Fz, 750.0)])
        .unwrap();
    assert_eq!(
        e.frame.data(),
        &[0x85, 0xFF, 0x00, 0x00, 0x4C, 0x1D, 0x00, 0x00]
    );
    assert_eq!(e.clamped, 0);
}

#[test]
fn imu_motorola_hand_bytes() {
    // Big endian int16 at start bits 7, 23, 39 = bytes 0–1, 2–3, 4–5, MSB first.
    // GyroX = 1.234 rad/s → 1234 = 0x04D2; GyroY = −0.5 → −500 = 0xFE0C; GyroZ = 0.001 → 0x0001.
    let f = CanFrame::new_standard(0x120, &[0x04, 0xD2, 0xFE, 0x0C, 0x00, 0x01]).unwrap();
    let d = sensors().decode(&f).unwrap();
    assert!(close(d.get(F::Gyro(0)).unwrap().value, 1.234));
    assert!(close(d.get(F::Gyro(1)).unwrap().value, -0.5));
    assert!(close(d.get(F::Gyro(2)).unwrap().value, 0.001));
    // Quaternion: 16384 counts = 1 → identity w = 1 = 0x4000.
    let f = CanFrame::new_standard(0x122, &[0x40, 0x00, 0, 0, 0, 0, 0xC0, 0x00]).unwrap();
    let d = sensors().decode(&f).unwrap();
    assert!(close(d.get(F::Quat(0)).unwrap().value, 1.0));
    assert!(close(d.get(F::Quat(3)).unwrap().value, -1.0)); // 0xC000 = −16384
}

#[test]
fn insole_packed_uint12_fd_frame() {
    // Cell1 = 0x123 at bits 0–11, Cell2 = 0x456 at bits 12–23 (Intel):
    // byte0 = 0x23, byte1 = 0x1 | 0x6 << 4 = 0x61, byte2 = 0x45. Cell8 = 0xFFF at bits 84–95:
    // byte10 high nibble = 0xF, byte11 = 0xFF.
    let mut data = [0u8; 12];
    data[..3].copy_from_slice(&[0x23, 0x61, 0x45]);
    data[10] = 0xF0;
    data[11] = 0xFF;
    let f = CanFrame::new_fd(0x130, false, &data).unwrap();
    let c = sensors();
    let d = c.decode(&f).unwrap();
    assert!(close(d.get(F::Cell(1)).unwrap().value, 291.0 * 500.0));
    assert!(close(d.get(F::Cell(2)).unwrap().value, 1110.0 * 500.0));
    assert!(close(d.get(F::Cell(3)).unwrap().value, 0.0));
    assert!(close(d.get(F::Cell(8)).unwrap().value, 4095.0 * 500.0));
    // Encoding makes a 12-byte FD frame with the same bytes.
    let h = c.message_by_name("Insole_Pressure").unwrap();
    let mut vals: Vec<(F, f64)> = (1..=8).map(|i| (F::Cell(i), 0.0)).collect();
    vals[0].1 = 145_500.0;
    vals[1].1 = 555_000.0;
    vals[7].1 = 2_047_500.0;
    let e = c.encode(h, &vals).unwrap();
    assert!(e.frame.is_fd());
    assert_eq!(e.frame.data(), &data);
}

#[test]
fn insole_total_signed_12_bit_and_nibble() {
    // TotalForce = 600 N → 6000 = 0x1770 → [70 17]; CopX = −12.3 mm → −123 →
    // 12-bit 0xF85 at bits 16–27; Counter = 0xA at bits 28–31:
    // byte2 = 0x85, byte3 = 0xF | 0xA << 4 = 0xAF.
    let f = CanFrame::new_standard(0x131, &[0x70, 0x17, 0x85, 0xAF]).unwrap();
    let d = sensors().decode(&f).unwrap();
    assert!(close(d.get(F::Total).unwrap().value, 600.0));
    assert!(close(d.get(F::CopX).unwrap().value, -0.0123));
    assert!(close(d.get(F::Counter).unwrap().value, 10.0));
}

#[test]
fn short_frame_marks_missing_signals_invalid() {
    // Only 3 of 8 bytes: Fx (bytes 0–1) is valid, Fy (2–3) and Fz (4–5) are not.
    let f = CanFrame::new_standard(0x110, &[0x85, 0xFF, 0x00]).unwrap();
    let d = sensors().decode(&f).unwrap();
    assert!(d.get(F::Fx).unwrap().valid);
    assert!(!d.get(F::Fy).unwrap().valid);
    assert!(!d.get(F::Fz).unwrap().valid);
    assert_eq!(d.get(F::Fz).unwrap().value, 0.0);
}

#[test]
fn frame_errors() {
    let c = sensors();
    let unknown = CanFrame::new_standard(0x7FF, &[0; 8]).unwrap();
    assert_eq!(
        c.decode(&unknown).err(),
        Some(CodecError::UnknownMessage(0x7FF))
    );
    // Same id but extended format is another message.
    let ext = CanFrame::new_extended(0x110, &[0; 8]).unwrap();
    assert!(c.decode(&ext).is_err());
    let rtr = CanFrame::new_remote(0x110, false, 8).unwrap();
    assert_eq!(c.decode(&rtr).err(), Some(CodecError::NotDataFrame));
    let h = c.message_by_name("LoadCell_Force").unwrap();
    assert_eq!(
        c.encode(h, &[(F::Fx, 1.0)]).err(),
        Some(CodecError::MissingValue)
    );
    assert_eq!(
        c.encode(h, &[(F::Fx, f64::NAN), (F::Fy, 0.0), (F::Fz, 0.0)])
            .err(),
        Some(CodecError::NotFinite)
    );
}

#[test]
fn encoder_clamps_to_dbc_range() {
    let c = sensors();
    let h = c.message_by_name("LoadCell_Force").unwrap();
    let e = c
        .encode(h, &[(F::Fx, 1e6), (F::Fy, -1e6), (F::Fz, 0.0)])
        .unwrap();
    assert_eq!(e.clamped, 2);
    let d = c.decode(&e.frame).unwrap();
    assert!(close(d.get(F::Fx).unwrap().value, 3276.7));
    assert!(close(d.get(F::Fy).unwrap().value, -3276.8));
    assert!(d.values().all(|v| v.valid), "range ends are valid values");
}

#[test]
fn setup_errors_name_what_is_missing() {
    let e =
        SensorCodec::from_dbc_text(SENSORS, &[Binding::by_name("LoadCell_Torque", "Mx", F::Mx)])
            .unwrap_err();
    let s = e.to_string();
    assert!(matches!(e, DbcSetupError::NoMessage { .. }));
    assert!(
        s.contains("LoadCell_Torque") && s.contains("LoadCell_Moment"),
        "{s}"
    );
    let e =
        SensorCodec::from_dbc_text(SENSORS, &[Binding::by_name("LoadCell_Moment", "Fx", F::Fx)])
            .unwrap_err();
    let s = e.to_string();
    assert!(matches!(e, DbcSetupError::NoSignal { .. }));
    assert!(
        s.contains("LoadCell_Moment") && s.contains("`Fx`") && s.contains("Mx"),
        "{s}"
    );
    let e = SensorCodec::from_dbc_text(
        SENSORS,
        &[Binding {
            message: MessageRef::Id {
                id: 0x999,
                extended: false,
            },
            signal: "X".into(),
            field: F::Fx,
        }],
    )
    .unwrap_err();
    assert!(e.to_string().contains("0x999"));
    let dup = [
        Binding::by_name("LoadCell_Force", "Fx", F::Fx),
        Binding::by_name("LoadCell_Force", "Fy", F::Fx),
    ];
    assert!(matches!(
        SensorCodec::from_dbc_text(SENSORS, &dup),
        Err(DbcSetupError::Duplicate { .. })
    ));
    let e = SensorCodec::<F>::from_dbc_text("this is not a dbc", &[]).unwrap_err();
    assert!(matches!(e, DbcSetupError::Parse(_)));
}

/// One signal of a one-message test DBC.
#[derive(Clone, Copy)]
struct Sig {
    id: u32,
    size: usize,
    start: u32,
    bits: u32,
    motorola: bool,
    signed: bool,
    factor: f64,
    offset: f64,
    range: (f64, f64),
}

/// A minimal DBC with one message `M` holding one signal `S`.
fn one_signal_dbc(s: Sig) -> String {
    format!(
        "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: N\n\nBO_ {} M: {} N\n SG_ S : {}|{}@{}{} ({},{}) [{}|{}] \"\" N\n",
        s.id,
        s.size,
        s.start,
        s.bits,
        if s.motorola { 0 } else { 1 },
        if s.signed { "-" } else { "+" },
        s.factor,
        s.offset,
        s.range.0,
        s.range.1,
    )
}

#[test]
fn setup_rejects_unsupported_layouts() {
    // 16 bits from start bit 56 leave an 8-byte message.
    let t = one_signal_dbc(Sig {
        id: 1,
        size: 8,
        start: 56,
        bits: 16,
        motorola: false,
        signed: false,
        factor: 1.0,
        offset: 0.0,
        range: (0.0, 0.0),
    });
    let e = SensorCodec::from_dbc_text(&t, &[Binding::by_name("M", "S", 0u8)]).unwrap_err();
    assert!(e.to_string().contains("`M.S`"), "{e}");
    // Multiplexed signal.
    let t = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: N\n\nBO_ 1 M: 8 N\n SG_ Sel M : 0|8@1+ (1,0) [0|0] \"\" N\n SG_ S m1 : 8|8@1+ (1,0) [0|0] \"\" N\n";
    let e = SensorCodec::from_dbc_text(t, &[Binding::by_name("M", "S", 0u8)]).unwrap_err();
    assert!(e.to_string().contains("multiplexed"), "{e}");
    // 10 bytes is no CAN FD length.
    let t = one_signal_dbc(Sig {
        id: 1,
        size: 10,
        start: 0,
        bits: 8,
        motorola: false,
        signed: false,
        factor: 1.0,
        offset: 0.0,
        range: (0.0, 0.0),
    });
    let e = SensorCodec::from_dbc_text(&t, &[Binding::by_name("M", "S", 0u8)]).unwrap_err();
    assert!(e.to_string().contains("CAN FD"), "{e}");
}

#[test]
fn extended_id_and_value_range_validity() {
    // 0x80000000 | 0x1ABCDE marks a 29-bit id in DBC files.
    let t = one_signal_dbc(Sig {
        id: 0x8000_0000 | 0x1A_BCDE,
        size: 8,
        start: 0,
        bits: 8,
        motorola: false,
        signed: false,
        factor: 1.0,
        offset: 0.0,
        range: (0.0, 100.0),
    });
    let c = SensorCodec::from_dbc_text(&t, &[Binding::by_name("M", "S", 0u8)]).unwrap();
    assert_eq!(
        c.message_id(c.message_by_name("M").unwrap()),
        Some((0x1A_BCDE, true))
    );
    let f = CanFrame::new_extended(0x1A_BCDE, &[50, 0, 0, 0, 0, 0, 0, 0]).unwrap();
    let v = c.decode(&f).unwrap().get(0).unwrap();
    assert!(v.valid && v.value == 50.0);
    let f = CanFrame::new_extended(0x1A_BCDE, &[200, 0, 0, 0, 0, 0, 0, 0]).unwrap();
    assert!(
        !c.decode(&f).unwrap().get(0).unwrap().valid,
        "200 is outside [0|100]"
    );
    let std = CanFrame::new_standard(0x0DE, &[50; 8]).unwrap();
    assert!(c.decode(&std).is_err());
}

/// The DBC bit numbering, walked one bit at a time: bit b is bit b % 8 of byte b / 8.
/// Intel: the signal's bit i is frame bit start + i. Motorola: start is the MSB; each next
/// (less significant) bit is b − 1, or b + 15 when b is the lowest bit of its byte.
/// Returns the positions MSB … LSB, or None if the signal leaves the frame.
fn walk(start: u32, bits: u32, motorola: bool, frame_bits: u32) -> Option<Vec<u32>> {
    let mut pos = Vec::new();
    if motorola {
        let mut b = start;
        for _ in 0..bits {
            if b >= frame_bits {
                return None;
            }
            pos.push(b);
            b = if b.is_multiple_of(8) { b + 15 } else { b - 1 };
        }
    } else {
        for i in (0..bits).rev() {
            let b = start + i;
            if b >= frame_bits {
                return None;
            }
            pos.push(b);
        }
    }
    Some(pos)
}

fn reference_extract(data: &[u8], positions: &[u32]) -> u64 {
    positions.iter().fold(0u64, |acc, &b| {
        let bit = (data[(b / 8) as usize] >> (b % 8)) & 1;
        acc << 1 | u64::from(bit)
    })
}

fn layout() -> impl Strategy<Value = (u32, u32, bool)> {
    (0u32..64, 1u32..=64, any::<bool>()).prop_filter("signal fits 8 bytes", |&(s, n, m)| {
        walk(s, n, m, 64).is_some()
    })
}

proptest! {
    #[test]
    fn raw_bits_match_reference_walker(
        (start, bits, motorola) in layout(),
        data in prop::array::uniform8(any::<u8>()),
        signed in any::<bool>(),
    ) {
        let t = one_signal_dbc(Sig { id: 0x100, size: 8, start, bits, motorola, signed, factor: 1.0, offset: 0.0, range: (0.0, 0.0) });
        let c = SensorCodec::from_dbc_text(&t, &[Binding::by_name("M", "S", 0u8)]).unwrap();
        let f = CanFrame::new_standard(0x100, &data).unwrap();
        let v = c.decode(&f).unwrap().get(0).unwrap();
        let pos = walk(start, bits, motorola, 64).unwrap();
        let raw = reference_extract(&data, &pos);
        let expect = if signed && raw >> (bits - 1) & 1 == 1 {
            // Two's complement of the `bits`-bit value (exact in i128, one rounding to f64).
            (i128::from(raw) - (1i128 << bits)) as f64
        } else {
            raw as f64
        };
        prop_assert!(v.valid);
        prop_assert_eq!(v.value, expect);
    }

    #[test]
    fn encode_writes_only_the_signal_bits(
        (start, bits, motorola) in layout().prop_filter("≤ 52 bits stays exact in f64", |l| l.1 <= 52),
        raw in any::<u64>(),
    ) {
        let raw = raw & ((1u64 << bits) - 1);
        let t = one_signal_dbc(Sig { id: 0x100, size: 8, start, bits, motorola, signed: false, factor: 1.0, offset: 0.0, range: (0.0, 0.0) });
        let c = SensorCodec::from_dbc_text(&t, &[Binding::by_name("M", "S", 0u8)]).unwrap();
        let h = c.message_by_name("M").unwrap();
        let e = c.encode(h, &[(0u8, raw as f64)]).unwrap();
        let pos = walk(start, bits, motorola, 64).unwrap();
        let data = e.frame.data();
        prop_assert_eq!(reference_extract(data, &pos), raw);
        // Every other bit of the frame is zero.
        let mut rest = data.to_vec();
        for &b in &pos {
            rest[(b / 8) as usize] &= !(1 << (b % 8));
        }
        prop_assert!(rest.iter().all(|&x| x == 0));
    }

    #[test]
    fn physical_round_trip_within_one_count(
        (start, bits, motorola) in layout().prop_filter("2..=32 bits", |l| (2..=32).contains(&l.1)),
        signed in any::<bool>(),
        factor in prop_oneof![Just(0.1), Just(0.001), Just(2.5), Just(0.00006103515625)],
        offset in -100.0f64..100.0,
        frac in 0.0f64..=1.0,
    ) {
        let t = one_signal_dbc(Sig { id: 0x100, size: 8, start, bits, motorola, signed, factor, offset, range: (0.0, 0.0) });
        let c = SensorCodec::from_dbc_text(&t, &[Binding::by_name("M", "S", 0u8)]).unwrap();
        let h = c.message_by_name("M").unwrap();
        let (lo, hi) = if signed {
            (-(2f64.powi(bits as i32 - 1)), 2f64.powi(bits as i32 - 1) - 1.0)
        } else {
            (0.0, 2f64.powi(bits as i32) - 1.0)
        };
        let x = offset + factor * (lo + (hi - lo) * frac);
        let e = c.encode(h, &[(0u8, x)]).unwrap();
        prop_assert_eq!(e.clamped, 0);
        let y = c.decode(&e.frame).unwrap().get(0).unwrap().value;
        prop_assert!((x - y).abs() <= factor * (0.5 + 1e-6), "x {} y {} factor {}", x, y, factor);
        // Beyond the raw range: clamped to the end.
        let over = offset + factor * (hi + 10.0);
        let e = c.encode(h, &[(0u8, over)]).unwrap();
        prop_assert_eq!(e.clamped, 1);
        let y = c.decode(&e.frame).unwrap().get(0).unwrap().value;
        prop_assert!((y - (offset + factor * hi)).abs() <= factor * 1e-6);
        let under = offset + factor * (lo - 10.0);
        let e = c.encode(h, &[(0u8, under)]).unwrap();
        let y = c.decode(&e.frame).unwrap().get(0).unwrap().value;
        prop_assert!((y - (offset + factor * lo)).abs() <= factor * 1e-6);
    }

    #[test]
    fn sensor_decode_never_panics(id in 0u32..0x800, data in prop::collection::vec(any::<u8>(), 0..=8)) {
        let f = CanFrame::new_standard(id, &data).unwrap();
        let _ = sensors().decode(&f);
    }
}

/// `stance can decode`'s view of a DBC: every plain signal bound and decodable, the
/// multiplexed ones named as skipped, the parse error named.
#[test]
fn every_signal_binds_the_plain_signals_and_names_the_rest() {
    let t = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: N\n\nBO_ 1 M: 8 N\n SG_ Sel M : 0|8@1+ (1,0) [0|0] \"\" N\n SG_ S m1 : 8|8@1+ (1,0) [0|0] \"\" N\n SG_ P : 16|8@1+ (0.5,0) [0|0] \"N\" N\n";
    let e = SensorCodec::every_signal(t).unwrap();
    let names: Vec<(&str, &str)> = e
        .signals
        .iter()
        .map(|s| (s.message.as_str(), s.name.as_str()))
        .collect();
    // `Sel` is the multiplexer itself, not a plain signal; `S` is multiplexed.
    assert_eq!(names, [("M", "P")]);
    assert_eq!(e.skipped, ["M.Sel", "M.S"]);
    assert_eq!(e.signals[0].unit, "N");
    assert_eq!(e.signals[0].factor, 0.5);
    // P = raw 40 × 0.5 in byte 2, decoded under its index.
    let f = CanFrame::new_standard(1, &[0, 0, 40, 0, 0, 0, 0, 0]).unwrap();
    let d = e.codec.decode(&f).unwrap();
    assert_eq!(d.get(0).map(|v| v.value), Some(20.0));
    // The shipped DBC: every signal of it is plain and decodable.
    let shipped = SensorCodec::every_signal(SENSORS).unwrap();
    assert!(shipped.skipped.is_empty(), "{:?}", shipped.skipped);
    assert!(shipped.signals.len() >= 5, "{}", shipped.signals.len());
    let bad = SensorCodec::every_signal("not a dbc").unwrap_err();
    assert!(matches!(bad, DbcSetupError::Parse(_)), "{bad}");
}

/// A message of 40 one-bit flags (more than one decode holds) beside a plain one: the other
/// message and the first 32 flags decode, the last 8 are named; before, the whole file
/// failed to decode.
#[test]
fn every_signal_names_the_signals_past_a_messages_capacity() {
    let mut t = String::from("VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: N\n\nBO_ 1 Flags: 8 N\n");
    for i in 0..40 {
        t.push_str(&format!(" SG_ F{i} : {i}|1@1+ (1,0) [0|1] \"\" N\n"));
    }
    t.push_str("\nBO_ 2 Force: 8 N\n SG_ Fz : 0|16@1- (0.1,0) [0|0] \"N\" N\n");
    let e = SensorCodec::every_signal(&t).unwrap();
    let flags = e.signals.iter().filter(|s| s.message == "Flags").count();
    assert_eq!(flags, MAX_SIGNALS_PER_MESSAGE);
    assert!(
        e.signals
            .iter()
            .any(|s| s.message == "Force" && s.name == "Fz")
    );
    assert_eq!(e.skipped.len(), 40 - MAX_SIGNALS_PER_MESSAGE);
    assert!(
        e.skipped[0].starts_with("Flags.F32 (past the 32 signals"),
        "{:?}",
        e.skipped
    );
    // Flag 31 is set: decoded under its index.
    let f = CanFrame::new_standard(1, &[0, 0, 0, 0x80, 0, 0, 0, 0]).unwrap();
    let d = e.codec.decode(&f).unwrap();
    let i31 = e.signals.iter().position(|s| s.name == "F31").unwrap() as u16;
    assert_eq!(d.get(i31).map(|v| v.value), Some(1.0));
}

/// A second message on an id already taken, and a signal name given twice in one message:
/// both named as not decoded, the rest of the file decodes (before, the whole file failed).
#[test]
fn every_signal_names_a_reused_id_and_a_repeated_signal_name() {
    let t = "VERSION \"\"\n\nNS_ :\n\nBS_:\n\nBU_: N\n\n\
BO_ 1 A: 8 N\n SG_ X : 0|8@1+ (1,0) [0|0] \"\" N\n SG_ X : 8|8@1+ (1,0) [0|0] \"\" N\n\n\
BO_ 1 B: 8 N\n SG_ Y : 0|8@1+ (1,0) [0|0] \"\" N\n\n\
BO_ 2 C: 8 N\n SG_ Z : 0|8@1+ (2,0) [0|0] \"\" N\n";
    let e = SensorCodec::every_signal(t).unwrap();
    let names: Vec<(&str, &str)> = e
        .signals
        .iter()
        .map(|s| (s.message.as_str(), s.name.as_str()))
        .collect();
    assert_eq!(names, [("A", "X"), ("C", "Z")]);
    assert_eq!(e.skipped.len(), 2, "{:?}", e.skipped);
    assert!(
        e.skipped[0].starts_with("A.X (a second signal"),
        "{:?}",
        e.skipped
    );
    assert!(
        e.skipped[1].starts_with("B.Y (its name or id 0x1 is also `A`'s)"),
        "{:?}",
        e.skipped
    );
    // Id 1 decodes as A (X from byte 0), id 2 as C.
    let a = e
        .codec
        .decode(&CanFrame::new_standard(1, &[7, 9, 0, 0, 0, 0, 0, 0]).unwrap())
        .unwrap();
    assert_eq!(a.get(0).map(|v| v.value), Some(7.0));
    let c = e
        .codec
        .decode(&CanFrame::new_standard(2, &[4, 0, 0, 0, 0, 0, 0, 0]).unwrap())
        .unwrap();
    assert_eq!(c.get(1).map(|v| v.value), Some(8.0));
}
