"""A scene, or a motion, as one self-contained HTML file that opens offline.

viser records the scene (and each frame of a motion, with the time between them) as it would
send it to a browser, and :meth:`viser.infra.StateSerializer.as_html` writes its own client,
a single page with the JavaScript inlined, with that recording in it as base64: nothing is
fetched when it opens (tests/test_view_browser.py renders it in headless Chromium with every
host name unresolvable and checks the page asked for nothing). Recording needs a viser
server object: one is made on a free port of 127.0.0.1, no browser ever connects to it, and
it is stopped before :func:`record` returns.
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

__all__ = ["record", "iframe", "recording_server", "MAX_FRAMES"]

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


def record(sc, file: str | os.PathLike | None = None, *, camera: dict | None = None,
           fps: float = 30.0, dark: bool = False) -> str:
    """The page of the :class:`~kinedyn.view.Scene` ``sc`` (see :func:`kinedyn.view.to_html`,
    which also takes a robot)."""
    from kinedyn.view._draw import populate, set_q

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


def iframe(page: str, height: int = 480) -> str:
    """``page`` in an ``<iframe srcdoc=...>``: how a notebook (or a documentation page) embeds
    it without a file or a server beside it."""
    return (f'<iframe srcdoc="{_html.escape(page, quote=True)}" width="100%" '
            f'height="{int(height)}" style="border:1px solid #ddd" '
            'sandbox="allow-scripts allow-same-origin"></iframe>')
