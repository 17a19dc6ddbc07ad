"""Timing helpers shared by the benchmark modules. Timings live here, never in tests."""
from __future__ import annotations

import time
from pathlib import Path
from typing import Callable

def best_us(fn: Callable[[], object], number: int | None = None, repeat: int = 5) -> float:
    """Best-of-``repeat`` mean time of one ``fn()`` call, in microseconds.

    ``number`` calls per repeat; by default enough for about 0.1 s.
    """
    fn()  # warm up (compilation, caches)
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


def row(robot: str, algorithm: str, mode: str, kinedyn_us: float, anchor: str,
        anchor_us: float | None) -> dict:
    """One result row; ``ratio`` is kinedyn time / anchor time (below 1: kinedyn faster)."""
    ratio = None if anchor_us is None else kinedyn_us / anchor_us
    return {"robot": robot, "algorithm": algorithm, "mode": mode, "kinedyn_us": kinedyn_us,
            "anchor": anchor, "anchor_us": anchor_us, "ratio": ratio}


def erd_urdf(relpath: str) -> str:
    """Path of a URDF shipped by the ``example-robot-data`` package, e.g.
    ``"ur_description/urdf/ur5_robot.urdf"`` (it installs under ``cmeel.prefix``)."""
    import site
    import sysconfig

    for sp in [sysconfig.get_paths()["purelib"], *site.getsitepackages()]:
        p = Path(sp) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / relpath
        if p.exists():
            return str(p)
    raise FileNotFoundError(f"{relpath} (is example-robot-data installed?)")
