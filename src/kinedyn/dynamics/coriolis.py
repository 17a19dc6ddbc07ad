"""The Coriolis and centrifugal matrix ``C(q, qd)``, Christoffel choice, by a recursion."""
from __future__ import annotations

import numpy as np

from kinedyn.compiled import compiled
from kinedyn.dynamics import _kernels as K
from kinedyn.dynamics._common import F64, FAST, ND, arrays, broadcast, culprit, fast

_coriolis_one = K.coriolis_one

__all__ = ["coriolis_matrix"]

_NAMES = ("q", "qd")


def coriolis_matrix(robot, q, qd) -> np.ndarray:
    """The Coriolis matrix built from the Christoffel symbols of ``M``:
    ``C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i``.

    It is the choice for which ``Mdot - 2 C`` is skew-symmetric (``Mdot = C + C^T``), and
    ``C qd = rnea(q, qd, 0) - g(q)``. Computed in O(n^2) by a recursion over composite
    bodies (see :func:`kinedyn.dynamics._kernels.coriolis_ws`): no finite differences and
    no repeated RNEA calls.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s]; broadcast with ``q``.

    Returns:
        ``(..., n, n)`` [N m s/rad, ...], so that ``C @ qd`` is a torque.

    >>> import kinedyn as kd
    >>> kd.coriolis_matrix(kd.models.planar2r(), [0.0, np.pi / 2], [1.0, 0.0]).round(6) + 0.0
    array([[ 0. , -0.5],
           [ 0.5,  0. ]])
    """
    c = robot._cache.get("compiled") or compiled(robot)
    n = c.n
    if (type(q) is ND and type(qd) is ND and q.dtype is F64 and qd.dtype is F64
            and q.ndim == 1 and qd.ndim == 1 and len(q) == n and len(qd) == n
            and q.strides[0] == 8 and qd.strides[0] == 8):
        out = np.empty((n, n))
        fn = FAST.get(_coriolis_one) or fast(_coriolis_one, c.J, q, qd, out)
        if not fn(c.J, q, qd, out):
            raise culprit((q, qd), _NAMES)
        return out
    xs = arrays(n, (q, qd), _NAMES)
    batch, (fq, fqd) = broadcast(xs, _NAMES)
    out = np.empty((fq.shape[0], n, n))
    ok = (K.coriolis_one(c.J, fq[0], fqd[0], out[0]) if batch == ()
          else K.coriolis_many(c.J, fq, fqd, out))
    if not ok:
        raise culprit(xs, _NAMES)
    return out.reshape(batch + (n, n))
