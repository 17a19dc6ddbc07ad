"""The joint-space mass matrix by the composite-rigid-body algorithm."""
from __future__ import annotations

import numpy as np

from kinedyn.compiled import compiled
from kinedyn.dynamics import _kernels as K
from kinedyn.dynamics._common import F64, FAST, ND, arrays, culprit, fast

_crba_one = K.crba_one
ARMATURE = K.ARMATURE

__all__ = ["mass_matrix"]


def mass_matrix(robot, q, *, armature: bool = False) -> np.ndarray:
    """The mass (inertia) matrix ``M(q)``, full and symmetric, by the CRBA.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        armature: add each joint's reflected rotor inertia ``G^2 J_m`` to ``M_ii``.

    Returns:
        ``(..., n, n)`` [kg m^2, kg m or kg].

    >>> import kinedyn as kd
    >>> kd.mass_matrix(kd.models.planar2r(), [0.0, 0.0]).round(6)
    array([[2.666667, 0.833333],
           [0.833333, 0.333333]])
    """
    c = robot._cache.get("compiled") or compiled(robot)
    n = c.n
    if type(q) is ND and q.dtype is F64 and q.ndim == 1 and len(q) == n and q.strides[0] == 8:
        out = np.empty((n, n))
        flags = ARMATURE if armature else 0
        fn = FAST.get(_crba_one) or fast(_crba_one, c.J, q, flags, out)
        if fn(c.J, q, flags, out):
            return out
        raise culprit((q,), ("q",))
    (q,) = arrays(n, (q,), ("q",))
    out = np.empty(q.shape[:-1] + (n, n))
    ok = (K.crba_one(c.J, q, ARMATURE if armature else 0, out) if q.ndim == 1
          else K.crba_many(c.J, q.reshape(-1, n), ARMATURE if armature else 0,
                           out.reshape(-1, n, n)))
    if not ok:
        raise culprit((q,), ("q",))
    return out
