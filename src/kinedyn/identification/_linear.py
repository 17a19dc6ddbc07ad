"""The regressors identification stands on, with the extended parameter vector's layout.

Identification works on ``theta_ext = [θ (10 n), armature (n)?, viscous (n)?, Coulomb (n)?]``,
the order of :func:`kinedyn.regressor`'s optional columns.
"""
from __future__ import annotations

import numpy as np

from kinedyn._call import broadcast
from kinedyn._validate import joint_array
from kinedyn.errors import ShapeError
from kinedyn.dynamics.regressor import (kinetic_energy_regressor, motor_parameters,
                                        potential_energy_regressor, regressor)

_LINK = ("m", "MX", "MY", "MZ", "XX", "XY", "YY", "XZ", "YZ", "ZZ")


def parameter_names(n: int, armature: bool = False, friction: bool = False) -> tuple[str, ...]:
    """Names of the extended parameters: per link ``m MX MY MZ XX XY YY XZ YZ ZZ`` with the
    link number (1-based; ``MX = m cx``, inertia about the link frame origin), then ``Ia``
    (armature), ``Fv`` (viscous) and ``Fc`` (Coulomb) per joint."""
    names = [f"{p}{i + 1}" for i in range(n) for p in _LINK]
    if armature:
        names += [f"Ia{i + 1}" for i in range(n)]
    if friction:
        names += [f"Fv{i + 1}" for i in range(n)] + [f"Fc{i + 1}" for i in range(n)]
    return tuple(names)


def extended_parameters(robot, armature: bool = False, friction: bool = False) -> np.ndarray:
    """The robot's own extended parameter vector (the truth in a simulated experiment)."""
    return np.concatenate([robot.inertial_parameters(),
                           motor_parameters(robot, armature=armature, friction=friction)])


def full_regressor(robot, q, qd, qdd, armature: bool = False,
                   friction: bool = False) -> np.ndarray:
    """``(N, n, p)`` regressor over flat ``(N, n)`` samples, extended columns included."""
    return regressor(robot, q, qd, qdd, armature=armature, friction=friction)


def energy_regressor(robot, q, qd) -> np.ndarray:
    """``(N, 10 n)`` regressor of ``H = K + P`` over flat ``(N, n)`` samples."""
    return kinetic_energy_regressor(robot, q, qd) + potential_energy_regressor(robot, q)


def samples(robot, names, *xs, measured=()):
    """Validated ``(N, n)`` float arrays of the given ``(..., n)`` arguments, broadcast.

    The arguments named in ``measured`` (the torques) are data, one row per sample: they
    must already have the batch shape of all the arguments broadcast, as broadcasting one
    torque over many motions would invent measurements (ShapeError naming it)."""
    ys = [joint_array(x, robot.n, name) for x, name in zip(xs, names)]
    shape, flat = broadcast(ys, names)
    for y, name in zip(ys, names):
        if name in measured and y.shape[:-1] != shape:
            raise ShapeError(name, f"{shape + (robot.n,)}", y.shape,
                             f"one measured {name} per sample, the shape of the motions "
                             f"({', '.join(k for k in names if k not in measured)}) "
                             f"broadcast; {name} is not broadcast")
    for x, name in zip(flat, names):
        if not np.all(np.isfinite(x)):
            from kinedyn._validate import not_finite
            raise not_finite(name, x)
    return flat
