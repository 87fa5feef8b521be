//! Compliant ground: the Hunt–Crossley normal force and regularised Coulomb friction of one
//! terrain preset. The ground is the plane z = 0.

use stance_config::{TerrainKind, TerrainParams};

/// One terrain, ready to evaluate.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Terrain {
    /// The preset.
    pub kind: TerrainKind,
    /// Its parameters.
    pub params: TerrainParams,
}

impl Terrain {
    /// The terrain of a preset with its parameters.
    pub const fn new(kind: TerrainKind, params: TerrainParams) -> Self {
        Self { kind, params }
    }

    /// Normal force (N, ≥ 0) for penetration `depth` δ (m, > 0 inside the ground) and its
    /// rate δ̇ (m/s, > 0 while sinking): F = k δⁿ (1 + 1.5 α δ̇), clamped at 0 so the ground
    /// never pulls (it would while the foot lifts off faster than 1/(1.5 α)).
    pub fn normal_force(&self, depth: f64, depth_rate: f64) -> f64 {
        if depth <= 0.0 {
            return 0.0;
        }
        let p = &self.params;
        let elastic = p.stiffness * depth.powf(p.exponent);
        (elastic * (1.0 + 1.5 * p.dissipation * depth_rate)).max(0.0)
    }

    /// Tangential force (N) for normal force `normal` and sliding velocity `v` (m/s):
    /// −μ F_n tanh(v / v_ε), Coulomb friction smoothed over ±v_ε.
    pub fn friction_force(&self, normal: f64, v: f64) -> f64 {
        let p = &self.params;
        -p.friction * normal * (v / p.friction_velocity).tanh()
    }

    /// Static penetration (m) under a steady normal load (N): δ = (F / k)^(1/n).
    pub fn static_depth(&self, load: f64) -> f64 {
        let p = &self.params;
        (load.max(0.0) / p.stiffness).powf(1.0 / p.exponent)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rigid() -> Terrain {
        Terrain::new(
            TerrainKind::Rigid,
            TerrainParams::preset(TerrainKind::Rigid),
        )
    }

    #[test]
    fn normal_force_is_the_power_law_at_rest_and_never_pulls() {
        let t = rigid();
        let k = t.params.stiffness;
        assert_eq!(t.normal_force(-1e-3, 0.0), 0.0);
        let d = 1e-3_f64;
        assert!((t.normal_force(d, 0.0) - k * d.powf(1.5)).abs() < 1e-9 * k);
        assert!(t.normal_force(d, 1.0) > t.normal_force(d, 0.0));
        assert_eq!(t.normal_force(d, -100.0), 0.0);
        // The static depth inverts the force law.
        let load = 600.0;
        assert!((t.normal_force(t.static_depth(load), 0.0) - load).abs() < 1e-9 * load);
    }

    #[test]
    fn friction_opposes_sliding_and_saturates_at_mu_fn() {
        let t = rigid();
        let mu = t.params.friction;
        assert!(t.friction_force(100.0, 0.5) < 0.0);
        assert!(t.friction_force(100.0, -0.5) > 0.0);
        assert_eq!(t.friction_force(100.0, 0.0), 0.0);
        assert!((t.friction_force(100.0, 10.0).abs() - mu * 100.0).abs() < 1e-6);
    }

    #[test]
    fn presets_get_softer_from_floor_to_sand() {
        let depth = |k: TerrainKind| Terrain::new(k, TerrainParams::preset(k)).static_depth(600.0);
        let d: Vec<f64> = TerrainKind::ALL.iter().map(|k| depth(*k)).collect();
        assert!(d.windows(2).all(|w| w[0] < w[1]), "{d:?}");
    }
}
