"""Numerical inverse kinematics: :func:`ik` and its result, :class:`IKResult`.

The solver is Levenberg-Marquardt on the pose error ``[p_t - p; log(R_t R^T)]`` (base axes,
the angular part the rotation vector, so its norm is the angle between the frames), with
adaptive damping (initial 0.1, multiplied by 0.4 after a step that lowers the error, by 10
and retried after one that does not), steps capped at 1 rad or 1 m, every iterate projected
onto the joint limits (a joint on a limit that the step would push past it is held there and
the step recomputed without it: an active set, so the step slides along the limit), and
seeded random restarts when an attempt stalls (6 accepted steps in a row each gaining under
1 %) or runs out of iterations. The whole loop (fk, Jacobian, the 6 x 6 Cholesky solve) is
compiled (:mod:`kinedyn.kinematics._ik_kernels`); batches of targets are solved in parallel.
The damping schedule and the stall rule were chosen by measurement on panda, ur5 and
puma560; the success rate hardly depended on them, the time did.

Success means: position error ``<= tol`` [m] **and** rotation angle ``<= tol`` [rad] (the
position part only for a position target), checked at the returned ``q`` by the same
compiled fk, with ``q`` inside the limits when ``respect_limits``. Nothing else is reported
as success.
"""
from __future__ import annotations

from dataclasses import dataclass
from math import sqrt
from typing import Any

import numpy as np

from kinedyn._validate import joint_array, not_finite
from kinedyn.compiled import compiled
from kinedyn.errors import ShapeError
from kinedyn.kinematics import _ik_kernels as K
from kinedyn.kinematics._kernels import all_finite

__all__ = ["ik", "IKResult"]

RIGID_TOL = 1e-6  # how far from orthonormal a target rotation may be [-]


@dataclass(frozen=True)
class IKResult:
    """The answer of :func:`ik`; for a batch of targets every field has the batch's shape.

    Attributes:
        q: ``(..., n)`` [rad or m] the solution, or the best configuration found when
            ``success`` is False.
        success: ``(...)`` bool: the error at ``q`` is within ``tol`` (and ``q`` within the
            limits when they were respected).
        iterations: ``(...)`` int: Levenberg-Marquardt iterations, all attempts together.
        residual: ``(...)`` the norm of the final error, ``sqrt(|dp|^2 + angle^2)``
            [m and rad mixed: both are small numbers at a solution].
        message: a sentence (an object array of them for a batch) saying what happened.
        position_error: ``(...)`` [m] the norm of the position error at ``q``.
        rotation_error: ``(...)`` [rad] the rotation angle between the frames (0 for a
            position target).
        attempts: ``(...)`` int: 1 + the number of random restarts used.
    """

    q: np.ndarray
    success: Any
    iterations: Any
    residual: Any
    message: Any
    position_error: Any = None
    rotation_error: Any = None
    attempts: Any = None

    def __bool__(self) -> bool:
        return bool(np.all(self.success))


def _setup(robot):
    """Per-robot data of the wrapper (cached): packed arrays, limits, default start."""
    s = robot._cache.get("ik")
    if s is None:
        c = compiled(robot)
        lo = np.ascontiguousarray(robot.lower, dtype=np.float64)
        hi = np.ascontiguousarray(robot.upper, dtype=np.float64)
        fl, fh = np.isfinite(lo), np.isfinite(hi)
        mid = np.where(fl & fh, 0.5 * (np.where(fl, lo, 0.0) + np.where(fh, hi, 0.0)), 0.0)
        mid = np.where(fl & ~fh, np.maximum(np.where(fl, lo, 0.0), 0.0), mid)
        mid = np.where(~fl & fh, np.minimum(np.where(fh, hi, 0.0), 0.0), mid)
        # Planar targets (x, y) need every joint axis along base z and every joint motion in
        # the base x-y plane: revolute axes parallel to z, prismatic axes perpendicular to it.
        X = np.eye(4)
        planar = True
        for j in robot.joints:
            X = X @ j.origin
            a = X[:3, :3] @ j.axis
            if j.kind == "revolute":
                planar &= bool(np.linalg.norm(np.cross(a, [0.0, 0.0, 1.0])) < 1e-9)
            else:
                planar &= bool(abs(a[2]) < 1e-9)
        s = (c, lo, hi, mid, planar)
        robot._cache["ik"] = s
    return s


def _pack_targets(target, position_only: bool, planar: bool, robot):
    """Targets as ``(B, 12)`` rows, the task mode and the batch shape."""
    try:
        t = target if type(target) is np.ndarray and target.dtype == np.float64 else \
            np.asarray(target, dtype=np.float64)
    except (TypeError, ValueError):
        raise ShapeError("target", "(..., 4, 4), (..., 3) or (..., 2)", None,
                         f"not a numeric array: {target!r:.80}") from None
    if t.ndim >= 2 and t.shape[-2:] == (4, 4):
        batch = t.shape[:-2]
        flat = np.ascontiguousarray(t).reshape(-1, 4, 4)
        T = np.empty((flat.shape[0], 12))
        bad = K.pack_poses(flat, T)
        if bad >= 0:
            if not np.all(np.isfinite(flat[bad, 3])):
                raise not_finite("target", t)
            raise ShapeError("target", "a rigid pose with last row [0, 0, 0, 1]", t.shape,
                             f"last row {flat[bad, 3].tolist()}")
        mode = K.POSITION if position_only else K.POSE
        if position_only:
            T[:, :9] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    elif t.ndim >= 1 and t.shape[-1] in (2, 3):
        batch = t.shape[:-1]
        flat = t.reshape(-1, t.shape[-1])
        T = np.zeros((flat.shape[0], 12))
        T[:, 0] = T[:, 4] = T[:, 8] = 1.0
        T[:, 9:9 + t.shape[-1]] = flat
        mode = K.POSITION if t.shape[-1] == 3 else K.PLANAR
        if mode == K.PLANAR and not planar:
            raise ShapeError("target", "(..., 4, 4) or (..., 3)", t.shape,
                             f"a 2-D target (x, y) needs a planar arm moving in the base x-y "
                             f"plane, and {robot.name!r} is not one")
    else:
        raise ShapeError("target", "(..., 4, 4) pose, (..., 3) position or (..., 2) planar "
                         "position", t.shape)
    bad = K.check_targets(T, mode, RIGID_TOL)
    if bad >= 0:
        row = T[bad]
        if not np.all(np.isfinite(row)):
            raise not_finite("target", t)
        raise ShapeError("target", "a rigid pose (orthonormal rotation, det +1)", t.shape,
                         f"target {np.unravel_index(bad, batch) if batch else ()} has a "
                         f"rotation that is not orthonormal within {RIGID_TOL}")
    return T, mode, batch


_P_DEFAULT = np.zeros(K.NP)
for _k, _v in K.DEFAULTS.items():
    _P_DEFAULT[_k] = _v


def ik(robot, target, q0=None, *, position_only: bool = False, tol: float = 1e-9,
       max_iter: int = 50, restarts: int = 100, respect_limits: bool = True,
       seed: int | None = None) -> IKResult:
    """Joint positions that place the end effector at ``target`` (numerical).

    Args:
        robot: the :class:`~kinedyn.Robot` (any serial chain).
        target: a pose ``X_BE`` ``(..., 4, 4)``; a position ``p_BE`` ``(..., 3)`` [m]
            (position only); or, for an arm moving in the base x-y plane, ``(..., 2)`` [m].
        q0: ``(n,)`` or ``(..., n)`` [rad or m] first guess. None: the middle of the limits
            (0 for a joint without limits). Random restarts follow if it fails.
        position_only: ignore the orientation of a pose target.
        tol: success threshold on the position error [m] and on the rotation angle [rad].
        max_iter: iterations per attempt (an attempt also ends early when it stalls).
        restarts: random restarts after the first attempt (uniform within the limits, or
            ``[-pi, pi]`` for a revolute joint without limits).
        respect_limits: project every iterate onto the joint limits, so that ``q`` is always
            within them. Revolute joints without limits are wrapped into ``[-pi, pi)``.
        seed: seeds the restarts (None means 0): the result is a deterministic function of
            the arguments, and target ``k`` of a batch gets the restarts it would get alone
            at index ``k``.

    Returns:
        :class:`IKResult`; never raises for non-convergence: ``success`` is False and
        ``message`` says why (unreachable, or the closest configuration found singular).

    Raises:
        ShapeError: a target of the wrong shape, not finite, or not a rigid pose; a ``q0``
            of the wrong shape.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> r = kd.ik(arm, [1.0, 1.0])
    >>> bool(r.success), np.allclose(kd.fk(arm, r.q)[:2, 3], [1.0, 1.0])
    (True, True)
    """
    c, lo, hi, mid, planar = _setup(robot)
    n = c.n
    T, mode, batch = _pack_targets(target, position_only, planar, robot)
    B = T.shape[0]
    if q0 is None:
        Q0 = mid[None] if not batch else np.broadcast_to(mid, (B, n))
    else:
        q0 = joint_array(q0, n, "q0")
        if not all_finite(q0):
            raise not_finite("q0", q0)
        if q0.ndim == 1:
            Q0 = q0[None] if not batch else np.broadcast_to(q0, (B, n))
        else:
            if q0.shape[:-1] != batch:
                try:
                    q0 = np.broadcast_to(q0, batch + (n,))
                except ValueError:
                    raise ShapeError("q0", f"(n,) or {batch + (n,)}", q0.shape) from None
            Q0 = q0.reshape(B, n)
    if not (tol > 0.0):
        raise ShapeError("tol", "a positive number", None, f"tol must be > 0, given {tol!r}")
    P = _P_DEFAULT.copy()
    P[K.P_TOL] = tol
    P[K.P_MAX_ITER] = max(int(max_iter), 0)
    P[K.P_RESTARTS] = max(int(restarts), 0)
    P[K.P_SEED] = 0 if seed is None else int(seed) % 4294967296
    P[K.P_LIMITS] = 1.0 if respect_limits else 0.0
    if not batch:
        q = np.empty(n)
        ok, it, at, pe, ae = K.solve_one(c.J, c.G, T[0], mode, Q0[0],
                                         lo, hi, P, 0, q)
        res = sqrt(pe * pe + ae * ae)
        return IKResult(q, bool(ok), int(it), res,
                        _message(robot, bool(ok), int(it), int(at), pe, ae, q, mode, tol),
                        float(pe), float(ae), int(at))
    q = np.empty((B, n))
    ok = np.empty(B, dtype=np.bool_)
    it = np.empty(B, dtype=np.int64)
    at = np.empty(B, dtype=np.int64)
    pe, ae = np.empty(B), np.empty(B)
    K.solve_many(c.J, c.G, T, mode, np.ascontiguousarray(Q0), lo, hi, P, q, ok, it, at, pe, ae)
    msg = np.empty(B, dtype=object)
    for k in range(B):
        msg[k] = _message(robot, ok[k], it[k], at[k], pe[k], ae[k], q[k], mode, tol)
    shape = batch
    return IKResult(q.reshape(batch + (n,)), ok.reshape(shape), it.reshape(shape),
                    np.hypot(pe, ae).reshape(shape), msg.reshape(shape), pe.reshape(shape),
                    ae.reshape(shape), at.reshape(shape))


def _message(robot, ok, it, at, pe, ae, q, mode, tol) -> str:
    if ok:
        return f"converged in {it} iterations ({at - 1} restarts)"
    from kinedyn.kinematics.forward import jacobian

    Jw = jacobian(robot, q)
    rows = {K.POSE: slice(0, 6), K.POSITION: slice(0, 3), K.PLANAR: slice(0, 2)}[mode]
    sv = np.linalg.svd(Jw[rows], compute_uv=False)
    what = (f"no solution within tol={tol:g} after {at} attempts ({it} iterations): best "
            f"position error {pe:.3g} m")
    if mode == K.POSE:
        what += f", rotation error {ae:.3g} rad"
    if sv[-1] < 1e-6 * max(sv[0], 1e-300):
        what += (f"; the closest configuration found is singular (smallest singular value "
                 f"{sv[-1]:.2g}): the target is likely at or beyond the workspace boundary")
    else:
        what += "; the target is likely unreachable (outside the workspace or the limits)"
    return what
