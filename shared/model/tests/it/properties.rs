//! Properties of the equations of motion on random states, each checked against a
//! reference that does not share code with the quantity under test: finite differences of
//! forward kinematics, of D(q) and of the potential energy, and the polarization identity
//! on RNEA.

use crate::common;

use nalgebra::{SMatrix, Vector3};
use proptest::prelude::*;
use stance_model::{Coords, Model};

/// Central-difference step. With |f'''| = O(10) the truncation error is O(h²) ≈ 1e-11 and
/// the rounding error O(ε|f|/h) ≈ 1e-10, hence tolerances of 1e-7 below.
const H: f64 = 1e-6;

fn max_abs<const R: usize, const C: usize>(m: &SMatrix<f64, R, C>) -> f64 {
    m.iter().fold(0.0, |a, x| a.max(x.abs()))
}

/// D symmetric and positive definite (Cholesky succeeds, smallest eigenvalue > 0).
fn check_mass_matrix<const N: usize>(model: &Model<N>, q: &Coords<N>) {
    let d = model.mass_matrix(q).unwrap();
    assert_eq!(d, d.transpose(), "D must be exactly symmetric");
    assert!(d.cholesky().is_some(), "D must be positive definite: {d}");
    let eig = nalgebra::DMatrix::from_iterator(N, N, d.iter().copied()).symmetric_eigenvalues();
    assert!(eig.min() > 1e-6 * eig.max(), "eigenvalues {eig}");
}

/// Ḋ − 2C is skew-symmetric.
///
/// C is not unique (only C q̇ is); the property holds for the Christoffel C, whose
/// quadratic form is symmetric: C(q, q̇) q̇ = h(q̇) with h(q̇) = H(q, q̇) − G(q) = q̇ᵀΓ q̇.
/// Its bilinear form B(u, w) = ½ [h(u + w) − h(u) − h(w)] is exact for a quadratic h
/// (polarization identity), and the Christoffel C has columns C e_j = B(q̇, e_j). So C comes
/// from RNEA alone, Ḋ from central differences of the CRBA mass matrix along q̇: the test
/// ties the two algorithms together.
fn check_skew<const N: usize>(model: &Model<N>, q: &Coords<N>, qd: &Coords<N>) {
    let g = model.generalized_gravity(q).unwrap();
    let h = |v: &Coords<N>| model.nonlinear_effects(q, v).unwrap() - g;
    let hq = h(qd);
    let mut c = SMatrix::<f64, N, N>::zeros();
    for j in 0..N {
        let e = Coords::<N>::from_fn(|i, _| if i == j { 1.0 } else { 0.0 });
        let col = 0.5 * (h(&(qd + e)) - hq - h(&e));
        c.set_column(j, &col);
    }
    assert!(
        (c * qd - hq).norm() <= 1e-9 * (1.0 + hq.norm()),
        "C q̇ must equal H − G"
    );
    let d_dot = (model.mass_matrix(&(q + H * qd)).unwrap()
        - model.mass_matrix(&(q - H * qd)).unwrap())
        / (2.0 * H);
    let n = d_dot - 2.0 * c;
    let asym = max_abs(&(n + n.transpose()));
    assert!(
        asym <= 1e-6 * (1.0 + max_abs(&d_dot)),
        "Ḋ − 2C not skew: |N + Nᵀ| = {asym:e}, |Ḋ| = {:e}",
        max_abs(&d_dot)
    );
}

/// The Coriolis/centrifugal part of H equals the Christoffel form of ∂D/∂q (central
/// differences of D): h_k = Σ_ij (∂D_kj/∂q_i − ½ ∂D_ij/∂q_k) q̇_i q̇_j.
fn check_christoffel<const N: usize>(model: &Model<N>, q: &Coords<N>, qd: &Coords<N>) {
    let dd: Vec<SMatrix<f64, N, N>> = (0..N)
        .map(|i| {
            let mut e = Coords::<N>::zeros();
            e[i] = H;
            (model.mass_matrix(&(q + e)).unwrap() - model.mass_matrix(&(q - e)).unwrap())
                / (2.0 * H)
        })
        .collect();
    let mut expect = Coords::<N>::zeros();
    for k in 0..N {
        for i in 0..N {
            for j in 0..N {
                expect[k] += (dd[i][(k, j)] - 0.5 * dd[k][(i, j)]) * qd[i] * qd[j];
            }
        }
    }
    let got = model.nonlinear_effects(q, qd).unwrap() - model.generalized_gravity(q).unwrap();
    assert!(
        (got - expect).norm() <= 1e-6 * (1.0 + expect.norm()),
        "C q̇ from RNEA {got} vs Christoffel from ∂D/∂q {expect}"
    );
}

/// Frame Jacobians against central differences of the frame pose, and J̇q̇ against
/// central differences of J along q̇ (q(t) = q + t q̇ has q̈ = 0, so d/dt (J q̇) = J̇ q̇).
fn check_jacobians<const N: usize>(model: &Model<N>, q: &Coords<N>, qd: &Coords<N>) {
    let names: Vec<String> = model.frame_names().map(str::to_owned).collect();
    for name in &names {
        let id = model.frame(name).unwrap();
        let j = model.frame_jacobian(q, id).unwrap();
        let pj = model.point_jacobian(q, id).unwrap();
        assert_eq!(pj, j.fixed_rows::<2>(0).into_owned());
        for i in 0..N {
            let mut e = Coords::<N>::zeros();
            e[i] = H;
            let p = model.frame_pose(&(q + e), id).unwrap();
            let m = model.frame_pose(&(q - e), id).unwrap();
            let fd = Vector3::new(p.x - m.x, p.z - m.z, p.angle - m.angle) / (2.0 * H);
            assert!(
                (fd - j.column(i)).norm() < 1e-7,
                "frame {name}, column {i}: J {} vs FD {fd}",
                j.column(i)
            );
        }
        let jp = model.frame_jacobian(&(q + H * qd), id).unwrap();
        let jm = model.frame_jacobian(&(q - H * qd), id).unwrap();
        let fd = (jp - jm) / (2.0 * H) * qd;
        let got = model.frame_jdot_qdot(q, qd, id).unwrap();
        assert!(
            (fd - got).norm() <= 1e-6 * (1.0 + fd.norm()),
            "frame {name}: J̇q̇ {got} vs FD {fd}"
        );
    }
}

/// G = ∂V/∂q with V the potential energy of the CoM (central differences), and the
/// body-by-body kinetic energy equals ½ q̇ᵀ D q̇, and RNEA(q̈) = D q̈ + H.
fn check_energy_terms<const N: usize>(
    model: &Model<N>,
    q: &Coords<N>,
    qd: &Coords<N>,
    qdd: &Coords<N>,
) {
    let zero = Coords::<N>::zeros();
    let v = |q: &Coords<N>| model.kinematics(q, &zero).unwrap().potential_energy();
    let g = model.generalized_gravity(q).unwrap();
    for i in 0..N {
        let mut e = Coords::<N>::zeros();
        e[i] = H;
        let fd = (v(&(q + e)) - v(&(q - e))) / (2.0 * H);
        assert!(
            (fd - g[i]).abs() < 1e-6 * (1.0 + g[i].abs()),
            "G[{i}] {} vs ∂V/∂q {fd}",
            g[i]
        );
    }
    let k = model.kinematics(q, qd).unwrap();
    let d = k.mass_matrix();
    let t = 0.5 * qd.dot(&(d * qd));
    assert!((k.kinetic_energy() - t).abs() <= 1e-12 * (1.0 + t));
    let tau = k.inverse_dynamics(qdd).unwrap();
    let expect = d * qdd + k.nonlinear_effects().unwrap();
    assert!((tau - expect).norm() <= 1e-10 * (1.0 + expect.norm()));
}

/// Walking 100 m forward changes nothing but the positions.
fn check_translation<const N: usize>(model: &Model<N>, q: &Coords<N>, qd: &Coords<N>) {
    let mut far = *q;
    far[0] += 100.0;
    far[1] -= 3.0;
    let a = model.kinematics(q, qd).unwrap();
    let b = model.kinematics(&far, qd).unwrap();
    assert!(max_abs(&(a.mass_matrix() - b.mass_matrix())) < 1e-12);
    assert!((a.nonlinear_effects().unwrap() - b.nonlinear_effects().unwrap()).norm() < 1e-10);
}

fn all_checks<const N: usize>(model: &Model<N>, u: &[f64], w: &[f64], a: &[f64]) {
    let (q, qd) = common::state(model, u, w);
    let qdd = Coords::<N>::from_fn(|i, _| 20.0 * (2.0 * a[i] - 1.0));
    check_mass_matrix(model, &q);
    check_skew(model, &q, &qd);
    check_christoffel(model, &q, &qd);
    check_jacobians(model, &q, &qd);
    check_energy_terms(model, &q, &qd, &qdd);
    check_translation(model, &q, &qd);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    #[test]
    fn prosthesis_equations_of_motion(
        u in proptest::array::uniform5(0.0..1.0f64),
        w in proptest::array::uniform5(0.0..1.0f64),
        a in proptest::array::uniform5(0.0..1.0f64),
    ) {
        all_checks(&common::prosthesis(), &u, &w, &a);
    }

    #[test]
    fn generic_chain_equations_of_motion(
        u in proptest::array::uniform6(0.0..1.0f64),
        w in proptest::array::uniform6(0.0..1.0f64),
        a in proptest::array::uniform6(0.0..1.0f64),
    ) {
        all_checks(&common::generic(), &u, &w, &a);
    }

    /// D stays positive definite far outside the joint ranges too (any angles).
    #[test]
    fn mass_matrix_positive_definite_anywhere(
        q in proptest::array::uniform5(-10.0..10.0f64),
    ) {
        check_mass_matrix(&common::prosthesis(), &Coords::<5>::from(q));
    }
}
