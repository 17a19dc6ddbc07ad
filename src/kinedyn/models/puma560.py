"""Unimation PUMA 560: Corke and Armstrong-Helouvry's consensus parameters (standard DH)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinedyn.model.dh import DHRow
from kinedyn.model.robot import Robot, robot_from_dh
from kinedyn.models._params import parameters_of

__all__ = ["puma560", "MotorData", "PUMA560_MOTORS", "PUMA560_LINK1_MASS", "PUMA560_DELTA3",
           "PUMA560_PUBLISHED", "PUMA560_CONFIGURATIONS"]

_PI = np.pi
_DEG = _PI / 180.0
_INCH = 0.0254


@dataclass(frozen=True)
class MotorData:
    """Raw actuator data of one joint, referred to the motor side of the gearbox.

    Attributes:
        Jm: rotor inertia [kg m^2].
        G: gear ratio, motor motion / joint motion (signed).
        B: viscous friction [N m s/rad] at the motor.
        Tc_plus, Tc_minus: Coulomb friction [N m] at the motor for positive and negative
            velocity (``Tc_minus < 0``).
    """

    Jm: float
    G: float
    B: float
    Tc_plus: float
    Tc_minus: float

    @property
    def armature(self) -> float:
        """Rotor inertia reflected to the joint, ``G^2 Jm`` [kg m^2]."""
        return self.G ** 2 * self.Jm

    @property
    def damping(self) -> float:
        """Viscous friction reflected to the joint, ``G^2 B`` [N m s/rad]."""
        return self.G ** 2 * self.B

    @property
    def coulomb(self) -> tuple[float, float]:
        """Asymmetric Coulomb friction at the joint, ``(|G| Tc+, |G| Tc-)`` [N m]: the torque
        to overcome for positive and for negative joint velocity (the second <= 0), the
        Robotics Toolbox's convention (its ``Link.friction`` returns minus this)."""
        return (abs(self.G) * self.Tc_plus, abs(self.G) * self.Tc_minus)

    @property
    def friction(self) -> float:
        """Symmetric Coulomb friction at the joint, ``|G| (Tc+ - Tc-) / 2`` [N m]: the mean of
        the two directions' magnitudes (kinedyn's Joint has one Coulomb coefficient)."""
        return abs(self.G) * 0.5 * (self.Tc_plus - self.Tc_minus)


#: Motor data per joint, as published by Corke and Armstrong-Helouvry (1994) and shipped by
#: the Robotics Toolbox for Python (``models.DH.Puma560``): Jm, G, B, Tc+ and Tc-.
PUMA560_MOTORS = (
    MotorData(200e-6, -62.6111, 1.48e-3, 0.395, -0.435),
    MotorData(200e-6, 107.815, 0.817e-3, 0.126, -0.071),
    MotorData(200e-6, -53.7063, 1.38e-3, 0.132, -0.105),
    MotorData(33e-6, 76.0364, 71.2e-6, 11.2e-3, -16.9e-3),
    MotorData(33e-6, 71.923, 82.6e-6, 9.26e-3, -14.5e-3),
    MotorData(33e-6, 76.686, 36.7e-6, 3.96e-3, -10.5e-3),
)

#: Mass [kg] given to link 1, for which the source has none (see :func:`puma560`).
PUMA560_LINK1_MASS = 1e-3
#: Inertia [kg m^2] moved from link 2 to link 3 to make link 3 physically possible (see
#: :func:`puma560`): the least ``delta`` with ``(Ixx3 + delta) + (Izz3 + delta) >= Iyy3``.
PUMA560_DELTA3 = 0.5 * (0.086 - 0.066 - 0.0125)

#: Per link as published: (d, a, alpha) [m, rad], mass [kg], centre of mass [m] and principal
#: moments (Ixx, Iyy, Izz) about it [kg m^2], in the DH link frames (no products of inertia).
PUMA560_PUBLISHED = (
    (26.45 * _INCH, 0.0, _PI / 2, 0.0, (0.0, 0.0, 0.0), (0.0, 0.35, 0.0)),
    (0.0, 0.4318, 0.0, 17.4, (-0.3638, 0.006, 0.2275), (0.13, 0.524, 0.539)),
    (0.15005, 0.0203, -_PI / 2, 4.8, (-0.0203, -0.0141, 0.070), (0.066, 0.086, 0.0125)),
    (0.4318, 0.0, _PI / 2, 0.82, (0.0, 0.019, 0.0), (1.8e-3, 1.3e-3, 1.8e-3)),
    (0.0, 0.0, -_PI / 2, 0.34, (0.0, 0.0, 0.0), (0.3e-3, 0.4e-3, 0.3e-3)),
    (0.0, 0.0, 0.0, 0.09, (0.0, 0.0, 0.032), (0.15e-3, 0.15e-3, 0.04e-3)),
)
# Wang and Chen (1991), as in the Robotics Toolbox [deg].
_QLIM = ((-160, 160), (-45, 225), (-225, 45), (-110, 170), (-100, 100), (-266, 266))


#: The Robotics Toolbox's named configurations of models.DH.Puma560 [rad]: zero angle
#: (qz), ready (qr, arm straight up), stretch (qs, arm horizontal), nominal (qn, dexterous).
PUMA560_CONFIGURATIONS = {
    "qz": (0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
    "qr": (0.0, _PI / 2, -_PI / 2, 0.0, 0.0, 0.0),
    "qs": (0.0, 0.0, -_PI / 2, 0.0, 0.0, 0.0),
    "qn": (0.0, _PI / 4, -_PI, 0.0, _PI / 4, 0.0),
}


@parameters_of("puma560", {"motor": "flag", "g0": "nonnegative"})
def puma560(*, motor: bool = True, g0: float = 9.81) -> Robot:
    """Unimation PUMA 560, 6R, standard DH, with pedestal; source: Corke and
    Armstrong-Helouvry (1994), "A search for consensus among model parameters reported for the
    PUMA 560 robot", ICRA, pp. 1608-1613 (the set of the Robotics Toolbox's models.DH.Puma560).

    Kinematics: standard DH, ``d1 = 26.45 in`` (mounting surface to shoulder axis, so the base
    frame is at the pedestal's foot), ``a2 = 0.4318``, ``d3 = 0.15005``, ``a3 = 0.0203``, ``d4
    = 0.4318`` [m], ``alpha = (pi/2, 0, -pi/2, pi/2, -pi/2, 0)``, Paul's sign of the twists.
    Link masses, centres of mass and inertias about them (in the DH link frames) are the
    consensus values of the paper, exactly as the Robotics Toolbox for Python ships them;
    joint limits are Wang and Chen's (IEEE Trans. RA 7(4), 1991). The base frame is DH frame
    0, the end-effector frame DH frame 6 (no tool), as in the Toolbox, whose ``fkine`` this
    model reproduces.

    Two completions, which change no joint torque (``M(q)``, ``C``, ``g(q)`` equal the
    Toolbox's; the tests check it), because two of the published links are bodies no rigid
    body can be. (1) Link 1 has no mass and only ``Iyy = 0.35`` (about joint 1's axis); it only
    turns about that fixed vertical axis through its origin, so its torques depend on nothing
    else: kinedyn gives it the mass :data:`PUMA560_LINK1_MASS` (1 g) at the origin and ``Ixx =
    Izz = 0.175`` (a flat disc). (2) Link 3's moments ``(0.066, 0.086, 0.0125)`` break the
    triangle inequality. Adding ``delta (1 - u u^T)`` to a link's inertia, ``u`` its joint's
    axis, and subtracting it from the previous link's leaves the kinetic energy unchanged, so
    kinedyn moves ``delta =`` :data:`PUMA560_DELTA3` ``= 0.00375`` from link 2's ``Ixx, Iyy`` to
    link 3's ``Ixx, Izz`` (joint 3's axis is ``y3``, ``z2``), the least that makes link 3
    possible. Only the potential energy differs, by the constant of the 1 g mass.

    Actuators are kept apart from the rigid body (raw values in :data:`PUMA560_MOTORS`): with
    ``motor=True`` each joint stores ``armature = G^2 Jm``, ``damping = G^2 B`` and ``friction =
    |G| (Tc+ - Tc-) / 2`` (the mean of the paper's asymmetric Coulomb friction magnitudes, joint
    side). The rigid-body dynamics ignore them unless asked.

    Coulomb friction is asymmetric in the source: each joint also carries the published pair
    ``joint.coulomb = (|G| Tc+, |G| Tc-)`` [N m] (``MotorData.coulomb``): the torque to
    overcome for ``qd > 0`` and for ``qd < 0``, e.g. ``(24.73, -27.24)`` for joint 1. The
    dynamics' ``friction=True`` applies the symmetric ``joint.friction`` (the kernels have one
    Coulomb coefficient per joint), so it differs from the Toolbox's ``rne`` by
    ``|G| (Tc+ + Tc-) / 2`` per moving joint, up to 2.96 N m on joint 2; ``joint.coulomb``
    keeps the published values for code that applies them.

    Frames: the base frame is DH frame 0 at the foot of the pedestal (``d1 = 0.6718`` m below
    the shoulder), the tip frame ``"tool"`` is DH frame 6 at the wrist centre (no tool), as in
    the Toolbox. Named configurations: ``zero``, ``ready`` (= ``qr``) and the Toolbox's
    ``qz``, ``qr``, ``qs``, ``qn`` (:data:`PUMA560_CONFIGURATIONS`).

    Args:
        motor: store the reflected motor inertia and friction on the joints.
        g0: gravity [m/s^2] along -z of the base.
    """
    rows = []
    delta = PUMA560_DELTA3
    for i, (d, a, alpha, m, c, I) in enumerate(PUMA560_PUBLISHED):
        if i == 0:
            m, I = PUMA560_LINK1_MASS, (0.5 * I[1], I[1], 0.5 * I[1])
        elif i == 1:
            I = (I[0] - delta, I[1] - delta, I[2])
        elif i == 2:
            I = (I[0] + delta, I[1], I[2] + delta)
        mot = PUMA560_MOTORS[i]
        rows.append(DHRow(
            a=a, alpha=alpha, d=d, name=f"q{i + 1}", link_name=f"link{i + 1}", mass=m, com=c,
            inertia=np.diag(I), lower=_QLIM[i][0] * _DEG, upper=_QLIM[i][1] * _DEG,
            armature=mot.armature if motor else 0.0, damping=mot.damping if motor else 0.0,
            friction=mot.friction if motor else 0.0,
            coulomb=mot.coulomb if motor else None))
    return robot_from_dh(rows, "standard", name="puma560", gravity=(0.0, 0.0, -g0),
                         source="Corke & Armstrong-Helouvry (1994), ICRA, pp. 1608-1613",
                         notes="Base frame: DH frame 0 at the pedestal's foot; tip 'tool': DH "
                               "frame 6 at the wrist centre, as in the Robotics Toolbox. Link "
                               "1 given 1 g and link 3 made a rigid body without changing any "
                               "torque; Coulomb friction symmetric in the dynamics (the "
                               "published asymmetric pair in joint.coulomb).",
                         configurations={"ready": PUMA560_CONFIGURATIONS["qr"],
                                         **PUMA560_CONFIGURATIONS})
