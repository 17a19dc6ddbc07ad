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
import signal
import threading
import warnings
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kinedyn.control._kernels import (
    CLAMP_AT_LIMITS,
    IGNORE_LIMITS,
    NONE,
    RK4,
    SEMI_IMPLICIT_EULER,
    SLOTINE_LI,
    STOP_AT_LIMITS,
)
from kinedyn.errors import ArgumentError, KinedynError, ModelError, ShapeError

__all__ = ["simulate", "SimulationResult", "StepSizeWarning", "check_result_size"]

FIXED = {"rk4": RK4, "semi-implicit-euler": SEMI_IMPLICIT_EULER}
ADAPTIVE = ("RK45", "RK23", "DOP853", "Radau", "BDF", "LSODA")
LIMITS = ("ignore", "stop", "clamp")
# The compiled loop's code of each limit mode.
LIMIT_CODES = {"ignore": IGNORE_LIMITS, "stop": STOP_AT_LIMITS, "clamp": CLAMP_AT_LIMITS}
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
# Steps of the compiled loop between two looks at the progress bar and at Ctrl-C.
CHUNK_STEPS = 200_000
# codegen="auto" generates code for a run of at least this many integrator steps (all runs
# of a batch together): about 10 s of compilation against ~5 us saved a step on a 6-DoF arm.
AUTO_CODEGEN_STEPS = 2_000_000


class StepSizeWarning(RuntimeWarning):
    """A fixed step beyond the stability limit of the closed loop's fastest mode at the
    start of a run: the run may blow up (and does not follow that mode)."""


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
        success: True when the run reached ``t[-1]`` and did not blow up; False when it
            stopped (a joint limit, a singular mass matrix, a non-finite state), blew up (a
            fixed step beyond the stability limit, the energy exploding), was interrupted
            (Ctrl-C: the samples so far are kept, the rest NaN) or ran out of ``max_steps``.
        message: what happened (where and why it stopped).
        method: the integrator.
        stop_time: [s] (``(B,)``) where a stopped run stopped (NaN when it did not); the
            samples after it are NaN.
        codegen: whether the run used code generated for this robot and law (see
            ``simulate``'s ``codegen``; False on the generic and the Python paths).
        reference: the built-in controller's reference, a :mod:`kinedyn.trajectory`
            object (a set point is ``trajectory.constant``): what ``kinedyn.plot`` draws
            dashed, and the tracking error ``reference.q(t) - q``; None without one, and
            for a task-space controller (whose reference is the tool's: ``task``).
        task: a task-space controller's :class:`~kinedyn.control.task_space.TaskReport`
            (the pose error, the smallest singular value of ``J`` and where damping acted,
            at the samples); None for the others.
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
    codegen: bool = False
    reference: Any = field(default=None, repr=False, compare=False)
    task: Any = field(default=None, repr=False, compare=False)

    def __bool__(self) -> bool:
        return bool(np.all(self.success))

    def _summary(self):
        """``(title, rows)`` of the printouts: shapes and end values, not whole arrays."""
        from kinedyn import _summary as s

        ok = np.asarray(self.success, dtype=bool)
        T, n = self.t.size, self.q.shape[-1]
        runs = f"{ok.size} runs, {int(ok.sum())} succeeded" if self.q.ndim == 3 else (
            "success" if ok.all() else "failed")
        title = (f"SimulationResult ({runs}): {self.method or 'simulation'}, {T} samples, "
                 f"t = {self.t[0]:.4g} .. {self.t[-1]:.4g} s, {n} joints")
        msg = self.message if isinstance(self.message, str) else np.ravel(self.message)[0]
        rows = [("message", msg)]
        if self.codegen:
            rows.append(("loop", "code generated for this robot and law"))
        if self.q.ndim == 2:
            rows += [("q(end)", s.vec(self.q[-1])), ("qd(end)", s.vec(self.qd[-1])),
                     ("energy", s.span(self.energy, "J"))]
            if self.V is not None:
                rows.append(("V", s.span(self.V)))
            if np.isfinite(self.stop_time):
                rows.append(("stopped at", f"{float(self.stop_time):.6g} s"))
        rows.append(("arrays", f"t {s.shape(self.t)}; q, qd, qdd, tau {s.shape(self.q)}; "
                     f"energy{', V, Vdot' if self.V is not None else ''} "
                     f"{s.shape(self.energy)}"
                     + (f"; theta_hat {s.shape(self.theta_hat)}"
                        if self.theta_hat is not None else "")))
        if self.task is not None:
            rows.append(("task", self.task.message))
        if self.reference is not None:
            c = getattr(self.reference, "coeffs", None)
            point = c is not None and not np.any(np.asarray(c)[..., 1:])
            rows.append(("reference", f"set point {s.vec(self.reference.q(self.t[0]))}"
                         if point else repr(self.reference)))
        return title, rows

    def __repr__(self) -> str:
        from kinedyn import _summary

        return _summary.text(*self._summary())

    def _repr_html_(self) -> str:
        from kinedyn import _summary

        return _summary.table(*self._summary())

    def _columns(self, joint_names=None) -> tuple[list[str], np.ndarray]:
        """``(names, data)``: the table of :meth:`to_csv`, ``data`` ``(rows, columns)``."""
        q = np.asarray(self.q, dtype=float)
        n = q.shape[-1]
        if joint_names is None:
            suffixes = [str(i + 1) for i in range(n)]
        else:
            suffixes = [str(s) for s in joint_names]
            if len(suffixes) != n or isinstance(joint_names, str):
                raise ArgumentError("joint_names", joint_names,
                                    f"needs {n} names (one per joint), given "
                                    f"{1 if isinstance(joint_names, str) else len(suffixes)}")
            if len(set(suffixes)) != n:
                raise ArgumentError("joint_names", joint_names,
                                    "the names must be distinct (they name the columns)")
            suffixes = ["_" + s for s in suffixes]
        batch = q.ndim == 3
        B, T = (q.shape[0] if batch else 1), self.t.size
        # Every quantity as (B, T, k); a batch's rows are run after run (long format), so
        # one table holds any number of runs and reads back with one groupby("run").
        blocks = [("t", np.broadcast_to(self.t[None, :, None], (B, T, 1)), False)]
        for name, a in (("q", self.q), ("qd", self.qd), ("qdd", self.qdd), ("tau", self.tau)):
            blocks.append((name, np.asarray(a, dtype=float).reshape(B, T, n), True))
        if self.reference is not None:
            # The reference at the samples: what the tracking error q_ref - q is taken from.
            ref = np.asarray(self.reference.q(self.t), dtype=float).reshape(T, n)
            blocks.append(("q_ref", np.broadcast_to(ref, (B, T, n)), True))
        for name, a in (("energy", self.energy), ("V", self.V), ("Vdot", self.Vdot)):
            if a is not None:  # V and Vdot exist with a controller that has them
                blocks.append((name, np.asarray(a, dtype=float).reshape(B, T, 1), False))
        names = ["run"] if batch else []
        for name, _, per_joint in blocks:
            names += [name + s for s in suffixes] if per_joint else [name]
        cols = [np.broadcast_to(np.arange(B, dtype=float)[:, None, None], (B, T, 1))] \
            if batch else []
        data = np.concatenate(cols + [a for _, a, _ in blocks], axis=2).reshape(B * T, -1)
        return names, data

    def to_dataframe(self, joint_names=None):
        """The run as a pandas DataFrame, one row per sample (needs pandas).

        Columns: ``t`` [s]; ``q1..qn``, ``qd1..``, ``qdd1..``, ``tau1..`` (the joints'
        names instead of ``1..n`` with ``joint_names``, as ``q_shoulder``); ``q_ref1..``
        when the run has a ``reference``; ``energy`` [J]; ``V`` and ``Vdot`` when the
        controller has a Lyapunov function. A batch of ``B`` runs is ``B T`` rows with a
        first column ``run`` (0 to ``B - 1``). Samples after a stopped run's stop are NaN.

        Args:
            joint_names: ``n`` distinct names for the column suffixes (for instance
                ``robot.joint_names``); None: ``1..n``.

        Raises:
            ImportError: pandas is not installed (``pip install pandas``).
            ArgumentError: ``joint_names`` not ``n`` distinct names.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("SimulationResult.to_dataframe needs pandas, which is not "
                              "installed: pip install pandas (or use to_csv, which does not "
                              "need it)") from None
        names, data = self._columns(joint_names)
        df = pd.DataFrame(data, columns=names)
        if "run" in df:
            df["run"] = df["run"].astype(int)
        return df

    def to_csv(self, path, joint_names=None) -> None:
        """Write the run to a CSV file: a header line of column names, then one line per
        sample, the columns of :meth:`to_dataframe` (pandas not needed). Numbers are written
        with 17 significant digits, so they read back exactly (``numpy.loadtxt(path,
        delimiter=",", skiprows=1)`` or ``pandas.read_csv(path)``); NaN as ``nan``.

        Args:
            path: the file to write [str or path-like]; overwritten.
            joint_names: as :meth:`to_dataframe`.
        """
        names, data = self._columns(joint_names)
        fmt = ["%d" if name == "run" else "%.17g" for name in names]
        np.savetxt(path, data, fmt=fmt, delimiter=",", header=",".join(names), comments="")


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


def _referenced(controller, res: SimulationResult) -> SimulationResult:
    """``res`` with its built-in controller's reference (the plots draw it)."""
    from kinedyn.control.controllers import Controller

    if isinstance(controller, Controller):
        res.reference = controller.reference
        if hasattr(controller, "task_report"):  # the tool's reference, not a joint one
            res.reference = None
            res.task = controller.task_report(res.t, res.q, res.qd, res.tau)
    return res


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


class _Interrupt:
    """Ctrl-C while the compiled loop runs: a flag the loop reads between chunks (its
    threads cannot be stopped inside one); a second Ctrl-C raises KeyboardInterrupt at
    once. Installed only from the main thread over Python's default handler."""

    def __enter__(self):
        self.hit, self.old = False, None
        if (threading.current_thread() is threading.main_thread()
                and signal.getsignal(signal.SIGINT) is signal.default_int_handler):
            self.old = signal.signal(signal.SIGINT, self._handler)
        return self

    def _handler(self, signum, frame):
        if self.hit:
            raise KeyboardInterrupt
        self.hit = True

    def __exit__(self, *exc):
        if self.old is not None:
            signal.signal(signal.SIGINT, self.old)
        return False


def _not_run(t, n, method, nz, ours):
    """A run of a batch that Ctrl-C kept from starting."""
    T = t.size
    nan = np.full((T, n), np.nan)
    return SimulationResult(t, nan, nan.copy(), nan.copy(), nan.copy(), np.full(T, np.nan),
                            np.full(T, np.nan) if ours else None,
                            np.full(T, np.nan) if ours else None,
                            np.full((T, nz), np.nan) if nz else None, False,
                            "not run: interrupted (KeyboardInterrupt) before it started",
                            method, float(t[0]))


def _stack(runs, t, method):
    def st(name):
        xs = [getattr(r, name) for r in runs]
        return None if xs[0] is None else np.stack(xs)

    ok = np.array([bool(r.success) for r in runs])
    msgs = [r.message for r in runs]
    message = (f"all {len(runs)} simulations reached t = {t[-1]:g} s" if ok.all() else
               f"{(~ok).sum()} of {len(runs)} simulations failed; first: "
               f"{msgs[int(np.argmin(ok))]}")
    return SimulationResult(t, st("q"), st("qd"), st("qdd"), st("tau"), st("energy"), st("V"),
                            st("Vdot"), st("theta_hat"), ok, message, method,
                            np.array([r.stop_time for r in runs]))


# -- the compiled loop ------------------------------------------------------------------------

def _compiled_run(robots, Q0, QD0, t, controller, tau_ff, meth, nsub, friction, armature,
                  joint_limits, progress, batch, method, codegen=False, stability=None):
    from kinedyn._call import parallel_rows
    from kinedyn.compiled import compiled
    from kinedyn.dynamics._kernels import ARMATURE, FRICTION
    from kinedyn.trajectory import constant

    n = robots[0].n
    # Read-only like the robots' own arrays, so that the dynamics kernels the loop calls
    # are the very specialisations the public functions use (numba types read-only arrays
    # apart: writable copies compiled ABA, RNEA, ... a second time, 10 s on a cold start).
    Js = np.stack([compiled(r).J for r in robots])
    Gs = np.stack([compiled(r).G for r in robots])
    Js.setflags(write=False)
    Gs.setflags(write=False)
    flags = (ARMATURE if armature else 0) | (FRICTION if friction else 0)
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
    # (R, n): row r the limits of plant r (one robot, or each of a stack its own)
    lower = np.array([np.full(n, -np.inf) if joint_limits == "ignore" else r.lower
                      for r in robots])
    upper = np.array([np.full(n, np.inf) if joint_limits == "ignore" else r.upper
                      for r in robots])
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
            c(tau_ff), c(tmax), c(lower), c(upper), LIMIT_CODES[joint_limits])
    tc = c(t)
    from kinedyn.control import _codegen

    clamp = joint_limits == "clamp"
    if codegen == "auto":
        codegen = len(robots) == 1 and (B * (T - 1) * nsub >= AUTO_CODEGEN_STEPS
                                        or _codegen.simulate_kernel_is_compiled(
                                            Js[0], Gs[0], flags, Jc, Gc, ctrl, clamp))
    if codegen:
        loop = _codegen.simulate_kernel(Js[0], Gs[0], flags, Jc, Gc, ctrl, clamp)
    else:
        loop = _codegen.law_kernel(ctrl, clamp)
    # A long run is cut into chunks of about CHUNK_STEPS steps (at least 16 outputs, so
    # that a big batch's per-chunk scratch stays small), for the progress bar and for
    # Ctrl-C; the state carries over, bit for bit.
    per = max(16, CHUNK_STEPS // (B * nsub))
    if progress and B * T * nsub >= 20_000:  # a bar asked for moves in steps of 1 %
        per = min(per, max(1, -(-T // 100)))
    bounds = list(range(0, T, per)) + [T]
    bar = _bar(progress, T, f"simulate ({method}, {B} run{'s' * (B > 1)})", "sample") \
        if len(bounds) > 2 else None
    done = T
    with _Interrupt() as stop:
        for k0, k1 in zip(bounds[:-1], bounds[1:]):
            parallel_rows(loop, (Jc, Gc, Js, Gs, q_state, qd_state, z_state, tc, nsub,
                                 meth, flags, ctrl, *args, int(k0), int(k1), oq, oqd,
                                 oqdd, otau, oz, oE, oV, oVd, status, t_stop), B,
                          min_rows=1)
            if bar is not None:
                bar.update(int(k1 - k0))
            if stop.hit and k1 < T:
                done = k1
                break
    if bar is not None:
        bar.close()
    if done < T:  # interrupted: the outputs up to done - 1 are recorded
        running = status == 0
        status[running] = INTERRUPTED
        t_stop[running] = t[done - 1]
    has_v = ctrl != NONE
    h, rho = stability if stability is not None else (float(np.max(np.diff(t))) / nsub, np.nan)
    if ctrl == NONE or controller is None:
        torque = _torque_fn(None, None, tau_ff)
    else:
        torque = _torque_fn(controller, None, tau_ff)
    notes = {}
    for b in np.flatnonzero(status == 0):  # a finite run may still have blown up
        r = robots[b if len(robots) > 1 else 0]
        note = _blowup(r, torque, t, oq[b], oqd[b], oz[b], oE[b], oV[b] if has_v else None,
                       h, method, friction, armature)
        if note is not None:
            status[b] = BLEW_UP
            notes[b] = note
    results = []
    for b in range(B):
        results.append(notes[b] if b in notes else _message(
            robots[b if len(robots) > 1 else 0], int(status[b]), float(t_stop[b]),
            q_state[b], _step_note(h, rho, method), float(t[-1])))
    ok = status == 0
    if batch:
        message = (f"all {B} simulations reached t = {t[-1]:g} s" if ok.all() else
                   f"{(~ok).sum()} of {B} simulations failed; first: "
                   f"{results[int(np.argmin(ok))]}")
        return SimulationResult(t, oq, oqd, oqdd, otau, oE, oV if has_v else None,
                                oVd if has_v else None, oz if z0.size else None, ok, message,
                                method, t_stop, codegen=bool(codegen))
    return SimulationResult(t, oq[0], oqd[0], oqdd[0], otau[0], oE[0],
                            oV[0] if has_v else None, oVd[0] if has_v else None,
                            oz[0] if z0.size else None, bool(ok[0]), results[0], method,
                            float(t_stop[0]), codegen=bool(codegen))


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
