"""Kinetic and potential energy of the chain."""
from __future__ import annotations

import numpy as np  # noqa: F401  (the doctests use it)
from numpy.typing import ArrayLike

from kinedyn._call import numeric
from kinedyn.dynamics import _kernels as K

__all__ = ["kinetic_energy", "potential_energy"]


@numeric(K.kinetic_ws, "(1,)", flags={"armature": K.ARMATURE}, scalar=True)
def kinetic_energy(robot, q: ArrayLike, qd: ArrayLike, *, armature: bool = False, out=None):
    """``K = 1/2 qd^T M(q) qd = sum_i (1/2 m_i |v_ci|^2 + 1/2 w_i^T I_ci w_i)`` [J].

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` [rad or m]; qd: ``(..., n)`` [rad/s or m/s], broadcast together.
        armature: add the rotors' ``1/2 armature_i qd_i^2``.
        out: optional float64 array of the batch shape to write into.

    Returns:
        ``(...)``: a float for a single configuration, else an array of the batch shape.
    """


@numeric(K.potential_ws, "(1,)", scalar=True)
def potential_energy(robot, q: ArrayLike, *, out=None):
    """``P = -sum_i m_i g^T p_ci`` [J]: zero when every centre of mass is at the base origin
    (Pinocchio's convention), so that ``g(q) = dP/dq``.

    Args:
        robot: the :class:`~kinedyn.Robot` (its ``gravity`` is in the base frame).
        q: ``(..., n)`` [rad or m].
        out: optional float64 array of the batch shape to write into.

    Returns:
        ``(...)``: a float for a single configuration, else an array of the batch shape.

    >>> import kinedyn as kd
    >>> round(kd.potential_energy(kd.models.planar2r(), [np.pi / 2, 0.0]), 6)  # arm upright
    19.62
    """
