"""The joint-space mass matrix by the composite-rigid-body algorithm."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from kinedyn._call import numeric
from kinedyn.dynamics import _kernels as K

__all__ = ["mass_matrix"]


@numeric(K.crba_ws, "(n, n)", flags={"armature": K.ARMATURE})
def mass_matrix(robot, q: ArrayLike, *, armature: bool = False, out=None) -> np.ndarray:
    """The mass (inertia) matrix ``M(q)``, full and symmetric, by the CRBA.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        armature: add each joint's reflected rotor inertia ``G^2 J_m`` to ``M_ii``.
        out: optional ``(..., n, n)`` float64 array to write into.

    Returns:
        ``(..., n, n)`` [kg m^2, kg m or kg].

    >>> import kinedyn as kd
    >>> kd.mass_matrix(kd.models.planar2r(), [0.0, 0.0]).round(6)
    array([[2.666667, 0.833333],
           [0.833333, 0.333333]])
    """
