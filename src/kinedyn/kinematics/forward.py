"""Forward kinematics and Jacobians: lean wrappers over the compiled kernels."""
from __future__ import annotations

import numpy as np

from kinedyn._fastcall import FAST, fast
from kinedyn._validate import batch_pair, joint_array, not_finite
from kinedyn.compiled import compiled
from kinedyn.errors import ShapeError
from kinedyn.kinematics import _kernels as K

__all__ = ["fk", "link_poses", "jacobian", "jacobian_dot_qd"]

_F8 = np.dtype(np.float64)


def _canonical(q, n: int) -> bool:
    """True for the common single-configuration call: a contiguous float64 array (n,)."""
    return type(q) is np.ndarray and q.dtype == _F8 and q.shape == (n,) and q.strides == (8,)


def _finite(x: np.ndarray, name: str) -> np.ndarray:
    if not K.all_finite(x):
        raise not_finite(name, x)
    return x


def _q(robot, q, name="q"):
    c = compiled(robot)
    return c, _finite(joint_array(q, c.n, name), name)


def fk(robot, q) -> np.ndarray:
    """End-effector pose ``X_BE`` in the base frame.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].

    Returns:
        ``(..., 4, 4)`` homogeneous poses.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r(l1=1.0, l2=0.5)
    >>> kd.fk(arm, [0.0, np.pi / 2])[:3, 3].round(12)
    array([1. , 0.5, 0. ])
    """
    c = robot._cache.get("compiled") or compiled(robot)
    if not _canonical(q, c.n):
        q = joint_array(q, c.n, "q")
    if q.ndim == 1:  # the kernel checks finiteness itself
        out = np.empty((4, 4))
        fn = FAST.get(K.fk_one) or fast(K.fk_one, c.J, c.G, q, out)
        if fn(c.J, c.G, q, out):
            return out
        raise not_finite("q", q)
    flat = _finite(q, "q").reshape(-1, c.n)
    out = np.empty((flat.shape[0], 4, 4))
    K.fk_many(c.J, c.G, flat, out)
    return out.reshape(q.shape[:-1] + (4, 4))


def link_poses(robot, q) -> np.ndarray:
    """Poses of the base and of every link frame, in the base frame.

    Args:
        q: ``(..., n)`` joint positions [rad or m].

    Returns:
        ``(..., n + 1, 4, 4)``: index 0 is the base (identity), index ``i + 1`` link ``i``.
    """
    c, q = _q(robot, q)
    flat = q.reshape(-1, c.n)
    out = np.empty((flat.shape[0], c.n + 1, 4, 4))
    if flat.shape[0] == 1:
        K.link_poses_one(c.J, flat[0], out[0])
    else:
        K.link_poses_many(c.J, flat, out)
    return out.reshape(q.shape[:-1] + (c.n + 1, 4, 4))


def jacobian(robot, q, frame: str = "world") -> np.ndarray:
    """Geometric Jacobian of the end-effector frame origin, rows ``[v; w]``.

    ``J_BE_B`` for ``frame="world"`` (base axes), ``J_BE_E`` for ``frame="local"``
    (end-effector axes): ``[v; w] = J q_dot`` with ``v`` [m/s] the velocity of the
    end-effector origin and ``w`` [rad/s] its angular velocity.

    Args:
        q: ``(..., n)`` joint positions [rad or m].
        frame: ``"world"`` or ``"local"``.

    Returns:
        ``(..., 6, n)``.
    """
    if frame not in ("world", "local"):
        raise ShapeError("frame", "'world' or 'local'", frame, f"unknown frame {frame!r}")
    local = frame == "local"
    c = robot._cache.get("compiled") or compiled(robot)
    if not _canonical(q, c.n):
        q = joint_array(q, c.n, "q")
    if q.ndim == 1:  # the kernel checks finiteness itself
        out = np.empty((6, c.n))
        fn = FAST.get(K.jacobian_one) or fast(K.jacobian_one, c.J, c.G, q, local, out)
        if fn(c.J, c.G, q, local, out):
            return out
        raise not_finite("q", q)
    flat = _finite(q, "q").reshape(-1, c.n)
    out = np.empty((flat.shape[0], 6, c.n))
    K.jacobian_many(c.J, c.G, flat, local, out)
    return out.reshape(q.shape[:-1] + (6, c.n))


def jacobian_dot_qd(robot, q, qd) -> np.ndarray:
    """``J_dot(q, qd) @ qd`` for the world-frame Jacobian.

    The end-effector origin's acceleration ``[a; alpha]`` (classical, base axes) when
    ``qdd = 0``, so that ``[a; alpha] = J qdd + J_dot qd``.

    Args:
        q: ``(..., n)`` [rad or m]; qd: ``(..., n)`` [rad/s or m/s], broadcast together.

    Returns:
        ``(..., 6)``.
    """
    c, q = _q(robot, q)
    qd = _finite(joint_array(qd, c.n, "qd"), "qd")
    q, qd = batch_pair(q, qd, ("q", "qd"))
    if q.ndim == 1:
        out = np.empty(6)
        K.jacobian_dot_qd_one(c.J, c.G, q, qd, out)
        return out
    fq, fqd = q.reshape(-1, c.n), qd.reshape(-1, c.n)
    out = np.empty((fq.shape[0], 6))
    K.jacobian_dot_qd_many(c.J, c.G, fq, fqd, out)
    return out.reshape(q.shape[:-1] + (6,))
