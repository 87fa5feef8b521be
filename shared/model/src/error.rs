//! Errors: [`ModelError`] when a URDF is loaded (set-up, may allocate), [`EvalError`] in
//! the per-cycle calls (`Copy + Eq`, no allocation).

use thiserror::Error;

/// Why a URDF could not be turned into a [`crate::Model`].
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// The text is not a URDF `urdf-rs` can read.
    #[error("the URDF could not be parsed: {0}")]
    Parse(String),
    /// The model needs the 3 planar base coordinates plus at least zero joints.
    #[error(
        "Model<{n}> is impossible: N counts the 3 planar base coordinates (x, z, pitch) plus the joints, so N must be at least 3"
    )]
    TooFewCoordinates {
        /// The N asked for.
        n: usize,
    },
    /// A joint names a parent or child link that the URDF does not define.
    #[error("joint '{joint}' refers to link '{link}', which the URDF does not define")]
    MissingLink {
        /// The joint.
        joint: String,
        /// The link it names.
        link: String,
    },
    /// Two links or two joints share a name.
    #[error(
        "the name '{name}' is used by more than one {kind}; link and joint names must be unique"
    )]
    DuplicateName {
        /// The repeated name.
        name: String,
        /// "link" or "joint".
        kind: &'static str,
    },
    /// A link is the child of more than one joint (a closed loop), or the tree has no root.
    #[error(
        "link '{link}' is the child of more than one joint ('{first}' and '{second}'); the URDF must be a tree"
    )]
    MultipleParents {
        /// The link.
        link: String,
        /// One parent joint.
        first: String,
        /// Another parent joint.
        second: String,
    },
    /// Not exactly one link without a parent joint.
    #[error(
        "the URDF must have exactly one root link (a link that is no joint's child); found {found:?}"
    )]
    RootCount {
        /// The parentless links found (empty for a loop with no root).
        found: Vec<String>,
    },
    /// A link cannot be reached from the root (it sits on a closed loop).
    #[error(
        "link '{link}' cannot be reached from the root link '{root}'; the URDF must be one connected tree"
    )]
    Disconnected {
        /// The unreachable link.
        link: String,
        /// The root link.
        root: String,
    },
    /// A joint type that the planar model does not support.
    #[error(
        "joint '{joint}' is of type {kind}; only revolute, continuous and fixed joints are supported (the planar base is added by the model)"
    )]
    UnsupportedJoint {
        /// The joint.
        joint: String,
        /// Its URDF type.
        kind: String,
    },
    /// A revolute or continuous joint whose axis is not ±y.
    #[error(
        "joint '{joint}' has axis {axis:?}; in the sagittal-plane model every revolute axis must be +y (0 1 0) or -y (0 -1 0)"
    )]
    AxisNotY {
        /// The joint.
        joint: String,
        /// The axis as written.
        axis: [f64; 3],
    },
    /// A joint origin or an inertial frame that tilts the x–z plane.
    #[error(
        "{what} has rpy {rpy:?}, which does not keep the y axis fixed; only rotations about y keep the model planar"
    )]
    NotPlanar {
        /// "joint 'name' origin" or "link 'name' inertial origin".
        what: String,
        /// The rotation as written.
        rpy: [f64; 3],
    },
    /// Two revolute joints hang off the same body: the chain branches.
    #[error(
        "joints '{first}' and '{second}' both move off the body of link '{link}'; the actuated joints must form one serial chain"
    )]
    BranchingChain {
        /// The link of the body where the chain branches.
        link: String,
        /// One child joint.
        first: String,
        /// The other child joint.
        second: String,
    },
    /// The URDF has a different number of revolute joints than `N - 3`.
    #[error(
        "Model<{n}> needs {expected} revolute/continuous joints (N - 3), the URDF has {found}: {names:?}"
    )]
    WrongJointCount {
        /// The N asked for.
        n: usize,
        /// N - 3.
        expected: usize,
        /// How many the URDF has.
        found: usize,
        /// Their names.
        names: Vec<String>,
    },
    /// A negative mass, or zero mass with a non-zero inertia, or a moving body without mass.
    #[error(
        "link '{link}' has mass {mass} kg; a link's mass must be positive (a mass of 0 is allowed only for a massless frame with zero inertia that is fixed to a body with mass)"
    )]
    NonPositiveMass {
        /// The link.
        link: String,
        /// Its mass in kg.
        mass: f64,
    },
    /// An inertia tensor that is not positive definite.
    #[error(
        "link '{link}' has an inertia tensor that is singular or not positive definite ({detail}); the 3x3 tensor about the centre of mass must be positive definite"
    )]
    SingularInertia {
        /// The link.
        link: String,
        /// What failed.
        detail: String,
    },
    /// A NaN or infinite number in the URDF.
    #[error("{what} is not a finite number ({value})")]
    NonFinite {
        /// Where the number is.
        what: String,
        /// The number.
        value: f64,
    },
    /// Joint limits that make no sense.
    #[error(
        "joint '{joint}' has limits lower={lower} upper={upper} effort={effort} velocity={velocity}; a revolute joint needs lower < upper, effort > 0 and velocity > 0"
    )]
    BadLimits {
        /// The joint.
        joint: String,
        /// Lower position limit, rad.
        lower: f64,
        /// Upper position limit, rad.
        upper: f64,
        /// Torque limit, N·m.
        effort: f64,
        /// Speed limit, rad/s.
        velocity: f64,
    },
    /// Gravity that is not finite.
    #[error("gravity {0:?} is not finite")]
    BadGravity([f64; 2]),
}

/// A frame name that the model does not know.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("no frame named '{name}'; the frames are the URDF links: {available:?}")]
pub struct FrameNotFound {
    /// The name asked for.
    pub name: String,
    /// The names that exist.
    pub available: Vec<String>,
}

/// Why a per-cycle evaluation returned no result.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Error)]
pub enum EvalError {
    /// q, q̇ or q̈ contains NaN or ±∞.
    #[error("the joint state contains a non-finite value")]
    NonFiniteInput,
    /// Finite input produced a non-finite result (overflow from absurd magnitudes).
    #[error("the result overflowed to a non-finite value")]
    NonFiniteResult,
    /// A frame handle that does not belong to this model.
    #[error("the frame handle does not belong to this model")]
    BadFrame,
}
