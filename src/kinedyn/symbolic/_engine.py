"""The Euler-Lagrange derivation in polynomial normal form (symengine).

Every quantity is kept as an expanded polynomial in ``s_i = sin q_i``, ``c_i = cos q_i``
(revolute joints), ``q_i`` (prismatic joints), the joint rates and the robot's parameters.
Modulo the identities ``s_i^2 + c_i^2 = 1`` such a polynomial has a unique normal form: no
power of ``s_i`` above one (the ``s_i^2`` are Groebner leading terms and coprime). The
derivation never needs more than one reduction pass, because every quantity stays at most
quadratic in each ``(s_i, c_i)`` pair:

- link rotations and origins are multilinear in the pairs (one factor per joint);
- the centre-of-mass Jacobian is the derivative ``D_j p_ci`` with
  ``D_j = c_j d/ds_j - s_j d/dc_j`` (still multilinear);
- the angular-velocity Jacobian in link axes is built by back-rotation, multilinear too;
- ``M``, its derivatives and ``C`` are sums of products of two such factors.

Exact coefficients (integers, rationals, symbols) cancel exactly, so for a symbolic robot
the normal form *is* the mathematics; float coefficients leave round-off terms, which
:func:`prune` drops below a relative threshold. symengine does the algebra because it
expands and differentiates these polynomials one to two orders of magnitude faster than
sympy (measured in ``benchmarks/bench_symbolic.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
import symengine as se

from kinedyn.errors import ModelError

__all__ = ["Chain", "build"]

# Angles within this of a multiple of pi/12 are taken as that multiple, so that
# cos(pi/2) is exactly 0 (a float pi/2 gives 6e-17 and a spurious term).
_ANGLE_SNAP = 1e-12
# Matrix entries within this of 0 or +-1 are taken as exact.
_UNIT_SNAP = 1e-15
# Float terms smaller than this times the largest coefficient of the quantity are round-off.
PRUNE_RTOL = 1e-13


def _to_se(x: Any) -> se.Basic:
    """A robot value (float, int or sympy expression) as a symengine expression."""
    if isinstance(x, (int, np.integer)):
        return se.Integer(int(x))
    if isinstance(x, (float, np.floating)):
        x = float(x)
        if x == round(x) and abs(x) < 2 ** 52:
            return se.Integer(int(round(x)))
        for target in (1.0, -1.0, 0.5, -0.5):
            if abs(x - target) <= _UNIT_SNAP:
                return se.Rational(int(2 * target), 2)
        if abs(x) <= _UNIT_SNAP:
            return se.Integer(0)
        return se.RealDouble(x)
    try:
        return se.sympify(x)
    except Exception as exc:  # noqa: BLE001 - any conversion failure is a model error
        raise ModelError(f"cannot use {x!r} as a symbolic parameter ({exc})", None, x) from None


def _angle_se(x: Any) -> se.Basic:
    """An angle, snapped to k pi/12 when it is a float that close to one."""
    if isinstance(x, (float, np.floating, int, np.integer)):
        k = float(x) / (math.pi / 12.0)
        kr = round(k)
        if abs(k - kr) * (math.pi / 12.0) <= _ANGLE_SNAP:
            return se.Rational(int(kr), 12) * se.pi
    return _to_se(x)


expand = se.expand


@dataclass
class Chain:
    """The chain's kinematics and energies in normal form (symengine expressions).

    Attributes:
        n: number of joints.
        revolute: per joint, True for revolute.
        q, qd: the joint symbols ``q_i`` and ``qd_i``.
        s, c: per revolute joint the symbols standing for ``sin q_i``, ``cos q_i``
            (None for a prismatic joint).
        R, p: per link, rotation ``(3, 3)`` and origin ``(3,)`` of the link frame in the base.
        p_c: per link, the centre of mass in the base frame ``(3,)``.
        Jv: per link, the ``(3, n)`` Jacobian of ``p_c`` (base axes).
        Jw: per link, the ``(3, n)`` angular-velocity Jacobian in the link's own axes.
        M_link: per link, its ``(n, n)`` contribution to the mass matrix, which is
            ``M_trans[i] + M_rot[i]`` (translational ``m Jv^T Jv`` and rotational
            ``Jw^T I Jw`` parts).
        P_link: per link, its potential energy.
        M: ``(n, n)`` mass matrix; dM: ``dM[l]`` is ``dM/dq_l``.
        C: ``(n, n)`` Christoffel matrix; P: potential energy; g: ``(n,)`` gravity vector.
    """

    n: int
    revolute: list
    q: list
    qd: list
    s: list
    c: list
    R: list
    p: list
    p_c: list
    Jv: list
    Jw: list
    M_link: list
    M_trans: list
    M_rot: list
    M: list
    dM: list
    C: list
    P: se.Basic
    P_link: list
    g: list
    square_subs: dict = None  # type: ignore[assignment]  # s_i^k -> its normal form

    def D(self, e: se.Basic, j: int) -> se.Basic:
        """The partial derivative ``d e / d q_j`` of a normal-form expression."""
        if self.revolute[j]:
            return self.c[j] * e.diff(self.s[j]) - self.s[j] * e.diff(self.c[j])
        return e.diff(self.q[j])

    def reduce(self, e: se.Basic) -> se.Basic:
        """Expand ``e`` and bring it to normal form (``s_i^2 -> 1 - c_i^2``)."""
        e = se.expand(e)
        if self.square_subs:
            r = e.subs(self.square_subs)
            if r != e:
                e = se.expand(r)
        return e



def _terms(e) -> dict:
    return {1: e} if e.is_Number else dict(e.as_coefficients_dict())


def _is_float(coef) -> bool:
    return bool(getattr(coef, "is_Float", False))


def prune(exprs: list, rtol: float = PRUNE_RTOL) -> list:
    """Drop float terms below ``rtol`` times the largest coefficient in ``exprs``.

    Only float coefficients are ever dropped (exact ones cancel exactly); these are the
    round-off residues of cancellations such as ``0.1 c - 0.1 c`` computed in another order.
    """
    dicts = [_terms(e) for e in exprs]
    scale = 0.0
    for d in dicts:
        for coef in d.values():
            if isinstance(coef, int) or getattr(coef, "is_Number", False):
                scale = max(scale, abs(float(coef)))
    if scale == 0.0:
        return exprs
    thr = rtol * scale
    out = []
    for d, e in zip(dicts, exprs):
        if not any(_is_float(c) and abs(float(c)) < thr for c in d.values()):
            out.append(e)
            continue
        keep = [mono * coef for mono, coef in d.items()
                if not (_is_float(coef) and abs(float(coef)) < thr)]
        out.append(se.Add(*keep) if keep else se.Integer(0))
    return out


def _matvec(R, v):
    return [R[r][0] * v[0] + R[r][1] * v[1] + R[r][2] * v[2] for r in range(3)]


def _matmul(A, B):
    return [[A[r][0] * B[0][k] + A[r][1] * B[1][k] + A[r][2] * B[2][k] for k in range(3)]
            for r in range(3)]


def _local_transform(joint, qi, si, ci):
    """Rotation and translation of the link frame in its parent, as functions of q_i."""
    kind = joint.kind
    if joint.dh is not None:
        a, alpha, d, theta, convention = joint.dh
        a, d = _to_se(a), _to_se(d)
        alpha, theta = _angle_se(alpha), _angle_se(theta)
        ca, sa = se.cos(alpha), se.sin(alpha)
        if kind == "revolute":
            # cos(theta + q) = cos(theta) c - sin(theta) s, kept in the pair's normal form
            ct = expand(se.cos(theta) * ci - se.sin(theta) * si)
            st = expand(se.sin(theta) * ci + se.cos(theta) * si)
        else:
            ct, st = se.cos(theta), se.sin(theta)
            d = d + qi
        if convention == "standard":
            R = [[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [0, sa, ca]]
            p = [a * ct, a * st, d]
        elif convention == "modified":
            R = [[ct, -st, 0], [st * ca, ct * ca, -sa], [st * sa, ct * sa, ca]]
            p = [a, -d * sa, d * ca]
        else:
            raise ModelError(f"joint {joint.name!r}: unknown DH convention {convention!r}",
                             joint.name, convention)
        R = [[expand(se.sympify(x)) for x in row] for row in R]
        return R, [expand(se.sympify(x)) for x in p]
    O = [[_to_se(joint.origin[r, k]) for k in range(4)] for r in range(3)]
    RO = [row[:3] for row in O]
    pO = [row[3] for row in O]
    u = [_to_se(x) for x in joint.axis]
    if kind == "revolute":
        # Rodrigues about the unit axis u through the point r: R = I + s [u] + (1 - c) [u]^2,
        # p = (I - R) r.
        K = [[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]]
        K2 = _matmul(K, K)
        Rj = [[expand((1 if r == k else 0) + si * K[r][k] + (1 - ci) * K2[r][k])
               for k in range(3)] for r in range(3)]
        pt = [_to_se(x) for x in joint.point]
        Rp = _matvec(Rj, pt)
        pj = [expand(pt[r] - Rp[r]) for r in range(3)]
    else:
        Rj = [[se.Integer(1 if r == k else 0) for k in range(3)] for r in range(3)]
        pj = [u[r] * qi for r in range(3)]
    R = [[expand(x) for x in row] for row in _matmul(RO, Rj)]
    p = [expand(x) for x in (np.array(_matvec(RO, pj), dtype=object) + pO)]
    return R, p


def build(robot, qsyms, qdsyms) -> Chain:
    """Kinematics, Jacobians, M, C, P and g of ``robot`` in normal form."""
    n = robot.n
    revolute = [j.kind == "revolute" for j in robot.joints]
    q = [se.sympify(x) for x in qsyms]
    qd = [se.sympify(x) for x in qdsyms]
    s = [se.Symbol(f"_s{i + 1}") if revolute[i] else None for i in range(n)]
    c = [se.Symbol(f"_c{i + 1}") if revolute[i] else None for i in range(n)]
    # Degree 2 per pair is all the derivation produces (see the module docstring); the
    # higher powers are there in case a future step multiplies more.
    square_subs = {}
    for i in range(n):
        if revolute[i]:
            one_minus = 1 - c[i] ** 2
            square_subs[s[i] ** 2] = one_minus
            square_subs[s[i] ** 3] = s[i] * one_minus
            square_subs[s[i] ** 4] = one_minus ** 2
    chain = Chain(n, revolute, q, qd, s, c, [], [], [], [], [], [], [], [], [], [], [],
                  se.Integer(0), [], [])
    chain.square_subs = square_subs
    floats = True  # prune() only ever drops float terms; exact ones cancel by themselves
    red = chain.reduce

    R_prev = [[se.Integer(1 if r == k else 0) for k in range(3)] for r in range(3)]
    p_prev = [se.Integer(0)] * 3
    Rloc = []
    for i, joint in enumerate(robot.joints):
        Rl, pl = _local_transform(joint, q[i], s[i], c[i])
        Rloc.append(Rl)
        R_0i = [[expand(x) for x in row] for row in _matmul(R_prev, Rl)]
        p_0i = [expand(a + b) for a, b in zip(_matvec(R_prev, pl), p_prev)]
        chain.R.append(R_0i)
        chain.p.append(p_0i)
        R_prev, p_prev = R_0i, p_0i

    zero = se.Integer(0)
    Wprev: list = []
    gvec = [_to_se(x) for x in robot.gravity]
    for i, link in enumerate(robot.links):
        com = [_to_se(x) for x in link.com]
        p_c = [expand(a + b) for a, b in zip(_matvec(chain.R[i], com), chain.p[i])]
        chain.p_c.append(p_c)
        Jv = [[chain.D(p_c[r], j) if j <= i else zero for j in range(n)] for r in range(3)]
        Jv = [[expand(x) for x in row] for row in Jv]
        chain.Jv.append(Jv)
        # Angular-velocity columns of the joints up to i, in link i's axes: those of link
        # i-1 rotated back by R_loc^T, plus this joint's own axis.
        RlT = [[Rloc[i][k][r] for k in range(3)] for r in range(3)]
        W = [[expand(x) for x in _matvec(RlT, col)] for col in Wprev]
        if revolute[i]:
            W.append([_to_se(x) for x in robot.joints[i].axis])
        else:
            W.append([zero, zero, zero])
        Wprev = W
        Jw = [[W[j][r] if j <= i else zero for j in range(n)] for r in range(3)]
        chain.Jw.append(Jw)
        m = _to_se(link.mass)
        I = [[_to_se(link.inertia[r, k]) for k in range(3)] for r in range(3)]
        Mt = [[zero] * n for _ in range(n)]
        Mr = [[zero] * n for _ in range(n)]
        for j in range(i + 1):
            IW = _matvec(I, W[j])
            for k in range(j, i + 1):
                Mt[j][k] = red(m * (Jv[0][j] * Jv[0][k] + Jv[1][j] * Jv[1][k]
                                    + Jv[2][j] * Jv[2][k]))
                Mr[j][k] = red(W[k][0] * IW[0] + W[k][1] * IW[1] + W[k][2] * IW[2])
        for A in (Mt, Mr):
            upper = [A[j][k] for j in range(n) for k in range(j, n)]
            if floats:
                upper = prune(upper)
            it = iter(upper)
            for j in range(n):
                for k in range(j, n):
                    A[j][k] = next(it)
                    A[k][j] = A[j][k]
        chain.M_trans.append(Mt)
        chain.M_rot.append(Mr)
        chain.M_link.append([[expand(Mt[j][k] + Mr[j][k]) for k in range(n)] for j in range(n)])
        Pi = expand(-m * (gvec[0] * p_c[0] + gvec[1] * p_c[1] + gvec[2] * p_c[2]))
        chain.P_link.append(Pi)

    M = [[expand(se.Add(*[chain.M_link[i][j][k] for i in range(n)])) for k in range(n)]
         for j in range(n)]
    if floats:
        flat = prune([M[j][k] for j in range(n) for k in range(n)])
        M = [flat[j * n:(j + 1) * n] for j in range(n)]
    chain.M = M
    chain.P = expand(se.Add(*chain.P_link))
    # dM[l][j][k] = dM_jk / dq_l, upper triangle computed, mirrored.
    dM = []
    for l in range(n):
        D = [[zero] * n for _ in range(n)]
        for j in range(n):
            for k in range(j, n):
                D[j][k] = red(chain.D(M[j][k], l))
                D[k][j] = D[j][k]
        dM.append(D)
    chain.dM = dM
    C = [[red(se.Add(*[(dM[i][k][j] + dM[j][k][i] - dM[k][i][j]) * qd[i] for i in range(n)])
              / 2) for j in range(n)] for k in range(n)]
    g = [red(chain.D(chain.P, k)) for k in range(n)]
    if floats:
        flatC = prune([x for row in C for x in row])
        C = [flatC[k * n:(k + 1) * n] for k in range(n)]
        g = prune(g)
    chain.C = C
    chain.g = g
    return chain
