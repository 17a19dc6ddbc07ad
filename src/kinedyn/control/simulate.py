"""Simulation of ``M(q) qdd + C(q, qd) qd + g(q) = tau`` under a controller.

Two kinds of integrator:

- adaptive (``method="RK45"``, or any other :func:`scipy.integrate.solve_ivp` method) on
  :func:`kinedyn.forward_dynamics`, for accuracy (``rtol``, ``atol``) with any controller or
  torque function;
- fixed step (``"rk4"``, ``"semi-implicit-euler"``), for control loops at a sample rate. With
  no controller or a built-in one (PD, PD + gravity, computed torque, PD+) and a built-in
  trajectory, the whole loop is compiled (numba), batched over initial conditions and over
  robots of one structure (Monte Carlo), shared among threads; so is the adaptive
  Slotine-Li, whose estimate is integrated with the state. A Python callable runs the same
  steps in Python.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kinedyn.errors import ArgumentError, ModelError, ShapeError

__all__ = ["simulate", "SimulationResult"]

FIXED = {"rk4": 0, "semi-implicit-euler": 1}
ADAPTIVE = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
LIMITS = ("ignore", "stop", "clamp")


@dataclass
class SimulationResult:
    """A simulated run, sampled at the times ``t``.

    For a batch of ``B`` simulations every array gains a leading ``B`` axis and ``success``
    is a ``(B,)`` bool array.

    Attributes:
        t: ``(T,)`` [s].
        q, qd, qdd: ``(T, n)`` [rad or m, /s, /s^2].
        tau: ``(T, n)`` [N m or N] the applied torque (after saturation).
        energy: ``(T,)`` [J] kinetic + potential energy (plus ``1/2 armature qd^2`` with
            ``armature=True``).
        V, Vdot: ``(T,)`` the controller's Lyapunov function and the derivative its proof
            predicts (``Vdot`` is not a finite difference of ``V``: comparing the two checks
            the proof); None without a controller that has one.
        theta_hat: ``(T, 10 n)`` the adaptive controller's parameter estimate, else None.
        success: True when the run reached ``t[-1]``.
        message: what happened (where and why it stopped).
        method: the integrator.
        stop_time: [s] (``(B,)``) where a stopped run stopped (NaN when it did not); the
            samples after it are NaN.
    """

    t: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    energy: np.ndarray
    V: Any = None
    Vdot: Any = None
    theta_hat: Any = None
    success: Any = True
    message: str = ""
    method: str = ""
    stop_time: Any = field(default=np.nan)

    def __bool__(self) -> bool:
        return bool(np.all(self.success))


def _times(t) -> np.ndarray:
    t = np.asarray(t, dtype=float)
    if t.ndim != 1 or t.size < 2:
        raise ShapeError("t", "(T,) with T >= 2 output times", t.shape)
    if not np.all(np.isfinite(t)):
        raise ShapeError("t", "finite values", None, "the output times must be finite")
    if np.any(np.diff(t) <= 0):
        raise ArgumentError("t", None, "the output times must increase strictly")
    return np.ascontiguousarray(t)


def _robots(robot):
    from kinedyn.compiled import compiled
    from kinedyn.model import Robot

    if isinstance(robot, Robot):
        return [robot], False
    robots = list(robot)
    if not robots or not all(isinstance(r, Robot) for r in robots):
        raise ArgumentError("robot", robot, "robot must be a Robot or a non-empty list of them")
    first = compiled(robots[0]).J
    for r in robots[1:]:
        J = compiled(r).J
        if J.shape != first.shape or np.any(J[:, 18] != first[:, 18]):
            raise ModelError(f"robot {r.name!r}: a batch of robots needs one structure "
                             f"(same joints and kinds) as {robots[0].name!r}", r.name)
    return robots, True


def simulate(robot, q0, qd0, t, controller=None, tau=None, *, method: str = "RK45",
             rtol: float = 1e-8, atol: float = 1e-10, substeps: int = 1,
             friction: bool = False, armature: bool = False, joint_limits: str = "ignore",
             progress: bool = False, codegen: bool = False) -> SimulationResult:
    """Integrate the robot's dynamics from ``(q0, qd0)`` over the output times ``t``.

    Args:
        robot: a :class:`~kinedyn.Robot`, or a list of ``B`` robots of one structure (Monte
            Carlo over parameters: simulation ``b`` simulates robot ``b``, all under the one
            controller, whose own model is the robot it was built with).
        q0, qd0: ``(n,)`` or ``(B, n)`` initial state [rad or m, /s]; a batch runs ``B``
            simulations in one call.
        t: ``(T,)`` [s] increasing output times; the run starts at ``t[0]``.
        controller: a :mod:`kinedyn.control` controller, or any callable
            ``(t, q, qd) -> tau``; None: no feedback.
        tau: ``(n,)`` constant torque added to the controller's (feed-forward), or a callable
            ``tau(t) -> (n,)``; with neither, ``tau = 0`` (free motion).
        method: ``"RK45"`` (or another ``solve_ivp`` method): adaptive, to ``rtol, atol``;
            ``"rk4"`` or ``"semi-implicit-euler"``: fixed steps, ``substeps`` per output
            interval (the control law is evaluated at every stage; choose the step well
            below the closed loop's fastest time constant). Fixed steps with no controller
            or a built-in one and a constant ``tau`` run compiled.
        rtol, atol: the adaptive integrator's tolerances.
        friction, armature: the plant includes the joints' friction and rotor inertia.
        joint_limits: ``"ignore"``; ``"stop"``: end the run when a joint leaves its limits
            (``success`` False, the message names the joint and the time); ``"clamp"``
            (fixed-step methods): hard, inelastic stops: after each step a joint past a
            limit is put back on it, and the joints on a stop moving into it are stopped by
            impulses on them alone (the velocity nearest the old one in the kinetic metric
            with theirs zero: the other joints' velocities change with it, and kinetic
            energy is only lost). First order in the step: resting on a stop, the steps
            chatter and return energy of the order of the step.
        progress: show a progress bar (tqdm) on a long run.
        codegen: the compiled loop runs on code generated for this robot: its ABA and the
            controller model's gravity as straight-line code with the robot's numbers built
            in (2-5x faster kernels; results agree with the generic loop to rounding, about
            1e-14 relative). It is compiled once per robot and cached on disk (a few
            seconds the first time; :mod:`kinedyn._cache` says where). For one
            robot (not a stack) on the compiled path: a fixed-step method, a built-in
            controller or none, a constant ``tau``.

    Returns:
        :class:`SimulationResult`.

    >>> import numpy as np, kinedyn as kd
    >>> from kinedyn.control import PDGravity, simulate
    >>> arm = kd.models.planar2r()
    >>> ctl = PDGravity(arm, Kp=100.0, Kd=20.0, q_des=[0.5, 0.3])
    >>> res = simulate(arm, [0.0, 0.0], [0.0, 0.0], np.linspace(0, 3, 301), ctl)
    >>> bool(np.allclose(res.q[-1], [0.5, 0.3], atol=1e-3)), bool(np.all(np.diff(res.V) <= 1e-9))
    (True, True)
    """
    from kinedyn.compiled import compiled
    from kinedyn.control.controllers import Controller

    robots, stacked = _robots(robot)
    n = robots[0].n
    t = _times(t)
    from kinedyn._validate import joint_array

    q0 = joint_array(q0, n, "q0")
    qd0 = joint_array(qd0, n, "qd0")
    if q0.ndim > 2 or qd0.ndim > 2:
        raise ShapeError("q0", f"({n},) or (B, {n})", q0.shape)
    batch = q0.ndim == 2 or qd0.ndim == 2 or stacked
    B = max(q0.shape[0] if q0.ndim == 2 else 1, qd0.shape[0] if qd0.ndim == 2 else 1,
            len(robots) if stacked else 1)
    try:
        Q0 = np.ascontiguousarray(np.broadcast_to(q0, (B, n)), dtype=float)
        QD0 = np.ascontiguousarray(np.broadcast_to(qd0, (B, n)), dtype=float)
    except ValueError:
        raise ShapeError("qd0", f"(B, {n}) with q0's B = {B}", qd0.shape) from None
    if stacked and len(robots) != B:
        raise ShapeError("q0", f"({len(robots)}, {n}) or ({n},): one per robot", q0.shape)
    if not (np.all(np.isfinite(Q0)) and np.all(np.isfinite(QD0))):
        raise ShapeError("q0", "finite values", None, "the initial state must be finite")
    if joint_limits not in LIMITS:
        raise ArgumentError("joint_limits", joint_limits,
                            f"joint_limits must be one of {LIMITS}, given {joint_limits!r}")
    if joint_limits == "clamp" and method not in FIXED:
        raise ArgumentError("joint_limits", joint_limits,
                            f"joint_limits='clamp' needs a fixed-step method ({tuple(FIXED)}): "
                            f"an adaptive integrator cannot step across a hard stop, given "
                            f"method={method!r}")
    if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
        raise ArgumentError("substeps", substeps, f"substeps must be an int >= 1, given "
                            f"{substeps!r}")
    tau_fn, tau_ff = None, np.zeros(n)
    if callable(tau):
        tau_fn = tau
    elif tau is not None:
        tau_ff = np.asarray(tau, dtype=float)
        if tau_ff.shape != (n,) or not np.all(np.isfinite(tau_ff)):
            raise ShapeError("tau", f"({n},) finite, or a callable tau(t)", tau_ff.shape)
    if controller is not None and not callable(controller):
        raise ArgumentError("controller", controller, "controller must be callable "
                            "(t, q, qd) -> tau")
    if isinstance(controller, Controller) and controller.n != n:
        raise ShapeError("controller", f"a controller for {n} joints", controller.n)
    if isinstance(controller, Controller):  # V uses its model: warn when it is not the plant
        controller._check_plant(robots)
    for r in robots:
        compiled(r)
    if method in FIXED:
        # (an estimate is integrated in the compiled loop only by the law that writes it)
        builtin = controller is None or (isinstance(controller, Controller)
                                         and controller.code is not None
                                         and (controller.nz == 0 or controller.code == 5))
        if builtin and tau_fn is None:
            if codegen and stacked:
                raise ArgumentError("codegen", codegen, "codegen=True builds one robot's "
                                    "numbers into the code: it cannot run a stack of robots")
            return _compiled_run(robots, Q0, QD0, t, controller, tau_ff, FIXED[method],
                                 int(substeps), friction, armature, joint_limits, progress,
                                 batch, method, bool(codegen))
    elif method not in ADAPTIVE:
        raise ArgumentError("method", method, f"method must be one of {tuple(FIXED)} or "
                            f"{ADAPTIVE}, given {method!r}")
    if codegen:
        raise ArgumentError("codegen", codegen, "codegen=True runs in the compiled loop only: "
                            f"a fixed-step method {tuple(FIXED)}, a built-in controller or "
                            "none, and a constant tau")
    rtol = _tol(rtol, "rtol")
    atol = _tol(atol, "atol")
    runs = []
    for b in range(B):  # adaptive steps differ per run: one solve_ivp each
        r = robots[b if stacked else 0]
        runs.append(_python_run(r, Q0[b], QD0[b], t, controller, tau_fn, tau_ff, method, rtol,
                                atol, int(substeps), friction, armature, joint_limits,
                                progress and B == 1))
    if not batch:
        return runs[0]
    return _stack(runs, t, method)


def _tol(x, name):
    from kinedyn._validate import positive_number

    return positive_number(x, name)


def _stack(runs, t, method):
    def st(name):
        xs = [getattr(r, name) for r in runs]
        return None if xs[0] is None else np.stack(xs)

    ok = np.array([bool(r.success) for r in runs])
    msgs = [r.message for r in runs]
    message = (f"all {len(runs)} simulations reached t = {t[-1]:g} s" if ok.all() else
               f"{(~ok).sum()} of {len(runs)} simulations stopped; first: "
               f"{msgs[int(np.argmin(ok))]}")
    return SimulationResult(t, st("q"), st("qd"), st("qdd"), st("tau"), st("energy"), st("V"),
                            st("Vdot"), st("theta_hat"), ok, message, method,
                            np.array([r.stop_time for r in runs]))


# -- the compiled loop ------------------------------------------------------------------------

def _compiled_run(robots, Q0, QD0, t, controller, tau_ff, meth, nsub, friction, armature,
                  joint_limits, progress, batch, method, codegen=False):
    from kinedyn._call import parallel_rows
    from kinedyn.compiled import compiled
    from kinedyn.trajectory import constant

    n = robots[0].n
    # Read-only like the robots' own arrays, so that the dynamics kernels the loop calls
    # are the very specialisations the public functions use (numba types read-only arrays
    # apart: writable copies compiled ABA, RNEA, ... a second time, 10 s on a cold start).
    Js = np.stack([compiled(r).J for r in robots])
    Gs = np.stack([compiled(r).G for r in robots])
    Js.setflags(write=False)
    Gs.setflags(write=False)
    flags = (1 if armature else 0) | (2 if friction else 0)
    model = robots[0] if controller is None else controller.robot
    Jc, Gc = compiled(model).J, compiled(model).G
    if controller is None:
        ctrl, Kp, Kd, P, v0, ref, tmax = 0, np.zeros((n, n)), np.zeros((n, n)), \
            np.zeros((0, 0)), 0.0, constant(np.zeros(n)), np.full(n, np.inf)
        Gam, theta, z0 = np.zeros((0, 0)), np.zeros(0), np.zeros(0)
    else:
        ctrl = controller.code
        Kp, Kd, P, v0 = controller._spec()
        Gam, theta = controller._adaptation()
        ref, tmax, z0 = controller.reference, controller.tau_max, controller.z0
    B, T = Q0.shape[0], t.size
    shape = (B, T, n)
    oq, oqd, oqdd, otau = (np.full(shape, np.nan) for _ in range(4))
    oz = np.full((B, T, z0.size), np.nan)
    z_state = np.array(np.broadcast_to(z0, (B, z0.size)), dtype=np.float64, order="C")
    oE, oV, oVd = (np.full((B, T), np.nan) for _ in range(3))
    status = np.zeros(B, dtype=np.int64)
    t_stop = np.full(B, np.nan)
    lower = np.array([-np.inf] * n) if joint_limits == "ignore" else robots[0].lower
    upper = np.array([np.inf] * n) if joint_limits == "ignore" else robots[0].upper
    q_state, qd_state = Q0.copy(), QD0.copy()
    # Writable C-contiguous copies of the controller's arrays: one signature means one
    # compilation (and one disk-cache entry) for every controller.
    def c(x):
        return np.array(x, dtype=np.float64, order="C")

    def ro(x):  # read-only, as a trajectory's own pieces (one pp_eval for both)
        x = c(x)
        x.setflags(write=False)
        return x

    def gain(K):  # a diagonal gain as its diagonal, (1, n) (kinedyn.control._kernels._gain_add)
        K = np.asarray(K, dtype=float)
        return c(K.diagonal()[None, :]) if np.array_equal(K, np.diag(K.diagonal())) else c(K)

    args = (gain(Kp), gain(Kd), c(P), float(v0), c(Gam), c(theta), ro(ref.breaks), ro(ref.coeffs),
            c(tau_ff), c(tmax), c(lower), c(upper), LIMITS.index(joint_limits))
    tc = c(t)
    from kinedyn.control import _codegen

    if codegen:
        loop = _codegen.simulate_kernel(Js[0], Gs[0], flags, Jc, Gc, ctrl,
                                        joint_limits == "clamp")
    else:
        loop = _codegen.law_kernel(ctrl, joint_limits == "clamp")
    # A long run is cut into chunks so that a progress bar can move; the state carries over.
    steps = B * T * nsub
    chunks = 1 if not progress or steps < 20_000 else min(100, T - 1)
    bounds = np.linspace(0, T, chunks + 1).astype(int)
    bar = _bar(progress and chunks > 1, T, f"simulate ({method}, {B} run{'s' * (B > 1)})")
    for k0, k1 in zip(bounds[:-1], bounds[1:]):
        parallel_rows(loop, (Jc, Gc, Js, Gs, q_state, qd_state, z_state, tc, nsub,
                                        meth, flags, ctrl, *args, int(k0), int(k1), oq, oqd,
                                        oqdd, otau, oz, oE, oV, oVd, status, t_stop), B,
                      min_rows=1)
        if bar is not None:
            bar.update(int(k1 - k0))
    if bar is not None:
        bar.close()
    has_v = ctrl != 0
    results = []
    for b in range(B):
        results.append(_message(robots[b if len(robots) > 1 else 0], int(status[b]),
                                float(t_stop[b]), q_state[b]))
    ok = status == 0
    if batch:
        message = (f"all {B} simulations reached t = {t[-1]:g} s" if ok.all() else
                   f"{(~ok).sum()} of {B} simulations stopped; first: "
                   f"{results[int(np.argmin(ok))]}")
        return SimulationResult(t, oq, oqd, oqdd, otau, oE, oV if has_v else None,
                                oVd if has_v else None, oz if z0.size else None, ok, message,
                                method, t_stop)
    return SimulationResult(t, oq[0], oqd[0], oqdd[0], otau[0], oE[0],
                            oV[0] if has_v else None, oVd[0] if has_v else None,
                            oz[0] if z0.size else None, bool(ok[0]), results[0], method,
                            float(t_stop[0]))


def _message(robot, status, t_stop, q) -> str:
    if status == 0:
        return "reached the end of the time span"
    if status > 0:
        j = robot.joints[status - 1]
        return (f"stopped at t = {t_stop:.6g} s: joint {j.name!r} left its limits "
                f"[{j.lower:g}, {j.upper:g}] (q = {q[status - 1]:.6g})")
    if status == -1000:
        return f"stopped at t = {t_stop:.6g} s: the state became non-finite (unstable run?)"
    j = robot.joints[-status - 1]
    return (f"stopped at t = {t_stop:.6g} s: no inertia moves with joint {j.name!r}, the mass "
            "matrix is singular")


def _bar(on: bool, total: int, desc: str):
    if not on:
        return None
    try:
        from tqdm import tqdm
    except ImportError:
        return None
    return tqdm(total=total, desc=desc, unit="sample", leave=False)


# -- the Python paths -------------------------------------------------------------------------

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
                friction, armature, joint_limits, progress):
    from kinedyn.control.controllers import Controller
    from kinedyn.dynamics import forward_dynamics, kinetic_energy, potential_energy

    n = robot.n
    ours = isinstance(controller, Controller)
    nz = controller.nz if ours else 0
    z0 = controller.z0 if ours else np.zeros(0)

    def torque(tt, q, qd, z):
        u = tau_ff + (tau_fn(tt) if tau_fn is not None else 0.0)
        if controller is not None:
            u = u + (controller.torque(tt, q, qd, z) if ours else
                     np.asarray(controller(tt, q, qd), dtype=float))
        return np.broadcast_to(np.asarray(u, dtype=float), np.shape(q))

    def rhs(tt, x):
        q, qd, z = x[:n], x[n:2 * n], x[2 * n:]
        u = torque(tt, q, qd, z)
        qdd = forward_dynamics(robot, q, qd, u, armature=armature, friction=friction)
        if nz:
            return np.concatenate([qd, qdd, controller.zdot(tt, q, qd, z)])
        return np.concatenate([qd, qdd])

    x0 = np.concatenate([q0, qd0, z0])
    lo, hi = robot.lower, robot.upper
    bar = _bar(progress, 1000, f"simulate ({method})")
    status, t_stop, msg = 0, np.nan, "reached the end of the time span"
    if method in FIXED:
        X = np.full((t.size, x0.size), np.nan)
        X[0] = x = x0
        for k in range(t.size - 1):
            h = (t[k + 1] - t[k]) / nsub
            for s in range(nsub):
                ts = t[k] + s * h
                try:
                    x = _step(rhs, method, ts, h, x, n)
                except ShapeError:  # a stage went non-finite: the run blew up
                    x = np.full_like(x, np.nan)
                if not np.all(np.isfinite(x)):
                    status, t_stop = -1000, ts + h
                    break
                if joint_limits == "stop" and (np.any(x[:n] < lo) or np.any(x[:n] > hi)):
                    status, t_stop = 1 + int(np.argmax((x[:n] < lo) | (x[:n] > hi))), ts + h
                    break
                if joint_limits == "clamp":
                    x = _clamp(robot, armature, x, n, lo, hi)
            if status:
                break
            X[k + 1] = x
            if bar is not None:
                bar.n = int(1000 * (k + 1) / (t.size - 1))
                bar.refresh()
        if status:
            msg = _message(robot, status, t_stop, x[:n])
    else:
        from scipy.integrate import solve_ivp

        events = None
        if joint_limits == "stop" and np.any(np.isfinite(lo) | np.isfinite(hi)):
            def limit(tt, x):
                return float(np.min(np.concatenate([x[:n] - lo, hi - x[:n]])))
            limit.terminal = True
            events = [limit]
        f = rhs
        if bar is not None:
            span = t[-1] - t[0]

            def f(tt, x):
                bar.n = int(1000 * (tt - t[0]) / span)
                bar.refresh()
                return rhs(tt, x)
        sol = solve_ivp(f, (t[0], t[-1]), x0, method=method, t_eval=t, rtol=rtol, atol=atol,
                        events=events)
        X = np.full((t.size, x0.size), np.nan)
        X[:sol.y.shape[1]] = sol.y.T
        if sol.status == 1:
            t_stop = float(sol.t_events[0][0])
            xs = sol.y_events[0][0]
            bad = (xs[:n] <= lo + 1e-9) | (xs[:n] >= hi - 1e-9)
            status = 1 + int(np.argmax(bad))
            msg = _message(robot, status, t_stop, xs[:n])
        elif sol.status < 0:
            status, msg = -1, f"the integrator failed: {sol.message}"
    if bar is not None:
        bar.close()
    good = np.all(np.isfinite(X), axis=1)
    q, qd, z = X[:, :n], X[:, n:2 * n], X[:, 2 * n:]
    qdd = np.full_like(q, np.nan)
    tau = np.full_like(q, np.nan)
    energy = np.full(t.size, np.nan)
    V = Vdot = None
    for k in np.flatnonzero(good):
        tau[k] = torque(t[k], q[k], qd[k], z[k])
        qdd[k] = forward_dynamics(robot, q[k], qd[k], tau[k], armature=armature,
                                  friction=friction)
    if good.any():
        g = good
        energy[g] = kinetic_energy(robot, q[g], qd[g]) + potential_energy(robot, q[g])
        if armature:
            energy[g] += 0.5 * np.sum([j.armature for j in robot.joints] * qd[g] ** 2, axis=-1)
        if ours:
            V = np.full(t.size, np.nan)
            Vdot = np.full(t.size, np.nan)
            zz = z[g] if nz else None
            V[g] = controller.V(t[g], q[g], qd[g], zz)
            Vdot[g] = controller.Vdot(t[g], q[g], qd[g], zz)
    return SimulationResult(t, q, qd, qdd, tau, energy, V, Vdot, z if nz else None,
                            status == 0, msg, method, t_stop)
