"""Compiled dynamics kernels: RNEA, CRBA, Christoffel C, gravity, ABA, energies.

Each has the layer's signature ``kernel(J, G, x_1, ..., x_m, flags, out, ws) -> status``
(see :mod:`kinedyn.kernels`) and lays out its scratch ``W`` (one row per joint, columns
named below each kernel) in the caller's workspace ``ws``; the batched twins come from
:func:`kinedyn.kernels.batch.twin`.
Two forms, each where it is cheaper:

- **Link frames** (RNEA, gravity): one sweep out (:func:`~kinedyn.kernels.passes.link_pass`)
  and back, moving ``v, a`` into each link and ``f`` back, costs fewer operations than
  moving every inertia into the base.
- **Base frame** (CRBA, Coriolis matrix, ABA, kinetic energy): each joint's screw and each
  link's inertia in base axes (:func:`~kinedyn.kernels.passes.world_pass`, about a point of
  the chain), so composite quantities are plain sums down the chain and the O(n^2) loops
  are bare 6-vector dot products.
"""
from __future__ import annotations


from kinedyn.compiled import C_ARMATURE, C_DAMPING, C_FRICTION, C_INERTIA, G_GRAVITY, fits
from kinedyn.kernels import NONFINITE, OVERFLOW
from kinedyn.kernels.algebra import all_finite as finite_all
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import (IDENTITY, add6, add10, all_finite, axpy6, cross, dot6,
                                     fcross, force_out, idot, imul, motion_in, put6, put12,
                                     row6, row10, row12)
from kinedyn.kernels.joint import joint_local, link_pose, screw_local
from kinedyn.kernels.passes import (B_I, B_S, B_SD, B_V, L_A, L_V, L_X, NB, NBV, NL,
                                    link_pass, world_motion_pass, world_pass)

# Flags of the kernels that take them (bit mask).
ARMATURE = 1
FRICTION = 2

finite = all_finite


@kernel(internal=True)
def drive_torque(J, i, qdi, qddi, flags):
    """Joint ``i``'s drive terms: ``armature qdd`` (flag ARMATURE) and
    ``damping qd + friction sign(qd)`` (flag FRICTION)."""
    t = 0.0
    if flags & ARMATURE:
        t += J[i, C_ARMATURE] * qddi
    if flags & FRICTION:
        t += J[i, C_DAMPING] * qdi
        if qdi > 0.0:
            t += J[i, C_FRICTION]
        elif qdi < 0.0:
            t -= J[i, C_FRICTION]
    return t


@kernel(inline=True)
def sweep_back(J, W, col, out):
    """``tau_i = S_i . f_i``, ``f_{i-1} += Xup_i^T f_i``: the backward sweep of RNEA over
    the forces in ``W[:, col:col+6]`` and the transforms in ``W[:, L_X:L_X+12]``."""
    for i in range(J.shape[0] - 1, -1, -1):
        f = row6(W, i, col)
        out[i] = dot6(screw_local(J, i), f)
        if i > 0:
            put6(W, i - 1, col, add6(row6(W, i - 1, col), force_out(row12(W, i, L_X), f)))


# --- RNEA ------------------------------------------------------------------------------

R_F = NL          # f_i
NW_RNEA = fits(NL + 6)


@kernel(refcount=False)
def rnea_ws(J, G, q, qd, qdd, flags, out, ws):
    """Inverse dynamics by the recursive Newton-Euler algorithm. Gravity enters as the base
    acceleration ``-g``; ``flags`` adds the drive terms of :func:`drive_torque`.

    After the link pass, ``f_i = I_i a_i + v_i x* I_i v_i`` and the backward sweep.
    """
    if not (finite(q) and finite(qd) and finite(qdd)):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_RNEA].reshape((n, NW_RNEA))
    link_pass(J, G, q, qd, qdd, W)
    for i in range(n):
        I = row10(J, i, C_INERTIA)
        v = row6(W, i, L_V)
        put6(W, i, R_F, add6(imul(I, row6(W, i, L_A)), fcross(v, imul(I, v))))
    sweep_back(J, W, R_F, out)
    if flags:
        for i in range(n):
            out[i] += drive_torque(J, i, qd[i], qdd[i], flags)
    return 0 if finite_all(out) else OVERFLOW


# --- gravity ---------------------------------------------------------------------------

GR_F = 12         # f_i (after the transform in L_X)
NW_GRAVITY = fits(18)


@kernel(refcount=False)
def gravity_ws(J, G, q, flags, out, ws):
    """``g(q)``: RNEA at rest, in link coordinates. With no motion each link's acceleration
    is gravity's ``-g`` alone (no angular part), ``f_i = (m_i a_i, h_i x a_i)``, and
    ``tau_i = S_i . f_i`` after ``f_{i-1} += X f_i``."""
    if not finite(q):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_GRAVITY].reshape((n, NW_GRAVITY))
    a0, a1, a2 = -G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2]
    for i in range(n):
        X = joint_local(J, i, q[i])
        put12(W, i, L_X, X)
        a0, a1, a2 = (X[0] * a0 + X[3] * a1 + X[6] * a2, X[1] * a0 + X[4] * a1 + X[7] * a2,
                      X[2] * a0 + X[5] * a1 + X[8] * a2)
        m = J[i, C_INERTIA]
        c0, c1, c2 = cross(J[i, C_INERTIA + 1], J[i, C_INERTIA + 2], J[i, C_INERTIA + 3],
                           a0, a1, a2)
        W[i, GR_F], W[i, GR_F + 1], W[i, GR_F + 2] = m * a0, m * a1, m * a2
        W[i, GR_F + 3], W[i, GR_F + 4], W[i, GR_F + 5] = c0, c1, c2
    sweep_back(J, W, GR_F, out)
    return 0 if finite_all(out) else OVERFLOW


# --- CRBA ------------------------------------------------------------------------------

M_F = NB          # F_k = I^C_k S_k
NW_CRBA = fits(NB + 6)


@kernel(refcount=False)
def crba_ws(J, G, q, flags, out, ws):
    """Mass matrix: composite inertias ``I^C_k = sum_{i >= k} I_i`` (10-parameter sums in
    base coordinates), ``F_k = I^C_k S_k`` and ``M_jk = S_j . F_k`` for ``j <= k``; with the
    ARMATURE flag, ``M_kk += armature_k``."""
    if not finite(q):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_CRBA].reshape((n, NW_CRBA))
    world_pass(J, q, W)
    Ic = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(n - 1, -1, -1):
        Ic = add10(Ic, row10(W, k, B_I))
        F = imul(Ic, row6(W, k, B_S))
        put6(W, k, M_F, F)
        for j in range(k + 1):
            x = dot6(row6(W, j, B_S), F)
            out[j, k] = x
            out[k, j] = x
        if flags & ARMATURE:
            out[k, k] += J[k, C_ARMATURE]
    return 0 if finite_all(out) else OVERFLOW


# --- Coriolis matrix (Christoffel) -----------------------------------------------------

C_SDOT = B_SD     # Sdot_k = v_k x S_k (from the pass)
C_H = NBV         # h_i = I_i v_i
C_IDOT = C_H + 6  # Idot_i (hdot 3, Io-dot 6)
C_F1 = C_IDOT + 9
C_F2 = C_F1 + 6   # I^C S
C_F3 = C_F2 + 6
NW_CORIOLIS = fits(C_F3 + 6)


@kernel(refcount=False)
def coriolis_ws(J, G, q, qd, flags, out, ws):
    """The Christoffel-consistent ``C(q, qd)``, O(n^2), by a recursion in the spirit of
    Echeandia & Wensing (2021), written in base coordinates.

    With ``J_i`` the base-frame Jacobian of body ``i`` and ``v_i = J_i qd``, the matrix
    ``C = sum_i J_i^T (I_i Jdot_i + B_i J_i)`` with the body-level
    ``B_i = 1/2 (Idot_i + (I_i v_i) xbar)`` (where ``(f xbar) u = u x* f`` and
    ``Idot_i = v_i x* I_i - I_i v_i x``) satisfies ``C qd = Jdot-terms + v x* I v`` and
    ``Mdot - 2C = sum (Jdot^T I J - J^T I Jdot) - J^T (I v)xbar J`` skew, and is symmetric
    in the sense ``C(qd) u = C(u) qd``, hence it is the Christoffel one. Its entries are
    ``C_jk = S_j^T (I^C_m Sdot_k + 1/2 Idot^C_m S_k + 1/2 S_k x* h^C_m)``, ``m = max(j, k)``,
    with composite sums ``I^C``, ``Idot^C`` (itself a 10-parameter inertia with zero mass)
    and ``h^C = sum I_i v_i``, and ``Sdot_k = v_k x S_k``.
    """
    if not (finite(q) and finite(qd)):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_CORIOLIS].reshape((n, NW_CORIOLIS))
    world_motion_pass(J, q, qd, W)
    for i in range(n):
        v = row6(W, i, B_V)
        I = row10(W, i, B_I)
        put6(W, i, C_H, imul(I, v))
        Id = idot(I, v)  # (0, hdot, Io-dot)
        for k in range(9):
            W[i, C_IDOT + k] = Id[k + 1]
    Ic = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    Id = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    hc = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for k in range(n - 1, -1, -1):
        Ic = add10(Ic, row10(W, k, B_I))
        d = C_IDOT
        Id = (0.0, Id[1] + W[k, d], Id[2] + W[k, d + 1], Id[3] + W[k, d + 2],
              Id[4] + W[k, d + 3], Id[5] + W[k, d + 4], Id[6] + W[k, d + 5],
              Id[7] + W[k, d + 6], Id[8] + W[k, d + 7], Id[9] + W[k, d + 8])
        hc = add6(hc, row6(W, k, C_H))
        S = row6(W, k, B_S)
        IdS = imul(Id, S)
        X = fcross(S, hc)
        F1 = add6(imul(Ic, row6(W, k, C_SDOT)),
                  (0.5 * (IdS[0] + X[0]), 0.5 * (IdS[1] + X[1]), 0.5 * (IdS[2] + X[2]),
                   0.5 * (IdS[3] + X[3]), 0.5 * (IdS[4] + X[4]), 0.5 * (IdS[5] + X[5])))
        put6(W, k, C_F1, F1)
        put6(W, k, C_F2, imul(Ic, S))
        put6(W, k, C_F3, (0.5 * (IdS[0] - X[0]), 0.5 * (IdS[1] - X[1]), 0.5 * (IdS[2] - X[2]),
                          0.5 * (IdS[3] - X[3]), 0.5 * (IdS[4] - X[4]), 0.5 * (IdS[5] - X[5])))
    for k in range(n):
        F1 = row6(W, k, C_F1)
        Sd = row6(W, k, C_SDOT)
        S = row6(W, k, B_S)
        for j in range(k + 1):
            out[j, k] = dot6(row6(W, j, B_S), F1)
        for j in range(k + 1, n):
            out[j, k] = dot6(Sd, row6(W, j, C_F2)) + dot6(S, row6(W, j, C_F3))
    return 0 if finite_all(out) else OVERFLOW


# --- ABA -------------------------------------------------------------------------------

A_C = B_SD        # velocity-product acceleration c = (v x S) qd (scaled in place)
A_IA = NBV        # articulated inertia I^A, 6x6 row-major
A_PA = A_IA + 36  # bias force p^A
A_U = A_PA + 6    # U = I^A S
A_D = A_U + 6     # D = S.U (+ armature)
A_UU = A_D + 1    # u = tau - S.p^A
NW_ABA = fits(A_UU + 1)


@kernel(refcount=False)
def aba_ws(J, G, q, qd, tau, flags, out, ws):
    """Forward dynamics by the articulated-body algorithm, in base coordinates.

    Gravity is the base acceleration ``-g``. With the ARMATURE flag the reflected rotor
    inertia adds to ``D`` (the same as adding it to ``M_ii``); with FRICTION the friction
    torque of :func:`drive_torque` is taken from ``tau``.

    Returns 0, or ``i + 1`` when the articulated inertia about joint ``i`` is not positive
    (no mass moves with it, so ``M`` is singular) and ``out`` is not filled.
    """
    if not (finite(q) and finite(qd) and finite(tau)):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_ABA].reshape((n, NW_ABA))
    world_motion_pass(J, q, qd, W)
    for i in range(n):
        v = row6(W, i, B_V)
        for r in range(6):
            W[i, A_C + r] *= qd[i]
        I = row10(W, i, B_I)
        put6(W, i, A_PA, fcross(v, imul(I, v)))
        m, h0, h1, h2 = I[0], I[1], I[2], I[3]
        b = A_IA
        # [[m 1, -[h]], [[h], I_o]]
        W[i, b + 0], W[i, b + 1], W[i, b + 2] = m, 0.0, 0.0
        W[i, b + 3], W[i, b + 4], W[i, b + 5] = 0.0, h2, -h1
        W[i, b + 6], W[i, b + 7], W[i, b + 8] = 0.0, m, 0.0
        W[i, b + 9], W[i, b + 10], W[i, b + 11] = -h2, 0.0, h0
        W[i, b + 12], W[i, b + 13], W[i, b + 14] = 0.0, 0.0, m
        W[i, b + 15], W[i, b + 16], W[i, b + 17] = h1, -h0, 0.0
        W[i, b + 18], W[i, b + 19], W[i, b + 20] = 0.0, -h2, h1
        W[i, b + 21], W[i, b + 22], W[i, b + 23] = I[4], I[5], I[7]
        W[i, b + 24], W[i, b + 25], W[i, b + 26] = h2, 0.0, -h0
        W[i, b + 27], W[i, b + 28], W[i, b + 29] = I[5], I[6], I[8]
        W[i, b + 30], W[i, b + 31], W[i, b + 32] = -h1, h0, 0.0
        W[i, b + 33], W[i, b + 34], W[i, b + 35] = I[7], I[8], I[9]
    for i in range(n - 1, -1, -1):
        S = row6(W, i, B_S)
        for r in range(6):
            o = A_IA + 6 * r
            W[i, A_U + r] = (W[i, o] * S[0] + W[i, o + 1] * S[1] + W[i, o + 2] * S[2]
                             + W[i, o + 3] * S[3] + W[i, o + 4] * S[4] + W[i, o + 5] * S[5])
        U = row6(W, i, A_U)
        D = dot6(S, U)
        u = tau[i] - dot6(S, row6(W, i, A_PA))
        if flags:
            if flags & ARMATURE:
                D += J[i, C_ARMATURE]
            u -= drive_torque(J, i, qd[i], 0.0, flags & FRICTION)
        if not D > 0.0:
            return i + 1  # no inertia moves with joint i: M is singular
        W[i, A_D] = D
        W[i, A_UU] = u
        if i > 0:
            Dinv = 1.0 / D
            c = row6(W, i, A_C)
            # I^a = I^A - U U^T / D ; p^a = p^A + I^a c + U u / D, summed into the parent.
            for r in range(6):
                acc = 0.0
                ur = U[r] * Dinv
                for s in range(6):
                    x = W[i, A_IA + 6 * r + s] - ur * U[s]
                    W[i - 1, A_IA + 6 * r + s] += x
                    acc += x * c[s]
                W[i - 1, A_PA + r] += W[i, A_PA + r] + acc + ur * u
    a = (-G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2], 0.0, 0.0, 0.0)
    for i in range(n):
        a = add6(a, row6(W, i, A_C))
        qddi = (W[i, A_UU] - dot6(row6(W, i, A_U), a)) / W[i, A_D]
        out[i] = qddi
        a = axpy6(qddi, row6(W, i, B_S), a)
    return 0 if finite_all(out) else OVERFLOW


# --- energies --------------------------------------------------------------------------

@kernel(refcount=False)
def kinetic_ws(J, G, q, qd, flags, out, ws):
    """``out[0] = K = 1/2 sum_i v_i . I_i v_i``, in link coordinates (each inertia stays in
    its own link: no transform of it, and no dependence on where the base is); with
    ARMATURE plus the rotors' ``1/2 armature_i qd_i^2``."""
    if not (finite(q) and finite(qd)):
        return NONFINITE
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    K = 0.0
    for i in range(J.shape[0]):
        v = axpy6(qd[i], screw_local(J, i), motion_in(joint_local(J, i, q[i]), v))
        K += dot6(v, imul(row10(J, i, C_INERTIA), v))
    out[0] = 0.5 * K
    if flags & ARMATURE:
        Kr = 0.0
        for i in range(J.shape[0]):
            Kr += J[i, C_ARMATURE] * qd[i] * qd[i]
        out[0] += 0.5 * Kr
    return 0 if finite_all(out) else OVERFLOW


@kernel(refcount=False)
def potential_ws(J, G, q, flags, out, ws):
    """``out[0] = P = -g . sum_i m_i p_ci`` (zero with every centre of mass at the base
    origin, Pinocchio's convention: unlike the base-frame kernels, P depends on the point
    it is taken about, and the contract is the base origin)."""
    if not finite(q):
        return NONFINITE
    X = IDENTITY
    h0 = h1 = h2 = 0.0
    for i in range(J.shape[0]):
        X = link_pose(J, i, q[i], X)
        c = C_INERTIA
        m, e0, e1, e2 = J[i, c], J[i, c + 1], J[i, c + 2], J[i, c + 3]
        h0 += X[0] * e0 + X[1] * e1 + X[2] * e2 + m * X[9]
        h1 += X[3] * e0 + X[4] * e1 + X[5] * e2 + m * X[10]
        h2 += X[6] * e0 + X[7] * e1 + X[8] * e2 + m * X[11]
    out[0] = -(G[G_GRAVITY] * h0 + G[G_GRAVITY + 1] * h1 + G[G_GRAVITY + 2] * h2)
    return 0 if finite_all(out) else OVERFLOW
