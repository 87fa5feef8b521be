//! The sensed interaction force: the socket load cell wrench (world frame) projected to
//! joint space through the socket Jacobian transpose, F = J_socket(q)ᵀ w.
//!
//! The wrench w = (Fx, Fz, M) is the human's action on the prosthesis at the socket frame
//! origin, world axes, with M the planar moment about −y (positive turns +x towards +z,
//! the sign of the model's planar angles), so that wᵀ δp = Fᵀ δq is the virtual work.

use nalgebra::Vector3;
use stance_model::{Coords, FrameId, Model};
use stance_msgs::N_DOF;

/// Why the sensed projection gave no force.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum SensedError {
    /// q or the wrench holds NaN or infinity.
    #[error("non-finite configuration or wrench")]
    NonFinite,
    /// The model evaluation failed (foreign frame handle or overflow).
    #[error("model evaluation failed")]
    Model,
}

/// F = J_socket(q)ᵀ w (N, N, N·m, N·m, N·m). Allocation-free.
pub fn sensed_force(
    model: &Model<N_DOF>,
    socket: FrameId,
    q: &Coords<N_DOF>,
    wrench_world: &[f64; 3],
) -> Result<Coords<N_DOF>, SensedError> {
    if !(q.iter().all(|v| v.is_finite()) && wrench_world.iter().all(|v| v.is_finite())) {
        return Err(SensedError::NonFinite);
    }
    let j = model
        .frame_jacobian(q, socket)
        .map_err(|_| SensedError::Model)?;
    let f = j.transpose() * Vector3::from(*wrench_world);
    if f.iter().all(|v| v.is_finite()) {
        Ok(f)
    } else {
        Err(SensedError::Model)
    }
}

/// The load cell reading (socket frame: Fx, Fy, Fz, Mx, My, Mz; My about +y as a 6-axis
/// cell reports it) rotated into the world frame with the socket angle (rad, about −y):
/// returns (Fx, Fz, M) with M about −y, i.e. M = −My.
pub fn load_cell_to_world(load_cell: &[f64; 6], socket_angle: f64) -> [f64; 3] {
    let (s, c) = socket_angle.sin_cos();
    let (fx, fz, my) = (load_cell[0], load_cell[2], load_cell[4]);
    // Frame rotated by +angle about −y: x̂ = (c, s), ẑ = (−s, c) in world (x, z).
    [c * fx - s * fz, s * fx + c * fz, -my]
}
