//! Forward kinematics at one state (q, q̇): body placements, joint motion vectors, body
//! velocities and velocity-product accelerations, and from them frame poses, Jacobians and
//! J̇q̇. Everything lives on the stack; nothing here allocates.
//!
//! All spatial quantities are expressed in world axes about one reference point that is
//! fixed in the world and coincides, at this instant, with the base origin (x, z). Any
//! world-fixed point gives the same generalized quantities; this one keeps the numbers
//! independent of how far the leg has walked.

use nalgebra::{Matrix3, SMatrix, Vector2, Vector3};

use crate::error::EvalError;
use crate::model::{Coords, FrameId, Model};
use crate::planar::{SinCosPair, cross_motion, perp, rotate};

/// Pose of a frame in the world: position (m) and planar angle (rad, about −y: positive
/// turns x towards z, i.e. counter-clockwise seen from the right of the walker).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Pose {
    /// Forward position, m.
    pub x: f64,
    /// Upward position, m.
    pub z: f64,
    /// Angle, rad.
    pub angle: f64,
}

/// Kinematic quantities of one state, computed once and shared by the dynamics calls.
#[derive(Debug, Clone, Copy)]
pub struct Kinematics<'m, const N: usize> {
    pub(crate) model: &'m Model<N>,
    pub(crate) qd: Coords<N>,
    /// World position of the reference point (the base origin), m.
    pub(crate) base: Vector2<f64>,
    /// (cos, sin) of each body's world angle.
    pub(crate) cs: [(f64, f64); N],
    pub(crate) angle: [f64; N],
    /// Body frame origin relative to the reference point, m.
    pub(crate) pos: [Vector2<f64>; N],
    /// Joint motion vector of each coordinate.
    pub(crate) s: [Vector3<f64>; N],
    /// Body spatial velocity.
    pub(crate) v: [Vector3<f64>; N],
    /// Body spatial acceleration at q̈ = 0 without gravity (velocity-product terms).
    pub(crate) a_bias: [Vector3<f64>; N],
    /// Body spatial inertia about the reference point.
    pub(crate) inertia: [Matrix3<f64>; N],
}

fn all_finite<const N: usize>(v: &Coords<N>) -> bool {
    v.iter().all(|x| x.is_finite())
}

pub(crate) fn check_finite<T: IntoIterator<Item = f64>>(values: T) -> Result<(), EvalError> {
    if values.into_iter().all(f64::is_finite) {
        Ok(())
    } else {
        Err(EvalError::NonFiniteResult)
    }
}

impl<const N: usize> Model<N> {
    /// Kinematics at (q, q̇). Fails only for non-finite input.
    pub fn kinematics(
        &self,
        q: &Coords<N>,
        qd: &Coords<N>,
    ) -> Result<Kinematics<'_, N>, EvalError> {
        if !(all_finite(q) && all_finite(qd)) {
            return Err(EvalError::NonFiniteInput);
        }
        let mut k = Kinematics {
            model: self,
            qd: *qd,
            base: Vector2::new(q[0], q[1]),
            cs: [(1.0, 0.0); N],
            angle: [0.0; N],
            pos: [Vector2::zeros(); N],
            s: [Vector3::zeros(); N],
            v: [Vector3::zeros(); N],
            a_bias: [Vector3::zeros(); N],
            inertia: [Matrix3::zeros(); N],
        };
        // The x and z sliders move along the world axes; their massless bodies sit at the
        // reference point with zero angle.
        let mut parent_v = Vector3::zeros();
        let mut parent_a = Vector3::zeros();
        for i in 0..N {
            match i {
                0 => k.s[0] = Vector3::new(0.0, 1.0, 0.0),
                1 => k.s[1] = Vector3::new(0.0, 0.0, 1.0),
                _ => {
                    let o = &self.origins[i];
                    let (pos, angle) = if i == 2 {
                        (Vector2::zeros(), 0.0)
                    } else {
                        (
                            k.pos[i - 1] + rotate(k.cs[i - 1], &o.offset),
                            k.angle[i - 1],
                        )
                    };
                    let angle = angle + o.angle + self.signs[i] * q[i];
                    k.pos[i] = pos;
                    k.angle[i] = angle;
                    k.cs[i] = angle.sin_cos_pair();
                    // Unit rotation about the joint point p: velocity of the body point at the
                    // reference is ê × (0 − p) = (p_z, −p_x).
                    k.s[i] = self.signs[i] * Vector3::new(1.0, pos.y, -pos.x);
                }
            }
            let vj = k.s[i] * qd[i];
            let v = parent_v + vj;
            let a = parent_a + cross_motion(&v, &vj);
            k.v[i] = v;
            k.a_bias[i] = a;
            let b = &self.inertias[i];
            let com = k.pos[i] + rotate(k.cs[i], &b.com);
            k.inertia[i] = b.spatial(&com);
            parent_v = v;
            parent_a = a;
        }
        Ok(k)
    }
}

impl<const N: usize> Kinematics<'_, N> {
    fn frame_point(&self, id: FrameId) -> Result<(usize, Vector2<f64>, f64), EvalError> {
        let f = self.model.frame_data(id).ok_or(EvalError::BadFrame)?;
        let b = f.body.min(N - 1);
        let p = self.pos[b] + rotate(self.cs[b], &f.placement.offset);
        Ok((b, p, self.angle[b] + f.placement.angle))
    }

    /// World pose of a frame.
    pub fn frame_pose(&self, id: FrameId) -> Result<Pose, EvalError> {
        let (_, p, angle) = self.frame_point(id)?;
        Ok(Pose {
            x: self.base.x + p.x,
            z: self.base.y + p.y,
            angle,
        })
    }

    /// World position (m) of a point given in a frame's coordinates (x, z, m).
    pub fn point_position(
        &self,
        id: FrameId,
        local: &Vector2<f64>,
    ) -> Result<Vector2<f64>, EvalError> {
        if !(local.x.is_finite() && local.y.is_finite()) {
            return Err(EvalError::NonFiniteInput);
        }
        let (_, p, angle) = self.frame_point(id)?;
        Ok(self.base + p + rotate(angle.sin_cos_pair(), local))
    }

    /// Frame Jacobian, rows (ẋ, ż, angle rate) of the frame origin in world axes, 3×N.
    pub fn frame_jacobian(&self, id: FrameId) -> Result<SMatrix<f64, 3, N>, EvalError> {
        let (b, p, _) = self.frame_point(id)?;
        let mut j = SMatrix::<f64, 3, N>::zeros();
        for (i, s) in self.s.iter().enumerate().take(b + 1) {
            let lin = Vector2::new(s[1], s[2]) + perp(s[0], &p);
            j[(0, i)] = lin.x;
            j[(1, i)] = lin.y;
            j[(2, i)] = s[0];
        }
        Ok(j)
    }

    /// Point Jacobian of a frame origin, rows (ẋ, ż), 2×N.
    pub fn point_jacobian(&self, id: FrameId) -> Result<SMatrix<f64, 2, N>, EvalError> {
        Ok(self.frame_jacobian(id)?.fixed_rows::<2>(0).into_owned())
    }

    /// J̇q̇ of a frame: the classical acceleration (ẍ, z̈, angular acceleration) of the frame
    /// origin at q̈ = 0, without gravity.
    pub fn frame_jdot_qdot(&self, id: FrameId) -> Result<Vector3<f64>, EvalError> {
        let (b, p, _) = self.frame_point(id)?;
        let v = &self.v[b];
        let a = &self.a_bias[b];
        let vp = Vector2::new(v[1], v[2]) + perp(v[0], &p);
        let ap = Vector2::new(a[1], a[2]) + perp(a[0], &p) + perp(v[0], &vp);
        let out = Vector3::new(ap.x, ap.y, a[0]);
        check_finite(out.iter().copied())?;
        Ok(out)
    }

    /// World position of the whole-model centre of mass, m.
    pub fn center_of_mass(&self) -> Vector2<f64> {
        let mut first = Vector2::zeros();
        for (b, (cs, pos)) in self
            .model
            .inertias
            .iter()
            .zip(self.cs.iter().zip(&self.pos))
        {
            first += b.mass * (pos + rotate(*cs, &b.com));
        }
        self.base + first / self.model.total_mass
    }
}
