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

use nalgebra::{Vector2, Vector3};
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

/// Forces at all contact points and their effect on the coordinates.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactForces {
    /// Heel, toe.
    pub points: [PointForce; 2],
    /// Σ Jᵢᵀ fᵢ (N, N·m per coordinate).
    pub generalized: Coords<N>,
}

impl Default for ContactForces {
    fn default() -> Self {
        Self {
            points: [PointForce::default(); 2],
            generalized: Coords::<N>::zeros(),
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
    for ((slot, id), footprint) in out.points.iter_mut().zip(frames).zip(footprints) {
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
    }
    Ok(out)
}
