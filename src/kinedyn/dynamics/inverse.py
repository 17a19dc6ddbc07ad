"""Inverse dynamics by the recursive Newton-Euler algorithm (O(n))."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from kinedyn._call import numeric
from kinedyn.dynamics import _kernels as K

__all__ = ["rnea"]


@numeric(K.rnea_ws, "(n,)", flags={"armature": K.ARMATURE, "friction": K.FRICTION})
def rnea(robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, armature: bool = False,
         friction: bool = False, out=None) -> np.ndarray:
    """Joint torques ``tau = M(q) qdd + C(q, qd) qd + g(q)`` by recursive Newton-Euler.

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s].
        qdd: ``(..., n)`` joint accelerations [rad/s^2 or m/s^2]; the three broadcast.
        armature: add each joint's reflected rotor inertia: ``+ armature * qdd``.
        friction: add viscous and Coulomb friction: ``+ damping * qd + friction * sign(qd)``.
        out: optional ``(..., n)`` float64 array to write into (returned).

    Returns:
        ``(..., n)`` joint torques [N m] or forces [N]. Rigid-body terms only by default.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> kd.rnea(arm, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]).round(6)   # holding it horizontal
    array([19.62 ,  4.905])
    """
