"""A scene, or a motion, as one self-contained HTML file that opens offline.

viser records the scene (and each frame of a motion, with the time between them) as it would
send it to a browser, and :meth:`viser.infra.StateSerializer.as_html` writes its own client,
a single page with the JavaScript inlined, with that recording in it as base64: nothing is
fetched when it opens (tests/test_view_browser.py renders it in headless Chromium with every
host name unresolvable and checks the page asked for nothing). Recording needs a viser
server object: one is made on a free port of 127.0.0.1, no browser ever connects to it, and
it is stopped before :func:`to_html` returns.
"""
from __future__ import annotations

import contextlib
import html as _html
import io
import os
import socket
from pathlib import Path

import numpy as np

from kinedyn.errors import ArgumentError

__all__ = ["to_html", "save_html", "iframe", "MAX_FRAMES"]

#: The most frames an animation keeps (a longer motion is sampled evenly, at most ``fps``
#: frames per second of it): each frame is ``n + 1`` poses in the file.
MAX_FRAMES = 1500


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def recording_server():
    """A viser server on 127.0.0.1 that nobody connects to, stopped on exit (its banner, which
    it prints whatever ``verbose`` says, goes nowhere)."""
    from kinedyn.view._deps import viser

    vs = viser()
    with contextlib.redirect_stdout(io.StringIO()):
        server = vs.ViserServer(host="127.0.0.1", port=_free_port(), verbose=False)
    try:
        yield server
    finally:
        with contextlib.redirect_stdout(io.StringIO()):
            server.stop()


def _frames(motion, fps: float) -> np.ndarray:
    """Indices of the motion's samples to keep: about ``fps`` per second, at most
    :data:`MAX_FRAMES`, always the first and the last."""
    t = motion.t
    span = float(t[-1] - t[0])
    k = int(min(MAX_FRAMES, max(2, np.ceil(span * fps) + 1)))
    if len(t) <= k:
        return np.arange(len(t))
    grid = np.linspace(t[0], t[-1], k)
    return np.unique(np.clip(np.searchsorted(t, grid), 0, len(t) - 1))


def to_html(scene_or_robot, file: str | os.PathLike | None = None, *, camera: dict | None = None,
            fps: float = 30.0, dark: bool = False, **scene_kwargs) -> str:
    """One HTML page that shows the scene, and plays its motion, with no network.

    Args:
        scene_or_robot: a :class:`~kinedyn.view.Scene`, or a robot (or a built-in model's
            name) with the keyword arguments of :func:`kinedyn.view.scene` (``q``,
            ``motion``, ``path``, ``meshes``, ...).
        file: a file to write the page to (UTF-8), or None. (Not ``path``: that is the
            scene's tool path.)
        camera: ``position``, ``look_at`` [m], ``up``, vertical ``fov`` [rad] of the initial
            view; default :func:`kinedyn.view._draw.default_camera` (the arm, framed).
        fps: [1/s] frames per second of motion kept in the file.
        dark: the viewer's dark theme.

    Returns:
        The page (a few MB with meshes: the viewer's script is about 0.8 MB).

    >>> import kinedyn as kd
    >>> page = kd.view.to_html("planar2r", meshes=None, q=[0.3, 0.5])
    >>> page.startswith("<!doctype html>") and "__VISER_EMBED_DATA__" in page
    True
    """
    from kinedyn.view._draw import populate, set_q
    from kinedyn.view.scene import Scene, scene

    if isinstance(scene_or_robot, Scene):
        if scene_kwargs:
            raise ArgumentError("scene_kwargs", sorted(scene_kwargs), "a Scene is already "
                                "built; pass these to kinedyn.view.scene instead")
        sc = scene_or_robot
    else:
        sc = scene(scene_or_robot, **scene_kwargs)
    if not (np.isfinite(fps) and fps > 0):
        raise ArgumentError("fps", fps, f"expected a positive number of frames per second, "
                            f"given {fps!r}")
    with recording_server() as server:
        handles = populate(server, sc, camera)
        rec = server.get_scene_serializer()
        if sc.motion is not None and len(sc.motion.t) > 1:
            keep = _frames(sc.motion, fps)
            t = sc.motion.t
            for a, b in zip(keep[:-1], keep[1:]):
                rec.insert_sleep(float(t[b] - t[a]))
                set_q(handles, sc, sc.motion.q[b])
        page = rec.as_html(dark_mode=dark)
    if file is not None:
        Path(file).write_text(page, encoding="utf-8")
    return page


def save_html(file: str | os.PathLike, scene_or_robot, **kwargs) -> str:
    """:func:`to_html` written to ``file``; returns its name."""
    to_html(scene_or_robot, file, **kwargs)
    return str(file)


def iframe(page: str, height: int = 480) -> str:
    """``page`` in an ``<iframe srcdoc=...>``: how a notebook (or a documentation page) embeds
    it without a file or a server beside it."""
    return (f'<iframe srcdoc="{_html.escape(page, quote=True)}" width="100%" '
            f'height="{int(height)}" style="border:1px solid #ddd" '
            'sandbox="allow-scripts allow-same-origin"></iframe>')
