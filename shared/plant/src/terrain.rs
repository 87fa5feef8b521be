//! Compliant ground: the Hunt–Crossley normal force and regularised Coulomb friction of one
//! terrain preset. The ground is the plane z = 0.

use crate::config::{TerrainKind, TerrainParams};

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

    /// Normal force (N, ≥ 0) at penetration `depth` δ (m) and rate `depth_rate` (m/s) of a
    /// point whose deepest sinkage since it touched down is `deepest` (m, ≥ δ): the force
    /// of [`Self::normal_force`] at `deepest`, scaled along the unloading branch
    /// ((δ − h)/(δ_max − h))ⁿ from the footprint's bottom h = (1 − r) δ_max; 0 above h.
    /// With r = 1 (an elastic ground) it is [`Self::normal_force`] itself.
    pub fn normal_force_after(&self, depth: f64, depth_rate: f64, deepest: f64) -> f64 {
        let p = &self.params;
        if p.recovery >= 1.0 || depth >= deepest {
            return self.normal_force(depth, depth_rate);
        }
        let bottom = (1.0 - p.recovery) * deepest;
        if depth <= bottom {
            return 0.0;
        }
        let share = ((depth - bottom) / (deepest - bottom)).powf(p.exponent);
        let elastic = p.stiffness * deepest.powf(p.exponent) * share;
        (elastic * (1.0 + 1.5 * p.dissipation * depth_rate)).max(0.0)
    }

    /// Tangential force (N) for normal force `normal` and sliding velocity `v` (m/s):
    /// −μ F_n tanh(v / v_ε), Coulomb friction smoothed over ±v_ε.
    pub fn friction_force(&self, normal: f64, v: f64) -> f64 {
        let p = &self.params;
        -p.friction * normal * (v / p.friction_velocity).tanh()
    }

    /// The friction's viscous slope −∂f/∂v (N·s/m, ≥ 0) at normal force `normal` and sliding
    /// velocity `v`: μ F_n sech²(v / v_ε) / v_ε.
    pub fn friction_slope(&self, normal: f64, v: f64) -> f64 {
        let p = &self.params;
        let c = (v / p.friction_velocity).cosh();
        p.friction * normal / (p.friction_velocity * c * c)
    }

    /// The Coulomb bound μ F_n (N) of the friction at normal force `normal`.
    pub fn friction_limit(&self, normal: f64) -> f64 {
        self.params.friction * normal
    }

    /// Static penetration (m) under a steady normal load (N): δ = (F / k)^(1/n).
    pub fn static_depth(&self, load: f64) -> f64 {
        let p = &self.params;
        (load.max(0.0) / p.stiffness).powf(1.0 / p.exponent)
    }
}

/// One contact point's footprint: its deepest sinkage (m) since it touched down, 0 in the
/// air. The normal force of a ground that keeps part of its footprints depends on it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Footprint {
    deepest: f64,
}

impl Footprint {
    /// The normal force (N, ≥ 0) on the point at penetration `depth` (m) and its rate
    /// `depth_rate` (m/s), with the footprint moved on: deepened while the point sinks below
    /// it, forgotten once the point is back above the surface (the next step lands on fresh
    /// ground). Call once per integration step.
    pub fn normal_force(&mut self, terrain: &Terrain, depth: f64, depth_rate: f64) -> f64 {
        if depth <= 0.0 {
            self.deepest = 0.0;
            return 0.0;
        }
        self.deepest = self.deepest.max(depth);
        terrain.normal_force_after(depth, depth_rate, self.deepest)
    }

    /// The deepest sinkage (m) since the point touched down.
    pub fn deepest(&self) -> f64 {
        self.deepest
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

    fn sand() -> Terrain {
        Terrain::new(TerrainKind::Sand, TerrainParams::preset(TerrainKind::Sand))
    }

    /// k δⁿ at rest, the closed form.
    fn virgin(t: &Terrain, d: f64) -> f64 {
        t.params.stiffness * d.powf(t.params.exponent)
    }

    #[test]
    fn an_elastic_ground_gives_its_whole_sinkage_back() {
        let t = rigid();
        assert_eq!(t.params.recovery, 1.0);
        for (d, rate, deepest) in [(1e-3, 0.0, 2e-3), (5e-4, -0.1, 3e-3), (2e-3, 0.2, 2e-3)] {
            assert_eq!(
                t.normal_force_after(d, rate, deepest),
                t.normal_force(d, rate)
            );
        }
    }

    /// Sand keeps 3/4 of its footprint (r = 0.25): pressed 4 mm deep, the toe is pushed
    /// along the unloading branch from the footprint's bottom h = 3 mm, and nothing pushes
    /// it above h; once back above the surface it lands on fresh ground.
    #[test]
    fn sand_keeps_its_footprint_and_forgets_it_in_the_air() {
        let t = sand();
        let r = t.params.recovery;
        assert!((r - 0.25).abs() < 1e-12);
        let n = t.params.exponent;
        let mut fp = Footprint::default();
        // Pressing in slowly: the virgin force law, the footprint deepening with it.
        for i in 1..=40 {
            let d = 1e-4 * f64::from(i);
            let f = fp.normal_force(&t, d, 0.0);
            assert!((f - virgin(&t, d)).abs() < 1e-9 * virgin(&t, d), "{d}: {f}");
        }
        let (deep, bottom) = (4e-3, 3e-3);
        assert!((fp.deepest() - deep).abs() < 1e-15);
        // Rising: continuous at 4 mm, half-way to h the virgin force at 4 mm times 0.5ⁿ,
        // with the damping factor of the rate.
        let at = |fp: &mut Footprint, d: f64, rate: f64| fp.normal_force(&t, d, rate);
        let mid = 0.5 * (deep + bottom);
        let want = virgin(&t, deep) * 0.5f64.powf(n) * (1.0 - 1.5 * t.params.dissipation * 0.1);
        assert!((at(&mut fp, mid, -0.1) - want).abs() < 1e-9 * want);
        // Above the footprint's bottom nothing pushes, where an elastic sand still would
        // (41 N at 2.5 mm).
        assert_eq!(at(&mut fp, 2.5e-3, 0.0), 0.0);
        assert!(t.normal_force(2.5e-3, 0.0) > 40.0);
        assert_eq!(at(&mut fp, bottom, 0.0), 0.0);
        // Pressed back in: the same branch, up to the virgin law past the old depth.
        assert!((at(&mut fp, mid, 0.0) - virgin(&t, deep) * 0.5f64.powf(n)).abs() < 1e-6);
        assert!((at(&mut fp, 5e-3, 0.0) - virgin(&t, 5e-3)).abs() < 1e-6);
        assert!((fp.deepest() - 5e-3).abs() < 1e-15);
        // Out of the ground and back: fresh ground, the virgin law at 2.5 mm.
        assert_eq!(at(&mut fp, -1e-4, -0.3), 0.0);
        assert_eq!(fp.deepest(), 0.0);
        assert!((at(&mut fp, 2.5e-3, 0.0) - virgin(&t, 2.5e-3)).abs() < 1e-6);
        // The force never pulls and never jumps past the virgin law.
        assert_eq!(at(&mut fp, 2.6e-3, -10.0), 0.0);
    }
}
