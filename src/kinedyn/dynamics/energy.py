"""Kinetic and potential energy of the chain."""
from __future__ import annotations

import numpy as np

from kinedyn.compiled import compiled
from kinedyn.dynamics import _kernels as K
from kinedyn.dynamics._common import F64, FAST, ND, arrays, broadcast, culprit, fast
from kinedyn.dynamics._common import armature as _armature

_kinetic_one = K.kinetic_one
_potential_one = K.potential_one

__all__ = ["kinetic_energy", "potential_energy"]

_NAMES = ("q", "qd")


def kinetic_energy(robot, q, qd, *, armature: bool = False):
    """``K = 1/2 qd^T M(q) qd = sum_i (1/2 m_i |v_ci|^2 + 1/2 w_i^T I_ci w_i)`` [J].

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` [rad or m]; qd: ``(..., n)`` [rad/s or m/s], broadcast together.
        armature: add the rotors' ``1/2 armature_i qd_i^2``.

    Returns:
        ``(...)``: a float for a single configuration, else an array of the batch shape.
    """
    c = robot._cache.get("compiled") or compiled(robot)
    n = c.n
    if (not armature and type(q) is ND and type(qd) is ND and q.dtype is F64
            and qd.dtype is F64 and q.ndim == 1 and qd.ndim == 1 and len(q) == n
            and len(qd) == n and q.strides[0] == 8 and qd.strides[0] == 8):
        out = np.empty(1)
        fn = FAST.get(_kinetic_one) or fast(_kinetic_one, c.J, q, qd, out)
        if not fn(c.J, q, qd, out):
            raise culprit((q, qd), _NAMES)
        return float(out[0])
    xs = arrays(n, (q, qd), _NAMES)
    batch, (fq, fqd) = broadcast(xs, _NAMES)
    out = np.empty(fq.shape[0])
    ok = (K.kinetic_one(c.J, fq[0], fqd[0], out) if fq.shape[0] == 1
          else K.kinetic_many(c.J, fq, fqd, out))
    if not ok:
        raise culprit(xs, _NAMES)
    if armature:
        out += 0.5 * (fqd * fqd) @ _armature(c)
    return float(out[0]) if batch == () else out.reshape(batch)


def potential_energy(robot, q):
    """``P = -sum_i m_i g^T p_ci`` [J]: zero when every centre of mass is at the base origin
    (Pinocchio's convention), so that ``g(q) = dP/dq``.

    Args:
        robot: the :class:`~kinedyn.Robot` (its ``gravity`` is in the base frame).
        q: ``(..., n)`` [rad or m].

    Returns:
        ``(...)``: a float for a single configuration, else an array of the batch shape.

    >>> import kinedyn as kd
    >>> round(kd.potential_energy(kd.models.planar2r(), [np.pi / 2, 0.0]), 6)  # arm upright
    19.62
    """
    c = robot._cache.get("compiled") or compiled(robot)
    n = c.n
    if type(q) is ND and q.dtype is F64 and q.ndim == 1 and len(q) == n and q.strides[0] == 8:
        out = np.empty(1)
        fn = FAST.get(_potential_one) or fast(_potential_one, c.J, c.G, q, out)
        if not fn(c.J, c.G, q, out):
            raise culprit((q,), ("q",))
        return float(out[0])
    (q,) = arrays(n, (q,), ("q",))
    fq = q.reshape(-1, c.n)
    out = np.empty(fq.shape[0])
    ok = (K.potential_one(c.J, c.G, fq[0], out) if fq.shape[0] == 1
          else K.potential_many(c.J, c.G, fq, out))
    if not ok:
        raise culprit((q,), ("q",))
    return float(out[0]) if q.ndim == 1 else out.reshape(q.shape[:-1])
