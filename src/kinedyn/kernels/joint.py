"""Joint geometry for the compiled kernels: link poses, joint screws, inertias in the base.

Link frame ``i`` sits at ``X_{i-1} @ origin_i @ exp([S_i] q_i)`` (see :mod:`kinedyn.compiled`
for the packed columns). ``S_i`` is the joint's screw in link ``i``'s axes: a unit axis ``a``
through the point ``r`` for a revolute joint, ``(r x a, a)``; ``(a, 0)`` for a prismatic one;
``(r x a + h a, a)`` for a helical one of pitch ``h`` (rotation ``q`` about the axis and
translation ``h q`` along it). A helical joint is a revolute one plus the translation, so
the rotation code is shared and the pitch adds a term where it enters. A joint with a gear
ratio ``k`` (a Modern Robotics screw of norm ``k``) moves by ``k q``: its screw is ``k S``.
"""
from __future__ import annotations

from math import cos, sin

from kinedyn.compiled import (C_AXIS, C_GEAR, C_INERTIA, C_KIND, C_P, C_PITCH, C_POINT, C_R,
                              HELICAL, PRISMATIC, REVOLUTE)
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import IDENTITY, cross

__all__ = ["REVOLUTE", "PRISMATIC", "HELICAL", "is_revolute", "pitch", "link_pose", "joint_local",
           "screw_local", "screw_world", "axes_world", "inertia_world", "base_frame"]


@kernel(internal=True)
def is_revolute(J, i):
    return J[i, C_KIND] == REVOLUTE


@kernel(internal=True)
def pitch(J, i):
    """The translation per radian [m/rad] along joint ``i``'s axis: 0 but for a helical
    joint."""
    if J[i, C_KIND] == HELICAL:
        return J[i, C_PITCH]
    return 0.0


@kernel(internal=True)
def link_pose(J, i, qi, X):
    """``X @ origin_i @ exp([S_i] q_i)``: link ``i``'s pose from its parent's ``X``.

    Associated as ``(X @ origin) @ exp`` so that the common case of a revolute joint about
    one of its frame's axes (URDF, DH) rotates two columns instead of a 3x3 product.
    """
    qi = qi * J[i, C_GEAR]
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
    if J[i, C_KIND] == PRISMATIC:
        return (a00, a01, a02, a10, a11, a12, a20, a21, a22,
                p0 + (a00 * ax + a01 * ay + a02 * az) * qi,
                p1 + (a10 * ax + a11 * ay + a12 * az) * qi,
                p2 + (a20 * ax + a21 * ay + a22 * az) * qi)
    c, s = cos(qi), sin(qi)
    rx, ry, rz = J[i, C_POINT], J[i, C_POINT + 1], J[i, C_POINT + 2]
    if ax == 0.0 and ay == 0.0:  # about +-z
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
    if J[i, C_KIND] == HELICAL:
        # the screw's translation h q along the axis, which the rotation leaves fixed
        hq = J[i, C_PITCH] * qi
        t0, t1, t2 = t0 + hq * ax, t1 + hq * ay, t2 + hq * az
    return (b00, b01, b02, b10, b11, b12, b20, b21, b22,
            p0 + a00 * t0 + a01 * t1 + a02 * t2,
            p1 + a10 * t0 + a11 * t1 + a12 * t2,
            p2 + a20 * t0 + a21 * t1 + a22 * t2)


@kernel(internal=True)
def joint_local(J, i, qi):
    """``X_{L(i-1) L(i)}(q_i) = origin_i @ exp([S_i] q_i)`` (Featherstone's ``XJ Xtree``,
    as a pose of the child in the parent)."""
    return link_pose(J, i, qi, IDENTITY)


@kernel(internal=True)
def screw_local(J, i):
    """``S_i`` in link ``i``'s own coordinates (constant)."""
    ax, ay, az = J[i, C_AXIS], J[i, C_AXIS + 1], J[i, C_AXIS + 2]
    k = J[i, C_GEAR]
    if J[i, C_KIND] != PRISMATIC:
        v0, v1, v2 = cross(J[i, C_POINT], J[i, C_POINT + 1], J[i, C_POINT + 2], ax, ay, az)
        h = pitch(J, i)
        return (k * (v0 + h * ax), k * (v1 + h * ay), k * (v2 + h * az), k * ax, k * ay,
                k * az)
    return (k * ax, k * ay, k * az, 0.0, 0.0, 0.0)


@kernel(internal=True)
def axes_world(J, i, X):
    """Base-frame axis ``z`` and axis point ``o`` of joint ``i`` whose link pose is ``X``."""
    z0 = X[0] * J[i, C_AXIS] + X[1] * J[i, C_AXIS + 1] + X[2] * J[i, C_AXIS + 2]
    z1 = X[3] * J[i, C_AXIS] + X[4] * J[i, C_AXIS + 1] + X[5] * J[i, C_AXIS + 2]
    z2 = X[6] * J[i, C_AXIS] + X[7] * J[i, C_AXIS + 1] + X[8] * J[i, C_AXIS + 2]
    rx, ry, rz = J[i, C_POINT], J[i, C_POINT + 1], J[i, C_POINT + 2]
    o0 = X[0] * rx + X[1] * ry + X[2] * rz + X[9]
    o1 = X[3] * rx + X[4] * ry + X[5] * rz + X[10]
    o2 = X[6] * rx + X[7] * ry + X[8] * rz + X[11]
    return z0, z1, z2, o0, o1, o2


@kernel(internal=True)
def screw_world(J, i, X):
    """``S_i`` in base coordinates, about the base origin; ``X`` is link ``i``'s pose."""
    k = J[i, C_GEAR]
    ax, ay, az = k * J[i, C_AXIS], k * J[i, C_AXIS + 1], k * J[i, C_AXIS + 2]
    z0 = X[0] * ax + X[1] * ay + X[2] * az
    z1 = X[3] * ax + X[4] * ay + X[5] * az
    z2 = X[6] * ax + X[7] * ay + X[8] * az
    if J[i, C_KIND] != PRISMATIC:
        rx, ry, rz = J[i, C_POINT], J[i, C_POINT + 1], J[i, C_POINT + 2]
        o0 = X[0] * rx + X[1] * ry + X[2] * rz + X[9]
        o1 = X[3] * rx + X[4] * ry + X[5] * rz + X[10]
        o2 = X[6] * rx + X[7] * ry + X[8] * rz + X[11]
        # The base-origin point of a body turning about z through o moves at o x z (and
        # along z at h for a screw of pitch h).
        v0, v1, v2 = cross(o0, o1, o2, z0, z1, z2)
        h = pitch(J, i)
        return (v0 + h * z0, v1 + h * z1, v2 + h * z2, z0, z1, z2)
    return (z0, z1, z2, 0.0, 0.0, 0.0)


@kernel(internal=True)
def inertia_world(J, i, X):
    """Link ``i``'s 10 parameters about the base origin in base axes (``X`` its pose).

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
    return (m, g0 + m * p0, g1 + m * p1, g2 + m * p2,
            t00 * r00 + t01 * r01 + t02 * r02 - 2.0 * g0 * p0 - m * p0 * p0 + diag,
            t00 * r10 + t01 * r11 + t02 * r12 - (g0 * p1 + p0 * g1) - m * p0 * p1,
            t10 * r10 + t11 * r11 + t12 * r12 - 2.0 * g1 * p1 - m * p1 * p1 + diag,
            t00 * r20 + t01 * r21 + t02 * r22 - (g0 * p2 + p0 * g2) - m * p0 * p2,
            t10 * r20 + t11 * r21 + t12 * r22 - (g1 * p2 + p1 * g2) - m * p1 * p2,
            t20 * r20 + t21 * r21 + t22 * r22 - 2.0 * g2 * p2 - m * p2 * p2 + diag)


@kernel(internal=True)
def base_frame(J):
    """The pose the base-frame dynamics start from: base axes, origin at ``p_ref``, the
    translation of joint 0's origin (link 0's frame origin at ``q = 0``).

    Base-frame sums (composite inertias, screws) are taken about a point of the chain, not
    about the base origin, which may lie far away (a URDF rooted in a world frame): about
    the base origin, a base 1 km away costs ~1e-9 of relative accuracy in M. Starting the
    pass from ``(1, -p_ref)`` makes link 0's position ``p_ref - p_ref``, exactly 0, so every
    position is relative to ``p_ref`` without cancellation. ``M``, ``C``, ``qdd`` and ``K``
    do not depend on the point.
    """
    return (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -J[0, C_P], -J[0, C_P + 1],
            -J[0, C_P + 2])
