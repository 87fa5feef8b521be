//! The human the controller does not know. Its action on the leg is a wrench at the socket —
//! the interaction force: an impedance toward where the human wants the hip and thigh, plus
//! the weight it bears through the prosthesis stance.
//!
//! - [`walk`] (`mode = "walk"`, the default): one gait with the prosthesis, consistent by
//!   construction — in stance the hip target is the reference's posture placed on the
//!   stance foot, and the human's stride phase is read off the leg's state;
//! - [`clock`] (`mode = "walk-clock"`): a hip path on a clock, independent of the
//!   reference, a disturbance scenario; and `mode = "stand"`.

pub mod clock;
mod table;
pub mod walk;

use crate::config::{HumanConfig, HumanMode};
use stance_gait::GaitReference;
use stance_gait::data::GaitData;
use stance_model::{Coords, Model};

pub use clock::ClockHuman;
pub use table::Table;
pub use walk::{TOE_OFF, WalkHuman, WalkPhase};

use crate::N;
use crate::contact::ContactForces;

/// Why the walking human could not be built from the reference.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum HumanSetupError {
    /// The model lacks the heel or toe frame.
    #[error("the model has no `heel` or `toe` frame for the stance foot")]
    Frames,
    /// The stance reference lacks a knee or an ankle output.
    #[error(
        "the walking human needs the stance reference's knee and ankle outputs (mode = \"walk\"); use mode = \"walk-clock\" for a reference without them"
    )]
    Outputs,
    /// The reference could not be evaluated.
    #[error("the stance reference or the leg's kinematics could not be evaluated")]
    Reference,
    /// No thigh pitch gives the stance phase variable's value.
    #[error("no thigh pitch reproduces the stance phase variable along the reference")]
    Phase,
    /// The hip does not move forward monotonically over the stance foot.
    #[error("along the stance reference the hip does not move forward over the foot monotonically")]
    NotProgressing,
    /// The swing phase variable is not the thigh angle.
    #[error("the walking human needs a thigh-angle swing phase variable with distinct end points")]
    SwingPhase,
}

/// The human of the configured mode.
#[derive(Debug, Clone)]
pub enum Human {
    /// Consistent with the prosthesis reference.
    Walk(Box<WalkHuman>),
    /// On a clock (walk-clock) or standing.
    Clock(Box<ClockHuman>),
}

impl Human {
    /// The human of `cfg.mode`.
    pub fn new(
        cfg: &HumanConfig,
        model: &Model<N>,
        reference: &GaitReference,
        gait: &GaitData,
    ) -> Result<Self, HumanSetupError> {
        Ok(match cfg.mode {
            HumanMode::Walk => Self::Walk(Box::new(WalkHuman::new(cfg, model, reference, gait)?)),
            HumanMode::WalkClock | HumanMode::Stand => {
                Self::Clock(Box::new(ClockHuman::new(cfg, gait, 0.0)))
            }
        })
    }

    /// The configuration.
    pub fn config(&self) -> &HumanConfig {
        match self {
            Self::Walk(w) => w.config(),
            Self::Clock(c) => c.config(),
        }
    }

    /// Stride period T (s) of the configured cadence.
    pub fn stride_period(&self) -> f64 {
        match self {
            Self::Walk(w) => w.stride_period(),
            Self::Clock(c) => c.stride_period(),
        }
    }

    /// The initial posture (q, q̇) with the hip at x = 0 and z relative to the lowest
    /// contact point (the plant puts that on the ground), and starts the human's stride
    /// there: heel strike of the gait when walking, upright when standing.
    pub fn start(&mut self, lower: [f64; 2], upper: [f64; 2]) -> (Coords<N>, Coords<N>) {
        match self {
            Self::Walk(w) => w.start(),
            Self::Clock(c) => {
                let mut q = Coords::<N>::zeros();
                let mut qd = Coords::<N>::zeros();
                if c.config().mode == HumanMode::WalkClock {
                    let target = c.target(0.0);
                    let (joints, rates) = c.joint_posture(0.0);
                    q[2] = target.pos[2];
                    qd[0] = target.vel[0];
                    qd[2] = target.vel[2];
                    for j in 0..2 {
                        q[3 + j] = joints[j].clamp(lower[j], upper[j]);
                        qd[3 + j] = rates[j];
                    }
                }
                (q, qd)
            }
        }
    }

    /// The human's generalized force on the base coordinates (x: N, z: N, pitch: N·m) at
    /// time t, base state (pos, vel) and the ground contact of that instant; the walking
    /// human also advances its stride phase here.
    pub fn force(
        &mut self,
        t: f64,
        pos: &[f64; 3],
        vel: &[f64; 3],
        contact: &ContactForces,
    ) -> [f64; 3] {
        match self {
            Self::Walk(w) => w.force(t, pos, vel, contact),
            Self::Clock(c) => c.base_force(t, pos, vel, contact.normal_total()),
        }
    }
}
