//! # stance-model — planar rigid-body dynamics of a human–prosthesis leg
//!
//! Loads a serial chain from URDF text (parsed with `urdf-rs`; the caller reads the file),
//! puts it on a planar floating base and evaluates, without allocating and without I/O:
//! forward kinematics, the mass matrix D(q) (composite rigid body), H(q, q̇) = C q̇ + G,
//! G(q) and inverse dynamics (recursive Newton–Euler), frame and point Jacobians and J̇q̇.
//! The results are checked against Pinocchio (`scripts/pinocchio_fixtures.py`).
//!
//! ## Conventions (fixed for the whole project)
//!
//! - **World**: x forward, z up, y to the walker's left. Gravity defaults to −9.81 m/s²
//!   along z ([`STANDARD_GRAVITY`]); it is a parameter.
//! - **Coordinates**: `q = [x, z, pitch, joint_1, …, joint_m]`, `N = 3 + m`. For the
//!   shipped leg (`config/model/prosthesis.urdf`) N = 5: base x (m), base z (m), base pitch
//!   (rad), knee (rad), ankle (rad). q̇ is the time derivative of q.
//! - **Planar base**: not in the URDF. The model prepends x prismatic, z prismatic (along
//!   the world axes) and pitch revolute about −y, and attaches the URDF root link (the
//!   socket / residual thigh) to it: (x, z) is the root link's frame origin, pitch its angle.
//! - **Angles**: every planar angle is a rotation about −y — positive turns +x towards +z
//!   (counter-clockwise when the walker faces right). Base pitch is the thigh angle from the
//!   vertical, positive when the thigh swings forward (hip flexion). A revolute URDF joint
//!   with axis −y adds +q to the planar angle, one with axis +y adds −q; the signs of the
//!   joints live in the URDF, so the shipped leg has knee axis +y (flexion positive) and
//!   ankle axis −y (dorsiflexion positive) and the code stays generic.
//! - **Frames**: every URDF link is a frame. Links attached by fixed joints (e.g. `socket`,
//!   `heel`, `toe`) are frames of the body they are fixed to, and their inertia is merged
//!   into that body, as Pinocchio does. Frame Jacobians have rows (ẋ, ż, angle rate) of the
//!   frame origin in world axes (Pinocchio's LOCAL_WORLD_ALIGNED linear x, linear z and −
//!   angular y); J̇q̇ is the classical acceleration of the frame origin at q̈ = 0.
//! - **Planar inertia**: only each body's mass, CoM (x, z) and Iyy about the CoM enter the
//!   motion in the x–z plane. With ω = ω_y ŷ the angular momentum is I ω = ω_y (Ixy, Iyy,
//!   Iyz): Ixy and Iyz only make out-of-plane angular momentum, which the planar constraint
//!   holds and which does no work (T = ½ Iyy ω_y²). The full 3×3 tensor is still checked
//!   to be positive definite, and an inertial frame rotated about x or z is honoured (it
//!   mixes Iyy with the other entries before the planar part is taken).
//! - **Units**: SI throughout — m, rad, kg, s; D in kg / kg·m / kg·m², H, G and τ in N or
//!   N·m per coordinate, Jacobians in m/rad (1 for the angle rows), J̇q̇ in m/s² and rad/s².
//!
//! ## Use
//!
//! ```
//! use stance_model::{Model, TermFrames, Coords};
//! # let urdf = include_str!("../../../config/model/prosthesis.urdf");
//! let model = Model::<5>::from_urdf_str(urdf)?;          // set-up: may allocate, may fail
//! let frames = TermFrames::lookup(&model)?;               // names → handles, once
//! let q = Coords::<5>::from([0.0, 0.9, 0.2, 0.3, -0.1]);
//! let qd = Coords::<5>::from([1.2, 0.0, -0.5, 2.0, 0.4]);
//! let terms = model.terms(&q, &qd, &frames)?;             // per cycle: no allocation
//! assert!(terms.mass_matrix[(0, 0)] > 0.0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Several calls on one state share one [`Kinematics`] (`model.kinematics(&q, &qd)`).
//! Per-cycle calls return [`EvalError`] (non-finite input, overflow, a foreign frame handle)
//! instead of panicking or producing NaN.

mod dynamics;
mod error;
mod kinematics;
mod load;
mod model;
mod planar;
mod terms;

pub use error::{EvalError, FrameNotFound, ModelError};
pub use kinematics::{Kinematics, Pose};
pub use load::JointLimits;
pub use model::{BASE_COORDINATES, Coords, FrameId, Model, STANDARD_GRAVITY};
pub use terms::{FrameTerms, ModelTerms, TermFrames};
