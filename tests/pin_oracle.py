"""Pinocchio as a test oracle: the same chain as a kinedyn Robot, built programmatically.

``to_pinocchio(robot)`` gives a ``pin.Model`` whose joints, bodies, gravity, armature and
end-effector frame are those of ``robot``, joint ``i`` of kinedyn being Pinocchio joint
``i + 1`` (and ``q`` the same vector: every joint is a 1-DoF revolute or prismatic one).

Frames. kinedyn places link frame ``L_i`` by ``origin_i @ exp([S_i] q_i)``, a rotation about
the unit ``axis`` through ``point`` ``r_i`` (in ``L_i``'s axes). A Pinocchio revolute joint
turns about an axis through its own frame's origin, so Pinocchio's joint frame is put at the
axis point, ``P_i = L_i @ T(r_i)``; then ``placement_i = T(-r_{i-1}) @ origin_i @ T(r_i)``,
and the body's centre of mass is ``c_i - r_i`` in ``P_i`` (same axes, same inertia about
the centre of mass). The tool is ``T(-r_n) @ tool`` in the last joint frame.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin


def _T(p) -> np.ndarray:
    X = np.eye(4)
    X[:3, 3] = p
    return X


def _se3(X: np.ndarray) -> pin.SE3:
    return pin.SE3(np.array(X[:3, :3]), np.array(X[:3, 3]))


def joint_offsets(robot) -> list[np.ndarray]:
    """``r_i``: where each Pinocchio joint frame sits in kinedyn's link frame ``i``."""
    return [np.array(j.point, dtype=float) if j.kind == "revolute" else np.zeros(3)
            for j in robot.joints]


def to_pinocchio(robot):
    """``(model, frame_id)``: the Pinocchio model of ``robot`` and its end-effector frame id."""
    model = pin.Model()
    model.name = robot.name
    offsets = joint_offsets(robot)
    parent, prev = 0, np.zeros(3)
    for joint, link, r in zip(robot.joints, robot.links, offsets):
        axis = np.array(joint.axis, dtype=float)
        jm = (pin.JointModelRevoluteUnaligned(axis) if joint.kind == "revolute"
              else pin.JointModelPrismaticUnaligned(axis))
        placement = _T(-prev) @ np.array(joint.origin, dtype=float) @ _T(r)
        jid = model.addJoint(parent, jm, _se3(placement), joint.name)
        inertia = pin.Inertia(float(link.mass), np.array(link.com, dtype=float) - r,
                              np.array(link.inertia, dtype=float))
        model.appendBodyToJoint(jid, inertia, pin.SE3.Identity())
        model.addFrame(pin.Frame(link.name, jid, pin.SE3.Identity(), pin.FrameType.BODY))
        parent, prev = jid, r
    model.armature = np.array([j.armature for j in robot.joints], dtype=float)
    model.damping = np.array([j.damping for j in robot.joints], dtype=float)
    model.gravity = pin.Motion(np.array(robot.gravity, dtype=float), np.zeros(3))
    tool = _T(-prev) @ np.array(robot.tool, dtype=float)
    fid = model.addFrame(pin.Frame("tool", parent, _se3(tool), pin.FrameType.OP_FRAME))
    return model, fid


def link_poses(robot, model, data) -> np.ndarray:
    """kinedyn's link frames ``(n + 1, 4, 4)`` from Pinocchio's joint frames (after
    ``pin.forwardKinematics``): base, then ``L_i = P_i @ T(-r_i)``."""
    out = [np.eye(4)]
    for i, r in enumerate(joint_offsets(robot)):
        out.append(data.oMi[i + 1].homogeneous @ _T(-r))
    return np.array(out)


def reduced_to(pin_model: pin.Model, robot) -> pin.Model:
    """``pin_model`` with every joint that ``robot`` does not have locked at ``q = 0``
    (e.g. the Panda's fingers), its joints then ordered as ``robot``'s (checked)."""
    keep = set(robot.joint_names)
    lock = [pin_model.getJointId(name) for name in pin_model.names[1:] if name not in keep]
    reduced = (pin.buildReducedModel(pin_model, lock, pin.neutral(pin_model)) if lock
               else pin_model)
    names = list(reduced.names[1:])
    if names != list(robot.joint_names):
        raise AssertionError(f"joint order differs: pinocchio {names}, kinedyn "
                             f"{list(robot.joint_names)}")
    if reduced.nv != robot.n or any(reduced.nvs[j] != 1 for j in range(1, reduced.njoints)):
        raise AssertionError("pinocchio model has multi-DoF joints")
    return reduced


def pin_q(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration vector for kinedyn's joint angles ``q`` ``(n,)``: the same,
    except that a continuous (unbounded revolute) joint takes ``(cos q_i, sin q_i)``."""
    if model.nq == model.nv:
        return np.asarray(q, dtype=float)
    out = np.empty(model.nq)
    for j in range(1, model.njoints):
        iq, iv = model.idx_qs[j], model.idx_vs[j]
        if model.nqs[j] == 2:
            out[iq], out[iq + 1] = np.cos(q[iv]), np.sin(q[iv])
        else:
            out[iq] = q[iv]
    return out
