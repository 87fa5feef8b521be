//! Time stepping: D(q) q̈ = τ − H(q, q̇) solved by Cholesky, then semi-implicit (symplectic)
//! Euler, q̇ ← q̇ + h q̈, q ← q + h q̇.
//!
//! Why this scheme is enough for the stiff contact: semi-implicit Euler is stable for an
//! undamped oscillator while ω h < 2 and keeps its energy bounded (it is symplectic). The
//! stiffest mode of the plant is the toe on the rigid floor: the linearised contact stiffness
//! dF/dδ = n F / δ is ≈ 1.7·10⁶ N/m under 600 N (δ ≈ 0.5 mm), on an effective mass of
//! ≥ 0.15 kg (the foot rotating about the ankle), ω ≈ 3.4·10³ rad/s; with the default 10
//! sub-steps per 1 ms cycle (h = 100 µs) ω h ≈ 0.34. The friction's viscous slope
//! μ F_n / v_ε ≈ 1.8·10⁴ N·s/m is stiffer than this scheme allows on the toe once the heel is
//! up, so it is made implicit (`contact::implicit_friction`). Convergence is checked in
//! `tests/it/walking.rs` (10 vs 40 sub-steps agree within 1 cm / 10 mrad over two strides);
//! raise `sim.substeps` for stiffer terrains. The joint PD of a controller runs at the cycle
//! rate, not the sub-step rate: its damping must satisfy d T / I < 1 for the light foot
//! (I ≈ 0.0065 kg·m²). RK4 would cost four model evaluations per sub-step for accuracy the
//! contact model does not have.

use stance_model::{Coords, Kinematics};

use crate::{N, StepError};

/// D(q) factored and H(q, q̇), at one state.
pub struct Dynamics {
    chol: nalgebra::Cholesky<f64, nalgebra::Const<N>>,
    nonlinear: Coords<N>,
}

impl Dynamics {
    /// The dynamics at the kinematics' (q, q̇).
    pub fn at(kin: &Kinematics<'_, N>) -> Result<Self, StepError> {
        let nonlinear = kin.nonlinear_effects().map_err(|_| StepError::Model)?;
        let chol = kin
            .mass_matrix()
            .cholesky()
            .ok_or(StepError::SingularMassMatrix)?;
        Ok(Self { chol, nonlinear })
    }

    /// q̈ under the generalized force τ.
    pub fn accelerations(&self, tau: &Coords<N>) -> Coords<N> {
        self.chol.solve(&(tau - self.nonlinear))
    }

    /// D⁻¹ x.
    pub fn solve(&self, x: &Coords<N>) -> Coords<N> {
        self.chol.solve(x)
    }
}

/// One semi-implicit Euler step of length `h` (s).
pub fn semi_implicit_euler(q: &mut Coords<N>, qd: &mut Coords<N>, qdd: &Coords<N>, h: f64) {
    *qd += qdd * h;
    *q += *qd * h;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A unit oscillator integrated for many periods: the amplitude stays within the scheme's
    /// known bound.
    #[test]
    fn symplectic_euler_keeps_an_oscillator_bounded() {
        let h = 0.1;
        let (mut q, mut qd) = (Coords::<N>::zeros(), Coords::<N>::zeros());
        q[0] = 1.0;
        let e0 = q[0] * q[0] + qd[0] * qd[0] - h * q[0] * qd[0];
        for _ in 0..100_000 {
            let mut qdd = Coords::<N>::zeros();
            qdd[0] = -q[0];
            semi_implicit_euler(&mut q, &mut qd, &qdd, h);
        }
        // q² + q̇² − h q q̇ is an exact invariant of this velocity-first map for q̈ = −q.
        let e1 = q[0] * q[0] + qd[0] * qd[0] - h * q[0] * qd[0];
        assert!((e1 - e0).abs() < 1e-9, "{e0} {e1}");
        assert!(q[0].abs() <= 1.1 && qd[0].abs() <= 1.1);
    }
}
