"""Identification experiments read from files, and estimates written to files and read back.

**Columns.** A CSV file (comma-separated, one header row) or a ``.npz`` archive holds, for a
robot of ``n`` joints, one column per joint of each quantity, named either by index or by
the robot's joint names:

    =========  ==========================  ========================
    quantity   by index (1-based)          by joint name
    =========  ==========================  ========================
    q          ``q1 .. qn``                ``<joint>_q``
    q̇          ``qd1 .. qdn``              ``<joint>_qd``
    q̈          ``qdd1 .. qddn``            ``<joint>_qdd``
    τ          ``tau1 .. taun``            ``<joint>_tau``
    time       ``t`` [s]
    =========  ==========================  ========================

A ``.npz`` archive may instead hold 2-D arrays ``q``, ``qd``, ``qdd``, ``tau`` ``(N, n)``
and ``t`` ``(N,)``. ``columns`` maps other names: ``{"q1": "pos_a", ...}`` (the index names
on the left). Values are SI: rad, m, rad/s, N m, N, s.

**Time and q only.** When ``qd`` and ``qdd`` are absent, they are computed from ``t`` and
``q`` by the recipe of :mod:`kinedyn.identification.estimate`: a zero-phase Butterworth
low-pass (``scipy.signal.butter`` of order ``order``, cut-off ``cutoff`` Hz, applied forwards
and backwards by ``filtfilt``) on ``q`` and, with the same filter, on ``τ`` (Gautier's
parallel filtering: both see the same attenuation), then second-order central differences
of the filtered ``q`` (``q̇_k = (q_{k+1} − q_{k−1}) / 2Δt``, ``q̈_k = (q_{k+1} − 2 q_k +
q_{k−1}) / Δt²``), ``drop`` samples are removed at each end, where the filter's edge
transients and the one-sided differences live, and one sample in ``decimate`` is kept. The
decimation is what makes the reported standard deviations honest: the filtered noise is
correlated over about ``rate / (2 cutoff)`` samples, and least squares counting each sample
as independent reported std 2.5 times too small (measured on UR5, τ noise 0.1 N m at
100 Hz, cut-off 10 Hz: RMS of error/std 2.5 over 8 seeds; 1.1 after keeping one sample in
5). :attr:`Experiment.preprocessing` records what was done.
"""
from __future__ import annotations

import csv
import json
import math
import re
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

from kinedyn._call import as_robot
from kinedyn.errors import ArgumentError, ModelError

__all__ = ["Experiment", "Preprocessing", "Estimate", "read_experiment", "write_estimate",
           "load_estimate", "QUANTITIES", "ESTIMATE_FORMAT"]

QUANTITIES = ("q", "qd", "qdd", "tau")
ESTIMATE_FORMAT = "kinedyn-estimate"
# Time steps may differ by this fraction of the mean step (a clock printed with a few
# digits) and still count as uniform: the differences assume one Δt.
UNIFORM_RTOL = 1e-3


@dataclass(frozen=True)
class Preprocessing:
    """What :func:`read_experiment` did to a time-and-q-only file.

    Attributes:
        filter: ``"butterworth, zero-phase (filtfilt)"``.
        order: the Butterworth filter's order.
        cutoff: its cut-off frequency [Hz].
        rate: the sampling rate of the file's ``t`` [Hz].
        derivative: how ``q̇``, ``q̈`` were obtained from the filtered ``q``.
        tau_filtered: whether ``τ`` went through the same filter.
        dropped: samples removed at each end (so ``2 dropped`` in all).
        decimation: one sample in ``decimation`` kept after that.
        samples_read: rows in the file.
        samples: rows kept, ``len(range(dropped, samples_read - dropped, decimation))``.
    """

    filter: str
    order: int
    cutoff: float
    rate: float
    derivative: str
    tau_filtered: bool
    dropped: int
    decimation: int
    samples_read: int
    samples: int

    def __str__(self) -> str:
        return (f"{self.filter} of order {self.order}, cut-off {self.cutoff:g} Hz at "
                f"{self.rate:g} Hz sampling, on q{' and tau' if self.tau_filtered else ''}; "
                f"qd, qdd by {self.derivative}; {self.dropped} samples dropped at each end, "
                f"then one in {self.decimation} kept ({self.samples} of "
                f"{self.samples_read})")


@dataclass(frozen=True)
class Experiment:
    """Motions and torques ready for :func:`~kinedyn.identify`.

    Attributes:
        q, qd, qdd, tau: ``(N, n)`` [rad or m, /s, /s², N m or N].
        t: ``(N,)`` [s] the times of the rows, or None when the file has no ``t``.
        preprocessing: a :class:`Preprocessing` when ``qd``, ``qdd`` were computed from
            ``q``; None when the file gave them.
        source: the file's path.
        columns: the file's column names used, per quantity (``{"q": ("q1", ...), ...}``).
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    tau: np.ndarray
    t: np.ndarray | None
    preprocessing: Preprocessing | None
    source: str
    columns: dict

    @property
    def samples(self) -> int:
        return self.q.shape[0]


# -- reading -------------------------------------------------------------------------------
def _read_table(path: Path):
    """``(names, columns, kind)``: the file's column names and ``{name: (N,) float array}``;
    for a ``.npz`` of 2-D arrays the arrays themselves."""
    if path.suffix.lower() == ".npz":
        try:
            with np.load(path, allow_pickle=False) as z:
                arrays = {k: np.asarray(z[k]) for k in z.files}
        except (OSError, ValueError) as exc:
            raise ArgumentError("path", str(path), f"not a readable .npz archive ({exc})") \
                from None
        for k, a in arrays.items():
            if a.dtype.kind not in "fiu" or a.ndim not in (1, 2):
                raise ArgumentError("path", str(path), f"array {k!r} of {path.name} is not a "
                                    f"1-D or 2-D numeric array (dtype {a.dtype}, shape "
                                    f"{a.shape})")
        return list(arrays), {k: a.astype(float) for k, a in arrays.items()}, "npz"
    with open(path, newline="") as f:
        rows = list(csv.reader(f))
    rows = [r for r in rows if r and any(c.strip() for c in r)]
    if not rows:
        raise ArgumentError("path", str(path), f"{path.name} is empty: a header row of column "
                            "names and rows of numbers expected")
    names = [c.strip() for c in rows[0]]
    dup = sorted({c for c in names if names.count(c) > 1})
    if dup:
        raise ArgumentError("path", str(path), f"{path.name} names column {dup[0]!r} twice")
    data = np.full((len(rows) - 1, len(names)), np.nan)
    for i, row in enumerate(rows[1:]):
        if len(row) != len(names):
            raise ArgumentError("path", str(path), f"row {i + 1} of {path.name} has "
                                f"{len(row)} fields, the header {len(names)}")
        for j, cell in enumerate(row):
            cell = cell.strip()
            if cell == "":
                continue  # NaN: reported with the other non-finite values
            try:
                data[i, j] = float(cell)
            except ValueError:
                raise ArgumentError("path", str(path), f"row {i + 1} of {path.name}, column "
                                    f"{names[j]!r}: not a number: {cell!r}") from None
    return names, {c: data[:, j] for j, c in enumerate(names)}, "csv"


def _candidates(robot, quantity: str, j: int) -> tuple[str, ...]:
    return (f"{quantity}{j + 1}", f"{robot.joints[j].name}_{quantity}")


def _pick(robot, quantity, table, columns, path):
    """The ``(N, n)`` array of ``quantity`` and the column names it came from, or None when
    the file has none of its columns."""
    n = robot.n
    if quantity in table and table[quantity].ndim == 2:  # npz of whole arrays
        a = table[quantity]
        if a.shape[1] != n:
            raise ArgumentError("path", str(path), f"array {quantity!r} of {path.name} has "
                                f"{a.shape[1]} columns, {robot.name} has {n} joints")
        return a, (quantity,)
    found, names = [], []
    for j in range(n):
        key = f"{quantity}{j + 1}"
        if key in columns:
            c = columns[key]
            if c not in table:
                raise ArgumentError("columns", columns,
                                    f"{key}={c}: {path.name} has no column {c!r}")
            found.append(table[c])
            names.append(c)
            continue
        hit = [c for c in _candidates(robot, quantity, j) if c in table]
        found.append(table[hit[0]] if hit else None)
        names.append(hit[0] if hit else None)
    if all(x is None for x in found):
        return None
    missing = [_candidates(robot, quantity, j)[0] for j, x in enumerate(found) if x is None]
    if missing:
        raise ArgumentError("path", str(path), f"{path.name} has no column {missing[0]!r} "
                            f"(nor {robot.joints[int(missing[0][len(quantity):]) - 1].name}"
                            f"_{quantity}): {robot.name} has {n} joints")
    # A column for joint n + 1 means the file is of another robot: not silently ignored.
    extra = re.compile(rf"{quantity}(\d+)$")
    more = [c for c in table if (m := extra.match(c)) and int(m.group(1)) > n
            and c not in columns.values()]
    if more:
        raise ArgumentError("path", str(path), f"{path.name} has column {more[0]!r}: "
                            f"{robot.name} has {n} joints")
    return np.stack(found, axis=-1), tuple(names)


def _finite(name, a, path, names, kind):
    bad = ~np.isfinite(a)
    if bad.any():
        i, j = np.argwhere(bad.reshape(a.shape[0], -1))[0]
        col = names[j] if len(names) > 1 else f"{names[0]}[:, {j}]"
        line = f" (line {i + 2})" if kind == "csv" else ""
        raise ArgumentError("path", str(path), f"row {i + 1}{line} of {path.name}, column "
                            f"{col!r}: {a.reshape(a.shape[0], -1)[i, j]} (empty or not "
                            f"finite); {int(bad.reshape(a.shape[0], -1).any(axis=1).sum())} "
                            f"rows have such values: remove them")


def _rate(t, path):
    """The sampling rate [Hz] of strictly increasing, uniform times ``t``."""
    if t.ndim != 1:
        raise ArgumentError("path", str(path), f"t of {path.name} must be 1-D, shape {t.shape}")
    dt = np.diff(t)
    back = np.flatnonzero(dt <= 0)
    if back.size:
        i = int(back[0])
        raise ArgumentError("path", str(path), f"t of {path.name} is not increasing: row "
                            f"{i + 2} has t = {t[i + 1]:g} s after {t[i]:g} s in row {i + 1}")
    # The median, not the mean: one gap in the clock would shift the mean and make every
    # other step the culprit.
    step = float(np.median(dt))
    off = np.flatnonzero(np.abs(dt - step) > UNIFORM_RTOL * step)
    if off.size:
        i = int(off[0])
        raise ArgumentError("path", str(path), f"t of {path.name} is not uniformly sampled: "
                            f"the step from row {i + 1} to row {i + 2} is {dt[i]:g} s, the "
                            f"median {step:g} s (the differences need one step; resample first)")
    return 1.0 / ((t[-1] - t[0]) / (t.size - 1))


def _differentiate(q, tau, t, path, cutoff, order, drop, decimate, n_read):
    from scipy.signal import butter, filtfilt

    if t.size < 3:
        raise ArgumentError("path", str(path), f"{path.name} has {t.size} samples: the "
                            "derivatives from t and q need at least 3")
    rate = _rate(t, path)
    nyquist = 0.5 * rate
    if cutoff is None:
        cutoff = rate / 10.0  # a fifth of Nyquist: well clear of it, well above most motions
    if not (isinstance(cutoff, (int, float)) and math.isfinite(cutoff)
            and 0 < cutoff < nyquist):
        raise ArgumentError("cutoff", cutoff, f"the cut-off must be in (0, {nyquist:g}) Hz, "
                            f"below the Nyquist frequency of the file's {rate:g} Hz sampling")
    if not (isinstance(order, (int, np.integer)) and 1 <= order <= 10):
        raise ArgumentError("order", order, "the filter order must be an integer in [1, 10]")
    if drop is None:
        # Five cut-off periods: measured on a UR5 excitation, the edge transient of
        # filtfilt's padding still spoils q̈ by 0.4 % after two periods, by 1e-5 (the
        # interior's level) after eight; at least one sample, the end rows' differences
        # being one-sided.
        drop = max(1, math.ceil(5.0 * rate / cutoff))
    if not (isinstance(drop, (int, np.integer)) and drop >= 1):
        raise ArgumentError("drop", drop, "must be an integer >= 1 (the end rows have only "
                            "one-sided differences)")
    if decimate is None:
        # The kept samples' Nyquist frequency at the cut-off: the filtered noise is then
        # about white again at the rate kept.
        decimate = max(1, math.floor(rate / (2.0 * cutoff)))
    if not (isinstance(decimate, (int, np.integer)) and decimate >= 1):
        raise ArgumentError("decimate", decimate, "must be an integer >= 1 (1: keep every "
                            "sample)")
    b, a = butter(order, cutoff / nyquist)
    padlen = 3 * max(len(a), len(b))
    need = max(padlen + 1, 2 * drop + 3)
    if t.size < need:
        raise ArgumentError("path", str(path), f"{path.name} has {t.size} samples: filtering "
                            f"at {cutoff:g} Hz (order {order}) and dropping {drop} at each end "
                            f"needs at least {need}")
    dt = 1.0 / rate
    qf = filtfilt(b, a, q, axis=0)
    tauf = filtfilt(b, a, tau, axis=0)
    qd = np.empty_like(qf)
    qdd = np.empty_like(qf)
    qd[1:-1] = (qf[2:] - qf[:-2]) / (2 * dt)
    qdd[1:-1] = (qf[2:] - 2 * qf[1:-1] + qf[:-2]) / dt ** 2
    keep = slice(drop, t.size - drop, decimate)
    pre = Preprocessing("butterworth, zero-phase (filtfilt)", int(order), float(cutoff),
                        float(rate), "second-order central differences", True, int(drop),
                        int(decimate), n_read, len(range(t.size)[keep]))
    return qf[keep], qd[keep], qdd[keep], tauf[keep], t[keep], pre


def read_experiment(path, robot, *, columns: dict | None = None, cutoff: float | None = None,
                    order: int = 4, drop: int | None = None,
                    decimate: int | None = None) -> Experiment:
    """Read an identification experiment from a CSV or ``.npz`` file (see the module
    docstring for the column names).

    Args:
        path: the file (``.npz``: an archive; anything else: CSV with a header row).
        robot: the :class:`~kinedyn.Robot` (or built-in name) the data are of: its joint
            count and joint names.
        columns: ``{"q1": "file's name", "tau3": ..., "t": ...}`` for columns named
            otherwise.
        cutoff: [Hz] cut-off of the low-pass on ``q`` and ``τ`` when ``qd``, ``qdd`` are
            computed (default ``rate / 10``, a fifth of the Nyquist frequency); must be
            below the Nyquist frequency. Unused when the file has ``qd`` and ``qdd``.
        order: the Butterworth filter's order (the response falls as ``f^-order`` above
            ``cutoff``; ``filtfilt`` doubles it).
        drop: samples removed at each end after filtering (default five cut-off periods,
            ``ceil(5 rate / cutoff)``).
        decimate: keep one sample in ``decimate`` after filtering (default
            ``floor(rate / (2 cutoff))``, 5 with the default cut-off: see the module
            docstring for why; 1 keeps all).

    Returns:
        :class:`Experiment`.

    Raises:
        ArgumentError: naming ``path`` (unreadable file, missing column, a column for a
            joint the robot does not have, wrong array width, a non-finite or empty value,
            with its row and column; too few samples; ``t`` unsorted or non-uniform, with
            its row), ``columns``, ``cutoff``, ``order``, ``drop`` or ``decimate``.
    """
    robot = as_robot(robot)
    path = Path(path)
    columns = dict(columns or {})
    for k, v in columns.items():
        if not isinstance(k, str) or not isinstance(v, str) or not (
                k == "t" or re.fullmatch(r"(q|qd|qdd|tau)[1-9]\d*", k)):
            raise ArgumentError("columns", columns, f"{k!r}: keys are t, q1.., qd1.., "
                                "qdd1.., tau1.. (the file's names are the values)")
    if not path.is_file():
        raise ArgumentError("path", str(path), f"no such file: {path}")
    names, table, kind = _read_table(path)
    got, used = {}, {}
    for quantity in QUANTITIES:
        r = _pick(robot, quantity, table, columns, path)
        if r is not None:
            got[quantity], used[quantity] = r
    for quantity in ("q", "tau"):
        if quantity not in got:
            raise ArgumentError("path", str(path), f"{path.name} has no column "
                                f"{quantity}1 (nor {robot.joints[0].name}_{quantity}); its "
                                f"columns: {', '.join(names)}")
    if ("qd" in got) != ("qdd" in got):
        have, lack = ("qd", "qdd") if "qd" in got else ("qdd", "qd")
        raise ArgumentError("path", str(path), f"{path.name} has {have} but no {lack}1: give "
                            f"both, or neither (then they are computed from t and q)")
    tname = columns.get("t", "t")
    t = table.get(tname)
    if "t" in columns and t is None:
        raise ArgumentError("columns", columns, f"t={tname}: {path.name} has no column "
                            f"{tname!r}")
    lengths = {q: a.shape[0] for q, a in got.items()}
    if t is not None:
        lengths["t"] = t.shape[0]
    if len(set(lengths.values())) > 1:
        raise ArgumentError("path", str(path), f"the arrays of {path.name} differ in length: "
                            f"{lengths}")
    N = lengths["q"]
    if N == 0:
        raise ArgumentError("path", str(path), f"{path.name} has no data rows")
    for quantity, a in got.items():
        _finite(quantity, a, path, used[quantity], kind)
    if t is not None:
        _finite("t", t.reshape(-1, 1), path, (tname,), kind)
        used["t"] = (tname,)
    if "qd" in got:
        return Experiment(got["q"], got["qd"], got["qdd"], got["tau"], t, None, str(path),
                          used)
    if t is None:
        raise ArgumentError("path", str(path), f"{path.name} has neither qd1, qdd1 nor a time "
                            f"column {tname!r}: the velocities and accelerations need one or "
                            "the other")
    q, qd, qdd, tau, t, pre = _differentiate(got["q"], got["tau"], t, path, cutoff, order,
                                             drop, decimate, N)
    return Experiment(q, qd, qdd, tau, t, pre, str(path), used)


# -- estimates on file ---------------------------------------------------------------------
@dataclass(frozen=True)
class Estimate:
    """An estimate read back by :func:`load_estimate`.

    Attributes:
        robot: the name of the robot it was identified on.
        n: its joint count.
        method: ``"ols"``, ``"wls"`` or ``"physical"``.
        names: ``(p_b,)`` the base parameters' regroupings (``BaseParameters.names``).
        theta_base: ``(p_b,)`` the base parameters; std ``(p_b,)`` their standard
            deviations.
        theta: ``(10 n,)`` a full physically consistent ``θ`` in the order of
            :meth:`~kinedyn.Robot.inertial_parameters` (method ``"physical"``), which
            :meth:`~kinedyn.Robot.with_inertial_parameters` accepts; else None (see
            :meth:`full_theta`).
        info: the file's other fields (samples, sigma, preprocessing, ...).
    """

    robot: str
    n: int
    method: str
    names: tuple
    theta_base: np.ndarray
    std: np.ndarray
    theta: np.ndarray | None
    info: dict

    def full_theta(self, robot) -> np.ndarray:
        """``(10 n,)`` a full ``θ`` whose base parameters are this estimate's: :attr:`theta`
        when the file has one, else ``robot``'s own ``θ₀`` moved the least (in the
        2-norm) to match them, ``θ₀ + K⁺ (β − K θ₀)`` with ``K`` the regrouping: the
        dynamics depend on ``θ`` only through ``β``, so every torque is the estimate's.

        Raises:
            ArgumentError: naming ``robot`` if it is not the robot of the estimate (name,
                joint count or base parameters differ).
        """
        from kinedyn.identification.base import base_parameters

        robot = as_robot(robot)
        if robot.name != self.robot or robot.n != self.n:
            raise ArgumentError("robot", robot.name, f"the estimate is of {self.robot} "
                                f"({self.n} joints), not of {robot.name} ({robot.n} joints)")
        if self.theta is not None:
            return self.theta.copy()
        bp = base_parameters(robot)
        if tuple(bp.names) != tuple(self.names):
            raise ArgumentError("robot", robot.name, "the robot's base parameters are not the "
                                "estimate's (another model of the same name?)")
        K = bp.regroup
        theta0 = robot.inertial_parameters()
        return theta0 + np.linalg.pinv(K) @ (self.theta_base - K @ theta0)

    def apply(self, robot):
        """``robot`` with this estimate's inertial parameters (:meth:`full_theta`).

        Raises:
            ArgumentError: as :meth:`full_theta`, or naming ``robot`` when the least change
                of an ols/wls estimate is not physically possible (then identify with
                ``method="physical"``).
        """
        theta = self.full_theta(robot)
        try:
            return as_robot(robot).with_inertial_parameters(theta)
        except ModelError as exc:
            raise ArgumentError("robot", self.robot, f"the {self.method} estimate gives no "
                                f"physically possible link ({exc}); identify with "
                                "method='physical' (kinedyn identify --method physical) for "
                                "a full consistent theta") from None


def estimate_record(result, robot, preprocessing: Preprocessing | None = None,
                    source: str | None = None) -> dict:
    """The JSON-ready record :func:`write_estimate` writes."""
    bp = result.base
    return {"format": ESTIMATE_FORMAT, "version": 1, "robot": robot.name, "n": robot.n,
            "method": result.method, "samples": int(result.samples),
            "source": source, "cond": float(result.cond), "success": bool(result.success),
            "sigma": np.asarray(result.sigma, dtype=float).tolist(),
            "base_parameters": [{"name": nm, "estimate": float(b), "std": float(s)}
                                for nm, b, s in zip(bp.names, result.theta_base,
                                                    result.std)],
            "theta": None if result.theta is None else
            np.asarray(result.theta, dtype=float).tolist(),
            "preprocessing": None if preprocessing is None else asdict(preprocessing)}


def write_estimate(path, result, robot, *, preprocessing: Preprocessing | None = None,
                   source: str | None = None) -> None:
    """Write an :class:`~kinedyn.identification.IdentificationResult` of ``robot`` to
    ``path`` as JSON: the base parameters with their names and std, and ``theta`` (the full
    ``θ``, order of :meth:`~kinedyn.Robot.inertial_parameters`) when the method gave one.
    :func:`load_estimate` reads it back."""
    rec = estimate_record(result, as_robot(robot), preprocessing, source)
    Path(path).write_text(json.dumps(rec, indent=2) + "\n")


def load_estimate(path) -> Estimate:
    """Read an estimate written by :func:`write_estimate` (or ``kinedyn identify --out``).

    Raises:
        ArgumentError: naming ``path`` when the file is missing, not JSON, not an estimate,
            or lacks a field.
    """
    path = Path(path)
    try:
        rec = json.loads(path.read_text())
    except OSError as exc:
        raise ArgumentError("path", str(path), f"cannot read {path}: {exc.strerror}") from None
    except ValueError as exc:
        raise ArgumentError("path", str(path), f"{path.name} is not JSON ({exc})") from None
    if not isinstance(rec, dict) or rec.get("format") != ESTIMATE_FORMAT:
        raise ArgumentError("path", str(path), f"{path.name} is not a kinedyn estimate (no "
                            f"\"format\": \"{ESTIMATE_FORMAT}\"); write one with "
                            "kinedyn identify --out")
    try:
        rows = rec["base_parameters"]
        n = int(rec["n"])
        theta = rec.get("theta")
        est = Estimate(str(rec["robot"]), n, str(rec["method"]),
                       tuple(str(r["name"]) for r in rows),
                       np.array([float(r["estimate"]) for r in rows]),
                       np.array([float(r["std"]) for r in rows]),
                       None if theta is None else np.asarray(theta, dtype=float),
                       {k: v for k, v in rec.items() if k not in
                        ("base_parameters", "theta", "robot", "n", "method")})
    except (KeyError, TypeError, ValueError) as exc:
        raise ArgumentError("path", str(path), f"{path.name}: a malformed estimate "
                            f"({type(exc).__name__}: {exc})") from None
    if est.theta is not None and est.theta.shape != (10 * n,):
        raise ArgumentError("path", str(path), f"{path.name}: theta has {est.theta.size} "
                            f"values, {10 * n} expected for {n} joints")
    return est
