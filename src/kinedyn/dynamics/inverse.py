"""Inverse dynamics by the recursive Newton-Euler algorithm (O(n))."""
from __future__ import annotations

import numpy as np

from kinedyn.compiled import compiled
from kinedyn.dynamics import _kernels as K
from kinedyn.dynamics._common import F64, FAST, ND, arrays, broadcast, culprit, fast

_rnea_one = K.rnea_one
ARMATURE, FRICTION = K.ARMATURE, K.FRICTION

__all__ = ["rnea"]

_NAMES = ("q", "qd", "qdd")


def rnea(robot, q, qd, qdd, *, armature: bool = False, friction: bool = False) -> np.ndarray:
    """Joint torques ``tau = M(q) qdd + C(q, qd) qd + g(q)`` by recursive Newton-Euler.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s].
        qdd: ``(..., n)`` joint accelerations [rad/s^2 or m/s^2]; the three broadcast.
        armature: add each joint's reflected rotor inertia: ``+ armature * qdd``.
        friction: add viscous and Coulomb friction: ``+ damping * qd + friction * sign(qd)``.

    Returns:
        ``(..., n)`` joint torques [N m] or forces [N]. Rigid-body terms only by default.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> kd.rnea(arm, [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]).round(6)   # holding it horizontal
    array([19.62 ,  4.905])
    """
    c = robot._cache.get("compiled") or compiled(robot)
    n = c.n
    flags = (ARMATURE if armature else 0) | (FRICTION if friction else 0)
    if (type(q) is ND and type(qd) is ND and type(qdd) is ND and q.dtype is F64
            and qd.dtype is F64 and qdd.dtype is F64 and q.ndim == 1 and qd.ndim == 1
            and qdd.ndim == 1 and len(q) == n and len(qd) == n and len(qdd) == n
            and q.strides[0] == 8 and qd.strides[0] == 8 and qdd.strides[0] == 8):
        out = np.empty(n)
        fn = FAST.get(_rnea_one) or fast(_rnea_one, c.J, c.G, q, qd, qdd, flags, out)
        if not fn(c.J, c.G, q, qd, qdd, flags, out):
            raise culprit((q, qd, qdd), _NAMES)
    else:
        xs = arrays(n, (q, qd, qdd), _NAMES)
        q, qd, qdd = xs
        batch, (fq, fqd, fqdd) = broadcast(xs, _NAMES)
        out = np.empty(fq.shape)
        kernel = K.rnea_one if batch == () else K.rnea_many
        if batch == ():
            fq, fqd, fqdd, out = fq[0], fqd[0], fqdd[0], out[0]
        if not kernel(c.J, c.G, fq, fqd, fqdd, flags, out):
            raise culprit(xs, _NAMES)
        out = out.reshape(batch + (n,))
    return out
