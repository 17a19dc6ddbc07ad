"""Symbolic Euler-Lagrange: SPEC.md's closed forms, identities, and agreement with numerics.

Oracles: SPEC.md section 3 (planar 2R, exact), the skew symmetry of Mdot - 2C (exact, for
symbolic 2R and 3R arms), kinedyn's numeric dynamics, and an independent spatial
Newton-Euler written here (numpy, on kd.link_poses) whose C is recovered by polarization of
the velocity term, which pins down the Christoffel matrix and no other factorization.
"""
from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
import sympy as sp
from hypothesis import given, settings, strategies as st

import kinedyn as kd
from kinedyn.model.dh import DHRow

symbolic = kd.symbolic


# -- an independent numeric oracle -------------------------------------------------------------
def rnea_oracle(robot, q, qd, qdd, gravity=True):
    """Spatial Newton-Euler in base coordinates (twists [v; w] about the base origin)."""
    X = kd.link_poses(robot, q)
    v, w = np.zeros(3), np.zeros(3)
    a = -np.asarray(robot.gravity, float) if gravity else np.zeros(3)
    al = np.zeros(3)
    forces, screws = [], []
    for i, (joint, link) in enumerate(zip(robot.joints, robot.links)):
        R, p = X[i + 1][:3, :3], X[i + 1][:3, 3]
        z = R @ joint.axis
        S = (np.cross(p + R @ joint.point, z), z) if joint.kind == "revolute" \
            else (z, np.zeros(3))
        screws.append(S)
        v, w = v + S[0] * qd[i], w + S[1] * qd[i]
        a = a + S[0] * qdd[i] + (np.cross(w, S[0]) + np.cross(v, S[1])) * qd[i]
        al = al + S[1] * qdd[i] + np.cross(w, S[1]) * qd[i]
        m, c = link.mass, p + R @ link.com
        Ic = R @ link.inertia @ R.T

        def inertia(lin, ang):
            h = m * (lin + np.cross(ang, c))
            return h, Ic @ ang + np.cross(c, h)

        fa, hv = inertia(a, al), inertia(v, w)
        forces.append((fa[0] + np.cross(w, hv[0]),
                       fa[1] + np.cross(w, hv[1]) + np.cross(v, hv[0])))
    tau, F = np.zeros(robot.n), (np.zeros(3), np.zeros(3))
    for i in reversed(range(robot.n)):
        F = (F[0] + forces[i][0], F[1] + forces[i][1])
        tau[i] = screws[i][0] @ F[0] + screws[i][1] @ F[1]
    return tau


def oracle(robot, q, qd):
    n, z = robot.n, np.zeros(robot.n)
    M = np.column_stack([rnea_oracle(robot, q, z, e, gravity=False) for e in np.eye(n)])
    g = rnea_oracle(robot, q, z, z)
    h = lambda x: rnea_oracle(robot, q, x, z, gravity=False)  # noqa: E731 - C(q, x) x
    hx = h(qd)
    C = np.column_stack([0.5 * (h(qd + e) - hx - h(e)) for e in np.eye(n)])
    return M, C, g


# -- fixtures ----------------------------------------------------------------------------------
@pytest.fixture(scope="module")
def arm2():
    return symbolic.derive(kd.models.planar2r(symbolic=True))


@pytest.fixture(scope="module")
def derived():
    """One derivation (and generated code) per built-in robot, shared by the tests."""
    cache = {}

    def get(name):
        if name not in cache:
            robot = kd.models.load(name)
            dyn = symbolic.derive(robot)
            cache[name] = (robot, dyn, dyn.to_numeric())
        return cache[name]

    return get


def _zero(expr) -> bool:
    return sp.simplify(expr) == 0


def _spec_2r(dyn):
    # Plain symbols, as a user types them: the derivation must be in exactly these.
    l1, lc1, lc2, m1, m2, I1, I2, g0 = sp.symbols("l1 lc1 lc2 m1 m2 I1 I2 g0")
    q1, q2 = dyn.q
    qd1, qd2 = dyn.qd
    assert set(dyn.parameters) >= {l1, lc1, lc2, m1, m2, I1, I2, g0}
    M = sp.Matrix([[m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * sp.cos(q2)) + I1 + I2,
                    m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2],
                   [m2 * (lc2**2 + l1 * lc2 * sp.cos(q2)) + I2, m2 * lc2**2 + I2]])
    h = m2 * l1 * lc2 * sp.sin(q2)
    C = sp.Matrix([[-h * qd2, -h * (qd1 + qd2)], [h * qd1, 0]])
    Pot = (m1 * lc1 + m2 * l1) * g0 * sp.sin(q1) + m2 * lc2 * g0 * sp.sin(q1 + q2)
    g = sp.Matrix([(m1 * lc1 + m2 * l1) * g0 * sp.cos(q1) + m2 * lc2 * g0 * sp.cos(q1 + q2),
                   m2 * lc2 * g0 * sp.cos(q1 + q2)])
    qd = sp.Matrix(dyn.qd)
    K = (qd.T * M * qd)[0] / 2
    return M, C, g, K, Pot, h


# -- SPEC.md golden ----------------------------------------------------------------------------
def test_planar2r_equals_spec(arm2):
    M, C, g, K, P, _ = _spec_2r(arm2)
    assert sp.simplify(arm2.M - M) == sp.zeros(2, 2)
    assert sp.simplify(arm2.C - C) == sp.zeros(2, 2)
    assert sp.simplify(arm2.g - g) == sp.zeros(2, 1)
    assert _zero(arm2.K - K)
    assert _zero(arm2.P - P)
    assert _zero(arm2.L - (K - P))


def test_planar2r_C_is_christoffel_not_the_other_factorization(arm2):
    _, C, _, _, _, h = _spec_2r(arm2)
    qd1, qd2 = arm2.qd
    other = sp.Matrix([[-2 * h * qd2, -h * qd2], [h * qd1, 0]])
    qd = sp.Matrix(arm2.qd)
    assert sp.simplify(other * qd - C * qd) == sp.zeros(2, 1)  # same vector C qd
    assert sp.simplify(arm2.C - other) != sp.zeros(2, 2)       # but not the same matrix


def test_planar2r_textbook_forms(arm2):
    """Compact forms: angle sums folded, no sin^2 + cos^2 left, small expressions."""
    q1, q2 = arm2.q
    assert arm2.g[1].has(sp.cos(q1 + q2))
    assert arm2.P.has(sp.sin(q1 + q2))
    assert not arm2.M.has(sp.sin(q1)) and not arm2.M.has(sp.cos(q1))
    assert arm2.C[1, 1] == 0
    ops = arm2.count_ops()
    assert ops["M"] <= 40 and ops["C"] <= 20 and ops["g"] <= 20, ops


def test_numeric_planar2r_derives_with_its_numbers():
    dyn = symbolic.derive(kd.models.planar2r())
    assert dyn.parameters == ()
    q2 = dyn.q[1]
    # defaults: unit rods of 1 kg: M22 = 1/4 + 1/12, M11 = 5/3 + cos q2
    assert abs(float(dyn.M[1, 1]) - (0.25 + 1 / 12)) < 1e-15
    assert sp.simplify(dyn.M[0, 0] - sp.cos(q2) - sp.Rational(5, 3)).is_number
    assert abs(float((dyn.M[0, 0] - sp.cos(q2)).evalf()) - 5 / 3) < 1e-14


# -- skew symmetry -----------------------------------------------------------------------------
def _planar3r_symbolic():
    l1, l2, l3, c1, c2, c3, m1, m2, m3, I1, I2, I3, g0 = sp.symbols(
        "l1 l2 l3 lc1 lc2 lc3 m1 m2 m3 I1 I2 I3 g0", positive=True)
    arr = lambda rows: np.array(rows, dtype=object)  # noqa: E731
    rows = [DHRow(a=l, mass=m, com=arr([c - l, 0, 0]),
                  inertia=arr([[0, 0, 0], [0, I, 0], [0, 0, I]]))
            for l, c, m, I in ((l1, c1, m1, I1), (l2, c2, m2, I2), (l3, c3, m3, I3))]
    return kd.Robot.from_dh(rows, name="planar3r_sym", gravity=arr([0, -g0, 0]))


def _mdot(dyn):
    return sum((sp.diff(dyn.M, qi) * qdi for qi, qdi in zip(dyn.q, dyn.qd)),
               sp.zeros(dyn.n, dyn.n))


@pytest.mark.parametrize("robot", [lambda: kd.models.planar2r(symbolic=True),
                                   _planar3r_symbolic], ids=["planar2r", "planar3r"])
def test_mdot_minus_2c_is_skew(robot):
    dyn = symbolic.derive(robot())
    N = _mdot(dyn) - 2 * dyn.C
    assert sp.simplify(N + N.T) == sp.zeros(dyn.n, dyn.n)
    assert sp.simplify(N) != sp.zeros(dyn.n, dyn.n)  # skew, not trivially zero


def test_mdot_minus_2c_is_skew_numeric_planar3r(derived):
    _, dyn, _ = derived("planar3r")
    N = _mdot(dyn) - 2 * dyn.C
    S = sp.expand(N + N.T)
    for e in S:
        assert all(abs(float(c)) < 1e-12 for c in sp.Poly(e, *e.free_symbols).coeffs()) \
            if e.free_symbols else abs(float(e)) < 1e-12


def test_symbolic_planar3r_agrees_with_numeric_model():
    dyn = symbolic.derive(_planar3r_symbolic())
    values = dict(l1=1.0, l2=1.0, l3=0.5, lc1=0.5, lc2=0.5, lc3=0.25, m1=1.0, m2=1.0, m3=0.5,
                  I1=1 / 12, I2=1 / 12, I3=0.5 * 0.25 / 12, g0=9.81)
    num = dyn.to_numeric(values, backend="numpy")
    robot = kd.models.planar3r()
    rng = np.random.default_rng(3)
    for _ in range(5):
        q, qd = rng.uniform(-3, 3, 3), rng.uniform(-2, 2, 3)
        M, C, g = oracle(robot, q, qd)
        np.testing.assert_allclose(num.mass_matrix(q), M, atol=1e-12)
        np.testing.assert_allclose(num.coriolis_matrix(q, qd), C, atol=1e-12)
        np.testing.assert_allclose(num.gravity_vector(q), g, atol=1e-12)


# -- every built-in robot against the numeric algorithms ---------------------------------------
@pytest.mark.slow  # generated code compiled for every built-in robot
@pytest.mark.parametrize("name", kd.models.names())
def test_builtin_robots_match_numeric(derived, name):
    robot, dyn, num = derived(name)
    rng = np.random.default_rng(abs(hash(name)) % 2**32)
    for _ in range(3):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        qd = rng.uniform(-2, 2, robot.n)
        M, C, g = num.mass_matrix(q), num.coriolis_matrix(q, qd), num.gravity_vector(q)
        np.testing.assert_allclose(M, kd.mass_matrix(robot, q), rtol=0, atol=1e-10)
        np.testing.assert_allclose(C, kd.coriolis_matrix(robot, q, qd), rtol=0, atol=1e-10)
        np.testing.assert_allclose(g, kd.gravity_vector(robot, q), rtol=0, atol=1e-10)
        Mo, Co, go = oracle(robot, q, qd)
        np.testing.assert_allclose(M, Mo, rtol=0, atol=1e-10)
        np.testing.assert_allclose(C, Co, rtol=0, atol=1e-10)
        np.testing.assert_allclose(g, go, rtol=0, atol=1e-10)


@pytest.mark.parametrize("name", ["planar2r", "planar3r", "scara", "puma560"])
def test_sympy_matrices_evaluate_like_generated_code(derived, name):
    """The (simplified) sympy M, C, g are the same functions as the generated code."""
    robot, dyn, num = derived(name)
    args = list(dyn.q) + list(dyn.qd)
    fM, fC, fg = (sp.lambdify(args, X, "numpy") for X in (dyn.M, dyn.C, dyn.g))
    fK, fP = sp.lambdify(args, dyn.K, "numpy"), sp.lambdify(args, dyn.P, "numpy")
    rng = np.random.default_rng(7)
    q, qd = rng.uniform(-3, 3, robot.n), rng.uniform(-2, 2, robot.n)
    M = num.mass_matrix(q)
    np.testing.assert_allclose(np.array(fM(*q, *qd), float), M, atol=1e-10)
    np.testing.assert_allclose(np.array(fC(*q, *qd), float), num.coriolis_matrix(q, qd),
                               atol=1e-10)
    np.testing.assert_allclose(np.array(fg(*q, *qd), float).ravel(), num.gravity_vector(q),
                               atol=1e-10)
    assert abs(float(fK(*q, *qd)) - 0.5 * qd @ M @ qd) < 1e-10
    assert abs(float(fP(*q, *qd)) - kd.potential_energy(robot, q)) < 1e-9


def test_big_robots_stay_small(derived):
    """The normal form keeps the expanded expressions far from a blow-up."""
    _, dyn, num = derived("puma560")
    ops = dyn.count_ops()
    assert ops["M"] < 5000 and ops["g"] < 200 and ops["C"] < 30000, ops
    assert num.ops < 6000


@pytest.mark.parametrize("name", ["puma560", "stanford"])
def test_fast_conversion_is_sympys_canonical_form(derived, name):
    import symengine as se

    _, dyn, _ = derived(name)
    ch = dyn._chain
    trig = {}
    for i in range(dyn.n):
        if ch.revolute[i]:
            trig[ch.s[i]], trig[ch.c[i]] = se.sin(ch.q[i]), se.cos(ch.q[i])
    for e in [x for row in ch.M for x in row] + [x for row in ch.C for x in row] + ch.g:
        assert dyn._convert(e) == e.subs(trig)._sympy_()


# -- steps -------------------------------------------------------------------------------------
def test_steps_add_up(arm2):
    st_ = arm2.steps
    qd = sp.Matrix(arm2.qd)
    assert _zero(sum(st_.K_link) - arm2.K)
    assert _zero(sum(st_.P_link) - arm2.P)
    for i in range(2):
        assert _zero(st_.K_trans[i] + st_.K_rot[i] - st_.K_link[i])
        assert sp.simplify(st_.Jv[i] * qd - st_.v_c[i]) == sp.zeros(3, 1)
        assert sp.simplify(st_.Jw[i] * qd - st_.w[i]) == sp.zeros(3, 1)
        assert sp.simplify(sp.diff(st_.p_c[i], arm2.q[0]) * qd[0]
                           + sp.diff(st_.p_c[i], arm2.q[1]) * qd[1] - st_.v_c[i]) \
            == sp.zeros(3, 1)
    P = {str(s): s for s in arm2.parameters}
    q1, q2 = arm2.q
    assert sp.simplify(st_.p_c[1] - sp.Matrix([P["l1"] * sp.cos(q1) + P["lc2"] * sp.cos(q1 + q2),
                                               P["l1"] * sp.sin(q1) + P["lc2"] * sp.sin(q1 + q2),
                                               0])) == sp.zeros(3, 1)
    assert st_.w[1][2] == arm2.qd[0] + arm2.qd[1]
    m1, lc1 = P["m1"], P["lc1"]
    assert _zero(st_.K_trans[0] - m1 * lc1**2 * arm2.qd[0]**2 / 2)


# -- LaTeX -------------------------------------------------------------------------------------
def test_latex(arm2):
    tex = arm2.latex()
    for piece in (r"\begin{align*}", r"\end{align*}", "K &=", "P &=", "M(q) &=",
                  r"C(q, \dot{q}) &=", "g(q) &=", r"\cos{\left(q_{1} + q_{2} \right)}",
                  r"\dot{q}_{1}", r"\ell_{c2}", r"\begin{bmatrix}"):
        assert piece in tex, piece
    assert "p_{c1}" not in tex
    full = arm2.latex(steps=True)
    for piece in ("p_{c1}", "v_{c2}", r"\omega_{2}", "K_{1}", "P_{2}", "L &= K - P"):
        assert piece in full, piece
    rep = arm2._repr_latex_()
    assert rep.startswith("$") and rep.endswith("$") and r"\begin{aligned}" in rep


def test_text(arm2):
    txt = arm2.text()
    assert "M[1,2] = " in txt and "g[2] = g0*lc2*m2*cos(q1 + q2)" in txt and "C[2,2]" not in txt
    assert "p_c2 = " in arm2.text(steps=True)
    assert arm2.pretty(steps=True) == arm2.text(steps=True)


def test_latex_big_robot_entrywise(derived):
    _, dyn, _ = derived("puma560")
    tex = dyn.latex()
    assert "M_{11} &=" in tex and "g_{2} &=" in tex and r"\begin{bmatrix}" not in tex


# -- common-subexpression form -----------------------------------------------------------------
def _evaluate_form(form, dyn, q, qd):
    """The form's M, C, g at one state, evaluating the replacements in order (floats)."""
    vals = {s: sp.Float(v) for s, v in zip(dyn.q + dyn.qd, list(q) + list(qd))}
    for x, e in form.replacements:
        vals[x] = sp.Float(complex(e.xreplace(vals)).real)
    return {k: np.array(A.xreplace(vals), dtype=float) for k, A in form.matrices().items()}


def _planar_symbolic(n):
    syms = lambda name: sp.symbols(f"{name}1:{n + 1}", positive=True)  # noqa: E731
    arr = lambda rows: np.array(rows, dtype=object)  # noqa: E731
    rows = [DHRow(a=l, mass=m, com=arr([c - l, 0, 0]),
                  inertia=arr([[0, 0, 0], [0, I, 0], [0, 0, I]]))
            for l, c, m, I in zip(syms("l"), syms("lc"), syms("m"), syms("I"))]
    return kd.Robot.from_dh(rows, name=f"planar{n}r_sym",
                            gravity=arr([0, -sp.Symbol("g0", positive=True), 0]))


def test_cse_form_equals_the_matrices_numerically_puma560(derived):
    robot, dyn, _ = derived("puma560")
    form = dyn.cse()
    assert form.which == ("M", "C", "g")
    assert [str(x) for x in form.symbols[:3]] == ["x_0", "x_1", "x_2"]
    args = list(dyn.q) + list(dyn.qd)
    full = {k: sp.lambdify(args, getattr(dyn, k), "numpy") for k in ("M", "C", "g")}
    back = {k: sp.lambdify(args, form.substitute(A), "numpy")
            for k, A in form.matrices().items()}
    rng = np.random.default_rng(5)
    for _ in range(3):
        q, qd = rng.uniform(-3, 3, robot.n), rng.uniform(-2, 2, robot.n)
        got = _evaluate_form(form, dyn, q, qd)
        for k in ("M", "C", "g"):
            ref = np.array(full[k](*q, *qd), float)
            np.testing.assert_allclose(got[k], ref, rtol=0, atol=1e-10, err_msg=k)
            np.testing.assert_allclose(np.array(back[k](*q, *qd), float), ref, rtol=0,
                                       atol=1e-10, err_msg=k)
        np.testing.assert_allclose(got["M"], kd.mass_matrix(robot, q), atol=1e-10)
        np.testing.assert_allclose(got["C"], kd.coriolis_matrix(robot, q, qd), atol=1e-10)
        np.testing.assert_allclose(got["g"].ravel(), kd.gravity_vector(robot, q), atol=1e-10)
    # small: a fraction of the expanded matrices
    ops = dyn.count_ops()
    assert form.count_ops() < (ops["M"] + ops["C"] + ops["g"]) / 4, (form.count_ops(), ops)


@pytest.mark.parametrize("n", [3, 4], ids=["planar3r", "planar4r"])
def test_cse_form_substituted_back_is_exact(n):
    """planar3r: C cse'd as it is; planar4r: C as Christoffel sums over dM/dq."""
    dyn = symbolic.derive(_planar_symbolic(n))
    form = dyn.cse()
    assert form.replacements
    for k in ("M", "C", "g"):
        A = getattr(form, k)
        assert A.free_symbols & set(form.symbols), k  # written in the subexpressions
        diff = sp.expand(sp.expand_trig(form.substitute(A) - getattr(dyn, k)))
        assert diff == sp.zeros(*A.shape), k
    assert form.M == form.M.T


def test_cse_subsets_and_cache(derived):
    _, dyn, _ = derived("puma560")
    assert dyn.cse() is dyn.cse()
    only_g = dyn.cse(which="g")
    assert only_g.M is None and only_g.C is None and only_g.g.shape == (6, 1)
    assert dyn.cse(which=("g", "M")) is dyn.cse(which=["M", "g"])
    assert dyn.cse(which=("g", "M")).which == ("M", "g")
    assert only_g.count_ops() < dyn.cse().count_ops()
    assert "replacements=" in repr(only_g)


def test_cse_which_errors(arm2):
    with pytest.raises(kd.ModelError, match="unknown matrix 'K' in which"):
        arm2.cse(which=("M", "K"))
    with pytest.raises(kd.ModelError, match="unknown matrix 'Mg'"):
        arm2.cse(which="Mg")
    with pytest.raises(kd.ModelError, match="which is empty"):
        arm2.cse(which=())
    with pytest.raises(kd.ModelError, match="names a matrix twice"):
        arm2.cse(which=("M", "M"))
    with pytest.raises(kd.ModelError, match="must be a sequence"):
        arm2.cse(which=3)
    with pytest.raises(TypeError):
        arm2.cse(("M",))  # keyword-only


def test_latex_small_chains_print_full_matrices(arm2, derived):
    tex = arm2.latex()
    assert tex == arm2.latex(cse=False) and "x_{0}" not in tex
    for piece in (r"\cos{\left(q_{1} + q_{2} \right)}", r"\begin{bmatrix}",
                  r"K &= \tfrac{1}{2} \dot{q}^T M(q) \dot{q} = "):
        assert piece in tex, piece
    _, dyn3, _ = derived("planar3r")
    assert dyn3.latex() == dyn3.latex(cse=False) and dyn3.text() == dyn3.text(cse=False)
    forced = arm2.latex(cse=True)
    assert "x_{0} &=" in forced and r"\begin{bmatrix}" in forced


def test_latex_and_text_big_robot_use_cse(derived):
    _, dyn, _ = derived("puma560")
    tex = dyn.latex()
    assert "x_{0} &=" in tex and "M_{11} &=" in tex and r"C_{12} &=" in tex
    assert r"K &= \tfrac{1}{2} \dot{q}^T M(q) \dot{q} \\" in tex
    assert len(tex) < 60_000, len(tex)  # 22.6k measured; the full matrices are 157k
    assert tex.index("x_{0} &=") < tex.index("M_{11} &=")
    form = dyn.cse()
    assert tex.count(" &= ") >= len(form.replacements)
    full = dyn.latex(cse=False)
    assert "x_{0}" not in full and len(full) > 4 * len(tex)
    txt = dyn.text()
    assert "x_0 = " in txt and "M[1,1] = " in txt and "g[6] = " in txt
    assert txt == dyn.pretty() and "x_0 = " not in dyn.text(cse=False)
    assert "x_{0}" in dyn._repr_latex_()


def test_non_polynomial_parameters_convert_fully():
    """sqrt(a) takes sympy's slow path, which must map sin/cos stand-ins too."""
    a, m = sp.symbols("a m", positive=True)
    arr = lambda rows: np.array(rows, dtype=object)  # noqa: E731
    I = arr([[m, 0, 0], [0, m, 0], [0, 0, m]])
    robot = kd.Robot.from_dh([DHRow(a=sp.sqrt(a), mass=m, com=arr([0, 0, 0]), inertia=I),
                              DHRow(a=1, mass=m, com=arr([0, 0, 0]), inertia=I)],
                             gravity=arr([0, -9.81, 0]))
    dyn = symbolic.derive(robot, simplify=False)
    q1, q2 = dyn.q
    allowed = {q1, q2, a, m} | set(dyn.qd)
    for X in (dyn.M, dyn.C, dyn.g):
        assert X.free_symbols <= allowed, X.free_symbols
    assert dyn.g[0].has(sp.sqrt(a))
    form = dyn.cse()
    assert all(e.free_symbols <= allowed | set(form.symbols) for _, e in form.replacements)


# -- generated code: batches and backends ------------------------------------------------------
def test_to_numeric_broadcasts_and_backends_agree(derived):
    robot, dyn, num = derived("planar3r")
    assert num.backend == "numba"
    other = dyn.to_numeric(backend="numpy")
    rng = np.random.default_rng(11)
    Q, QD = rng.uniform(-3, 3, (4, 5, 3)), rng.uniform(-2, 2, (4, 5, 3))
    for f in (num, other):
        M = f.mass_matrix(Q)
        assert M.shape == (4, 5, 3, 3)
        np.testing.assert_allclose(M[2, 3], f.mass_matrix(Q[2, 3]), atol=1e-14)
        np.testing.assert_allclose(M, kd.mass_matrix(robot, Q), atol=1e-10)
        C = f.coriolis_matrix(Q, QD)
        assert C.shape == (4, 5, 3, 3)
        np.testing.assert_allclose(C, kd.coriolis_matrix(robot, Q, QD), atol=1e-10)
        Cb = f.coriolis_matrix(Q[0, 0], QD[1])  # (n,) with (5, n)
        assert Cb.shape == (5, 3, 3)
        np.testing.assert_allclose(Cb[2], f.coriolis_matrix(Q[0, 0], QD[1, 2]), atol=1e-14)
        g = f.gravity_vector(Q)
        assert g.shape == (4, 5, 3)
        np.testing.assert_allclose(g, kd.gravity_vector(robot, Q), atol=1e-10)
        assert f.mass_matrix([0.1, 0.2, 0.3]).shape == (3, 3)  # lists are fine


def test_symbolic_robot_to_numeric_with_values(arm2):
    vals = dict(l1=0.8, l2=0.6, lc1=0.3, lc2=0.25, m1=2.0, m2=1.5, I1=0.1, I2=0.05, g0=9.81)
    num = arm2.to_numeric({sp.Symbol(k) if k == "l1" else k: v for k, v in vals.items()})
    robot = kd.models.planar2r(**vals)
    q, qd = np.array([0.3, -1.1]), np.array([0.7, 0.2])
    np.testing.assert_allclose(num.mass_matrix(q), kd.mass_matrix(robot, q), atol=1e-12)
    np.testing.assert_allclose(num.coriolis_matrix(q, qd), kd.coriolis_matrix(robot, q, qd),
                               atol=1e-12)
    np.testing.assert_allclose(num.gravity_vector(q), kd.gravity_vector(robot, q), atol=1e-12)


def test_simplify_false_is_the_same_model():
    robot = kd.models.planar3r()
    a, b = symbolic.derive(robot), symbolic.derive(robot, simplify=False)
    assert not b.simplified and a.simplified
    f = sp.lambdify(list(a.q) + list(a.qd), a.M - b.M)
    assert np.abs(np.array(f(0.3, -0.2, 1.1, 0.5, 0.4, -0.3), float)).max() < 1e-13
    assert sp.count_ops(b.g) >= sp.count_ops(a.g)


def test_tau_and_repr(arm2):
    tau = arm2.tau()
    assert tau.shape == (2, 1)
    qdd = sp.symbols("qdd1 qdd2")
    assert sp.simplify(tau - (arm2.M * sp.Matrix(qdd) + arm2.C * sp.Matrix(arm2.qd) + arm2.g)) \
        == sp.zeros(2, 1)
    assert "planar2r" in repr(arm2)
    assert set(arm2.timings) >= {"derivation", "total"}


# -- hypothesis: random chains -----------------------------------------------------------------
def _inertia(rng):
    A = rng.normal(size=(3, 3))
    R = np.linalg.qr(A)[0]
    d = np.sort(rng.uniform(0.05, 1.0, 3))
    d[2] = min(d[2], 0.99 * (d[0] + d[1]))
    return R @ np.diag(d) @ R.T


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 4),
       convention=st.sampled_from(["standard", "modified"]))
def test_random_dh_chains(seed, n, convention):
    rng = np.random.default_rng(seed)
    rows = [DHRow(a=rng.uniform(-1, 1), alpha=rng.choice([0, np.pi / 2, -np.pi / 2,
                                                          rng.uniform(-3, 3)]),
                  d=rng.uniform(-1, 1), theta=rng.uniform(-3, 3),
                  kind="prismatic" if rng.random() < 0.3 else "revolute",
                  mass=rng.uniform(0.1, 3), com=rng.uniform(-0.5, 0.5, 3),
                  inertia=_inertia(rng)) for _ in range(n)]
    robot = kd.Robot.from_dh(rows, convention, gravity=rng.normal(size=3))
    num = symbolic.derive(robot, simplify=False).to_numeric(backend="numpy")
    q, qd = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
    M, C, g = oracle(robot, q, qd)
    np.testing.assert_allclose(num.mass_matrix(q), M, atol=1e-10)
    np.testing.assert_allclose(num.coriolis_matrix(q, qd), C, atol=1e-10)
    np.testing.assert_allclose(num.gravity_vector(q), g, atol=1e-10)


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 4))
def test_random_screw_chains(seed, n):
    """Joints given by origin, axis and point (the URDF path, no DH row)."""
    from scipy.spatial.transform import Rotation

    rng = np.random.default_rng(seed)
    joints, links = [], []
    for i in range(n):
        X = np.eye(4)
        X[:3, :3] = Rotation.random(random_state=rng.integers(2**31)).as_matrix()
        X[:3, 3] = rng.uniform(-0.5, 0.5, 3)
        axis = rng.normal(size=3)
        kind = "prismatic" if rng.random() < 0.3 else "revolute"
        joints.append(kd.Joint(f"j{i}", kind, X, axis, rng.uniform(-0.3, 0.3, 3)
                               if kind == "revolute" else np.zeros(3)))
        links.append(kd.Link(f"l{i}", rng.uniform(0.1, 3), rng.uniform(-0.5, 0.5, 3),
                             _inertia(rng)))
    robot = kd.Robot("screws", tuple(joints), tuple(links), gravity=rng.normal(size=3))
    # Dense float geometry makes the textbook pass slow for n = 3; it is checked on n <= 2.
    dyn = symbolic.derive(robot, simplify=n <= 2)
    num = dyn.to_numeric(backend="numpy")
    q, qd = rng.uniform(-2, 2, n), rng.uniform(-2, 2, n)
    M, C, g = oracle(robot, q, qd)
    if n <= 2:
        args = list(dyn.q) + list(dyn.qd)
        fM, fC = sp.lambdify(args, dyn.M), sp.lambdify(args, dyn.C)
        np.testing.assert_allclose(np.array(fM(*q, *qd), float), M, atol=1e-10)
        np.testing.assert_allclose(np.array(fC(*q, *qd), float), C, atol=1e-10)
    np.testing.assert_allclose(num.mass_matrix(q), M, atol=1e-10)
    np.testing.assert_allclose(num.coriolis_matrix(q, qd), C, atol=1e-10)
    np.testing.assert_allclose(num.gravity_vector(q), g, atol=1e-10)


# -- errors ------------------------------------------------------------------------------------
def test_to_numeric_errors(arm2, derived):
    with pytest.raises(kd.ModelError, match="no value for the parameter symbols") as e:
        arm2.to_numeric({"l1": 1.0, "l2": 1.0})
    assert "g0" in str(e.value) and "m2" in str(e.value)
    full = dict(l1=1, l2=1, lc1=.5, lc2=.5, m1=1, m2=1, I1=.1, I2=.1, g0=9.81)
    with pytest.raises(kd.ModelError, match="unknown parameter symbols.*'zz'"):
        arm2.to_numeric({**full, "zz": 1.0})
    with pytest.raises(kd.ModelError, match="value of m1 is not a number"):
        arm2.to_numeric({**full, "m1": "heavy"})
    with pytest.raises(kd.ModelError, match="not finite"):
        arm2.to_numeric({**full, "m1": float("nan")})
    with pytest.raises(kd.ModelError, match="unknown backend 'cuda'"):
        arm2.to_numeric(full, backend="cuda")
    _, dyn, num = derived("planar2r")
    with pytest.raises(kd.ModelError, match="has no parameter symbols"):
        dyn.to_numeric({"m1": 1.0})
    for f in (num, dyn.to_numeric(backend="numpy")):
        with pytest.raises(kd.ShapeError, match=r"q: expected shape \(\.\.\., 2\), given \(3,\)"):
            f.mass_matrix(np.zeros(3))
        with pytest.raises(kd.ShapeError, match="qd"):
            f.coriolis_matrix(np.zeros(2), np.zeros((2, 3)))
        with pytest.raises(kd.ShapeError, match="qd"):
            f.coriolis_matrix(np.zeros((3, 2)), np.zeros((4, 2)))
        with pytest.raises(kd.ShapeError, match="non-finite"):
            f.gravity_vector(np.array([0.0, np.nan]))
        with pytest.raises(kd.ShapeError, match="non-finite"):
            f.mass_matrix(np.array([[0.0, 0.0], [np.inf, 0.0]]))
        with pytest.raises(kd.ShapeError, match="qd"):
            f.coriolis_matrix(np.zeros(2), np.array([0.0, np.nan]))
        with pytest.raises(kd.ShapeError):
            f.mass_matrix("abc")


def test_symbol_clash_is_a_model_error():
    q1, m = sp.symbols("q1 m", positive=True)
    arr = lambda rows: np.array(rows, dtype=object)  # noqa: E731
    robot = kd.Robot.from_dh([DHRow(a=q1, mass=m, com=arr([0, 0, 0]),
                                    inertia=arr([[m, 0, 0], [0, m, 0], [0, 0, m]]))])
    with pytest.raises(kd.ModelError, match=r"clash with the joint symbols.*q1"):
        symbolic.derive(robot)


def test_derive_argument_errors():
    with pytest.raises(kd.ModelError, match="expected a kinedyn Robot or a model name"):
        symbolic.derive(42)
    with pytest.raises(kd.ModelError, match="unknown model 'nope'"):
        symbolic.derive("nope")
    assert symbolic.derive("planar2r").robot_name == "planar2r"


def test_tau_shape_error(arm2):
    with pytest.raises(kd.ModelError, match="qdd must have 2 entries"):
        arm2.tau([1, 2, 3])


def test_import_is_lazy():
    code = ("import sys, kinedyn as kd; assert kd.symbolic is not None; "
            "assert 'symengine' not in sys.modules; kd.symbolic.derive; "
            "assert 'symengine' in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True)


def test_unknown_attribute():
    with pytest.raises(AttributeError, match="no attribute 'nope'"):
        symbolic.nope  # noqa: B018


# -- to_numeric() of a model in symbols: the parameters as keyword arguments -------------------
COURSE = dict(l1=0.26, l2=0.26, lc1=0.13, lc2=0.13, m1=2.05, m2=2.05, I1=0.0115, I2=0.0115,
              g0=9.81)


@pytest.fixture(scope="module")
def arm2_free(arm2):
    return arm2.to_numeric()  # the README's line: no values, so the symbols stay free


def test_readme_to_numeric_without_values(arm2, arm2_free):
    fast = arm2_free
    assert isinstance(fast, symbolic.ParametricDynamics)
    assert fast.parameters == ("I1", "I2", "g0", "l1", "l2", "lc1", "lc2", "m1", "m2")
    assert "parameters=" in repr(fast)
    robot = kd.models.planar2r(**COURSE)
    rng = np.random.default_rng(5)
    Q, QD = rng.uniform(-3, 3, (6, 2)), rng.uniform(-2, 2, (6, 2))
    for f in (fast, arm2.to_numeric(backend="numpy")):
        np.testing.assert_allclose(f.mass_matrix(Q, **COURSE), kd.mass_matrix(robot, Q),
                                   atol=1e-13)
        np.testing.assert_allclose(f.coriolis_matrix(Q, QD, **COURSE),
                                   kd.coriolis_matrix(robot, Q, QD), atol=1e-13)
        np.testing.assert_allclose(f.gravity_vector(Q[0], **COURSE),
                                   kd.gravity_vector(robot, Q[0]), atol=1e-13)
        # The values baked in by to_numeric(values) give the same numbers.
        baked = arm2.to_numeric(COURSE, backend="numpy")
        np.testing.assert_allclose(f.gravity_vector(Q, **COURSE), baked.gravity_vector(Q),
                                   atol=1e-13)


def test_parameters_broadcast_as_a_batch_of_robots(arm2_free):
    m2 = np.array([0.5, 1.0, 2.0, 4.0])
    q = np.array([0.3, -0.8])
    g = arm2_free.gravity_vector(q, **{**COURSE, "m2": m2})
    assert g.shape == (4, 2)
    for i, m in enumerate(m2):
        np.testing.assert_allclose(g[i], kd.gravity_vector(
            kd.models.planar2r(**{**COURSE, "m2": m}), q), atol=1e-13)
    # (4, 1) parameters against a (3, 2) batch of q: a (4, 3) batch.
    Q = np.array([[0.0, 0.0], [0.5, 1.0], [-1.0, 2.0]])
    M = arm2_free.mass_matrix(Q, **{**COURSE, "l1": np.array([[0.2], [0.3], [0.4], [0.5]])})
    assert M.shape == (4, 3, 2, 2)
    np.testing.assert_allclose(M[2, 1], kd.mass_matrix(
        kd.models.planar2r(**{**COURSE, "l1": 0.4}), Q[1]), atol=1e-13)


def test_parametric_call_errors(arm2_free):
    f, q = arm2_free, np.zeros(2)
    with pytest.raises(kd.ArgumentError, match="needs the parameters.*missing.*m2"):
        f.mass_matrix(q, **{k: v for k, v in COURSE.items() if k != "m2"})
    with pytest.raises(kd.ArgumentError, match="zz: unknown parameter of planar2r"):
        f.gravity_vector(q, **COURSE, zz=1.0)
    with pytest.raises(kd.ArgumentError, match="m1: expected a number"):
        f.gravity_vector(q, **{**COURSE, "m1": "heavy"})
    with pytest.raises(kd.ShapeError, match="m1: non-finite"):
        f.gravity_vector(q, **{**COURSE, "m1": np.nan})
    with pytest.raises(kd.ShapeError, match="parameters"):
        f.gravity_vector(np.zeros((4, 2)), **{**COURSE, "m1": np.ones(3)})
    with pytest.raises(kd.ShapeError, match="parameters"):
        f.gravity_vector(q, **{**COURSE, "m1": np.ones(3), "m2": np.ones(2)})
    with pytest.raises(kd.ShapeError, match="non-finite"):
        f.coriolis_matrix(q, np.array([0.0, np.inf]), **COURSE)


# -- snapping the angles of robot descriptions -------------------------------------------------
def _float_coefficients(expr) -> list:
    return [abs(float(c)) for c in sp.expand(expr).as_coefficients_dict().values()
            if c != 0]


@pytest.fixture(scope="module")
def ur5_urdf():
    return kd.Robot.from_urdf(kd.models.example_robot_data("ur_description/urdf/ur5_robot.urdf"))


def test_snap_removes_urdf_round_off(ur5_urdf):
    snapped = symbolic.derive(ur5_urdf, simplify=False)
    raw = symbolic.derive(ur5_urdf, simplify=False, snap=False)
    smallest = min(c for e in snapped.g for c in _float_coefficients(e))
    assert smallest > 1e-6, smallest
    # snap=False keeps today's model: the 1.570796325 of the file leaves its 2e-10 terms.
    assert min(c for e in raw.g for c in _float_coefficients(e)) < 1e-9
    assert sp.count_ops(snapped.g) < sp.count_ops(raw.g)
    # Both are the URDF's robot: the snapped one to the 3e-9 rad the file's angles are off.
    fs = snapped.to_numeric(backend="numpy")
    fr = raw.to_numeric(backend="numpy")
    Q = np.random.default_rng(2).uniform(-3, 3, (20, 6))
    np.testing.assert_allclose(fr.gravity_vector(Q), kd.gravity_vector(ur5_urdf, Q),
                               atol=1e-11)
    np.testing.assert_allclose(fs.gravity_vector(Q), kd.gravity_vector(ur5_urdf, Q),
                               atol=1e-7)
    np.testing.assert_allclose(fs.mass_matrix(Q), kd.mass_matrix(ur5_urdf, Q), atol=1e-7)


def test_snap_dh_angles_to_multiples_of_pi_over_12():
    def arm(alpha, theta):
        return kd.Robot.from_dh([DHRow(a=0.4, alpha=alpha, theta=theta, mass=1.0,
                                       com=(0.1, 0.2, 0.0)),
                                 DHRow(a=0.3, d=0.1, mass=2.0, com=(-0.1, 0.0, 0.05))])

    exact = symbolic.derive(arm(np.pi / 2, np.pi / 12), simplify=False)
    off = symbolic.derive(arm(np.pi / 2 + 4e-7, np.pi / 12 - 3e-7), simplify=False)
    assert off.M == exact.M and off.g == exact.g and off.C == exact.C
    raw = symbolic.derive(arm(np.pi / 2 + 4e-7, np.pi / 12 - 3e-7), simplify=False,
                          snap=False)
    assert raw.g != exact.g
    # Beyond the tolerance an angle is taken as given.
    far = symbolic.derive(arm(np.pi / 2 + 3e-6, np.pi / 12), simplify=False)
    assert far.g != exact.g
    assert symbolic.derive(arm(np.pi / 2 + 3e-6, np.pi / 12), simplify=False,
                           snap=1e-5).g == exact.g


def test_snap_joint_origin_rotations():
    from kinedyn.spatial import make_pose, rpy_to_matrix

    def arm(rpy):
        X = make_pose(rpy_to_matrix(np.array(rpy)), [0.1, 0.0, 0.2])
        joints = (kd.Joint("j1", "revolute", np.eye(4), [0, 0, 1]),
                  kd.Joint("j2", "revolute", X, [0, 1, 1e-9]))
        links = (kd.Link("a", 1.0, [0.1, 0, 0], np.diag([0.01, 0.02, 0.02])),
                 kd.Link("b", 1.5, [0, 0.1, 0], np.diag([0.03, 0.02, 0.02])))
        return kd.Robot("rpy", joints, links)

    exact = symbolic.derive(arm([np.pi / 2, -np.pi / 4, np.pi / 12]), simplify=False)
    near = symbolic.derive(arm([1.570796325, -0.7853981, 0.2617994]), simplify=False)
    assert near.M == exact.M and near.g == exact.g
    assert not any(c < 1e-6 for e in near.g for c in _float_coefficients(e))
    assert symbolic.derive(arm([1.570796325, -0.7853981, 0.2617994]), simplify=False,
                           snap=False).g != exact.g


@pytest.mark.parametrize("snap", ["yes", -1e-3, 0.5, float("nan"), None])
def test_snap_argument_errors(snap):
    with pytest.raises(kd.ArgumentError, match="snap"):
        symbolic.derive(kd.models.planar2r(), snap=snap)


# -- the symbolic modules import what they use at the top --------------------------------------
def test_no_function_level_imports_in_symbolic():
    """Imports inside functions only where they break a cycle or defer a heavy module:
    ``kinedyn.symbolic.__getattr__`` (sympy and symengine load on first use)."""
    import ast
    from pathlib import Path

    root = Path(symbolic.__file__).parent
    found = []
    for path in sorted(root.glob("*.py")):
        tree = ast.parse(path.read_text())
        for fn in ast.walk(tree):
            if isinstance(fn, (ast.FunctionDef, ast.AsyncFunctionDef)):
                for node in ast.walk(fn):
                    if isinstance(node, (ast.Import, ast.ImportFrom)):
                        found.append(f"{path.name}:{node.lineno} in {fn.name}")
    assert found == [f"__init__.py:{_getattr_import_line(root)} in __getattr__"], found


def _getattr_import_line(root) -> int:
    lines = (root / "__init__.py").read_text().splitlines()
    return next(i for i, line in enumerate(lines, 1) if line.strip() == "import importlib")
