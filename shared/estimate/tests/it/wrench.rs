//! Ground reaction from the insole and the terrain cue, by hand.

use stance_estimate::InsoleConfig;
use stance_estimate::wrench::{TerrainCue, ground_reaction, insole_total, terrain};
use stance_msgs::InsoleReading;

#[test]
fn ground_reaction_by_hand() {
    let cfg = InsoleConfig::default();
    // 300 N on the heel cell (x = −0.0646 m), 100 N on the toe cell (x = 0.1938 m).
    let mut r = InsoleReading::default();
    r.cells[0] = 300.0;
    r.cells[7] = 100.0;
    r.total = 400.0;
    assert_eq!(insole_total(&cfg, &r), Some(400.0));
    // Foot flat: straight up, M = Σ fᵢ xᵢ = 300·(−0.0646) + 100·0.1938 = 0.
    let w = ground_reaction(&cfg, &r, 0.0);
    assert!(w[0].abs() < 1e-12 && (w[1] - 400.0).abs() < 1e-12 && w[2].abs() < 1e-9);
    // Toe up by 0.2 rad: the sole normal tilts backwards.
    let w = ground_reaction(&cfg, &r, 0.2);
    assert!((w[0] + 400.0 * 0.2f64.sin()).abs() < 1e-9);
    assert!((w[1] - 400.0 * 0.2f64.cos()).abs() < 1e-9);
    // Only the heel loaded: the reaction behind the ankle turns the toe down (M < 0).
    r.cells[7] = 0.0;
    r.total = 300.0;
    assert!((ground_reaction(&cfg, &r, 0.0)[2] - 300.0 * -0.0646).abs() < 1e-9);
    // A total that disagrees with the cells, or a non-finite cell, is refused.
    r.total = 500.0;
    assert_eq!(insole_total(&cfg, &r), None);
    r.total = 300.0;
    r.cells[2] = f64::NAN;
    assert_eq!(insole_total(&cfg, &r), None);
}

#[test]
fn terrain_cue_from_the_loading_rate() {
    let cfg = InsoleConfig::default(); // firm ≥ 8000 N/s over 50 ms
    let mut fast = TerrainCue::default();
    let mut slow = TerrainCue::default();
    assert_eq!(fast.cue(), terrain::UNKNOWN);
    for k in 0..100 {
        let t = k as f64 * 1e-3;
        let hs = k == 0;
        fast.step(&cfg, t, hs, Some(20_000.0 * t)); // 1000 N in 50 ms
        slow.step(&cfg, t, hs, Some(2_000.0 * t)); // 100 N in 50 ms
        if k < 50 {
            assert_eq!(fast.cue(), terrain::UNKNOWN);
        }
    }
    assert_eq!(fast.cue(), terrain::FIRM);
    assert_eq!(slow.cue(), terrain::COMPLIANT);
    // An invalid insole forgets the cue.
    assert_eq!(fast.step(&cfg, 0.2, false, None), terrain::UNKNOWN);
}
