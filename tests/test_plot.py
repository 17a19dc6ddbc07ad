"""kinedyn.plot, headless: each figure holds what it claims (the arm line ends at fk's
position, the V line is result.V, ...), and saved images are real, non-blank images."""
import re
import sys

import numpy as np
import pytest

pytest.importorskip("matplotlib")
PIL = pytest.importorskip("PIL.Image")

import kinedyn as kd  # noqa: E402
from kinedyn import cli, plot  # noqa: E402
from kinedyn import trajectory as tj  # noqa: E402
from kinedyn.control import PDGravity, simulate  # noqa: E402

ARM = kd.models.planar2r()
PUMA = kd.models.load("puma560")
QP = np.array([0.1, 0.5, -1.0, 0.2, 0.6, 0.1])


@pytest.fixture(scope="module")
def run():
    ctl = PDGravity(ARM, [60.0, 40.0], [12.0, 8.0], [0.8, -0.4])
    return simulate(ARM, [0.0, 0.0], [0.0, 0.0], np.linspace(0, 2, 401), ctl, method="rk4",
                    substeps=5)


def _image(path, size=None):
    im = PIL.open(path)
    im.load()
    if size is not None:
        assert im.size == size
    a = np.asarray(im.convert("RGB"), dtype=float)
    assert a.std() > 5.0, "a blank image"
    return im


def test_planar_arm_line_ends_at_fk(tmp_path):
    q = np.array([0.4, 0.9])
    fig = plot.arm(ARM, q)
    line = fig.axes[0].lines[0]
    assert line.get_label() == "arm"
    x, y = line.get_data()
    np.testing.assert_allclose([x[-1], y[-1]], kd.fk(ARM, q)[:2, 3], atol=1e-14)
    P = kd.link_poses(ARM, q)
    np.testing.assert_allclose(np.c_[x[:-1], y[:-1]], P[:, :2, 3], atol=1e-14)
    assert fig.axes[0].name != "3d"
    path = tmp_path / "arm.png"
    fig.savefig(path, dpi=50)
    _image(path, (250, 250))


def test_3d_arm_with_frames():
    fig = plot.arm(PUMA, QP)
    ax = fig.axes[0]
    assert ax.name == "3d"
    x, y, z = ax.lines[0].get_data_3d()
    np.testing.assert_allclose([x[-1], y[-1], z[-1]], kd.fk(PUMA, QP)[:3, 3], atol=1e-14)
    # three axes per frame: base + 6 links
    assert len(ax.lines) == 1 + 3 * 7
    # the z axis drawn at link 3 is that frame's z axis
    P = kd.link_poses(PUMA, QP)
    xs, ys, zs = ax.lines[1 + 3 * 3 + 2].get_data_3d()
    d = np.array([xs[1] - xs[0], ys[1] - ys[0], zs[1] - zs[0]])
    np.testing.assert_allclose(d / np.linalg.norm(d), P[3, :3, 2], atol=1e-12)


def test_workspace_points_are_fk_of_the_samples():
    fig = plot.workspace(ARM, samples=500)
    pts = fig.axes[0].collections[0].get_offsets()
    np.testing.assert_allclose(pts, kd.fk(ARM, fig.kinedyn_q)[:, :2, 3], atol=1e-14)
    r = np.linalg.norm(pts, axis=1)
    assert r.max() <= 2.0 + 1e-12 and r.max() > 1.9


def test_workspace_of_a_spatial_arm_is_a_3d_cloud():
    fig = plot.workspace(PUMA, samples=400, seed=3)
    ax = fig.axes[0]
    assert ax.name == "3d"
    xs, ys, zs = (np.asarray(v) for v in ax.collections[0]._offsets3d)
    np.testing.assert_allclose(np.c_[xs, ys, zs], kd.fk(PUMA, fig.kinedyn_q)[:, :3, 3],
                               atol=1e-14)
    q = fig.kinedyn_q
    assert q.shape == (400, 6)
    assert np.all(q >= PUMA.lower) and np.all(q <= PUMA.upper)
    # the box holds every point
    for lim, v in zip((ax.get_xlim(), ax.get_ylim(), ax.get_zlim()), (xs, ys, zs)):
        assert lim[0] <= v.min() and v.max() <= lim[1]
    gantry = kd.Robot.from_dh([(0, -np.pi / 2, 0, 0, "prismatic"), (0, 0, 0, 0, "prismatic")],
                              name="gantry")
    with pytest.raises(kd.ArgumentError, match="prismatic without limits"):
        plot.workspace(gantry)
    # a helical joint slides too, and is named as what it is
    S = np.array([[0.0, 0.0, 1.0, 0.0, 0.0, 0.05]]).T
    screw = kd.Robot.from_screws(S, np.eye(4), name="screw")
    with pytest.raises(kd.ArgumentError, match="'joint1' is helical without limits"):
        plot.workspace(screw)


def test_trajectories_lines_are_the_run(run):
    fig = plot.trajectories(run)
    assert len(fig.axes) == 3
    for k, y in enumerate((run.q, run.qd, run.tau)):
        for j in range(2):
            np.testing.assert_array_equal(fig.axes[k].lines[j].get_ydata(), y[:, j])
    tr = tj.quintic([0.0, 0.0], [1.0, -1.0], 2.0)
    fig = plot.trajectories(tr)
    assert len(fig.axes) == 2
    t = fig.axes[0].lines[0].get_xdata()
    np.testing.assert_allclose(fig.axes[1].lines[1].get_ydata(), tr.qd(t)[:, 1])


def test_lyapunov_lines_are_v_vdot_and_energy(run, tmp_path):
    fig = plot.lyapunov(run)
    a0, a1, a2 = fig.axes
    np.testing.assert_array_equal(a0.lines[0].get_ydata(), run.V)
    np.testing.assert_array_equal(a1.lines[0].get_ydata(), run.Vdot)
    np.testing.assert_array_equal(a2.lines[0].get_ydata(), run.energy)
    assert a0.get_yscale() == "log"
    fig.savefig(tmp_path / "v.png", dpi=40)
    _image(tmp_path / "v.png", (280, 260))
    free = simulate(ARM, [0.0, 0.0], [0.0, 0.0], np.linspace(0, 0.1, 11), method="rk4")
    with pytest.raises(kd.ArgumentError, match="no Lyapunov"):
        plot.lyapunov(free)


def test_ik_branches_draws_every_solution_ending_at_the_target():
    target = np.array([1.2, 0.7])
    fig = plot.ik_branches(ARM, target)
    sols = fig.kinedyn_solutions
    assert len(sols) == 2
    ax = fig.axes[0]
    arms = [ln for ln in ax.lines if ln.get_label().startswith("solution")]
    assert len(arms) == 2
    for ln, q in zip(arms, sols):
        x, y = ln.get_data()
        np.testing.assert_allclose([x[-1], y[-1]], target, atol=1e-9)
        np.testing.assert_allclose([x[1], y[1]], kd.link_poses(ARM, q)[1, :2, 3], atol=1e-12)
    assert ax.lines[-1].get_label() == "target"
    with pytest.raises(kd.UnreachableError):
        plot.ik_branches(ARM, [3.0, 0.0])


def test_summary_figure(run, tmp_path):
    fig = plot.summary(ARM, run, title="t")
    np.testing.assert_array_equal(fig.axes[2].lines[0].get_ydata(), run.V)
    x, y = fig.axes[3].lines[0 + 2].get_data()  # the end arm, after the start arm's 2 lines
    np.testing.assert_allclose([x[-1], y[-1]], kd.fk(ARM, run.q[-1])[:2, 3], atol=1e-14)
    fig.savefig(tmp_path / "s.png", dpi=30)
    _image(tmp_path / "s.png")


def test_animation_gif_and_html(run, tmp_path):
    gif = tmp_path / "run.gif"
    anim = plot.animate(ARM, run, gif, max_frames=12, dpi=40)
    im = _image(gif, (200, 200))
    assert im.n_frames == 12
    # the last frame's arm is the run's last configuration
    line = anim._fig.axes[0].lines[0]
    x, y = line.get_data()
    np.testing.assert_allclose([x[-1], y[-1]], kd.fk(ARM, run.q[-1])[:2, 3], atol=1e-12)
    html = tmp_path / "run.html"
    plot.animate(ARM, run, html, max_frames=5, dpi=30)
    text = html.read_text()
    assert text.count("data:image/png;base64") == 5 and "<script" in text
    assert not URL.search(text), URL.search(text)  # self-contained
    with pytest.raises(kd.ArgumentError, match=".gif or .html"):
        plot.animate(ARM, run, tmp_path / "run.mp4")


URL = re.compile(r"""(?:src|href)\s*=\s*["']?\s*(?:https?:)?//|https?://|@import""",
                 re.IGNORECASE)


def test_html_animation_fetches_nothing(run, tmp_path):
    """matplotlib's player links Font Awesome's stylesheet on a CDN; ours has no URL at all
    (parsed: every src/href attribute is a data: URI or a fragment) and text buttons."""
    from html.parser import HTMLParser

    anim = plot.animate(ARM, run, max_frames=4, dpi=30)
    page = anim._repr_html_()
    assert page == anim.to_html()
    assert not URL.search(page)
    assert not URL.search(anim.to_jshtml())  # matplotlib's own entry point too
    refs = []

    class Refs(HTMLParser):
        def handle_starttag(self, tag, attrs):
            refs.extend((tag, v) for k, v in attrs if k in ("src", "href") and v)

    Refs().feed(page)
    assert all(v.startswith(("data:", "#")) for _, v in refs), refs
    assert "fa fa-" not in page and "&#9654;" in page  # the buttons are glyphs


def test_figures_display_in_jupyter(run):
    """IPython shows an object by its _repr_png_: every figure has one (no pyplot)."""
    import io

    figs = [plot.arm(ARM, [0.3, 0.2]), plot.arm(PUMA, QP), plot.trajectories(run),
            plot.lyapunov(run), plot.summary(ARM, run), plot.workspace(ARM, samples=50),
            plot.ik_branches(ARM, [1.2, 0.7])]
    for fig in figs:
        png = fig._repr_png_()
        assert png.startswith(b"\x89PNG\r\n\x1a\n")
        im = PIL.open(io.BytesIO(png))
        assert min(im.size) > 100
    import pickle

    assert isinstance(pickle.loads(pickle.dumps(figs[0])), type(figs[0]))


def test_3d_arm_figures_are_large_enough():
    for fig in (plot.arm(PUMA, QP), plot.workspace(PUMA, samples=50)):
        w, h = fig.get_size_inches()
        assert min(w, h) >= 8.0
        ax = fig.axes[0]
        x0, y0, x1, y1 = ax.get_position().extents
        assert x1 - x0 >= 0.95 and y1 - y0 >= 0.9  # the 3-D axes fills its figure
    pa = kd.models.load("panda")
    q = np.full(7, 0.3)
    ax = plot.arm(pa, q).axes[0]
    pts = np.vstack([kd.link_poses(pa, q)[:, :3, 3], kd.fk(pa, q)[:3, 3]])
    # a cube around the arm: its longest side fills at least 3/4 of the box
    side = ax.get_xlim()[1] - ax.get_xlim()[0]
    assert np.ptp(pts, axis=0).max() >= 0.75 * side
    for lim, k in ((ax.get_xlim(), 0), (ax.get_ylim(), 1), (ax.get_zlim(), 2)):
        assert lim[0] <= pts[:, k].min() and pts[:, k].max() <= lim[1]
        assert lim[1] - lim[0] == pytest.approx(side)


UR5 = kd.models.load("ur5")  # URDF joint names: shoulder_pan_joint, ...


@pytest.fixture(scope="module")
def ur5_tracking():
    from kinedyn.control import ComputedTorque

    tr = tj.quintic(np.zeros(6), np.full(6, 0.5), 1.0)
    ctl = ComputedTorque(UR5, 100.0, 20.0, tr)
    return simulate(UR5, np.full(6, 0.05), np.zeros(6), np.linspace(0, 1, 101), ctl,
                    method="rk4"), tr


def _inside(inner, outer, tol=1.0):
    return (inner.x0 >= outer.x0 - tol and inner.y0 >= outer.y0 - tol
            and inner.x1 <= outer.x1 + tol and inner.y1 <= outer.y1 + tol)


def test_legends_fit_long_urdf_joint_names(ur5_tracking):
    res, _ = ur5_tracking
    for fig in (plot.trajectories(res, robot=UR5), plot.summary(UR5, res)):
        fig.canvas.draw()
        r = fig.canvas.get_renderer()
        legends = [lg for ax in fig.axes if (lg := ax.get_legend()) is not None
                   and "shoulder_pan_joint" in [t.get_text() for t in lg.get_texts()]]
        assert len(legends) == 1
        box = legends[0].get_window_extent(r)
        assert _inside(box, fig.bbox), (box, fig.bbox)  # on the figure
        for ax in fig.axes:  # and over no curve's axes
            assert not box.overlaps(ax.get_window_extent(r)), ax.get_ylabel()


def test_tracking_run_draws_reference_and_error(ur5_tracking):
    res, tr = ur5_tracking
    assert res.reference is tr
    t = res.t
    fig = plot.trajectories(res, robot=UR5)
    assert len(fig.axes) == 4
    aq, aqd, _, ae = fig.axes
    assert ae.get_ylabel() == "e = q_r - q [rad]"
    for j in range(6):
        np.testing.assert_array_equal(ae.lines[j].get_ydata(), tr.q(t)[:, j] - res.q[:, j])
    ref_q = [ln for ln in aq.lines if ln.get_gid() == "reference"]
    ref_qd = [ln for ln in aqd.lines if ln.get_gid() == "reference"]
    assert len(ref_q) == len(ref_qd) == 6 and ref_q[0].get_linestyle() == "--"
    np.testing.assert_allclose(np.array([ln.get_ydata() for ln in ref_q]).T, tr.q(t))
    np.testing.assert_allclose(np.array([ln.get_ydata() for ln in ref_qd]).T, tr.qd(t))
    assert "reference" in [x.get_text() for x in aq.get_legend().get_texts()]
    fig = plot.summary(UR5, res)
    assert len(fig.axes) == 4  # q, tau, V, then the error (a spatial arm: no arm panel)
    e = fig.axes[3]
    assert e.get_ylabel().startswith("e = q_r - q")
    np.testing.assert_array_equal(e.lines[0].get_ydata(), tr.q(t)[:, 0] - res.q[:, 0])
    assert sum(ln.get_gid() == "reference" for ln in fig.axes[0].lines) == 6


def test_regulation_run_draws_its_set_point(run):
    q_des = np.array([0.8, -0.4])
    np.testing.assert_array_equal(run.reference.q(0.0), q_des)
    for fig in (plot.trajectories(run, robot=ARM), plot.summary(ARM, run)):
        aq = fig.axes[0]
        sp = [ln for ln in aq.lines if ln.get_gid() == "set point"]
        assert len(sp) == 2
        for j in range(2):
            np.testing.assert_array_equal(sp[j].get_ydata(), np.full(run.t.size, q_des[j]))
        assert not any(ln.get_gid() == "reference" for a in fig.axes for ln in a.lines)
        assert "set point" in [x.get_text() for x in aq.get_legend().get_texts()]
    assert len(plot.trajectories(run).axes) == 3  # no error axes for a set point
    free = simulate(ARM, [0.0, 0.0], [0.0, 0.0], np.linspace(0, 0.1, 11), method="rk4")
    assert free.reference is None
    custom = simulate(ARM, [0.0, 0.0], [0.0, 0.0], np.linspace(0, 0.1, 11),
                      lambda t, q, qd: -qd, method="rk4")
    assert custom.reference is None
    batch = simulate(ARM, np.zeros((2, 2)), [0.0, 0.0], np.linspace(0, 0.1, 11),
                     PDGravity(ARM, 60.0, 12.0, q_des), method="rk4", substeps=5)
    np.testing.assert_array_equal(batch.reference.q(0.0), q_des)


def test_units_in_labels(run):
    fig = plot.trajectories(run, robot=ARM)
    labels = [a.get_ylabel() for a in fig.axes]
    assert labels == ["q [rad]", "qd [rad/s]", "tau [N m]"]
    assert not any("[/s]" in x for x in labels)
    assert [x.get_text() for x in fig.axes[0].get_legend().get_texts()][:2] == [
        ARM.joints[0].name, ARM.joints[1].name]
    gantry = kd.Robot.from_dh([(0, -np.pi / 2, 0, 0, "prismatic"), (0, 0, 0, 0, "prismatic")],
                              name="gantry")
    tr = tj.quintic([0.0, 0.0], [0.2, 0.1], 1.0)
    labels = [a.get_ylabel() for a in plot.trajectories(tr, robot=gantry).axes]
    assert labels == ["q [m]", "qd [m/s]"]
    scara = kd.models.load("scara")  # joint 3 prismatic
    tr4 = tj.quintic(np.zeros(4), np.full(4, 0.1), 1.0)
    labels = [a.get_ylabel() for a in plot.trajectories(tr4, robot=scara).axes]
    assert labels == ["q [rad; joint 3 in m]", "qd [rad/s; joint 3 in m/s]"]
    labels = [a.get_ylabel() for a in plot.trajectories(tr4).axes]  # no robot: both
    assert labels == ["q [rad or m]", "qd [rad/s or m/s]"]
    fig = plot.summary(ARM, run)
    assert fig.axes[0].get_ylabel() == "q [rad]" and fig.axes[1].get_ylabel() == "tau [N m]"


def test_plot_argument_errors(run):
    with pytest.raises(kd.ShapeError, match="robot"):
        plot.trajectories(run, robot=PUMA)
    with pytest.raises(kd.ShapeError, match="names"):
        plot.trajectories(run, names=["a"])
    with pytest.raises(kd.ShapeError, match="robot"):
        plot.summary(PUMA, run)


def test_missing_matplotlib_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "matplotlib", None)
    with pytest.raises(ImportError, match=r"kinedyn\[plot\]"):
        plot.arm(ARM, [0.0, 0.0])


def test_bad_inputs():
    with pytest.raises(kd.ShapeError, match="q"):
        plot.arm(ARM, [0.0, 0.0, 0.0])
    with pytest.raises(kd.ShapeError, match="q"):
        plot.arm(ARM, [np.nan, 0.0])
    with pytest.raises(kd.ArgumentError, match="SimulationResult"):
        plot.trajectories(np.zeros(3))
    with pytest.raises(kd.ArgumentError, match="samples"):
        plot.workspace(ARM, samples=0)


# -- the command line --------------------------------------------------------------------------

def test_cli_plot(tmp_path, capsys):
    out = tmp_path / "arm.png"
    assert cli.main(["plot", "planar2r", "--q", "0.3", "0.5", "--out", str(out)]) == 0
    assert str(out) in capsys.readouterr().out
    _image(out)
    out3 = tmp_path / "puma.png"
    assert cli.main(["plot", "puma560", "--q", *map(str, QP), "--out", str(out3), "--json"]) == 0
    import json
    data = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(data["tool_position"], kd.fk(PUMA, QP)[:3, 3])
    _image(out3)
    assert cli.main(["plot", "planar2r", "--workspace", "--out", str(tmp_path / "w.png")]) == 0
    # a spatial arm's workspace: the 3-D cloud under the arm
    assert cli.main(["plot", "puma560", "--workspace", "--out", str(tmp_path / "w3.png")]) == 0
    _image(tmp_path / "w3.png")


def test_cli_plot_errors(tmp_path, capsys):
    assert cli.main(["plot", "planar2r", "--q", "0.3", "--out", str(tmp_path / "a.png")]) == 1
    assert "--q needs 2 values" in capsys.readouterr().err
    assert cli.main(["plot", "planar2r", "--q", "0.3", "0.2"]) == 1
    assert "--out" in capsys.readouterr().err
    assert cli.main(["plot", "gantry.urdf", "--out", str(tmp_path / "a.png")]) == 1
    err = capsys.readouterr().err
    assert "gantry.urdf" in err and err.count("\n") == 1
    assert cli.main(["plot", "planar2r", "--out", str(tmp_path / "no" / "a.png")]) == 1
    assert capsys.readouterr().err.startswith("kinedyn: error:")
