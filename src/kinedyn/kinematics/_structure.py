"""Structural facts about a robot that both inverse-kinematics solvers need (cached)."""
from __future__ import annotations

import numpy as np

from kinedyn.errors import ShapeError

PLANAR_TOL = 1e-9  # [-]: how far from base z a joint axis may point and still be "along" it


def is_planar_xy(robot) -> bool:
    """True when the arm moves in the base x-y plane: every revolute axis parallel to base z
    and every prismatic axis perpendicular to it (at ``q = 0``, which is enough: rotations
    about z keep both properties), so that a 2-D target ``(x, y)`` makes sense."""
    planar = robot._cache.get("planar_xy")
    if planar is None:
        X = np.eye(4)
        planar = True
        for j in robot.joints:
            X = X @ j.origin
            a = X[:3, :3] @ np.asarray(j.axis, dtype=float)
            if j.kind == "revolute":
                planar &= bool(np.linalg.norm(np.cross(a, [0.0, 0.0, 1.0])) < PLANAR_TOL)
            else:
                planar &= bool(abs(a[2]) < PLANAR_TOL)
        robot._cache["planar_xy"] = planar
    return planar


def require_planar_xy(robot, shape, expected: str) -> None:
    """Raise the ShapeError for a 2-D target given to an arm that is not planar in x-y."""
    if not is_planar_xy(robot):
        raise ShapeError("target", expected, shape,
                         f"a 2-D target (x, y) needs a planar arm moving in the base x-y "
                         f"plane, and {robot.name!r} is not one")
