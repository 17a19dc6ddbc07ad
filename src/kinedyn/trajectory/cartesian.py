"""Cartesian paths for the tool (a straight line, a circle), turned into joint space by IK.

The path is timed by the minimum-jerk scaling ``s(t)`` (rest to rest), sampled at ``samples``
knots; numerical IK (:func:`kinedyn.ik`, warm-started from the previous knot so that the arm
stays on one branch) gives the joint positions there, and a clamped cubic spline through
them is the joint trajectory.

Two checks keep a wrong path from passing as a right one:

- IK returns revolute angles wrapped into ``[-pi, pi)``; each knot's solution is moved by
  whole turns, joint by joint, to the equivalent angle nearest the previous knot's (the
  first knot's nearest ``q0``) within the joint limits, so that a path crossing ``+-pi``
  does not make the spline turn a joint an extra revolution between two knots.
- The spline is evaluated between the knots and its tool pose compared (fk) with the path
  at the same times: a spline that leaves the path by more than ``path_tol`` (a branch
  change between knots, too few knots for the curvature) makes ``success`` False, with a
  message saying where and by how much.

Knots where IK fails are reported (``failures``), never hidden.
"""
from __future__ import annotations

import numpy as np

from kinedyn.errors import ArgumentError, ShapeError
from kinedyn.trajectory._pp import Trajectory
from kinedyn.trajectory.profiles import _duration, _span, _spline, _start

__all__ = ["CartesianTrajectory", "line", "circle"]

# Points at which the spline is compared with the path, as fractions of each knot interval.
_CHECK = np.arange(1, 6) / 6.0


def _nearest_turn(q, ref, revolute, lo, hi):
    """``q`` ``(n,)`` with each revolute joint moved by whole turns to the equivalent angle
    nearest ``ref`` ``(n,)`` that lies within ``[lo, hi]`` (kept as it is when none does)."""
    out = np.array(q, dtype=float)
    for j in np.flatnonzero(revolute):
        k = np.round((ref[j] - q[j]) / (2 * np.pi))
        cand = q[j] + 2 * np.pi * np.array([k, k - 1, k + 1])
        for c in cand[np.argsort(np.abs(cand - ref[j]), kind="stable")]:
            if lo[j] <= c <= hi[j]:
                out[j] = c
                break
    return out


class CartesianTrajectory(Trajectory):
    """A joint trajectory that follows a tool path (:func:`line`, :func:`circle`).

    Attributes (besides those of :class:`~kinedyn.trajectory.Trajectory`):
        times: ``(K,)`` [s] the knots.
        targets: ``(K, 3)`` tool positions [m] (``(K, 2)`` for a planar arm), or ``(K, 4, 4)``
            poses, asked for at the knots.
        q_knots: ``(K, n)`` the IK solutions (the best attempt where IK failed), each
            revolute angle on the turn nearest the previous knot's.
        position_error: ``(K,)`` [m] tool position error of IK at each knot.
        path_error: ``(K - 1,)`` [m] the largest distance, between each pair of knots, from
            the spline's tool position to the path's at the same time.
        path_rotation_error: ``(K - 1,)`` [rad] the same for the orientation (pose paths;
            None for a position path).
        path_tol: [m, rad] the largest ``path_error`` (and rotation error) accepted.
        success: True when IK converged at every knot and the spline stays within
            ``path_tol`` of the path between them.
        failures: list of ``(time [s], target, message)`` for each failed knot.
        message: a sentence saying what happened (where it first failed).
    """

    kind = "Cartesian"

    def __init__(self, robot, times, path, *, position_only, q0, tol, path_tol, duration):
        """``path(t)`` gives the targets at times ``t`` ``(m,)`` [s]: ``(m, 3)`` or ``(m, 2)``
        positions or ``(m, 4, 4)`` poses; ``duration`` is the user's, named if the knots are
        too close for the moves."""
        from kinedyn._call import as_robot
        from kinedyn.kinematics import fk, ik

        robot = as_robot(robot)   # (or a built-in model's name, as kd.ik takes)
        if isinstance(path_tol, bool) or not isinstance(path_tol, (int, float, np.integer,
                                                                   np.floating)) \
                or not 0.0 < float(path_tol) < np.inf:
            raise ArgumentError("path_tol", path_tol, "path_tol must be a positive finite "
                                f"number [m, rad], given {path_tol!r}")
        path_tol = float(path_tol)
        targets = path(times)
        # (a turn of 2 pi in q: revolute joints without a gear ratio)
        revolute = np.array([j.kind == "revolute" and j.gear == 1.0 for j in robot.joints])
        lo, hi = robot.lower, robot.upper
        q = np.empty((len(times), robot.n))
        err = np.empty(len(times))
        fails = []
        guess, ref = q0, None
        for k, (tk, target) in enumerate(zip(times, targets)):
            res = ik(robot, target, guess, position_only=position_only, tol=tol,
                     restarts=20 if k == 0 else 0)
            if k == 0 and q0 is not None:
                ref = np.asarray(q0, dtype=float).reshape(-1)   # (ik accepted its shape)
            q[k] = res.q if ref is None else _nearest_turn(res.q, ref, revolute, lo, hi)
            err[k] = float(res.position_error)
            if not res.success:
                fails.append((float(tk), np.array(target), str(res.message)))
            guess = ref = q[k]
        what = (f"duration {times[-1] - times[0]:g} s ({len(times)} knots "
                f"{float(np.min(np.diff(times))):g} s apart)")
        spline = _spline(q, times, np.zeros(robot.n), np.zeros(robot.n), "duration", duration,
                         what)
        super().__init__(spline.breaks, spline.coeffs)
        self.robot_name = robot.name
        self.times, self.targets, self.q_knots, self.position_error = times, targets, q, err
        self.failures = fails
        self.path_tol = path_tol

        # The spline against the path between the knots, at the same times.
        tm = (times[:-1, None] + _CHECK * np.diff(times)[:, None]).ravel()
        want, X = path(tm), fk(robot, self.q(tm))
        if want.ndim == 3:
            from kinedyn.spatial import pose_error

            e = pose_error(want, X)
            dp, dr = np.linalg.norm(e[:, :3], axis=1), np.linalg.norm(e[:, 3:], axis=1)
            self.path_rotation_error = dr.reshape(-1, len(_CHECK)).max(axis=1)
        else:
            dp = np.linalg.norm(X[:, :want.shape[1], 3] - want, axis=1)
            dr = None
            self.path_rotation_error = None
        self.path_error = dp.reshape(-1, len(_CHECK)).max(axis=1)
        off = dp > path_tol if dr is None else (dp > path_tol) | (dr > path_tol)

        msgs = []
        if fails:
            t, x, msg = fails[0]
            msgs.append(f"IK failed at {len(fails)} of {len(times)} knots, first at "
                        f"t = {t:.4g} s, target {np.round(x, 4).tolist()}: {msg}")
        if np.any(off):
            m = len(_CHECK)
            i = int(np.argmax(dp if dr is None else np.maximum(dp, dr)))
            k = i // m
            speed = np.abs(self.qd(tm[k * m:(k + 1) * m])).max(axis=0)   # (n,) in interval k
            j = int(np.argmax(speed))
            how = f"{dp[i]:.3g} m" + ("" if dr is None else f" and {dr[i]:.3g} rad")
            msgs.append(f"the joint spline leaves the tool path by {how} (path_tol "
                        f"{path_tol:g}) at t = {tm[i]:.4g} s, between the knots at "
                        f"{times[k]:.4g} s and {times[k + 1]:.4g} s, where joint "
                        f"{robot.joints[j].name!r} moves at up to {speed[j]:.3g} "
                        f"{'rad' if revolute[j] else 'm'}/s: more samples, or a q0 that keeps "
                        f"the arm on one branch (or a larger path_tol)")
        self.success = not msgs
        if msgs:
            self.message = "; ".join(msgs)
        else:
            self.message = (f"IK converged at all {len(times)} knots (max position error "
                            f"{err.max():.2e} m) and the spline stays within "
                            f"{self.path_error.max():.2e} m of the path between them")


def _scaling(duration, samples, t0):
    """The knot times ``(K,)`` [s] and the minimum-jerk scaling ``s(t)`` of the path."""
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 2:
        raise ArgumentError("samples", samples, f"samples must be an int >= 2, given {samples!r}")
    T = _duration(duration)
    t0 = _start(t0)
    T = _span(t0, T, "duration", duration)
    t = t0 + T * np.linspace(0.0, 1.0, int(samples))
    t[-1] = t0 + T
    if np.any(np.diff(t) <= 0):
        raise ArgumentError("duration", duration, f"duration {duration:g} s is too short for "
                            f"{int(samples)} knots after t0 = {t0:g} s: knot times coincide "
                            f"in floating point")

    def s(tt):
        u = np.clip((np.asarray(tt, dtype=float) - t0) / T, 0.0, 1.0)
        return u**3 * (10 + u * (-15 + 6 * u))

    return t, s


def _point(x, name: str) -> np.ndarray:
    x = np.asarray(x, dtype=float)
    if x.shape not in ((2,), (3,)) and x.shape != (4, 4):
        raise ShapeError(name, "(3,), (2,) for a planar arm, or a pose (4, 4)", x.shape)
    if not np.all(np.isfinite(x)):
        raise ShapeError(name, "finite values", None, f"{name} must be finite")
    return x


def line(robot, start, end, duration, *, samples: int = 41, q0=None, tol: float = 1e-9,
         path_tol: float = 1e-3, t0: float = 0.0) -> CartesianTrajectory:
    """The tool along a straight line from ``start`` to ``end``, rest to rest.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        start, end: positions ``(3,)`` [m] (``(2,)`` for an arm in the base x-y plane), or
            poses ``(4, 4)``: the position moves on the segment and the orientation turns
            about one fixed axis (geodesic), both with the same timing.
        duration: [s].
        samples: IK knots along the path (``>= 2``).
        q0: ``(n,)`` first IK guess (chooses the branch); None: kd.ik's default.
        tol: IK tolerance [m, rad].
        path_tol: [m, rad] how far the joint spline may take the tool from the path between
            the knots (fk against the path at the same times) before ``success`` is False.
        t0: [s] start time.

    Returns:
        :class:`CartesianTrajectory`; check ``success``, ``failures`` and ``path_error``.

    Raises:
        ArgumentError: a ``duration``, ``samples``, ``path_tol`` or ``t0`` out of range (a
            duration too short for its knots is named).
    """
    from kinedyn.spatial import exp_so3, log_so3

    a, b = _point(start, "start"), _point(end, "end")
    if a.shape != b.shape:
        raise ShapeError("end", f"{a.shape} like start", b.shape)
    t, s = _scaling(duration, samples, t0)
    if a.shape == (4, 4):
        w = log_so3(b[:3, :3] @ a[:3, :3].T)

        def path(tt):
            st = s(tt)
            X = np.tile(np.eye(4), (len(st), 1, 1))
            X[:, :3, :3] = exp_so3(st[:, None] * w) @ a[:3, :3]
            X[:, :3, 3] = a[:3, 3] + st[:, None] * (b[:3, 3] - a[:3, 3])
            return X
    else:
        def path(tt):
            return a + s(tt)[:, None] * (b - a)
    return CartesianTrajectory(robot, t, path, position_only=a.shape != (4, 4), q0=q0, tol=tol,
                               path_tol=path_tol, duration=duration)


def circle(robot, center, radius, duration, *, normal=(0.0, 0.0, 1.0), start_angle: float = 0.0,
           turns: float = 1.0, samples: int = 81, q0=None, tol: float = 1e-9,
           path_tol: float = 1e-3, t0: float = 0.0) -> CartesianTrajectory:
    """The tool position around a circle (position only), rest to rest.

    The circle has centre ``center`` ``(3,)`` [m] (``(2,)`` for a planar arm: then it lies in
    the x-y plane), radius ``radius`` [m], in the plane normal to ``normal``; the angle runs
    from ``start_angle`` [rad] over ``turns`` turns with the minimum-jerk timing, measured
    from the in-plane axis ``e1`` (the base x axis projected on the plane, or y if x is
    normal to it), positive about ``normal``. The other arguments are those of :func:`line`;
    check ``success`` (IK at the knots, and the spline on the circle between them).
    """
    c = np.asarray(center, dtype=float)
    if c.shape not in ((2,), (3,)) or not np.all(np.isfinite(c)):
        raise ShapeError("center", "(3,) or (2,) finite", c.shape)
    r = _duration(radius, "radius")
    t, s = _scaling(duration, samples, t0)
    a0, turn = float(start_angle), 2 * np.pi * float(turns)
    if c.shape == (2,):
        def path(tt):
            ang = a0 + turn * s(tt)
            return c + r * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
    else:
        nrm = np.asarray(normal, dtype=float)
        if nrm.shape != (3,) or not np.linalg.norm(nrm) > 0:
            raise ArgumentError("normal", normal, "normal must be a non-zero 3-vector")
        nrm = nrm / np.linalg.norm(nrm)
        e1 = np.array([1.0, 0.0, 0.0]) - nrm[0] * nrm
        if np.linalg.norm(e1) < 1e-9:
            e1 = np.array([0.0, 1.0, 0.0]) - nrm[1] * nrm
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(nrm, e1)

        def path(tt):
            ang = a0 + turn * s(tt)
            return c + r * (np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2)
    return CartesianTrajectory(robot, t, path, position_only=True, q0=q0, tol=tol,
                               path_tol=path_tol, duration=duration)
