//! CiA 402 walks: the host's `next_controlword` driving the drive-side model, checked
//! against the statusword patterns of `shared/PROTOCOLS.md` (mask → value).

use proptest::prelude::*;
use stance_can::cia402::drive::DriveModel;
use stance_can::cia402::{DriveState, decode_statusword, next_controlword};

/// Statusword patterns straight from the protocol table, independent of the crate.
fn in_pattern(sw: u16, mask: u16, value: u16) -> bool {
    sw & mask == value
}

/// One host cycle: read the drive's statusword, send the next controlword.
fn host_step(d: &mut DriveModel, prev: &mut u16) -> u16 {
    let state = decode_statusword(d.statusword()).unwrap();
    let cw = next_controlword(state, *prev);
    d.on_controlword(cw);
    *prev = cw;
    cw
}

/// Runs host cycles until operation enabled; returns the controlwords sent.
fn enable(d: &mut DriveModel, prev: &mut u16) -> Vec<u16> {
    let mut sent = Vec::new();
    for _ in 0..16 {
        if decode_statusword(d.statusword()) == Ok(DriveState::OperationEnabled) {
            return sent;
        }
        sent.push(host_step(d, prev));
        d.tick();
    }
    panic!("drive did not reach operation enabled; sent {sent:x?}");
}

#[test]
fn power_up_to_operation_enabled() {
    let mut d = DriveModel::new();
    assert!(in_pattern(d.statusword(), 0x4F, 0x00)); // not ready to switch on
    d.tick();
    assert!(in_pattern(d.statusword(), 0x4F, 0x40)); // switch on disabled
    let mut prev = 0;
    let sent = enable(&mut d, &mut prev);
    // shutdown, switch on, enable operation
    assert_eq!(sent, vec![0x06, 0x07, 0x0F]);
    assert!(in_pattern(d.statusword(), 0x6F, 0x27));
    assert!(d.torque_enabled());
    // Holding: the host keeps sending 0x0F and the drive stays enabled.
    assert_eq!(host_step(&mut d, &mut prev), 0x0F);
    assert!(in_pattern(d.statusword(), 0x6F, 0x27));
}

#[test]
fn intermediate_statuswords() {
    let mut d = DriveModel::new();
    d.tick();
    d.on_controlword(0x06);
    assert!(in_pattern(d.statusword(), 0x6F, 0x21)); // ready to switch on
    d.on_controlword(0x07);
    assert!(in_pattern(d.statusword(), 0x6F, 0x23)); // switched on
    assert!(!d.torque_enabled());
    // Enable operation from switch on disabled is not a transition: no shortcut.
    let mut d = DriveModel::new();
    d.tick();
    d.on_controlword(0x0F);
    assert!(in_pattern(d.statusword(), 0x4F, 0x40));
}

#[test]
fn quick_stop_and_recovery() {
    let mut d = DriveModel::new();
    d.tick();
    let mut prev = 0;
    enable(&mut d, &mut prev);
    d.on_controlword(0x02);
    prev = 0x02;
    assert!(in_pattern(d.statusword(), 0x6F, 0x07)); // quick stop active
    assert_eq!(d.statusword() & 0x20, 0, "bit 5 low while quick-stopping");
    assert!(!d.torque_enabled());
    // Host: disable voltage, then up again.
    assert_eq!(host_step(&mut d, &mut prev), 0x00);
    assert!(in_pattern(d.statusword(), 0x4F, 0x40));
    assert_eq!(enable(&mut d, &mut prev), vec![0x06, 0x07, 0x0F]);
    // Quick stop that runs to completion by itself (option codes 1–3).
    d.on_controlword(0x02);
    d.tick();
    assert!(in_pattern(d.statusword(), 0x4F, 0x40));
}

#[test]
fn fault_then_fault_reset() {
    let mut d = DriveModel::new();
    d.tick();
    let mut prev = 0;
    enable(&mut d, &mut prev);
    d.raise_fault();
    assert!(in_pattern(d.statusword(), 0x4F, 0x0F)); // fault reaction active
    assert!(!d.torque_enabled());
    assert_eq!(host_step(&mut d, &mut prev), 0x00); // wait, bit 7 low
    d.tick();
    assert!(in_pattern(d.statusword(), 0x4F, 0x08)); // fault
    // Cause still present: the reset edge is refused, the host re-arms it.
    assert_eq!(host_step(&mut d, &mut prev), 0x80);
    assert!(in_pattern(d.statusword(), 0x4F, 0x08));
    assert_eq!(host_step(&mut d, &mut prev), 0x00);
    d.clear_fault();
    // Rising edge of bit 7 with the cause gone: switch on disabled.
    assert_eq!(host_step(&mut d, &mut prev), 0x80);
    assert!(in_pattern(d.statusword(), 0x4F, 0x40));
    assert_eq!(enable(&mut d, &mut prev), vec![0x06, 0x07, 0x0F]);
}

#[test]
fn fault_reset_needs_an_edge() {
    let mut d = DriveModel::new();
    d.tick();
    d.raise_fault();
    d.tick();
    d.on_controlword(0x80); // edge, but cause present
    d.clear_fault();
    d.on_controlword(0x80); // level, no edge
    assert_eq!(d.state(), DriveState::Fault);
    assert_eq!(next_controlword(DriveState::Fault, 0x80), 0x00);
    d.on_controlword(0x00);
    d.on_controlword(0x80);
    assert_eq!(d.state(), DriveState::SwitchOnDisabled);
}

#[test]
fn host_table() {
    use DriveState as S;
    assert_eq!(next_controlword(S::NotReadyToSwitchOn, 0), 0x00);
    assert_eq!(next_controlword(S::SwitchOnDisabled, 0), 0x06);
    assert_eq!(next_controlword(S::ReadyToSwitchOn, 0x06), 0x07);
    assert_eq!(next_controlword(S::SwitchedOn, 0x07), 0x0F);
    assert_eq!(next_controlword(S::OperationEnabled, 0x0F), 0x0F);
    assert_eq!(next_controlword(S::QuickStopActive, 0x02), 0x00);
    assert_eq!(next_controlword(S::FaultReactionActive, 0x0F), 0x00);
    assert_eq!(next_controlword(S::Fault, 0x00), 0x80);
    assert_eq!(next_controlword(S::Fault, 0x0F), 0x80);
    assert_eq!(next_controlword(S::Fault, 0x80), 0x00);
}

#[test]
fn statusword_table() {
    use DriveState as S;
    let cases = [
        (0x0000, S::NotReadyToSwitchOn),
        (0x0040, S::SwitchOnDisabled),
        (0x0250, S::SwitchOnDisabled),
        (0x0021, S::ReadyToSwitchOn),
        (0x0031, S::ReadyToSwitchOn),
        (0x0023, S::SwitchedOn),
        (0x0027, S::OperationEnabled),
        (0x0637, S::OperationEnabled),
        (0x0007, S::QuickStopActive),
        (0x000F, S::FaultReactionActive),
        (0x0008, S::Fault),
        (0x0228, S::Fault),
    ];
    for (sw, s) in cases {
        assert_eq!(decode_statusword(sw), Ok(s), "statusword {sw:#06x}");
    }
    // 0x01: bit 0 alone matches no pattern.
    assert!(decode_statusword(0x0001).is_err());
}

#[derive(Clone, Copy, Debug)]
enum Event {
    Controlword(u16),
    Tick,
    Fault,
    Clear,
}

fn event() -> impl Strategy<Value = Event> {
    prop_oneof![
        4 => any::<u16>().prop_map(Event::Controlword),
        4 => prop::sample::select(vec![0x00u16, 0x02, 0x06, 0x07, 0x0F, 0x80]).prop_map(Event::Controlword),
        2 => Just(Event::Tick),
        1 => Just(Event::Fault),
        1 => Just(Event::Clear),
    ]
}

proptest! {
    #[test]
    fn drive_model_invariants(events in prop::collection::vec(event(), 0..60)) {
        use DriveState as S;
        let mut d = DriveModel::new();
        for e in events {
            let before = d.state();
            match e {
                Event::Controlword(cw) => { d.on_controlword(cw); }
                Event::Tick => { d.tick(); }
                Event::Fault => d.raise_fault(),
                Event::Clear => d.clear_fault(),
            }
            let after = d.state();
            prop_assert_eq!(decode_statusword(d.statusword()), Ok(after));
            prop_assert_eq!(d.torque_enabled(), after == S::OperationEnabled);
            if before == S::Fault && after != S::Fault {
                prop_assert_eq!(after, S::SwitchOnDisabled);
                prop_assert!(!d.fault_present());
            }
            if after == S::OperationEnabled && before != S::OperationEnabled {
                prop_assert!(matches!(before, S::SwitchedOn | S::ReadyToSwitchOn));
            }
        }
    }

    #[test]
    fn host_always_reaches_operation_enabled(events in prop::collection::vec(event(), 0..40)) {
        let mut d = DriveModel::new();
        let mut prev = 0u16;
        for e in events {
            match e {
                Event::Controlword(cw) => { d.on_controlword(cw); prev = cw; }
                Event::Tick => { d.tick(); }
                Event::Fault => d.raise_fault(),
                Event::Clear => d.clear_fault(),
            }
        }
        d.clear_fault();
        let mut steps = 0;
        while d.state() != DriveState::OperationEnabled {
            prop_assert!(steps < 8, "stuck in {:?}", d.state());
            host_step(&mut d, &mut prev);
            d.tick();
            steps += 1;
        }
    }

    #[test]
    fn statusword_decode_never_panics(sw in any::<u16>()) {
        if let Ok(s) = decode_statusword(sw) {
            let (m, v) = s.pattern();
            prop_assert_eq!(sw & m, v);
        }
    }
}
