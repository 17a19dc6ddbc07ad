"""The figures of :mod:`kinedyn.plot`; matplotlib is imported inside each function."""
from __future__ import annotations

import io
import re
from pathlib import Path

import numpy as np

from kinedyn.errors import ArgumentError, ShapeError

__all__ = ["arm", "workspace", "trajectories", "lyapunov", "ik_branches", "summary", "animate"]


def _mpl():
    try:
        import matplotlib
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure
    except ImportError:
        raise ImportError("kinedyn.plot needs matplotlib: pip install 'kinedyn[plot]'") from None
    return matplotlib, Figure, FigureCanvasAgg


def _figure_class():
    """:class:`KinedynFigure`, made on first use (matplotlib is imported only then)."""
    cls = globals().get("KinedynFigure")
    if cls is not None:
        return cls
    _, Figure, _ = _mpl()

    class KinedynFigure(Figure):
        """A matplotlib Figure that shows itself as the last expression of a Jupyter cell.

        kinedyn's figures have an Agg canvas of their own, not pyplot's, so neither
        ``%matplotlib inline`` nor ``plt.show()`` knows them; ``_repr_png_`` is what IPython
        asks any object for. (Where matplotlib's inline backend has registered its own PNG
        formatter for figures, IPython uses that one instead: one image either way.)
        """

        def _repr_png_(self) -> bytes:
            buf = io.BytesIO()
            self.savefig(buf, format="png", bbox_inches="tight")
            return buf.getvalue()

    # a module-level name, so that figures pickle
    KinedynFigure.__module__, KinedynFigure.__qualname__ = __name__, "KinedynFigure"
    globals()["KinedynFigure"] = KinedynFigure
    return KinedynFigure


def _figure(**kw):
    _, _, Canvas = _mpl()
    fig = _figure_class()(**kw)
    Canvas(fig)  # an Agg canvas of its own: no display, no pyplot state
    return fig


def _is_planar(robot, poses) -> bool:
    """Every link frame in the base x-y plane and every revolute axis along base z."""
    if not np.allclose(poses[:, 2, 3], 0.0, atol=1e-12):
        return False
    for i, j in enumerate(robot.joints):
        z = poses[i + 1, :3, :3] @ np.asarray(j.axis, dtype=float)
        if j.kind == "helical":  # (its slide leaves the plane its turn keeps)
            return False
        if j.kind == "revolute" and not np.allclose(np.abs(z[2]), 1.0, atol=1e-9):
            return False
        if j.kind == "prismatic" and abs(z[2]) > 1e-9:
            return False
    return True


def _chain(robot, q):
    """Points of the arm's drawing ``(n + 2, 3)``: base, each link frame, the tool."""
    from kinedyn.kinematics import fk, link_poses

    P = link_poses(robot, q)
    return np.vstack([P[:, :3, 3], fk(robot, q)[:3, 3]]), P


def _q(robot, q, name="q"):
    from kinedyn._validate import joint_array

    q = joint_array(q, robot.n, name)
    if q.ndim != 1:
        raise ShapeError(name, f"({robot.n},)", q.shape)
    if not np.all(np.isfinite(q)):
        raise ShapeError(name, "finite values", None, f"{name} must be finite")
    return q


def arm(robot, q, *, ax=None, frames: bool | None = None, planar: bool | None = None,
        color: str = "C0", label: str | None = None):
    """The arm at ``q`` ``(n,)``: links as a line from the base through each link frame
    origin to the tool (``kd.link_poses`` and ``kd.fk``), joints as dots.

    Args:
        planar: draw in the x-y plane; None: when the arm moves in it.
        frames: draw each link frame's axes (x red, y green, z blue); None: in 3-D.
        ax: an Axes to draw into (2-D, or 3-D for a spatial arm); None: a new figure.

    Returns:
        the Figure. Its arm line is ``fig.axes[0].lines[0]`` (labelled ``"arm"``).
    """
    q = _q(robot, q)
    pts, P = _chain(robot, q)
    flat = _is_planar(robot, P) if planar is None else bool(planar)
    if ax is None and flat:
        fig = _figure(figsize=(5, 5))
        ax = fig.add_subplot(111)
    elif ax is None:
        ax = _axes3d(_figure(figsize=ARM_3D_SIZE))
    fig = ax.figure
    reach = float(np.max(np.linalg.norm(pts - pts[0], axis=1))) or 1.0
    if flat:
        ax.plot(pts[:, 0], pts[:, 1], "-o", color=color, lw=3, ms=6, label=label or "arm")
        ax.plot(pts[-1, 0], pts[-1, 1], "s", color="k", ms=5)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(True, alpha=0.3)
        if frames:
            _frames2d(ax, P, 0.15 * reach)
    else:
        ax.plot(pts[:, 0], pts[:, 1], pts[:, 2], "-o", color=color, lw=3, ms=5,
                label=label or "arm")
        if frames is None or frames:
            _frames3d(ax, P, 0.15 * reach)
        _cube(ax, pts, 0.15 * reach)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_zlabel("z [m]")
    ax.set_title(f"{robot.name} at q = {np.round(q, 3).tolist()}", fontsize=9)
    return fig


# [in] a 3-D arm's figure: a 3-D axes draws its box well inside its area, and the labels of
# a 6- or 7-joint arm's frames need room.
ARM_3D_SIZE = (8.0, 8.0)


def _axes3d(fig):
    """A 3-D axes filling ``fig``: the default margins (and the default camera distance)
    leave the drawing at about half of the figure's width."""
    ax = fig.add_axes((0.0, 0.0, 1.0, 0.95), projection="3d")
    ax.set_box_aspect((1.0, 1.0, 1.0), zoom=0.95)
    return ax


def _cube(ax, pts, pad: float) -> None:
    """Equal x, y, z limits around ``pts`` ``(m, 3)`` (their bounding box's centre, its
    longest side plus ``pad`` on each end), so that the arm fills the box undistorted."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    c, half = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo)) + pad
    half = half if half > 0 else 1.0
    for set_lim, k in ((ax.set_xlim, 0), (ax.set_ylim, 1), (ax.set_zlim, 2)):
        set_lim(c[k] - half, c[k] + half)


def _frames2d(ax, P, s):
    for X in P:
        o = X[:3, 3]
        for k, c in ((0, "r"), (1, "g")):
            ax.plot([o[0], o[0] + s * X[0, k]], [o[1], o[1] + s * X[1, k]], color=c, lw=1)


def _frames3d(ax, P, s):
    for X in P:
        o = X[:3, 3]
        for k, c in ((0, "r"), (1, "g"), (2, "b")):
            d = s * X[:3, k]
            ax.plot([o[0], o[0] + d[0]], [o[1], o[1] + d[1]], [o[2], o[2] + d[2]], color=c,
                    lw=1)


def workspace(robot, *, samples: int = 20000, seed: int = 0, ax=None):
    """The tool positions over ``samples`` configurations drawn uniformly within the joint
    limits (``[-pi, pi]`` for an unlimited revolute joint): in the plane for a planar arm,
    as a 3-D point cloud (coloured by height ``z``) for a spatial one.

    Returns:
        the Figure; the points are ``fig.axes[0].collections[0]`` (offsets = ``kd.fk`` of
        the sampled ``q``, kept as ``fig.kinedyn_q``; in 3-D ``._offsets3d``).

    Raises:
        ArgumentError: ``samples`` not an int >= 1; a prismatic or helical joint without
            limits (an unbounded workspace).
    """
    from kinedyn.models import as_robot
    from kinedyn.kinematics import fk, link_poses

    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 1:
        raise ArgumentError("samples", samples, f"samples must be an int >= 1, given {samples!r}")
    robot = as_robot(robot)
    flat = _is_planar(robot, link_poses(robot, np.zeros(robot.n)))
    lo, hi = robot.lower.copy(), robot.upper.copy()
    for i, j in enumerate(robot.joints):
        if not np.isfinite(lo[i]) or not np.isfinite(hi[i]):
            if j.kind != "revolute":
                raise ArgumentError("robot", robot.name, f"joint {j.name!r} is {j.kind} "
                                    "without limits: it slides without bound, so the "
                                    "workspace is unbounded")
            lo[i], hi[i] = -np.pi, np.pi
    q = np.random.default_rng(seed).uniform(lo, hi, (int(samples), robot.n))
    p = fk(robot, q)[:, :3, 3]
    if ax is None and flat:
        fig = _figure(figsize=(5, 5))
        ax = fig.add_subplot(111)
    elif ax is None:
        ax = _axes3d(_figure(figsize=ARM_3D_SIZE))
    fig = ax.figure
    if ax.name == "3d":
        ax.scatter(p[:, 0], p[:, 1], p[:, 2], s=3, alpha=0.5, c=p[:, 2], cmap="viridis",
                   rasterized=True)
        ax.plot([0.0], [0.0], [0.0], "k+", ms=10)  # the base frame's origin
        _cube(ax, np.vstack([p, np.zeros(3)]), 0.0)
        ax.set_zlabel("z [m]")
    else:
        ax.scatter(p[:, 0], p[:, 1], s=1, alpha=0.3, color="C0", rasterized=True)
        ax.plot([0], [0], "k+", ms=10)
        ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"workspace of {robot.name} ({samples} samples)", fontsize=9)
    fig.kinedyn_q = q
    return fig


def _series(x):
    """``(t, q, qd, tau)`` of a SimulationResult, or of a trajectory sampled on 400 times."""
    from kinedyn.control.result import SimulationResult
    from kinedyn.trajectory import Trajectory

    if isinstance(x, SimulationResult):
        if x.q.ndim != 2:
            raise ShapeError("result", "one simulation (T, n) (index a batch: result.q[b])",
                             x.q.shape)
        return x.t, x.q, x.qd, x.tau
    if isinstance(x, Trajectory):
        t = np.linspace(x.t0, x.t1, 400)
        q, qd, _ = x(t)
        return t, q, qd, None
    raise ArgumentError("result", x, "expected a SimulationResult or a kinedyn.trajectory "
                        "object")


def _units(robot, n: int) -> dict:
    """Axis units of ``q``, ``qd`` and ``tau``: ``rad, rad/s, N m`` for revolute joints,
    ``m, m/s, N`` for prismatic ones; a mixed arm names its prismatic joints (1-based);
    without a robot both."""
    base = {"q": "rad", "qd": "rad/s", "tau": "N m"}
    lin = {"q": "m", "qd": "m/s", "tau": "N"}
    if robot is None:
        return {k: f"{base[k]} or {lin[k]}" for k in base}
    prismatic = [j + 1 for j, jt in enumerate(robot.joints) if jt.kind == "prismatic"]
    if not prismatic:
        return base
    if len(prismatic) == n:
        return lin
    which = "joint " + ", ".join(map(str, prismatic)) if len(prismatic) == 1 else \
        "joints " + ", ".join(map(str, prismatic))
    return {k: f"{base[k]}; {which} in {lin[k]}" for k in base}


def _reference(result):
    """``(trajectory, is_set_point)`` of a run's controller reference, or ``(None, False)``."""
    ref = getattr(result, "reference", None)
    if ref is None:
        return None, False
    coeffs = getattr(ref, "coeffs", None)
    return ref, coeffs is not None and not np.any(np.asarray(coeffs)[..., 1:])


def _legend(ax, handles, labels):
    """The joints' legend beside ``ax``, on its right, one column: long URDF joint names
    (``shoulder_pan_joint``) then take the width they need instead of running off the
    figure or over the curves (the constrained layout makes room for it)."""
    ax.legend(handles, labels, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8,
              frameon=False, borderaxespad=0.0)


def _reference_lines(ax, t, y, n, label: str):
    """Dashed lines of ``y`` ``(T, n)`` in joint ``j``'s colour; ``gid`` ``"reference"``
    (or ``"set point"``) so they can be found again; returns a legend handle."""
    for j in range(n):
        ax.plot(t, y[:, j], "--", color=f"C{j % 10}", lw=1.2, gid=label)
    from matplotlib.lines import Line2D

    return Line2D([], [], ls="--", color="0.3", lw=1.2)


def trajectories(result, *, robot=None, names=None):
    """Joint positions, velocities and (for a simulation) torques against time.

    A run whose controller follows a reference (``result.reference``) has it drawn dashed
    over ``q`` and ``qd`` and gets an axes of the tracking error ``e = q_r - q``; a
    regulation run (a set point) has its set point drawn dashed over ``q``.

    Args:
        result: a SimulationResult of one run, or a :mod:`kinedyn.trajectory` object.
        robot: the :class:`~kinedyn.Robot` (keyword): its joint names label the curves and
            its joint kinds give the units (``rad``, ``rad/s``, ``N m``; ``m``, ``m/s``,
            ``N`` for prismatic joints); None: ``q1, q2, ...`` and both units.
        names: labels of the joints, instead of the robot's.

    Returns:
        the Figure with 2 or 3 stacked axes (q, qd, tau), then the error axes of a
        tracking run; in axes ``k`` line ``j`` is joint ``j``; the reference's lines have
        ``gid`` ``"reference"`` (a set point's ``"set point"``).
    """
    t, q, qd, tau = _series(result)
    n = q.shape[1]
    if robot is not None:
        from kinedyn.models import as_robot

        robot = as_robot(robot)
        if robot.n != n:
            raise ShapeError("robot", f"a robot of the run's {n} joints", robot.n)
    if names is None:
        names = ([j.name for j in robot.joints] if robot is not None
                 else [f"q{j + 1}" for j in range(n)])
    elif len(names) != n:
        raise ShapeError("names", f"{n} joint names", len(names))
    u = _units(robot, n)
    ref, set_point = _reference(result)
    rows = [(q, f"q [{u['q']}]"), (qd, f"qd [{u['qd']}]")]
    if tau is not None:
        rows.append((tau, f"tau [{u['tau']}]"))
    tracking = ref is not None and not set_point
    if tracking:
        q_r, qd_r, _ = ref(t)
        rows.append((q_r - q, f"e = q_r - q [{u['q']}]"))
    fig = _figure(figsize=(8, 2.2 * len(rows)), layout="constrained")
    axes = fig.subplots(len(rows), 1, sharex=True, squeeze=False)[:, 0]
    for ax, (y, label) in zip(axes, rows):
        for j in range(n):
            ax.plot(t, y[:, j], color=f"C{j % 10}", label=names[j])
        ax.set_ylabel(label)
        ax.grid(True, alpha=0.3)
    handles, labels = list(axes[0].lines[:n]), list(names)
    if tracking:
        handles.append(_reference_lines(axes[0], t, q_r, n, "reference"))
        _reference_lines(axes[1], t, qd_r, n, "reference")
        labels.append("reference")
    elif set_point:
        handles.append(_reference_lines(axes[0], t, ref.q(t), n, "set point"))
        labels.append("set point")
    _legend(axes[0], handles, labels)
    axes[-1].set_xlabel("t [s]")
    return fig


def lyapunov(result):
    """``V(t)`` (log scale when positive), the proof's ``Vdot(t)``, and the energy K + P.

    Returns:
        the Figure: axes 0 holds ``V`` (line 0), axes 1 ``Vdot`` (line 0), axes 2 the
        energy (line 0).
    """
    from kinedyn.control.result import SimulationResult

    if not isinstance(result, SimulationResult) or result.q.ndim != 2:
        raise ArgumentError("result", result, "expected the SimulationResult of one run")
    if result.V is None:
        raise ArgumentError("result", result, "this run has no Lyapunov function (no "
                            "built-in controller)")
    t = result.t
    fig = _figure(figsize=(7, 6.5))
    a0, a1, a2 = fig.subplots(3, 1, sharex=True)
    a0.plot(t, result.V, color="C3", label="V")
    ok = np.isfinite(result.V)
    if ok.any() and np.all(result.V[ok] > 0):
        a0.set_yscale("log")
    a0.set_ylabel("V")
    a0.set_title("Lyapunov function along the run", fontsize=9)
    a1.plot(t, result.Vdot, color="C1", label="Vdot (proof)")
    a1.set_ylabel("dV/dt")
    a2.plot(t, result.energy, color="C0", label="K + P")
    a2.set_ylabel("energy [J]")
    a2.set_xlabel("t [s]")
    for a in (a0, a1, a2):
        a.grid(True, alpha=0.3)
        a.legend(loc="best", fontsize=8)
    fig.tight_layout()
    return fig


def ik_branches(robot, target, *, respect_limits: bool = True):
    """Every closed-form IK solution of ``target`` (``kd.ik_analytic``), drawn together.

    Returns:
        the Figure; line ``k`` of ``fig.axes[0]`` is the arm at solution ``k`` (the
        solutions are kept as ``fig.kinedyn_solutions``); the target is the last line.
    """
    from kinedyn.kinematics import ik_analytic

    sols = ik_analytic(robot, target, respect_limits=respect_limits)
    first = arm(robot, sols[0], color="C0", label="solution 1")
    ax = first.axes[0]
    for k in range(1, len(sols)):
        arm(robot, sols[k], ax=ax, color=f"C{k % 10}", label=f"solution {k + 1}",
            frames=False)
    tgt = np.asarray(target, dtype=float)
    p = tgt[:3, 3] if tgt.shape == (4, 4) else tgt
    if ax.name == "3d":
        p3 = np.zeros(3)
        p3[:p.size] = p
        ax.plot([p3[0]], [p3[1]], [p3[2]], "k*", ms=12, label="target")
    else:
        ax.plot([p[0]], [p[1]], "k*", ms=12, label="target")
    ax.set_title(f"{robot.name}: {len(sols)} IK solution(s)", fontsize=9)
    ax.legend(loc="best", fontsize=7)
    first.kinedyn_solutions = sols
    return first


# matplotlib's HTML player takes its button icons from Font Awesome on a CDN: a page that
# loads a stylesheet from the network, and shows blank buttons offline. Text glyphs instead.
_ICONS = {"fa-minus": "&minus;", "fa-fast-backward": "|&#9664;&#9664;",
          "fa-step-backward": "|&#9664;", "fa-play fa-flip-horizontal": "&#9664;",
          "fa-pause": "&#10074;&#10074;", "fa-play": "&#9654;", "fa-step-forward": "&#9654;|",
          "fa-fast-forward": "&#9654;&#9654;|", "fa-plus": "+"}


def _self_contained(page: str) -> str:
    """``page`` without what it would fetch from a network: linked stylesheets, remote
    scripts, and Font Awesome's ``<i class="fa ...">`` icons (replaced by text glyphs)."""
    page = re.sub(r"<link\b[^>]*\bhref\s*=\s*[\"']?(?:https?:)?//[^>]*>\s*", "", page,
                  flags=re.IGNORECASE)
    page = re.sub(r"<script\b[^>]*\bsrc\s*=\s*[\"']?(?:https?:)?//[^>]*>\s*</script>\s*",
                  "", page, flags=re.IGNORECASE)

    def icon(m):
        return _ICONS.get(m.group(1).removeprefix("fa ").strip(), "")

    return re.sub(r'<i class="(fa [^"]*)"></i>', icon, page)


def _animation_class():
    """:class:`KinedynAnimation`, made on first use (matplotlib is imported only then)."""
    cls = globals().get("KinedynAnimation")
    if cls is not None:
        return cls
    _mpl()
    from tempfile import TemporaryDirectory

    from matplotlib.animation import FuncAnimation, HTMLWriter

    class KinedynAnimation(FuncAnimation):
        """A :class:`matplotlib.animation.FuncAnimation` that shows itself in Jupyter as
        the last expression of a cell: an HTML player with every frame embedded, which
        fetches nothing from a network (:meth:`to_html`)."""

        def to_html(self) -> str:
            """A self-contained HTML page (frames as base64 PNG, the player's script and
            style inline, no URL to fetch), built once and kept."""
            page = getattr(self, "_kinedyn_html", None)
            if page is None:
                with TemporaryDirectory() as tmp:
                    out = Path(tmp, "animation.html")
                    self.save(str(out), writer=HTMLWriter(fps=self._kinedyn_fps,
                                                          embed_frames=True,
                                                          default_mode="loop"),
                              dpi=self._kinedyn_dpi)
                    page = _self_contained(out.read_text())
                self._kinedyn_html = page
            return page

        def to_jshtml(self, fps=None, embed_frames=True, default_mode=None):
            return _self_contained(super().to_jshtml(fps, embed_frames, default_mode))

        def _repr_html_(self) -> str:
            return self.to_html()

    KinedynAnimation.__module__, KinedynAnimation.__qualname__ = __name__, "KinedynAnimation"
    globals()["KinedynAnimation"] = KinedynAnimation
    return KinedynAnimation


def animate(robot, result, path=None, *, fps: int = 20, max_frames: int = 60, dpi: int = 72):
    """An animation of a simulation (or a trajectory): the arm moving, with its time.

    Args:
        robot: the simulated :class:`~kinedyn.Robot`.
        result: a SimulationResult of one run, or a trajectory object.
        path: ``*.gif`` (written with pillow), ``*.html`` (a self-contained page: every
            frame embedded, the player's script and style inline, nothing fetched from a
            network), or None (nothing written).
        fps: frames per second; the run is subsampled to at most ``max_frames`` frames.
        dpi: resolution of the frames [dots per inch].

    Returns:
        a :class:`KinedynAnimation` (a :class:`matplotlib.animation.FuncAnimation`): as
        the last expression of a Jupyter cell it shows as that HTML player
        (``_repr_html_``); ``.to_html()`` gives the page.
    """
    _mpl()
    from matplotlib.animation import PillowWriter

    if path is not None:
        path = Path(path)
        if path.suffix.lower() not in (".gif", ".html", ".htm"):
            raise ArgumentError("path", str(path), "animate writes .gif or .html files, given "
                                f"{path.suffix or 'no suffix'!r}")
    t, q, _, _ = _series(result)
    keep = np.all(np.isfinite(q), axis=1)
    t, q = t[keep], q[keep]
    idx = np.unique(np.linspace(0, len(t) - 1, min(len(t), int(max_frames))).astype(int))
    fig = arm(robot, q[idx[0]])
    ax = fig.axes[0]
    line = ax.lines[0]
    flat = ax.name != "3d"
    pts_all = np.array([_chain(robot, q[k])[0] for k in idx])
    reach = float(np.max(np.linalg.norm(pts_all - pts_all[:, :1], axis=2))) or 1.0
    if flat:
        ax.set_xlim(-1.1 * reach, 1.1 * reach)
        ax.set_ylim(-1.1 * reach, 1.1 * reach)
        trace, = ax.plot([], [], "-", color="C1", lw=1, alpha=0.6)
    else:  # every frame inside the box, not only the first
        _cube(ax, pts_all.reshape(-1, 3), 0.05 * reach)
        trace, = ax.plot([], [], [], "-", color="C1", lw=1, alpha=0.6)
    for extra in ax.lines[1:]:
        if extra is not trace:
            extra.set_visible(False)
    title = ax.set_title("", fontsize=9)

    def frame(m):
        p = pts_all[m]
        tip = pts_all[:m + 1, -1]
        if flat:
            line.set_data(p[:, 0], p[:, 1])
            trace.set_data(tip[:, 0], tip[:, 1])
        else:
            line.set_data_3d(p[:, 0], p[:, 1], p[:, 2])
            trace.set_data_3d(tip[:, 0], tip[:, 1], tip[:, 2])
        title.set_text(f"{robot.name}   t = {t[idx[m]]:.2f} s")
        return line, trace, title

    anim = _animation_class()(fig, frame, frames=len(idx), interval=1000 / fps, blit=False)
    anim._kinedyn_fps, anim._kinedyn_dpi = fps, dpi
    if path is not None and path.suffix.lower() == ".gif":
        anim.save(str(path), writer=PillowWriter(fps=fps), dpi=dpi)
    elif path is not None:
        path.write_text(anim.to_html())
    return anim


def summary(robot, result, *, title: str | None = None):
    """One figure of a controlled run: joint positions (dashed: the reference of the run's
    controller, ``result.reference``, or its set point), the tracking error of a run that
    follows a trajectory, torques, and ``V(t)``; a planar arm is also drawn at its first
    and last configurations.

    Returns:
        the Figure; ``fig.axes`` are [q, tau, V] (+ the arm) (+ the tracking error
        ``e = q_r - q``, drawn under q): in the q axes line ``j`` is joint ``j``, in the V
        axes line 0 is ``result.V``; the reference's lines have ``gid`` ``"reference"``
        (a set point's ``"set point"``).
    """
    from kinedyn.control.result import SimulationResult
    from kinedyn.kinematics import link_poses

    if not isinstance(result, SimulationResult) or result.q.ndim != 2:
        raise ArgumentError("result", result, "expected the SimulationResult of one run")
    if result.q.shape[1] != robot.n:
        raise ShapeError("robot", f"a robot of the run's {result.q.shape[1]} joints", robot.n)
    flat = _is_planar(robot, link_poses(robot, np.zeros(robot.n)))
    ref, set_point = _reference(result)
    tracking = ref is not None and not set_point
    rows = 4 if tracking else 3
    fig = _figure(figsize=(12 if flat else 9, 2.2 * rows), layout="constrained")
    grid = fig.add_gridspec(rows, 2 if flat else 1, width_ratios=[1.5, 1] if flat else None)
    t, n = result.t, robot.n
    u = _units(robot, n)
    first = 2 if tracking else 1  # the row of tau
    aq = fig.add_subplot(grid[0, 0])
    at = fig.add_subplot(grid[first, 0], sharex=aq)
    av = fig.add_subplot(grid[first + 1, 0], sharex=aq)
    for j in range(n):
        aq.plot(t, result.q[:, j], color=f"C{j % 10}", label=robot.joints[j].name)
        at.plot(t, result.tau[:, j], color=f"C{j % 10}")
    aq.set_ylabel(f"q [{u['q']}]")
    handles, labels = list(aq.lines[:n]), [j.name for j in robot.joints]
    if ref is not None:
        kind = "set point" if set_point else "reference"
        handles.append(_reference_lines(aq, t, ref.q(t), n, kind))
        labels.append(kind)
    _legend(aq, handles, labels)
    at.set_ylabel(f"tau [{u['tau']}]")
    if result.V is not None:
        av.plot(t, result.V, color="C3", label="V")
        ok = np.isfinite(result.V)
        if ok.any() and np.all(result.V[ok] > 0):
            av.set_yscale("log")
        av.set_ylabel("Lyapunov V")
        av.legend(loc="best", fontsize=7)
    else:
        av.plot(t, result.energy, color="C0", label="K + P")
        av.set_ylabel("energy [J]")
    av.set_xlabel("t [s]")
    for a in (aq, at, av):
        a.grid(True, alpha=0.3)
    for a in (aq, at):  # (they share av's time axis)
        a.tick_params(labelbottom=False)
    if flat:
        aa = fig.add_subplot(grid[:, 1])
        good = np.flatnonzero(np.all(np.isfinite(result.q), axis=1))
        arm(robot, result.q[good[0]], ax=aa, color="0.7", label="start")
        arm(robot, result.q[good[-1]], ax=aa, color="C0", label="end")
        every = good[::max(1, len(good) // 200)]
        tips = np.array([_chain(robot, result.q[k])[0][-1] for k in every])
        aa.plot(tips[:, 0], tips[:, 1], "-", color="C1", lw=1, label="tool path")
        aa.legend(loc="best", fontsize=7)
        aa.set_title("arm: start (grey) and end", fontsize=9)
    if tracking:
        ae = fig.add_subplot(grid[1, 0], sharex=aq)
        e = ref.q(t) - result.q
        for j in range(n):
            ae.plot(t, e[:, j], color=f"C{j % 10}")
        ae.set_ylabel(f"e = q_r - q [{u['q']}]")
        ae.grid(True, alpha=0.3)
        ae.tick_params(labelbottom=False)
    if title:
        fig.suptitle(title, fontsize=10)
    return fig
