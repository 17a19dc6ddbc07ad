"""Compiled dynamics kernels (numba): RNEA, CRBA, Christoffel C, gravity, ABA, energies.

Two forms, each where it is cheaper:

- **Base frame** (CRBA, Coriolis matrix, ABA, kinetic energy): each body's joint screw
  ``S_i``, spatial inertia and velocity are expressed in base axes at the base origin
  (Featherstone's "fixed-frame" form). Composite quantities are then plain sums down the
  chain, and the O(n^2) loops of CRBA and of the Coriolis matrix are bare 6-vector dot
  products, with no spatial transform inside them.
- **Link frames** (RNEA, gravity): one sweep out and back, moving ``v, a`` into each link
  and ``f`` back, costs fewer operations than moving every inertia into the base frame.

Spatial vectors are ``[linear; angular]`` 6-tuples of scalars, so they live in registers; a
spatial inertia travels as its 10 parameters ``(m, h = m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)``
(``compiled.py``'s layout, about the link origin; about the base origin in the base-frame
kernels), never as a 6x6.

Per configuration the kernels use one ``(n, NW)`` scratch array ``W`` (allocated once per call,
or once per chunk of configurations in the batched twins). In the base-frame kernels row
``i`` holds joint ``i``'s:

====== =================================================================================
cols   meaning
====== =================================================================================
0:6    ``S_i`` in base coordinates
6:16   inertial parameters of link ``i`` about the base origin, base axes
16:    algorithm-specific (see each kernel)
====== =================================================================================

Each ``*_one`` kernel returns False, without computing, when an input holds NaN or inf, so
that the wrapper can name the culprit (finiteness is checked here, in one compiled pass,
rather than by extra calls from Python). Kernels are compiled with FMA contraction only.
"""
from __future__ import annotations


import numpy as np
from numba import njit, prange

from kinedyn.compiled import (C_ARMATURE, C_AXIS, C_DAMPING, C_FRICTION, C_INERTIA, C_KIND,
                              C_POINT, G_GRAVITY)
from kinedyn.kinematics._kernels import IDENTITY, cross, joint_local, link_pose
from kinedyn.kinematics._kernels import all_finite as finite

# Let LLVM fuse multiply-adds (FMA); no reassociation, no NaN/inf assumptions.
FM = {"contract"}

# Flags of the kernels that take them (bit mask).
ARMATURE = 1
FRICTION = 2

NW = 72      # scratch columns per joint
CHUNK = 64   # configurations per scratch allocation in the batched twins


# --- small algebra on scalars ----------------------------------------------------------

@njit(cache=True, fastmath=FM)
def mcross(v, m):
    """Motion cross product ``v x m`` (6-tuples, [lin; ang])."""
    a0, a1, a2 = cross(v[3], v[4], v[5], m[0], m[1], m[2])
    b0, b1, b2 = cross(v[0], v[1], v[2], m[3], m[4], m[5])
    c0, c1, c2 = cross(v[3], v[4], v[5], m[3], m[4], m[5])
    return (a0 + b0, a1 + b1, a2 + b2, c0, c1, c2)


@njit(cache=True, fastmath=FM)
def fcross(v, f):
    """Force cross product ``v x* f`` (6-tuples, [lin; ang])."""
    a0, a1, a2 = cross(v[3], v[4], v[5], f[0], f[1], f[2])
    b0, b1, b2 = cross(v[3], v[4], v[5], f[3], f[4], f[5])
    c0, c1, c2 = cross(v[0], v[1], v[2], f[0], f[1], f[2])
    return (a0, a1, a2, b0 + c0, b1 + c1, b2 + c2)


@njit(cache=True, fastmath=FM)
def imul(I, u):
    """Spatial inertia with parameters ``I`` (10-tuple, or ``m = 0`` 9 + 1 form) times
    motion ``u``: ``(m u_lin + u_ang x h, h x u_lin + I_o u_ang)``."""
    m, h0, h1, h2 = I[0], I[1], I[2], I[3]
    xx, xy, yy, xz, yz, zz = I[4], I[5], I[6], I[7], I[8], I[9]
    a0, a1, a2 = cross(u[3], u[4], u[5], h0, h1, h2)
    b0, b1, b2 = cross(h0, h1, h2, u[0], u[1], u[2])
    return (m * u[0] + a0, m * u[1] + a1, m * u[2] + a2,
            b0 + xx * u[3] + xy * u[4] + xz * u[5],
            b1 + xy * u[3] + yy * u[4] + yz * u[5],
            b2 + xz * u[3] + yz * u[4] + zz * u[5])


@njit(cache=True, fastmath=FM)
def dot6(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]


@njit(cache=True, fastmath=FM)
def row6(W, i, c):
    return (W[i, c], W[i, c + 1], W[i, c + 2], W[i, c + 3], W[i, c + 4], W[i, c + 5])


@njit(cache=True, fastmath=FM)
def row10(W, i, c):
    return (W[i, c], W[i, c + 1], W[i, c + 2], W[i, c + 3], W[i, c + 4], W[i, c + 5],
            W[i, c + 6], W[i, c + 7], W[i, c + 8], W[i, c + 9])


@njit(cache=True, fastmath=FM)
def put6(W, i, c, x):
    W[i, c], W[i, c + 1], W[i, c + 2] = x[0], x[1], x[2]
    W[i, c + 3], W[i, c + 4], W[i, c + 5] = x[3], x[4], x[5]


@njit(cache=True, fastmath=FM)
def add6(a, b):
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3], a[4] + b[4], a[5] + b[5])


@njit(cache=True, fastmath=FM)
def axpy6(s, x, y):
    """``s x + y`` for 6-tuples."""
    return (s * x[0] + y[0], s * x[1] + y[1], s * x[2] + y[2],
            s * x[3] + y[3], s * x[4] + y[4], s * x[5] + y[5])


# --- link poses, screws and transforms; the base-frame pass ----------------------------

@njit(cache=True, fastmath=FM)
def screw_local(J, i):
    """``S_i`` in link ``i``'s own coordinates (constant): ``(r x a, a)`` revolute about
    the unit axis ``a`` through ``r``, ``(a, 0)`` prismatic."""
    ax, ay, az = J[i, C_AXIS], J[i, C_AXIS + 1], J[i, C_AXIS + 2]
    if J[i, C_KIND] == 0.0:
        v0, v1, v2 = cross(J[i, C_POINT], J[i, C_POINT + 1], J[i, C_POINT + 2], ax, ay, az)
        return (v0, v1, v2, ax, ay, az)
    return (ax, ay, az, 0.0, 0.0, 0.0)


@njit(cache=True, fastmath=FM)
def motion_in(X, m):
    """A motion vector given in the parent's coordinates, in the child's; ``X`` is the
    child's pose in the parent: ``(R^T (m_v + m_w x p), R^T m_w)``."""
    u0, u1, u2 = cross(m[3], m[4], m[5], X[9], X[10], X[11])
    u0, u1, u2 = m[0] + u0, m[1] + u1, m[2] + u2
    return (X[0] * u0 + X[3] * u1 + X[6] * u2,
            X[1] * u0 + X[4] * u1 + X[7] * u2,
            X[2] * u0 + X[5] * u1 + X[8] * u2,
            X[0] * m[3] + X[3] * m[4] + X[6] * m[5],
            X[1] * m[3] + X[4] * m[4] + X[7] * m[5],
            X[2] * m[3] + X[5] * m[4] + X[8] * m[5])


@njit(cache=True, fastmath=FM)
def force_out(X, f):
    """A force given in the child's coordinates, in the parent's: ``(R f, R n + p x R f)``."""
    f0 = X[0] * f[0] + X[1] * f[1] + X[2] * f[2]
    f1 = X[3] * f[0] + X[4] * f[1] + X[5] * f[2]
    f2 = X[6] * f[0] + X[7] * f[1] + X[8] * f[2]
    c0, c1, c2 = cross(X[9], X[10], X[11], f0, f1, f2)
    return (f0, f1, f2,
            X[0] * f[3] + X[1] * f[4] + X[2] * f[5] + c0,
            X[3] * f[3] + X[4] * f[4] + X[5] * f[5] + c1,
            X[6] * f[3] + X[7] * f[4] + X[8] * f[5] + c2)


@njit(cache=True, fastmath=FM)
def screw_world(J, i, X, W):
    """``S_i`` in base coordinates into ``W[i, 0:6]``; ``X`` is link ``i``'s pose."""
    ax, ay, az = J[i, C_AXIS], J[i, C_AXIS + 1], J[i, C_AXIS + 2]
    z0 = X[0] * ax + X[1] * ay + X[2] * az
    z1 = X[3] * ax + X[4] * ay + X[5] * az
    z2 = X[6] * ax + X[7] * ay + X[8] * az
    if J[i, C_KIND] == 0.0:
        rx, ry, rz = J[i, C_POINT], J[i, C_POINT + 1], J[i, C_POINT + 2]
        o0 = X[0] * rx + X[1] * ry + X[2] * rz + X[9]
        o1 = X[3] * rx + X[4] * ry + X[5] * rz + X[10]
        o2 = X[6] * rx + X[7] * ry + X[8] * rz + X[11]
        # The base-origin point of a body turning about z through o moves at o x z.
        W[i, 0], W[i, 1], W[i, 2] = cross(o0, o1, o2, z0, z1, z2)
        W[i, 3], W[i, 4], W[i, 5] = z0, z1, z2
    else:
        W[i, 0], W[i, 1], W[i, 2] = z0, z1, z2
        W[i, 3], W[i, 4], W[i, 5] = 0.0, 0.0, 0.0


@njit(cache=True, fastmath=FM)
def inertia_world(J, i, X, W):
    """Link ``i``'s parameters about the base origin in base axes into ``W[i, 6:16]``.

    With ``R, p`` the link pose and ``h_R = R h``:
    ``I_B = R I_o R^T - (h_R p^T + p h_R^T) + 2 (p.h_R) 1 - m (p p^T - |p|^2 1)``,
    ``h_B = h_R + m p`` (parallel axis theorem written without the centre of mass, so a
    massless link is no special case).
    """
    c = C_INERTIA
    m, h0, h1, h2 = J[i, c], J[i, c + 1], J[i, c + 2], J[i, c + 3]
    xx, xy, yy, xz, yz, zz = (J[i, c + 4], J[i, c + 5], J[i, c + 6], J[i, c + 7],
                              J[i, c + 8], J[i, c + 9])
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = (X[0], X[1], X[2], X[3], X[4], X[5],
                                                   X[6], X[7], X[8])
    p0, p1, p2 = X[9], X[10], X[11]
    g0 = r00 * h0 + r01 * h1 + r02 * h2
    g1 = r10 * h0 + r11 * h1 + r12 * h2
    g2 = r20 * h0 + r21 * h1 + r22 * h2
    # T = R I_o
    t00 = r00 * xx + r01 * xy + r02 * xz
    t01 = r00 * xy + r01 * yy + r02 * yz
    t02 = r00 * xz + r01 * yz + r02 * zz
    t10 = r10 * xx + r11 * xy + r12 * xz
    t11 = r10 * xy + r11 * yy + r12 * yz
    t12 = r10 * xz + r11 * yz + r12 * zz
    t20 = r20 * xx + r21 * xy + r22 * xz
    t21 = r20 * xy + r21 * yy + r22 * yz
    t22 = r20 * xz + r21 * yz + r22 * zz
    d = p0 * g0 + p1 * g1 + p2 * g2
    pp = p0 * p0 + p1 * p1 + p2 * p2
    diag = 2.0 * d + m * pp
    W[i, 6] = m
    W[i, 7], W[i, 8], W[i, 9] = g0 + m * p0, g1 + m * p1, g2 + m * p2
    W[i, 10] = t00 * r00 + t01 * r01 + t02 * r02 - 2.0 * g0 * p0 - m * p0 * p0 + diag
    W[i, 11] = t00 * r10 + t01 * r11 + t02 * r12 - (g0 * p1 + p0 * g1) - m * p0 * p1
    W[i, 12] = t10 * r10 + t11 * r11 + t12 * r12 - 2.0 * g1 * p1 - m * p1 * p1 + diag
    W[i, 13] = t00 * r20 + t01 * r21 + t02 * r22 - (g0 * p2 + p0 * g2) - m * p0 * p2
    W[i, 14] = t10 * r20 + t11 * r21 + t12 * r22 - (g1 * p2 + p1 * g2) - m * p1 * p2
    W[i, 15] = t20 * r20 + t21 * r21 + t22 * r22 - 2.0 * g2 * p2 - m * p2 * p2 + diag


@njit(cache=True, fastmath=FM)
def world_pass(J, q, W):
    """``S_i`` and the base-frame inertia of every link, into ``W[:, 0:16]``."""
    X = IDENTITY
    for i in range(J.shape[0]):
        X = link_pose(J, i, q[i], X)
        screw_world(J, i, X, W)
        inertia_world(J, i, X, W)


@njit(cache=True, fastmath=FM)
def mass_pass(J, q, W):
    """``S_i`` and only ``m, h`` of each link about the base origin (gravity, potential)."""
    X = IDENTITY
    for i in range(J.shape[0]):
        X = link_pose(J, i, q[i], X)
        screw_world(J, i, X, W)
        c = C_INERTIA
        m, h0, h1, h2 = J[i, c], J[i, c + 1], J[i, c + 2], J[i, c + 3]
        W[i, 6] = m
        W[i, 7] = X[0] * h0 + X[1] * h1 + X[2] * h2 + m * X[9]
        W[i, 8] = X[3] * h0 + X[4] * h1 + X[5] * h2 + m * X[10]
        W[i, 9] = X[6] * h0 + X[7] * h1 + X[8] * h2 + m * X[11]


# --- RNEA ------------------------------------------------------------------------------

@njit(cache=True, fastmath=FM)
def drive_torque(J, i, qdi, qddi, flags):
    """Joint ``i``'s drive terms: ``armature qdd`` (flag ARMATURE) and
    ``damping qd + friction sign(qd)`` (flag FRICTION)."""
    t = 0.0
    if flags & ARMATURE:
        t += J[i, C_ARMATURE] * qddi
    if flags & FRICTION:
        t += J[i, C_DAMPING] * qdi
        if qdi > 0.0:
            t += J[i, C_FRICTION]
        elif qdi < 0.0:
            t -= J[i, C_FRICTION]
    return t


@njit(cache=True, fastmath=FM)
def rnea_ws(J, G, q, qd, qdd, flags, W, out):
    """Inverse dynamics. Gravity enters as the base acceleration ``-g``; ``flags`` adds the
    drive terms of :func:`drive_torque`.

    The one kernel in link coordinates (Featherstone's form, as Pinocchio's): for a single
    sweep out and back, moving ``v`` and ``a`` into each link and ``f`` back costs fewer
    operations than moving every link's inertia into the base frame.
    Forward: ``v_i = X^-1 v_{i-1} + S_i qd_i``, ``a_i = X^-1 a_{i-1} + S_i qdd_i +
    (v_i x S_i) qd_i``, ``f_i = I_i a_i + v_i x* I_i v_i``; backward: ``tau_i = S_i . f_i``,
    ``f_{i-1} += X f_i``. Scratch: ``0:12`` the joint transform, ``12:18`` ``f_i``.
    """
    n = J.shape[0]
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    a = (-G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2], 0.0, 0.0, 0.0)
    for i in range(n):
        X = joint_local(J, i, q[i])
        for k in range(12):
            W[i, k] = X[k]
        S = screw_local(J, i)
        v = axpy6(qd[i], S, motion_in(X, v))
        a = axpy6(qd[i], mcross(v, S), axpy6(qdd[i], S, motion_in(X, a)))
        I = row10(J, i, C_INERTIA)
        put6(W, i, 12, add6(imul(I, a), fcross(v, imul(I, v))))
    for i in range(n - 1, -1, -1):
        f = row6(W, i, 12)
        out[i] = dot6(screw_local(J, i), f)
        if flags:
            out[i] += drive_torque(J, i, qd[i], qdd[i], flags)
        if i > 0:
            X = (W[i, 0], W[i, 1], W[i, 2], W[i, 3], W[i, 4], W[i, 5], W[i, 6], W[i, 7],
                 W[i, 8], W[i, 9], W[i, 10], W[i, 11])
            put6(W, i - 1, 12, add6(row6(W, i - 1, 12), force_out(X, f)))


@njit(cache=True, fastmath=FM)
def rnea_one(J, G, q, qd, qdd, flags, out):
    if not (finite(q) and finite(qd) and finite(qdd)):
        return False
    rnea_ws(J, G, q, qd, qdd, flags, np.empty((J.shape[0], 18)), out)
    return True


@njit(cache=True, parallel=True, fastmath=FM)
def rnea_many(J, G, q, qd, qdd, flags, out):
    if not (finite(q) and finite(qd) and finite(qdd)):
        return False
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        W = np.empty((J.shape[0], 18))
        for k in range(c * CHUNK, min(N, (c + 1) * CHUNK)):
            rnea_ws(J, G, q[k], qd[k], qdd[k], flags, W, out[k])
    return True


# --- CRBA ------------------------------------------------------------------------------

@njit(cache=True, fastmath=FM)
def crba_ws(J, q, flags, W, out):
    """Mass matrix: composite inertias ``I^C_k = sum_{i >= k} I_i`` (10-parameter sums in
    base coordinates), ``F_k = I^C_k S_k`` and ``M_jk = S_j . F_k`` for ``j <= k``; with the
    ARMATURE flag, ``M_kk += armature_k``."""
    n = J.shape[0]
    world_pass(J, q, W)
    Ic = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(n - 1, -1, -1):
        I = row10(W, k, 6)
        Ic = (Ic[0] + I[0], Ic[1] + I[1], Ic[2] + I[2], Ic[3] + I[3], Ic[4] + I[4],
              Ic[5] + I[5], Ic[6] + I[6], Ic[7] + I[7], Ic[8] + I[8], Ic[9] + I[9])
        F = imul(Ic, row6(W, k, 0))
        put6(W, k, 16, F)
        for j in range(k + 1):
            x = dot6(row6(W, j, 0), F)
            out[j, k] = x
            out[k, j] = x
        if flags & ARMATURE:
            out[k, k] += J[k, C_ARMATURE]


@njit(cache=True, fastmath=FM)
def crba_one(J, q, flags, out):
    if not finite(q):
        return False
    crba_ws(J, q, flags, np.empty((J.shape[0], NW)), out)
    return True


@njit(cache=True, parallel=True, fastmath=FM)
def crba_many(J, q, flags, out):
    if not finite(q):
        return False
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        W = np.empty((J.shape[0], NW))
        for k in range(c * CHUNK, min(N, (c + 1) * CHUNK)):
            crba_ws(J, q[k], flags, W, out[k])
    return True


# --- Coriolis matrix (Christoffel) -----------------------------------------------------

@njit(cache=True, fastmath=FM)
def coriolis_ws(J, q, qd, W, out):
    """The Christoffel-consistent ``C(q, qd)``, O(n^2), by a recursion in the spirit of
    Echeandia & Wensing (2021), written in base coordinates.

    With ``J_i`` the base-frame Jacobian of body ``i`` and ``v_i = J_i qd``, the matrix
    ``C = sum_i J_i^T (I_i Jdot_i + B_i J_i)`` with the body-level
    ``B_i = 1/2 (Idot_i + (I_i v_i) xbar)`` (where ``(f xbar) u = u x* f`` and
    ``Idot_i = v_i x* I_i - I_i v_i x``) satisfies ``C qd = Jdot-terms + v x* I v`` and
    ``Mdot - 2C = sum (Jdot^T I J - J^T I Jdot) - J^T (I v)xbar J`` skew, and is symmetric
    in the sense ``C(qd) u = C(u) qd``, hence it is the Christoffel one. Its entries are
    ``C_jk = S_j^T (I^C_m Sdot_k + 1/2 Idot^C_m S_k + 1/2 S_k x* h^C_m)``, ``m = max(j, k)``,
    with composite sums ``I^C``, ``Idot^C`` (itself a 10-parameter inertia with zero mass)
    and ``h^C = sum I_i v_i``, and ``Sdot_k = v_k x S_k``.

    Scratch: ``16:22`` Sdot, ``22:28`` h_i, ``28:37`` Idot_i (hdot, Io-dot), ``37:43`` F1,
    ``43:49`` F2 = I^C S, ``49:55`` F3.
    """
    n = J.shape[0]
    world_pass(J, q, W)
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(n):
        S = row6(W, i, 0)
        v = axpy6(qd[i], S, v)
        put6(W, i, 16, mcross(v, S))
        I = row10(W, i, 6)
        put6(W, i, 22, imul(I, v))
        m, h0, h1, h2 = I[0], I[1], I[2], I[3]
        xx, xy, yy, xz, yz, zz = I[4], I[5], I[6], I[7], I[8], I[9]
        v0, v1, v2, w0, w1, w2 = v
        # hdot = m v + w x h
        c0, c1, c2 = cross(w0, w1, w2, h0, h1, h2)
        W[i, 28], W[i, 29], W[i, 30] = m * v0 + c0, m * v1 + c1, m * v2 + c2
        # Io-dot = A + A^T - (h v^T + v h^T) + 2 (v.h) 1,  A = [w] I_o
        a00 = -w2 * xy + w1 * xz
        a01 = -w2 * yy + w1 * yz
        a02 = -w2 * yz + w1 * zz
        a10 = w2 * xx - w0 * xz
        a11 = w2 * xy - w0 * yz
        a12 = w2 * xz - w0 * zz
        a20 = -w1 * xx + w0 * xy
        a21 = -w1 * xy + w0 * yy
        a22 = -w1 * xz + w0 * yz
        vh = 2.0 * (v0 * h0 + v1 * h1 + v2 * h2)
        W[i, 31] = 2.0 * a00 - 2.0 * h0 * v0 + vh
        W[i, 32] = a01 + a10 - (h0 * v1 + v0 * h1)
        W[i, 33] = 2.0 * a11 - 2.0 * h1 * v1 + vh
        W[i, 34] = a02 + a20 - (h0 * v2 + v0 * h2)
        W[i, 35] = a12 + a21 - (h1 * v2 + v1 * h2)
        W[i, 36] = 2.0 * a22 - 2.0 * h2 * v2 + vh
    Ic = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    Id = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    hc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(n - 1, -1, -1):
        I = row10(W, k, 6)
        Ic = (Ic[0] + I[0], Ic[1] + I[1], Ic[2] + I[2], Ic[3] + I[3], Ic[4] + I[4],
              Ic[5] + I[5], Ic[6] + I[6], Ic[7] + I[7], Ic[8] + I[8], Ic[9] + I[9])
        Id = (0.0, Id[1] + W[k, 28], Id[2] + W[k, 29], Id[3] + W[k, 30], Id[4] + W[k, 31],
              Id[5] + W[k, 32], Id[6] + W[k, 33], Id[7] + W[k, 34], Id[8] + W[k, 35],
              Id[9] + W[k, 36])
        hc = add6(hc, row6(W, k, 22))
        S = row6(W, k, 0)
        IdS = imul(Id, S)
        X = fcross(S, hc)
        F1 = add6(imul(Ic, row6(W, k, 16)),
                  (0.5 * (IdS[0] + X[0]), 0.5 * (IdS[1] + X[1]), 0.5 * (IdS[2] + X[2]),
                   0.5 * (IdS[3] + X[3]), 0.5 * (IdS[4] + X[4]), 0.5 * (IdS[5] + X[5])))
        put6(W, k, 37, F1)
        put6(W, k, 43, imul(Ic, S))
        put6(W, k, 49, (0.5 * (IdS[0] - X[0]), 0.5 * (IdS[1] - X[1]), 0.5 * (IdS[2] - X[2]),
                        0.5 * (IdS[3] - X[3]), 0.5 * (IdS[4] - X[4]), 0.5 * (IdS[5] - X[5])))
    for k in range(n):
        F1 = row6(W, k, 37)
        Sd = row6(W, k, 16)
        S = row6(W, k, 0)
        for j in range(k + 1):
            out[j, k] = dot6(row6(W, j, 0), F1)
        for j in range(k + 1, n):
            out[j, k] = dot6(Sd, row6(W, j, 43)) + dot6(S, row6(W, j, 49))


@njit(cache=True, fastmath=FM)
def coriolis_one(J, q, qd, out):
    if not (finite(q) and finite(qd)):
        return False
    coriolis_ws(J, q, qd, np.empty((J.shape[0], NW)), out)
    return True


@njit(cache=True, parallel=True, fastmath=FM)
def coriolis_many(J, q, qd, out):
    if not (finite(q) and finite(qd)):
        return False
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        W = np.empty((J.shape[0], NW))
        for k in range(c * CHUNK, min(N, (c + 1) * CHUNK)):
            coriolis_ws(J, q[k], qd[k], W, out[k])
    return True


# --- gravity ---------------------------------------------------------------------------

@njit(cache=True, fastmath=FM)
def gravity_ws(J, G, q, W, out):
    """``g(q)``: RNEA at rest, in link coordinates. With no motion each link's acceleration
    is gravity's ``-g`` alone (no angular part), ``f_i = (m_i a_i, h_i x a_i)``, and
    ``tau_i = S_i . f_i`` after ``f_{i-1} += X f_i``. Scratch: ``0:12`` the joint
    transform, ``12:18`` ``f_i``."""
    n = J.shape[0]
    a0, a1, a2 = -G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2]
    for i in range(n):
        X = joint_local(J, i, q[i])
        for k in range(12):
            W[i, k] = X[k]
        a0, a1, a2 = (X[0] * a0 + X[3] * a1 + X[6] * a2, X[1] * a0 + X[4] * a1 + X[7] * a2,
                      X[2] * a0 + X[5] * a1 + X[8] * a2)
        m = J[i, C_INERTIA]
        c0, c1, c2 = cross(J[i, C_INERTIA + 1], J[i, C_INERTIA + 2], J[i, C_INERTIA + 3],
                           a0, a1, a2)
        W[i, 12], W[i, 13], W[i, 14] = m * a0, m * a1, m * a2
        W[i, 15], W[i, 16], W[i, 17] = c0, c1, c2
    for i in range(n - 1, -1, -1):
        f = row6(W, i, 12)
        out[i] = dot6(screw_local(J, i), f)
        if i > 0:
            X = (W[i, 0], W[i, 1], W[i, 2], W[i, 3], W[i, 4], W[i, 5], W[i, 6], W[i, 7],
                 W[i, 8], W[i, 9], W[i, 10], W[i, 11])
            put6(W, i - 1, 12, add6(row6(W, i - 1, 12), force_out(X, f)))


@njit(cache=True, fastmath=FM)
def gravity_one(J, G, q, out):
    if not finite(q):
        return False
    gravity_ws(J, G, q, np.empty((J.shape[0], 18)), out)
    return True


@njit(cache=True, parallel=True, fastmath=FM)
def gravity_many(J, G, q, out):
    if not finite(q):
        return False
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        W = np.empty((J.shape[0], 18))
        for k in range(c * CHUNK, min(N, (c + 1) * CHUNK)):
            gravity_ws(J, G, q[k], W, out[k])
    return True


# --- ABA -------------------------------------------------------------------------------

@njit(cache=True, fastmath=FM)
def aba_ws(J, G, q, qd, tau, flags, W, out):
    """Forward dynamics by the articulated-body algorithm, in base coordinates.

    Scratch: ``16:52`` articulated inertia ``I^A`` (6x6 row-major), ``52:58`` bias force
    ``p^A``, ``58:64`` velocity-product acceleration ``c = (v x S) qd``, ``64:70``
    ``U = I^A S``, ``70`` ``D = S.U (+ armature)``, ``71`` ``u = tau - S.p^A``. Gravity is
    the base acceleration ``-g``. With the ARMATURE flag the reflected rotor inertia adds to
    ``D`` (the same as adding it to ``M_ii``); with FRICTION the friction torque of
    :func:`drive_torque` is taken from ``tau``.

    Returns 0, or ``i + 1`` when the articulated inertia about joint ``i`` is not positive
    (no mass moves with it, so ``M`` is singular) and ``out`` is not filled.
    """
    n = J.shape[0]
    world_pass(J, q, W)
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(n):
        S = row6(W, i, 0)
        v = axpy6(qd[i], S, v)
        put6(W, i, 58, mcross(v, S))
        for r in range(6):
            W[i, 58 + r] *= qd[i]
        I = row10(W, i, 6)
        put6(W, i, 52, fcross(v, imul(I, v)))
        m, h0, h1, h2 = I[0], I[1], I[2], I[3]
        b = 16
        # [[m 1, -[h]], [[h], I_o]]
        W[i, b + 0], W[i, b + 1], W[i, b + 2] = m, 0.0, 0.0
        W[i, b + 3], W[i, b + 4], W[i, b + 5] = 0.0, h2, -h1
        W[i, b + 6], W[i, b + 7], W[i, b + 8] = 0.0, m, 0.0
        W[i, b + 9], W[i, b + 10], W[i, b + 11] = -h2, 0.0, h0
        W[i, b + 12], W[i, b + 13], W[i, b + 14] = 0.0, 0.0, m
        W[i, b + 15], W[i, b + 16], W[i, b + 17] = h1, -h0, 0.0
        W[i, b + 18], W[i, b + 19], W[i, b + 20] = 0.0, -h2, h1
        W[i, b + 21], W[i, b + 22], W[i, b + 23] = I[4], I[5], I[7]
        W[i, b + 24], W[i, b + 25], W[i, b + 26] = h2, 0.0, -h0
        W[i, b + 27], W[i, b + 28], W[i, b + 29] = I[5], I[6], I[8]
        W[i, b + 30], W[i, b + 31], W[i, b + 32] = -h1, h0, 0.0
        W[i, b + 33], W[i, b + 34], W[i, b + 35] = I[7], I[8], I[9]
    for i in range(n - 1, -1, -1):
        S = row6(W, i, 0)
        for r in range(6):
            W[i, 64 + r] = (W[i, 16 + 6 * r] * S[0] + W[i, 17 + 6 * r] * S[1]
                            + W[i, 18 + 6 * r] * S[2] + W[i, 19 + 6 * r] * S[3]
                            + W[i, 20 + 6 * r] * S[4] + W[i, 21 + 6 * r] * S[5])
        U = row6(W, i, 64)
        D = dot6(S, U)
        u = tau[i] - dot6(S, row6(W, i, 52))
        if flags:
            if flags & ARMATURE:
                D += J[i, C_ARMATURE]
            u -= drive_torque(J, i, qd[i], 0.0, flags & FRICTION)
        if not D > 0.0:
            return i + 1  # no inertia moves with joint i: M is singular
        W[i, 70] = D
        W[i, 71] = u
        if i > 0:
            Dinv = 1.0 / D
            c = row6(W, i, 58)
            # I^a = I^A - U U^T / D ; p^a = p^A + I^a c + U u / D, summed into the parent.
            for r in range(6):
                acc = 0.0
                ur = U[r] * Dinv
                for s in range(6):
                    x = W[i, 16 + 6 * r + s] - ur * U[s]
                    W[i - 1, 16 + 6 * r + s] += x
                    acc += x * c[s]
                W[i - 1, 52 + r] += W[i, 52 + r] + acc + ur * u
    a = (-G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2], 0.0, 0.0, 0.0)
    for i in range(n):
        a = add6(a, row6(W, i, 58))
        qddi = (W[i, 71] - dot6(row6(W, i, 64), a)) / W[i, 70]
        out[i] = qddi
        a = axpy6(qddi, row6(W, i, 0), a)
    return 0


@njit(cache=True, fastmath=FM)
def aba_one(J, G, q, qd, tau, flags, out):
    """0 when done, -1 for a non-finite input, ``i + 1`` for a singular joint ``i``."""
    if not (finite(q) and finite(qd) and finite(tau)):
        return -1
    return aba_ws(J, G, q, qd, tau, flags, np.empty((J.shape[0], NW)), out)


@njit(cache=True, parallel=True, fastmath=FM)
def aba_many(J, G, q, qd, tau, flags, out):
    """0 when done, -1 for a non-finite input, else the number of singular configurations."""
    if not (finite(q) and finite(qd) and finite(tau)):
        return -1
    N = q.shape[0]
    bad = 0
    for c in prange((N + CHUNK - 1) // CHUNK):
        W = np.empty((J.shape[0], NW))
        for k in range(c * CHUNK, min(N, (c + 1) * CHUNK)):
            if aba_ws(J, G, q[k], qd[k], tau[k], flags, W, out[k]) != 0:
                bad += 1
    return bad


# --- energies --------------------------------------------------------------------------

@njit(cache=True, fastmath=FM)
def kinetic_ws(J, q, qd, W):
    """``K = 1/2 sum_i v_i . I_i v_i`` (base coordinates)."""
    world_pass(J, q, W)
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    K = 0.0
    for i in range(J.shape[0]):
        v = axpy6(qd[i], row6(W, i, 0), v)
        K += dot6(v, imul(row10(W, i, 6), v))
    return 0.5 * K


@njit(cache=True, fastmath=FM)
def potential_ws(J, G, q, W):
    """``P = -g . sum_i m_i p_ci`` (zero with every centre of mass at the base origin)."""
    mass_pass(J, q, W)
    h0 = h1 = h2 = 0.0
    for i in range(J.shape[0]):
        h0 += W[i, 7]
        h1 += W[i, 8]
        h2 += W[i, 9]
    return -(G[G_GRAVITY] * h0 + G[G_GRAVITY + 1] * h1 + G[G_GRAVITY + 2] * h2)


@njit(cache=True, parallel=True, fastmath=FM)
def kinetic_many(J, q, qd, out):
    if not (finite(q) and finite(qd)):
        return False
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        W = np.empty((J.shape[0], 16))
        for k in range(c * CHUNK, min(N, (c + 1) * CHUNK)):
            out[k] = kinetic_ws(J, q[k], qd[k], W)
    return True


@njit(cache=True, parallel=True, fastmath=FM)
def potential_many(J, G, q, out):
    if not finite(q):
        return False
    N = q.shape[0]
    for c in prange((N + CHUNK - 1) // CHUNK):
        W = np.empty((J.shape[0], 10))
        for k in range(c * CHUNK, min(N, (c + 1) * CHUNK)):
            out[k] = potential_ws(J, G, q[k], W)
    return True


@njit(cache=True, fastmath=FM)
def kinetic_one(J, q, qd, out):
    if not (finite(q) and finite(qd)):
        return False
    out[0] = kinetic_ws(J, q, qd, np.empty((J.shape[0], 16)))
    return True


@njit(cache=True, fastmath=FM)
def potential_one(J, G, q, out):
    if not finite(q):
        return False
    out[0] = potential_ws(J, G, q, np.empty((J.shape[0], 10)))
    return True
