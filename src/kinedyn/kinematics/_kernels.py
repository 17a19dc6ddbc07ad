"""Compiled kinematics kernels (numba). One configuration per call, plus batched twins.

Poses travel as 12-tuples ``(r00, r01, r02, r10, r11, r12, r20, r21, r22, p0, p1, p2)`` so
that they live in registers: no allocation in the loops, no BLAS for 3x3 algebra. The
layout of ``J`` and ``G`` is :mod:`kinedyn.compiled`'s.
"""
from __future__ import annotations

from math import cos, sin, isfinite

import numpy as np
from numba import njit, prange

from kinedyn.compiled import C_AXIS, C_KIND, C_P, C_POINT, C_R, G_TOOL_P, G_TOOL_R

# Let LLVM fuse multiply-adds (FMA); no reassociation, no NaN/inf assumptions.
FM = {"contract"}

IDENTITY = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)


@njit(cache=True, fastmath=False)
def compose(A, B):
    """``A @ B`` for poses as 12-tuples."""
    return (
        A[0] * B[0] + A[1] * B[3] + A[2] * B[6],
        A[0] * B[1] + A[1] * B[4] + A[2] * B[7],
        A[0] * B[2] + A[1] * B[5] + A[2] * B[8],
        A[3] * B[0] + A[4] * B[3] + A[5] * B[6],
        A[3] * B[1] + A[4] * B[4] + A[5] * B[7],
        A[3] * B[2] + A[4] * B[5] + A[5] * B[8],
        A[6] * B[0] + A[7] * B[3] + A[8] * B[6],
        A[6] * B[1] + A[7] * B[4] + A[8] * B[7],
        A[6] * B[2] + A[7] * B[5] + A[8] * B[8],
        A[0] * B[9] + A[1] * B[10] + A[2] * B[11] + A[9],
        A[3] * B[9] + A[4] * B[10] + A[5] * B[11] + A[10],
        A[6] * B[9] + A[7] * B[10] + A[8] * B[11] + A[11],
    )


@njit(cache=True)
def row_pose(row, off_r, off_p):
    """A pose stored as 9 rotation entries at ``off_r`` and 3 position ones at ``off_p``."""
    return (row[off_r], row[off_r + 1], row[off_r + 2], row[off_r + 3], row[off_r + 4],
            row[off_r + 5], row[off_r + 6], row[off_r + 7], row[off_r + 8],
            row[off_p], row[off_p + 1], row[off_p + 2])


@njit(cache=True, fastmath=FM)
def link_pose(J, i, qi, X):
    """``X @ origin_i @ exp([S_i] q_i)``: link ``i``'s pose from its parent's ``X``.

    Associated as ``(X @ origin) @ exp`` so that the common case of a revolute joint about
    one of its frame's axes (URDF, DH) rotates two columns instead of a 3x3 product.
    """
    a00 = X[0] * J[i, C_R] + X[1] * J[i, C_R + 3] + X[2] * J[i, C_R + 6]
    a01 = X[0] * J[i, C_R + 1] + X[1] * J[i, C_R + 4] + X[2] * J[i, C_R + 7]
    a02 = X[0] * J[i, C_R + 2] + X[1] * J[i, C_R + 5] + X[2] * J[i, C_R + 8]
    a10 = X[3] * J[i, C_R] + X[4] * J[i, C_R + 3] + X[5] * J[i, C_R + 6]
    a11 = X[3] * J[i, C_R + 1] + X[4] * J[i, C_R + 4] + X[5] * J[i, C_R + 7]
    a12 = X[3] * J[i, C_R + 2] + X[4] * J[i, C_R + 5] + X[5] * J[i, C_R + 8]
    a20 = X[6] * J[i, C_R] + X[7] * J[i, C_R + 3] + X[8] * J[i, C_R + 6]
    a21 = X[6] * J[i, C_R + 1] + X[7] * J[i, C_R + 4] + X[8] * J[i, C_R + 7]
    a22 = X[6] * J[i, C_R + 2] + X[7] * J[i, C_R + 5] + X[8] * J[i, C_R + 8]
    p0 = X[0] * J[i, C_P] + X[1] * J[i, C_P + 1] + X[2] * J[i, C_P + 2] + X[9]
    p1 = X[3] * J[i, C_P] + X[4] * J[i, C_P + 1] + X[5] * J[i, C_P + 2] + X[10]
    p2 = X[6] * J[i, C_P] + X[7] * J[i, C_P + 1] + X[8] * J[i, C_P + 2] + X[11]
    ax, ay, az = J[i, C_AXIS], J[i, C_AXIS + 1], J[i, C_AXIS + 2]
    if J[i, C_KIND] != 0.0:
        return (a00, a01, a02, a10, a11, a12, a20, a21, a22,
                p0 + (a00 * ax + a01 * ay + a02 * az) * qi,
                p1 + (a10 * ax + a11 * ay + a12 * az) * qi,
                p2 + (a20 * ax + a21 * ay + a22 * az) * qi)
    c, s = cos(qi), sin(qi)
    rx, ry, rz = J[i, C_POINT], J[i, C_POINT + 1], J[i, C_POINT + 2]
    if ax == 0.0 and ay == 0.0:
        s = s * az  # az is +-1
        b00, b01, b02 = a00 * c + a01 * s, a01 * c - a00 * s, a02
        b10, b11, b12 = a10 * c + a11 * s, a11 * c - a10 * s, a12
        b20, b21, b22 = a20 * c + a21 * s, a21 * c - a20 * s, a22
        t0 = rx - (c * rx - s * ry)
        t1 = ry - (s * rx + c * ry)
        t2 = 0.0
    elif ax == 0.0 and az == 0.0:  # about +-y (URDF pitch joints, DH with alpha = +-90 deg)
        s = s * ay
        b00, b01, b02 = a00 * c - a02 * s, a01, a00 * s + a02 * c
        b10, b11, b12 = a10 * c - a12 * s, a11, a10 * s + a12 * c
        b20, b21, b22 = a20 * c - a22 * s, a21, a20 * s + a22 * c
        t0 = rx - (c * rx + s * rz)
        t1 = 0.0
        t2 = rz - (c * rz - s * rx)
    elif ay == 0.0 and az == 0.0:  # about +-x
        s = s * ax
        b00, b01, b02 = a00, a01 * c + a02 * s, a02 * c - a01 * s
        b10, b11, b12 = a10, a11 * c + a12 * s, a12 * c - a11 * s
        b20, b21, b22 = a20, a21 * c + a22 * s, a22 * c - a21 * s
        t0 = 0.0
        t1 = ry - (c * ry - s * rz)
        t2 = rz - (s * ry + c * rz)
    else:
        v = 1.0 - c
        e00, e01, e02 = c + ax * ax * v, ax * ay * v - az * s, ax * az * v + ay * s
        e10, e11, e12 = ay * ax * v + az * s, c + ay * ay * v, ay * az * v - ax * s
        e20, e21, e22 = az * ax * v - ay * s, az * ay * v + ax * s, c + az * az * v
        b00 = a00 * e00 + a01 * e10 + a02 * e20
        b01 = a00 * e01 + a01 * e11 + a02 * e21
        b02 = a00 * e02 + a01 * e12 + a02 * e22
        b10 = a10 * e00 + a11 * e10 + a12 * e20
        b11 = a10 * e01 + a11 * e11 + a12 * e21
        b12 = a10 * e02 + a11 * e12 + a12 * e22
        b20 = a20 * e00 + a21 * e10 + a22 * e20
        b21 = a20 * e01 + a21 * e11 + a22 * e21
        b22 = a20 * e02 + a21 * e12 + a22 * e22
        # Rotation about the axis through r: x -> E (x - r) + r.
        t0 = rx - (e00 * rx + e01 * ry + e02 * rz)
        t1 = ry - (e10 * rx + e11 * ry + e12 * rz)
        t2 = rz - (e20 * rx + e21 * ry + e22 * rz)
    return (b00, b01, b02, b10, b11, b12, b20, b21, b22,
            p0 + a00 * t0 + a01 * t1 + a02 * t2,
            p1 + a10 * t0 + a11 * t1 + a12 * t2,
            p2 + a20 * t0 + a21 * t1 + a22 * t2)


@njit(cache=True, fastmath=FM)
def joint_local(J, i, qi):
    """``X_{L(i-1) L(i)}(q_i) = origin_i @ exp([S_i] q_i)`` (12-tuple)."""
    return link_pose(J, i, qi, IDENTITY)


@njit(cache=True)
def all_finite(x):
    for v in x.flat:
        if not isfinite(v):
            return False
    return True


@njit(cache=True, fastmath=FM)
def cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@njit(cache=True)
def write_pose(X, out):
    out[0, 0], out[0, 1], out[0, 2], out[0, 3] = X[0], X[1], X[2], X[9]
    out[1, 0], out[1, 1], out[1, 2], out[1, 3] = X[3], X[4], X[5], X[10]
    out[2, 0], out[2, 1], out[2, 2], out[2, 3] = X[6], X[7], X[8], X[11]
    out[3, 0], out[3, 1], out[3, 2], out[3, 3] = 0.0, 0.0, 0.0, 1.0


@njit(cache=True)
def fk_tuple(J, G, q):
    X = IDENTITY
    for i in range(J.shape[0]):
        X = link_pose(J, i, q[i], X)
    return compose(X, row_pose(G, G_TOOL_R, G_TOOL_P))


@njit(cache=True)
def fk_one(J, G, q, out):
    """End-effector pose of one configuration into ``out`` (4, 4); False if q is not finite."""
    if not all_finite(q):
        return False
    write_pose(fk_tuple(J, G, q), out)
    return True


@njit(cache=True, parallel=True)
def fk_many(J, G, q, out):
    for k in prange(q.shape[0]):
        write_pose(fk_tuple(J, G, q[k]), out[k])


@njit(cache=True)
def link_poses_one(J, q, out):
    """Base then every link frame, ``out`` (n + 1, 4, 4)."""
    X = IDENTITY
    write_pose(X, out[0])
    for i in range(J.shape[0]):
        X = link_pose(J, i, q[i], X)
        write_pose(X, out[i + 1])


@njit(cache=True, parallel=True)
def link_poses_many(J, q, out):
    for k in prange(q.shape[0]):
        link_poses_one(J, q[k], out[k])


@njit(cache=True)
def axes_world(J, i, X):
    """World axis ``z`` and axis point ``o`` of joint ``i`` whose link pose is ``X``."""
    z0 = X[0] * J[i, C_AXIS] + X[1] * J[i, C_AXIS + 1] + X[2] * J[i, C_AXIS + 2]
    z1 = X[3] * J[i, C_AXIS] + X[4] * J[i, C_AXIS + 1] + X[5] * J[i, C_AXIS + 2]
    z2 = X[6] * J[i, C_AXIS] + X[7] * J[i, C_AXIS + 1] + X[8] * J[i, C_AXIS + 2]
    rx, ry, rz = J[i, C_POINT], J[i, C_POINT + 1], J[i, C_POINT + 2]
    o0 = X[0] * rx + X[1] * ry + X[2] * rz + X[9]
    o1 = X[3] * rx + X[4] * ry + X[5] * rz + X[10]
    o2 = X[6] * rx + X[7] * ry + X[8] * rz + X[11]
    return z0, z1, z2, o0, o1, o2


@njit(cache=True)
def fk_jacobian(J, G, q, Jw):
    """End-effector pose (12-tuple) and world Jacobian ``Jw`` (6, n), rows [v; w].

    The first pass leaves each joint's axis point in the linear rows; the second turns it
    into ``z x (p_E - o)``.
    """
    n = J.shape[0]
    X = IDENTITY
    for i in range(n):
        X = link_pose(J, i, q[i], X)
        z0, z1, z2, o0, o1, o2 = axes_world(J, i, X)
        Jw[0, i], Jw[1, i], Jw[2, i] = o0, o1, o2
        Jw[3, i], Jw[4, i], Jw[5, i] = z0, z1, z2
    X = compose(X, row_pose(G, G_TOOL_R, G_TOOL_P))
    pe0, pe1, pe2 = X[9], X[10], X[11]
    for i in range(n):
        z0, z1, z2 = Jw[3, i], Jw[4, i], Jw[5, i]
        if J[i, C_KIND] == 0.0:
            Jw[0, i], Jw[1, i], Jw[2, i] = cross(z0, z1, z2, pe0 - Jw[0, i], pe1 - Jw[1, i],
                                                 pe2 - Jw[2, i])
        else:
            Jw[0, i], Jw[1, i], Jw[2, i] = z0, z1, z2
            Jw[3, i], Jw[4, i], Jw[5, i] = 0.0, 0.0, 0.0
    return X


@njit(cache=True)
def jacobian_one(J, G, q, local, out):
    """Geometric Jacobian (6, n) of the end-effector origin, rows [v; w], in world axes or
    in end-effector axes when ``local``. Returns False (and leaves ``out`` undefined) if
    ``q`` is not finite."""
    if not all_finite(q):
        return False
    X = fk_jacobian(J, G, q, out)
    if local:
        for i in range(J.shape[0]):
            for r in (0, 3):
                a0, a1, a2 = out[r, i], out[r + 1, i], out[r + 2, i]
                out[r, i] = X[0] * a0 + X[3] * a1 + X[6] * a2
                out[r + 1, i] = X[1] * a0 + X[4] * a1 + X[7] * a2
                out[r + 2, i] = X[2] * a0 + X[5] * a1 + X[8] * a2
    return True


@njit(cache=True, parallel=True)
def jacobian_many(J, G, q, local, out):
    for k in prange(q.shape[0]):
        jacobian_one(J, G, q[k], local, out[k])


@njit(cache=True)
def jacobian_dot_qd_one(J, G, q, qd, out):
    """``J_dot @ qd`` (6,) in world axes: the end-effector origin's classical acceleration
    and angular acceleration at ``qdd = 0``."""
    n = J.shape[0]
    s = np.empty((n, 12))  # per joint: z, o, w of the link before, v of the axis point
    X = IDENTITY
    w0 = w1 = w2 = 0.0  # angular velocity of the current link
    v0 = v1 = v2 = 0.0  # velocity of the current link's origin
    p0 = p1 = p2 = 0.0  # the current link's origin
    for i in range(n):
        X = link_pose(J, i, q[i], X)
        z0, z1, z2, o0, o1, o2 = axes_world(J, i, X)
        c0, c1, c2 = cross(w0, w1, w2, o0 - p0, o1 - p1, o2 - p2)
        vo0, vo1, vo2 = v0 + c0, v1 + c1, v2 + c2
        s[i, 0], s[i, 1], s[i, 2], s[i, 3], s[i, 4], s[i, 5] = z0, z1, z2, o0, o1, o2
        s[i, 6], s[i, 7], s[i, 8], s[i, 9], s[i, 10], s[i, 11] = w0, w1, w2, vo0, vo1, vo2
        if J[i, C_KIND] == 0.0:
            w0, w1, w2 = w0 + z0 * qd[i], w1 + z1 * qd[i], w2 + z2 * qd[i]
            c0, c1, c2 = cross(w0, w1, w2, X[9] - o0, X[10] - o1, X[11] - o2)
            v0, v1, v2 = vo0 + c0, vo1 + c1, vo2 + c2
        else:
            c0, c1, c2 = cross(w0, w1, w2, X[9] - p0, X[10] - p1, X[11] - p2)
            v0, v1, v2 = v0 + c0 + z0 * qd[i], v1 + c1 + z1 * qd[i], v2 + c2 + z2 * qd[i]
        p0, p1, p2 = X[9], X[10], X[11]
    X = compose(X, row_pose(G, G_TOOL_R, G_TOOL_P))
    pe0, pe1, pe2 = X[9], X[10], X[11]
    c0, c1, c2 = cross(w0, w1, w2, pe0 - p0, pe1 - p1, pe2 - p2)
    ve0, ve1, ve2 = v0 + c0, v1 + c1, v2 + c2
    for r in range(6):
        out[r] = 0.0
    for i in range(n):
        z0, z1, z2 = s[i, 0], s[i, 1], s[i, 2]
        zd0, zd1, zd2 = cross(s[i, 6], s[i, 7], s[i, 8], z0, z1, z2)  # rate of the axis
        if J[i, C_KIND] == 0.0:
            a0, a1, a2 = cross(zd0, zd1, zd2, pe0 - s[i, 3], pe1 - s[i, 4], pe2 - s[i, 5])
            b0, b1, b2 = cross(z0, z1, z2, ve0 - s[i, 9], ve1 - s[i, 10], ve2 - s[i, 11])
            out[0] += (a0 + b0) * qd[i]
            out[1] += (a1 + b1) * qd[i]
            out[2] += (a2 + b2) * qd[i]
            out[3] += zd0 * qd[i]
            out[4] += zd1 * qd[i]
            out[5] += zd2 * qd[i]
        else:
            out[0] += zd0 * qd[i]
            out[1] += zd1 * qd[i]
            out[2] += zd2 * qd[i]


@njit(cache=True, parallel=True)
def jacobian_dot_qd_many(J, G, q, qd, out):
    for k in prange(q.shape[0]):
        jacobian_dot_qd_one(J, G, q[k], qd[k], out[k])
