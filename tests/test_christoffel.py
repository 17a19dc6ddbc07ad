"""Christoffel symbols of the symbolic model, the symbolic planar3r, and the message for a
planar textbook inertia (issue 20, item 7)."""
from __future__ import annotations

import numpy as np
import pytest
import sympy as sp

import kinedyn as kd
from kinedyn.model import DHRow

symbolic = kd.symbolic


@pytest.fixture(scope="module")
def planar2r():
    return symbolic.derive(kd.models.planar2r(symbolic=True))


@pytest.fixture(scope="module")
def planar3r():
    return symbolic.derive(kd.models.planar3r(symbolic=True))


def _rpr():
    """A spatial 3-joint chain, revolute-prismatic-revolute, with full inertias."""
    I = lambda a, b, c, xy: np.array([[a, xy, 0.0], [xy, b, 0.003], [0.0, 0.003, c]])  # noqa: E731
    rows = [DHRow(alpha=-np.pi / 2, d=0.3, mass=2.0, com=(0.0, 0.05, -0.1),
                  inertia=I(0.05, 0.04, 0.03, 0.002)),
            DHRow(kind="prismatic", alpha=np.pi / 2, theta=0.2, d=0.1, mass=1.5,
                  com=(0.02, 0.0, -0.15), inertia=I(0.03, 0.035, 0.02, -0.001)),
            DHRow(a=0.25, alpha=0.4, mass=0.8, com=(-0.1, 0.01, 0.02),
                  inertia=I(0.008, 0.012, 0.011, 0.0005))]
    return kd.Robot.from_dh(rows, name="rpr", gravity=(0.0, 0.0, -9.81))


def _contract(dyn):
    """``C_kj = Σ_i c_ijk q̇_i`` from the Christoffel symbols, as a sympy matrix."""
    c, n = dyn.christoffel, dyn.n
    return sp.Matrix(n, n, lambda k, j: sum(c[i, j, k] * dyn.qd[i] for i in range(n)))


def test_planar2r_christoffel_symbols_are_specs_closed_forms(planar2r):
    dyn = planar2r
    l1, lc2, m2 = sp.symbols("l1 lc2 m2")
    h = m2 * l1 * lc2 * sp.sin(dyn.q[1])  # SPEC.md's h
    # c_ijk = ½ (∂M_kj/∂q_i + ∂M_ki/∂q_j - ∂M_ij/∂q_k), M11 = ... + 2 m2 l1 lc2 cos q2,
    # M12 = ... + m2 l1 lc2 cos q2: c_112 = ∂M21/∂q1 - ½ ∂M11/∂q2 = h, c_121 = c_211 =
    # ½ ∂M11/∂q2 = -h, c_221 = ∂M12/∂q2 - ½ ∂M22/∂q1 = -h, the rest 0.
    expected = {(0, 0, 1): h, (0, 1, 0): -h, (1, 0, 0): -h, (1, 1, 0): -h}
    c = dyn.christoffel
    assert c.shape == (2, 2, 2)
    for i in range(2):
        for j in range(2):
            for k in range(2):
                assert sp.simplify(c[i, j, k] - expected.get((i, j, k), 0)) == 0, (i, j, k)
    qd1, qd2 = dyn.qd
    spec_C = sp.Matrix([[-h * qd2, -h * (qd1 + qd2)], [h * qd1, 0]])
    assert sp.simplify(_contract(dyn) - spec_C) == sp.zeros(2, 2)


@pytest.mark.parametrize("which", ["planar2r", "planar3r"])
def test_christoffel_symmetric_and_contracts_to_C(which, request):
    dyn = request.getfixturevalue(which)
    c, n = dyn.christoffel, dyn.n
    for i in range(n):
        for j in range(n):
            for k in range(n):
                assert c[i, j, k] == c[j, i, k]
                assert not c[i, j, k].has(*dyn.qd)  # functions of q only
    diff = (_contract(dyn) - dyn.C).applyfunc(lambda e: sp.expand(sp.expand_trig(e)))
    assert diff == sp.zeros(n, n)
    assert any(c[i, j, k] != 0 for i in range(n) for j in range(n) for k in range(n))


def test_christoffel_prints_in_the_course_symbols(planar2r):
    tex = sp.latex(planar2r.christoffel)
    assert r"\ell_{c2}" in tex and r"\ell_{1}" in tex
    assert "lc_{2}" not in tex
    assert isinstance(planar2r.christoffel, sp.ImmutableDenseNDimArray)


def _numeric_christoffel(dyn, values=None):
    c = sp.Array(dyn.christoffel)
    if values:
        c = c.subs({sp.Symbol(k): v for k, v in values.items()})
    return sp.lambdify([dyn.q], c, "numpy")


@pytest.mark.parametrize("make", [kd.models.planar3r, _rpr], ids=["planar3r", "rpr"])
def test_christoffel_against_numeric_coriolis(make):
    robot = make()
    assert robot.n == 3
    dyn = symbolic.derive(robot)
    f = _numeric_christoffel(dyn)
    rng = np.random.default_rng(7)
    for _ in range(5):
        q, qd = rng.uniform(-2, 2, 3), rng.uniform(-2, 2, 3)
        c = np.array(f(q), dtype=float)
        np.testing.assert_allclose(c, np.swapaxes(c, 0, 1), atol=1e-14)
        C = np.einsum("ijk,i->kj", c, qd)
        C_num = kd.coriolis_matrix(robot, q, qd)
        assert np.max(np.abs(C_num)) > 1e-3
        np.testing.assert_allclose(C, C_num, atol=1e-11)


def test_planar3r_symbolic_has_planar2r_style_symbols_and_matches_numeric(planar3r):
    dyn = planar3r
    assert sorted(map(str, dyn.parameters)) == sorted(
        "l1 l2 l3 lc1 lc2 lc3 m1 m2 m3 I1 I2 I3 g0".split())
    assert kd.models.planar3r(symbolic=True).name == "planar3r"
    lengths, masses = (0.7, 0.4, 0.3), (2.0, 1.5, 0.5)
    robot = kd.models.planar3r(*lengths, *masses, g0=9.0)
    values = {"g0": 9.0}
    for i, (l, m) in enumerate(zip(lengths, masses)):
        values.update({f"l{i + 1}": l, f"lc{i + 1}": l / 2, f"m{i + 1}": m,
                       f"I{i + 1}": m * l * l / 12})
    num = dyn.to_numeric(values, backend="numpy")
    f = _numeric_christoffel(dyn, values)
    rng = np.random.default_rng(11)
    for _ in range(5):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        np.testing.assert_allclose(num.mass_matrix(q), kd.mass_matrix(robot, q), atol=1e-12)
        C = kd.coriolis_matrix(robot, q, qd)
        np.testing.assert_allclose(num.coriolis_matrix(q, qd), C, atol=1e-12)
        np.testing.assert_allclose(num.gravity_vector(q), kd.gravity_vector(robot, q),
                                   atol=1e-12)
        c = np.array(f(q), dtype=float)
        np.testing.assert_allclose(np.einsum("ijk,i->kj", c, qd), C, atol=1e-12)


def test_planar3r_symbolic_flag_is_validated():
    with pytest.raises(kd.ModelError, match="model 'planar3r': parameter 'symbolic' must be "
                                            "True or False"):
        kd.models.planar3r(symbolic=1)


# -- a planar textbook inertia ---------------------------------------------------------------
def test_planar_textbook_inertia_gets_the_thin_plate_hint():
    with pytest.raises(kd.ModelError, match=r"triangle inequality.*planar arm.*"
                                            r"diag\(I/2, I/2, I\) = diag\(0\.05, 0\.05, 0\.1\)"):
        kd.Link("link1", 1.0, (0, 0, 0), np.diag([0.0, 0.0, 0.1]))
    rows = [DHRow(a=1.0, mass=1.0, com=(-0.5, 0, 0), inertia=np.diag([0.0, 0.0, 0.1]))] * 2
    with pytest.raises(kd.ModelError, match=r"diag\(I/2, I/2, I\)"):
        kd.Robot.from_dh(rows)
    # the triangle inequality broken about x is no planar textbook inertia: no hint
    with pytest.raises(kd.ModelError, match="triangle inequality") as info:
        kd.Link("link1", 1.0, (0, 0, 0), np.diag([3.0, 1.0, 1.0]))
    assert "planar" not in str(info.value)


def test_the_suggested_thin_plate_gives_the_planar_dynamics():
    def arm(inertia):
        rows = [DHRow(a=l, mass=m, com=(-l / 2, 0, 0), inertia=inertia(I))
                for l, m, I in ((1.0, 1.0, 0.1), (0.8, 0.7, 0.05))]
        return kd.Robot.from_dh(rows, gravity=(0.0, -9.81, 0.0))

    rod = arm(lambda I: np.diag([0.0, I, I]))
    plate = arm(lambda I: np.diag([I / 2, I / 2, I]))
    rng = np.random.default_rng(5)
    q, qd, qdd = rng.uniform(-2, 2, (3, 2))
    np.testing.assert_allclose(kd.rnea(plate, q, qd, qdd), kd.rnea(rod, q, qd, qdd),
                               atol=1e-13)
    np.testing.assert_allclose(kd.mass_matrix(plate, q), kd.mass_matrix(rod, q), atol=1e-13)
