//! The reply checks against an analytic joint trajectory: a walking-like swing with
//! impacts (velocity steps at continuous position, as at heel strike) is believed
//! throughout; forged streams, jumps and garbage are rejected, named and counted, and no
//! reading can move the damping velocity away from the true one.

use proptest::prelude::*;
use stance_can_io::plausibility::{ReplyChecker, ReplyRejection};
use stance_config::ReplyChecks;

const DT: f64 = 0.001;

fn checker() -> ReplyChecker {
    ReplyChecker::new(stance_can_io::setup::plausibility(
        &ReplyChecks::default(),
        [(-0.05, 2.15), (-0.56, 0.38)],
        1_000_000,
        3,
    ))
}

/// A small deterministic noise source (LCG), roughly uniform in [−1, 1].
struct Noise(u64);
impl Noise {
    fn next(&mut self) -> f64 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 2.0 - 1.0
    }
}

/// The true knee: 0.6 + 0.5 sin(2π 1.5 t) rad, plus a velocity step of ∓9 rad/s decaying
/// over 30 ms every second, alternating in sign (a heel strike: the velocity jumps, the
/// position does not). Returns (position, velocity) at cycle k, exact.
fn truth(k: u64) -> (f64, f64) {
    truth_at(k as f64 * DT)
}

/// [`truth`] at time `t` (s).
fn truth_at(t: f64) -> (f64, f64) {
    let w = 2.0 * std::f64::consts::PI * 1.5;
    let mut q = 0.6 + 0.5 * (w * t).sin();
    let mut v = 0.5 * w * (w * t).cos();
    // Impact part: v_i(t) = −9 e^{−(t − n)/0.03} after each whole second n ≥ 1.
    let n = t.floor();
    if n >= 1.0 {
        let s = t - n;
        let tau = 0.03;
        let odd = (n as u64) % 2 == 1;
        let sign = if odd { -1.0 } else { 1.0 };
        v += sign * 9.0 * (-s / tau).exp();
        q += sign * 9.0 * tau * (1.0 - (-s / tau).exp());
        // The earlier impacts' displacement: they cancel in pairs.
        if !odd {
            q -= 9.0 * tau;
        }
    }
    (q, v)
}

/// A reading as a drive reports it: 14-bit position, 0.01 rad/s velocity noise.
fn reading(k: u64, noise: &mut Noise) -> (f64, f64) {
    let (q, v) = truth(k);
    let lsb = std::f64::consts::TAU / 16384.0;
    ((q / lsb).round() * lsb, v + 0.01 * noise.next())
}

#[test]
fn a_walking_joint_with_heel_strike_impacts_is_believed_throughout() {
    let mut c = checker();
    let mut noise = Noise(7);
    for k in 0..10_000 {
        let (q, v) = reading(k, &mut noise);
        assert_eq!(c.check(0, k, q, v), Ok(()), "cycle {k}: q {q}, v {v}");
        assert_eq!(c.end_cycle(k), [false, false]);
    }
    assert_eq!(c.counts(0).total(), 0);
}

/// The loop stalls (the host took the CPU) every 50 cycles for 2–8 ms, while the joint
/// walks on in real time: the reading of the next cycle (one cycle of count later) is
/// believed when checked at the times the commands went out, as can-io's real-time loop
/// does. With the cycle count alone the same readings are rejected.
#[test]
fn a_joint_that_moved_through_a_host_stall_is_believed_at_the_measured_time() {
    let mut noise = Noise(11);
    let lsb = std::f64::consts::TAU / 16384.0;
    let mut t = 0.0;
    let mut timed = checker();
    let mut counted = checker();
    let mut counted_rejections = 0;
    for k in 0..5_000u64 {
        let (q, v) = truth_at(t);
        let (q, v) = ((q / lsb).round() * lsb, v + 0.01 * noise.next());
        assert_eq!(timed.check_at(0, k, t, q, v), Ok(()), "cycle {k} at {t} s");
        timed.end_cycle(k);
        counted_rejections += u32::from(counted.check(0, k, q, v).is_err());
        counted.end_cycle(k);
        t += if k % 50 == 49 {
            0.002 + 0.006 * (0.5 + 0.5 * noise.next())
        } else {
            DT
        };
    }
    assert_eq!(timed.counts(0).total(), 0);
    assert!(
        counted_rejections > 20,
        "the cycle count alone rejected {counted_rejections}"
    );
    // Each stall was counted as a widened check.
    assert!(timed.retimed() >= 99, "{} retimed checks", timed.retimed());
}

/// After a stall longer than `MAX_MEASURED_SPAN` periods the checks widen no further: a
/// reading 0.5 rad away 50 ms later is a jump (10 ms at 20 rad/s allow 0.2 rad).
#[test]
fn a_long_stall_widens_the_checks_only_so_far() {
    let mut c = checker();
    assert_eq!(c.check_at(0, 0, 0.0, 0.6, 10.0), Ok(()));
    assert_eq!(c.check_at(0, 1, 0.001, 0.61, 10.0), Ok(()));
    assert_eq!(
        c.check_at(0, 2, 0.051, 1.11, 10.0),
        Err(ReplyRejection::PositionJump)
    );
}

/// A jump that only a stall would explain is still rejected when no time passed: the
/// measured span widens the check only as far as the time between the readings.
#[test]
fn a_jump_without_the_time_for_it_is_still_rejected() {
    let mut c = checker();
    let (q0, v0) = (0.6, 3.0);
    assert_eq!(c.check_at(0, 0, 0.0, q0, v0), Ok(()));
    assert_eq!(c.check_at(0, 1, 0.001, q0 + 0.003, v0), Ok(()));
    // 5 ms of motion at 3 rad/s (15 mrad) one cycle later, 1 ms later: rejected.
    assert!(c.check_at(0, 2, 0.002, q0 + 0.003 + 0.015, v0).is_err());
    // The same 5 ms later: believed.
    let mut c = checker();
    assert_eq!(c.check_at(0, 0, 0.0, q0, v0), Ok(()));
    assert_eq!(c.check_at(0, 1, 0.001, q0 + 0.003, v0), Ok(()));
    assert_eq!(c.check_at(0, 2, 0.006, q0 + 0.003 + 0.015, v0), Ok(()));
    // A joint at 6 rad/s that did not move over a stall disagrees with its velocity.
    let mut c = checker();
    assert_eq!(c.check_at(0, 0, 0.0, q0, 6.0), Ok(()));
    assert_eq!(c.check_at(0, 1, 0.001, q0 + 0.006, 6.0), Ok(()));
    assert_eq!(
        c.check_at(0, 2, 0.006, q0 + 0.006, 6.0),
        Err(ReplyRejection::VelocityMismatch)
    );
}

#[test]
fn a_second_sender_on_the_id_is_rejected_and_named_and_the_drive_recovers_after_it_stops() {
    let mut c = checker();
    let mut noise = Noise(3);
    let mut first_implausible = None;
    for k in 0..400u64 {
        let (q, v) = reading(k, &mut noise);
        let forging = (100..200).contains(&k);
        // The forger answers first on odd cycles and second on even ones, 0.5 rad away.
        if forging && k % 2 == 1 {
            assert_eq!(c.check(0, k, q + 0.5, v), Err(ReplyRejection::PositionJump));
        }
        let believed = c.check(0, k, q, v);
        assert!(
            believed.is_ok(),
            "cycle {k}: the true reading was not believed: {believed:?}"
        );
        if forging && k % 2 == 0 {
            assert_eq!(c.check(0, k, q - 0.5, 0.0), Err(ReplyRejection::Duplicate));
        }
        let flags = c.end_cycle(k);
        if flags[0] && first_implausible.is_none() {
            first_implausible = Some(k);
        }
        if k >= 300 {
            assert!(
                !flags[0],
                "cycle {k}: still implausible 100 cycles after the forger stopped"
            );
        }
    }
    // Five rejections (the limit) in the first five forged cycles.
    assert_eq!(first_implausible, Some(104));
    let n = c.counts(0);
    assert_eq!(n.total(), 100);
    assert_eq!(n.by_reason[ReplyRejection::Duplicate.index()], 50);
    assert_eq!(n.by_reason[ReplyRejection::PositionJump.index()], 50);
    assert_eq!(n.implausible_entries, 1);
}

#[test]
fn each_kind_of_bad_reading_is_rejected_with_its_reason() {
    let mut c = checker();
    // The very first reading is believed in range.
    assert_eq!(c.check(0, 0, 0.99, 10.0), Ok(()));
    assert_eq!(c.check(0, 1, 1.0, 10.0), Ok(()));
    c.end_cycle(1);
    // Outside the range widened by 0.3 rad, or faster than 20 rad/s, or not finite.
    assert_eq!(c.check(0, 2, 2.6, 0.5), Err(ReplyRejection::OutOfRange));
    assert_eq!(c.check(0, 2, 1.0, 25.0), Err(ReplyRejection::OutOfRange));
    assert_eq!(
        c.check(0, 2, f64::NAN, 0.5),
        Err(ReplyRejection::OutOfRange)
    );
    // 0.1 rad in 1 ms is 100 rad/s.
    assert_eq!(c.check(0, 2, 1.1, 10.0), Err(ReplyRejection::PositionJump));
    // 10 → −15 rad/s in 1 ms is over 20 000 rad/s² (+ 1 rad/s of noise).
    assert_eq!(c.check(0, 2, 1.0, -15.0), Err(ReplyRejection::VelocityJump));
    // Velocity 10 rad/s while the position moved at 0.5 rad/s.
    assert_eq!(
        c.check(0, 2, 1.0005, 10.0),
        Err(ReplyRejection::VelocityMismatch)
    );
    assert_eq!(c.check(0, 2, 1.01, 10.0), Ok(()));
    // A second answer in the same cycle, however plausible.
    assert_eq!(c.check(0, 2, 1.01, 10.0), Err(ReplyRejection::Duplicate));
    assert_eq!(c.counts(0).total(), 7);
    // After a gap longer than lost_after (3 cycles) a reading far away is only a candidate;
    // one that contradicts it drops it; two that agree anchor the new reference.
    assert_eq!(c.check(0, 10, 1.8, -2.0), Err(ReplyRejection::Unconfirmed));
    assert_eq!(c.check(0, 11, 0.3, 1.0), Err(ReplyRejection::PositionJump));
    assert_eq!(c.check(0, 12, 0.301, 1.0), Err(ReplyRejection::Unconfirmed));
    assert_eq!(c.check(0, 13, 0.302, 1.0), Ok(()));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Garbage (any position the codec can carry, any velocity) before or after the true
    /// reply, on a random share of cycles: the damping velocity is never more over the
    /// largest true |q̇| of the cycles it spans than one believed reading can move it: a
    /// position off by at most q̇_max dt + position tolerance, over the shortest span
    /// (MIN_RATE_SPAN cycles): (20 · 0.001 + 0.001) / 0.004 = 5.25 rad/s. (Over 2 000 cases
    /// the worst seen was 2.5 rad/s.)
    #[test]
    fn garbage_never_moves_the_damping_velocity_far_from_the_truth(
        seed in 1u64..u64::MAX,
        share in 0.05f64..1.0,
    ) {
        let mut c = checker();
        let mut noise = Noise(seed);
        let mut garbage = Noise(seed ^ 0x9E37_79B9_7F4A_7C15);
        let mut worst: f64 = 0.0;
        for k in 0..3_000u64 {
            let (q, v) = reading(k, &mut noise);
            let junk = (garbage.next() + 1.0) * 0.5 < share;
            let g = (12.5 * garbage.next(), 50.0 * garbage.next());
            let before = garbage.next() > 0.0;
            if junk && before {
                let _ = c.check(0, k, g.0, g.1);
            }
            let _ = c.check(0, k, q, v);
            if junk && !before {
                let _ = c.check(0, k, g.0, g.1);
            }
            c.end_cycle(k);
            if k > 10
                && let Some(vd) = c.damping_velocity(0, k)
            {
                let peak = (k - 10..=k).map(|i| truth(i).1.abs()).fold(0.0, f64::max);
                worst = worst.max(vd.abs() - peak);
            }
        }
        let d = ReplyChecks::default();
        let bound = (d.max_velocity[0] * DT + d.position_tolerance)
            / (stance_can_io::plausibility::MIN_RATE_SPAN as f64 * DT);
        prop_assert!(worst <= bound, "damping velocity {worst} rad/s over the true peak (bound {bound})");
    }
}
