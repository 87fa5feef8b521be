//! Ground reaction from the insole, socket wrench from the load cell, a terrain cue.
//!
//! Planar wrenches are (Fx, Fz, M) in world axes with M about −y (the sign of the model's
//! planar angles: positive turns +x towards +z), so that Jᵀ w is the generalized force.

use stance_msgs::{INSOLE_CELLS, InsoleReading};

use crate::config::InsoleConfig;

/// Terrain cue ids published in `State::terrain`.
pub mod terrain {
    /// Not known (no stance yet, invalid insole).
    pub const UNKNOWN: u32 = 0;
    /// Firm ground: fast loading after heel strike.
    pub const FIRM: u32 = 1;
    /// Compliant ground: slow loading after heel strike.
    pub const COMPLIANT: u32 = 2;
}

/// Checks the insole reading: every cell and the total finite, in [−1 N, max], and the
/// reported total within 5 % (or 10 N) of the cell sum. Returns the cell sum (N).
pub fn insole_total(cfg: &InsoleConfig, insole: &InsoleReading) -> Option<f64> {
    let in_range = |v: f64| v.is_finite() && (-1.0..=cfg.max_force).contains(&v);
    if !(insole.cells.iter().all(|c| in_range(*c)) && in_range(insole.total)) {
        return None;
    }
    let sum: f64 = insole.cells.iter().map(|c| c.max(0.0)).sum();
    ((sum - insole.total).abs() <= (0.05 * sum).max(10.0)).then_some(sum)
}

/// Ground reaction on the foot in the world (Fx, Fz, M about the ankle) from a valid
/// insole, with the foot at world angle `foot_angle` (rad). The insole measures only the
/// normal force: the reaction is F along the sole normal at the centre of pressure
/// x_c = Σ fᵢ xᵢ / Σ fᵢ; shear is not observed and is reported as zero along the sole.
/// In the foot frame the force (0, F) acts at (x_c, −d), so M = x_c F.
pub fn ground_reaction(cfg: &InsoleConfig, insole: &InsoleReading, foot_angle: f64) -> [f64; 3] {
    let mut f = 0.0;
    let mut moment = 0.0;
    for (c, x) in insole
        .cells
        .iter()
        .zip(cfg.cell_x.iter())
        .take(INSOLE_CELLS)
    {
        let c = c.max(0.0);
        f += c;
        moment += c * x;
    }
    if f < cfg.cell_contact {
        return [0.0; 3];
    }
    let (s, c) = foot_angle.sin_cos();
    [-s * f, c * f, moment]
}

/// Terrain cue from the loading rate right after heel strike: the total load rise over
/// the first `loading_window` s of stance divided by that time. Fast loading (≥
/// `firm_loading_rate`) says firm ground, slow loading compliant ground (foam, sand, soft
/// soil spread the impact). The cue is held until the next heel strike.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TerrainCue {
    start: Option<(f64, f64)>,
    cue: u32,
}

impl TerrainCue {
    /// The current cue id ([`terrain`]).
    pub fn cue(&self) -> u32 {
        self.cue
    }

    /// Advances with the time (s), whether stance just began, whether in stance, and the
    /// total load (N) if valid.
    pub fn step(
        &mut self,
        cfg: &InsoleConfig,
        t: f64,
        heel_strike: bool,
        load: Option<f64>,
    ) -> u32 {
        let Some(load) = load else {
            self.start = None;
            self.cue = terrain::UNKNOWN;
            return self.cue;
        };
        if heel_strike {
            self.start = Some((t, load));
        }
        if let Some((t0, l0)) = self.start {
            let elapsed = t - t0;
            if elapsed >= cfg.loading_window && elapsed > 0.0 {
                let rate = (load - l0) / elapsed;
                self.cue = if rate >= cfg.firm_loading_rate {
                    terrain::FIRM
                } else {
                    terrain::COMPLIANT
                };
                self.start = None;
            }
        }
        self.cue
    }
}
