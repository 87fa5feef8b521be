//! Domain hysteresis and dwell.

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
    let cfg = DomainConfig::default();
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
    };
    let mut d = DomainDetector::default();
    // Unknown → stance at once on a clear load.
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
    // In the band from unknown: stays unknown.
    assert_eq!(d.step(&cfg, Some(75.0), 0.202).domain, Domain::Unknown);
}
