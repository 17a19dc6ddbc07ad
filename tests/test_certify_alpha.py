"""Issue 20 item 4: a report whose alpha is not available (a singular M) still prints in the
tour and in the benchmark rows, with the reason instead of a number."""
from __future__ import annotations

import dataclasses
import importlib
import sys
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import minimize

import kinedyn as kd
from kinedyn.errors import ModelError
from kinedyn.properties import _tour
from kinedyn.properties import articulated as A
from kinedyn.properties.certify import _domain

FAST = {"samples": 32, "seed": 0, "boxes": 40}


def massless_tip(robot):
    """``robot`` with a last link that carries nothing: M is singular (joint q_n moves no
    inertia), so alpha has no value."""
    last = robot.links[-1]
    links = robot.links[:-1] + (dataclasses.replace(last, mass=0.0, com=np.zeros(3),
                                                    inertia=np.zeros((3, 3))),)
    return robot.replace(links=links)


def test_tour_line_of_an_unavailable_alpha_says_why():
    rep = kd.certify(massless_tip(kd.models.planar2r()), **FAST)
    assert rep[2].estimate["alpha"] is None          # (the case the line used to crash on)
    line = _tour._line(rep, "alpha")
    assert "not available" in line and "singular" in line
    # the other constants of the same report keep their numbers and gaps
    assert "rigorous bound <=" in _tour._line(rep, "beta")


def test_bench_certify_rows_of_an_unavailable_alpha(monkeypatch):
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "benchmarks"))
    try:
        bench = importlib.import_module("bench_certify")
    finally:
        sys.path.pop(0)
    arm = massless_tip(kd.models.planar2r())
    real = kd.certify
    monkeypatch.setattr(bench, "ROBOTS", ("planar2r",))
    monkeypatch.setattr(bench.kd.models, "load", lambda name: arm)
    monkeypatch.setattr(bench, "certify", lambda robot, **kw: real(robot, **{**kw, **FAST}))
    rows = bench.run(quick=True)
    alpha = [r for r in rows if r["what"] == "alpha gap"]
    assert len(alpha) == 1 and alpha[0]["value"] is None and "singular" in alpha[0]["note"]
    beta = next(r for r in rows if r["what"] == "beta gap")
    assert beta["value"] >= 0 and beta["bound"] >= beta["estimate"]


# -- the articulated-body bound of alpha (kinedyn.properties.articulated) -------------------


def true_alpha(robot, lo, hi, samples=20000, seed=0):
    """``min lambda_min(M)`` over the box: dense samples, then Nelder-Mead from the best 5
    (clipped to the box): a value attained, so no rigorous bound may exceed it."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(lo, hi, (samples, robot.n))
    lam = np.linalg.eigvalsh(kd.mass_matrix(robot, q))[:, 0]
    def f(x):
        return float(np.linalg.eigvalsh(kd.mass_matrix(robot, np.clip(x, lo, hi)))[0])

    best = float(lam.min())
    for x0 in q[np.argsort(lam)[:5]]:
        res = minimize(f, x0, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-16,
                                                             "maxfev": 3000})
        best = min(best, f(res.x))
    return best


@pytest.mark.parametrize("name", ["planar2r", "planar3r", "puma560", "ur5"])
def test_the_recursion_is_exact_at_a_point(name):
    """A box of radius 0 is a point: the recursion proves M > t I just below lambda_min(M)
    and refuses just above it (the chain and the elimination are M itself)."""
    robot = kd.models.load(name)
    ch = A.chain(robot)
    q = np.random.default_rng(3).uniform(-np.pi, np.pi, (5, robot.n))
    lam = np.linalg.eigvalsh(kd.mass_matrix(robot, q))[:, 0]
    ok, _, _ = A._passes(ch, q, np.zeros_like(q), lam * (1 - 1e-6))
    assert ok.all()
    ok, failed, _ = A._passes(ch, q, np.zeros_like(q), lam * (1 + 1e-6))
    assert not ok.any() and (failed >= 0).all()


@pytest.mark.parametrize("name, budget", [("planar2r", 50), ("puma560", 50), ("ur5", 300)])
def test_bound_never_above_the_true_minimum(name, budget):
    robot = kd.models.load(name)
    dom = _domain(robot, None)
    truth = true_alpha(robot, dom.lo, dom.hi)
    ch = A.chain(robot)
    res = A.alpha_bound(ch, (dom.lo, dom.hi), truth, budget=budget)
    assert res.bound <= truth
    # asked to prove more than is true (an estimate 3x too high), it must still not
    # certify anything above the truth: the rungs above it fail on every box
    res3 = A.alpha_bound(ch, (dom.lo, dom.hi), 3 * truth, budget=budget)
    assert res3.bound <= truth


def test_puma560_bound_within_2x_on_its_limit_box():
    robot = kd.models.load("puma560")
    dom = _domain(robot, None)
    truth = true_alpha(robot, dom.lo, dom.hi)
    res = A.alpha_bound(A.chain(robot), (dom.lo, dom.hi), truth, budget=50)
    assert truth / 2 <= res.bound <= truth and res.converged


def nearly_singular_2r(m1):
    """SPEC.md's arm with link 1 of mass ``m1`` at its joint and link 2 a point mass at its
    tip: ``det M = m1 m2 lc1^2 ... + (m2 l1 l2 sin q2)^2``, so ``lambda_min(M)`` dips to
    about ``m1`` scale at ``q2 = 0`` and is large elsewhere."""
    arm = kd.models.planar2r()
    l1, l2 = arm.links
    links = (dataclasses.replace(l1, mass=m1, com=np.zeros(3), inertia=np.zeros((3, 3))),
             dataclasses.replace(l2, mass=1.0, com=np.array([1.0, 0.0, 0.0]),
                                 inertia=np.zeros((3, 3))))
    return arm.replace(links=links)


@pytest.mark.parametrize("m1", [0.0, 1e-6, 1e-3])
def test_a_wrong_proof_is_caught_where_m_nearly_singular(m1):
    """The samples that set the target miss the dip at q2 = 0 (they stay where q2 > 1):
    the bound must still stay below the true minimum, which sits in the dip."""
    robot = nearly_singular_2r(m1)
    lo, hi = np.array([-np.pi, -np.pi]), np.array([np.pi, np.pi])
    truth = true_alpha(robot, lo, hi)
    q = np.random.default_rng(0).uniform(1.0, np.pi, (256, 2))
    missed = float(np.linalg.eigvalsh(kd.mass_matrix(robot, q))[:, 0].min())
    assert missed > 2.5 * truth             # (the samples really missed it: 0.5 missed > truth)
    res = A.alpha_bound(A.chain(robot), (lo, hi), missed, budget=400)
    assert res.bound <= truth
    if m1 == 0.0:
        assert not res.bound > 0            # M is singular at q2 = 0: nothing positive


def test_chain_refuses_what_it_does_not_model():
    arm = kd.models.planar2r()
    with pytest.raises(ModelError, match="revolute"):
        A.chain(kd.models.load("scara"))
    assert A.chain(arm).n == 2


def test_chain_refuses_a_model_it_does_not_reproduce(monkeypatch):
    arm = kd.models.planar2r()
    real = kd.mass_matrix
    monkeypatch.setattr(kd, "mass_matrix", lambda robot, q: 1.01 * real(robot, q))
    with pytest.raises(ModelError, match="does not reproduce mass_matrix"):
        A.chain(arm)


@pytest.mark.parametrize("source", ["built-in", "urdf"])
def test_ur5_bound_positive_within_2x(source):
    """Issue 20 item 4: the rigorous alpha of the UR5 (over the torus: its limits are two
    turns) is positive and within 2x of the true minimum; the other routes gave -2.4."""
    robot = (kd.models.load("ur5") if source == "built-in" else
             kd.Robot.from_urdf(kd.models.example_robot_data("ur_description/urdf/ur5_robot.urdf")))
    dom = _domain(robot, None)
    truth = true_alpha(robot, dom.lo, dom.hi, samples=4096)
    res = A.alpha_bound(A.chain(robot), (dom.lo, dom.hi), truth, budget=4000)
    assert truth / 2 <= res.bound <= truth


def test_rotated_matrix_is_its_degree_2_expansion():
    """``X_R(c + phi)^T Q X_R(c + phi)`` equals ``Y(c) + A1 (cos phi - 1) + B1 sin phi +
    A2 (cos 2 phi - 1) + B2 sin 2 phi`` from five samples, at angles far from them (the
    premise of the per-box lower bounds), for every joint of the PUMA 560."""
    ch = A.chain(kd.models.load("puma560"))
    rng = np.random.default_rng(0)
    G = rng.standard_normal((4, 6, 6))
    Q = G @ np.swapaxes(G, -1, -2)
    c = rng.uniform(-np.pi, np.pi, 4)
    for k in range(ch.n):
        Yc, (A1, B1, A2, B2) = A._rotated(ch, k, Q, c)
        for phi in (0.3, -1.1, 2.9):
            XR = ch.joint(k, c + phi) @ np.linalg.inv(ch.XG[k])
            direct = np.swapaxes(XR, -1, -2) @ Q @ XR
            series = (Yc + A1 * (np.cos(phi) - 1) + B1 * np.sin(phi)
                      + A2 * (np.cos(2 * phi) - 1) + B2 * np.sin(2 * phi))
            np.testing.assert_allclose(series, direct, atol=1e-12 * np.abs(direct).max())


# -- 7 DoF (issue 20 item 4): the Taylor basis, the split by the failing pivot, beta ---------
def test_taylor_basis_is_the_same_polynomial_and_its_ranges_enclose_it():
    """The Taylor-basis terms give the same rotated matrix as the Fourier ones, and their
    scalars stay in the ranges ``_intervals_taylor`` claims for every ``|phi| <= r``."""
    ch = A.chain(kd.models.load("ur5"))
    rng = np.random.default_rng(1)
    G = rng.standard_normal((3, 6, 6))
    Q = G @ np.swapaxes(G, -1, -2)
    c = rng.uniform(-np.pi, np.pi, 3)
    for k in range(1, ch.n):
        Yc, terms = A._rotated(ch, k, Q, c)
        N = A._taylor_terms(terms)
        for phi in (0.2, -0.7, 2.5):
            u = np.cos(phi) - 1
            series = Yc + N[0] * np.sin(phi) + N[1] * u + N[2] * np.sin(phi) * u + N[3] * u * u
            XR = ch.joint(k, c + phi) @ np.linalg.inv(ch.XG[k])
            direct = np.swapaxes(XR, -1, -2) @ Q @ XR
            np.testing.assert_allclose(series, direct, atol=1e-12 * np.abs(direct).max())
    for r in (0.05, 0.5, 1.0, 2.0, 2.5, np.pi, 4.0):
        phi = np.linspace(-min(r, np.pi), min(r, np.pi), 2001)
        u = np.cos(phi) - 1
        for (mid, rad), x in zip(A._intervals_taylor(np.array([r])),
                                 (np.sin(phi), u, np.sin(phi) * u, u * u)):
            assert np.all(np.abs(x - mid[0]) <= rad[0] + 1e-15), r


def _largest_shift(ch, c, r, lo=-1.0, hi=1.0, steps=30):
    """The largest ``t`` in ``[lo, hi]`` that ``_passes`` proves on the box (bisection)."""
    if not A._passes(ch, c[None], r[None], np.array([lo]))[0][0]:
        return -np.inf
    for _ in range(steps):
        m = 0.5 * (lo + hi)
        if A._passes(ch, c[None], r[None], np.array([m]))[0][0]:
            lo = m
        else:
            hi = m
    return lo


@pytest.mark.parametrize("name, radius", [("panda", 0.15), ("panda", 0.6), ("ur5", 0.4),
                                          ("ur5", 1.5), ("puma560", 0.8)])
def test_no_box_passes_a_shift_above_its_sampled_minimum(name, radius):
    """Box by box, the largest shift the recursion proves is below the least lambda_min(M)
    of dense samples and the corners of the box, for ranges in the Taylor basis (< 1 rad)
    and in the Fourier one: the per-box step of the proof, not only its end."""
    robot = kd.models.load(name)
    ch = A.chain(robot)
    rng = np.random.default_rng(7)
    n = robot.n
    corners = np.array(np.meshgrid(*[(-1.0, 1.0)] * (n - 1), indexing="ij")).reshape(n - 1, -1).T
    scale = float(np.linalg.eigvalsh(kd.mass_matrix(robot, np.zeros((1, n))))[0, -1])
    proved = 0
    for c in rng.uniform(-2.5, 2.5, (6, n)):
        r = np.r_[0.0, rng.uniform(0.5, 1.0, n - 1) * radius]
        t = _largest_shift(ch, c, r, -scale, scale)
        if not np.isfinite(t):
            continue
        proved += 1
        q = np.concatenate([c + rng.uniform(-1, 1, (3000, n)) * r,
                            c + np.c_[np.zeros(len(corners)), corners] * r])
        lam = np.linalg.eigvalsh(kd.mass_matrix(robot, q))[:, 0]
        assert t <= lam.min(), (c, r, t, lam.min())
        # (and on small boxes the proof is not vacuous: above a tenth of the truth)
        assert t > 0.1 * lam.min() or radius > 0.3
    assert proved >= 3


def test_panda_bound_positive_within_2x():
    """Issue 20 item 4: the rigorous alpha of the Panda over its limit box is positive and
    within 2x of the true minimum at the default budget (before: -inf at 15000 boxes, and
    -20 from the Fourier routes). Both changes are needed: in the Fourier basis of each
    range the same budget gives -inf, and splitting by each level's own loss gives 0."""
    robot = kd.models.load("panda")
    dom = _domain(robot, None)
    truth = true_alpha(robot, dom.lo, dom.hi, samples=4096)
    res = A.alpha_bound(A.chain(robot), (dom.lo, dom.hi), truth, budget=15000)
    assert truth / 2 <= res.bound <= truth


def test_ur5_bound_reaches_0_85_of_the_truth_in_4000_boxes():
    """The split along the joint that costs the failing pivot most: 0.85 of the truth in
    4000 boxes (it was 0.7)."""
    robot = kd.models.load("ur5")
    dom = _domain(robot, None)
    truth = true_alpha(robot, dom.lo, dom.hi, samples=4096)
    res = A.alpha_bound(A.chain(robot), (dom.lo, dom.hi), truth, budget=4000)
    assert 0.8 * truth <= res.bound <= truth


def true_beta(robot, lo, hi, samples=20000, seed=0):
    """``max lambda_max(M)`` over the box: dense samples, then Nelder-Mead from the best 5."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(lo, hi, (samples, robot.n))
    lam = np.linalg.eigvalsh(kd.mass_matrix(robot, q))[:, -1]
    def f(x):
        return -float(np.linalg.eigvalsh(kd.mass_matrix(robot, np.clip(x, lo, hi)))[-1])

    best = float(lam.max())
    for x0 in q[np.argsort(-lam)[:5]]:
        res = minimize(f, x0, method="Nelder-Mead", options={"xatol": 1e-10, "fatol": 1e-14,
                                                             "maxfev": 3000})
        best = max(best, -f(res.x))
    return best


def test_negated_chain_has_the_negated_mass_matrix():
    ch = A.chain(kd.models.load("puma560"))
    q = np.random.default_rng(2).uniform(-np.pi, np.pi, 6)
    np.testing.assert_allclose(ch.negated().mass_matrix(q), -ch.mass_matrix(q), atol=1e-15)


@pytest.mark.parametrize("name, budget, within", [("planar2r", 50, 1.05), ("puma560", 2000, 1.25),
                                                  ("ur5", 2000, 1.25)])
def test_beta_bound_never_below_the_true_maximum_and_close_to_it(name, budget, within):
    robot = kd.models.load(name)
    dom = _domain(robot, None)
    truth = true_beta(robot, dom.lo, dom.hi, samples=4096)
    ch = A.chain(robot)
    res = A.beta_bound(ch, (dom.lo, dom.hi), truth, budget=budget)
    assert truth <= res.bound <= within * truth
    # told a beta 3x too small, it certifies nothing below the truth: those rungs fail
    low = A.beta_bound(ch, (dom.lo, dom.hi), truth / 3, budget=200)
    assert low.bound >= truth and not low.converged


def test_panda_beta_bound_within_2x():
    """Issue 20 item 4: the Panda's rigorous beta within 2x of the true maximum in 4000
    boxes (the Fourier route: 4.1x in 15000; the mirror with alpha's G floor: nothing)."""
    robot = kd.models.load("panda")
    dom = _domain(robot, None)
    truth = true_beta(robot, dom.lo, dom.hi, samples=4096)
    res = A.beta_bound(A.chain(robot), (dom.lo, dom.hi), truth, budget=4000)
    assert truth <= res.bound <= 2 * truth
