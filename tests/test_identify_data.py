"""Identification from data files: ``kinedyn identify MODEL --data FILE``,
``kinedyn.identification.read_experiment``, the estimate written by ``--out`` and read back
(``load_estimate``, ``kinedyn dynamics --params-file``), and every bad file (issue 20,
item 1)."""
from __future__ import annotations

import json

import numpy as np
import pytest

import kinedyn as kd
from kinedyn.cli import main
from kinedyn.identification import (base_parameters, fourier_excitation, load_estimate,
                                    read_experiment)

N = 6
RATE_DIRECT = 20.0   # 200 samples over one period: q, qd, qdd given exactly
RATE_FILTER = 100.0  # 1000 samples: differentiation needs a finer grid


@pytest.fixture(scope="module")
def ur5():
    robot = kd.models.ur5()
    bp = base_parameters(robot)
    ex = fourier_excitation(robot, period=10.0, harmonics=5, optimize=False, seed=0, base=bp)
    return robot, bp, ex, bp(robot.inertial_parameters())


def motion(ex, robot, rate):
    t = np.arange(int(10.0 * rate)) / rate
    q, qd, qdd = ex(t)
    return t, q, qd, qdd, kd.rnea(robot, q, qd, qdd)


def write_csv(path, cols: dict):
    names = list(cols)
    data = np.column_stack([np.asarray(cols[c], dtype=float) for c in names])
    np.savetxt(path, data, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
    return str(path)


def by_index(t=None, q=None, qd=None, qdd=None, tau=None):
    cols = {} if t is None else {"t": t}
    for name, a in (("q", q), ("qd", qd), ("qdd", qdd), ("tau", tau)):
        if a is not None:
            cols.update({f"{name}{j + 1}": a[:, j] for j in range(a.shape[1])})
    return cols


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def run_json(capsys, *argv):
    code, out, err = run(capsys, *argv, "--json")
    assert code == 0, err
    return json.loads(out)


def estimate_of(d):
    return np.array([r["estimate"] for r in d["base_parameters"]]), \
        np.array([r["std"] for r in d["base_parameters"]])


# -- recovery ------------------------------------------------------------------------------
def test_noise_free_csv_recovers_the_base_parameters(ur5, tmp_path, capsys):
    robot, bp, ex, true = ur5
    t, q, qd, qdd, tau = motion(ex, robot, RATE_DIRECT)
    path = write_csv(tmp_path / "exp.csv", by_index(t, q, qd, qdd, tau))
    d = run_json(capsys, "identify", "ur5", "--data", path)
    est, _ = estimate_of(d)
    assert d["samples"] == 200 and d["preprocessing"] is None
    assert [r["name"] for r in d["base_parameters"]] == list(bp.names)
    # Relative to the largest base parameter: some true ones are zero.
    assert np.max(np.abs(est - true)) <= 1e-9 * np.max(np.abs(true))


def test_joint_names_npz_arrays_and_column_map_read_the_same(ur5, tmp_path, capsys):
    robot, bp, ex, true = ur5
    t, q, qd, qdd, tau = motion(ex, robot, RATE_DIRECT)
    named = {f"{robot.joints[j].name}_{k}": a[:, j] for k, a in
             (("q", q), ("qd", qd), ("qdd", qdd), ("tau", tau)) for j in range(N)}
    p1 = write_csv(tmp_path / "named.csv", named)
    p2 = str(tmp_path / "arrays.npz")
    np.savez(p2, t=t, q=q, qd=qd, qdd=qdd, tau=tau)
    p3 = str(tmp_path / "columns.npz")
    np.savez(p3, **{k: v for k, v in by_index(t, q, qd, qdd, tau).items() if k != "tau1"},
             torque_a=tau[:, 0])
    ref = read_experiment(write_csv(tmp_path / "i.csv", by_index(t, q, qd, qdd, tau)), robot)
    for p, cols in ((p1, None), (p2, None), (p3, {"tau1": "torque_a"})):
        e = read_experiment(p, robot, columns=cols)
        for k in ("q", "qd", "qdd", "tau"):
            np.testing.assert_array_equal(getattr(e, k), getattr(ref, k))
    assert read_experiment(p1, robot).columns["q"][0] == f"{robot.joints[0].name}_q"
    d = run_json(capsys, "identify", "ur5", "--data", p3, "--columns", "tau1=torque_a")
    assert np.max(np.abs(estimate_of(d)[0] - true)) <= 1e-9 * np.max(np.abs(true))


def test_noisy_csv_within_3_std(ur5, tmp_path, capsys):
    robot, bp, ex, true = ur5
    t, q, qd, qdd, tau = motion(ex, robot, RATE_DIRECT)
    tau = tau + np.random.default_rng(1).normal(0.0, 0.05, tau.shape)
    path = write_csv(tmp_path / "noisy.csv", by_index(t, q, qd, qdd, tau))
    for method in ("ols", "wls"):
        d = run_json(capsys, "identify", "ur5", "--data", path, "--method", method)
        est, std = estimate_of(d)
        z = np.abs(est - true) / std
        assert np.all(z <= 3.0), (method, z.max())
        assert z.max() > 0.3  # the noise did move the estimate: the std is not vacuous
        np.testing.assert_allclose(d["sigma"], 0.05, rtol=0.25)


def test_time_and_q_only_runs_the_filtering_recipe(ur5, tmp_path, capsys):
    robot, bp, ex, true = ur5
    t, q, _, _, tau = motion(ex, robot, RATE_FILTER)
    path = write_csv(tmp_path / "tq.csv", by_index(t, q=q, tau=tau))
    d = run_json(capsys, "identify", "ur5", "--data", path)
    pre = d["preprocessing"]
    assert pre["cutoff"] == 10.0 and pre["order"] == 4 and pre["rate"] == pytest.approx(100)
    assert pre["dropped_each_end"] == 50 and pre["samples_read"] == 1000
    assert pre["decimation"] == 5 and d["samples"] == 180  # range(50, 950, 5)
    assert "central differences" in pre["derivative"]
    est, _ = estimate_of(d)
    # Approximate: the central differences' truncation error ((ω Δt)²/12 at the top harmonic,
    # 0.5 Hz: 8e-5 of qdd) and what is left of the edge transient bias the estimate; measured
    # 1.3e-5 of its norm, asserted to 1e-3 (the exact-derivative path above is 1e-9).
    assert np.linalg.norm(est - true) <= 1e-3 * np.linalg.norm(true)
    assert np.max(np.abs(est - true)) <= 1e-3 * np.max(np.abs(true))
    text = run(capsys, "identify", "ur5", "--data", path, "--cutoff", "5")[1]
    assert "cut-off 5 Hz at 100 Hz sampling" in text and "100 samples dropped at each end, " \
        "then one in 10 kept (80 of 1000)" in text
    e = read_experiment(path, robot, cutoff=5.0, order=2, drop=7, decimate=1)
    assert (e.preprocessing.order, e.preprocessing.dropped, e.samples) == (2, 7, 986)
    np.testing.assert_allclose(e.t, t[7:-7])
    e = read_experiment(path, robot, decimate=3)
    np.testing.assert_allclose(e.t, t[50:950:3])


def test_time_and_q_only_with_noise_reports_honest_std(ur5, tmp_path, capsys):
    # The filtered torque noise is correlated over rate / (2 cutoff) = 5 samples: counted as
    # independent, the std were 2.5 times too small (RMS of error/std 2.5 over 8 seeds, up
    # to 7); the default decimation keeps one sample in 5 and the RMS is 1.1 (what an
    # honest std gives, up to the spread of 36 values). Judged by the RMS over the 36
    # parameters rather than their maximum, which is 3.2 for this seed.
    robot, bp, ex, true = ur5
    t, q, _, _, tau = motion(ex, robot, RATE_FILTER)
    tau = tau + np.random.default_rng(3).normal(0.0, 0.1, tau.shape)
    path = write_csv(tmp_path / "tq_noisy.csv", by_index(t, q=q, tau=tau))
    est, std = estimate_of(run_json(capsys, "identify", "ur5", "--data", path))
    rms = lambda z: float(np.sqrt(np.mean(z ** 2)))  # noqa: E731
    z = (est - true) / std
    assert 0.6 <= rms(z) <= 1.5 and np.all(np.abs(z) <= 4.0), z
    est1, std1 = estimate_of(run_json(capsys, "identify", "ur5", "--data", path,
                                      "--decimate", "1"))
    assert rms((est1 - true) / std1) > 2.0


def test_out_file_reads_back(ur5, tmp_path, capsys):
    robot, bp, ex, true = ur5
    t, q, qd, qdd, tau = motion(ex, robot, RATE_DIRECT)
    tau = tau + np.random.default_rng(2).normal(0.0, 0.02, tau.shape)
    path = write_csv(tmp_path / "noisy.csv", by_index(t, q, qd, qdd, tau))
    out = str(tmp_path / "est.json")
    d = run_json(capsys, "identify", "ur5", "--data", path, "--out", out)
    est, std = estimate_of(d)
    e = load_estimate(out)
    np.testing.assert_array_equal(e.theta_base, est)
    np.testing.assert_array_equal(e.std, std)
    assert e.names == tuple(bp.names) and e.method == "ols" and e.theta is None
    # An ols estimate has no full θ: the model's own, moved the least, carries it, and its
    # torques are the estimate's Y_b β.
    theta = e.full_theta(robot)
    np.testing.assert_allclose(bp(theta), est, rtol=0, atol=1e-9 * np.abs(est).max())
    x = np.array([0.3, -1.1, 0.7, 0.2, -0.4, 1.0])
    v, a = np.linspace(-1, 1, N), np.linspace(0.5, -0.5, N)
    Y = kd.regressor(robot, x, v, a)[:, bp.independent]
    code, o, err = run(capsys, "dynamics", "ur5", "--q", *map(str, x), "--qd", *map(str, v),
                       "--qdd", *map(str, a), "--json", "--params-file", out)
    assert code == 0, err
    np.testing.assert_allclose(json.loads(o)["tau"], Y @ est, rtol=1e-9, atol=1e-9)
    # ... and not the model's own torques: the option is not ignored.
    assert not np.allclose(json.loads(o)["tau"], kd.rnea(robot, x, v, a), rtol=1e-7)


def test_physical_out_gives_theta_for_with_inertial_parameters(ur5, tmp_path, capsys):
    robot, bp, ex, true = ur5
    t, q, qd, qdd, tau = motion(ex, robot, RATE_DIRECT)
    path = write_csv(tmp_path / "exp.csv", by_index(t, q, qd, qdd, tau))
    out = tmp_path / "phys.json"
    d = run_json(capsys, "identify", "ur5", "--data", path, "--method", "physical",
                 "--out", str(out))
    e = load_estimate(out)
    np.testing.assert_array_equal(e.theta, d["theta"])
    assert e.theta.shape == (10 * N,)
    r2 = robot.with_inertial_parameters(e.theta)
    np.testing.assert_allclose(bp(r2.inertial_parameters()), e.theta_base, rtol=1e-6,
                               atol=1e-6 * np.abs(true).max())
    np.testing.assert_allclose(e.apply(robot).inertial_parameters(), e.theta, rtol=1e-12,
                               atol=1e-15)


def test_simulated_experiment_writes_out_too(tmp_path, capsys):
    out = tmp_path / "sim.json"
    d = run_json(capsys, "identify", "planar2r", "--duration", "2", "--rate", "25",
                 "--iterations", "0", "--harmonics", "2", "--noise", "0", "--out", str(out))
    e = load_estimate(out)
    assert d["out"] == str(out) and e.robot == "planar2r" and e.info["samples"] == 50
    np.testing.assert_array_equal(e.theta_base, [r["estimate"] for r in d["base_parameters"]])
    # noise-free: the least change of the model's own theta is no change
    arm = kd.models.planar2r()
    np.testing.assert_allclose(e.apply(arm).inertial_parameters(), arm.inertial_parameters(),
                               atol=1e-9)


def test_an_impossible_ols_theta_says_to_use_physical(tmp_path):
    # planar2r's links are thin rods (a zero principal moment): any move of the unseen
    # inertias from the least-norm correction makes one negative.
    arm = kd.models.planar2r()
    bp = base_parameters(arm)
    beta = bp(arm.inertial_parameters())
    rec = {"format": "kinedyn-estimate", "robot": "planar2r", "n": 2, "method": "ols",
           "theta": None, "base_parameters": [
               {"name": nm, "estimate": float(b) * (1.05 if k == 2 else 1.0), "std": 0.0}
               for k, (nm, b) in enumerate(zip(bp.names, beta))]}
    p = tmp_path / "e.json"
    p.write_text(json.dumps(rec))
    with pytest.raises(kd.ArgumentError, match=r"no physically possible link .*--method "
                       "physical"):
        load_estimate(p).apply(arm)
    rec["base_parameters"][0]["name"] = "m1"  # a regrouping this robot does not have
    p.write_text(json.dumps(rec))
    with pytest.raises(kd.ArgumentError, match="base parameters are not the estimate's"):
        load_estimate(p).full_theta(arm)


# -- bad files -----------------------------------------------------------------------------
@pytest.fixture(scope="module")
def small(ur5):
    robot, bp, ex, true = ur5
    t, q, qd, qdd, tau = motion(ex, robot, RATE_DIRECT)
    return robot, t, q, qd, qdd, tau


def cli_error(capsys, *argv):
    code, out, err = run(capsys, *argv)
    assert code == 1 and out == ""
    lines = err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("kinedyn: error: ") \
        and "internal" not in lines[0], err
    return lines[0]


def test_bad_files_are_typed_errors_naming_column_or_row(small, tmp_path, capsys):
    robot, t, q, qd, qdd, tau = small
    full = by_index(t, q, qd, qdd, tau)

    def case(name, cols, match, **kw):
        p = write_csv(tmp_path / f"{name}.csv", cols)
        with pytest.raises(kd.ArgumentError, match=match):
            read_experiment(p, robot, **kw)
        return p

    # missing column
    p = case("missing", {k: v for k, v in full.items() if k != "tau3"},
             r"no column 'tau3' \(nor elbow_joint_tau\)")
    assert "'tau3'" in cli_error(capsys, "identify", "ur5", "--data", p)
    case("no_tau", {k: v for k, v in full.items() if not k.startswith("tau")},
         r"no column tau1 .*its columns: t, q1")
    # wrong joint count: a seventh joint, or a five-joint file
    p = case("seven", {**full, "q7": t}, r"column 'q7': ur5 has 6 joints")
    assert "'q7'" in cli_error(capsys, "identify", "ur5", "--data", p)
    case("five", by_index(t, q[:, :5], qd[:, :5], qdd[:, :5], tau[:, :5]),
         r"no column 'q6'")
    npz = tmp_path / "five.npz"
    np.savez(npz, q=q[:, :5], qd=qd, qdd=qdd, tau=tau)
    with pytest.raises(kd.ArgumentError, match=r"array 'q' of five.npz has 5 columns, ur5 has 6"):
        read_experiment(npz, robot)
    # NaN rows and empty cells
    bad = {k: v.copy() for k, v in full.items()}
    bad["qd4"][16] = np.nan
    p = case("nan", bad, r"row 17 \(line 18\) of nan.csv, column 'qd4': nan .* 1 rows")
    assert "row 17 (line 18)" in cli_error(capsys, "identify", "ur5", "--data", p)
    p = tmp_path / "empty_cell.csv"
    text = open(write_csv(p, full)).read().splitlines()
    text[3] = text[3].replace(text[3].split(",")[2], "", 1)
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(kd.ArgumentError, match=r"row 3 \(line 4\) of empty_cell.csv, column 'q2'"):
        read_experiment(p, robot)
    text[3] = text[3].replace(",,", ",abc,", 1)
    p.write_text("\n".join(text) + "\n")
    with pytest.raises(kd.ArgumentError, match=r"row 3 of empty_cell.csv, column 'q2': not a "
                       r"number: 'abc'"):
        read_experiment(p, robot)
    p.write_text("\n".join(text[:2] + [text[2] + ",1"]) + "\n")
    with pytest.raises(kd.ArgumentError, match="row 2 of empty_cell.csv has 26 fields"):
        read_experiment(p, robot)
    p.write_text("")
    with pytest.raises(kd.ArgumentError, match="is empty"):
        read_experiment(p, robot)
    p.write_text(text[0] + "\n")
    with pytest.raises(kd.ArgumentError, match="has no data rows"):
        read_experiment(p, robot)
    with pytest.raises(kd.ArgumentError, match="no such file"):
        read_experiment(tmp_path / "nope.csv", robot)
    (tmp_path / "junk.npz").write_text("not a zip")
    with pytest.raises(kd.ArgumentError, match="not a readable .npz"):
        read_experiment(tmp_path / "junk.npz", robot)
    np.savez(tmp_path / "three.npz", q=np.zeros((2, 2, 2)))
    with pytest.raises(kd.ArgumentError, match="'q' of three.npz is not a 1-D or 2-D"):
        read_experiment(tmp_path / "three.npz", robot)
    np.savez(tmp_path / "short.npz", q=q, qd=qd, qdd=qdd, tau=tau[:-1])
    with pytest.raises(kd.ArgumentError, match="differ in length"):
        read_experiment(tmp_path / "short.npz", robot)
    dup = tmp_path / "dup.csv"
    dup.write_text("q1,q1\n0,0\n")
    with pytest.raises(kd.ArgumentError, match="names column 'q1' twice"):
        read_experiment(dup, robot)
    # qd without qdd; neither qd nor t
    case("no_qdd", {k: v for k, v in full.items() if not k.startswith("qdd")},
         r"has qd but no qdd1")
    p = case("no_t", {k: v for k, v in full.items() if not k.startswith("qd") and k != "t"},
             r"neither qd1, qdd1 nor a time column 't'")
    assert "--data" in cli_error(capsys, "identify", "ur5", "--data", p)


def test_bad_time_and_too_few_samples(small, tmp_path, capsys):
    robot, t, q, qd, qdd, tau = small
    tq = by_index(t, q=q, tau=tau)

    def case(name, cols, match, **kw):
        p = write_csv(tmp_path / f"{name}.csv", cols)
        with pytest.raises(kd.ArgumentError, match=match):
            read_experiment(p, robot, **kw)
        return p

    swapped = dict(tq, t=t.copy())
    swapped["t"][[40, 41]] = swapped["t"][[41, 40]]
    p = case("unsorted", swapped, r"t of unsorted.csv is not increasing: row 42 has "
             r"t = 2 s after 2.05 s in row 41")
    assert "not increasing: row 42" in cli_error(capsys, "identify", "ur5", "--data", p)
    jitter = dict(tq, t=t.copy())
    jitter["t"][100:] += 0.01
    p = case("jitter", jitter, r"not uniformly sampled: the step from row 100 to row 101 is "
             r"0.06 s, the median 0.05 s")
    assert "not uniformly sampled" in cli_error(capsys, "identify", "ur5", "--data", p)
    # too few samples: for the filter, and for the estimate itself
    p = case("few_t", {k: v[:30] for k, v in tq.items()}, r"has 30 samples: filtering at 2 Hz "
             r"\(order 4\) and dropping 50 at each end needs at least 103")
    assert "needs at least 103" in cli_error(capsys, "identify", "ur5", "--data", p)
    case("two", {k: v[:2] for k, v in tq.items()}, r"has 2 samples: .* at least 3")
    p = write_csv(tmp_path / "few.csv", {k: v[:3] for k, v in
                                          by_index(t, q, qd, qdd, tau).items()})
    err = cli_error(capsys, "identify", "ur5", "--data", p)
    assert "--data" in err and "here 3 samples for 36 base parameters" in err
    # the filter's arguments
    p = write_csv(tmp_path / "tq.csv", tq)
    for kw, match in ((dict(cutoff=10.0), r"cutoff: .*in \(0, 10\) Hz, below the Nyquist "
                       r"frequency of the file's 20 Hz"),
                      (dict(cutoff=-1.0), "cutoff: "), (dict(cutoff=float("nan")), "cutoff: "),
                      (dict(order=0), "order: "), (dict(order=2.5), "order: "),
                      (dict(drop=0), "drop: "), (dict(decimate=0), "decimate: ")):
        with pytest.raises(kd.ArgumentError, match=match):
            read_experiment(p, robot, **kw)
    assert "--cutoff: the cut-off must be in (0, 10) Hz" in cli_error(
        capsys, "identify", "ur5", "--data", p, "--cutoff", "12")
    assert "--filter-order: " in cli_error(capsys, "identify", "ur5", "--data", p,
                                           "--filter-order", "0")


def test_bad_options_and_estimate_files(small, tmp_path, capsys):
    robot, t, q, qd, qdd, tau = small
    p = write_csv(tmp_path / "exp.csv", by_index(t, q, qd, qdd, tau))
    with pytest.raises(kd.ArgumentError, match=r"columns: 'speed1': keys are t, q1"):
        read_experiment(p, robot, columns={"speed1": "q1"})
    with pytest.raises(kd.ArgumentError, match=r"columns: q1=pos: exp.csv has no column 'pos'"):
        read_experiment(p, robot, columns={"q1": "pos"})
    with pytest.raises(kd.ArgumentError, match=r"columns: t=time: exp.csv has no column"):
        read_experiment(p, robot, columns={"t": "time"})
    assert "NAME=COL expected" in cli_error(capsys, "identify", "ur5", "--data", p,
                                            "--columns", "q1")
    assert "--columns: " in cli_error(capsys, "identify", "ur5", "--data", p,
                                      "--columns", "q1=pos")
    assert "--noise sets the simulated experiment" in cli_error(
        capsys, "identify", "ur5", "--data", p, "--noise", "0.1")
    assert "--decimate applies to --data only" in cli_error(capsys, "identify", "ur5",
                                                            "--decimate", "2")
    assert "--cutoff applies to --data only" in cli_error(capsys, "identify", "ur5",
                                                          "--cutoff", "3")
    assert "--out" in cli_error(capsys, "identify", "ur5", "--data", p, "--out",
                                str(tmp_path / "no" / "dir" / "e.json"))
    # estimate files
    bad = tmp_path / "bad.json"
    for text, match in (("{", "is not JSON"), ('{"a": 1}', "is not a kinedyn estimate"),
                        ('{"format": "kinedyn-estimate", "robot": "ur5"}', "malformed"),
                        ('{"format": "kinedyn-estimate", "robot": "ur5", "n": 6, "method": '
                         '"physical", "base_parameters": [], "theta": [1, 2]}',
                         "theta has 2 values, 60 expected")):
        bad.write_text(text)
        with pytest.raises(kd.ArgumentError, match=match):
            load_estimate(bad)
        err = cli_error(capsys, "dynamics", "ur5", "--q", *["0"] * 6, "--qd", *["0"] * 6,
                        "--qdd", *["0"] * 6, "--params-file", str(bad))
        assert err.startswith(f"kinedyn: error: --params-file {bad}: ")
    with pytest.raises(kd.ArgumentError, match="cannot read"):
        load_estimate(tmp_path / "nope.json")
    out = tmp_path / "e.json"
    assert run(capsys, "identify", "ur5", "--data", p, "--out", str(out))[0] == 0
    with pytest.raises(kd.ArgumentError, match="robot: the estimate is of ur5 .*not of puma560"):
        load_estimate(out).full_theta(kd.models.puma560())
    assert "not of puma560" in cli_error(capsys, "dynamics", "puma560", "--q", *["0"] * 6,
                                         "--qd", *["0"] * 6, "--qdd", *["0"] * 6,
                                         "--params-file", str(out))
