//! Base (hip) position x, z by stance-foot kinematics.
//!
//! Assumption: in stance the foot does not slip and rolls over its sole on level ground:
//! over the heel while its angle to the ground φ is positive (toe up, after heel strike),
//! flat at φ = 0, over the toe while φ < 0 (heel off, before toe-off). The heel's place on
//! the ground, H (x of the heel with the foot flat, at `ground_height`), is fixed from heel
//! strike to the next heel strike, so the pivot is P = H while φ ≥ 0 and P = H + (sole, 0)
//! while φ < 0 (the same foot pose at φ = 0). With r(q) the pivot relative to the hip from
//! the model's forward kinematics,
//!
//!   (x, z) = P − r,   (ẋ, ż) = −∂r/∂(pitch, knee, ankle) · (pitch̄, kneė, anklė).
//!
//! φ comes from the fused pitch (the gyro in the rockers, the encoders when flat) and the
//! joints. At heel strike H is placed under the current hip estimate's heel, H_x = x̂ + r_x,
//! so x advances from stride to stride. In swing the hip keeps the forward speed it had at
//! the end of stance (a low-passed ẋ): x ← x + v̄ dt, z is held and ż = 0. This is a
//! propagation, not a measurement; it is replaced at the next heel strike.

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

/// The sole's contact points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Sole {
    /// The heel point (on the sole).
    pub heel: FrameId,
    /// The toe point (on the sole).
    pub toe: FrameId,
    /// Heel-to-toe distance along the sole (m).
    pub length: f64,
}

impl Sole {
    /// The heel and toe frames of the model; the sole's length from their distance with
    /// every angle at zero.
    pub fn from_model(model: &Model<N_DOF>, heel: FrameId, toe: FrameId) -> Option<Self> {
        let q = Coords::<N_DOF>::zeros();
        let h = model.frame_pose(&q, heel).ok()?;
        let t = model.frame_pose(&q, toe).ok()?;
        let length = (t.x - h.x).hypot(t.z - h.z);
        (length > 0.0).then_some(Self { heel, toe, length })
    }
}

/// The leg's chain below the hip at one instant, as fusion knows it.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegPose {
    /// (pitch, knee, ankle) (rad).
    pub angles: [f64; 3],
    /// Their rates (rad/s).
    pub rates: [f64; 3],
    /// The foot's angle to the ground φ (rad, toe up positive).
    pub foot_angle: f64,
}

/// The estimator's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaseEstimator {
    sole: Sole,
    /// H: the heel's x with the foot flat, and the ground's height (m).
    anchor: Option<Vector2<f64>>,
    position: Vector2<f64>,
    swing_speed: f64,
    /// The anchor belongs to the current stance.
    in_stance: bool,
    /// Place the anchor afresh at the next stance step ([`BaseEstimator::reanchor`]).
    reanchor: bool,
}

/// A frame's position relative to the hip and its velocity for the rates of (pitch, knee,
/// ankle).
pub fn point_from_hip(
    model: &Model<N_DOF>,
    frame: FrameId,
    angles: [f64; 3],
    rates: [f64; 3],
) -> Option<(Vector2<f64>, Vector2<f64>)> {
    let q = Coords::<N_DOF>::from([0.0, 0.0, angles[0], angles[1], angles[2]]);
    let qd = Coords::<N_DOF>::from([0.0, 0.0, rates[0], rates[1], rates[2]]);
    let k = model.kinematics(&q, &qd).ok()?;
    let pose = k.frame_pose(frame).ok()?;
    let j = k.frame_jacobian(frame).ok()?;
    let v = j.fixed_rows::<2>(0) * qd;
    Some((Vector2::new(pose.x, pose.z), Vector2::new(v[0], v[1])))
}

impl BaseEstimator {
    /// An estimator rolling over `sole`.
    pub fn new(sole: Sole) -> Self {
        Self {
            sole,
            anchor: None,
            position: Vector2::zeros(),
            swing_speed: 0.0,
            in_stance: false,
            reanchor: false,
        }
    }

    /// Places the pivot afresh at the next stance step, under the hip estimate as at heel
    /// strike: after the pitch was moved (the sole's tilt estimate changed), so that the
    /// base neither jumps nor slides. The foot is flat then.
    pub fn reanchor(&mut self) {
        self.reanchor = true;
    }

    /// The heel's place on the ground in the current or last stance (m).
    pub fn anchor(&self) -> Option<Vector2<f64>> {
        self.anchor
    }

    /// Advances by `dt` (s) with the leg at `pose`. `None` before the first stance, for an
    /// unknown domain or on a model failure.
    pub fn step(
        &mut self,
        model: &Model<N_DOF>,
        cfg: &BaseConfig,
        domain: Domain,
        pose: LegPose,
        dt: f64,
    ) -> Option<BaseEstimate> {
        let LegPose {
            angles,
            rates,
            foot_angle,
        } = pose;
        match domain {
            Domain::Stance => {
                let (heel, heel_v) = point_from_hip(model, self.sole.heel, angles, rates)?;
                if !self.in_stance || self.anchor.is_none() || self.reanchor {
                    // Heel strike: the heel lands under the current hip estimate.
                    let hx = self.position.x + heel.x;
                    self.anchor = Some(Vector2::new(hx, cfg.ground_height));
                    self.in_stance = true;
                    self.reanchor = false;
                }
                let a = self.anchor?;
                let (pivot, r, rd) = if foot_angle >= 0.0 {
                    (a, heel, heel_v)
                } else {
                    let (toe, toe_v) = point_from_hip(model, self.sole.toe, angles, rates)?;
                    (a + Vector2::new(self.sole.length, 0.0), toe, toe_v)
                };
                self.position = pivot - r;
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
