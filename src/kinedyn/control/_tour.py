"""The ``kinedyn tour`` section of the control floor: the planar arm under PD + gravity.

The section's figure is drawn by the caller (:mod:`kinedyn.tour` passes one made with
:mod:`kinedyn.plot`): the control floor does not import the plot floor, which imports it.
"""
from __future__ import annotations

import os
import time
from typing import Callable

import numpy as np

from kinedyn.control.controllers import PDGravity
from kinedyn.control.simulate import simulate
from kinedyn.dynamics import mass_matrix
from kinedyn.models import planar2r

FIGURE = "pd_gravity_planar2r.png"


def demo():
    """``(robot, controller, result)``: SPEC.md's planar arm from hanging at rest to
    ``q* = (pi/4, pi/6)`` under PD + gravity, 4 s of compiled RK4 at 1 kHz."""
    arm = planar2r(l1=1.0, l2=0.8, lc1=0.5, lc2=0.4, m1=2.0, m2=1.5, I1=0.2, I2=0.1)
    ctl = PDGravity(arm, Kp=[120.0, 60.0], Kd=[25.0, 10.0], q_des=[np.pi / 4, np.pi / 6])
    t = np.linspace(0.0, 4.0, 4001)
    res = simulate(arm, [-np.pi / 2, 0.0], [0.0, 0.0], t, ctl, method="rk4")
    return arm, ctl, res


def tour_section(figure_dir: str | None = None,
                 draw: Callable[..., None] | None = None) -> str:
    """Text of the section. With ``draw``, its figure too: ``draw(robot, result, path)``
    writes the figure of the run to ``path`` (:data:`FIGURE` in ``figure_dir``, default the
    current directory) and the text says where; a ``draw`` raising ImportError (no
    matplotlib) is reported as such."""
    t0 = time.perf_counter()
    arm, ctl, res = demo()
    dt = time.perf_counter() - t0

    V, t = res.V, res.t
    # dV/dt recomputed from the dynamics, without the proof's formula:
    # qd^T M qdd + 1/2 qd^T Mdot qd - qd^T Kp e, with Mdot by central differences of M.
    q, qd, h = res.q, res.qd, 1e-6
    Md = (mass_matrix(arm, q + h * qd) - mass_matrix(arm, q - h * qd)) / (2 * h)
    direct = (np.einsum("ti,tij,tj->t", qd, mass_matrix(arm, q), res.qdd)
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
    if draw is not None:
        path = os.path.join(figure_dir or os.getcwd(), FIGURE)
        try:
            draw(arm, res, path)
        except ImportError:
            lines.append("  (install kinedyn[plot] for the figure of this run)")
        else:
            lines.append(f"  figure (q, tau, V and the arm) written to {path}")
    return "\n".join(lines)
