"""Point-to-point profiles and via-point splines in joint space.

Every profile is a :class:`~kinedyn.trajectory.Trajectory` (a piecewise polynomial), so it
evaluates ``q, qd, qdd`` at arrays of times and runs inside the compiled simulation loop.

A duration, limits, or both: with ``v_max``/``a_max`` [per joint, rad/s and rad/s^2] and no
duration, the profile is the fastest one within the limits (all joints synchronised to the
slowest); with a duration and limits, a duration that would break a limit raises
:class:`~kinedyn.ArgumentError` naming the shortest feasible one. A duration (or via-point
times) so short that the profile's velocities or accelerations overflow the floating-point
range, or so short against ``t0`` that ``t0 + duration == t0``, raises ArgumentError naming
the duration (the times).

Each profile is its polynomials on ``[t0, t1]``, end points included: at ``t0`` and ``t1``
``qd`` and ``qdd`` are the boundary values asked for (``qd0``, ``qd1``, ...; zero for a
rest-to-rest profile, whose ``qdd`` at the ends is the blends' ``+-a_blend`` for LSPB and
``+-6 D / T^2`` for a cubic). Strictly before ``t0`` and after ``t1`` it rests at its end
positions.
"""
from __future__ import annotations

import numpy as np

from kinedyn.errors import ArgumentError, ShapeError
from kinedyn.trajectory._pp import DEG, Trajectory

__all__ = ["cubic", "quintic", "minimum_jerk", "lspb", "via_points"]

# Peak |velocity| and |acceleration| of the rest-to-rest profiles, per unit distance D and
# duration T: |qd|max = KV D / T, |qdd|max = KA D / T^2.
_PEAKS = {
    "cubic": (1.5, 6.0),
    "quintic": (1.875, 10.0 / np.sqrt(3.0)),   # at u = 1/2 and u = 1/2 -+ sqrt(3)/6
}


def _points(q0, q1):
    q0 = np.asarray(q0, dtype=float).reshape(-1) if np.ndim(q0) else np.array([float(q0)])
    q1 = np.asarray(q1, dtype=float).reshape(-1) if np.ndim(q1) else np.array([float(q1)])
    if q0.shape != q1.shape:
        raise ShapeError("q1", f"({q0.size},) like q0", q1.shape)
    if not (np.all(np.isfinite(q0)) and np.all(np.isfinite(q1))):
        raise ShapeError("q0", "finite values", None, "end points must be finite")
    return q0, q1


def _vec(x, n: int, name: str, default=0.0) -> np.ndarray:
    if x is None:
        return np.full(n, default)
    x = np.broadcast_to(np.asarray(x, dtype=float), (n,)) if np.ndim(x) == 0 else \
        np.asarray(x, dtype=float)
    if x.shape != (n,):
        raise ShapeError(name, f"({n},) or a scalar", x.shape)
    if not np.all(np.isfinite(x)):
        raise ShapeError(name, "finite values", None, f"{name} must be finite")
    return np.array(x)


def _limit(x, n: int, name: str):
    if x is None:
        return None
    v = _vec(x, n, name)
    if np.any(v <= 0):
        raise ArgumentError(name, x, f"{name} must be positive, given {x!r}")
    return v


def _start(t0) -> float:
    """The start time ``t0`` [s], a finite number."""
    if isinstance(t0, bool) or not isinstance(t0, (int, float, np.integer, np.floating)) \
            or not np.isfinite(t0):
        raise ArgumentError("t0", t0, f"t0 must be a finite number [s], given {t0!r}")
    return float(t0)


def _span(t0: float, T: float, name: str = "duration", value=None, what: str = "") -> float:
    """The duration as the breaks ``(t0, t0 + T)`` hold it, ``(t0 + T) - t0`` [s].

    The coefficients are computed with this span rather than with ``T``, so that the
    polynomial evaluated at the last break gives the requested end values (a ``T`` that
    rounds against a large ``t0`` would otherwise move the end point).
    """
    Ts = (t0 + T) - t0
    if not Ts > 0.0:
        raise ArgumentError(name, T if value is None else value,
                            f"{what or f'{name} {T:g} s'} is lost against the start time "
                            f"t0 = {t0:g} s (t0 + {name} == t0 in floating point)")
    return Ts


# The largest factor each coefficient (of u^0 .. u^5) gets in q, qd or qdd.
_DERIVATIVE_FACTORS = np.array([1.0, 1.0, 2.0, 6.0, 12.0, 20.0])


def _trajectory(breaks, coeffs, name: str, value, what: str) -> Trajectory:
    """The :class:`Trajectory` of ``breaks, coeffs``, its velocities and accelerations checked
    to be within the floating-point range: a duration that is too short is named (``name``,
    the user's argument, described by ``what``) rather than the internal coefficients."""
    with np.errstate(over="ignore", invalid="ignore"):
        ok = bool(np.all(np.isfinite(coeffs * _DERIVATIVE_FACTORS)) and
                  np.all(np.isfinite(breaks)))
    if not ok:
        raise ArgumentError(name, value, f"{what} is too short for this move: the profile's "
                            "velocities or accelerations overflow the floating-point range")
    return Trajectory(breaks, coeffs)


def _duration(T, name: str = "duration") -> float:
    if isinstance(T, bool) or not isinstance(T, (int, float, np.integer, np.floating)) \
            or not (0.0 < float(T) < np.inf):
        raise ArgumentError(name, T, f"{name} must be a positive finite number [s], given {T!r}")
    return float(T)


def _timing(kind: str, D: np.ndarray, T, v_max, a_max) -> float:
    """The duration of a rest-to-rest polynomial profile: given, or the fastest within the
    limits; a given one is checked against them."""
    n = D.size
    v_max, a_max = _limit(v_max, n, "v_max"), _limit(a_max, n, "a_max")
    kv, ka = _PEAKS[kind]
    fastest = 0.0
    if v_max is not None:
        fastest = max(fastest, float(np.max(kv * np.abs(D) / v_max)))
    if a_max is not None:
        fastest = max(fastest, float(np.sqrt(np.max(ka * np.abs(D) / a_max))))
    if T is None:
        if v_max is None and a_max is None:
            raise ArgumentError("duration", None, "give a duration, or v_max and/or a_max")
        if fastest == 0.0:
            raise ArgumentError("q1", None, "q1 == q0: no motion to time by the limits; "
                                "give a duration")
        return fastest
    T = _duration(T)
    if T < fastest * (1 - 1e-12):
        raise ArgumentError("duration", T, f"duration {T:g} s breaks the velocity or "
                            f"acceleration limit; the shortest feasible one is {fastest:.6g} s")
    return T


def _what(T: float, duration) -> str:
    """The duration ``T`` [s] described for a message (``duration`` None: timed by the
    limits)."""
    return f"duration {T:g} s" + ("" if duration is not None else
                                  " (the fastest within v_max/a_max)")


def _segment(n: int, t0: float, T: float, coeffs_of, duration) -> Trajectory:
    """One polynomial per joint on ``[t0, t0 + T]``, ``coeffs_of(T)`` ``(n, k)`` evaluated on
    the span the breaks hold; ``duration`` is the user's (None: timed by the limits)."""
    name, value, what = "duration", T if duration is None else duration, _what(T, duration)
    T = _span(t0, T, name, value, what)
    with np.errstate(all="ignore"):   # an overflow is reported by _trajectory, by name
        c = coeffs_of(T)
    coeffs = np.zeros((n, 1, DEG))
    coeffs[:, 0, :c.shape[1]] = c
    breaks = np.empty((n, 2))
    breaks[:, 0], breaks[:, 1] = t0, t0 + T
    return _trajectory(breaks, coeffs, name, value, what)


# Divided by T one power at a time: no T**5 to underflow for a short duration (a move of
# zero then stays 0 / T = 0, not 0 / 0), and an overflow shows as inf, reported by name.
def _cubic_coeffs(q0, q1, v0, v1, T):
    DT = (q1 - q0) / T
    return np.stack([q0, v0, (3 * DT - (2 * v0 + v1)) / T,
                     (-2 * DT + (v0 + v1)) / T / T], axis=-1)


def _quintic_coeffs(q0, q1, v0, v1, a0, a1, T):
    DT = (q1 - q0) / T
    c3 = (20 * DT - (8 * v1 + 12 * v0) - (3 * a0 - a1) * T) / T / (2 * T)
    c4 = (-30 * DT + (14 * v1 + 16 * v0) + (3 * a0 - 2 * a1) * T) / T / T / (2 * T)
    c5 = (12 * DT - 6 * (v1 + v0) + (a1 - a0) * T) / T / T / T / (2 * T)
    return np.stack([q0, v0, a0 / 2, c3, c4, c5], axis=-1)


class _Profile(Trajectory):
    def __init__(self, base: Trajectory, kind: str):
        super().__init__(base.breaks, base.coeffs)
        self.kind = kind


def cubic(q0, q1, duration=None, *, qd0=None, qd1=None, v_max=None, a_max=None,
          t0: float = 0.0) -> Trajectory:
    """Cubic polynomial from ``q0`` to ``q1`` ``(n,)`` [rad or m] with end velocities
    ``qd0, qd1`` (default 0).

    Args:
        duration: [s]; None with limits: the fastest rest-to-rest cubic within them
            (peak ``|qd| = 1.5 D / T``, ``|qdd| = 6 D / T^2``).
        v_max, a_max: ``(n,)`` or scalar limits (rest-to-rest only).
        t0: [s] start time.

    >>> from kinedyn import trajectory
    >>> tr = trajectory.cubic([0.0], [1.0], 2.0)
    >>> [float(x[0]) for x in tr(1.0)]    # half-way: q, qd (peak 1.5 D/T), qdd
    [0.5, 0.75, 0.0]
    """
    q0, q1 = _points(q0, q1)
    n = q0.size
    v0, v1 = _vec(qd0, n, "qd0"), _vec(qd1, n, "qd1")
    if (v_max is not None or a_max is not None) and (np.any(v0) or np.any(v1)):
        raise ArgumentError("v_max", v_max, "limits apply to rest-to-rest profiles; with end "
                            "velocities give a duration and check trajectory.peaks()")
    T = _timing("cubic", q1 - q0, duration, v_max, a_max)
    return _Profile(_segment(n, _start(t0), T, lambda T: _cubic_coeffs(q0, q1, v0, v1, T),
                             duration), "cubic")


def quintic(q0, q1, duration=None, *, qd0=None, qd1=None, qdd0=None, qdd1=None, v_max=None,
            a_max=None, t0: float = 0.0) -> Trajectory:
    """Quintic polynomial from ``q0`` to ``q1`` ``(n,)`` with end velocities and accelerations
    (default 0; then it is the minimum-jerk profile). Arguments as :func:`cubic`; the
    rest-to-rest peaks are ``|qd| = 1.875 D / T``, ``|qdd| = 5.774 D / T^2``."""
    q0, q1 = _points(q0, q1)
    n = q0.size
    v0, v1 = _vec(qd0, n, "qd0"), _vec(qd1, n, "qd1")
    a0, a1 = _vec(qdd0, n, "qdd0"), _vec(qdd1, n, "qdd1")
    if (v_max is not None or a_max is not None) and (np.any(v0) or np.any(v1) or np.any(a0)
                                                     or np.any(a1)):
        raise ArgumentError("v_max", v_max, "limits apply to rest-to-rest profiles; with end "
                            "velocities give a duration and check trajectory.peaks()")
    T = _timing("quintic", q1 - q0, duration, v_max, a_max)
    return _Profile(_segment(n, _start(t0), T,
                             lambda T: _quintic_coeffs(q0, q1, v0, v1, a0, a1, T), duration),
                    "quintic")


def minimum_jerk(q0, q1, duration=None, *, v_max=None, a_max=None,
                 t0: float = 0.0) -> Trajectory:
    """The rest-to-rest profile minimising the integral of the squared jerk (Flash & Hogan):
    ``q = q0 + (q1 - q0)(10 u^3 - 15 u^4 + 6 u^5)``, ``u = (t - t0) / T``; a duration, or the
    fastest within ``v_max`` and/or ``a_max``."""
    q0, q1 = _points(q0, q1)
    n = q0.size
    T = _timing("quintic", q1 - q0, duration, v_max, a_max)
    D = q1 - q0

    def coeffs(T):
        DT3 = D / T / T / T
        return np.stack([q0, 0 * D, 0 * D, 10 * DT3, -15 * DT3 / T, 6 * DT3 / T / T], axis=-1)

    return _Profile(_segment(n, _start(t0), T, coeffs, duration), "minimum jerk")


def lspb(q0, q1, duration=None, *, v_max=None, a_max=None, t0: float = 0.0) -> Trajectory:
    """Linear segment with parabolic blends (trapezoidal velocity), rest to rest.

    Each joint accelerates at a constant rate, cruises, and decelerates symmetrically; all
    joints start and end together.

    Args:
        duration: [s]. Alone: cruise at ``1.5 D / T`` (blends of ``T / 3``).
        v_max, a_max: ``(n,)`` or scalar limits. Without a duration both are needed, and the
            result is the fastest profile within them (triangular when the distance is too
            short to reach ``v_max``). With a duration, each joint uses ``a_max`` when given
            (else the cruise speed ``min(1.5 D/T, v_max)``), and an infeasible duration raises
            ArgumentError naming the shortest feasible one.
        t0: [s] start time.

    >>> from kinedyn import trajectory
    >>> tr = trajectory.lspb([0.0], [1.0], v_max=1.0, a_max=2.0)
    >>> tr.duration     # D / v + v / a
    1.5
    """
    q0, q1 = _points(q0, q1)
    n = q0.size
    t0 = _start(t0)
    D = q1 - q0
    A = np.abs(D)
    v_lim, a_lim = _limit(v_max, n, "v_max"), _limit(a_max, n, "a_max")
    if duration is None:
        if v_lim is None or a_lim is None:
            raise ArgumentError("duration", None, "lspb needs a duration, or both v_max and "
                                "a_max")
        tri = A <= v_lim * (v_lim / a_lim)   # (v_lim**2 may overflow)
        Tj = np.where(tri, 2 * np.sqrt(A / a_lim), A / v_lim + v_lim / a_lim)
        T = float(Tj.max())
        if T == 0.0:
            raise ArgumentError("q1", None, "q1 == q0: no motion to time by the limits; give "
                                "a duration")
    else:
        T = _duration(duration)
    name, value, what = "duration", T if duration is None else duration, _what(T, duration)
    T = _span(t0, T, name, value, what)
    # The shortest duration each joint allows under the limits given.
    with np.errstate(divide="ignore", invalid="ignore"):
        if a_lim is not None and v_lim is not None:
            tri = A <= v_lim * (v_lim / a_lim)
            shortest = np.where(tri, 2 * np.sqrt(A / a_lim), A / v_lim + v_lim / a_lim)
        elif a_lim is not None:
            shortest = 2 * np.sqrt(A / a_lim)
        elif v_lim is not None:
            shortest = A / v_lim  # an open bound: at it the blends would be instantaneous
        else:
            shortest = np.zeros(n)
    shortest = np.where(A > 0, shortest, 0.0)
    tight = T <= shortest if (a_lim is None and v_lim is not None) else \
        T < shortest * (1 - 1e-12)
    if np.any(tight & (A > 0)):
        raise ArgumentError("duration", duration, f"duration {T:g} s is infeasible within the "
                            f"limits; the shortest feasible one is "
                            f"{float(shortest.max()):.6g} s" +
                            (" (exclusive)" if a_lim is None else ""))
    # Per joint: blend acceleration a and cruise speed v with A = v (T - v / a).
    v = np.zeros(n)
    a = np.ones(n)
    with np.errstate(all="ignore"):  # an overflow is reported by _trajectory, by name
        for j in range(n):
            if A[j] == 0.0:
                continue
            if a_lim is not None:
                # The smaller root of v^2 - a T v + a A = 0, written without cancellation (a
                # short move would lose every digit in a T - sqrt(...)).
                disc = max((a_lim[j] * T) ** 2 - 4 * a_lim[j] * A[j], 0.0)
                v[j] = 2 * a_lim[j] * A[j] / (a_lim[j] * T + np.sqrt(disc))
                a[j] = a_lim[j]
            else:
                v[j] = 1.5 * A[j] / T if v_lim is None else min(1.5 * A[j] / T, v_lim[j])
                # v (v / (v T - A)): v^2 would underflow for a tiny move.
                a[j] = v[j] * (v[j] / (v[j] * T - A[j]))
        moving = A > 0
        breaks = np.empty((n, 4))
        coeffs = np.zeros((n, 3, DEG))
        sgn = np.sign(D)
        for j in range(n):
            if not moving[j]:
                breaks[j] = [t0, t0 + T / 3, t0 + 2 * T / 3, t0 + T]
                coeffs[j, :, 0] = q0[j]
                continue
            tb = min(v[j] / a[j], T / 2)   # (a triangle's v / a may round past T / 2)
            s, aj, vj = sgn[j], a[j], v[j]
            breaks[j] = [t0, t0 + tb, t0 + T - tb, t0 + T]
            breaks[j, 2] = max(breaks[j, 2], breaks[j, 1])
            # The blends as long as the breaks hold them (t0 + T - tb rounds): the last one then
            # ends at rest at t1 to rounding, whatever the rounding of its break.
            tb0, tb1 = breaks[j, 1] - breaks[j, 0], breaks[j, 3] - breaks[j, 2]
            coeffs[j, 0, :3] = [q0[j], 0.0, s * aj / 2]
            coeffs[j, 1, :2] = [q0[j] + s * aj * tb0**2 / 2, s * vj]
            coeffs[j, 2, :3] = [q1[j] - s * aj * tb1**2 / 2, s * aj * tb1, -s * aj / 2]
    tr = _Profile(_trajectory(breaks, coeffs, name, value, what), "LSPB")
    tr.v_cruise, tr.a_blend = v * sgn, a
    return tr


def via_points(points, times, *, qd0=None, qd1=None) -> Trajectory:
    """A clamped cubic spline through via points: positions, velocities and accelerations
    continuous at every via point, given velocities (default 0) at both ends.

    Args:
        points: ``(K, n)`` [rad or m], ``K >= 2``.
        times: ``(K,)`` [s], strictly increasing.
        qd0, qd1: ``(n,)`` end velocities.

    >>> from kinedyn import trajectory
    >>> tr = trajectory.via_points([[0.0], [1.0], [0.0]], [0.0, 1.0, 2.0])
    >>> float(tr.q(1.0)[0]), float(tr.qd(1.0)[0])
    (1.0, 0.0)
    """
    P = np.asarray(points, dtype=float)
    t = np.asarray(times, dtype=float)
    if P.ndim != 2 or P.shape[0] < 2:
        raise ShapeError("points", "(K, n) with K >= 2", P.shape)
    if t.shape != (P.shape[0],):
        raise ShapeError("times", f"({P.shape[0]},)", t.shape)
    if not (np.all(np.isfinite(P)) and np.all(np.isfinite(t))):
        raise ShapeError("points", "finite values", None, "via points and times must be finite")
    if np.any(np.diff(t) <= 0):
        raise ArgumentError("times", times, "via-point times must increase strictly")
    n = P.shape[1]
    v0, v1 = _vec(qd0, n, "qd0"), _vec(qd1, n, "qd1")
    what = f"the spacing of times (down to {float(np.min(np.diff(t))):g} s)"
    tr = _Profile(_spline(P, t, v0, v1, "times", times, what), "via points")
    tr.points, tr.times = P, t
    return tr


def _spline(P, t, v0, v1, name: str, value, what: str) -> Trajectory:
    """The clamped cubic spline through ``P`` ``(K, n)`` at ``t`` ``(K,)`` (strictly
    increasing) with end velocities ``v0, v1``; a spacing of the knots too short for the
    moves is reported as ``name`` (the user's argument, ``value``, described by ``what``)."""
    from scipy.interpolate import CubicSpline

    n = P.shape[1]
    with np.errstate(all="ignore"):   # an overflow is reported by _trajectory, by name
        try:
            sp = CubicSpline(t, P, bc_type=((1, v0), (1, v1)))
        except ValueError:   # scipy's own check of the slopes: they overflowed
            sp = None
    if sp is None:
        raise ArgumentError(name, value, f"{what} is too short for this move: the spline's "
                            "slopes overflow the floating-point range")
    # scipy: c[k, s, j] multiplies u^(3 - k).
    coeffs = np.zeros((n, len(t) - 1, DEG))
    coeffs[:, :, :4] = np.transpose(sp.c[::-1], (2, 1, 0))
    return _trajectory(np.broadcast_to(t, (n, len(t))), coeffs, name, value, what)
