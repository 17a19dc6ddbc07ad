"""What the viewer draws: a :class:`Scene` built from a robot, with no viewer in it.

A scene is a list of :class:`~kinedyn.view.meshes.Visual` shapes, each rigidly attached to a
frame of :func:`kinedyn.link_poses` (0 the base, ``i + 1`` link ``i``), plus what changes with
``q``: the link frames, the centre of mass, and the tool path of a motion. The viewer and the
HTML export only place those shapes at ``link_poses(robot, q)[frame] @ X_FV``
(:meth:`Scene.visual_poses`), so what they show is fk by construction, and the tests check
it through the viewer's own nodes.

Where the shapes come from:

- a robot read from a URDF (``kd.Robot.from_urdf``; ``robot.source`` is the file): the
  URDF's ``<visual>`` meshes and primitives (:mod:`kinedyn.view.meshes`);
- the built-in ``ur5`` and ``panda`` (DH models of the arms that example-robot-data
  describes): that package's meshes, hung on the DH frames through fixed offsets that are
  computed at ``q = 0`` and checked at a second configuration (:data:`BUILTIN_URDF`);
- anything else (a DH robot, or ``meshes=None``): joint and link primitives, a cylinder
  along each revolute axis, a box on each prismatic one, rods between the joints.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Sequence

import numpy as np

from kinedyn.errors import ArgumentError, ModelError, ShapeError
from kinedyn.view.meshes import Geometry, Visual, urdf_visuals

__all__ = ["Scene", "Motion", "scene", "BUILTIN_URDF"]


def _ur5_base() -> np.ndarray:
    from kinedyn.models.ur5 import UR5_X_URDF_BASE  # the DH base in the URDF's base_link

    return np.linalg.inv(UR5_X_URDF_BASE)


#: Built-in models drawn with example-robot-data's meshes: name -> (URDF path in that
#: package, function giving the pose of the URDF's base link in the model's base frame).
BUILTIN_URDF: dict[str, tuple[str, Any]] = {
    "ur5": ("ur_description/urdf/ur5_robot.urdf", _ur5_base),
    "panda": ("panda_description/urdf/panda.urdf", lambda: np.eye(4)),
}

_JOINT_COLOR = (0.93, 0.55, 0.13)
_LINK_COLOR = (0.55, 0.62, 0.72)


@dataclass(frozen=True, eq=False)
class Motion:
    """Joint positions over time: what the time slider and the HTML animation play.

    Attributes:
        t: ``(T,)`` [s], increasing.
        q: ``(T, n)`` [rad or m].
    """

    t: np.ndarray
    q: np.ndarray


@dataclass(frozen=True, eq=False)
class Scene:
    """A robot and everything drawn with it.

    Attributes:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(n,)`` [rad or m] the configuration shown (a motion's first sample, if any).
        visuals: the shapes, each on a frame of ``link_poses`` (see the module docstring).
        frames: draw each link frame (axes of length :attr:`size` / 8).
        com: draw the centre of mass of each link and of the whole arm.
        path: ``(k, 3)`` [m] the tool path in the base frame, or None.
        motion: a :class:`Motion` to play, or None.
        meshes: where the shapes came from: ``"visual"`` or ``"collision"`` (a URDF's),
            or ``"primitives"``.
        size: [m] the arm's reach at ``q`` (sizes the frames, markers and camera).
        ground: draw a grid in the base's xy plane.
        problems: one line per shape that could not be drawn (a mesh file not found).
        success: True when every shape asked for is drawn.
        message: what was drawn, and what was not.
    """

    robot: Any
    q: np.ndarray
    visuals: tuple[Visual, ...]
    frames: bool = True
    com: bool = True
    path: np.ndarray | None = None
    motion: Motion | None = None
    meshes: str = "primitives"
    size: float = 1.0
    problems: tuple[str, ...] = ()
    success: bool = True
    message: str = ""
    ground: bool = True

    def frame_poses(self, q=None) -> np.ndarray:
        """``(n + 1, 4, 4)`` the base and link frames at ``q`` (default :attr:`q`)."""
        import kinedyn as kd

        return kd.link_poses(self.robot, self.q if q is None else q)

    def visual_poses(self, q=None) -> np.ndarray:
        """``(len(visuals), 4, 4)`` each shape's pose in the base frame at ``q``."""
        X = self.frame_poses(q)
        return np.array([X[v.frame] @ v.X_FV for v in self.visuals]).reshape(-1, 4, 4)

    def com_positions(self, q=None) -> tuple[np.ndarray, np.ndarray]:
        """``((n, 3), (3,))`` [m] each link's centre of mass and the arm's, base frame."""
        X = self.frame_poses(q)
        c = np.array([X[i + 1, :3, :3] @ np.asarray(lk.com, float) + X[i + 1, :3, 3]
                      for i, lk in enumerate(self.robot.links)])
        m = np.array([float(lk.mass) for lk in self.robot.links])
        total = (m @ c) / m.sum() if m.sum() > 0 else c.mean(axis=0)
        return c, total

    def to_html(self, file=None, **kwargs) -> str:
        """One self-contained HTML page of the scene, written to ``file`` if given (see
        :func:`kinedyn.view.to_html`)."""
        from kinedyn.view.export import record

        return record(self, file, **kwargs)

    def show(self, q=None, **kwargs):
        """The live viewer in the browser (see :func:`kinedyn.view.show`)."""
        from kinedyn.view.live import start

        return start(self, q, **kwargs)

    def _repr_html_(self) -> str:
        from kinedyn.view.export import iframe

        return iframe(self.to_html())

    def __repr__(self) -> str:
        return f"<kinedyn.view.Scene of {self.robot.name!r}: {self.message}>"


def _motion(robot, motion, fps: float) -> Motion | None:
    """A :class:`Motion` from a SimulationResult, a trajectory, or ``(t, q)``."""
    if motion is None:
        return None
    if hasattr(motion, "t") and hasattr(motion, "q") and not callable(motion):
        t, q = np.asarray(motion.t, float), np.asarray(motion.q, float)
    elif callable(motion) and hasattr(motion, "t0") and hasattr(motion, "t1"):
        t0, t1 = float(motion.t0), float(motion.t1)
        t = np.linspace(t0, t1, max(2, int(round((t1 - t0) * fps)) + 1))
        q = np.asarray(motion(t)[0], float)
    elif isinstance(motion, (tuple, list)) and len(motion) == 2:
        t, q = np.asarray(motion[0], float), np.asarray(motion[1], float)
    else:
        raise ArgumentError("motion", type(motion).__name__, "expected a SimulationResult, a "
                            "kinedyn.trajectory Trajectory or a pair (t, q)")
    if q.ndim == 3:
        raise ArgumentError("motion", q.shape, f"a batch of {q.shape[0]} runs; pass one: "
                            "(result.t, result.q[k])")
    if q.ndim != 2 or q.shape[1] != robot.n or t.shape != (q.shape[0],):
        raise ShapeError("motion", f"t (T,) and q (T, {robot.n})", (t.shape, q.shape))
    if len(t) < 1 or not (np.all(np.isfinite(t)) and np.all(np.isfinite(q))):
        raise ShapeError("motion", "finite samples", None, "a motion with no samples or "
                         "with NaN (a run that blew up: pass the part before it)")
    if np.any(np.diff(t) < 0):
        raise ArgumentError("motion", None, "times must not decrease")
    return Motion(t, q)


def _tool_path(robot, path, motion: Motion | None) -> np.ndarray | None:
    import kinedyn as kd

    if path is None or path is False:
        return None
    if path is True:
        if motion is None:
            raise ArgumentError("path", True, "path=True draws a motion's tool path; give "
                                "motion= too (or pass the path itself)")
        return kd.fk(robot, motion.q)[:, :3, 3]
    if hasattr(path, "q"):  # a SimulationResult or a Motion
        return kd.fk(robot, np.asarray(path.q, float))[..., :3, 3].reshape(-1, 3)
    p = np.asarray(path, float)
    if p.ndim == 2 and p.shape[1] == robot.n and robot.n != 3:
        return kd.fk(robot, p)[:, :3, 3]
    if p.ndim != 2 or p.shape[1] != 3:
        raise ShapeError("path", f"(k, 3) tool positions [m] or (k, {robot.n}) configurations",
                         p.shape)
    return p


def _reach(robot, q) -> float:
    import kinedyn as kd

    X = kd.link_poses(robot, q)
    pts = np.concatenate([X[:, :3, 3], kd.fk(robot, q)[None, :3, 3]])
    d = float(np.max(np.linalg.norm(pts - pts[0], axis=1)))
    return d if d > 1e-6 else 1.0


def _primitives(robot, size: float) -> list[Visual]:
    """A cylinder along each revolute axis, a box on each prismatic one, rods between."""
    r = 0.045 * size
    out: list[Visual] = []
    for i, j in enumerate(robot.joints):
        z = np.asarray(j.axis, float)
        z = z / np.linalg.norm(z)
        X = np.eye(4)
        X[:3, :3] = _frame_along(z)
        X[:3, 3] = np.asarray(j.point, float)
        if j.kind == "prismatic":
            g = Geometry("box", (1.6 * r, 1.6 * r, 3.0 * r), color=_JOINT_COLOR)
        else:
            g = Geometry("cylinder", (r, 3.0 * r), color=_JOINT_COLOR)
        out.append(Visual(f"joint{i}_{j.name}", i + 1, X, g, j.name))
        # the rod of link i: from its joint's axis point through the link frame's origin to
        # the next joint's axis point (at that joint's zero), or to the tool
        if i + 1 < robot.n:
            nxt = robot.joints[i + 1]
            end = (np.asarray(nxt.origin, float) @ np.append(nxt.point, 1.0))[:3]
        else:
            end = np.asarray(robot.tool, float)[:3, 3]
        pts = [np.asarray(j.point, float), np.zeros(3), end]
        for k, (a, b) in enumerate(zip(pts[:-1], pts[1:])):
            if np.linalg.norm(b - a) > 1e-9:
                out.append(Visual(f"link{i}_{robot.links[i].name}/rod{k}", i + 1,
                                  _segment(a, b), Geometry("cylinder", (0.55 * r,
                                                                        np.linalg.norm(b - a)),
                                                           color=_LINK_COLOR),
                                  robot.links[i].name))
    out.append(Visual("base", 0, np.diag([1.0, 1.0, 1.0, 1.0]) @ _translate(0, 0, -0.5 * r),
                      Geometry("cylinder", (2.2 * r, r), color=_LINK_COLOR), robot.base_name))
    return out


def _frame_along(z: np.ndarray) -> np.ndarray:
    """A rotation whose third column is the unit vector ``z``."""
    a = np.array([1.0, 0, 0]) if abs(z[0]) < 0.9 else np.array([0, 1.0, 0])
    x = np.cross(a, z)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def _segment(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """The pose of a z-aligned centred cylinder spanning ``a`` to ``b``."""
    X = np.eye(4)
    X[:3, :3] = _frame_along((b - a) / np.linalg.norm(b - a))
    X[:3, 3] = 0.5 * (a + b)
    return X


def _translate(x, y, z) -> np.ndarray:
    X = np.eye(4)
    X[:3, 3] = (x, y, z)
    return X


def _builtin_offsets(robot, urdf_robot, X_KU: np.ndarray) -> list[np.ndarray] | None:
    """Per link ``i``, the pose of the URDF's link frame in the model's link frame ``i``, when
    the two models move alike (checked at a second configuration); else None."""
    import kinedyn as kd

    if urdf_robot.n != robot.n:
        return None
    q0 = np.zeros(robot.n)
    L, U = kd.link_poses(robot, q0), kd.link_poses(urdf_robot, q0)
    C = [np.linalg.inv(L[i + 1]) @ X_KU @ U[i + 1] for i in range(robot.n)]
    q1 = np.linspace(0.3, -0.4, robot.n)
    L1, U1 = kd.link_poses(robot, q1), kd.link_poses(urdf_robot, q1)
    ok = all(np.allclose(L1[i + 1] @ C[i], X_KU @ U1[i + 1], atol=1e-6) for i in range(robot.n))
    return C if ok else None


def scene(robot, q=None, *, urdf=None, meshes: str | None = "visual", frames: bool = True,
          com: bool = True, path=None, motion=None, fps: float = 30.0,
          package_paths: Sequence[str] = (), ground: bool = True) -> Scene:
    """The :class:`Scene` of a robot: its meshes (or primitives), frames, centre of mass, path.

    Args:
        robot: a :class:`~kinedyn.Robot` or a built-in model's name.
        q: ``(n,)`` [rad or m] the configuration (default: the motion's first sample, or 0).
        urdf: the URDF file whose ``<visual>`` elements to draw; default ``robot.source``
            for a robot read from a URDF file, example-robot-data's file for the built-in
            ``ur5`` and ``panda``.
        meshes: ``"visual"`` (default), ``"collision"``, or None for joint and link
            primitives.
        frames: draw the link frames.
        com: draw each link's centre of mass (small red spheres) and the arm's (larger).
        path: the tool path: True for the motion's, ``(k, n)`` configurations, ``(k, 3)``
            positions [m], or a SimulationResult.
        motion: what to play: a ``SimulationResult``, a :mod:`kinedyn.trajectory`
            trajectory (sampled at ``fps``), or ``(t, q)`` with ``t`` ``(T,)``, ``q`` ``(T, n)``.
        fps: [1/s] samples per second of a trajectory.
        package_paths: more folders to look for a URDF's ``package://NAME`` in.
        ground: draw a grid in the base's xy plane.

    Returns:
        The :class:`Scene`; ``success`` is False (and ``problems`` says why) when a mesh
        could not be read: those shapes are left out, the rest is drawn.

    >>> import kinedyn as kd
    >>> s = kd.view.scene("puma560", meshes=None)
    >>> s.meshes, len(s.visual_poses()) == len(s.visuals)
    ('primitives', True)
    """
    import kinedyn as kd

    name = robot if isinstance(robot, str) else None
    robot = kd.as_robot(robot)
    mot = _motion(robot, motion, fps)
    if q is None:
        q = mot.q[0] if mot is not None else np.zeros(robot.n)
    q = np.asarray(q, dtype=float)
    if q.shape != (robot.n,):
        raise ShapeError("q", f"({robot.n},)", q.shape)
    if not np.all(np.isfinite(q)):
        raise ShapeError("q", f"({robot.n},)", q.shape, "q has NaN or inf")
    size = _reach(robot, q)
    visuals: list[Visual] = []
    problems: list[str] = []
    kind, note = "primitives", ""
    if meshes is not None:
        if meshes not in ("visual", "collision"):
            raise ArgumentError("meshes", meshes, "expected 'visual', 'collision' or None "
                                f"(primitives), given {meshes!r}")
        visuals, problems, kind, note = _from_urdf(robot, name, urdf, meshes, package_paths)
    if not visuals:
        visuals = _primitives(robot, size)
        kind = "primitives"
    p = _tool_path(robot, path, mot)
    drawn = {"visual": "the URDF's visual meshes", "collision": "the URDF's collision meshes",
             "primitives": "joint and link primitives"}[kind]
    msg = f"{robot.name}: {drawn}" + (f" ({note})" if note else "")
    if problems:
        msg += f"; {len(problems)} shape(s) not drawn: " + "; ".join(problems[:3])
    return Scene(robot, q, tuple(visuals), bool(frames), bool(com), p, mot, kind, size,
                 tuple(problems), not problems, msg, bool(ground))


def _from_urdf(robot, name, urdf, meshes, package_paths):
    """``(visuals, problems, kind, note)`` from the URDF that describes ``robot``."""
    import kinedyn as kd
    from pathlib import Path

    if urdf is not None or (robot.source and Path(robot.source).is_file()):
        vis, problems = urdf_visuals(robot, urdf, package_paths=package_paths, kind=meshes)
        return vis, problems, meshes, ""
    key = name if name in BUILTIN_URDF else (robot.name if robot.name in BUILTIN_URDF else None)
    if key is None:
        return [], [], "primitives", "no URDF for this model"
    relpath, X_KU_of = BUILTIN_URDF[key]
    try:
        path = kd.models.example_robot_data(relpath)
    except ModelError:
        return [], [], "primitives", "example-robot-data is not installed for the meshes"
    U = kd.Robot.from_urdf(path)
    X_KU = X_KU_of()
    C = _builtin_offsets(robot, U, X_KU)
    if C is None:
        return [], [], "primitives", f"this {key} does not move as {relpath}"
    vis, problems = urdf_visuals(U, path, package_paths=package_paths, kind=meshes, X_KU=X_KU,
                                 link_offsets=C)
    return vis, problems, meshes, "example-robot-data's"
