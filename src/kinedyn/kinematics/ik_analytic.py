"""Closed-form inverse kinematics: :func:`ik_analytic`, every solution at once.

The structure is read off the robot's geometry (joint axes as lines in the base frame at
``q = 0``; DH parameters are not needed, so URDF and DH models are treated alike). Two
lines are *parallel* when ``|d_i x d_j| < 1e-9`` and three lines *meet* when their common
nearest point is within ``1e-9 * (1 + size)`` m of each (size: the robot's extent at zero).
All joints must be revolute. Recognised, in this order:

``planar2r``  two parallel axes (SPEC.md's arm): both elbow branches, one when stretched or
              folded (equal links folded onto the first axis, where every ``q1`` works: one
              representative, ``q1 = 0``). Targets: a pose, a position ``(3,)`` or, for an
              arm in the base x-y plane, ``(2,)``.
``planar3r``  three parallel axes: a pose target (position and orientation in the plane),
              both branches.
``spherical`` six axes, the last three meeting in a wrist centre, axes 2 and 3 parallel and
              axis 1 not parallel to them (puma560 and the like): up to 8 solutions
              (shoulder left/right x elbow up/down x wrist flip).
``ur``        six axes, axes 2, 3, 4 parallel, axis 1 not parallel to them, axes 5 and 6
              meeting (the Universal Robots family): up to 8 solutions.

The solutions are built from the classical sub-problems (a point to a circle about one axis,
a vector to another about one or two axes, the planar two-link triangle), each one refined
by two Gauss-Newton steps and kept only if its forward kinematics reproduces the target
(position within ``1e-9`` m and angle within ``1e-9`` rad; in practice ~1e-15).
"""
from __future__ import annotations

from math import acos, atan2, hypot, sqrt

import numpy as np

from kinedyn._validate import check_pose_target, not_finite
from kinedyn.errors import JointLimitError, ModelError, ShapeError, UnreachableError
from kinedyn.kinematics._structure import require_planar_xy
from kinedyn.kinematics.forward import fk, link_poses
from kinedyn.spatial import log_so3, pose_error, pose_inverse, rot_axis

__all__ = ["ik_analytic"]

PARALLEL_TOL = 1e-9
MEET_TOL = 1e-9
ACCEPT_TOL = 1e-9     # [m] and [rad]: a solution must reproduce the target this well
RIGID_TOL = 1e-6      # how far from orthonormal a target rotation may be [-] (as kd.ik)
REACH_TOL = 1e-10     # [m]: a target this close outside the workspace counts as on it
DUPLICATE_TOL = 1e-7  # [rad]: solutions closer than this are one solution


# -- small vector algebra ------------------------------------------------------------------

def _unit(v):
    return v / np.linalg.norm(v)


def _cross(a, b):
    """``a x b`` of two 3-vectors (np.cross handles batches and is ~10x slower for one)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _angle_of(k, M):
    """The angle [rad] in ``[-pi, pi]`` of the rotation ``M`` about the unit axis ``k``
    (``M = Rot(k, angle)``): the rotation vector's component along ``k``."""
    return float(k @ log_so3(M))


def _angle_between(k, u, v):
    """Sub-problem 1: the angle about ``k`` that turns ``u`` towards ``v`` (0 when either is
    along ``k``, where every angle does)."""
    up, vp = u - (k @ u) * k, v - (k @ v) * k
    return atan2(float(k @ _cross(up, vp)), float(up @ vp))


def _dot_after_rotation(k, u, w, h):
    """Sub-problem 4: the angles ``th`` with ``w . Rot(k, th) u = h``.

    Returns (angles, gap): ``gap > 0`` when there is none, by how much ``|C|`` exceeds the
    reachable amplitude (in the units of ``h``).
    """
    ku, kw = k @ u, k @ w
    A = float(w @ u - ku * kw)
    B = float(w @ _cross(k, u))
    C = float(h - ku * kw)
    R = hypot(A, B)
    if abs(C) > R:
        gap = abs(C) - R
        if gap > REACH_TOL * max(1.0, R):
            return [], gap
        C = np.sign(C) * R
    if R < 1e-14:
        return [0.0], 0.0
    phi = atan2(B, A)
    d = acos(max(-1.0, min(1.0, C / R)))
    return ([phi + d, phi - d] if d > 0.0 else [phi]), 0.0


def _pair(o1, n1, o2, n2, P0, t, free=0.0):
    """The planar two-link triangle: angles ``(qa, qb)`` of two parallel axes (lines
    ``o1 + s n1``, ``o2 + s n2``, ``n2 = +-n1``) that carry the point ``P0`` (where it is with
    both angles 0) to ``t``.

    With the link vectors ``a = o2 - o1`` and ``b = P0 - o2`` projected on the plane normal to
    ``n1`` (lengths ``l1``, ``l2``, angles ``alpha``, ``beta``), SPEC.md's formulas, shifted
    by the angles of the links at zero:

        cos(phi) = (|t|^2 - l1^2 - l2^2) / (2 l1 l2),   qb = s (phi + alpha - beta)
        qa = atan2(t) - atan2(a + Rot(s qb) b)

    With equal link lengths and ``t`` on the first axis (the arm folded onto it) every
    ``qa`` is a solution: the one representative ``qa = free`` is returned.

    Returns (solutions, gap): gap [m] the distance from ``t`` to the reachable annulus (in
    the plane) and the plane's offset (out of it) when there is no solution.
    """
    s = 1.0 if n1 @ n2 > 0.0 else -1.0
    a3, b3, t3 = o2 - o1, P0 - o2, t - o1
    off = float(n1 @ (t3 - (a3 + b3)))  # out-of-plane mismatch
    a3p = a3 - (n1 @ a3) * n1
    if np.linalg.norm(a3p) > 1e-12:
        e1 = _unit(a3p)
    else:
        e1 = _unit(_cross(n1, [1.0, 0.0, 0.0] if abs(n1[0]) < 0.9 else [0.0, 1.0, 0.0]))
    e2 = _cross(n1, e1)
    ax, ay = float(a3 @ e1), float(a3 @ e2)
    bx, by = float(b3 @ e1), float(b3 @ e2)
    tx, ty = float(t3 @ e1), float(t3 @ e2)
    l1, l2, r = hypot(ax, ay), hypot(bx, by), hypot(tx, ty)
    if min(l1, l2) < 1e-12:
        raise ModelError("a link of the planar pair has zero length in the plane of motion, "
                         "so the closed form degenerates; use kd.ik (numerical) instead")
    alpha, beta = atan2(ay, ax), atan2(by, bx)
    c = (r * r - l1 * l1 - l2 * l2) / (2.0 * l1 * l2)
    gap = 0.0
    if c > 1.0:
        gap = r - (l1 + l2)
    elif c < -1.0:
        gap = abs(l1 - l2) - r
    if hypot(gap, off) > REACH_TOL * max(1.0, l1 + l2):
        return [], hypot(max(gap, 0.0), off)
    if r <= REACH_TOL * max(1.0, l1 + l2):
        # Folded onto the first axis: qa is free (atan2 of the round-off would pick two
        # arbitrary values); the elbow is the half turn that folds b back onto a.
        return [(float(free), s * (np.pi + alpha - beta))], 0.0
    phi = acos(max(-1.0, min(1.0, c)))
    out = []
    for ph in ((phi, -phi) if phi > 0.0 else (phi,)):
        qb = s * (ph + alpha - beta)
        cb, sb = np.cos(s * qb), np.sin(s * qb)
        ux, uy = ax + cb * bx - sb * by, ay + sb * bx + cb * by
        out.append((atan2(ty, tx) - atan2(uy, ux), qb))
    return out, 0.0


def _chain_X(joints, qs):
    """The product of ``origin @ exp([S] q)`` (4, 4) over consecutive revolute ``joints``
    at the angles ``qs`` (their rotations in one call)."""
    Rs = rot_axis(np.stack([j.axis for j in joints]), np.asarray(qs, dtype=float))
    X = np.eye(4)
    for j, R in zip(joints, Rs):
        E = np.eye(4)
        E[:3, :3] = R
        E[:3, 3] = j.point - R @ j.point
        X = X @ j.origin @ E
    return X


# -- structure -----------------------------------------------------------------------------

def _lines(robot, q):
    """World directions ``(n, 3)`` and points ``(n, 3)`` of the joint axes at ``q``."""
    X = link_poses(robot, q)[1:]
    d = np.einsum("kij,kj->ki", X[:, :3, :3], np.array([j.axis for j in robot.joints]))
    p = np.einsum("kij,kj->ki", X[:, :3, :3], np.array([j.point for j in robot.joints]))
    return d, p + X[:, :3, 3], X


def _meet(d, p, idx, size):
    """The point where the lines ``idx`` meet, or None."""
    A, b = np.zeros((3, 3)), np.zeros(3)
    for i in idx:
        P = np.eye(3) - np.outer(d[i], d[i])
        A += P
        b += P @ p[i]
    if np.linalg.cond(A) > 1e8:
        return None
    x = np.linalg.solve(A, b)
    for i in idx:
        r = x - p[i]
        if np.linalg.norm(r - (r @ d[i]) * d[i]) > MEET_TOL * (1.0 + size):
            return None
    return x


def _structure(robot):
    s = robot._cache.get("ik_analytic")
    if s is not None:
        return s
    if robot.is_symbolic:
        raise ModelError(f"robot {robot.name!r} has symbolic parameters; ik_analytic needs "
                         "numbers", robot.name)
    n = robot.n
    why = None
    if not robot.all_revolute:
        why = "it has prismatic joints (only all-revolute arms are covered)"
    else:
        q0 = np.zeros(n)
        d, p, X = _lines(robot, q0)
        size = float(np.max(np.abs(X[:, :3, 3]))) + float(np.linalg.norm(fk(robot, q0)[:3, 3]))
        par = lambda i, j: np.linalg.norm(np.cross(d[i], d[j])) < PARALLEL_TOL  # noqa: E731
        kind = None
        if n == 2 and par(0, 1):
            kind = "planar2r"
        elif n == 3 and par(0, 1) and par(1, 2):
            kind = "planar3r"
        elif n == 6 and par(1, 2) and not par(0, 1) and not par(3, 4) and not par(4, 5):
            W = _meet(d, p, (3, 4, 5), size)
            if W is not None:
                kind = "spherical"
            elif par(2, 3) and _meet(d, p, (4, 5), size) is not None:
                kind = "ur"
        if kind is None:
            why = ("its joint axes match no solved structure (planar 2R or 3R with parallel "
                   "axes; six joints with a spherical wrist and axes 2, 3 parallel; or the "
                   "UR layout with axes 2, 3, 4 parallel and axes 5, 6 meeting)")
        else:
            s = {"kind": kind, "size": size, "d": d, "p": p, "X": X}
            if kind in ("spherical", "ur"):
                P = _meet(d, p, (3, 4, 5) if kind == "spherical" else (4, 5), size)
                s["P"] = P
                # The wrist point in the frames that carry it: the tip link (to read it off
                # the target) and the link where it is first fixed (2 for the spherical
                # wrist, 3 for the UR wrist), to move it with the arm.
                s["P_tip"] = np.linalg.solve(X[5], np.append(P, 1.0))
                carrier = 2 if kind == "spherical" else 3
                s["P_carrier"] = np.linalg.solve(X[carrier], np.append(P, 1.0))
            if kind == "planar3r":
                s["P_tip"] = np.append(robot.joints[2].point, 1.0)
    if why is not None:
        raise ModelError(f"robot {robot.name!r} has no closed-form inverse kinematics in "
                         f"kinedyn: {why}; use kd.ik (numerical) instead", robot.name)
    robot._cache["ik_analytic"] = s
    return s


# -- the solvers per structure -------------------------------------------------------------

def _target(robot, kind, target, s):
    """The target as a pose ``X_BE`` (or None) and a position ``p_BE``."""
    try:
        t = np.asarray(target, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError("target", "(4, 4)", None, f"not a numeric array: {target!r:.80}") \
            from None
    if t.shape == (4, 4):
        check_pose_target(t, "target", RIGID_TOL)
        return t, t[:3, 3].copy()
    if kind == "planar2r" and t.shape in ((2,), (3,)):
        if not np.all(np.isfinite(t)):
            raise not_finite("target", t)
        if t.shape == (2,):
            require_planar_xy(robot, t.shape, "(3,) or (4, 4)")
            z = float(fk(robot, np.zeros(robot.n))[2, 3])
            t = np.array([t[0], t[1], z])
        return None, t
    expected = "(4, 4), (3,) or (2,)" if kind == "planar2r" else "(4, 4)"
    raise ShapeError("target", expected, t.shape,
                     "ik_analytic solves one target at a time" if t.ndim > 2 else "")


def _free_first(robot):
    """The representative of a free first joint: 0, or the nearest value within its limits."""
    return float(min(max(0.0, robot.lower[0]), robot.upper[0]))


def _solve_planar2r(robot, s, X_t, p_t):
    d, p = s["d"], s["p"]
    P0 = fk(robot, np.zeros(2))[:3, 3]
    sols, gap = _pair(p[0], d[0], p[1], d[1], P0, p_t, _free_first(robot))
    if not sols:
        raise UnreachableError(f"unreachable target: {p_t.round(6).tolist()} is outside the "
                               f"workspace of {robot.name!r} ({gap:.3g} m away)", gap, p_t)
    return [np.array(q) for q in sols]


def _solve_planar3r(robot, s, X_t, p_t):
    d, p = s["d"], s["p"]
    X_B3 = _last_link_target(robot, X_t)
    P_t = (X_B3 @ s["P_tip"])[:3]       # the third axis, where the target puts it
    P0 = p[2]                           # ... and where it is at q = 0
    sols, gap = _pair(p[0], d[0], p[1], d[1], P0, P_t, _free_first(robot))
    if not sols:
        raise UnreachableError(f"unreachable target: the pose puts the third joint at "
                               f"{P_t.round(6).tolist()}, outside the reach of the first two "
                               f"links ({gap:.3g} m away)", gap, X_t)
    out = []
    for qa, qb in sols:
        X3 = link_poses(robot, np.array([qa, qb, 0.0]))[3]
        q3 = _angle_of(robot.joints[2].axis, X3[:3, :3].T @ X_B3[:3, :3])
        out.append(np.array([qa, qb, q3]))
    return out


def _first_joint(robot, s, P_t):
    """q1 of a six-axis arm: axis 2's plane (which holds the wrist point ``P`` whatever
    joints 2, 3 (and 4) do) must pass at the right offset from ``P_t``. Two solutions
    (shoulder left and right), none inside the cylinder about axis 1 that the shoulder
    offset leaves empty."""
    d, p = s["d"], s["p"]
    h = float(d[1] @ (s["P"] - p[1]))        # offset of P from the plane of axis 2
    h += float(d[1] @ (p[1] - p[0]))
    angles, gap = _dot_after_rotation(d[0], d[1], P_t - p[0], h)
    if not angles:
        scale = np.linalg.norm(d[1] - (d[1] @ d[0]) * d[0])
        raise UnreachableError(
            f"unreachable target: it puts the wrist point at {P_t.round(6).tolist()}, inside "
            f"the cylinder about the first axis that the shoulder offset leaves unreachable "
            f"({gap / scale:.3g} m inside)", gap / scale, P_t)
    return angles


def _last_link_target(robot, X_t: np.ndarray) -> np.ndarray:
    """The last link's pose ``X_Bn`` that puts the end-effector frame at ``X_t``."""
    return X_t @ pose_inverse(robot.tool)


def _solve_spherical(robot, s, X_t, p_t):
    X_B6 = _last_link_target(robot, X_t)
    P_t = (X_B6 @ s["P_tip"])[:3]
    out, gaps = [], []
    for q1 in _first_joint(robot, s, P_t):
        q = np.array([q1, 0, 0, 0, 0, 0], dtype=float)
        d, p, X = _lines(robot, q)
        P0 = (X[2] @ s["P_carrier"])[:3]
        sols, gap = _pair(p[1], d[1], p[2], d[2], P0, P_t)
        gaps.append(gap)
        for q2, q3 in sols:
            q = np.array([q1, q2, q3, 0, 0, 0], dtype=float)
            dq, _, Xq = _lines(robot, q)
            k4, k5, k6 = dq[3], dq[4], dq[5]
            Rd = X_B6[:3, :3] @ Xq[5, :3, :3].T   # = Rot(k4, q4) Rot(k5, q5) Rot(k6, q6)
            for q4, q5, q6 in _three_axes(k4, k5, k6, Rd):
                out.append(np.array([q1, q2, q3, q4, q5, q6]))
    if not out:
        g = min(gaps) if gaps else 0.0
        raise UnreachableError(f"unreachable target: it puts the wrist centre at "
                               f"{P_t.round(6).tolist()}, beyond the reach of the arm "
                               f"({g:.3g} m away)", g, X_t)
    return out


def _three_axes(k1, k2, k3, Rd):
    """All ``(a, b, c)`` with ``Rot(k1, a) Rot(k2, b) Rot(k3, c) = Rd`` (sub-problem 2 for
    ``a, b``, then sub-problem 1 for ``c``)."""
    t = Rd @ k3
    rho = float(k1 @ k2)
    a1, a2 = float(k1 @ t), float(k2 @ k3)
    den = 1.0 - rho * rho
    al, be = (a1 - rho * a2) / den, (a2 - rho * a1) / den
    cr = _cross(k1, k2)
    g2 = (1.0 - al * al - be * be - 2.0 * al * be * rho) / float(cr @ cr)
    if g2 < -1e-10:
        return []
    g = sqrt(max(g2, 0.0))
    ab = []
    for gg in ((g, -g) if g > 1e-9 else (0.0,)):
        c = al * k1 + be * k2 + gg * cr
        ab.append((_angle_between(k1, c, t), _angle_between(k2, k3, c)))
    # Both branches at once: Rot(k1, a), Rot(k2, b) of each, then c off what is left.
    R = rot_axis(np.stack([k1, k2] * len(ab)), np.array(ab).ravel()).reshape(len(ab), 2, 3, 3)
    M = np.swapaxes(R[:, 0] @ R[:, 1], -1, -2) @ Rd
    cs = log_so3(M) @ k3
    return [(a, b, float(c)) for (a, b), c in zip(ab, cs)]


def _solve_ur(robot, s, X_t, p_t):
    J = robot.joints
    X_B6 = _last_link_target(robot, X_t)
    P_t = (X_B6 @ s["P_tip"])[:3]
    out, gaps = [], []
    for q1 in _first_joint(robot, s, P_t):
        q = np.array([q1, 0, 0, 0, 0, 0], dtype=float)
        d, p, X = _lines(robot, q)
        nrm, k5, k6 = d[1], d[4], d[5]
        Rd = X_B6[:3, :3] @ X[5, :3, :3].T  # = Rot(n, sigma) Rot(k5, q5) Rot(k6, q6)
        z6 = Rd @ k6
        q5s, gap = _dot_after_rotation(k5, k6, nrm, float(nrm @ z6))
        if not q5s:
            gaps.append(0.0)
            continue
        for q5 in q5s:
            q6 = _angle_between(k6, Rd.T @ nrm, rot_axis(k5, -q5) @ nrm)
            X_B3 = X_B6 @ pose_inverse(_chain_X(J[4:6], (q5, q6)))
            o4_t = (X_B3 @ np.append(J[3].point, 1.0))[:3]    # axis 4, where it must be
            o4_0 = p[3]                                       # ... and where it is now
            sols, gap = _pair(p[1], d[1], p[2], d[2], o4_0, o4_t)
            gaps.append(gap)
            for q2, q3 in sols:
                X3 = link_poses(robot, np.array([q1, q2, q3, 0, 0, 0], dtype=float))[4]
                q4 = _angle_of(J[3].axis, X3[:3, :3].T @ X_B3[:3, :3])
                out.append(np.array([q1, q2, q3, q4, q5, q6]))
    if not out:
        g = min(gaps) if gaps else 0.0
        raise UnreachableError(f"unreachable target: the pose is outside the workspace of "
                               f"{robot.name!r} ({g:.3g} m away)", g, X_t)
    return out


_SOLVERS = {"planar2r": _solve_planar2r, "planar3r": _solve_planar3r,
            "spherical": _solve_spherical, "ur": _solve_ur}


# -- the public function -------------------------------------------------------------------

def _wrap(q):
    return (q + np.pi) % (2.0 * np.pi) - np.pi


def _task_error(robot, Q, X_t, p_t):
    """The error ``(k, 6)`` ``[p_t - p; log(R_t R^T)]`` of the configurations ``Q`` (k, n),
    or ``(k, 3)`` (position only) when there is no target pose."""
    # One fk call per row: a handful of rows is cheaper on the single-configuration path
    # than on the parallel batched one; the rotation logs are then taken in one call.
    X = np.stack([fk(robot, q) for q in Q])
    if X_t is None:
        return p_t - X[:, :3, 3]
    return pose_error(X, X_t)


def _errors(robot, Q, X_t, p_t):
    """(position errors [m], angles [rad]) ``(k,)`` of ``Q`` (k, n); angles 0 for a position
    target."""
    e = _task_error(robot, Q, X_t, p_t)
    ae = np.linalg.norm(e[:, 3:], axis=-1) if X_t is not None else np.zeros(len(Q))
    return np.linalg.norm(e[:, :3], axis=-1), ae


def _polish(robot, Q, X_t, p_t):
    """Two Gauss-Newton steps from each closed-form solution (rows of ``Q`` (k, n)): they are
    exact up to the round-off of the trigonometry, which a stretched elbow amplifies. All
    rows at once, so the error (its rotation logs) is one call per step."""
    from kinedyn.kinematics.forward import jacobian

    Q = Q.copy()
    live = np.ones(len(Q), dtype=bool)
    for _ in range(2):
        e = _task_error(robot, Q, X_t, p_t)
        for i in np.flatnonzero(live):
            step = np.linalg.lstsq(jacobian(robot, Q[i])[:e.shape[1]], e[i], rcond=1e-10)[0]
            if np.max(np.abs(step)) > 1e-6:  # not a tiny correction: leave the row alone
                live[i] = False
            else:
                Q[i] += step
    return Q


def ik_analytic(robot, target, *, respect_limits: bool = True) -> np.ndarray:
    """Every closed-form inverse-kinematics solution of ``target``.

    Args:
        robot: an all-revolute :class:`~kinedyn.Robot` of one of the structures in this
            module's docstring (planar 2R and 3R, six axes with a spherical wrist, UR).
        target: a pose ``X_BE`` ``(4, 4)``; for a planar 2R arm also a position ``(3,)`` or
            ``(2,)`` (base x-y plane) [m]. One target per call.
        respect_limits: wrap each angle into the joint's limits by whole turns where that is
            possible and drop the solutions that cannot be; when none is left,
            :class:`~kinedyn.JointLimitError` is raised (the result is never empty). False:
            every solution, angles wrapped into ``[-pi, pi)``.

    Returns:
        ``(k, n)`` [rad], ``1 <= k <= 2`` (planar) or ``<= 8`` (six axes), each row
        reproducing the target under :func:`~kinedyn.fk` to ``1e-9`` (in practice ~1e-15).
        Rows closer than ``1e-7`` rad are merged, so a stretched or folded planar arm has one
        solution. Infinitely many solutions (a planar arm with equal first two links folded
        onto its first axis, e.g. a 2R arm with ``l1 == l2`` at target ``(0, 0)``, where
        every ``q1`` works): one representative is returned, ``q1 = 0`` (or the value
        within ``q1``'s limits nearest 0) with the elbow folded (``q2 = -pi``).

    Raises:
        ModelError: the robot has no closed form here (the message says why).
        UnreachableError: the target is outside the workspace; ``.distance`` [m] is the
            distance of the target (planar arms) or of the wrist point (six-axis arms) to
            its reachable set.
        JointLimitError: ``respect_limits`` and every solution violates the joint limits;
            it names the first joint at fault (``.joint``, ``.value``, ``.lower``,
            ``.upper``) of the solution nearest to the limits, and the message how many
            solutions there were.
        ShapeError: a target of the wrong shape, not finite, or not a rigid pose.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> kd.ik_analytic(arm, [1.0, 1.0]).round(6)
    array([[ 0.      ,  1.570796],
           [ 1.570796, -1.570796]])
    """
    s = _structure(robot)
    X_t, p_t = _target(robot, s["kind"], target, s)
    raw = _SOLVERS[s["kind"]](robot, s, X_t, p_t)
    tol = ACCEPT_TOL * max(1.0, s["size"])
    lo, hi = robot.lower, robot.upper
    Q = _polish(robot, _wrap(np.array(raw, dtype=float).reshape(len(raw), robot.n)), X_t,
                p_t)
    pe, ae = _errors(robot, Q, X_t, p_t)
    sols = []
    for q, p_err, a_err in zip(Q, pe, ae):
        if p_err > tol or a_err > ACCEPT_TOL:
            continue
        q = _wrap(q)
        if any(np.max(np.abs(_wrap(q - r))) < DUPLICATE_TOL for r in sols):
            continue
        sols.append(q)
    if not sols:
        raise UnreachableError(f"unreachable target: outside the workspace of {robot.name!r} "
                               "(no closed-form candidate reproduces it: the orientation cannot "
                               "be reached)", 0.0, target)
    if respect_limits:
        kept, outside = [], []
        for q in sols:
            over = _into_limits(q, lo, hi)
            if np.any(over > 0.0):
                outside.append((float(np.sum(over)), q, over))
            else:
                kept.append(q)
        if not kept:
            raise _limit_error(robot, outside)
        sols = kept
    return np.array(sols, dtype=float).reshape(len(sols), robot.n)


def _into_limits(q, lo, hi):
    """Shift each angle of ``q`` (in place) by whole turns into ``[lo, hi]`` where possible,
    else to the turn nearest the interval; returns how far each one stays outside [rad]."""
    turn = 2.0 * np.pi
    over = np.zeros(len(q))
    for k in range(len(q)):
        if q[k] < lo[k]:
            q[k] += turn * np.ceil((lo[k] - q[k]) / turn)
        elif q[k] > hi[k]:
            q[k] -= turn * np.ceil((q[k] - hi[k]) / turn)
        # Still outside: no turn fits the interval; take the turn nearer to it.
        if q[k] > hi[k] and lo[k] - (q[k] - turn) < q[k] - hi[k]:
            q[k] -= turn
        elif q[k] < lo[k] and (q[k] + turn) - hi[k] < lo[k] - q[k]:
            q[k] += turn
        over[k] = max(lo[k] - q[k], q[k] - hi[k], 0.0)
    return over


def _limit_error(robot, outside) -> JointLimitError:
    """Every solution is outside the limits: name the first joint at fault in the solution
    that is the least outside them (the sum of the excesses)."""
    _, q, over = min(outside, key=lambda o: o[0])
    k = int(np.argmax(over > 0.0))
    j = robot.joints[k]
    lo, hi = robot.lower[k], robot.upper[k]
    which = (f"all {len(outside)} closed-form solutions violate joint limits; the nearest"
             if len(outside) > 1 else "the only closed-form solution violates joint limits; it")
    return JointLimitError(
        j.name, q[k], lo, hi,
        message=f"{which} violates joint {j.name!r} (value {q[k]:.6g} outside "
                f"[{lo:.6g}, {hi:.6g}]); pass respect_limits=False to get "
                f"{'them all' if len(outside) > 1 else 'it'}")
