"""Every subcommand that takes a MODEL honours every model option (issue 19, item 1).

The subcommands are found from the parser itself, so a new one that takes a model gets a
failing case here until it has a recipe: its run with ``--param`` on a built-in, and with
``--tip`` on a URDF. Each run goes through ``kinedyn.cli.main`` for real, with the library
functions that receive the robot wrapped (called through, unchanged) to record every robot
the subcommand hands them; each recorded robot must be the one the options describe, which
differs from the default one, and the printed JSON must be that robot's numbers.
"""
import argparse
import importlib
import json

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import kinedyn as kd  # noqa: E402
from kinedyn import cli  # noqa: E402

# A chain of three revolute joints about y (so gravity loads them), one link beyond the tip
# that --tip l2 cuts off: the 2-DoF robot --tip l2 names differs from the 3-DoF default in
# every quantity.
CHAIN = """<robot name="chain3">
  <link name="base"/>
  {links}
  {joints}
</robot>"""
LINK = """<link name="l{i}"><inertial><origin xyz="0.2 0 0"/><mass value="{m}"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>"""
JOINT = """<joint name="j{i}" type="revolute"><parent link="{parent}"/><child link="l{i}"/>
    <origin xyz="{x} 0 0"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="50" velocity="5"/></joint>"""

PARAMS = ["l1=0.7", "m2=3"]  # --param on planar2r: a link length and a mass
Q2 = [0.3, -0.5]  # a configuration of both 2-DoF robots (planar2r and the chain to l2)


def _chain_urdf(tmp_path) -> str:
    links = "\n  ".join(LINK.format(i=i, m=m) for i, m in ((1, 2.0), (2, 1.5), (3, 1.0)))
    joints = "\n  ".join(JOINT.format(i=i, parent="base" if i == 1 else f"l{i - 1}",
                                      x=0.0 if i == 1 else 0.4) for i in (1, 2, 3))
    path = tmp_path / "chain3.urdf"
    path.write_text(CHAIN.format(links=links, joints=joints))
    return str(path)


def _model_subcommands() -> list[str]:
    """The subcommands whose parser has a MODEL argument."""
    sub = next(a for a in cli.build_parser()._actions
               if isinstance(a, argparse._SubParsersAction))
    return sorted(name for name, p in sub.choices.items()
                  if any(a.dest == "model" for a in p._actions))


def _fingerprint(robot) -> tuple:
    """What makes two robots the same model: structure, tip, inertia, gravity, and the
    poses of the chain at a few configurations."""
    rng = np.random.default_rng(7)
    poses = [kd.link_poses(robot, q) for q in rng.uniform(-1, 1, (3, robot.n))]
    return (robot.n, robot.tip_name, robot.inertial_parameters(), np.asarray(robot.gravity),
            poses)


def _same(a, b) -> bool:
    fa, fb = _fingerprint(a), _fingerprint(b)
    if fa[:2] != fb[:2]:
        return False
    return all(np.allclose(x, y, rtol=0, atol=1e-12) for x, y in zip(fa[2:], fb[2:]))


# The library functions the subcommands hand their robot to: (module, attribute).
RECEIVERS = [("kinedyn", name) for name in (
    "fk", "link_poses", "ik", "ik_analytic", "mass_matrix", "coriolis_matrix",
    "gravity_vector", "rnea", "kinetic_energy", "potential_energy")] + [
    ("kinedyn.symbolic", "derive"),
    ("kinedyn.properties.certify", "certify"),
    ("kinedyn.identification", "base_parameters"),
    ("kinedyn.identification", "fourier_excitation"),
    ("kinedyn.identification", "identify"),
    ("kinedyn.control", "simulate"),
    ("kinedyn.plot", "arm"), ("kinedyn.plot", "workspace"), ("kinedyn.plot", "summary"),
    ("kinedyn.plot", "animate"),
    ("kinedyn.view", "scene"),
]


def _json(out: str) -> dict:
    return json.loads(out)


# Per subcommand: its arguments after MODEL and the model option (for a 2-DoF robot), and a
# check of its JSON against the expected robot (None: it prints no JSON).
def _check_fk(d, robot):
    np.testing.assert_allclose(d["pose"], kd.fk(robot, Q2), atol=1e-12)


def _check_ik(d, robot):
    np.testing.assert_allclose(kd.fk(robot, d["q"])[:3, 3], kd.fk(robot, Q2)[:3, 3],
                               atol=1e-6)


def _check_dynamics(d, robot):
    np.testing.assert_allclose(d["tau"], kd.rnea(robot, Q2, [0.4, 0.2], [1.0, -1.0]),
                               atol=1e-12)
    np.testing.assert_allclose(d["M"], kd.mass_matrix(robot, Q2), atol=1e-12)


def _check_certify(d, robot):
    assert d  # the spy is the check: certify's constants are sampled


def _check_identify(d, robot):
    bp = kd.identification.base_parameters(robot)
    np.testing.assert_allclose([p["true"] for p in d["base_parameters"]],
                               bp(robot.inertial_parameters()), atol=1e-12)


def _check_simulate(d, robot):
    # The default gains scale by the mass matrix's diagonal at the set point.
    np.testing.assert_allclose(d["Kp"], np.diag(kd.mass_matrix(robot, Q2)) * 8.0**2,
                               rtol=1e-12)


def _check_plot(d, robot):
    np.testing.assert_allclose(d["tool_position"], kd.fk(robot, Q2)[:3, 3], atol=1e-12)


Q2S = [str(v) for v in Q2]
RECIPES = {
    "fk": (lambda pos: ["--q", *Q2S, "--json"], _check_fk),
    "ik": (lambda pos: ["--pos", *pos, "--json"], _check_ik),
    "dynamics": (lambda pos: ["--q", *Q2S, "--qd", "0.4", "0.2", "--qdd", "1", "-1",
                              "--json"], _check_dynamics),
    "derive": (lambda pos: ["--no-simplify"], None),
    "certify": (lambda pos: ["--sampled", "--samples", "16", "--seed", "0", "--no-progress",
                             "--json"], _check_certify),
    "identify": (lambda pos: ["--duration", "2", "--rate", "25", "--iterations", "0",
                              "--harmonics", "2", "--noise", "0", "--json"], _check_identify),
    "simulate": (lambda pos: ["--to", *Q2S, "--duration", "0.02", "--rate", "1000",
                              "--json"], _check_simulate),
    "plot": (lambda pos: ["--q", *Q2S, "--out", "OUT", "--json"], _check_plot),
    "view": (lambda pos: ["--q", *Q2S, "--html", "OUT.html"], None),
}


@pytest.mark.parametrize("option", ["param", "tip"])
@pytest.mark.parametrize("command", _model_subcommands())
def test_every_subcommand_builds_the_robot_its_model_options_name(command, option, capsys,
                                                                   monkeypatch, tmp_path):
    assert command in RECIPES, f"kinedyn {command} takes a MODEL: give it a recipe here"
    parser = next(a for a in cli.build_parser()._actions
                  if isinstance(a, argparse._SubParsersAction)).choices[command]
    flags = {s for a in parser._actions for s in a.option_strings}
    assert {"--param", "--tip"} <= flags, f"kinedyn {command} lacks a model option"

    if option == "param":
        model, extra = "planar2r", ["--param", *PARAMS]
        expected = kd.models.load("planar2r", l1=0.7, m2=3.0)
        default = kd.models.load("planar2r")
    else:
        model, extra = _chain_urdf(tmp_path), ["--tip", "l2"]
        expected = kd.Robot.from_urdf(model, tip="l2")
        default = kd.Robot.from_urdf(model)
    assert not _same(expected, default)  # else the test could not tell them apart

    seen, watching = [], [True]  # the checks below call the watched functions too

    def spy(fn):
        def wrapper(*args, **kwargs):
            if watching[0] and args and isinstance(args[0], kd.Robot):
                seen.append(args[0])
            return fn(*args, **kwargs)
        return wrapper

    for module, name in RECEIVERS:
        mod = importlib.import_module(module)
        monkeypatch.setattr(mod, name, spy(getattr(mod, name)))

    argv_of, check = RECIPES[command]
    pos = [str(v) for v in kd.fk(expected, Q2)[:3, 3]]
    if model == "planar2r":
        pos = pos[:2]
    files = {"OUT": str(tmp_path / "arm.png"), "OUT.html": str(tmp_path / "arm.html")}
    argv = [files.get(a, a) for a in argv_of(pos)]
    code = cli.main([command, model, *extra, *argv])
    watching[0] = False
    out, err = capsys.readouterr()
    assert code == 0, err
    assert seen, f"kinedyn {command} handed its robot to none of the functions watched"
    for robot in {id(r): r for r in seen}.values():
        if not _same(robot, expected):
            pytest.fail(f"kinedyn {command} used a robot other than the one --{option} names "
                        f"({robot.n} joints, tip {robot.tip_name!r}; the default robot: "
                        f"{_same(robot, default)})")
    if check is not None:
        check(_json(out), expected)


# -- issue 19, item 15 (the CLI's part) and bad input: one line, status 1, no internal error
def _one_error_line(capsys, argv) -> str:
    code = cli.main(argv)
    out, err = capsys.readouterr()
    assert code == 1, (argv, out, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert err.startswith("kinedyn: error: ") and "internal error" not in err, err
    return err


@pytest.mark.parametrize("command, option, name, given", [
    (["plot", "planar2r"], "--out", "arm.bmp", "matplotlib cannot write .bmp files"),
    (["plot", "planar2r"], "--out", "arm", "no file extension"),  # written to arm.png before
    (["simulate", "planar2r", "--to", "0.1", "0.2", "--duration", "0.01"], "--plot", "run.bmp",
     "matplotlib cannot write .bmp files"),
])
def test_an_image_format_matplotlib_cannot_write_is_named_before_the_work(
        command, option, name, given, capsys, tmp_path):
    path = str(tmp_path / name)
    err = _one_error_line(capsys, [*command, option, path])
    assert f"{option} {path!r}: {given}; give one of " in err
    for ext in (".png", ".pdf", ".svg"):  # the formats matplotlib writes are listed
        assert ext in err
    assert list(tmp_path.iterdir()) == []  # nothing written, under any name


def test_a_format_whose_writer_fails_is_a_one_line_error(capsys, tmp_path, monkeypatch):
    # .pgf is a format matplotlib knows, but writing it needs LaTeX: the user's to install.
    from matplotlib.figure import Figure

    def no_latex(self, *args, **kwargs):
        raise RuntimeError("'xelatex' not found; install it")

    monkeypatch.setattr(Figure, "savefig", no_latex)
    path = str(tmp_path / "arm.pgf")
    err = _one_error_line(capsys, ["plot", "planar2r", "--out", path])
    assert f"--out {path!r}: matplotlib could not write it: 'xelatex' not found" in err


@pytest.mark.parametrize("argv, fragment", [
    (["simulate", "planar2r", "--to", "0.1", "0.2", "--duration", "100", "--rate", "1000"],
     "--duration 100 s at --rate 1000 Hz (1e+05 samples of 2 joints) needs about "),
    (["identify", "planar2r", "--duration", "1000", "--rate", "100"],
     "--duration 1000 s at --rate 100 Hz (1e+05 samples of 2 joints) needs about "),
    (["certify", "planar2r", "--samples", "100000", "--sampled"],
     "--samples 100000 of 2 joints needs about "),
    # a product that overflows to inf is refused too (it was an OverflowError)
    (["simulate", "planar2r", "--to", "0.1", "0.2", "--duration", "1e300", "--rate", "1e300"],
     "(inf samples of 2 joints)"),
    (["identify", "planar2r", "--duration", "1e300", "--rate", "1e300"],
     "(inf samples of 2 joints)"),
])
def test_sizes_beyond_the_memory_are_refused_before_allocating(argv, fragment, capsys,
                                                               monkeypatch):
    # 1 MiB available: every size above is over half of it, and each ran (or was killed)
    # before.
    monkeypatch.setattr(cli, "_available_memory", lambda: 2**20)
    err = _one_error_line(capsys, argv)
    assert fragment in err and "GiB of memory, and 0.000977 GiB is available" in err


def test_memory_is_read_from_the_system():
    available = cli._available_memory()
    assert available is None or available > 0


def test_library_errors_and_memory_errors_are_one_line(capsys, monkeypatch):
    import kinedyn.control

    # A typed error from the library, multi-line: one line, and the run's t named as the
    # options the user typed.
    def refuse(*args, **kwargs):
        raise kd.ArgumentError("t", 1001, "the run's arrays would need 90 GiB\nof memory")

    monkeypatch.setattr(kinedyn.control, "simulate", refuse)
    err = _one_error_line(capsys, ["simulate", "planar2r", "--to", "0.1", "0.2",
                                   "--duration", "1"])
    assert "t: the run's arrays would need 90 GiB of memory (here: --duration 1 s at " \
           "--rate 1000 Hz, 1001 samples)" in err

    # An allocation no check foresaw: the user asked for too much, not a bug to report.
    def too_big(args):
        raise MemoryError("Unable to allocate 1.46 TiB for an array")

    monkeypatch.setattr(cli, "cmd_models", too_big)
    err = _one_error_line(capsys, ["models"])
    assert err.strip() == ("kinedyn: error: out of memory (Unable to allocate 1.46 TiB for an "
                           "array): ask for less (fewer samples, a shorter run, a lower rate)")
