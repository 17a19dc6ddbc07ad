"""Timing helpers shared by the benchmark modules. Timings live here, never in tests."""
from __future__ import annotations

import contextlib
import os


def best_us(fn, number: int | None = None, repeat: int = 5) -> float:
    """``kinedyn._selfbench.best_us`` (one timing loop for both), imported when first used:
    a module that needs only :func:`row` (``bench_versions``) runs without kinedyn."""
    from kinedyn._selfbench import best_us as best

    return best(fn, number, repeat)


def row(robot: str, algorithm: str, mode: str, kinedyn_us: float, anchor: str,
        anchor_us: float | None) -> dict:
    """One result row; ``ratio`` is kinedyn time / anchor time (below 1: kinedyn faster)."""
    ratio = None if anchor_us is None else kinedyn_us / anchor_us
    return {"robot": robot, "algorithm": algorithm, "mode": mode, "kinedyn_us": kinedyn_us,
            "anchor": anchor, "anchor_us": anchor_us, "ratio": ratio}


def erd_urdf(relpath: str) -> str:
    """Path of a URDF shipped by the ``example-robot-data`` package."""
    import kinedyn as kd

    return kd.models.example_robot_data(relpath)


def pin_model(path: str, robot):
    """Pinocchio's model of the URDF with the joints kinedyn locks (fingers) locked at 0,
    its joints in kinedyn's order (checked)."""
    import pinocchio as pin

    model = pin.buildModelFromUrdf(path)
    locked = [model.getJointId(nm) for nm in model.names[1:] if nm not in robot.joint_names]
    if locked:
        model = pin.buildReducedModel(model, locked, pin.neutral(model))
    assert list(model.names[1:]) == list(robot.joint_names) and model.nq == robot.n
    return model


def symmetric(M):
    """Pinocchio's upper-triangle ``crba`` (and ``computeMinverse``) as the full matrix."""
    import numpy as np

    return np.triu(M) + np.triu(M, 1).T


def pinocchio_cases(robots: dict, quick: bool):
    """For each ``name: URDF path`` of ``robots``: ``(name, robot, model, data, batch, Q, Qd,
    Qdd)``, the robot read by kinedyn and by Pinocchio (same joints) and ``batch`` random
    states ``(batch, n)`` (10^4, 10^3 with ``quick``), the same seed for every benchmark."""
    import numpy as np

    import kinedyn as kd

    batch = 1_000 if quick else 10_000
    rng = np.random.default_rng(0)
    for name, rel in robots.items():
        path = erd_urdf(rel)
        robot = kd.Robot.from_urdf(path)
        model = pin_model(path, robot)
        Q = rng.uniform(-np.pi, np.pi, (batch, robot.n))
        Qd, Qdd = rng.normal(size=(2, batch, robot.n))
        yield name, robot, model, model.createData(), batch, Q, Qd, Qdd


def alternate(fns: dict, rounds: int = 9, number: int = 3) -> dict:
    """Best-of-``rounds`` mean time of one call of each of ``fns`` (``label: fn``), in
    microseconds, measured in turn: each round times ``number`` calls of every function,
    one function after the other, so that a drift of the machine's load (other processes,
    clock) reaches them all alike. Each function is called once first (warm-up)."""
    import time

    for fn in fns.values():
        fn()
    best = dict.fromkeys(fns, float("inf"))
    for _ in range(rounds):
        for label, fn in fns.items():
            t0 = time.perf_counter()
            for _ in range(number):
                fn()
            best[label] = min(best[label], (time.perf_counter() - t0) / number)
    return {label: t * 1e6 for label, t in best.items()}


@contextlib.contextmanager
def threads(n: int):
    """kinedyn's batches on ``n`` threads inside the block (``KINEDYN_NUM_THREADS``, the
    public setting, read at each batched call)."""
    old = os.environ.get("KINEDYN_NUM_THREADS")
    os.environ["KINEDYN_NUM_THREADS"] = str(n)
    try:
        yield
    finally:
        if old is None:
            os.environ.pop("KINEDYN_NUM_THREADS", None)
        else:
            os.environ["KINEDYN_NUM_THREADS"] = old
