"""The command line: each subcommand's output, JSON, and one-line errors with status 1."""
import json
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
])
def test_bad_input_is_one_line_and_status_1(capsys, tmp_path, argv, fragment):
    broken = tmp_path / "broken.urdf"
    broken.write_text("<robot name='r'><link name='a'></robot>")
    argv = [str(broken) if a == "BROKEN_URDF" else a for a in argv]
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


def test_console_script_is_installed():
    exe = shutil.which("kinedyn") or str(Path(sys.executable).with_name("kinedyn"))
    assert Path(exe).exists(), "the kinedyn console script is not installed"
    proc = subprocess.run([exe, "fk", "planar2r", "--q", "x"], capture_output=True, text=True)
    assert proc.returncode == 1
    assert proc.stderr.count("\n") == 1 and "Traceback" not in proc.stderr
