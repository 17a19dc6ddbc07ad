"""Derivatives of the dynamics: kinedyn against Pinocchio, side by side in one process.

ur5 and panda from the example-robot-data URDFs, read by both (the Panda's fingers, which
kinedyn locks, locked at zero in Pinocchio too):

- ``rnea_derivatives`` vs ``pin.computeRNEADerivatives`` (both give ``dtau/dq`` and
  ``dtau/dqd``; Pinocchio also ``dtau/dqdd = M``, upper triangle only);
- ``forward_dynamics_derivatives`` vs ``pin.computeABADerivatives`` (both give
  ``dqdd/dq``, ``dqdd/dqd`` and ``M^-1``, kinedyn's full, Pinocchio's upper triangle);
- ``gravity_jacobian`` vs ``pin.computeGeneralizedGravityDerivatives``;
- ``mass_matrix_inverse`` vs ``pin.computeMinverse`` (upper triangle).

Per call, and batched: one kinedyn call on 10^4 configurations against a Python loop of
Pinocchio calls over the same configurations (time per configuration), with kinedyn's threads
(``KINEDYN_NUM_THREADS``, default the cores) and with one. Every pair is checked to give the
same numbers before it is timed. Also the wrappers' overhead against their bare kernels
(through their compiled entry points, as the wrappers' fast path calls them).
"""
from __future__ import annotations

import os

import numpy as np

try:
    from benchmarks._timing import best_us, erd_urdf, pinocchio_cases, row, symmetric
    from benchmarks.bench_dynamics import ROBOTS
except ImportError:  # run as a script from benchmarks/
    from _timing import best_us, erd_urdf, pinocchio_cases, row, symmetric
    from bench_dynamics import ROBOTS

import kinedyn as kd
from kinedyn._call import entry
from kinedyn.compiled import compiled, workspace
from kinedyn.dynamics import _derivative_kernels as D
from kinedyn.dynamics.derivatives import (forward_dynamics_derivatives, gravity_jacobian,
                                          mass_matrix_inverse, rnea_derivatives)


def _same(ours, theirs, what):
    for a, b in zip(ours, theirs):
        assert np.allclose(a, b, rtol=1e-9, atol=1e-9), what


def pinocchio_rows(quick: bool) -> list[dict]:
    import pinocchio as pin

    rows = []
    for name, robot, model, data, batch, Q, Qd, Qdd in pinocchio_cases(ROBOTS, quick):
        q, qd, qdd = Q[0].copy(), Qd[0].copy(), Qdd[0].copy()
        algos = (
            ("rnea_derivatives", lambda a, b, c: rnea_derivatives(robot, a, b, c),
             lambda a, b, c: pin.computeRNEADerivatives(model, data, a, b, c),
             lambda r: r[:2]),
            ("fd_derivatives", lambda a, b, c: forward_dynamics_derivatives(robot, a, b, c),
             lambda a, b, c: pin.computeABADerivatives(model, data, a, b, c),
             lambda r: (r[0], r[1], symmetric(r[2]))),
            ("gravity_jacobian", lambda a, b, c: gravity_jacobian(robot, a),
             lambda a, b, c: pin.computeGeneralizedGravityDerivatives(model, data, a),
             lambda r: (r,)),
            ("mass_matrix_inverse", lambda a, b, c: mass_matrix_inverse(robot, a),
             lambda a, b, c: pin.computeMinverse(model, data, a),
             lambda r: (symmetric(r),)),
        )
        for algo, ours, theirs, pick in algos:
            got = ours(q, qd, qdd)
            ref = theirs(q, qd, qdd)
            ref = tuple(np.array(x) for x in ref) if isinstance(ref, tuple) else np.array(ref)
            _same(got if isinstance(got, tuple) else (got,), pick(ref), (name, algo))
            rows.append(row(name, algo, "per call", best_us(lambda: ours(q, qd, qdd)),
                            "pinocchio", best_us(lambda: theirs(q, qd, qdd))))

            def loop():
                for a, b, c in zip(Q, Qd, Qdd):
                    theirs(a, b, c)

            loop_us = best_us(loop, number=1, repeat=3) / batch
            rows.append(row(name, algo, f"batch {batch}",
                            best_us(lambda: ours(Q, Qd, Qdd), number=3) / batch,
                            "pinocchio loop", loop_us))
            # One thread against the (single-threaded) loop: the same share of a busy
            # machine for both, so this ratio moves less with other processes' load.
            rows.append(row(name, algo, "batch 1 thread", _one_thread(lambda: best_us(
                lambda: ours(Q, Qd, Qdd), number=3)) / batch, "pinocchio loop", loop_us))
    return rows


def _one_thread(fn):
    """``fn()`` with kinedyn's batches run in the calling thread alone."""
    old = os.environ.get("KINEDYN_NUM_THREADS")
    os.environ["KINEDYN_NUM_THREADS"] = "1"
    try:
        return fn()
    finally:
        if old is None:
            del os.environ["KINEDYN_NUM_THREADS"]
        else:
            os.environ["KINEDYN_NUM_THREADS"] = old


def overhead_rows() -> list[dict]:
    """Each wrapper against its bare kernel (same inputs, outputs preallocated)."""
    robot = kd.Robot.from_urdf(erd_urdf(ROBOTS["panda"]))
    c = compiled(robot)
    n = robot.n
    q, qd, qdd = np.random.default_rng(1).normal(size=(3, n))
    T2, T3, M = np.empty((2, n, n)), np.empty((3, n, n)), np.empty((n, n))
    ws = workspace(n)
    rnead = entry(D.rnea_derivatives_ws, c.J, c.G, q, qd, qdd, 0, T2, ws)
    abad = entry(D.forward_derivatives_ws, c.J, c.G, q, qd, qdd, 0, T3, ws)
    gravd = entry(D.gravity_jacobian_ws, c.J, c.G, q, 0, M, ws)
    minv = entry(D.mass_inverse_ws, c.J, c.G, q, 0, M, ws)
    pairs = (
        ("rnea_derivatives", lambda: rnea_derivatives(robot, q, qd, qdd),
         lambda: rnead(c.J, c.G, q, qd, qdd, 0, T2, ws)),
        ("fd_derivatives", lambda: forward_dynamics_derivatives(robot, q, qd, qdd),
         lambda: abad(c.J, c.G, q, qd, qdd, 0, T3, ws)),
        ("gravity_jacobian", lambda: gravity_jacobian(robot, q),
         lambda: gravd(c.J, c.G, q, 0, M, ws)),
        ("mass_matrix_inverse", lambda: mass_matrix_inverse(robot, q),
         lambda: minv(c.J, c.G, q, 0, M, ws)),
    )
    return [row("panda", f"{algo} bare kernel", "per call", best_us(bare), "kinedyn wrapper",
                best_us(wrapped)) for algo, wrapped, bare in pairs]


def run(quick: bool = False) -> list[dict]:
    return pinocchio_rows(quick) + overhead_rows()


if __name__ == "__main__":
    try:
        from benchmarks.run import print_table
    except ImportError:
        from run import print_table
    print_table(run())
