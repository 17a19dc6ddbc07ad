"""Forward dynamics by the articulated-body algorithm (O(n), no matrix inverse)."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from kinedyn._call import numeric
from kinedyn.dynamics import _kernels as K
from kinedyn.errors import ModelError

__all__ = ["forward_dynamics"]


def _singular(robot, status: int, q) -> Exception:
    joint = robot.joints[status - 1].name
    return ModelError(f"robot {robot.name!r}: no inertia moves with joint {joint!r} at "
                      f"q = {np.round(q, 6).tolist()}, so the mass matrix is singular and "
                      "forward dynamics is undefined (a massless end of the chain?)", joint, q)


@numeric(K.aba_ws, "(n,)", flags={"armature": K.ARMATURE, "friction": K.FRICTION},
         failure=_singular)
def forward_dynamics(robot, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, *,
                     armature: bool = False, friction: bool = False, out=None) -> np.ndarray:
    """Joint accelerations ``qdd = M^-1 (tau - C qd - g)`` by Featherstone's ABA.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s].
        tau: ``(..., n)`` joint torques [N m] or forces [N]; the three broadcast.
        armature: include each joint's reflected rotor inertia (as ``M_ii + armature``).
        friction: subtract viscous and Coulomb friction
            ``damping * qd + friction * sign(qd)`` from ``tau``.
        out: optional ``(..., n)`` float64 array to write into.

    Returns:
        ``(..., n)`` [rad/s^2 or m/s^2]. It inverts :func:`~kinedyn.rnea` with the same flags.
        A singular mass matrix (no mass moves with some joint) is a ModelError naming it.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> kd.forward_dynamics(arm, [0.0, 0.0], [0.0, 0.0], [19.62, 4.905]).round(9) + 0.0
    array([0., 0.])
    """
