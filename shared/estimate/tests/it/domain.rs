//! Domain hysteresis, confirmation and dwell.

use stance_estimate::DomainConfig;
use stance_estimate::domain::DomainDetector;
use stance_msgs::Domain;

/// A deterministic pseudo-random sequence in [−1, 1) (xorshift).
fn noise(state: &mut u64) -> f64 {
    *state ^= *state << 13;
    *state ^= *state >> 7;
    *state ^= *state << 17;
    (*state >> 11) as f64 / (1u64 << 52) as f64 - 1.0
}

#[test]
fn noisy_load_around_a_threshold_does_not_chatter() {
    let cfg = DomainConfig::default(); // on 60 N, off 30 N
    let mut d = DomainDetector::default();
    let mut rng = 0x1234_5678_9abc_def0;
    // Start in stance, then hover around the swing-off threshold with ±12 N of noise
    // (smaller than the 30 N band): after the first drop below 30 N the domain is swing and
    // must stay swing even though the load crosses 30 N hundreds of times.
    d.step(&cfg, Some(500.0), 0.0);
    let mut switches = 0;
    let mut crossings = 0;
    let mut prev = 500.0;
    for k in 1..5000 {
        let t = k as f64 * 1e-3;
        let load = 30.0 + 12.0 * noise(&mut rng);
        if (load - 30.0) * (prev - 30.0) < 0.0 {
            crossings += 1;
        }
        prev = load;
        if d.step(&cfg, Some(load), t).switched {
            switches += 1;
        }
    }
    assert!(
        crossings > 500,
        "the test load must cross the threshold often ({crossings})"
    );
    assert_eq!(switches, 1, "one stance → swing switch, no chattering");
    assert_eq!(d.domain(), Domain::Swing);
}

#[test]
fn noise_wider_than_the_band_switches_at_most_once_per_dwell() {
    // Without confirmation: the dwell alone bounds the switching.
    let cfg = DomainConfig {
        stance_confirm: 0.0,
        swing_confirm: 0.0,
        ..DomainConfig::default()
    };
    let mut d = DomainDetector::default();
    let mut rng = 42;
    let mut last_switch = f64::NEG_INFINITY;
    let mut switches = 0;
    for k in 0..10_000 {
        let t = k as f64 * 1e-3;
        let load = 45.0 + 40.0 * noise(&mut rng);
        let s = d.step(&cfg, Some(load), t);
        if s.switched && k > 0 {
            assert!(
                t - last_switch >= cfg.min_dwell - 1e-12,
                "switch after {} s",
                t - last_switch
            );
            last_switch = t;
            switches += 1;
        } else if s.switched {
            last_switch = t;
        }
    }
    assert!(switches > 10, "wide noise does switch ({switches})");
}

#[test]
fn switches_after_the_configured_dwell() {
    let cfg = DomainConfig {
        stance_on: 100.0,
        swing_off: 50.0,
        min_dwell: 0.1,
        stance_confirm: 0.0,
        swing_confirm: 0.0,
        invalid_hold: 0.0,
    };
    let mut d = DomainDetector::default();
    // Unknown → stance at once on a clear load (no confirmation asked).
    let s = d.step(&cfg, Some(600.0), 0.0);
    assert_eq!((s.domain, s.switched, s.cycles), (Domain::Stance, true, 1));
    // Unloaded at 20 ms: held in stance until 100 ms after the switch.
    let mut switched_at = None;
    for k in 1..200 {
        let t = k as f64 * 1e-3;
        let load = if t >= 0.02 { 0.0 } else { 600.0 };
        let s = d.step(&cfg, Some(load), t);
        if s.switched {
            switched_at = Some(t);
            break;
        }
        assert_eq!(s.domain, Domain::Stance);
        assert_eq!(s.cycles, k as u32 + 1);
    }
    assert!((switched_at.unwrap() - 0.1).abs() < 1e-9);
    // No valid load: unknown.
    assert_eq!(d.step(&cfg, None, 0.2).domain, Domain::Unknown);
    assert_eq!(d.step(&cfg, Some(f64::NAN), 0.201).domain, Domain::Unknown);
    // In the band 2 ms after the swing was lost: the swing resumed (that load would not
    // have ended it; `a_load_back_soon_after_a_loss_resumes_the_domain_it_ended`).
    assert_eq!(d.step(&cfg, Some(75.0), 0.202).domain, Domain::Swing);
    // In the band from start-up's unknown: stays unknown.
    let mut d = DomainDetector::default();
    assert_eq!(d.step(&cfg, Some(75.0), 0.0).domain, Domain::Unknown);
}

/// The default thresholds (on 60 N, off 30 N, 80 ms dwell) with a confirmation of 4 ms into
/// stance and 10 ms into swing, stepped at 1 kHz from `from_ms`; returns the time of the
/// first switch after `from_ms` and the flickers counted.
fn run(
    d: &mut DomainDetector,
    load: impl Fn(u32) -> f64,
    from_ms: u32,
    to_ms: u32,
) -> (Option<u32>, u32) {
    let cfg = DomainConfig {
        stance_confirm: 0.004,
        swing_confirm: 0.01,
        ..DomainConfig::default()
    };
    let mut flickers = 0;
    for k in from_ms..to_ms {
        let s = d.step(&cfg, Some(load(k)), k as f64 * 1e-3);
        flickers += u32::from(s.flicker);
        if s.switched {
            return (Some(k), flickers);
        }
    }
    (None, flickers)
}

/// A detector in stance since t = 0 (confirmed at 4 ms).
fn in_stance() -> DomainDetector {
    let mut d = DomainDetector::default();
    assert_eq!(run(&mut d, |_| 600.0, 0, 20), (Some(4), 0));
    assert_eq!(d.domain(), Domain::Stance);
    d
}

#[test]
fn one_zero_sample_of_a_loaded_leg_is_not_toe_off() {
    // Long after the dwell, a loaded leg reads 0 N once (a dropped frame decoded as zeros),
    // then once a second later for 9 samples: both are flickers, stance holds.
    let mut d = in_stance();
    let load = |k: u32| match k {
        500 | 1500..=1508 => 0.0,
        _ => 600.0,
    };
    assert_eq!(run(&mut d, load, 20, 3000), (None, 2));
    assert_eq!(d.domain(), Domain::Stance);
}

#[test]
fn a_load_that_jumps_low_and_stays_is_swing_exactly_the_confirmation_later() {
    // The leg's load drops from 600 N to 5 N in one sample at 500 ms: swing is confirmed 10
    // samples on, at 510 ms; a dip to 20 N before (at 300 ms) and back is a flicker and does
    // not start the confirmation clock.
    let mut d = in_stance();
    let load = |k: u32| match k {
        300 => 20.0,
        k if k >= 500 => 5.0,
        _ => 600.0,
    };
    assert_eq!(run(&mut d, load, 20, 1000), (Some(510), 1));
    assert_eq!(d.domain(), Domain::Swing);
}

#[test]
fn a_load_that_comes_down_through_the_band_is_swing_at_once() {
    // A toe-off: the load passes 45 N on its way down and is below 30 N at 502 ms: swing
    // then, without waiting (a real unloading must not be delayed).
    let mut d = in_stance();
    let load = |k: u32| match k {
        500 => 100.0,
        501 => 45.0,
        k if k >= 502 => 20.0,
        _ => 600.0,
    };
    assert_eq!(run(&mut d, load, 20, 1000), (Some(502), 0));
    // A jump broken by a sample in the band: the jump is a flicker, and the next low sample
    // comes from the band.
    let mut d = in_stance();
    let load = |k: u32| match k {
        500..=505 => 5.0,
        506 => 40.0,
        k if k >= 507 => 5.0,
        _ => 600.0,
    };
    assert_eq!(run(&mut d, load, 20, 1000), (Some(507), 1));
}

#[test]
fn a_spike_in_swing_is_not_a_heel_strike() {
    let mut d = in_stance();
    // Unloaded from 20 ms: confirmed at 30 ms, switched when stance has lasted 80 ms.
    assert_eq!(run(&mut d, |_| 0.0, 20, 200), (Some(84), 0));
    assert_eq!(d.domain(), Domain::Swing);
    // Spikes of 1–3 samples over 60 N in swing: ignored and counted; then a real heel
    // strike at 700 ms is stance 4 ms later.
    let load = |k: u32| match k {
        300 => 900.0,
        400..=401 => 200.0,
        450..=452 => 70.0,
        k if k >= 700 => 600.0,
        _ => 0.0,
    };
    assert_eq!(run(&mut d, load, 85, 1000), (Some(704), 3));
    assert_eq!(d.domain(), Domain::Stance);
}

#[test]
fn a_confirmed_crossing_still_waits_for_the_dwell() {
    // Unloaded 16 ms into stance: confirmed at 30 ms, but stance (entered at 4 ms) lasts its
    // 80 ms dwell.
    let mut d = in_stance();
    let load = |k: u32| if k >= 20 { 0.0 } else { 600.0 };
    assert_eq!(run(&mut d, load, 20, 200), (Some(84), 0));
}

#[test]
fn without_confirmation_one_sample_switches_as_before() {
    let cfg = DomainConfig {
        stance_confirm: 0.0,
        swing_confirm: 0.0,
        ..DomainConfig::default()
    };
    let mut d = DomainDetector::default();
    assert!(d.step(&cfg, Some(600.0), 0.0).switched);
    let s = d.step(&cfg, Some(0.0), 0.5);
    assert_eq!(
        (s.domain, s.switched, s.flicker),
        (Domain::Swing, true, false)
    );
}

#[test]
fn without_the_hold_invalid_contact_is_unknown_at_once_and_a_pending_crossing_starts_over() {
    let mut d = in_stance();
    let cfg = DomainConfig {
        stance_confirm: 0.004,
        swing_confirm: 0.01,
        invalid_hold: 0.0,
        ..DomainConfig::default()
    };
    for k in 200..205 {
        assert_eq!(
            d.step(&cfg, Some(0.0), k as f64 * 1e-3).domain,
            Domain::Stance
        );
    }
    assert_eq!(d.step(&cfg, None, 0.205).domain, Domain::Unknown);
    // The load back at once resumes stance; the crossing pending since 200 ms is dropped
    // and confirmed afresh from 206 ms: swing 10 ms later.
    assert_eq!(run(&mut d, |_| 0.0, 206, 300), (Some(216), 0));
    assert_eq!(d.domain(), Domain::Swing);
}

#[test]
fn invalid_contact_holds_the_domain_for_the_hold_then_is_unknown() {
    let cfg = DomainConfig::default(); // hold 5 ms
    let mut d = in_stance(); // 600 N up to 19 ms
    for k in 20..200 {
        d.step(&cfg, Some(600.0), k as f64 * 1e-3);
    }
    let before = d.step(&cfg, Some(600.0), 0.2).cycles;
    // 201..=205 ms: invalid, within 5 ms of the last valid load: held, counted on.
    for (i, k) in (201..=205).enumerate() {
        let s = d.step(&cfg, None, k as f64 * 1e-3);
        assert_eq!(
            (s.domain, s.switched, s.held, s.cycles),
            (Domain::Stance, false, true, before + 1 + i as u32),
            "{k} ms"
        );
    }
    // 206 ms: 6 ms after it, Unknown.
    let s = d.step(&cfg, None, 0.206);
    assert_eq!(
        (s.domain, s.switched, s.held),
        (Domain::Unknown, true, false)
    );
}

#[test]
fn a_load_back_inside_the_hold_goes_on_as_if_nothing_was_lost() {
    let cfg = DomainConfig::default();
    let mut d = in_stance();
    for k in 20..300 {
        d.step(&cfg, Some(600.0), k as f64 * 1e-3);
    }
    assert!(d.step(&cfg, None, 0.3).held);
    // The load came back: the stance goes on, with no confirmation to wait for and the
    // cycle count unbroken.
    let s = d.step(&cfg, Some(600.0), 0.301);
    assert_eq!(
        (s.domain, s.switched, s.held, s.cycles),
        (Domain::Stance, false, false, 302 - 19)
    );
    // A toe-off through the band right after is swing at once, as without the gap.
    let s = d.step(&cfg, Some(45.0), 0.302);
    assert_eq!(s.domain, Domain::Stance);
    let s = d.step(&cfg, Some(20.0), 0.303);
    assert_eq!((s.domain, s.switched), (Domain::Swing, true));
}

#[test]
fn a_crossing_waits_its_confirmation_across_the_hold() {
    let cfg = DomainConfig::default(); // swing confirmation 10 ms
    let mut d = in_stance();
    for k in 20..300 {
        d.step(&cfg, Some(600.0), k as f64 * 1e-3);
    }
    // A load that jumped to 0 N at 300 ms (a pending swing), then invalid at 301 ms: the
    // gap takes nothing and drops nothing; the crossing is confirmed 10 ms after 300 ms.
    assert_eq!(d.step(&cfg, Some(0.0), 0.300).domain, Domain::Stance);
    assert!(d.step(&cfg, None, 0.301).held);
    for k in 302..310 {
        let s = d.step(&cfg, Some(0.0), k as f64 * 1e-3);
        assert_eq!(s.domain, Domain::Stance, "{k} ms");
    }
    let s = d.step(&cfg, Some(0.0), 0.310);
    assert_eq!((s.domain, s.switched), (Domain::Swing, true));
    // A load that is low after a gap in a loaded stance jumped from the last valid one:
    // confirmed 10 ms after it came back, never at once.
    let mut d = in_stance();
    for k in 20..300 {
        d.step(&cfg, Some(600.0), k as f64 * 1e-3);
    }
    assert!(d.step(&cfg, None, 0.300).held);
    for k in 301..311 {
        assert_eq!(
            d.step(&cfg, Some(20.0), k as f64 * 1e-3).domain,
            Domain::Stance,
            "{k} ms"
        );
    }
    assert_eq!(d.step(&cfg, Some(20.0), 0.311).domain, Domain::Swing);
}

#[test]
fn at_start_up_invalid_contact_is_unknown() {
    let cfg = DomainConfig::default();
    let mut d = DomainDetector::default();
    let s = d.step(&cfg, None, 0.0);
    assert_eq!((s.domain, s.held), (Domain::Unknown, false));
}

/// A detector in stance (600 N to 200 ms), then contact sensing lost from 201 ms for
/// `lost_ms`, past the 5 ms hold: `Unknown` from 206 ms. Returns it and its cycles at 200 ms.
fn lost_in_stance(cfg: &DomainConfig, lost_ms: u32) -> (DomainDetector, u32) {
    let mut d = in_stance();
    for k in 20..200 {
        d.step(cfg, Some(600.0), k as f64 * 1e-3);
    }
    let before = d.step(cfg, Some(600.0), 0.2).cycles;
    for k in 201..201 + lost_ms {
        let s = d.step(cfg, None, k as f64 * 1e-3);
        assert_eq!(s.domain == Domain::Unknown, k >= 206, "{k} ms");
    }
    (d, before)
}

#[test]
fn a_load_back_soon_after_a_loss_resumes_the_domain_it_ended() {
    let cfg = DomainConfig::default(); // on 60 N, off 30 N, 80 ms dwell, hold 5 ms
    // 201..=210 ms lost; at 211 ms a late-stance load inside the band (45 N): stance again at
    // once, no switch, its cycles counted through the loss.
    let (mut d, before) = lost_in_stance(&cfg, 10);
    let s = d.step(&cfg, Some(45.0), 0.211);
    assert_eq!(
        (s.domain, s.switched, s.cycles),
        (Domain::Stance, false, before + 11)
    );
    // And it goes on as a stance does: below 30 N through the band, swing at once.
    let s = d.step(&cfg, Some(10.0), 0.212);
    assert_eq!((s.domain, s.switched), (Domain::Swing, true));
}

#[test]
fn a_load_that_crossed_the_band_during_a_short_loss_waits_its_confirmation_there() {
    let cfg = DomainConfig {
        stance_confirm: 0.004,
        swing_confirm: 0.01,
        ..DomainConfig::default()
    };
    // Back below swing-off after the loss (the leg may have left the ground, or the first
    // frame back is a glitch): judged against the 600 N before the loss, a jump, so swing
    // waits its 10 ms in stance, as after a hold, not in Unknown.
    let (mut d, _) = lost_in_stance(&cfg, 10);
    for k in 211..221 {
        let s = d.step(&cfg, Some(0.0), k as f64 * 1e-3);
        assert_eq!((s.domain, s.switched), (Domain::Stance, false), "{k} ms");
    }
    let s = d.step(&cfg, Some(0.0), 0.221);
    assert_eq!((s.domain, s.switched), (Domain::Swing, true));
    // A glitch back into the band is a flicker: stance goes on.
    let (mut d, _) = lost_in_stance(&cfg, 10);
    d.step(&cfg, Some(0.0), 0.211);
    let s = d.step(&cfg, Some(45.0), 0.212);
    assert_eq!((s.domain, s.flicker), (Domain::Stance, true));
    // Back 80 ms after the loss (past the dwell): nothing is resumed; a load in the band
    // stays Unknown until it leaves the band and is confirmed.
    let (mut d, _) = lost_in_stance(&cfg, 90);
    let s = d.step(&cfg, Some(45.0), 0.291);
    assert_eq!(s.domain, Domain::Unknown);
    assert_eq!(run(&mut d, |_| 600.0, 292, 400), (Some(296), 0));
}

/// Two zero samples of a loaded leg with a loss past the hold between them are not toe-off:
/// the time in the dark does not count towards the confirmation (a loss never shortens it).
#[test]
fn a_loss_between_two_zero_samples_does_not_confirm_toe_off() {
    let cfg = DomainConfig {
        stance_confirm: 0.004,
        swing_confirm: 0.01,
        ..DomainConfig::default()
    };
    let mut d = in_stance();
    for k in 20..200 {
        d.step(&cfg, Some(600.0), k as f64 * 1e-3);
    }
    assert_eq!(d.step(&cfg, Some(0.0), 0.2).domain, Domain::Stance);
    for k in 201..226 {
        d.step(&cfg, None, k as f64 * 1e-3);
    }
    let s = d.step(&cfg, Some(0.0), 0.226);
    assert_eq!((s.domain, s.switched), (Domain::Stance, false));
    // A load back at once is a flicker; staying at zero, swing 10 ms after 226 ms.
    let s = d.step(&cfg, Some(600.0), 0.227);
    assert_eq!((s.domain, s.flicker), (Domain::Stance, true));
    assert_eq!(run(&mut d, |_| 0.0, 228, 300), (Some(238), 0));
}
