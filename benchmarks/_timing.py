"""Timing helpers shared by the benchmark modules. Timings live here, never in tests."""
from __future__ import annotations

import kinedyn as kd
from kinedyn._selfbench import best_us  # noqa: F401  (one timing loop for both)


def row(robot: str, algorithm: str, mode: str, kinedyn_us: float, anchor: str,
        anchor_us: float | None) -> dict:
    """One result row; ``ratio`` is kinedyn time / anchor time (below 1: kinedyn faster)."""
    ratio = None if anchor_us is None else kinedyn_us / anchor_us
    return {"robot": robot, "algorithm": algorithm, "mode": mode, "kinedyn_us": kinedyn_us,
            "anchor": anchor, "anchor_us": anchor_us, "ratio": ratio}


def erd_urdf(relpath: str) -> str:
    """Path of a URDF shipped by the ``example-robot-data`` package."""
    return kd.models.example_robot_data(relpath)
