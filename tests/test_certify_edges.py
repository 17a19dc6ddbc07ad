"""Edges of ``certify`` and its neighbours (issue 19, items 12, 13, 15, 16, 17): singular mass
matrices, the report as a sequence, the layout of ``dM/dq``, bounds that never get worse
with a larger budget, ``linearize(..., out=)``, and NaN limits named as limits."""
from __future__ import annotations

import dataclasses
import importlib
import json
from pathlib import Path

import numpy as np
import pytest

import kinedyn as kd
from kinedyn.dynamics.derivatives import linearize, mass_matrix_derivatives
from kinedyn.properties import bounds as B

C = importlib.import_module("kinedyn.properties.certify")  # the module, not the function

# small runs: the properties of these arms are decided long before the defaults
FAST = dict(samples=32, seed=0, boxes=40)


def tip_mass(robot, mass: float):
    """``robot`` with its last link a point mass ``mass`` at its centre of mass (0: none)."""
    last = robot.links[-1]
    links = robot.links[:-1] + (dataclasses.replace(
        last, mass=mass, com=last.com if mass else np.zeros(3), inertia=np.zeros((3, 3))),)
    return robot.replace(links=links)


def assert_words_match_numbers(rep):
    """Property 1's holds, method and note agree with the minimum eigenvalue shown."""
    e1 = rep[1]
    lam = e1.estimate["min_eigenvalue"]
    beta = rep[2].estimate["beta"]
    if e1.holds:
        assert lam > C._SINGULAR_RTOL * beta
        assert "singular" not in e1.note and "not positive definite" not in e1.note
    else:
        assert "positive definite at every sample" not in e1.note
        assert "on the whole torus (rigorous)" not in e1.note
    if e1.method == "bound":
        assert e1.bound["min_eigenvalue"] > 0


# -- item 12: a massless tip is singular, and the report says so ---------------------------
def test_massless_tip_2r_is_reported_singular_not_positive_definite():
    rep = kd.certify(tip_mass(kd.models.planar2r(), 0.0), **FAST)
    e1, e2 = rep[1], rep[2]
    assert e1.estimate["min_eigenvalue"] == 0.0
    assert not e1.holds and e1.method == "sampled"
    assert "singular" in e1.note and "'q2'" in e1.note
    assert_words_match_numbers(rep)
    # property 2 needs alpha > 0: not available, with the reason, in data and in print
    assert not e2.holds
    assert e2.estimate["alpha"] is None and e2.bound["alpha"] is None
    assert "singular" in e2.unavailable["alpha"]
    assert "alpha: not available" in e2.note
    assert "n/a" in str(rep)
    # what needs no alpha is still there, and still holds
    assert e2.estimate["beta"] == pytest.approx(1.0 / 3.0)   # I1 + m1 lc1^2, link 2 is gone
    assert rep[4].holds and rep[5].holds and rep[5].method == "bound"
    assert not rep.holds


def test_singular_report_survives_strict_json():
    rep = kd.certify(tip_mass(kd.models.planar2r(), 0.0), **FAST)
    text = json.dumps(rep.to_dict(), allow_nan=False)
    back = kd.PropertyReport.from_dict(json.loads(text))
    assert back[2].estimate["alpha"] is None
    assert back[2].unavailable == rep[2].unavailable
    assert str(back).splitlines()[1:] == str(rep).splitlines()[1:]


def test_round_off_positive_minimum_eigenvalue_is_not_positive_definite():
    """A tip of 1e-15 kg: the samples' lambda_min(M) = m lc^2 = 2.5e-16 is 1e-15 of
    lambda_max, within round-off of zero. Without a proof the samples cannot call it
    positive definite (the old report did, beside that number); the scaled rigorous
    bound cannot resolve it either (its round-off margin grows by 1 / min diag M)."""
    arm = tip_mass(kd.models.planar2r(), 1e-15)
    for method in ("sampled", "auto"):
        rep = kd.certify(arm, method=method, **FAST)
        lam = rep[1].estimate["min_eigenvalue"]
        assert 0 < lam < 1e-12 * rep[2].estimate["beta"]
        assert not rep[1].holds and "singular to working precision" in rep[1].note
        assert rep[2].estimate["alpha"] is None
        assert_words_match_numbers(rep)


def test_scaled_alpha_margin_grows_with_the_scaling():
    """The pad of ``S = D^-1/2 M D^-1/2`` is the pad of M times ``1 / min(D)``: with a
    1e-15 kg tip it swamps the bound, which must then prove nothing."""
    arm = tip_mass(kd.models.planar2r(), 1e-15)
    polys = C._models(arm)
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (64, 2))
    a_s, res = C._scaled_alpha(polys, q, 9, 0.01, None)
    assert res is not None and a_s <= 0.0
    # a well-scaled arm is still proven by the same route
    polys = C._models(kd.models.planar2r())
    a_s, res = C._scaled_alpha(polys, q, 50, 0.01, None)
    assert 0 < a_s <= np.linalg.eigvalsh(kd.mass_matrix(kd.models.planar2r(), q))[:, 0].min()


def test_positive_definite_arm_words_match_numbers():
    rep = kd.certify(kd.models.planar2r(), samples=32, seed=0, boxes=200)
    assert rep[1].holds and rep[1].method == "bound"
    assert rep[2].unavailable == {} and rep[2].estimate["alpha"] > 0
    assert_words_match_numbers(rep)


# -- item 13: a 3-link arm with a massless tip link gives a report, not LinAlgError ----------
def test_massless_tip_3r_returns_a_report_that_says_singular():
    arm = tip_mass(kd.models.planar3r(), 0.0)
    rep = kd.certify(arm, **FAST)
    assert not rep[1].holds and "singular" in rep[1].note and "'q3'" in rep[1].note
    assert rep[2].estimate["alpha"] is None and "alpha" in rep[2].unavailable
    assert rep[2].estimate["beta"] > 0 and rep[2].bound["beta"] >= rep[2].estimate["beta"]
    assert rep[4].holds and rep[5].holds and rep[6].holds
    assert_words_match_numbers(rep)
    # the scaled route has nothing to scale by (a zero diagonal): no bound, no crash
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (16, 3))
    assert C._scaled_alpha(C._models(arm), q, 5, 0.01, None) == (-np.inf, None)


# -- item 17: the report is a sequence of its entries, indexed by property number ------------
@pytest.fixture(scope="module")
def report():
    return kd.certify(kd.models.planar2r(), samples=16, seed=0, method="sampled")


def test_report_iterates_in_order_and_indexes_by_number(report):
    entries = list(report)
    assert len(report) == 6 == len(entries)
    assert [e.number for e in report] == [1, 2, 3, 4, 5, 6]
    assert all(a is b for a, b in zip(entries, report.properties))
    assert all(report[k] is entries[k - 1] for k in range(1, 7))
    assert [e.holds for e in report] == [report[k].holds for k in range(1, 7)]
    assert dict(enumerate(report, 1))[3].name.startswith("Mdot - 2C")


def test_report_contains_numbers_and_entries(report):
    assert 1 in report and 6 in report and report[2] in report
    assert 0 not in report and 7 not in report and True not in report and "1" not in report
    for bad in (0, 7, -1, True, "1"):
        with pytest.raises(KeyError, match="indexed by property number"):
            report[bad]


def test_mass_matrix_derivatives_layout_against_finite_differences():
    """``dM[..., k, i, j] = dM_ij/dq_k`` (API.md), by central differences, on a batch."""
    arm = kd.models.load("puma560")
    q = np.random.default_rng(3).uniform(-2, 2, (2, 3, arm.n))
    dM = mass_matrix_derivatives(arm, q)
    assert dM.shape == (2, 3, arm.n, arm.n, arm.n)
    h = 1e-6
    for k in range(arm.n):
        e = np.zeros(arm.n)
        e[k] = h
        fd = (kd.mass_matrix(arm, q + e) - kd.mass_matrix(arm, q - e)) / (2 * h)
        np.testing.assert_allclose(dM[..., k, :, :], fd, atol=1e-7, rtol=1e-6)
    # not the transposed reading [..., i, j, k]: it differs here
    assert not np.allclose(dM, np.moveaxis(dM, -3, -1), atol=1e-3)
    api = (Path(__file__).resolve().parents[1] / "docs" / "API.md").read_text()
    assert "`[..., k, i, j] = ∂M_ij/∂q_k`" in api


@pytest.mark.parametrize("name", ["planar2r", "planar3r"])
def test_branch_and_bound_never_worse_with_a_larger_budget(name):
    """Budgets 1..8 for every bounded constant: upper bounds never rise, the lower bound
    of alpha never falls, each stays valid. (Before, a split could loosen the bound:
    planar2r's beta went from 3.19 with 1 box to 5.13 with 3.)"""
    arm = kd.models.load(name)
    n = arm.n
    polys = C._models(arm)
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (256, n))
    vals = C._quantities(arm, q)
    vals["k2"] = C._quantity(arm, "k2", q)  # (certify estimates it on a few samples only)
    for key, (src, fname, _) in C._PLAN.items():
        factor = float(n ** C._BOOK[key][1]) if key in C._BOOK else 1.0
        est = float(vals[key].min() if key == "alpha" else vals[key].max())
        lower = -est if key == "alpha" else est
        got = [B.branch_and_bound(polys[src], fname, lower, factor=factor, budget=b).bound
               for b in range(1, 9)]
        assert all(b >= lower for b in got), key
        assert all(b2 <= b1 for b1, b2 in zip(got, got[1:])), (key, got)
    scaled = [C._scaled_alpha(polys, q, b, 0.01, None)[0] for b in range(1, 9)]
    assert all(a <= vals["alpha"].min() for a in scaled)
    assert all(a2 >= a1 for a1, a2 in zip(scaled, scaled[1:])), scaled
    # and through certify's own plan: every bound of _bounds, boxes 1..8
    est = {k: float(vals[k].min() if k == "alpha" else vals[k].max()) for k in C._PLAN}
    runs = [C._bounds(arm, est, b, 0.01, None, False, q)[0] for b in range(1, 9)]
    for key in C._PLAN:
        seq = [r[key] for r in runs]
        worse = [b2 < b1 if key == "alpha" else b2 > b1 for b1, b2 in zip(seq, seq[1:])]
        assert not any(worse), (key, seq)


# -- item 15: linearize takes out= ----------------------------------------------------------
@pytest.mark.parametrize("batch", [(), (3,)])
def test_linearize_writes_into_out(batch):
    arm = kd.models.planar2r()
    rng = np.random.default_rng(1)
    q, qd, tau = (rng.uniform(-1, 1, batch + (2,)) for _ in range(3))
    A0, B0 = linearize(arm, q, qd, tau, friction=True)
    out = np.full(batch + (4, 6), np.nan)
    res = linearize(arm, q, qd, tau, friction=True, out=out)
    assert np.shares_memory(res.A, out) and np.shares_memory(res.B, out)
    np.testing.assert_array_equal(res.A, A0)
    np.testing.assert_array_equal(res.B, B0)
    np.testing.assert_array_equal(out, np.concatenate([A0, B0], axis=-1))
    # a second call into the same array (a loop) overwrites every entry
    out[...] = np.nan
    linearize(arm, q, qd, tau, friction=True, out=out)
    np.testing.assert_array_equal(out, np.concatenate([A0, B0], axis=-1))


def test_linearize_bad_out_is_a_shape_error_naming_out():
    arm = kd.models.planar2r()
    z = np.zeros(2)
    frozen = np.zeros((4, 6))
    frozen.setflags(write=False)
    for bad in (np.zeros((4, 4)), np.zeros((4, 6), np.float32), np.zeros((6, 4)).T, frozen,
                [[0.0] * 6] * 4):
        with pytest.raises(kd.ShapeError, match=r"out: expected shape \(4, 6\)"):
            linearize(arm, z, z, z, out=bad)


# -- item 16: NaN in limits names the limits, the joint and the bound ------------------------
@pytest.mark.parametrize("part, bound", [(0, "lower"), (1, "upper"), (2, "qd_max"),
                                         (3, "qdd_max")])
def test_nan_in_excitation_limits_names_the_limits_and_the_joint(part, bound):
    arm = kd.models.planar2r()
    limits = [np.array([-1.0, -1.0]), np.array([1.0, 1.0]), np.ones(2), np.ones(2)]
    limits[part][1] = np.nan
    with pytest.raises(kd.ArgumentError) as e:
        kd.fourier_excitation(arm, limits=tuple(limits), optimize=False)
    assert e.value.name == "limits"
    msg = str(e.value)
    assert msg.startswith("limits:") and "'q2'" in msg and f"{bound} nan" in msg
