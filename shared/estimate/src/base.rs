//! Base (hip) position x, z by stance-foot kinematics.
//!
//! Assumption: in stance the foot is flat on the ground and does not slip, so the ankle
//! axis stays at one world point A from heel strike to the next heel strike, at the height
//! `ground_height + h_ankle` (h_ankle: ankle axis above the sole, from the model). With
//! r(pitch, knee) the ankle relative to the hip from the model's forward kinematics,
//!
//!   (x, z) = A − r,   (ẋ, ż) = −∂r/∂(pitch, knee) · (pitch̄, kneė).
//!
//! At heel strike A is placed under the current hip estimate, A_x = x̂ + r_x, so x advances
//! from stride to stride. In swing the hip keeps the forward speed it had at the end of
//! stance (a low-passed ẋ): x ← x + v̄ dt, z is held and ż = 0. This is a propagation, not a
//! measurement; it is replaced at the next heel strike.

use nalgebra::Vector2;
use stance_model::{Coords, FrameId, Model};
use stance_msgs::{Domain, N_DOF};

use crate::config::BaseConfig;

/// Base position and velocity.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseEstimate {
    /// (x, z) of the hip (m).
    pub position: Vector2<f64>,
    /// (ẋ, ż) (m/s).
    pub velocity: Vector2<f64>,
}

/// The estimator's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseEstimator {
    ankle: FrameId,
    ankle_height: f64,
    anchor: Option<Vector2<f64>>,
    position: Vector2<f64>,
    swing_speed: f64,
    /// The anchor belongs to the current stance.
    in_stance: bool,
}

/// Ankle position relative to the hip and its Jacobian columns for (pitch, knee, ankle).
pub fn ankle_from_hip(
    model: &Model<N_DOF>,
    ankle: FrameId,
    pitch: f64,
    knee: f64,
    ankle_angle: f64,
    rates: [f64; 3],
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let q = Coords::<N_DOF>::from([0.0, 0.0, pitch, knee, ankle_angle]);
    let qd = Coords::<N_DOF>::from([0.0, 0.0, rates[0], rates[1], rates[2]]);
    let k = model.kinematics(&q, &qd).ok()?;
    let pose = k.frame_pose(ankle).ok()?;
    let j = k.frame_jacobian(ankle).ok()?;
    let v = j.fixed_rows::<2>(0) * qd;
    Some((Vector2::new(pose.x, pose.z), Vector2::new(v[0], v[1])))
}

impl BaseEstimator {
    /// `ankle`: the frame on the ankle axis (the `foot` link); `ankle_height`: its height
    /// above the sole (m).
    pub fn new(ankle: FrameId, ankle_height: f64) -> Self {
        Self {
            ankle,
            ankle_height,
            anchor: None,
            position: Vector2::zeros(),
            swing_speed: 0.0,
            in_stance: false,
        }
    }

    /// The stance ankle point in the world, once a stance has been seen (m).
    pub fn anchor(&self) -> Option<Vector2<f64>> {
        self.anchor
    }

    /// Advances by `dt` (s). `angles` = (pitch, knee, ankle) (rad), `rates` their rates.
    /// `None` before the first stance, for an unknown domain or on a model failure.
    pub fn step(
        &mut self,
        model: &Model<N_DOF>,
        cfg: &BaseConfig,
        domain: Domain,
        angles: [f64; 3],
        rates: [f64; 3],
        dt: f64,
    ) -> Option<BaseEstimate> {
        match domain {
            Domain::Stance => {
                let (r, rd) =
                    ankle_from_hip(model, self.ankle, angles[0], angles[1], angles[2], rates)?;
                if !self.in_stance || self.anchor.is_none() {
                    // Heel strike: the ankle is planted under the current hip estimate.
                    let ax = self.position.x + r.x;
                    self.anchor = Some(Vector2::new(ax, cfg.ground_height + self.ankle_height));
                    self.in_stance = true;
                }
                let a = self.anchor?;
                self.position = a - r;
                let velocity = -rd;
                let alpha = dt / (dt + cfg.swing_velocity_tau);
                self.swing_speed += alpha * (velocity.x - self.swing_speed);
                Some(BaseEstimate {
                    position: self.position,
                    velocity,
                })
            }
            Domain::Swing => {
                self.in_stance = false;
                self.anchor?;
                self.position.x += self.swing_speed * dt;
                Some(BaseEstimate {
                    position: self.position,
                    velocity: Vector2::new(self.swing_speed, 0.0),
                })
            }
            Domain::Unknown => {
                self.in_stance = false;
                None
            }
        }
    }
}
