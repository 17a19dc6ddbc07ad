"""Compiled regressor kernels: ``tau = Y(q, qd, qdd) theta`` and its relatives.

The spatial force on body ``i``, ``f_i = I_i a_i + v_i x* I_i v_i``, is linear in the body's
ten parameters ``pi_i = (m, h = m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz)`` (about the link origin,
in link axes): ``f_i = A(v_i, a_i) pi_i`` with a ``6 x 10`` matrix ``A`` whose columns are the
force of a body whose parameters are a unit vector. Joint ``j`` carries the forces of every
body beyond it, so ``Y[j, 10 i : 10 i + 10] = S_j^T X*_{j i} A_i`` for ``i >= j`` (Atkeson,
An and Hollerbach 1986; Khalil and Dombre, ch. 12). Rather than carrying the ten columns of
every ``A_i`` back down the chain one link at a time (O(n^2) transforms), each is moved once
into base coordinates (about the layer's reference point) and dotted with the base-frame
screws ``S_j``: O(n) transforms and O(n^2) dot products.

The kinematic pass is RNEA's (:func:`~kinedyn.kernels.passes.link_pass`). For the
Slotine-Li form the pass also carries the reference velocity ``v_r`` and acceleration
``a_r`` of each body (``v_ri = J_i v``, ``a_ri = J_i a + Jdot_i v``) and the force is the
Christoffel-consistent ``f_i = I a_r + 1/2 (v x* (I v_r) + v_r x* (I v) - I (v x v_r))``,
which is ``I a + v x* I v`` again when ``v_r = v``; summed, it gives
``M a + C(q, qd) v + g`` with the Christoffel ``C`` (the body-level split of
:func:`~kinedyn.dynamics._kernels.coriolis`).
"""
from __future__ import annotations


from kinedyn.compiled import G_GRAVITY, fits
from kinedyn.dynamics._kernels import ARMATURE, FRICTION
from kinedyn.kernels import NONFINITE, OVERFLOW
from kinedyn.kernels.algebra import all_finite as finite_all
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import (IDENTITY, all_finite, axpy6, compose, cross, dot6, fcross,
                                     force_out, imul, mcross, motion_in, put6, put12, row6,
                                     row12)
from kinedyn.kernels.joint import base_frame, joint_local, screw_local, screw_world
from kinedyn.kernels.passes import L_A, L_V, L_X, NL, link_pass

# Flag of :func:`regressor`: the Slotine-Li form (``v`` is the reference velocity).
SLOTINE = 4

# The ten unit parameter vectors, in the packed order.
_E = ((1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
      (0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
      (0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
      (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0),
      (0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0),
      (0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0),
      (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
      (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0),
      (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0),
      (0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0))

# Scratch: the link pass (with the reference velocity and acceleration for Slotine-Li),
# then each joint's screw in base coordinates.
Y_VR = NL         # v_r
Y_AR = NL + 6     # a_r
Y_S = NL + 12     # S_j, base coordinates about the reference point
NW_REGRESSOR = fits(Y_S + 6)


@kernel(inline=True)
def _spread(W, i, X, c, f, out):
    """Column ``c`` of body ``i``, the force ``f`` in link ``i``'s coordinates (``X`` its
    pose about the reference point): ``out[j, 10 i + c] = S_j . f`` for ``j <= i``."""
    fB = force_out(X, f)
    for j in range(i + 1):
        out[j, 10 * i + c] = dot6(row6(W, j, Y_S), fB)


@kernel(internal=True)
def _body_columns(W, i, X, v, a, out):
    """The ten columns of ``A(v, a)``, ``f = I a + v x* I v`` per unit parameter, written
    out: with ``beta = a_lin + w x v_lin`` (the origin's classical acceleration),
    ``m: (beta, 0)``; ``h = e_k: (alpha x e_k + w x (w x e_k), e_k x beta)``;
    an inertia entry ``E``: ``(0, E alpha + w x (E w))``."""
    w0, w1, w2 = v[3], v[4], v[5]
    a0, a1, a2 = a[3], a[4], a[5]
    c0, c1, c2 = cross(w0, w1, w2, v[0], v[1], v[2])
    b0, b1, b2 = a[0] + c0, a[1] + c1, a[2] + c2
    ww = w0 * w0 + w1 * w1 + w2 * w2
    _spread(W, i, X, 0, (b0, b1, b2, 0.0, 0.0, 0.0), out)
    _spread(W, i, X, 1, (w0 * w0 - ww, a2 + w1 * w0, -a1 + w2 * w0, 0.0, -b2, b1), out)
    _spread(W, i, X, 2, (-a2 + w0 * w1, w1 * w1 - ww, a0 + w2 * w1, b2, 0.0, -b0), out)
    _spread(W, i, X, 3, (a1 + w0 * w2, -a0 + w1 * w2, w2 * w2 - ww, -b1, b0, 0.0), out)
    _spread(W, i, X, 4, (0.0, 0.0, 0.0, a0, w2 * w0, -w1 * w0), out)               # Ixx
    _spread(W, i, X, 5, (0.0, 0.0, 0.0, a1 - w2 * w0, a0 + w2 * w1, w0 * w0 - w1 * w1),
            out)                                                                   # Ixy
    _spread(W, i, X, 6, (0.0, 0.0, 0.0, -w2 * w1, a1, w0 * w1), out)               # Iyy
    _spread(W, i, X, 7, (0.0, 0.0, 0.0, a2 + w0 * w1, w2 * w2 - w0 * w0, a0 - w1 * w2),
            out)                                                                   # Ixz
    _spread(W, i, X, 8, (0.0, 0.0, 0.0, w1 * w1 - w2 * w2, a2 - w0 * w1, a1 + w0 * w2),
            out)                                                                   # Iyz
    _spread(W, i, X, 9, (0.0, 0.0, 0.0, w1 * w2, -w0 * w2, a2), out)               # Izz


@kernel(internal=True)
def _motor_columns(J, qd, qdd, flags, out):
    """Columns after the rigid-body ones: armature (``qdd_i``) with ARMATURE, then viscous
    (``qd_i``) and Coulomb (``sign qd_i``) with FRICTION, one column per joint each."""
    n = J.shape[0]
    col = 10 * n
    for j in range(n):
        for k in range(col, out.shape[1]):
            out[j, k] = 0.0
    if flags & ARMATURE:
        for j in range(n):
            out[j, col + j] = qdd[j]
        col += n
    if flags & FRICTION:
        for j in range(n):
            out[j, col + j] = qd[j]
            out[j, col + n + j] = 1.0 if qd[j] > 0.0 else (-1.0 if qd[j] < 0.0 else 0.0)


@kernel(internal=True)
def _slotine_pass(J, G, q, qd, qdd, vr, W):
    """The link pass with the reference velocity ``v_r`` and acceleration ``a_r`` beside
    the body velocity ``v``: ``a_r = Xup a_r + S qdd + (v x S) vr``."""
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    w = v
    a = (-G[G_GRAVITY], -G[G_GRAVITY + 1], -G[G_GRAVITY + 2], 0.0, 0.0, 0.0)
    for i in range(J.shape[0]):
        X = joint_local(J, i, q[i])
        put12(W, i, L_X, X)
        S = screw_local(J, i)
        v = axpy6(qd[i], S, motion_in(X, v))
        w = axpy6(vr[i], S, motion_in(X, w))
        a = axpy6(vr[i], mcross(v, S), axpy6(qdd[i], S, motion_in(X, a)))
        for r in range(6):
            W[i, L_V + r] = v[r]
            W[i, Y_VR + r] = w[r]
            W[i, Y_AR + r] = a[r]


@kernel(refcount=False)
def regressor_ws(J, G, q, qd, qdd, vr, flags, out, ws):
    """``Y`` ``(n, 10 n [+ motor columns])`` with ``Y theta = rnea(q, qd, qdd)``; with the
    SLOTINE flag ``Y theta = M(q) qdd + C(q, qd) vr + g(q)`` (``vr`` unused without it)."""
    if not (all_finite(q) and all_finite(qd) and all_finite(qdd) and all_finite(vr)):
        return NONFINITE
    n = J.shape[0]
    W = ws[:n * NW_REGRESSOR].reshape((n, NW_REGRESSOR))
    slotine = flags & SLOTINE
    if slotine:
        _slotine_pass(J, G, q, qd, qdd, vr, W)
    else:
        link_pass(J, G, q, qd, qdd, W)
    for j in range(n):
        for k in range(10 * n):
            out[j, k] = 0.0
    X = base_frame(J)
    for i in range(n):
        X = compose(X, row12(W, i, L_X))
        put6(W, i, Y_S, screw_world(J, i, X))
        v = row6(W, i, L_V)
        if slotine:
            w = row6(W, i, Y_VR)
            a = row6(W, i, Y_AR)
            vw = mcross(v, w)
            for c in range(10):
                E = _E[c]
                Ia = imul(E, a)
                b = fcross(v, imul(E, w))
                d = fcross(w, imul(E, v))
                e = imul(E, vw)
                _spread(W, i, X, c, (Ia[0] + 0.5 * (b[0] + d[0] - e[0]),
                                        Ia[1] + 0.5 * (b[1] + d[1] - e[1]),
                                        Ia[2] + 0.5 * (b[2] + d[2] - e[2]),
                                        Ia[3] + 0.5 * (b[3] + d[3] - e[3]),
                                        Ia[4] + 0.5 * (b[4] + d[4] - e[4]),
                                        Ia[5] + 0.5 * (b[5] + d[5] - e[5])), out)
        else:
            _body_columns(W, i, X, v, row6(W, i, L_A), out)
    if flags & (ARMATURE | FRICTION):
        _motor_columns(J, qd, qdd, flags, out)
    return 0 if finite_all(out) else OVERFLOW


# --- energy regressors ---------------------------------------------------------------

@kernel(refcount=False)
def kinetic_regressor_ws(J, G, q, qd, flags, out, ws):
    """``y`` ``(10 n,)`` with ``y . theta`` the kinetic energy ``1/2 sum v_i . I_i v_i``."""
    if not (all_finite(q) and all_finite(qd)):
        return NONFINITE
    v = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    for i in range(J.shape[0]):
        v = axpy6(qd[i], screw_local(J, i), motion_in(joint_local(J, i, q[i]), v))
        for c in range(10):
            out[10 * i + c] = 0.5 * dot6(v, imul(_E[c], v))
    return 0 if finite_all(out) else OVERFLOW


@kernel(refcount=False)
def potential_regressor_ws(J, G, q, flags, out, ws):
    """``y`` ``(10 n,)`` with ``y . theta`` the potential energy
    ``-g . sum_i (m_i p_i + R_i h_i)`` about the base origin."""
    if not all_finite(q):
        return NONFINITE
    X_B = IDENTITY
    g0, g1, g2 = G[G_GRAVITY], G[G_GRAVITY + 1], G[G_GRAVITY + 2]
    for i in range(J.shape[0]):
        X_B = compose(X_B, joint_local(J, i, q[i]))
        out[10 * i] = -(g0 * X_B[9] + g1 * X_B[10] + g2 * X_B[11])
        # R^T g, the gravity in link axes, against h.
        out[10 * i + 1] = -(X_B[0] * g0 + X_B[3] * g1 + X_B[6] * g2)
        out[10 * i + 2] = -(X_B[1] * g0 + X_B[4] * g1 + X_B[7] * g2)
        out[10 * i + 3] = -(X_B[2] * g0 + X_B[5] * g1 + X_B[8] * g2)
        for c in range(4, 10):
            out[10 * i + c] = 0.0
    return 0 if finite_all(out) else OVERFLOW
