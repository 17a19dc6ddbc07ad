"""The Python loops: fixed-step RK4 and semi-implicit Euler, and scipy's adaptive methods,
on :func:`kinedyn.forward_dynamics`, for any controller or torque function, with the joint
limits' stop and clamp."""
from __future__ import annotations

import numpy as np

from kinedyn.control._common import (BLEW_UP, FIXED, INTERRUPTED, MAX_STEPS, _bar, _blowup,
                                     _message, _step_note, _torque_fn)
from kinedyn.control.result import SimulationResult
from kinedyn.errors import ShapeError


def _step(rhs, method, ts, h, x, n):
    if method == "rk4":
        k1 = rhs(ts, x)
        k2 = rhs(ts + h / 2, x + h / 2 * k1)
        k3 = rhs(ts + h / 2, x + h / 2 * k2)
        k4 = rhs(ts + h, x + h * k3)
        return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    d = rhs(ts, x)
    x = x.copy()
    x[n:] += h * d[n:]  # velocities (and adaptive states) first, then positions with them
    x[:n] += h * x[n:2 * n]
    return x
def _clamp(robot, armature, x, n, lo, hi):
    """The state with hard, inelastic stops applied, as the compiled loop's ``_clamp``:
    joints past their limits put back on them; the set ``A`` of joints on a stop moving
    into it stopped by impulses on them alone (``qd_A = 0``, ``qd_F += M_FF^-1 M_FA
    qd_A``), ``A`` grown while another joint then moves into its stop."""
    from kinedyn.dynamics import mass_matrix

    q, qd = x[:n], x[n:2 * n]
    if not ((q < lo) | (q > hi) | ((q <= lo) & (qd < 0)) | ((q >= hi) & (qd > 0))).any():
        return x
    x = x.copy()
    q, qd = x[:n], x[n:2 * n]
    np.clip(q, lo, hi, out=q)
    A = np.zeros(n, dtype=bool)
    M = None
    for _ in range(n):
        into = ~A & (((q <= lo) & (qd < 0)) | ((q >= hi) & (qd > 0)))
        if not into.any():
            break
        A |= into
        if M is None:
            M = mass_matrix(robot, q, armature=armature)
        F = ~A
        if F.any():
            try:
                qd[F] += np.linalg.solve(M[np.ix_(F, F)], M[np.ix_(F, A)] @ qd[A])
            except np.linalg.LinAlgError:  # as the compiled loop: only the stopped joints
                pass
        qd[A] = 0.0
    return x
def _python_run(robot, q0, qd0, t, controller, tau_fn, tau_ff, method, rtol, atol, nsub,
                friction, armature, joint_limits, progress, max_steps=None, stability=None):
    """One run on the Python paths."""
    from kinedyn.control._kernels import RUN_NONFINITE
    from kinedyn.control.controllers import Controller
    from kinedyn.dynamics import forward_dynamics, kinetic_energy, potential_energy

    n = robot.n
    ours = isinstance(controller, Controller)
    nz = controller.nz if ours else 0
    z0 = controller.z0 if ours else np.zeros(0)
    torque = _torque_fn(controller, tau_fn, tau_ff)

    def rhs(tt, x):
        q, qd, z = x[:n], x[n:2 * n], x[2 * n:]
        u = torque(tt, q, qd, z)
        qdd = forward_dynamics(robot, q, qd, u, armature=armature, friction=friction)
        if nz:
            return np.concatenate([qd, qdd, controller.zdot(tt, q, qd, z)])
        return np.concatenate([qd, qdd])

    x0 = np.concatenate([q0, qd0, z0])
    lo, hi = robot.lower, robot.upper
    status, t_stop, msg = 0, np.nan, "reached the end of the time span"
    h, rho = stability if stability is not None else (np.nan, np.nan)
    note = _step_note(h, rho, method) if method in FIXED else ""
    if method in FIXED:
        bar = _bar(progress, t.size - 1, f"simulate ({method})", "sample")
        X = np.full((t.size, x0.size), np.nan)
        X[0] = x = x0
        k = 0
        try:
            for k in range(t.size - 1):
                h = (t[k + 1] - t[k]) / nsub
                for s in range(nsub):
                    ts = t[k] + s * h
                    try:
                        x = _step(rhs, method, ts, h, x, n)
                    except ShapeError:  # a stage went non-finite: the run blew up
                        x = np.full_like(x, np.nan)
                    if not np.all(np.isfinite(x)):
                        status, t_stop = RUN_NONFINITE, ts + h
                        break
                    if joint_limits == "stop" and (np.any(x[:n] < lo) or np.any(x[:n] > hi)):
                        status = 1 + int(np.argmax((x[:n] < lo) | (x[:n] > hi)))
                        t_stop = ts + h
                        break
                    if joint_limits == "clamp":
                        x = _clamp(robot, armature, x, n, lo, hi)
                if status:
                    break
                X[k + 1] = x
                if bar is not None:
                    bar.update(1)
        except KeyboardInterrupt:  # the samples so far are the run's
            status, t_stop = INTERRUPTED, float(t[k])
        if bar is not None:
            bar.close()
        if status:
            msg = _message(robot, status, t_stop, x[:n], note, float(t[-1]))
    else:
        bar = _bar(progress, float(t[-1] - t[0]), f"simulate ({method})", "s")
        X, status, t_stop, xs, msg = _adaptive(rhs, t, x0, n, method, rtol, atol,
                                               joint_limits, lo, hi, max_steps, bar)
        if bar is not None:
            bar.close()
        if status > 0:
            msg = _message(robot, status, t_stop, xs[:n])
        elif status == INTERRUPTED:
            msg = _message(robot, status, t_stop, xs[:n], "", float(t[-1]))
    good = np.all(np.isfinite(X), axis=1)
    q, qd, z = X[:, :n], X[:, n:2 * n], X[:, 2 * n:]
    qdd = np.full_like(q, np.nan)
    tau = np.full_like(q, np.nan)
    energy = np.full(t.size, np.nan)
    V = Vdot = None
    for k in np.flatnonzero(good):
        # A finite state can still overflow the dynamics (a blown-up run): that is the
        # run's failure at t[k], not the torque's.
        try:
            with np.errstate(all="ignore"):
                tau[k] = torque(t[k], q[k], qd[k], z[k])
                qdd[k] = forward_dynamics(robot, q[k], qd[k], tau[k], armature=armature,
                                          friction=friction)
            fine = np.all(np.isfinite(tau[k])) and np.all(np.isfinite(qdd[k]))
        except ShapeError:
            fine = False
        if not fine:
            X[k:] = np.nan
            tau[k:] = qdd[k:] = np.nan
            good[k:] = False
            if status in (0, RUN_NONFINITE) or t_stop > t[k]:
                status, t_stop = RUN_NONFINITE, float(t[k])
                msg = _message(robot, status, t_stop, q[k], note or _step_note(
                    float(np.max(np.diff(t))), np.nan, method))
            break
    if good.any():
        g = good
        energy[g] = kinetic_energy(robot, q[g], qd[g]) + potential_energy(robot, q[g])
        if armature:
            energy[g] += 0.5 * np.sum(np.array([j.armature for j in robot.joints])
                                      * qd[g] ** 2, axis=-1)
        if ours:
            V = np.full(t.size, np.nan)
            Vdot = np.full(t.size, np.nan)
            zz = z[g] if nz else None
            V[g] = controller.V(t[g], q[g], qd[g], zz)
            Vdot[g] = controller.Vdot(t[g], q[g], qd[g], zz)
    if status == 0 and method in FIXED:  # a finite run may still have blown up
        blown = _blowup(robot, torque, t, q, qd, z, energy, V, h if stability is None
                        else stability[0], method, friction, armature)
        if blown is not None:
            status, msg = BLEW_UP, blown
    return SimulationResult(t, q, qd, qdd, tau, energy, V, Vdot, z if nz else None,
                            status == 0, msg, method, t_stop)
def _adaptive(rhs, t, x0, n, method, rtol, atol, joint_limits, lo, hi, max_steps, bar):
    """:func:`scipy.integrate.solve_ivp`'s loop with ``t_eval = t`` and a terminal event at
    the joint limits, written out (the same steps, dense output and event roots), so that a
    run can show its progress, stop after ``max_steps`` and keep its samples on Ctrl-C.
    Returns ``(X, status, t_stop, x_stop, message)``."""
    import scipy.integrate
    from scipy.optimize import brentq

    X = np.full((t.size, x0.size), np.nan)
    xs = x0
    limit = None
    if joint_limits == "stop" and np.any(np.isfinite(lo) | np.isfinite(hi)):
        def limit(tt, x):
            return float(np.min(np.concatenate([x[:n] - lo, hi - x[:n]])))

    solver = getattr(scipy.integrate, method)(rhs, t[0], x0, t[-1], rtol=rtol, atol=atol)
    g = limit(t[0], x0) if limit is not None else None
    i, steps, t_seen = 0, 0, float(t[0])
    status, t_stop, msg = 0, np.nan, "reached the end of the time span"
    eps = np.finfo(float).eps
    try:
        while True:
            if max_steps is not None and steps >= max_steps:
                status, t_stop, xs = MAX_STEPS, float(solver.t), solver.y
                last = solver.t - solver.t_old if solver.t_old is not None else np.nan
                msg = (f"stopped at t = {t_stop:.6g} s of the span to t = {t[-1]:.6g} s after "
                       f"max_steps = {max_steps} steps of {method} (the last {last:.3g} s "
                       "long): raise max_steps, or loosen rtol, atol")
                break
            message = solver.step()
            steps += 1
            if solver.status == "failed":
                status, t_stop, msg = -1, float(solver.t), f"the integrator failed: {message}"
                break
            tt, y, sol = solver.t, solver.y, None
            if limit is not None:
                g_new = limit(tt, y)
                if (g <= 0 <= g_new) or (g >= 0 >= g_new):  # solve_ivp's sign change
                    sol = solver.dense_output()
                    tt = brentq(lambda s: limit(s, sol(s)), solver.t_old, tt, xtol=4 * eps,
                                rtol=4 * eps)
                    y = sol(tt)
                    xs = y
                    bad = (y[:n] <= lo + 1e-9) | (y[:n] >= hi - 1e-9)
                    status, t_stop = 1 + int(np.argmax(bad)), float(tt)
                g = g_new
            j = int(np.searchsorted(t, tt, side="right"))
            if j > i:
                if sol is None:
                    sol = solver.dense_output()
                X[i:j] = sol(t[i:j]).T
                i = j
            if bar is not None:
                bar.update(float(tt) - t_seen)
                t_seen = float(tt)
            if status or solver.status == "finished":
                break
    except KeyboardInterrupt:  # the samples so far are the run's
        status, t_stop, xs = INTERRUPTED, float(t[i - 1] if i else t[0]), X[i - 1] if i else x0
    return X, status, t_stop, xs, msg
