"""Rigorous bounds of ``alpha = min_q lambda_min(M(q))`` (and ``beta = max_q lambda_max``) by the
articulated-body recursion.

Why the other route struggles on a 6- or 7-DoF arm: ``lambda_min(M)`` of a real arm is about
1e-3 of ``lambda_max(M)`` (the wrist against the shoulder), so any additive bound of the
form ``lambda_min(M(q)) >= lambda_min(M(c)) - ||M(q) - M(c)||`` needs the whole matrix to
1e-3 of its largest entry, boxes of a few hundredths of a radian in 5 or 6 joints.

The method, and why it is guaranteed
------------------------------------
``M(q) - t I`` is the mass matrix of the same chain with an armature ``-t`` at every joint.
Its kinetic-energy form ``x^T (M - t I) x = sum_k v_k^T I_k v_k - t |x|^2``, with body
velocities ``v_k = X_k(q_k) v_{k-1} + S_k x_k`` (``v_0 = 0``, spatial inertias ``I_k`` and
screws ``S_k`` constant in the link frames), is minimised over ``x_n``, then ``x_{n-1}``, ...:
that is Featherstone's articulated-body recursion run with the armature ``-t``,

    P_n = I_n,   d_k = S_k^T P_k S_k - t,   Q_k = P_k - P_k S_k S_k^T P_k / d_k,
    P_{k-1} = I_{k-1} + X_k(q_k)^T Q_k X_k(q_k),

and it is block Gaussian elimination of ``M - t I`` from the tip: ``M(q) - t I`` is positive
definite iff every pivot ``d_k(q) > 0``. Each pivot is measured against its own body (the
wrist's ``d_n`` is the wrist's inertia about its axis), so nothing is swamped.

On a box of joint space, constant lower bounds ``L_k <= P_k(q)`` (Loewner order) for every
``q`` in the box follow from the tip down: ``L_n = I_n``; if ``delta_k = S_k^T L_k S_k - t
> 0`` then ``d_k(q) >= delta_k > 0`` and ``Q_k(q) >= shorted(L_k)`` (``v^T Q v = min_x
(v + S x)^T P (v + S x) - t x^2``, a minimum of functions that grow with ``P``); and
``X_k(theta)^T Q X_k(theta)``, the transform of a constant matrix by a rotation of the joint
by ``theta``, is a trigonometric polynomial of degree 2 in ``theta`` (five samples give its
coefficients exactly): on ``theta = c + phi``, ``|phi| <= r``, it is ``Y(c) + A1 (cos phi -
1) + B1 sin phi + A2 (cos 2 phi - 1) + B2 sin 2 phi``, and ``s N >= mid N - rad |N|`` for a
scalar ``s`` in ``[mid - rad, mid + rad]`` (``|N|`` the matrix absolute value) bounds each
term below. On a short range (``r < 1``) the same polynomial is written in the Taylor basis
``sin phi``, ``cos phi - 1``, ``sin phi (cos phi - 1)``, ``(cos phi - 1)^2`` (coefficients
``B1 + 2 B2``, ``A1 + 4 A2``, ``2 B2``, ``2 A2``): an identity, so the bound holds as well,
and the first-order term is then the derivative itself, where the Fourier terms ``sin phi``
and ``sin 2 phi``, bounded apart, cancel nowhere. So every ``delta_k > 0`` on the box proves
``M(q) > t I`` on the whole box.

Branch and bound splits the boxes that fail, along the joint whose range costs the pivot
that failed most (to first order, through the chain); each box's value is the largest ``t``
of a ladder of fractions of the estimate that passes (any passing ``t`` is a proof on that
box); the bound is the least value over the boxes. The upper bound of ``lambda_max`` is the
mirror image: ``t I - M(q)`` is the mass matrix of the chain with its inertias negated and
the armature ``t`` at every joint (:func:`beta_bound`).

Round-off is covered by a relative margin of ``1e-12`` (100 times the worst accumulated
error of these few 6 x 6 products, eigendecompositions and 5-point transforms): each ``L``
is lowered by ``1e-12`` times the sum of the Frobenius norms of the matrices it is made of
(times the 6 x 6 identity; in the Taylor basis those of the Fourier terms it is recombined
from too), and each pivot must exceed ``1e-12 (|S|^T |L| |S| + |t|)``; where ``G^1/2`` and
``G^-1/2`` are computed, their product ``T`` is not exactly ``I`` (round-off times the
condition of ``G``), and the computed ``||N - T N T^T||_F`` joins each term's loss. The
chain (frames, screws, inertias) is checked against the compiled
``mass_matrix`` at random configurations before anything is proved from it.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinedyn.errors import ModelError

__all__ = ["AlphaBound", "Chain", "alpha_bound", "beta_bound", "chain"]

_MARGIN = 1e-12   # relative round-off margin of every Loewner bound and pivot (see above)
_REG = 1e-6       # G's floor, relative to its largest eigenvalue (any G > 0 is valid)
# beta's: in t I - M every joint carries the armature t (lambda_max, large), so no pivot
# is small against it, and G measured against the centre's own small directions only
# spreads each term's loss there; a G nearer the identity is tighter (panda: 1.5 beta_est in
# 4000 boxes, nothing with the floor 1e-6)
_REG_BETA = 0.3
_FIVE = 2 * np.pi * np.arange(5) / 5
_TAYLOR = 1.0     # [rad] joint ranges below it are bounded in the Taylor basis (_passes)


def _skew(v: np.ndarray) -> np.ndarray:
    """``[v]x`` for ``v`` ``(..., 3)`` → ``(..., 3, 3)``."""
    z = np.zeros(v.shape[:-1])
    return np.stack([np.stack([z, -v[..., 2], v[..., 1]], -1),
                     np.stack([v[..., 2], z, -v[..., 0]], -1),
                     np.stack([-v[..., 1], v[..., 0], z], -1)], -2)


def _motion(R: np.ndarray, d: np.ndarray) -> np.ndarray:
    """The motion transform ``X_{B<-A}`` ``(..., 6, 6)`` of the pose ``(R, d)`` of frame B in
    frame A: ``[w; v]`` at A's origin in A's axes → at B's origin in B's axes."""
    Rt = np.swapaxes(R, -1, -2)
    X = np.zeros(R.shape[:-2] + (6, 6))
    X[..., :3, :3] = Rt
    X[..., 3:, 3:] = Rt
    X[..., 3:, :3] = -Rt @ _skew(d)
    return X


def _rotation(a: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Rodrigues: rotation by ``theta`` ``(...)`` about the unit ``a`` ``(3,)``."""
    K = _skew(a)
    th = np.asarray(theta, dtype=float)[..., None, None]
    return np.eye(3) + np.sin(th) * K + (1 - np.cos(th)) * (K @ K)


def _spatial_inertia(mass: float, com: np.ndarray, Ic: np.ndarray) -> np.ndarray:
    """``[[Ic - m [c]x^2, m [c]x], [-m [c]x, m 1]]`` about the link origin, rows ``[w; v]``."""
    C = _skew(np.asarray(com, dtype=float))
    out = np.zeros((6, 6))
    out[:3, :3] = np.asarray(Ic, dtype=float) - mass * C @ C
    out[:3, 3:] = mass * C
    out[3:, :3] = -mass * C
    out[3:, 3:] = mass * np.eye(3)
    return out


@dataclass(frozen=True, eq=False)
class Chain:
    """A chain of revolute joints in link frames: ``XG[k]`` ``(6, 6)`` the motion transform of
    joint ``k``'s fixed part (its origin), ``axis[k]``, ``point[k]`` ``(3,)`` its line in the
    child frame, ``S[k]`` ``(6,)`` its screw ``[a; p x a]`` there, ``I[k]`` ``(6, 6)`` link
    ``k``'s spatial inertia about its origin."""

    XG: np.ndarray
    axis: np.ndarray
    point: np.ndarray
    S: np.ndarray
    I: np.ndarray

    @property
    def n(self) -> int:
        return len(self.S)

    @property
    def five(self) -> np.ndarray:
        """``(n, 5, 6, 6)``: each joint's rotation about its line at the angles ``2 pi j / 5``
        (the samples that give a degree-2 polynomial of the angle exactly)."""
        if "_five" not in self.__dict__:
            self.__dict__["_five"] = np.array([[_motion(R, p - R @ p) for R in
                                                _rotation(a, _FIVE)]
                                               for a, p in zip(self.axis, self.point)])
        return self.__dict__["_five"]

    def negated(self) -> Chain:
        """The same chain with every inertia negated (its mass matrix is ``-M``)."""
        return Chain(self.XG, self.axis, self.point, self.S, -self.I)

    def joint(self, k: int, theta: np.ndarray) -> np.ndarray:
        """``X_k(theta)`` ``(..., 6, 6)``: motion from link ``k - 1``'s frame to link ``k``'s."""
        R = _rotation(self.axis[k], theta)
        p = self.point[k]
        XR = _motion(R, p - R @ p)
        return XR @ self.XG[k]

    def mass_matrix(self, q: np.ndarray) -> np.ndarray:
        """``M(q)`` ``(n, n)`` from the chain (CRBA in link frames), the check of the chain."""
        n = self.n
        X = [self.joint(k, q[k]) for k in range(n)]
        M = np.zeros((n, n))
        for k in range(n):
            J = np.zeros((6, n))          # link k's body Jacobian
            for j in range(k + 1):
                col = self.S[j]
                for i in range(j + 1, k + 1):
                    col = X[i] @ col
                J[:, j] = col
            M += J.T @ self.I[k] @ J
        return M


def chain(robot) -> Chain:
    """The :class:`Chain` of ``robot``, checked against ``mass_matrix`` and ``link_poses``.

    Raises:
        ModelError: for a joint that is not revolute (or has a gear), a tree, or a model
            the chain does not reproduce (then there is no bound by this route).
    """
    import kinedyn as kd

    n = robot.n
    for j in robot.joints:
        if j.kind != "revolute" or j.gear != 1.0:
            raise ModelError(f"joint {j.name!r} is {j.kind} (gear {j.gear}): the "
                             "articulated-body bound needs revolute joints without gears",
                             j.name, j.kind)
    XG, axis, point, S, I = [], [], [], [], []
    for j, link in zip(robot.joints, robot.links):
        T = np.asarray(j.origin, dtype=float)
        XG.append(_motion(T[:3, :3], T[:3, 3]))
        a = np.asarray(j.axis, dtype=float)
        p = np.asarray(j.point, dtype=float)
        axis.append(a)
        point.append(p)
        S.append(np.concatenate([a, np.cross(p, a)]))
        I.append(_spatial_inertia(float(link.mass), link.com, link.inertia))
    ch = Chain(np.array(XG), np.array(axis), np.array(point), np.array(S), np.array(I))
    rng = np.random.default_rng(12345)
    qs = rng.uniform(-np.pi, np.pi, (8, n))
    Mk = kd.mass_matrix(robot, qs)
    scale = float(np.abs(Mk).max()) + 1e-300
    err = max(float(np.abs(ch.mass_matrix(q) - m).max()) for q, m in zip(qs, Mk))
    if not err <= 1e-9 * scale:
        raise ModelError(f"robot {robot.name!r}: its link-frame chain does not reproduce "
                         f"mass_matrix (error {err:.3g} of {scale:.3g}; a tree or a base "
                         "offset this route does not model)", robot.name, err)
    return ch


# -- the bound on boxes --------------------------------------------------------------------
def _fro(A: np.ndarray) -> np.ndarray:
    return np.sqrt((A * A).sum((-1, -2)))


def _intervals(r: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(mid, rad)`` of ``cos phi - 1``, ``sin phi``, ``cos 2 phi - 1``, ``sin 2 phi`` over
    ``|phi| <= r`` ``(B,)``."""
    lo1 = np.cos(np.minimum(r, np.pi)) - 1.0
    s1 = np.sin(np.minimum(r, np.pi / 2))
    lo2 = np.cos(np.minimum(2 * r, np.pi)) - 1.0
    s2 = np.sin(np.minimum(2 * r, np.pi / 2))
    return [(lo1 / 2, -lo1 / 2), (0 * r, s1), (lo2 / 2, -lo2 / 2), (0 * r, s2)]


def _intervals_taylor(r: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    """``(mid, rad)`` of ``sin phi``, ``cos phi - 1``, ``sin phi (cos phi - 1)``, ``(cos phi -
    1)^2`` over ``|phi| <= r`` ``(B,)`` (``|sin phi| (1 - cos phi)`` grows up to ``2 pi / 3``,
    its largest value on the turn)."""
    u = 1.0 - np.cos(np.minimum(r, np.pi))
    s = np.sin(np.minimum(r, np.pi / 2))
    r3 = np.minimum(r, 2 * np.pi / 3)
    w = np.sin(r3) * (1.0 - np.cos(r3))
    return [(0 * r, s), (-u / 2, u / 2), (0 * r, w), (u * u / 2, u * u / 2)]


def _taylor_terms(terms):
    """``[A1, B1, A2, B2]`` → the coefficients of ``sin phi``, ``cos phi - 1``, ``sin phi (cos
    phi - 1)``, ``(cos phi - 1)^2``: ``B1 + 2 B2``, ``A1 + 4 A2``, ``2 B2``, ``2 A2`` (``sin 2
    phi = 2 sin phi + 2 sin phi (cos phi - 1)``, ``cos 2 phi - 1 = 4 (cos phi - 1) + 2 (cos
    phi - 1)^2``)."""
    A1, B1, A2, B2 = terms
    return [B1 + 2 * B2, A1 + 4 * A2, 2 * B2, 2 * A2]


def _sym(A):
    return 0.5 * (A + np.swapaxes(A, -1, -2))


def _shorted(L, S, d):
    """``L - (L S)(L S)^T / d`` ``(B, 6, 6)``, and the Frobenius size of what it is made of."""
    u = L @ S
    return L - u[:, :, None] * u[:, None, :] / d[:, None, None], \
        _fro(L) + (u * u).sum(-1) / np.abs(d)


def _rotated(ch: Chain, k: int, Q: np.ndarray, c: np.ndarray):
    """``Y(c + phi) = X_R(c + phi)^T Q X_R(c + phi)`` (``X_R`` joint ``k``'s rotation about its
    line) as ``Y(c) + A1 (cos phi - 1) + B1 sin phi + A2 (cos 2 phi - 1) + B2 sin 2 phi``:
    ``(Y(c), [A1, B1, A2, B2])``. Degree 2 in the angle, so five samples give it exactly."""
    XR = ch.five[k]                                                            # (5, 6, 6)
    B = len(Q)
    Ys = (np.swapaxes(XR, -1, -2)[None] @ Q[:, None] @ XR[None]).reshape(B, 5, 36)
    # the discrete Fourier transform of the five samples, in real arithmetic: Y0, and
    # Z_m = (2/5) sum_j Y_j e^{-i m theta_j} = C_m + i D_m for m = 1, 2
    F = np.stack([np.full(5, 0.2), 0.4 * np.cos(_FIVE), -0.4 * np.sin(_FIVE),
                  0.4 * np.cos(2 * _FIVE), -0.4 * np.sin(2 * _FIVE)])          # (5, 5)
    Y0, C1, D1, C2, D2 = np.moveaxis((F[None] @ Ys).reshape(B, 5, 6, 6), 1, 0)
    Y0 = _sym(Y0)
    # W_m = Z_m e^{i m c}: A_m = Re W_m, B_m = -Im W_m
    co, si = np.cos(c)[:, None, None], np.sin(c)[:, None, None]
    co2, si2 = np.cos(2 * c)[:, None, None], np.sin(2 * c)[:, None, None]
    terms = [_sym(C1 * co - D1 * si), _sym(-(C1 * si + D1 * co)),
             _sym(C2 * co2 - D2 * si2), _sym(-(C2 * si2 + D2 * co2))]
    return Y0 + terms[0] + terms[2], terms


def _passes(ch: Chain, centers: np.ndarray, radii: np.ndarray, t: np.ndarray,
            reg: float | None = None):
    """For boxes ``centers +- radii`` ``(B, n)`` and shifts ``t`` ``(B,)``: True where the
    recursion proves ``M(q) > t I`` on the whole box; the level (joint index) that failed
    (-1 where none did); and ``(B, n)`` what each joint's range cost the pivot that failed,
    to first order [kg m^2] (the measure of which joint to split; 0 where none failed).
    ``reg``: the floor of ``G`` relative to its largest eigenvalue (None: ``_REG``)."""
    reg = _REG if reg is None else reg
    B, n = centers.shape
    L = np.broadcast_to(ch.I[n - 1], (B, 6, 6)).copy()
    Lc = L.copy()   # the same recursion at the box centre (exact): the scale of the losses
    eye = np.eye(6)
    ok = np.ones(B, bool)
    failed = np.full(B, -1)
    cost = np.zeros((B, n))
    # per level k: the loss its range adds below L (before XG), and the first-order maps
    # that carry a pivot's vector up to it (the shorting's projection, the centre's turn)
    loss, proj, turn = {}, {}, {}
    for k in range(n - 1, -1, -1):
        S = ch.S[k]
        d = L @ S @ S - t
        tol = _MARGIN * (np.abs(L) @ np.abs(S) @ np.abs(S) + np.abs(t))
        bad = ok & ~(d > tol)
        failed[bad] = k
        ok &= ~bad
        if k == 0 or not ok.any():
            break
        dd = np.where(ok, d, 1.0)
        proj[k] = eye - S[:, None] * (L @ S / dd[:, None])[:, None, :]
        Q, size = _shorted(L, S, dd)
        Q -= (_MARGIN * size)[:, None, None] * eye
        dc = Lc @ S @ S - t
        Qc, _ = _shorted(Lc, S, np.where(dc > 0, dc, 1.0))
        c = centers[:, k]
        low, terms = _rotated(ch, k, Q, c)
        Yc, _ = _rotated(ch, k, Qc, c)
        size = _fro(low)
        # |s N| <= G^1/2 |G^-1/2 N G^-1/2| G^1/2 for |s| <= 1 and any G > 0. G = |Y| at the
        # centre (exact, plus 1e-6 of its size) measures each term against the matrix it
        # perturbs: a coupling of kg m does not eat a rotational block of kg m^2
        wg, Vg = np.linalg.eigh(Yc)
        wg = np.abs(wg) + reg * np.abs(wg).max(-1, keepdims=True) + 1e-300
        Gh = (Vg * np.sqrt(wg)[..., None, :]) @ np.swapaxes(Vg, -1, -2)
        Gi = (Vg / np.sqrt(wg)[..., None, :]) @ np.swapaxes(Vg, -1, -2)
        # (Gh Gi = T is I only to round-off times cond(G), up to 1e6: Gh |Gi N Gi| Gh bounds
        # T N T^T, so the difference N - T N T^T, computed, joins the loss)
        T = Gh @ Gi
        # On a short range sin phi and sin 2 phi move together (as 1 : 2): bounded apart,
        # each costs its whole |N| and the two cancel nowhere. In the Taylor basis the first
        # term is the derivative B1 + 2 B2 and the others are of order r^2 and r^3, so a
        # range of r costs r |B1 + 2 B2|, not r |B1| + 2 r |B2| (ur5 and panda: boxes up to
        # 3.5 times wider pass). Past _TAYLOR the Fourier basis is the tighter one.
        tay = radii[:, k] < _TAYLOR
        new_terms = _taylor_terms(terms)
        size = size + 4 * sum(_fro(N) for N in terms)   # (the round-off of recombining them)
        lost = np.zeros((B, 6, 6))
        for (mid, rad), (tm, tr), N, Nt in zip(_intervals(radii[:, k]),
                                                _intervals_taylor(radii[:, k]), terms,
                                                new_terms):
            N = np.where(tay[:, None, None], Nt, N)
            mid, rad = np.where(tay, tm, mid), np.where(tay, tr, rad)
            w, V = np.linalg.eigh(_sym(Gi @ N @ Gi))
            absN = Gh @ ((V * np.abs(w)[..., None, :]) @ np.swapaxes(V, -1, -2)) @ Gh
            skew = _fro(N - T @ N @ np.swapaxes(T, -1, -2))
            part = rad[:, None, None] * (absN + skew[:, None, None] * eye) - mid[:, None,
                                                                                None] * N
            low = low - part
            lost += part
            size = size + _fro(N) + _fro(absN) + skew
        loss[k] = lost
        R = _rotation(ch.axis[k], c)
        turn[k] = _motion(R, ch.point[k] - R @ ch.point[k])
        XG = ch.XG[k]
        L = ch.I[k - 1] + XG.T @ low @ XG
        L -= (_MARGIN * (_fro(ch.I[k - 1]) + np.linalg.norm(XG, 2) ** 2 * size))[:, None,
                                                                                 None] * eye
        L = _sym(L)
        Lc = _sym(ch.I[k - 1] + XG.T @ Yc @ XG)
    # The pivot d_f = S_f^T L_f S_f that failed reads a loss D added at level k > f as
    # a^T D a, with a carried up the chain: a = XG_k v, and v^T Q v for Q the shorted L is
    # (Pi v)^T L (Pi v) to first order (Pi = I - S S^T L / d), so v = Pi_k X_R(c_k) a on the
    # next level. The joint whose range costs the failing pivot most is the one to halve
    # (each level's loss against its own matrix, the rule before, left the Panda's bound
    # at 0 in 15000 boxes, where this one reaches half the estimate)
    v = np.zeros((B, 6))
    for k in range(n):
        if k in loss:
            a = v @ ch.XG[k].T
            cost[:, k] = np.einsum("bi,bij,bj->b", a, loss[k], a)
            v = (proj[k] @ (turn[k] @ a[:, :, None]))[:, :, 0]
        v[failed == k] = ch.S[k]
    return ok, failed, cost


@dataclass(frozen=True)
class AlphaBound:
    """The outcome of :func:`alpha_bound` (``bound <= min_box lambda_min(M(q))``) or of
    :func:`beta_bound` (``bound >= max_box lambda_max(M(q))``).

    Attributes:
        bound: the rigorous bound [kg m^2] (``-inf`` for alpha, ``inf`` for beta, when no
            box passed any rung of the ladder).
        boxes: boxes evaluated (each at the rungs above its parent's value).
        converged: True when every box reached the top rung (alpha: ``0.95 alpha_est``;
            beta: ``1.05 beta_est``), else the budget ran out first.
    """

    bound: float
    boxes: int
    converged: bool


# the shifts tried, as fractions of alpha_est. No negative rung: a negative shift (an
# armature) leaves Q S != 0, whose rotation costs the bound more than the shift gives back,
# so a box that fails at 0 is split instead.
_LADDER = (0.0, 0.5, 0.7, 0.85, 0.95)


def _box_values(ch, centers, radii, rungs, start=None, reg=None):
    """The largest shift of ``rungs`` (increasing) that passes on each box (``-inf`` where
    none does; the rungs at or below ``start`` ``(B,)``, a parent's value, are not tried
    again: the box lies in the parent), and the joint to split: the one whose range cost
    the pivot that failed at the next rung most."""
    B, n = centers.shape
    good = np.full(B, -np.inf) if start is None else np.asarray(start, dtype=float).copy()
    live = np.ones(B, bool)
    fail_at = np.zeros(B, int)
    cost = np.zeros((B, n))
    for t in rungs:
        if not live.any():
            break
        idx = np.flatnonzero(live & (good < t))
        if not len(idx):
            continue
        ok, failed, cst = _passes(ch, centers[idx], radii[idx], np.full(len(idx), t), reg)
        good[idx[ok]] = t
        down = idx[~ok]
        fail_at[down] = failed[~ok]
        cost[down] = cst[~ok]
        live[down] = False
    cols = np.arange(n)[None, :]
    weight = np.where((cols > np.maximum(fail_at, 0)[:, None]) & (radii > 0), cost, -1.0)
    return good, np.argmax(weight, axis=1)


def _shift_bound(ch: Chain, box, rungs, goals, budget: int, reg=None) -> AlphaBound:
    """The least over boxes of the largest rung ``t`` proved (``M(q) > t I`` on the box):
    boxes below the first of ``goals`` are split, the worst first, the goal climbing once
    every box has reached it, until the budget runs out."""
    lo, hi = (np.asarray(b, dtype=float) for b in box)
    span = np.minimum(hi - lo, 2 * np.pi)
    centers = np.where(hi - lo >= 2 * np.pi, 0.0, (lo + hi) / 2)[None].copy()
    radii = (span / 2)[None].copy()
    radii[:, 0] = 0.0  # (M does not depend on q_1)
    goals = list(goals)
    vals, split = _box_values(ch, centers, radii, rungs, reg=reg)
    total = 1
    while True:
        while goals and np.all(vals >= goals[0]):
            goals.pop(0)
        if not goals:
            break
        idx = np.flatnonzero(vals < goals[0])
        room = (budget - total) // 2
        if room < 1:
            break
        if len(idx) > room:
            idx = idx[np.argsort(vals[idx], kind="stable")[:room]]  # the worst decide the bound
        rest = np.setdiff1d(np.arange(len(vals)), idx)
        c, r, j = centers[idx], radii[idx].copy(), split[idx]
        rows = np.arange(len(idx))
        half = r[rows, j] / 2
        r[rows, j] = half
        a, b = c.copy(), c.copy()
        a[rows, j] -= half
        b[rows, j] += half
        newc, newr = np.concatenate([a, b]), np.concatenate([r, r])
        v, sp = _box_values(ch, newc, newr, rungs, np.concatenate([vals[idx], vals[idx]]), reg)
        total += len(newc)
        centers = np.concatenate([centers[rest], newc])
        radii = np.concatenate([radii[rest], newr])
        vals = np.concatenate([vals[rest], v])
        split = np.concatenate([split[rest], sp])
    return AlphaBound(float(vals.min()), total, not goals)


def alpha_bound(ch: Chain, box: tuple[np.ndarray, np.ndarray], alpha_est: float, *,
                budget: int = 4000) -> AlphaBound:
    """A rigorous lower bound of ``min lambda_min(M(q))`` over ``lo <= q <= hi``.

    Args:
        ch: the :class:`Chain` (see :func:`chain`).
        box: ``(lo, hi)`` each ``(n,)`` [rad]; a range of a whole turn or more is the turn.
        alpha_est: a sampled value of ``lambda_min(M)`` in the box [kg m^2], > 0: the shifts
            tried are fractions of it (``_LADDER``).
        budget: the largest number of boxes to evaluate.

    The boxes below the goal are split, the goal climbing the ladder from ``alpha_est / 2``
    once every box has reached it; the bound is the least value of the boxes at the end.
    """
    top = float(alpha_est)
    return _shift_bound(ch, box, [f * top for f in _LADDER],
                        [f * top for f in _LADDER if f >= 0.5], budget)


# the bounds of beta tried, as multiples of beta_est (the goal climbs down them)
_BETA_LADDER = (3.0, 2.0, 1.5, 1.3, 1.15, 1.05)


def beta_bound(ch: Chain, box: tuple[np.ndarray, np.ndarray], beta_est: float, *,
               budget: int = 4000) -> AlphaBound:
    """A rigorous upper bound of ``max lambda_max(M(q))`` over ``lo <= q <= hi``: the mirror
    of :func:`alpha_bound`. ``M`` is linear in the inertias, so ``t I - M(q)`` is the mass
    matrix of the chain with every inertia negated, shifted by ``-t``: the same recursion,
    the same proof, on :meth:`Chain.negated` with the shift ``-t``.

    Args:
        ch, box, budget: as for :func:`alpha_bound`.
        beta_est: a sampled value of ``lambda_max(M)`` in the box [kg m^2], > 0: the bounds
            tried are multiples of it (``_BETA_LADDER``, from 3 down to 1.05).

    Returns:
        An :class:`AlphaBound` whose ``bound`` is the upper bound of beta (``inf`` when no
        box passed any rung).
    """
    top = float(beta_est)
    rungs = [-g * top for g in _BETA_LADDER]
    res = _shift_bound(ch.negated(), box, rungs, rungs[1:], budget, _REG_BETA)
    return AlphaBound(-res.bound, res.boxes, res.converged)
