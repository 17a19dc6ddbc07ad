"""Exact regrouping formulas for robots with sympy parameters (see
:func:`kinedyn.identification.base.exact_regrouping`)."""
from __future__ import annotations

import numpy as np

from kinedyn import symbolic
from kinedyn.errors import ModelError
from kinedyn.model.robot import Link


def _generic(robot, sp):
    """The robot with every link's inertial data replaced by generic symbols, and the
    substitution that turns them into the standard parameters ``θ`` (per link
    ``m, h = m c, I_O``): ``c = h / m``, ``I_c = I_O − (h·h 1 − h hᵀ) / m``."""
    links, theta, subs = [], [], {}
    for i, link in enumerate(robot.links):
        m = sp.Symbol(f"gm{i}_")
        c = sp.symbols(f"gx{i}_ gy{i}_ gz{i}_")
        ic = sp.symbols(f"gIxx{i}_ gIxy{i}_ gIyy{i}_ gIxz{i}_ gIyz{i}_ gIzz{i}_")
        h = sp.symbols(f"gh{i}x_ gh{i}y_ gh{i}z_")
        io = sp.symbols(f"gO{i}xx_ gO{i}xy_ gO{i}yy_ gO{i}xz_ gO{i}yz_ gO{i}zz_")
        xx, xy, yy, xz, yz, zz = ic
        I_c = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]], dtype=object)
        links.append(Link(link.name, m, np.array(c, dtype=object), I_c))
        theta += [m, *h, *io]
        hh = sum(x * x for x in h)
        O = {(0, 0): io[0], (0, 1): io[1], (1, 1): io[2], (0, 2): io[3], (1, 2): io[4],
             (2, 2): io[5]}
        for k, (a, b) in enumerate(((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))):
            subs[ic[k]] = O[(a, b)] - ((hh if a == b else 0) - h[a] * h[b]) / m
        for k in range(3):
            subs[c[k]] = h[k] / m
    return robot.replace(links=tuple(links)), theta, subs


def _rational_points(n, count, sp, rng):
    """Configurations with rational sines and cosines (``t = tan(q/2)`` rational) and
    small rational rates."""
    pts = []
    for _ in range(count):
        ts = [sp.Rational(int(rng.integers(-9, 10)), int(rng.integers(1, 10))) for _ in range(n)]
        sc = [(2 * t / (1 + t * t), (1 - t * t) / (1 + t * t)) for t in ts]
        qd = [sp.Rational(int(rng.integers(-5, 6)), int(rng.integers(1, 4))) for _ in range(n)]
        qdd = [sp.Rational(int(rng.integers(-5, 6)), int(rng.integers(1, 4)))
               for _ in range(n)]
        pts.append((sc, qd, qdd))
    return pts


def stacked_regressor(robot, points):
    """``(Y, Yn)``: the exact regressor of ``robot``'s symbolic ``τ = M q̈ + C q̇ + g`` at
    ``max(points, 12)`` rational configurations, as a sympy matrix ``(rows, 10 n)`` in the
    geometric symbols, and its numeric twin (the geometry at generic values) for choosing
    columns (:func:`kinedyn.identification.base._select`) and rows."""
    import sympy as sp

    if not robot.is_symbolic:
        raise ModelError(f"robot {robot.name!r} has numeric parameters; exact regrouping "
                         "needs sympy ones (e.g. kd.models.planar2r(symbolic=True))",
                         robot.name)
    n = robot.n
    gen, theta, subs = _generic(robot, sp)
    dyn = symbolic.derive(gen, simplify=False)
    q, qd = dyn.q, dyn.qd
    rng = np.random.default_rng(0)
    rows = []
    # At least as many equations as parameters, so that every column is tested.
    count = max(int(points), 12)
    for sc, v, a in _rational_points(n, count, sp, rng):
        trig = {}
        for i in range(n):
            trig[sp.sin(q[i])], trig[sp.cos(q[i])] = sc[i]
        vel = dict(zip(qd, v))
        tau = dyn.M * sp.Matrix(a) + dyn.C * sp.Matrix(v) + dyn.g
        for i in range(n):
            e = sp.expand_trig(tau[i]).xreplace(trig).xreplace(vel)
            e = sp.expand(sp.cancel(sp.expand(e.xreplace(subs))))
            rows.append([e.coeff(t) for t in theta])
    Y = sp.Matrix(rows)
    # Numeric twin of Y (geometry at generic values) to choose columns and rows.
    geometry = sorted(Y.free_symbols, key=lambda s: s.name)
    values = dict(zip(geometry, rng.uniform(0.5, 1.5, len(geometry))))
    Yn = np.array(Y.xreplace({k: sp.Float(v) for k, v in values.items()}), dtype=float)
    return Y, Yn


def regrouping(robot, Y, Yn, independent):
    """``β_k`` (sympy expressions in ``robot``'s symbols) of the base columns
    ``independent`` of the stacked regressor ``(Y, Yn)`` of :func:`stacked_regressor`:
    ``Y_I K = Y_D`` solved exactly, ``β = θ_I + K θ_D``."""
    import scipy.linalg
    import sympy as sp

    n = robot.n
    independent = np.asarray(independent)
    dependent = np.setdiff1d(np.arange(10 * n), independent)
    _, _, piv = scipy.linalg.qr(Yn[:, independent].T, pivoting=True)
    sel = sorted(piv[:len(independent)])
    from sympy.polys.matrices import DomainMatrix

    # Exact linear algebra over the field of rational functions of the geometry: sympy's
    # expression-level LU would expand and cancel at every step.
    dI = DomainMatrix.from_Matrix(Y.extract(list(range(Y.rows)), list(independent)))
    dD = DomainMatrix.from_Matrix(Y.extract(list(range(Y.rows)), list(dependent)))
    dI, dD = dI.unify(dD)
    dI, dD = dI.to_field(), dD.to_field()
    dK = dI.extract(sel, list(range(len(independent)))).lu_solve(
        dD.extract(sel, list(range(len(dependent)))))
    Kmat = dK.to_Matrix()
    if not (dI * dK - dD).is_zero_matrix:
        raise ModelError(f"robot {robot.name!r}: the exact regrouping does not hold on every "
                         "sample (the numeric base parameters disagree with the symbolic "
                         "model)", robot.name)
    th = robot.inertial_parameters()
    out = []
    for k, j in enumerate(independent):
        b = th[j] + sum(Kmat[k, l] * th[d] for l, d in enumerate(dependent))
        out.append(sp.expand(b))
    return out
