"""``certify(robot)``: the six properties of SPEC.md section 4, with their constants.

Each constant gets an **estimate** (the worst of ``samples`` random configurations, refined
by Nelder-Mead from the best few) and, for chains of revolute joints, a **rigorous bound**
by branch and bound over boxes of the torus on the exact trigonometric expansion of the
model (:mod:`kinedyn.properties.bounds`, whose docstring states why it is guaranteed).
The estimates come from the compiled kernels (``mass_matrix``, ``mass_matrix_derivatives``,
``gravity_jacobian``, ``coriolis_matrix``); the bounds from the Fourier expansion of
``mass_matrix`` and ``gravity_vector``: two independent routes, so a bound below its
estimate would expose a bug (and the property is then reported as not holding).
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import minimize

import kinedyn as kd
from kinedyn.errors import ArgumentError, ModelError
from kinedyn.properties import articulated as A
from kinedyn.properties import bounds as B
from kinedyn.properties.report import PropertyEntry, PropertyReport

__all__ = ["certify", "DEFAULT_SAMPLES", "DEFAULT_BOXES", "DOMAINS"]

DEFAULT_SAMPLES = 4096
DEFAULT_BOXES = 15000
_CHUNK = 512          # configurations per chunk of the sampling pass
_REFINE_STARTS = 2    # best samples each constant is refined from
_K2_SAMPLES = 256     # samples the estimate of k2 starts from (each costs 2 n dM/dq)
# Without a rigorous proof, M counts as singular (property 1 fails) where a sampled
# lambda_min(M) <= _SINGULAR_RTOL lambda_max(M): the eigenvalues of the computed M carry an
# error of a few eps lambda_max (CRBA's round-off, then eigvalsh, both backward stable), so
# a smaller lambda_min, positive or not, cannot be told from zero. 1e-12 is about 4500 eps,
# a condition number of 1e12; real arms are far from it (the PUMA 560: about 1e-5).
_SINGULAR_RTOL = 1e-12
# The books' entry-wise constants: constant -> (source tensor, factor as a power of n)
_BOOK = {"beta_book": ("M", 1), "k_M_book": ("D", 2), "k_c_book": ("G", 2), "k_g_book": ("Dg", 1)}


# -- what one configuration gives ----------------------------------------------------------
def _christoffel(D: np.ndarray) -> np.ndarray:
    """``Gamma[..., k, j, i] = 1/2 (D[k, j, i] + D[k, i, j] - D[i, j, k])`` from
    ``D[..., a, b, c] = dM_ab/dq_c``, so that ``C(q, x) = sum_i x_i Gamma[..., :, :, i]``."""
    return 0.5 * (D + np.swapaxes(D, -1, -2) - np.swapaxes(D, -3, -1))


_FD_STEP = 1e-4  # [rad or m] central differences of the Christoffel symbols (error ~ h^2)


def _christoffel_derivative(robot, q: np.ndarray) -> np.ndarray:
    """``T[..., a, j, i, l] = d Gamma[..., a, j, i] / dq_l`` at ``q`` ``(B, n)``, by central
    differences of the kernels' ``mass_matrix_derivatives`` (an estimate: the rigorous bound
    differentiates the exact expansion instead)."""
    from kinedyn.dynamics.derivatives import mass_matrix_derivatives

    n = robot.n
    # the 2 n shifted configurations of every row in one call (a Nelder-Mead step asks for
    # one row: 2 n calls of one row each cost more in calls than in arithmetic)
    E = _FD_STEP * np.eye(n)
    shifted = np.concatenate([q[:, None, :] + E[None], q[:, None, :] - E[None]], axis=1)
    D = mass_matrix_derivatives(robot, shifted.reshape(-1, n)).reshape(len(q), 2 * n, n, n, n)
    G = _christoffel(np.moveaxis(D, -3, -1))               # (B, 2n, n, n, n)
    # [..., a, j, i, l]: the difference along l
    return np.moveaxis((G[:, :n] - G[:, n:]) / (2 * _FD_STEP), 1, -1)


def _flat(X):
    return np.abs(X.reshape(len(X), -1)).max(1)


def _quantity(robot, key: str, q: np.ndarray) -> np.ndarray:
    """The value of one constant's function at ``q`` ``(B, n)`` → ``(B,)``."""
    from kinedyn.dynamics.derivatives import gravity_jacobian, mass_matrix_derivatives

    n = robot.n
    if key in ("alpha", "beta", "beta_book"):
        M = kd.mass_matrix(robot, q)
        if key == "beta_book":
            return n * _flat(M)
        ev = np.linalg.eigvalsh(M)
        return ev[:, 0] if key == "alpha" else ev[:, -1]
    if key in ("k_M", "k_M_book", "k_c", "k_c_book"):
        D = np.moveaxis(mass_matrix_derivatives(robot, q), -3, -1)   # [a, b, c] = dM_ab/dq_c
        T = D if key.startswith("k_M") else _christoffel(D)
        return n * n * _flat(T) if key.endswith("book") else B.tensor_norm_lower(T)[0]
    if key == "k":
        return np.linalg.norm(kd.gravity_vector(robot, q), axis=1)
    if key == "k2":
        return B.tensor4_norm_lower(_christoffel_derivative(robot, q))
    Dg = gravity_jacobian(robot, q)
    return n * _flat(Dg) if key == "k_g_book" else np.linalg.svd(Dg, compute_uv=False)[:, 0]


def _quantities(robot, q: np.ndarray, qd: np.ndarray | None = None, qdd=None,
                coriolis=None) -> dict:
    """Per-configuration values of every constant (``q`` ``(B, n)`` → dict of ``(B,)``)."""
    from kinedyn.dynamics.derivatives import gravity_jacobian, mass_matrix_derivatives

    n = robot.n
    M = kd.mass_matrix(robot, q)
    ev = np.linalg.eigvalsh(M)
    D = np.moveaxis(mass_matrix_derivatives(robot, q), -3, -1)   # [a, b, c] = dM_ab/dq_c
    G = _christoffel(D)
    Dg = gravity_jacobian(robot, q)
    flat = _flat
    out = {"alpha": ev[:, 0], "beta": ev[:, -1], "k_M": B.tensor_norm_lower(D)[0],
           "k_c": B.tensor_norm_lower(G)[0],
           "k": np.linalg.norm(kd.gravity_vector(robot, q), axis=1),
           "k_g": np.linalg.svd(Dg, compute_uv=False)[:, 0],
           "beta_book": n * flat(M), "k_M_book": n * n * flat(D), "k_c_book": n * n * flat(G),
           "k_g_book": n * flat(Dg),
           "symmetry_residual": flat(M - np.swapaxes(M, -1, -2))}
    if qd is not None:
        from kinedyn.dynamics.derivatives import mass_matrix_dot

        Md = mass_matrix_dot(robot, q, qd)
        C = (coriolis or kd.coriolis_matrix)(robot, q, qd)
        N = Md - 2 * C
        out["skew_residual"] = flat(N + np.swapaxes(N, -1, -2))
        out["skew_scale"] = np.maximum(flat(Md), flat(C))
        out.update(_regression(robot, q, qd, qdd))
    return out


def _regression(robot, q, qd, qdd) -> dict:
    try:
        from kinedyn.dynamics.regressor import regressor
    except ImportError:
        return {}
    Y = regressor(robot, q, qd, qdd)
    tau = kd.rnea(robot, q, qd, qdd)
    r = np.abs(Y @ robot.inertial_parameters() - tau).max(1)
    return {"regressor_residual": r, "regressor_scale": np.abs(tau).max(1)}


class _Shipped:
    """A robot that crosses to dask workers (a Robot's read-only mappings do not pickle)."""

    def __init__(self, robot) -> None:
        self.robot = robot

    def __reduce__(self):
        r = self.robot
        fields = dict(name=r.name, joints=r.joints, links=r.links, gravity=np.array(r.gravity),
                      tool=np.array(r.tool), base_name=r.base_name, tip_name=r.tip_name,
                      lumped=r.lumped, source=r.source, notes=r.notes)
        return (_rebuild, (fields,))


def _rebuild(fields):
    return _Shipped(kd.Robot(**fields))


def _sample_chunk(shipped, q, qd, qdd, coriolis):
    return _quantities(shipped.robot, q, qd, qdd, coriolis)


# -- the parts of certify ------------------------------------------------------------------
DOMAINS = ("limits", "torus")


@dataclass(frozen=True)
class _Domain:
    """The joint-space box the constants are suprema over: ``[lo, hi]`` per joint.

    ``name`` is ``"limits"`` (the joint-limit box; a revolute joint whose range spans a
    whole turn keeps the turn) or ``"torus"`` (one turn per revolute joint, the limits for
    a prismatic one, which has no torus). ``revolute``: the rigorous bounds apply (revolute
    joints without gear ratios: trigonometric polynomials of period 2 pi in q)."""

    lo: np.ndarray
    hi: np.ndarray
    revolute: bool
    name: str = "torus"

    def clip(self, q):
        return np.clip(q, self.lo, self.hi)

    @property
    def whole_turns(self) -> bool:
        """True when the box is the torus on every revolute joint."""
        return self.name == "torus" or bool(np.all(self.hi - self.lo >= 2 * np.pi - 1e-12))


def _finite(j) -> bool:
    return bool(np.isfinite(j.lower) and np.isfinite(j.upper))


def _default_domain(robot) -> str:
    """``"limits"`` where every joint has finite limits, else ``"torus"``."""
    return "limits" if all(_finite(j) for j in robot.joints) else "torus"


def _domain(robot, domain: str | None = None) -> _Domain:
    explicit = domain is not None
    domain = _default_domain(robot) if domain is None else domain
    lo, hi = np.empty(robot.n), np.empty(robot.n)
    for i, j in enumerate(robot.joints):
        turn = 2 * np.pi / j.gear if j.is_revolute else np.inf
        if not _finite(j) and (domain == "limits" or not j.is_revolute):
            what = ("the joint-limit box needs finite limits on every joint (use "
                    "domain='torus' for revolute joints without limits)"
                    if domain == "limits" else
                    "a prismatic joint has no torus: the constants are suprema over its "
                    "limits, which must be finite")
            msg = (f"joint {j.name!r} is {j.kind} with no finite limits [{j.lower}, "
                   f"{j.upper}]: {what}")
            if explicit:
                raise ArgumentError("domain", domain, msg)
            raise ModelError(msg, j.name, (j.lower, j.upper))
        if j.is_revolute and (domain == "torus" or j.upper - j.lower >= turn):
            lo[i], hi[i] = -turn / 2, turn / 2  # one turn (of gear * q for a geared joint)
        else:
            lo[i], hi[i] = j.lower, j.upper
    # (the rigorous bounds need the torus of period 2 pi in q: no gear ratios)
    return _Domain(lo, hi, robot.all_revolute and all(j.gear == 1.0 for j in robot.joints),
                   domain)


def _check(robot, samples, seed, method, client, boxes, rtol, domain):
    if not isinstance(robot, kd.Robot):
        raise ArgumentError("robot", robot, f"expected a kinedyn.Robot, given "
                            f"{type(robot).__name__}")
    if robot.is_symbolic:
        raise ModelError(f"robot {robot.name!r} is symbolic: certify needs numbers "
                         "(substitute the parameters first)", robot.name)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or samples < 16:
        raise ArgumentError("samples", samples, "must be an integer >= 16")
    if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))
                             or seed < 0):
        raise ArgumentError("seed", seed, "must be None or an integer >= 0")
    if method not in ("auto", "bound", "sampled"):
        raise ArgumentError("method", method, "must be 'auto', 'bound' or 'sampled'")
    # (the bounds fit trigonometric polynomials of period 2 pi in q: no gear)
    if method == "bound" and not (robot.all_revolute
                                  and all(j.gear == 1.0 for j in robot.joints)):
        raise ArgumentError("method", method, f"rigorous bounds need revolute joints only; "
                            f"{robot.name!r} has {robot.kind_string} (use 'auto' or 'sampled')")
    if client is not None and not (hasattr(client, "map") and hasattr(client, "gather")):
        raise ArgumentError("client", client, "must be a dask.distributed.Client or None")
    if isinstance(boxes, bool) or not isinstance(boxes, (int, np.integer)) or boxes < 1:
        raise ArgumentError("boxes", boxes, "must be an integer >= 1")
    if not (isinstance(rtol, (int, float)) and 0 < rtol < 1):
        raise ArgumentError("rtol", rtol, "must be a number in (0, 1)")
    if domain is not None and domain not in DOMAINS:
        raise ArgumentError("domain", domain, "must be None (the default: 'limits' where "
                            "every joint has finite limits, else 'torus'), 'limits' or 'torus'")


def _bar(progress, total, desc):
    from kinedyn._progress import tqdm_class

    tqdm = tqdm_class() if progress else None  # (the notebook bar where one is drawn)
    if tqdm is None:
        return None
    return tqdm(total=total, desc=desc, leave=False, unit="" if desc else None)


def _sample(robot, dom, samples, rng, client, coriolis, progress) -> tuple[dict, dict]:
    n = robot.n
    q = rng.uniform(dom.lo, dom.hi, (samples, n))
    qd = rng.standard_normal((samples, n))
    qdd = rng.standard_normal((samples, n))
    pieces = [(q[i:i + _CHUNK], qd[i:i + _CHUNK], qdd[i:i + _CHUNK])
              for i in range(0, samples, _CHUNK)]
    bar = _bar(progress, samples, "samples")
    if client is None:
        outs = []
        for p in pieces:
            outs.append(_quantities(robot, *p, coriolis))
            bar is not None and bar.update(len(p[0]))
    else:
        shipped = client.scatter(_Shipped(robot), broadcast=True)
        futs = client.map(_sample_chunk, [shipped] * len(pieces), *zip(*pieces),
                          [coriolis] * len(pieces), pure=False)
        outs = client.gather(futs)
        bar is not None and bar.update(samples)
    bar is not None and bar.close()
    vals = {k: np.concatenate([o[k] for o in outs]) for k in outs[0]}
    return vals, {"q": q, "qd": qd}


def _refine(robot, dom, key, q0s, sign) -> tuple[float, np.ndarray]:
    """The best of Nelder-Mead runs maximising ``sign * quantity[key](q)`` from ``q0s``."""
    def f(x):
        return -sign * float(_quantity(robot, key, dom.clip(x)[None])[0])

    best_v, best_q = -np.inf, None
    for q0 in q0s:
        res = minimize(f, q0, method="Nelder-Mead",
                       options={"xatol": 1e-10, "fatol": 1e-14, "maxfev": max(200, 40 * robot.n)})
        for v, x in ((-res.fun, dom.clip(res.x)), (-f(q0), q0)):
            if v > best_v:
                best_v, best_q = v, x
    return sign * best_v, best_q


def _estimates(robot, dom, vals, pts) -> tuple[dict, dict]:
    est, worst = {}, {}
    keys = ["alpha", "beta", "k_M", "k_c", "k", "k_g", "k2", *_BOOK]
    for key in keys:
        sign = -1.0 if key == "alpha" else 1.0
        if key == "k2":  # (2 n derivative evaluations per sample: on the first few only)
            qs = pts["q"][:_K2_SAMPLES]
            order = np.argsort(-_quantity(robot, "k2", qs))[:_REFINE_STARTS]
            v, q = _refine(robot, dom, key, qs[order], sign)
        else:
            order = np.argsort(-sign * vals[key])[:_REFINE_STARTS]
            v, q = _refine(robot, dom, key, pts["q"][order], sign)
        est[key] = v
        worst[key] = {"q": q.tolist(), "value": v}
    i = int(np.argmax(vals["symmetry_residual"]))
    est["symmetry_residual"] = float(vals["symmetry_residual"][i])
    worst["symmetry_residual"] = {"q": pts["q"][i].tolist(), "value": est["symmetry_residual"]}
    for key in ("skew_residual", "regressor_residual"):
        if key in vals:
            i = int(np.argmax(vals[key]))
            est[key] = float(vals[key][i])
            worst[key] = {"q": pts["q"][i].tolist(), "qd": pts["qd"][i].tolist(),
                          "value": est[key]}
    return est, worst


def _models(robot):
    """The exact Fourier expansions: M, dM/dq, Christoffel symbols and their dq, g, dg/dq."""
    n = robot.n
    PM = B.fit(lambda Q: kd.mass_matrix(robot, Q), n, range(1, n), 2, (n, n))
    PD = PM.derivative()
    PG = PD.map(_christoffel, (n, n, n))
    Pg = B.fit(lambda Q: kd.gravity_vector(robot, Q), n, range(n), 1, (n,))
    PDg = Pg.derivative()
    return {"M": PM, "D": PD, "G": PG, "dG": PG.derivative(), "g": Pg, "Dg": PDg}


# constant -> (expansion, functional, weight of the box budget)
# (alpha's unscaled route proves little on an arm with a light wrist: the scaled one, with
# the budget of _ALPHA_SCALED, is the one that does)
_PLAN = {"beta": ("M", "lmax", 1.0), "alpha": ("M", "neg_lmin", 0.1),
         "k_M": ("D", "tnorm", 0.3), "k_c": ("G", "tnorm", 0.3), "k": ("g", "vnorm", 1.0),
         "k_g": ("Dg", "mnorm", 1.0), "beta_book": ("M", "maxabs", 0.3),
         "k_M_book": ("D", "maxabs", 0.1), "k_c_book": ("G", "maxabs", 0.1),
         "k_g_book": ("Dg", "maxabs", 0.5), "k2": ("dG", "t4norm", 0.05)}


# weight of the box budget of alpha's scaled, shifted route: it proves little where the
# articulated-body route does not (panda: nothing in 15000 boxes, 16 s of an 85 s run), and
# on the PUMA 560 and the UR5 the articulated route is the better one
_ALPHA_SCALED = 0.3

# A box of the Fourier route costs 2^d vertices times the size of the tensor (d the joints
# the expansion depends on): the budget ``boxes`` is that of a 6-DoF arm whose M depends on
# 5 joints (the PUMA 560), and a costlier arm gets the boxes of the same work (the Panda's
# M: 2^6 x 7^2 against 2^5 x 6^2, 0.37 of the boxes). Never more boxes than ``boxes``.
_REF_JOINTS, _REF_N = 5, 6


def _fourier_budget(poly, boxes: int, weight: float) -> int:
    """The box budget of one constant of the Fourier route (see ``_REF_JOINTS``)."""
    d, m = len(poly.active), len(poly.shape)
    work = 2.0 ** d * float(np.prod(poly.shape))
    ref = 2.0 ** _REF_JOINTS * float(_REF_N) ** m
    return max(1, int(boxes * weight * min(1.0, ref / work)))


def _scaled_alpha(polys, q, budget, rtol, client, box=None,
                  alpha_est=None) -> tuple[float, B.BoundResult | None]:
    """A rigorous lower bound of alpha through ``S_t = D^-1/2 (M - t I) D^-1/2``, ``D`` the
    mean diagonal of M over the torus: ``M - t I = D^1/2 S_t D^1/2``, so ``lambda_min(S_t)
    >= -b`` gives ``lambda_min(M) >= t - b max(D)`` (``b > 0``) or ``>= t + |b| min(D)``
    (``b <= 0``). The scaling keeps the light wrist links from being swamped by the
    remainders of the heavy ones, and the shift ``t``, a fraction of the sampled
    ``alpha_est``, makes the branch and bound a proof of ``M >= t I``: boxes where ``S_t``
    is shown positive definite are settled at once (its ``target``), so the budget goes
    where M comes near ``t I``. ``t`` climbs 0.5, 0.8, 0.95 of ``alpha_est`` while the
    budget proves it (or, when 0.5 fails, tries 0.2 and 0.05 with what is left);
    ``alpha_est`` None: ``t = 0`` only. (Without a proof, ``b > 0``, the bound is
    ``t - b max(D)``: ``S_t >= -b I`` gives ``M >= t I - b D``, whose least eigenvalue
    uses the largest ``D``.)

    The round-off margin of the expansion scales by the map's Frobenius gain ``max_ij
    w_i w_j = 1 / min(D)``, so a diagonal entry lost in the round-off of the heavy ones
    proves nothing. ``(-inf, None)`` (no bound) when a mean diagonal entry is not positive:
    then ``M_jj(q) = 0`` everywhere (a joint that moves no inertia), M is singular, and
    there is nothing to scale by."""
    PM = polys["M"]
    n = PM.shape[0]
    zero = np.all(PM.freqs == 0, axis=1)
    diag = np.diagonal(PM.coef[zero].real.sum(0).reshape(n, n)).copy()
    if not diag.min() > 0:
        return -np.inf, None
    w = 1.0 / np.sqrt(diag)
    eye = np.eye(n).reshape(-1)
    shift = alpha_est is not None and alpha_est > 0
    ladder, down = ([0.5, 0.8, 0.95], [0.2, 0.05]) if shift else ([0.0], [])
    best, best_res, left, first = -np.inf, None, int(budget), True
    while ladder:
        t = ladder.pop(0) * (alpha_est if shift else 0.0)
        coef = PM.coef.copy()
        coef[zero] -= t * eye  # (the constant term: M - t I)
        PMt = B.TrigPoly(PM.freqs, coef, PM.shape, PM.pad)
        PS = PMt.map(lambda A: A * w[:, None] * w[None, :], (n, n), gain=float(w.max() ** 2))
        lower = -float(np.linalg.eigvalsh(PS(q))[:, 0].min())
        res = B.branch_and_bound(PS, "neg_lmin", lower, rtol=rtol, budget=max(1, left),
                                 client=client, box=box, target=0.0 if t > 0 else None)
        left -= res.boxes
        b = res.bound
        a = t - b * float(diag.max()) if b > 0 else t - b * float(diag.min())
        if a > best:
            best, best_res = a, res
        if left < 1:
            break
        if b > 0:  # t not proved: climb no further; below the first rung, try lower ones
            ladder = down if first else []
        first = False
    return best, best_res


_ALPHA_ARTICULATED = 1.0  # weight of alpha's articulated-body budget (cheap: ~0.3 ms a box)


def _chain(robot) -> A.Chain | None:
    """The articulated-body route's chain, or None where it does not apply (a joint that is
    not revolute, a model its chain does not reproduce)."""
    try:
        return A.chain(robot)
    except ModelError:
        return None


def _articulated_alpha(ch, dom, alpha_est, boxes) -> tuple[float, A.AlphaBound | None]:
    """alpha's bound by the articulated-body recursion (:mod:`kinedyn.properties.articulated`)
    on the chain ``ch`` (:func:`_chain`): each pivot against its own body, so the wrist of a
    6- or 7-DoF arm is not lost in the round-off of the shoulder. ``(-inf, None)`` where it
    does not apply (no chain, or no positive estimate to aim at)."""
    if ch is None or not alpha_est > 0:
        return -np.inf, None
    res = A.alpha_bound(ch, (dom.lo, dom.hi), alpha_est,
                        budget=max(1, int(_ALPHA_ARTICULATED * boxes)))
    return res.bound, res


_BETA_ARTICULATED = 0.5  # weight of beta's articulated-body budget
_FALLBACK = 0.1  # the Fourier routes' share of alpha's and beta's boxes where a chain exists


def _articulated_beta(ch, dom, beta_est, boxes) -> tuple[float, A.AlphaBound | None]:
    """beta's bound by the mirror of the articulated-body recursion (``t I - M`` is the mass
    matrix of the chain with negated inertias): ``(inf, None)`` where it does not apply."""
    if ch is None or not beta_est > 0:
        return np.inf, None
    res = A.beta_bound(ch, (dom.lo, dom.hi), beta_est,
                       budget=max(1, int(_BETA_ARTICULATED * boxes)))
    return res.bound, res


def _bounds(robot, est, boxes, rtol, client, progress, q, dom=None,
            routes=None) -> tuple[dict, dict]:
    """The rigorous bounds of every constant over ``dom`` (None: the torus); ``routes``, a
    dict or None, receives for alpha and beta the name of the route that gave the bound."""
    dom = _domain(robot, "torus") if dom is None else dom
    routes = {} if routes is None else routes
    polys = _models(robot)
    n = robot.n
    out, info = {}, {}
    ch = _chain(robot)
    # where the articulated-body route applies, the Fourier routes of alpha and beta are
    # the fall-back and get _FALLBACK of their boxes (on the Panda they proved nothing, or
    # 3 times less, in 30 of 90 s); the choice depends on the model, not on the budget, so
    # a larger budget still never gives a worse bound
    fallback = _FALLBACK if ch is not None else 1.0
    bar = _bar(progress, len(_PLAN) + 1, "bounds")
    for key, (src, fname, weight) in _PLAN.items():
        weight = weight * (fallback if key in ("alpha", "beta") else 1.0)
        factor = float(n ** _BOOK[key][1]) if key in _BOOK else 1.0
        lower = -est[key] if key == "alpha" else est[key]
        res = B.branch_and_bound(polys[src], fname, lower, factor=factor, rtol=rtol,
                                 budget=_fourier_budget(polys[src], boxes, weight),
                                 client=client, box=(dom.lo, dom.hi))
        out[key] = -res.bound if key == "alpha" else res.bound
        info[key] = res
        bar is not None and bar.update(1)
    for key in ("alpha", "beta"):
        routes[key] = f"Fourier expansion ({info[key].boxes} boxes)"
    # (every route runs on its own budget and the best bound is kept, so a larger budget
    # never gives a worse bound)
    a_s, res = _scaled_alpha(polys, q, _fourier_budget(polys["M"], boxes,
                                                       _ALPHA_SCALED * fallback),
                             rtol, client, (dom.lo, dom.hi), est["alpha"])
    if res is not None and a_s > out["alpha"]:
        # (the route that gave alpha's bound is the one whose budget the notes report)
        out["alpha"], info["alpha"] = a_s, res
        routes["alpha"] = f"scaled Fourier expansion ({res.boxes} boxes)"
    a_r, res = _articulated_alpha(ch, dom, est["alpha"], boxes)
    # (a proof below the working precision of M, _SINGULAR_RTOL lambda_max, is one about the
    # exact model only: the computed M cannot be told from singular there, so it is not used)
    if res is not None and a_r > out["alpha"] and a_r > _SINGULAR_RTOL * abs(est["beta"]):
        out["alpha"], info["alpha"] = a_r, res
        routes["alpha"] = f"articulated-body recursion ({res.boxes} boxes)"
    b_r, res = _articulated_beta(ch, dom, est["beta"], boxes)
    if res is not None and b_r < out["beta"]:
        out["beta"], info["beta"] = b_r, res
        routes["beta"] = f"articulated-body recursion, mirrored ({res.boxes} boxes)"
    # M's expansion is symmetric to within its margin: sum_k ||A_k - A_k^T||_F + its pad
    # bounds max_q ||M(q) - M(q)^T||_F, a proof of the symmetry of the model
    PM = polys["M"]
    A = PM.coef.reshape((-1, n, n))
    out["symmetry_residual"] = float(np.sqrt((np.abs(A - np.swapaxes(A, 1, 2)) ** 2)
                                             .sum((1, 2))).sum() + 2 * PM.pad)
    bar is not None and bar.update(1)
    bar is not None and bar.close()
    return out, info


# -- the public function -------------------------------------------------------------------
def certify(robot, *, samples: int = DEFAULT_SAMPLES, seed: int | None = None,
            method: str = "auto", client=None, boxes: int = DEFAULT_BOXES, rtol: float = 0.01,
            progress: bool = False, domain: str | None = None,
            _coriolis=None) -> PropertyReport:
    """Certify the properties 1 to 6 of SPEC.md section 4 for ``robot``, with their constants.

    Args:
        robot: the :class:`~kinedyn.Robot` (numeric).
        samples: random configurations (and velocities, accelerations) to sample.
        seed: seed of the samples; None draws one (recorded in the report).
        method: ``"auto"`` (rigorous bounds where the theory applies: revolute joints only),
            ``"bound"`` (the same, an error if it does not apply) or ``"sampled"``
            (estimates only, no bounds).
        client: a ``dask.distributed.Client``: the chunks of samples and of boxes run on its
            workers (``pip install kinedyn[dask]``); the report equals the local one.
        boxes: budget of boxes of the branch and bound for each constant (scaled per
            constant by the cost of its functional); when it runs out the bound is still
            rigorous, only looser, and its gap to the estimate says how much.
        rtol: boxes whose bound is within ``rtol`` (relative) of the estimate are settled.
        progress: show tqdm progress bars (stderr).
        domain: where the constants are suprema: ``"limits"`` (the joint-limit box) or
            ``"torus"`` (one turn of every revolute joint; a prismatic joint keeps its
            limits, which must be finite). None (default): ``"limits"`` where every joint
            has finite limits, else ``"torus"``. A revolute range of a whole turn or more
            is the torus in that joint. The samples, the refinement and the boxes of the
            branch and bound all stay in the domain; the report records it.

    Returns:
        A :class:`~kinedyn.properties.PropertyReport`. Its constants (SPEC.md): ``alpha``,
        ``beta``, ``k_M`` [kg m^2 and kg per rad or m], ``k_c``, ``k`` [N m or N], ``k_g``,
        the textbooks' ``beta_book``, ``k_M_book``, ``k_c_book``, ``k_g_book``, and the
        residuals ``symmetry_residual``, ``skew_residual`` (max ``|N + N^T|``,
        ``N = Mdot - 2 C``), ``regressor_residual`` (max ``|Y theta - tau|``).

    >>> import kinedyn as kd
    >>> from kinedyn.properties import certify
    >>> rep = certify(kd.models.planar2r(), samples=256, seed=1)
    >>> rep.holds, rep[2].method
    ('sampled', 'bound')
    >>> bool(rep[2].bound["alpha"] <= rep[2].estimate["alpha"] <= rep[2].estimate["beta"]
    ...      <= rep[2].bound["beta"])
    True
    """
    _check(robot, samples, seed, method, client, boxes, rtol, domain)
    t0 = time.perf_counter()
    dom = _domain(robot, domain)
    if seed is None:
        seed = int(np.random.SeedSequence().entropy % (2 ** 32))
    rng = np.random.default_rng(seed)
    vals, pts = _sample(robot, dom, int(samples), rng, client, _coriolis, progress)
    est, worst = _estimates(robot, dom, vals, pts)
    bnd, info, why, routes = None, {}, "", {}
    if method != "sampled" and dom.revolute:
        try:
            bnd, info = _bounds(robot, est, int(boxes), float(rtol), client, progress,
                                pts["q"], dom, routes)
        except ModelError as exc:  # the model is not the trigonometric polynomial of theory
            if method == "bound":
                raise
            why = f"no rigorous bounds: {exc}"
    entries = _entries(robot, dom, vals, est, worst, bnd, info)
    notes = [_domain_note(robot, dom, bnd)] + ([why] if why else [])
    if bnd is not None:
        notes.append("bounds: branch and bound over boxes of the domain on the exact Fourier "
                     "expansion of M and g (degree <= 2 and <= 1 per joint), with a Taylor "
                     "remainder; see kinedyn.properties.bounds; alpha also by the "
                     "articulated-body recursion of M - alpha I on boxes, and beta by its "
                     "mirror (the best of the routes; kinedyn.properties.articulated). "
                     "Routes that gave the bounds: " +
                     "; ".join(f"{k} by the {r}" for k, r in routes.items()) +
                     ", the others by the Fourier expansion. Unsettled budgets: " +
                     (", ".join(k for k, r in info.items() if not r.converged) or "none"))
    return PropertyReport(robot.name, robot.n, robot.kind_string, tuple(entries), int(samples),
                          int(seed), time.perf_counter() - t0, tuple(notes), dom.name,
                          tuple((float(a), float(b)) for a, b in zip(dom.lo, dom.hi)))


def _domain_note(robot, dom, bnd) -> str:
    box = ", ".join(f"{j.name} [{a:.4g}, {b:.4g}]" for j, a, b in zip(robot.joints, dom.lo,
                                                                        dom.hi))
    if dom.name == "limits":
        where = ("suprema over the joint-limit box (domain='limits'; " +
                 ("every revolute range spans a whole turn, so it is the torus; "
                  if dom.whole_turns else "") + f"sampled uniformly in it): {box}")
    else:
        where = ("suprema over the torus of the revolute joints (domain='torus', sampled "
                 "uniformly on one turn)" +
                 ("" if robot.all_revolute else f" and the limits of the others: {box}"))
    if dom.revolute:
        return where + "; " + ("rigorous bounds over the same box" if bnd is not None
                               else "no rigorous bounds")
    sliding = [f"{j.name} ({j.kind})" for j in robot.joints if not j.is_revolute]
    return (f"{where}; joints that slide, {', '.join(sliding)}: alpha, beta, k_M, k_c, k and "
            "k_g "
            "are suprema over the limit box only (SPEC.md: for k_c, k, k_g the constants "
            "exist on the whole joint space for revolute joints only); estimates sampled, no "
            "rigorous bounds")


def _definiteness(robot, est, worst, a_b, where="torus") -> tuple[bool, str, bool, str]:
    """``(symmetric, why M is not positive definite or "", proven on the torus, the words of
    property 1)``.

    A rigorous lower bound ``a_b > 0`` proves it (its margins cover the round-off of the
    expansion, and the scaled route of :func:`_scaled_alpha` measures each joint against its
    own inertia, so a light tip is proven too). Without a proof the samples decide, and
    they cannot tell ``lambda_min(M) <= _SINGULAR_RTOL lambda_max(M)`` from zero: M is then
    reported singular to working precision."""
    alpha, beta = est["alpha"], est["beta"]
    floor = _SINGULAR_RTOL * abs(beta)
    words = []
    symmetric = est["symmetry_residual"] <= 1e-12 * max(1.0, beta)
    if not symmetric:
        words.append(f"M is not symmetric: max |M - M^T| = {est['symmetry_residual']:.3g}")
    if a_b is not None and a_b > 0:
        words.append(f"lambda_min(M) >= {a_b:.3g} > 0 on the whole {where} (rigorous)")
        if alpha < a_b - 1e-9 * abs(alpha):
            words.append(f"but a sampled lambda_min(M) = {alpha:.3g} is below that bound: the "
                         "two routes disagree (a bug)")
        return symmetric, "", True, "; ".join(words)
    if not alpha > floor:
        q = np.asarray(worst["alpha"]["q"], dtype=float)
        v = np.linalg.eigh(kd.mass_matrix(robot, q))[1][:, 0]
        j = int(np.argmax(np.abs(v)))
        why = ("M is not positive definite" if alpha < -floor else
               "M is singular to working precision")
        words.append(f"{why}: lambda_min(M) = {alpha:.3g} at q = {np.round(q, 4).tolist()}, "
                     f"not above {_SINGULAR_RTOL:g} lambda_max(M) (lambda_max = {beta:.3g})"
                     + ("" if a_b is None else f", and the bound {a_b:.3g} proves nothing")
                     + f"; its eigenvector {np.round(v, 3).tolist()} is mostly joint "
                     f"{robot.joints[j].name!r} (does that joint move any inertia?)")
        return symmetric, why, False, "; ".join(words)
    words.append(f"positive definite at every sample: lambda_min(M) >= {alpha:.3g} = "
                 f"{alpha / beta:.2g} lambda_max(M) (singular below {_SINGULAR_RTOL:g})" +
                 ("" if a_b is None else f"; the bound {a_b:.3g} does not prove it"))
    return symmetric, "", False, "; ".join(words)


def _entries(robot, dom, vals, est, worst, bnd, info) -> list[PropertyEntry]:
    pick = lambda *keys: {k: est[k] for k in keys if k in est}  # noqa: E731
    pickb = lambda *keys: None if bnd is None else {k: bnd[k] for k in keys}  # noqa: E731
    pickw = lambda *keys: {k: worst[k] for k in keys if k in worst}  # noqa: E731

    def consistent(*keys):
        """Estimates inside their bounds (two independent routes agree)."""
        if bnd is None:
            return True
        tol = 1e-9
        for k in keys:
            e, b = est[k], bnd[k]
            if (k == "alpha" and e < b - tol * abs(e)) or (k != "alpha" and e > b + tol * abs(e)):
                return False
        return True

    box = "" if dom.whole_turns and dom.revolute else " (on the limit box)"
    a_b = None if bnd is None else bnd["alpha"]
    where = "joint-limit box" if dom.name == "limits" and not dom.whole_turns else "torus"
    symmetric, singular, pd_proven, note1 = _definiteness(robot, est, worst, a_b, where)
    def verdict(ok, proved) -> str:
        return "unproved" if not ok else ("proved" if proved else "sampled")

    finite = lambda *keys: bnd is not None and all(  # noqa: E731
        bnd.get(k) is not None and np.isfinite(bnd[k]) for k in keys)
    sym_b = None if bnd is None else bnd.get("symmetry_residual")
    sym_proved = sym_b is not None and sym_b <= 1e-12 * max(1.0, est["beta"])
    ok1 = bool(symmetric and not singular and consistent("alpha"))
    e1 = PropertyEntry(
        1, "M symmetric positive definite",
        verdict(ok1, pd_proven and sym_proved),
        "bound" if pd_proven else "sampled",
        {"min_eigenvalue": est["alpha"], "symmetry_residual": est["symmetry_residual"]},
        None if bnd is None else {"min_eigenvalue": a_b, "symmetry_residual": sym_b},
        {"min_eigenvalue": worst["alpha"], "symmetry_residual": worst["symmetry_residual"]},
        note1)
    keys2 = ("alpha", "beta", "k_M", "beta_book", "k_M_book")
    note2 = "*_book: the textbook's entry-wise constants n max|M_ij|, n^2 max|dM_ij/dq_k|"
    est2, bnd2, gone = pick(*keys2), pickb(*keys2), {}
    if singular:
        # alpha I <= M holds with alpha = 0 only, and the property asks for alpha > 0: a
        # sampled 1e-17 is not a constant to design with
        gone["alpha"] = f"{singular} (property 1), so no alpha > 0 with alpha I <= M exists"
        est2["alpha"] = None
        if bnd2 is not None:
            bnd2["alpha"] = None
        note2 = f"alpha: not available: {gone['alpha']}; {note2}"
    e2 = PropertyEntry(
        2, "alpha I <= M <= beta I, M Lipschitz (k_M)" + box,
        verdict(not singular and est["alpha"] <= est["beta"] < np.inf and consistent(*keys2),
                pd_proven and finite("beta", "k_M")),
        "bound" if pd_proven else "sampled", est2, bnd2, pickw(*keys2), note2,
        unavailable=gone)
    if "skew_residual" in est:
        scale = float(np.max(vals["skew_scale"]))
        ok3 = est["skew_residual"] <= 1e-9 * max(1.0, scale)
        note3 = (f"max |N + N^T| over {len(vals['skew_residual'])} random (q, qd), Mdot exact "
                 f"(mass_matrix_dot); round-off level is 1e-9 x {max(1.0, scale):.3g}")
    else:
        ok3, note3 = False, "not checked"
    e3 = PropertyEntry(3, "Mdot - 2C skew-symmetric", verdict(ok3, False), "sampled",
                       pick("skew_residual"), None, pickw("skew_residual"), note3)
    keys4 = ("k_c", "k_c_book", "k2")
    e4 = PropertyEntry(4, "||C(q, x) y|| <= k_c ||x|| ||y||, C Lipschitz (k1 = k_c, k2)" + box,
                       verdict(np.isfinite(est["k_c"]) and consistent(*keys4), finite("k_c")),
                       "bound" if bnd is not None else "sampled", pick(*keys4), pickb(*keys4),
                       pickw(*keys4),
                       "k_c = sup_q sup_|x|=1 ||C(q, x)||_2 (Christoffel C); k_c_book = "
                       "n^2 max|C_kij| over the Christoffel symbols; ||C(x, z) w - C(y, v) w||"
                       " <= k1 ||z - v|| ||w|| + k2 ||x - y|| ||w|| ||z|| with k1 = k_c (C is "
                       "linear in z) and k2 = sup_q of the norm of the 4-tensor dC_kij/dq_l "
                       "(its estimate by central differences of the kernels)")
    keys5 = ("k", "k_g", "k_g_book")
    e5 = PropertyEntry(5, "||g(q)|| <= k, g Lipschitz (k_g)" + box,
                       verdict(np.isfinite(est["k"]) and consistent(*keys5),
                               finite("k", "k_g")),
                       "bound" if bnd is not None else "sampled", pick(*keys5), pickb(*keys5),
                       pickw(*keys5), "k_g = sup_q ||dg/dq||_2; k_g_book = n max|dg_i/dq_j|")
    if "regressor_residual" in est:
        scale = float(np.max(vals["regressor_scale"]))
        e6 = PropertyEntry(6, "M qdd + C qd + g = Y(q, qd, qdd) theta",
                           verdict(est["regressor_residual"] <= 1e-9 * max(1.0, scale), False),
                           "sampled",
                           pick("regressor_residual"), None, pickw("regressor_residual"),
                           f"max |Y theta - rnea| over the samples (|tau| up to {scale:.3g})")
    else:
        e6 = PropertyEntry(6, "M qdd + C qd + g = Y(q, qd, qdd) theta", "unproved", "sampled", {},
                           None, {}, "not yet checked: kinedyn.dynamics.regressor is not "
                           "available", checked=False)
    return [e1, e2, e3, e4, e5, e6]
