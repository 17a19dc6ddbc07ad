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
:func:`prune` drops below a relative threshold. Angles that robot descriptions round
(``rpy="1.570796325"``) are snapped to the exact multiple of pi/12 first (within
:data:`SNAP_TOL`), so their cosines of 1e-9 never enter as terms. symengine does the
algebra because it expands and differentiates these polynomials one to two orders of
magnitude faster than sympy (measured in ``benchmarks/bench_symbolic.py``).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import symengine as se

from kinedyn.errors import ModelError
from kinedyn.spatial import matrix_to_rpy

__all__ = ["Chain", "Kinematics", "build", "kinematics", "tool_transform", "prune", "SNAP_TOL"]

# Angles within this of a multiple of pi/12 are always taken as that multiple, so that
# cos(pi/2) is exactly 0 (a float pi/2 gives 6e-17 and a spurious term).
_ANGLE_EXACT = 1e-12
# Numbers within this of 0, +-1/2 or +-1 are always taken as exact.
_UNIT_SNAP = 1e-15
# With snapping on (derive(..., snap=True), the default), the tolerance [rad] for angles
# (DH alpha and theta, the rpy of joint origins and of the tool) and, for rotation-matrix
# entries, the distance to 0, +-1/2, +-sqrt(2)/2, +-sqrt(3)/2 and +-1. URDFs write pi/2 as
# 1.570796325 (3e-9 off) or 1.5708 (4e-6 off: not snapped, as a deliberate angle could be).
SNAP_TOL = 1e-6
# Float terms smaller than this times the largest coefficient of the quantity are round-off.
PRUNE_RTOL = 1e-13

# The cosines of multiples of pi/6 and pi/4, float and exact.
_EXACT_ENTRIES = [(0.0, se.Integer(0)), (0.5, se.Rational(1, 2)),
                  (math.sqrt(2) / 2, se.sqrt(2) / 2), (math.sqrt(3) / 2, se.sqrt(3) / 2),
                  (1.0, se.Integer(1))]
_EXACT_ENTRIES += [(-v, -e) for v, e in _EXACT_ENTRIES[1:]]


def _to_se(x) -> se.Basic:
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


def _is_real(x) -> bool:
    return isinstance(x, (float, np.floating, int, np.integer))


def _multiple_of_pi12(x: float, tol: float):
    """``k`` when the angle ``x`` is within ``tol`` of ``k pi/12``, else None."""
    k = round(float(x) / (math.pi / 12.0))
    return k if abs(float(x) - k * (math.pi / 12.0)) <= tol else None


def _angle_se(x, tol: float) -> se.Basic:
    """An angle, exactly ``k pi/12`` when it is a number within ``tol`` of one."""
    if _is_real(x):
        k = _multiple_of_pi12(x, max(tol, _ANGLE_EXACT))
        if k is not None:
            return se.Rational(int(k), 12) * se.pi
    return _to_se(x)


def _entry_se(x, tol: float) -> se.Basic:
    """A rotation-matrix entry, exact when within ``tol`` of a cosine of a multiple of pi/6
    or pi/4."""
    if tol > 0.0 and _is_real(x):
        for v, exact in _EXACT_ENTRIES:
            if abs(float(x) - v) <= tol:
                return exact
    return _to_se(x)


def _rpy_se(roll, pitch, yaw) -> list:
    cr, sr, cp, sp_, cy, sy = (se.cos(roll), se.sin(roll), se.cos(pitch), se.sin(pitch),
                               se.cos(yaw), se.sin(yaw))
    R = [[cy * cp, cy * sp_ * sr - sy * cr, cy * sp_ * cr + sy * sr],
         [sy * cp, sy * sp_ * sr + cy * cr, sy * sp_ * cr - cy * sr],
         [-sp_, cp * sr, cp * cr]]
    return [[se.expand(x) for x in row] for row in R]


def _rotation_se(R: np.ndarray, tol: float) -> list:
    """A rotation matrix ``(3, 3)`` as symengine entries.

    With ``tol > 0``: exactly ``Rz(yaw) Ry(pitch) Rx(roll)`` when its roll, pitch and yaw
    are all within ``tol`` of multiples of pi/12 (and that rotation is within a few ``tol``
    of ``R``); otherwise each entry within ``tol`` of 0, +-1/2, +-sqrt(2)/2, +-sqrt(3)/2,
    +-1 becomes that value (the rpy of a rotation near pitch +-pi/2 is ill-conditioned, its
    entries are not).
    """
    if tol > 0.0 and R.dtype != object:
        ks = [_multiple_of_pi12(a, tol) for a in matrix_to_rpy(R)]
        if all(k is not None for k in ks):
            exact = _rpy_se(*(se.Rational(int(k), 12) * se.pi for k in ks))
            if max(abs(float(exact[r][k]) - R[r, k]) for r in range(3) for k in range(3)) \
                    <= 4.0 * tol:
                return exact
    return [[_entry_se(R[r, k], tol) for k in range(3)] for r in range(3)]


def _axis_se(u: np.ndarray, tol: float) -> list:
    """A joint axis, snapped entry-wise (as :func:`_entry_se`) when all three entries snap
    and the snapped vector is still exactly a unit vector."""
    if tol > 0.0 and u.dtype != object:
        snapped = [next((e for v, e in _EXACT_ENTRIES if abs(float(x) - v) <= tol), None)
                   for x in u]
        if None not in snapped and se.expand(sum(x * x for x in snapped)) == 1:
            return snapped
    return [_to_se(x) for x in u]


expand = se.expand


@dataclass
class Kinematics:
    """The chain's link frames in normal form: polynomials in ``s_i = sin q_i``,
    ``c_i = cos q_i`` (revolute joints) and ``q_i`` (prismatic joints).

    Attributes:
        n: number of joints. revolute: per joint, True for revolute or helical (a joint
            that turns: ``s_i, c_i`` stand for its angle). helical: per joint, True for a
            helical joint, whose frames hold ``q_i`` too (``pitch * q_i`` along the axis).
        q: the joint symbols (symengine). s, c: per revolute joint the symbols standing
            for ``sin q_i``, ``cos q_i`` (None for a prismatic joint).
        R, p: per link, rotation ``(3, 3)`` and origin ``(3,)`` of the link frame in the
            base.
        R_local: per link, the rotation of the link frame in its parent's.
        axis: per joint, its unit axis in its link's frame.
        square_subs: ``s_i^k -> its normal form``, for :meth:`reduce`.
    """

    n: int
    revolute: list
    q: list
    s: list
    c: list
    R: list = field(default_factory=list)
    p: list = field(default_factory=list)
    R_local: list = field(default_factory=list)
    axis: list = field(default_factory=list)
    square_subs: dict = field(default_factory=dict)
    helical: list = field(default_factory=list)

    def D(self, e: se.Basic, j: int) -> se.Basic:
        """The partial derivative ``d e / d q_j`` of a normal-form expression."""
        if self.revolute[j]:
            d = self.c[j] * e.diff(self.s[j]) - self.s[j] * e.diff(self.c[j])
            if self.helical and self.helical[j]:  # a screw: q_j itself in its slide
                d = d + e.diff(self.q[j])
            return d
        return e.diff(self.q[j])

    def reduce(self, e: se.Basic) -> se.Basic:
        """Expand ``e`` and bring it to normal form (``s_i^2 -> 1 - c_i^2``)."""
        e = se.expand(e)
        if self.square_subs:
            r = e.subs(self.square_subs)
            if r != e:
                e = se.expand(r)
        return e


@dataclass
class Chain(Kinematics):
    """The chain's kinematics and energies in normal form (symengine expressions).

    Attributes (besides those of :class:`Kinematics`):
        qd: the joint-rate symbols ``qd_i``.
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

    qd: list = field(default_factory=list)
    p_c: list = field(default_factory=list)
    Jv: list = field(default_factory=list)
    Jw: list = field(default_factory=list)
    M_link: list = field(default_factory=list)
    M_trans: list = field(default_factory=list)
    M_rot: list = field(default_factory=list)
    M: list = field(default_factory=list)
    dM: list = field(default_factory=list)
    C: list = field(default_factory=list)
    P: se.Basic = se.Integer(0)
    P_link: list = field(default_factory=list)
    g: list = field(default_factory=list)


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


def _eye() -> list:
    return [[se.Integer(1 if r == k else 0) for k in range(3)] for r in range(3)]


def _local_transform(joint, qi, si, ci, tol: float):
    """Rotation and translation of the link frame in its parent, as functions of q_i."""
    kind = joint.kind
    if joint.dh is not None and kind == "helical":
        raise ModelError(f"joint {joint.name!r}: a helical joint has no DH form", joint.name,
                         kind)
    if joint.dh is not None:
        a, alpha, d, theta, convention = joint.dh
        a, d = _to_se(a), _to_se(d)
        alpha, theta = _angle_se(alpha, tol), _angle_se(theta, tol)
        ca, sa = se.cos(alpha), se.sin(alpha)
        if kind == "revolute":
            # cos(theta + q) = cos(theta) c - sin(theta) s, kept in the pair's normal form
            ct = expand(se.cos(theta) * ci - se.sin(theta) * si)
            st = expand(se.sin(theta) * ci + se.cos(theta) * si)
        else:
            ct, st = se.cos(theta), se.sin(theta)
            d = d + qi
        zero = se.Integer(0)
        if convention == "standard":
            R = [[ct, -st * ca, st * sa], [st, ct * ca, -ct * sa], [zero, sa, ca]]
            p = [a * ct, a * st, d]
        elif convention == "modified":
            R = [[ct, -st, zero], [st * ca, ct * ca, -sa], [st * sa, ct * sa, ca]]
            p = [a, -d * sa, d * ca]
        else:
            raise ModelError(f"joint {joint.name!r}: unknown DH convention {convention!r}",
                             joint.name, convention)
        return [[expand(x) for x in row] for row in R], [expand(x) for x in p]
    RO = _rotation_se(joint.origin[:3, :3], tol)
    pO = [_to_se(joint.origin[r, 3]) for r in range(3)]
    u = _axis_se(joint.axis, tol)
    if kind in ("revolute", "helical"):
        # Rodrigues about the unit axis u through the point r: R = I + s [u] + (1 - c) [u]^2,
        # p = (I - R) r.
        K = [[0, -u[2], u[1]], [u[2], 0, -u[0]], [-u[1], u[0], 0]]
        K2 = _matmul(K, K)
        Rj = [[expand((1 if r == k else 0) + si * K[r][k] + (1 - ci) * K2[r][k])
               for k in range(3)] for r in range(3)]
        pt = [_to_se(x) for x in joint.point]
        Rp = _matvec(Rj, pt)
        pj = [expand(pt[r] - Rp[r]) for r in range(3)]
        if kind == "helical":  # and the slide pitch * q along the axis
            h = _to_se(joint.pitch)
            pj = [expand(pj[r] + h * u[r] * qi) for r in range(3)]
    else:
        Rj = _eye()
        pj = [u[r] * qi for r in range(3)]
    R = [[expand(x) for x in row] for row in _matmul(RO, Rj)]
    p = [expand(a + b) for a, b in zip(_matvec(RO, pj), pO)]
    return R, p


def joint_axis(joint, tol: float) -> list:
    """The joint's unit axis in its link's frame, as the derivation uses it.

    A standard-DH joint turns about the previous frame's z, which in its own link's axes is
    ``(0, sin alpha, cos alpha)``: written from the snapped alpha when alpha snaps, so it
    agrees exactly with the link rotation.
    """
    if tol > 0.0 and joint.dh is not None and joint.dh[4] == "standard" \
            and _is_real(joint.dh[1]) and _multiple_of_pi12(joint.dh[1], tol) is not None:
        alpha = _angle_se(joint.dh[1], tol)
        return [se.Integer(0), se.sin(alpha), se.cos(alpha)]
    return _axis_se(joint.axis, tol)


def kinematics(robot, qsyms, tol: float = SNAP_TOL) -> Kinematics:
    """The link frames of ``robot`` in normal form; ``tol`` the snapping tolerance [rad]
    (0 for none beyond the exact floats, see :data:`SNAP_TOL`)."""
    n = robot.n
    for j in robot.joints:
        if j.gear != 1.0:
            raise ModelError(f"joint {j.name!r} has a gear ratio {j.gear:g}, which the "
                             "symbolic engine does not model (its s_i, c_i are of q_i)",
                             j.name, j.gear)
    revolute = [j.kind in ("revolute", "helical") for j in robot.joints]
    s = [se.Symbol(f"_s{i + 1}") if revolute[i] else None for i in range(n)]
    c = [se.Symbol(f"_c{i + 1}") if revolute[i] else None for i in range(n)]
    kin = Kinematics(n, revolute, [se.sympify(x) for x in qsyms], s, c,
                     helical=[j.kind == "helical" for j in robot.joints])
    # Degree 2 per pair is all the derivation produces (see the module docstring); the
    # higher powers are there in case a future step multiplies more.
    for i in range(n):
        if revolute[i]:
            one_minus = 1 - c[i] ** 2
            kin.square_subs[s[i] ** 2] = one_minus
            kin.square_subs[s[i] ** 3] = s[i] * one_minus
            kin.square_subs[s[i] ** 4] = one_minus ** 2
    R_prev, p_prev = _eye(), [se.Integer(0)] * 3
    for i, joint in enumerate(robot.joints):
        Rl, pl = _local_transform(joint, kin.q[i], s[i], c[i], tol)
        kin.R_local.append(Rl)
        kin.axis.append(joint_axis(joint, tol))
        R_0i = [[expand(x) for x in row] for row in _matmul(R_prev, Rl)]
        p_0i = [expand(a + b) for a, b in zip(_matvec(R_prev, pl), p_prev)]
        kin.R.append(R_0i)
        kin.p.append(p_0i)
        R_prev, p_prev = R_0i, p_0i
    return kin


def tool_transform(robot, tol: float = SNAP_TOL) -> tuple[list, list]:
    """Rotation ``(3, 3)`` and translation ``(3,)`` of the end-effector frame in the last
    link's frame, as symengine entries."""
    return (_rotation_se(robot.tool[:3, :3], tol),
            [_to_se(robot.tool[r, 3]) for r in range(3)])


def _prune_symmetric(A: list, n: int) -> None:
    """Prune the upper triangle of the symmetric ``A`` in place and mirror it."""
    it = iter(prune([A[j][k] for j in range(n) for k in range(j, n)]))
    for j in range(n):
        for k in range(j, n):
            A[j][k] = A[k][j] = next(it)


def build(robot, qsyms, qdsyms, tol: float = SNAP_TOL) -> Chain:
    """Kinematics, Jacobians, M, C, P and g of ``robot`` in normal form.

    Float terms are pruned (:func:`prune`) at each stage: exact coefficients cancel by
    themselves, float ones leave round-off residues.
    """
    kin = kinematics(robot, qsyms, tol)
    n = kin.n
    chain = Chain(n, kin.revolute, kin.q, kin.s, kin.c, kin.R, kin.p, kin.R_local, kin.axis,
                  kin.square_subs, kin.helical, qd=[se.sympify(x) for x in qdsyms])
    red = chain.reduce
    zero = se.Integer(0)
    Wprev: list = []
    gvec = [_to_se(x) for x in robot.gravity]
    for i, link in enumerate(robot.links):
        com = [_to_se(x) for x in link.com]
        p_c = [expand(a + b) for a, b in zip(_matvec(chain.R[i], com), chain.p[i])]
        chain.p_c.append(p_c)
        Jv = [[expand(chain.D(p_c[r], j)) if j <= i else zero for j in range(n)]
              for r in range(3)]
        chain.Jv.append(Jv)
        # Angular-velocity columns of the joints up to i, in link i's axes: those of link
        # i-1 rotated back by R_loc^T, plus this joint's own axis.
        RlT = [[chain.R_local[i][k][r] for k in range(3)] for r in range(3)]
        W = [[expand(x) for x in _matvec(RlT, col)] for col in Wprev]
        W.append(chain.axis[i] if chain.revolute[i] else [zero, zero, zero])
        Wprev = W
        chain.Jw.append([[W[j][r] if j <= i else zero for j in range(n)] for r in range(3)])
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
        _prune_symmetric(Mt, n)
        _prune_symmetric(Mr, n)
        chain.M_trans.append(Mt)
        chain.M_rot.append(Mr)
        chain.M_link.append([[expand(Mt[j][k] + Mr[j][k]) for k in range(n)] for j in range(n)])
        chain.P_link.append(expand(-m * (gvec[0] * p_c[0] + gvec[1] * p_c[1]
                                         + gvec[2] * p_c[2])))

    flat = prune([expand(se.Add(*[chain.M_link[i][j][k] for i in range(n)]))
                  for j in range(n) for k in range(n)])
    M = chain.M = [flat[j * n:(j + 1) * n] for j in range(n)]
    chain.P = expand(se.Add(*chain.P_link))
    # dM[l][j][k] = dM_jk / dq_l, upper triangle computed, mirrored.
    for l in range(n):
        D = [[zero] * n for _ in range(n)]
        for j in range(n):
            for k in range(j, n):
                D[j][k] = D[k][j] = red(chain.D(M[j][k], l))
        chain.dM.append(D)
    dM, qd = chain.dM, chain.qd
    flatC = prune([red(se.Add(*[(dM[i][k][j] + dM[j][k][i] - dM[k][i][j]) * qd[i]
                                for i in range(n)]) / 2) for k in range(n) for j in range(n)])
    chain.C = [flatC[k * n:(k + 1) * n] for k in range(n)]
    chain.g = prune([red(chain.D(chain.P, k)) for k in range(n)])
    return chain
