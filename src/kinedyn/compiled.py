"""The packed, read-only arrays that the compiled kernels consume.

This is the one place that knows their layout. A robot is packed once, on first use, and the
result cached on the (immutable) Robot.

``J`` has one row per joint ``i`` (float64, shape ``(n, NJ)``):

====== =========================================================================
cols   meaning
====== =========================================================================
0:9    ``R_origin`` row-major: rotation of link frame ``i`` in frame ``i-1`` at q = 0
9:12   ``p_origin`` [m]: its position
12:15  unit joint axis, in link frame ``i``
15:18  a point of a revolute or helical axis [m], in link frame ``i`` (0 for prismatic
       joints)
18     kind: ``REVOLUTE`` (0.0), ``PRISMATIC`` (1.0) or ``HELICAL`` (2.0)
19:29  inertial parameters of link ``i``, ``[m, mc(3), Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``,
       inertia about the link frame origin, in link axes
29     armature (reflected rotor inertia)
30     viscous friction coefficient
31     Coulomb friction
32     pitch [m/rad] of a helical joint (0 for the other kinds)
33     gear: the joint's motion per unit of q (1 unless the model says otherwise)
====== =========================================================================

``G`` (float64, shape ``(NG,)``): ``0:3`` gravity in the base frame, ``3:12`` the tool
rotation (row-major) in the last link frame, ``12:15`` the tool position.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinedyn.errors import ModelError

__all__ = ["CompiledRobot", "compiled", "REVOLUTE", "PRISMATIC", "HELICAL"]

# Column offsets; numba reads module-level ints as compile-time constants.
C_R = 0
C_P = 9
C_AXIS = 12
C_POINT = 15
C_KIND = 18
C_INERTIA = 19
C_ARMATURE = 29
C_DAMPING = 30
C_FRICTION = 31
C_PITCH = 32
C_GEAR = 33
NJ = 34

G_GRAVITY = 0
G_TOOL_R = 3
G_TOOL_P = 12
NG = 15

REVOLUTE = 0.0
PRISMATIC = 1.0
HELICAL = 2.0


@dataclass(frozen=True)
class CompiledRobot:
    """The packed arrays of one robot (read-only). ``n`` joints."""

    n: int
    J: np.ndarray
    G: np.ndarray


def compiled(robot) -> CompiledRobot:
    """The packed arrays of ``robot``, built once and cached on it."""
    c = robot._cache.get("compiled")
    if c is None:
        c = _pack(robot)
        robot._cache["compiled"] = c
    return c


def _pack(robot) -> CompiledRobot:
    if robot.is_symbolic:
        raise ModelError(f"robot {robot.name!r} has symbolic parameters; numeric algorithms "
                         "need numbers (use kinedyn.symbolic, or substitute values first)",
                         robot.name)
    n = robot.n
    J = np.zeros((n, NJ))
    for i, (joint, link) in enumerate(zip(robot.joints, robot.links)):
        J[i, C_R:C_R + 9] = joint.origin[:3, :3].ravel()
        J[i, C_P:C_P + 3] = joint.origin[:3, 3]
        J[i, C_AXIS:C_AXIS + 3] = joint.axis
        if joint.kind == "revolute":
            J[i, C_POINT:C_POINT + 3] = joint.point
            J[i, C_KIND] = REVOLUTE
        elif joint.kind == "helical":
            J[i, C_POINT:C_POINT + 3] = joint.point
            J[i, C_KIND] = HELICAL
            J[i, C_PITCH] = joint.pitch
        else:
            J[i, C_KIND] = PRISMATIC
        J[i, C_INERTIA:C_INERTIA + 10] = link.parameters()
        J[i, C_ARMATURE] = joint.armature
        J[i, C_DAMPING] = joint.damping
        J[i, C_FRICTION] = joint.friction
        J[i, C_GEAR] = joint.gear
    G = np.zeros(NG)
    G[G_GRAVITY:G_GRAVITY + 3] = robot.gravity
    G[G_TOOL_R:G_TOOL_R + 9] = robot.tool[:3, :3].ravel()
    G[G_TOOL_P:G_TOOL_P + 3] = robot.tool[:3, 3]
    J.setflags(write=False)
    G.setflags(write=False)
    return CompiledRobot(n, J, G)
