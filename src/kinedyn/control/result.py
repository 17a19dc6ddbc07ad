"""What a simulation returns: :class:`SimulationResult` (and a batch of runs stacked into
one), and the warning that a fixed step beyond the stability limit raises."""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from kinedyn.errors import ArgumentError

__all__ = ["SimulationResult", "StepSizeWarning"]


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
def _referenced(controller, res: SimulationResult) -> SimulationResult:
    """``res`` with its built-in controller's reference (the plots draw it)."""
    from kinedyn.control.controllers import Controller

    if isinstance(controller, Controller):
        res.reference = controller.reference
        if hasattr(controller, "task_report"):  # the tool's reference, not a joint one
            res.reference = None
            res.task = controller.task_report(res.t, res.q, res.qd, res.tau)
    return res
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
