"""The live viewer: the scene in the browser, joint sliders ("teach"), and the playback of a
motion with a time slider.

:func:`kinedyn.view.show` starts a viser server (in threads of its own: the call returns at once) and
prints nothing; open :attr:`Viewer.url` in a browser. Moving a joint slider moves the arm;
the time slider (and its play checkbox) steps through the motion's samples and moves the
joint sliders with it. Everything the browser shows comes from the same scene tree as the
HTML export (:mod:`kinedyn.view._draw`).
"""
from __future__ import annotations

import contextlib
import io
import threading
import time

import numpy as np

from kinedyn.errors import ArgumentError, ShapeError

__all__ = ["Viewer", "start"]


class Viewer:
    """A running viewer (see :func:`kinedyn.view.show`).

    Attributes:
        scene: the :class:`~kinedyn.view.Scene` shown.
        server: the ``viser.ViserServer``.
        url: where to point a browser.
        sliders: one per joint (None without ``teach``).
        time_slider: the motion's time [s] (None without a motion).
    """

    def __init__(self, scene, server, handles, url: str):
        self.scene, self.server, self.url = scene, server, url
        self._handles = handles
        self._q = np.array(scene.q, dtype=float)
        self.sliders = None
        self.time_slider = None
        self._playing = None
        self._stop = threading.Event()
        self._lock = threading.Lock()

    @property
    def q(self) -> np.ndarray:
        """``(n,)`` [rad or m] the configuration shown."""
        return self._q.copy()

    def set_q(self, q) -> None:
        """Move the arm to ``q`` ``(n,)`` (and the joint sliders with it)."""
        from kinedyn.view._draw import set_q

        q = np.asarray(q, dtype=float)
        n = self.scene.robot.n
        if q.shape != (n,) or not np.all(np.isfinite(q)):
            raise ShapeError("q", f"({n},) finite", q.shape)
        with self._lock:
            self._q = q.copy()
            set_q(self._handles, self.scene, q)
        if self.sliders is not None:
            for s, v in zip(self.sliders, q):
                if abs(s.value - v) > 0.5 * s.step:
                    s.value = float(np.clip(v, s.min, s.max))

    def set_time(self, t: float) -> None:
        """Show the motion at time ``t`` [s] (linear between its samples)."""
        m = self.scene.motion
        if m is None:
            raise ArgumentError("t", t, "this viewer has no motion to play (pass motion=)")
        q = np.array([np.interp(t, m.t, m.q[:, j]) for j in range(m.q.shape[1])])
        self.set_q(q)

    def close(self) -> None:
        """Stop the playback thread and the server."""
        self._stop.set()
        with contextlib.redirect_stdout(io.StringIO()):
            self.server.stop()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __repr__(self) -> str:
        return f"<kinedyn.view.Viewer of {self.scene.robot.name!r} at {self.url}>"

    # -- GUI ---------------------------------------------------------------------------------
    def _add_sliders(self) -> None:
        robot = self.scene.robot
        gui = self.server.gui
        folder = gui.add_folder("Joints")
        sliders = []
        with folder:
            for j, v in zip(robot.joints, self._q):
                lo, hi = float(j.lower), float(j.upper)
                if not (np.isfinite(lo) and np.isfinite(hi)):
                    span = np.pi if j.kind != "prismatic" else 0.5 * self.scene.size
                    lo, hi = min(-span, v), max(span, v)
                unit = "m" if j.kind == "prismatic" else "rad"
                s = gui.add_slider(f"{j.name} [{unit}]", min=lo, max=hi, step=(hi - lo) / 1000,
                                   initial_value=float(np.clip(v, lo, hi)))
                sliders.append(s)
        self.sliders = sliders

        def moved(_event) -> None:
            q = np.array([s.value for s in sliders])
            from kinedyn.view._draw import set_q

            with self._lock:
                self._q = q
                set_q(self._handles, self.scene, q)

        for s in sliders:
            s.on_update(moved)

    def _add_time(self, speed: float = 1.0) -> None:
        m = self.scene.motion
        gui = self.server.gui
        t0, t1 = float(m.t[0]), float(m.t[-1])
        step = max((t1 - t0) / max(len(m.t) - 1, 1), 1e-6)
        with gui.add_folder("Motion"):
            ts = gui.add_slider("t [s]", min=t0, max=max(t1, t0 + step), step=step,
                                initial_value=t0)
            playing = gui.add_checkbox("play", initial_value=False)
        ts.on_update(lambda _e: self.set_time(ts.value))
        self.time_slider, self._playing = ts, playing

        def loop() -> None:
            last = time.monotonic()
            while not self._stop.wait(1 / 30):
                now = time.monotonic()
                if playing.value:
                    t = ts.value + speed * (now - last)
                    ts.value = t0 + (t - t0) % max(t1 - t0, step) if t > t1 else t
                last = now

        threading.Thread(target=loop, daemon=True, name="kinedyn-view-play").start()


def start(sc, q=None, *, host: str = "127.0.0.1", port: int = 8080, teach: bool = True,
          camera: dict | None = None, speed: float = 1.0) -> Viewer:
    """The :class:`Viewer` of the :class:`~kinedyn.view.Scene` ``sc`` (see
    :func:`kinedyn.view.show`, which also takes a robot)."""
    from kinedyn.view._deps import viser
    from kinedyn.view._draw import populate

    if not (np.isfinite(speed) and speed > 0):
        raise ArgumentError("speed", speed, f"expected a positive playback speed, given {speed!r}")
    vs = viser()
    with contextlib.redirect_stdout(io.StringIO()):
        server = vs.ViserServer(host=host, port=int(port), verbose=False)
    handles = populate(server, sc, camera)
    url = f"http://{'localhost' if host in ('127.0.0.1', '0.0.0.0') else host}:" \
          f"{server.get_port()}"
    viewer = Viewer(sc, server, handles, url)
    if teach:
        viewer._add_sliders()
    if sc.motion is not None:
        viewer._add_time(speed)
    if q is not None:
        viewer.set_q(q)
    return viewer
