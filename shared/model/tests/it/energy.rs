//! Energy conservation of the passive leg (no ground, no damping, zero torque): D q̈ = −H
//! integrated for 1 s with classical RK4 at 0.1 ms. RK4's local error is O(dt⁵), so the
//! exact dynamics conserve energy far below the 1e-6 bound; a wrong mass matrix, gravity or
//! velocity-product acceleration term breaks conservation by percents (a 10 % error in the
//! bias accelerations gives 2–20 %). Gyroscopic errors that do no work (v ×* I v is
//! power-free) cannot show here: the Christoffel and Pinocchio tests catch those.

use crate::common;

use nalgebra::Vector2;
use stance_model::{Coords, Model};

fn accel<const N: usize>(model: &Model<N>, q: &Coords<N>, qd: &Coords<N>) -> Coords<N> {
    let k = model.kinematics(q, qd).unwrap();
    let h = k.nonlinear_effects().unwrap();
    k.mass_matrix()
        .cholesky()
        .expect("D positive definite")
        .solve(&(-h))
}

fn energy<const N: usize>(model: &Model<N>, q: &Coords<N>, qd: &Coords<N>) -> (f64, f64) {
    let k = model.kinematics(q, qd).unwrap();
    (k.kinetic_energy(), k.potential_energy())
}

/// Largest |E(t) − E(0)| over the run, relative to the largest kinetic energy reached
/// (the energy that was actually exchanged), and that kinetic energy.
fn drift<const N: usize>(model: &Model<N>, mut q: Coords<N>, mut qd: Coords<N>) -> (f64, f64) {
    let dt = 1e-4;
    let (t0, v0) = energy(model, &q, &qd);
    let e0 = t0 + v0;
    let (mut worst, mut t_max) = (0.0f64, t0);
    for _ in 0..10_000 {
        let k1v = accel(model, &q, &qd);
        let k1q = qd;
        let k2q = qd + 0.5 * dt * k1v;
        let k2v = accel(model, &(q + 0.5 * dt * k1q), &k2q);
        let k3q = qd + 0.5 * dt * k2v;
        let k3v = accel(model, &(q + 0.5 * dt * k2q), &k3q);
        let k4q = qd + dt * k3v;
        let k4v = accel(model, &(q + dt * k3q), &k4q);
        q += dt / 6.0 * (k1q + 2.0 * k2q + 2.0 * k3q + k4q);
        qd += dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        let (t, v) = energy(model, &q, &qd);
        worst = worst.max((t + v - e0).abs());
        t_max = t_max.max(t);
    }
    (worst / t_max, t_max)
}

#[test]
fn passive_prosthesis_conserves_energy_under_gravity() {
    let model = common::prosthesis();
    let q = Coords::<5>::from([0.0, 0.9, 0.3, 0.8, -0.2]);
    let qd = Coords::<5>::from([1.2, 0.3, -2.0, 4.0, -3.0]);
    let (rel, t_max) = drift(&model, q, qd);
    assert!(
        t_max > 100.0,
        "the leg must fall and swing (T_max = {t_max} J)"
    );
    assert!(rel < 1e-6, "relative energy drift {rel:e}");
}

#[test]
fn tumbling_prosthesis_without_gravity_conserves_kinetic_energy() {
    // Without gravity only the velocity-product terms move the chain.
    let model =
        Model::<5>::from_urdf_str_with_gravity(common::PROSTHESIS, Vector2::zeros()).unwrap();
    let q = Coords::<5>::from([0.0, 0.9, 0.3, 0.8, -0.2]);
    let qd = Coords::<5>::from([0.5, -0.4, 3.0, -6.0, 5.0]);
    let (rel, _) = drift(&model, q, qd);
    assert!(rel < 1e-6, "relative energy drift {rel:e}");
}

#[test]
fn passive_generic_chain_conserves_energy() {
    let model = common::generic();
    let q = Coords::<6>::from([0.2, 1.0, -0.3, 0.5, 2.0, -0.4]);
    let qd = Coords::<6>::from([-0.5, 0.2, 1.5, -3.0, 6.0, 4.0]);
    let (rel, _) = drift(&model, q, qd);
    assert!(rel < 1e-6, "relative energy drift {rel:e}");
}
