"""Compiled kinematics kernels: forward kinematics, link poses, Jacobians, ``J_dot qd``.

Each has the layer's signature ``kernel(J, G, q[, qd], flags, out) -> status`` (see
:mod:`kinedyn.kernels`); their batched twins come from :func:`kinedyn.kernels.batch.twin`.
"""
from __future__ import annotations


from kinedyn.compiled import C_GEAR, C_KIND, G_TOOL_P, G_TOOL_R, PRISMATIC
from kinedyn.kernels import NONFINITE, OVERFLOW
from kinedyn.kernels.algebra import all_finite as finite_all
from kinedyn.kernels._jit import FM, kernel  # noqa: F401  (FM: for the analytic IK until ported)
from kinedyn.kernels.algebra import IDENTITY, all_finite, compose, cross, row_pose, write_pose
from kinedyn.kernels.joint import axes_world, link_pose, pitch

# flags of :func:`jacobian`
LOCAL = 1


@kernel(fastmath=False, internal=True)
def fk_tuple(J, G, q):
    X = IDENTITY
    for i in range(J.shape[0]):
        X = link_pose(J, i, q[i], X)
    return compose(X, row_pose(G, G_TOOL_R, G_TOOL_P))


@kernel(fastmath=False, refcount=False)
def fk_ws(J, G, q, flags, out, ws):
    """End-effector pose of one configuration into ``out`` (4, 4)."""
    if not all_finite(q):
        return NONFINITE
    write_pose(fk_tuple(J, G, q), out)
    return 0 if finite_all(out) else OVERFLOW


@kernel(fastmath=False, refcount=False)
def link_poses_ws(J, G, q, flags, out, ws):
    """Base then every link frame, ``out`` (n + 1, 4, 4)."""
    if not all_finite(q):
        return NONFINITE
    X = IDENTITY
    write_pose(X, out[0])
    for i in range(J.shape[0]):
        X = link_pose(J, i, q[i], X)
        write_pose(X, out[i + 1])
    return 0 if finite_all(out) else OVERFLOW


@kernel(fastmath=False, internal=True)
def fk_jacobian(J, G, q, Jw):
    """End-effector pose (12-tuple) and world Jacobian ``Jw`` (6, n), rows [v; w].

    The first pass leaves each joint's axis point in the linear rows; the second turns it
    into ``z x (p_E - o)`` (``+ h z`` for a helical joint of pitch ``h``), times the
    joint's gear ratio.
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
        k = J[i, C_GEAR]
        z0, z1, z2 = k * Jw[3, i], k * Jw[4, i], k * Jw[5, i]
        if J[i, C_KIND] != PRISMATIC:
            c0, c1, c2 = cross(z0, z1, z2, pe0 - Jw[0, i], pe1 - Jw[1, i], pe2 - Jw[2, i])
            h = pitch(J, i)
            Jw[0, i], Jw[1, i], Jw[2, i] = c0 + h * z0, c1 + h * z1, c2 + h * z2
            Jw[3, i], Jw[4, i], Jw[5, i] = z0, z1, z2
        else:
            Jw[0, i], Jw[1, i], Jw[2, i] = z0, z1, z2
            Jw[3, i], Jw[4, i], Jw[5, i] = 0.0, 0.0, 0.0
    return X


@kernel(fastmath=False, refcount=False)
def jacobian_ws(J, G, q, flags, out, ws):
    """Geometric Jacobian (6, n) of the end-effector origin, rows [v; w], in base axes or in
    end-effector axes with the LOCAL flag."""
    if not all_finite(q):
        return NONFINITE
    X = fk_jacobian(J, G, q, out)
    for i in range(J.shape[0], out.shape[1]):  # joints beyond a link's frame: no motion
        for r in range(6):
            out[r, i] = 0.0
    if flags & LOCAL:
        for i in range(J.shape[0]):
            for r in (0, 3):
                a0, a1, a2 = out[r, i], out[r + 1, i], out[r + 2, i]
                out[r, i] = X[0] * a0 + X[3] * a1 + X[6] * a2
                out[r + 1, i] = X[1] * a0 + X[4] * a1 + X[7] * a2
                out[r + 2, i] = X[2] * a0 + X[5] * a1 + X[8] * a2
    return 0 if finite_all(out) else OVERFLOW


@kernel(fastmath=False, refcount=False)
def jacobian_dot_qd_ws(J, G, q, qd, flags, out, ws):
    """``J_dot @ qd`` (6,) in world axes: the end-effector origin's classical acceleration
    and angular acceleration at ``qdd = 0``."""
    if not (all_finite(q) and all_finite(qd)):
        return NONFINITE
    n = J.shape[0]
    s = ws[:n * 12].reshape((n, 12))  # per joint: z, o, w of the link before, v of the axis point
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
        qk = qd[i] * J[i, C_GEAR]  # the joint's own rate (turn or slide) [rad/s or m/s]
        if J[i, C_KIND] != PRISMATIC:
            w0, w1, w2 = w0 + z0 * qk, w1 + z1 * qk, w2 + z2 * qk
            c0, c1, c2 = cross(w0, w1, w2, X[9] - o0, X[10] - o1, X[11] - o2)
            hqd = pitch(J, i) * qk  # a screw's slide along its axis
            v0, v1, v2 = vo0 + c0 + hqd * z0, vo1 + c1 + hqd * z1, vo2 + c2 + hqd * z2
        else:
            c0, c1, c2 = cross(w0, w1, w2, X[9] - p0, X[10] - p1, X[11] - p2)
            v0, v1, v2 = v0 + c0 + z0 * qk, v1 + c1 + z1 * qk, v2 + c2 + z2 * qk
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
        qk = qd[i] * J[i, C_GEAR]
        if J[i, C_KIND] != PRISMATIC:
            # d/dt of z x (p_E - o) + h z; o may slide along z (a screw), which z x drops
            a0, a1, a2 = cross(zd0, zd1, zd2, pe0 - s[i, 3], pe1 - s[i, 4], pe2 - s[i, 5])
            b0, b1, b2 = cross(z0, z1, z2, ve0 - s[i, 9], ve1 - s[i, 10], ve2 - s[i, 11])
            h = pitch(J, i)
            out[0] += (a0 + b0 + h * zd0) * qk
            out[1] += (a1 + b1 + h * zd1) * qk
            out[2] += (a2 + b2 + h * zd2) * qk
            out[3] += zd0 * qk
            out[4] += zd1 * qk
            out[5] += zd2 * qk
        else:
            out[0] += zd0 * qk
            out[1] += zd1 * qk
            out[2] += zd2 * qk
    return 0 if finite_all(out) else OVERFLOW
