//! What the simulated human does, and its impedance.

/// What the simulated human does.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HumanMode {
    /// Walks the prosthesis reference's gait: in stance the hip goes where the reference and
    /// the stance foot put it, the stride phase follows the leg's state (the default).
    Walk,
    /// Walks a hip path from the gait data on a clock, independently of the prosthesis
    /// reference (a disturbance scenario: the human does not wait for the leg).
    WalkClock,
    /// Stands still, the thigh vertical, carrying `weight_share` of body weight.
    Stand,
}

/// `[sim.human]`, validated.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HumanConfig {
    /// Walk or stand.
    pub mode: HumanMode,
    /// Walking speed (m/s) of the clock-driven human (`walk-clock`); the walking human's
    /// speed follows from the reference's stride and the cadence.
    pub speed_mps: f64,
    /// Cadence (steps/min).
    pub cadence_spm: f64,
    /// Mean hip height (m).
    pub hip_height_m: f64,
    /// Peak-to-peak vertical excursion (m).
    pub vertical_excursion_m: f64,
    /// Stiffness on x, z (N/m), pitch (N·m/rad).
    pub stiffness: [f64; 3],
    /// Damping on x, z (N·s/m), pitch (N·m·s/rad).
    pub damping: [f64; 3],
    /// Body mass (kg).
    pub body_mass_kg: f64,
    /// Peak share of body weight through the prosthesis.
    pub weight_share: f64,
}

impl Default for HumanConfig {
    /// A slow prosthetic gait (transfemoral users walk ~0.8–1.0 m/s) of the 62 kg user.
    fn default() -> Self {
        Self {
            mode: HumanMode::Walk,
            speed_mps: 0.9,
            cadence_spm: 100.0,
            hip_height_m: 0.90,
            vertical_excursion_m: 0.03,
            stiffness: [3000.0, 10000.0, 1000.0],
            damping: [300.0, 1000.0, 40.0],
            body_mass_kg: 62.0,
            weight_share: 0.8,
        }
    }
}
