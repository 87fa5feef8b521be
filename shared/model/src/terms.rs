//! One-call evaluation of everything the controller and the estimator need per cycle
//! ([`ModelTerms`]), and q-based convenience wrappers around [`Kinematics`].

use nalgebra::{SMatrix, Vector2, Vector3};
use serde::{Serialize, Serializer, ser::SerializeSeq};

use crate::error::{EvalError, FrameNotFound};
use crate::kinematics::{Kinematics, Pose};
use crate::model::{Coords, FrameId, Model};

/// Serializes a matrix as a list of rows (a vector as a flat list) for readable JSON.
fn rows<const R: usize, const C: usize, S: Serializer>(
    m: &SMatrix<f64, R, C>,
    s: S,
) -> Result<S::Ok, S::Error> {
    if C == 1 {
        return s.collect_seq(m.iter());
    }
    let mut seq = s.serialize_seq(Some(R))?;
    for r in m.row_iter() {
        let row: [f64; C] = core::array::from_fn(|c| r[c]);
        seq.serialize_element(&row[..])?;
    }
    seq.end()
}

/// The handles of the frames [`ModelTerms`] reports, looked up once.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TermFrames {
    /// Heel contact point.
    pub heel: FrameId,
    /// Toe contact point.
    pub toe: FrameId,
    /// Socket (human–prosthesis interface).
    pub socket: FrameId,
}

impl TermFrames {
    /// Looks up the frames named `heel`, `toe` and `socket`.
    pub fn lookup<const N: usize>(model: &Model<N>) -> Result<Self, FrameNotFound> {
        Ok(Self {
            heel: model.frame("heel")?,
            toe: model.frame("toe")?,
            socket: model.frame("socket")?,
        })
    }
}

/// Pose, Jacobian and J̇q̇ of one frame (rows x, z, angle).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameTerms<const N: usize> {
    /// World pose (m, m, rad).
    pub pose: Pose,
    /// 3×N frame Jacobian: (ẋ, ż, angle rate) = J q̇.
    #[serde(rename = "J", serialize_with = "rows")]
    pub jacobian: SMatrix<f64, 3, N>,
    /// Classical acceleration of the frame at q̈ = 0 (m/s², m/s², rad/s²).
    #[serde(rename = "Jdot_qdot", serialize_with = "rows")]
    pub jdot_qdot: Vector3<f64>,
}

/// The model terms at one state: D q̈ + H = τ and the contact/socket kinematics.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ModelTerms<const N: usize> {
    /// Configuration the terms were evaluated at.
    #[serde(serialize_with = "rows")]
    pub q: Coords<N>,
    /// Velocity the terms were evaluated at.
    #[serde(serialize_with = "rows")]
    pub qd: Coords<N>,
    /// Mass matrix D(q), symmetric.
    #[serde(rename = "D", serialize_with = "rows")]
    pub mass_matrix: SMatrix<f64, N, N>,
    /// H(q, q̇) = C(q, q̇) q̇ + G(q).
    #[serde(rename = "H", serialize_with = "rows")]
    pub nonlinear_effects: Coords<N>,
    /// G(q).
    #[serde(rename = "G", serialize_with = "rows")]
    pub gravity: Coords<N>,
    /// Heel frame.
    pub heel: FrameTerms<N>,
    /// Toe frame.
    pub toe: FrameTerms<N>,
    /// Socket frame.
    pub socket: FrameTerms<N>,
    /// Whole-model centre of mass in the world (m).
    #[serde(serialize_with = "rows")]
    pub center_of_mass: Vector2<f64>,
}

impl<const N: usize> Kinematics<'_, N> {
    /// Pose, Jacobian and J̇q̇ of one frame.
    pub fn frame_terms(&self, id: FrameId) -> Result<FrameTerms<N>, EvalError> {
        Ok(FrameTerms {
            pose: self.frame_pose(id)?,
            jacobian: self.frame_jacobian(id)?,
            jdot_qdot: self.frame_jdot_qdot(id)?,
        })
    }
}

impl<const N: usize> Model<N> {
    /// All model terms at (q, q̇), sharing one kinematics pass.
    pub fn terms(
        &self,
        q: &Coords<N>,
        qd: &Coords<N>,
        frames: &TermFrames,
    ) -> Result<ModelTerms<N>, EvalError> {
        let k = self.kinematics(q, qd)?;
        Ok(ModelTerms {
            q: *q,
            qd: *qd,
            mass_matrix: k.mass_matrix(),
            nonlinear_effects: k.nonlinear_effects()?,
            gravity: k.generalized_gravity(),
            heel: k.frame_terms(frames.heel)?,
            toe: k.frame_terms(frames.toe)?,
            socket: k.frame_terms(frames.socket)?,
            center_of_mass: k.center_of_mass(),
        })
    }

    fn at_rest(&self, q: &Coords<N>) -> Result<Kinematics<'_, N>, EvalError> {
        self.kinematics(q, &Coords::<N>::zeros())
    }

    /// D(q). See [`Kinematics::mass_matrix`].
    pub fn mass_matrix(&self, q: &Coords<N>) -> Result<SMatrix<f64, N, N>, EvalError> {
        Ok(self.at_rest(q)?.mass_matrix())
    }

    /// H(q, q̇). See [`Kinematics::nonlinear_effects`].
    pub fn nonlinear_effects(&self, q: &Coords<N>, qd: &Coords<N>) -> Result<Coords<N>, EvalError> {
        self.kinematics(q, qd)?.nonlinear_effects()
    }

    /// G(q). See [`Kinematics::generalized_gravity`].
    pub fn generalized_gravity(&self, q: &Coords<N>) -> Result<Coords<N>, EvalError> {
        Ok(self.at_rest(q)?.generalized_gravity())
    }

    /// τ = D q̈ + H. See [`Kinematics::inverse_dynamics`].
    pub fn inverse_dynamics(
        &self,
        q: &Coords<N>,
        qd: &Coords<N>,
        qdd: &Coords<N>,
    ) -> Result<Coords<N>, EvalError> {
        self.kinematics(q, qd)?.inverse_dynamics(qdd)
    }

    /// World pose of a frame at q.
    pub fn frame_pose(&self, q: &Coords<N>, id: FrameId) -> Result<Pose, EvalError> {
        self.at_rest(q)?.frame_pose(id)
    }

    /// World position of a point given in a frame's coordinates.
    pub fn point_position(
        &self,
        q: &Coords<N>,
        id: FrameId,
        local: &Vector2<f64>,
    ) -> Result<Vector2<f64>, EvalError> {
        self.at_rest(q)?.point_position(id, local)
    }

    /// 3×N frame Jacobian at q.
    pub fn frame_jacobian(
        &self,
        q: &Coords<N>,
        id: FrameId,
    ) -> Result<SMatrix<f64, 3, N>, EvalError> {
        self.at_rest(q)?.frame_jacobian(id)
    }

    /// 2×N point Jacobian of a frame origin at q.
    pub fn point_jacobian(
        &self,
        q: &Coords<N>,
        id: FrameId,
    ) -> Result<SMatrix<f64, 2, N>, EvalError> {
        self.at_rest(q)?.point_jacobian(id)
    }

    /// J̇q̇ of a frame at (q, q̇).
    pub fn frame_jdot_qdot(
        &self,
        q: &Coords<N>,
        qd: &Coords<N>,
        id: FrameId,
    ) -> Result<Vector3<f64>, EvalError> {
        self.kinematics(q, qd)?.frame_jdot_qdot(id)
    }
}
