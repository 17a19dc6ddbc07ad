"""Structural facts about a robot that both inverse-kinematics solvers need (cached)."""
from __future__ import annotations

import numpy as np

from kinedyn.errors import ShapeError
from kinedyn.model._memo import memo

PLANAR_TOL = 1e-9  # [-]: how far from base z a joint axis may point and still be "along" it


def beyond_boundary(distance: float) -> str:
    """The words for an unreachable target's distance [m] from the workspace boundary: one
    phrase for :func:`~kinedyn.ik` (its best position error) and :func:`~kinedyn.ik_analytic`
    (``UnreachableError.distance``), so that both say the same number the same way."""
    return f"{distance:.3g} m from the workspace boundary"


def is_planar_xy(robot) -> bool:
    """True when the arm moves in the base x-y plane: every revolute axis parallel to base z
    and every prismatic axis perpendicular to it (at ``q = 0``, which is enough: rotations
    about z keep both properties), so that a 2-D target ``(x, y)`` makes sense."""
    return memo(robot, "planar_xy", lambda: _planar_xy(robot))


def _planar_xy(robot) -> bool:
    X = np.eye(4)
    planar = True
    for j in robot.joints:
        X = X @ j.origin
        a = X[:3, :3] @ np.asarray(j.axis, dtype=float)
        if j.kind == "helical":  # its turn and slide cannot both stay in a plane
            planar = False
        elif j.kind == "revolute":
            planar &= bool(np.linalg.norm(np.cross(a, [0.0, 0.0, 1.0])) < PLANAR_TOL)
        else:
            planar &= bool(abs(a[2]) < PLANAR_TOL)
    return planar


def require_planar_xy(robot, shape, expected: str) -> None:
    """Raise the ShapeError for a 2-D target given to an arm that is not planar in x-y."""
    if not is_planar_xy(robot):
        raise ShapeError("target", expected, shape,
                         f"a 2-D target (x, y) needs a planar arm moving in the base x-y "
                         f"plane, and {robot.name!r} is not one")


# -- closed-form inverse kinematics: which solved structure an arm has ----------------------

PARALLEL_TOL = 1e-9  # [-]: |d_i x d_j| below this: the axes are parallel
MEET_TOL = 1e-9      # [m] (times 1 + size): lines this close to a common point meet there


def _lines(robot):
    """World directions ``(n, 3)``, points ``(n, 3)`` of the joint axes and link poses
    ``(n, 4, 4)`` at ``q = 0``."""
    from kinedyn.kinematics.forward import link_poses

    X = link_poses(robot, np.zeros(robot.n))[1:]
    d = np.einsum("kij,kj->ki", X[:, :3, :3], np.array([j.axis for j in robot.joints]))
    p = np.einsum("kij,kj->ki", X[:, :3, :3], np.array([j.point for j in robot.joints]))
    return d, p + X[:, :3, 3], X


def _meet(d, p, idx, size):
    """The point where the lines ``idx`` meet (least squares), or None."""
    A, b = np.zeros((3, 3)), np.zeros(3)
    for i in idx:
        P = np.eye(3) - np.outer(d[i], d[i])
        A += P
        b += P @ p[i]
    if np.linalg.cond(A) > 1e8:
        return None
    x = np.linalg.solve(A, b)
    for i in idx:
        r = x - p[i]
        if np.linalg.norm(r - (r @ d[i]) * d[i]) > MEET_TOL * (1.0 + size):
            return None
    return x


def closed_form(robot) -> dict:
    """The closed-form structure of ``robot`` (cached), read off its joint axes at ``q = 0``
    (so URDF and DH models are treated alike): ``{"kind": "planar2r" | "planar3r" |
    "spherical" | "ur", "size": [m], "d", "p": (n, 3) axes, "X": (n, 4, 4) link poses,
    "P": the wrist point [m] (six axes)}``.

    Raises ModelError (saying why) when the robot has none.
    """
    return memo(robot, "closed_form", lambda: _closed_form(robot))


def _closed_form(robot) -> dict:
    from kinedyn.errors import ModelError
    from kinedyn.kinematics.forward import fk

    if robot.is_symbolic:
        raise ModelError(f"robot {robot.name!r} has symbolic parameters; ik_analytic needs "
                         "numbers", robot.name)
    n = robot.n
    kind, why = None, None
    if not robot.all_revolute:
        why = (f"it has {' and '.join(sorted(set(robot.kinds) - {'revolute'}))} joints "
               "(only all-revolute arms are covered)")
    elif any(j.gear != 1.0 for j in robot.joints):
        why = "it has geared joints (the solvers' angles are the joints' own, not q)"
    else:
        d, p, X = _lines(robot)
        size = float(np.max(np.abs(X[:, :3, 3]))) + float(np.linalg.norm(fk(robot,
                                                                             np.zeros(n))[:3, 3]))
        par = lambda i, j: np.linalg.norm(np.cross(d[i], d[j])) < PARALLEL_TOL  # noqa: E731
        P = None
        if n == 2 and par(0, 1):
            kind = "planar2r"
        elif n == 3 and par(0, 1) and par(1, 2):
            kind = "planar3r"
        elif n == 6 and par(1, 2) and not par(0, 1) and not par(3, 4) and not par(4, 5):
            P = _meet(d, p, (3, 4, 5), size)
            if P is not None:
                kind = "spherical"
            elif par(2, 3):
                P = _meet(d, p, (4, 5), size)
                if P is not None:
                    kind = "ur"
        if kind is None:
            why = ("its joint axes match no solved structure (planar 2R or 3R with parallel "
                   "axes; six joints with a spherical wrist and axes 2, 3 parallel; or the "
                   "UR layout with axes 2, 3, 4 parallel and axes 5, 6 meeting)")
    if why is not None:
        raise ModelError(f"robot {robot.name!r} has no closed-form inverse kinematics in "
                         f"kinedyn: {why}; use kd.ik (numerical) instead", robot.name)
    return {"kind": kind, "size": size, "d": d, "p": p, "X": X, "P": P}
