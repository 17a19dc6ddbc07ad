"""Runs that leave the library (SimulationResult.to_csv / to_dataframe, ``simulate --csv
--track --payload``, ``ik --q0``) and the CLI's consistency (``derive --json``, ``ik --all``
without a closed form, one wording of an unreachable target's distance): issue 20, items 2
and 8."""
import json
import sys

import numpy as np
import pytest
import sympy as sp

import kinedyn as kd
from kinedyn import trajectory as tj
from kinedyn.cli import main
from kinedyn.control import PDGravity, simulate


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def read_csv(path):
    with open(path) as f:
        header = f.readline().strip().split(",")
    return header, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


@pytest.fixture(scope="module")
def arm():
    return kd.models.planar2r()


@pytest.fixture(scope="module")
def one_run(arm):
    goal = np.array([0.4, -0.3])
    ctl = PDGravity(arm, [40.0, 20.0], [12.0, 6.0], goal)
    return simulate(arm, [0.1, 0.2], [0.0, 0.0], np.linspace(0.0, 0.5, 51), ctl,
                    method="rk4")


# -- item 2: SimulationResult.to_csv / to_dataframe ----------------------------------------
def test_to_csv_round_trip_is_exact(one_run, tmp_path):
    res = one_run
    path = tmp_path / "run.csv"
    res.to_csv(path)
    header, data = read_csv(path)
    assert header == ["t", "q1", "q2", "qd1", "qd2", "qdd1", "qdd2", "tau1", "tau2",
                      "q_ref1", "q_ref2", "energy", "V", "Vdot"]
    col = {name: data[:, i] for i, name in enumerate(header)}
    assert data.shape == (res.t.size, len(header))
    # 17 significant digits: every value reads back to the same float.
    assert np.array_equal(col["t"], res.t)
    for k, name in ((0, "1"), (1, "2")):
        assert np.array_equal(col["q" + name], res.q[:, k])
        assert np.array_equal(col["qd" + name], res.qd[:, k])
        assert np.array_equal(col["qdd" + name], res.qdd[:, k])
        assert np.array_equal(col["tau" + name], res.tau[:, k])
        assert np.array_equal(col["q_ref" + name], res.reference.q(res.t)[:, k])
    for name in ("energy", "V", "Vdot"):
        assert np.array_equal(col[name], getattr(res, name))


def test_to_dataframe_columns_and_values(one_run, tmp_path):
    pd = pytest.importorskip("pandas")
    res = one_run
    df = res.to_dataframe()
    assert list(df.columns) == ["t", "q1", "q2", "qd1", "qd2", "qdd1", "qdd2", "tau1", "tau2",
                                "q_ref1", "q_ref2", "energy", "V", "Vdot"]
    assert np.array_equal(df["tau2"].to_numpy(), res.tau[:, 1])
    # The CSV reads back into the same frame.
    res.to_csv(tmp_path / "run.csv")
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "run.csv"), df)
    named = res.to_dataframe(joint_names=["shoulder", "elbow"])
    assert "q_shoulder" in named and "tau_elbow" in named and "q1" not in named


def test_without_a_controller_there_are_no_lyapunov_columns(arm):
    pytest.importorskip("pandas")
    free = simulate(arm, [0.3, 0.0], [0.0, 0.0], np.linspace(0.0, 0.1, 11), method="rk4")
    cols = list(free.to_dataframe().columns)
    assert "energy" in cols and "V" not in cols and "Vdot" not in cols and "q_ref1" not in cols


def test_batch_has_a_run_column(arm, tmp_path):
    pd = pytest.importorskip("pandas")
    goal = np.array([0.4, -0.3])
    ctl = PDGravity(arm, [40.0, 20.0], [12.0, 6.0], goal)
    q0 = np.array([[0.1, 0.2], [-0.2, 0.5], [0.0, 0.0]])
    t = np.linspace(0.0, 0.3, 31)
    res = simulate(arm, q0, np.zeros_like(q0), t, ctl, method="rk4")
    df = res.to_dataframe()
    assert list(df.columns[:2]) == ["run", "t"] and len(df) == 3 * t.size
    assert sorted(df["run"].unique()) == [0, 1, 2]
    for b in range(3):
        rows = df[df["run"] == b]
        assert np.array_equal(rows["t"].to_numpy(), t)
        assert np.array_equal(rows["q2"].to_numpy(), res.q[b, :, 1])
        assert np.array_equal(rows["V"].to_numpy(), res.V[b])
    res.to_csv(tmp_path / "batch.csv")
    back = pd.read_csv(tmp_path / "batch.csv")
    assert back["run"].dtype.kind == "i"
    pd.testing.assert_frame_equal(back, df)


def test_to_dataframe_without_pandas_says_how_to_install_it(one_run, monkeypatch):
    monkeypatch.setitem(sys.modules, "pandas", None)  # `import pandas` raises ImportError
    with pytest.raises(ImportError, match="pip install pandas"):
        one_run.to_dataframe()


def test_joint_names_are_checked(one_run, tmp_path):
    with pytest.raises(kd.ArgumentError, match="joint_names: needs 2 names"):
        one_run.to_csv(tmp_path / "x.csv", joint_names=["a", "b", "c"])
    with pytest.raises(kd.ArgumentError, match="joint_names: needs 2 names"):
        one_run.to_csv(tmp_path / "x.csv", joint_names="ab")
    with pytest.raises(kd.ArgumentError, match="joint_names: the names must be distinct"):
        one_run.to_csv(tmp_path / "x.csv", joint_names=["a", "a"])


# -- item 2: kinedyn simulate --csv, --track, --payload ------------------------------------
def test_simulate_csv_writes_the_run(capsys, tmp_path):
    path = tmp_path / "run.csv"
    code, out, _ = run(capsys, "simulate", "planar2r", "--to", "0.5", "0.3", "--duration",
                       "0.5", "--rate", "200", "--csv", str(path), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["csv"] == str(path)
    header, rows = read_csv(path)
    assert header[:3] == ["t", "q1", "q2"] and "V" in header and "q_ref1" in header
    assert rows.shape[0] == 101
    assert np.allclose(rows[:, 0], np.linspace(0.0, 0.5, 101), rtol=0, atol=1e-15)
    assert np.allclose(rows[-1, 1:3], data["q_final"], rtol=0, atol=1e-15)


@pytest.mark.parametrize("profile", ["quintic", "cubic", "lspb"])
def test_simulate_track_follows_the_profile(capsys, tmp_path, profile):
    path = tmp_path / "track.csv"
    goal, duration = np.array([1.0, 0.5]), 1.0
    code, out, _ = run(capsys, "simulate", "planar2r", "--to", *map(str, goal), "--track",
                       profile, "--duration", str(duration), "--rate", "400", "--csv",
                       str(path), "--json")
    assert code == 0
    data = json.loads(out)
    assert data["controller"] == "computed-torque" and data["track"] == profile
    # Computed torque from the reference's own initial state: the error stays at the
    # integrator's round-off (LSPB's acceleration jumps at its blends, which a fixed step
    # straddles: 1e-4 rad at 400 Hz), and the run ends at the goal with the profile.
    tol = 1e-3 if profile == "lspb" else 1e-6
    assert data["tracking_error_max"] < tol
    assert data["error_norm"] < tol
    header, rows = read_csv(path)
    col = {name: rows[:, i] for i, name in enumerate(header)}
    ref = getattr(tj, profile)(np.zeros(2), goal, duration)
    assert np.allclose(np.stack([col["q_ref1"], col["q_ref2"]], -1), ref.q(col["t"]),
                       rtol=0, atol=1e-14)
    assert np.max(np.abs(col["q_ref1"] - col["q1"])) < tol
    # The reference is the profile, not a set point: it moves along the run.
    assert col["q_ref1"][0] == 0.0 and abs(col["q_ref1"][-1] - 1.0) < 1e-12


def test_simulate_track_needs_a_tracking_controller(capsys):
    code, _, err = run(capsys, "simulate", "planar2r", "--to", "1", "0.5", "--track",
                       "quintic", "--controller", "pd-gravity")
    assert code == 1
    assert "--track needs a controller that tracks a reference" in err
    assert len(err.strip().splitlines()) == 1


def test_simulate_payload_changes_the_torques_as_with_payload(capsys, tmp_path, arm):
    goal = np.array([0.5, 0.3])
    tau, data = {}, {}
    for name, extra in (("bare", ()), ("payload", ("--payload", "2", "0.1", "0", "0"))):
        path = tmp_path / f"{name}.csv"
        code, out, _ = run(capsys, "simulate", "planar2r", "--to", *map(str, goal),
                           "--duration", "2", "--rate", "500", "--csv", str(path), "--json",
                           *extra)
        assert code == 0, out
        data[name] = json.loads(out)
        header, rows = read_csv(path)
        tau[name] = rows[:, [header.index("tau1"), header.index("tau2")]]
    assert data["payload"]["payload"] == {"mass": 2.0, "com": [0.1, 0.0, 0.0]}
    # The same run in Python on the arm Robot.with_payload builds gives the same torques.
    heavy = arm.with_payload(2.0, [0.1, 0.0, 0.0])
    ctl = PDGravity(heavy, data["payload"]["Kp"], data["payload"]["Kd"], goal)
    ref = simulate(heavy, np.zeros(2), np.zeros(2), np.linspace(0.0, 2.0, 1001), ctl,
                   method="rk4")
    assert np.allclose(tau["payload"], ref.tau, rtol=1e-9, atol=1e-9)
    # PD + gravity settles near the goal, where its torque is g(goal) of the model it ran.
    assert np.allclose(tau["payload"][-1], kd.gravity_vector(heavy, goal), rtol=1e-2)
    assert np.allclose(tau["bare"][-1], kd.gravity_vector(arm, goal), rtol=1e-2)
    assert np.all(np.abs(tau["payload"][-1] - tau["bare"][-1]) > 1.0)


@pytest.mark.parametrize("argv, message", [
    (("--payload", "1", "2"), "--payload takes MASS or MASS x y z, given 2 values"),
    (("--payload", "-1"), "--payload -1: "),
    (("--csv", "/nonexistent-dir-h2/run.csv"), "--csv '/nonexistent-dir-h2/run.csv': no such "
     "directory"),
])
def test_simulate_bad_options(capsys, argv, message):
    code, _, err = run(capsys, "simulate", "planar2r", "--to", "0.5", "0.3", *argv)
    assert code == 1
    assert message in err
    assert len(err.strip().splitlines()) == 1


# -- item 2: kinedyn ik --q0 ---------------------------------------------------------------
@pytest.mark.parametrize("q0", [(1.4, -1.4), (0.2, 1.4)])
def test_ik_q0_gives_the_solution_nearest_it(capsys, arm, q0):
    # planar2r reaches (1, 1) elbow down at (pi/2, -pi/2) and elbow up at (0, pi/2).
    branches = np.array([[np.pi / 2, -np.pi / 2], [0.0, np.pi / 2]])
    nearest = branches[np.argmin(np.linalg.norm(branches - q0, axis=1))]
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "1", "1", "--q0", *map(str, q0),
                       "--json")
    assert code == 0
    assert np.allclose(json.loads(out)["q"], nearest, atol=1e-7)
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "1", "1", "--all", "--q0",
                       *map(str, q0), "--json")
    assert code == 0
    sols = np.array(json.loads(out)["solutions"])
    assert len(sols) == 2 and np.allclose(sols[0], nearest, atol=1e-9)
    # In degrees with --deg, as every joint value typed.
    code, out, _ = run(capsys, "ik", "planar2r", "--pos", "1", "1", "--deg", "--json",
                       "--q0", *map(str, np.rad2deg(q0)))
    assert code == 0 and np.allclose(json.loads(out)["q"], nearest, atol=1e-7)


def test_ik_q0_needs_one_value_per_joint(capsys):
    code, _, err = run(capsys, "ik", "planar2r", "--pos", "1", "1", "--q0", "0.1")
    assert code == 1
    assert "--q0 needs 2 values (one per joint), given 1" in err


# -- item 8: derive --json, ik --all without a closed form, unreachable distance -----------
def test_derive_json_matches_the_library(capsys):
    code, out, _ = run(capsys, "derive", "planar2r", "--json")
    assert code == 0
    data = json.loads(out)
    dyn = kd.symbolic.derive(kd.models.planar2r(symbolic=True))
    names = {str(s): s for s in (*dyn.q, *dyn.qd, *dyn.parameters)}
    assert data["q"] == ["q1", "q2"] and set(data["parameters"]) == {str(s) for s in
                                                                      dyn.parameters}
    read = lambda text: sp.sympify(text, locals=names)  # noqa: E731
    for key in ("M", "C"):
        got = sp.Matrix([[read(e) for e in row] for row in data[key]])
        assert sp.simplify(got - getattr(dyn, key)) == sp.zeros(2, 2)
    assert sp.simplify(sp.Matrix([read(e) for e in data["g"]]) - dyn.g) == sp.zeros(2, 1)
    assert sp.simplify(read(data["K"]) - dyn.K) == 0
    assert data["latex"] == dyn.latex()
    # A numeric robot's (here through --param) prints numbers.
    code, out, _ = run(capsys, "derive", "planar2r", "--param", "l1=0.5", "--json")
    assert code == 0
    assert json.loads(out)["parameters"] == []


def test_ik_all_without_a_closed_form_says_to_drop_all(capsys):
    code, _, err = run(capsys, "ik", "panda", "--pos", "0.3", "0", "0.5", "--rpy", "0", "0",
                       "0", "--all")
    assert code == 1
    assert len(err.strip().splitlines()) == 1
    assert "no closed-form inverse kinematics" in err
    assert "drop --all to use the numerical solver" in err
    assert "kd.ik" not in err  # the library's advice, not the command's


def test_unreachable_distance_is_reported_alike(capsys, arm):
    target = np.array([2.5, 1.0])
    p = dict(kd.models.parameters("planar2r"))
    distance = np.linalg.norm(target) - (p["l1"] + p["l2"])  # beyond the outer circle
    with pytest.raises(kd.UnreachableError) as info:
        kd.ik_analytic(arm, target)
    res = kd.ik(arm, target)
    assert not res.success
    assert info.value.distance == pytest.approx(distance, rel=1e-12)
    assert res.position_error == pytest.approx(distance, rel=1e-9)
    phrase = f"{distance:.3g} m from the workspace boundary"
    assert phrase in str(info.value) and phrase in res.message
    # The command's two paths print the library's words.
    _, _, err_numeric = run(capsys, "ik", "planar2r", "--pos", "2.5", "1")
    _, _, err_closed = run(capsys, "ik", "planar2r", "--pos", "2.5", "1", "--all")
    assert phrase in err_numeric and phrase in err_closed
