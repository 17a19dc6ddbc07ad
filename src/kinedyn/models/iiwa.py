"""KUKA LBR iiwa 14 R820, 7R, standard DH, with Drake's URDF inertials."""
from __future__ import annotations

import numpy as np

from kinedyn.model.dh import DHRow
from kinedyn.model.robot import Robot, robot_from_dh
from kinedyn.models._params import parameters_of
from kinedyn.models.ur5 import dh_poses_at_zero, reexpress, urdf_poses_at_zero
from kinedyn.spatial import pose_inverse

__all__ = ["iiwa", "IIWA_URDF_JOINTS", "IIWA_URDF_INERTIALS"]

_PI = np.pi
_DEG = _PI / 180.0
# The Robotics Toolbox's models.URDF.LBR qr [rad]
_READY = (0.0, -0.3, 0.0, -1.9, 0.0, 1.5, _PI / 4)

# KUKA's LBR iiwa 14 R820 specification: base to A2 0.36 m, A2 to A4 0.42 m, A4 to A6 0.40 m,
# A6 to the flange 0.126 m; all axes intersect pairwise (a = 0). Standard DH (d, alpha).
_DH = ((0.36, -_PI / 2), (0.0, _PI / 2), (0.42, _PI / 2), (0.0, -_PI / 2), (0.40, -_PI / 2),
       (0.0, _PI / 2), (0.126, 0.0))
# KUKA's datasheet: axis ranges [deg], maximum speeds [deg/s] and torques [N m].
_QLIM = (170, 120, 170, 120, 170, 120, 175)
_VEL = (85, 85, 100, 75, 130, 135, 135)
_TAU = (320, 320, 176, 176, 110, 40, 40)

# Drake's iiwa14 URDF (RobotLocomotion/drake, manipulation/models/iiwa_description/urdf/
# iiwa14_no_collision.urdf, derived from IFL-CAMP's iiwa_stack): per joint (xyz, rpy, axis)
# of its origin in the parent link, and per link (mass, com, (ixx, iyy, izz)) of its
# <inertial> in the URDF link frame (inertial rpy = 0, no products).
IIWA_URDF_JOINTS = (
    ((0.0, 0.0, 0.1575), (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)),
    ((0.0, 0.0, 0.2025), (_PI / 2, 0.0, _PI), (0.0, 0.0, 1.0)),
    ((0.0, 0.2045, 0.0), (_PI / 2, 0.0, _PI), (0.0, 0.0, 1.0)),
    ((0.0, 0.0, 0.2155), (_PI / 2, 0.0, 0.0), (0.0, 0.0, 1.0)),
    ((0.0, 0.1845, 0.0), (-_PI / 2, _PI, 0.0), (0.0, 0.0, 1.0)),
    ((0.0, 0.0, 0.2155), (_PI / 2, 0.0, 0.0), (0.0, 0.0, 1.0)),
    ((0.0, 0.081, 0.0), (-_PI / 2, _PI, 0.0), (0.0, 0.0, 1.0)),
)
IIWA_URDF_INERTIALS = (
    (5.76, (0.0, -0.03, 0.12), (0.033, 0.0333, 0.0123)),
    (6.35, (0.0003, 0.059, 0.042), (0.0305, 0.0304, 0.011)),
    (3.5, (0.0, 0.03, 0.13), (0.025, 0.0238, 0.0076)),
    (3.5, (0.0, 0.067, 0.034), (0.017, 0.0164, 0.006)),
    (3.5, (0.0001, 0.021, 0.076), (0.01, 0.0087, 0.00449)),
    (1.8, (0.0, 0.0006, 0.0004), (0.0049, 0.0047, 0.0036)),
    (1.2, (0.0, 0.0, 0.02), (0.001, 0.001, 0.001)),
)


@parameters_of("iiwa", {"g0": "nonnegative"})
def iiwa(*, g0: float = 9.81) -> Robot:
    """KUKA LBR iiwa 14 R820, 7R, standard DH; source: KUKA's LBR iiwa specification (link
    lengths 0.36 / 0.42 / 0.40 / 0.126 m, axis ranges, speeds, torques), inertials of Drake's
    iiwa14 URDF (RobotLocomotion/drake, manipulation/models/iiwa_description/urdf/
    iiwa14_no_collision.urdf).

    Kinematics: standard DH with ``a = 0``, ``d = (0.36, 0, 0.42, 0, 0.40, 0, 0.126)`` [m],
    ``alpha = (-pi/2, pi/2, pi/2, -pi/2, -pi/2, pi/2, 0)``, no offsets: at ``q = 0`` the arm
    stands straight up and every joint turns in the sense of KUKA's (and the URDF's) axis.
    Limits: +/-170, 120, 170, 120, 170, 120, 175 deg; 85, 85, 100, 75, 130, 135, 135 deg/s;
    320, 320, 176, 176, 110, 40, 40 N m.

    Inertial data: Drake's URDF masses, centres of mass and inertias (tables
    :data:`IIWA_URDF_JOINTS`, :data:`IIWA_URDF_INERTIALS`), moved from the URDF link frames
    into the DH link frames (each a constant pose on its link).

    Frames: the base frame is the robot's mounting flange (the URDF's ``iiwa_link_0``); the
    end-effector frame is DH frame 7 on the flange's face, 0.126 m beyond axis 6, which is
    exactly the URDF's ``iiwa_link_ee_kuka`` (``iiwa_link_7`` moved 0.045 m along its z
    axis). Each DH link frame is a constant pose on the URDF link of the same number (the
    tests check both). Differences from Drake's URDF: the link frames are DH frames (each a
    constant pose on the URDF link), the tip is ``iiwa_link_ee_kuka``, limits are KUKA's
    datasheet values.

    Named configurations: ``zero`` (straight up), ``ready`` = the Robotics Toolbox's ``qr``
    of its ``models.URDF.LBR``, ``(0, -0.3, 0, -1.9, 0, 1.5, pi/4)``, also as ``qr``.
    """
    X_D = dh_poses_at_zero([DHRow(0.0, al, d) for d, al in _DH], "standard")
    X_U = urdf_poses_at_zero(IIWA_URDF_JOINTS)
    rows = []
    for i, ((d, alpha), (m, c_U, I_U)) in enumerate(zip(_DH, IIWA_URDF_INERTIALS)):
        c, I = reexpress(pose_inverse(X_D[i]) @ X_U[i], c_U, I_U)
        rows.append(DHRow(a=0.0, alpha=alpha, d=d, name=f"A{i + 1}", link_name=f"link{i + 1}",
                          mass=m, com=c, inertia=I, lower=-_QLIM[i] * _DEG,
                          upper=_QLIM[i] * _DEG, velocity=_VEL[i] * _DEG, effort=_TAU[i]))
    return robot_from_dh(rows, "standard", name="iiwa", gravity=(0.0, 0.0, -g0),
                         base_name="link0", tip_name="flange",
                         source="KUKA LBR iiwa 14 R820 specification; inertials Drake "
                                "iiwa14_no_collision.urdf",
                         notes="Base frame: the mounting flange, the URDF's iiwa_link_0; tip "
                               "'flange': DH frame 7 on the flange face, the URDF's "
                               "iiwa_link_ee_kuka. Link frames are DH frames, not the URDF's.",
                         configurations={"ready": _READY, "qr": _READY,
                                         "qz": np.zeros(7)})
