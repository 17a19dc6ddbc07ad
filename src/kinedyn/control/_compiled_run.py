"""The compiled fixed-step loop, driven from Python: the robots, controller and reference
packed for :func:`kinedyn.control._kernels.simulate_rows` (or for the loop generated for one
robot and law, :mod:`kinedyn.control._codegen`), run in chunks over threads with a progress
bar and Ctrl-C, its statuses turned into results."""
from __future__ import annotations

import signal
import threading

import numpy as np

from kinedyn.control._common import (BLEW_UP, INTERRUPTED, _bar, _blowup, _message, _step_note,
                                     _torque_fn)
from kinedyn.control._kernels import CLAMP_AT_LIMITS, IGNORE_LIMITS, NONE, STOP_AT_LIMITS
from kinedyn.control.result import SimulationResult


# The compiled loop's code of each limit mode.
LIMIT_CODES = {"ignore": IGNORE_LIMITS, "stop": STOP_AT_LIMITS, "clamp": CLAMP_AT_LIMITS}
# Steps of the compiled loop between two looks at the progress bar and at Ctrl-C.
CHUNK_STEPS = 200_000
# codegen="auto" generates code for a run of at least this many integrator steps (all runs
# of a batch together): about 10 s of compilation against ~5 us saved a step on a 6-DoF arm.
AUTO_CODEGEN_STEPS = 2_000_000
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
