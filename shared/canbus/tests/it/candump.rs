//! candump log lines: the published examples of can-utils' format parse to the frames they
//! spell, and write ∘ parse is the identity on every frame.

use proptest::prelude::*;
use stance_can::CanFrame;
use stance_canbus::candump::{ParseError, parse_line, write_line};

#[test]
fn candump_examples_parse_to_their_frames() {
    // The line of the brief / can-utils README.
    let l = parse_line("(1699999999.123456) can0 123#DEADBEEF").unwrap();
    assert_eq!(l.t_ns, 1_699_999_999_123_456_000);
    assert_eq!(l.interface, "can0");
    assert_eq!(
        l.frame,
        CanFrame::new_standard(0x123, &[0xDE, 0xAD, 0xBE, 0xEF]).unwrap()
    );
    let l = parse_line("(0.000001) vcan0 1F334455#1122334455667788").unwrap();
    assert_eq!(
        l.frame,
        CanFrame::new_extended(
            0x1F33_4455,
            &[0x11, 0x22, 0x33, 0x44, 0x55, 0x66, 0x77, 0x88]
        )
        .unwrap()
    );
    let l = parse_line("(1.5) can0 123#R").unwrap();
    assert!(l.frame.is_remote());
    assert_eq!(l.t_ns, 1_500_000_000);
    let l = parse_line("(1.000000) can0 456##1DEADBEEFDEADBEEF00112233").unwrap();
    assert!(l.frame.is_fd());
    assert_eq!(l.frame.len(), 12);
    assert_eq!(&l.frame.data()[8..], &[0x00, 0x11, 0x22, 0x33]);
    // 10 bytes is no CAN FD length.
    assert_eq!(
        parse_line("(1.0) can0 456##1DEADBEEFDEADBEEF0011"),
        Err(ParseError::Data)
    );
    // An error frame: CAN_ERR_FLAG | CAN_ERR_BUSOFF.
    let l = parse_line("(2.000000) can0 20000040#0000000000000000").unwrap();
    assert!(l.frame.is_error());
    assert_eq!(l.frame.id(), 0x40);
}

#[test]
fn bad_lines_are_errors_not_panics() {
    assert_eq!(parse_line("can0 123#00"), Err(ParseError::Layout));
    assert_eq!(parse_line("(x.1) can0 123#00"), Err(ParseError::Time));
    assert_eq!(parse_line("(1.1) can0 12#00"), Err(ParseError::Id));
    assert_eq!(parse_line("(1.1) can0 800#00"), Err(ParseError::Id));
    assert_eq!(parse_line("(1.1) can0 123#0"), Err(ParseError::Data));
    assert_eq!(
        parse_line("(1.1) can0 123#001122334455667788"),
        Err(ParseError::Data)
    );
}

fn frame() -> impl Strategy<Value = CanFrame> {
    prop_oneof![
        (0u32..=0x7FF, prop::collection::vec(any::<u8>(), 0..=8))
            .prop_map(|(id, d)| CanFrame::new_standard(id, &d).unwrap()),
        (
            0u32..=0x1FFF_FFFF,
            prop::collection::vec(any::<u8>(), 0..=8)
        )
            .prop_map(|(id, d)| CanFrame::new_extended(id, &d).unwrap()),
        (0u32..=0x7FF, 0u8..=8).prop_map(|(id, n)| CanFrame::new_remote(id, false, n).unwrap()),
        (
            0u32..=0x7FF,
            prop::sample::select(vec![0usize, 1, 8, 12, 16, 20, 24, 32, 48, 64]),
            any::<u8>()
        )
            .prop_map(|(id, n, b)| CanFrame::new_fd(id, false, &vec![b; n]).unwrap()),
        (0u32..=0x1FF, prop::collection::vec(any::<u8>(), 8..=8))
            .prop_map(|(id, d)| CanFrame::from_parts(id, false, false, true, false, &d).unwrap()),
    ]
}

proptest! {
    #[test]
    fn write_then_parse_is_the_identity(f in frame(), t_us in 0u64..4_000_000_000_000_000) {
        let mut s = String::new();
        write_line(&mut s, t_us * 1000, "can0", &f).unwrap();
        let l = parse_line(&s).unwrap();
        prop_assert_eq!(l.frame, f);
        prop_assert_eq!(l.t_ns, t_us * 1000);
        prop_assert_eq!(l.interface, "can0");
    }

    #[test]
    fn any_line_parses_or_errors(s in "\\PC{0,60}") {
        let _ = parse_line(&s);
    }
}
