//! Foot–ground contact at named points of the leg (heel and toe): penetration and its rate
//! from the kinematics, forces from the terrain, and their generalized force Jᵀ f.
//!
//! The ground may keep part of a footprint (`TerrainParams::recovery` r < 1, sand): each
//! point remembers (`terrain::Footprint`) its deepest sinkage δ_max since it touched down; below it the ground
//! pushes k δ_maxⁿ ((δ − h)/(δ_max − h))ⁿ (1 + 1.5 α δ̇) from the footprint's bottom
//! h = (1 − r) δ_max — the virgin force at δ_max, zero at h — and nothing above h. The point
//! forgets its footprint when it is back above the surface (the next step lands on fresh
//! ground). On a fully elastic sand (r = 1) a toe leaving it at push-off, 4 mm deep, was
//! struck again 1–2 ms later by the surface springing back under it (10–27 N, counted as a
//! heel strike).
//!
//! Friction is implicit in the sub-step ([`implicit_friction`]): its viscous slope
//! μ F_n / v_ε (1.8·10⁴ N·s/m under 600 N on the rigid floor) on the toe's horizontal effective
//! mass once the heel is up (well under 1.6 kg: the foot turns about the ankle) gives
//! c h / m > 2 at h = 100 µs, where an explicit friction alternates between ±μ F_n from one
//! sub-step to the next: the cycle's mean force stays right, but its value at t_k — the
//! truth's — was off by up to 470 N (`tests/it/walking.rs`).

use nalgebra::{Matrix2, RowSVector, Vector2, Vector3};
use stance_model::{Coords, FrameId, Kinematics};

use crate::terrain::{Footprint, Terrain};
use crate::{N, StepError};

/// Force at one contact point (world frame, N).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PointForce {
    /// Position of the point (m).
    pub position: Vector2<f64>,
    /// Tangential force along x (N).
    pub fx: f64,
    /// Normal force along z (N, ≥ 0).
    pub fz: f64,
    /// Penetration (m, > 0 inside the ground).
    pub depth: f64,
}

/// What the implicit friction of one contact point needs: its horizontal velocity's row and
/// the friction's slope and bound at this state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionRow {
    /// ∂ẋ/∂q̇ of the point (the x row of its Jacobian).
    pub jacobian: RowSVector<f64, N>,
    /// J̇ₓ q̇ (m/s²).
    pub bias: f64,
    /// −∂fₓ/∂ẋ (N·s/m); 0 for a point off the ground.
    pub slope: f64,
    /// μ F_n (N).
    pub limit: f64,
}

impl Default for FrictionRow {
    fn default() -> Self {
        Self {
            jacobian: RowSVector::<f64, N>::zeros(),
            bias: 0.0,
            slope: 0.0,
            limit: 0.0,
        }
    }
}

/// Forces at all contact points and their effect on the coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForces {
    /// Heel, toe.
    pub points: [PointForce; 2],
    /// Σ Jᵢᵀ fᵢ (N, N·m per coordinate).
    pub generalized: Coords<N>,
    /// Heel, toe: for [`implicit_friction`].
    pub friction: [FrictionRow; 2],
}

impl Default for ContactForces {
    fn default() -> Self {
        Self {
            points: [PointForce::default(); 2],
            generalized: Coords::<N>::zeros(),
            friction: [FrictionRow::default(); 2],
        }
    }
}

impl ContactForces {
    /// Total normal force (N).
    pub fn normal_total(&self) -> f64 {
        self.points.iter().map(|p| p.fz).sum()
    }

    /// Ground reaction on the foot: Fx (N), Fz (N), moment about `about` (N·m, planar,
    /// positive counter-clockwise — the model's angle convention, about −y).
    pub fn ground_reaction(&self, about: &Vector2<f64>) -> Vector3<f64> {
        let mut out = Vector3::zeros();
        for p in &self.points {
            let r = p.position - about;
            out.x += p.fx;
            out.y += p.fz;
            out.z += r.x * p.fz - r.y * p.fx;
        }
        out
    }
}

/// Evaluates the contact forces of the points `frames` (heel, toe) at one state, and moves
/// their footprints on (call once per integration step).
pub fn contact_forces(
    kin: &Kinematics<'_, N>,
    qd: &Coords<N>,
    frames: &[FrameId; 2],
    terrain: &Terrain,
    footprints: &mut [Footprint; 2],
) -> Result<ContactForces, StepError> {
    let mut out = ContactForces::default();
    for (((slot, row), id), footprint) in out
        .points
        .iter_mut()
        .zip(out.friction.iter_mut())
        .zip(frames)
        .zip(footprints)
    {
        let pose = kin.frame_pose(*id).map_err(|_| StepError::Model)?;
        let position = Vector2::new(pose.x, pose.z);
        let depth = -pose.z;
        *slot = PointForce {
            position,
            depth,
            ..PointForce::default()
        };
        if depth <= 0.0 {
            footprint.normal_force(terrain, depth, 0.0);
            continue;
        }
        let j = kin.point_jacobian(*id).map_err(|_| StepError::Model)?;
        let v = j * qd;
        let fz = footprint.normal_force(terrain, depth, -v.y);
        let fx = terrain.friction_force(fz, v.x);
        slot.fx = fx;
        slot.fz = fz;
        out.generalized += j.transpose() * Vector2::new(fx, fz);
        *row = FrictionRow {
            jacobian: j.row(0).into_owned(),
            bias: kin.frame_jdot_qdot(*id).map_err(|_| StepError::Model)?.x,
            slope: terrain.friction_slope(fz, v.x),
            limit: terrain.friction_limit(fz),
        };
    }
    Ok(out)
}

/// Makes one sub-step's friction implicit in the points' velocities (linearly implicit
/// Euler): with `qdd` the accelerations under the explicit friction fₑ, the friction becomes
/// f = fₑ + Δf with (I + h C W) Δf = −h C a, where a = Jₓ q̈ + J̇ₓ q̇ are the points'
/// horizontal accelerations, W = Jₓ D⁻¹ Jₓᵀ their coupled inverse mass and C the slopes: the
/// friction at the velocity the sub-step ends with, to first order. A sticking point then
/// gets the force that holds it instead of alternating between ±μ F_n. f is kept within
/// ±μ F_n. Updates `contact` (its points' fₓ and the generalized force) and `qdd` (`solve`
/// is x ↦ D⁻¹ x) and returns the generalized force added.
pub fn implicit_friction(
    contact: &mut ContactForces,
    solve: impl Fn(&Coords<N>) -> Coords<N>,
    qdd: &mut Coords<N>,
    h: f64,
) -> Coords<N> {
    let rows = contact.friction;
    let active = rows.map(|r| r.slope > 0.0);
    let mut added = Coords::<N>::zeros();
    if !active.iter().any(|a| *a) {
        return added;
    }
    let d_inv_jt = rows.map(|r| solve(&r.jacobian.transpose()));
    let mut m = Matrix2::<f64>::identity();
    let mut rhs = Vector2::<f64>::zeros();
    for i in 0..2 {
        if !active[i] {
            continue;
        }
        let hc = h * rows[i].slope;
        rhs[i] = -hc * ((rows[i].jacobian * *qdd)[0] + rows[i].bias);
        for j in 0..2 {
            if active[j] {
                m[(i, j)] += hc * (rows[i].jacobian * d_inv_jt[j])[0];
            }
        }
    }
    // C W is similar to C^½ W C^½ (W ⪰ 0, C ≥ 0): its eigenvalues are ≥ 0, so I + h C W is
    // invertible; a non-finite input is the only way to fail, and keeps the explicit force.
    let Some(df) = m.try_inverse().map(|inv| inv * rhs) else {
        return added;
    };
    for i in 0..2 {
        if !active[i] || !df[i].is_finite() {
            continue;
        }
        let point = &mut contact.points[i];
        let f = (point.fx + df[i]).clamp(-rows[i].limit, rows[i].limit);
        let delta = f - point.fx;
        point.fx = f;
        added += rows[i].jacobian.transpose() * delta;
        *qdd += d_inv_jt[i] * delta;
    }
    contact.generalized += added;
    added
}
