"""Simulation: kinedyn's compiled RK4 loop against the same RK4 loop in Python over Pinocchio.

puma560 (``kd.models.load("puma560")``) under PD + gravity compensation to a set point, 10 s
at 1 kHz (10 000 RK4 steps, 4 gravity + ABA evaluations each):

- kinedyn: ``simulate(..., method="rk4")``, the whole loop compiled (controller, ABA and the
  gravity kernel inside it), and with ``codegen=True``: the loop specialised to this robot
  and law, on ABA, gravity and energies generated as straight-line code;
- anchor: a Python RK4 loop calling ``pin.computeGeneralizedGravity`` and ``pin.aba`` on a
  Pinocchio model built from the same parameters (``tests/pin_oracle.py``), the controller
  in numpy.

Both runs are checked to end at the same state before they are timed. Then a batch of 1000
such simulations (random initial configurations, outputs at 100 Hz) in one call: time
per simulation. And the adaptive Slotine-Li law over 2 s, compiled, against the same RK4
steps in kinedyn's Python loop. The ratio column is kinedyn / anchor (below 1: kinedyn faster).
"""
from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

try:
    from benchmarks._timing import row
except ImportError:  # run as a script from benchmarks/
    from _timing import row

import kinedyn as kd
from kinedyn.control import PDGravity, simulate

T_END, RATE = 10.0, 1000


def _pin_rk4(model, data, q, qd, Kp, Kd, q_des, h, steps):
    import pinocchio as pin

    def acc(q, qd):
        tau = Kp * (q_des - q) - Kd * qd + pin.computeGeneralizedGravity(model, data, q)
        return pin.aba(model, data, q, qd, tau)

    for _ in range(steps):
        k1v = acc(q, qd)
        q2, v2 = q + 0.5 * h * qd, qd + 0.5 * h * k1v
        k2v = acc(q2, v2)
        q3, v3 = q + 0.5 * h * v2, qd + 0.5 * h * k2v
        k3v = acc(q3, v3)
        q4, v4 = q + h * v3, qd + h * k3v
        k4v = acc(q4, v4)
        q = q + h / 6 * (qd + 2 * v2 + 2 * v3 + v4)
        qd = qd + h / 6 * (k1v + 2 * k2v + 2 * k3v + k4v)
    return q, qd


def _floor(robot, steps: int, generated: bool = False) -> dict:
    """The floor under the compiled loop: 4 steps x (ABA, gravity) called from a bare numba
    RK4 loop, no controller, no recording [us a step], on the layer's kernels or on those
    generated for the robot. Only its cost matters: the positions advance by Euler (one
    line less than RK4's)."""
    import numba

    from kinedyn.compiled import compiled, workspace_size
    from kinedyn.dynamics import _kernels

    if generated:
        from kinedyn.control._codegen import dynamics_kernels

        c = compiled(robot)
        gen = dynamics_kernels(c.J, c.G)
        gen_aba, gen_gravity = gen.aba, gen.gravity

        @numba.njit
        def aba(J, G, q, qd, tau, flags, out, ws):
            return gen_aba(J, G, q, qd, tau, flags, out)

        @numba.njit
        def gravity(J, G, q, flags, out, ws):
            return gen_gravity(J, G, q, flags, out)
    else:
        aba, gravity = _kernels.aba_ws, _kernels.gravity_ws
    nws = workspace_size(robot.n)

    @numba.njit
    def rk4(J, G, q, qd, N, h, with_g):
        n = q.shape[0]
        ws = np.empty(nws)
        k1, k2, k3, k4 = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
        qa, va, g, tau = np.empty(n), np.empty(n), np.empty(n), np.zeros(n)
        for _ in range(N):
            for s in range(4):
                c = 0.0 if s == 0 else (0.5 if s < 3 else 1.0)
                kp = k1 if s == 1 else (k2 if s == 2 else k3)
                for i in range(n):
                    qa[i] = q[i] + c * h * qd[i]
                    va[i] = qd[i] + c * h * kp[i] if s > 0 else qd[i]
                if with_g:
                    gravity(J, G, qa, 0, g, ws)
                    for i in range(n):
                        tau[i] = g[i]
                aba(J, G, qa, va, tau, 0, k1 if s == 0 else (k2 if s == 1 else
                                                             (k3 if s == 2 else k4)), ws)
            for i in range(n):
                q[i] += h * qd[i]
                qd[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i])
        return q

    c = compiled(robot)
    out = {"robot": robot.name,
           "what": f"floor: bare RK4 loop{', generated kernels' if generated else ''}"}
    for key, wg in (("aba_us_per_step", False), ("aba_gravity_us_per_step", True)):
        rk4(c.J, c.G, np.zeros(robot.n), np.zeros(robot.n), 2, 1e-3, wg)
        best = float("inf")
        for _ in range(3):
            t0 = time.perf_counter()
            rk4(c.J, c.G, np.zeros(robot.n), np.zeros(robot.n), steps, 1e-3, wg)
            best = min(best, time.perf_counter() - t0)
        out[key] = best / steps * 1e6
    return out


def _rigid_pin_and_gains(robot, to_pinocchio):
    """Pinocchio's model and data of ``robot`` as rigid bodies, the diagonal of M at 0, and
    PD gains scaled by it (poles near -8 rad/s)."""
    model, _ = to_pinocchio(robot)
    # The rigid-body model on both sides: the oracle copies the joints' rotor inertias into
    # Pinocchio's armature, which pin.aba always includes (kinedyn only with armature=True).
    model.armature = np.zeros(robot.n)
    model.damping = np.zeros(robot.n)
    m = np.diag(kd.mass_matrix(robot, np.zeros(robot.n)))
    return model, model.createData(), m, m * 64.0, m * 16.0


def run(quick: bool = False) -> list[dict]:
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests"))
    from pin_oracle import to_pinocchio  # imports pinocchio: no anchor, no benchmark

    robot = kd.models.load("puma560")
    model, data, m, Kp, Kd = _rigid_pin_and_gains(robot, to_pinocchio)
    q_des = np.array([0.3, 0.6, -1.0, 0.2, 0.5, 0.1])
    ctl = PDGravity(robot, Kp, Kd, q_des)
    t_end = 1.0 if quick else T_END
    steps = int(t_end * RATE)
    t = np.linspace(0.0, t_end, steps + 1)
    q0, qd0 = np.zeros(robot.n), np.zeros(robot.n)

    def best_of(fn, repeat=3):
        fn()  # compile (or load the disk cache)
        best = float("inf")
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = fn()
            best = min(best, time.perf_counter() - t0)
        return best, out

    # (best of three on both sides)
    anchor, (qp, qdp) = best_of(lambda: _pin_rk4(model, data, q0.copy(), qd0.copy(), Kp, Kd,
                                                 q_des, 1.0 / RATE, steps), repeat=2)
    rows = []
    # Output at every step, and the same 1 kHz steps recording (state, energy, V) at 100 Hz.
    t100 = t[::10]
    for cg, label in ((False, ""), (True, ", codegen")):
        for tt, sub, mode in ((t, 1, "out 1 kHz"), (t100, 10, "out 100 Hz")):
            best, res = best_of(lambda: simulate(robot, q0, qd0, tt, ctl, method="rk4",
                                                 substeps=sub, codegen=cg))
            if not np.allclose(res.q[-1], qp, atol=1e-9) or not np.allclose(res.qd[-1], qdp,
                                                                            atol=1e-8):
                raise AssertionError(f"kinedyn and Pinocchio RK4 disagree: {res.q[-1]} vs {qp}")
            rows.append(row("puma560", f"RK4 PD+g {t_end:g} s @1kHz{label}", mode, best * 1e6,
                            "pinocchio", anchor * 1e6))

    # The adaptive law (regressor, update, estimate integrated with the state) compiled,
    # against the same steps in kinedyn's Python loop (what ran it before it was compiled).
    from kinedyn import trajectory
    from kinedyn.control import SlotineLi
    sim_module = sys.modules["kinedyn.control.simulate"]
    theta0 = robot.inertial_parameters() * 1.3
    sl = SlotineLi(robot, 6.0, 8 * m, 2.0 * (np.abs(theta0) + 1e-3),
                   trajectory.quintic(q0, q_des, 1.0), theta0)
    t_sl = t100[:int((len(t100) - 1) * (0.1 if quick else 0.2)) + 1]  # 2 s (1 s quick)
    simulate(robot, q0, qd0, t_sl[:3], sl, method="rk4", substeps=10)
    best_sl = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        a = simulate(robot, q0, qd0, t_sl, sl, method="rk4", substeps=10)
        best_sl = min(best_sl, time.perf_counter() - t0)
    t0 = time.perf_counter()
    b = sim_module._python_run(robot, q0, qd0, t_sl, sl, None, np.zeros(robot.n), "rk4", 1e-8,
                               1e-10, 10, False, False, "ignore", False)
    python_sl = time.perf_counter() - t0
    assert np.allclose(a.theta_hat, b.theta_hat, rtol=1e-9, atol=1e-9)
    rows.append(row("puma560", f"RK4 Slotine-Li {t_sl[-1]:g} s @1kHz", "out 100 Hz",
                    best_sl * 1e6, "kinedyn Python loop", python_sl * 1e6))

    # The other laws: the loop specialised to each (codegen) against the generic loop.
    from kinedyn.control import ComputedTorque, PDPlus
    ref = trajectory.quintic(q0, q_des, 1.0)
    for name, law in (("computed torque", ComputedTorque(robot, 64.0, 16.0, ref)),
                      ("PD+", PDPlus(robot, Kp, Kd, ref)), ("Slotine-Li", sl)):
        times = []
        for cg in (False, True):
            best, res = best_of(lambda: simulate(robot, q0, qd0, t_sl, law, method="rk4",
                                                 substeps=10, codegen=cg))
            times.append((best, res))
        np.testing.assert_allclose(times[1][1].q, times[0][1].q, rtol=1e-9, atol=1e-9)
        rows.append(row("puma560", f"RK4 {name} {t_sl[-1]:g} s @1kHz, codegen", "out 100 Hz",
                        times[1][0] * 1e6, "kinedyn generic loop", times[0][0] * 1e6))

    B = 100 if quick else 1000
    rng = np.random.default_rng(0)
    Q0 = q_des + rng.uniform(-0.5, 0.5, (B, robot.n))
    for cg, label in ((False, ""), (True, ", codegen")):
        simulate(robot, Q0[:2], np.zeros((2, robot.n)), t[:3], ctl, method="rk4", substeps=10,
                 codegen=cg)
        t0 = time.perf_counter()
        batch = simulate(robot, Q0, np.zeros((B, robot.n)), t100, ctl, method="rk4",
                         substeps=10, codegen=cg)
        dt = time.perf_counter() - t0
        assert batch.success.all()
        rows.append(row("puma560", f"RK4 PD+g x{B} batch{label}", "per sim", dt / B * 1e6,
                        "pinocchio", anchor * 1e6))
        rows.append({"robot": "puma560", "what": f"batch of {B}{label}", "total_s": dt,
                     "sims_per_s": B / dt, "steps_per_s": B * steps / dt})
    rows.append(_floor(robot, steps))
    rows.append(_floor(robot, steps, generated=True))
    rows += _default_call("ur5", to_pinocchio)
    return rows


def _default_call(name: str, to_pinocchio) -> list[dict]:
    """The default ``kd.simulate`` (no codegen flag: ``"auto"``) of ``name`` under PD +
    gravity, 2 s at 1 kHz, RK4, warm (its generated loop compiled by an earlier run, as
    after a first long run or ``codegen=True``), and cold in this process for the generic
    loop, against the Python RK4 loop over Pinocchio."""
    robot = kd.models.load(name)
    model, data, m, Kp, Kd = _rigid_pin_and_gains(robot, to_pinocchio)
    q_des = np.linspace(0.3, -0.3, robot.n)
    ctl = PDGravity(robot, Kp, Kd, q_des)
    t = np.linspace(0.0, 2.0, 2001)
    q0, qd0 = np.zeros(robot.n), np.zeros(robot.n)

    def best(fn, repeat=5):
        fn()
        times = []
        for _ in range(repeat):
            t0 = time.perf_counter()
            out = fn()
            times.append(time.perf_counter() - t0)
        return min(times), out

    anchor, (qp, _) = best(lambda: _pin_rk4(model, data, q0.copy(), qd0.copy(), Kp, Kd,
                                            q_des, 1e-3, 2000), repeat=2)
    rows = []
    generic, res = best(lambda: simulate(robot, q0, qd0, t, ctl, method="rk4", codegen=False))
    rows.append(row(name, "RK4 PD+g 2 s @1kHz, generic loop", "out 1 kHz", generic * 1e6,
                    "pinocchio", anchor * 1e6))
    simulate(robot, q0, qd0, t, ctl, method="rk4", codegen=True)  # compiled (or loaded)
    default, res = best(lambda: simulate(robot, q0, qd0, t, ctl, method="rk4"))
    assert res.codegen and np.allclose(res.q[-1], qp, atol=1e-9)
    rows.append(row(name, "RK4 PD+g 2 s @1kHz, default (auto), warm", "out 1 kHz",
                    default * 1e6, "pinocchio", anchor * 1e6))
    return rows


if __name__ == "__main__":
    for r in run(quick="--quick" in sys.argv):
        print(r)
