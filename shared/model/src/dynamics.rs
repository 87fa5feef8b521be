//! Equations of motion D(q) q̈ + H(q, q̇) = τ: the composite-rigid-body algorithm for D and
//! recursive Newton–Euler for H, G and general inverse dynamics (Featherstone, *Rigid Body
//! Dynamics Algorithms*, 2008, ch. 5–6, in planar spatial vectors).

use nalgebra::{SMatrix, Vector3};

use crate::error::EvalError;
use crate::kinematics::{Kinematics, check_finite};
use crate::model::Coords;
use crate::planar::cross_force;

impl<const N: usize> Kinematics<'_, N> {
    /// The spatial acceleration that stands for gravity: the reference is accelerated by −g,
    /// so every body feels its weight (Featherstone's "fictitious base acceleration").
    fn gravity_acceleration(&self) -> Vector3<f64> {
        let g = self.model.gravity;
        Vector3::new(0.0, -g.x, -g.y)
    }

    /// Mass matrix D(q) (kg, kg·m, kg·m²) by the composite-rigid-body algorithm: for a serial
    /// chain the composite inertia of body j is the sum of the inertias of bodies j..N, and
    /// `D[i][j] = S_iᵀ Ic_j S_j` for i ≤ j. Symmetric, full matrix.
    pub fn mass_matrix(&self) -> SMatrix<f64, N, N> {
        let mut d = SMatrix::<f64, N, N>::zeros();
        let mut composite = nalgebra::Matrix3::zeros();
        for j in (0..N).rev() {
            composite += self.inertia[j];
            let f = composite * self.s[j];
            for i in 0..=j {
                let dij = self.s[i].dot(&f);
                d[(i, j)] = dij;
                d[(j, i)] = dij;
            }
        }
        d
    }

    /// Recursive Newton–Euler with gravity, the given joint accelerations (none = 0) and,
    /// if `with_velocity`, the velocity-product terms (without them: G(q) + D q̈).
    fn rnea(&self, qdd: Option<&Coords<N>>, with_velocity: bool) -> Coords<N> {
        let ag = self.gravity_acceleration();
        let mut f = [Vector3::zeros(); N];
        let mut a_joint = Vector3::zeros();
        for i in 0..N {
            if let Some(qdd) = qdd {
                a_joint += self.s[i] * qdd[i];
            }
            let inertia = &self.inertia[i];
            f[i] = if with_velocity {
                let a = self.a_bias[i] + a_joint + ag;
                let v = &self.v[i];
                inertia * a + cross_force(v, &(inertia * v))
            } else {
                inertia * (a_joint + ag)
            };
        }
        let mut tau = Coords::<N>::zeros();
        let mut total = Vector3::zeros();
        for i in (0..N).rev() {
            total += f[i];
            tau[i] = self.s[i].dot(&total);
        }
        tau
    }

    /// H(q, q̇) = C(q, q̇) q̇ + G(q): the generalized force needed at q̈ = 0 (N, N·m).
    pub fn nonlinear_effects(&self) -> Result<Coords<N>, EvalError> {
        let h = self.rnea(None, true);
        check_finite(h.iter().copied())?;
        Ok(h)
    }

    /// G(q): the generalized gravity force (N, N·m), ∂V/∂q of the potential energy.
    pub fn generalized_gravity(&self) -> Coords<N> {
        self.rnea(None, false)
    }

    /// Inverse dynamics τ = D(q) q̈ + H(q, q̇) (N, N·m).
    pub fn inverse_dynamics(&self, qdd: &Coords<N>) -> Result<Coords<N>, EvalError> {
        if !qdd.iter().all(|x| x.is_finite()) {
            return Err(EvalError::NonFiniteInput);
        }
        let tau = self.rnea(Some(qdd), true);
        check_finite(tau.iter().copied())?;
        Ok(tau)
    }

    /// Kinetic energy ½ q̇ᵀ D q̇ computed body by body (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.v
            .iter()
            .zip(&self.inertia)
            .map(|(v, i)| 0.5 * v.dot(&(i * v)))
            .sum()
    }

    /// Potential energy −M g·c of the whole model in the world (J; zero at the world origin).
    pub fn potential_energy(&self) -> f64 {
        -self.model.total_mass * self.model.gravity.dot(&self.center_of_mass())
    }

    /// The q̇ this kinematics was computed with.
    pub fn velocity(&self) -> &Coords<N> {
        &self.qd
    }
}
