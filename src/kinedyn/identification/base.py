"""Base parameters: the independent combinations of inertial parameters that the torques
determine.

``Y(q, q̇, q̈)`` has ``10 n`` columns but only ``rank`` of them are independent over all
motions: some columns are zero (a parameter that never acts, such as link 1's ``XX`` when
joint 1 is vertical) and others are combinations of the rest (a distal link's mass acts on a
proximal joint like a point mass at the joint, so it regroups with that link's moments).
Splitting the columns into independent ones ``Y_I`` and dependent ones ``Y_D = Y_I K``,

    τ = Y θ = Y_I θ_I + Y_D θ_D = Y_I (θ_I + K θ_D) = Y_I β,

so the base parameters are ``β = θ_I + K θ_D = regroup @ θ`` and ``Y_I`` is the base
regressor, of full column rank.
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.linalg

from kinedyn.models import as_robot
from kinedyn._validate import whole_number
from kinedyn.errors import ArgumentError
from kinedyn.identification import _exact, _linear

__all__ = ["BaseParameters", "base_parameters", "random_motion", "exact_regrouping",
           "check_base"]

# Preference when several column sets are independent: keep (as base parameter heads) the
# parameters that the textbook regrouping keeps, so that a distal link's mass, MZ and YY
# regroup into the moments of the link before it (Khalil and Dombre, ch. 14).
_PREFERENCE = ("ZZ", "XX", "XY", "XZ", "YZ", "MX", "MY", "YY", "MZ", "m")


@dataclass(frozen=True)
class BaseParameters:
    """The base parameters of a robot's regressor.

    Attributes:
        rank: number of base parameters ``p_b``.
        independent: ``(p_b,)`` indices (into ``θ``, increasing) of the independent columns
            of ``Y``; ``Y[..., independent]`` is the base regressor.
        regroup: ``(p_b, p)`` matrix with ``β = regroup @ θ``: identity on ``independent``,
            ``K`` on the dependent columns (entries below round-off set to 0).
        names: ``(p_b,)`` readable base parameters, e.g. ``"ZZ1 + 1·m2"``: the standard
            parameters each collects with their numeric coefficients (``m``, ``MX = m cx``,
            ``XX`` ... ``ZZ`` about the link frame origin, link number 1-based; ``Ia``, ``Fv``,
            ``Fc`` armature, viscous and Coulomb friction).
        standard_names: ``(p,)`` the names of ``θ``'s entries.
        tol: the relative rank tolerance used.
        samples: number of random configurations the regressor was stacked over.
        armature, friction: whether the drive columns are part of ``θ``.
        residual: ``max |Y_D - Y_I K| / max |Y|`` over the samples (round-off when the
            regrouping is right).
        singular_values: ``(p,)`` ``|R_kk|`` of the pivoted QR of the column-scaled
            stacked regressor, decreasing: the gap after entry ``rank`` shows how clear
            the rank decision was.
        robot_name: the name of the robot they were computed for (for messages; the
            check that a ``base`` fits a robot is :func:`check_base`).
    """

    rank: int
    independent: np.ndarray
    regroup: np.ndarray
    names: tuple[str, ...]
    standard_names: tuple[str, ...]
    tol: float
    samples: int
    armature: bool = False
    friction: bool = False
    residual: float = 0.0
    singular_values: np.ndarray = field(default=None, repr=False)
    robot_name: str = ""

    @property
    def size(self) -> int:
        """``p``: length of the standard parameter vector ``θ``."""
        return self.regroup.shape[1]

    @property
    def dependent(self) -> np.ndarray:
        """Indices of the columns that are not base columns."""
        return np.setdiff1d(np.arange(self.size), self.independent)

    def __call__(self, theta) -> np.ndarray:
        """``β = regroup @ θ``: ``theta`` ``(..., p)`` → ``(..., p_b)``."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape[-1:] != (self.size,):
            from kinedyn.errors import ShapeError
            raise ShapeError("theta", f"(..., {self.size})", theta.shape)
        return theta @ self.regroup.T

    def table(self) -> str:
        """One line per base parameter: its index and its regrouping."""
        return "\n".join(f"  b{k + 1:<3} = {name}" for k, name in enumerate(self.names))

    def __str__(self) -> str:
        return (f"{self.rank} base parameters of {self.size} (tol {self.tol:g}, "
                f"{self.samples} samples):\n{self.table()}")

    def _summary(self):
        """``(title, rows)`` of the printouts: the first regroupings, not the matrices."""
        from kinedyn import _summary as s

        drives = [w for w, on in (("armature", self.armature), ("friction", self.friction))
                  if on]
        title = (f"BaseParameters of {self.robot_name or 'a robot'}: {self.rank} of "
                 f"{self.size} parameters" + (f" (with {' and '.join(drives)})"
                                              if drives else ""))
        rows = [(f"b{k + 1}", name) for k, name in enumerate(self.names[:s.MAX_ENTRIES])]
        if self.rank > s.MAX_ENTRIES:
            rows.append(("...", f"{self.rank - s.MAX_ENTRIES} more: .table() lists all"))
        rows += [("tol", f"{self.tol:g} ({self.samples} samples)"),
                 ("residual", f"{self.residual:.3g}"),
                 ("arrays", f"independent {s.shape(self.independent)}, regroup "
                  f"{s.shape(self.regroup)}")]
        return title, rows

    def __repr__(self) -> str:
        from kinedyn import _summary

        return _summary.text(*self._summary())

    def _repr_html_(self) -> str:
        from kinedyn import _summary

        return _summary.table(*self._summary())


def _limits(robot):
    """Position box, velocity and acceleration bounds for random motions (defaults where the
    model gives none: [-π, π] or [-1, 1] m, 2 rad/s or 1 m/s, 10 rad/s² or 5 m/s²)."""
    rev = np.array([j.kind == "revolute" for j in robot.joints])
    lo, hi = robot.lower.copy(), robot.upper.copy()
    lo = np.where(np.isfinite(lo), lo, np.where(rev, -np.pi, -1.0))
    hi = np.where(np.isfinite(hi), hi, np.where(rev, np.pi, 1.0))
    v = np.array([j.velocity for j in robot.joints])
    v = np.where(np.isfinite(v) & (v > 0), v, np.where(rev, 2.0, 1.0))
    a = np.where(rev, 10.0, 5.0)
    return lo, hi, v, a


def _rng(seed) -> np.random.Generator:
    """``numpy.random.default_rng(seed)`` for None, an int >= 0 or a Generator /
    SeedSequence; ArgumentError naming ``seed`` otherwise (numpy's TypeError would name
    nothing)."""
    if not isinstance(seed, (np.random.Generator, np.random.SeedSequence)):
        seed = whole_number(seed, "seed", none=True, minimum=0)
    return np.random.default_rng(seed)


def random_motion(robot, samples: int, seed=0, *, within_limits: bool = True):
    """``(q, qd, qdd)``, each ``(samples, n)``: positions uniform within the joint limits,
    velocities and accelerations uniform within ± their bounds (see :func:`_limits`).

    With ``within_limits=False`` the positions cover the whole configuration space
    instead: revolute joints a full turn ``[-π, π)`` whatever their limits, prismatic
    joints their range where it is a proper finite interval, else ``[-1, 1]`` m. That is
    what structural questions need (which parameters the torques determine does not
    depend on a joint's box, and a box of zero width, ``lower == upper`` as in URDFs
    that leave their limits at 0, would freeze the joint and hide parameters)."""
    robot = as_robot(robot)
    rng = _rng(seed)
    lo, hi, v, a = _limits(robot)
    if not within_limits:
        rev = np.array([j.kind == "revolute" for j in robot.joints])
        proper = np.isfinite(robot.lower) & np.isfinite(robot.upper) & (hi > lo)
        lo = np.where(rev, -np.pi, np.where(proper, lo, -1.0))
        hi = np.where(rev, np.pi, np.where(proper, hi, 1.0))
    n = robot.n
    q = rng.uniform(lo, hi, (samples, n))
    qd = rng.uniform(-v, v, (samples, n))
    qdd = rng.uniform(-a, a, (samples, n))
    return q, qd, qdd


def _name(row: np.ndarray, head: int, names) -> str:
    parts = [names[head]]
    for j in np.flatnonzero(row):
        if j == head:
            continue
        c = row[j]
        sign = "-" if c < 0 else "+"
        parts.append(f"{sign} {abs(c):.6g}·{names[j]}")
    return " ".join(parts)


def base_parameters(robot, *, samples: int = 60, tol: float = 1e-9, seed=0,
                    armature: bool = False, friction: bool = False) -> BaseParameters:
    """The base parameters of ``robot``'s regressor, found numerically.

    The regressor is stacked over ``samples`` random motions over the whole configuration
    space (:func:`random_motion` with ``within_limits=False``: the base parameters are a
    property of the kinematic structure, not of the joint limits) into a ``(samples n, p)``
    matrix whose columns are scaled to unit norm (so that the decision
    does not depend on units). Its rank is the number of diagonal entries of the R factor
    of a QR decomposition with column pivoting (``scipy.linalg.qr(pivoting=True)``) with
    ``|R_kk| > tol |R_00|``. The independent columns are then chosen in the textbook's order
    of preference (per link ``ZZ XX XY XZ YZ MX MY YY MZ m``, base to tip; the columns kept
    by an unpivoted QR in that order), falling back to the pivoted choice if that order
    gives another count; ``K`` solves ``Y_I K = Y_D`` in the least-squares sense.

    Args:
        robot: the :class:`~kinedyn.Robot` (numeric parameters), or a built-in model's name.
        samples: number of random configurations (each gives ``n`` rows); at least
            ``ceil(p / n) + 1``.
        tol: relative rank tolerance, in ``(0, 1)``: a column whose part orthogonal to the
            previous ones is below ``tol`` times the largest is dependent. The default
            ``1e-9`` sits far from both round-off (``1e-15``) and the smallest
            independent direction of the built-in robots (``0.2`` of the largest, with
            columns scaled to unit norm).
        seed: seed of the random motions: None, an int >= 0 or a numpy Generator.
        armature, friction: include the rotor-inertia and viscous/Coulomb friction columns
            (order of :func:`kinedyn.regressor`).

    Returns:
        :class:`BaseParameters`.

    Raises:
        ArgumentError: naming ``robot``, ``samples``, ``tol``, ``seed``, ``armature`` or
            ``friction``.

    >>> import kinedyn as kd
    >>> bp = base_parameters(kd.models.planar2r())
    >>> bp.rank, bp.size
    (6, 20)
    >>> bp.names[0]          # link frame 1 sits on joint 2: MX1 = m1 (lc1 - l1)
    'MX1 + 1·m1 + 1·m2'
    """
    robot = as_robot(robot)
    for name, flag in (("armature", armature), ("friction", friction)):
        if not isinstance(flag, (bool, np.bool_)):
            raise ArgumentError(name, flag, f"needs True or False, given {flag!r:.60}")
    armature, friction = bool(armature), bool(friction)
    n = robot.n
    p = 10 * n + (n if armature else 0) + (2 * n if friction else 0)
    if isinstance(samples, bool) or not isinstance(samples, (int, np.integer)) or \
            samples * n < p:
        raise ArgumentError("samples", samples, f"needs an integer with samples * n >= {p} "
                            f"(the number of parameters), given {samples!r}")
    if not (isinstance(tol, (int, float)) and not isinstance(tol, bool) and 0.0 < tol < 1.0):
        raise ArgumentError("tol", tol, f"needs a number in (0, 1), given {tol!r}")
    q, qd, qdd = random_motion(robot, int(samples), seed, within_limits=False)
    W = _linear.full_regressor(robot, q, qd, qdd, armature, friction).reshape(-1, p)
    rank, independent, d, norms = _select(W, n, tol)
    scale = norms.max()
    dependent = np.setdiff1d(np.arange(p), independent)
    YI, YD = W[:, independent], W[:, dependent]
    Kmat = np.linalg.lstsq(YI, YD, rcond=None)[0]
    # Entries whose contribution is round-off relative to the column they explain.
    contrib = np.abs(Kmat) * norms[independent][:, None]
    Kmat[contrib <= 1e-9 * np.maximum(norms[dependent], scale * tol)[None, :]] = 0.0
    Kmat = _tidy(Kmat)
    regroup = np.zeros((rank, p))
    regroup[np.arange(rank), independent] = 1.0
    regroup[:, dependent] = Kmat
    residual = float(np.abs(YD - YI @ Kmat).max(initial=0.0) / scale)
    std = _linear.parameter_names(n, armature, friction)
    names = tuple(_name(regroup[k], independent[k], std) for k in range(rank))
    return BaseParameters(rank, independent, regroup, names, std, float(tol), int(samples),
                          armature, friction, residual, d, str(robot.name))


def check_base(robot, base, armature=None, friction=None) -> BaseParameters:
    """``base`` if it holds for ``robot`` (and the drive columns asked for); else
    ArgumentError naming ``base`` and saying what mismatched.

    ``armature`` and ``friction`` are the caller's flags: None leaves them to ``base``; a
    bool that differs from what ``base`` was computed with is an error (the columns to
    estimate are ``base``'s, so a flag it cannot honour must not be dropped silently).
    Then the regrouping itself is checked on fresh random motions of ``robot`` over the
    whole configuration space: the base columns must be independent and every other
    column the combination ``Y_D = Y_I K`` that ``base.regroup`` says. This is what a
    ``base`` of another robot, or one found over a degenerate joint box, fails.
    """
    if not isinstance(base, BaseParameters):
        raise ArgumentError("base", base, "needs the BaseParameters of base_parameters(robot), "
                            f"given {type(base).__name__}: {base!r:.60}")
    want = {}
    for name, flag, has in (("armature", armature, base.armature),
                            ("friction", friction, base.friction)):
        if flag is not None and not isinstance(flag, (bool, np.bool_)):
            raise ArgumentError(name, flag, f"needs True, False or None, given {flag!r:.60}")
        want[name] = has if flag is None else bool(flag)
    wrong = [f"{k}={v} was asked but base was computed with {k}={not v}"
             for k, v in want.items() if v != getattr(base, k)]
    if wrong:
        raise ArgumentError("base", base, (
            f"{'; '.join(wrong)}; pass base=base_parameters(robot, armature="
            f"{want['armature']}, friction={want['friction']}), or leave the flags out to "
            "use base's"))
    n = robot.n
    p = 10 * n + (n if base.armature else 0) + (2 * n if base.friction else 0)
    of = f" (computed for {base.robot_name!r})" if base.robot_name else ""
    if base.size != p or base.regroup.shape[0] != base.rank or \
            len(base.independent) != base.rank or \
            np.any((base.independent < 0) | (base.independent >= p)):
        raise ArgumentError("base", base, (
            f"base has {base.size} standard parameters{of}, robot {robot.name!r} with {n} "
            f"joints has {p} (armature={base.armature}, friction={base.friction}): it is "
            "another robot's; pass base_parameters(robot)"))
    samples = max(30, -(-p // n) + 2)
    q, qd, qdd = random_motion(robot, samples, seed=12345, within_limits=False)
    W = _linear.full_regressor(robot, q, qd, qdd, base.armature, base.friction).reshape(-1, p)
    scale = max(float(np.abs(W).max(initial=0.0)), 1e-300)
    WI = W[:, base.independent]
    norms = np.linalg.norm(WI, axis=0)
    # Independence on unit-norm columns (a column that never acts stays 0: singular).
    s = np.linalg.svd(WI / np.where(norms > 0, norms, 1.0), compute_uv=False) \
        if base.rank else np.ones(1)
    dependent = base.dependent
    off = float(np.abs(W[:, dependent] - WI @ base.regroup[:, dependent]).max(initial=0.0)
                / scale)
    # Round-off of a right regrouping is ~1e-15 of max |Y|; another robot's is O(1).
    if off > 1e-6 or s[-1] <= base.tol * s[0]:
        why = (f"its base columns are not independent for this robot (smallest singular "
               f"value {s[-1] / s[0]:.2g} of the largest)" if off <= 1e-6 else
               f"its regrouping does not hold for this robot (max |Y_D - Y_I K| = {off:.2g} "
               "of max |Y|)")
        raise ArgumentError("base", base, (
            f"base ({base.rank} base parameters{of}) does not fit robot {robot.name!r}: "
            f"{why}; it was computed for another robot or other kinematics; pass "
            "base_parameters(robot)"))
    return base


def _select(W: np.ndarray, n: int, tol: float):
    """``(rank, independent, |diag R|, column norms)`` of a stacked regressor ``W``."""
    p = W.shape[1]
    norms = np.linalg.norm(W, axis=0)
    live = norms > tol * norms.max()  # zero columns: parameters that never act
    Wn = np.where(live, W / np.where(live, norms, 1.0), 0.0)
    R, piv = scipy.linalg.qr(Wn, mode="r", pivoting=True)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > tol * d[0]))
    order = _preferred_order(n, p)
    Rg = scipy.linalg.qr(Wn[:, order], mode="r")[0]
    keep = np.abs(np.diag(Rg))[:p] > tol * d[0]
    if keep.sum() == rank:
        independent = np.sort(order[:len(keep)][keep])
    else:  # ill-conditioned samples: trust the pivoted choice
        independent = np.sort(piv[:rank])
    return rank, independent, d, norms


def _preferred_order(n: int, p: int) -> np.ndarray:
    rank_of = {name: k for k, name in enumerate(_PREFERENCE)}
    link_order = [10 * i + _linear._LINK.index(name)
                  for i in range(n) for name in sorted(_linear._LINK, key=rank_of.get)]
    return np.array(link_order + list(range(10 * n, p)))


def _tidy(K: np.ndarray) -> np.ndarray:
    """Snap coefficients within 1e-10 (relative) of a short decimal to it: the geometry of
    most models is given in short decimals, and ``1·m2`` reads better than
    ``0.99999999999998·m2``."""
    r = np.round(K, 8)
    close = np.abs(K - r) <= 1e-10 * np.maximum(1.0, np.abs(K))
    return np.where(close, r, K)


def exact_regrouping(robot_symbolic, base: BaseParameters | None = None, *, points: int = 12):
    """The exact base parameters of a robot with sympy parameters, as sympy expressions.

    Works for chains the symbolic engine derives quickly (the planar arms). The independent
    columns come from :func:`base_parameters` of the robot with its symbols replaced by
    generic numbers; ``K`` is then solved exactly: the regressor columns are the partial
    derivatives of the symbolic ``τ = M q̈ + C q̇ + g`` with respect to generic symbolic
    inertial parameters, evaluated at rational configurations (``cos q`` and ``sin q``
    rational, from Pythagorean triples), so that ``Y_I K = Y_D`` is solved by exact
    rational-function linear algebra in the geometric symbols.

    Args:
        robot_symbolic: a robot whose parameters are sympy symbols, for example
            ``kd.models.planar2r(symbolic=True)``.
        base: its numeric :class:`BaseParameters` (computed with generic values if None).
        points: rational configurations stacked (each gives ``n`` equations; at least 12).

    Returns:
        A list of sympy expressions, ``β_k`` in the robot's own symbols.
    """
    Y, Yn = _exact.stacked_regressor(robot_symbolic, points)
    if base is not None:
        independent = base.independent
    else:
        _, independent, _, _ = _select(Yn, robot_symbolic.n, 1e-9)
    return _exact.regrouping(robot_symbolic, Y, Yn, independent)
