"""Planar arms of the course: SPEC.md's two-link arm and a three-link arm."""
from __future__ import annotations

import numpy as np

from kinedyn.model.dh import DHRow, robot_from_dh


def _rod(lib, I):
    """Inertia about the centre of mass of a slender link along x: ``diag(0, I, I)``."""
    return lib([[0, 0, 0], [0, I, 0], [0, 0, I]])


def planar2r(l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, m1=1.0, m2=1.0, I1=1.0 / 12, I2=1.0 / 12,
             g0=9.81, *, symbolic: bool = False):
    """SPEC.md's planar two-link arm in a vertical plane, gravity ``g0`` along -y.

    Link lengths ``l1, l2`` [m], centres of mass at ``lc1, lc2`` [m] from joints 1 and 2 along
    each link, masses ``m1, m2`` [kg], inertias ``I1, I2`` [kg m^2] about the axis out of the
    plane through each centre of mass. Defaults: unit links as uniform rods of 1 kg. The arm
    moves in the x-y plane (joint axes along z, angles from the x axis). The end-effector
    frame is at the tip of link 2. Source: the textbook two-link arm (Spong, Hutchinson and
    Vidyasagar, *Robot Modeling and Control*, 2nd ed., section 6.4), as in SPEC.md.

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
                         source="SPEC.md / Spong, Hutchinson, Vidyasagar (2020), sec. 6.4")


def planar3r(l1=1.0, l2=1.0, l3=0.5, m1=1.0, m2=1.0, m3=0.5, g0=9.81):
    """A planar three-link arm in a vertical plane, gravity along -y, uniform rods.

    Link lengths ``l1, l2, l3`` [m] and masses ``m1, m2, m3`` [kg], each link a uniform rod
    (centre of mass at mid-length, ``I = m l^2 / 12``). The end-effector frame is at the tip
    of link 3, its x axis along the link, so its orientation angle is ``q1 + q2 + q3``.
    Source: the planar 3R arm of Siciliano et al., *Robotics: Modelling, Planning and
    Control* (2009), section 2.9.1, with rod inertias.
    """
    rows = [
        DHRow(a=l, name=f"q{i + 1}", link_name=f"link{i + 1}", mass=m, com=(-l / 2, 0, 0),
              inertia=_rod(np.array, m * l * l / 12.0))
        for i, (l, m) in enumerate(((l1, m1), (l2, m2), (l3, m3)))
    ]
    return robot_from_dh(rows, name="planar3r", gravity=(0.0, -g0, 0.0),
                         source="Siciliano et al. (2009), sec. 2.9.1; uniform rods")
