"""Numerical inverse kinematics: :func:`ik` and its result, :class:`IKResult`.

The solver is Levenberg-Marquardt on the pose error ``[p_t - p; log(R_t R^T)]`` (base axes,
the angular part the rotation vector, so its norm is the angle between the frames), with
the position rows weighted by 1 / the robot's reach (so a robot of any size is the same
problem), damping that scales with the problem (it starts at 1 % of the largest diagonal
entry of ``J J^T`` and follows the gain ratio of actual to predicted decrease, Nielsen's
rule), steps capped at 1 rad or 1 m, every iterate projected
onto the joint limits (a joint on a limit that the step would push past it is held there and
the step recomputed without it: an active set, so the step slides along the limit), and
seeded random restarts when an attempt stalls (6 accepted steps in a row each gaining under
1 %) or runs out of iterations. The whole loop (fk, Jacobian, the 6 x 6 Cholesky solve) is
compiled (:mod:`kinedyn.kinematics._ik_kernels`); batches of targets are shared among
threads. The restarts draw from the kernel's own generator, seeded from ``seed``: numba's
global random state (a user's own jitted code) is left alone. The damping and the stall rule
were chosen by measurement on panda, ur5 and puma560 and copies of panda scaled by 0.01 and
10.

Success means: position error ``<= tol`` [m] **and** rotation angle ``<= tol`` [rad] (the
position part only for a position target), checked at the returned ``q`` by the same
compiled fk, with ``q`` inside the limits when ``respect_limits``. Nothing else is reported
as success.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from math import sqrt
from typing import Any

import numpy as np

from kinedyn._validate import (
    RIGID_TOL,
    joint_array,
    not_finite,
    pose_target_error,
    positive_number,
    whole_number,
)
from kinedyn._call import as_robot, parallel_rows
from kinedyn.compiled import C_P, C_POINT, G_TOOL_P, compiled
from kinedyn.errors import ShapeError
from kinedyn.kinematics import _ik_kernels as K
from kinedyn.kernels.algebra import all_finite
from kinedyn.model._memo import memo
from kinedyn.kinematics._structure import beyond_boundary, is_planar_xy, require_planar_xy

__all__ = ["ik", "IKResult"]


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
        message: a sentence (an object array of them for a batch) saying what happened;
            worded when first read (a failure's wording looks at the Jacobian there).
        position_error: ``(...)`` [m] the norm of the position error at ``q``.
        rotation_error: ``(...)`` [rad] the rotation angle between the frames (0 for a
            position target).
        attempts: ``(...)`` int: 1 + the number of random restarts used.
    """

    q: np.ndarray
    success: Any
    iterations: Any
    residual: Any
    position_error: Any = None
    rotation_error: Any = None
    attempts: Any = None
    _wording: tuple = field(default=(), repr=False, compare=False)

    @property
    def message(self):
        cache = self.__dict__.get("_message")
        if cache is None:
            robot, mode, tol = self._wording
            if np.ndim(self.success) == 0:
                cache = _message(robot, bool(self.success), int(self.iterations),
                                 int(self.attempts), float(self.position_error),
                                 float(self.rotation_error), self.q, mode, tol)
            else:
                cache = np.empty(np.shape(self.success), dtype=object)
                flat_q = self.q.reshape(-1, self.q.shape[-1])
                for k, (ok, it, at, pe, ae) in enumerate(zip(
                        np.ravel(self.success), np.ravel(self.iterations),
                        np.ravel(self.attempts), np.ravel(self.position_error),
                        np.ravel(self.rotation_error))):
                    cache.flat[k] = _message(robot, bool(ok), int(it), int(at), float(pe),
                                             float(ae), flat_q[k], mode, tol)
            object.__setattr__(self, "_message", cache)
        return cache

    def __bool__(self) -> bool:
        return bool(np.all(self.success))


def _setup(robot):
    """Per-robot data of the wrapper (cached): packed arrays, limits, default start."""
    return memo(robot, "ik", lambda: _build_setup(robot))


def _build_setup(robot):
    c = compiled(robot)
    lo = np.ascontiguousarray(robot.lower, dtype=np.float64)
    hi = np.ascontiguousarray(robot.upper, dtype=np.float64)
    fl, fh = np.isfinite(lo), np.isfinite(hi)
    mid = np.where(fl & fh, 0.5 * (np.where(fl, lo, 0.0) + np.where(fh, hi, 0.0)), 0.0)
    mid = np.where(fl & ~fh, np.maximum(np.where(fl, lo, 0.0), 0.0), mid)
    mid = np.where(~fl & fh, np.minimum(np.where(fh, hi, 0.0), 0.0), mid)
    return (c, lo, hi, mid, is_planar_xy(robot), _reach(c))


def _reach(c) -> float:
    """[m] an upper bound of the distance from the base to the tool over all
    configurations of the revolute joints (the chain's link offsets added up): the scale
    that makes the weighted problem the same for a robot of any size."""
    L = float(np.sum(np.linalg.norm(c.J[:, C_P:C_P + 3], axis=1))
              + np.sum(np.linalg.norm(c.J[:, C_POINT:C_POINT + 3], axis=1))
              + np.linalg.norm(c.G[G_TOOL_P:G_TOOL_P + 3]))
    return L if L > 0.0 else 1.0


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
        if K.pack_poses(flat, T) >= 0:
            raise _bad_pose(t, position_only)
        mode = K.POSITION if position_only else K.POSE
    elif t.ndim >= 1 and t.shape[-1] in (2, 3):
        batch = t.shape[:-1]
        flat = t.reshape(-1, t.shape[-1])
        T = np.zeros((flat.shape[0], 12))
        T[:, 0] = T[:, 4] = T[:, 8] = 1.0
        T[:, 9:9 + t.shape[-1]] = flat
        mode = K.POSITION if t.shape[-1] == 3 else K.PLANAR
        if mode == K.PLANAR and not planar:
            require_planar_xy(robot, t.shape, "(..., 4, 4) or (..., 3)")
    else:
        raise ShapeError("target", "(..., 4, 4) pose, (..., 3) position or (..., 2) planar "
                         "position", t.shape)
    if K.check_targets(T, mode, RIGID_TOL) >= 0:
        raise _bad_pose(t, position_only) if t.shape[-2:] == (4, 4) else not_finite("target", t)
    if mode == K.POSITION and t.shape[-1] == 4:
        # The orientation is ignored (after the check: NaN in it is still an error).
        T[:, :9] = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
    return T, mode, batch


def _bad_pose(t, position_only: bool) -> ShapeError:
    """The error for a batch of poses in which the kernels found a bad one (worded once,
    by :func:`kinedyn._validate.pose_target_error`, as :func:`ik_analytic` does)."""
    err = pose_target_error(t, "target", RIGID_TOL, rigid=not position_only)
    return err if err is not None else ShapeError("target", "a rigid pose", t.shape)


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
        max_iter: iterations per attempt, ``>= 0`` (an attempt also ends early when it
            stalls).
        restarts: random restarts after the first attempt, ``>= 0`` (uniform within the limits, or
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
            of the wrong shape or not finite.
        ArgumentError: ``tol`` not a positive finite number, ``max_iter`` or ``restarts``
            not a non-negative int, ``seed`` not an int or None (the message names it).

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> r = kd.ik(arm, [1.0, 1.0])
    >>> bool(r.success), np.allclose(kd.fk(arm, r.q)[:2, 3], [1.0, 1.0])
    (True, True)
    """
    robot = as_robot(robot)
    c, lo, hi, mid, planar, reach = _setup(robot)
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
                    raise ShapeError("q0", _q0_shapes(n, batch), q0.shape) from None
            Q0 = q0.reshape(B, n)
    tol = positive_number(tol, "tol")
    max_iter = whole_number(max_iter, "max_iter")
    restarts = whole_number(restarts, "restarts")
    seed = whole_number(seed, "seed", none=True, minimum=None)
    P = _P_DEFAULT.copy()
    P[K.P_TOL] = tol
    P[K.P_MAX_ITER] = max_iter
    P[K.P_RESTARTS] = restarts
    P[K.P_SEED] = 0 if seed is None else seed % 4294967296
    P[K.P_LIMITS] = 1.0 if respect_limits else 0.0
    P[K.P_WEIGHT] = 1.0 / reach
    wording = (robot, mode, tol)
    if not batch:
        q = np.empty(n)
        ok, it, at, pe, ae = K.solve_one(c.J, c.G, T[0], mode, Q0[0],
                                         lo, hi, P, 0, q)
        return IKResult(q, bool(ok), int(it), sqrt(pe * pe + ae * ae), float(pe), float(ae),
                        int(at), wording)
    q = np.empty((B, n))
    ok = np.empty(B, dtype=np.bool_)
    it = np.empty(B, dtype=np.int64)
    at = np.empty(B, dtype=np.int64)
    pe, ae = np.empty(B), np.empty(B)
    parallel_rows(K.solve_rows, (c.J, c.G, T, mode, np.ascontiguousarray(Q0), lo, hi, P, q,
                                 ok, it, at, pe, ae), B, min_rows=2)
    shape = batch
    return IKResult(q.reshape(batch + (n,)), ok.reshape(shape), it.reshape(shape),
                    np.hypot(pe, ae).reshape(shape), pe.reshape(shape), ae.reshape(shape),
                    at.reshape(shape), wording)


def _q0_shapes(n: int, batch: tuple) -> str:
    """The shapes ``q0`` may have, in words, for targets of batch shape ``batch``."""
    if not batch:
        return f"({n},) (a single target takes a single start)"
    return (f"({n},) or the targets' batch shape + ({n},), that is {batch + (n,)} "
            f"(or broadcastable to it)")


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
                 f"{sv[-1]:.2g}): the target is likely ")
        # At a singular closest point of a position target the error is the distance to
        # the workspace boundary, the number ik_analytic's UnreachableError carries: said
        # in the same words.
        what += (f"unreachable, {beyond_boundary(pe)}" if mode != K.POSE else
                 "at or beyond the workspace boundary")
    else:
        what += "; the target is likely unreachable (outside the workspace or the limits)"
    return what
