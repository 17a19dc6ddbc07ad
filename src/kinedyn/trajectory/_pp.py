"""Piecewise polynomials in joint space: the one representation of every trajectory.

Each joint ``j`` has its own breakpoints ``breaks[j] = (t_0, ..., t_S)`` and, on segment
``s``, a polynomial of degree at most 5 in the local time ``u = t - t_s``:
``q_j(t) = sum_k coeffs[j, s, k] u^k``. On ``[t_0, t_S]``, its end points included, the
trajectory is its polynomials (at ``t_0`` and ``t_S`` their one-sided values: a profile's
boundary velocities and accelerations are what was asked for); strictly outside it holds its
end positions at rest (``qd = qdd = 0``), so that a set-point controller tracking it settles.
A profile that starts or ends moving therefore has a jump in ``qd`` just outside its span.

The same two arrays feed the compiled evaluator :func:`pp_eval`, which the compiled
simulation loop calls at each integrator stage.
"""
from __future__ import annotations

import numpy as np

from kinedyn.errors import ArgumentError, ShapeError
from kinedyn.kernels._jit import kernel
DEG = 6  # coefficients per segment (degree <= 5)


@kernel
def pp_eval(breaks, coeffs, t, q, qd, qdd):
    """``q, qd, qdd`` ``(n,)`` of the piecewise polynomial at time ``t`` [s] (in place).

    On ``[t_0, t_S]``, end points included, the polynomials' values: at ``t_0`` the first
    segment's (the right limit), at ``t_S`` the last segment's (the left limit), so a profile
    gives its requested boundary velocities and accelerations there. Strictly before
    ``t_0`` and after ``t_S`` the joint rests at its end positions (``qd = qdd = 0``).
    """
    n = breaks.shape[0]
    S = coeffs.shape[1]
    for j in range(n):
        # At t_0 itself the first segment's start, at t_S the last segment's end, even one of
        # length zero (a blend shorter than the rounding of its break): their polynomials
        # hold the boundary values.
        if t <= breaks[j, 0]:
            s, u, rest = 0, 0.0, t < breaks[j, 0]
        elif t >= breaks[j, S]:
            s, u, rest = S - 1, breaks[j, S] - breaks[j, S - 1], t > breaks[j, S]
        else:
            s = 0
            while s < S - 1 and t >= breaks[j, s + 1]:
                s += 1
            u = t - breaks[j, s]
        # (scalar reads: a view of the row would cost two reference-count calls)
        c0, c1, c2 = coeffs[j, s, 0], coeffs[j, s, 1], coeffs[j, s, 2]
        c3, c4, c5 = coeffs[j, s, 3], coeffs[j, s, 4], coeffs[j, s, 5]
        q[j] = c0 + u * (c1 + u * (c2 + u * (c3 + u * (c4 + u * c5))))
        if rest:
            qd[j] = 0.0
            qdd[j] = 0.0
        else:
            qd[j] = c1 + u * (2.0 * c2 + u * (3.0 * c3 + u * (4.0 * c4 + u * 5.0 * c5)))
            qdd[j] = 2.0 * c2 + u * (6.0 * c3 + u * (12.0 * c4 + u * 20.0 * c5))


@kernel
def pp_eval_many(breaks, coeffs, t, out):
    """:func:`pp_eval` at each time of ``t`` ``(T,)`` into ``out`` ``(3, T, n)``."""
    for k in range(t.shape[0]):
        pp_eval(breaks, coeffs, t[k], out[0, k], out[1, k], out[2, k])


class Trajectory:
    """A joint-space trajectory: ``traj(t)`` gives ``(q, qd, qdd)``.

    Attributes:
        breaks: ``(n, S + 1)`` [s] each joint's segment boundaries.
        coeffs: ``(n, S, 6)`` polynomial coefficients in local time, lowest degree first.
        n: number of joints.
        t0, t1: [s] start and end. At ``t0`` and ``t1`` themselves ``qd, qdd`` are the
            polynomials' one-sided values (the requested boundary values); strictly before
            ``t0`` and after ``t1`` the trajectory rests at its end points.
    """

    kind = "piecewise polynomial"

    def __init__(self, breaks, coeffs):
        breaks = np.ascontiguousarray(breaks, dtype=float)
        coeffs = np.ascontiguousarray(coeffs, dtype=float)
        if breaks.ndim != 2 or coeffs.ndim != 3 or coeffs.shape[0] != breaks.shape[0] \
                or coeffs.shape[1] != breaks.shape[1] - 1 or coeffs.shape[2] != DEG:
            raise ShapeError("coeffs", f"(n, S, {DEG}) with breaks (n, S + 1)", coeffs.shape)
        if not (np.all(np.isfinite(breaks)) and np.all(np.isfinite(coeffs))):
            raise ShapeError("coeffs", "finite values", None, "a trajectory with NaN or inf")
        if np.any(np.diff(breaks, axis=1) < 0):
            raise ArgumentError("breaks", breaks, "segment boundaries must not decrease")
        breaks.setflags(write=False)
        coeffs.setflags(write=False)
        self.breaks, self.coeffs = breaks, coeffs

    @property
    def n(self) -> int:
        return self.breaks.shape[0]

    @property
    def t0(self) -> float:
        return float(self.breaks[:, 0].min())

    @property
    def t1(self) -> float:
        return float(self.breaks[:, -1].max())

    @property
    def duration(self) -> float:
        return self.t1 - self.t0

    def __call__(self, t):
        """``(q, qd, qdd)`` at times ``t`` [s]: each ``(n,)`` for a scalar ``t``, else
        ``t.shape + (n,)`` [rad or m, /s, /s^2]."""
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ShapeError("t", "finite values", None, "times must be finite")
        if t.ndim == 0:
            q, qd, qdd = np.empty(self.n), np.empty(self.n), np.empty(self.n)
            pp_eval(self.breaks, self.coeffs, float(t), q, qd, qdd)
            return q, qd, qdd
        out = np.empty((3, t.size, self.n))
        pp_eval_many(self.breaks, self.coeffs, np.ascontiguousarray(t.reshape(-1)), out)
        shape = t.shape + (self.n,)
        return out[0].reshape(shape), out[1].reshape(shape), out[2].reshape(shape)

    def q(self, t):
        return self(t)[0]

    def qd(self, t):
        return self(t)[1]

    def qdd(self, t):
        return self(t)[2]

    def peaks(self, samples: int = 2001):
        """``(|qd|_max, |qdd|_max)`` per joint ``(n,)`` each, sampled over ``[t0, t1]``
        (segment ends included)."""
        t = np.unique(np.concatenate([np.linspace(self.t0, self.t1, samples),
                                      self.breaks.ravel()]))
        # Just inside each segment end as well: the accelerations jump at a boundary (the
        # span's own ends are the polynomials' one-sided values, so they count as inside).
        eps = 1e-12 * max(1.0, self.duration)
        t = np.clip(np.concatenate([t, t - eps, t + eps]), self.t0, self.t1)
        _, qd, qdd = self(t)
        return np.abs(qd).max(axis=0), np.abs(qdd).max(axis=0)

    def __repr__(self) -> str:
        return (f"<{type(self).__name__} ({self.kind}): {self.n} joints, "
                f"t in [{self.t0:g}, {self.t1:g}] s, {self.coeffs.shape[1]} segment(s)>")


def constant(q) -> Trajectory:
    """A trajectory that rests at ``q`` ``(n,)`` for ever (a set point)."""
    q = np.asarray(q, dtype=float).reshape(-1)
    c = np.zeros((q.size, 1, DEG))
    c[:, 0, 0] = q
    return Trajectory(np.zeros((q.size, 2)), c)
