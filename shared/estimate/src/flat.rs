//! Flat-foot detection and the pitch it gives (the inverse kinematics of the encoders).
//!
//! The foot's angle to the ground is the thigh pitch plus the knee and ankle angles with the
//! signs of the model's axes, φ = pitch + φ₀ + s_k knee + s_a ankle (a planar chain: angles
//! add), and its rate ω_f = pitch rate + s_k knee rate + s_a ankle rate, all measured (gyro and
//! joint rates). In stance, a foot whose rate stays below `flat_rate` for `flat_min_s` is flat
//! on the ground (heel and toe rockers turn it at 2–5 rad/s), and then φ = 0 on level ground:
//! the pitch is −(φ₀ + s_k knee + s_a ankle), exact to the encoders' resolution.

use stance_model::{Coords, FrameId, Model};
use stance_msgs::N_DOF;

use crate::config::PitchConfig;

/// The foot's angle relative to the thigh as a linear function of the joints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FootAngle {
    /// φ₀: the foot's angle with the thigh vertical and both joints at 0 (rad).
    offset: f64,
    /// s_k, s_a: ∂φ/∂knee and ∂φ/∂ankle (±1).
    signs: [f64; 2],
}

impl FootAngle {
    /// Reads the signs off the model's foot frame (`foot`).
    pub fn from_model(model: &Model<N_DOF>, foot: FrameId) -> Option<Self> {
        let angle = |k: f64, a: f64| {
            model
                .frame_pose(&Coords::<N_DOF>::from([0.0, 0.0, 0.0, k, a]), foot)
                .ok()
                .map(|p| p.angle)
        };
        let (z, k, a) = (angle(0.0, 0.0)?, angle(1.0, 0.0)?, angle(0.0, 1.0)?);
        Some(Self {
            offset: z,
            signs: [k - z, a - z],
        })
    }

    /// φ − pitch at the joint angles (rad).
    pub fn relative(&self, joints: [f64; 2]) -> f64 {
        self.offset + self.signs[0] * joints[0] + self.signs[1] * joints[1]
    }

    /// ω_f − pitch rate at the joint rates (rad/s).
    pub fn relative_rate(&self, rates: [f64; 2]) -> f64 {
        self.signs[0] * rates[0] + self.signs[1] * rates[1]
    }
}

/// The detector's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FlatFoot {
    foot: FootAngle,
    /// Since when (s) the foot has been still in stance.
    still_since: Option<f64>,
}

impl FlatFoot {
    /// A detector for the foot of `foot`.
    pub fn new(foot: FootAngle) -> Self {
        Self {
            foot,
            still_since: None,
        }
    }

    /// The foot-angle map.
    pub fn foot(&self) -> &FootAngle {
        &self.foot
    }

    /// At time t (s): in stance (`stance`), with the thigh's pitch rate (rad/s) and the joint
    /// angles and rates, the pitch at which the foot is flat, when it is flat now; `None`
    /// otherwise (or without the inputs).
    pub fn step(
        &mut self,
        cfg: &PitchConfig,
        stance: bool,
        pitch_rate: Option<f64>,
        joints: Option<([f64; 2], [f64; 2])>,
        t: f64,
    ) -> Option<f64> {
        let still = match (stance, pitch_rate, joints) {
            (true, Some(w), Some((_, rates))) => {
                (w + self.foot.relative_rate(rates)).abs() < cfg.flat_rate
            }
            _ => false,
        };
        if !still {
            self.still_since = None;
            return None;
        }
        let since = *self.still_since.get_or_insert(t);
        let (angles, _) = joints?;
        (t - since >= cfg.flat_min_s).then(|| -self.foot.relative(angles))
    }
}
