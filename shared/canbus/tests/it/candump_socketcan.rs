//! The candump format against an independent implementation: the socketcan crate's `dump`
//! module (its `Reader` and `CanDumpRecord`'s `Display`, written from can-utils' `lib.c`).
//! Every frame stance writes, socketcan reads back to the same frame and time; every line
//! socketcan writes, stance parses to the same frame and time.
//!
//! Why stance keeps its own parser beside it: `stance_canbus::candump`'s header.

use proptest::prelude::*;
use socketcan::dump::{CanDumpRecord, Reader};
use stance_can::{CanFrame, FD_LENGTHS};
use stance_canbus::candump::{parse_line, write_line};
use stance_canbus::socketcan_bus::{from_socket, to_socket};

/// Classic data, remote and FD frames, standard and extended ids.
fn frame() -> impl Strategy<Value = CanFrame> {
    let id = prop_oneof![
        (0u32..=0x7FF).prop_map(|i| (i, false)),
        (0u32..=0x1FFF_FFFF).prop_map(|i| (i, true)),
    ];
    let classic =
        (id.clone(), proptest::collection::vec(any::<u8>(), 0..=8)).prop_map(|((id, ext), d)| {
            if ext {
                CanFrame::new_extended(id, &d).unwrap()
            } else {
                CanFrame::new_standard(id, &d).unwrap()
            }
        });
    let remote = (id.clone(), 0u8..=8)
        .prop_map(|((id, ext), len)| CanFrame::new_remote(id, ext, len).unwrap());
    let fd = (
        id,
        proptest::sample::select(&FD_LENGTHS[..]),
        proptest::collection::vec(any::<u8>(), 64),
    )
        .prop_map(|((id, ext), len, d)| CanFrame::new_fd(id, ext, &d[..len]).unwrap());
    prop_oneof![classic, remote, fd]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(512))]

    #[test]
    fn socketcan_reads_what_stance_writes(f in frame(), t_us in 0u64..4_000_000_000_000_000) {
        let mut line = String::new();
        write_line(&mut line, t_us * 1000, "can0", &f).unwrap();
        let text = format!("{line}\n");
        let mut reader = Reader::from_reader(text.as_bytes());
        let rec = reader.next_record().map_err(|e| TestCaseError::fail(format!("{line}: {e}")))?;
        let rec = rec.ok_or_else(|| TestCaseError::fail(format!("{line}: no record")))?;
        prop_assert_eq!(rec.t_us, t_us);
        prop_assert_eq!(rec.device.as_str(), "can0");
        prop_assert_eq!(from_socket(&rec.frame), Some(f), "{}", line);
    }

    #[test]
    fn stance_parses_what_socketcan_writes(f in frame(), t_us in 0u64..4_000_000_000_000_000) {
        let rec = CanDumpRecord {
            t_us,
            device: "vcan1".into(),
            frame: to_socket(&f).unwrap(),
            direction: None,
        };
        let line = rec.to_string();
        let l = parse_line(&line).map_err(|e| TestCaseError::fail(format!("{line}: {e}")))?;
        prop_assert_eq!(l.t_ns, t_us * 1000);
        prop_assert_eq!(l.interface, "vcan1");
        prop_assert_eq!(l.frame, f, "{}", line);
    }
}
