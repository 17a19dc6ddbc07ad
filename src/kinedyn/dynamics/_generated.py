"""Dynamics kernels generated for one robot: ABA, RNEA, gravity and the energies as
straight-line code.

The layer's kernels (:mod:`kinedyn.dynamics._kernels`) read the robot from its packed
arrays and loop over joints; these are the same algorithms traced once on a
:class:`~kinedyn.kernels.tape.Tape` with the robot's numbers as constants, so the zeros
and ones of its geometry cost nothing and the loops, the reads of ``J`` and the branches
on joint kinds are gone. They keep the layer's signature (``J, G`` are accepted and
unused) and statuses, so a module may take them in place of the layer's.

ABA here runs in link coordinates (Featherstone's form: the inertias are constants in
their own links, and each joint's transform is split into its constant origin and its
rotation about the axis, which is sparse); the layer's ABA runs in base coordinates. They
agree to rounding (about 1e-15 relative), not bit for bit.

Vectors are ``[linear; angular]``; a transform is a list of stages ``(R, p, about)``, each
the pose of the child in the parent (``about``: the coordinate axis and ``cos, sin`` of a
rotation about it, else None).
"""
from __future__ import annotations

import numpy as np

from kinedyn.compiled import (
    C_ARMATURE,
    C_AXIS,
    C_DAMPING,
    C_FRICTION,
    C_GEAR,
    C_INERTIA,
    C_KIND,
    C_P,
    C_PITCH,
    C_POINT,
    C_R,
    G_GRAVITY,
    HELICAL,
    PRISMATIC,
)
from kinedyn.dynamics._kernels import ARMATURE, FRICTION
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.joint import inertia_world
from kinedyn.kernels.tape import Tape, Var, add, dot, mul, neg, snap, sub

__all__ = ["aba_source", "rnea_source", "gravity_source", "kinetic_source",
           "potential_source"]


@kernel(fastmath=False)
def _shifted_inertia(J, i, x, y, z, out):
    """Link ``i``'s inertial parameters about the point ``(-x, -y, -z)`` of its frame, in its
    axes (the layer's parallel-axis shift, :func:`~kinedyn.kernels.joint.inertia_world`,
    to the pose at ``(x, y, z)``): a kernel of its own, so that Python's call is cached on
    disk like every kernel (a helper called from Python compiled again in every process)."""
    I = inertia_world(J, i, (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, x, y, z))
    for k in range(10):
        out[k] = I[k]


# --- 3-vectors and 3x3 matrices as lists ------------------------------------------------

def _cross(a, b):
    return [sub(mul(a[1], b[2]), mul(a[2], b[1])), sub(mul(a[2], b[0]), mul(a[0], b[2])),
            sub(mul(a[0], b[1]), mul(a[1], b[0]))]


def _vadd(a, b):
    return [add(x, y) for x, y in zip(a, b)]


def _mv(R, x):
    return [dot(R[r], x) for r in range(3)]


def _mtv(R, x):
    return [dot([R[0][r], R[1][r], R[2][r]], x) for r in range(3)]


def _col(R, c):
    return [R[0][c], R[1][c], R[2][c]]


def _mm(A, B):
    return [[dot(A[r], _col(B, c)) for c in range(3)] for r in range(3)]


def _sym(f):
    """The symmetric 3x3 matrix with upper entries ``f(r, c)`` (each computed once)."""
    M = [[None] * 3 for _ in range(3)]
    for r in range(3):
        for c in range(r, 3):
            M[r][c] = M[c][r] = f(r, c)
    return M


def _skew(p):
    return [[0.0, neg(p[2]), p[1]], [p[2], 0.0, neg(p[0])], [neg(p[1]), p[0], 0.0]]


def _T(A):
    return [[A[c][r] for c in range(3)] for r in range(3)]


# --- the joint transform ----------------------------------------------------------------

def _frames(J):
    """Per joint ``(R0, p0, a, kind, inertia, gear)`` (``kind``: True for prismatic, False
    for revolute, the pitch [m/rad] of a helical joint as a float), with each link's frame
    moved onto its joint's axis: the packed frame of link ``i`` has the axis through the
    point ``r_i``; here the frame ``i'`` is the packed one shifted by ``r_i`` (same axes), so
    the joint is a rotation about an axis through the origin, ``S = (0, a)`` (``(h a, a)``
    for a helical one), with no translation depending on ``q`` but a helical joint's slide
    along its axis. The origins become ``Trans(-r_{i-1}) origin_i Trans(r_i)`` and the
    inertias are taken about the new origin (the torques, accelerations and energies are
    the same in any frame)."""
    out = []
    r_prev = np.zeros(3)
    for i in range(J.shape[0]):
        R0 = np.array([[snap(J[i, C_R + 3 * r + c]) for c in range(3)] for r in range(3)])
        a = np.array([snap(J[i, C_AXIS + k]) for k in range(3)])
        prismatic = bool(J[i, C_KIND] == PRISMATIC)
        r = np.zeros(3) if prismatic else np.array(J[i, C_POINT:C_POINT + 3], dtype=float)
        pj = np.array(J[i, C_P:C_P + 3], dtype=float)
        p0 = pj + R0 @ r - r_prev
        # (a coordinate that cancels, as 0.672 cos(pi/2), is 0: rounding residue at the
        # scale of the terms would make the tape carry it)
        p0[np.abs(p0) <= 1e-14 * (1.0 + np.abs(pj).max() + np.abs(r).max()
                                   + np.abs(r_prev).max())] = 0.0
        # the parameters about r: the layer's parallel-axis shift, to a pose at -r
        shifted = np.empty(10)
        _shifted_inertia(J, i, -r[0], -r[1], -r[2], shifted)
        m, h = shifted[0], np.array(J[i, C_INERTIA + 1:C_INERTIA + 4], dtype=float)
        Io = J[i, C_INERTIA + 4:C_INERTIA + 10]
        hr, Ir = shifted[1:4], shifted[4:10]
        # (and terms that cancel in the shift are 0, not residue at the scale of the terms)
        scale = 1e-14 * (np.abs(Io).max() + m * (r @ r) + np.abs(h).max() * np.abs(r).max())
        Ir[np.abs(Ir) <= scale] = 0.0
        hr[np.abs(hr) <= 1e-14 * (np.abs(h).max() + m * np.abs(r).max())] = 0.0
        inertia = (float(m), *(float(x) for x in hr), *(float(x) for x in Ir))
        kind = float(J[i, C_PITCH]) if J[i, C_KIND] == HELICAL else prismatic
        out.append((R0.tolist(), p0.tolist(), a.tolist(), kind, inertia,
                    float(J[i, C_GEAR])))
        r_prev = r
    return out


def _stages(tape: Tape, F, i, trig: str = "compute"):
    """Joint ``i``'s transform ``origin_i @ exp([S_i] q_i)`` as two stages, and ``S_i``
    (``F``: :func:`_frames`). ``trig``: compute ``cos q_i, sin q_i``; or compute them and
    ``share`` them in row 0 and 1 of the argument ``cs``; or ``reuse`` them from there."""
    R0, p0, a, kind, _, gear = F[i]
    q = tape.input(f"q[{i}]")
    if gear != 1.0:  # the joint moves gear * q: its transform is of that, its screw scaled
        q = mul(gear, q)
    about = None  # (k, cos, sin) of a rotation about coordinate axis k
    if kind is True:  # prismatic
        E = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
        t = [mul(ak, q) for ak in a]
        S = a + [0.0, 0.0, 0.0]
    else:
        if trig == "reuse":
            c, s = tape.input(f"cs[0, {i}]"), tape.input(f"cs[1, {i}]")
        else:
            c, s = tape.call("cos", q), tape.call("sin", q)
            if trig == "share":
                tape.check(f"cs[0, {i}] = {c.name}\ncs[1, {i}] = {s.name}")
        axis = [k for k in range(3) if a[k] != 0.0]
        if len(axis) == 1 and abs(a[axis[0]]) == 1.0:
            # about a coordinate axis: the rotation moves the two other coordinates only
            k = axis[0]
            j, l = (k + 1) % 3, (k + 2) % 3
            sk = s if a[k] > 0 else neg(s)
            about = (k, c, sk)
            E = [[0.0] * 3 for _ in range(3)]
            E[k][k] = 1.0
            E[j][j], E[l][l] = c, c
            E[j][l], E[l][j] = neg(sk), sk
        else:
            v = sub(1.0, c)
            E = [[add(mul(mul(a[rr], a[cc]), v), c if rr == cc else 0.0)
                  for cc in range(3)] for rr in range(3)]
            sa = _skew([mul(ak, s) for ak in a])
            E = [[add(E[rr][cc], sa[rr][cc]) for cc in range(3)] for rr in range(3)]
        t = [0.0, 0.0, 0.0]
        S = [0.0, 0.0, 0.0] + a
        if kind is not False:  # helical: the slide h q along the axis (E leaves it fixed)
            hq = mul(kind, q)
            t = [mul(ak, hq) for ak in a]
            S = [kind * ak for ak in a] + a
    return [(R0, p0, None), (E, t, about)], [gear * float(x) for x in S]


def _motion_in(stages, m):
    """Parent motion ``(v, w)`` in child coordinates (``Xup m``)."""
    v, w = m[:3], m[3:]
    for R, p, _ in stages:
        v, w = _mtv(R, _vadd(v, _cross(w, p))), _mtv(R, w)
    return v + w


def _force_out(stages, f):
    """Child force ``(f, n)`` in parent coordinates (``Xup^T f``)."""
    fl, fn = f[:3], f[3:]
    for R, p, _ in reversed(stages):
        fl = _mv(R, fl)
        fn = _vadd(_mv(R, fn), _cross(p, fl))
    return fl + fn


def _rotate_sym(M, about):
    """``E M E^T`` for a symmetric ``M`` and the rotation ``E`` by ``(c, s)`` about the
    coordinate axis ``k``, by the double angle (``cos 2q = c^2 - s^2``, ``sin 2q = 2 c s``):
    18 operations instead of 27."""
    k, c, s = about
    j, l = (k + 1) % 3, (k + 2) % 3
    C2, S2 = sub(mul(c, c), mul(s, s)), mul(2.0, mul(c, s))
    total = add(M[j][j], M[l][l])
    d = mul(0.5, sub(M[j][j], M[l][l]))
    Mjj = sub(add(mul(0.5, total), mul(d, C2)), mul(M[j][l], S2))
    out = [[None] * 3 for _ in range(3)]
    out[j][j] = Mjj
    out[l][l] = sub(total, Mjj)
    out[j][l] = out[l][j] = add(mul(d, S2), mul(M[j][l], C2))
    out[j][k] = out[k][j] = sub(mul(c, M[j][k]), mul(s, M[l][k]))
    out[l][k] = out[k][l] = add(mul(s, M[j][k]), mul(c, M[l][k]))
    out[k][k] = M[k][k]
    return out


def _inertia_out(stages, I):
    """A child's symmetric 6x6 (articulated) inertia in parent coordinates
    (``Xup^T I Xup``), as blocks ``[[A, B], [B^T, C]]``."""
    A, B, C = I
    for R, p, about in reversed(stages):
        if about is None:
            RA, RC = _mm(R, A), _mm(R, C)
            A = _sym(lambda r, c: dot(RA[r], R[c]))
            C = _sym(lambda r, c: dot(RC[r], R[c]))
        else:
            A, C = _rotate_sym(A, about), _rotate_sym(C, about)
        B = _mm(_mm(R, B), _T(R))
        # shift to the parent's origin: v_child = v - [p] w
        P = _skew(p)
        AP = _mm(A, P)
        B2 = [[sub(B[r][c], AP[r][c]) for c in range(3)] for r in range(3)]
        PB = _mm(P, B)
        PAP = _mm(P, AP)
        C = _sym(lambda r, c: sub(add(C[r][c], add(PB[r][c], PB[c][r])), PAP[r][c]))
        B = B2
    return A, B, C


def _imv(I, x):
    """``I x`` for blocks ``[[A, B], [B^T, C]]``."""
    A, B, C = I
    lin = _vadd(_mv(A, x[:3]), _mv(B, x[3:]))
    ang = _vadd(_mtv(B, x[:3]), _mv(C, x[3:]))
    return lin + ang


def _rigid(F, i):
    """Link ``i``'s spatial inertia about its origin, ``[[m 1, -[h]], [[h], I_o]]``."""
    m, h0, h1, h2, xx, xy, yy, xz, yz, zz = F[i][4]
    A = [[m, 0.0, 0.0], [0.0, m, 0.0], [0.0, 0.0, m]]
    B = [[0.0, h2, -h1], [-h2, 0.0, h0], [h1, -h0, 0.0]]
    C = [[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]
    return A, B, C


def _mcross(v, m):
    """``v x m`` for motion vectors."""
    return _vadd(_cross(v[3:], m[:3]), _cross(v[:3], m[3:])) + _cross(v[3:], m[3:])


def _fcross(v, f):
    """``v x* f``."""
    return _cross(v[3:], f[:3]) + _vadd(_cross(v[3:], f[3:]), _cross(v[:3], f[:3]))


def _sign(tape: Tape, x: Var) -> Var:
    return tape.line(f"(1.0 if {x.name} > 0.0 else (-1.0 if {x.name} < 0.0 else 0.0))",
                     ("sign", x.name))


def _function(name: str, args: str, checks: str, tape: Tape, tail: list[str]) -> tuple[str, int]:
    """The kernel's source, with only the tape's lines that ``tail`` needs, and their
    number."""
    live = tape.live(tail)
    body = [f"if not ({checks}):", "    return NONFINITE", *live, *tail]
    lines = []
    for entry in body:
        lines.extend("    " + s for s in entry.split("\n"))
    # (no allocation, so no reference counts: the loop's instances call them from code
    # compiled without)
    return f"@kernel(refcount=False)\ndef {name}({args}):\n" + "\n".join(lines) + "\n", len(live)


def _out(x) -> str:
    return x.name if isinstance(x, Var) else repr(float(x))


# --- the algorithms ---------------------------------------------------------------------

def aba_source(J: np.ndarray, G: np.ndarray, flags: int, name: str = "aba",
               trig: str = "compute") -> tuple[str, int]:
    """Source of ``name(J, G, q, qd, tau, flags, out) -> status``: forward dynamics of the
    robot packed as ``J (n, NJ), G (NG,)`` with the drive terms of ``flags`` (ARMATURE,
    FRICTION) built in; ``out`` ``(n,)`` gets ``qdd``. With ``trig="reuse"`` it takes a
    last argument ``cs`` ``(2, n)`` holding ``cos q, sin q`` (as :func:`gravity_source`'s
    ``"share"`` leaves them). Returns the source and its number of lines of arithmetic."""
    tape = Tape()
    n = J.shape[0]
    F = _frames(J)
    args = "J, G, q, qd, tau, flags, out" + (", cs" if trig != "compute" else "")
    X, S, v, c, IA, pA = [], [], [], [], [], []
    for i in range(n):
        st, Si = _stages(tape, F, i, trig)
        X.append(st)
        S.append(Si)
        qd = tape.input(f"qd[{i}]")
        vJ = [mul(s, qd) for s in Si]
        vi = vJ if i == 0 else _vadd(_motion_in(st, v[i - 1]), vJ)
        v.append(vi)
        c.append(_mcross(vi, vJ))
        IA.append(_rigid(F, i))
        pA.append(_fcross(vi, _imv(IA[i], vi)))
    U, Dinv, u = [None] * n, [None] * n, [None] * n
    tail_fail = None
    for i in range(n - 1, -1, -1):
        Ui = _imv(IA[i], S[i])
        D = dot(S[i], Ui)
        ui = sub(tape.input(f"tau[{i}]"), dot(S[i], pA[i]))
        if flags & ARMATURE:
            D = add(D, float(J[i, C_ARMATURE]))
        if flags & FRICTION:
            qd = tape.input(f"qd[{i}]")
            ui = sub(ui, add(mul(float(J[i, C_DAMPING]), qd),
                             mul(float(J[i, C_FRICTION]), _sign(tape, qd))))
        if isinstance(D, Var):
            tape.check(f"if not {D.name} > 0.0:\n    return {i + 1}")
        elif not D > 0.0:
            tail_fail = i + 1  # no inertia moves with joint i, whatever q
            break
        U[i], u[i] = Ui, ui
        Dinv[i] = tape.op("/", 1.0, D) if isinstance(D, Var) else 1.0 / D
        if i > 0:
            Ud = [mul(x, Dinv[i]) for x in Ui]
            A, B, C = IA[i]
            # Without a rotor, S is in the null space of I^a = I^A - U U^T / D. For a
            # joint along a coordinate axis (S = +-e_k: DH, most URDF), row and column k
            # are then zero: set so, not computed as a difference that rounds to ~1e-16.
            nz = [k for k in range(6) if S[i][k] != 0.0]
            rotor = flags & ARMATURE and J[i, C_ARMATURE] != 0.0
            z = nz[0] if len(nz) == 1 and abs(S[i][nz[0]]) == 1.0 and not rotor else -1

            def ia(r, k, M):
                return 0.0 if r == z or k == z else sub(M[r % 3][k % 3], mul(Ui[r], Ud[k]))

            Ia = (_sym(lambda r, k: ia(r, k, A)),
                  [[ia(r, 3 + k, B) for k in range(3)] for r in range(3)],
                  _sym(lambda r, k: ia(3 + r, 3 + k, C)))
            pa = _vadd(_vadd(pA[i], _imv(Ia, c[i])), [mul(x, ui) for x in Ud])
            IP = _inertia_out(X[i], Ia)
            Ap, Bp, Cp = IA[i - 1]
            IA[i - 1] = tuple([[add(M0[r][k], M1[r][k]) for k in range(3)] for r in range(3)]
                              for M0, M1 in zip((Ap, Bp, Cp), IP))
            pA[i - 1] = _vadd(pA[i - 1], _force_out(X[i], pa))
    if tail_fail is not None:
        return _function(name, args, "finite(q) and finite(qd) and finite(tau)", Tape(),
                         [f"return {tail_fail}"])
    g = [-float(G[G_GRAVITY + k]) for k in range(3)]
    a = g + [0.0, 0.0, 0.0]
    tail = []
    for i in range(n):
        ai = _vadd(_motion_in(X[i], a), c[i])
        qdd = mul(sub(u[i], dot(U[i], ai)), Dinv[i])
        tail.append(f"out[{i}] = {_out(qdd)}")
        a = _vadd(ai, [mul(s, qdd) for s in S[i]])
    return _function(name, args, "finite(q) and finite(qd) and finite(tau)", tape,
                     tail + ["return 0"])


def _newton_euler(tape: Tape, J, G, trig: str, moving: bool) -> list[str]:
    """RNEA on the tape: the output lines ``out[i] = tau_i``. Without ``moving`` the
    velocities and accelerations are the constant 0 and fold away: gravity alone."""
    n = J.shape[0]
    F = _frames(J)
    X, S, f = [], [], []
    v = [0.0] * 6
    a = [-float(G[G_GRAVITY + k]) for k in range(3)] + [0.0, 0.0, 0.0]
    for i in range(n):
        st, Si = _stages(tape, F, i, trig)
        X.append(st)
        S.append(Si)
        qd, qdd = ((tape.input(f"qd[{i}]"), tape.input(f"qdd[{i}]")) if moving
                   else (0.0, 0.0))
        vJ = [mul(x, qd) for x in Si]
        v = _vadd(_motion_in(st, v), vJ)
        a = _vadd(_vadd(_motion_in(st, a), [mul(x, qdd) for x in Si]), _mcross(v, vJ))
        I = _rigid(F, i)
        f.append(_vadd(_imv(I, a), _fcross(v, _imv(I, v))))
    tail = []
    for i in range(n - 1, -1, -1):
        tail.append(f"out[{i}] = {_out(dot(S[i], f[i]))}")
        if i > 0:
            f[i - 1] = _vadd(f[i - 1], _force_out(X[i], f[i]))
    return tail[::-1]


def rnea_source(J: np.ndarray, G: np.ndarray, name: str = "rnea",
                trig: str = "compute") -> tuple[str, int]:
    """Source of ``name(J, G, q, qd, qdd, flags, out) -> status``: inverse dynamics ``tau``
    [N m or N] of the rigid bodies into ``out`` ``(n,)`` (``flags`` is accepted and must be
    0: the drive terms are not generated), RNEA in link coordinates. ``trig`` as
    :func:`gravity_source`'s. Returns the source and its arithmetic lines."""
    tape = Tape()
    tail = _newton_euler(tape, J, G, trig, moving=True)
    args = "J, G, q, qd, qdd, flags, out" + (", cs" if trig != "compute" else "")
    return _function(name, args, "finite(q) and finite(qd) and finite(qdd)", tape,
                     tail + ["return 0"])


def gravity_source(J: np.ndarray, G: np.ndarray, name: str = "gravity",
                   trig: str = "compute") -> tuple[str, int]:
    """Source of ``name(J, G, q, flags, out) -> status``: ``g(q)`` [N m or N] into ``out``
    ``(n,)``, RNEA at rest in link coordinates. With ``trig="share"`` it takes a last
    argument ``cs`` ``(2, n)`` and leaves ``cos q, sin q`` there (for an ABA at the same
    ``q``). Returns the source and its arithmetic lines."""
    tape = Tape()
    tail = _newton_euler(tape, J, G, trig, moving=False)
    args = "J, G, q, flags, out" + (", cs" if trig != "compute" else "")
    return _function(name, args, "finite(q)", tape, tail + ["return 0"])


def kinetic_source(J: np.ndarray, G: np.ndarray, name: str = "kinetic") -> tuple[str, int]:
    """Source of ``name(J, G, q, qd, flags, out) -> status``: ``out[0] = K = 1/2 sum_i v_i .
    I_i v_i`` [J] (link coordinates), plus the rotors' ``1/2 armature_i qd_i^2`` with the
    flag ARMATURE. Returns the source and its arithmetic lines."""
    tape = Tape()
    F = _frames(J)
    K, Kr, v = 0.0, 0.0, None
    for i in range(J.shape[0]):
        st, Si = _stages(tape, F, i)
        qd = tape.input(f"qd[{i}]")
        vJ = [mul(s, qd) for s in Si]
        v = vJ if v is None else _vadd(_motion_in(st, v), vJ)
        K = add(K, dot(v, _imv(_rigid(F, i), v)))
        Kr = add(Kr, mul(float(J[i, C_ARMATURE]), mul(qd, qd)))
    tail = [f"out[0] = 0.5 * {_out(K)}", f"if flags & {ARMATURE}:",
            f"    out[0] += 0.5 * {_out(Kr)}", "return 0"]
    return _function(name, "J, G, q, qd, flags, out", "finite(q) and finite(qd)", tape, tail)


def potential_source(J: np.ndarray, G: np.ndarray, name: str = "potential") -> tuple[str, int]:
    """Source of ``name(J, G, q, flags, out) -> status``: ``out[0] = P = -g . sum_i m_i
    p_ci`` [J], about the base origin as the layer's ``potential``. Returns the source and
    its arithmetic lines."""
    tape = Tape()
    R = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
    p = [0.0, 0.0, 0.0]
    h = [0.0, 0.0, 0.0]
    F = _frames(J)
    for i in range(J.shape[0]):
        st, _ = _stages(tape, F, i)
        for Rs, ps, _ in st:
            p = _vadd(p, _mv(R, ps))
            R = _mm(R, Rs)
        m = F[i][4][0]
        hi = list(F[i][4][1:4])
        h = _vadd(h, _vadd(_mv(R, hi), [mul(m, x) for x in p]))
    P = neg(dot([float(G[G_GRAVITY + k]) for k in range(3)], h))
    return _function(name, "J, G, q, flags, out", "finite(q)", tape,
                     [f"out[0] = {_out(P)}", "return 0"])
