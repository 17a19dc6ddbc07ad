"""What both integration loops share: the method and limit names, a controller's torque
function, the step-size check against the closed loop's fastest mode, the blow-up test, the
statuses and messages of a run that stops, and the progress bar."""
from __future__ import annotations

import warnings

import numpy as np

from kinedyn.control._kernels import RK4, SEMI_IMPLICIT_EULER
from kinedyn.control.result import StepSizeWarning
from kinedyn.errors import KinedynError


FIXED = {"rk4": RK4, "semi-implicit-euler": SEMI_IMPLICIT_EULER}
ADAPTIVE = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
LIMITS = ("ignore", "stop", "clamp")
# |h lambda| up to which a fixed step keeps the fastest mode lambda of a linear system
# from growing: RK4's region reaches 2.785 on the negative real axis and 2.828 on the
# imaginary one; semi-implicit Euler keeps an undamped oscillator for h omega < 2 (and a
# decaying mode for h |lambda| < 2, as explicit Euler).
STABLE_STEP = {"rk4": 2.78, "semi-implicit-euler": 2.0}
# An energy departure |E(t) - E(t0)| beyond this many times the run's energy scale, with
# the step beyond the stability limit where it happens, is a blow-up, not dynamics.
BLOWUP = 1e6
# Statuses of the Python layer, beside the compiled loop's (kinedyn.control._kernels).
INTERRUPTED, MAX_STEPS, BLEW_UP = -2000, -3000, -4000
INTERRUPTED_MESSAGE = "interrupted (KeyboardInterrupt)"
# [s] of wall time before an automatic progress bar appears (progress=None).
PROGRESS_DELAY = 2.0
def _torque_fn(controller, tau_fn, tau_ff):
    """The closed loop's torque ``(t, q, qd, z) -> tau`` (the feed-forward, the torque
    function's and the controller's), as the Python paths apply it."""
    from kinedyn.control.controllers import Controller

    ours = isinstance(controller, Controller)

    def torque(tt, q, qd, z):
        u = tau_ff + (tau_fn(tt) if tau_fn is not None else 0.0)
        if controller is not None:
            u = u + (controller.torque(tt, q, qd, z) if ours else
                     np.asarray(controller(tt, q, qd), dtype=float))
        return np.broadcast_to(np.asarray(u, dtype=float), np.shape(q))

    torque.batched = controller is None or ours  # the built-in laws take (m, n) states
    return torque
def _fastest_rate(robot, torque, t0, q, qd, z, friction, armature) -> float:
    """``max |lambda|`` [1/s] over the eigenvalues of the closed loop ``x' = (qd, FD(q, qd,
    tau(t0, q, qd)))`` linearised at ``(t0, q, qd)`` (the estimate ``z`` held): central
    differences of the torque and of forward dynamics, ``M^-1`` from its response to the
    torque (exact, it is linear), viscous damping added with it (Coulomb friction's sign has
    no derivative). NaN where the dynamics there is not finite."""
    from kinedyn.dynamics import forward_dynamics

    n = robot.n
    x = np.concatenate([q, qd])
    dx = 1e-6 * np.maximum(1.0, np.abs(x))
    X = np.tile(x, (5 * n + 1, 1))  # +dx_i, -dx_i, the state, then n torque pushes
    i = np.arange(2 * n)
    X[i, i] += dx
    X[2 * n + i, i] -= dx
    U = np.empty((5 * n + 1, n))
    try:
        with np.errstate(all="ignore"):
            rows = 4 * n + 1
            try:
                if not torque.batched:
                    raise ValueError
                U[:rows] = torque(t0, X[:rows, :n], X[:rows, n:], z)
            except ValueError:  # a callable of one state: one call a row
                for k in range(rows):
                    U[k] = torque(t0, X[k, :n], X[k, n:], z)
            push = 1.0 + float(np.max(np.abs(U[4 * n])))
            U[4 * n + 1:] = U[4 * n] + push * np.eye(n)
            if not (np.all(np.isfinite(X)) and np.all(np.isfinite(U))):
                return np.nan
            A = forward_dynamics(robot, X[:, :n], X[:, n:], U, armature=armature)
            if not np.all(np.isfinite(A)):
                return np.nan
            Minv = (A[4 * n + 1:] - A[4 * n]).T / push
            Aq = ((A[:n] - A[2 * n:3 * n]) / (2.0 * dx[:n, None])).T
            Av = ((A[n:2 * n] - A[3 * n:4 * n]) / (2.0 * dx[n:, None])).T
            if friction:
                Av = Av - Minv * np.array([j.damping for j in robot.joints])[None, :]
            L = np.block([[np.zeros((n, n)), np.eye(n)], [Aq, Av]])
            if not np.all(np.isfinite(L)):
                return np.nan
            return float(np.max(np.abs(np.linalg.eigvals(L))))
    except (KinedynError, ArithmeticError, np.linalg.LinAlgError):
        return np.nan
def _step_note(h: float, rho: float, method: str, where: str = "at the start") -> str:
    """The step against the fastest time constant, for the messages."""
    if not (np.isfinite(rho) and rho > 0):
        return f"the step is h = {h:.3g} s"
    return (f"the step is h = {h:.3g} s; the closed loop's fastest time constant {where} is "
            f"{1 / rho:.3g} s, and {method} is stable for steps below about "
            f"{STABLE_STEP[method] / rho:.3g} s")
def _check_step(robots, stacked, controller, tau_fn, tau_ff, t, Q0, QD0, nsub, method,
                friction, armature):
    """``(h, rho)``: the longest step [s] and the fastest rate [1/s] of the closed loop at
    the first (up to 4) initial states; warns (:class:`StepSizeWarning`) when the step is
    beyond the method's stability limit there."""
    from kinedyn.control.controllers import Controller

    h = float(np.max(np.diff(t))) / nsub
    torque = _torque_fn(controller, tau_fn, tau_ff)
    z0 = controller.z0 if isinstance(controller, Controller) else np.zeros(0)
    rates = [_fastest_rate(robots[b if stacked else 0], torque, float(t[0]), Q0[b], QD0[b], z0,
                           friction, armature) for b in range(min(Q0.shape[0], 4))]
    rates = [r for r in rates if np.isfinite(r)]
    rho = max(rates) if rates else np.nan
    if rates and h * rho > STABLE_STEP[method]:
        need = int(np.ceil(nsub * h * rho / STABLE_STEP[method]))
        warnings.warn(f"method={method!r}: {_step_note(h, rho, method)}: the run may blow "
                      f"up, and will not follow that mode; use more output times or substeps "
                      f">= {need}",
                      StepSizeWarning, stacklevel=3)
    return h, rho
def _potential_scale(robot, q0) -> float:
    """``|g| sum_i m_i |p_i|`` [J] over the links' centres of mass at ``q0``: the size of
    the potential energy, for telling an exploding energy from a moving one."""
    from kinedyn.kinematics import link_poses

    P = link_poses(robot, q0)
    s = 0.0
    for i, link in enumerate(robot.links):
        s += link.mass * float(np.linalg.norm(P[i + 1, :3, :3] @ link.com + P[i + 1, :3, 3]))
    return float(np.linalg.norm(robot.gravity)) * s
def _blowup(robot, torque, t, q, qd, z, E, V, h, method, friction, armature):
    """The message of a fixed-step run whose energy exploded (see :func:`simulate`), else
    None. The energy's departure from ``E(t0)`` against ``BLOWUP`` times the run's scale,
    and the closed loop's fastest mode at the state of the largest departure."""
    ok = np.isfinite(E)
    if not ok[0]:
        return None
    dev = np.where(ok, np.abs(E - E[0]), 0.0)
    k = int(np.argmax(dev))
    if not dev[k] > BLOWUP * abs(E[0]):  # the scale is at least |E0|: most runs end here
        return None
    scale = abs(E[0]) + _potential_scale(robot, q[0])
    if V is not None and np.isfinite(V[0]):
        scale += abs(V[0])
    if not dev[k] > BLOWUP * scale:
        return None
    rho = _fastest_rate(robot, torque, float(t[k]), q[k], qd[k], z[k], friction, armature)
    if np.isfinite(rho) and h * rho <= STABLE_STEP[method]:
        return None  # a step that follows the dynamics there: a fast run, not a blow-up
    there = (_step_note(h, rho, method, f"at t = {t[k]:.6g} s") if np.isfinite(rho) else
             f"the step is h = {h:.3g} s, and the dynamics there overflows")
    return (f"the run blew up: its energy went from {E[0]:.6g} J at t = {t[0]:.6g} s to "
            f"{E[k]:.6g} J at t = {t[k]:.6g} s (scale {scale:.3g} J); {there}: use more "
            "output times or substeps")
def _message(robot, status, t_stop, q, note="", t_end=np.nan) -> str:
    from kinedyn.control._kernels import RUN_NONFINITE

    if status == 0:
        return "reached the end of the time span"
    if status > 0:
        j = robot.joints[status - 1]
        return (f"stopped at t = {t_stop:.6g} s: joint {j.name!r} left its limits "
                f"[{j.lower:g}, {j.upper:g}] (q = {q[status - 1]:.6g})")
    if status == RUN_NONFINITE:
        return (f"stopped at t = {t_stop:.6g} s: the state became non-finite (unstable run? "
                f"{note})")
    if status == INTERRUPTED:
        return (f"{INTERRUPTED_MESSAGE} at t = {t_stop:.6g} s of the span to "
                f"t = {t_end:.6g} s: the samples after it are NaN")
    j = robot.joints[-status - 1]
    return (f"stopped at t = {t_stop:.6g} s: no inertia moves with joint {j.name!r}, the mass "
            "matrix is singular")
def _bar(progress, total, desc: str, unit: str):
    """A tqdm bar on stderr (in Jupyter its notebook bar, where ipywidgets draws one): at
    once for ``progress=True``, after ``PROGRESS_DELAY`` s of wall time for None (only a
    long run shows one), none for False."""
    from kinedyn._progress import tqdm_class

    tqdm = None if progress is False else tqdm_class()
    if tqdm is None:
        return None
    import sys

    return tqdm(total=total, desc=desc, unit=unit, leave=False, file=sys.stderr,
                delay=0.0 if progress else PROGRESS_DELAY)
