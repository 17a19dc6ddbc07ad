"""An RRPR SCARA: the Adept (Omron) Cobra 600's kinematics with textbook uniform-body links."""
from __future__ import annotations

import numpy as np

from kinedyn.model.dh import DHRow
from kinedyn.model.robot import Robot, robot_from_dh
from kinedyn.models._params import parameters_of

__all__ = ["scara"]

_PI = np.pi
_DEG = _PI / 180.0


@parameters_of("scara", {"m1": "positive", "m2": "positive", "m3": "positive",
                         "m4": "positive", "quill": "positive", "g0": "nonnegative"})
def scara(*, m1: float = 8.0, m2: float = 5.0, m3: float = 1.0, m4: float = 0.5,
          quill: float = 0.3, g0: float = 9.81) -> Robot:
    """RRPR SCARA, the Adept Cobra 600's geometry, standard DH; source: Adept/Omron Cobra 600
    datasheet (0.325 m inner link, 0.275 m outer link, 0.387 m shoulder height, 0.21 m
    stroke), as in the Robotics Toolbox's models.DH.Cobra600; links as textbook uniform bodies
    (slender rods, as in the planar arms) with nominal masses.

    Kinematics (standard DH): ``(d, a, alpha) = (0.387, 0.325, 0)``, ``(0, 0.275, pi)``, then
    joint 3 prismatic along z2, which points down (``q3 = 0 ... 0.21`` m, increasing q3 lowers
    the quill), then joint 4 about the quill's axis. Limits from the eCobra 600 datasheet: J1
    +/-105 deg, J2 +/-157.5 deg, J3 0-210 mm, J4 +/-360 deg. Base frame DH frame 0 on the
    floor under joint 1, z up; end-effector frame DH frame 4 at the quill's tip, z down.

    Inertial parameters: the manufacturer publishes none, so each link is a uniform body
    (the textbook model): links 1 and 2 slender rods along their x axes (centre of mass
    mid-link, ``I = m l^2 / 12`` about the two transverse axes), the quill (link 3) a slender
    vertical rod of length ``quill`` [m] above its tip, link 4 a disc of radius 0.04 m at the
    flange. The masses ``m1 .. m4`` [kg] are nominal defaults, not measured values; pass your
    own (every parameter is a keyword, masses and ``quill`` > 0). Named configurations:
    ``zero`` and ``ready`` (the Toolbox's Cobra600 ``qr``, all zero: arm stretched, quill up).
    """
    l1, l2, r4 = 0.325, 0.275, 0.04
    rod_x = lambda m, l: np.diag([0.0, m * l * l / 12, m * l * l / 12])  # noqa: E731
    rows = [
        DHRow(a=l1, alpha=0.0, d=0.387, name="q1", link_name="inner_link", mass=m1,
              com=(-l1 / 2, 0.0, 0.0), inertia=rod_x(m1, l1), lower=-105 * _DEG,
              upper=105 * _DEG),
        DHRow(a=l2, alpha=_PI, name="q2", link_name="outer_link", mass=m2,
              com=(-l2 / 2, 0.0, 0.0), inertia=rod_x(m2, l2), lower=-157.5 * _DEG,
              upper=157.5 * _DEG),
        # z2 (and z3) points down, so the quill extends along -z3 above its tip
        DHRow(kind="prismatic", name="q3", link_name="quill", mass=m3,
              com=(0.0, 0.0, -quill / 2),
              inertia=np.diag([m3 * quill ** 2 / 12, m3 * quill ** 2 / 12, 0.0]), lower=0.0,
              upper=0.21),
        DHRow(name="q4", link_name="flange", mass=m4, com=(0.0, 0.0, 0.0),
              inertia=np.diag([m4 * r4 ** 2 / 4, m4 * r4 ** 2 / 4, m4 * r4 ** 2 / 2]),
              lower=-2 * _PI, upper=2 * _PI),
    ]
    return robot_from_dh(rows, "standard", name="scara", gravity=(0.0, 0.0, -g0),
                         source="Adept Cobra 600 datasheet geometry; uniform-body links, "
                                "nominal masses",
                         notes="Base frame: DH frame 0 on the floor under joint 1, z up; tip "
                               "'tool': DH frame 4 at the quill's tip, z down. No manufacturer "
                               "URDF or inertial data: links are uniform bodies.",
                         configurations={"ready": np.zeros(4), "qr": np.zeros(4),
                                         "qz": np.zeros(4)})
