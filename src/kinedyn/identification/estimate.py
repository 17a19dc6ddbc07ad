"""Estimates of the base parameters from measured motions and torques.

**Noisy measurements.** Encoders give ``q`` precisely; ``q̇`` and above all ``q̈`` obtained by
differentiating it amplify the noise. Filter first, then differentiate, with a zero-phase
filter so that no delay enters between ``q``, ``q̇``, ``q̈`` and ``τ``:

    from scipy.signal import butter, filtfilt
    b, a = butter(4, f_cut / (0.5 * rate))        # f_cut: a few times the excitation's top
    q_f = filtfilt(b, a, q, axis=0)               # harmonic, well below the sampling rate
    qd = np.gradient(q_f, dt, axis=0)
    qdd = np.gradient(qd, dt, axis=0)
    tau_f = filtfilt(b, a, tau, axis=0)           # the same filter on τ keeps them consistent

(the *parallel filtering* of Gautier), and drop the first and last few cut-off periods,
where ``filtfilt``'s edge effects live. :func:`identify_energy` avoids ``q̈`` altogether.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from kinedyn._call import as_robot
from kinedyn._validate import not_finite
from kinedyn.errors import ArgumentError, ShapeError
from kinedyn.identification import _linear
from kinedyn.identification.base import BaseParameters, base_parameters, check_base

__all__ = ["IdentificationResult", "identify", "identify_energy", "METHODS", "POOR_FIT"]

METHODS = ("ols", "wls", "physical")

# A fit whose residual RMS exceeds this fraction of the torques' is reported unsuccessful.
POOR_FIT = 0.3


@dataclass(frozen=True)
class IdentificationResult:
    """An estimate of the base parameters.

    Attributes:
        method: ``"ols"``, ``"wls"``, ``"physical"`` or ``"energy"``.
        theta_base: ``(p_b,)`` the base parameters ``β`` (see ``base.names``).
        std: ``(p_b,)`` their standard deviations, the square roots of the diagonal of
            ``cov``.
        cov: ``(p_b, p_b)`` covariance of ``theta_base``: ``A Σ Aᵀ`` with ``A`` the
            (weighted) least-squares map from the torques to ``β`` and ``Σ`` the diagonal
            of each row's joint noise ``σ_j²`` (``sigma``), so that joints with different
            noise levels are each counted at their own (for ``"wls"`` with weights
            ``1/σ_j`` it is ``(Wᵀ Σ⁻¹ W)⁻¹``; for ``"physical"`` that of the
            unconstrained estimate, which the constraint leaves unchanged when the truth
            is well inside it; for ``"energy"`` one ``σ²`` of the energy residuals).
        residual: ``(N, n)`` torque residuals ``τ − Y_b β`` [N m or N] (for ``"energy"``:
            ``(N_windows,)`` energy residuals [J]).
        sigma: ``(n,)`` estimated noise standard deviation per joint (``"energy"``: one).
        cond: condition number of the (weighted) base regressor.
        base: the :class:`~kinedyn.identification.BaseParameters`.
        theta: ``(p,)`` a full physically consistent ``θ`` (method ``"physical"``), which
            :meth:`kinedyn.Robot.with_inertial_parameters` accepts; else None.
        success: whether the estimate is usable: False if a solver failed, or if the fit
            is poor (the residual over ``POOR_FIT`` = 30 % of the torques, RMS over all
            rows: the model explains less than 91 % of their energy, which points at a
            wrong model, missing friction columns or wrong units rather than at noise).
        message: what happened.
        samples: number of samples (windows for ``"energy"``) used.
        robot: the robot whose kinematics :meth:`predict` uses.
    """

    method: str
    theta_base: np.ndarray
    std: np.ndarray
    cov: np.ndarray
    residual: np.ndarray
    sigma: np.ndarray
    cond: float
    base: BaseParameters
    theta: np.ndarray | None
    success: bool
    message: str
    samples: int
    robot: object = field(repr=False, default=None)

    @property
    def relative_std(self) -> np.ndarray:
        """``(p_b,)`` ``std / |theta_base|`` (inf where the estimate is 0)."""
        with np.errstate(divide="ignore"):
            return self.std / np.abs(self.theta_base)

    def predict(self, q, qd, qdd) -> np.ndarray:
        """Torques ``(..., n)`` [N m or N] predicted by the estimate at ``(..., n)`` motions."""
        q = np.asarray(q, dtype=float)
        flat = _linear.samples(self.robot, ("q", "qd", "qdd"), q, qd, qdd)
        batch = np.broadcast_shapes(*(np.shape(x) for x in (q, qd, qdd)))[:-1]
        Y = _linear.full_regressor(self.robot, *flat, self.base.armature, self.base.friction)
        return (Y[..., self.base.independent] @ self.theta_base).reshape(batch + (-1,))

    def _summary(self):
        """``(title, rows)`` of the printouts: the fit's quality, not the residuals."""
        from kinedyn import _summary as s

        title = (f"IdentificationResult ({self.method}, "
                 f"{'success' if self.success else 'failed'}): {self.theta_base.size} base "
                 f"parameters from {self.samples} samples")
        rel = self.relative_std
        rel = rel[np.isfinite(rel)]
        rows = [("message", self.message),
                ("theta_base", s.vec(self.theta_base)),
                ("std", s.vec(self.std, 3)),
                ("worst std/|b|", f"{rel.max():.3g}" if rel.size else "n/a"),
                ("sigma", s.vec(self.sigma, 3)),
                ("cond", f"{self.cond:.4g}"),
                ("residual RMS", f"{float(np.sqrt(np.mean(np.square(self.residual)))):.4g}"
                 if np.size(self.residual) else "n/a"),
                ("table", ".table() lists each parameter with its regrouping")]
        return title, rows

    def __repr__(self) -> str:
        from kinedyn import _summary

        return _summary.text(*self._summary())

    def _repr_html_(self) -> str:
        from kinedyn import _summary

        return _summary.table(*self._summary())

    def table(self, truth=None, digits: int = 6) -> str:
        """A readable table of the estimate; with ``truth`` (the true full ``θ``, or the true
        base parameters), its error in units of ``std`` too."""
        rows = []
        true_b = None
        if truth is not None:
            truth = np.asarray(truth, dtype=float)
            true_b = self.base(truth) if truth.shape[-1] == self.base.size else truth
        head = f"  {'':<5} {'estimate':>14} {'std':>11}"
        if true_b is not None:
            head += f" {'true':>14} {'error/std':>9}"
        rows.append(head + "  regrouping")
        for k, name in enumerate(self.base.names):
            line = f"  b{k + 1:<4} {self.theta_base[k]:>14.{digits}g} {self.std[k]:>11.3g}"
            if true_b is not None:
                z = (self.theta_base[k] - true_b[k]) / self.std[k] if self.std[k] > 0 else 0.0
                line += f" {true_b[k]:>14.{digits}g} {z:>9.2f}"
            rows.append(line + f"  {name}")
        return "\n".join(rows)


def _check_method(method):
    if method not in METHODS:
        raise ArgumentError("method", method, f"needs one of {', '.join(METHODS)}, given "
                            f"{method!r}")


def _solve(W: np.ndarray, y: np.ndarray, rcond: float):
    """Least squares by SVD: ``(β, cov_unscaled, s, U, Vt)`` or a rank error."""
    U, s, Vt = np.linalg.svd(W, full_matrices=False)
    if s[-1] <= rcond * s[0]:
        return None, s
    beta = Vt.T @ ((U.T @ y) / s)
    cov = (Vt.T / s**2) @ Vt
    return (beta, cov, U, Vt), s


def _rank_error(name, rows, pb, s, rcond):
    if rows <= pb:
        why = f"{rows} equations for {pb} unknowns"
    else:
        cond = s[0] / s[-1] if s[-1] > 0 else np.inf
        why = f"{rows} equations, condition number {cond:.3g} > 1/rcond = {1 / rcond:.3g}"
    return ArgumentError(name, f"{rows} equations", (
        f"the data do not determine the {pb} base parameters (rank-deficient regressor: "
        f"{why}); give more samples, or more exciting motions "
        "(kinedyn.identification.fourier_excitation)"))


def _base(robot, base, armature, friction) -> BaseParameters:
    """The base parameters to estimate: ``base`` checked against ``robot`` and the flags
    (:func:`~kinedyn.identification.base.check_base`), or computed with the flags."""
    if base is not None:
        return check_base(robot, base, armature, friction)
    for name, flag in (("armature", armature), ("friction", friction)):
        if flag is not None and not isinstance(flag, (bool, np.bool_)):
            raise ArgumentError(name, flag, f"needs True, False or None, given {flag!r:.60}")
    return base_parameters(robot, armature=bool(armature), friction=bool(friction))


def _nonzero_torques(tau: np.ndarray) -> None:
    if not np.any(tau):
        raise ArgumentError("tau", "all zeros", (
            f"every one of the {tau.size} torques is 0: they carry no information on the "
            "parameters (a torque sensor not read?)"))


def _sandwich(Vt, s, U, rows_scale) -> np.ndarray:
    """``A diag(rows_scale²) Aᵀ`` with ``A = V S⁻¹ Uᵀ`` (the least-squares map of an
    SVD ``W = U S Vᵀ``): the covariance of ``β = A y`` when the rows of ``y`` are
    independent with standard deviations ``rows_scale``."""
    G = (Vt.T / s) @ (U.T * rows_scale[None, :])
    return G @ G.T


def _joint_sigma(r: np.ndarray, pb: int) -> np.ndarray:
    """``(n,)`` per-joint residual standard deviations, each joint charged its share
    ``p_b / n`` of the fitted degrees of freedom."""
    N, n = r.shape
    dof = N - pb / n
    return np.sqrt(np.sum(r * r, axis=0) / dof) if dof > 0 else \
        np.full(n, np.sqrt(float(np.sum(r * r)) / max(r.size - pb, 1)))


def _fit_quality(r: np.ndarray, tau: np.ndarray) -> tuple[bool, str]:
    """``(good, note)``: whether the residual RMS is within ``POOR_FIT`` of the torques'."""
    size, miss = float(np.linalg.norm(tau)), float(np.linalg.norm(r))
    rel = miss / size if size > 0 else (0.0 if miss == 0 else np.inf)
    if rel <= POOR_FIT:
        return True, f"; residual {100 * rel:.3g} % of the torques (RMS)"
    return False, (f"; poor fit: the residual is {100 * rel:.3g} % of the torques (RMS), over "
                   f"{100 * POOR_FIT:g} %: the model does not explain the data (the robot's "
                   "kinematics, missing armature or friction columns, units or filtering), "
                   "or the torques are mostly noise")


def identify(robot, q, qd, qdd, tau, *, method: str = "ols", weights=None,
             base: BaseParameters | None = None, armature: bool | None = None,
             friction: bool | None = None, rcond: float = 1e-10, prior=None,
             regularization: float = 1e-6, margin: float = 1e-6) -> IdentificationResult:
    """Estimate the base parameters from motions and torques, ``τ = Y_b(q, q̇, q̈) β + noise``.

    Args:
        robot: the :class:`~kinedyn.Robot`, or a built-in model's name (its kinematics;
            its inertial parameters serve only as the prior of ``method="physical"``).
        q: ``(N, n)`` [rad or m] (any ``(..., n)`` batch; it is flattened); qd ``(..., n)``
            [rad/s or m/s]; qdd ``(..., n)`` [rad/s² or m/s²], broadcast together; tau
            [N m or N] the measured torques, one per sample: the motions' broadcast shape
            (it is not broadcast). See the module docstring for the
            filtering noisy ``q̇``, ``q̈`` need.
        method: ``"ols"`` ordinary least squares; ``"wls"`` weighted least squares, each
            joint's rows weighted by ``1/σ_j`` with ``σ_j`` the residual standard deviation
            of joint ``j`` after an ordinary fit (or by ``weights``); ``"physical"``: least
            squares over full parameter vectors ``θ`` whose every link's pseudo-inertia is
            positive semi-definite (an LMI solved by cvxpy with Clarabel, else SCS; the
            ``ident`` extra), with ``"wls"``'s weights.
        weights: ``(n,)`` positive per-joint weights (``1/σ_j``) for ``"wls"`` and
            ``"physical"``; estimated from the data when None.
        base: the :class:`BaseParameters` to estimate (computed if None, with ``armature``
            and ``friction``); checked against ``robot`` (ArgumentError naming ``base`` if
            its regrouping does not hold for this robot).
        armature, friction: also estimate rotor inertias and viscous/Coulomb friction
            (None: as ``base`` says, else False; with a ``base`` computed otherwise:
            ArgumentError naming ``base``).
        rcond: the estimate fails (``ArgumentError`` naming ``q``) if the base regressor's
            smallest singular value is below ``rcond`` times its largest.
        prior: ``(p,)`` finite full parameters the physical estimate stays near in the
            directions the data cannot see (default: the robot's own, with its drive
            parameters).
        regularization: weight ``λ >= 0`` of ``‖θ − prior‖²`` relative to the normalised
            data term (``"physical"``).
        margin: the LMI is ``J_i ⪰ margin · 1`` [kg m²], ``margin >= 0``, so the result
            passes the strict
            checks of :meth:`~kinedyn.Robot.with_inertial_parameters` despite solver
            round-off.

    Returns:
        :class:`IdentificationResult`; ``success`` is False on a poor fit (see there).

    Raises:
        ShapeError: naming ``q``, ``qd``, ``qdd``, ``tau``, ``weights`` or ``prior``.
        ArgumentError: naming ``method``, ``base``, ``armature``, ``friction``, ``rcond``,
            ``weights``, ``regularization``, ``margin``, ``tau`` (all zero) or ``q`` (the
            data do not determine the base parameters).

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> q, qd, qdd = np.random.default_rng(0).uniform(-2, 2, (3, 50, 2))
    >>> res = identify(arm, q, qd, qdd, kd.rnea(arm, q, qd, qdd))
    >>> bool(np.allclose(res.theta_base, res.base(arm.inertial_parameters())))
    True
    """
    robot = as_robot(robot)
    _check_method(method)
    flat = _linear.samples(robot, ("q", "qd", "qdd", "tau"), q, qd, qdd, tau,
                           measured=("tau",))
    fq, fqd, fqdd, ftau = flat
    N, n = fq.shape
    if not isinstance(rcond, float) or not 0.0 < rcond < 1.0:
        raise ArgumentError("rcond", rcond, f"needs a float in (0, 1), given {rcond!r}")
    if weights is not None:
        if method == "ols":
            raise ArgumentError("weights", weights, "apply to method='wls' or 'physical'; "
                                "ordinary least squares weighs every row alike")
        w = np.asarray(weights, dtype=float)
        if w.shape != (n,):
            raise ShapeError("weights", f"({n},)", w.shape)
        if not np.all(np.isfinite(w) & (w > 0)):
            raise ArgumentError("weights", weights, "needs positive finite per-joint weights")
    if method == "physical":
        for name, value in (("regularization", regularization), ("margin", margin)):
            if isinstance(value, bool) or not isinstance(value, (int, float, np.integer,
                                                                 np.floating)) \
                    or not 0.0 <= value < np.inf:
                raise ArgumentError(name, value, f"needs a finite number >= 0, given "
                                    f"{value!r:.60}")
    bp = _base(robot, base, armature, friction)
    pb = bp.rank
    rows = N * n
    if rows <= pb:
        raise _rank_error("q", rows, pb, np.array([1.0, 0.0]), rcond)
    prior_ = None
    if method == "physical":
        prior_ = (_linear.extended_parameters(robot, bp.armature, bp.friction)
                  if prior is None else np.asarray(prior, dtype=float))
        if prior_.shape != (bp.size,):
            raise ShapeError("prior", f"({bp.size},)", prior_.shape)
        if not np.all(np.isfinite(prior_)):
            raise not_finite("prior", prior_)
    Y = _linear.full_regressor(robot, fq, fqd, fqdd, bp.armature, bp.friction)
    Yb = Y[..., bp.independent]                                  # (N, n, p_b)
    sol, s = _solve(Yb.reshape(rows, pb), ftau.ravel(), rcond)
    if sol is None:
        raise _rank_error("q", rows, pb, s, rcond)
    _nonzero_torques(ftau)
    beta, _, U, Vt = sol
    r = ftau - Yb @ beta
    sig_j = _joint_sigma(r, pb)
    w_rows = np.ones(rows)
    message = f"ordinary least squares over {N} samples"
    if method in ("wls", "physical"):
        if weights is None:
            # Only the ratios of the weights matter; a joint fitted exactly (σ_j = 0, or
            # round-off) gets 1e12 times the weight of the noisiest, not infinity.
            top = float(sig_j.max())
            w = top / np.maximum(sig_j, 1e-12 * top) if top > 0 else np.ones(n)
        w_rows = np.tile(w, N)
        Ww = (Yb * w[:, None]).reshape(rows, pb)
        solw, s = _solve(Ww, (ftau * w).ravel(), rcond)
        if solw is None:
            raise _rank_error("q", rows, pb, s, rcond)
        beta, _, U, Vt = solw
        r = ftau - Yb @ beta
        sig_j = _joint_sigma(r, pb)
        message = (f"weighted least squares over {N} samples, joint weights "
                   f"{'given' if weights is not None else 'from the residuals'}")
    cond = float(s[0] / s[-1])
    # β = V S⁻¹ Uᵀ diag(w) τ: each row's noise counted at its own joint's level.
    cov = _sandwich(Vt, s, U, w_rows * np.tile(sig_j, N))
    theta, success = None, True
    if method == "physical":
        from kinedyn.identification import physical

        A, b = s[:, None] * Vt, U.T @ (ftau * w).ravel()
        theta, status, solver = physical.solve_consistent(
            A, b, bp.regroup, n, prior=prior_, regularization=float(regularization),
            margin=float(margin), drive=slice(10 * n, bp.size))
        if theta is None:
            success = False
            message = f"the semidefinite program failed ({status})"
        else:
            beta = bp(theta)
            r = ftau - Yb @ beta
            sig_j = _joint_sigma(r, pb)
            try:
                robot.with_inertial_parameters(theta[:10 * n])
                message = (f"physically consistent least squares over {N} samples "
                           f"({solver}: {status}); every link's pseudo-inertia >= {margin:g}")
            except ValueError as exc:
                success = False
                message = f"the solver's θ is not accepted ({exc})"
    good, note = _fit_quality(r, ftau)
    success, message = success and good, message + note
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    return IdentificationResult(method, beta, std, cov, r, sig_j, cond, bp, theta, success,
                                message, N, robot)


def identify_energy(robot, t, q, qd, tau, *, window: int = 20, base: BaseParameters | None
                    = None, armature: bool | None = None, friction: bool | None = None,
                    rcond: float = 1e-10) -> IdentificationResult:
    """Estimate the base parameters from the energy balance, with no accelerations.

    Over each window ``[t_a, t_b]`` of ``window`` sampling intervals the work of the joint
    torques equals the change of the total energy plus what friction dissipates:

        ∫ q̇ᵀ τ dt = H(t_b) − H(t_a) + Σ_i (Fv_i ∫ q̇_i² dt + Fc_i ∫ |q̇_i| dt),

    with ``H = K + P = (y_K(q, q̇) + y_P(q)) θ`` (plus ``½ Ia_i q̇_i²`` with ``armature``).
    Each window gives one equation linear in the base parameters (the energy regressor's
    null space contains the torque regressor's). The integrals use the trapezoidal rule,
    so the samples must be dense against the motion (error ``O(dt²)``); ``q̇`` still needs
    the filtering of the module docstring if it comes from noisy positions.

    Args:
        robot: the :class:`~kinedyn.Robot`, or a built-in model's name.
        t: ``(N,)`` increasing sample times [s].
        q, qd, tau: ``(N, n)`` positions, velocities and torques at those times (``tau``
            one per sample, not broadcast).
        window: sampling intervals per window (>= 1); windows do not overlap.
        base, armature, friction, rcond: as in :func:`identify`.

    Returns:
        :class:`IdentificationResult` with ``method="energy"``, residuals in joules and
        ``predict`` giving torques as for the other methods; ``success`` is False when
        the residual RMS exceeds ``POOR_FIT`` of the windows' work.
    """
    robot = as_robot(robot)
    fq, fqd, ftau = _linear.samples(robot, ("q", "qd", "tau"), q, qd, tau, measured=("tau",))
    N, n = fq.shape
    t = np.asarray(t, dtype=float)
    if t.shape != (N,):
        raise ShapeError("t", f"({N},) (one time per sample)", t.shape)
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise ShapeError("t", f"({N},)", t.shape, "times must be finite and increasing")
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        raise ArgumentError("window", window, f"needs an integer >= 1, given {window!r}")
    if not isinstance(rcond, float) or not 0.0 < rcond < 1.0:
        raise ArgumentError("rcond", rcond, f"needs a float in (0, 1), given {rcond!r}")
    bp = _base(robot, base, armature, friction)
    ends = np.arange(0, N, int(window))
    if len(ends) < 2:
        raise _rank_error("q", 0, bp.rank, np.array([1.0, 0.0]), rcond)
    yH = _linear.energy_regressor(robot, fq, fqd)                 # (N, 10 n)
    cols = [yH]
    if bp.armature:
        cols.append(0.5 * fqd * fqd)
    dt = np.diff(t)[:, None]
    # Cumulative integrals by the trapezoidal rule, sampled at the window ends.
    def cumtrapz(f):
        c = np.zeros((N,) + f.shape[1:])
        c[1:] = np.cumsum(0.5 * (f[1:] + f[:-1]) * dt.reshape((-1,) + (1,) * (f.ndim - 1)),
                          axis=0)
        return c
    H = np.concatenate(cols, axis=1)[ends]
    rowsH = np.diff(H, axis=0)
    parts = [rowsH]
    if bp.friction:
        parts += [np.diff(cumtrapz(fqd * fqd)[ends], axis=0),
                  np.diff(cumtrapz(np.abs(fqd))[ends], axis=0)]
    Wfull = np.concatenate(parts, axis=1)
    work = np.diff(cumtrapz(np.sum(fqd * ftau, axis=1))[ends])
    W = Wfull[:, bp.independent]
    rows, pb = W.shape
    if rows <= pb:
        raise _rank_error("q", rows, pb, np.array([1.0, 0.0]), rcond)
    sol, s = _solve(W, work, rcond)
    if sol is None:
        raise _rank_error("q", rows, pb, s, rcond)
    _nonzero_torques(ftau)
    beta, cov0, _, _ = sol
    r = work - W @ beta
    sigma2 = float(r @ r) / (rows - pb)
    cov = sigma2 * cov0
    std = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    good, note = _fit_quality(r, work)
    note = note.replace("of the torques", "of the work")
    return IdentificationResult("energy", beta, std, cov, r, np.array([np.sqrt(sigma2)]),
                                float(s[0] / s[-1]), bp, None, good,
                                f"energy balance over {rows} windows of {window} intervals"
                                + note, rows, robot)
