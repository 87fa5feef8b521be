//! Shared fixtures for the QP tests.
// Index loops read like the matrix formulas they build.
#![allow(dead_code, clippy::needless_range_loop)]

use stance_qp::{QpSettings, QpStatus};

/// The tuned set without a time limit: tests check answers, not timing, and a loaded
/// CI machine must not turn a correct solve into `TimeLimit`.
pub const TUNED_NO_TIME_LIMIT: QpSettings = QpSettings::Tuned {
    max_iter: 50,
    time_limit_s: f64::INFINITY,
};

/// Both settings under test.
pub const BOTH: [QpSettings; 2] = [TUNED_NO_TIME_LIMIT, QpSettings::ClarabelDefaults];

/// Tolerance on x for a solve at the given status.
pub fn tol(status: QpStatus) -> f64 {
    match status {
        QpStatus::Solved => 1e-6,
        _ => 1e-4,
    }
}

use stance_qp::{DensePattern, QpProblem, QpStructure};

/// xorshift64* — a tiny deterministic generator for fixtures (not for statistics).
pub struct Rng(u64);

impl Rng {
    /// Seeded generator (seed 0 is remapped).
    pub fn new(seed: u64) -> Self {
        Rng(seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1)
    }
    /// Uniform in [lo, hi).
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let u = (self.0.wrapping_mul(0x2545_F491_4F6C_DD1D) >> 11) as f64 / (1u64 << 53) as f64;
        lo + (hi - lo) * u
    }
}

/// Variables of the ID-CLF-QP: q̈ (5), u (2), λ (4), ζ (1).
pub const NQDD: usize = 5;
/// Index of the first torque.
pub const U0: usize = 5;
/// Index of the first contact force.
pub const L0: usize = 7;
/// Index of the relaxation ζ.
pub const ZETA: usize = 11;
/// Number of variables.
pub const N: usize = 12;
/// Torque bound, N·m.
pub const U_MAX: f64 = 40.0;

/// The ID-CLF-QP structure: dense q̈ block and diagonal regularisation in P; dynamics
/// rows over (q̈, u, λ); one CLF row over (q̈, ζ); torque bounds; ζ ≥ 0.
pub fn id_clf_qp_structure() -> QpStructure {
    QpStructure {
        n: N,
        p: DensePattern::from_fn(N, N, |i, j| i == j || (i < NQDD && j < NQDD)),
        a_eq: DensePattern::from_fn(NQDD, N, |_, c| c < ZETA),
        a_ineq: DensePattern::from_fn(1, N, |_, c| c < NQDD || c == ZETA),
        lower_bounded: (0..N).map(|i| (U0..L0).contains(&i) || i == ZETA).collect(),
        upper_bounded: (0..N).map(|i| (U0..L0).contains(&i)).collect(),
    }
}

/// Writes one random, well-posed cycle of ID-CLF-QP data into `p`:
/// cost ‖J q̈ − r‖² + σ‖x‖² + ρ ζ; D q̈ − B u − J_cᵀ λ = −H with D ≻ 0;
/// a q̈ − ζ ≤ β (CLF row); −u_max ≤ u ≤ u_max; ζ ≥ 0.
pub fn write_id_clf_qp_data(p: &mut QpProblem, rng: &mut Rng) {
    let (sigma, rho) = (1e-2, 100.0);
    let mut j = [[0.0; NQDD]; 2];
    let mut r = [0.0; 2];
    for k in 0..2 {
        for c in 0..NQDD {
            j[k][c] = rng.uniform(-1.0, 1.0);
        }
        r[k] = rng.uniform(-20.0, 20.0);
    }
    // ½xᵀPx + qᵀx = ‖J q̈ − r‖² + … ⇒ P_qq = 2 JᵀJ, q_q = −2 Jᵀ r.
    p.fill_p(|a, b| {
        let jtj = if b < NQDD {
            (0..2).map(|k| j[k][a] * j[k][b]).sum::<f64>()
        } else {
            0.0
        };
        2.0 * jtj + if a == b { sigma } else { 0.0 }
    })
    .unwrap();
    for c in 0..N {
        let v = if c < NQDD {
            -2.0 * (0..2).map(|k| j[k][c] * r[k]).sum::<f64>()
        } else {
            0.0
        };
        p.set_q(c, if c == ZETA { rho } else { v }).unwrap();
    }
    // D = MᵀM + I, B, J_cᵀ random.
    let mut m = [[0.0; NQDD]; NQDD];
    for row in m.iter_mut() {
        for v in row.iter_mut() {
            *v = rng.uniform(-1.0, 1.0);
        }
    }
    let mut rest = [[0.0; L0 + 4 - NQDD]; NQDD];
    for row in rest.iter_mut() {
        for v in row.iter_mut() {
            *v = rng.uniform(-1.0, 1.0);
        }
    }
    p.fill_a_eq(|row, c| {
        if c < NQDD {
            (0..NQDD).map(|k| m[k][row] * m[k][c]).sum::<f64>() + if row == c { 1.0 } else { 0.0 }
        } else {
            -rest[row][c - NQDD]
        }
    })
    .unwrap();
    for row in 0..NQDD {
        p.set_b_eq(row, rng.uniform(-50.0, 50.0)).unwrap();
    }
    let a: Vec<f64> = (0..NQDD).map(|_| rng.uniform(-3.0, 3.0)).collect();
    p.fill_a_ineq(|_, c| if c == ZETA { -1.0 } else { a[c] })
        .unwrap();
    p.set_b_ineq(0, rng.uniform(-10.0, 10.0)).unwrap();
    for i in U0..L0 {
        p.set_lower(i, -U_MAX).unwrap();
        p.set_upper(i, U_MAX).unwrap();
    }
    p.set_lower(ZETA, 0.0).unwrap();
}
