"""kinedyn.properties: the certificate of SPEC.md section 4 (certify, PropertyReport, bounds).

Golden values: SPEC.md's planar arm in closed form (its M, C, g written out here, not taken
from the kernels); the rigorous bounds must contain them and stay within 5 %. The 6-DoF and
7-DoF robots: every property holds, fresh random configurations never exceed the bounds.
"""
from __future__ import annotations

import json
import sys

import numpy as np
import pytest
from scipy.optimize import minimize

import kinedyn as kd
from kinedyn import cli
from kinedyn.errors import ArgumentError, ModelError
from kinedyn.properties import PropertyReport, certify
from kinedyn.properties import bounds as B
from random_robots import robots
from hypothesis import given, settings


# SPEC.md's arm with parameters that are not the defaults, so no constant is a coincidence
P2 = dict(l1=1.2, l2=0.9, lc1=0.5, lc2=0.35, m1=2.0, m2=1.5, I1=0.2, I2=0.1, g0=9.81)


def spec_M(q2, l1, l2, lc1, lc2, m1, m2, I1, I2, g0):
    c = np.cos(q2)
    M11 = m1 * lc1 ** 2 + m2 * (l1 ** 2 + lc2 ** 2 + 2 * l1 * lc2 * c) + I1 + I2
    M12 = m2 * (lc2 ** 2 + l1 * lc2 * c) + I2
    M22 = m2 * lc2 ** 2 + I2 + 0 * c
    return np.stack([np.stack([M11, M12], -1), np.stack([M12, M22], -1)], -2)


def spec_dg(q1, q2, l1, l2, lc1, lc2, m1, m2, I1, I2, g0):
    a, b = (m1 * lc1 + m2 * l1) * g0, m2 * lc2 * g0
    s1, s12 = np.sin(q1), np.sin(q1 + q2)
    return np.stack([np.stack([-a * s1 - b * s12, -b * s12], -1),
                     np.stack([-b * s12, -b * s12], -1)], -2)


def spec_C_unit(t):
    """``C(q, x) / h`` for ``x = (cos t, sin t)``: SPEC.md's C with qd replaced by x."""
    x1, x2 = np.cos(t), np.sin(t)
    return np.stack([np.stack([-x2, -(x1 + x2)], -1), np.stack([x1, 0 * x1], -1)], -2)


def _polish(f, x0):
    """The maximum of ``f`` near ``x0`` (a grid's best point), to round-off."""
    res = minimize(lambda x: -f(x), x0, method="Nelder-Mead",
                   options={"xatol": 1e-12, "fatol": 1e-15, "maxfev": 4000})
    return max(-res.fun, f(np.asarray(x0, dtype=float)))


def spec_truth(p):
    """The constants of SPEC.md's arm from its closed forms: dense grids, polished."""
    q2 = np.linspace(-np.pi, np.pi, 200_001)
    ev = np.linalg.eigvalsh(spec_M(q2, **p))
    a, b = (p["m1"] * p["lc1"] + p["m2"] * p["l1"]) * p["g0"], p["m2"] * p["lc2"] * p["g0"]
    h = p["m2"] * p["l1"] * p["lc2"]
    g1 = np.linspace(-np.pi, np.pi, 801)
    Q1, Q2 = np.meshgrid(g1, g1, indexing="ij")
    kg_grid = np.linalg.svd(spec_dg(Q1, Q2, **p), compute_uv=False)[..., 0]
    i = np.unravel_index(np.argmax(kg_grid), kg_grid.shape)
    kg = _polish(lambda x: np.linalg.svd(spec_dg(x[0], x[1], **p), compute_uv=False)[0],
                 [g1[i[0]], g1[i[1]]])
    t = np.linspace(-np.pi, np.pi, 20_001)
    cn = np.linalg.svd(spec_C_unit(t), compute_uv=False)[:, 0]
    kc = h * _polish(lambda x: np.linalg.svd(spec_C_unit(x[0]), compute_uv=False)[0],
                     [t[np.argmax(cn)]])
    # dM/dq2 = -h sin q2 [[2, 1], [1, 0]]: k_M = h ||[[2, 1], [1, 0]]||_2 = h (1 + sqrt 2)
    return {"alpha": ev[:, 0].min(), "beta": ev[:, -1].max(), "k": np.hypot(a + b, b),
            "k_g": kg, "k_c": kc, "k_M": h * (1 + np.sqrt(2)),
            "beta_book": 2 * np.abs(spec_M(q2, **p)).max(), "k_M_book": 4 * 2 * h,
            "k_c_book": 4 * h, "k_g_book": 2 * (a + b)}


@pytest.fixture(scope="module", params=["default", "P2"])
def planar(request):
    p = P2 if request.param == "P2" else dict(l1=1.0, l2=1.0, lc1=0.5, lc2=0.5, m1=1.0,
                                              m2=1.0, I1=1 / 12, I2=1 / 12, g0=9.81)
    robot = kd.models.planar2r(**p)
    return robot, certify(robot, samples=256, seed=11), spec_truth(p)


def _get(report, key):
    for e in report.properties:
        if key in e.estimate:
            return e.estimate[key], (None if e.bound is None else e.bound.get(key))
    raise KeyError(key)


# -- planar2r: golden constants and tight bounds -------------------------------------------
@pytest.mark.parametrize("key", ["alpha", "beta", "k", "k_g", "k_c", "k_M", "beta_book",
                                 "k_M_book", "k_c_book", "k_g_book"])
def test_planar2r_estimates_equal_closed_forms(planar, key):
    _, rep, truth = planar
    est, _ = _get(rep, key)
    assert est == pytest.approx(truth[key], rel=1e-6, abs=1e-9)


@pytest.mark.parametrize("key", ["alpha", "beta", "k", "k_g", "k_c", "k_M", "beta_book",
                                 "k_M_book", "k_c_book", "k_g_book"])
def test_planar2r_bounds_contain_truth_within_5_percent(planar, key):
    _, rep, truth = planar
    _, bnd = _get(rep, key)
    true = truth[key]
    if key == "alpha":
        assert 0.95 * true <= bnd <= true
    else:
        assert true <= bnd <= 1.05 * true


def test_planar2r_every_property_holds_with_its_method(planar):
    _, rep, truth = planar
    assert rep.holds
    assert [e.number for e in rep.properties] == [1, 2, 3, 4, 5, 6]
    assert [e.method for e in rep.properties] == ["bound", "bound", "sampled", "bound",
                                                  "bound", "sampled"]
    assert rep[1].bound["min_eigenvalue"] > 0  # positive definite on the whole torus, proven
    assert rep[3].estimate["skew_residual"] < 1e-12
    assert rep[6].estimate["regressor_residual"] < 1e-11


def test_planar2r_worst_cases_are_where_the_closed_forms_say(planar):
    robot, rep, truth = planar
    # ||g|| is largest with both links horizontal, on either side; beta at q2 = 0
    q = np.array(rep[5].worst["k"]["q"])
    assert abs(np.cos(q[0])) == pytest.approx(1, abs=1e-5)
    assert np.cos(q[1]) == pytest.approx(1, abs=1e-5)
    assert np.cos(rep[2].worst["beta"]["q"][1]) == pytest.approx(1, abs=1e-5)
    for key in ("alpha", "beta"):
        w = rep[2].worst[key]
        ev = np.linalg.eigvalsh(kd.mass_matrix(robot, w["q"]))
        assert w["value"] == pytest.approx(ev[0] if key == "alpha" else ev[-1], rel=1e-12)


def test_book_constants_exceed_the_tight_ones(planar):
    _, rep, _ = planar
    for tight, book in (("beta", "beta_book"), ("k_M", "k_M_book"), ("k_c", "k_c_book"),
                        ("k_g", "k_g_book")):
        assert _get(rep, book)[0] >= _get(rep, tight)[0]


# -- property 3 can fail ---------------------------------------------------------------------
def broken_coriolis(robot, q, qd):
    """SPEC.md's other factorisation [[-2h qd2, -h qd2], [h qd1, 0]]: same C qd, not skew."""
    h = (robot.links[1].mass * 1.0 * 0.5) * np.sin(q[..., 1])  # m2 l1 lc2 sin q2, default arm
    z = 0 * h
    return np.stack([np.stack([-2 * h * qd[..., 1], -h * qd[..., 1]], -1),
                     np.stack([h * qd[..., 0], z], -1)], -2)


def test_broken_coriolis_matrix_fails_property_3():
    arm = kd.models.planar2r()
    q = np.array([[0.3, 1.1], [-2.0, 0.4]])
    qd = np.array([[0.7, -0.2], [1.5, 0.9]])
    # the broken C gives the same C qd (the check is on the matrix, not on the vector)
    np.testing.assert_allclose(np.einsum("...ij,...j->...i", broken_coriolis(arm, q, qd), qd),
                               np.einsum("...ij,...j->...i", kd.coriolis_matrix(arm, q, qd), qd),
                               atol=1e-12)
    good = certify(arm, samples=64, seed=2, method="sampled")
    bad = certify(arm, samples=64, seed=2, method="sampled", _coriolis=broken_coriolis)
    assert good[3].holds and not bad[3].holds and not bad.holds
    assert bad[3].estimate["skew_residual"] > 0.1
    assert good[1].holds and bad[1].holds  # the other properties are untouched


# -- the 6-DoF and 7-DoF robots --------------------------------------------------------------
@pytest.fixture(scope="module", params=["puma560", "ur5", "iiwa", "panda"])
def arm_report(request):
    robot = kd.models.load(request.param)
    small = request.param in ("iiwa", "panda")  # large expansions: a tiny budget keeps it quick
    return robot, certify(robot, samples=32 if small else 128, seed=5,
                          boxes=8 if small else 300)


def test_real_arms_every_property_holds(arm_report):
    robot, rep = arm_report
    assert rep.holds, str(rep)
    assert rep[3].estimate["skew_residual"] < 1e-12 * max(1.0, rep[2].estimate["beta"]) * 100
    for e in rep.properties:
        assert e.checked
        if e.bound is not None:
            for k, b in e.bound.items():
                assert np.isfinite(b)
                est = e.estimate[k] if k in e.estimate else e.estimate["min_eigenvalue"]
                assert (b <= est) if k in ("alpha", "min_eigenvalue") else (b >= est)


def test_real_arms_fresh_samples_never_exceed_the_bounds(arm_report):
    robot, rep = arm_report
    from kinedyn.dynamics.derivatives import gravity_jacobian, mass_matrix_derivatives

    # the constants are suprema over the report's domain (the limit box by default)
    lo, hi = np.array(rep.box).T
    assert rep.domain == "limits" and np.all(hi - lo <= 2 * np.pi + 1e-12)
    q = np.random.default_rng(99).uniform(lo, hi, (300, robot.n))
    ev = np.linalg.eigvalsh(kd.mass_matrix(robot, q))
    g = kd.gravity_vector(robot, q)
    Dg = gravity_jacobian(robot, q)
    D = np.moveaxis(mass_matrix_derivatives(robot, q), -3, -1)
    b2, b4, b5 = rep[2].bound, rep[4].bound, rep[5].bound
    assert ev[:, 0].min() >= b2["alpha"] and ev[:, -1].max() <= b2["beta"]
    assert np.linalg.norm(g, axis=1).max() <= b5["k"]
    assert np.linalg.svd(Dg, compute_uv=False)[:, 0].max() <= b5["k_g"]
    # C(q, x) for unit x: the Christoffel matrix of the kernels, not the expansion
    x = np.random.default_rng(7).standard_normal((300, robot.n))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    Cx = kd.coriolis_matrix(robot, q, x)
    assert np.linalg.svd(Cx, compute_uv=False)[:, 0].max() <= b4["k_c"]
    dMx = np.einsum("zabc,zc->zab", D, x)
    assert np.linalg.svd(dMx, compute_uv=False)[:, 0].max() <= b2["k_M"]
    assert robot.n * np.abs(kd.mass_matrix(robot, q)).max() <= b2["beta_book"]


def test_real_arms_bound_gaps_are_reported(arm_report):
    _, rep = arm_report
    text = str(rep)
    assert "gap" in text and " %" in text
    assert any("Unsettled budgets" in s for s in rep.notes)


# -- prismatic joints, symbolic robots, errors -----------------------------------------------
def test_prismatic_robot_constants_on_the_limit_box():
    scara = kd.models.load("scara")
    rep = certify(scara, samples=64, seed=1)
    assert rep.holds
    assert all(e.bound is None for e in rep.properties)
    assert rep[5].method == "sampled" and "limit box" in rep[5].name
    assert any("limit box only" in s for s in rep.notes)
    lo, hi = scara.lower, scara.upper
    for e in rep.properties:
        for w in e.worst.values():
            q = np.array(w["q"])
            for i, j in enumerate(scara.joints):
                if not j.is_revolute:
                    assert lo[i] <= q[i] <= hi[i]
    with pytest.raises(ArgumentError, match="method"):
        certify(scara, samples=64, method="bound")


def test_the_note_names_each_sliding_joint_by_its_kind():
    import dataclasses

    scara = kd.models.load("scara")
    i = next(i for i, j in enumerate(scara.joints) if not j.is_revolute)
    note = " ".join(certify(scara, samples=64, seed=1).notes)
    assert f"{scara.joints[i].name} (prismatic)" in note
    joints = list(scara.joints)  # the same joint as a screw: it turns as it slides
    joints[i] = dataclasses.replace(joints[i], kind="helical", pitch=0.01, point=np.zeros(3))
    note = " ".join(certify(scara.replace(joints=tuple(joints)), samples=64, seed=1).notes)
    assert f"{scara.joints[i].name} (helical)" in note and "prismatic" not in note


def test_prismatic_joint_without_limits_is_a_model_error():
    scara = kd.models.load("scara")
    i = next(i for i, j in enumerate(scara.joints) if not j.is_revolute)
    joints = list(scara.joints)
    import dataclasses

    joints[i] = dataclasses.replace(joints[i], lower=-np.inf, upper=np.inf)
    free = scara.replace(joints=tuple(joints))
    with pytest.raises(ModelError, match=joints[i].name):
        certify(free, samples=64)


@pytest.mark.parametrize("kwargs, name", [
    ({"samples": 3}, "samples"), ({"samples": 100.0}, "samples"), ({"seed": -1}, "seed"),
    ({"seed": 1.5}, "seed"), ({"method": "exactly"}, "method"), ({"client": object()}, "client"),
    ({"boxes": 0}, "boxes"), ({"rtol": 2.0}, "rtol")])
def test_bad_arguments_name_the_culprit(kwargs, name):
    with pytest.raises(ArgumentError, match=name) as info:
        certify(kd.models.planar2r(), **kwargs)
    assert info.value.name == name


def test_not_a_robot_and_symbolic_robot():
    with pytest.raises(ArgumentError, match="robot"):
        certify("planar2r")
    with pytest.raises(ModelError, match="symbolic"):
        certify(kd.models.planar2r(symbolic=True))


def test_property_6_without_the_regressor_is_not_checked(monkeypatch):
    monkeypatch.setitem(sys.modules, "kinedyn.dynamics.regressor", None)
    rep = certify(kd.models.planar2r(), samples=32, seed=0, method="sampled")
    e6 = rep[6]
    assert not e6.checked and not e6.holds and "not yet checked" in e6.note
    assert not rep.holds and "NOT CHECKED" in str(rep)
    assert all(e.holds for e in rep.properties[:5])


# -- the report ------------------------------------------------------------------------------
def test_report_json_round_trip_and_renderings():
    rep = certify(kd.models.planar2r(), samples=64, seed=4)
    d = rep.to_dict()
    text = json.dumps(d)
    back = json.loads(text)
    assert back == d
    assert PropertyReport.from_dict(back).to_dict() == d
    assert set(d) >= {"robot", "properties"} and d["robot"] == "planar2r"
    assert [p["number"] for p in d["properties"]] == [1, 2, 3, 4, 5, 6]
    assert {"name", "holds", "method", "estimate", "bound", "worst"} <= set(d["properties"][1])
    s = str(rep)
    for word in ("property", "holds", "constant", "estimate", "bound", "method", "alpha",
                 "k_c_book", "Mdot - 2C"):
        assert word in s
    h = rep._repr_html_()
    assert "<table>" in h and "k_g_book" in h


def test_same_seed_same_report_and_seed_recorded():
    a = certify(kd.models.planar2r(), samples=32, seed=8, method="sampled").to_dict()
    b = certify(kd.models.planar2r(), samples=32, seed=8, method="sampled").to_dict()
    a.pop("seconds"), b.pop("seconds")
    assert a == b
    c = certify(kd.models.planar2r(), samples=16, method="sampled")
    assert isinstance(c.seed, int) and c.seed >= 0


# -- the bounds machinery --------------------------------------------------------------------
def test_fit_recovers_a_trigonometric_polynomial_and_rejects_others():
    f = lambda Q: np.stack([1 + 0.5 * np.cos(Q[:, 1]) * np.sin(2 * Q[:, 2]),  # noqa: E731
                            np.cos(2 * Q[:, 1] + Q[:, 2])], -1)
    P = B.fit(f, 3, [1, 2], 2, (2,))
    q = np.random.default_rng(0).uniform(-5, 5, (50, 3))
    np.testing.assert_allclose(P(q), f(q), atol=1e-13)
    np.testing.assert_array_equal(P.active, [1, 2])
    with pytest.raises(ModelError, match="trigonometric polynomial"):
        B.fit(lambda Q: np.cos(3 * Q[:, :1]), 1, [0], 2, (1,))


def test_branch_and_bound_on_a_known_maximum():
    # ||(cos q1 + cos q2, 0.3 sin 2 q2)|| has its maximum 2 at q = 0
    def f(Q):
        return np.stack([np.cos(Q[:, 0]) + np.cos(Q[:, 1]), 0.3 * np.sin(2 * Q[:, 1])], -1)

    P = B.fit(f, 2, [0, 1], 2, (2,))
    res = B.branch_and_bound(P, "vnorm", 1.9, rtol=1e-3, budget=100000)
    assert res.converged and 2.0 <= res.bound <= 2.0 * (1 + 1.01e-3)
    # a tiny budget still gives a valid bound, only a looser one
    loose = B.branch_and_bound(P, "vnorm", 1.9, rtol=1e-3, budget=4)
    assert not loose.converged and loose.bound >= 2.0


def test_tensor_norm_lower_is_attained_and_below_the_unfoldings():
    X = np.random.default_rng(3).standard_normal((20, 4, 4, 4))
    val, x = B.tensor_norm_lower(X)
    np.testing.assert_allclose(np.linalg.norm(x, axis=1), 1, atol=1e-12)
    attained = np.linalg.svd(np.einsum("zabi,zi->zab", X, x), compute_uv=False)[:, 0]
    np.testing.assert_allclose(val, attained, rtol=1e-12)
    upper = B.evaluate(B.functional("tnorm")[1], 3, X)
    assert np.all(val <= upper * (1 + 1e-12))
    # a tensor of one slice: its norm is that slice's spectral norm
    Y = np.zeros((1, 3, 3, 3))
    Y[0, :, :, 1] = np.diag([3.0, 1.0, 2.0])
    assert B.tensor_norm_lower(Y)[0][0] == pytest.approx(3.0)


# -- the command line ------------------------------------------------------------------------
def test_cli_certify_text_and_json(capsys):
    assert cli.main(["certify", "planar2r", "--samples", "64", "--seed", "3"]) == 0
    out = capsys.readouterr().out
    assert "planar2r" in out and "k_c_book" in out and "bound" in out
    assert cli.main(["certify", "planar2r", "--samples", "32", "--seed", "3", "--json",
                     "--sampled"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["robot"] == "planar2r" and d["seed"] == 3 and d["holds"] == "sampled"
    assert len(d["properties"]) == 6
    assert cli.main(["certify", "scara", "--samples", "32", "--seed", "1", "--sampled",
                     "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["properties"][4]["bound"] is None


@pytest.mark.parametrize("argv, msg", [
    (["certify", "nosuch"], "unknown model"),
    (["certify", "planar2r", "--samples", "3"], "--samples"),
    (["certify", "planar2r", "--boxes", "0"], "--boxes"),
    (["certify", "planar2r", "--seed", "-2"], "--seed"),
    (["certify", "planar2r", "--samples", "many"], "invalid int"),
    (["certify"], "MODEL"),
])
def test_cli_certify_errors_are_one_line(capsys, argv, msg):
    assert cli.main(argv) == 1
    err = capsys.readouterr().err
    assert msg in err and err.count("\n") == 1


def test_cli_certify_fails_with_status_1_when_a_property_fails(capsys, monkeypatch):
    monkeypatch.setitem(sys.modules, "kinedyn.dynamics.regressor", None)
    assert cli.main(["certify", "planar2r", "--samples", "32", "--seed", "0", "--sampled"]) == 1
    assert "NOT CHECKED" in capsys.readouterr().out


def test_a_model_outside_the_theory_falls_back_to_sampling(monkeypatch):
    # a fake expansion failure: certify says so instead of returning a bound it cannot prove
    def refuse(*args, **kwargs):
        raise ModelError("the function is not a trigonometric polynomial (test)")

    monkeypatch.setattr(B, "fit", refuse)
    rep = certify(kd.models.planar2r(), samples=32, seed=0)
    assert all(e.bound is None for e in rep.properties)
    assert rep[2].method == "sampled" and any("no rigorous bounds" in s for s in rep.notes)
    with pytest.raises(ModelError, match="trigonometric"):
        certify(kd.models.planar2r(), samples=32, seed=0, method="bound")


@settings(max_examples=4, deadline=None, derandomize=True)
@given(robots(min_n=1, max_n=4, prismatic=False))
def test_random_revolute_chains_bounds_hold_on_fresh_samples(robot):
    # random axes through points off the link origins, random inertias and gravity: the
    # expansion's degree (2 per joint for M, 1 for g) holds, or fit() would refuse
    rep = certify(robot, samples=64, seed=3, boxes=200)
    assert rep.holds, str(rep)
    lo, hi = np.array(rep.box).T  # the domain of the suprema (the limit box if any)
    q = np.random.default_rng(1).uniform(lo, hi, (400, robot.n))
    ev = np.linalg.eigvalsh(kd.mass_matrix(robot, q))
    b2, b5 = rep[2].bound, rep[5].bound
    assert b2["alpha"] <= ev[:, 0].min() and ev[:, -1].max() <= b2["beta"]
    assert np.linalg.norm(kd.gravity_vector(robot, q), axis=1).max() <= b5["k"]
    x = np.random.default_rng(2).standard_normal((400, robot.n))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    Cx = kd.coriolis_matrix(robot, q, x)
    assert np.linalg.svd(Cx, compute_uv=False)[:, 0].max() <= rep[4].bound["k_c"]


def test_no_gravity_gives_zero_gravity_constants():
    rep = certify(kd.models.planar2r(g0=0.0), samples=32, seed=0)
    assert rep.holds
    assert rep[5].estimate["k"] == 0.0 and rep[5].estimate["k_g"] == 0.0
    assert 0.0 <= rep[5].bound["k"] <= 1e-12 and 0.0 <= rep[5].bound["k_g"] <= 1e-12


def test_bounds_hold_for_pinocchio_on_the_ur5_urdf():
    # the oracle: Pinocchio's CRBA and gravity on the same robot, at fresh configurations
    pin = pytest.importorskip("pinocchio")
    from pin_oracle import to_pinocchio

    robot = kd.Robot.from_urdf(kd.models.example_robot_data("ur_description/urdf/ur5_robot.urdf"))
    rep = certify(robot, samples=64, seed=1, boxes=400)
    model, _ = to_pinocchio(robot)
    data = model.createData()
    lmin, lmax, gmax = np.inf, 0.0, 0.0
    lo, hi = np.array(rep.box).T
    for q in np.random.default_rng(4).uniform(lo, hi, (200, robot.n)):
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        ev = np.linalg.eigvalsh(M)
        lmin, lmax = min(lmin, ev[0]), max(lmax, ev[-1])
        gmax = max(gmax, np.linalg.norm(pin.computeGeneralizedGravity(model, data, q)))
    assert rep[2].bound["alpha"] <= lmin and lmax <= rep[2].bound["beta"]
    assert gmax <= rep[5].bound["k"]
    assert rep[2].estimate["beta"] >= lmax * (1 - 0.05)  # the estimate finds the worst case


def test_tour_section_certifies_planar2r_and_puma560():
    from kinedyn.properties._tour import tour_section

    text = tour_section()
    assert "planar2r" in text and "puma560" in text
    # 3 and 6 are sampled checks of the code, so no arm is proved as a whole; the bounds
    # prove 1, 2, 4, 5 of planar2r
    assert text.count("holds: sampled") == 2
    assert "proved: 1, 2, 4, 5; sampled: 3, 6" in text
    # SPEC's closed form of k is printed next to the certified estimate
    assert f"{np.hypot(1.5 * 9.81 + 0.5 * 9.81, 0.5 * 9.81):.6g}" in text
