"""``kd.warmup()`` and ``kinedyn warmup``: compile kinedyn's kernels for this machine once,
ahead of use, with a progress bar.

numba compiles each kernel on its first call and caches it on disk
(:mod:`kinedyn.kernels._diskcache`); on a 2-core machine a first ``kinedyn tour`` spends
most of its time compiling. Warm-up runs every public numeric function (single and
batched), both inverse kinematics, and each section of the tour, shared among worker
processes. Two workers never compile the same function: a per-function file lock makes
the second wait and load what the first saved (:meth:`PackageCache.locked`). Afterwards
any process of this install, a tour, a notebook, a Dask worker, loads instead of
compiling.

>>> import kinedyn as kd
>>> [job for job in kd.warmup_jobs()][:2]
['core: kinematics', 'core: dynamics']
"""
from __future__ import annotations

import concurrent.futures as cf
import contextlib
import multiprocessing as mp
import os
import tempfile
import time
from dataclasses import dataclass

import numpy as np

__all__ = ["warmup", "warmup_jobs", "WarmupResult"]


def _kinematics() -> None:
    import kinedyn as kd

    r = kd.models.load("puma560")
    q = np.full(r.n, 0.3)
    Q = np.full((3 * 64, r.n), 0.3)  # enough rows to reach the batched twins on threads
    for x in (q, Q):
        kd.fk(r, x)
        kd.link_poses(r, x)
        kd.jacobian(r, x)
        kd.jacobian(r, x, frame="local")
        kd.jacobian_dot_qd(r, x, x)
        kd.manipulability(r, x)


def _dynamics() -> None:
    import kinedyn as kd

    r = kd.models.load("puma560")
    q = np.full(r.n, 0.3)
    Q = np.full((3 * 64, r.n), 0.3)
    for x in (q, Q):
        for f in (kd.mass_matrix, kd.gravity_vector, kd.potential_energy,
                  kd.potential_energy_regressor, kd.gravity_jacobian,
                  kd.mass_matrix_derivatives, kd.mass_matrix_inverse):
            f(r, x)
        for f in (kd.coriolis_matrix, kd.kinetic_energy, kd.kinetic_energy_regressor,
                  kd.mass_matrix_dot):
            f(r, x, x)
        for f in (kd.rnea, kd.forward_dynamics, kd.regressor, kd.rnea_derivatives,
                  kd.forward_dynamics_derivatives):
            f(r, x, x, x)


def _inverse_kinematics() -> None:
    import kinedyn as kd

    for name in ("puma560", "ur5"):
        r = kd.models.load(name)
        X = kd.fk(r, np.full(r.n, 0.3))
        kd.ik_analytic(r, X)
        kd.ik_analytic(r, np.stack([X, X]), full=True)
    panda = kd.models.load("panda")
    kd.ik(panda, kd.fk(panda, np.full(panda.n, 0.3)), seed=0)


def _section(name: str):
    def run() -> None:
        from kinedyn import tour

        with tempfile.TemporaryDirectory(prefix="kinedyn-warmup-") as tmp, \
                contextlib.chdir(tmp):  # the control section writes its figure here
            getattr(tour, name)()
    return run


# The costliest first, so that two workers finish together.
_JOBS = {
    "core: kinematics": _kinematics,
    "core: dynamics": _dynamics,
    "core: inverse kinematics": _inverse_kinematics,
    "tour: control": _section("control"),
    "tour: certificates": _section("certificates"),
    "tour: identification": _section("identification"),
    "tour: inverse kinematics": _section("inverse_kinematics"),
    "tour: symbolic": _section("symbolic"),
    "tour: dynamics": _section("dynamics"),
    "tour: kinematics": _section("kinematics"),
}


def warmup_jobs() -> list[str]:
    """The names of the warm-up jobs, in the order they are started."""
    return list(_JOBS)


@dataclass(frozen=True)
class WarmupResult:
    """What :func:`warmup` did.

    Attributes:
        jobs: ``(name, seconds, error)`` for each job; ``error`` is None, or the message of
            the exception the job raised (its kernels may then be partly compiled).
        seconds: wall time of the whole warm-up [s].
        processes: how many worker processes shared the jobs.
        success: every job ran without an error.
        message: one line saying so.
    """

    jobs: tuple
    seconds: float
    processes: int
    success: bool
    message: str

    def __str__(self) -> str:
        lines = [self.message]
        lines += [f"  {name:<26} {sec:7.1f} s" + (f"  FAILED: {err}" if err else "")
                  for name, sec, err in self.jobs]
        return "\n".join(lines)


def _run_job(name: str):
    t0 = time.perf_counter()
    try:
        _JOBS[name]()
        err = None
    except Exception as exc:  # reported in the result: a failed job only warms less
        err = f"{type(exc).__name__}: {exc}"
    return name, time.perf_counter() - t0, err


def _worker_init() -> None:
    # A worker computes small batches: no thread pool of its own, no terminal line.
    os.environ["KINEDYN_NUM_THREADS"] = "1"
    os.environ["KINEDYN_QUIET"] = "1"


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


def warmup(*, processes: int | None = None, progress: bool = True,
           jobs: list[str] | None = None) -> WarmupResult:
    """Compile kinedyn's kernels for this machine now, so that later processes load them.

    Args:
        processes: worker processes (default: the cores this process may use, at most the
            number of jobs); 1 runs the jobs in this process.
        progress: a tqdm bar on standard error.
        jobs: a subset of :func:`warmup_jobs` (default all).

    Returns:
        :class:`WarmupResult`. A second warm-up of the same install loads everything from
        the disk cache and takes seconds.

    Raises:
        ArgumentError: an unknown job name, or ``processes`` < 1.
    """
    from tqdm.auto import tqdm

    from kinedyn.errors import ArgumentError

    names = warmup_jobs() if jobs is None else list(jobs)
    unknown = [j for j in names if j not in _JOBS]
    if unknown:
        raise ArgumentError("jobs", unknown, f"unknown warm-up job(s) {unknown}; the jobs "
                            f"are {warmup_jobs()}")
    if processes is not None and (not isinstance(processes, int) or processes < 1):
        raise ArgumentError("processes", processes,
                            f"a whole number >= 1 is needed, got {processes!r}")
    P = min(processes or _cores(), len(names)) or 1
    t0 = time.perf_counter()
    done = []
    with tqdm(total=len(names), desc="kinedyn warmup", unit="job", disable=not progress,
              leave=False) as bar:
        if P == 1:
            for name in names:
                done.append(_run_job(name))
                bar.update()
        else:
            # spawn: a fresh interpreter per worker, whatever threads this one has.
            with cf.ProcessPoolExecutor(P, mp_context=mp.get_context("spawn"),
                                        initializer=_worker_init) as pool:
                futures = [pool.submit(_run_job, name) for name in names]
                for fut in cf.as_completed(futures):
                    done.append(fut.result())
                    bar.update()
    order = {name: k for k, name in enumerate(names)}
    done.sort(key=lambda j: order[j[0]])
    seconds = time.perf_counter() - t0
    failed = [name for name, _, err in done if err]
    ok = not failed
    message = (f"kinedyn warmup: {len(done)} jobs in {seconds:.1f} s on {P} process"
               f"{'es' if P > 1 else ''}" + ("" if ok else f"; {len(failed)} failed: {failed}"))
    return WarmupResult(tuple(done), seconds, P, ok, message)
