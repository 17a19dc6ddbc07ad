"""Excitation trajectories: periodic finite Fourier series per joint (Swevers et al., 1997).

Joint ``i`` follows, with base frequency ``ω_f = 2π / T`` and ``L`` harmonics,

    q_i(t)   = q0_i + Σ_l  a_il / (ω_f l) sin(ω_f l t) − b_il / (ω_f l) cos(ω_f l t)
    q̇_i(t)   =        Σ_l  a_il cos(ω_f l t) + b_il sin(ω_f l t)
    q̈_i(t)   =        Σ_l −a_il ω_f l sin(ω_f l t) + b_il ω_f l cos(ω_f l t)

The motion is periodic (so measurements can be averaged over periods and the spectrum of the
excitation is known), and the limits are enforced through the sufficient bounds
``|q_i − q0_i| ≤ Σ_l r_il / (ω_f l)``, ``|q̇_i| ≤ Σ_l r_il``, ``|q̈_i| ≤ Σ_l ω_f l r_il`` with
``r_il = sqrt(a_il² + b_il²)``, which hold at every instant, not only at sampled ones.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinedyn._call import as_robot
from kinedyn.errors import ArgumentError, ShapeError
from kinedyn.identification import _linear
from kinedyn.identification.base import (BaseParameters, _limits, _rng, base_parameters,
                                         check_base)

__all__ = ["FourierExcitation", "fourier_excitation", "excitation_limits"]


@dataclass(frozen=True)
class FourierExcitation:
    """A periodic Fourier-series trajectory; call it with times to get ``(q, qd, qdd)``.

    Attributes:
        period: ``T`` [s]; ``omega = 2π / T`` [rad/s] is the base frequency.
        q0: ``(n,)`` offsets [rad or m].
        a, b: ``(n, L)`` coefficients [rad/s or m/s] (velocity amplitudes).
        cond: condition number of the stacked base regressor over one period at
            ``samples`` instants (None if not computed).
        cond_initial: the same for the starting point of the optimisation.
        samples: number of instants per period used for ``cond``.
        iterations: optimiser iterations (0 without optimisation).
        message: the optimiser's message.
    """

    period: float
    q0: np.ndarray
    a: np.ndarray
    b: np.ndarray
    cond: float | None = None
    cond_initial: float | None = None
    samples: int = 0
    iterations: int = 0
    message: str = ""

    @property
    def omega(self) -> float:
        return 2.0 * np.pi / self.period

    @property
    def n(self) -> int:
        return self.q0.shape[0]

    @property
    def harmonics(self) -> int:
        return self.a.shape[1]

    def __call__(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(q, qd, qdd)`` at times ``t`` ``(...)`` [s], each ``(..., n)``."""
        t = np.asarray(t, dtype=float)
        if not np.all(np.isfinite(t)):
            raise ShapeError("t", "finite values", None, "non-finite times")
        w = self.omega * np.arange(1, self.harmonics + 1)          # (L,)
        wt = t[..., None] * w                                         # (..., L)
        s, c = np.sin(wt), np.cos(wt)
        q = self.q0 + (s / w) @ self.a.T - (c / w) @ self.b.T
        qd = c @ self.a.T + s @ self.b.T
        qdd = (-s * w) @ self.a.T + (c * w) @ self.b.T
        return q, qd, qdd

    def bounds(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Guaranteed bounds ``(|q − q0|, |q̇|, |q̈|)`` over all times, each ``(n,)``."""
        return _amplitudes(self.a, self.b, self.omega)

    def times(self, periods: float = 1.0, rate: float = 100.0) -> np.ndarray:
        """Sample times over ``periods`` periods at ``rate`` [Hz], endpoint excluded."""
        count = int(round(periods * self.period * rate))
        return np.arange(count) / rate


def _amplitudes(a, b, omega):
    L = a.shape[-1]
    w = omega * np.arange(1, L + 1)
    r = np.sqrt(a * a + b * b + 1e-300)
    return (r / w).sum(-1), r.sum(-1), (r * w).sum(-1)


def _cond(W: np.ndarray) -> float:
    """``σ_max / σ_min`` of a tall ``W`` from the eigenvalues of its Gram matrix; ``einsum``
    keeps the product off multithreaded BLAS, which is slow for these small shapes on a
    busy machine (and ``cond² <= 1e12`` loses nothing that matters here)."""
    e = np.linalg.eigvalsh(np.einsum("ki,kj->ij", W, W))
    return float(np.sqrt(e[-1] / e[0])) if e[0] > 0 else np.inf


def excitation_limits(robot, margin: float = 0.05):
    """``(lower, upper, qd_max, qdd_max)`` used for excitation, each ``(n,)``: the joint
    limits shrunk by ``margin`` of their range at each end, the velocity limits (or the
    defaults of :func:`~kinedyn.identification.base.random_motion`: 2 rad/s, 1 m/s) and
    acceleration bounds (models carry none: 10 rad/s², 5 m/s²)."""
    lo, hi, v, acc = _limits(as_robot(robot))
    span = hi - lo
    return lo + margin * span, hi - margin * span, v, acc


def _check_limits(robot, limits, n: int):
    """``(lower, upper, qd_max, qdd_max)`` as four ``(n,)`` float arrays that bound a
    path: ArgumentError naming ``limits`` (and the joint) otherwise."""
    given = limits is not None
    if given:
        try:
            parts = [np.asarray(x, dtype=float) for x in limits]
        except (TypeError, ValueError):
            parts = []
        if len(parts) != 4 or any(x.shape != (n,) for x in parts):
            raise ArgumentError("limits", limits, f"needs (lower, upper, qd_max, qdd_max), "
                                f"each ({n},), given {limits!r:.80}")
    else:
        parts = excitation_limits(robot)
    lo, hi, vmax, amax = parts
    names = [j.name for j in robot.joints]
    for i in range(n):
        what = None
        if not (np.isfinite(lo[i]) and np.isfinite(hi[i]) and lo[i] < hi[i]):
            what = f"lower {lo[i]:.6g} and upper {hi[i]:.6g} need finite lower < upper"
        elif not (vmax[i] > 0 and amax[i] > 0):  # NaN fails too
            what = (f"qd_max {vmax[i]:.6g} and qdd_max {amax[i]:.6g} need to be > 0 (the "
                    "sufficient bounds scale the path into the box by them)")
        if what is not None:
            how = "" if given else (" (the model's limits; a joint with lower == upper "
                                    "cannot move: pass limits=(lower, upper, qd_max, qdd_max))")
            raise ArgumentError("limits", limits, f"joint {i + 1} ({names[i]!r}): {what}"
                                + how)
    return lo, hi, vmax, amax


def fourier_excitation(robot, *, period: float = 10.0, harmonics: int = 5,
                       samples: int = 100, optimize: bool = True, max_iter: int = 15,
                       seed=0, base: BaseParameters | None = None, limits=None,
                       callback=None) -> FourierExcitation:
    """A Fourier-series excitation within the robot's limits, optimised for the condition
    number of the stacked base regressor.

    The starting point is random (``seed``) and scaled to use half the allowed amplitudes;
    then ``scipy.optimize.minimize`` (L-BFGS-B, finite-difference gradients) minimises
    ``log cond(W)``, where ``W`` stacks the base regressor ``Y[..., base.independent]`` at
    ``samples`` instants of one period. Every trial point is first projected onto the
    sufficient limit bounds of the module docstring (each joint's coefficients scaled
    down to its tightest bound, its offset clipped), so the result always respects the
    limits at every instant. ``cond`` is the ratio of the largest to the smallest singular value
    of ``W`` as it is (in SI units), the usual figure of merit.

    Args:
        robot: the :class:`~kinedyn.Robot`, or a built-in model's name.
        period: ``T`` [s], > 0.
        harmonics: ``L`` >= 1.
        samples: instants per period for the condition number: at least ``2 L + 1``
            (fewer alias the harmonics) and more than ``p_b / n`` (fewer rows than base
            parameters make ``W`` singular).
        optimize: False returns the random starting point (its ``cond`` is still reported).
        max_iter: optimiser iterations (each costs ``2 n L + n + 1`` regressor stacks).
        seed: seed of the starting point (None, an int >= 0 or a numpy Generator).
        base: the :class:`BaseParameters` (computed if None; checked against ``robot``),
            with its armature and friction columns if it has them.
        limits: ``(lower, upper, qd_max, qdd_max)`` overriding :func:`excitation_limits`:
            each ``(n,)``, finite ``lower < upper``, ``qd_max > 0`` and ``qdd_max > 0``
            (the sufficient bounds need all four to keep the path in the box). Needed
            for a joint whose model limits have zero width (``lower == upper``, as URDFs
            that leave their limits at 0 say).
        callback: called with the current coefficients after each iteration (progress).

    Returns:
        :class:`FourierExcitation`.

    Raises:
        ArgumentError: naming ``robot``, ``period``, ``harmonics``, ``samples``,
            ``max_iter``, ``seed``, ``base`` or ``limits``.

    >>> import kinedyn as kd
    >>> ex = fourier_excitation(kd.models.planar2r(), max_iter=5)
    >>> q, qd, qdd = ex(ex.times())
    >>> q.shape, bool(ex.cond < ex.cond_initial)
    ((1000, 2), True)
    """
    import scipy.optimize

    if not (isinstance(period, (int, float)) and np.isfinite(period) and period > 0):
        raise ArgumentError("period", period, f"needs a positive number of seconds, given "
                            f"{period!r}")
    for name, value, low in (("harmonics", harmonics, 1), ("samples", samples, 2),
                             ("max_iter", max_iter, 0)):
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
            raise ArgumentError(name, value, f"needs an integer >= {low}, given {value!r}")
    robot = as_robot(robot)
    n, L = robot.n, int(harmonics)
    lo, hi, vmax, amax = _check_limits(robot, limits, n)
    rng = _rng(seed)
    bp = check_base(robot, base) if base is not None else base_parameters(robot)
    least = max(2 * L + 1, bp.rank // n + 1)
    if samples < least:
        raise ArgumentError("samples", samples, (
            f"needs at least {least} instants per period ({2 * L + 1} = 2 L + 1 for "
            f"{L} harmonics, and more than p_b / n = {bp.rank}/{n} so that W has more "
            f"rows than base parameters), given {samples}"))
    omega = 2.0 * np.pi / period
    t = np.arange(samples) * (period / samples)
    mid, half = 0.5 * (lo + hi), 0.5 * (hi - lo)

    def unpack(x):
        return x[:n], x[n:n + n * L].reshape(n, L), x[n + n * L:].reshape(n, L)

    def cond(x):
        ex = FourierExcitation(period, *unpack(x))
        q, qd, qdd = ex(t)
        W = _linear.full_regressor(robot, q, qd, qdd, bp.armature, bp.friction)
        W = W[..., bp.independent].reshape(-1, bp.rank)
        return _cond(W)

    def project(x):
        """The nearest feasible point along the rays: each joint's coefficients scaled
        down to meet the tightest bound, then its offset clipped into the room left."""
        q0, a, b = unpack(x)
        dq, dv, da = _amplitudes(a, b, omega)
        k = np.minimum(1.0, np.min(np.stack([half / dq, vmax / dv, amax / da]), axis=0))
        a, b = a * k[:, None], b * k[:, None]
        dq = np.minimum(dq * k, half)
        q0 = np.clip(q0, lo + dq, hi - dq)
        return np.concatenate([q0, a.ravel(), b.ravel()])

    def objective(x):
        c = cond(project(x))
        return np.log(c) if np.isfinite(c) else 1e3

    a0, b0 = rng.normal(size=(2, n, L)) / np.arange(1, L + 1)
    x0 = np.concatenate([mid, a0.ravel(), b0.ravel()])
    # Scale the coefficients so that the tightest of the three bounds is used at 50 %.
    _, a_, b_ = unpack(x0)
    dq, dv, da = _amplitudes(a_, b_, omega)
    k = 0.5 * np.min(np.stack([half / dq, vmax / dv, amax / da]), axis=0)
    x0[n:] *= np.concatenate([np.repeat(k, L), np.repeat(k, L)])
    c0 = cond(x0)
    x, iterations, message = x0, 0, "not optimised"
    if optimize and max_iter > 0:
        res = scipy.optimize.minimize(objective, x0, method="L-BFGS-B",
                                      options={"maxiter": int(max_iter)}, callback=callback)
        if objective(res.x) < np.log(c0):
            x = project(res.x)
        iterations, message = int(res.nit), str(res.message)
    q0, a, b = unpack(x)
    return FourierExcitation(float(period), q0, a, b, cond(x), c0, int(samples), iterations,
                             message)
