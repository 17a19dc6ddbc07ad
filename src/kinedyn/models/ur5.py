"""Universal Robots UR5 (CB3), standard DH, and the helpers that move URDF inertials into DH
frames (shared with :mod:`kinedyn.models.iiwa`)."""
from __future__ import annotations

from typing import Sequence

import numpy as np

from kinedyn.model.dh import DHRow
from kinedyn.model.robot import Joint, Link, Robot, robot_from_dh
from kinedyn.models._params import parameters_of
from kinedyn.spatial import make_pose, pose_inverse, rot_z, rpy_to_matrix

__all__ = ["ur5", "UR5_URDF_JOINTS", "UR5_URDF_INERTIALS", "UR5_X_URDF_BASE", "UR5_X_URDF_TOOL"]

_PI = np.pi
# The Robotics Toolbox's models.DH.UR5 qr [rad]
_READY = (_PI, 0.0, 0.0, 0.0, _PI / 2, 0.0)

# UR's "Parameters for calculations of kinematics and dynamics" (universal-robots.com support
# article), UR5 column: standard DH [m, rad], link masses [kg], centres of mass [m] in the DH
# link frames.
_UR5_A = (0.0, -0.425, -0.39225, 0.0, 0.0, 0.0)
_UR5_D = (0.089159, 0.0, 0.0, 0.10915, 0.09465, 0.0823)
_UR5_ALPHA = (_PI / 2, 0.0, 0.0, _PI / 2, -_PI / 2, 0.0)
_UR5_MASS = (3.7, 8.393, 2.33, 1.219, 1.219, 0.1879)
_UR5_COM = ((0.0, -0.02561, 0.00193), (0.2125, 0.0, 0.11336), (0.15, 0.0, 0.0265),
            (0.0, -0.0018, 0.01634), (0.0, 0.0018, 0.01634), (0.0, 0.0, -0.001159))
# Limits: UR5 datasheet, +/-360 deg on every joint, 180 deg/s, torques 150 / 150 / 150 / 28 /
# 28 / 28 N m (the size-3 and size-1 joints), as in ur_description's ur5 URDF.
_UR5_VELOCITY = (3.15, 3.15, 3.15, 3.2, 3.2, 3.2)
_UR5_EFFORT = (150.0, 150.0, 150.0, 28.0, 28.0, 28.0)

# The ur_description URDF as shipped by example-robot-data (``ur_description/urdf/
# ur5_robot.urdf``): per moving joint ``(xyz, rpy, axis)`` of its origin in the parent link, and
# per link ``(mass, com, (ixx, iyy, izz))`` of its <inertial> (about the centre of mass, in the
# URDF link axes, no products of inertia, inertial rpy = 0).
UR5_URDF_JOINTS = (
    ((0.0, 0.0, 0.089159), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),      # shoulder_pan_joint
    ((0.0, 0.13585, 0.0), (0.0, _PI / 2, 0.0), (0.0, 1.0, 0.0)),   # shoulder_lift_joint
    ((0.0, -0.1197, 0.425), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),     # elbow_joint
    ((0.0, 0.0, 0.39225), (0.0, _PI / 2, 0.0), (0.0, 1.0, 0.0)),   # wrist_1_joint
    ((0.0, 0.093, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),         # wrist_2_joint
    ((0.0, 0.0, 0.09465), (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),       # wrist_3_joint
)
UR5_URDF_INERTIALS = (
    (3.7, (0.0, 0.0, 0.0), (0.010267495893, 0.010267495893, 0.00666)),
    (8.393, (0.0, 0.0, 0.28), (0.22689067591, 0.22689067591, 0.0151074)),
    (2.275, (0.0, 0.0, 0.25), (0.049443313556, 0.049443313556, 0.004095)),
    (1.219, (0.0, 0.0, 0.0), (0.111172755531, 0.111172755531, 0.21942)),
    (1.219, (0.0, 0.0, 0.0), (0.111172755531, 0.111172755531, 0.21942)),
    (0.1879, (0.0, 0.0, 0.0), (0.0171364731454, 0.0171364731454, 0.033822)),
)
#: Pose of kinedyn's base frame (UR's "Base", the URDF's ``base`` link) in the URDF's
#: ``base_link``: a half turn about z.
UR5_X_URDF_BASE = make_pose(rot_z(_PI))
#: Pose of the URDF's ``tool0`` link in kinedyn's end-effector frame (DH frame 6): identity,
#: UR's DH frame 6 *is* the tool flange frame ``tool0``.
UR5_X_URDF_TOOL = np.eye(4)


def urdf_poses_at_zero(joints: Sequence, X_BU0: np.ndarray = np.eye(4)) -> list[np.ndarray]:
    """Poses ``(4, 4)`` of the URDF link frames in the base frame at ``q = 0``.

    ``joints``: per joint ``(xyz, rpy, axis)``; ``X_BU0``: pose of the URDF root link in the
    base frame.
    """
    X, out = np.asarray(X_BU0, dtype=float), []
    for xyz, rpy, _axis in joints:
        X = X @ make_pose(rpy_to_matrix(np.array(rpy, dtype=float)), np.array(xyz, dtype=float))
        out.append(X)
    return out


def urdf_chain(name: str, joints: Sequence, inertials: Sequence,
               X_BU0: np.ndarray = np.eye(4)) -> Robot:
    """The chain of a URDF table as a :class:`Robot` in the URDF's own link frames (a test
    oracle for the DH models: same motion, different frames)."""
    js, ls = [], []
    for i, ((xyz, rpy, axis), (m, c, I)) in enumerate(zip(joints, inertials)):
        origin = make_pose(rpy_to_matrix(np.array(rpy, dtype=float)), np.array(xyz, dtype=float))
        if i == 0:
            origin = np.asarray(X_BU0, dtype=float) @ origin
        js.append(Joint(f"joint{i + 1}", "revolute", origin, np.array(axis, dtype=float)))
        ls.append(Link(f"link{i + 1}", m, c, np.diag(I)))
    return Robot(name, tuple(js), tuple(ls))


def dh_poses_at_zero(rows: Sequence[DHRow], convention: str) -> list[np.ndarray]:
    """Poses ``(4, 4)`` of the DH link frames in the base frame at ``q = 0``."""
    probe = robot_from_dh([DHRow(r.a, r.alpha, r.d, r.theta, r.kind) for r in rows],
                          convention=convention)
    X, out = np.eye(4), []
    for j in probe.joints:
        X = X @ j.origin  # exp([S] 0) = I: at q = 0 each link sits at its joint's origin
        out.append(X)
    return out


def reexpress(X_DU: np.ndarray, com_U, I_U) -> tuple[np.ndarray, np.ndarray]:
    """Centre of mass ``(3,)`` and inertia about it ``(3, 3)`` given in frame U, expressed in
    frame D, where ``X_DU`` ``(4, 4)`` is the (constant) pose of U in D on the same link."""
    R, p = X_DU[:3, :3], X_DU[:3, 3]
    I_U = np.diag(I_U) if np.ndim(I_U) == 1 else np.asarray(I_U, dtype=float)
    I_D = R @ I_U @ R.T
    I_D = 0.5 * (I_D + I_D.T)
    # quarter-turn rotations leave 1e-17 crumbs where the published tensor has exact zeros
    I_D[np.abs(I_D) < 1e-14 * max(np.abs(I_D).max(), 1e-300)] = 0.0
    c_D = R @ np.asarray(com_U, dtype=float) + p
    c_D[np.abs(c_D) < 1e-15] = 0.0
    return c_D, I_D


@parameters_of("ur5", {"payload": "nonnegative", "g0": "nonnegative"})
def ur5(*, payload: float = 0.0, g0: float = 9.81) -> Robot:
    """Universal Robots UR5 (CB3), 6R, UR's standard DH, masses and centres of mass; source:
    Universal Robots, "Parameters for calculations of kinematics and dynamics" (UR support
    article), inertias from ur_description's ur5 URDF (example-robot-data).

    Kinematics: UR's published standard DH table, ``d1 = 0.089159``, ``a2 = -0.425``,
    ``a3 = -0.39225``, ``d4 = 0.10915``, ``d5 = 0.09465``, ``d6 = 0.0823`` [m], ``alpha =
    (pi/2, 0, 0, pi/2, -pi/2, 0)``, no joint offsets. Link masses [kg] ``(3.7, 8.393, 2.33,
    1.219, 1.219, 0.1879)`` and centres of mass in the DH link frames from the same article.
    UR publishes no inertia tensors: the rotational inertias (about the centre of mass) are the
    ``<inertial>`` tensors of the ROS-Industrial ``ur_description`` URDF as shipped by
    example-robot-data (``ur_description/urdf/ur5_robot.urdf``), rotated from the URDF link
    axes into the DH link axes (tables :data:`UR5_URDF_JOINTS`, :data:`UR5_URDF_INERTIALS`).
    Limits: +/-2 pi on every joint, velocity and effort limits of that URDF.

    Frames: the base frame is UR's "Base" frame (the URDF's ``base`` link, which is the URDF's
    ``base_link`` turned by pi about z: :data:`UR5_X_URDF_BASE`); the end-effector frame is DH
    frame 6, the tool flange, equal to the URDF's ``tool0`` (:data:`UR5_X_URDF_TOOL`). So
    ``X_{base_link,tool0}(q) = UR5_X_URDF_BASE @ fk(ur5(), q)``; the joint angles are the
    controller's (and the URDF's).

    Differences from example-robot-data's ``ur_description/urdf/ur5_robot.urdf`` (read with
    ``Robot.from_urdf``, whose root is ``world`` = ``base_link`` and default tip
    ``wrist_3_link``): the base frame is turned by 180 deg about z (UR's ``base``, not
    ``base_link``), the tip is ``tool0`` (0.0823 m beyond the wrist 3 joint, not
    ``wrist_3_link``), the link frames are UR's DH frames, and the masses and centres of mass
    are UR's published ones: the forearm weighs 2.33 kg (the URDF: 2.275 kg) and every centre
    of mass is UR's (the URDF puts them on the link axes, e.g. the upper arm's 0.28 m along
    it from the shoulder, UR's mid-link, 0.2125 m). The tests check these differences.

    Named configurations: ``zero`` (arm stretched out horizontally), ``ready`` = the
    Robotics Toolbox's ``qr`` of its ``models.DH.UR5``, ``(pi, 0, 0, 0, pi/2, 0)``, also as
    ``qr``; ``qz``.

    Args:
        payload: a point mass [kg] at the flange origin, lumped into link 6 (0: none); see
            also :meth:`Robot.with_payload`.
        g0: gravity [m/s^2] along -z of the base.
    """
    X_D = dh_poses_at_zero([DHRow(a, al, d) for a, al, d in zip(_UR5_A, _UR5_ALPHA, _UR5_D)],
                           "standard")
    X_U = urdf_poses_at_zero(UR5_URDF_JOINTS, pose_inverse(UR5_X_URDF_BASE))
    names = ("shoulder_pan", "shoulder_lift", "elbow", "wrist_1", "wrist_2", "wrist_3")
    links = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link",
             "wrist_2_link", "wrist_3_link")
    rows = []
    for i in range(6):
        _, I_D = reexpress(pose_inverse(X_D[i]) @ X_U[i], (0.0, 0.0, 0.0),
                           UR5_URDF_INERTIALS[i][2])
        m, c = _UR5_MASS[i], np.array(_UR5_COM[i])
        if i == 5 and payload > 0.0:
            # a point mass at the frame origin: new COM by the lever rule, the shift of each
            # mass to it by the parallel-axis theorem
            mt = m + payload
            c_new = m * c / mt
            d1, d2 = c - c_new, -c_new
            I_D = (I_D + m * (d1 @ d1 * np.eye(3) - np.outer(d1, d1))
                   + payload * (d2 @ d2 * np.eye(3) - np.outer(d2, d2)))
            m, c = mt, c_new
        rows.append(DHRow(a=_UR5_A[i], alpha=_UR5_ALPHA[i], d=_UR5_D[i], name=f"{names[i]}_joint",
                          link_name=links[i], mass=m, com=c, inertia=I_D, lower=-2 * _PI,
                          upper=2 * _PI, velocity=_UR5_VELOCITY[i], effort=_UR5_EFFORT[i]))
    return robot_from_dh(rows, "standard", name="ur5", gravity=(0.0, 0.0, -g0),
                         base_name="base", tip_name="tool0",
                         source="Universal Robots DH & dynamics article; inertias "
                                "ur_description URDF",
                         notes="Base frame: UR's 'base' (the URDF's base_link turned 180 deg "
                               "about z); tip 'tool0': the tool flange (DH frame 6). UR's "
                               "masses and centres of mass, not the URDF's (forearm 2.33 kg, "
                               "URDF 2.275 kg).",
                         configurations={"ready": _READY, "qr": _READY, "qz": np.zeros(6)})
