"""kinedyn.view: the viewer's nodes are fk (and Pinocchio's placements of the URDF's visual
geometries, merged links included), the meshes are found and read, the HTML export holds the
scene and the motion, and the CLI. No display and no network: the live viewer's server
listens on 127.0.0.1 and no browser connects (tests/test_view_browser.py renders the pages)."""
from __future__ import annotations

import base64
import re
from pathlib import Path

import numpy as np
import pytest

import kinedyn as kd
from kinedyn.cli import main
from tests.conftest import PANDA_URDF, UR5_URDF, erd_urdf

pytest.importorskip("viser")
pytest.importorskip("trimesh")

from kinedyn.view import _draw, export  # noqa: E402
from kinedyn.view.meshes import urdf_visuals  # noqa: E402


def _pose(wxyz, position) -> np.ndarray:
    w, x, y, z = np.asarray(wxyz, float)
    X = np.eye(4)
    X[:3, :3] = kd.spatial.quat_to_matrix(np.array([x, y, z, w]))
    X[:3, 3] = position
    return X


def _node_poses(viewer):
    """World poses the viewer's scene tree gives each link frame and each shape."""
    frames = np.array([_pose(h.wxyz, h.position) for h in viewer._handles.frames])
    shapes = np.array([frames[v.frame] @ _pose(h.wxyz, h.position)
                       for v, h in zip(viewer.scene.visuals, viewer._handles.visuals)])
    return frames, shapes


@pytest.fixture
def viewer_of():
    made = []

    def make(*args, **kwargs):
        v = kd.view.show(*args, port=export._free_port(), **kwargs)
        made.append(v)
        return v

    yield make
    for v in made:
        v.close()


def _random_q(robot, rng):
    lo = np.where(np.isfinite(robot.lower), robot.lower, -np.pi)
    hi = np.where(np.isfinite(robot.upper), robot.upper, np.pi)
    return lo + (hi - lo) * rng.uniform(0.1, 0.9, robot.n)


def _pinocchio_visuals(path: str, robot, q):
    """Pinocchio's world placement of every visual geometry of the URDF at kinedyn's ``q``
    (the joints kinedyn locks, the Panda's fingers, at 0): name -> (4, 4)."""
    pin = pytest.importorskip("pinocchio")
    share = str(Path(path).parents[4])  # .../share holds example-robot-data/robots/...
    model = pin.buildModelFromUrdf(path)
    geom = pin.buildGeomFromUrdf(model, path, pin.GeometryType.VISUAL, package_dirs=[share])
    qp = pin.neutral(model)
    for j, v in zip(robot.joints, q):
        qp[model.joints[model.getJointId(j.name)].idx_q] = v
    data, gdata = model.createData(), pin.GeometryData(geom)
    pin.forwardKinematics(model, data, qp)
    pin.updateGeometryPlacements(model, data, geom, gdata)
    return {g.name: gdata.oMg[k].homogeneous for k, g in enumerate(geom.geometryObjects)}


@pytest.mark.parametrize("relpath", [UR5_URDF, PANDA_URDF], ids=["ur5", "panda"])
def test_viewer_nodes_are_fk_and_pinocchio_placements(relpath, rng, viewer_of):
    path = erd_urdf(relpath)
    robot = kd.Robot.from_urdf(path)
    q = _random_q(robot, rng)
    v = viewer_of(robot, q)
    assert v.scene.meshes == "visual" and v.scene.success, v.scene.message
    for qq in (q, _random_q(robot, rng)):
        if qq is not q:  # the joint sliders move the arm
            for s, x in zip(v.sliders, qq):
                s.value = float(x)
            qq = np.array([s.value for s in v.sliders])  # as the sliders' steps keep it
        frames, shapes = _node_poses(v)
        np.testing.assert_allclose(frames, kd.link_poses(robot, qq), atol=1e-12)
        np.testing.assert_allclose(frames[-1] @ robot.tool, kd.fk(robot, qq), atol=1e-12)
        oMg = _pinocchio_visuals(path, robot, qq)
        # one shape per sub-mesh of a file: each sits at its URDF visual's placement
        ours = {}
        for vis, X in zip(v.scene.visuals, shapes):
            k = int(re.search(r"/visual(\d+)_", vis.name).group(1))
            ours.setdefault(f"{vis.body}_{k}", X)
            np.testing.assert_allclose(X, ours[f"{vis.body}_{k}"], atol=1e-12)
        assert set(ours) == set(oMg)  # every visual, the merged links' (hand, fingers) too
        for name, X in ours.items():
            np.testing.assert_allclose(X, oMg[name], atol=1e-9, err_msg=name)
    if relpath == PANDA_URDF:
        bodies = {vis.body for vis in v.scene.visuals}
        assert {"panda_hand", "panda_leftfinger", "panda_rightfinger"} <= bodies


@pytest.mark.parametrize("name, relpath", [("ur5", UR5_URDF), ("panda", PANDA_URDF)])
def test_builtin_dh_models_wear_the_urdf_meshes(name, relpath, rng):
    """The built-in DH ur5 and panda get example-robot-data's meshes on their own frames: at
    any q each shape sits where it sits on the URDF's robot, moved into the DH base."""
    dh = kd.models.load(name)
    urdf = kd.Robot.from_urdf(erd_urdf(relpath))
    from kinedyn.view.scene import BUILTIN_URDF

    X_KU = BUILTIN_URDF[name][1]()
    q = _random_q(dh, rng)
    ours = kd.view.scene(name, q)
    ref = kd.view.scene(urdf, q)
    assert ours.meshes == "visual" and "example-robot-data" in ours.message
    assert [v.name for v in ours.visuals] == [v.name for v in ref.visuals]
    np.testing.assert_allclose(ours.visual_poses(), X_KU @ ref.visual_poses(), atol=1e-9)
    if name == "ur5":  # the base really is turned: a wrong X_KU would not pass above
        assert not np.allclose(X_KU, np.eye(4))


def test_dh_robot_primitives_sit_on_the_joint_axes(rng, viewer_of):
    robot = kd.models.load("puma560")
    q = _random_q(robot, rng)
    v = viewer_of("puma560", q)
    assert v.scene.meshes == "primitives"
    frames, shapes = _node_poses(v)
    X = kd.link_poses(robot, q)
    np.testing.assert_allclose(frames, X, atol=1e-12)
    for i, j in enumerate(robot.joints):
        k = [m for m, vis in enumerate(v.scene.visuals) if vis.name == f"joint{i}_{j.name}"]
        S = shapes[k[0]]
        axis_world = X[i + 1, :3, :3] @ j.axis
        np.testing.assert_allclose(S[:3, 2], axis_world / np.linalg.norm(axis_world), atol=1e-12)
        np.testing.assert_allclose(S[:3, 3], (X[i + 1] @ np.append(j.point, 1))[:3], atol=1e-12)


def test_time_slider_plays_a_trajectory(viewer_of):
    robot = kd.models.load("planar2r")
    traj = kd.trajectory.quintic([0.0, 0.0], [1.0, -0.5], 2.0)
    v = viewer_of(robot, motion=traj, path=True)
    assert v.scene.motion.t[0] == 0.0 and v.scene.motion.t[-1] == 2.0
    assert v.scene.path.shape == (len(v.scene.motion.t), 3)
    v.time_slider.value = 1.3
    q_t = traj(np.array(1.3))[0]
    frames, _ = _node_poses(v)
    np.testing.assert_allclose(frames, kd.link_poses(robot, q_t), atol=2e-3)  # linear between
    np.testing.assert_allclose([s.value for s in v.sliders], q_t, atol=2e-3)  # samples
    with pytest.raises(kd.ArgumentError, match="no motion"):
        viewer_of(robot).set_time(0.5)
    with pytest.raises(kd.ShapeError, match=r"q: expected shape \(2,\)"):
        v.set_q([1.0, 2.0, 3.0])


def _recording(page: str) -> dict:
    """The scene recording a page carries (viser's format: zstd over msgpack)."""
    import msgspec
    import zstandard

    data = base64.b64decode(re.search(r'__VISER_EMBED_DATA__="([^"]+)"', page).group(1))
    inner = zstandard.ZstdDecompressor().decompress(data[8:],
                                                    max_output_size=int.from_bytes(data[:8],
                                                                                   "little"))
    head = int.from_bytes(inner[:8], "little")
    return msgspec.msgpack.decode(inner[8:8 + head])


def test_html_export_holds_the_animation(tmp_path):
    robot = kd.models.load("planar2r")
    t = np.linspace(0.0, 1.0, 201)
    q = np.column_stack([np.sin(t), t ** 2])
    out = tmp_path / "run.html"
    page = kd.view.to_html(robot, out, motion=(t, q), fps=20)
    assert out.read_text(encoding="utf-8") == page
    rec = _recording(page)
    assert rec["durationSeconds"] == pytest.approx(1.0)
    # the last pose recorded for each link frame is the motion's last configuration
    last = {}
    for _, msg in rec["messages"]:
        props = msg.get("props") if isinstance(msg.get("props"), dict) else msg
        name = msg.get("name")
        if isinstance(name, str) and name.startswith("/robot/f") and "position" in props:
            last[name] = np.asarray(props["position"], float)
    X = kd.link_poses(robot, q[-1])
    for k in range(1, robot.n + 1):  # (the base frame never moves: sent once)
        np.testing.assert_allclose(last[f"/robot/f{k}"], X[k, :3, 3], atol=1e-6)
    times = sorted({tm for tm, _ in rec["messages"]})
    assert 15 <= len(times) <= 25  # about fps frames per second, not the 201 samples
    static = kd.view.to_html(robot, q=q[0])
    assert _recording(static)["durationSeconds"] == 0.0


def test_html_is_self_contained_and_embeds_in_notebooks():
    s = kd.view.scene(kd.Robot.from_urdf(erd_urdf(UR5_URDF)))
    page = s.to_html()
    assert page.lower().startswith("<!doctype html>")
    # nothing to fetch in the page's markup (tests/test_view_browser.py watches the network)
    for pattern in (r"""(src|href)\s*=\s*["']?(https?:)?//""", r"""fetch\(\s*["']https?:""",
                    r"""import\s*\(?\s*["']https?:""", r"<link[^>]+stylesheet"):
        assert not re.search(pattern, page, re.I), pattern
    rec = _recording(page)
    assert "http" not in repr(rec["messages"])[:10**7]  # the meshes are inline buffers
    shown = s._repr_html_()
    assert shown.startswith("<iframe srcdoc=") and "__VISER_EMBED_DATA__" in shown
    assert "<script" not in shown  # escaped into the attribute, not run by the notebook


def test_meshes_found_by_package_and_relative_paths(tmp_path, monkeypatch):
    trimesh = pytest.importorskip("trimesh")
    pkg = tmp_path / "ros" / "my_pkg"
    (pkg / "meshes").mkdir(parents=True)
    trimesh.creation.box(extents=(0.1, 0.2, 0.3)).export(pkg / "meshes" / "box.stl")
    trimesh.creation.icosphere(radius=0.05).export(pkg / "meshes" / "ball.obj")
    urdf = tmp_path / "robot" / "arm.urdf"
    urdf.parent.mkdir()
    (urdf.parent / "local.stl").write_bytes((pkg / "meshes" / "box.stl").read_bytes())
    urdf.write_text("""<robot name="arm">
  <material name="red"><color rgba="1 0 0 1"/></material>
  <link name="base"><visual><geometry><mesh filename="package://my_pkg/meshes/box.stl"
      scale="2 1 1"/></geometry><material name="red"/></visual></link>
  <link name="l1"><visual><origin xyz="0 0 0.1" rpy="0 0 0.5"/>
      <geometry><mesh filename="local.stl"/></geometry></visual>
    <visual><geometry><cylinder radius="0.02" length="0.3"/></geometry></visual></link>
  <link name="flange"><visual><geometry><mesh filename="package://my_pkg/meshes/ball.obj"/>
      </geometry></visual>
    <visual><geometry><box size="0.01 0.02 0.03"/></geometry></visual></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.2"/><axis xyz="0 0 1"/><limit lower="-3" upper="3" effort="1"
    velocity="1"/></joint>
  <joint name="fix" type="fixed"><parent link="l1"/><child link="flange"/>
    <origin xyz="0.3 0 0" rpy="0 1.5707963267948966 0"/></joint>
</robot>""")
    monkeypatch.setenv("ROS_PACKAGE_PATH", str(tmp_path / "ros"))
    robot = kd.Robot.from_urdf(str(urdf))
    s = kd.view.scene(robot, [0.7])
    assert s.success and s.meshes == "visual", s.message
    by = {v.name: v for v in s.visuals}
    base = by["base/visual0_0"]
    ext = base.geometry.vertices.max(axis=0) - base.geometry.vertices.min(axis=0)
    np.testing.assert_allclose(ext, [0.2, 0.2, 0.3], atol=1e-6)  # scale="2 1 1"
    assert base.geometry.color == (1.0, 0.0, 0.0) and base.frame == 0
    assert by["l1/visual1_0"].geometry.kind == "cylinder"
    # the merged flange's shapes sit at the fixed joint's origin in link l1's frame
    P = s.visual_poses()
    X_l1 = kd.link_poses(robot, [0.7])[1]
    fix = np.eye(4)
    fix[:3, :3] = kd.spatial.rpy_to_matrix(np.array([0, np.pi / 2, 0]))
    fix[:3, 3] = (0.3, 0, 0)
    k = [i for i, v in enumerate(s.visuals) if v.body == "flange"]
    assert len(k) == 2 and all(s.visuals[i].frame == 1 for i in k)
    for i in k:
        np.testing.assert_allclose(P[i], X_l1 @ fix, atol=1e-12)
    # without ROS_PACKAGE_PATH the package is not found: said, and the rest still drawn
    monkeypatch.delenv("ROS_PACKAGE_PATH")
    s2 = kd.view.scene(robot, [0.7])
    assert not s2.success and len(s2.problems) == 2
    assert "my_pkg" in s2.problems[0] and "ROS_PACKAGE_PATH" in s2.problems[0]
    assert len(s2.visuals) == len(s.visuals) - 2
    s3 = kd.view.scene(robot, [0.7], package_paths=[str(tmp_path / "ros")])
    assert s3.success


def test_bad_arguments_say_which():
    ur5 = "ur5"
    with pytest.raises(kd.ShapeError, match=r"q: expected shape \(6,\)"):
        kd.view.scene(ur5, [0.0, 1.0])
    with pytest.raises(kd.ShapeError, match="NaN"):
        kd.view.scene("planar2r", [np.nan, 0.0])
    with pytest.raises(kd.ArgumentError, match="meshes: expected 'visual', 'collision' or None"):
        kd.view.scene(ur5, meshes="pretty")
    with pytest.raises(kd.ArgumentError, match="motion: expected a SimulationResult"):
        kd.view.scene(ur5, motion=42)
    with pytest.raises(kd.ArgumentError, match="motion: a batch of 3 runs"):
        kd.view.scene("planar2r", motion=(np.arange(4.0), np.zeros((3, 4, 2))))
    with pytest.raises(kd.ShapeError, match=r"motion: expected shape t \(T,\) and q \(T, 2\)"):
        kd.view.scene("planar2r", motion=(np.arange(4.0), np.zeros((4, 3))))
    with pytest.raises(kd.ArgumentError, match="motion: times must not decrease"):
        kd.view.scene("planar2r", motion=([0.0, 1.0, 0.5], np.zeros((3, 2))))
    with pytest.raises(kd.ArgumentError, match="path: path=True draws a motion's tool path"):
        kd.view.scene("planar2r", path=True)
    with pytest.raises(kd.ShapeError, match=r"path: expected shape \(k, 3\)"):
        kd.view.scene("planar2r", path=np.zeros((4, 5)))
    with pytest.raises(kd.ArgumentError, match="fps: expected a positive number"):
        kd.view.to_html("planar2r", fps=0)
    with pytest.raises(kd.ArgumentError, match="scene_kwargs: a Scene is already built"):
        kd.view.to_html(kd.view.scene("planar2r"), q=[0.0, 0.0])
    with pytest.raises(kd.ArgumentError, match="speed: expected a positive playback speed"):
        kd.view.show("planar2r", speed=-1.0)
    with pytest.raises(kd.ArgumentError, match="urdf: robot 'puma560' keeps no URDF file"):
        urdf_visuals(kd.models.load("puma560"))
    with pytest.raises(kd.ArgumentError, match="urdf: link 'link1' of robot 'puma560' is not "
                       r"in .*ur5_robot.urdf \(6 of its 6 links"):
        kd.view.scene("puma560", urdf=erd_urdf(UR5_URDF))
    with pytest.raises(kd.ArgumentError, match="meshes: expected 'visual' or 'collision'"):
        urdf_visuals(kd.Robot.from_urdf(erd_urdf(UR5_URDF)), kind="both")


def test_collision_meshes_and_primitives_on_request():
    robot = kd.Robot.from_urdf(erd_urdf(UR5_URDF))
    col = kd.view.scene(robot, meshes="collision")
    assert col.meshes == "collision"
    assert all(".stl" in v.geometry.source for v in col.visuals if v.geometry.kind == "mesh")
    assert [v.geometry.kind for v in col.visuals if v.body == "ee_link"] == ["box"]
    prim = kd.view.scene(robot, meshes=None)
    assert prim.meshes == "primitives" and not any(v.geometry.kind == "mesh"
                                                   for v in prim.visuals)


def test_missing_extra_names_it(monkeypatch):
    import importlib

    real = importlib.import_module

    def no_viser(name, *a, **k):
        if name == "viser":
            raise ImportError("No module named 'viser'")
        return real(name, *a, **k)

    monkeypatch.setattr(importlib, "import_module", no_viser)
    with pytest.raises(ImportError, match=r"pip install 'kinedyn\[view\]'"):
        kd.view.to_html("planar2r")


# -- command line --------------------------------------------------------------------------
def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_cli_view_writes_the_page(tmp_path, capsys):
    out = tmp_path / "x.html"
    code, text, err = run(capsys, "view", "ur5", "--q", "0", "-1.2", "1.4", "-0.6", "1.2", "0",
                          "--html", str(out))
    assert code == 0, err
    assert "written to" in text and "example-robot-data" in text
    page = out.read_text(encoding="utf-8")
    assert "__VISER_EMBED_DATA__" in page
    code, text, err = run(capsys, "view", "puma560", "--deg", "--q", "10", "20", "30", "0", "0",
                          "0", "--meshes", "none", "--json", "--html", str(out))
    assert code == 0, err
    import json

    data = json.loads(text)
    assert data["meshes"] == "primitives"
    np.testing.assert_allclose(data["q"][:3], np.deg2rad([10, 20, 30]))


@pytest.mark.parametrize("argv, message", [
    (["view", "ur5", "--q", "1", "2", "--html", "x.html"],
     "--q needs 6 values (one per joint), given 2"),
    (["view", "nosuch", "--html", "x.html"], "unknown model 'nosuch'"),
    (["view", "ur5", "--html", "x.png"], "--html writes an .html file, given 'x.png'"),
    (["view", "ur5", "--html", "no/such/dir/x.html"], "no such directory"),
    (["simulate", "planar2r", "--to", "0.1", "0.1", "--html", "x.svg"],
     "--html writes an .html file"),
])
def test_cli_view_errors_are_one_line(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, _, err = run(capsys, *argv)
    assert code == 1
    assert err.count("\n") == 1 and message in err, err


@pytest.mark.parametrize("argv", [["view", "ur5", "--html", "x.html"],
                                  ["simulate", "planar2r", "--to", "0.1", "0.1", "--html",
                                   "x.html"]])
def test_cli_missing_extra_gives_the_install_hint(argv, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    import importlib

    real = importlib.import_module

    def no_viser(name, *a, **k):
        if name == "viser":
            raise ImportError("No module named 'viser'")
        return real(name, *a, **k)

    monkeypatch.setattr(importlib, "import_module", no_viser)
    code, _, err = run(capsys, *argv)
    assert code == 1 and "pip install 'kinedyn[view]'" in err, err
    assert not (tmp_path / "x.html").exists()


def test_cli_simulate_writes_the_run(tmp_path, capsys):
    out = tmp_path / "run.html"
    code, text, err = run(capsys, "simulate", "planar2r", "--to", "0.3", "0.2", "--duration",
                          "0.5", "--rate", "200", "--html", str(out))
    assert code == 0, err
    rec = _recording(out.read_text(encoding="utf-8"))
    assert rec["durationSeconds"] == pytest.approx(0.5)
    assert "3-D page written to" in text


def test_default_camera_frames_the_arm():
    s = kd.view.scene("ur5", [0, -1.2, 1.4, -0.6, 1.2, 0])
    cam = _draw.default_camera(s)
    X = s.frame_poses()
    d = cam["look_at"] - cam["position"]
    # every link origin is inside the vertical field of view
    for p in X[:, :3, 3]:
        v = p - cam["position"]
        ang = np.arccos(v @ d / np.linalg.norm(v) / np.linalg.norm(d))
        assert ang < 0.5 * cam["fov"]


# -- the tour's opening picture (issue 23, item 4) ------------------------------------------
def test_tour_opens_with_a_picture_of_its_arm(tmp_path, monkeypatch):
    from kinedyn import tour

    text = tour.picture(str(tmp_path))
    page = tmp_path / tour.PICTURE
    assert str(page) in text and "no network needed" in text
    rec = _recording(page.read_text(encoding="utf-8"))
    names = {m.get("name") for _, m in rec["messages"]}
    assert {f"/robot/f{k}" for k in range(7)} <= names
    # the arm is at the q the tour's kinematics section talks about
    X = kd.link_poses(kd.models.load("puma560"), np.array(tour.PUMA_Q))
    pos = {m["name"]: m["position"] for _, m in rec["messages"]
           if m.get("type") == "SetPositionMessage"}
    np.testing.assert_allclose(pos["/robot/f6"], X[6, :3, 3], atol=1e-9)
    monkeypatch.chdir(tmp_path)
    first = next(iter(tour.sections()))  # the tour starts with it
    assert first.startswith("== The arm of this tour")


def test_tour_without_the_extra_says_how_to_get_it(tmp_path, monkeypatch):
    import importlib

    from kinedyn import tour

    real = importlib.import_module

    def no_viser(name, *a, **k):
        if name == "viser":
            raise ImportError("No module named 'viser'")
        return real(name, *a, **k)

    monkeypatch.setattr(importlib, "import_module", no_viser)
    text = tour.picture(str(tmp_path))
    assert "install kinedyn[view]" in text and not (tmp_path / tour.PICTURE).exists()


def test_cli_view_serves_until_ctrl_c():
    """Without --html, `kinedyn view` serves the viewer (its page answers on 127.0.0.1) until
    Ctrl-C, then exits 130 with no traceback."""
    import signal
    import subprocess
    import sys
    import urllib.request

    port = export._free_port()
    proc = subprocess.Popen([sys.executable, "-m", "kinedyn", "view", "planar2r", "--port",
                             str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=lambda: signal.signal(signal.SIGINT,
                                                                         signal.SIG_DFL))
    try:
        first = proc.stdout.readline() + proc.stdout.readline()
        assert f"viewer at http://localhost:{port}" in first, first
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30) as r:
            assert r.status == 200
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=60) == 130
        assert "Traceback" not in proc.stderr.read()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
