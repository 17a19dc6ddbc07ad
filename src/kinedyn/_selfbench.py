"""``kinedyn bench``: kinedyn's own timings on this machine (no anchors; the side-by-side
comparison with Pinocchio and the Robotics Toolbox is ``python benchmarks/run.py``)."""
from __future__ import annotations

import time
from typing import Callable, Iterator

import numpy as np

import kinedyn as kd


def best_us(fn: Callable[[], object], number: int | None = None, repeat: int = 5) -> float:
    """Best-of-``repeat`` mean time of one ``fn()`` call, in microseconds.

    ``number`` calls per repeat; by default enough for about 0.1 s. Warms up first
    (compilation, caches).
    """
    fn()
    if number is None:
        t0 = time.perf_counter()
        fn()
        one = max(time.perf_counter() - t0, 1e-7)
        number = max(1, min(200_000, int(0.1 / one)))
    best = float("inf")
    for _ in range(repeat):
        t0 = time.perf_counter()
        for _ in range(number):
            fn()
        best = min(best, (time.perf_counter() - t0) / number)
    return best * 1e6


def run(models: list[str], batch: int = 10_000) -> Iterator[str]:
    """Lines of a table: per-call and per-configuration (batched) times in microseconds."""
    yield f"{'model':<10} {'algorithm':<18} {'first call [s]':>14} {'per call [us]':>14} " \
          f"{'batched [us/config]':>20}"
    rng = np.random.default_rng(0)
    for name in models:
        robot = kd.models.load(name)
        q, qd, qdd = rng.uniform(-1, 1, (3, robot.n))
        Q = rng.uniform(-1, 1, (batch, robot.n))
        algos = {
            "fk": (lambda x: kd.fk(robot, x), q, Q),
            "jacobian": (lambda x: kd.jacobian(robot, x), q, Q),
        }
        if hasattr(kd, "rnea"):
            algos.update({
                "rnea": (lambda x: kd.rnea(robot, x, x, x), q, Q),
                "mass_matrix": (lambda x: kd.mass_matrix(robot, x), q, Q),
                "coriolis_matrix": (lambda x: kd.coriolis_matrix(robot, x, x), q, Q),
                "gravity_vector": (lambda x: kd.gravity_vector(robot, x), q, Q),
                "forward_dynamics": (lambda x: kd.forward_dynamics(robot, x, x, x), q, Q),
            })
        for algo, (fn, one, many) in algos.items():
            t0 = time.perf_counter()
            fn(one)
            first = time.perf_counter() - t0
            fn(many[:2])
            per_call = best_us(lambda: fn(one), 2000)
            per_config = best_us(lambda: fn(many), 3, repeat=3) / batch
            yield f"{name:<10} {algo:<18} {first:>14.3f} {per_call:>14.2f} {per_config:>20.3f}"
