"""Rigorous bounds on the property constants, by branch and bound over boxes of joint space.

The method, and why it is guaranteed
------------------------------------
For a chain of revolute joints every entry of ``M(q)`` is a trigonometric polynomial of
degree at most 2 in each joint angle, and every entry of ``g(q)`` one of degree at most 1:
expressed in the frame of link ``j - 1``, each vector of the chain (joint axes, centres of
mass, the columns of the Jacobians) is either fixed or rotated once by ``R(q_j)``, so it is
linear in ``(cos q_j, sin q_j)``; ``M`` is a sum of products of two such vectors (the
rotation cancels in ``R I R^T`` of the bodies beyond ``j``), the potential energy is linear
in them. ``M`` does not depend on ``q_1`` at all (the kinetic energy is invariant under a
motion of the whole chain about, or along, the first axis).

So :func:`fit` recovers the *exact* Fourier expansion ``T(q) = Re sum_k A_k exp(i k.q)``
from ``2 d + 1`` samples per coordinate (the discrete Fourier transform of a trigonometric
polynomial of degree ``d`` has no aliasing), checks it against the compiled kernels at
random configurations, and from it gets ``dM/dq``, the Christoffel symbols and ``dg/dq`` as
exact trigonometric polynomials too (``d/dq_j`` multiplies ``A_k`` by ``i k_j``).

On a box ``c + [-r, r]`` of joint space the phase of term ``k`` moves by at most
``x_k = sum_j |k_j| r_j``. The terms with ``x_k < 2`` are linearised about ``c``
(``|e^{ix} - 1 - ix| <= x^2/2``), the others are kept at their value at ``c``
(``|e^{ix} - 1| <= min(|x|, 2)``), so ``T(c + delta) = T(c) + sum_j delta_j L_j(c) + E``,
``L_j`` the derivative of the linearised terms, with

    ||E||_F <= sum_{k linearised} ||A_k||_F x_k^2 / 2 + sum_{k other} ||A_k||_F min(x_k, 2).

Every constant is ``sup_q f(T(q))`` for a function ``f`` that is convex in the tensor (the
largest eigenvalue, minus the smallest, a vector, matrix or tensor norm, a largest entry)
and obeys ``f(A + E) <= f(A) + c_f ||E||_F``. ``f`` of the affine part
``T(c) + sum_j delta_j L_j`` is convex in ``delta``, so its largest value over the box is at
one of the ``2^d`` vertices. Hence, rigorously,

    sup_box f(T) <= max_vertices f(T(c) + sum_j v_j r_j L_j(c)) + c_f ||E||_F.

The search starts from the torus, or from the joint-limit box when one is given (``T`` is
periodic, so any box is a box of the torus, and one of a whole turn is the torus itself).
Branch and bound splits the boxes whose bound exceeds the best value found (the sampled and
refined estimate, or an exact value at a box centre) by more than ``rtol``, each along the
coordinate that costs it most (its share of the affine spread and of the remainder); the
bound returned is the largest bound of a box that was settled or left when the budget ran
out, so it is valid whenever it stops. A box keeps the smaller of its own bound and its
parent's (it lies inside the parent), so the bound never gets worse with a larger budget:
each level refines the one before, and the budget only decides where it stops (a level
the budget cannot split whole splits its worst boxes, which decide the bound). Round-off is covered by a margin added to ``E``: the
coefficients dropped as zero, plus four times the largest difference between the expansion
and the compiled kernels at random configurations; the smallest terms (at most 0.2 % of the
best value in total) also join the margin rather than the sums, which saves time only.

The tensor spectral norm ``sup_{|x|=1} ||sum_i x_i T_i||_2`` (``k_M``, ``k_c``) has no
closed form; its upper bound per box is the smaller of the spectral norms of the three
unfoldings of the tensor (each at least the tensor norm), or, for ``n = 2``, the maximum
over the vertices of a regular polygon circumscribing the unit circle (convexity in ``x``).
"""
from __future__ import annotations

import itertools
from dataclasses import dataclass, field

import numpy as np

from kinedyn.errors import ArgumentError, ModelError

__all__ = ["TrigPoly", "fit", "Functional", "FUNCTIONALS", "branch_and_bound", "BoundResult",
           "tensor_norm_lower", "tensor4_norm_lower"]

_POLYGON = 512  # vertices of the polygon around the unit circle (n = 2): 1/cos(pi/512) - 1 = 2e-5


def _rows_times(W: np.ndarray, R: np.ndarray) -> np.ndarray:
    """``W @ R`` for few rows of ``W``: OpenBLAS threads such skinny products badly (10x
    slower on a busy machine); the transposed product takes its fast path."""
    return (R.T @ W.T).T


@dataclass(frozen=True, eq=False)
class TrigPoly:
    """``T(q) = Re sum_k coef[k] exp(i freqs[k] . q)``, a tensor-valued trigonometric polynomial.

    Attributes:
        freqs: ``(K, n)`` integer frequencies (one term per ``k`` of a pair ``+-k``).
        coef: ``(K, P)`` complex coefficients (doubled for the pairs), ``P = prod(shape)``.
        shape: the tensor shape of one value.
        pad: ``||.||_F`` margin [units of T] for the round-off of the expansion.
    """

    freqs: np.ndarray
    coef: np.ndarray
    shape: tuple
    pad: float = 0.0
    mag: np.ndarray = field(init=False)
    stacked: np.ndarray = field(init=False)

    def __post_init__(self) -> None:
        object.__setattr__(self, "mag", np.sqrt((np.abs(self.coef) ** 2).sum(axis=1)))
        # [Re A; Im A] (2K, P): the real form that the box evaluations multiply with
        object.__setattr__(self, "stacked",
                           np.ascontiguousarray(np.concatenate([self.coef.real,
                                                                self.coef.imag])))

    @property
    def n(self) -> int:
        return self.freqs.shape[1]

    @property
    def active(self) -> np.ndarray:
        """Indices of the coordinates the polynomial depends on."""
        return np.flatnonzero(np.any(self.freqs != 0, axis=0))

    def __call__(self, q: np.ndarray) -> np.ndarray:
        """The value at ``q`` ``(..., n)`` → ``(..., *shape)``."""
        q = np.asarray(q, dtype=float)
        E = np.exp(1j * (q.reshape(-1, self.n) @ self.freqs.T))
        out = (E @ self.coef).real
        return out.reshape(q.shape[:-1] + self.shape)

    def linearized(self, q: np.ndarray, dims: np.ndarray, lin: np.ndarray):
        """At ``q`` ``(B, n)``: ``T`` ``(B, P)`` and the gradient over ``dims`` of the terms
        selected by ``lin`` ``(B, K)`` (bool), ``(B, d, P)``."""
        phase = q @ self.freqs.T
        c, s = np.cos(phase), np.sin(phase)
        R = self.stacked                                                # (2K, P)
        val = _rows_times(np.concatenate([c, -s], axis=1), R)
        # d/dq_a Re(A e^{i phi}) = -k_a (Re A sin phi + Im A cos phi)
        k = self.freqs[:, dims].astype(float)
        W = np.concatenate([s * lin, c * lin], axis=1)                  # (B, 2K)
        kk = np.concatenate([k, k])                                     # (2K, d)
        Wd = (W[:, None, :] * kk.T[None]).reshape(len(q) * len(dims), len(kk))  # (B d, 2K)
        G = -_rows_times(Wd, R).reshape(len(q), len(dims), R.shape[1])  # (B, d, P)
        return val, G

    def truncated(self, mass: float) -> "TrigPoly":
        """The polynomial without its smallest terms, of total ``||A_k||_F`` at most
        ``mass``, which joins the margin (so every bound stays rigorous)."""
        order = np.argsort(self.mag)
        drop = order[np.cumsum(self.mag[order]) <= mass]
        if len(drop) == 0:
            return self
        keep = np.setdiff1d(np.arange(len(self.mag)), drop)
        return TrigPoly(self.freqs[keep], self.coef[keep], self.shape,
                        self.pad + float(self.mag[drop].sum()))

    def derivative(self) -> "TrigPoly":
        """The polynomial of ``dT/dq`` with the new last axis the coordinate: shape + (n,)."""
        c = self.coef[:, :, None] * (1j * self.freqs[:, None, :])
        # |k| <= 2 per coordinate, so the pad grows at most by the largest frequency norm
        kmax = float(np.abs(self.freqs).sum(axis=1).max(initial=0))
        return TrigPoly(self.freqs, c.reshape(len(c), int(np.prod(self.shape)) * self.n),
                        self.shape + (self.n,),
                        self.pad * max(kmax, 1.0))

    def map(self, fn, shape: tuple, gain: float | None = None) -> "TrigPoly":
        """The polynomial of a linear map ``fn`` of the tensor ``(K, *self.shape) → (K, *shape)``,
        with the margin scaled by the map's Frobenius gain: ``gain``, an upper bound of the
        operator norm ``||fn(E)||_F / ||E||_F`` when the caller knows one, else the largest
        ratio over the coefficients and at least 2 (enough for maps of norm <= 2, such as
        the Christoffel symbols' 3/2; a map that amplifies some entries much more than the
        coefficients show, such as a diagonal scaling, must pass its ``gain``)."""
        c = fn(self.coef.reshape((-1,) + self.shape)).reshape(len(self.coef),
                                                             int(np.prod(shape)))
        if gain is None:
            gain = max(2.0, float(np.max(np.sqrt((np.abs(c) ** 2).sum(1))
                                         / np.maximum(self.mag, 1e-300), initial=1.0)))
        return TrigPoly(self.freqs, c, shape, self.pad * float(gain))


def fit(fn, n: int, dims, degree: int, shape: tuple, seed: int = 0) -> TrigPoly:
    """The exact Fourier expansion of ``fn`` (``(B, n) → (B, *shape)``), a trigonometric
    polynomial of degree ``<= degree`` in each coordinate of ``dims`` and constant in the
    others, from a grid of ``2 degree + 1`` points per coordinate.

    Raises:
        ModelError: when ``fn`` is not such a polynomial (checked at random configurations).
    """
    dims = list(dims)
    P = 2 * degree + 1
    d = len(dims)
    axis = 2 * np.pi * np.arange(P) / P
    Q = np.zeros((P ** d, n))
    for j, g in zip(dims, np.meshgrid(*([axis] * d), indexing="ij")):
        Q[:, j] = g.ravel()
    vals = np.asarray(fn(Q), dtype=float).reshape((P,) * d + (-1,))
    if d:
        A = (np.fft.fftn(vals, axes=range(d)) / P ** d).reshape(P ** d, -1)
    else:
        A = vals.reshape(1, -1)
    k1 = np.rint(np.fft.fftfreq(P, 1.0 / P)).astype(int)
    ks = np.array(list(itertools.product(*([k1] * d))), dtype=int).reshape(P ** d, d)
    freqs = np.zeros((len(ks), n), dtype=int)
    freqs[:, dims] = ks
    mag = np.sqrt((np.abs(A) ** 2).sum(1))
    scale = float(mag.sum())
    # the constant term stays, so that even g = 0 (no gravity) is a polynomial of one term
    keep = (mag > 1e-14 * max(scale, 1e-300)) | np.all(freqs == 0, axis=1)
    tail = float(mag[~keep].sum())
    freqs, A = freqs[keep], A[keep]
    # one term per pair +-k: the first non-zero frequency positive, its coefficient doubled
    first = np.array([next((v for v in k if v), 0) for k in freqs], dtype=int)
    half = first >= 0
    A = np.where((first > 0)[:, None], 2 * A, A)[half]
    freqs = freqs[half]
    poly = TrigPoly(freqs, A, tuple(shape), 0.0)
    rng = np.random.default_rng(seed)
    qs = rng.uniform(-np.pi, np.pi, (64, n))
    direct = np.asarray(fn(qs), dtype=float).reshape(64, -1)
    err = float(np.sqrt(((poly(qs).reshape(64, -1) - direct) ** 2).sum(1)).max())
    if err > 1e-8 * (scale + 1e-300) + 1e-300:
        raise ModelError(f"the function is not a trigonometric polynomial of degree {degree} "
                         f"in joints {dims} (expansion error {err:.3g}); no rigorous bound")
    pad = tail + 4 * err + 64 * np.finfo(float).eps * scale
    return TrigPoly(freqs, A, tuple(shape), pad)


# -- convex functionals of a tensor, batched -----------------------------------------------
@dataclass(frozen=True)
class Functional:
    """A convex function of a tensor, evaluated on ``(..., *shape)`` → ``(..., m)`` upper
    bounds (the smallest of the ``m`` is the bound), with ``f(A + E) <= f(A) + c ||E||_F``.
    ``exact`` when its value is the quantity itself (then box centres give valid lower
    values)."""

    name: str
    c: float
    exact: bool


def _sym(X):
    return 0.5 * (X + np.swapaxes(X, -1, -2))


def _f_lmax(X):
    return np.linalg.eigvalsh(_sym(X))[..., -1:]


def _f_neg_lmin(X):
    return -np.linalg.eigvalsh(_sym(X))[..., :1]


def _f_vnorm(X):
    return np.sqrt((X * X).sum(-1))[..., None]


def _f_mnorm(X):
    return np.linalg.svd(X, compute_uv=False)[..., :1]


def _polygon(n: int) -> np.ndarray:
    t = 2 * np.pi * np.arange(_POLYGON) / _POLYGON
    return np.stack([np.cos(t), np.sin(t)], -1) / np.cos(np.pi / _POLYGON)


def _norm2(W):
    """Spectral norms ``(..., 1)`` of the wide matrices ``W`` ``(..., n, m)``, from the
    ``n x n`` Gram matrix (its largest eigenvalue is accurate to round-off relative to it)."""
    G = W @ np.swapaxes(W, -1, -2)
    return np.sqrt(np.maximum(np.linalg.eigvalsh(G)[..., -1:], 0.0))


def _f_tnorm(X):
    """Upper bounds of ``sup_{|x|=1} ||sum_i x_i X[..., :, :, i]||_2``."""
    n = X.shape[-1]
    if n == 2:
        A = np.einsum("...abi,vi->...vab", X, _polygon(2))
        return np.linalg.svd(A, compute_uv=False)[..., 0].max(-1)[..., None]
    b = X.shape[:-3]
    u1 = _norm2(X.reshape(b + (n, n * n)))
    u2 = _norm2(np.swapaxes(X, -3, -2).reshape(b + (n, n * n)))
    u3 = _norm2(np.moveaxis(X, -1, -3).reshape(b + (n, n * n)))
    return np.concatenate([u1, u2, u3], -1)


def _f_t4norm(X):
    """Upper bounds of ``sup_{|w|=|z|=|d|=1} ||sum_jil X[..., :, j, i, l] w_j z_i d_l||``:
    the spectral norms of the four unfoldings ``n x n^3`` (each at least the tensor norm,
    ``w (x) z (x) d`` being a unit vector of ``R^{n^3}``)."""
    n = X.shape[-1]
    b = X.shape[:-4]
    outs = [_norm2(np.moveaxis(X, -4 + a, -4).reshape(b + (n, n ** 3))) for a in range(4)]
    return np.concatenate(outs, -1)


def _maxabs(factor):
    def f(X, ndim):
        return factor * np.abs(X.reshape(X.shape[:X.ndim - ndim] + (-1,))).max(-1)[..., None]
    return f


FUNCTIONALS = {
    "lmax": (Functional("lmax", 1.0, True), lambda X, nd: _f_lmax(X)),
    "neg_lmin": (Functional("neg_lmin", 1.0, True), lambda X, nd: _f_neg_lmin(X)),
    "vnorm": (Functional("vnorm", 1.0, True), lambda X, nd: _f_vnorm(X)),
    "mnorm": (Functional("mnorm", 1.0, True), lambda X, nd: _f_mnorm(X)),
    "tnorm": (Functional("tnorm", 1.0 / np.cos(np.pi / _POLYGON), False),
              lambda X, nd: _f_tnorm(X)),
    "t4norm": (Functional("t4norm", 1.0, False), lambda X, nd: _f_t4norm(X)),
}


def functional(name: str, factor: float = 1.0):
    """``(Functional, fn(X, ndim))`` by name; ``"maxabs"`` takes the textbook ``factor``."""
    if name == "maxabs":
        return Functional("maxabs", float(factor), True), _maxabs(float(factor))
    return FUNCTIONALS[name]


def evaluate(f, ndim: int, X: np.ndarray) -> np.ndarray:
    """The smallest of the upper bounds of ``f`` at ``X`` ``(..., *shape)`` → ``(...)``."""
    return f(X, ndim).min(-1)


def tensor_norm_lower(X: np.ndarray, iters: int = 40) -> tuple[np.ndarray, np.ndarray]:
    """``||sum_i x_i X[..., :, :, i]||_2`` at the unit ``x`` found by the higher-order power
    method (a value attained, so a lower bound of the tensor norm), and that ``x``.

    ``X`` ``(..., n, n, n)`` → values ``(...)``, ``x`` ``(..., n)``.
    """
    n = X.shape[-1]
    lead = X.shape[:-3]
    Xf = X.reshape((-1, n, n, n))
    Xv = Xf.reshape(-1, n * n, n)                                # [(a b), i]
    Xi = np.moveaxis(Xf, -1, -3).reshape(-1, n, n * n)          # [i, (a b)]
    unit = lambda y: y / np.maximum(np.linalg.norm(y, axis=-1, keepdims=True), 1e-300)  # noqa: E731
    # start from the leading right singular vector of the unfolding on the last index
    x = np.linalg.eigh(Xi @ np.swapaxes(Xi, -1, -2))[1][..., :, -1]
    A = (Xv @ x[:, :, None]).reshape(-1, n, n)
    v = np.linalg.eigh(np.swapaxes(A, -1, -2) @ A)[1][..., :, -1]
    u = unit((A @ v[:, :, None])[..., 0])
    # alternating maximisation of the trilinear form T(u, v, x): it never decreases
    last = None
    for it in range(iters):
        A = (Xv @ x[:, :, None]).reshape(-1, n, n)
        v = unit((u[:, None, :] @ A)[:, 0, :])
        Av = (A @ v[:, :, None])[..., 0]
        u = unit(Av)
        x = unit((Xi @ (u[:, :, None] * v[:, None, :]).reshape(-1, n * n, 1))[..., 0])
        if it % 4 == 3:  # converged: the form's value has stopped growing
            now = np.linalg.norm(Av, axis=-1)
            if last is not None and np.all(now - last <= 1e-14 * np.maximum(now, 1e-300)):
                break
            last = now
    A = (Xv @ x[:, :, None]).reshape(-1, n, n)
    val = np.linalg.svd(A, compute_uv=False)[..., 0]
    return val.reshape(lead), x.reshape(lead + (n,))


def _contract(T: np.ndarray, vecs: list, keep: int) -> np.ndarray:
    """``T`` ``(b, n, n, n, n)`` contracted with ``vecs[a]`` ``(b, n)`` on every axis ``a`` but
    ``keep`` → ``(b, n)`` (matrix products: a four-operand einsum is far slower)."""
    X = np.moveaxis(T, 1 + keep, 1)
    for a in reversed([a for a in range(4) if a != keep]):  # the last remaining axis first
        v = vecs[a]
        X = np.matmul(X, v.reshape((len(v),) + (1,) * (X.ndim - 3) + (-1, 1)))[..., 0]
    return X


def tensor4_norm_lower(X: np.ndarray, iters: int = 30) -> np.ndarray:
    """``||sum_jil X[..., :, j, i, l] w_j z_i d_l||`` at unit ``w, z, d`` found by alternating
    maximisation (a value attained, so a lower bound of the 4-tensor's norm).

    ``X`` ``(..., n, n, n, n)`` → ``(...)``."""
    n = X.shape[-1]
    lead = X.shape[:-4]
    T = X.reshape((-1, n, n, n, n))
    unit = lambda y: y / np.maximum(np.linalg.norm(y, axis=-1, keepdims=True), 1e-300)  # noqa: E731
    # start from the leading right singular vector of the output unfolding, split per axis
    # (Y^T u for the leading eigenvector u of the n x n Gram matrix Y Y^T: the same vector
    # as the leading one of the n^3 x n^3 matrix Y^T Y, whose eigh cost 0.1 s a tensor)
    Y = T.reshape(len(T), n, n ** 3)
    u = np.linalg.eigh(Y @ np.swapaxes(Y, -1, -2))[1][..., :, -1]
    v = (u[:, None, :] @ Y)[:, 0, :].reshape(-1, n, n, n)
    vecs = [None] + [unit(np.abs(v).sum(axis=ax) + 1e-3) for ax in ((2, 3), (1, 3), (1, 2))]
    last = None
    for it in range(iters):
        vecs[0] = unit(_contract(T, vecs, 0))
        for a in (1, 2, 3):
            vecs[a] = unit(_contract(T, vecs, a))
        now = np.linalg.norm(_contract(T, vecs, 0), axis=-1)
        if last is not None and np.all(now - last <= 1e-14 * np.maximum(now, 1e-300)):
            break  # the form's value has stopped growing
        last = now
    return np.linalg.norm(_contract(T, vecs, 0), axis=-1).reshape(lead)


# -- branch and bound ------------------------------------------------------------------------
@dataclass(frozen=True)
class BoundResult:
    """The outcome of :func:`branch_and_bound`: ``bound >= sup_q f(T(q))``.

    Attributes:
        bound: the rigorous upper bound.
        lower: the best lower value known at the end (estimate or exact box centre).
        boxes: number of boxes evaluated.
        converged: True when every box was settled within ``rtol`` (else the budget ran out).
        q: ``(n,)`` the centre of the box with the best exact value (None if none).
    """

    bound: float
    lower: float
    boxes: int
    converged: bool
    q: np.ndarray | None


def box_bounds(poly: TrigPoly, fname: str, factor: float, centers: np.ndarray,
               radii: np.ndarray, dims: np.ndarray):
    """Upper bounds of ``f(T)`` over the boxes ``centers + [-radii, radii]`` (``(B, n)``,
    ``(B, len(dims))``), the values at the centres (``(B,)``, exact functionals only), and
    for each box the coordinate (index into ``dims``) whose halving helps most."""
    F, f = functional(fname, factor)
    ndim = len(poly.shape)
    d = len(dims)
    # per box and term, x = sum_j |k_j| r_j bounds the phase change |k . delta|: a term with
    # x < 2 is linearised (remainder x^2/2), the others are not (|e^{ix} - 1| <= min(x, 2))
    S = radii @ np.abs(poly.freqs[:, dims]).T.astype(float)               # (B, K)
    lin = S < 2.0
    val, grad = poly.linearized(centers, dims, lin)
    V = np.array(list(itertools.product((-1.0, 1.0), repeat=d))).reshape(2 ** d, d)
    step = radii[:, None, :] * V[None]                                   # (B, 2^d, d)
    X = val[:, None, :] + step @ grad
    bounds = f(X.reshape(X.shape[:2] + poly.shape), ndim).max(1)          # (B, m)
    rem = np.where(lin, 0.5 * S * S, np.minimum(S, 2.0)) @ poly.mag + poly.pad
    upper = (bounds + F.c * rem[:, None]).min(-1)
    centre = evaluate(f, ndim, val.reshape((-1,) + poly.shape))
    # what each coordinate costs the box: its share of the affine spread and of the remainder
    slope = np.where(lin, S, 1.0) * poly.mag                              # d rem / d x_k
    score = radii * (np.sqrt((grad * grad).sum(-1))
                     + slope @ np.abs(poly.freqs[:, dims]).astype(float))
    return upper, centre, np.argmax(score, axis=1) if d else np.zeros(len(centers), int)


def _chunk_task(args):
    poly, fname, factor, centers, radii, dims = args
    return box_bounds(poly, fname, factor, centers, radii, dims)


def branch_and_bound(poly: TrigPoly, fname: str, lower: float, *, factor: float = 1.0,
                     rtol: float = 0.01, budget: int = 20000, client=None,
                     progress=None, box=None, target: float | None = None) -> BoundResult:
    """A rigorous upper bound of ``sup_q f(T(q))`` over the torus, or over the box ``box``
    (see the module docstring).

    Args:
        poly: the trigonometric polynomial ``T``.
        fname: the functional (``"lmax"``, ``"neg_lmin"``, ``"vnorm"``, ``"mnorm"``,
            ``"tnorm"``, ``"maxabs"`` with ``factor``).
        lower: a value of ``f`` attained somewhere (the sampled estimate).
        rtol: boxes whose bound is within ``rtol`` of the best value are settled.
        budget: the largest number of boxes to evaluate.
        client: a ``dask.distributed.Client`` whose workers evaluate the chunks, or None.
        progress: a callable ``progress(boxes_evaluated)`` or None.
        box: ``(lo, hi)``, each ``(n,)`` [rad]: the supremum over ``lo <= q <= hi`` (the
            joint-limit box), or None for the torus. ``T`` is periodic, so a range of a
            whole turn or more is the torus in that coordinate; ``lower`` must then be a
            value attained inside the box.
        target: boxes whose bound is at most ``target`` are settled too (a caller that
            only needs ``sup <= target``, a proof, stops refining there); None: no target.
    """
    F, _ = functional(fname, factor)
    # the smallest terms cost time and little else: up to 0.2 % of the best value joins the
    # margin
    poly = poly.truncated(0.002 * abs(lower) / F.c)
    dims = poly.active
    n = poly.n
    d = len(dims)
    # chunks small enough that the vertex tensor (chunk, 2^d, P) stays near 16 MB
    chunk = int(max(8, 2_000_000 // max(1, (2 ** d) * int(np.prod(poly.shape)))))
    centers = np.zeros((1, n))
    centers[:, dims] = np.pi
    radii = np.full((1, d), np.pi)
    if box is not None:
        lo, hi = (np.asarray(b, dtype=float).reshape(n) for b in box)
        if not np.all(np.isfinite(lo[dims]) & np.isfinite(hi[dims]) & (lo[dims] <= hi[dims])):
            raise ArgumentError("box", box, f"expected finite lo <= hi on joints "
                                f"{dims.tolist()}, given lo = {lo.tolist()}, hi = {hi.tolist()}")
        # a whole turn or more: the torus (the smaller box, of one turn, is as valid)
        span = np.minimum(hi - lo, 2 * np.pi)
        centers[:, dims] = np.where(hi - lo >= 2 * np.pi, np.pi, (lo + hi) / 2)[dims]
        radii[:] = span[dims] / 2
    # the best bound known on each box: a child lies inside its parent, so the parent's
    # bound holds for it too, and the smaller of the two is kept. Without it a split can
    # loosen the bound (the children's remainders need not be smaller than the parent's),
    # and a larger budget could return a worse bound.
    inherited = np.full(1, np.inf)
    best, best_q = float(lower), None
    settled = -np.inf
    total = 0
    converged = False
    left_over = False  # boxes above the threshold left unsplit when the budget ran out
    scale = float(poly.mag.sum()) + 1e-300
    while True:
        pieces = [(poly, fname, factor, centers[i:i + chunk], radii[i:i + chunk], dims)
                  for i in range(0, len(centers), chunk)]
        if client is None:
            outs = [_chunk_task(p) for p in pieces]
        else:
            outs = client.gather(client.map(_chunk_task, pieces, pure=False))
        upper = np.minimum(np.concatenate([o[0] for o in outs]), inherited)
        centre = np.concatenate([o[1] for o in outs])
        split = np.concatenate([o[2] for o in outs])
        total += len(centers)
        if progress is not None:
            progress(len(centers))
        if F.exact and len(centre):
            i = int(np.argmax(centre))
            if centre[i] > best:
                best, best_q = float(centre[i]), centers[i].copy()
        threshold = best + rtol * abs(best) + 1e-12 * scale
        if target is not None:
            threshold = max(threshold, float(target))
        keep = upper > threshold
        if np.any(~keep):
            settled = max(settled, float(upper[~keep].max()))
        if not np.any(keep):
            converged = not left_over
            break
        if total + 2 * int(keep.sum()) > budget or d == 0:
            # the budget cannot split them all: split the worst that fit (they decide the
            # bound), and the others stay as they are
            room = (budget - total) // 2 if d else 0
            idx = np.flatnonzero(keep)
            idx = idx[np.argsort(-upper[idx], kind="stable")]
            if len(idx) > room:
                settled = max(settled, float(upper[idx[room:]].max()))
                left_over = True
            if room < 1:
                break
            keep = np.zeros_like(keep)
            keep[idx[:room]] = True
        centers, radii = centers[keep], radii[keep]
        j = split[keep]
        rows = np.arange(len(centers))
        half = radii[rows, j] / 2
        radii = radii.copy()
        radii[rows, j] = half
        lo, hi = centers.copy(), centers.copy()
        lo[rows, dims[j]] -= half
        hi[rows, dims[j]] += half
        centers = np.concatenate([lo, hi])
        radii = np.concatenate([radii, radii])
        inherited = np.concatenate([upper[keep], upper[keep]])
    bound = max(settled, best)
    bound = bound + 1e-12 * abs(bound) + 1e-300  # round-off of the last comparisons
    return BoundResult(float(bound), best, total, converged, best_q)
