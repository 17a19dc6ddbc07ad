"""Planar arms of the course: SPEC.md's two-link arm and a three-link arm."""
from __future__ import annotations

import numpy as np

from kinedyn.model.dh import DHRow
from kinedyn.model.robot import Robot, robot_from_dh
from kinedyn.models._params import parameters_of


# The Robotics Toolbox's Planar2 names qr (= ready), q1 and q2.
_PLANAR2R_CONFIGS = {"ready": (0.0, np.pi / 2), "qr": (0.0, np.pi / 2), "qz": (0.0, 0.0),
                     "q1": (0.0, np.pi / 2), "q2": (np.pi / 2, -np.pi / 2)}


def _rod(lib, I):
    """Inertia about the centre of mass of a slender link along x: ``diag(0, I, I)``."""
    return lib([[0, 0, 0], [0, I, 0], [0, 0, I]])


@parameters_of("planar2r", {"l1": "positive", "l2": "positive", "lc1": "real", "lc2": "real",
                            "m1": "positive", "m2": "positive", "I1": "nonnegative",
                            "I2": "nonnegative", "g0": "nonnegative", "symbolic": "flag"},
               symbolic_flag="symbolic")
def planar2r(l1: float = 1.0, l2: float = 1.0, lc1: float = 0.5, lc2: float = 0.5,
             m1: float = 1.0, m2: float = 1.0, I1: float = 1.0 / 12, I2: float = 1.0 / 12,
             g0: float = 9.81, *, symbolic: bool = False) -> Robot:
    """SPEC.md's planar two-link arm in a vertical plane, gravity ``g0`` along -y.

    Link lengths ``l1, l2`` [m], centres of mass at ``lc1, lc2`` [m] from joints 1 and 2 along
    each link, masses ``m1, m2`` [kg], inertias ``I1, I2`` [kg m^2] about the axis out of the
    plane through each centre of mass. Defaults: unit links as uniform rods of 1 kg. The arm
    moves in the x-y plane (joint axes along z, angles from the x axis). The end-effector
    frame is at the tip of link 2. Source: the textbook two-link arm (Spong, Hutchinson and
    Vidyasagar, *Robot Modeling and Control*, 2nd ed., section 6.4), as in SPEC.md.

    Frames: the base frame is DH frame 0 at joint 1 (x along the arm at ``q = 0``, z out of
    the plane), the tip frame ``"tool"`` is DH frame 2 at the end of link 2. Every
    parameter is a keyword (``load("planar2r", l1=0.26, m2=2.05)``); lengths and masses
    must be > 0, inertias and ``g0`` >= 0. Named configurations: ``zero``, ``ready`` (= the
    Robotics Toolbox's ``qr``, elbow at a right angle) and RTB's ``q1``, ``q2``.

    With ``symbolic=True`` every parameter is the sympy symbol of its name.
    """
    if symbolic:
        import sympy as sp

        l1, l2, lc1, lc2, m1, m2, I1, I2, g0 = sp.symbols(
            "l1 l2 lc1 lc2 m1 m2 I1 I2 g0")
        lib = lambda rows: np.array(rows, dtype=object)  # noqa: E731
    else:
        lib = np.array
    rows = [
        DHRow(a=l1, name="q1", link_name="link1", mass=m1, com=lib([lc1 - l1, 0, 0]),
              inertia=_rod(lib, I1)),
        DHRow(a=l2, name="q2", link_name="link2", mass=m2, com=lib([lc2 - l2, 0, 0]),
              inertia=_rod(lib, I2)),
    ]
    return robot_from_dh(rows, name="planar2r", gravity=lib([0, -g0, 0]),
                         source="SPEC.md / Spong, Hutchinson, Vidyasagar (2020), sec. 6.4",
                         notes="Base frame: DH frame 0 at joint 1; tip: DH frame 2 at the end "
                               "of link 2. Gravity along -y.",
                         configurations=_PLANAR2R_CONFIGS)


@parameters_of("planar3r", {k: "positive" for k in ("l1", "l2", "l3", "m1", "m2", "m3")}
               | {"g0": "nonnegative", "symbolic": "flag"}, symbolic_flag="symbolic")
def planar3r(l1: float = 1.0, l2: float = 1.0, l3: float = 0.5, m1: float = 1.0,
             m2: float = 1.0, m3: float = 0.5, g0: float = 9.81, *,
             symbolic: bool = False) -> Robot:
    """A planar three-link arm in a vertical plane, gravity along -y, uniform rods.

    Link lengths ``l1, l2, l3`` [m] and masses ``m1, m2, m3`` [kg], each link a uniform rod
    (centre of mass at mid-length, ``I = m l^2 / 12``). The end-effector frame is at the tip
    of link 3, its x axis along the link, so its orientation angle is ``q1 + q2 + q3``.
    Source: the planar 3R arm of Siciliano et al., *Robotics: Modelling, Planning and
    Control* (2009), section 2.9.1, with rod inertias.

    Frames: base frame DH frame 0 at joint 1, tip frame ``"tool"`` DH frame 3 at the end of
    link 3. Every parameter is a keyword, lengths and masses > 0. Named configurations:
    ``zero`` and ``ready`` (elbow up, ``(0, pi/2, -pi/2)``).

    With ``symbolic=True``, the general arm of :func:`planar2r`'s kind in sympy symbols
    named like its: ``l1 l2 l3`` (lengths), ``lc1 lc2 lc3`` (centres of mass from each
    joint along its link), ``m1 m2 m3``, ``I1 I2 I3`` (inertias about the axis out of the
    plane through each centre of mass) and ``g0``; the numeric arm is the case
    ``lc_i = l_i / 2``, ``I_i = m_i l_i^2 / 12`` (so :func:`kinedyn.models.parameters`
    gives numbers for ``l``, ``m`` and ``g0`` only).
    """
    if symbolic:
        import sympy as sp

        l1, l2, l3, lc1, lc2, lc3, m1, m2, m3, I1, I2, I3, g0 = sp.symbols(
            "l1 l2 l3 lc1 lc2 lc3 m1 m2 m3 I1 I2 I3 g0")
        links = ((l1, lc1, m1, I1), (l2, lc2, m2, I2), (l3, lc3, m3, I3))
        lib = lambda rows: np.array(rows, dtype=object)  # noqa: E731
    else:
        links = tuple((l, l / 2, m, m * l * l / 12.0) for l, m in ((l1, m1), (l2, m2), (l3, m3)))
        lib = np.array
    rows = [
        DHRow(a=l, name=f"q{i + 1}", link_name=f"link{i + 1}", mass=m, com=lib([lc - l, 0, 0]),
              inertia=_rod(lib, I))
        for i, (l, lc, m, I) in enumerate(links)
    ]
    return robot_from_dh(rows, name="planar3r", gravity=lib([0, -g0, 0]),
                         source="Siciliano et al. (2009), sec. 2.9.1; uniform rods",
                         notes="Base frame: DH frame 0 at joint 1; tip: DH frame 3 at the end "
                               "of link 3. Gravity along -y.",
                         configurations={"ready": (0.0, np.pi / 2, -np.pi / 2)})
