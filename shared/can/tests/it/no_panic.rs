//! Every per-frame decoder on arbitrary ids, flags, lengths and bytes: an error or a
//! value, never a panic. Frames that cannot exist are refused by the constructor.

use proptest::prelude::*;
use stance_can::canopen::nmt::{decode_heartbeat, decode_nmt};
use stance_can::canopen::pdo::{CstRpdo, CstTpdo1, CstTpdo2};
use stance_can::canopen::sdo::{parse_request, parse_response};
use stance_can::canopen::{Emcy, NodeId};
use stance_can::dbc::{Binding, SensorCodec};
use stance_can::mit::{AkModel, MitCodec, MitRanges};
use stance_can::{CanFrame, FD_LENGTHS};

const SENSORS: &str = include_str!("../../../../config/can/sensors.dbc");

fn sensors() -> &'static SensorCodec<u8> {
    static CODEC: std::sync::OnceLock<SensorCodec<u8>> = std::sync::OnceLock::new();
    CODEC.get_or_init(|| {
        let b: Vec<_> = (1..=8u8)
            .map(|i| Binding::by_name("Insole_Pressure", &format!("Cell{i}"), i))
            .chain([
                Binding::by_name("LoadCell_Force", "Fx", 20),
                Binding::by_name("ThighImu_Gyro", "GyroZ", 21),
                Binding::by_name("Insole_Total", "CopX", 22),
            ])
            .collect();
        SensorCodec::from_dbc_text(SENSORS, &b).unwrap()
    })
}

fn decode_everything(f: &CanFrame, node: u8, motor: u8) {
    if let Ok(d) = sensors().decode(f) {
        assert!(d.values().all(|v| v.value.is_finite()));
    }
    for m in AkModel::ALL {
        let c = MitCodec::new(motor, MitRanges::for_model(m));
        let _ = c.decode_reply(f);
        let _ = c.decode_request(f);
    }
    let _ = decode_heartbeat(f);
    let _ = decode_nmt(f);
    let _ = Emcy::decode(f);
    if let Ok(n) = NodeId::new(node) {
        let _ = parse_response(f, n, 0x6041, 0);
        let _ = parse_request(f, n);
        let _ = CstRpdo::decode(f, n);
        let _ = CstTpdo1::decode(f, n);
        let _ = CstTpdo2::decode(f, n);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn arbitrary_frames(
        id in any::<u32>(),
        extended in any::<bool>(),
        rtr in any::<bool>(),
        error in any::<bool>(),
        fd in any::<bool>(),
        data in prop::collection::vec(any::<u8>(), 0..=80),
        node in any::<u8>(),
        motor in any::<u8>(),
    ) {
        match CanFrame::from_parts(id, extended, rtr, error, fd, &data) {
            Ok(f) => {
                prop_assert!(f.len() <= 64);
                prop_assert!(f.data().len() <= f.len());
                decode_everything(&f, node, motor);
            }
            Err(_) => {
                let too_long = if fd { !FD_LENGTHS.contains(&data.len()) } else { data.len() > 8 };
                let bad_id = id > if extended { 0x1FFF_FFFF } else { 0x7FF };
                prop_assert!(too_long || bad_id || (fd && rtr));
            }
        }
    }

    /// Plausible ids (the protocols' own) with any bytes, so the decoders get past the
    /// id checks and meet every length and command byte.
    #[test]
    fn protocol_ids_any_bytes(
        base in prop::sample::select(vec![0x000u32, 0x080, 0x110, 0x120, 0x130, 0x180, 0x200, 0x280, 0x580, 0x600, 0x700]),
        node in 0u8..=130,
        data in prop::collection::vec(any::<u8>(), 0..=8),
    ) {
        let id = (base + u32::from(node)).min(0x7FF);
        let f = CanFrame::new_standard(id, &data).unwrap();
        decode_everything(&f, node, node);
        decode_everything(&f, node, data.first().copied().unwrap_or(0));
        // The same bytes as CAN FD frames of every length (padded), for the FD message.
        for &n in FD_LENGTHS.iter() {
            let mut d = data.clone();
            d.resize(n, 0xA5);
            let f = CanFrame::new_fd(0x130, false, &d).unwrap();
            decode_everything(&f, node, node);
        }
    }

    #[test]
    fn dbc_text_never_panics(text in "\\PC{0,200}") {
        let _ = SensorCodec::from_dbc_text(&text, &[Binding::by_name("M", "S", 0u8)]);
    }
}
