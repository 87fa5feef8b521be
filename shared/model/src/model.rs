//! [`Model`]: the loaded chain in fixed-size arrays, its names and its frame handles.

use std::sync::atomic::{AtomicU64, Ordering};

use nalgebra::{SVector, Vector2};

use crate::error::{FrameNotFound, ModelError};
use crate::load::{ChainFrame, JointLimits, load_chain};
use crate::planar::{BodyInertia, Placement};

/// Standard gravity along −z, m/s² (world x and z components).
pub const STANDARD_GRAVITY: Vector2<f64> = Vector2::new(0.0, -9.81);

/// Names of the three planar base coordinates the model prepends to the URDF root link.
pub const BASE_COORDINATES: [&str; 3] = ["base_x", "base_z", "base_pitch"];

/// A generalized coordinate vector (q, q̇ or q̈; m, rad and their rates).
pub type Coords<const N: usize> = SVector<f64, N>;

/// A handle to a named frame, looked up once with [`Model::frame`] and used per cycle.
/// It carries the identity of the model it came from (clones of a model share it), so a
/// handle from another model is refused with [`crate::EvalError::BadFrame`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct FrameId {
    pub(crate) index: usize,
    pub(crate) model: u64,
}

/// Source of model identities for [`FrameId`].
static NEXT_MODEL_TAG: AtomicU64 = AtomicU64::new(1);

/// The planar rigid-body model of a serial chain on a planar floating base, with
/// `N = 3 + joints` coordinates `q = [x, z, pitch, joint_1, …]`.
#[derive(Debug, Clone)]
pub struct Model<const N: usize> {
    pub(crate) robot_name: String,
    pub(crate) root_link: String,
    pub(crate) coordinate_names: Vec<String>,
    /// Joint frame in the parent body frame (identity for the base coordinates).
    pub(crate) origins: [Placement; N],
    /// Planar-angle sign of each revolute coordinate (index ≥ 2).
    pub(crate) signs: [f64; N],
    /// Inertia of the body each coordinate moves, in that body's frame (zero for x and z).
    pub(crate) inertias: [BodyInertia; N],
    pub(crate) limits: [JointLimits; N],
    pub(crate) frames: Vec<ChainFrame>,
    pub(crate) gravity: Vector2<f64>,
    pub(crate) total_mass: f64,
    pub(crate) tag: u64,
}

impl<const N: usize> Model<N> {
    /// Loads a URDF (its text; the caller reads the file) with standard gravity.
    pub fn from_urdf_str(urdf: &str) -> Result<Self, ModelError> {
        Self::from_urdf_str_with_gravity(urdf, STANDARD_GRAVITY)
    }

    /// Loads a URDF with the given gravity (world x and z components, m/s²).
    pub fn from_urdf_str_with_gravity(
        urdf: &str,
        gravity: Vector2<f64>,
    ) -> Result<Self, ModelError> {
        if !(gravity.x.is_finite() && gravity.y.is_finite()) {
            return Err(ModelError::BadGravity([gravity.x, gravity.y]));
        }
        let chain = load_chain(urdf, N)?;
        let mut origins = [Placement::IDENTITY; N];
        let mut signs = [0.0; N];
        let mut inertias = [BodyInertia::ZERO; N];
        let mut limits = [JointLimits::UNLIMITED; N];
        let mut coordinate_names: Vec<String> =
            BASE_COORDINATES.iter().map(|s| (*s).to_owned()).collect();
        // Base pitch turns the root link about −y: planar angle = +q.
        signs[2] = 1.0;
        inertias[2] = chain.root_inertia;
        for (k, joint) in chain.joints.iter().enumerate() {
            let i = k + 3;
            origins[i] = joint.origin;
            signs[i] = joint.sign;
            inertias[i] = joint.inertia;
            limits[i] = joint.limits;
            coordinate_names.push(joint.name.clone());
        }
        let mut frames = chain.frames;
        for f in &mut frames {
            // Chain body k is moved by coordinate k + 2.
            f.body += 2;
        }
        let total_mass = inertias.iter().map(|b| b.mass).sum();
        Ok(Self {
            robot_name: chain.robot_name,
            root_link: chain.root_link,
            coordinate_names,
            origins,
            signs,
            inertias,
            limits,
            frames,
            gravity,
            total_mass,
            tag: NEXT_MODEL_TAG.fetch_add(1, Ordering::Relaxed),
        })
    }

    /// Number of generalized coordinates, N.
    pub const fn n_dof(&self) -> usize {
        N
    }

    /// The coordinate names: `base_x`, `base_z`, `base_pitch`, then the URDF joint names from
    /// the root outwards.
    pub fn joint_names(&self) -> &[String] {
        &self.coordinate_names
    }

    /// Limits per coordinate from the URDF `<limit>` tags (the base coordinates are unlimited).
    pub fn joint_limits(&self) -> &[JointLimits; N] {
        &self.limits
    }

    /// The URDF `<robot name>`.
    pub fn robot_name(&self) -> &str {
        &self.robot_name
    }

    /// The URDF root link, which the planar base moves.
    pub fn root_link(&self) -> &str {
        &self.root_link
    }

    /// Names of all frames (one per URDF link), in URDF order.
    pub fn frame_names(&self) -> impl Iterator<Item = &str> {
        self.frames.iter().map(|f| f.name.as_str())
    }

    /// Looks up a frame once; per-cycle calls take the returned handle.
    pub fn frame(&self, name: &str) -> Result<FrameId, FrameNotFound> {
        self.frames
            .iter()
            .position(|f| f.name == name)
            .map(|index| FrameId {
                index,
                model: self.tag,
            })
            .ok_or_else(|| FrameNotFound {
                name: name.to_owned(),
                available: self.frame_names().map(str::to_owned).collect(),
            })
    }

    /// The name of a frame handle (`None` for a handle from another model).
    pub fn frame_name(&self, id: FrameId) -> Option<&str> {
        self.frame_data(id).map(|f| f.name.as_str())
    }

    pub(crate) fn frame_data(&self, id: FrameId) -> Option<&ChainFrame> {
        if id.model == self.tag {
            self.frames.get(id.index)
        } else {
            None
        }
    }

    /// Sum of all link masses, kg.
    pub fn total_mass(&self) -> f64 {
        self.total_mass
    }

    /// Gravity (world x and z components), m/s².
    pub fn gravity(&self) -> Vector2<f64> {
        self.gravity
    }

    /// Changes gravity (set-up; e.g. a treadmill incline expressed as a tilted gravity).
    pub fn set_gravity(&mut self, gravity: Vector2<f64>) -> Result<(), ModelError> {
        if !(gravity.x.is_finite() && gravity.y.is_finite()) {
            return Err(ModelError::BadGravity([gravity.x, gravity.y]));
        }
        self.gravity = gravity;
        Ok(())
    }
}
