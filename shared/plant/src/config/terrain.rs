//! Terrain presets and their contact parameters.

/// Terrain presets. The discriminant is the terrain id on the wire (0 = unknown).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[repr(u32)]
pub enum TerrainKind {
    /// Concrete-like floor.
    Rigid = 1,
    /// Rubber mat.
    Rubber = 2,
    /// Grass on soil.
    Grass = 3,
    /// Sand-like granular ground: soft and lossy.
    Sand = 4,
}

impl TerrainKind {
    /// Every preset, in id order.
    pub const ALL: [TerrainKind; 4] = [Self::Rigid, Self::Rubber, Self::Grass, Self::Sand];

    /// Name in configuration files.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Rigid => "rigid",
            Self::Rubber => "rubber",
            Self::Grass => "grass",
            Self::Sand => "sand",
        }
    }

    /// Terrain id on the wire.
    pub const fn id(self) -> u32 {
        self as u32
    }

    /// Index into per-preset arrays.
    pub const fn index(self) -> usize {
        self as usize - 1
    }
}

/// Contact parameters of one terrain: normal force F = k δⁿ (1 + 1.5 α δ̇) ≥ 0 (Hunt–Crossley
/// with Marhefka–Orin's damping form), friction F_t = −μ F_n tanh(v_t / v_ε).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainParams {
    /// k (N/mⁿ).
    pub stiffness: f64,
    /// n (1..=3).
    pub exponent: f64,
    /// α (s/m).
    pub dissipation: f64,
    /// μ.
    pub friction: f64,
    /// v_ε (m/s).
    pub friction_velocity: f64,
    /// r ∈ (0, 1]: the share of its sinkage the ground gives back when a point rises (1:
    /// elastic; sand keeps most of its footprint). Below its deepest sinkage δ_max the
    /// ground pushes k δ_maxⁿ ((δ − h) / (δ_max − h))ⁿ from the footprint's bottom
    /// h = (1 − r) δ_max.
    pub recovery: f64,
}

impl TerrainParams {
    /// Built-in values of a preset. The contact is the shoe's sole on the ground in series:
    /// a shoe's heel and forefoot compress a few millimetres under body weight, so even the
    /// rigid floor sinks ≈ 3 mm under 600 N at a 1.5 exponent; rubber ≈ 4.5 mm, grass ≈ 7 mm,
    /// sand ≈ 15 mm. α is large enough that a heel strike does not bounce (restitution
    /// e ≈ 1 − α v, ≈ 0.5 at 0.3 m/s on the floor) and small enough that the damping
    /// 1.5 α F_n stays within what the 100 µs sub-step integrates stably on the light foot.
    /// (A 0.5 mm floor with α = 0.3 made every heel strike bounce and ring.)
    pub const fn preset(kind: TerrainKind) -> Self {
        match kind {
            TerrainKind::Rigid => Self {
                stiffness: 4.0e6,
                exponent: 1.5,
                dissipation: 1.5,
                friction: 0.9,
                friction_velocity: 0.03,
                recovery: 1.0,
            },
            TerrainKind::Rubber => Self {
                stiffness: 2.0e6,
                exponent: 1.5,
                dissipation: 2.0,
                friction: 1.0,
                friction_velocity: 0.03,
                recovery: 1.0,
            },
            TerrainKind::Grass => Self {
                stiffness: 1.0e6,
                exponent: 1.5,
                dissipation: 2.0,
                friction: 0.6,
                friction_velocity: 0.03,
                recovery: 1.0,
            },
            TerrainKind::Sand => Self {
                stiffness: 3.3e5,
                exponent: 1.5,
                dissipation: 2.5,
                friction: 0.5,
                friction_velocity: 0.03,
                recovery: 0.25,
            },
        }
    }
}
