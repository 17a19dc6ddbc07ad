"""The kinematic passes that the dynamics kernels start from.

- :func:`link_pass` (link coordinates, Featherstone's form, as Pinocchio's): per joint the
  transform from the parent, the body velocity ``v_i`` and acceleration ``a_i``, with gravity
  entering as the base acceleration ``-g``:
  ``v_i = Xup v_{i-1} + S_i qd_i``, ``a_i = Xup a_{i-1} + S_i qdd_i + (v_i x S_i) qd_i``.
  RNEA, the regressor and the derivatives sweep back over it.
- :func:`world_pass` (base axes, about the point of :func:`~kinedyn.kernels.joint.base_frame`):
  each joint's screw and each link's inertia, so that composite quantities are plain sums
  down the chain (CRBA, the Coriolis matrix, ABA, kinetic energy).

Scratch columns, per joint row of ``W``:

========= ====================================================================
link pass ``L_X`` (12) the transform from the parent, ``L_V`` (6) ``v_i``, ``L_A`` (6) ``a_i``
world     ``B_S`` (6) ``S_i``, ``B_I`` (10) link inertia, both in base coordinates
+ motion  ``B_V`` (6) ``v_i``, ``B_SD`` (6) ``Sdot_i = v_i x S_i`` (base coordinates)
========= ====================================================================
"""
from __future__ import annotations

from kinedyn.compiled import G_GRAVITY
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import axpy6, mcross, motion_in, put6, put12, row6
from kinedyn.kernels.joint import base_frame, inertia_world, joint_local, link_pose, screw_local, screw_world

L_X = 0
L_V = 12
L_A = 18
NL = 24   # columns of the link pass

B_S = 0
B_I = 6
NB = 16   # columns of the world pass
B_V = NB
B_SD = NB + 6
NBV = NB + 12  # columns of the world pass with motion


@kernel(internal=True)
def link_pass(J, G, q, qd, qdd, W):
    """Transforms, velocities and accelerations of every link into ``W[:, 0:NL]``."""
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    a = (-G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2], 0.0, 0.0, 0.0)
    for i in range(J.shape[0]):
        X = joint_local(J, i, q[i])
        put12(W, i, L_X, X)
        S = screw_local(J, i)
        v = axpy6(qd[i], S, motion_in(X, v))
        a = axpy6(qd[i], mcross(v, S), axpy6(qdd[i], S, motion_in(X, a)))
        put6(W, i, L_V, v)
        put6(W, i, L_A, a)


@kernel(internal=True)
def world_pass(J, q, W):
    """``S_i`` and the inertia of every link, base axes about ``p_ref``, into
    ``W[:, 0:NB]``."""
    X = base_frame(J)
    for i in range(J.shape[0]):
        X = link_pose(J, i, q[i], X)
        put6(W, i, B_S, screw_world(J, i, X))
        I = inertia_world(J, i, X)
        for k in range(10):
            W[i, B_I + k] = I[k]


@kernel(internal=True)
def world_motion_pass(J, q, qd, W):
    """:func:`world_pass`, and each body's velocity ``v_i = v_{i-1} + S_i qd_i`` and the
    rate of its screw ``Sdot_i = v_i x S_i`` (base coordinates), into ``W[:, 0:NBV]``."""
    world_pass(J, q, W)
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(J.shape[0]):
        S = row6(W, i, B_S)
        v = axpy6(qd[i], S, v)
        put6(W, i, B_V, v)
        put6(W, i, B_SD, mcross(v, S))
