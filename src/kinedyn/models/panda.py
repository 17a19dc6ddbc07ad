"""Franka Emika Panda, 7R, Franka's modified DH with the flange."""
from __future__ import annotations

import numpy as np

from kinedyn.model._build import combine_bodies
from kinedyn.model.dh import DHRow
from kinedyn.model.robot import Robot, robot_from_dh
from kinedyn.models._params import parameters_of

__all__ = ["panda", "PANDA_FLANGE", "PANDA_HAND"]

_PI = np.pi

# Franka's "Robot and interface specifications" (frankaemika.github.io/docs/
# control_parameters.html): modified DH (a_{i-1}, d_i, alpha_{i-1}) [m, rad], joint limits
# [rad], velocity [rad/s] and torque [N m] limits.
_DH = ((0.0, 0.333, 0.0), (0.0, 0.0, -_PI / 2), (0.0, 0.316, _PI / 2), (0.0825, 0.0, _PI / 2),
       (-0.0825, 0.384, -_PI / 2), (0.0, 0.0, _PI / 2), (0.088, 0.0, _PI / 2))
_QLIM = ((-2.8973, 2.8973), (-1.7628, 1.7628), (-2.8973, 2.8973), (-3.0718, -0.0698),
         (-2.8973, 2.8973), (-0.0175, 3.7525), (-2.8973, 2.8973))
# The Robotics Toolbox's models.DH.Panda qr [rad]
_READY = (0.0, -0.3, 0.0, -2.2, 0.0, 2.0, _PI / 4)
_VEL = (2.1750, 2.1750, 2.1750, 2.1750, 2.6100, 2.6100, 2.6100)
_TAU = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)
#: Flange (DH frame F, ``d = 0.107`` m along z7) in link frame 7.
PANDA_FLANGE = np.array([[1.0, 0, 0, 0], [0, 1.0, 0, 0], [0, 0, 1.0, 0.107], [0, 0, 0, 1.0]])

# Gaz et al. (2019), as in franka_description and example-robot-data's panda.urdf: mass [kg],
# centre of mass [m] and inertia about it (ixx, ixy, ixz, iyy, iyz, izz) [kg m^2], in the
# link frames (which are Franka's DH frames).
_INERTIALS = (
    (4.970684, (3.875e-03, 2.081e-03, -4.762e-02),
     (7.0337e-01, -1.3900e-04, 6.7720e-03, 7.0661e-01, 1.9169e-02, 9.1170e-03)),
    (0.646926, (-3.141e-03, -2.872e-02, 3.495e-03),
     (7.9620e-03, -3.9250e-03, 1.0254e-02, 2.8110e-02, 7.0400e-04, 2.5995e-02)),
    (3.228604, (2.7518e-02, 3.9252e-02, -6.6502e-02),
     (3.7242e-02, -4.7610e-03, -1.1396e-02, 3.6155e-02, -1.2805e-02, 1.0830e-02)),
    (3.587895, (-5.317e-02, 1.04419e-01, 2.7454e-02),
     (2.5853e-02, 7.7960e-03, -1.3320e-03, 1.9552e-02, 8.6410e-03, 2.8323e-02)),
    (1.225946, (-1.1953e-02, 4.1065e-02, -3.8437e-02),
     (3.5549e-02, -2.1170e-03, -4.0370e-03, 2.9474e-02, 2.2900e-04, 8.6270e-03)),
    (1.666555, (6.0149e-02, -1.4117e-02, -1.0517e-02),
     (1.9640e-03, 1.0900e-04, -1.1580e-03, 4.3540e-03, 3.4100e-04, 5.4330e-03)),
    (0.735522, (1.0517e-02, -4.252e-03, 6.1597e-02),
     (1.2516e-02, -4.2800e-04, -1.1960e-03, 1.0027e-02, -7.4100e-04, 4.8150e-03)),
)

#: The Franka Hand with its fingers closed, from example-robot-data's panda.urdf: hand mass
#: [kg], centre of mass [m] and principal moments [kg m^2] in the hand frame (the flange
#: turned by -pi/4 about z), each finger's (mass, position in the hand frame, moments), and
#: the TCP offset along z of the hand [m].
PANDA_HAND = {
    "yaw": -_PI / 4,
    "hand": (0.73, (-0.01, 0.0, 0.03), (0.001, 0.0025, 0.0017)),
    "fingers": ((0.015, (0.0, 0.0, 0.0584), (2.375e-06, 2.375e-06, 7.5e-07)),
                (0.015, (0.0, 0.0, 0.0584), (2.375e-06, 2.375e-06, 7.5e-07))),
    "tcp": 0.1034,
}


def _sym(v):
    xx, xy, xz, yy, yz, zz = v
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _with_hand(m7: float, c7: np.ndarray, I7: np.ndarray):
    """Link 7 with the hand and closed fingers rigidly attached (parallel-axis theorem)."""
    R = _rz(PANDA_HAND["yaw"])  # hand axes in link-7 axes
    p = PANDA_FLANGE[:3, 3]
    bodies = [(m7, c7, I7)]
    for m, c, I in (PANDA_HAND["hand"], *PANDA_HAND["fingers"]):
        bodies.append((m, p + R @ np.array(c), R @ np.diag(I) @ R.T))
    return combine_bodies(bodies)


@parameters_of("panda", {"hand": "flag", "g0": "nonnegative"})
def panda(*, hand: bool = False, g0: float = 9.81) -> Robot:
    """Franka Emika Panda, 7R, Franka's modified DH with the flange (d = 0.107 m); source:
    Franka's published DH table and limits (frankaemika.github.io/docs), inertias of Gaz et
    al., "Dynamic identification of the Franka Emika Panda robot with retrieval of feasible
    parameters using penalty-based optimization", IEEE RA-L 4(4), 2019 (as in franka_description
    and example-robot-data's panda.urdf).

    Kinematics: modified (Craig) DH, ``a = (0, 0, 0, 0.0825, -0.0825, 0, 0.088)``, ``d =
    (0.333, 0, 0.316, 0, 0.384, 0, 0)``, ``alpha = (0, -pi/2, pi/2, pi/2, -pi/2, pi/2, pi/2)``
    [m, rad], then the flange ``d = 0.107`` along z7 (:data:`PANDA_FLANGE`). Joint position,
    velocity and torque limits from Franka's specification.

    Frames: the link frames are Franka's DH frames, which are also the URDF's ``panda_link1``
    ... ``panda_link7``; the base frame is ``panda_link0``. The end-effector frame is the
    flange, the URDF's ``panda_link8`` (``hand=False``), or the hand's TCP, the URDF's
    ``panda_hand_tcp`` (``hand=True``: the Franka Hand and its closed fingers are lumped into
    link 7, with example-robot-data's inertials, :data:`PANDA_HAND`). So ``fk`` equals the
    URDF's pose of that link with no base or tool correction.

    Inertial data: Gaz et al.'s identified masses, centres of mass and inertias (about the
    centre of mass, in the link frames), the values franka_description ships.

    Differences from example-robot-data's panda.urdf: none in the arm; ``hand=False`` (the
    default) leaves out the Franka Hand (0.73 kg and two 15 g fingers), so its gravity
    torques are those of the bare arm (at the Toolbox's ``qr``, ``g4 = 19.33`` N m against
    22.92 N m with the hand); ``hand=True`` lumps the hand and closed fingers into link 7 exactly as
    Pinocchio does with that URDF's fingers locked (the tests check ``M``, ``g`` to 1e-9).

    Named configurations: ``zero``, ``ready`` = the Robotics Toolbox's ``qr`` ``(0, -0.3, 0,
    -2.2, 0, 2, pi/4)``, also as ``qr``; ``qz``.
    """
    rows = []
    for i, ((a, d, alpha), (m, c, I6)) in enumerate(zip(_DH, _INERTIALS)):
        c, I = np.array(c), _sym(I6)
        if hand and i == 6:
            m, c, I = _with_hand(m, c, I)
        rows.append(DHRow(a=a, alpha=alpha, d=d, name=f"panda_joint{i + 1}",
                          link_name=f"panda_link{i + 1}", mass=m, com=c, inertia=I,
                          lower=_QLIM[i][0], upper=_QLIM[i][1], velocity=_VEL[i],
                          effort=_TAU[i]))
    tool = PANDA_FLANGE.copy()
    if hand:
        tool[:3, :3] = _rz(PANDA_HAND["yaw"])
        tool[:3, 3] += tool[:3, :3] @ np.array([0.0, 0.0, PANDA_HAND["tcp"]])
    lumped = (("panda_link8", "panda_link7"),)
    if hand:
        lumped += (("panda_hand", "panda_link7"), ("panda_leftfinger", "panda_link7"),
                   ("panda_rightfinger", "panda_link7"), ("panda_hand_tcp", "panda_link7"))
    tip = "panda_hand_tcp" if hand else "panda_link8"
    notes = (f"Base frame: the URDF's panda_link0; tip {tip!r}: "
             + ("the Franka Hand's TCP, hand and fingers lumped into link 7"
                if hand else "the flange, without the Franka Hand (panda(hand=True) adds it)")
             + ". Link frames are the URDF's panda_link1..7 (Franka's DH frames).")
    return robot_from_dh(rows, "modified", name="panda", gravity=(0.0, 0.0, -g0), tool=tool,
                         base_name="panda_link0", tip_name=tip,
                         source="Franka DH/limits; inertias Gaz et al. (2019), RA-L 4(4)"
                                + ("; Franka Hand from example-robot-data" if hand else ""),
                         notes=notes,
                         configurations={"ready": _READY, "qr": _READY, "qz": np.zeros(7)}
                         ).replace(lumped=lumped)
