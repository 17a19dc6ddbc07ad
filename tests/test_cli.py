"""The command line: each subcommand's output, JSON, and one-line errors with status 1."""
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import kinedyn as kd
from kinedyn.cli import main


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_help_and_version(capsys):
    assert main(["--help"]) == 0
    out = capsys.readouterr().out
    for cmd in ("tour", "models", "fk", "ik", "dynamics", "derive", "bench"):
        assert cmd in out
    for cmd in ("fk", "ik", "dynamics", "derive", "models", "bench", "tour"):
        assert main([cmd, "--help"]) == 0
    assert "usage" in capsys.readouterr().out
    assert main([]) == 1


def test_models_table(capsys):
    code, out, _ = run(capsys, "models")
    assert code == 0
    for name in kd.models.names():
        assert name in out
    code, out, _ = run(capsys, "models", "--json")
    rows = json.loads(out)
    assert {r["name"] for r in rows} == set(kd.models.names())
    assert next(r for r in rows if r["name"] == "planar2r")["dof"] == 2


def test_fk_text_and_json(capsys):
    code, out, _ = run(capsys, "fk", "planar2r", "--q", "0", "1.5707963267948966")
    assert code == 0 and "position [m]" in out and "rpy [rad]" in out
    code, out, _ = run(capsys, "fk", "planar2r", "--q", "0.3", "0.4", "--json")
    data = json.loads(out)
    np.testing.assert_allclose(data["pose"], kd.fk(kd.models.planar2r(), [0.3, 0.4]))
    np.testing.assert_allclose(data["rpy"][2], 0.7)


@pytest.mark.parametrize("argv, fragment", [
    (["fk", "nosuchrobot"], "unknown model 'nosuchrobot'"),
    (["fk", "planar2r", "--q", "1", "2", "3"], "--q needs 2 values"),
    (["fk", "planar2r", "--q", "abc"], "invalid float value"),
    (["fk", "planar2r", "--q", "nan", "0"], "non-finite"),
    (["fk", "/no/such/file.urdf"], "file.urdf"),
    (["frobnicate"], "invalid choice"),
    (["fk", "planar2r", "--tip", "x"], "--tip applies to URDF files only"),
    (["ik", "planar2r", "--pos", "1", "1", "--rpy", "0", "0", "0"], "--rpy needs a 3-D"),
    (["ik", "ur5", "--pos", "0.3", "0.2", "0.4", "--all"], "needs a full pose: add --rpy"),
    (["ik", "planar2r", "--pos", "1", "2", "3", "4"], "target"),
    (["ik", "planar2r"], "--pos"),
    (["dynamics", "planar2r", "--q", "1"], "--q needs 2 values"),
    (["dynamics", "planar2r", "--qd", "nan", "0"], "non-finite"),
    (["derive", "nosuchrobot"], "unknown model"),
    (["bench", "nosuchrobot"], "unknown model"),
    (["fk", "BROKEN_URDF"], "xml"),
    # --param: only for built-ins, only their factory's names, only well-formed values
    (["fk", "UR5_URDF", "--param", "l1=1"], "--param applies to built-in models only"),
    (["derive", "UR5_URDF", "--param", "g0=1"], "--param applies to built-in models only"),
    (["fk", "planar2r", "--param", "zz=1"],
     "--param zz: planar2r has no parameter 'zz'; its parameters: l1, l2, lc1"),
    (["fk", "planar2r", "--param", "symbolic=true"], "has no parameter 'symbolic'"),
    (["fk", "planar2r", "--param", "l1=abc"], "--param l1: expected a number, given 'abc'"),
    (["fk", "planar2r", "--param", "l1"], "--param 'l1': expected NAME=VALUE"),
    (["fk", "planar2r", "--param", "=1"], "expected NAME=VALUE"),
    (["fk", "planar2r", "--param", "l1=nan"], "--param l1: expected a finite number"),
    (["fk", "planar2r", "--param", "l1=1", "l1=2"], "--param l1: given twice"),
    (["fk", "planar2r", "--param", "l1=-1"], "'l1'"),
    (["fk", "panda", "--param", "hand=maybe"], "--param hand: expected true or false"),
    (["fk", "nosuchrobot", "--param", "l1=1"], "unknown model 'nosuchrobot'"),
    (["fk", "planar2r", "--param"], "expected at least one argument"),
    # --tip speaks of --tip, and lists the links it could have been
    (["fk", "UR5_URDF", "--tip", "tool"], "--tip 'tool': tip link 'tool' not found"),
    (["fk", "UR5_URDF", "--tip", "tool"], "nearest: tool0"),
    # non-finite numbers everywhere
    (["fk", "planar2r", "--q", "0", "nan", "--deg"], "--q: non-finite value nan for joint 2"),
    (["dynamics", "planar2r", "--qdd", "1", "inf"], "--qdd: non-finite"),
    (["ik", "planar2r", "--pos", "nan", "0"], "--pos: non-finite"),
    (["ik", "puma560", "--pos", "0.5", "0.1", "0.3", "--rpy", "0", "nan", "0"],
     "--rpy: non-finite"),
    (["fk", "planar2r", "--deg", "--q", "1"], "--q needs 2 values"),
])
def test_bad_input_is_one_line_and_status_1(capsys, tmp_path, argv, fragment):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='r'><link name='a'></robot>")
    ur5 = kd.models.example_robot_data("ur_description/urdf/ur5_robot.urdf")
    argv = [str(broken) if a == "BROKEN_URDF" else ur5 if a == "UR5_URDF" else a for a in argv]
    code, out, err = run(capsys, *argv)
    assert code == 1
    assert fragment in err
    assert len(err.strip().splitlines()) == 1
    assert "Traceback" not in err


def test_dynamics_json(capsys):
    code, out, _ = run(capsys, "dynamics", "planar2r", "--q", "0.4", "0.9", "--qd", "0.5",
                       "-1.2", "--json")
    assert code == 0
    d = json.loads(out)
    arm = kd.models.planar2r()
    np.testing.assert_allclose(d["M"], kd.mass_matrix(arm, [0.4, 0.9]))
    np.testing.assert_allclose(d["tau"], kd.rnea(arm, [0.4, 0.9], [0.5, -1.2], [0, 0]))
    code, out, _ = run(capsys, "dynamics", "planar2r", "--q", "0.4", "0.9")
    assert "Christoffel" in out


def test_ik_all_and_numeric(capsys):
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "1.2", "0.5", "--all", "--json")
    assert code == 0
    sols = np.array(json.loads(out)["solutions"])
    assert sols.shape == (2, 2)
    for s in sols:
        np.testing.assert_allclose(kd.fk(kd.models.planar2r(), s)[:2, 3], [1.2, 0.5], atol=1e-10)
    code, out, err = run(capsys, "ik", "planar2r", "--pos", "5", "0", "--all")
    assert code == 1 and "outside the workspace" in err
    # Limits: the text says how many of all the solutions are within them.
    X = kd.fk(kd.models.load("puma560"), [0.3, -0.6, 0.4, 0.5, -0.7, 0.2])
    from kinedyn.spatial import matrix_to_rpy
    pose = [str(v) for v in X[:3, 3]] + ["--rpy"] + [str(v) for v in matrix_to_rpy(X[:3, :3])]
    code, out, _ = run(capsys, "ik", "puma560", "--pos", *pose, "--all")
    assert code == 0 and "of 8 within the joint limits" in out
    code, out, _ = run(capsys, "ik", "puma560", "--pos", *pose, "--all", "--no-limits", "--json")
    assert len(json.loads(out)["solutions"]) == 8
    code, out, _ = run(capsys, "ik", "puma560", "--pos", "0.5", "0.1", "0.3", "--json")
    assert json.loads(out)["success"] is True


def test_derive_latex(capsys):
    code, out, _ = run(capsys, "derive", "planar2r", "--latex")
    assert code == 0
    assert "\\cos" in out and "m_{2}" in out


def test_derive_planar3r_is_in_symbols_unless_asked_for_numbers(capsys):
    code, out, _ = run(capsys, "derive", "planar3r")
    assert code == 0 and "lc3" in out and "m3" in out  # the parameters as symbols
    code, out, _ = run(capsys, "derive", "planar3r", "--numeric")
    assert code == 0 and "lc3" not in out and "cos(q3)" in out


def test_console_script_is_installed():
    exe = shutil.which("kinedyn") or str(Path(sys.executable).with_name("kinedyn"))
    assert Path(exe).exists(), "the kinedyn console script is not installed"
    proc = subprocess.run([exe, "fk", "planar2r", "--q", "x"], capture_output=True, text=True)
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr


# -- issue 9: units, degrees, limits, parameters, frames, negative zero ---------------------
NUMBER = re.compile(r"[-+]?\d+\.?\d*(?:e[-+]?\d+)?")


def _negative_zeros(text: str) -> list:
    return [t for t in NUMBER.findall(text) if t.startswith("-") and float(t) == 0.0]


@pytest.mark.parametrize("argv", [
    ["dynamics", "planar2r", "--q", "0", "0"],  # printed "K = 0 J, P = -0 J"
    ["fk", "puma560"],  # printed "rpy [rad] = [ 0.000000 -0.000000 0.000000]"
    ["dynamics", "puma560"],  # printed -0.000000 in M
    ["fk", "planar2r", "--q", "3.141592653589793", "0"],
    ["fk", "puma560", "--json"], ["dynamics", "puma560", "--json"],
])
def test_no_negative_zero_is_printed(capsys, argv):
    code, out, _ = run(capsys, *argv)
    assert code == 0
    assert _negative_zeros(out) == []
    assert "-0 J" not in out and "-0.000000" not in out and "-0.0," not in out


def test_units_follow_the_joint_kinds(capsys, tmp_path):
    code, out, _ = run(capsys, "fk", "puma560", "--q", "0", "0.5", "0", "0", "0", "0")
    assert "[rad]" in out and "[rad or m]" not in out
    code, out, _ = run(capsys, "dynamics", "planar2r")
    assert "q [rad]" in out and "[rad or m]" not in out and "M(q) [kg m^2]" in out
    assert "g(q) [N m]" in out
    code, out, _ = run(capsys, "fk", "scara", "--q", "0", "0", "0.1", "0")
    assert "[rad or m]" in out
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "1.2", "0.5", "--all")
    assert "[rad]" in out and "[rad or m]" not in out
    # An all-prismatic arm: metres only.
    urdf = tmp_path / "xy.urdf"
    urdf.write_text(PRISMATIC_XY)
    code, out, _ = run(capsys, "fk", str(urdf), "--q", "0.1", "0.2")
    assert code == 0 and "[m]" in out and "rad" not in out.split("\n")[0]
    code, out, _ = run(capsys, "dynamics", str(urdf), "--q", "0.1", "0.2", "--deg")
    assert "q [m]" in out and "M(q) [kg]" in out and "g(q) [N]" in out


PRISMATIC_XY = """<robot name="xy">
  <link name="base"/>
  <link name="a"><inertial><mass value="1"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1"
    iyz="0" izz="0.1"/></inertial></link>
  <link name="b"><inertial><mass value="2"/><inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1"
    iyz="0" izz="0.1"/></inertial></link>
  <joint name="x" type="prismatic"><parent link="base"/><child link="a"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="y" type="prismatic"><parent link="a"/><child link="b"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
</robot>"""


def test_deg_converts_revolute_joints_only(capsys):
    code, out, _ = run(capsys, "fk", "scara", "--q", "30", "-45", "0.1", "90", "--deg", "--json")
    q = np.array([np.pi / 6, -np.pi / 4, 0.1, np.pi / 2])
    data = json.loads(out)
    np.testing.assert_allclose(data["q"], q, atol=1e-15)  # JSON stays in rad and m
    np.testing.assert_allclose(data["pose"], kd.fk(kd.models.load("scara"), q), atol=1e-14)
    code, out, _ = run(capsys, "fk", "scara", "--q", "30", "-45", "0.1", "90", "--deg")
    assert "[deg or m]" in out and "30.0000" in out and "rpy [deg]" in out
    # dynamics: rates and accelerations in deg/s and deg/s^2 too
    code, out, _ = run(capsys, "dynamics", "planar2r", "--q", "90", "-90", "--qd", "180", "0",
                       "--qdd", "0", "57.29577951308232", "--deg", "--json")
    d = json.loads(out)
    arm = kd.models.planar2r()
    np.testing.assert_allclose(d["tau"], kd.rnea(arm, [np.pi / 2, -np.pi / 2], [np.pi, 0],
                                                 [0, 1.0]), atol=1e-12)


def test_ik_prints_degrees_with_deg(capsys):
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "1.2", "0.5", "--all", "--json")
    sols = np.array(json.loads(out)["solutions"])
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "1.2", "0.5", "--all", "--deg")
    assert code == 0 and "[deg]" in out
    printed = np.array([[float(v) for v in NUMBER.findall(line.split(":", 1)[1])]
                        for line in out.splitlines() if line.startswith("  ")])
    np.testing.assert_allclose(printed, np.rad2deg(sols), atol=1e-5)
    # --rpy in degrees with --deg: the same target as in radians
    X = kd.fk(kd.models.load("puma560"), [0.3, -0.6, 0.4, 0.5, -0.7, 0.2])
    from kinedyn.spatial import matrix_to_rpy
    pos = [str(v) for v in X[:3, 3]]
    rpy = matrix_to_rpy(X[:3, :3])
    _, rad, _ = run(capsys, "ik", "puma560", "--pos", *pos, "--rpy", *map(str, rpy), "--all",
                    "--json")
    _, deg, _ = run(capsys, "ik", "puma560", "--pos", *pos, "--rpy",
                    *map(str, np.rad2deg(rpy)), "--all", "--deg", "--json")
    np.testing.assert_allclose(json.loads(deg)["solutions"], json.loads(rad)["solutions"],
                               atol=1e-9)
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "1.2", "0.5", "--deg")
    q = np.array([float(v) for v in NUMBER.findall(out.split("q [deg] = ")[1].split("\n")[0])])
    np.testing.assert_allclose(kd.fk(kd.models.planar2r(), np.deg2rad(q))[:2, 3], [1.2, 0.5],
                               atol=1e-5)


def test_limit_warnings_name_joint_value_and_limits(capsys):
    # The issue's case: degrees typed without --deg.
    code, out, err = run(capsys, "fk", "puma560", "--q", "0", "45", "180", "0", "45", "0")
    assert code == 0 and "position [m]" in out
    lines = err.strip().splitlines()
    assert lines[0] == ("kinedyn: warning: joint 'q2': q = 45 rad is outside its limits "
                        "[-0.785398, 3.92699] rad")
    assert any("'q3'" in line and "180 rad" in line for line in lines)
    assert "pass --deg" in lines[-1]
    # With --deg only the truly outside value is reported, in degrees, and no hint.
    code, out, err = run(capsys, "fk", "puma560", "--q", "0", "45", "180", "0", "45", "0",
                         "--deg")
    assert err.strip().splitlines() == [
        "kinedyn: warning: joint 'q3': q = 180 deg is outside its limits [-225, 45] deg"]
    code, out, err = run(capsys, "dynamics", "puma560", "--q", "0", "0", "0", "0", "2", "0")
    assert "joint 'q5'" in err and "--deg" not in err
    code, out, err = run(capsys, "fk", "puma560", "--q", "0", "0.5", "0", "0", "0", "0")
    assert err == ""
    code, out, err = run(capsys, "fk", "scara", "--q", "0", "0", "0.5", "0")
    assert "joint 'q3': q = 0.5 m is outside its limits [0, 0.21] m" in err


def test_param_sets_the_factory_parameters(capsys):
    code, out, _ = run(capsys, "dynamics", "planar2r", "--q", "0.4", "0.9", "--param",
                       "l1=0.26", "m2=2.05", "--param", "lc2=0.1", "--json")
    assert code == 0
    arm = kd.models.load("planar2r", l1=0.26, m2=2.05, lc2=0.1)
    d = json.loads(out)
    np.testing.assert_allclose(d["M"], kd.mass_matrix(arm, [0.4, 0.9]), atol=1e-15)
    np.testing.assert_allclose(d["g"], kd.gravity_vector(arm, [0.4, 0.9]), atol=1e-15)
    code, out, _ = run(capsys, "fk", "panda", "--param", "hand=true", "--json")
    hand = kd.models.load("panda", hand=True)
    data = json.loads(out)
    assert data["tip"] == hand.tip_name
    np.testing.assert_allclose(data["pose"], kd.fk(hand, np.zeros(7)), atol=1e-15)
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "0.3", "0.2", "--all", "--param",
                       "l1=0.26", "l2=0.26", "--json")
    for s in json.loads(out)["solutions"]:
        np.testing.assert_allclose(kd.fk(kd.models.load("planar2r", l1=0.26, l2=0.26), s)
                                   [:2, 3], [0.3, 0.2], atol=1e-10)
    code, out, _ = run(capsys, "derive", "planar2r", "--param", "l1=2")
    assert code == 0 and "l1" not in out and "lc2" not in out  # numbers, not symbols


def test_frames_are_shown(capsys):
    ur5 = kd.models.load("ur5")
    code, out, _ = run(capsys, "fk", "ur5")
    assert f"end-effector frame {ur5.tip_name!r} in base frame {ur5.base_name!r}" in out
    code, out, _ = run(capsys, "dynamics", "ur5")
    assert f"base frame {ur5.base_name!r}, tip frame {ur5.tip_name!r}" in out
    path = kd.models.example_robot_data("ur_description/urdf/ur5_robot.urdf")
    code, out, _ = run(capsys, "fk", path, "--tip", "tool0", "--json")
    assert json.loads(out)["tip"] == "tool0" and json.loads(out)["base"] == "world"


def test_models_lists_frames_and_differences(capsys):
    code, out, _ = run(capsys, "models")
    lines = out.splitlines()
    assert lines[0].split() == ["name", "dof", "joints", "base", "tip", "source"]
    for name in kd.models.names():
        r = kd.models.load(name)
        row = next(line for line in lines if line.startswith(name + " "))
        assert row.split()[3:5] == [r.base_name, r.tip_name]
        notes = getattr(r, "notes", "")
        if notes:
            assert " ".join(notes.split()) in " ".join(out.split())
    assert "parameters (--param): l1=1 l2=1 lc1=0.5" in out
    code, out, _ = run(capsys, "models", "--json")
    rows = {r["name"]: r for r in json.loads(out)}
    assert rows["panda"]["parameters"] == {"hand": False, "g0": 9.81}
    assert rows["ur5"]["tip"] == kd.models.load("ur5").tip_name


def test_python_dash_m_kinedyn():
    proc = subprocess.run([sys.executable, "-m", "kinedyn", "fk", "planar2r", "--q", "0", "0"],
                          capture_output=True, text=True)
    assert proc.returncode == 0 and "position [m]" in proc.stdout
    proc = subprocess.run([sys.executable, "-m", "kinedyn", "fk", "planar2r", "--q", "nan",
                           "0"], capture_output=True, text=True)
    assert proc.returncode == 1 and proc.stderr.count("\n") == 1
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("module", ["kinedyn", "kinedyn.cli"])
def test_a_user_error_is_not_an_internal_error_under_python_dash_m(module):
    # A subcommand's CliError (from a commands module, which imports kinedyn.cli) under
    # `python -m kinedyn.cli`, where the running file is a second copy of kinedyn.cli.
    proc = subprocess.run([sys.executable, "-m", module, "plot", "planar2r", "--out", "x.bmp"],
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 1 and "internal error" not in proc.stderr, proc.stderr
    assert proc.stderr.startswith("kinedyn: error:") and ".bmp" in proc.stderr


def test_library_warnings_are_one_line(capsys, monkeypatch):
    import warnings

    from kinedyn import cli

    def noisy(args):
        warnings.warn("first line\nsecond line", UserWarning)

    monkeypatch.setattr(cli, "cmd_tour", noisy)
    code, out, err = run(capsys, "tour")
    assert code == 0 and err == "kinedyn: warning: first line second line\n"


def test_param_values_take_the_type_of_the_default(monkeypatch):
    from kinedyn import cli

    monkeypatch.setattr(kd.models, "parameters",
                        lambda name: {"links": 3, "variant": "e", "hand": False, "l": 1.0})
    assert cli._params("any", ["links=4", "variant=cb3", "hand=yes", "l=0.5"]) == {
        "links": 4, "variant": "cb3", "hand": True, "l": 0.5}
    assert type(cli._params("any", ["links=4.0"])["links"]) is int
    with pytest.raises(cli.CliError, match="--param links: expected an integer, given '4.5'"):
        cli._params("any", ["links=4.5"])
    assert cli._params("any", ["hand=off"]) == {"hand": False}


def test_ik_failures_exit_1_with_one_line(capsys):
    # Numerical IK that cannot converge: the best attempt on stdout, the reason on stderr.
    code, out, err = run(capsys, "ik", "planar2r", "--pos", "5", "0")
    assert code == 1 and "FAILED" in out
    assert err.startswith("kinedyn: error: ik found no solution for planar2r: ")
    assert len(err.strip().splitlines()) == 1
    code, out, err = run(capsys, "ik", "planar2r", "--pos", "5", "0", "--json")
    assert code == 1 and json.loads(out)["success"] is False
    # Every closed-form solution outside the limits: the message points at --no-limits.
    pose = ["-0.0886912103413928", "-0.3157512519504419", "0.029241068668789144", "--rpy",
            "0.011439459568973733", "-0.34433358617592813", "0.050199835931653676"]
    code, out, err = run(capsys, "ik", "puma560", "--pos", *pose, "--all")
    assert code == 1 and "violate joint limits" in err and "pass --no-limits" in err
    assert "respect_limits" not in err and len(err.strip().splitlines()) == 1
    code, out, _ = run(capsys, "ik", "puma560", "--pos", *pose, "--all", "--no-limits")
    assert code == 0 and "8 closed-form solution(s)" in out


def test_directory_as_model(capsys, tmp_path):
    code, out, err = run(capsys, "fk", str(tmp_path) + "/")
    assert code == 1 and str(tmp_path) in err and len(err.strip().splitlines()) == 1


@pytest.mark.parametrize("exc, code, fragment", [
    (RuntimeError("boom\nsecond line"), 1,
     "kinedyn: internal error (RuntimeError): boom second line. Please report it."),
    (KeyboardInterrupt(), 130, ""),
    (OSError("disk full"), 1, "kinedyn: error: disk full"),
])
def test_unexpected_failures(capsys, monkeypatch, exc, code, fragment):
    from kinedyn import cli

    def failing(args):
        raise exc

    monkeypatch.setattr(cli, "cmd_models", failing)
    got, out, err = run(capsys, "models")
    assert got == code
    assert err.strip() == fragment and "Traceback" not in err


def test_derive_snaps_unless_told_not_to(capsys):
    path = kd.models.example_robot_data("ur_description/urdf/ur5_robot.urdf")
    code, snapped, _ = run(capsys, "derive", path, "--no-simplify")
    assert code == 0 and "g[2] = " in snapped
    code, raw, _ = run(capsys, "derive", path, "--no-simplify", "--no-snap")
    g2 = lambda text: next(l for l in text.splitlines() if l.startswith("g[2] = "))  # noqa: E731
    assert "e-10*sin(q2)" in g2(raw) and "e-10" not in g2(snapped)
