"""Closed-form inverse kinematics: :func:`ik_analytic`, every solution at once.

The structure is read off the robot's geometry (:func:`kinedyn.kinematics._structure.
closed_form`: joint axes as lines in the base frame at ``q = 0``; DH parameters are not
needed, so URDF and DH models are treated alike). Two lines are *parallel* when
``|d_i x d_j| < 1e-9`` and lines *meet* when their common nearest point is within
``1e-9 * (1 + size)`` m of each (size: the robot's extent at zero). All joints must be
revolute. Recognised, in this order:

``planar2r``  two parallel axes (SPEC.md's arm): both elbow branches, one when stretched or
              folded. Targets: a pose, a position ``(3,)`` or, for an arm in the base x-y
              plane, ``(2,)``.
``planar3r``  three parallel axes: a pose target (position and orientation in the plane),
              both branches.
``spherical`` six axes, the last three meeting in a wrist centre, axes 2 and 3 parallel and
              axis 1 not parallel to them (puma560 and the like): up to 8 solutions
              (shoulder left/right x elbow up/down x wrist flip).
``ur``        six axes, axes 2, 3, 4 parallel, axis 1 not parallel to them, axes 5 and 6
              meeting (the Universal Robots family, DH or URDF): up to 8 solutions.

The solutions are built from the classical sub-problems in forms that stay exact where
branches merge (half-angle formulas for the triangle and for the wrist angle, ``atan2``
throughout; :mod:`kinedyn.kinematics._ik_analytic_kernels`, compiled, batched over targets)
and each row is kept only if its forward kinematics reproduces the target (position within
``1e-9 * max(1, size)`` m and angle within ``1e-9`` rad; in practice ~1e-15).

**Singular rows.** Where the solutions form a continuum one row stands for it and is marked
``singular``; ``free`` marks the joints that move along it:

- wrist singularity of a spherical wrist (``q5`` at 0 or pi for puma560: axes 4 and 6 in
  line): ``q4`` and ``q6`` are free with ``q4 +- q6`` fixed; the row has ``q4 = 0`` (or
  ``near``'s ``q4``). The two wrist-flip branches of that arm branch are then one
  continuum; the other arm branches (shoulder x elbow) put the wrist elsewhere, with
  ``q5 != 0``, and keep their two flips each: puma560 at ``q5 = 0`` has 7 rows, 1 singular.
- wrist singularity of a UR arm (axes 2, 3, 4 and 6 parallel): a planar 4R, ``q6`` free over
  the arc that keeps the wrist within the arm's reach, ``q2, q3, q4`` following it; the row has
  the ``q6`` on that arc nearest 0 (or ``near``'s ``q6``): one singular row per elbow
  branch of that shoulder branch (the other shoulder has ``q5 != 0``).
- a planar arm with equal first links folded onto its first axis: ``q1`` free (and ``q3`` of
  the 3R following it); the row has ``q1 = 0`` (or ``near``'s) within ``q1``'s limits.

A row is singular when the sine of its wrist angle is below ``SINGULAR_TOL = 1e-10``: there
the free joints can take any value and the target is still met to ``1e-9``. Nearer than that
to the singularity but not within it (e.g. ``q5 = 1e-8``) the rows are regular and exact,
though ``q4`` and ``q6`` are then ill-conditioned (an error of ``1e-16 / sin(q5)`` rad that
does not move the end effector).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kinedyn._call import entry, parallel_rows
from kinedyn._validate import RIGID_TOL, joint_array, not_finite, pose_target_error
from kinedyn.compiled import compiled
from kinedyn.errors import ArgumentError, JointLimitError, ShapeError, UnreachableError
from kinedyn.kinematics import _ik_analytic_kernels as K
from kinedyn.kinematics._ik_kernels import check_targets, pack_poses, POSE
from kinedyn.model._memo import memo
from kinedyn.kinematics._structure import beyond_boundary, closed_form, require_planar_xy
from kinedyn.spatial import pose_inverse

__all__ = ["ik_analytic", "AnalyticIKResult"]

ACCEPT_TOL = K.ACCEPT_TOL
SINGULAR_TOL = K.SINGULAR_TOL
TURN = K.TURN
# Rows per thread of a batch at least: a six-axis target takes a few us (a planar one ~1 us),
# handing a slice to the thread pool ~20 us.
MIN_ROWS = 32
_NO_POSES = np.zeros((1, 4, 4))  # solve_rows's poses, not read without F_PACK

_KINDS = {"planar2r": K.PLANAR2R, "planar3r": K.PLANAR3R, "spherical": K.SPHERICAL,
          "ur": K.UR}
_FREE = {"planar2r": (0,), "planar3r": (0, 2), "spherical": (3, 5), "ur": (1, 2, 3, 5)}


@dataclass(frozen=True)
class AnalyticIKResult:
    """Every closed-form solution of a target (``ik_analytic(..., full=True)``).

    For one target the fields describe its ``k`` rows; for a batch of targets ``(...)`` they
    are padded to the largest ``k`` of the batch and ``valid`` says which rows are solutions.

    Attributes:
        q: ``(..., k, n)`` [rad] the solutions (NaN in rows that are not ``valid``).
        singular: ``(..., k)`` bool: the row stands for a continuum of solutions (a wrist
            singularity, or a folded planar arm; see the module docstring).
        free: ``(..., k, n)`` bool: the joints that move along that continuum (all False in a
            regular row). At the wrist singularity of puma560 ``q4`` and ``q6`` (``q4 +- q6``
            fixed); of a UR arm ``q6`` free with ``q2, q3, q4`` following.
        valid: ``(..., k)`` bool: the row is a solution (all True for one target).
        count: ``(...)`` int: the number of valid rows.
        distance: ``(...)`` [m] for an unreachable target its distance (of the target, or
            of the wrist point) to the reachable set, 0 when the position is reachable but
            not the orientation; NaN for a target with solutions.
        multi_turn: ``(n,)`` bool: joints whose limits span more than one turn, where each
            row has equivalents ``q +- 2 pi`` within the limits (all of them with
            ``all_turns=True``).
        message: a sentence (an object array of them for a batch).
    """

    q: np.ndarray
    singular: np.ndarray
    free: np.ndarray
    valid: np.ndarray
    count: Any
    distance: Any
    multi_turn: np.ndarray
    _describe: Any = field(default=None, repr=False, compare=False)

    @property
    def message(self):
        """A sentence (an object array of them for a batch), built when read."""
        return self._describe()

    def __len__(self) -> int:
        return int(self.q.shape[-2])

    def _summary(self):
        """``(title, rows)`` of the printouts: the solutions, not the padded arrays."""
        from kinedyn import _summary as s

        n = self.q.shape[-1]
        if self.q.ndim > 2:  # a batch of targets
            counts = np.asarray(self.count)
            title = (f"AnalyticIKResult: {counts.size} targets {self.q.shape[:-2]}, "
                     f"{int(counts.min())} to {int(counts.max())} solutions each, {n} joints")
            rows = [("unreachable", f"{int(np.sum(counts == 0))} of {counts.size} targets"),
                    ("arrays", f"q {s.shape(self.q)}; singular, valid "
                     f"{s.shape(self.valid)}; count, distance {s.shape(self.count)}")]
        else:
            k = int(self.count)
            sing = int(np.sum(self.singular[self.valid]))
            title = (f"AnalyticIKResult: {k} solution{'s' if k != 1 else ''}"
                     + (f" ({sing} singular)" if sing else "") + f", {n} joints")
            rows = [(f"q[{r}]" + (" singular" if self.singular[r] else ""), s.vec(self.q[r]))
                    for r in range(self.q.shape[0]) if self.valid[r]]
            if k == 0:
                rows.append(("distance", f"{float(self.distance):.4g} m"))
        if np.any(self.multi_turn):
            rows.append(("multi_turn", ", ".join(f"q{j + 1}" for j in
                                                 np.flatnonzero(self.multi_turn))))
        if self.q.ndim == 2:
            rows.append(("message", self.message))
        return title, rows

    def __repr__(self) -> str:
        from kinedyn import _summary

        return _summary.text(*self._summary())

    def _repr_html_(self) -> str:
        from kinedyn import _summary

        return _summary.table(*self._summary())


def _setup(robot) -> dict:
    """Per-robot data (cached): packed arrays, the kernel's geometry vector, limits."""
    return memo(robot, "ik_analytic", lambda: _build_setup(robot))


def _build_setup(robot) -> dict:
    st = closed_form(robot)
    kind, d, p, X = st["kind"], st["d"], st["p"], st["X"]
    lo = np.asarray(robot.lower, dtype=float)
    hi = np.asarray(robot.upper, dtype=float)
    g = np.zeros(K.NGEO + 2 * robot.n)
    g[K.NGEO:K.NGEO + robot.n], g[K.NGEO + robot.n:] = lo, hi
    g[K.G_KIND] = _KINDS[kind]
    g[K.G_TINV:K.G_TINV + 12] = _row(pose_inverse(robot.tool))
    g[K.G_SCALE] = st["size"]
    from kinedyn.kinematics.forward import fk

    if kind == "planar2r":
        g[K.G_PTIP:K.G_PTIP + 3] = fk(robot, np.zeros(2))[:3, 3]
        _check_links(robot, p[0], d[0], p[1], g[K.G_PTIP:K.G_PTIP + 3])
    elif kind == "planar3r":
        g[K.G_PTIP:K.G_PTIP + 3] = robot.joints[2].point
        _check_links(robot, p[0], d[0], p[1], p[2])
    else:
        P = st["P"]
        g[K.G_PTIP:K.G_PTIP + 3] = np.linalg.solve(X[5], np.append(P, 1.0))[:3]
        g[K.G_PCAR:K.G_PCAR + 3] = np.linalg.solve(X[2], np.append(P, 1.0))[:3]
        g[K.G_H] = float(d[1] @ (P - p[0]))
        _check_links(robot, p[1], d[1], p[2], P if kind == "spherical" else p[3])
        w = d[3] if kind == "spherical" else d[1]
        g[K.G_ALPHA] = np.arctan2(np.linalg.norm(np.cross(d[4], w)), d[4] @ w)
        g[K.G_GAMMA] = np.arctan2(np.linalg.norm(np.cross(d[4], d[5])), d[4] @ d[5])
    c = compiled(robot)
    free = np.zeros(robot.n, dtype=bool)
    free[list(_FREE[kind])] = True
    wide = (hi - lo) > TURN
    return {"kind": kind, "J": c.J, "G": c.G, "g": g, "lo": lo, "hi": hi, "n": robot.n,
            "free": free, "wide": wide, "turns": wide & np.isfinite(lo) & np.isfinite(hi),
            "ref0": np.clip(0.0, lo, hi)[None].copy()}


def _row(X):
    return np.concatenate([X[:3, :3].ravel(), X[:3, 3]])


def _check_links(robot, o1, n1, o2, P0) -> None:
    """A link of the planar pair with zero length in its plane degenerates the triangle."""
    for v in (o2 - o1, P0 - o2):
        if np.linalg.norm(v - (n1 @ v) * n1) < 1e-12:
            from kinedyn.errors import ModelError

            raise ModelError("a link of the planar pair has zero length in the plane of "
                             "motion, so the closed form degenerates; use kd.ik (numerical) "
                             "instead", robot.name)


def _targets(robot, s, target):
    """Targets as rows ``(B, 12)``, whether they are poses, the batch shape and the array."""
    t = target if type(target) is np.ndarray and target.dtype == np.float64 else None
    if t is None:
        try:
            t = np.asarray(target, dtype=np.float64)
        except (TypeError, ValueError):
            raise ShapeError("target", "(4, 4)", None,
                             f"not a numeric array: {target!r:.80}") from None
    planar2 = s["kind"] == "planar2r"
    if t.ndim >= 2 and t.shape[-2:] == (4, 4):
        batch = t.shape[:-2]
        flat = np.ascontiguousarray(t).reshape(-1, 4, 4)
        T = np.empty((flat.shape[0], 12))
        if pack_poses(flat, T) >= 0 or check_targets(T, POSE, RIGID_TOL) >= 0:
            err = pose_target_error(t, "target", RIGID_TOL)
            raise err if err is not None else ShapeError("target", "a rigid pose", t.shape)
        return T, True, batch, t
    if planar2 and t.ndim >= 1 and t.shape[-1] in (2, 3):
        if not np.all(np.isfinite(t)):
            raise not_finite("target", t)
        batch = t.shape[:-1]
        flat = t.reshape(-1, t.shape[-1])
        T = np.zeros((flat.shape[0], 12))
        T[:, 0] = T[:, 4] = T[:, 8] = 1.0
        if t.shape[-1] == 2:
            require_planar_xy(robot, t.shape, "(3,) or (4, 4)")
            T[:, 9:11] = flat
            T[:, 11] = s["g"][K.G_PTIP + 2]  # the plane of motion
        else:
            T[:, 9:12] = flat
        return T, False, batch, t
    expected = "(..., 4, 4), (..., 3) or (..., 2)" if planar2 else "(..., 4, 4)"
    raise ShapeError("target", expected, t.shape)


def _solve(s, T, pose, ref, near, limits):
    """The kernel over the rows ``T`` (B, 12): padded rows ``(B, KMAX, n)``, singular flags,
    raw and kept counts, status, gaps."""
    B, n = T.shape[0], s["n"]
    Q = np.empty((B, K.KMAX, n))
    S = np.empty((B, K.KMAX), dtype=np.bool_)
    flags = (K.F_POSE if pose else 0) | (K.F_LIMITS if limits else 0)
    if near is None:
        near = s["ref0"]
    else:
        flags |= K.F_NEAR
    out = np.empty((B, 4))
    parallel_rows(K.solve_rows, (s["J"], s["G"], s["g"], _NO_POSES, T, ref, near, flags,
                                 RIGID_TOL, Q, S, out), B, min_rows=MIN_ROWS)
    return (Q, S, out[:, 0].astype(np.int64), out[:, 1].astype(np.int64),
            out[:, 2].astype(np.int64), out[:, 3])


def _wrapped(a):
    return (a + np.pi) % TURN - np.pi


def _order(Q, valid, near):
    """Row order: valid rows first; with ``near`` by wrapped distance to it, then by plain
    distance (turn equivalents)."""
    if near is None:
        return np.argsort(~valid, axis=-1, kind="stable")
    diff = Q - near[..., None, :]
    dw = np.where(valid, np.linalg.norm(_wrapped(diff), axis=-1), np.inf)
    dp = np.where(valid, np.linalg.norm(diff, axis=-1), np.inf)
    return np.lexsort((dp, np.round(dw, 12)), axis=-1)


def _take(a, idx):
    return np.take_along_axis(a, idx.reshape(idx.shape + (1,) * (a.ndim - idx.ndim)), axis=1)


def _expand_turns(q, lo, hi, wide):
    """Every whole-turn equivalent of the row ``q`` (n,) within the limits (joints in
    ``wide``, whose limits are finite): ``(m, n)``."""
    rows = [q]
    for j in np.flatnonzero(wide):
        vals = q[j] + TURN * np.arange(np.ceil((lo[j] - q[j]) / TURN),
                                       np.floor((hi[j] - q[j]) / TURN) + 1)
        if len(vals) > 1:
            rows = [np.concatenate([r[:j], [v], r[j + 1:]]) for r in rows for v in vals]
    return np.array(rows)


def ik_analytic(robot, target, *, respect_limits: bool = True, full: bool = False,
                all_turns: bool = False, near=None):
    """Every closed-form inverse-kinematics solution of ``target``.

    Args:
        robot: an all-revolute :class:`~kinedyn.Robot` of one of the structures in this
            module's docstring (planar 2R and 3R, six axes with a spherical wrist, UR).
        target: a pose ``X_BE`` ``(4, 4)``; for a planar 2R arm also a position ``(3,)`` or
            ``(2,)`` (base x-y plane) [m]. With ``full=True`` also a batch ``(..., 4, 4)``
            (``(..., 3)``, ``(..., 2)``).
        respect_limits: put each angle within the joint's limits by whole turns where that is
            possible and drop the solutions that cannot be; for one target, when none is
            left, :class:`~kinedyn.JointLimitError` is raised (the result is never empty).
            False: every solution, angles in ``[-pi, pi)`` (or the turn nearest ``near``).
        full: return an :class:`AnalyticIKResult` (which rows are singular, the free joints
            of each, the joints with several turns) instead of the bare array; needed for a
            batch of targets.
        all_turns: also every whole-turn equivalent within the limits of joints whose
            limits span more than one turn (UR5's ``+-2 pi``: each joint twice, so up to
            ``8 * 2**6`` rows). Joints without limits keep their one value in
            ``[-pi, pi)`` (or nearest ``near``).
        near: ``(n,)`` or ``(..., n)`` [rad] a configuration (the robot's current one): the
            rows are ordered by wrapped distance to it (nearest first; turn equivalents by
            plain distance), each angle takes the turn nearest it within the limits, and a
            singular row's free joint takes its value from it.

    Returns:
        ``(k, n)`` [rad] (or an :class:`AnalyticIKResult` with ``full=True``),
        ``1 <= k <= 2`` (planar) or ``<= 8`` (six axes) without ``all_turns``, each row
        reproducing the target under :func:`~kinedyn.fk` to ``1e-9`` (in practice
        ~1e-15). Rows closer than ``1e-7`` rad are merged; a continuum is one singular row.
        Without ``near`` the order is shoulder, elbow, wrist branch.

    Raises:
        ModelError: the robot has no closed form here (the message says why).
        UnreachableError: (one target) the target is outside the workspace; ``.distance``
            [m] is the distance of the target (planar arms) or of the wrist point (six-axis
            arms) to its reachable set. A batch reports it in ``count`` and ``distance``.
        JointLimitError: (one target) ``respect_limits`` and every solution violates the
            joint limits; it names the first joint at fault (``.joint``, ``.value``,
            ``.lower``, ``.upper``) of the solution nearest to the limits, and the message
            how many solutions there were.
        ShapeError: a target of the wrong shape, not finite, or not a rigid pose; a batch
            without ``full=True``; a ``near`` of the wrong shape or not finite.
        ArgumentError: ``respect_limits``, ``full`` or ``all_turns`` not a bool.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> kd.ik_analytic(arm, [1.0, 1.0]).round(6)
    array([[ 0.      ,  1.570796],
           [ 1.570796, -1.570796]])
    >>> puma = kd.models.load("puma560")
    >>> X = kd.fk(puma, [0.3, 0.6, -0.9, 0.5, 0.0, -0.4])  # q5 = 0: the wrist singularity
    >>> r = kd.ik_analytic(puma, X, full=True, respect_limits=False)
    >>> len(r), int(r.singular.sum()), r.free[r.singular][0].tolist()
    (7, 1, [False, False, False, True, False, True])
    """
    s = _setup(robot)
    n = s["n"]
    if (type(target) is np.ndarray and target.shape == (4, 4) and target.dtype == np.float64
            and target.flags.c_contiguous and near is None and type(respect_limits) is bool
            and all_turns is False and full is False):
        # One pose, the defaults: packed, checked and solved in one compiled call, the
        # batch's on one row (a kernel of its own would compile the solvers again).
        Q = np.empty((1, K.KMAX, n))
        S = np.empty((1, K.KMAX), dtype=np.bool_)
        out = np.empty((1, 4))
        args = (s["J"], s["G"], s["g"], target.reshape(1, 4, 4), np.empty((1, 12)), s["ref0"],
                s["ref0"], K.F_PACK | K.F_POSE | (K.F_LIMITS if respect_limits else 0),
                RIGID_TOL, Q, S, out, 0, 1)
        solve = s.get("solve")
        if solve is None:  # the entry point for these types, which are this robot's always
            # (entry() runs the kernel only when it compiles it: another robot may have)
            solve = s["solve"] = entry(K.solve_rows, *args)
        solve(*args)
        k = int(out[0, 1])
        if out[0, 0] > 0 and k > 0:
            return Q[0, :k]
        # Bad pose, unreachable or outside the limits: the general path words it.
    for name, flag in (("respect_limits", respect_limits), ("full", full),
                       ("all_turns", all_turns)):
        if not isinstance(flag, (bool, np.bool_)):
            raise ArgumentError(name, flag, f"must be True or False, given {flag!r:.80}")
    T, pose, batch, t = _targets(robot, s, target)
    if batch and not full:
        raise ShapeError("target", "(4, 4)", t.shape,
                         "ik_analytic solves one target at a time unless full=True (a batch "
                         "gives an AnalyticIKResult with a validity mask)")
    B = T.shape[0]
    lo, hi = s["lo"], s["hi"]
    if near is not None:
        near = joint_array(near, n, "near")
        if not np.all(np.isfinite(near)):
            raise not_finite("near", near)
        try:
            near = np.ascontiguousarray(np.broadcast_to(near, batch + (n,))).reshape(B, n)
        except ValueError:
            raise ShapeError("near", f"(n,) or {batch + (n,)}", near.shape) from None
        ref = np.clip(near, lo, hi)
    else:
        ref = s["ref0"]
    limits = bool(respect_limits)
    Q, S, count, kept, status, gap = _solve(s, T, pose, ref, near, limits)
    F = S[..., None] & s["free"]
    if not batch:
        c, k = int(count[0]), int(kept[0])
        if c == 0:
            msg, dist = _unreachable(robot, s, int(status[0]), float(gap[0]), t)
            raise UnreachableError(msg, dist, t)
        if k == 0:
            raw = _solve(s, T, pose, ref, None, False)[0]
            raise _limit_error(robot, raw[0, :c])
        if near is None and not all_turns and not full:
            return Q[0, :k]
        return _one(robot, s, Q[0, :k], S[0, :k], F[0, :k], full, all_turns,
                    None if near is None else near[0])
    return _many(robot, s, batch, Q, S, F, count, kept, status, gap, all_turns, near)


def _unreachable(robot, s, status, gap, t) -> tuple[str, float]:
    """The sentence (and distance) for a target without solutions."""
    kind = s["kind"]
    if status == K.CYLINDER:
        return (f"unreachable target: it puts the wrist point inside the cylinder about the "
                f"first axis that the shoulder offset leaves unreachable ({gap:.3g} m "
                f"inside)", gap)
    if status == K.REACH:
        if kind == "planar2r":
            where = "the target"
            if t is not None:
                p = np.asarray(t, dtype=float)
                where = str(np.round(p if p.ndim == 1 else p[:3, 3], 6).tolist())
            return (f"unreachable target: {where} is outside the workspace of "
                    f"{robot.name!r}, {beyond_boundary(gap)}", gap)
        if kind == "planar3r":
            return (f"unreachable target: the pose puts the third joint outside the reach of "
                    f"the first two links ({gap:.3g} m away)", gap)
        return (f"unreachable target: it puts the wrist beyond the reach of the arm "
                f"({gap:.3g} m away)", gap)
    return (f"unreachable target: outside the workspace of {robot.name!r} (no closed-form "
            "candidate reproduces it: the orientation cannot be reached)", 0.0)


def _one(robot, s, Q, S, F, full, all_turns, near):
    n = s["n"]
    if all_turns:
        rows = [(_expand_turns(q, s["lo"], s["hi"], s["turns"]), sg, f)
                for q, sg, f in zip(Q, S, F)]
        Q = np.concatenate([r[0] for r in rows])
        S = np.concatenate([np.full(len(r[0]), r[1]) for r in rows])
        F = np.concatenate([np.broadcast_to(r[2], r[0].shape) for r in rows])
    if near is not None:
        idx = _order(Q[None], np.ones((1, len(Q)), dtype=bool), near[None])[0]
        Q, S, F = Q[idx], S[idx], F[idx]
    if not full:
        return Q.reshape(len(Q), n)
    return AnalyticIKResult(Q, S.astype(bool), F.astype(bool), np.ones(len(Q), dtype=bool),
                            len(Q), float("nan"), s["wide"].copy(),
                            lambda: _message(robot, s, len(Q), int(S.sum()), all_turns))


def _message(robot, s, k, singular, all_turns) -> str:
    msg = f"{k} closed-form solution{'s' if k != 1 else ''}"
    if singular:
        msg += (f", {singular} of them singular (one row for a continuum; `free` marks the "
                "joints that move along it)")
    names = lambda mask: ", ".join(repr(robot.joints[j].name)  # noqa: E731
                                   for j in np.flatnonzero(mask))
    if s["turns"].any() and not all_turns:
        msg += (f"; joints {names(s['turns'])} span more than one turn, so rows have "
                "whole-turn equivalents within the limits (all_turns=True lists them)")
    if (s["wide"] & ~s["turns"]).any():
        msg += f"; joints {names(s['wide'] & ~s['turns'])} have no limits (any whole turn)"
    return msg


def _many(robot, s, batch, Q, S, F, count, kept, status, gap, all_turns, near):
    lo, hi = s["lo"], s["hi"]
    valid = np.arange(K.KMAX)[None] < kept[:, None]
    if all_turns:
        B, n = Q.shape[0], Q.shape[-1]
        parts = []
        for b in range(B):
            rows = [(_expand_turns(q, lo, hi, s["turns"]), sg, f)
                    for q, sg, f, v in zip(Q[b], S[b], F[b], valid[b]) if v]
            parts.append(rows)
        kmax = max([sum(len(r[0]) for r in rows) for rows in parts] + [1])
        Q = np.full((B, kmax, n), np.nan)
        S2 = np.zeros((B, kmax), dtype=bool)
        F2 = np.zeros((B, kmax, n), dtype=bool)
        valid = np.zeros((B, kmax), dtype=bool)
        for b, rows in enumerate(parts):
            m = 0
            for q, sg, f in rows:
                Q[b, m:m + len(q)], S2[b, m:m + len(q)], F2[b, m:m + len(q)] = q, sg, f
                m += len(q)
            valid[b, :m] = True
        S, F = S2, F2
    if near is not None:
        idx = _order(Q, valid, near)
        Q, S, F, valid = _take(Q, idx), _take(S, idx), _take(F, idx), _take(valid, idx)
    kept = valid.sum(axis=-1)
    k = max(int(kept.max(initial=0)), 1)
    Q, S, F, valid = Q[:, :k], S[:, :k], F[:, :k], valid[:, :k]
    dist = np.where(count > 0, np.nan, gap)

    def describe():
        msgs = np.empty(len(count), dtype=object)
        for b in range(len(count)):
            if count[b] == 0:
                msgs[b] = _unreachable(robot, s, int(status[b]), float(gap[b]), None)[0]
            elif kept[b] == 0:
                msgs[b] = (f"all {count[b]} closed-form solutions violate joint limits; pass "
                           "respect_limits=False to get them")
            else:
                msgs[b] = _message(robot, s, int(kept[b]), int(S[b].sum()), all_turns)
        return msgs.reshape(batch)

    n = Q.shape[-1]
    return AnalyticIKResult(Q.reshape(batch + (k, n)), S.reshape(batch + (k,)),
                            F.reshape(batch + (k, n)), valid.reshape(batch + (k,)),
                            kept.reshape(batch), dist.reshape(batch), s["wide"].copy(),
                            describe)


def _into_limits(q, lo, hi):
    """Shift each angle of ``q`` (in place) by whole turns into ``[lo, hi]`` where possible,
    else to the turn nearest the interval; returns how far each one stays outside [rad]."""
    over = np.zeros(len(q))
    for k in range(len(q)):
        if q[k] < lo[k]:
            q[k] += TURN * np.ceil((lo[k] - q[k]) / TURN)
        elif q[k] > hi[k]:
            q[k] -= TURN * np.ceil((q[k] - hi[k]) / TURN)
        # Still outside: no turn fits the interval; take the turn nearer to it.
        if q[k] > hi[k] and lo[k] - (q[k] - TURN) < q[k] - hi[k]:
            q[k] -= TURN
        elif q[k] < lo[k] and (q[k] + TURN) - hi[k] < lo[k] - q[k]:
            q[k] += TURN
        over[k] = max(lo[k] - q[k], q[k] - hi[k], 0.0)
    return over


def _limit_error(robot, raw) -> JointLimitError:
    """Every solution is outside the limits: name the first joint at fault in the solution
    that is the least outside them (the sum of the excesses)."""
    lo, hi = robot.lower, robot.upper
    outside = []
    for q in raw:
        q = q.copy()
        over = _into_limits(q, lo, hi)
        outside.append((float(np.sum(over)), q, over))
    _, q, over = min(outside, key=lambda o: o[0])
    k = int(np.argmax(over > 0.0))
    j = robot.joints[k]
    which = (f"all {len(outside)} closed-form solutions violate joint limits; the nearest"
             if len(outside) > 1 else "the only closed-form solution violates joint limits; it")
    return JointLimitError(
        j.name, q[k], lo[k], hi[k],
        message=f"{which} violates joint {j.name!r} (value {q[k]:.6g} outside "
                f"[{lo[k]:.6g}, {hi[k]:.6g}]); pass respect_limits=False to get "
                f"{'them all' if len(outside) > 1 else 'it'}")
