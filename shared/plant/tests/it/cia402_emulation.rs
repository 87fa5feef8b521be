//! The emulated CiA 402 drive against frames packed by hand from the CiA 301 / CiA 402
//! layouts (PROTOCOLS.md): SDO request and response bytes, abort codes, the PDO remap
//! procedure, RPDO / TPDO bytes, statusword patterns of each state, a state-machine walk
//! with fault and fault reset, torque only in operation enabled, and the drive's watch on its
//! host as the host configures it (RPDO deadline 0x1400 sub 5, heartbeat consumer 0x1016,
//! abort connection option code 0x6007), none out of the box.

use stance_can::CanFrame;
use stance_can::joint::JointMap;
use stance_plant::emulation::cia402_drive::{Cia402DriveEmu, Cia402Effect};
use stance_plant::emulation::mit_drive::JointReading;

const NODE: u8 = 3;
const DELAY: u64 = 150_000;
/// The RPDO deadline the tests configure (20 ms = 0x14).
const WATCHDOG: u64 = 20_000_000;

fn drive() -> Cia402DriveEmu {
    drive_with_floor(0)
}

fn drive_with_floor(floor_ns: u64) -> Cia402DriveEmu {
    // Rated 2.5 N·m, 4096 increments per revolution, reversed, 2:1, offset 0.1 rad.
    Cia402DriveEmu::new(
        stance_can::canopen::NodeId::new(NODE).unwrap(),
        JointMap {
            gear_ratio: 2.0,
            direction: -1.0,
            zero_offset: 0.1,
        },
        4096,
        2500,
        floor_ns,
    )
}

/// SDO download acknowledgement bytes for `index:sub`.
fn ack(index: u16, sub: u8) -> [u8; 8] {
    let [lo, hi] = index.to_le_bytes();
    [0x60, lo, hi, sub, 0, 0, 0, 0]
}

/// RPDO1's deadline (0x1400 sub 5, u16 ms) written byte by byte: 2B 00 14 05 ms_lo ms_hi.
fn set_rpdo_deadline(d: &mut Cia402DriveEmu, ms: u16) {
    let [a, b] = ms.to_le_bytes();
    assert_eq!(
        sdo(d, 0, [0x2B, 0x00, 0x14, 0x05, a, b, 0, 0]),
        ack(0x1400, 5)
    );
}

/// Mapped, CST, operational, enabled at `t` with target torque 200 ‰ (−1 N·m at the joint).
fn enabled(d: &mut Cia402DriveEmu, t: u64) {
    remap(d);
    sdo(d, 0, [0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0]);
    nmt(d, 0x01, NODE);
    rpdo(d, t, 0x06, 0);
    rpdo(d, t, 0x0F, 200);
    assert!((d.joint_torque(t) + 1.0).abs() < 1e-12);
}

fn frame(id: u32, data: &[u8]) -> CanFrame {
    CanFrame::new_standard(id, data).unwrap()
}

/// Sends an SDO request (8 bytes on 0x600 + n) and returns the response's bytes, checking
/// it leaves on 0x580 + n after the delay, not before.
fn sdo(d: &mut Cia402DriveEmu, t: u64, req: [u8; 8]) -> [u8; 8] {
    let r = JointReading::default();
    assert_eq!(
        d.on_frame(&frame(0x603, &req), t, DELAY, &r),
        Cia402Effect::Sdo
    );
    assert_eq!(d.pop_due(t + DELAY - 1, &r), None, "not before the delay");
    let f = d.pop_due(t + DELAY, &r).expect("an SDO response");
    assert_eq!(f.id(), 0x583);
    f.data().try_into().unwrap()
}

fn nmt(d: &mut Cia402DriveEmu, cmd: u8, node: u8) {
    let e = d.on_frame(
        &frame(0x000, &[cmd, node]),
        0,
        DELAY,
        &JointReading::default(),
    );
    assert_eq!(e, Cia402Effect::Nmt);
}

fn rpdo(d: &mut Cia402DriveEmu, t: u64, cw: u16, torque: i16) -> Cia402Effect {
    let [a, b] = cw.to_le_bytes();
    let [c, e] = torque.to_le_bytes();
    d.on_frame(
        &frame(0x203, &[a, b, c, e]),
        t,
        DELAY,
        &JointReading::default(),
    )
}

/// The CST map written as the CiA 301 procedure says, byte by byte.
fn remap(d: &mut Cia402DriveEmu) {
    let ack = |i: u16, s: u8| {
        let [lo, hi] = i.to_le_bytes();
        [0x60, lo, hi, s, 0, 0, 0, 0]
    };
    let w32 = |i: u16, s: u8, v: u32| {
        let [lo, hi] = i.to_le_bytes();
        let b = v.to_le_bytes();
        [0x23, lo, hi, s, b[0], b[1], b[2], b[3]]
    };
    let w8 = |i: u16, s: u8, v: u8| {
        let [lo, hi] = i.to_le_bytes();
        [0x2F, lo, hi, s, v, 0, 0, 0]
    };
    let plan: [(u16, u16, u32, &[u32]); 3] = [
        (0x1400, 0x1600, 0x203, &[0x6040_0010, 0x6071_0010]),
        (0x1800, 0x1A00, 0x183, &[0x6041_0010, 0x6064_0020]),
        (0x1801, 0x1A01, 0x283, &[0x606C_0020, 0x6077_0010]),
    ];
    for (comm, map, id, entries) in plan {
        assert_eq!(sdo(d, 0, w32(comm, 1, 0x8000_0000 | id)), ack(comm, 1));
        assert_eq!(sdo(d, 0, w8(comm, 2, 1)), ack(comm, 2));
        assert_eq!(sdo(d, 0, w8(map, 0, 0)), ack(map, 0));
        for (i, e) in entries.iter().enumerate() {
            assert_eq!(sdo(d, 0, w32(map, i as u8 + 1, *e)), ack(map, i as u8 + 1));
        }
        assert_eq!(sdo(d, 0, w8(map, 0, 2)), ack(map, 0));
        assert_eq!(sdo(d, 0, w32(comm, 1, id)), ack(comm, 1));
    }
}

fn statusword(d: &mut Cia402DriveEmu) -> u16 {
    let r = sdo(d, 0, [0x40, 0x41, 0x60, 0x00, 0, 0, 0, 0]);
    // Upload response with 2 bytes: 0x4B.
    assert_eq!(&r[..4], &[0x4B, 0x41, 0x60, 0x00]);
    u16::from_le_bytes([r[4], r[5]])
}

/// CiA 402 statusword patterns (mask, value).
fn is(sw: u16, mask: u16, value: u16) -> bool {
    sw & mask == value
}

#[test]
fn the_sdo_server_answers_with_the_cia_301_bytes() {
    let mut d = drive();
    // Device type 0x1000: u32 upload (0x43), profile 402 = 0x0192, servo (0x0002).
    assert_eq!(
        sdo(&mut d, 0, [0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0]),
        [0x43, 0x00, 0x10, 0x00, 0x92, 0x01, 0x02, 0x00]
    );
    // Rated torque 0x6076 = 2500 mN·m = 0x09C4.
    assert_eq!(
        sdo(&mut d, 0, [0x40, 0x76, 0x60, 0x00, 0, 0, 0, 0]),
        [0x43, 0x76, 0x60, 0x00, 0xC4, 0x09, 0x00, 0x00]
    );
    // Unknown object: abort 0x0602_0000, little endian.
    assert_eq!(
        sdo(&mut d, 0, [0x40, 0x00, 0x20, 0x00, 0, 0, 0, 0]),
        [0x80, 0x00, 0x20, 0x00, 0x00, 0x00, 0x02, 0x06]
    );
    // Unknown subindex of a known object: 0x0609_0011.
    assert_eq!(
        sdo(&mut d, 0, [0x40, 0x41, 0x60, 0x05, 0, 0, 0, 0]),
        [0x80, 0x41, 0x60, 0x05, 0x11, 0x00, 0x09, 0x06]
    );
    // Writing the read-only statusword: 0x0601_0002.
    assert_eq!(
        sdo(&mut d, 0, [0x2B, 0x41, 0x60, 0x00, 0x0F, 0x00, 0, 0]),
        [0x80, 0x41, 0x60, 0x00, 0x02, 0x00, 0x01, 0x06]
    );
    // Modes of operation: 10 (CST) accepted, 8 (CSP) out of this drive's range.
    assert_eq!(
        sdo(&mut d, 0, [0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0]),
        [0x60, 0x60, 0x60, 0x00, 0, 0, 0, 0]
    );
    assert_eq!(
        sdo(&mut d, 0, [0x2F, 0x60, 0x60, 0x00, 0x08, 0, 0, 0]),
        [0x80, 0x60, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06]
    );
    // Modes display 0x6061: one byte (0x4F) = 10.
    assert_eq!(
        sdo(&mut d, 0, [0x40, 0x61, 0x60, 0x00, 0, 0, 0, 0]),
        [0x4F, 0x61, 0x60, 0x00, 0x0A, 0, 0, 0]
    );
    // A 4-byte write to the 2-byte controlword: length too high, 0x0607_0012.
    assert_eq!(
        sdo(&mut d, 0, [0x23, 0x40, 0x60, 0x00, 0x06, 0, 0, 0]),
        [0x80, 0x40, 0x60, 0x00, 0x12, 0x00, 0x07, 0x06]
    );
    // Another node's request is not this drive's.
    let other = frame(0x604, &[0x40, 0x00, 0x10, 0x00, 0, 0, 0, 0]);
    assert_eq!(
        d.on_frame(&other, 0, DELAY, &JointReading::default()),
        Cia402Effect::NotMine
    );
}

#[test]
fn pdo_maps_change_only_by_the_cia_301_procedure() {
    let mut d = drive();
    // RPDO1 is valid by default: its map cannot be cleared (0x0604_0043).
    assert_eq!(
        sdo(&mut d, 0, [0x2F, 0x00, 0x16, 0x00, 0, 0, 0, 0]),
        [0x80, 0x00, 0x16, 0x00, 0x43, 0x00, 0x04, 0x06]
    );
    // Nor can an entry be written while it is valid.
    assert_eq!(
        sdo(&mut d, 0, [0x23, 0x00, 0x16, 0x01, 0x10, 0x00, 0x71, 0x60])[0],
        0x80
    );
    // TPDO2 is invalid by default: its map clears; an object mapped with the wrong length
    // cannot be mapped (0x0604_0041) ...
    assert_eq!(
        sdo(&mut d, 0, [0x2F, 0x01, 0x1A, 0x00, 0, 0, 0, 0]),
        [0x60, 0x01, 0x1A, 0x00, 0, 0, 0, 0]
    );
    assert_eq!(
        sdo(&mut d, 0, [0x23, 0x01, 0x1A, 0x01, 0x10, 0x00, 0x64, 0x60]),
        [0x80, 0x01, 0x1A, 0x01, 0x41, 0x00, 0x04, 0x06],
        "0x6064 is 32 bits, mapped with 16"
    );
    // ... and three 32-bit objects exceed one classic PDO (0x0604_0042).
    for s in 1..=3u8 {
        let r = sdo(&mut d, 0, [0x23, 0x01, 0x1A, s, 0x20, 0x00, 0x6C, 0x60]);
        assert_eq!(r[0], 0x60, "entry {s}");
    }
    assert_eq!(
        sdo(&mut d, 0, [0x2F, 0x01, 0x1A, 0x00, 3, 0, 0, 0]),
        [0x80, 0x01, 0x1A, 0x00, 0x42, 0x00, 0x04, 0x06]
    );
    // The full CST remap goes through.
    remap(&mut d);
}

#[test]
fn the_state_machine_walk_with_fault_and_torque_only_when_enabled() {
    let mut d = drive();
    // Power-up done: switch on disabled (mask 0x4F → 0x40), remote (bit 9).
    let sw = statusword(&mut d);
    assert!(is(sw, 0x4F, 0x40) && sw & 0x0200 != 0, "{sw:#06x}");
    remap(&mut d);
    sdo(&mut d, 0, [0x2F, 0x60, 0x60, 0x00, 0x0A, 0, 0, 0]);
    // Before NMT start an RPDO is ignored.
    assert_eq!(rpdo(&mut d, 0, 0x06, 0), Cia402Effect::Ignored);
    // NMT to another node does nothing; to all nodes (0) it starts this one.
    let other = frame(0x000, &[0x01, 9]);
    assert_eq!(
        d.on_frame(&other, 0, DELAY, &JointReading::default()),
        Cia402Effect::NotMine
    );
    assert!(!d.active());
    nmt(&mut d, 0x01, 0);
    assert!(d.active());

    // Shutdown → ready to switch on 0x0231; switch on → 0x0233; enable → 0x0237.
    let t = 1_000_000;
    let walk = [
        (0x06, 0x0231, 0x21),
        (0x07, 0x0233, 0x23),
        (0x0F, 0x0237, 0x27),
    ];
    for (cw, want, pattern) in walk {
        // 400 ‰ of 2.5 N·m = 1 N·m at the drive.
        assert_eq!(rpdo(&mut d, t, cw, 400), Cia402Effect::Rpdo);
        let sw = d.statusword();
        assert!(is(sw, 0x6F, pattern), "{sw:#06x}");
        assert_eq!(sw, want);
        let tau = d.joint_torque(t);
        if cw == 0x0F {
            // τ_joint = direction · gear · τ_m = −1 · 2 · 1 N·m.
            assert!((tau + 2.0).abs() < 1e-12, "{tau}");
        } else {
            assert_eq!(tau, 0.0, "no torque before operation enabled ({sw:#06x})");
        }
    }

    // SYNC → TPDO1 (statusword + position) then TPDO2 (velocity + torque) after the delay.
    // Joint q = 0.1 − π/4 → drive −1 · 2 · (−π/4) = π/2 rad = 1024 increments; q̇ = −π →
    // 2π rad/s = 4096 increments/s; joint torque 1 N·m → −0.5 N·m = −200 ‰ = 0xFF38.
    let reading = JointReading {
        position: 0.1 - std::f64::consts::FRAC_PI_4,
        velocity: -std::f64::consts::PI,
        torque: 1.0,
    };
    assert_eq!(
        d.on_frame(&frame(0x080, &[]), t, DELAY, &reading),
        Cia402Effect::Sync
    );
    assert_eq!(d.pop_due(t + DELAY - 1, &reading), None);
    let t1 = d.pop_due(t + DELAY, &reading).unwrap();
    let t2 = d.pop_due(t + DELAY, &reading).unwrap();
    assert_eq!(d.pop_due(t + DELAY, &reading), None, "two TPDOs per SYNC");
    assert_eq!(
        (t1.id(), t1.data()),
        (0x183, &[0x37, 0x02, 0x00, 0x04, 0x00, 0x00][..])
    );
    assert_eq!(
        (t2.id(), t2.data()),
        (0x283, &[0x00, 0x10, 0x00, 0x00, 0x38, 0xFF][..])
    );

    // A fault (over-current 0x2310): EMCY 0x083 [code, register 0x01, 0 …], statusword
    // fault (mask 0x4F → 0x08), zero torque though the RPDO says enable.
    let tf = t + 1_000_000;
    d.raise_fault(0x2310, tf);
    let e = d.pop_due(tf, &reading).unwrap();
    assert_eq!(
        (e.id(), e.data()),
        (0x083, &[0x10, 0x23, 0x01, 0, 0, 0, 0, 0][..])
    );
    assert_eq!(rpdo(&mut d, tf, 0x0F, 400), Cia402Effect::Rpdo);
    let sw = d.statusword();
    assert!(is(sw, 0x4F, 0x08), "{sw:#06x}");
    assert_eq!(d.joint_torque(tf), 0.0);
    // Fault reset (rising edge of bit 7) fails while the cause is present ...
    rpdo(&mut d, tf, 0x00, 0);
    rpdo(&mut d, tf, 0x80, 0);
    assert!(is(d.statusword(), 0x4F, 0x08));
    // ... and succeeds once it is gone: switch on disabled, EMCY 0x0000 (error reset).
    d.clear_fault();
    rpdo(&mut d, tf, 0x00, 0);
    rpdo(&mut d, tf, 0x80, 0);
    assert!(is(d.statusword(), 0x4F, 0x40), "{:#06x}", d.statusword());
    let e = d.pop_due(tf, &reading).unwrap();
    assert_eq!((e.id(), e.data()), (0x083, &[0, 0, 0, 0, 0, 0, 0, 0][..]));
    // Up again: shutdown, enable (3 + 4 at once).
    rpdo(&mut d, tf, 0x06, 0);
    rpdo(&mut d, tf, 0x0F, -400);
    assert_eq!(d.statusword(), 0x0237);
    assert!((d.joint_torque(tf) - 2.0).abs() < 1e-12);
    // Quick stop (0x02) stops the torque.
    rpdo(&mut d, tf, 0x02, -400);
    assert_eq!(d.joint_torque(tf), 0.0);
    assert!(!is(d.statusword(), 0x6F, 0x27));
}

#[test]
fn the_rpdo_deadline_the_host_sets_faults_an_enabled_drive_that_gets_no_rpdo() {
    let mut d = drive();
    set_rpdo_deadline(&mut d, 20);
    // Read back: 4B 00 14 05 14 00 (2 bytes), and sub 0 says sub 5 exists.
    assert_eq!(
        sdo(&mut d, 0, [0x40, 0x00, 0x14, 0x05, 0, 0, 0, 0]),
        [0x4B, 0x00, 0x14, 0x05, 0x14, 0x00, 0, 0]
    );
    assert_eq!(sdo(&mut d, 0, [0x40, 0x00, 0x14, 0x00, 0, 0, 0, 0])[4], 5);
    let t = 5_000_000;
    enabled(&mut d, t);
    assert!(
        (d.joint_torque(t + WATCHDOG) + 1.0).abs() < 1e-12,
        "held until the watchdog"
    );
    let r = JointReading::default();
    d.tick(t + WATCHDOG);
    assert_eq!(d.pop_due(t + WATCHDOG, &r), None, "not yet expired");
    assert_eq!(d.next_due(), Some(t + WATCHDOG + 1));
    d.tick(t + WATCHDOG + 1);
    assert_eq!(d.joint_torque(t + WATCHDOG + 1), 0.0);
    assert!(is(d.statusword(), 0x4F, 0x08));
    // EMCY 0x8250 (RPDO time-out), error register generic + communication (0x11).
    let e = d.pop_due(t + WATCHDOG + 1, &r).unwrap();
    assert_eq!(
        (e.id(), e.data()),
        (0x083, &[0x50, 0x82, 0x11, 0, 0, 0, 0, 0][..])
    );
    // RPDOs again: the cause is gone, a fault reset clears it.
    let t2 = t + 2 * WATCHDOG;
    rpdo(&mut d, t2, 0x00, 0);
    rpdo(&mut d, t2, 0x80, 0);
    assert!(is(d.statusword(), 0x4F, 0x40));
    // NMT stop while enabled disables the drive.
    rpdo(&mut d, t2, 0x06, 0);
    rpdo(&mut d, t2, 0x0F, 200);
    nmt(&mut d, 0x02, NODE);
    assert_eq!(d.joint_torque(t2), 0.0);
    assert!(is(d.statusword(), 0x4F, 0x40));
    // Reset node: boot-up message 0x703 [0x00], default map again.
    nmt(&mut d, 0x81, NODE);
    let b = d.pop_due(DELAY, &r).unwrap();
    assert_eq!((b.id(), b.data()), (0x703, &[0x00][..]));
}

#[test]
fn out_of_the_box_a_drive_keeps_its_last_command_when_the_host_goes_silent() {
    // What the host must fix at start-up: a real drive has no deadline until it is set.
    let mut d = drive();
    let t = 5_000_000;
    enabled(&mut d, t);
    let later = t + 1_000_000_000;
    d.tick(later);
    assert!((d.joint_torque(later) + 1.0).abs() < 1e-12, "held for 1 s");
    assert!(is(d.statusword(), 0x6F, 0x27), "still operation enabled");
    assert_eq!(d.next_due(), None, "nothing armed");
}

#[test]
fn the_heartbeat_consumer_faults_the_drive_once_the_watched_heartbeat_stops() {
    let mut d = drive();
    let r = JointReading::default();
    // 0x1016:01 = node 127, 50 ms, as CODESYS writes it: 23 16 10 01 32 00 7f 00.
    assert_eq!(
        sdo(&mut d, 0, [0x23, 0x16, 0x10, 0x01, 0x32, 0x00, 0x7F, 0x00]),
        ack(0x1016, 1)
    );
    assert_eq!(
        sdo(&mut d, 0, [0x40, 0x16, 0x10, 0x01, 0, 0, 0, 0]),
        [0x43, 0x16, 0x10, 0x01, 0x32, 0x00, 0x7F, 0x00]
    );
    let t = 5_000_000;
    enabled(&mut d, t);
    // Not armed before the first heartbeat (CiA 301).
    d.tick(t + 200_000_000);
    assert!(is(d.statusword(), 0x6F, 0x27));
    // The host's heartbeat 0x77F [05] arms it; a heartbeat of another node does not count.
    let hb = t + 200_000_000;
    assert_eq!(
        d.on_frame(&frame(0x77F, &[0x05]), hb, DELAY, &r),
        Cia402Effect::Heartbeat
    );
    assert_eq!(
        d.on_frame(&frame(0x77E, &[0x05]), hb + 40_000_000, DELAY, &r),
        Cia402Effect::NotMine
    );
    // RPDOs keep coming (no RPDO deadline set): only the heartbeat is missing.
    rpdo(&mut d, hb + 50_000_000, 0x0F, 200);
    d.tick(hb + 50_000_000);
    assert!(is(d.statusword(), 0x6F, 0x27), "not yet expired");
    assert_eq!(d.next_due(), Some(hb + 50_000_001));
    d.tick(hb + 50_000_001);
    assert_eq!(d.joint_torque(hb + 50_000_001), 0.0);
    assert!(is(d.statusword(), 0x4F, 0x08), "fault");
    // EMCY 0x8130 (heartbeat error), error register generic + communication.
    let e = d.pop_due(hb + 50_000_001, &r).unwrap();
    assert_eq!(
        (e.id(), e.data()),
        (0x083, &[0x30, 0x81, 0x11, 0, 0, 0, 0, 0][..])
    );
}

#[test]
fn the_abort_connection_option_code_chooses_the_reaction() {
    let r = JointReading::default();
    let t = 5_000_000;
    let late = t + WATCHDOG + 1;
    // 0x6007 = 2 (2B 07 60 00 02 00): disable voltage → switch on disabled.
    let mut d = drive();
    set_rpdo_deadline(&mut d, 20);
    assert_eq!(
        sdo(&mut d, 0, [0x2B, 0x07, 0x60, 0x00, 0x02, 0x00, 0, 0]),
        ack(0x6007, 0)
    );
    enabled(&mut d, t);
    d.tick(late);
    assert_eq!(d.joint_torque(late), 0.0);
    assert!(is(d.statusword(), 0x4F, 0x40), "{:#06x}", d.statusword());
    let e = d.pop_due(late, &r).unwrap();
    assert_eq!(&e.data()[..2], &[0x50, 0x82]);
    // 3: quick stop → no torque, then switch on disabled.
    let mut d = drive();
    set_rpdo_deadline(&mut d, 20);
    sdo(&mut d, 0, [0x2B, 0x07, 0x60, 0x00, 0x03, 0x00, 0, 0]);
    enabled(&mut d, t);
    d.tick(late);
    assert_eq!(d.joint_torque(late), 0.0);
    assert!(!is(d.statusword(), 0x6F, 0x27));
    // 0: no action — the drive keeps the torque (what the host must never configure).
    let mut d = drive();
    set_rpdo_deadline(&mut d, 20);
    sdo(&mut d, 0, [0x2B, 0x07, 0x60, 0x00, 0x00, 0x00, 0, 0]);
    enabled(&mut d, t);
    d.tick(late);
    assert!((d.joint_torque(late) + 1.0).abs() < 1e-12);
    // Out of range (7): abort 0609 0030 (value range exceeded).
    assert_eq!(
        sdo(&mut d, 0, [0x2B, 0x07, 0x60, 0x00, 0x07, 0x00, 0, 0]),
        [0x80, 0x07, 0x60, 0x00, 0x30, 0x00, 0x09, 0x06]
    );
}

#[test]
fn a_deadline_below_the_floor_is_stretched_to_it() {
    let mut d = drive_with_floor(40_000_000);
    set_rpdo_deadline(&mut d, 20);
    let t = 5_000_000;
    enabled(&mut d, t);
    d.tick(t + 30_000_000);
    assert!(is(d.statusword(), 0x6F, 0x27), "20 ms is stretched to 40");
    d.tick(t + 40_000_001);
    assert!(is(d.statusword(), 0x4F, 0x08));
}
