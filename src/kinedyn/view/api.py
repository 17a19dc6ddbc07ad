"""The public functions of :mod:`kinedyn.view`: each takes a :class:`~kinedyn.view.Scene` or
a robot (a :class:`~kinedyn.Robot` or a built-in model's name) with the keyword arguments of
:func:`kinedyn.view.scene`."""
from __future__ import annotations

import os

from kinedyn.errors import ArgumentError
from kinedyn.view.export import record
from kinedyn.view.live import Viewer, start
from kinedyn.view.scene import Scene, scene

__all__ = ["to_html", "save_html", "show", "teach", "play"]


def _scene_of(scene_or_robot, scene_kwargs: dict) -> Scene:
    if isinstance(scene_or_robot, Scene):
        if scene_kwargs:
            raise ArgumentError("scene_kwargs", sorted(scene_kwargs), "a Scene is already "
                                "built; pass these to kinedyn.view.scene instead")
        return scene_or_robot
    return scene(scene_or_robot, **scene_kwargs)


def to_html(scene_or_robot, file: str | os.PathLike | None = None, *, camera: dict | None = None,
            fps: float = 30.0, dark: bool = False, **scene_kwargs) -> str:
    """One HTML page that shows the scene, and plays its motion, with no network.

    Args:
        scene_or_robot: a :class:`~kinedyn.view.Scene`, or a robot with the keyword arguments
            of :func:`kinedyn.view.scene` (``q``, ``motion``, ``path``, ``meshes``, ...).
        file: a file to write the page to (UTF-8), or None. (Not ``path``: that is the
            scene's tool path.)
        camera: ``position``, ``look_at`` [m], ``up``, vertical ``fov`` [rad] of the initial
            view; default :func:`kinedyn.view._draw.default_camera` (the arm, framed).
        fps: [1/s] frames per second of motion kept in the file (at most
            :data:`kinedyn.view.export.MAX_FRAMES` frames).
        dark: the viewer's dark theme.

    Returns:
        The page (the viewer's script is about 0.8 MB, plus the meshes).

    >>> import kinedyn as kd
    >>> page = kd.view.to_html("planar2r", meshes=None, q=[0.3, 0.5])
    >>> page.startswith("<!doctype html>") and "__VISER_EMBED_DATA__" in page
    True
    """
    return record(_scene_of(scene_or_robot, scene_kwargs), file, camera=camera, fps=fps,
                  dark=dark)


def save_html(file: str | os.PathLike, scene_or_robot, **kwargs) -> str:
    """:func:`to_html` written to ``file``; returns its name."""
    to_html(scene_or_robot, file, **kwargs)
    return str(file)


def show(scene_or_robot, q=None, *, host: str = "127.0.0.1", port: int = 8080,
         teach: bool = True, camera: dict | None = None, speed: float = 1.0,
         **scene_kwargs) -> Viewer:
    """Start the viewer in the browser: the scene, joint sliders, and a motion's time slider.

    Args:
        scene_or_robot: a :class:`~kinedyn.view.Scene`, or a robot with the keyword arguments
            of :func:`kinedyn.view.scene`.
        q: ``(n,)`` [rad or m] the configuration to show first (default the scene's).
        host, port: where the server listens (the next free port if that one is taken).
        teach: one slider per joint (within its limits, else one turn or the arm's reach).
        camera: the initial view (see :func:`to_html`).
        speed: playback speed of a motion (1 = real time).

    Returns:
        The :class:`~kinedyn.view.Viewer` (``viewer.url``; ``viewer.close()`` stops it).
    """
    if isinstance(scene_or_robot, Scene):
        sc = _scene_of(scene_or_robot, scene_kwargs)
    else:
        sc, q = scene(scene_or_robot, q, **scene_kwargs), None
    return start(sc, q, host=host, port=port, teach=teach, camera=camera, speed=speed)


def teach(robot, q=None, **kwargs) -> Viewer:
    """:func:`show` with joint sliders (the Robotics Toolbox's ``teach``)."""
    return show(robot, q, teach=True, **kwargs)


def play(robot, motion, **kwargs) -> Viewer:
    """:func:`show` of a motion (a SimulationResult, a trajectory, or ``(t, q)``) with its
    time slider and a play checkbox; ``path=True`` draws the tool path too."""
    return show(robot, motion=motion, **kwargs)
