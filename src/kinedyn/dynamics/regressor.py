"""Linearity in the dynamic parameters: the regressors ``Y`` with ``tau = Y theta``.

``theta`` is :meth:`~kinedyn.Robot.inertial_parameters`: per link
``[m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` with the inertia about the link frame
origin in link axes (Pinocchio's order), so ``Y`` has ``10 n`` rigid-body columns. With
``armature=True`` or ``friction=True`` the motor parameters follow, in this order: the
reflected rotor inertias (``n`` columns), then the viscous and the Coulomb coefficients
(``n`` columns each); :func:`motor_parameters` gives the matching vector.
"""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from kinedyn._call import numeric
from kinedyn.compiled import C_ARMATURE, C_DAMPING, C_FRICTION, compiled
from kinedyn.dynamics import _regressor_kernels as K
from kinedyn.dynamics._kernels import ARMATURE, FRICTION

__all__ = ["regressor", "kinetic_energy_regressor", "potential_energy_regressor",
           "motor_parameters"]

def _columns(flags: int) -> str:
    """Per-configuration shape of ``Y`` for the given flags, as an expression in ``n``."""
    return f"(n, {10 + (1 if flags & ARMATURE else 0) + (2 if flags & FRICTION else 0)} * n)"


# One generated wrapper per column layout (the output shape depends on the flags).
_PLAIN = {}
for _f in (0, ARMATURE, FRICTION, ARMATURE | FRICTION):
    @numeric(K.regressor_ws, _columns(_f), flags={"slotine_li": K.SLOTINE}, fixed=_f)
    def _plain(robot, q, qd, qdd, v, *, slotine_li=False, out=None):
        pass

    _PLAIN[_f] = _plain
del _f, _plain


def regressor(robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *, v: ArrayLike = None,
              armature: bool = False, friction: bool = False, out=None) -> np.ndarray:
    """The joint-torque regressor ``Y(q, qd, qdd)`` with ``Y @ theta == rnea(q, qd, qdd)``.

    With ``v`` it is the Slotine-Li regressor ``Y(q, qd, v, a)`` of adaptive control, with
    ``a = qdd``: ``Y theta = M(q) a + C(q, qd) v + g(q)`` for the Christoffel ``C`` (the one
    of :func:`~kinedyn.coriolis_matrix`); ``v = qd`` gives the plain regressor again.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s].
        qdd: ``(..., n)`` joint accelerations (the reference acceleration ``a`` with ``v``).
        v: ``(..., n)`` reference velocity of the Slotine-Li form, or None.
        armature: append ``n`` columns for the rotor inertias (``qdd_i`` in row ``i``).
        friction: append ``2 n`` columns, viscous (``qd_i``) then Coulomb (``sign qd_i``).
        out: optional float64 array of the result's shape to write into.

    Returns:
        ``(..., n, 10 n [+ n] [+ 2 n])``; all arguments broadcast.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> q, qd, qdd = [0.3, -0.5], [0.2, 0.1], [1.0, -2.0]
    >>> Y = kd.regressor(arm, q, qd, qdd)
    >>> Y.shape
    (2, 20)
    >>> bool(np.allclose(Y @ arm.inertial_parameters(), kd.rnea(arm, q, qd, qdd)))
    True
    """
    fn = _PLAIN[(ARMATURE if armature else 0) | (FRICTION if friction else 0)]
    if v is None:
        return fn(robot, q, qd, qdd, qd, out=out)
    return fn(robot, q, qd, qdd, v, slotine_li=True, out=out)


@numeric(K.kinetic_regressor_ws, "(10 * n,)")
def kinetic_energy_regressor(robot, q: ArrayLike, qd: ArrayLike, *, out=None) -> np.ndarray:
    """``y_K(q, qd)`` ``(..., 10 n)`` with ``y_K @ theta`` the kinetic energy [J].

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> y = kd.kinetic_energy_regressor(arm, [0.3, -0.5], [0.2, 0.1])
    >>> bool(np.isclose(y @ arm.inertial_parameters(),
    ...                 kd.kinetic_energy(arm, [0.3, -0.5], [0.2, 0.1])))
    True
    """


@numeric(K.potential_regressor_ws, "(10 * n,)")
def potential_energy_regressor(robot, q: ArrayLike, *, out=None) -> np.ndarray:
    """``y_P(q)`` ``(..., 10 n)`` with ``y_P @ theta`` the potential energy [J]
    (:func:`~kinedyn.potential_energy`'s zero: every centre of mass at the base origin)."""


def motor_parameters(robot, *, armature: bool = False, friction: bool = False) -> np.ndarray:
    """The motor parameters matching the extra columns of :func:`regressor` with the same
    flags: rotor inertias, then viscous and Coulomb coefficients, ``(n,)`` each."""
    c = compiled(robot)
    parts = []
    if armature:
        parts.append(c.J[:, C_ARMATURE])
    if friction:
        parts += [c.J[:, C_DAMPING], c.J[:, C_FRICTION]]
    return np.concatenate(parts) if parts else np.zeros(0)
