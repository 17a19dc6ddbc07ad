"""The ``kinedyn tour`` section of the control floor: the planar arm under PD + gravity."""
from __future__ import annotations

import os
import time

import numpy as np

FIGURE = "pd_gravity_planar2r.png"


def demo():
    """``(robot, controller, result)``: SPEC.md's planar arm from hanging at rest to
    ``q* = (pi/4, pi/6)`` under PD + gravity, 4 s of compiled RK4 at 1 kHz."""
    import kinedyn as kd
    from kinedyn.control import PDGravity, simulate

    arm = kd.models.planar2r(l1=1.0, l2=0.8, lc1=0.5, lc2=0.4, m1=2.0, m2=1.5, I1=0.2, I2=0.1)
    ctl = PDGravity(arm, Kp=[120.0, 60.0], Kd=[25.0, 10.0], q_des=[np.pi / 4, np.pi / 6])
    t = np.linspace(0.0, 4.0, 4001)
    res = simulate(arm, [-np.pi / 2, 0.0], [0.0, 0.0], t, ctl, method="rk4")
    return arm, ctl, res


def tour_section(figure_dir: str | None = None) -> str:
    """Text of the section; writes its figure into ``figure_dir`` (default: the current
    directory) when matplotlib is installed, and says where."""
    t0 = time.perf_counter()
    arm, ctl, res = demo()
    dt = time.perf_counter() - t0
    import kinedyn as kd

    V, t = res.V, res.t
    # dV/dt recomputed from the dynamics, without the proof's formula:
    # qd^T M qdd + 1/2 qd^T Mdot qd - qd^T Kp e, with Mdot by central differences of M.
    q, qd, h = res.q, res.qd, 1e-6
    Md = (kd.mass_matrix(arm, q + h * qd) - kd.mass_matrix(arm, q - h * qd)) / (2 * h)
    direct = (np.einsum("ti,tij,tj->t", qd, kd.mass_matrix(arm, q), res.qdd)
              + 0.5 * np.einsum("ti,tij,tj->t", qd, Md, qd)
              - np.einsum("ti,ij,tj->t", qd, ctl.Kp, ctl.q_des - q))
    rows = [f"    t = {t[k]:4.1f} s   V = {V[k]:12.6e}   error |q* - q| = "
            f"{np.linalg.norm(ctl.q_des - res.q[k]):.3e} rad"
            for k in (0, 250, 500, 1000, 2000, 4000)]
    lines = [
        "== Control: the planar arm under PD + gravity (kd.control) " + "=" * 16,
        "tau = Kp (q* - q) - Kd qd + g(q), Kp = diag(120, 60), Kd = diag(25, 10), from hanging",
        "at rest q0 = (-pi/2, 0) to q* = (pi/4, pi/6); 4 s of compiled RK4 at 1 kHz "
        f"({dt:.2f} s, with the compilation on a first run).",
        "Lyapunov function V = 1/2 qd^T M(q) qd + 1/2 e^T Kp e, and Vdot = -qd^T Kd qd by the "
        "skew-symmetry of Mdot - 2C:",
        *rows,
        f"  V never increases: largest step-to-step change {np.max(np.diff(V)):.2e}",
        f"  Vdot = -qd^T Kd qd (proof) vs dV/dt from M, Mdot and qdd: largest gap "
        f"{np.max(np.abs(direct - res.Vdot)):.2e} (|Vdot| up to {np.max(np.abs(res.Vdot)):.3g})",
        f"  final q = {np.round(res.q[-1], 8).tolist()}, final error "
        f"{np.linalg.norm(ctl.q_des - res.q[-1]):.2e} rad",
    ]
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        lines.append("  (install kinedyn[plot] for the figure of this run)")
        return "\n".join(lines)
    from kinedyn import plot

    path = os.path.join(figure_dir or os.getcwd(), FIGURE)
    fig = plot.summary(arm, res, title="planar2r under PD + gravity: V(t) never increases")
    fig.savefig(path, dpi=110)
    lines.append(f"  figure (q, tau, V and the arm) written to {path}")
    return "\n".join(lines)
