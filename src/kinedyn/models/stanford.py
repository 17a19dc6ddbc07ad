"""The Stanford arm (Scheinman), RRPRRR, standard DH, with Paul's inertial data."""
from __future__ import annotations

import numpy as np

from kinedyn.model.dh import DHRow
from kinedyn.model.robot import Robot, robot_from_dh
from kinedyn.models._params import parameters_of

__all__ = ["stanford", "STANFORD_ARMATURE"]

_PI = np.pi
_DEG = _PI / 180.0
_INCH = 0.0254

# (kind, d, theta, a, alpha) [m, rad]; mass [kg]; centre of mass [m] and principal moments
# (Ixx, Iyy, Izz) about it [kg m^2], in the DH link frames; limits.
_LINKS = (
    ("revolute", 0.412, 0.0, 0.0, -_PI / 2, 9.29, (0.0, 0.0175, -0.1105), (0.276, 0.255, 0.071),
     (-170 * _DEG, 170 * _DEG)),
    ("revolute", 0.154, 0.0, 0.0, _PI / 2, 5.01, (0.0, -1.054, 0.0), (0.108, 0.018, 0.100),
     (-170 * _DEG, 170 * _DEG)),
    ("prismatic", 0.0, -_PI / 2, 0.0203, 0.0, 4.25, (0.0, 0.0, -6.447), (2.51, 2.51, 0.006),
     (12 * _INCH, 50 * _INCH)),
    ("revolute", 0.0, 0.0, 0.0, -_PI / 2, 1.08, (0.0, 0.092, -0.054), (0.002, 0.001, 0.001),
     (-170 * _DEG, 170 * _DEG)),
    ("revolute", 0.0, 0.0, 0.0, _PI / 2, 0.630, (0.0, 0.566, 0.003), (0.003, 0.0004, 0.0026),
     (-90 * _DEG, 90 * _DEG)),
    ("revolute", 0.0, 0.0, 0.0, 0.0, 0.51, (0.0, 0.0, 1.554), (0.013, 0.013, 0.0003),
     (-170 * _DEG, 170 * _DEG)),
)
#: Reflected actuator inertia per joint [kg m^2 or kg]: the Toolbox's ``Jm`` with gear ratio 1
#: (its note: gear ratios unknown, reflected armature inertias known).
STANFORD_ARMATURE = (0.953, 2.193, 0.782, 0.106, 0.097, 0.020)


@parameters_of("stanford", {"motor": "flag", "g0": "nonnegative"})
def stanford(*, motor: bool = True, g0: float = 9.81) -> Robot:
    """The Stanford arm, RRPRRR (joint 3 prismatic), standard DH; source: kinematics from
    Stanford AIM-177 (Paul 1972, fig. 2.3), inertial data from Paul, "Robot Manipulators:
    Mathematics, Programming and Control" (MIT Press 1981), tables 6.5-6.6, as the Robotics
    Toolbox for Python's models.DH.Stanford ships them.

    Kinematics: ``d1 = 0.412``, ``d2 = 0.154`` [m], joint 3 sliding along z2 with a fixed
    ``theta3 = -pi/2`` and ``a3 = 0.0203``, limits ``12 in <= d3 <= 50 in``, a spherical wrist;
    ``alpha = (-pi/2, pi/2, 0, -pi/2, pi/2, 0)``. Base frame DH frame 0, end-effector frame DH
    frame 6 (no tool), as in the Toolbox, whose ``fkine`` this model reproduces.

    Inertial data: the Toolbox's masses, centres of mass and inertias in the DH link frames,
    unchanged (some centres of mass, such as link 3's ``z = -6.447 m``, are as the Toolbox
    gives them, evidently in other units in the original table; kept so that results compare
    with the Toolbox's). One change: link 5's published moments ``(0.003, 0.0004, 0)`` violate
    the triangle inequality (no body has them), so kinedyn reads the missing ``Izz`` as the
    smallest value that makes them possible, ``Izz = 0.0026``. Gravity torques are unaffected.

    With ``motor=True`` the joints store the reflected actuator inertias
    (:data:`STANFORD_ARMATURE`) as ``armature``; the rigid-body dynamics ignore them unless
    asked.

    Named configurations: ``zero`` (``d3 = 0``, below the slide's 12 in lower limit, as the
    Toolbox's ``qz`` and ``qr``, also given) and ``ready``, the zero pose with the slide at its
    lower limit ``d3 = 12 in``.
    """
    rows = []
    for i, (kind, d, theta, a, alpha, m, c, I, (lo, hi)) in enumerate(_LINKS):
        rows.append(DHRow(a=a, alpha=alpha, d=d, theta=theta, kind=kind, name=f"q{i + 1}",
                          link_name=f"link{i + 1}", mass=m, com=c, inertia=np.diag(I),
                          lower=lo, upper=hi,
                          armature=STANFORD_ARMATURE[i] if motor else 0.0))
    return robot_from_dh(rows, "standard", name="stanford", gravity=(0.0, 0.0, -g0),
                         source="Paul (1981), tables 6.5-6.6; Stanford AIM-177",
                         notes="Base frame: DH frame 0; tip 'tool': DH frame 6 (no tool), as "
                               "in the Robotics Toolbox's models.DH.Stanford. Link 5's Izz "
                               "completed to 0.0026 kg m^2 (the published 0 is no rigid body).",
                         configurations={"ready": (0, 0, 12 * _INCH, 0, 0, 0),
                                         "qz": np.zeros(6), "qr": np.zeros(6)})
