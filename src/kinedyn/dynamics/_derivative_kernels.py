"""Compiled kernels (numba) for the analytic derivatives of the dynamics.

Each has the layer's signature ``kernel(J, G, x_1, ..., x_m, flags, out, ws) -> status``
(see :mod:`kinedyn.kernels`), writes one output array and lays out its scratch ``W`` (one
row per joint, columns named above each kernel) in the caller's workspace ``ws``; the
batched twins come from :func:`kinedyn.kernels.batch.twin`.

Everything is written in the **base frame** (Featherstone's fixed-frame form, as the CRBA
and Coriolis kernels of :mod:`kinedyn.dynamics._kernels`): each joint's screw ``S_i``, every
body's spatial inertia, velocity ``v_i``, acceleration ``a_i`` and force ``f_i`` are in base
axes about the point of :func:`~kinedyn.kernels.joint.base_frame`
(:func:`~kinedyn.kernels.passes.world_pass`), so the kinematic chain never enters the
derivative loops as a transform, only as ``x`` products. The entries are dot products of a
motion and a force about the same point, hence independent of the point; gravity, a base
acceleration with no angular part, is the same about every point.

References: J. Carpentier and N. Mansard, "Analytical Derivatives of Rigid Body Dynamics
Algorithms", Robotics: Science and Systems (2018) (the world-frame derivatives of the
kinematic quantities below, and the forward-dynamics derivatives through ``-M^-1``); S. Singh,
R. P. Russell and P. M. Wensing, "Efficient Analytical Derivatives of Rigid-Body Dynamics
using Spatial Vector Algebra", IEEE Robotics and Automation Letters (2022)
(arXiv:2105.05102) (closed-form entries from composite-body quantities, which is the
structure used here).

The one fact that the derivatives rest on: moving ``q_j`` turns every body
``k >= j`` rigidly about the joint screw ``S_j``, so a motion vector ``m`` or force ``f``
attached to those bodies changes at the rate ``S_j x m`` or ``S_j x* f``, and their inertia at
``S_j x* I - I S_j x``. Such rigid changes cancel in ``S_i . f`` whenever both factors move,
which leaves only the *relative* changes to sum over the subtree. With
``Sdot_j = v_j x S_j`` and ``a_{-1} = -g`` (gravity as a base acceleration):

- ``dv_k/dq_j  = S_j x (v_k - v_{j-1})``, ``dv_k/dqd_j = S_j`` (``k >= j``);
- ``da_k/dq_j  = S_j x (a_k - a_{j-1}) + Sdot_j x (v_k - v_{j-1})``;
- ``da_k/dqd_j = 2 Sdot_j + S_j x v_k``.

Summed over the bodies beyond ``i`` with the composite inertia ``I^C_i = sum_{k>=i} I_k``, its
rate ``Idot^C_i`` (``Idot_k = v_k x* I_k - I_k v_k x``) and momentum ``h^C_i = sum I_k v_k``,
and with ``psi_j = a_{j-1} x S_j - Sdot_j x v_{j-1}``, ``P_i = I^C_i S_i`` and
``Q_i = Idot^C_i S_i - S_i x* h^C_i``, the entries are (derived here with the identities
``(S x m) . f = -m . (S x* f)`` and the symmetry of ``I`` and ``Idot``):

- ``dtau_i/dq_j  = psi_j . P_i + Sdot_j . Q_i``             for ``j <= i``,
- ``dtau_i/dq_j  = S_i . R_j``, ``R_j = S_j x* F_j + I^C_j psi_j + Idot^C_j Sdot_j
  + Sdot_j x* h^C_j`` (``F_j`` the composite force) for ``j > i``;
- ``dtau_i/dqd_j = 2 Sdot_j . P_i + S_j . Q_i``             for ``j <= i``,
- ``dtau_i/dqd_j = S_i . T_j``, ``T_j = 2 I^C_j Sdot_j + Idot^C_j S_j + S_j x* h^C_j``
  for ``j > i``.

So after one O(n) sweep out and back, each entry is two 6-vector dot products: O(n^2), as in the
papers. (A check that comes for free: ``dtau/dqd = 2 C`` for the Christoffel C.)
"""
from __future__ import annotations

from math import sqrt


from kinedyn.compiled import C_ARMATURE, C_DAMPING, G_GRAVITY, fits
from kinedyn.dynamics._kernels import ARMATURE, FRICTION, drive_torque
from kinedyn.kernels import NONFINITE, OVERFLOW
from kinedyn.kernels.algebra import all_finite as finite_all
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import (ZERO6, ZERO10, add6, add10, all_finite, axpy6, cross, idot,
                                     dot6, fcross, imul, mcross, put6, row6, row10)
from kinedyn.kernels.passes import B_I, B_S, NB, world_pass

__all__ = ["rnea_derivatives_ws", "forward_derivatives_ws", "gravity_jacobian_ws",
           "mass_derivatives_ws", "mass_dot_ws", "mass_inverse_ws", "ARMATURE", "FRICTION"]

finite = all_finite


# --- small algebra --------------------------------------------------------------------

@kernel(internal=True)
def sub6(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2], a[3] - b[3], a[4] - b[4], a[5] - b[5])


@kernel(inline=True)
def put10(W, i, c, x):
    for r in range(10):
        W[i, c + r] = x[r]


PIVOT_TOL = 16.0 * 2.0 ** -52   # per joint, relative to the diagonal entry


@kernel(internal=True)
def chol_inverse(A, L):
    """``A`` (symmetric ``(n, n)``, read from its upper triangle) replaced by its inverse,
    through the Cholesky factor ``A = L L^T``: ``A^-1 = L^-T L^-1``. ``L`` is ``(n, >= 2n)``
    scratch (``0:n`` the factor, ``n:2n`` its inverse).

    Returns 0, or ``j + 1`` when pivot ``j`` is zero to working precision, at most
    ``PIVOT_TOL`` of ``A_jj`` (``A`` is singular: no inertia moves with joint ``j`` given
    the joints before it), ``A`` then unchanged. The pivot is ``A_jj`` less the squares of
    row ``j`` of ``L``, which sum to at most ``A_jj``: its rounding error is a few ``n eps
    A_jj``, so a smaller pivot says nothing about ``A`` but that it is singular, and its
    inverse would be rounding noise of order ``1 / eps``."""
    n = A.shape[0]
    tol = PIVOT_TOL * n
    for j in range(n):
        d = A[j, j]
        for k in range(j):
            d -= L[j, k] * L[j, k]
        if not d > tol * A[j, j]:
            return j + 1
        ljj = sqrt(d)
        L[j, j] = ljj
        r = 1.0 / ljj
        L[j, n + j] = r  # the diagonal of L^-1
        for i in range(j + 1, n):
            s = A[j, i]
            for k in range(j):
                s -= L[i, k] * L[j, k]
            L[i, j] = s * r
    # L^-1, lower triangular, column by column (forward substitution).
    for j in range(n):
        for i in range(j + 1, n):
            s = 0.0
            for k in range(j, i):
                s -= L[i, k] * L[k, n + j]
            L[i, n + j] = s * L[i, n + i]
    for i in range(n):
        for j in range(i, n):
            s = 0.0
            for k in range(j, n):
                s += L[k, n + i] * L[k, n + j]
            A[i, j] = s
            A[j, i] = s
    return 0


@kernel(internal=True)
def chol_solve(L, b, x):
    """``x = A^-1 b`` with the Cholesky factor ``A = L L^T`` that :func:`chol_inverse` left
    in ``L[:, 0:n]`` (and the reciprocal pivots in ``L[j, n + j]``): ``L y = b``, then
    ``L^T x = y``. ``x`` may be ``b``."""
    n = b.shape[0]
    for i in range(n):
        s = b[i]
        for k in range(i):
            s -= L[i, k] * x[k]
        x[i] = s * L[i, n + i]
    for i in range(n - 1, -1, -1):
        s = x[i]
        for k in range(i + 1, n):
            s -= L[k, i] * x[k]
        x[i] = s * L[i, n + i]


# --- derivatives of inverse dynamics -----------------------------------------------------

# Scratch of the derivative sweep, after the world pass's B_S, B_I:
D_SDOT = NB          # Sdot_i = v_i x S_i
D_PSI = D_SDOT + 6   # psi_i
D_F = D_PSI + 6      # f_i = I_i a_i + v_i x* I_i v_i
D_H = D_F + 6        # h_i = I_i v_i
D_IDOT = D_H + 6     # Idot_i (10 parameters, zero mass)
D_P = D_IDOT + 10    # P_i = I^C_i S_i
D_Q = D_P + 6        # Q_i
D_R = D_Q + 6        # R_i
D_T = D_R + 6        # T_i
NW_RNEAD = fits(D_T + 6, square=4)


@kernel(internal=True)
def rnead_sweep(J, G, qd, qdd, flags, W, dq, dqd):
    """``dtau/dq`` into ``dq`` and ``dtau/dqd`` into ``dqd`` (``(n, n)`` each), with
    ``W[:, 0:NB]`` already holding the world pass at ``q`` (see the module docstring).
    With the FRICTION flag the viscous damping adds to ``dtau_i/dqd_i``; Coulomb friction
    ``sign(qd)`` has zero derivative wherever it has one, and armature ``qdd`` none."""
    n = J.shape[0]
    v = ZERO6
    a = (-G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2], 0.0, 0.0, 0.0)
    for i in range(n):
        S = row6(W, i, B_S)
        I = row10(W, i, B_I)
        vp = v
        v = axpy6(qd[i], S, v)
        Sd = mcross(v, S)
        put6(W, i, D_SDOT, Sd)
        # psi uses the parent's a and v: what q_i changes relative to the rigid turn.
        put6(W, i, D_PSI, sub6(mcross(a, S), mcross(Sd, vp)))
        a = axpy6(qd[i], Sd, axpy6(qdd[i], S, a))
        h = imul(I, v)
        put6(W, i, D_F, add6(imul(I, a), fcross(v, h)))
        put6(W, i, D_H, h)
        put10(W, i, D_IDOT, idot(I, v))
    Ic = ZERO10
    Idc = ZERO10
    hc = ZERO6
    Fc = ZERO6
    for i in range(n - 1, -1, -1):
        Ic = add10(Ic, row10(W, i, B_I))
        Idc = add10(Idc, row10(W, i, D_IDOT))
        hc = add6(hc, row6(W, i, D_H))
        Fc = add6(Fc, row6(W, i, D_F))
        S = row6(W, i, B_S)
        Sd = row6(W, i, D_SDOT)
        psi = row6(W, i, D_PSI)
        IdS = imul(Idc, S)
        Shc = fcross(S, hc)
        put6(W, i, D_P, imul(Ic, S))
        put6(W, i, D_Q, sub6(IdS, Shc))
        put6(W, i, D_R, add6(add6(fcross(S, Fc), imul(Ic, psi)),
                             add6(imul(Idc, Sd), fcross(Sd, hc))))
        T = imul(Ic, Sd)
        put6(W, i, D_T, add6(add6(T, T), add6(IdS, Shc)))
    for i in range(n):
        P = row6(W, i, D_P)
        Q = row6(W, i, D_Q)
        S = row6(W, i, B_S)
        for j in range(i + 1):
            Sdj = row6(W, j, D_SDOT)
            dq[i, j] = dot6(row6(W, j, D_PSI), P) + dot6(Sdj, Q)
            dqd[i, j] = 2.0 * dot6(Sdj, P) + dot6(row6(W, j, B_S), Q)
        for j in range(i + 1, n):
            dq[i, j] = dot6(S, row6(W, j, D_R))
            dqd[i, j] = dot6(S, row6(W, j, D_T))
        if flags & FRICTION:
            dqd[i, i] += J[i, C_DAMPING]


@kernel(refcount=False)
def rnea_derivatives_ws(J, G, q, qd, qdd, flags, out, ws):
    """Derivatives of inverse dynamics at ``(q, qd, qdd)``: ``out[0] = dtau/dq``,
    ``out[1] = dtau/dqd`` (``out`` ``(2, n, n)``), by :func:`rnead_sweep` after the world
    pass."""
    if not (finite(q) and finite(qd) and finite(qdd)):
        return NONFINITE
    W = ws[:J.shape[0] * NW_RNEAD].reshape((J.shape[0], NW_RNEAD))
    world_pass(J, q, W)
    rnead_sweep(J, G, qd, qdd, flags, W, out[0], out[1])
    return 0 if finite_all(out) else OVERFLOW


# --- gravity Jacobian --------------------------------------------------------------------

GJ_PSI = NB          # psi_j (linear part; the angular part is zero)
GJ_P = GJ_PSI + 3    # linear part of P_i
GJ_R = GJ_P + 3      # R_j
NW_GRAVITYD = fits(GJ_R + 6)


@kernel(refcount=False)
def gravity_jacobian_ws(J, G, q, flags, out, ws):
    """``dg/dq`` ``(n, n)``: :func:`rnead_sweep` at rest. With ``v = 0`` every ``Sdot``,
    ``h`` and ``Idot`` vanish and every body accelerates at ``a_0 = (-g, 0)``, so
    ``psi_j = (a_0 x w_j, 0)`` is a pure linear vector and only the masses ``m`` and first
    moments ``h`` enter: ``dg_i/dq_j = psi_j . P_i`` (``j <= i``, only the linear part of
    ``P_i = m^C_i S_lin + w_i x h^C_i`` matters) and ``S_i . R_j`` (``j > i``) with
    ``R_j = S_j x* (m^C_j a_0, h^C_j x a_0) + (m^C_j psi_j, h^C_j x psi_j)``."""
    if not finite(q):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_GRAVITYD].reshape((n, NW_GRAVITYD))
    world_pass(J, q, W)
    g0, g1, g2 = -G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2]
    for i in range(n):
        w = B_S + 3
        W[i, GJ_PSI], W[i, GJ_PSI + 1], W[i, GJ_PSI + 2] = cross(g0, g1, g2, W[i, w],
                                                                 W[i, w + 1], W[i, w + 2])
    mc = 0.0
    h0 = h1 = h2 = 0.0
    for i in range(n - 1, -1, -1):
        mc += W[i, B_I]
        h0 += W[i, B_I + 1]
        h1 += W[i, B_I + 2]
        h2 += W[i, B_I + 3]
        S = row6(W, i, B_S)
        s0, s1, s2, w0, w1, w2 = S
        c0, c1, c2 = cross(w0, w1, w2, h0, h1, h2)
        W[i, GJ_P], W[i, GJ_P + 1], W[i, GJ_P + 2] = mc * s0 + c0, mc * s1 + c1, mc * s2 + c2
        p0, p1, p2 = W[i, GJ_PSI], W[i, GJ_PSI + 1], W[i, GJ_PSI + 2]
        n0, n1, n2 = cross(h0, h1, h2, g0, g1, g2)
        e0, e1, e2 = cross(h0, h1, h2, p0, p1, p2)
        put6(W, i, GJ_R, add6(fcross(S, (mc * g0, mc * g1, mc * g2, n0, n1, n2)),
                              (mc * p0, mc * p1, mc * p2, e0, e1, e2)))
    for i in range(n):
        P0, P1, P2 = W[i, GJ_P], W[i, GJ_P + 1], W[i, GJ_P + 2]
        for j in range(i + 1):
            out[i, j] = W[j, GJ_PSI] * P0 + W[j, GJ_PSI + 1] * P1 + W[j, GJ_PSI + 2] * P2
        S = row6(W, i, B_S)
        for j in range(i + 1, n):
            out[i, j] = dot6(S, row6(W, j, GJ_R))
    return 0 if finite_all(out) else OVERFLOW


# --- dM/dq_k and Mdot ------------------------------------------------------------------------

MD_F = NB            # F_k = I^C_k S_k
MD_A = MD_F + 6      # A_k = S_k x* I^C_k - I^C_k S_k x (10 parameters)
NW_MASSD = fits(MD_A + 10)


@kernel(refcount=False)
def mass_derivatives_ws(J, G, q, flags, out, ws):
    """``out[k] = dM/dq_k`` ``(n, n, n)``. With ``M_ij = S_i . I^C_j S_j`` for ``i <= j``,
    turning ``q_k`` moves the bodies ``>= k`` rigidly:

    - ``k <= i``: ``S_i``, ``S_j`` and ``I^C_j`` all turn: no change;
    - ``i < k <= j``: only ``F_j = I^C_j S_j`` turns: ``S_i . (S_k x* F_j)``;
    - ``k > j``: only the part ``I^C_k`` of ``I^C_j`` turns: ``S_i . A_k S_j`` with
      ``A_k = S_k x* I^C_k - I^C_k S_k x`` (:func:`idot`).

    Armature is a constant and does not enter."""
    if not finite(q):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_MASSD].reshape((n, NW_MASSD))
    world_pass(J, q, W)
    Ic = ZERO10
    for k in range(n - 1, -1, -1):
        Ic = add10(Ic, row10(W, k, B_I))
        S = row6(W, k, B_S)
        put6(W, k, MD_F, imul(Ic, S))
        put10(W, k, MD_A, idot(Ic, S))
    for k in range(n):
        Sk = row6(W, k, B_S)
        A = row10(W, k, MD_A)
        for j in range(n):
            Y = imul(A, row6(W, j, B_S)) if j < k else fcross(Sk, row6(W, j, MD_F))
            for i in range(j + 1):
                x = dot6(row6(W, i, B_S), Y) if i < k else 0.0
                out[k, i, j] = x
                out[k, j, i] = x
    return 0 if finite_all(out) else OVERFLOW


MT_SDOT = NB         # Sdot_i = v_i x S_i
MT_IDOT = MT_SDOT + 6  # Idot_i
MT_F = MT_IDOT + 10  # F_j = I^C_j S_j
MT_G = MT_F + 6      # Idot^C_j S_j + I^C_j Sdot_j
NW_MDOT = fits(MT_G + 6)


@kernel(refcount=False)
def mass_dot_ws(J, G, q, qd, flags, out, ws):
    """``Mdot(q, qd)`` ``(n, n)``, O(n^2): the time derivative of ``M_ij = S_i . I^C_j S_j``
    (``i <= j``), ``Mdot_ij = Sdot_i . F_j + S_i . (Idot^C_j S_j + I^C_j Sdot_j)`` with
    ``Sdot = v x S`` and ``Idot_k = v_k x* I_k - I_k v_k x``."""
    if not (finite(q) and finite(qd)):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_MDOT].reshape((n, NW_MDOT))
    world_pass(J, q, W)
    v = ZERO6
    for i in range(n):
        S = row6(W, i, B_S)
        v = axpy6(qd[i], S, v)
        put6(W, i, MT_SDOT, mcross(v, S))
        put10(W, i, MT_IDOT, idot(row10(W, i, B_I), v))
    Ic = ZERO10
    Idc = ZERO10
    for j in range(n - 1, -1, -1):
        Ic = add10(Ic, row10(W, j, B_I))
        Idc = add10(Idc, row10(W, j, MT_IDOT))
        S = row6(W, j, B_S)
        put6(W, j, MT_F, imul(Ic, S))
        put6(W, j, MT_G, add6(imul(Idc, S), imul(Ic, row6(W, j, MT_SDOT))))
    for j in range(n):
        F = row6(W, j, MT_F)
        Gj = row6(W, j, MT_G)
        for i in range(j + 1):
            x = dot6(row6(W, i, MT_SDOT), F) + dot6(row6(W, i, B_S), Gj)
            out[i, j] = x
            out[j, i] = x
    return 0 if finite_all(out) else OVERFLOW


# --- M^-1 ---------------------------------------------------------------------------------

@kernel(internal=True)
def mass_upper(J, flags, W, col, out):
    """``M`` from the composite columns ``P_j = I^C_j S_j`` in ``W[:, col:col+6]``
    (``M_ij = S_i . P_j``, ``i <= j``; armature on the diagonal with the ARMATURE flag),
    into the upper triangle of ``out``."""
    n = J.shape[0]
    for j in range(n):
        P = row6(W, j, col)
        for i in range(j + 1):
            out[i, j] = dot6(row6(W, i, B_S), P)
        if flags & ARMATURE:
            out[j, j] += J[j, C_ARMATURE]


MI_P = NB            # P_j = I^C_j S_j
NW_MINV = fits(MI_P + 6, square=2)


@kernel(refcount=False)
def mass_inverse_ws(J, G, q, flags, out, ws):
    """``M^-1`` ``(n, n)`` (with ARMATURE, of ``M + diag(armature)``) by the Cholesky factor
    of the composite-inertia (CRBA) ``M``. Returns 0, or ``j + 1`` for a non-positive pivot
    ``j`` (``M`` singular)."""
    if not finite(q):
        return NONFINITE
    n = J.shape[0]
    buf = ws  # W and the Cholesky factor
    W = buf[:n * NW_MINV].reshape((n, NW_MINV))
    world_pass(J, q, W)
    Ic = ZERO10
    for j in range(n - 1, -1, -1):
        Ic = add10(Ic, row10(W, j, B_I))
        put6(W, j, MI_P, imul(Ic, row6(W, j, B_S)))
    mass_upper(J, flags, W, MI_P, out)
    status = chol_inverse(out, buf[n * NW_MINV:n * (NW_MINV + 2 * n)].reshape((n, 2 * n)))
    return OVERFLOW if status == 0 and not finite_all(out) else status


# --- derivatives of forward dynamics ------------------------------------------------------

@kernel(refcount=False)
def forward_derivatives_ws(J, G, q, qd, tau, flags, out, ws):
    """``out[0] = dqdd/dq``, ``out[1] = dqdd/dqd``, ``out[2] = M^-1`` (``out``
    ``(3, n, n)``) at ``(q, qd, tau)``.

    Since ``tau = ID(q, qd, FD(q, qd, tau))`` identically, ``dqdd/dx = -M^-1 dID/dx`` at
    ``qdd = FD(q, qd, tau)`` (Carpentier & Mansard 2018), with ``dID/dx`` from
    :func:`rnead_sweep`. ``M^-1`` comes from the Cholesky factor of the composite-inertia
    ``M``, and with that factor at hand ``qdd = M^-1 (tau - b)`` costs two triangular solves,
    ``b`` the bias torques (RNEA at ``qdd = 0``, in the world pass's coordinates, plus
    friction with the FRICTION flag): less than the articulated-body algorithm, and equal to
    :func:`kinedyn.forward_dynamics`'s ``qdd`` to rounding.

    Returns 0, :data:`~kinedyn.kernels.NONFINITE`, or ``j + 1`` when the mass matrix is
    singular at joint ``j``."""
    if not (finite(q) and finite(qd) and finite(tau)):
        return NONFINITE
    n = J.shape[0]
    # The workspace's pieces: W, the Cholesky factor L, dID/dx (T) and qdd, each
    # contiguous.
    a0 = n * NW_RNEAD
    a1 = a0 + 2 * n * n
    a2 = a1 + 2 * n * n
    buf = ws
    W = buf[:a0].reshape((n, NW_RNEAD))
    L = buf[a0:a1].reshape((n, 2 * n))
    T = buf[a1:a2].reshape((2, n, n))
    qdd = buf[a2:a2 + n]
    world_pass(J, q, W)
    # The bias forces into D_F and the composite columns P_j = I^C_j S_j into D_P (both
    # overwritten by the sweep below), the bias torques into qdd.
    v = ZERO6
    a = (-G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2], 0.0, 0.0, 0.0)
    for i in range(n):
        S = row6(W, i, B_S)
        I = row10(W, i, B_I)
        v = axpy6(qd[i], S, v)
        a = axpy6(qd[i], mcross(v, S), a)
        put6(W, i, D_F, add6(imul(I, a), fcross(v, imul(I, v))))
    Ic = ZERO10
    Fc = ZERO6
    for i in range(n - 1, -1, -1):
        S = row6(W, i, B_S)
        Ic = add10(Ic, row10(W, i, B_I))
        Fc = add6(Fc, row6(W, i, D_F))
        put6(W, i, D_P, imul(Ic, S))
        qdd[i] = tau[i] - dot6(S, Fc)
        if flags & FRICTION:
            qdd[i] -= drive_torque(J, i, qd[i], 0.0, FRICTION)
    Minv = out[2]
    mass_upper(J, flags, W, D_P, Minv)
    status = chol_inverse(Minv, L)
    if status != 0:
        return status
    chol_solve(L, qdd, qdd)
    Tq = T[0]
    Tqd = T[1]
    rnead_sweep(J, G, qd, qdd, flags, W, Tq, Tqd)
    dq = out[0]
    dqd = out[1]
    for i in range(n):
        for j in range(n):
            s = 0.0
            t = 0.0
            for k in range(n):
                m = Minv[i, k]
                s += m * Tq[k, j]
                t += m * Tqd[k, j]
            dq[i, j] = -s
            dqd[i, j] = -t
    return 0 if finite_all(out) else OVERFLOW
