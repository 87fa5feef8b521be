//! The ID-CLF-QP's configuration: its outputs, formulation and solver, weights, gains and
//! limits, with their defaults and the check of every number.

use stance_qp::QpSettings;

use crate::N_OUT;
use crate::clf::RateBound;
use crate::idclf::IdClfSetupError;

/// Which joints are the QP's outputs in stance.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StanceOutputs {
    /// The knee only; the ankle torque is the ankle PD's (toward the varying set point of the
    /// stance reference), given to the QP as a known input (the study, ch. 7).
    #[default]
    Knee,
    /// Knee and ankle both in the outputs, the CLF and the QP's torques.
    KneeAnkle,
}

impl StanceOutputs {
    /// Weight of each output row (knee, ankle): 1 in the outputs, 0 out of them.
    pub fn mask(self) -> [f64; N_OUT] {
        match self {
            StanceOutputs::Knee => [1.0, 0.0],
            StanceOutputs::KneeAnkle => [1.0, 1.0],
        }
    }
}

/// How the QP is handed to the solver.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QpFormulation {
    /// q̈ eliminated through the dynamics ([`crate::condensed`]): 6 variables (u, λ, ζ), no
    /// equality rows; the same minimiser.
    #[default]
    Condensed,
    /// All of (q̈, u, λ, ζ) with the dynamics as equality rows (11 variables).
    Full,
}

/// Which solver takes the condensed problem.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum QpMethod {
    /// The exact dense active-set solver (`stance_qp::active_set`), Clarabel when it finds no
    /// KKT point.
    #[default]
    ActiveSet,
    /// Clarabel always (the reference).
    Clarabel,
}

/// Weights and limits of the ID-CLF-QP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdClfQpConfig {
    /// The outputs in stance.
    pub outputs: StanceOutputs,
    /// RES-CLF ε ∈ (0, 1].
    pub epsilon: f64,
    /// Diagonal of the CARE weight Q (4: y_knee, y_ankle, ẏ_knee, ẏ_ankle), > 0.
    pub clf_q: [f64; 2 * N_OUT],
    /// Which rate the CLF condition demands.
    pub rate_bound: RateBound,
    /// K_p of ν_pd per output (1/s²).
    pub kp: [f64; N_OUT],
    /// K_d of ν_pd per output (1/s).
    pub kd: [f64; N_OUT],
    /// w_y, weight of the output tracking term.
    pub output_weight: f64,
    /// w_c, weight of the soft holonomic (flat-foot) constraint term.
    pub contact_weight: f64,
    /// σ_q̈ (regularisation of q̈).
    pub qdd_regularization: f64,
    /// σ_u (regularisation of u, per (N·m)²).
    pub torque_regularization: f64,
    /// σ_λ (regularisation of λ, per N²).
    pub lambda_regularization: f64,
    /// ρ, linear penalty on the CLF relaxation ζ.
    pub relaxation_penalty: f64,
    /// σ_ζ, small quadratic weight on ζ (keeps the Hessian positive definite).
    pub relaxation_quadratic: f64,
    /// u_max per joint (N·m).
    pub torque_limit: [f64; N_OUT],
    /// ε̄ of the estimate-to-state-stable term, `None` for the plain CLF condition.
    pub ess_eps_bar: Option<f64>,
    /// Solver settings.
    pub settings: QpSettings,
    /// Full or condensed problem for the solver.
    pub formulation: QpFormulation,
    /// The solver of the condensed problem (the full one is always Clarabel's).
    pub method: QpMethod,
}

impl Default for IdClfQpConfig {
    fn default() -> Self {
        Self {
            outputs: StanceOutputs::default(),
            epsilon: 0.2,
            clf_q: [1.0; 2 * N_OUT],
            rate_bound: RateBound::default(),
            kp: [100.0, 100.0],
            kd: [20.0, 20.0],
            output_weight: 1.0,
            contact_weight: 10.0,
            qdd_regularization: 1e-6,
            torque_regularization: 1e-6,
            lambda_regularization: 1e-8,
            relaxation_penalty: 10.0,
            relaxation_quadratic: 1e-4,
            torque_limit: [80.0, 120.0],
            ess_eps_bar: None,
            settings: QpSettings::tuned(),
            formulation: QpFormulation::default(),
            method: QpMethod::default(),
        }
    }
}

impl IdClfQpConfig {
    /// Checks every number against [`crate::limits`] (names the field of `[controller]`).
    pub fn validate(&self) -> Result<(), IdClfSetupError> {
        Ok(self.check_limits()?)
    }
}
