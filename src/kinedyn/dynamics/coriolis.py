"""The Coriolis and centrifugal matrix ``C(q, qd)``, Christoffel choice, by a recursion."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from kinedyn._call import numeric
from kinedyn.dynamics import _kernels as K

__all__ = ["coriolis_matrix"]


@numeric(K.coriolis_ws, "(n, n)")
def coriolis_matrix(robot, q: ArrayLike, qd: ArrayLike, *, out=None) -> np.ndarray:
    """The Coriolis matrix built from the Christoffel symbols of ``M``:
    ``C_kj = sum_i 1/2 (dM_kj/dq_i + dM_ki/dq_j - dM_ij/dq_k) qd_i``.

    It is the choice for which ``Mdot - 2 C`` is skew-symmetric (``Mdot = C + C^T``), and
    ``C qd = rnea(q, qd, 0) - g(q)``. Computed in O(n^2) by a recursion over composite
    bodies (see :func:`kinedyn.dynamics._kernels.coriolis`): no finite differences and
    no repeated RNEA calls.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s]; broadcast with ``q``.
        out: optional ``(..., n, n)`` float64 array to write into.

    Returns:
        ``(..., n, n)`` [N m s/rad, ...], so that ``C @ qd`` is a torque.

    >>> import kinedyn as kd
    >>> kd.coriolis_matrix(kd.models.planar2r(), [0.0, np.pi / 2], [1.0, 0.0]).round(6) + 0.0
    array([[ 0. , -0.5],
           [ 0.5,  0. ]])
    """
