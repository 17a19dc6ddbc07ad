"""The model the compiled kernels read, and the workspace they write: Pinocchio's
``Model`` and ``Data``.

This is the one place that knows their layout. A robot is packed once, on first use, into a
read-only :class:`Packed` (``robot.packed``); every algorithm kernel also takes a workspace,
a float64 buffer of :func:`workspace_size` ``(n)`` elements that its caller owns (one per
thread or per batch slice) and in which it keeps all of its scratch, so that no kernel
allocates. Each kernel names the columns it lays out there (``NW_RNEA`` and so on, at most
:data:`WS_COLS` per joint, plus :data:`WS_SQUARE` ``n`` for the few that need n x n
matrices: the Cholesky factor and the derivative blocks).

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
34     parent: the index of the body this joint's link hangs from (-1: the base); a
       chain has ``parent[i] = i - 1``
====== =========================================================================

``G`` (float64, shape ``(NG,)``): ``0:3`` gravity in the base frame, ``3:12`` the tool
rotation (row-major) in the last link frame, ``12:15`` the tool position.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinedyn.errors import ModelError

__all__ = ["Packed", "compiled", "workspace", "workspace_size", "REVOLUTE", "PRISMATIC",
           "HELICAL"]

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
C_PARENT = 34
NJ = 35

G_GRAVITY = 0
G_TOOL_R = 3
G_TOOL_P = 12
NG = 15

REVOLUTE = 0.0
PRISMATIC = 1.0
HELICAL = 2.0

# The workspace: per joint WS_COLS columns plus WS_SQUARE n (kinedyn.kernels' modules check
# at import that their layouts fit, and tests/test_workspace.py that they do not overlap
# what they read).
WS_COLS = 80
WS_SQUARE = 4


def workspace_size(n: int) -> int:
    """Elements of a workspace for a robot of ``n`` joints (float64)."""
    return n * (WS_COLS + WS_SQUARE * n + 1)


def workspace(n: int, rows: int = 0) -> np.ndarray:
    """A new workspace for ``n`` joints, ``(workspace_size(n),)``, or ``rows`` of them
    ``(rows, workspace_size(n))`` (one per thread of a batch). Its contents are scratch:
    every kernel writes what it reads."""
    return np.empty((rows, workspace_size(n)) if rows else workspace_size(n))


def fits(nw: int, square: int = 0) -> int:
    """``nw``, after checking that a kernel's layout of ``nw`` columns per joint plus
    ``square`` n fits the workspace (at import: a layout that outgrew it fails at once, not
    in a batch)."""
    if nw > WS_COLS or square > WS_SQUARE:
        raise AssertionError(f"a kernel's workspace layout ({nw} columns + {square} n) "
                             f"exceeds WS_COLS={WS_COLS}, WS_SQUARE={WS_SQUARE}")
    return nw


@dataclass(frozen=True, eq=False)
class Packed:
    """One robot as the kernels read it (read-only), and a workspace for calls from Python.

    Attributes:
        n: joints.
        J: ``(n, NJ)`` float64, one row per joint (the columns above).
        G: ``(NG,)`` float64, gravity and the tool.
        parent: ``(n,)`` int64, the parent body of each joint's link (-1: the base); the
            same as ``J[:, C_PARENT]``.
        work: a workspace (:func:`workspace`) for single calls from Python. Those hold
            the GIL for the whole kernel (the kernels are not ``nogil``), so one per model
            is never used by two calls at once; batches use one per thread
            (:func:`kinedyn._call.run_batched`).
    """

    n: int
    J: np.ndarray
    G: np.ndarray
    parent: np.ndarray = None
    work: np.ndarray = None

    def __post_init__(self) -> None:
        if self.parent is None:
            parent = (self.J[:, C_PARENT].astype(np.int64) if self.J.shape[1] > C_PARENT
                      else np.arange(self.n) - 1)
            parent.setflags(write=False)
            object.__setattr__(self, "parent", parent)
        if self.work is None:
            object.__setattr__(self, "work", workspace(self.n))

    def __reduce__(self):
        # No workspace on the wire: the receiver makes its own.
        return Packed, (self.n, self.J, self.G, self.parent)


def compiled(robot) -> Packed:
    """``robot.packed``: its packed model, built once (:attr:`kinedyn.Robot.packed`)."""
    return robot.packed


def pack(robot) -> Packed:
    """Pack ``robot`` (a numeric Robot) for the kernels; ModelError for a symbolic one."""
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
        J[i, C_PARENT] = i - 1  # a chain (trees: the issue "Kinematic trees")
    G = np.zeros(NG)
    G[G_GRAVITY:G_GRAVITY + 3] = robot.gravity
    G[G_TOOL_R:G_TOOL_R + 9] = robot.tool[:3, :3].ravel()
    G[G_TOOL_P:G_TOOL_P + 3] = robot.tool[:3, 3]
    J.setflags(write=False)
    G.setflags(write=False)
    return Packed(n, J, G)
