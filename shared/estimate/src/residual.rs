//! The residual-dynamics estimate of the interaction force F̂ (joint space).
//!
//! The plant obeys D(q) q̈ + H(q, q̇) = B τ + J_cᵀ λ + F. Between two samples k−1 and k the
//! measured velocities give q̈_est,k−1 = (q̇_k − q̇_k−1)/(t_k − t_k−1); the model with the
//! torque and constraint wrench used at k−1 gives D q̈_exp,k−1 = B τ + J_cᵀλ − H, so
//!
//! F̂_k−1 = D(q_k−1)(q̈_est − q̈_exp) = D(q_k−1) q̈_est − (B τ + J_cᵀλ − H(q_k−1, q̇_k−1)),
//!
//! computed in the second form: D is multiplied, never inverted or factorised (inverting
//! the ill-conditioned floating-base D would amplify the velocity noise). The single
//! estimates are averaged over the last `window` values in a fixed-capacity ring buffer
//! (the study's mean, or the lag-free [`WindowFit::Ramp`] weights).
//!
//! D and H do not depend on the base x, z (translation invariance) nor on ẋ, ż (Galilean
//! invariance), but the base rows of q̈_est are differences of the fused base velocity:
//! where fusion propagates the base (swing) or re-anchors it (heel strike), those rows
//! carry that estimate's error.

use nalgebra::SVector;
use stance_model::{Coords, Model};
use stance_msgs::{Actuation, ActuationSource, Command, N_DOF, N_JOINTS};

use crate::config::{ResidualConfig, WindowFit};
use crate::ramp::{ramp_coefficients, ramp_weight};

/// Most single estimates the moving average can hold.
pub const MAX_WINDOW: usize = 64;

/// Index of the first actuated joint in q (B = [0; I] maps joint torques there).
const FIRST_JOINT: usize = N_DOF - N_JOINTS;

/// One measured sample k with what the controller applied during [t_k, t_k+1).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualSample {
    /// Time stamp t_k (s).
    pub t: f64,
    /// Configuration q_k (m, m, rad, rad, rad).
    pub q: Coords<N_DOF>,
    /// Measured velocity q̇_k (m/s, m/s, rad/s, rad/s, rad/s).
    pub qd: Coords<N_DOF>,
}

impl ResidualSample {
    /// The sample of a fused `state` at its measurement time (`stamp_ns` · 1e−9 s), or `None`
    /// unless every bit a model-based controller needs
    /// ([`stance_msgs::state_valid::FOR_CONTROL`]) is set.
    pub fn from_state(state: &stance_msgs::State) -> Option<Self> {
        use stance_msgs::state_valid::FOR_CONTROL;
        (state.valid & FOR_CONTROL == FOR_CONTROL).then(|| Self {
            t: state.header.stamp_ns as f64 * 1e-9,
            q: Coords::from(state.q),
            qd: Coords::from(state.qd),
        })
    }
}

/// The generalized forces the controller used at cycle k−1: its joint torques τ and its
/// constraint wrench J_cᵀλ (zero if it modelled no contact).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Applied {
    /// Joint torques, knee and ankle (N·m).
    pub torque: [f64; N_JOINTS],
    /// J_cᵀ λ in joint space (N, N, N·m, N·m, N·m).
    pub constraint: Coords<N_DOF>,
}

impl Applied {
    /// No torque, no constraint.
    pub fn zero() -> Self {
        Self {
            torque: [0.0; N_JOINTS],
            constraint: Coords::zeros(),
        }
    }

    /// B τ + J_cᵀλ.
    pub fn generalized(&self) -> Coords<N_DOF> {
        let mut g = self.constraint;
        for (j, t) in self.torque.iter().enumerate() {
            g[FIRST_JOINT + j] += t;
        }
        g
    }
}

/// What the cycle owner's report says the residual should take as applied.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Reported {
    /// The owner's torque, with the constraint wrench of the command it applied (none
    /// behind its own safe torque or with no controller: the ground then sits in the
    /// residual, which the QP's contact projection takes out again).
    Applied(Applied),
    /// The owner did not report: the caller falls back to the command of k−1.
    Unreported,
    /// The report names a command not in hand or not one it could have applied (on time:
    /// the command of k−1; held: an earlier one), gives a torque past the joints' limits, or
    /// a source no one knows (a corrupt report passed on by fusion): no estimate from this
    /// cycle.
    Unusable,
}

impl Reported {
    /// Reads the `report` that came with state `k` (about [t_k−1, t_k)), with the command it
    /// names (`command_seq`) if the caller has it; `max_torque` is the joints' effort limit
    /// (N·m, knee and ankle), which no owner applies past.
    pub fn of(
        report: &Actuation,
        command: Option<&Command>,
        k: u64,
        max_torque: [f64; N_JOINTS],
    ) -> Self {
        let in_limits = report
            .torque
            .iter()
            .zip(max_torque)
            .all(|(t, m)| t.is_finite() && t.abs() <= m * (1.0 + 1e-9));
        let source = report.source();
        if source == Some(ActuationSource::Unreported) {
            return Self::Unreported;
        }
        if !in_limits {
            return Self::Unusable;
        }
        // Whether the named command is one the owner could have applied in [t_k−1, t_k):
        // on time, the command of k−1; held, an earlier one.
        let could_apply = match source {
            None | Some(ActuationSource::Unreported) => return Self::Unusable,
            Some(ActuationSource::Safe | ActuationSource::NoController) => None,
            Some(ActuationSource::Command) => Some(report.command_seq.checked_add(1) == Some(k)),
            Some(ActuationSource::Held) => Some(report.command_seq.saturating_add(1) < k),
        };
        let constraint = match (could_apply, command) {
            (None, _) => Coords::zeros(),
            (Some(true), Some(c))
                if c.header.seq == report.command_seq
                    && c.constraint_force.iter().all(|v| v.is_finite()) =>
            {
                Coords::from(c.constraint_force)
            }
            _ => return Self::Unusable,
        };
        Self::Applied(Applied {
            torque: report.torque,
            constraint,
        })
    }
}

/// Why a residual step gave no estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum ResidualError {
    /// A number in the sample or in the applied forces is NaN or infinite.
    #[error("non-finite sample or applied force")]
    NonFinite,
    /// t_k ≤ t_k−1 (time going backwards or a repeated stamp): the sample is rejected and
    /// the previous one kept.
    #[error("time stamp not after the previous one")]
    TimeNotIncreasing,
    /// t_k − t_k−1 is below the configured minimum: not the next cycle; the sample is
    /// rejected and the previous one kept.
    #[error("time stamp too close to the previous one")]
    TooSoon,
    /// t_k − t_k−1 exceeds the configured maximum: the history is restarted from this sample.
    #[error("gap between samples longer than allowed")]
    Gap,
    /// The model evaluation failed (overflow from absurd magnitudes).
    #[error("model evaluation failed")]
    Model,
}

/// The force estimate of one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResidualEstimate {
    /// The last `count` single estimates combined by the configured fit (N, N, N·m, N·m,
    /// N·m).
    pub force: Coords<N_DOF>,
    /// The single estimate F̂_k−1 of this step.
    pub single: Coords<N_DOF>,
    /// How many single estimates the average holds (≤ the configured window).
    pub count: usize,
    /// Time t_k−1 the estimate refers to (s).
    pub t: f64,
}

/// The residual estimator: the previous sample and the ring buffer of single estimates.
#[derive(Debug, Clone)]
pub struct ResidualEstimator {
    config: ResidualConfig,
    prev: Option<ResidualSample>,
    ring: [SVector<f64, N_DOF>; MAX_WINDOW],
    head: usize,
    len: usize,
    rejected: u64,
    /// Low-passed model side B τ + J_cᵀλ − H (when configured).
    model_side: Option<SVector<f64, N_DOF>>,
    /// [`WindowFit::Ramp`]: the weights' coefficients for every length the window passes
    /// through (index = length; below 3 there are none and the mean is used).
    ramp: [Option<[f64; 3]>; MAX_WINDOW + 1],
}

impl ResidualEstimator {
    /// An estimator with a validated configuration.
    pub fn new(config: ResidualConfig) -> Result<Self, crate::config::ConfigError> {
        config.validate()?;
        let mut ramp = [None; MAX_WINDOW + 1];
        if config.fit == WindowFit::Ramp {
            for (n, slot) in ramp.iter_mut().enumerate().take(config.window + 1).skip(3) {
                *slot = Some(ramp_coefficients(n).ok_or(
                    crate::config::ConfigError::OutOfRange {
                        field: "residual.window",
                        value: config.window as f64,
                        allowed: "an integer from 3 to 64 with the ramp fit",
                    },
                )?);
            }
        }
        Ok(Self {
            ramp,
            config,
            prev: None,
            ring: [SVector::zeros(); MAX_WINDOW],
            head: 0,
            len: 0,
            rejected: 0,
            model_side: None,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ResidualConfig {
        &self.config
    }

    /// Inputs rejected since construction.
    pub fn rejected(&self) -> u64 {
        self.rejected
    }

    /// Forgets the previous sample and the averaged values (e.g. after invalid state).
    pub fn reset(&mut self) {
        self.prev = None;
        self.head = 0;
        self.len = 0;
        self.model_side = None;
    }

    /// Takes sample k and the forces applied at k−1; returns F̂_k−1 averaged, or `Ok(None)`
    /// on the first sample (nothing to difference yet). Allocation-free.
    pub fn step(
        &mut self,
        model: &Model<N_DOF>,
        sample: &ResidualSample,
        applied_prev: &Applied,
    ) -> Result<Option<ResidualEstimate>, ResidualError> {
        let r = self.step_inner(model, sample, applied_prev);
        if r.is_err() {
            self.rejected += 1;
        }
        r
    }

    fn step_inner(
        &mut self,
        model: &Model<N_DOF>,
        sample: &ResidualSample,
        applied_prev: &Applied,
    ) -> Result<Option<ResidualEstimate>, ResidualError> {
        let finite = sample.t.is_finite()
            && sample
                .q
                .iter()
                .chain(sample.qd.iter())
                .all(|v| v.is_finite())
            && applied_prev.torque.iter().all(|v| v.is_finite())
            && applied_prev.constraint.iter().all(|v| v.is_finite());
        if !finite {
            return Err(ResidualError::NonFinite);
        }
        let Some(prev) = self.prev else {
            self.prev = Some(*sample);
            return Ok(None);
        };
        let dt = sample.t - prev.t;
        if dt <= 0.0 {
            return Err(ResidualError::TimeNotIncreasing);
        }
        if dt < self.config.min_dt {
            return Err(ResidualError::TooSoon);
        }
        if dt > self.config.max_dt {
            // Differencing across a gap would be wrong: restart from this sample.
            self.reset();
            self.prev = Some(*sample);
            return Err(ResidualError::Gap);
        }
        self.prev = Some(*sample);
        let (d_qdd, side) = residual_terms(model, &prev, sample.qd, dt, applied_prev)?;
        let side = match self.config.applied_cutoff_hz {
            Some(hz) => {
                let rc = 1.0 / (2.0 * core::f64::consts::PI * hz);
                let filtered = match self.model_side {
                    None => side,
                    Some(y) => y + (side - y) * (dt / (dt + rc)),
                };
                self.model_side = Some(filtered);
                filtered
            }
            None => side,
        };
        let single = d_qdd - side;
        if !single.iter().all(|v| v.is_finite()) {
            return Err(ResidualError::Model);
        }
        Ok(Some(self.push(single, prev.t)))
    }

    fn push(&mut self, single: Coords<N_DOF>, t: f64) -> ResidualEstimate {
        let window = self.config.window.clamp(1, MAX_WINDOW);
        self.head = (self.head + 1) % MAX_WINDOW;
        if let Some(slot) = self.ring.get_mut(self.head) {
            *slot = single;
        }
        self.len = (self.len + 1).min(window);
        // The ramp fit over what the window holds from 3 estimates on (after a start, a
        // reset or a gap too, so that F̂ does not step when the window fills); the mean
        // below that and always for WindowFit::Mean.
        let ramp = self.ramp.get(self.len).copied().flatten();
        let mut sum = SVector::<f64, N_DOF>::zeros();
        for i in 0..self.len {
            let idx = (self.head + MAX_WINDOW - i) % MAX_WINDOW;
            if let Some(v) = self.ring.get(idx) {
                match &ramp {
                    Some(c) => sum += v * ramp_weight(c, i),
                    None => sum += v,
                }
            }
        }
        if ramp.is_none() {
            sum /= self.len as f64;
        }
        ResidualEstimate {
            force: sum,
            single,
            count: self.len,
            t,
        }
    }
}

/// F̂_k−1 = D(q_k−1) (q̇_k − q̇_k−1)/dt − (B τ + J_cᵀλ − H(q_k−1, q̇_k−1)), without D⁻¹.
pub fn single_estimate(
    model: &Model<N_DOF>,
    prev: &ResidualSample,
    qd_now: Coords<N_DOF>,
    dt: f64,
    applied_prev: &Applied,
) -> Result<Coords<N_DOF>, ResidualError> {
    let (d_qdd, side) = residual_terms(model, prev, qd_now, dt, applied_prev)?;
    let f = d_qdd - side;
    if f.iter().all(|v| v.is_finite()) {
        Ok(f)
    } else {
        Err(ResidualError::Model)
    }
}

/// The two sides of the residual: D(q_k−1) q̈_est and B τ + J_cᵀλ − H(q_k−1, q̇_k−1).
fn residual_terms(
    model: &Model<N_DOF>,
    prev: &ResidualSample,
    qd_now: Coords<N_DOF>,
    dt: f64,
    applied_prev: &Applied,
) -> Result<(Coords<N_DOF>, Coords<N_DOF>), ResidualError> {
    let k = model
        .kinematics(&prev.q, &prev.qd)
        .map_err(|_| ResidualError::Model)?;
    let d = k.mass_matrix();
    let h = k.nonlinear_effects().map_err(|_| ResidualError::Model)?;
    let qdd_est = (qd_now - prev.qd) / dt;
    let out = (d * qdd_est, applied_prev.generalized() - h);
    if out.0.iter().chain(out.1.iter()).all(|v| v.is_finite()) {
        Ok(out)
    } else {
        Err(ResidualError::Model)
    }
}
