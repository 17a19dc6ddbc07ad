"""Issue 20 item 4 on a 7-DoF arm: certify proves the Panda's M positive definite, each route
of alpha and beta on its own budget, the notes saying which route gave which bound."""
from __future__ import annotations

import importlib

import numpy as np
import pytest

import kinedyn as kd

C = importlib.import_module("kinedyn.properties.certify")


def test_fourier_budget_gives_a_costlier_box_fewer_boxes():
    """A box of the Fourier route costs 2^d vertices times the tensor's size: the Panda's M
    (6 joints, 7 x 7) gets the boxes of the PUMA 560's work, the PUMA and the UR5 keep the
    budget they had (never more than ``boxes * weight``)."""
    for name, scaled in (("puma560", False), ("ur5", False), ("planar2r", False),
                         ("panda", True)):
        polys = C._models(kd.models.load(name))
        for src, weight in (("M", 1.0), ("D", 0.3), ("dG", 0.05), ("g", 1.0)):
            got = C._fourier_budget(polys[src], 15000, weight)
            assert 1 <= got <= int(15000 * weight), (name, src)
            if scaled:
                assert got < 0.5 * 15000 * weight, (name, src, got)
            else:
                assert got == int(15000 * weight), (name, src, got)
    assert C._fourier_budget(C._models(kd.models.load("panda"))["M"], 1, 0.05) == 1


@pytest.mark.slow  # about 15 s: 15000 boxes of the articulated route, 7500 of its mirror
def test_panda_property_1_is_proved(monkeypatch):
    """certify's alpha of the Panda is the articulated route's, positive and within 2x of
    the estimate, so property 1 is proved (it was -20: sampled). The Fourier routes get one
    box each here, to keep the test short: the proof is the articulated route's."""
    panda = kd.models.load("panda")
    monkeypatch.setattr(C, "_fourier_budget", lambda poly, boxes, weight: 1)
    rep = kd.certify(panda, samples=256, seed=0)
    est, b = rep[2].estimate["alpha"], rep[2].bound["alpha"]
    assert est / 2 <= b <= est
    assert rep[1].holds == "proved" and rep[2].holds == "proved"
    note = next(s for s in rep.notes if s.startswith("bounds:"))
    assert "alpha by the articulated-body recursion (" in note
    assert "beta by the articulated-body recursion, mirrored (" in note
    # the mirror's beta is the better one here, within 2x (one Fourier box gives more)
    q = np.random.default_rng(3).uniform(*np.array(rep.box).T, (2000, panda.n))
    assert np.linalg.eigvalsh(kd.mass_matrix(panda, q))[:, -1].max() <= rep[2].bound["beta"]
    assert rep[2].bound["beta"] <= 2 * rep[2].estimate["beta"]


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_notes_name_the_route_of_alpha_and_beta(name):
    rep = kd.certify(kd.models.load(name), samples=128, seed=5, boxes=300)
    note = next(s for s in rep.notes if s.startswith("bounds:"))
    assert "alpha by the articulated-body recursion (" in note
    assert "beta by the " in note and "the others by the Fourier expansion" in note
    assert rep[1].holds == "proved"


def test_k2_estimate_asks_the_kernel_once_per_batch(monkeypatch):
    """The 2 n shifted configurations of the central differences go to one call of
    mass_matrix_derivatives (a Nelder-Mead step of k2 is one row: it made 2 n calls), with
    the same numbers as the differences taken one coordinate at a time."""
    from kinedyn.dynamics import derivatives

    robot = kd.models.load("ur5")
    n = robot.n
    q = np.random.default_rng(0).uniform(-3, 3, (3, n))
    real = derivatives.mass_matrix_derivatives
    calls = []
    monkeypatch.setattr(derivatives, "mass_matrix_derivatives",
                        lambda r, x: calls.append(len(x)) or real(r, x))
    got = C._christoffel_derivative(robot, q)
    assert calls == [3 * 2 * n]
    h = C._FD_STEP
    for ell in range(n):
        e = np.zeros(n)
        e[ell] = h
        gp, gm = (C._christoffel(np.moveaxis(real(robot, q + s * e), -3, -1)) for s in (1, -1))
        np.testing.assert_array_equal(got[..., ell], (gp - gm) / (2 * h))


def test_tensor4_norm_lower_starts_from_an_n_by_n_gram_matrix(monkeypatch):
    """The start of the alternating maximisation comes from the n x n Gram matrix of the
    output unfolding, not the n^3 x n^3 one (0.1 s a tensor on a 6-DoF arm), and the value
    is still attained: at most every unfolding's norm, at least the largest column."""
    from kinedyn.properties import bounds as B

    rng = np.random.default_rng(4)
    n = 5
    X = rng.standard_normal((4, n, n, n, n))
    real = np.linalg.eigh
    sizes = []
    monkeypatch.setattr(np.linalg, "eigh", lambda A: sizes.append(A.shape[-1]) or real(A))
    val = B.tensor4_norm_lower(X)
    assert sizes and max(sizes) <= n
    upper = B._f_t4norm(X).min(-1)
    assert np.all(val <= upper * (1 + 1e-12))
    assert np.all(val >= np.abs(X).reshape(4, n, -1).max(-1).max(-1) - 1e-12)


@pytest.mark.parametrize("has_chain", [True, False])
def test_fourier_routes_of_alpha_and_beta_are_the_fallback_where_a_chain_exists(
        monkeypatch, has_chain):
    """With the articulated route (a chain), the Fourier boxes of alpha and beta are a
    tenth of their budget; without it (a model the chain does not reproduce) they are all
    of it. The other constants keep theirs."""
    from kinedyn.properties import bounds as B

    robot = kd.models.load("ur5")
    if not has_chain:
        monkeypatch.setattr(C, "_chain", lambda robot: None)
    real = B.branch_and_bound
    seen = {}
    def spy(poly, fname, lower, **kw):
        seen.setdefault(fname, []).append(kw["budget"])
        return real(poly, fname, lower, **kw)

    monkeypatch.setattr(C.B, "branch_and_bound", spy)
    q = np.random.default_rng(0).uniform(-np.pi, np.pi, (64, robot.n))
    vals = C._quantities(robot, q)
    vals["k2"] = C._quantity(robot, "k2", q[:8])
    est = {k: float(vals[k].min() if k == "alpha" else vals[k].max()) for k in C._PLAN}
    C._bounds(robot, est, 200, 0.01, None, False, q)
    share = 0.1 if has_chain else 1.0
    assert seen["lmax"] == [int(200 * share)]
    assert seen["vnorm"] == [200]                    # (k: not alpha or beta)
    assert seen["neg_lmin"][0] == max(1, int(200 * 0.1 * share))
