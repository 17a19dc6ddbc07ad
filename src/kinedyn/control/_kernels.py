"""Compiled fixed-step simulation (numba): RK4 and semi-implicit Euler, with the built-in
controllers and trajectories evaluated inside the loop.

One simulation per initial condition ``b`` (and per robot ``r = b`` when a stack of robots
of one structure is given, else ``r = 0``); the batch is shared among threads in row slices
(:func:`kinedyn._call.parallel_rows`; the kernel holds no GIL). Each simulation owns its
scratch and one workspace of the kernels (:func:`kinedyn.compiled.workspace`), made once in
:func:`simulate_rows`: nothing else in the loop allocates, so it is compiled without
reference counts.

The loop is a template. What it takes from outside (the plant's ABA and energies, the
controller model's gravity, inverse dynamics and energies, the law to compile and whether
the hard stops are) is imported above the line ``PLUGS_END`` from
:mod:`kinedyn.control._plugs` (the layer's kernels, every law); an instance of the loop is
this file's text below that line under a block of its own (:mod:`kinedyn.control._codegen`:
one law on the layer's kernels, or one robot and one law on code generated for it).

Controller codes (``ctrl``), with ``e = q_r - q``, ``ed = qd_r - qd`` for the reference
``q_r(t)`` (a piecewise polynomial, :mod:`kinedyn.trajectory._pp`):

===== ================ =========================================================
code  law              torque
===== ================ =========================================================
0     none             ``tau_ff``
1     PD               ``Kp e - Kd qd``
2     PD + gravity     ``Kp e - Kd qd + g(q)``
3     computed torque  ``rnea(q, qd, qdd_r + Kd ed + Kp e)``
4     PD+              ``rnea(q, qd, qdd_r) + C(q, qd)(qd_r - qd) + Kp e + Kd ed``
5     Slotine-Li       ``Y(q, qd, v_r, a_r) z - Kd s``, with ``v_r = qd_r + Kp e``,
                       ``a_r = qdd_r + Kp ed``, ``s = qd - v_r`` and the estimate ``z``
                       integrated with the state: ``zdot = -Gam Y^T s``
6     Cartesian PD +   ``J^T (Kp e + Kd ed) + g(q)``, ``e, ed`` the task's pose and twist
      gravity          errors (:mod:`kinedyn.control.task_space`)
7     operational      ``J^T Lambda (a - Jdot qd) + C qd + g + N^T M a0``, ``a = xdd_r + Kd
      space            ed + Kp e``, ``Lambda`` damped near singularities
8     impedance        law 7 with ``Kp = Md^-1 K``, ``Kd = Md^-1 D``
===== ================ =========================================================

each saturated at the controller's ``+-tau_max`` and then plus the feed-forward ``tau_ff``
(as in the Python loop: the limits are the controller's). For Slotine-Li the slots hold
``Kp = Lambda``, ``Kd = K``, ``P = Gamma^-1`` and ``theta`` the true parameters (for ``V``
only); for the task-space laws ``Gam`` holds their parameters in its row 0 (the task, its
reference, the damping and the posture: ``T_*``) and ``P`` their V's matrix; for the others
the estimate has no entries (``nz = 0``). The controllers use the rigid-body
model (no armature, no friction), as their Python twins in :mod:`kinedyn.control.controllers`.

Status per simulation: 0 done; ``j + 1`` stopped at joint ``j``'s limit; ``-(j + 1)`` the mass
matrix became singular at joint ``j``; ``RUN_NONFINITE`` (-1000) the state became non-finite
(not the kernels' ``NONFINITE``, -1, which generated plugs import into an instance).
"""
from __future__ import annotations

# --- the plugs: the plant's dynamics, the controller model's, and what to compile ---------
# (kinedyn.control._plugs has their signatures; an instance of this loop has its own block
# here, and below the next line the text of this file)
from kinedyn.control._plugs import (CLAMP, LAW, model_gravity, model_kinetic,  # noqa: F401
                                    model_potential, model_rnea, plant_aba, plant_kinetic,
                                    plant_potential)
# --- PLUGS_END: below this line, the same text in every instance of the loop -------------
import numpy as np

from kinedyn.compiled import C_ARMATURE, workspace_size
from kinedyn.control._plugs import ANY_LAW
from kinedyn.dynamics._kernels import ARMATURE, coriolis_ws, crba_ws
from kinedyn.dynamics._regressor_kernels import SLOTINE, regressor_ws
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import (cholesky_factor, cholesky_solve, cholesky_substitute,
                                     log_so3)
from kinedyn.kinematics._kernels import fk_jacobian, jacobian_dot_qd_ws
from kinedyn.trajectory._pp import pp_eval

# Everything the loop calls is compiled without reference counts (it allocates nothing: the
# scratch and the kernels' workspace are simulate_rows', once per simulation).
light = kernel(refcount=False, internal=True)
_workspace_size = light(workspace_size)

NONE, PD, PD_GRAVITY, COMPUTED_TORQUE, PD_PLUS, SLOTINE_LI = 0, 1, 2, 3, 4, 5
# The task-space laws (kinedyn.control.task_space): their parameters in row 0 of ``Gam``
# (layout T_* below), their scratch ``S`` (layout S_* below).
CARTESIAN_PD, OPERATIONAL_SPACE, IMPEDANCE = 6, 7, 8
TASK_LAWS = (CARTESIAN_PD, OPERATIONAL_SPACE, IMPEDANCE)
RK4, SEMI_IMPLICIT_EULER = 0, 1
IGNORE_LIMITS, STOP_AT_LIMITS, CLAMP_AT_LIMITS = 0, 1, 2
RUN_NONFINITE = -1000


@light
def _matvec_add(A, x, y, s):
    """``y += s A x`` (``A`` ``(m, n)``)."""
    m, n = A.shape
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += A[i, j] * x[j]
        y[i] += s * acc


@light
def _bilinear(a, A, b, m):
    """``a^T A b`` over the first ``m`` entries."""
    acc = 0.0
    for i in range(m):
        for j in range(m):
            acc += a[i] * A[i, j] * b[j]
    return acc


@light
def _quad(A, x):
    """``x^T A x``."""
    return _bilinear(x, A, x, x.shape[0])


@kernel(inline=True)
def _reference(breaks, coeffs, t, q, qd, R):
    """The reference ``q_r, qd_r, qdd_r`` at ``t`` into rows 0-2 of ``R``, ``e``, ``ed``
    into rows 3-4."""
    pp_eval(breaks, coeffs, t, R[0], R[1], R[2])
    for i in range(q.shape[0]):
        R[3, i] = R[0, i] - q[i]
        R[4, i] = R[1, i] - qd[i]


@kernel(inline=True)
def _law_pd(with_gravity, Jc, Gc, q, qd, Kp, Kd, R, tau, ws):
    if with_gravity:
        model_gravity(Jc, Gc, q, tau, R, ws)
    _gain_add(Kp, R[3], tau, 1.0)
    _gain_add(Kd, qd, tau, -1.0)


@kernel(inline=True)
def _law_computed_torque(Jc, Gc, q, qd, Kp, Kd, R, tau, ws):
    # The outer loop's acceleration, kept in row 2 (the reference's qdd is not needed
    # again this step).
    _gain_add(Kd, R[4], R[2], 1.0)
    _gain_add(Kp, R[3], R[2], 1.0)
    model_rnea(Jc, Gc, q, qd, R[2], tau, R, ws)


@kernel(inline=True)
def _law_pd_plus(Jc, Gc, q, qd, Kp, Kd, Cm, R, tau, ws):
    model_rnea(Jc, Gc, q, qd, R[2], tau, R, ws)
    coriolis_ws(Jc, Gc, q, qd, 0, Cm, ws)
    _matvec_add(Cm, R[4], tau, 1.0)  # C (qd_r - qd)
    _gain_add(Kp, R[3], tau, 1.0)
    _gain_add(Kd, R[4], tau, 1.0)


@kernel(inline=True)
def _law_slotine_li(Jc, Gc, q, qd, z, Kp, Kd, Gam, R, Y, ys, tau, zd, ws):
    n = q.shape[0]
    _gain_add(Kp, R[3], R[1], 1.0)  # v_r
    _gain_add(Kp, R[4], R[2], 1.0)  # a_r
    for i in range(n):
        R[5, i] = qd[i] - R[1, i]
    regressor_ws(Jc, Gc, q, qd, R[2], R[1], SLOTINE, Y, ws)
    _matvec_add(Y, z, tau, 1.0)
    _gain_add(Kd, R[5], tau, -1.0)
    for j in range(z.shape[0]):
        acc = 0.0
        for i in range(n):
            acc += Y[i, j] * R[5, i]
        ys[j] = acc
        zd[j] = 0.0
    _matvec_add(Gam, ys, zd, -1.0)


# --- task-space laws (kinedyn.control.task_space) ------------------------------------------
#
# The task is the end-effector frame's pose (m = 6: [position; orientation]) or its position
# alone (m = 3), its error ``e = [p_d - p; log(R_d R^T)]`` in base axes and the twist error
# ``ed = [v_d - v; -w]`` (``[v; w] = J qd`` with ``J`` the world Jacobian of the frame's
# origin; the reference holds its orientation), or both in the end-effector's axes (LOCAL).
# Parameters in ``Gam[0]``:
T_KIND, T_P, T_R, T_E1, T_E2 = 0, 1, 4, 13, 16  # kind (0 set point, 1 circle), p or centre,
T_RADIUS, T_RATE, T_PHASE, T_T0 = 19, 20, 21, 22  # R_d row-major, circle axes e1, e2, r, rate,
T_M, T_LOCAL, T_EPS, T_LAMBDA2, T_POSTURE, T_Q0 = 23, 24, 25, 26, 27, 28  # angle at T0, m,
# axes (1: end-effector), singular threshold eps, damping lambda_max^2, posture (0/1), then q0
# (n) and the posture gains Kp0, Kd0 (n x n each, row-major).
TASK_CIRCLE = 1
# Scratch ``S`` (S_ROWS + n, max(n, 6)) rows: J (6), J M^-1 (6), A = J M^-1 J^T (+ damping)
# and its Cholesky factor (6), e, ed, the task acceleration, Jdot qd, two m-vectors, the
# singular value and damping used, the posture's acceleration, a zero n-vector, the
# eigenvalue scratch (6), then M's Cholesky factor (n).
S_J, S_Z, S_A, S_E, S_ED, S_XDD, S_JDQD, S_F, S_W, S_STAT, S_A0, S_ZERO, S_EIG = \
    0, 6, 12, 18, 19, 20, 21, 22, 23, 24, 25, 26, 27
S_L = 33
S_ROWS = 33


@kernel
def min_eigenvalue(E, k):
    """The smallest eigenvalue of the symmetric ``E[:k, :k]`` (cyclic Jacobi, in place;
    ``E`` is left nearly diagonal): no LAPACK call, no allocation."""
    for _ in range(60):
        off = 0.0
        diag = 0.0
        for i in range(k):
            diag += E[i, i] * E[i, i]
            for j in range(i + 1, k):
                off += E[i, j] * E[i, j]
        if off <= 1e-34 * diag or off == 0.0:
            break
        for p in range(k - 1):
            for r in range(p + 1, k):
                apr = E[p, r]
                if apr == 0.0:
                    continue
                th = (E[r, r] - E[p, p]) / (2.0 * apr)
                t = 1.0 / (abs(th) + np.sqrt(th * th + 1.0))
                if th < 0.0:
                    t = -t
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for i in range(k):
                    a, b = E[i, p], E[i, r]
                    E[i, p] = c * a - s * b
                    E[i, r] = s * a + c * b
                for i in range(k):
                    a, b = E[p, i], E[r, i]
                    E[p, i] = c * a - s * b
                    E[r, i] = s * a + c * b
    lam = E[0, 0]
    for i in range(1, k):
        if E[i, i] < lam:
            lam = E[i, i]
    return lam


@light
def _rotate(X, v, m, transpose):
    """Each 3-block of ``v[:m]`` times ``R`` (``R^T`` if ``transpose``), ``R`` the rotation of
    the 12-tuple pose ``X`` (row-major)."""
    for b in range(0, m, 3):
        x0, x1, x2 = v[b], v[b + 1], v[b + 2]
        if transpose:
            v[b] = X[0] * x0 + X[3] * x1 + X[6] * x2
            v[b + 1] = X[1] * x0 + X[4] * x1 + X[7] * x2
            v[b + 2] = X[2] * x0 + X[5] * x1 + X[8] * x2
        else:
            v[b] = X[0] * x0 + X[1] * x1 + X[2] * x2
            v[b + 1] = X[3] * x0 + X[4] * x1 + X[5] * x2
            v[b + 2] = X[6] * x0 + X[7] * x1 + X[8] * x2


@light
def _rrt(P, X, i, j):
    """Entry ``(i, j)`` of ``R_d R^T`` (``R_d`` in ``P[T_R:]``, ``R`` of the pose ``X``)."""
    return (P[T_R + 3 * i] * X[3 * j] + P[T_R + 3 * i + 1] * X[3 * j + 1]
            + P[T_R + 3 * i + 2] * X[3 * j + 2])


@light
def _task_errors(Jc, Gc, t, q, qd, P, S):
    """The frame's Jacobian into ``S[S_J:S_J + 6]``, the errors ``e``, ``ed`` and the
    reference's acceleration into rows ``S_E``, ``S_ED``, ``S_XDD`` (in the task's axes);
    returns the frame's pose (12-tuple)."""
    n = q.shape[0]
    m = int(P[T_M])
    X = fk_jacobian(Jc, Gc, q, S[S_J:S_J + 6, :n])
    e, ed, xdd = S[S_E], S[S_ED], S[S_XDD]
    if P[T_KIND] == TASK_CIRCLE:
        th = P[T_PHASE] + P[T_RATE] * (t - P[T_T0])
        r, w = P[T_RADIUS], P[T_RATE]
        c, s = np.cos(th), np.sin(th)
        for i in range(3):
            u1, u2 = P[T_E1 + i], P[T_E2 + i]
            e[i] = P[T_P + i] + r * (c * u1 + s * u2) - X[9 + i]
            ed[i] = r * w * (c * u2 - s * u1)
            xdd[i] = -r * w * w * (c * u1 + s * u2)
    else:
        for i in range(3):
            e[i] = P[T_P + i] - X[9 + i]
            ed[i] = 0.0
            xdd[i] = 0.0
    for k in range(3, 6):
        ed[k] = 0.0  # the reference holds its orientation: ed[3:] = -w
    for k in range(m):
        acc = 0.0
        for j in range(n):
            acc += S[S_J + k, j] * qd[j]
        ed[k] -= acc
    if m == 6:
        # R_e = R_d R^T, its log the rotation vector taking the frame to R_d, in base axes
        w0, w1, w2, _ = log_so3(_rrt(P, X, 0, 0), _rrt(P, X, 0, 1), _rrt(P, X, 0, 2),
                                _rrt(P, X, 1, 0), _rrt(P, X, 1, 1), _rrt(P, X, 1, 2),
                                _rrt(P, X, 2, 0), _rrt(P, X, 2, 1), _rrt(P, X, 2, 2))
        e[3], e[4], e[5] = w0, w1, w2
        xdd[3] = xdd[4] = xdd[5] = 0.0
    if P[T_LOCAL] != 0.0:
        _rotate(X, e, m, True)
        _rotate(X, ed, m, True)
        _rotate(X, xdd, m, True)
    return X


@light
def _law_cartesian_pd(Jc, Gc, t, q, qd, Kp, Kd, Gam, R, S, tau, ws):
    """``tau = J^T (Kp e + Kd ed) + g(q)`` (the force turned to base axes first)."""
    P = Gam[0]
    n = q.shape[0]
    m = int(P[T_M])
    X = _task_errors(Jc, Gc, t, q, qd, P, S)
    F = S[S_F]
    for i in range(6):
        F[i] = 0.0
    _gain_add(Kp, S[S_E, :m], F, 1.0)
    _gain_add(Kd, S[S_ED, :m], F, 1.0)
    if P[T_LOCAL] != 0.0:
        _rotate(X, F, m, False)
    model_gravity(Jc, Gc, q, tau, R, ws)
    for j in range(n):
        acc = 0.0
        for k in range(m):
            acc += S[S_J + k, j] * F[k]
        tau[j] += acc


@light
def _law_operational_space(Jc, Gc, t, q, qd, Kp, Kd, Gam, Cm, R, S, tau, ws):
    """``tau = J^T Lambda (a - Jdot qd) + C qd + g + (M - J^T Lambda J) a0``, with
    ``a = xdd_r + Kd ed + Kp e`` (in base axes), ``Lambda = (J M^-1 J^T + lambda^2 I)^-1``
    (``lambda^2 = lambda_max^2 (1 - (sigma/eps)^2)`` while the smallest singular value
    ``sigma`` of ``J`` is below ``eps``, else 0) and the posture's ``a0 = Kp0 (q0 - q) - Kd0
    qd`` (``(M - J^T Lambda J) a0 = N^T M a0``, ``N^T = I - J^T Jbar^T`` the dynamically
    consistent projector). ``sigma`` and ``lambda^2`` are left in ``S[S_STAT, 0:2]``. The
    impedance law is this one with ``Kp = Md^-1 K``, ``Kd = Md^-1 D``."""
    P = Gam[0]
    n = q.shape[0]
    m = int(P[T_M])
    X = _task_errors(Jc, Gc, t, q, qd, P, S)
    a = S[S_XDD]
    _gain_add(Kd, S[S_ED, :m], a, 1.0)
    _gain_add(Kp, S[S_E, :m], a, 1.0)
    if P[T_LOCAL] != 0.0:
        _rotate(X, a, m, False)
    f = S[S_F]
    jacobian_dot_qd_ws(Jc, Gc, q, qd, 0, S[S_JDQD, :6], ws)
    for k in range(m):
        f[k] = a[k] - S[S_JDQD, k]
    crba_ws(Jc, Gc, q, 0, Cm, ws)
    L = S[S_L:S_L + n, :n]
    for i in range(n):
        for j in range(n):
            L[i, j] = Cm[i, j]
    ok = cholesky_factor(L, n)
    if ok:
        for k in range(m):  # rows of J M^-1
            z = S[S_Z + k]
            for j in range(n):
                z[j] = S[S_J + k, j]
            cholesky_substitute(L, z, n)
        A, E = S[S_A:S_A + 6], S[S_EIG:S_EIG + 6]
        for r in range(m):
            for c in range(m):
                acc = 0.0
                acc2 = 0.0
                for j in range(n):
                    acc += S[S_Z + r, j] * S[S_J + c, j]
                    acc2 += S[S_J + r, j] * S[S_J + c, j]
                A[r, c] = acc
                E[r, c] = acc2
        sigma = np.sqrt(max(min_eigenvalue(E, m), 0.0))
        lam2 = 0.0
        if sigma < P[T_EPS]:
            x = sigma / P[T_EPS]
            lam2 = P[T_LAMBDA2] * (1.0 - x * x)
        S[S_STAT, 0] = sigma
        S[S_STAT, 1] = lam2
        for r in range(m):
            A[r, r] += lam2
        ok = cholesky_factor(A, m)
    if not ok:  # M or the task inertia not positive definite: no torque exists
        for j in range(n):
            tau[j] = np.nan
        return
    cholesky_substitute(S[S_A:S_A + 6], f, m)  # Lambda (a - Jdot qd)
    z0 = S[S_ZERO]
    for j in range(n):
        z0[j] = 0.0
    model_rnea(Jc, Gc, q, qd, z0[:n], tau, R, ws)  # C qd + g
    for j in range(n):
        acc = 0.0
        for k in range(m):
            acc += S[S_J + k, j] * f[k]
        tau[j] += acc
    if P[T_POSTURE] != 0.0:
        a0 = S[S_A0]
        q0 = P[T_Q0:T_Q0 + n]
        k0 = T_Q0 + n
        d0 = k0 + n * n
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += P[k0 + n * i + j] * (q0[j] - q[j]) - P[d0 + n * i + j] * qd[j]
            a0[i] = acc
        w = S[S_W]
        for k in range(m):
            acc = 0.0
            for j in range(n):
                acc += S[S_J + k, j] * a0[j]
            w[k] = acc
        cholesky_substitute(S[S_A:S_A + 6], w, m)  # Lambda J a0
        for i in range(n):
            acc = 0.0
            for j in range(n):
                acc += Cm[i, j] * a0[j]
            for k in range(m):
                acc -= S[S_J + k, i] * w[k]
            tau[i] += acc


@light
def _task_lyapunov(ctrl, J, G, q, qd, Kp, Kd, P, W, S, out, ws):
    """``V`` and the proof's ``Vdot`` of a task-space law from the errors its last call left
    in ``S`` (:mod:`kinedyn.control.task_space` has the proofs)."""
    m = int(0.5 * P.shape[0]) if ctrl == OPERATIONAL_SPACE else Kp.shape[1]
    e, ed = S[S_E, :m], S[S_ED, :m]
    if ctrl == CARTESIAN_PD:
        out[0] = model_kinetic(J, G, q, qd, W, ws) + 0.5 * _gain_quad(Kp, e)
        out[1] = -_gain_quad(Kd, ed)
    elif ctrl == OPERATIONAL_SPACE:  # x^T P x, x = (e, ed); Vdot = -x^T x
        V = 0.0
        xx = 0.0
        for i in range(2 * m):
            xi = e[i] if i < m else ed[i - m]
            xx += xi * xi
            for j in range(2 * m):
                V += xi * P[i, j] * (e[j] if j < m else ed[j - m])
        out[0] = V
        out[1] = -xx
    else:  # impedance, P = Md: 1/2 ed^T Md ed + 1/2 e^T K e (K = Md Kp); -ed^T D ed
        y = S[S_W]
        for i in range(m):
            y[i] = 0.0
        _gain_add(Kp, e, y, 1.0)
        V = 0.5 * (_bilinear(ed, P, ed, m) + _bilinear(e, P, y, m))
        for i in range(m):
            y[i] = 0.0
        _gain_add(Kd, ed, y, 1.0)
        out[0] = V
        out[1] = -_bilinear(ed, P, y, m)


@kernel(inline=True)
def _saturate(tau, tau_max, tau_ff):
    for i in range(tau.shape[0]):
        x = tau[i]
        if x > tau_max[i]:
            x = tau_max[i]
        elif x < -tau_max[i]:
            x = -tau_max[i]
        tau[i] = x + tau_ff[i]


@light
def control(ctrl, Jc, Gc, t, q, qd, z, Kp, Kd, Gam, breaks, coeffs, tau_ff, tau_max, Cm, R, Y,
            ys, tau, zd, S, ws):
    """The torque of controller ``ctrl`` into ``tau`` (and, for Slotine-Li, the estimate's
    rate into ``zd``), computed with the controller's own model ``Jc, Gc`` (which may differ
    from the simulated plant's). ``R`` ``(8, n)`` scratch: the reference ``q_r, qd_r,
    qdd_r`` in rows 0-2, then ``e`` and ``ed`` in rows 3-4 (Slotine-Li: ``v_r``, ``a_r`` in
    rows 1-2 and ``s`` in row 5); rows 6-7 are the plugs' (generated dynamics leave the
    cosines and sines of ``q`` there for the plant's ABA); ``Y`` ``(n, nz)`` and ``ys``
    ``(nz,)`` scratch; ``S`` the task-space laws' scratch (layout ``S_*``); ``ws`` the
    kernels' workspace. An instance of the loop for one law (``LAW``) compiles that law
    alone: numba drops the branches whose test is false of constants."""
    for i in range(q.shape[0]):
        tau[i] = 0.0
    if ctrl != NONE:
        _reference(breaks, coeffs, t, q, qd, R)
        _law(ctrl, Jc, Gc, t, q, qd, z, Kp, Kd, Gam, Cm, R, Y, ys, tau, zd, S, ws)
    _saturate(tau, tau_max, tau_ff)


@kernel(inline=True)
def _law(ctrl, Jc, Gc, t, q, qd, z, Kp, Kd, Gam, Cm, R, Y, ys, tau, zd, S, ws):
    if LAW == ANY_LAW or LAW == PD or LAW == PD_GRAVITY:
        if ctrl == PD or ctrl == PD_GRAVITY:
            _law_pd(ctrl == PD_GRAVITY, Jc, Gc, q, qd, Kp, Kd, R, tau, ws)
            return
    if LAW == ANY_LAW or LAW == COMPUTED_TORQUE:
        if ctrl == COMPUTED_TORQUE:
            _law_computed_torque(Jc, Gc, q, qd, Kp, Kd, R, tau, ws)
            return
    if LAW == ANY_LAW or LAW == PD_PLUS:
        if ctrl == PD_PLUS:
            _law_pd_plus(Jc, Gc, q, qd, Kp, Kd, Cm, R, tau, ws)
            return
    if LAW == ANY_LAW or LAW == CARTESIAN_PD:
        if ctrl == CARTESIAN_PD:
            _law_cartesian_pd(Jc, Gc, t, q, qd, Kp, Kd, Gam, R, S, tau, ws)
            return
    if LAW == ANY_LAW or LAW == OPERATIONAL_SPACE or LAW == IMPEDANCE:
        if ctrl == OPERATIONAL_SPACE or ctrl == IMPEDANCE:
            _law_operational_space(Jc, Gc, t, q, qd, Kp, Kd, Gam, Cm, R, S, tau, ws)
            return
    if LAW == ANY_LAW or LAW == SLOTINE_LI:
        if ctrl == SLOTINE_LI:
            _law_slotine_li(Jc, Gc, q, qd, z, Kp, Kd, Gam, R, Y, ys, tau, zd, ws)


@kernel(inline=True)
def _gain_add(K, x, y, s):
    """``y += s K x`` for a gain ``K``: ``(n, n)``, or ``(1, n)`` holding a diagonal (one
    product a joint instead of ``n``; the same bits, as the zeros add nothing)."""
    if K.shape[0] == 1 and x.shape[0] != 1:
        for i in range(x.shape[0]):
            y[i] += s * (K[0, i] * x[i])
    else:
        _matvec_add(K, x, y, s)


@kernel(inline=True)
def _gain_quad(K, x):
    """``x^T K x`` for a gain as :func:`_gain_add` takes it."""
    if K.shape[0] == 1 and x.shape[0] != 1:
        acc = 0.0
        for i in range(x.shape[0]):
            acc += x[i] * K[0, i] * x[i]
        return acc
    return _quad(K, x)


@light
def _finite(x):
    for i in range(x.shape[0]):
        if not np.isfinite(x[i]):
            return False
    return True


@light
def _clamp(J, G, flags, q, qd, lower, upper, M, L, idx, b, ws):
    """Hard, inelastic stops. A joint past a limit is put back on it. The joints on a stop
    and moving into it (the set ``A``) are stopped by impulses on them alone: the new
    velocity is the one nearest the old in the kinetic metric with ``qd_A = 0``, so the
    free joints ``F`` get ``qd_F += M_FF^-1 M_FA qd_A`` and kinetic energy is only lost.
    ``A`` grows while another joint is then moving into its stop. ``M`` and ``L`` ``(n,
    n)``, ``idx`` (int, ``n``) and ``b`` ``(n,)`` scratch, ``ws`` the kernels'."""
    n = q.shape[0]
    for i in range(n):
        if q[i] < lower[i]:
            q[i] = lower[i]
        elif q[i] > upper[i]:
            q[i] = upper[i]
    for i in range(n):
        idx[i] = 0  # 1: in A
    have_M = False
    for _ in range(n):
        grew = False
        for i in range(n):
            if idx[i] == 0 and ((q[i] <= lower[i] and qd[i] < 0.0)
                                or (q[i] >= upper[i] and qd[i] > 0.0)):
                idx[i] = 1
                grew = True
        if not grew:
            return
        if not have_M:
            crba_ws(J, G, q, flags & ARMATURE, M, ws)
            have_M = True
        # the free joints, compacted: L[0:m, 0:m] = M_FF, b = M_FA qd_A
        m = 0
        for f in range(n):
            if idx[f] == 0:
                acc = 0.0
                for a in range(n):
                    if idx[a] == 1:
                        acc += M[f, a] * qd[a]
                b[m] = acc
                k = 0
                for g in range(n):
                    if idx[g] == 0:
                        L[m, k] = M[f, g]
                        k += 1
                m += 1
        # b <- M_FF^-1 b (M_FF is a principal block of M: positive definite)
        ok = cholesky_solve(L, b, m)
        m = 0
        for i in range(n):
            if idx[i] == 1:
                qd[i] = 0.0
            else:
                if ok:
                    qd[i] += b[m]
                m += 1


# (inlined at numba's level into _record, its one caller: each compiled level re-optimises
# all it links, ABA included, so a level fewer is a tenth of a generated loop's compilation)
@kernel(inline=True)
def _deriv(ctrl, Jc, Gc, J, G, t, q, qd, z, flags, Kp, Kd, Gam, breaks, coeffs, tau_ff, tau_max,
           Cm, R, Y, ys, tau, qdd, zd, S, ws):
    """``qdd`` (and ``zd``) under the controller's torque ``tau``; 0, ``i + 1`` for a
    singular joint ``i`` (ABA's status), or -1 for a non-finite state."""
    if not (_finite(q) and _finite(qd) and _finite(z)):
        return -1
    control(ctrl, Jc, Gc, t, q, qd, z, Kp, Kd, Gam, breaks, coeffs, tau_ff, tau_max, Cm, R, Y,
            ys, tau, zd, S, ws)
    return plant_aba(J, G, q, qd, tau, flags, qdd, R, ws)


@light
def _lyapunov(ctrl, J, G, q, qd, z, Kp, Kd, P, v0, theta, W, R, x, ys, S, out, ws):
    """``V`` and ``Vdot`` (the proof's expression) at the state, into ``out[0:2]``, of the
    controller's model ``J, G``; ``R`` holds the reference and the errors of the last
    :func:`control` call at this state."""
    out[0] = np.nan
    out[1] = np.nan
    n = q.shape[0]
    if LAW == ANY_LAW or LAW == PD or LAW == PD_GRAVITY:
        if ctrl == PD or ctrl == PD_GRAVITY:
            V = model_kinetic(J, G, q, qd, W, ws) + 0.5 * _gain_quad(Kp, R[3])
            if ctrl == PD:
                V += model_potential(J, G, q, W, ws) - v0
            out[0] = V
            out[1] = -_gain_quad(Kd, qd)
    if LAW == ANY_LAW or LAW == COMPUTED_TORQUE:
        if ctrl == COMPUTED_TORQUE:
            for i in range(n):
                x[i] = R[3, i]
                x[n + i] = R[4, i]
            out[0] = _quad(P, x)
            acc = 0.0
            for i in range(2 * n):
                acc += x[i] * x[i]
            out[1] = -acc
    if LAW == ANY_LAW or LAW == PD_PLUS:
        if ctrl == PD_PLUS:
            out[0] = model_kinetic(J, G, q, R[4], W, ws) + 0.5 * _gain_quad(Kp, R[3])
            out[1] = -_gain_quad(Kd, R[4])
    if LAW == ANY_LAW or LAW == SLOTINE_LI:
        if ctrl == SLOTINE_LI:
            # 1/2 s^T M s + 1/2 (z - theta)^T Gamma^-1 (z - theta)
            for j in range(z.shape[0]):
                ys[j] = z[j] - theta[j]
            out[0] = model_kinetic(J, G, q, R[5], W, ws) + 0.5 * _quad(P, ys)
            out[1] = -_gain_quad(Kd, R[5])
    if LAW == ANY_LAW or LAW == CARTESIAN_PD or LAW == OPERATIONAL_SPACE or LAW == IMPEDANCE:
        if ctrl == CARTESIAN_PD or ctrl == OPERATIONAL_SPACE or ctrl == IMPEDANCE:
            _task_lyapunov(ctrl, J, G, q, qd, Kp, Kd, P, W, S, out, ws)


@light
def _record(b, k, ctrl, Jc, Gc, J, G, t, q, qd, z, flags, Kp, Kd, P, v0, Gam, theta, breaks,
            coeffs, tau_ff, tau_max, W, Cm, R, Y, ys, x, tau, qdd, zd, lv, oq, oqd, oqdd, otau,
            oz, oE, oV, oVd, S, ws):
    st = _deriv(ctrl, Jc, Gc, J, G, t, q, qd, z, flags, Kp, Kd, Gam, breaks, coeffs, tau_ff,
                tau_max, Cm, R, Y, ys, tau, qdd, zd, S, ws)
    n = q.shape[0]
    E = plant_kinetic(J, G, q, qd, W, ws) + plant_potential(J, G, q, W, ws)
    if flags & ARMATURE:
        for i in range(n):
            E += 0.5 * J[i, C_ARMATURE] * qd[i] * qd[i]
    _lyapunov(ctrl, Jc, Gc, q, qd, z, Kp, Kd, P, v0, theta, W, R, x, ys, S, lv, ws)
    for i in range(n):
        oq[b, k, i] = q[i]
        oqd[b, k, i] = qd[i]
        oqdd[b, k, i] = qdd[i]
        otau[b, k, i] = tau[i]
    for j in range(z.shape[0]):
        oz[b, k, j] = z[j]
    oE[b, k] = E
    oV[b, k] = lv[0]
    oVd[b, k] = lv[1]
    return st


@light
def _advance(nsub, h, t, method, ctrl, Jc, Gc, J, G, q, qd, z, flags, Kp, Kd, Gam, breaks,
             coeffs, tau_ff, tau_max, lower, upper, limit_mode, Cm, Lc, ic, bc, R, Y, ys, tau,
             qa, za, Kq, Kv, Kz, S, ws):
    """``nsub`` steps of ``h`` [s] from the state ``(q, qd, z)`` at the output time ``t``
    (in place), with row 0 of ``Kv, Kz`` holding the slope there. RK4's stage ``j`` is at
    ``x + c_j h k_{j-1}`` (``c = 0, 1/2, 1/2, 1``), its slope in row ``j`` of ``Kq`` (the
    stage's velocity), ``Kv`` (its acceleration) and ``Kz`` (the estimate's rate);
    semi-implicit Euler uses stage 0 alone. ``qa, za`` scratch. Returns ``(bad,
    s)``: 0, or the status of the failing step ``s``."""
    bad = 0
    n = q.shape[0]
    nz = z.shape[0]
    stages = 1 if method == SEMI_IMPLICIT_EULER else 4
    for s in range(nsub):
        ts = t + s * h
        st = 0
        for j in range(stages):
            va = Kq[j]
            if j == 0:
                for i in range(n):
                    qa[i] = q[i]
                    va[i] = qd[i]
                for i in range(nz):
                    za[i] = z[i]
                if s == 0:  # f at the output's state: the record's
                    continue
                tj = ts
            else:
                c = 0.5 * h if j < 3 else h
                for i in range(n):
                    qa[i] = q[i] + c * Kq[j - 1, i]
                    va[i] = qd[i] + c * Kv[j - 1, i]
                for i in range(nz):
                    za[i] = z[i] + c * Kz[j - 1, i]
                tj = ts + c
            # The one evaluation of the closed loop, f(t, x) -> (Kv[j], Kz[j]). A non-finite
            # stage state needs no check here: it reaches ABA (through q, qd or tau), which
            # reports it.
            control(ctrl, Jc, Gc, tj, qa, va, za, Kp, Kd, Gam, breaks, coeffs, tau_ff,
                    tau_max, Cm, R, Y, ys, tau, Kz[j], S, ws)
            st = plant_aba(J, G, qa, va, tau, flags, Kv[j], R, ws)
            if st != 0:
                break
        if st == 0:
            if method == SEMI_IMPLICIT_EULER:
                for i in range(nz):
                    z[i] += h * Kz[0, i]
                for i in range(n):
                    qd[i] += h * Kv[0, i]
                    q[i] += h * qd[i]
            else:
                for i in range(n):
                    q[i] += h / 6.0 * (Kq[0, i] + 2.0 * Kq[1, i] + 2.0 * Kq[2, i]
                                       + Kq[3, i])
                    qd[i] += h / 6.0 * (Kv[0, i] + 2.0 * Kv[1, i] + 2.0 * Kv[2, i]
                                        + Kv[3, i])
                for i in range(nz):
                    z[i] += h / 6.0 * (Kz[0, i] + 2.0 * Kz[1, i] + 2.0 * Kz[2, i]
                                       + Kz[3, i])
        if st != 0:
            bad = -st if st > 0 else RUN_NONFINITE
            break
        if not (_finite(q) and _finite(qd) and _finite(z)):
            bad = RUN_NONFINITE
            break
        if limit_mode == STOP_AT_LIMITS:
            for i in range(n):
                if q[i] < lower[i] or q[i] > upper[i]:
                    bad = i + 1
                    break
            if bad:
                break
        elif limit_mode == CLAMP_AT_LIMITS:
            if CLAMP:  # (an instance without the hard stops is never given this mode)
                _clamp(J, G, flags, q, qd, lower, upper, Cm, Lc, ic, bc, ws)
    return bad, s


@light
def _run(b, k0, k1, t_out, nsub, method, ctrl, Jc, Gc, J, G, q, qd, z, flags, Kp, Kd, P, v0, Gam,
         theta, breaks, coeffs, tau_ff, tau_max, lower, upper, limit_mode, W, Cm, Lc, ic, bc, R,
         Y, ys, x, lv, tau, qa, za, Kq, Kv, Kz, oq, oqd, oqdd, otau, oz, oE, oV, oVd, status,
         t_stop, S, ws):
    """Simulation ``b`` from output ``k0`` to ``k1``: record each output and advance to the
    next (:func:`simulate_rows` has the arguments; the rest is its scratch)."""
    T = t_out.shape[0]
    for k in range(k0, k1):
        t = t_out[k]
        # the record leaves f at this output's state in row 0 (no second evaluation)
        st = _record(b, k, ctrl, Jc, Gc, J, G, t, q, qd, z, flags, Kp, Kd, P, v0, Gam,
                     theta, breaks, coeffs, tau_ff, tau_max, W, Cm, R, Y, ys, x, tau, Kv[0],
                     Kz[0], lv, oq, oqd, oqdd, otau, oz, oE, oV, oVd, S, ws)
        if st != 0:
            status[b] = -st if st > 0 else RUN_NONFINITE
            t_stop[b] = t
            break
        if k == T - 1:
            break
        h = (t_out[k + 1] - t) / nsub
        bad, s = _advance(nsub, h, t, method, ctrl, Jc, Gc, J, G, q, qd, z, flags, Kp, Kd,
                          Gam, breaks, coeffs, tau_ff, tau_max, lower, upper, limit_mode, Cm,
                          Lc, ic, bc, R, Y, ys, tau, qa, za, Kq, Kv, Kz, S, ws)
        if bad != 0:
            status[b] = bad
            t_stop[b] = t + s * h + h
            break


@kernel(nogil=True)
def simulate_rows(Jc, Gc, Js, Gs, q_state, qd_state, z_state, t_out, nsub, method, flags, ctrl,
                  Kp, Kd, P, v0, Gam, theta, breaks, coeffs, tau_ff, tau_max, lower, upper,
                  limit_mode, k0, k1, oq, oqd, oqdd, otau, oz, oE, oV, oVd, status, t_stop,
                  start, stop):
    """Simulations ``start <= b < stop``: record outputs ``k0 <= k < k1`` and integrate
    from each to the next. The plant of
    simulation ``b`` is ``Js[b % len(Js)]`` (one robot, or a stack: Monte Carlo); the
    controller's model is ``Jc, Gc`` throughout (V and Vdot are the controller's too).
    ``limit_mode``: ignore the limits ``lower, upper`` ``(R, n)`` (row ``r``: the plant
    ``Js[r]``'s own), stop at them (status ``j + 1``), or clamp at them after each step
    (:func:`_clamp`, on the plant's mass matrix).

    ``q_state, qd_state`` ``(B, n)`` and ``z_state`` ``(B, nz)`` (the adaptive estimate;
    ``nz = 0`` for the other controllers) hold each simulation's state at output ``k0`` and
    are left at output ``min(k1, T - 1)`` (so that a long run can be cut into chunks); each
    output interval is ``nsub`` equal steps. Outputs ``(B, T, n)`` / ``(B, T, nz)`` /
    ``(B, T)``; a stopped simulation (``status != 0``) keeps its last state and is not
    advanced; ``t_stop`` gets the time [s] of the step where it stopped (outputs after it
    are left as they were).
    """
    n = q_state.shape[1]
    nz = z_state.shape[1]
    R_rob = Js.shape[0]
    for b in range(start, stop):
        if status[b] != 0:
            continue
        r = b % R_rob  # one robot for all, or robot b for simulation b
        J = Js[r]
        G = Gs[r]
        lo = lower[r]  # each plant's own limits (Monte Carlo over robots)
        hi = upper[r]
        W = np.empty((1, 1))  # the energies' output
        Cm = np.empty((n, n))
        Lc = np.empty((n, n))
        ic = np.empty(n, dtype=np.int64)
        bc = np.empty(n)
        R = np.empty((8, n))
        Y = np.empty((n, nz))
        ys = np.empty(nz)
        x = np.empty(2 * n)
        lv = np.empty(2)
        q = q_state[b].copy()
        qd = qd_state[b].copy()
        z = z_state[b].copy()
        tau = np.empty(n)
        # The stages' slopes: row j of Kq (the stage's velocity), Kv (its acceleration) and
        # Kz (its estimate's rate); row 0 is f at the step's start. qa, za: stage states.
        Kq, Kv, Kz = np.empty((4, n)), np.empty((4, n)), np.empty((4, nz))
        qa, za = np.empty(n), np.empty(nz)
        S = np.empty((S_ROWS + n, max(n, 6)))  # the task-space laws' scratch
        ws = np.empty(_workspace_size(n))  # the kernels' (kinedyn.compiled.workspace)
        _run(b, k0, k1, t_out, nsub, method, ctrl, Jc, Gc, J, G, q, qd, z, flags, Kp, Kd, P, v0,
             Gam, theta, breaks, coeffs, tau_ff, tau_max, lo, hi, limit_mode, W, Cm, Lc, ic, bc,
             R, Y, ys, x, lv, tau, qa, za, Kq, Kv, Kz, oq, oqd, oqdd, otau, oz, oE, oV, oVd,
             status, t_stop, S, ws)
        for i in range(n):
            q_state[b, i] = q[i]
            qd_state[b, i] = qd[i]
        for j in range(nz):
            z_state[b, j] = z[j]
    return -1
