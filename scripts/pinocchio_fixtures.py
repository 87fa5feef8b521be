#!/usr/bin/env python3
"""Pinocchio reference values for stance-model (shared/model).

Builds the SAME planar model as stance-model in Pinocchio — the URDF on a root joint that is
the planar base: a composite of PX, PZ and a revolute about -y, so q = [x, z, pitch,
joint_1, ...] with pitch positive about -y exactly as in the Rust model — draws random
states (seeded) inside the joint ranges and writes, per state: q, qd, D (pin.crba fills the
upper triangle only: symmetrised here), H = rnea(q, v, 0), G = computeGeneralizedGravity,
and for the frames heel, toe and socket the frame Jacobian in LOCAL_WORLD_ALIGNED and
J̇q̇ = getFrameClassicalAcceleration(..., LOCAL_WORLD_ALIGNED) after
forwardKinematics(q, v, 0). The planar rows are linear x, linear z and MINUS angular y
(the model's angles are about -y). Frame poses (x, z, angle) are recorded as well.

Usage (regenerates the committed fixtures; run from the repository root):

    pip install pin numpy
    python3 scripts/pinocchio_fixtures.py \
        --urdf config/model/prosthesis.urdf \
        --out shared/model/tests/fixtures/pinocchio_prosthesis.json
    python3 scripts/pinocchio_fixtures.py \
        --urdf shared/model/tests/fixtures/generic_chain.urdf \
        --frames tip,side,mid --out shared/model/tests/fixtures/pinocchio_generic.json

Options: --states N (default 64), --seed S (default 20260), --frames a,b,c.
"""

import argparse
import json
import math
import sys

import numpy as np
import pinocchio as pin

# Sampling ranges for the planar base (x m, z m, pitch rad) and its rates.
BASE_Q_RANGE = [(-1.0, 1.0), (0.6, 1.1), (-0.6, 0.8)]
BASE_V_RANGE = [2.0, 1.0, 5.0]
CONTINUOUS_RANGE = (-math.pi, math.pi)


def planar_base():
    base = pin.JointModelComposite(3)
    base.addJoint(pin.JointModelPX())
    base.addJoint(pin.JointModelPZ())
    base.addJoint(pin.JointModelRevoluteUnaligned(np.array([0.0, -1.0, 0.0])))
    return base


def planar_rows(m6):
    """Rows (linear x, linear z, -angular y) of a 6-row Pinocchio quantity."""
    m6 = np.asarray(m6)
    return np.vstack([m6[0], m6[2], -m6[4]])


def frame_id(model, name):
    # The BODY frame that the URDF parser creates for every link.
    fid = model.getFrameId(name, pin.FrameType.BODY)
    if fid >= model.nframes:
        sys.exit(f"frame '{name}' not in the model; frames: {[f.name for f in model.frames]}")
    return fid


def sample_state(model, rng):
    """A random planar state (q, v), both of length nv, inside the joint ranges."""
    q = np.zeros(model.nv)
    v = np.zeros(model.nv)
    for i, (lo, hi) in enumerate(BASE_Q_RANGE):
        q[i] = rng.uniform(lo, hi)
        v[i] = rng.uniform(-BASE_V_RANGE[i], BASE_V_RANGE[i])
    for joint in model.joints[2:]:
        iq, iv = joint.idx_q, joint.idx_v
        if joint.nq == 1:
            lo, hi = model.lowerPositionLimit[iq], model.upperPositionLimit[iq]
        else:  # continuous joint: Pinocchio stores (cos, sin)
            lo, hi = CONTINUOUS_RANGE
        q[iv] = rng.uniform(lo, hi)
        vmax = model.velocityLimit[iv]
        if not np.isfinite(vmax) or vmax <= 0 or vmax > 1e6:
            vmax = 8.0
        v[iv] = rng.uniform(-vmax, vmax)
    return q, v


def to_pinocchio_q(model, q):
    """Planar angles → Pinocchio configuration ((cos, sin) for continuous joints)."""
    out = np.zeros(model.nq)
    out[:3] = q[:3]
    for joint in model.joints[2:]:
        if joint.nq == 1:
            out[joint.idx_q] = q[joint.idx_v]
        else:
            out[joint.idx_q] = math.cos(q[joint.idx_v])
            out[joint.idx_q + 1] = math.sin(q[joint.idx_v])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--out", required=True)
    ap.add_argument("--states", type=int, default=64)
    ap.add_argument("--seed", type=int, default=20260)
    ap.add_argument("--frames", default="heel,toe,socket")
    args = ap.parse_args()

    model = pin.buildModelFromUrdf(args.urdf, planar_base())
    data = model.createData()
    if model.joints[1].nq != 3 or any(j.nv != 1 for j in model.joints[2:]):
        sys.exit("expected the planar base followed by revolute/continuous joints only")
    frames = {name: frame_id(model, name) for name in args.frames.split(",")}
    rng = np.random.default_rng(args.seed)
    zero = np.zeros(model.nv)

    states = []
    for _ in range(args.states):
        q_planar, v = sample_state(model, rng)
        q = to_pinocchio_q(model, q_planar)
        d = pin.crba(model, data, q)
        d = np.triu(d) + np.triu(d, 1).T
        h = pin.rnea(model, data, q, v, zero).copy()
        g = pin.computeGeneralizedGravity(model, data, q).copy()
        pin.forwardKinematics(model, data, q, v, zero)
        pin.updateFramePlacements(model, data)
        per_frame = {}
        for name, fid in frames.items():
            jac = pin.computeFrameJacobian(model, data, q, fid, pin.LOCAL_WORLD_ALIGNED)
            acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.LOCAL_WORLD_ALIGNED)
            placement = data.oMf[fid]
            rot = placement.rotation
            per_frame[name] = {
                # Angle about -y: the rotation maps x to (cos a, 0, sin a).
                "pose": [placement.translation[0], placement.translation[2], math.atan2(rot[2, 0], rot[0, 0])],
                "J": planar_rows(jac).tolist(),
                "Jdot_qdot": planar_rows(acc.vector).ravel().tolist(),
            }
        states.append({"q": q_planar.tolist(), "qd": v.tolist(), "D": d.tolist(), "H": h.tolist(), "G": g.tolist(), "frames": per_frame})

    out = {
        "generator": "scripts/pinocchio_fixtures.py",
        "pinocchio_version": pin.__version__,
        "numpy_version": np.__version__,
        "urdf": args.urdf,
        "seed": args.seed,
        "gravity": model.gravity.linear.tolist(),
        "n": model.nv,
        "joint_names": [n for n in model.names[1:]],
        "total_mass": float(sum(i.mass for i in model.inertias)),
        "states": states,
    }
    with open(args.out, "w") as f:
        json.dump(out, f, indent=1)
        f.write("\n")
    print(f"wrote {len(states)} states of {model.nv} coordinates to {args.out} (pinocchio {pin.__version__})")


if __name__ == "__main__":
    main()
