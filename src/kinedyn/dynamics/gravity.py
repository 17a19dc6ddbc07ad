"""The generalized gravity forces ``g(q) = dP/dq``."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from kinedyn._call import numeric
from kinedyn.dynamics import _kernels as K

__all__ = ["gravity_vector"]


@numeric(K.gravity_ws, "(n,)")
def gravity_vector(robot, q: ArrayLike, *, out=None) -> np.ndarray:
    """The gravity torques ``g(q)``: the torques that hold the robot still at ``q``.

    Args:
        robot: the :class:`~kinedyn.Robot` (its ``gravity`` is in the base frame).
        q: ``(..., n)`` joint positions [rad or m].
        out: optional ``(..., n)`` float64 array to write into.

    Returns:
        ``(..., n)`` [N m or N].

    >>> import kinedyn as kd
    >>> kd.gravity_vector(kd.models.planar2r(), [0.0, 0.0]).round(6)
    array([19.62 ,  4.905])
    """
