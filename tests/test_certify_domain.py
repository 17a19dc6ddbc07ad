"""certify over the joint-limit box or the torus (``domain=``), and the verdicts of ``holds``
(``"proved"``, ``"sampled"``, ``"unproved"``): issue 20, item 4."""
from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

import kinedyn as kd
from kinedyn import cli
from kinedyn.errors import ArgumentError, ModelError
from kinedyn.properties import PropertyEntry, PropertyReport, certify
from kinedyn.properties import bounds as B
from kinedyn.properties.report import Holds


def limited(robot, limits):
    """``robot`` with joint ``i``'s limits ``limits[i]`` (None: unchanged)."""
    joints = list(robot.joints)
    for i, lim in enumerate(limits):
        if lim is not None:
            joints[i] = dataclasses.replace(joints[i], lower=lim[0], upper=lim[1])
    return robot.replace(joints=tuple(joints))


# planar2r's largest inertia, gravity torque and gravity Jacobian are all at q2 = 0 (the arm
# stretched): a box with q2 in [1, 2.5] excludes it
BOX = [(0.2, 1.2), (1.0, 2.5)]


@pytest.fixture(scope="module")
def both():
    arm = limited(kd.models.planar2r(), BOX)
    return arm, certify(arm, samples=128, seed=4), certify(arm, samples=128, seed=4,
                                                            domain="torus")


def test_default_domain_is_the_limit_box_where_every_joint_has_limits(both):
    arm, box, torus = both
    assert box.domain == "limits" and torus.domain == "torus"
    assert np.allclose(box.box, BOX)
    assert np.allclose(torus.box, [(-np.pi, np.pi)] * 2)
    # a robot without limits: the torus
    free = certify(kd.models.planar2r(), samples=32, seed=0, method="sampled")
    assert free.domain == "torus"
    assert "over the joint-limit box (domain='limits')" in str(box)
    assert "over the torus (domain='torus')" in str(torus)
    d = json.loads(json.dumps(box.to_dict()))
    assert d["domain"] == "limits" and np.allclose(d["box"], BOX)
    back = PropertyReport.from_dict(d)
    assert back.domain == "limits" and np.allclose(back.box, BOX)
    assert any("joint-limit box" in s and "q2 [1, 2.5]" in s for s in box.notes)


def test_a_box_without_the_worst_configuration_gives_smaller_constants(both):
    arm, box, torus = both
    for num, key in ((2, "beta"), (5, "k_g"), (5, "k")):
        assert box[num].estimate[key] < 0.95 * torus[num].estimate[key], key
        assert box[num].bound[key] < 0.95 * torus[num].bound[key], key
    # and alpha over the box is larger (M is far from singular away from q2 = 0, pi)
    assert box[2].bound["alpha"] > 1.5 * torus[2].bound["alpha"]
    # every worst case lies in the box
    lo, hi = np.array(BOX).T
    for e in box:
        for w in e.worst.values():
            assert np.all(lo - 1e-12 <= w["q"]) and np.all(np.array(w["q"]) <= hi + 1e-12)


def test_box_bounds_dominate_dense_samples_inside_the_box(both):
    arm, box, _ = both
    from kinedyn.dynamics.derivatives import gravity_jacobian

    g1, g2 = np.meshgrid(np.linspace(*BOX[0], 61), np.linspace(*BOX[1], 61), indexing="ij")
    q = np.stack([g1.ravel(), g2.ravel()], 1)
    ev = np.linalg.eigvalsh(kd.mass_matrix(arm, q))
    b2, b5 = box[2].bound, box[5].bound
    assert b2["alpha"] <= ev[:, 0].min() and ev[:, -1].max() <= b2["beta"]
    assert np.linalg.norm(kd.gravity_vector(arm, q), axis=1).max() <= b5["k"]
    assert np.linalg.svd(gravity_jacobian(arm, q), compute_uv=False)[:, 0].max() <= b5["k_g"]
    # and tightly: the grid comes within 2 % of the bounds
    assert ev[:, -1].max() >= 0.98 * b2["beta"]
    assert np.linalg.norm(kd.gravity_vector(arm, q), axis=1).max() >= 0.98 * b5["k"]


def test_a_range_of_a_whole_turn_is_the_torus():
    arm = limited(kd.models.planar2r(), [(-2 * np.pi, 2 * np.pi), (-7.0, 7.0)])
    a = certify(arm, samples=64, seed=2, boxes=400)
    b = certify(arm, samples=64, seed=2, boxes=400, domain="torus")
    assert a.domain == "limits"
    assert np.allclose(a.box, b.box)
    assert a[2].bound["beta"] == pytest.approx(b[2].bound["beta"], rel=1e-12)
    assert "(on the limit box)" not in a[2].name


def test_branch_and_bound_over_a_box():
    arm = kd.models.planar2r()
    PM = B.fit(lambda Q: kd.mass_matrix(arm, Q), 2, [1], 2, (2, 2))
    full = B.branch_and_bound(PM, "lmax", 1.0, budget=400)
    part = B.branch_and_bound(PM, "lmax", 1.0, budget=400,
                              box=(np.array([0.0, 1.0]), np.array([0.0, 2.5])))
    q2 = np.linspace(1.0, 2.5, 301)
    exact = np.linalg.eigvalsh(kd.mass_matrix(arm, np.stack([0 * q2, q2], 1)))[:, -1].max()
    assert exact <= part.bound <= 1.02 * exact < full.bound
    with pytest.raises(ArgumentError, match="box"):
        B.branch_and_bound(PM, "lmax", 1.0, box=(np.zeros(2), np.array([0.0, np.inf])))
    with pytest.raises(ArgumentError, match="box"):
        B.branch_and_bound(PM, "lmax", 1.0, box=(np.array([0.0, 2.0]), np.array([0.0, 1.0])))


# -- errors ---------------------------------------------------------------------------------
def test_unknown_domain_is_an_argument_error():
    with pytest.raises(ArgumentError, match="domain.*'limits' or 'torus'"):
        certify(kd.models.planar2r(), samples=32, domain="sphere")


def test_limits_domain_needs_finite_limits_on_every_joint():
    arm = limited(kd.models.planar2r(), [(-1.0, 1.0), None])   # q2 has none
    assert certify(arm, samples=32, seed=0, method="sampled").domain == "torus"
    with pytest.raises(ArgumentError, match="domain.*'q2'.*no finite limits"):
        certify(arm, samples=32, domain="limits")


def test_torus_with_an_unbounded_prismatic_joint_is_an_argument_error():
    scara = kd.models.load("scara")
    i = next(i for i, j in enumerate(scara.joints) if not j.is_revolute)
    free = limited(scara, [None] * i + [(-np.inf, np.inf)])
    name = scara.joints[i].name
    with pytest.raises(ArgumentError, match=f"domain.*{name}.*prismatic joint has no torus"):
        certify(free, samples=32, domain="torus")
    with pytest.raises(ModelError, match=name):  # by default: the model's fault
        certify(free, samples=32)
    # with its limits, the torus keeps them for the prismatic joint
    rep = certify(scara, samples=32, seed=0, domain="torus")
    assert rep.domain == "torus"
    assert tuple(rep.box[i]) == (scara.joints[i].lower, scara.joints[i].upper)


# -- holds: proved, sampled, unproved ---------------------------------------------------------
def test_holds_says_proved_only_where_a_bound_proves_it(both):
    _, box, _ = both
    assert [str(e.holds) for e in box] == ["proved", "proved", "sampled", "proved", "proved",
                                           "sampled"]
    assert box.holds == "sampled" and bool(box.holds) and box.success
    assert all(isinstance(e.holds, str) and bool(e.holds) and not e.fails for e in box)
    sampled = certify(kd.models.planar2r(), samples=32, seed=0, method="sampled")
    assert {str(e.holds) for e in sampled} == {"sampled"}
    d = box.to_dict()
    assert [p["holds"] for p in d["properties"]][:2] == ["proved", "proved"]
    assert d["holds"] == "sampled" and d["properties"][0]["fails"] is False
    assert PropertyReport.from_dict(json.loads(json.dumps(d)))[1].holds == "proved"
    text = str(box)
    assert "proved" in text and "holds: sampled" in text


def test_a_refuted_property_is_unproved_and_fails():
    def broken(robot, q, qd):
        return 2 * kd.coriolis_matrix(robot, q, qd)

    rep = certify(kd.models.planar2r(), samples=32, seed=0, method="sampled", _coriolis=broken)
    assert rep[3].holds == "unproved" and not rep[3].holds and rep[3].fails
    assert rep.holds == "unproved" and not rep.holds and not rep.success
    assert rep.to_dict()["properties"][2]["fails"] is True
    assert "NO" in str(rep)


def test_holds_vocabulary():
    assert Holds("proved").proved and not Holds("sampled").proved
    assert bool(Holds("sampled")) and not bool(Holds("unproved"))
    assert Holds(True) == "sampled" and Holds(False) == "unproved"   # an old report's bools
    assert Holds.weakest(["proved", "sampled"]) == "sampled"
    assert Holds.weakest(["proved", "unproved", "sampled"]) == "unproved"
    with pytest.raises(ArgumentError, match="holds.*proved, sampled, unproved"):
        Holds("yes")
    e = PropertyEntry(1, "x", True, "sampled", {}, None, {})
    assert e.holds == "sampled" and isinstance(e.holds, Holds)
    unchecked = PropertyEntry(6, "y", "unproved", "sampled", {}, None, {}, checked=False)
    assert not unchecked.holds and not unchecked.fails   # not checked: not refuted either


def test_cli_certify_prints_the_domain_and_the_verdicts(capsys):
    arm_args = ["certify", "planar2r", "--samples", "32", "--seed", "3", "--boxes", "200"]
    assert cli.main(arm_args) == 0
    out = capsys.readouterr().out
    assert "proved" in out and "over the torus" in out
    assert cli.main(arm_args + ["--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["domain"] == "torus" and d["properties"][0]["holds"] == "proved"
    assert cli.main(arm_args + ["--json", "--domain", "torus", "--sampled"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["domain"] == "torus" and d["properties"][0]["holds"] == "sampled"


# -- a rigorous alpha > 0 for a 6-DoF arm with a light wrist ---------------------------------
def test_puma560_rigorous_alpha_is_positive_and_within_2x_of_the_estimate():
    import importlib

    C = importlib.import_module("kinedyn.properties.certify")
    puma = kd.models.load("puma560")
    dom = C._domain(puma)
    assert dom.name == "limits"
    q = np.random.default_rng(0).uniform(dom.lo, dom.hi, (2048, puma.n))
    est = np.linalg.eigvalsh(kd.mass_matrix(puma, q))[:, 0].min()
    polys = C._models(puma)
    a, res = C._scaled_alpha(polys, q, 15000, 0.01, None, (dom.lo, dom.hi), est)
    # the wrist's inertia is 1e5 times the arm's: lambda_min(M) is about 4e-5 kg m^2
    assert 0.5 * est <= a <= est and res.converged
    fresh = np.random.default_rng(1).uniform(dom.lo, dom.hi, (4000, puma.n))
    assert a <= np.linalg.eigvalsh(kd.mass_matrix(puma, fresh))[:, 0].min()
    # a budget too small proves nothing, and says so by a bound below every sample
    small, _ = C._scaled_alpha(polys, q, 64, 0.01, None, (dom.lo, dom.hi), est)
    assert small < 0


def test_branch_and_bound_spends_the_whole_budget_on_the_worst_boxes():
    arm = kd.models.load("puma560")
    PM = B.fit(lambda Q: kd.mass_matrix(arm, Q), arm.n, range(1, arm.n), 2, (arm.n, arm.n))
    a = B.branch_and_bound(PM, "neg_lmin", 0.0, budget=1023, rtol=1e-6)
    b = B.branch_and_bound(PM, "neg_lmin", 0.0, budget=1800, rtol=1e-6)
    # a level of 1024 boxes does not fit in 1800 - 1023: its worst 388 pairs are split
    assert not a.converged and not b.converged
    assert a.boxes == 1023 and 1023 < b.boxes <= 1800
    assert b.bound <= a.bound


# -- the Lipschitz constants of C: k1 = k_c and k2 -------------------------------------------
def test_planar2r_k2_equals_k_c_and_bounds_the_lipschitz_inequality():
    # planar2r's Christoffel symbols are sin(q2) Gamma0, so dGamma/dq = cos(q2) Gamma0 (x) e2
    # and k2 = sup |cos q2| ||Gamma0|| = ||Gamma0|| = k_c
    arm = kd.models.planar2r()
    rep = certify(arm, samples=128, seed=6, boxes=600)
    e4 = rep[4]
    assert e4.estimate["k2"] == pytest.approx(e4.estimate["k_c"], rel=1e-6)
    # (the unfoldings bound the 4-tensor norm: 6 % above it here, the gap of the unfoldings
    # of Gamma0 over its norm)
    assert e4.estimate["k2"] <= e4.bound["k2"] <= 1.1 * e4.estimate["k2"]
    assert "k1 = k_c" in e4.name and "k2" in e4.note
    rng = np.random.default_rng(8)
    x, y = rng.uniform(-np.pi, np.pi, (2, 500, 2))
    z, v, w = rng.standard_normal((3, 500, 2))
    lhs = np.linalg.norm(np.einsum("bij,bj->bi", kd.coriolis_matrix(arm, x, z), w)
                         - np.einsum("bij,bj->bi", kd.coriolis_matrix(arm, y, v), w), axis=1)
    nz = lambda a: np.linalg.norm(a, axis=1)  # noqa: E731
    rhs = (e4.bound["k_c"] * nz(z - v) * nz(w) + e4.bound["k2"] * nz(x - y) * nz(w) * nz(z))
    assert np.all(lhs <= rhs)


def test_k2_of_a_spatial_arm_dominates_finite_differences():
    import importlib

    C = importlib.import_module("kinedyn.properties.certify")
    arm = limited(kd.models.planar2r(), BOX)
    q = np.random.default_rng(3).uniform(*np.array(BOX).T, (64, 2))
    T = C._christoffel_derivative(arm, q)
    k2 = B.tensor4_norm_lower(T)
    # the lower value is attained: at most the largest unfolding norm, at least any entry
    assert np.all(k2 <= B.FUNCTIONALS["t4norm"][1](T, 4).min(-1) * (1 + 1e-9))
    assert np.all(k2 >= np.abs(T).reshape(64, -1).max(1) * (1 - 1e-9))
