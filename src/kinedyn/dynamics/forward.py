"""Forward dynamics by the articulated-body algorithm (O(n), no matrix inverse)."""
from __future__ import annotations

import numpy as np

from kinedyn.compiled import compiled
from kinedyn.dynamics import _kernels as K
from kinedyn.dynamics._common import F64, FAST, ND, arrays, broadcast, culprit, fast
from kinedyn.errors import ModelError

_aba_one = K.aba_one
ARMATURE, FRICTION = K.ARMATURE, K.FRICTION

__all__ = ["forward_dynamics"]

_NAMES = ("q", "qd", "tau")


def forward_dynamics(robot, q, qd, tau, *, armature: bool = False,
                     friction: bool = False) -> np.ndarray:
    """Joint accelerations ``qdd = M^-1 (tau - C qd - g)`` by Featherstone's ABA.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s].
        tau: ``(..., n)`` joint torques [N m] or forces [N]; the three broadcast.
        armature: include each joint's reflected rotor inertia (as ``M_ii + armature``).
        friction: subtract viscous and Coulomb friction
            ``damping * qd + friction * sign(qd)`` from ``tau``.

    Returns:
        ``(..., n)`` [rad/s^2 or m/s^2]. It inverts :func:`~kinedyn.rnea` with the same flags.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> kd.forward_dynamics(arm, [0.0, 0.0], [0.0, 0.0], [19.62, 4.905]).round(9) + 0.0
    array([0., 0.])
    """
    c = robot._cache.get("compiled") or compiled(robot)
    n = c.n
    flags = (ARMATURE if armature else 0) | (FRICTION if friction else 0)
    if (type(q) is ND and type(qd) is ND and type(tau) is ND
            and q.dtype is F64 and qd.dtype is F64 and tau.dtype is F64 and q.ndim == 1
            and qd.ndim == 1 and tau.ndim == 1 and len(q) == n and len(qd) == n
            and len(tau) == n and q.strides[0] == 8 and qd.strides[0] == 8
            and tau.strides[0] == 8):
        out = np.empty(n)
        fn = FAST.get(_aba_one) or fast(_aba_one, c.J, c.G, q, qd, tau, flags, out)
        status = fn(c.J, c.G, q, qd, tau, flags, out)
        if status:
            raise _failure(robot, status, (q, qd, tau), q)
        return out
    xs = arrays(n, (q, qd, tau), _NAMES)
    batch, (fq, fqd, ftau) = broadcast(xs, _NAMES)
    out = np.empty(fq.shape)
    if batch == ():
        status = K.aba_one(c.J, c.G, fq[0], fqd[0], ftau[0], flags, out[0])
        if status:
            raise _failure(robot, status, xs, fq[0])
    else:
        status = K.aba_many(c.J, c.G, fq, fqd, ftau, flags, out)
        if status < 0:
            raise culprit(xs, _NAMES)
        for k in range(fq.shape[0] if status else 0):  # find the first singular one
            status = K.aba_one(c.J, c.G, fq[k], fqd[k], ftau[k], flags, np.empty(n))
            if status:
                raise _failure(robot, status, xs, fq[k])
    return out.reshape(batch + (n,))


def _failure(robot, status: int, xs, q) -> Exception:
    if status < 0:
        return culprit(xs, _NAMES)
    joint = robot.joints[status - 1].name
    return ModelError(f"robot {robot.name!r}: no inertia moves with joint {joint!r} at "
                      f"q = {np.round(q, 6).tolist()}, so the mass matrix is singular and "
                      "forward dynamics is undefined (a massless end of the chain?)", joint, q)
