"""Compiled kernels of the numerical inverse kinematics (numba).

One Levenberg-Marquardt solve per target, with random restarts, written out in scalar code:
forward kinematics and the Jacobian in one pass (poses as 12-tuples, see
:mod:`kinedyn.kinematics._kernels`), the error, and a Cholesky solve of the ``m x m`` system
``(J J^T + lam I) y = e``, ``dq = J^T y`` (or of the ``n x n`` twin ``(J^T J + lam I) dq =
J^T e`` when the chain has fewer joints than the task has rows: the same step, smaller).

Targets are packed as 12 floats (rotation row-major, then position), and ``mode`` selects the
task: ``POSE`` (6 rows ``[p_t - p; log(R_t R^T)]`` in base axes), ``POSITION`` (3 rows) or
``PLANAR`` (2 rows: base x and y). The scratch arrays are allocated once per target, never
inside the iteration loop.
"""
from __future__ import annotations

from math import pi, sqrt, isfinite

import numpy as np

from kinedyn.compiled import C_GEAR, C_KIND, REVOLUTE
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import cholesky_solve, log_so3
from kinedyn.kinematics._kernels import fk_jacobian

njit = kernel(fastmath=False)

POSE = 0
POSITION = 1
PLANAR = 2

# Indices into the ``P`` parameter vector (floats, so that one array carries them all).
P_TOL = 0        # convergence tolerance on position [m] and angle [rad]
P_MAX_ITER = 1   # iterations per attempt
P_RESTARTS = 2   # random restarts after the first attempt
P_SEED = 3       # base seed of the restarts
P_LIMITS = 4     # 1.0: project every iterate onto the joint limits
P_MU0 = 5        # initial damping, relative to the largest diagonal entry of J J^T
P_WEIGHT = 6     # [1/m] weight of the position rows: 1 / the robot's reach
P_MAX_STEP = 8   # [rad or m] largest joint step, so one bad linearisation cannot fling q
P_STALL = 9      # accepted steps in a row each gaining < 1 % before an attempt is abandoned
NP = 10

# Chosen by measurement on panda, ur5 and puma560 and their scaled copies (bench_ik.py).
DEFAULTS = {P_MU0: 1e-2, P_WEIGHT: 1.0, P_MAX_STEP: 1.0, P_STALL: 6.0}
LAM_MIN = 1e-12  # damping bounds, relative to max diag(J J^T) (the rows are weighted, so
LAM_MAX = 1e6    # J is dimensionless)


@kernel(fastmath=False, internal=True)
def rotation_error(T, X):
    """``log(R_t R^T)`` (3 floats) and its angle [rad], robust at 0 and at a half turn."""
    return log_so3(T[0] * X[0] + T[1] * X[1] + T[2] * X[2],
                   T[0] * X[3] + T[1] * X[4] + T[2] * X[5],
                   T[0] * X[6] + T[1] * X[7] + T[2] * X[8],
                   T[3] * X[0] + T[4] * X[1] + T[5] * X[2],
                   T[3] * X[3] + T[4] * X[4] + T[5] * X[5],
                   T[3] * X[6] + T[4] * X[7] + T[5] * X[8],
                   T[6] * X[0] + T[7] * X[1] + T[8] * X[2],
                   T[6] * X[3] + T[7] * X[4] + T[8] * X[5],
                   T[6] * X[6] + T[7] * X[7] + T[8] * X[8])


@kernel(fastmath=False, internal=True)
def task_error(T, mode, X, e):
    """Fill ``e`` with the task error; return (position error [m], angle [rad])."""
    e0, e1, e2 = T[9] - X[9], T[10] - X[10], T[11] - X[11]
    if mode == PLANAR:
        e[0], e[1] = e0, e1
        return sqrt(e0 * e0 + e1 * e1), 0.0
    e[0], e[1], e[2] = e0, e1, e2
    perr = sqrt(e0 * e0 + e1 * e1 + e2 * e2)
    if mode == POSITION:
        return perr, 0.0
    w0, w1, w2, th = rotation_error(T, X)
    e[3], e[4], e[5] = w0, w1, w2
    return perr, th


@kernel(fastmath=False, internal=True)
def evaluate(J, G, T, mode, w, q, Jw, e):
    """Pose error at ``q`` and the Jacobian, the position rows of both weighted by ``w``
    [1/m] so that the problem is the same for a robot of any size: (position error [m],
    angle [rad], 1/2 |e_weighted|^2)."""
    X = fk_jacobian(J, G, q, Jw)
    perr, aerr = task_error(T, mode, X, e)
    m = 6 if mode == POSE else (3 if mode == POSITION else 2)
    mp = 2 if mode == PLANAR else 3
    for r in range(mp):
        e[r] *= w
        for p in range(J.shape[0]):
            Jw[r, p] *= w
    E = 0.0
    for r in range(m):
        E += e[r] * e[r]
    return perr, aerr, 0.5 * E


@kernel(fastmath=False, internal=True)
def next_uniform(rng):
    """A uniform float in [0, 1) from the generator state ``rng`` (a (1,) uint64 array),
    by SplitMix64: the kernel's own stream, so numba's global random state (a user's own
    jitted code) is left alone."""
    z = rng[0] + np.uint64(0x9E3779B97F4A7C15)
    rng[0] = z
    z = (z ^ (z >> np.uint64(30))) * np.uint64(0xBF58476D1CE4E5B9)
    z = (z ^ (z >> np.uint64(27))) * np.uint64(0x94D049BB133111EB)
    z = z ^ (z >> np.uint64(31))
    return float(z >> np.uint64(11)) * (1.0 / 9007199254740992.0)


@kernel(fastmath=False, internal=True)
def max_diag(Jw, m, n):
    """The largest diagonal entry of ``J J^T`` (rows ``0:m``), at least 1e-300."""
    big = 1e-300
    for r in range(m):
        s = 0.0
        for p in range(n):
            s += Jw[r, p] * Jw[r, p]
        big = max(big, s)
    return big


@kernel(fastmath=False, internal=True)
def lm_step(Jw, e, m, n, lam, free, A, y, dq):
    """The damped least-squares step ``dq = J^T (J J^T + lam I)^-1 e`` into ``dq``, using only
    the columns of the joints with ``free[i] == 1.0`` (the others get ``dq[i] = 0``)."""
    if m <= n:
        for i in range(m):
            for j in range(i + 1):
                s = 0.0
                for p in range(n):
                    s += Jw[i, p] * Jw[j, p] * free[p]
                A[i, j] = s
            A[i, i] += lam
            y[i] = e[i]
        if not cholesky_solve(A, y, m):
            return False
        for p in range(n):
            s = 0.0
            for i in range(m):
                s += Jw[i, p] * y[i]
            dq[p] = s * free[p]
    else:
        for i in range(n):
            for j in range(i + 1):
                s = 0.0
                for r in range(m):
                    s += Jw[r, i] * Jw[r, j]
                A[i, j] = s * free[i] * free[j]
            A[i, i] += lam
            s = 0.0
            for r in range(m):
                s += Jw[r, i] * e[r]
            dq[i] = s * free[i]
        if not cholesky_solve(A, dq, n):
            return False
    return True


@kernel(fastmath=False, internal=True)
def bounded_step(Jw, e, m, n, lam, q, lo, hi, limits, free, A, y, dq):
    """``lm_step`` with the joints that sit on a limit and would be pushed past it held
    fixed (an active set), so that the step slides along the limit instead of being
    clipped into a non-descent direction."""
    for i in range(n):
        free[i] = 1.0
    for _ in range(n):
        if not lm_step(Jw, e, m, n, lam, free, A, y, dq):
            return False
        if not limits:
            return True
        changed = False
        for i in range(n):
            if free[i] != 0.0 and ((q[i] <= lo[i] and dq[i] < 0.0)
                                   or (q[i] >= hi[i] and dq[i] > 0.0)):
                free[i] = 0.0
                changed = True
        if not changed:
            return True
    return True


@kernel(fastmath=False, internal=True)
def wrap_pi(x):
    """``x`` [rad] wrapped into ``[-pi, pi)``."""
    return x - 2.0 * pi * np.floor((x + pi) / (2.0 * pi))


@kernel(fastmath=False, internal=True)
def project(J, q, lo, hi, limits):
    """Clamp ``q`` into the limits; wrap revolute joints without limits into [-pi, pi)
    (``[-pi, pi) / gear`` for a geared joint: one turn). A helical joint is not periodic."""
    for i in range(q.shape[0]):
        if J[i, C_KIND] == REVOLUTE and lo[i] == -np.inf and hi[i] == np.inf:
            k = J[i, C_GEAR]
            q[i] = wrap_pi(q[i] * k) / k if k != 1.0 else wrap_pi(q[i])
        elif limits:
            if q[i] < lo[i]:
                q[i] = lo[i]
            elif q[i] > hi[i]:
                q[i] = hi[i]


@kernel(fastmath=False, internal=True)
def random_config(J, lo, hi, q, rng):
    """A uniform sample within the limits (``[-pi, pi]`` or ``[-1, 1]`` m where infinite)."""
    for i in range(q.shape[0]):
        span = pi / J[i, C_GEAR] if J[i, C_KIND] == REVOLUTE else 1.0
        a = lo[i] if lo[i] > -np.inf else (hi[i] - 2.0 * span if hi[i] < np.inf else -span)
        b = hi[i] if hi[i] < np.inf else (lo[i] + 2.0 * span if lo[i] > -np.inf else span)
        q[i] = a + (b - a) * next_uniform(rng)


@njit
def solve_one(J, G, T, mode, q0, lo, hi, P, k, q_out):
    """Solve one target; ``q_out`` (n,) gets the answer (the best iterate if none converged).

    Levenberg-Marquardt with Nielsen's damping update (1999): the damping starts at
    ``mu0 max diag(J J^T)`` and follows the gain ratio ``rho`` of the actual to the predicted
    decrease of the error, ``lam *= max(1/3, 1 - (2 rho - 1)^3)`` after a step that lowers
    it, ``lam *= nu, nu *= 2`` after one that does not.

    Returns (success, iterations, attempts, position error, angle error).
    """
    n = J.shape[0]
    m = 6 if mode == POSE else (3 if mode == POSITION else 2)
    tol = P[P_TOL]
    w = P[P_WEIGHT]
    max_iter = int(P[P_MAX_ITER])
    restarts = int(P[P_RESTARTS])
    limits = P[P_LIMITS] != 0.0
    mu0, max_step, stall_iters = P[P_MU0], P[P_MAX_STEP], int(P[P_STALL])
    Jw, Jn = np.empty((6, n)), np.empty((6, n))
    e, en = np.empty(6), np.empty(6)
    A = np.empty((max(m, n), max(m, n)))
    y = np.empty(max(m, n))
    dq = np.empty(n)
    free = np.empty(n)
    q, qn = np.empty(n), np.empty(n)
    # Seeded per target, so a batch gives the answers of single calls.
    rng = np.empty(1, dtype=np.uint64)
    rng[0] = np.uint64((int(P[P_SEED]) * 1000003 + k * 7919) % 4294967296)
    best_E = np.inf
    best_p = best_a = np.inf
    total = 0
    for attempt in range(restarts + 1):
        if attempt == 0:
            for i in range(n):
                q[i] = q0[i]
        else:
            random_config(J, lo, hi, q, rng)
        project(J, q, lo, hi, limits)
        perr, aerr, E = evaluate(J, G, T, mode, w, q, Jw, e)
        scale0 = max_diag(Jw, m, n)
        lam = mu0 * scale0
        nu = 2.0
        stall = 0
        it = 0
        while True:
            if E < best_E:
                best_E, best_p, best_a = E, perr, aerr
                for i in range(n):
                    q_out[i] = q[i]
            if perr <= tol and aerr <= tol:
                return True, total + it, attempt + 1, perr, aerr
            if it >= max_iter or stall >= stall_iters or lam > LAM_MAX * scale0:
                break
            it += 1
            if not bounded_step(Jw, e, m, n, lam, q, lo, hi, limits, free, A, y, dq):
                lam *= nu
                nu *= 2.0
                continue
            big = 0.0
            for i in range(n):
                big = max(big, abs(dq[i]))
            scale = max_step / big if big > max_step else 1.0
            # The decrease the linear model predicts for the step h = scale dq:
            # e.(J h) - |J h|^2 / 2.
            pred = 0.0
            for r in range(m):
                jh = 0.0
                for p in range(n):
                    jh += Jw[r, p] * dq[p]
                jh *= scale
                pred += e[r] * jh - 0.5 * jh * jh
            for i in range(n):
                qn[i] = q[i] + scale * dq[i]
            project(J, qn, lo, hi, limits)
            pn, an, En = evaluate(J, G, T, mode, w, qn, Jn, en)
            if En < E:
                stall = stall + 1 if En > 0.99 * E else 0
                rho = (E - En) / pred if pred > 0.0 else 1.0
                q, qn = qn, q
                Jw, Jn = Jn, Jw
                e, en = en, e
                perr, aerr, E = pn, an, En
                t = 2.0 * rho - 1.0
                lam = max(lam * max(1.0 / 3.0, 1.0 - t * t * t), LAM_MIN * scale0)
                nu = 2.0
            else:
                lam *= nu
                nu *= 2.0
        total += it
    return False, total, restarts + 1, best_p, best_a


@kernel(fastmath=False, nogil=True)
def solve_rows(J, G, T, mode, q0, lo, hi, P, q_out, ok, iters, attempts, perr, aerr, start,
               stop):
    """``solve_one`` for rows ``start:stop`` of ``T`` (B, 12) and ``q0`` (B, n), without
    the GIL (the rows of a batch are shared among threads)."""
    for k in range(start, stop):
        s, it, at, pe, ae = solve_one(J, G, T[k], mode, q0[k], lo, hi, P, k, q_out[k])
        ok[k], iters[k], attempts[k], perr[k], aerr[k] = s, it, at, pe, ae
    return -1


@njit
def check_targets(T, mode, tol):
    """Index of the first target that is not finite or (pose mode) not rigid, else -1.

    Rigid: ``R^T R = I`` and ``det R = 1`` within ``tol``.
    """
    for k in range(T.shape[0]):
        for j in range(12):
            if not isfinite(T[k, j]):
                return k
        if mode != POSE:
            continue
        r = T[k]
        for a in range(3):
            for b in range(a, 3):
                s = r[a] * r[b] + r[3 + a] * r[3 + b] + r[6 + a] * r[6 + b]
                if abs(s - (1.0 if a == b else 0.0)) > tol:
                    return k
        det = (r[0] * (r[4] * r[8] - r[5] * r[7]) - r[1] * (r[3] * r[8] - r[5] * r[6])
               + r[2] * (r[3] * r[7] - r[4] * r[6]))
        if abs(det - 1.0) > tol:
            return k
    return -1


@njit
def pack_poses(X, T):
    """Rows ``T`` (B, 12) of the poses ``X`` (B, 4, 4); the index of the first one whose last
    row is not ``[0, 0, 0, 1]`` (or that is not finite), else -1."""
    for k in range(X.shape[0]):
        for a in range(3):
            for b in range(3):
                T[k, 3 * a + b] = X[k, a, b]
            T[k, 9 + a] = X[k, a, 3]
        if not (X[k, 3, 0] == 0.0 and X[k, 3, 1] == 0.0 and X[k, 3, 2] == 0.0
                and X[k, 3, 3] == 1.0):
            return k
    return -1
