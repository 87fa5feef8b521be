//! URDF → serial planar chain: the tree checks, fixed-joint merging and inertia checks done
//! once at load time. Everything here may allocate; nothing here runs per cycle.

use std::collections::HashMap;

use nalgebra::{Matrix3, Rotation3, Vector2, Vector3};
use urdf_rs::{JointType, Robot};

use crate::error::ModelError;
use crate::planar::{BodyInertia, Placement};

/// Position, speed and torque limits of one coordinate (rad, rad/s, N·m; m and m/s for the
/// base translations). Unlimited values are ±∞.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct JointLimits {
    /// Lowest position.
    pub lower: f64,
    /// Highest position.
    pub upper: f64,
    /// Largest |torque| the actuator may apply, N·m.
    pub effort: f64,
    /// Largest |speed|.
    pub velocity: f64,
}

impl JointLimits {
    /// No limit at all (the planar base coordinates).
    pub const UNLIMITED: Self = Self {
        lower: f64::NEG_INFINITY,
        upper: f64::INFINITY,
        effort: f64::INFINITY,
        velocity: f64::INFINITY,
    };
}

/// One actuated joint of the chain, in order from the root.
#[derive(Debug, Clone)]
pub(crate) struct ChainJoint {
    pub name: String,
    /// Placement of the joint frame in the parent body's frame.
    pub origin: Placement,
    /// +1 when the URDF axis is −y (planar angle = q), −1 when it is +y (planar angle = −q).
    pub sign: f64,
    pub limits: JointLimits,
    /// Merged inertia of the child body (its link and every link fixed to it), child frame.
    pub inertia: BodyInertia,
}

/// A named frame: a URDF link, rigidly attached to chain body `body` (0 = root link).
#[derive(Debug, Clone)]
pub(crate) struct ChainFrame {
    pub name: String,
    pub body: usize,
    pub placement: Placement,
}

/// The validated chain.
#[derive(Debug, Clone)]
pub(crate) struct Chain {
    pub robot_name: String,
    pub root_link: String,
    pub root_inertia: BodyInertia,
    pub joints: Vec<ChainJoint>,
    pub frames: Vec<ChainFrame>,
}

const PLANAR_TOL: f64 = 1e-9;

fn finite(what: impl FnOnce() -> String, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::NonFinite {
            what: what(),
            value,
        })
    }
}

fn finite3(what: &str, v: &[f64; 3]) -> Result<(), ModelError> {
    for (k, x) in v.iter().enumerate() {
        finite(|| format!("{what} component {k}"), *x)?;
    }
    Ok(())
}

fn rotation(rpy: &[f64; 3]) -> Rotation3<f64> {
    // URDF: fixed-axis roll about x, then pitch about y, then yaw about z: R = Rz Ry Rx.
    Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2])
}

/// A joint origin as a planar placement; errors if its rotation moves the y axis.
fn planar_origin(joint: &urdf_rs::Joint) -> Result<Placement, ModelError> {
    let what = format!("joint '{}' origin", joint.name);
    finite3(&format!("{what} xyz"), &joint.origin.xyz)?;
    finite3(&format!("{what} rpy"), &joint.origin.rpy)?;
    let r = rotation(&joint.origin.rpy);
    let y = r * Vector3::y();
    if (y - Vector3::y()).norm() > PLANAR_TOL {
        return Err(ModelError::NotPlanar {
            what,
            rpy: joint.origin.rpy.0,
        });
    }
    // A rotation by φ about −y maps x to (cos φ, 0, sin φ).
    let m = r.matrix();
    Ok(Placement {
        offset: Vector2::new(joint.origin.xyz[0], joint.origin.xyz[2]),
        angle: m[(2, 0)].atan2(m[(0, 0)]),
    })
}

/// The planar inertia of one link in its own frame, after the mass and tensor checks.
fn link_inertia(link: &urdf_rs::Link) -> Result<BodyInertia, ModelError> {
    let inertial = &link.inertial;
    let name = &link.name;
    let mass = finite(|| format!("link '{name}' mass"), inertial.mass.value)?;
    let i = &inertial.inertia;
    let entries = [i.ixx, i.ixy, i.ixz, i.iyy, i.iyz, i.izz];
    for (label, v) in ["ixx", "ixy", "ixz", "iyy", "iyz", "izz"]
        .iter()
        .zip(entries)
    {
        finite(|| format!("link '{name}' inertia {label}"), v)?;
    }
    finite3(
        &format!("link '{name}' inertial origin xyz"),
        &inertial.origin.xyz,
    )?;
    finite3(
        &format!("link '{name}' inertial origin rpy"),
        &inertial.origin.rpy,
    )?;
    if mass < 0.0 || (mass == 0.0 && entries.iter().any(|v| *v != 0.0)) {
        return Err(ModelError::NonPositiveMass {
            link: name.clone(),
            mass,
        });
    }
    if mass == 0.0 {
        return Ok(BodyInertia::ZERO);
    }
    let tensor = Matrix3::new(
        i.ixx, i.ixy, i.ixz, i.ixy, i.iyy, i.iyz, i.ixz, i.iyz, i.izz,
    );
    let eig = tensor.symmetric_eigenvalues();
    let (lo, hi) = (eig.min(), eig.max());
    if lo <= 1e-12 * hi.max(f64::MIN_POSITIVE) || lo <= 0.0 {
        return Err(ModelError::SingularInertia {
            link: name.clone(),
            detail: format!(
                "eigenvalues {:.3e}, {:.3e}, {:.3e} kg m^2",
                eig[0], eig[1], eig[2]
            ),
        });
    }
    // Only the moment about the link's y axis matters in the plane: with ω = ω_y ŷ the
    // angular momentum is I ω = ω_y (Ixy, Iyy, Iyz); its x and z parts are held by the
    // out-of-plane constraint (they do no work, T = ½ Iyy ω_y²), so Ixy, Iyz — and Ixx,
    // Ixz, Izz — never enter the planar equations of motion.
    let r = rotation(&inertial.origin.rpy);
    let in_link = r.matrix() * tensor * r.matrix().transpose();
    Ok(BodyInertia {
        mass,
        com: Vector2::new(inertial.origin.xyz[0], inertial.origin.xyz[2]),
        iyy: in_link[(1, 1)],
    })
}

fn joint_limits(joint: &urdf_rs::Joint) -> Result<JointLimits, ModelError> {
    let l = &joint.limit;
    if joint.joint_type == JointType::Continuous {
        return Ok(JointLimits {
            lower: f64::NEG_INFINITY,
            upper: f64::INFINITY,
            effort: if l.effort > 0.0 {
                l.effort
            } else {
                f64::INFINITY
            },
            velocity: if l.velocity > 0.0 {
                l.velocity
            } else {
                f64::INFINITY
            },
        });
    }
    let ok = l.lower.is_finite()
        && l.upper.is_finite()
        && l.lower < l.upper
        && l.effort > 0.0
        && l.velocity > 0.0;
    if !ok {
        return Err(ModelError::BadLimits {
            joint: joint.name.clone(),
            lower: l.lower,
            upper: l.upper,
            effort: l.effort,
            velocity: l.velocity,
        });
    }
    Ok(JointLimits {
        lower: l.lower,
        upper: l.upper,
        effort: l.effort,
        velocity: l.velocity,
    })
}

/// +1 for axis −y, −1 for axis +y; error otherwise.
fn axis_sign(joint: &urdf_rs::Joint) -> Result<f64, ModelError> {
    let a = Vector3::from(joint.axis.xyz.0);
    let n = a.norm();
    let err = || ModelError::AxisNotY {
        joint: joint.name.clone(),
        axis: joint.axis.xyz.0,
    };
    if !n.is_finite() || n == 0.0 {
        return Err(err());
    }
    let a = a / n;
    if (a - Vector3::y()).norm() < PLANAR_TOL {
        Ok(-1.0)
    } else if (a + Vector3::y()).norm() < PLANAR_TOL {
        Ok(1.0)
    } else {
        Err(err())
    }
}

fn joint_kind_name(t: &JointType) -> &'static str {
    match t {
        JointType::Revolute => "revolute",
        JointType::Continuous => "continuous",
        JointType::Prismatic => "prismatic",
        JointType::Fixed => "fixed",
        JointType::Floating => "floating",
        JointType::Planar => "planar",
        JointType::Spherical => "spherical",
    }
}

fn is_movable(t: &JointType) -> bool {
    matches!(t, JointType::Revolute | JointType::Continuous)
}

/// Parses and validates a URDF into a serial chain with `n - 3` actuated joints.
pub(crate) fn load_chain(text: &str, n: usize) -> Result<Chain, ModelError> {
    if n < 3 {
        return Err(ModelError::TooFewCoordinates { n });
    }
    let robot = urdf_rs::read_from_string(text).map_err(|e| ModelError::Parse(e.to_string()))?;
    build_chain(&robot, n)
}

fn build_chain(robot: &Robot, n: usize) -> Result<Chain, ModelError> {
    let mut link_index: HashMap<&str, usize> = HashMap::new();
    for (i, link) in robot.links.iter().enumerate() {
        if link_index.insert(link.name.as_str(), i).is_some() {
            return Err(ModelError::DuplicateName {
                name: link.name.clone(),
                kind: "link",
            });
        }
    }
    let mut joint_names: HashMap<&str, ()> = HashMap::new();
    // parent_joint[link] = index of the joint whose child it is.
    let mut parent_joint: Vec<Option<usize>> = vec![None; robot.links.len()];
    let mut child_joints: Vec<Vec<usize>> = vec![Vec::new(); robot.links.len()];
    let mut child_of_joint = Vec::with_capacity(robot.joints.len());
    for (j, joint) in robot.joints.iter().enumerate() {
        if joint_names.insert(joint.name.as_str(), ()).is_some() {
            return Err(ModelError::DuplicateName {
                name: joint.name.clone(),
                kind: "joint",
            });
        }
        let lookup = |name: &str| {
            link_index
                .get(name)
                .copied()
                .ok_or_else(|| ModelError::MissingLink {
                    joint: joint.name.clone(),
                    link: name.to_owned(),
                })
        };
        let parent = lookup(&joint.parent.link)?;
        let child = lookup(&joint.child.link)?;
        if !(is_movable(&joint.joint_type) || joint.joint_type == JointType::Fixed) {
            return Err(ModelError::UnsupportedJoint {
                joint: joint.name.clone(),
                kind: joint_kind_name(&joint.joint_type).to_owned(),
            });
        }
        if let Some(other) = parent_joint[child] {
            return Err(ModelError::MultipleParents {
                link: joint.child.link.clone(),
                first: robot.joints[other].name.clone(),
                second: joint.name.clone(),
            });
        }
        parent_joint[child] = Some(j);
        child_joints[parent].push(j);
        child_of_joint.push(child);
    }
    let roots: Vec<usize> = (0..robot.links.len())
        .filter(|l| parent_joint[*l].is_none())
        .collect();
    let [root] = roots[..] else {
        return Err(ModelError::RootCount {
            found: roots.iter().map(|l| robot.links[*l].name.clone()).collect(),
        });
    };

    // Breadth-first from the root: every link gets the tree body it is rigidly attached to
    // and its placement in that body's frame. Tree body 0 is the root link.
    struct TreeBody {
        link: usize,
        joint: Option<usize>,
        origin: Placement,
        movable_children: Vec<usize>,
        inertia: BodyInertia,
    }
    let mut bodies = vec![TreeBody {
        link: root,
        joint: None,
        origin: Placement::IDENTITY,
        movable_children: Vec::new(),
        inertia: BodyInertia::ZERO,
    }];
    let mut attach: Vec<Option<(usize, Placement)>> = vec![None; robot.links.len()];
    attach[root] = Some((0, Placement::IDENTITY));
    let mut queue = std::collections::VecDeque::from([root]);
    while let Some(link) = queue.pop_front() {
        let Some((body, place)) = attach[link] else {
            continue;
        };
        for &j in &child_joints[link] {
            let joint = &robot.joints[j];
            let origin = place.then(&planar_origin(joint)?);
            let child = child_of_joint[j];
            if is_movable(&joint.joint_type) {
                let new_body = bodies.len();
                bodies[body].movable_children.push(j);
                bodies.push(TreeBody {
                    link: child,
                    joint: Some(j),
                    origin,
                    movable_children: Vec::new(),
                    inertia: BodyInertia::ZERO,
                });
                attach[child] = Some((new_body, Placement::IDENTITY));
            } else {
                attach[child] = Some((body, origin));
            }
            queue.push_back(child);
        }
    }
    if let Some(l) = attach.iter().position(Option::is_none) {
        return Err(ModelError::Disconnected {
            link: robot.links[l].name.clone(),
            root: robot.links[root].name.clone(),
        });
    }

    for b in &bodies {
        if let [first, second, ..] = b.movable_children[..] {
            return Err(ModelError::BranchingChain {
                link: robot.links[b.link].name.clone(),
                first: robot.joints[first].name.clone(),
                second: robot.joints[second].name.clone(),
            });
        }
    }
    let expected = n - 3;
    if bodies.len() - 1 != expected {
        return Err(ModelError::WrongJointCount {
            n,
            expected,
            found: bodies.len() - 1,
            names: bodies
                .iter()
                .filter_map(|b| b.joint.map(|j| robot.joints[j].name.clone()))
                .collect(),
        });
    }

    // Inertias: every link's, placed in its body frame, merged into the body.
    for (l, link) in robot.links.iter().enumerate() {
        let inertia = link_inertia(link)?;
        if let Some((body, place)) = attach[l] {
            let merged = bodies[body].inertia.merged(&inertia.placed(&place));
            bodies[body].inertia = merged;
        }
    }
    for b in &bodies {
        if b.inertia.mass <= 0.0 {
            return Err(ModelError::NonPositiveMass {
                link: robot.links[b.link].name.clone(),
                mass: b.inertia.mass,
            });
        }
    }

    // Chain order: follow the single movable child from the root.
    let mut order = vec![0usize];
    let mut current = 0usize;
    while let Some(&j) = bodies[current].movable_children.first() {
        let next = bodies
            .iter()
            .position(|b| b.joint == Some(j))
            .unwrap_or(current);
        if next == current {
            break;
        }
        order.push(next);
        current = next;
    }
    let mut chain_index = vec![0usize; bodies.len()];
    for (k, b) in order.iter().enumerate() {
        chain_index[*b] = k;
    }

    let mut joints = Vec::with_capacity(expected);
    for &b in &order[1..] {
        let body = &bodies[b];
        let Some(j) = body.joint else { continue };
        let joint = &robot.joints[j];
        joints.push(ChainJoint {
            name: joint.name.clone(),
            origin: body.origin,
            sign: axis_sign(joint)?,
            limits: joint_limits(joint)?,
            inertia: body.inertia,
        });
    }
    let frames = robot
        .links
        .iter()
        .zip(&attach)
        .filter_map(|(link, a)| {
            a.map(|(body, placement)| ChainFrame {
                name: link.name.clone(),
                body: chain_index[body],
                placement,
            })
        })
        .collect();
    Ok(Chain {
        robot_name: robot.name.clone(),
        root_link: robot.links[root].name.clone(),
        root_inertia: bodies[0].inertia,
        joints,
        frames,
    })
}
