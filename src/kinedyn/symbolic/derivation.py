"""``derive(robot)``: the Euler-Lagrange model in closed form, as :class:`SymbolicDynamics`.

The course's derivation, step by step, for any serial chain (revolute and prismatic joints):

1. link frames ``X_{B,i}(q)`` (DH rows used directly when the robot came from them, so the
   trigonometry is that of the textbook), centres of mass ``p_ci`` in the base frame;
2. velocities through Jacobians: ``v_ci = Jv_i(q) q̇`` with ``Jv_i = ∂p_ci/∂q``, and the
   angular velocity ``ω_i = Jw_i(q) q̇`` in link ``i``'s axes;
3. kinetic energy ``K_i = ½ m_i v_ciᵀ v_ci + ½ ω_iᵀ I_ci ω_i``, ``K = Σ K_i = ½ q̇ᵀ M q̇``;
   potential energy ``P = -Σ m_i gᵀ p_ci``; Lagrangian ``L = K - P``;
4. ``M(q)`` from K, the Christoffel matrix
   ``C_kj = Σ_i ½ (∂M_kj/∂q_i + ∂M_ki/∂q_j - ∂M_ij/∂q_k) q̇_i`` and ``g = ∂P/∂q``.

The algebra runs in :mod:`kinedyn.symbolic._engine` (symengine, polynomial normal form in
``sin q_i, cos q_i``), then the results become sympy expressions in the joint symbols.
"""
from __future__ import annotations

import time
from dataclasses import dataclass, field
from functools import cached_property
from typing import Any, Mapping

import numpy as np
import sympy as sp
import symengine as se

from kinedyn.errors import ArgumentError, ModelError
from kinedyn.model.robot import Robot
from kinedyn.models import load
from kinedyn.symbolic import _engine
from kinedyn.symbolic._convert import Converter
from kinedyn.symbolic._cse import build_cse, normalize_which
from kinedyn.symbolic._latex import course_array, course_matrix, latex_lines, symbol_names
from kinedyn.symbolic._simplify import BOUNDED_OPS, READABLE_OPS, SMALL_CHAIN_OPS, textbook
from kinedyn.symbolic.numeric import build_numeric

__all__ = ["derive", "SymbolicDynamics", "DerivationSteps", "FULL_MATRICES_MAX_N", "SNAP_TOL"]

SNAP_TOL = _engine.SNAP_TOL

# Chains of up to this many joints print M, C, g in full by default; longer ones as
# common subexpressions (their expanded matrices run to megabytes of LaTeX).
FULL_MATRICES_MAX_N = 3


@dataclass(eq=False)
class DerivationSteps:
    """The intermediate results of a derivation, per link ``i`` (lists of length ``n``).

    Attributes:
        p_c: ``(3, 1)`` centre of mass of link i in the base frame [m].
        Jv: ``(3, n)`` its Jacobian ``∂p_ci/∂q``; v_c: ``(3, 1)`` its velocity ``Jv q̇``.
        Jw: ``(3, n)`` angular-velocity Jacobian in link i's axes; w: ``(3, 1)`` ``Jw q̇``.
        K_trans, K_rot: ``½ m v_cᵀ v_c`` and ``½ ωᵀ I_c ω``; K_link: their sum.
        P_link: potential energy of link i.
    """

    p_c: list
    Jv: list
    v_c: list
    Jw: list
    w: list
    K_trans: list
    K_rot: list
    K_link: list
    P_link: list


@dataclass(eq=False)
class SymbolicDynamics:
    """The closed-form model ``M(q) q̈ + C(q, q̇) q̇ + g(q) = τ`` of a robot.

    Attributes:
        robot_name: the robot's name. n: number of joints.
        q, qd: the joint symbols ``q1..qn`` and rate symbols ``qd1..qdn`` (plain sympy
            symbols, so ``sympy.Symbol("q1")`` is ``q[0]``).
        parameters: the robot's own symbols (sorted by name; empty for a numeric robot).
        M: ``(n, n)`` sympy matrix; C: ``(n, n)`` Christoffel matrix; g: ``(n, 1)``.
        christoffel: ``(n, n, n)`` Christoffel symbols ``c_ijk``, ``C_kj = Σ_i c_ijk q̇_i``
            (a property, computed on first access).
        K, P, L: kinetic and potential energy, Lagrangian ``K - P``.
        simplified: whether the textbook simplification ran (see :func:`derive`).
        timings: seconds spent per phase (``"derivation"``, ``"conversion"``,
            ``"simplification"``, ``"total"``).
    """

    robot_name: str
    n: int
    q: tuple
    qd: tuple
    parameters: tuple
    M: sp.ImmutableMatrix
    C: sp.ImmutableMatrix
    g: sp.ImmutableMatrix
    K: sp.Expr
    P: sp.Expr
    L: sp.Expr
    simplified: bool
    timings: dict
    _chain: Any = field(repr=False)
    _convert: Any = field(repr=False)
    _tidy: Any = field(repr=False)

    def __post_init__(self):
        # M, C and g print (sympy's latex(), Jupyter) in the symbols of latex(): \ell_{c1}
        names = symbol_names(self)
        self.M, self.C, self.g = (course_matrix(A, names) for A in (self.M, self.C, self.g))

    # -- derived views ---------------------------------------------------------------------
    @cached_property
    def steps(self) -> DerivationSteps:
        """The intermediate steps (computed on first access)."""
        ch, cv, tidy, n = self._chain, self._convert, self._tidy, self.n
        p_c, Jv, v_c, Jw, w, Kt, Kr, Kl = [], [], [], [], [], [], [], []
        for i in range(n):
            p_c.append(sp.Matrix([tidy(cv(x)) for x in ch.p_c[i]]))
            J = sp.Matrix(3, n, lambda r, k: tidy(cv(ch.Jv[i][r][k])))
            Jv.append(J)
            v_c.append(sp.Matrix([tidy(cv(se.expand(sum((ch.Jv[i][r][k] * ch.qd[k]
                                                         for k in range(n)), se.Integer(0)))))
                                  for r in range(3)]))
            W = sp.Matrix(3, n, lambda r, k: tidy(cv(ch.Jw[i][r][k])))
            Jw.append(W)
            w.append(sp.Matrix([tidy(cv(se.expand(sum((ch.Jw[i][r][k] * ch.qd[k]
                                                       for k in range(n)), se.Integer(0)))))
                                for r in range(3)]))
            kt = _quadratic(ch.M_trans[i], ch.qd)
            kr = _quadratic(ch.M_rot[i], ch.qd)
            Kt.append(tidy(cv(kt)))
            Kr.append(tidy(cv(kr)))
            Kl.append(tidy(cv(se.expand(kt + kr))))
        P_link = [tidy(cv(x)) for x in ch.P_link]
        return DerivationSteps(p_c, Jv, v_c, Jw, w, Kt, Kr, Kl, P_link)

    @cached_property
    def christoffel(self) -> sp.ImmutableDenseNDimArray:
        """The Christoffel symbols of M, ``(n, n, n)`` indexed ``[i, j, k]`` (computed on
        first access, then cached).

        ``c_ijk = ½ (∂M_kj/∂q_i + ∂M_ki/∂q_j - ∂M_ij/∂q_k)``, SPEC.md's convention, in which
        ``C_kj = Σ_i c_ijk q̇_i`` is :attr:`C` (so ``c[i, j, k]`` is the coefficient of
        ``q̇_i`` in ``C[k, j]``), and ``c_ijk = c_jik``. Functions of q and the parameters
        only, in the normal form of M and simplified like C. A
        ``sympy.ImmutableDenseNDimArray`` whose LaTeX (sympy's ``latex()``, Jupyter) uses the
        symbols of :meth:`latex` (``\\ell_{c1}``).

        >>> import kinedyn as kd
        >>> dyn = kd.symbolic.derive(kd.models.planar2r(symbolic=True))
        >>> dyn.christoffel[0, 1, 0]   # c_121 = -h, in SPEC.md's h = m2 l1 lc2 sin q2
        -l1*lc2*m2*sin(q2)
        """
        ch, cv, tidy, n = self._chain, self._convert, self._tidy, self.n
        dM, red = ch.dM, ch.reduce
        # dM[l][a][b] = dM_ab/dq_l; the symbols are symmetric in (i, j): compute i <= j.
        idx = [(i, j, k) for i in range(n) for j in range(i, n) for k in range(n)]
        raw = _engine.prune([red((dM[i][k][j] + dM[j][k][i] - dM[k][i][j]) / 2)
                             for i, j, k in idx])
        half = {key: tidy(cv(e), se.count_ops(e)) for key, e in zip(idx, raw)}
        flat = [half[(min(i, j), max(i, j), k)] for i in range(n) for j in range(n)
                for k in range(n)]
        return course_array(flat, (n, n, n), symbol_names(self))

    def count_ops(self) -> dict:
        """Expression sizes (sympy ``count_ops``) of M, C, g, K and P."""
        cached = self.__dict__.get("_ops")
        if cached is None:
            ops = lambda m: int(sum(sp.count_ops(x) for x in m))  # noqa: E731
            cached = {"M": ops(self.M), "C": ops(self.C), "g": ops(self.g),
                      "K": ops([self.K]), "P": ops([self.P])}
            self.__dict__["_ops"] = cached
        return dict(cached)

    def tau(self, qdd=None) -> sp.ImmutableMatrix:
        """``M q̈ + C q̇ + g`` ``(n, 1)``; ``qdd`` defaults to the symbols ``qdd1..qddn``."""
        if qdd is None:
            qdd = [sp.Symbol(f"qdd{i + 1}") for i in range(self.n)]
        qdd = sp.Matrix(list(qdd))
        if qdd.shape != (self.n, 1):
            raise ModelError(f"tau: qdd must have {self.n} entries, given {qdd.shape[0]}",
                             "qdd", qdd)
        return sp.ImmutableMatrix(self.M * qdd + self.C * sp.Matrix(self.qd) + self.g)

    def cse(self, *, which=("M", "C", "g")):
        """M, C and g as common subexpressions (cached per ``which``).

        Args:
            which: the matrices to include, a subset of ``("M", "C", "g")`` (or one name);
                the subexpressions are shared among them.

        Returns:
            :class:`~kinedyn.symbolic.CSEForm` with ``replacements`` ``[(x_k, expr)]``
            (evaluate in order), the matrices ``M``, ``C``, ``g`` in the ``x_k``, and
            ``count_ops()`` of the whole form. Substituted back
            (``form.substitute(form.M)``) they are the expanded normal forms of M, C, g.

        Raises:
            ModelError: ``which`` names something else, is empty or repeats a matrix.
        """
        key = normalize_which(which)
        cache = self.__dict__.setdefault("_cse_forms", {})
        form = cache.get(key)
        if form is None:
            form = cache[key] = build_cse(self, key)
        return form

    def _form(self, cse):
        """The CSE form to print with, or None: ``cse=None`` means for ``n > 3``."""
        if cse is None:
            cse = self.n > FULL_MATRICES_MAX_N
        return self.cse() if cse else None

    # -- output ----------------------------------------------------------------------------
    def latex(self, steps: bool = False, cse: bool | None = None) -> str:
        """A LaTeX fragment (amsmath ``align*``) with K, P, M, C and g (and the steps).

        ``cse``: write M, C and g in common subexpressions ``x_{k}`` (listed first, see
        :meth:`cse`); ``None`` (default) does so for chains of more than 3 joints, whose
        expanded matrices run to megabytes, and prints the full matrices otherwise.
        """
        body = " \\\\\n".join(latex_lines(self, steps, self._form(cse)))
        return (f"% Euler-Lagrange model of {self.robot_name} (kinedyn.symbolic)\n"
                f"\\begin{{align*}}\n{body}\n\\end{{align*}}\n")

    def text(self, steps: bool = False, cse: bool | None = None) -> str:
        """Plain text (sympy's ``sstr``), one ``name = expression`` line each, for terminals.

        ``cse`` as in :meth:`latex`: for chains of more than 3 joints (by default) the
        subexpressions ``x_k = ...`` come first and M, C, g are written in them.
        """
        form = self._form(cse)
        out = [f"# Euler-Lagrange model of {self.robot_name}: M(q) qdd + C(q, qd) qd + g(q) = tau"]
        if steps:
            st = self.steps
            for i in range(self.n):
                k = i + 1
                out.append(f"p_c{k} = {sp.sstr(list(st.p_c[i]))}")
                out.append(f"v_c{k} = {sp.sstr(list(st.v_c[i]))}")
                out.append(f"w_{k} = {sp.sstr(list(st.w[i]))}")
                out.append(f"K_{k} = {sp.sstr(st.K_trans[i])} + {sp.sstr(st.K_rot[i])}")
                out.append(f"P_{k} = {sp.sstr(st.P_link[i])}")
        if form is None:
            out.append(f"K = {sp.sstr(self.K)}")
            M, C, g = self.M, self.C, self.g
        else:
            out.append("K = qd^T M(q) qd / 2")
            M, C, g = form.M, form.C, form.g
        out.append(f"P = {sp.sstr(self.P)}")
        if form is not None:
            out.append(f"# {len(form.replacements)} common subexpressions, evaluated in order")
            out += [f"{x} = {sp.sstr(e)}" for x, e in form.replacements]
        for j in range(self.n):
            for k in range(j, self.n):
                out.append(f"M[{j + 1},{k + 1}] = {sp.sstr(M[j, k])}")
        for j in range(self.n):
            for k in range(self.n):
                if C[j, k] != 0:
                    out.append(f"C[{j + 1},{k + 1}] = {sp.sstr(C[j, k])}")
        for j in range(self.n):
            out.append(f"g[{j + 1}] = {sp.sstr(g[j])}")
        return "\n".join(out) + "\n"

    def pretty(self, steps: bool = False, cse: bool | None = None) -> str:
        """Same as :meth:`text` (what ``kinedyn derive`` prints without ``--latex``)."""
        return self.text(steps, cse)

    def _repr_latex_(self) -> str:
        return ("$\\displaystyle \\begin{aligned}"
                + " \\\\ ".join(latex_lines(self, False, self._form(None)))
                + "\\end{aligned}$")

    def __repr__(self) -> str:
        return (f"SymbolicDynamics({self.robot_name!r}, n={self.n}, "
                f"parameters={[str(p) for p in self.parameters]}, ops={self.count_ops()})")

    def to_numeric(self, values: Mapping | None = None, *, backend: str = "auto"):
        """Generated code that evaluates M, C and g over batches.

        Args:
            values: numbers for the parameter symbols (keys: symbols or their names), all
                of them, baked into the code. ``None`` (default) for a model in parameter
                symbols leaves them free: the result is then a
                :class:`~kinedyn.symbolic.numeric.ParametricDynamics`, whose methods take
                every parameter as a keyword argument (``fast.mass_matrix(q, l1=0.26,
                ...)``; numbers or arrays broadcasting with the batch), so one compilation
                serves every set of values. For a built-in factory's symbols,
                ``kd.models.parameters(name)`` gives its default numbers (drop its
                ``symbolic`` flag).
            backend: ``"numba"`` (compiled kernels on the library's call path, fastest
                once compiled), ``"numpy"`` (vectorized numpy, no compilation) or
                ``"auto"`` (numba unless the expressions are too big to compile quickly).

        Returns:
            :class:`~kinedyn.symbolic.numeric.NumericDynamics` with ``mass_matrix(q)``,
            ``coriolis_matrix(q, qd)``, ``gravity_vector(q)``.

        Raises:
            ModelError: ``values`` misses a parameter, names an unknown one, holds a value
                that is not a finite number, or is given for a model without parameters;
                an unknown ``backend``.
        """
        return build_numeric(self, values, backend)


def _quadratic(A, qd):
    n = len(qd)
    terms = [A[j][k] * qd[j] * qd[k] * (1 if j == k else 2) for j in range(n)
             for k in range(j, n) if A[j][k] != 0]
    return se.expand(se.Add(*terms) / 2) if terms else se.Integer(0)


def _joint_symbols(n: int, robot_symbols) -> tuple[tuple, tuple]:
    taken = {str(s) for s in robot_symbols}
    q = tuple(sp.Symbol(f"q{i + 1}") for i in range(n))
    qd = tuple(sp.Symbol(f"qd{i + 1}") for i in range(n))
    clash = sorted(taken & {str(s) for s in q + qd}
                   | {t for t in taken if t.startswith(("_s", "_c"))})
    if clash:
        raise ModelError(f"robot parameter symbols {clash} clash with the joint symbols "
                         "q1..qn, qd1..qdn (rename them)", clash[0], clash)
    return q, qd


def _robot_symbols(robot) -> set:
    syms: set = set()

    def add(v):
        arr = v if isinstance(v, np.ndarray) else np.asarray(v, dtype=object)
        for x in arr.flat:
            if isinstance(x, sp.Basic):
                syms.update(x.free_symbols)

    for j in robot.joints:
        for v in (j.origin, j.axis, j.point):
            add(v)
        if j.dh is not None:
            for v in j.dh[:4]:
                add(v)
    for l in robot.links:
        add(l.mass)
        add(l.com)
        add(l.inertia)
    add(robot.gravity)
    return syms


def snap_tolerance(snap) -> float:
    """The snapping tolerance [rad] of ``snap=``: ``True`` is :data:`SNAP_TOL`, ``False``
    is 0 (only exact floats such as ``cos(pi/2)`` are made exact), a number is itself."""
    if snap is True or snap is False:
        return SNAP_TOL if snap else 0.0
    try:
        tol = float(snap)
    except (TypeError, ValueError):
        tol = float("nan")
    if isinstance(snap, (str, bytes)) or not 0.0 <= tol < 0.1:
        raise ArgumentError("snap", snap, "expected True, False or a tolerance in [0, 0.1) "
                            f"rad, given {snap!r}")
    return tol


def _as_robot(robot, caller: str) -> Robot:
    """``robot`` itself, or the built-in model of that name; ModelError otherwise."""
    if isinstance(robot, str):
        robot = load(robot)
    if not isinstance(robot, Robot):
        raise ModelError(f"{caller}: expected a kinedyn Robot or a model name, given "
                         f"{type(robot).__name__}", None, robot)
    return robot


def converter(robot_symbols, chain, q, qd=()) -> Converter:
    """The converter from the engine's symengine atoms to sympy: ``_s1 -> sin(q1)``, the
    joint and rate symbols, and the robot's own symbols with their assumptions."""
    bases = {}
    for i in range(chain.n):
        bases[chain.q[i]] = q[i]
        if qd:
            bases[chain.qd[i]] = qd[i]
        if chain.revolute[i]:
            bases[chain.s[i]] = sp.sin(q[i])
            bases[chain.c[i]] = sp.cos(q[i])
    for s_ in robot_symbols:
        bases[se.Symbol(str(s_))] = s_
    # Parameter symbols carry sympy assumptions (positive=True, ...) that symengine drops.
    by_name = {sp.Symbol(str(s_)): s_ for s_ in robot_symbols if sp.Symbol(str(s_)) != s_}
    # What the fast path cannot take (sqrt(a) of a symbolic length, ...) goes through sympy,
    # and needs every atom mapped too, not only the renamed parameters (else _c1 is left).
    fallback = {k._sympy_(): v for k, v in bases.items()}
    fallback.update(by_name)
    return Converter(bases, fallback)


def derive(robot, *, simplify: bool = True, snap: bool | float = True) -> SymbolicDynamics:
    """The closed-form Euler-Lagrange model of ``robot``.

    Args:
        robot: a :class:`~kinedyn.Robot` (or a built-in model's name, see
            :func:`kinedyn.models.names`), numeric or with sympy parameters (for instance
            ``kd.models.planar2r(symbolic=True)``, in ``l1 l2 lc1 lc2 m1 m2 I1 I2 g0``).
            Numbers enter as they are: floats stay floats, except that values within 1e-15
            of 0, ±1/2 or ±1 and angles within 1e-12 of a multiple of π/12 always become
            exact (so ``cos(π/2)`` is 0, not 6e-17), and what ``snap`` makes exact.
        simplify: textbook forms. Every result is already in a normal form with all
            ``sin² + cos² = 1`` reduced; with ``simplify=True`` angle sums are folded
            (``cos(q1 + q2)``) and coefficients collected, on the entries of at most
            ``SMALL_CHAIN_OPS`` (chains of up to 3 joints) or ``BOUNDED_OPS`` operations
            (longer chains; ``READABLE_OPS`` for the entries of M and g and for P, the
            ones people read), so the cost stays bounded.
        snap: undo the rounding of angles in robot descriptions (URDFs write π/2 as
            ``1.570796325``, whose cosine 1.8e-9 leaves terms such as
            ``-2.1e-10*sin(q2)`` in UR5's g). With ``True`` (default) the tolerance is
            :data:`SNAP_TOL` = 1e-6 rad: DH ``alpha`` and ``theta`` and the roll, pitch and
            yaw of joint origins within it of a multiple of π/12 become that multiple;
            failing that (a rotation near pitch ±π/2), each rotation-matrix entry within it
            of 0, ±1/2, ±√2/2, ±√3/2 or ±1 becomes that value, and so do the entries of a
            joint axis when all three snap to a unit vector. A number is used as the
            tolerance [rad]; ``False`` keeps every other float as it is.

    Returns:
        :class:`SymbolicDynamics`.

    Raises:
        ModelError: ``robot`` is not a Robot or a built-in name, or its symbols clash with
            the joint symbols. ArgumentError: a bad ``snap``.

    >>> import kinedyn as kd
    >>> dyn = kd.symbolic.derive(kd.models.planar2r(symbolic=True))
    >>> dyn.g[1]
    g0*lc2*m2*cos(q1 + q2)
    """
    robot = _as_robot(robot, "derive")
    tol = snap_tolerance(snap)
    t0 = time.perf_counter()
    rsyms = _robot_symbols(robot)
    q, qd = _joint_symbols(robot.n, rsyms)
    chain = _engine.build(robot, q, qd, tol)
    t1 = time.perf_counter()
    convert = converter(rsyms, chain, q, qd)

    n = robot.n
    sizes = {"M": [[se.count_ops(x) for x in row] for row in chain.M],
             "C": [[se.count_ops(x) for x in row] for row in chain.C],
             "g": [se.count_ops(x) for x in chain.g]}
    M = [[convert(chain.M[j][k]) if k >= j else None for k in range(n)] for j in range(n)]
    C = [[convert(x) for x in row] for row in chain.C]
    g = [convert(x) for x in chain.g]
    K_se = _quadratic(chain.M, chain.qd)
    K = convert(K_se)
    P = convert(chain.P)
    t2 = time.perf_counter()

    masses = sorted({s for l in robot.links for s in _free(l.mass)}, key=str)
    small = n <= 3

    def tidy(e, ops=None, readable=False):
        if not simplify:
            return e
        limit = SMALL_CHAIN_OPS if small else BOUNDED_OPS
        if readable:
            limit = max(limit, READABLE_OPS)
        if ops is None:
            ops = sp.count_ops(e) if _small_tree(e, 4 * limit) else limit + 1
        return textbook(e, masses, qd) if ops <= limit else e

    M = [[tidy(M[j][k], sizes["M"][j][k], True) if k >= j else None for k in range(n)]
         for j in range(n)]
    M = sp.ImmutableMatrix(n, n, lambda j, k: M[j][k] if k >= j else M[k][j])
    C = sp.ImmutableMatrix(n, n, lambda j, k: tidy(C[j][k], sizes["C"][j][k]))
    g = sp.ImmutableMatrix(n, 1, lambda j, _: tidy(g[j], sizes["g"][j], True))
    K, P = tidy(K, se.count_ops(K_se)), tidy(P, se.count_ops(chain.P), True)
    L = K - P
    t3 = time.perf_counter()
    timings = {"derivation": t1 - t0, "conversion": t2 - t1, "simplification": t3 - t2,
               "total": t3 - t0}
    params = tuple(sorted(rsyms, key=str))
    return SymbolicDynamics(robot.name, n, q, qd, params, M, C, g, K, P, L, simplify,
                            timings, chain, convert, tidy)


def _small_tree(e, limit: int = 4 * BOUNDED_OPS) -> bool:
    """Whether ``e`` has at most ``limit`` nodes (without walking a huge tree)."""
    for k, _ in enumerate(sp.preorder_traversal(e)):
        if k > limit:
            return False
    return True


def _free(v) -> set:
    return set(v.free_symbols) if isinstance(v, sp.Basic) else set()
