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

A fixed step is checked against the closed loop's fastest mode at the start (a warning when
it is beyond the method's stability limit), and a fixed-step run whose state becomes
non-finite or whose energy explodes reports ``success=False`` with the step and that time
constant. Long runs show a progress bar (on stderr, after a few seconds), Ctrl-C returns the
run so far, and the result's size is checked against the memory available before it is
allocated.
"""
from __future__ import annotations

import os

import numpy as np

from kinedyn.control._common import (ADAPTIVE, FIXED, INTERRUPTED_MESSAGE, LIMITS, _bar,
                                     _check_step)
from kinedyn.control._compiled_run import _compiled_run
from kinedyn.control._kernels import SLOTINE_LI
from kinedyn.control._python_run import _python_run
from kinedyn.control.result import (SimulationResult, StepSizeWarning, _not_run, _referenced,
                                    _stack)
from kinedyn.errors import ArgumentError, ModelError, ShapeError

__all__ = ["simulate", "SimulationResult", "StepSizeWarning", "check_result_size"]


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
    from kinedyn.compiled import C_KIND, compiled
    from kinedyn.model import Robot

    if isinstance(robot, Robot):
        return [robot], False
    robots = list(robot)
    if not robots or not all(isinstance(r, Robot) for r in robots):
        raise ArgumentError("robot", robot, "robot must be a Robot or a non-empty list of them")
    first = compiled(robots[0]).J
    for r in robots[1:]:
        J = compiled(r).J
        if J.shape != first.shape or np.any(J[:, C_KIND] != first[:, C_KIND]):
            raise ModelError(f"robot {r.name!r}: a batch of robots needs one structure "
                             f"(same joints and kinds) as {robots[0].name!r}", r.name)
    return robots, True
def simulate(robot, q0, qd0, t, controller=None, tau=None, *, method: str = "RK45",
             rtol: float = 1e-8, atol: float = 1e-10, substeps: int = 1,
             friction: bool = False, armature: bool = False, joint_limits: str = "ignore",
             progress: bool | None = None, max_steps: int | None = None,
             codegen: bool | str = "auto") -> SimulationResult:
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
            or a built-in one and a constant ``tau`` run compiled. Before a fixed-step run
            the closed loop is linearised at the first initial states (central differences
            of the torque and of forward dynamics; Coulomb friction left out): a step ``h``
            with ``h |lambda|`` beyond the method's stability limit (2.78 for RK4, 2 for
            semi-implicit Euler) for its fastest mode ``lambda`` gets a
            :class:`StepSizeWarning` naming the step, the time constant ``1/|lambda|`` and
            the ``substeps`` that would do. After the run, a state that became non-finite,
            or an energy that left its initial value by more than ``BLOWUP`` (1e6) times the
            run's energy scale (``|E(t0)|`` + ``|g| sum m_i |p_i(q0)|`` over the links'
            centres of mass + ``|V(t0)|``) at a state where the step is again beyond the
            limit, gives ``success=False`` and a message naming the time, the step and the
            time constant.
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
        progress: a progress bar (tqdm, on stderr) over the output times (fixed steps) or
            the simulated time (adaptive): None (default) shows one only when the run lasts
            more than ``PROGRESS_DELAY`` (2 s) of wall time; True at once; False never.
            Whatever it is, Ctrl-C (KeyboardInterrupt) during the run returns the run so far:
            ``success=False``, a message saying it was interrupted and when, NaN after it
            (the compiled loop stops at its next chunk, within about ``CHUNK_STEPS`` steps;
            a second Ctrl-C raises at once).
        max_steps: adaptive methods: stop (``success=False``, saying so) after this many
            steps of the integrator, per run; None: no limit (the bar shows the progress).
        codegen: True: the compiled loop runs on code generated for this robot: its ABA and
            the controller model's gravity as straight-line code with the robot's numbers
            built in (2-5x faster kernels; results agree with the generic loop to rounding,
            about 1e-14 relative). It is compiled once per robot and law and cached on disk
            (about 10 s the first time; :mod:`kinedyn._cache` says where). For one robot
            (not a stack) on the compiled path: a fixed-step method, a built-in controller
            or none, a constant ``tau``. ``"auto"`` (default): generated code where it can
            run and pays, that is where it is already compiled for this robot and law, or
            the run has at least ``AUTO_CODEGEN_STEPS`` steps (enough to earn its
            compilation); the generic compiled loop otherwise. False: never.
            ``result.codegen`` says which ran.

    Returns:
        :class:`SimulationResult`.

    Raises:
        ArgumentError: a bad option, or a result (``4 n + nz + 3`` float64 numbers per run
            and output time) larger than the memory available, naming the samples and the
            bytes (:func:`check_result_size`).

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
    if progress is not None and not isinstance(progress, (bool, np.bool_)):
        raise ArgumentError("progress", progress, f"progress must be None, True or False, "
                            f"given {progress!r}")
    if max_steps is not None and (isinstance(max_steps, bool) or not isinstance(
            max_steps, (int, np.integer)) or max_steps < 1):
        raise ArgumentError("max_steps", max_steps, f"max_steps must be None or an int >= 1, "
                            f"given {max_steps!r}")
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
    nz = controller.nz if isinstance(controller, Controller) else 0
    fast = method in FIXED and _is_builtin(controller, tau_fn)  # the compiled loop
    if method not in FIXED and method not in ADAPTIVE:
        raise ArgumentError("method", method, f"method must be one of {tuple(FIXED)} or "
                            f"{ADAPTIVE}, given {method!r}")
    if codegen not in (True, False, "auto"):
        raise ArgumentError("codegen", codegen, "codegen must be True, False or 'auto', "
                            f"given {codegen!r}")
    if codegen is True and not fast:
        raise ArgumentError("codegen", codegen, "codegen=True runs in the compiled loop only: "
                            f"a fixed-step method {tuple(FIXED)}, a built-in controller or "
                            "none, and a constant tau")
    if codegen is True and stacked:
        raise ArgumentError("codegen", codegen, "codegen=True builds one robot's "
                            "numbers into the code: it cannot run a stack of robots")
    if not fast:
        rtol = _tol(rtol, "rtol")
        atol = _tol(atol, "atol")
    # (the Python paths hold the samples twice while a batch is stacked)
    check_result_size(t.size, B, n, nz, factor=2.0 if batch and not fast else 1.0)
    stability = None
    if method in FIXED:
        stability = _check_step(robots, stacked, controller, tau_fn, tau_ff, t, Q0, QD0,
                                int(substeps), method, friction, armature)
    if fast:
        return _referenced(controller, _compiled_run(
            robots, Q0, QD0, t, controller, tau_ff, FIXED[method], int(substeps), friction,
            armature, joint_limits, progress, batch, method, codegen, stability))
    runs, interrupted = [], False
    # a batch's bar counts the runs; one run's, its samples or its simulated time
    bar = _bar(progress, B, f"simulate ({method}, {B} runs)", "run") if B > 1 else None
    for b in range(B):  # adaptive steps differ per run: one integration each
        r = robots[b if stacked else 0]
        if interrupted:  # Ctrl-C ends the batch, not one run
            runs.append(_not_run(t, n, method, nz, isinstance(controller, Controller)))
            continue
        res = _python_run(r, Q0[b], QD0[b], t, controller, tau_fn, tau_ff, method, rtol,
                          atol, int(substeps), friction, armature, joint_limits,
                          progress if B == 1 else False, max_steps, stability)
        interrupted = res.message.startswith(INTERRUPTED_MESSAGE)
        runs.append(res)
        if bar is not None:
            bar.update(1)
    if bar is not None:
        bar.close()
    return _referenced(controller, runs[0] if not batch else _stack(runs, t, method))
def _tol(x, name):
    from kinedyn._validate import positive_number

    return positive_number(x, name)
def _is_builtin(controller, tau_fn) -> bool:
    """The run goes to the compiled loop: no controller or a built-in one (an estimate is
    integrated there only by the law that writes it), and no torque function."""
    from kinedyn.control.controllers import Controller

    return tau_fn is None and (controller is None or (
        isinstance(controller, Controller) and controller.code is not None
        and (controller.nz == 0 or controller.code == SLOTINE_LI)))
def _gib(nbytes: float) -> str:
    return f"{nbytes / 2 ** 30:.3g} GiB" if nbytes >= 2 ** 27 else f"{nbytes / 2 ** 20:.3g} MiB"
def _available_memory() -> float | None:
    """Bytes [B] this process may still allocate: the system's available memory
    (``MemAvailable``, else the free pages), within the cgroup's limit; None if unknown."""
    avail = None
    try:
        with open("/proc/meminfo") as f:
            for line in f:
                if line.startswith("MemAvailable:"):
                    avail = float(line.split()[1]) * 1024
                    break
    except (OSError, ValueError, IndexError):
        pass
    if avail is None:
        try:
            avail = float(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            pass
    for limit, usage in (("/sys/fs/cgroup/memory.max", "/sys/fs/cgroup/memory.current"),
                         ("/sys/fs/cgroup/memory/memory.limit_in_bytes",
                          "/sys/fs/cgroup/memory/memory.usage_in_bytes")):
        try:
            with open(limit) as f:
                cap = f.read().strip()
            with open(usage) as f:
                used = float(f.read().strip())
        except (OSError, ValueError):
            continue
        if cap.isdigit() and float(cap) < 2 ** 60:  # (v1 writes a huge number for none)
            room = max(0.0, float(cap) - used)
            avail = room if avail is None else min(avail, room)
    return avail
def check_result_size(T: int, B: int, n: int, nz: int = 0, *, factor: float = 1.0) -> float:
    """The bytes [B] of a simulation result (``B`` runs at ``T`` output times of ``n``
    joints and ``nz`` estimated parameters: ``4 n + nz + 3`` float64 numbers per sample,
    ``q, qd, qdd, tau``, the estimate, ``energy, V, Vdot``; times ``factor``), checked
    against the memory available before anything is allocated.

    Raises:
        ArgumentError: more than the memory available (``t``: the number of samples and the
            bytes, against what is available).

    >>> check_result_size(1001, 1, 2)
    88088.0
    """
    per = 4 * n + nz + 3
    nbytes = 8.0 * T * B * per * factor
    avail = _available_memory()
    if avail is not None and nbytes > avail:
        runs = f"{B} runs x " if B > 1 else ""
        raise ArgumentError("t", T, f"{runs}{T} output times = {T * B} samples of {per} "
                            f"float64 numbers need {_gib(nbytes)} ({int(nbytes)} bytes) for the "
                            f"result, more than the {_gib(avail)} of memory available: ask "
                            "for fewer output times (a lower rate or a shorter span; substeps= "
                            "keeps the step small between them)")
    return nbytes
