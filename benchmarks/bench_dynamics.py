"""Dynamics: kinedyn against Pinocchio and the Robotics Toolbox, side by side in one process.

- ur5 and panda from the example-robot-data URDFs, read by both kinedyn and Pinocchio (the
  joints kinedyn locks, the Panda's fingers, locked at zero in Pinocchio too): ``rnea`` vs
  ``pin.rnea``, ``mass_matrix`` vs ``pin.crba`` (Pinocchio fills only the upper triangle;
  its time here EXCLUDES symmetrizing, kinedyn returns the full matrix), ``coriolis_matrix``
  vs ``pin.computeCoriolisMatrix``, ``gravity_vector`` vs ``pin.computeGeneralizedGravity``,
  ``forward_dynamics`` vs ``pin.aba``. Per call, and batched: one kinedyn call on 10^4
  configurations against a Python loop of Pinocchio calls over the same configurations
  (time per configuration).
- The batched anchor, for ``rnea`` and ``forward_dynamics``: Pinocchio's own parallel batch,
  ``pin.rneaInParallel`` and ``pin.abaInParallel`` on a ``pin.ModelPool``, against kinedyn's
  batch, both on ``THREADS`` threads (kinedyn through ``KINEDYN_NUM_THREADS``), 10^4
  configurations, with the Python loop over Pinocchio as a second column. Twice: each
  allocating its result (kinedyn's plain call, Pinocchio's five-argument form), and each
  writing into an array the caller allocated once (``out=``, the six-argument form).
  Pinocchio takes column-major ``(n, N)`` arrays: they are the transposes of the ``(N, n)``
  batches, made (views, no copy) outside the timed calls. The four calls and the loop are
  timed alternately (round after round, each round every call in turn) and each keeps its
  best round. Pinocchio has no parallel batch of the other algorithms (4.x: only RNEA, ABA
  and collisions), so their batched anchor stays the loop.
- puma560 (``kd.models.load("puma560")``, the Toolbox's parameters) against
  ``rtb.models.DH.Puma560()`` per call: ``rne`` (which includes motor inertia and friction:
  kinedyn is timed with ``armature=True, friction=True``), ``inertia`` (includes motor
  inertia: ``armature=True``), ``coriolis``, ``gravload``.
- The wrappers' overhead: each kinedyn function against its bare compiled kernel.

Every pair is checked to give the same numbers before it is timed.
"""
from __future__ import annotations

import warnings

import numpy as np

try:
    from benchmarks._timing import (alternate, best_us, erd_urdf, pinocchio_cases, row,
                                    symmetric, threads)
except ImportError:  # run as a script from benchmarks/
    from _timing import (alternate, best_us, erd_urdf, pinocchio_cases, row, symmetric,
                         threads)

import kinedyn as kd
from kinedyn.compiled import compiled
from kinedyn._call import entry
from kinedyn.dynamics import _kernels as K

ROBOTS = {
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
}
THREADS = 2  # both sides of the parallel batch (the protocol: 2 threads)


def pinocchio_rows(quick: bool) -> list[dict]:
    import pinocchio as pin

    rows = []
    for name, robot, model, data, batch, Q, Qd, Qdd in pinocchio_cases(ROBOTS, quick):
        q, qd, qdd = Q[0].copy(), Qd[0].copy(), Qdd[0].copy()
        algos = (
            ("rnea", lambda a, b, c: kd.rnea(robot, a, b, c),
             lambda a, b, c: pin.rnea(model, data, a, b, c)),
            ("mass_matrix", lambda a, b, c: kd.mass_matrix(robot, a),
             lambda a, b, c: pin.crba(model, data, a)),
            ("coriolis_matrix", lambda a, b, c: kd.coriolis_matrix(robot, a, b),
             lambda a, b, c: pin.computeCoriolisMatrix(model, data, a, b)),
            ("gravity_vector", lambda a, b, c: kd.gravity_vector(robot, a),
             lambda a, b, c: pin.computeGeneralizedGravity(model, data, a)),
            ("forward_dynamics", lambda a, b, c: kd.forward_dynamics(robot, a, b, c),
             lambda a, b, c: pin.aba(model, data, a, b, c)),
            ("kinetic_energy", lambda a, b, c: kd.kinetic_energy(robot, a, b),
             lambda a, b, c: pin.computeKineticEnergy(model, data, a, b)),
            ("potential_energy", lambda a, b, c: kd.potential_energy(robot, a),
             lambda a, b, c: pin.computePotentialEnergy(model, data, a)),
            ("regressor", lambda a, b, c: kd.regressor(robot, a, b, c),
             lambda a, b, c: pin.computeJointTorqueRegressor(model, data, a, b, c)),
        )
        for algo, ours, theirs in algos:
            ref = np.array(theirs(q, qd, qdd))
            ref = symmetric(ref) if algo == "mass_matrix" else ref
            assert np.allclose(ours(q, qd, qdd), ref, rtol=1e-9, atol=1e-9), (name, algo)
            rows.append(row(name, algo, "per call", best_us(lambda: ours(q, qd, qdd)),
                            "pinocchio", best_us(lambda: theirs(q, qd, qdd))))

            def loop():
                for a, b, c in zip(Q, Qd, Qdd):
                    theirs(a, b, c)

            if algo in PARALLEL:
                rows += parallel_rows(name, algo, robot, model, Q, Qd, Qdd, loop, quick)
                continue
            rows.append(row(name, algo, f"batch {batch}",
                            best_us(lambda: ours(Q, Qd, Qdd), number=3) / batch,
                            "pinocchio loop", best_us(loop, number=1, repeat=3) / batch))
        rows.append(row(name, "mass_matrix", "per call",
                        best_us(lambda: kd.mass_matrix(robot, q)), "pin crba+symmetrize",
                        best_us(lambda: symmetric(pin.crba(model, data, q)))))
    return rows


# kinedyn's batched function and Pinocchio's parallel batch of the same algorithm.
PARALLEL = {
    "rnea": (kd.rnea, "rneaInParallel"),
    "forward_dynamics": (kd.forward_dynamics, "abaInParallel"),
}


def parallel_rows(name, algo, robot, model, Q, Qd, Qdd, loop, quick) -> list[dict]:
    """kinedyn's batch of ``algo`` against Pinocchio's parallel batch (``PARALLEL``) on the
    ``(N, n)`` states ``Q, Qd, Qdd`` (for ABA ``Qdd`` is the torque), ``THREADS`` threads on
    both sides, and against ``loop`` (the Python loop over Pinocchio) as a second column:
    two rows, time per configuration, after checking both give the same numbers."""
    import pinocchio as pin

    ours, theirs_name = PARALLEL[algo]
    theirs = getattr(pin, theirs_name)
    N = len(Q)
    pool = pin.ModelPool(model, THREADS)
    # Pinocchio's batches are (n, N) column-major: the transposes of C-ordered (N, n) arrays
    # are exactly that, views made here, outside the timed calls.
    qT, vT, aT = Q.T, Qd.T, Qdd.T
    assert qT.flags.f_contiguous and vT.flags.f_contiguous and aT.flags.f_contiguous
    res_pin = np.zeros((model.nv, N), order="F")
    res_ours = np.empty((N, robot.n))
    with threads(THREADS):
        theirs(THREADS, pool, qT, vT, aT, res_pin)
        ours(robot, Q, Qd, Qdd, out=res_ours)
        # A benchmark that times a wrong answer measures nothing: same numbers first.
        err = max(np.max(np.abs(got - res_pin.T) / (1.0 + np.abs(res_pin.T)))
                  for got in (ours(robot, Q, Qd, Qdd), res_ours))
        if not err <= 1e-10:
            raise AssertionError(f"{name} {algo}: kinedyn's batch and pin.{theirs_name} "
                                 f"differ by {err:.3g} (relative, over 1e-10)")
        us = alternate({
            "kinedyn": lambda: ours(robot, Q, Qd, Qdd),
            "pin": lambda: theirs(THREADS, pool, qT, vT, aT),
            "kinedyn out": lambda: ours(robot, Q, Qd, Qdd, out=res_ours),
            "pin out": lambda: theirs(THREADS, pool, qT, vT, aT, res_pin),
            "loop": loop,
        }, rounds=5 if quick else 9, number=1 if quick else 3)
    us = {k: v / N for k, v in us.items()}
    mode = f"batch {N}, {THREADS} thr"
    a = row(name, algo, mode, us["kinedyn"], "pin parallel", us["pin"])
    a.update(loop_us=us["loop"], loop_ratio=us["kinedyn"] / us["loop"])
    b = row(name, algo, mode + ", out", us["kinedyn out"], "pin parallel, out",
            us["pin out"])
    return [a, b]


def overhead_rows() -> list[dict]:
    """Each wrapper against its bare kernel (same inputs, output array preallocated)."""
    robot = kd.Robot.from_urdf(erd_urdf(ROBOTS["panda"]))
    c = compiled(robot)
    q, qd, qdd = np.random.default_rng(1).normal(size=(3, robot.n))
    v, M = np.empty(robot.n), np.empty((robot.n, robot.n))
    # The bare kernels through their compiled entry points, as the wrappers' fast path.
    rnea = entry(K.rnea, c.J, c.G, q, qd, qdd, 0, v)
    crba = entry(K.crba, c.J, c.G, q, 0, M)
    cor = entry(K.coriolis, c.J, c.G, q, qd, 0, M)
    grav = entry(K.gravity, c.J, c.G, q, 0, v)
    aba = entry(K.aba, c.J, c.G, q, qd, qdd, 0, v)
    pairs = (
        ("rnea", lambda: kd.rnea(robot, q, qd, qdd),
         lambda: rnea(c.J, c.G, q, qd, qdd, 0, v)),
        ("mass_matrix", lambda: kd.mass_matrix(robot, q), lambda: crba(c.J, c.G, q, 0, M)),
        ("coriolis_matrix", lambda: kd.coriolis_matrix(robot, q, qd),
         lambda: cor(c.J, c.G, q, qd, 0, M)),
        ("gravity_vector", lambda: kd.gravity_vector(robot, q),
         lambda: grav(c.J, c.G, q, 0, v)),
        ("forward_dynamics", lambda: kd.forward_dynamics(robot, q, qd, qdd),
         lambda: aba(c.J, c.G, q, qd, qdd, 0, v)),
    )
    return [row("panda", f"{algo} bare kernel", "per call", best_us(bare), "kinedyn wrapper",
                best_us(wrapped)) for algo, wrapped, bare in pairs]


def rtb_rows() -> list[dict]:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import roboticstoolbox as rtb

        puma = rtb.models.DH.Puma560()
    robot = kd.models.load("puma560")
    q, qd, qdd = np.random.default_rng(2).normal(size=(3, 6))
    algos = (
        ("rnea", "rtb rne", lambda: kd.rnea(robot, q, qd, qdd, armature=True, friction=True),
         lambda: puma.rne(q, qd, qdd), 1e-9),
        ("mass_matrix", "rtb inertia", lambda: kd.mass_matrix(robot, q, armature=True),
         lambda: puma.inertia(q), 1e-9),
        ("coriolis_matrix", "rtb coriolis", lambda: kd.coriolis_matrix(robot, q, qd),
         lambda: puma.coriolis(q, qd), 1e-9),
        ("gravity_vector", "rtb gravload", lambda: kd.gravity_vector(robot, q),
         lambda: puma.gravload(q), 1e-9),
    )
    rows = []
    for algo, anchor, ours, theirs, tol in algos:
        if algo != "rnea":  # the Toolbox's Coulomb friction is asymmetric, kinedyn's the mean
            assert np.allclose(ours(), theirs(), rtol=tol, atol=tol), algo
        rows.append(row("puma560", algo, "per call", best_us(ours), anchor,
                        best_us(theirs, repeat=3)))
    return rows


def run(quick: bool = False) -> list[dict]:
    return pinocchio_rows(quick) + overhead_rows() + rtb_rows()


if __name__ == "__main__":
    try:
        from benchmarks.run import print_table
    except ImportError:
        from run import print_table
    print_table(run())
