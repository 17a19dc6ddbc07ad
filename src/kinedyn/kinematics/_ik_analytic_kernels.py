"""Compiled closed-form inverse kinematics (numba): every solution of one target
(``solve_one``), and ``solve_rows``, the one entry from Python, over a slice of a batch of
targets (one target: the slice ``0:1``) without the GIL, which
:func:`kinedyn._call.parallel_rows` shares among threads.

The joint geometry is :mod:`kinedyn.kernels.joint`'s (``link_pose``, ``axes_world``; poses
as 12-tuples, the layout of :mod:`kinedyn.compiled`); what is here is the geometry of the
sub-problems only:

- ``_angle_about``: the angle about an axis that turns one vector towards another;
- ``_cone``: the angles about ``k`` that put ``Rot(k, th) u`` at a given angle from ``w``,
  in half-angle form, so that it stays exact where the two solutions merge (``th`` near
  ``th0``: the wrist singularity; ``acos`` there loses half the digits);
- ``_pair``: the planar two-link triangle of two parallel axes, also in half-angle form;
- ``_dot_turn``: the angles with ``w . Rot(k, th) u = h`` (the first joint of a six-axis arm).

Targets travel as rows ``(B, 12)`` (rotation row-major, then position). Per target the
kernel writes up to ``KMAX`` rows into ``Q`` (B, KMAX, n) [rad, in ``[-pi, pi)``], their flags
``S`` (B, KMAX) (True: singular, a row standing for a continuum, whose moving joints are the
structure's, see ik_analytic), the row count, and for a target without solutions a status
code and a distance [m or rad].
"""
from __future__ import annotations

from math import atan2, cos, pi, sin, sqrt

import numpy as np

from kinedyn.compiled import C_AXIS, C_POINT, G_TOOL_P, G_TOOL_R
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import IDENTITY, compose, row_pose
from kinedyn.kernels.joint import axes_world, joint_local, link_pose
from kinedyn.kinematics._ik_kernels import check_targets, pack_poses

PLANAR2R = 0
PLANAR3R = 1
SPHERICAL = 2
UR = 3

KMAX = 8
TURN = 2.0 * pi

# status of a target (0: solved)
OK = 0
REACH = 1        # the arm (or its first two links) cannot reach the point; gap [m]
CYLINDER = 2     # the wrist point is inside the cylinder about axis 1 left by the offset; [m]
ORIENTATION = 3  # the point is reachable, the orientation is not; gap [rad]

# Geometry vector ``g`` (per robot, see ik_analytic._structure)
G_PTIP = 0       # 0:3 the wrist point (six axes) / axis-3 point (3R) in the last link frame;
#                  for the 2R the tip at q = 0 in the base frame
G_PCAR = 3       # 3:6 the wrist point in the frame of link 3 (spherical wrist)
G_H = 6          # offset of the wrist point from the plane of axis 2 (six axes)
G_TINV = 7       # 7:19 inverse of the tool pose (12-tuple)
G_SCALE = 19     # the robot's size [m]: position tolerances are relative to max(1, it)
G_ALPHA = 20     # angle [rad] between axis 5 and axis 4 (spherical) or 2 (UR), a constant
G_GAMMA = 21     # angle [rad] between axes 5 and 6
G_KIND = 22      # the structure: PLANAR2R, PLANAR3R, SPHERICAL or UR
NGEO = 23        # then the joints' lower limits (n) and upper limits (n)

# flags of a call
F_POSE = 1       # the target is a pose (else, for the 2R, a position)
F_NEAR = 2       # put each angle at the turn nearest ``near``
F_LIMITS = 4     # put each angle within the limits by whole turns; drop rows that cannot be
F_PACK = 8       # solve_rows packs and checks each row from its pose first

ACCEPT_TOL = 1e-9     # [m] (times max(1, size)) and [rad]: a row must reproduce the target
REACH_TOL = 1e-10     # [m] (times max(1, reach)): this close outside the reach counts as on it
ANGLE_TOL = 1e-10     # [rad]: this close outside a cone's range counts as on it
DUPLICATE_TOL = 1e-7  # [rad]: rows closer than this are one row
SINGULAR_TOL = 1e-10  # [-]: sine of the wrist angle below which a row is a continuum


# -- 3-vector helpers (tuples) ---------------------------------------------------------------

@kernel(internal=True)
def _dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


@kernel(internal=True)
def _cr(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


@kernel(internal=True)
def _sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


@kernel(internal=True)
def _axpy(s, a, b):
    """``s a + b``."""
    return (s * a[0] + b[0], s * a[1] + b[1], s * a[2] + b[2])


@kernel(internal=True)
def _norm(a):
    return sqrt(a[0] * a[0] + a[1] * a[1] + a[2] * a[2])


@kernel(internal=True)
def _vec_angle(a, b):
    """The angle [rad] in ``[0, pi]`` between two vectors (atan2: exact near 0 and pi)."""
    return atan2(_norm(_cr(a, b)), _dot(a, b))


@kernel(internal=True)
def _rotate(k, v, th):
    """``Rot(k, th) v`` for a unit axis ``k``."""
    c, s = cos(th), sin(th)
    kv = _dot(k, v) * (1.0 - c)
    x = _cr(k, v)
    return (v[0] * c + x[0] * s + k[0] * kv, v[1] * c + x[1] * s + k[1] * kv,
            v[2] * c + x[2] * s + k[2] * kv)


# -- poses (12-tuples) -----------------------------------------------------------------------

@kernel(internal=True)
def _inv(X):
    """Inverse of a rigid pose."""
    p0, p1, p2 = X[9], X[10], X[11]
    return (X[0], X[3], X[6], X[1], X[4], X[7], X[2], X[5], X[8],
            -(X[0] * p0 + X[3] * p1 + X[6] * p2), -(X[1] * p0 + X[4] * p1 + X[7] * p2),
            -(X[2] * p0 + X[5] * p1 + X[8] * p2))


@kernel(internal=True)
def _apply(X, v):
    """``X`` applied to the point ``v``."""
    return (X[0] * v[0] + X[1] * v[1] + X[2] * v[2] + X[9],
            X[3] * v[0] + X[4] * v[1] + X[5] * v[2] + X[10],
            X[6] * v[0] + X[7] * v[1] + X[8] * v[2] + X[11])


@kernel(internal=True)
def _rot(X, v):
    return (X[0] * v[0] + X[1] * v[1] + X[2] * v[2], X[3] * v[0] + X[4] * v[1] + X[5] * v[2],
            X[6] * v[0] + X[7] * v[1] + X[8] * v[2])


@kernel(internal=True)
def _rot_t(X, v):
    return (X[0] * v[0] + X[3] * v[1] + X[6] * v[2], X[1] * v[0] + X[4] * v[1] + X[7] * v[2],
            X[2] * v[0] + X[5] * v[1] + X[8] * v[2])


@kernel(internal=True)
def _rel_rot(A, B):
    """The rotation part of ``A B^T`` (12-tuple, zero position)."""
    return (A[0] * B[0] + A[1] * B[1] + A[2] * B[2], A[0] * B[3] + A[1] * B[4] + A[2] * B[5],
            A[0] * B[6] + A[1] * B[7] + A[2] * B[8],
            A[3] * B[0] + A[4] * B[1] + A[5] * B[2], A[3] * B[3] + A[4] * B[4] + A[5] * B[5],
            A[3] * B[6] + A[4] * B[7] + A[5] * B[8],
            A[6] * B[0] + A[7] * B[1] + A[8] * B[2], A[6] * B[3] + A[7] * B[4] + A[8] * B[5],
            A[6] * B[6] + A[7] * B[7] + A[8] * B[8], 0.0, 0.0, 0.0)


@kernel(internal=True)
def _angle_of(A, B, k):
    """The angle about the unit axis ``k`` (in A's frame) of ``A^T B = Rot(k, th)``."""
    # M = A^T B; sin from its skew part along k, cos from its trace.
    m01 = A[0] * B[1] + A[3] * B[4] + A[6] * B[7]
    m02 = A[0] * B[2] + A[3] * B[5] + A[6] * B[8]
    m10 = A[1] * B[0] + A[4] * B[3] + A[7] * B[6]
    m12 = A[1] * B[2] + A[4] * B[5] + A[7] * B[8]
    m20 = A[2] * B[0] + A[5] * B[3] + A[8] * B[6]
    m21 = A[2] * B[1] + A[5] * B[4] + A[8] * B[7]
    tr = (A[0] * B[0] + A[3] * B[3] + A[6] * B[6] + A[1] * B[1] + A[4] * B[4] + A[7] * B[7]
          + A[2] * B[2] + A[5] * B[5] + A[8] * B[8])
    s = 0.5 * (k[0] * (m21 - m12) + k[1] * (m02 - m20) + k[2] * (m10 - m01))
    return atan2(s, 0.5 * (tr - 1.0))


@kernel(internal=True)
def _chain(J, q1, q2, q3, upto):
    """Link pose ``upto`` (0-based) at ``q = (q1, q2, q3, 0, ...)``."""
    X = IDENTITY
    for i in range(upto + 1):
        qi = q1 if i == 0 else (q2 if i == 1 else (q3 if i == 2 else 0.0))
        X = link_pose(J, i, qi, X)
    return X


@kernel(fastmath=False, internal=True)
def _line(J, i, X):
    z0, z1, z2, o0, o1, o2 = axes_world(J, i, X)
    return (z0, z1, z2), (o0, o1, o2)


@kernel(internal=True)
def _wrap(a):
    """``a`` into ``[-pi, pi)``."""
    if -pi <= a < pi:
        return a
    b = (a + pi) % (2.0 * pi) - pi
    return b if b < pi else -pi


# -- sub-problems ----------------------------------------------------------------------------

@kernel(internal=True)
def _angle_about(k, u, v):
    """The angle about the unit axis ``k`` that turns ``u`` towards ``v``, and the product of
    the lengths of their parts normal to ``k`` (tiny: the angle is arbitrary)."""
    up = _axpy(-_dot(k, u), k, u)
    vp = _axpy(-_dot(k, v), k, v)
    return atan2(_dot(k, _cr(up, vp)), _dot(up, vp)), _norm(up) * _norm(vp)


@kernel(internal=True)
def _cone(k, u, w, beta, alpha, gamma):
    """``(th0, x, gap)``: ``Rot(k, th) u`` makes the angle ``beta`` with ``w`` at
    ``th = th0 +- x`` (``x`` in ``[0, pi]``); ``gap > 0`` [rad] when no ``th`` does.
    ``alpha = angle(k, w)`` and ``gamma = angle(k, u)`` are given (constants of the robot
    where it is used).

    With ``alpha = angle(k, w)``, ``gamma = angle(k, u)`` the spherical cosine rule
    ``cos beta = cos alpha cos gamma + sin alpha sin gamma cos x`` becomes, in products of
    sines, ``tan^2(x/2) = sin((beta+alpha-gamma)/2) sin((beta-alpha+gamma)/2) /
    (sin((alpha+gamma+beta)/2) sin((alpha+gamma-beta)/2))``: well conditioned at ``x = 0``
    and ``x = pi``.
    """
    th0, _ = _angle_about(k, u, w)
    lo = abs(alpha - gamma)
    hi = min(alpha + gamma, 2.0 * pi - alpha - gamma)
    gap = max(lo - beta, beta - hi, 0.0)
    if gap > ANGLE_TOL:
        return th0, 0.0, gap
    S = sin(0.5 * (beta + alpha - gamma)) * sin(0.5 * (beta - alpha + gamma))
    C = sin(0.5 * (alpha + gamma + beta)) * sin(0.5 * (alpha + gamma - beta))
    return th0, 2.0 * atan2(sqrt(max(S, 0.0)), sqrt(max(C, 0.0))), 0.0


@kernel(internal=True)
def _dot_turn(k, u, w, h):
    """``(th0, x, gap)``: ``w . Rot(k, th) u = h`` at ``th = th0 +- x``; ``gap > 0`` (in the
    units of ``h``) when ``|h - (k.u)(k.w)|`` exceeds the reachable amplitude."""
    ku, kw = _dot(k, u), _dot(k, w)
    up = _axpy(-ku, k, u)
    wp = _axpy(-kw, k, w)
    R = _norm(up) * _norm(wp)
    C = h - ku * kw
    th0, _ = _angle_about(k, up, wp)
    gap = abs(C) - R
    if gap > REACH_TOL * max(1.0, R):
        return th0, 0.0, gap
    if R < 1e-14:
        return 0.0, 0.0, 0.0
    C = max(-R, min(R, C))
    return th0, atan2(sqrt(max((R - C) * (R + C), 0.0)), C), 0.0


@kernel(internal=True)
def _plane(o1, n1, o2, P0):
    """The plane of motion of two parallel axes: unit ``e1``, ``e2`` normal to ``n1`` and the
    link vectors ``a = o2 - o1``, ``b = P0 - o2`` in it ``(ax, ay, bx, by)``."""
    a = _sub(o2, o1)
    ap = _axpy(-_dot(n1, a), n1, a)
    na = _norm(ap)
    if na > 1e-12:
        e1 = (ap[0] / na, ap[1] / na, ap[2] / na)
    else:
        v = (1.0, 0.0, 0.0) if abs(n1[0]) < 0.9 else (0.0, 1.0, 0.0)
        c = _cr(n1, v)
        nc = _norm(c)
        e1 = (c[0] / nc, c[1] / nc, c[2] / nc)
    e2 = _cr(n1, e1)
    b = _sub(P0, o2)
    return e1, e2, _dot(a, e1), _dot(a, e2), _dot(b, e1), _dot(b, e2)


@kernel(internal=True)
def _pair(o1, n1, o2, n2, P0, t, free):
    """The planar triangle: the angles ``(qa, qb)`` of two parallel axes (lines through
    ``o1``, ``o2``, directions ``n1``, ``n2 = +-n1``) that carry ``P0`` to ``t``.

    Returns ``(m, qa0, qb0, qa1, qb1, gap, folded)``: ``m`` solutions (0 to 2); ``gap`` [m]
    the distance to the reachable annulus and plane when ``m = 0``; ``folded`` when ``t`` is
    on the first axis with equal links, where every ``qa`` works (then ``qa = free``).
    SPEC.md's ``cos(phi) = (r^2 - l1^2 - l2^2) / (2 l1 l2)`` in half-angle form,
    ``tan^2(phi/2) = (l1+l2-r)(l1+l2+r) / ((r-l1+l2)(r+l1-l2))``, exact when stretched or
    folded; ``qb = s (phi + alpha - beta)`` with the links' angles ``alpha``, ``beta`` at
    zero, ``qa = atan2(t) - atan2(a + Rot(s qb) b)``.
    """
    s = 1.0 if _dot(n1, n2) > 0.0 else -1.0
    e1, e2, ax, ay, bx, by = _plane(o1, n1, o2, P0)
    t3 = _sub(t, o1)
    off = _dot(n1, t3) - _dot(n1, _sub(P0, o1))
    tx, ty = _dot(t3, e1), _dot(t3, e2)
    l1, l2, r = sqrt(ax * ax + ay * ay), sqrt(bx * bx + by * by), sqrt(tx * tx + ty * ty)
    scale = REACH_TOL * max(1.0, l1 + l2)
    A = (l1 + l2 - r) * (l1 + l2 + r)
    B = (r - l1 + l2) * (r + l1 - l2)
    gap = 0.0
    if A < 0.0:
        gap = r - (l1 + l2)
    elif B < 0.0:
        gap = abs(l1 - l2) - r
    if sqrt(gap * gap + off * off) > scale:
        return 0, 0.0, 0.0, 0.0, 0.0, sqrt(gap * gap + off * off), False
    alpha, beta = atan2(ay, ax), atan2(by, bx)
    if r <= scale:
        # On the first axis (equal links folded): atan2 of round-off would pick qa.
        return 1, free, s * (pi + alpha - beta), 0.0, 0.0, 0.0, True
    phi = 2.0 * atan2(sqrt(max(A, 0.0)), sqrt(max(B, 0.0)))
    at = atan2(ty, tx)
    qb0 = s * (phi + alpha - beta)
    qb1 = s * (-phi + alpha - beta)
    c0, s0 = cos(phi + alpha - beta), sin(phi + alpha - beta)
    c1, s1 = cos(-phi + alpha - beta), sin(-phi + alpha - beta)
    qa0 = at - atan2(ay + s0 * bx + c0 * by, ax + c0 * bx - s0 * by)
    qa1 = at - atan2(ay + s1 * bx + c1 * by, ax + c1 * bx - s1 * by)
    return 2, qa0, qb0, qa1, qb1, 0.0, False


# -- rows ------------------------------------------------------------------------------------

@kernel(internal=True)
def _accept(J, G, T, pose, tol_p, Q, S, m, X, start):
    """Keep row ``m`` (already written) if it reproduces the target and is new: returns the
    new row count. ``X`` is link ``start - 1``'s pose at the row's first ``start`` angles
    (the forward kinematics of the row continues from there). Angles are wrapped into
    ``[-pi, pi)`` afterwards."""
    n = J.shape[0]
    for i in range(start, n):
        X = link_pose(J, i, Q[m, i], X)
    X = compose(X, row_pose(G, G_TOOL_R, G_TOOL_P))
    for i in range(n):
        Q[m, i] = _wrap(Q[m, i])
    dp = sqrt((X[9] - T[9]) ** 2 + (X[10] - T[10]) ** 2 + (X[11] - T[11]) ** 2)
    if not dp <= tol_p:
        return m
    if pose:
        M = _rel_rot((T[0], T[1], T[2], T[3], T[4], T[5], T[6], T[7], T[8]), X)
        v = (M[7] - M[5], M[2] - M[6], M[3] - M[1])
        ang = atan2(0.5 * _norm(v), 0.5 * (M[0] + M[4] + M[8] - 1.0))
        if not ang <= ACCEPT_TOL:
            return m
    for r in range(m):
        far = 0.0
        for i in range(n):
            far = max(far, abs(_wrap(Q[m, i] - Q[r, i])))
        if far < DUPLICATE_TOL:
            S[r] = S[r] or S[m]
            return m
    return m + 1


@kernel(fastmath=False, internal=True)
def _put(Q, S, m, q, singular):
    for i in range(len(q)):
        Q[m, i] = q[i]
    S[m] = singular


# -- the structures --------------------------------------------------------------------------

@kernel(internal=True)
def _planar(J, G, g, T, pose, three, ref, Q, S):
    """Planar 2R (``three`` False: the tip at ``T``'s position) and 3R (pose targets)."""
    tol_p = ACCEPT_TOL * max(1.0, g[G_SCALE])
    X1 = link_pose(J, 0, 0.0, IDENTITY)
    X2 = link_pose(J, 1, 0.0, X1)
    n1, o1 = _line(J, 0, X1)
    n2, o2 = _line(J, 1, X2)
    X_t = (T[0], T[1], T[2], T[3], T[4], T[5], T[6], T[7], T[8], T[9], T[10], T[11])
    if three:
        X_B3 = compose(X_t, (g[G_TINV], g[G_TINV + 1], g[G_TINV + 2], g[G_TINV + 3],
                             g[G_TINV + 4], g[G_TINV + 5], g[G_TINV + 6], g[G_TINV + 7],
                             g[G_TINV + 8], g[G_TINV + 9], g[G_TINV + 10], g[G_TINV + 11]))
        t = _apply(X_B3, (g[G_PTIP], g[G_PTIP + 1], g[G_PTIP + 2]))
        _, P0 = _line(J, 2, link_pose(J, 2, 0.0, X2))
    else:
        X_B3 = X_t
        t = (T[9], T[10], T[11])
        P0 = (g[G_PTIP], g[G_PTIP + 1], g[G_PTIP + 2])
    mm, qa0, qb0, qa1, qb1, gap, folded = _pair(o1, n1, o2, n2, P0, t, ref[0])
    if mm == 0:
        return 0, REACH, gap
    m = 0
    k3 = (J[2, C_AXIS], J[2, C_AXIS + 1], J[2, C_AXIS + 2]) if three else (0.0, 0.0, 1.0)
    for b in range(mm):
        qa, qb = (qa0, qb0) if b == 0 else (qa1, qb1)
        if three:
            q3 = _angle_of(_chain(J, qa, qb, 0.0, 2), X_B3, k3)
            _put(Q, S, m, (qa, qb, q3), folded)
        else:
            _put(Q, S, m, (qa, qb), folded)
        m = _accept(J, G, T, pose, tol_p, Q, S, m, IDENTITY, 0)
    if m == 0:
        return 0, ORIENTATION, 0.0
    return m, OK, 0.0


@kernel(internal=True)
def _first_joint(J, g, P_t):
    """q1 of a six-axis arm: the plane of axis 2 (which holds the wrist point whatever the
    later joints do) must pass at the offset ``h`` from ``P_t``."""
    X1 = link_pose(J, 0, 0.0, IDENTITY)
    d0, p0 = _line(J, 0, X1)
    d1, _ = _line(J, 1, link_pose(J, 1, 0.0, X1))
    th0, x, gap = _dot_turn(d0, d1, _sub(P_t, p0), g[G_H])
    if gap > 0.0:
        scale = _norm(_axpy(-_dot(d1, d0), d0, d1))
        return th0, x, gap / scale
    return th0, x, 0.0


@kernel(internal=True)
def _six(J, G, g, T, kind, ref, Q, S):
    tol_p = ACCEPT_TOL * max(1.0, g[G_SCALE])
    X_t = (T[0], T[1], T[2], T[3], T[4], T[5], T[6], T[7], T[8], T[9], T[10], T[11])
    X_B6 = compose(X_t, (g[G_TINV], g[G_TINV + 1], g[G_TINV + 2], g[G_TINV + 3],
                         g[G_TINV + 4], g[G_TINV + 5], g[G_TINV + 6], g[G_TINV + 7],
                         g[G_TINV + 8], g[G_TINV + 9], g[G_TINV + 10], g[G_TINV + 11]))
    P_t = _apply(X_B6, (g[G_PTIP], g[G_PTIP + 1], g[G_PTIP + 2]))
    th0, x, gap = _first_joint(J, g, P_t)
    if gap > 0.0:
        return 0, CYLINDER, gap
    m = 0
    reach_gap = 1e300
    orient_gap = 1e300
    for b1 in range(2 if x > 0.0 else 1):
        q1 = th0 + x if b1 == 0 else th0 - x
        X1 = link_pose(J, 0, q1, IDENTITY)
        X2 = link_pose(J, 1, 0.0, X1)
        X3 = link_pose(J, 2, 0.0, X2)
        n1, o1 = _line(J, 1, X2)
        n2, o2 = _line(J, 2, X3)
        if kind == SPHERICAL:
            P0 = _apply(X3, (g[G_PCAR], g[G_PCAR + 1], g[G_PCAR + 2]))
            mm, qa0, qb0, qa1, qb1, gp, _ = _pair(o1, n1, o2, n2, P0, P_t, 0.0)
            if mm == 0:
                reach_gap = min(reach_gap, gp)
            for b2 in range(mm):
                q2, q3 = (qa0, qb0) if b2 == 0 else (qa1, qb1)
                Y3 = link_pose(J, 2, q3, link_pose(J, 1, q2, X1))
                Y4 = link_pose(J, 3, 0.0, Y3)
                Y5 = link_pose(J, 4, 0.0, Y4)
                Y6 = link_pose(J, 5, 0.0, Y5)
                k4, _ = _line(J, 3, Y4)
                k5, _ = _line(J, 4, Y5)
                k6, _ = _line(J, 5, Y6)
                Rd = _rel_rot(X_B6, Y6)   # = Rot(k4, q4) Rot(k5, q5) Rot(k6, q6)
                t = _rot(Rd, k6)
                beta = _vec_angle(k4, t)
                c0, cx, cg = _cone(k5, k6, k4, beta, g[G_ALPHA], g[G_GAMMA])
                if cg > 0.0:
                    orient_gap = min(orient_gap, cg)
                    continue
                singular = sin(beta) < SINGULAR_TOL
                for b3 in range(1 if singular or cx == 0.0 else 2):
                    q5 = c0 + cx if b3 == 0 else c0 - cx
                    if singular:
                        # A continuum: q4 free (q4 +- q6 fixed); the representative ref[3].
                        q4 = ref[3]
                    else:
                        q4, _ = _angle_about(k4, _rotate(k5, k6, q5), t)
                    # What is left for q6: Rot(k6, q6) = Rot(k5, -q5) Rot(k4, -q4) Rd.
                    e = _cr(k6, (1.0, 0.0, 0.0) if abs(k6[0]) < 0.9 else (0.0, 1.0, 0.0))
                    f = _rotate(k5, _rotate(k4, _rot(Rd, e), -q4), -q5)
                    q6, _ = _angle_about(k6, e, f)
                    _put(Q, S, m, (q1, q2, q3, q4, q5, q6), singular)
                    m = _accept(J, G, T, True, tol_p, Q, S, m, Y3, 3)
                    if m == KMAX:
                        return m, OK, 0.0
        else:  # UR: axes 2, 3, 4 parallel (n1); Rd = Rot(n1, q2 + q3 + q4) Rot(k5, q5) Rot(k6, q6)
            X4 = link_pose(J, 3, 0.0, X3)
            X5 = link_pose(J, 4, 0.0, X4)
            X6 = link_pose(J, 5, 0.0, X5)
            k5, _ = _line(J, 4, X5)
            k6, _ = _line(J, 5, X6)
            _, o4_0 = _line(J, 3, X4)
            Rd = _rel_rot(X_B6, X6)
            z6 = _rot(Rd, k6)
            beta = _vec_angle(n1, z6)
            c0, cx, cg = _cone(k5, k6, n1, beta, g[G_ALPHA], g[G_GAMMA])
            if cg > 0.0:
                orient_gap = min(orient_gap, cg)
                continue
            singular = sin(beta) < SINGULAR_TOL
            p4 = (J[3, C_POINT], J[3, C_POINT + 1], J[3, C_POINT + 2])
            a4 = (J[3, C_AXIS], J[3, C_AXIS + 1], J[3, C_AXIS + 2])
            for b3 in range(1 if singular or cx == 0.0 else 2):
                q5 = c0 + cx if b3 == 0 else c0 - cx
                X45 = joint_local(J, 4, q5)
                if singular:
                    # Axes 2, 3, 4 and 6 parallel: a planar 4R, q6 free over the arc that
                    # keeps axis 4 within the reach of links 2 and 3; the value nearest
                    # ref[5] on it.
                    q6, ok = _free_q6(J, X_B6, X45, p4, o1, n1, o2, o4_0, ref[5])
                    if not ok:
                        reach_gap = min(reach_gap, 0.0)
                        continue
                else:
                    q6, _ = _angle_about(k6, _rot_t(Rd, n1), _rotate(k5, n1, -q5))
                X_B4 = compose(X_B6, _inv(compose(X45, joint_local(J, 5, q6))))
                o4_t = _apply(X_B4, p4)
                mm, qa0, qb0, qa1, qb1, gp, _ = _pair(o1, n1, o2, n2, o4_0, o4_t, 0.0)
                if mm == 0:
                    reach_gap = min(reach_gap, gp)
                for b2 in range(mm):
                    q2, q3 = (qa0, qb0) if b2 == 0 else (qa1, qb1)
                    Y3 = link_pose(J, 2, q3, link_pose(J, 1, q2, X1))
                    q4 = _angle_of(link_pose(J, 3, 0.0, Y3), X_B4, a4)
                    _put(Q, S, m, (q1, q2, q3, q4, q5, q6), singular)
                    m = _accept(J, G, T, True, tol_p, Q, S, m, link_pose(J, 3, q4, Y3), 4)
                    if m == KMAX:
                        return m, OK, 0.0
    if m > 0:
        return m, OK, 0.0
    if reach_gap < 1e300:
        return 0, REACH, reach_gap
    if orient_gap < 1e300:
        return 0, ORIENTATION, orient_gap
    return 0, ORIENTATION, 0.0


@kernel(internal=True)
def _free_q6(J, X_B6, X45, p4, o1, n1, o2, o4_0, pref):
    """The UR wrist singularity: axis 4 sits, as q6 turns, on a circle about axis 6 (normal
    to n1); the arc of q6 where its distance from axis 2 is within ``[|l1 - l2|, l1 + l2]``,
    and on it the value nearest ``pref``. Returns ``(q6, ok)``."""
    e1, e2, ax, ay, bx, by = _plane(o1, n1, o2, o4_0)
    l1, l2 = sqrt(ax * ax + ay * ay), sqrt(bx * bx + by * by)
    # axis 4's point at q6 = 0, pi/2, pi: the circle c + cos(q6) u + sin(q6) v
    P = _apply(compose(X_B6, _inv(compose(X45, joint_local(J, 5, 0.0)))), p4)
    Pv = _apply(compose(X_B6, _inv(compose(X45, joint_local(J, 5, 0.5 * pi)))), p4)
    Pw = _apply(compose(X_B6, _inv(compose(X45, joint_local(J, 5, pi)))), p4)
    c = (0.5 * (P[0] + Pw[0]), 0.5 * (P[1] + Pw[1]), 0.5 * (P[2] + Pw[2]))
    u, v = _sub(P, c), _sub(Pv, c)
    w = _sub(c, o1)
    wx, wy = _dot(w, e1), _dot(w, e2)
    ux, uy, vx, vy = _dot(u, e1), _dot(u, e2), _dot(v, e1), _dot(v, e2)
    # r^2(q6) = A + Bc cos q6 + Bs sin q6
    A = wx * wx + wy * wy + 0.5 * (ux * ux + uy * uy + vx * vx + vy * vy)
    Bc, Bs = 2.0 * (wx * ux + wy * uy), 2.0 * (wx * vx + wy * vy)
    B = sqrt(Bc * Bc + Bs * Bs)
    rlo2, rhi2 = (l1 - l2) ** 2, (l1 + l2) ** 2
    if B < 1e-15:
        return pref, rlo2 <= A <= rhi2 or abs(A - rhi2) < 1e-12 or abs(A - rlo2) < 1e-12
    phc = atan2(Bs, Bc)
    clo, chi = (rlo2 - A) / B, (rhi2 - A) / B
    if clo > 1.0 + 1e-12 or chi < -1.0 - 1e-12:
        return pref, False
    amin = 0.0 if chi >= 1.0 else (pi if chi <= -1.0 else atan2(sqrt(1.0 - chi * chi), chi))
    amax = pi if clo <= -1.0 else (0.0 if clo >= 1.0 else atan2(sqrt(1.0 - clo * clo), clo))
    d = _wrap(pref - phc)
    # Off the arc: the nearest end, a little inside (the arm stretched exactly is a
    # boundary where round-off can tip the triangle out of reach).
    inset = min(1e-6, 0.5 * (amax - amin))
    ad = abs(d)
    if ad < amin:
        ad = amin + inset
    elif ad > amax:
        ad = amax - inset
    return _wrap(phc + (ad if d >= 0.0 else -ad)), True


@kernel(internal=True)
def _limit_rows(Q, S, m, lo, hi, near, use_near, limits):
    """Each angle of rows ``0..m-1`` by whole turns: to the turn nearest ``near`` (when
    ``use_near``), then into ``[lo, hi]`` where a turn fits; with ``limits`` the rows that no
    turn puts within the limits are dropped (the kept ones moved to the front). Returns the
    number kept."""
    n = Q.shape[1]
    kept = 0
    for r in range(m):
        ok = True
        for i in range(n):
            v = Q[r, i]
            if use_near:
                v = near[i] + _wrap(v - near[i])
            if limits:
                if v < lo[i]:
                    v += TURN * np.ceil((lo[i] - v) / TURN)
                elif v > hi[i]:
                    v -= TURN * np.ceil((v - hi[i]) / TURN)
                if v < lo[i] or v > hi[i]:
                    ok = False
            Q[r, i] = v
        if ok or not limits:
            if kept != r:
                for i in range(n):
                    Q[kept, i] = Q[r, i]
                S[kept] = S[r]
            kept += 1
    return kept


@kernel(fastmath=False, internal=True)
def solve_one(J, G, g, T, ref, near, flags, Q, S):
    """Every solution of one target row ``T`` (12,): ``(count, kept, status, gap)``, the
    rows ``0..kept-1`` of ``Q`` within the limits (flag ``F_LIMITS``) and at the turn nearest
    ``near`` (flag ``F_NEAR``); ``count`` the number before the limits. ``ref`` (n,): the
    values of free joints at a singular row."""
    kind = int(g[G_KIND])
    pose = (flags & F_POSE) != 0
    if kind == PLANAR2R:
        m, st, gp = _planar(J, G, g, T, pose, False, ref, Q, S)
    elif kind == PLANAR3R:
        m, st, gp = _planar(J, G, g, T, True, True, ref, Q, S)
    else:
        m, st, gp = _six(J, G, g, T, kind, ref, Q, S)
    kept = m
    use_near, limits = (flags & F_NEAR) != 0, (flags & F_LIMITS) != 0
    if limits or use_near:
        n = J.shape[0]
        kept = _limit_rows(Q, S, m, g[NGEO:NGEO + n], g[NGEO + n:NGEO + 2 * n], near,
                           use_near, limits)
    for r in range(kept, Q.shape[0]):
        S[r] = False
        for i in range(Q.shape[1]):
            Q[r, i] = np.nan
    return m, kept, st, gp


@kernel(fastmath=False, nogil=True)
def solve_rows(J, G, g, X, T, ref, near, flags, tol, Q, S, out, start, stop):
    """:func:`solve_one` over rows ``start:stop`` of ``T`` (B, 12), without the GIL (the
    rows of a batch are shared among threads, :func:`kinedyn._call.parallel_rows`);
    ``ref`` and ``near`` (1, n) or (B, n); ``out`` (B, 4) float: count, kept, status,
    gap. With ``F_PACK`` each row is first packed from the pose ``X[k]`` (B, 4, 4) and
    checked (finite, rigid within ``tol``, last row ``[0, 0, 0, 1]``): count -1 for a bad
    one. Without it ``X`` is not read (the rows were packed and checked by the caller)."""
    pr = 1 if ref.shape[0] > 1 else 0
    pn = 1 if near.shape[0] > 1 else 0
    for k in range(start, stop):
        if flags & F_PACK and (pack_poses(X[k:k + 1], T[k:k + 1]) >= 0
                               or check_targets(T[k:k + 1], 0, tol) >= 0):
            out[k, 0], out[k, 1], out[k, 2], out[k, 3] = -1.0, 0.0, 0.0, 0.0
            continue
        c, kk, s, d = solve_one(J, G, g, T[k], ref[k * pr], near[k * pn], flags, Q[k], S[k])
        out[k, 0], out[k, 1], out[k, 2], out[k, 3] = c, kk, s, d
    return -1
