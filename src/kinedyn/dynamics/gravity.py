"""The generalized gravity forces ``g(q) = dP/dq``."""
from __future__ import annotations

import numpy as np

from kinedyn.compiled import compiled
from kinedyn.dynamics import _kernels as K
from kinedyn.dynamics._common import F64, FAST, ND, arrays, culprit, fast

_gravity_one = K.gravity_one

__all__ = ["gravity_vector"]


def gravity_vector(robot, q) -> np.ndarray:
    """The gravity torques ``g(q)``: the torques that hold the robot still at ``q``.

    Args:
        robot: the :class:`~kinedyn.Robot` (its ``gravity`` is in the base frame).
        q: ``(..., n)`` joint positions [rad or m].

    Returns:
        ``(..., n)`` [N m or N].

    >>> import kinedyn as kd
    >>> kd.gravity_vector(kd.models.planar2r(), [0.0, 0.0]).round(6)
    array([19.62 ,  4.905])
    """
    c = robot._cache.get("compiled") or compiled(robot)
    n = c.n
    if type(q) is ND and q.dtype is F64 and q.ndim == 1 and len(q) == n and q.strides[0] == 8:
        out = np.empty(n)
        fn = FAST.get(_gravity_one) or fast(_gravity_one, c.J, c.G, q, out)
        if fn(c.J, c.G, q, out):
            return out
        raise culprit((q,), ("q",))
    (q,) = arrays(n, (q,), ("q",))
    out = np.empty(q.shape)
    ok = (K.gravity_one(c.J, c.G, q, out) if q.ndim == 1
          else K.gravity_many(c.J, c.G, q.reshape(-1, n), out.reshape(-1, n)))
    if not ok:
        raise culprit((q,), ("q",))
    return out
