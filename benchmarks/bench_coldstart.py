"""Cold start: the cost of compiling kinedyn's kernels in a fresh install (empty cache).

Each measurement runs in a child process whose numba cache is a new empty directory
(``NUMBA_CACHE_DIR``), so nothing compiled before is reused: the first call of every public
numeric function of the core (one configuration, then a batch); the tour's first five
sections (the whole tour of 0.1.0: models, kinematics, dynamics, IK, symbolic), and the
whole ``kinedyn tour``, with its prewarm helper (on two cores or more) and without. A
second run with the same (now filled) cache shows the warm start. Run it against another
checkout with ``PYTHONPATH=that/src``.
"""
from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time

FIRST_CALLS = r"""
import time
t0 = time.perf_counter()
import numpy as np
import kinedyn as kd
t_import = time.perf_counter() - t0
r = kd.models.load("puma560")
n = r.n
q, qd, qdd = np.full(n, 0.3), np.full(n, -0.2), np.full(n, 0.1)
Q = np.tile(q, (3, 1))
calls = [
    lambda x, y, z: kd.fk(r, x), lambda x, y, z: kd.link_poses(r, x),
    lambda x, y, z: kd.jacobian(r, x), lambda x, y, z: kd.jacobian_dot_qd(r, x, y),
    lambda x, y, z: kd.rnea(r, x, y, z), lambda x, y, z: kd.mass_matrix(r, x),
    lambda x, y, z: kd.coriolis_matrix(r, x, y), lambda x, y, z: kd.gravity_vector(r, x),
    lambda x, y, z: kd.forward_dynamics(r, x, y, z),
    lambda x, y, z: kd.kinetic_energy(r, x, y), lambda x, y, z: kd.potential_energy(r, x),
]
if hasattr(kd, "regressor"):  # not in 0.1.0, which is measured without it
    calls.append(lambda x, y, z: kd.regressor(r, x, y, z))
t1 = time.perf_counter()
for f in calls:
    f(q, qd, qdd)
t_single = time.perf_counter() - t1
t2 = time.perf_counter()
for f in calls:
    f(Q, Q, Q)
t_batch = time.perf_counter() - t2
print(t_import, t_single, t_batch)
"""


CORE_TOUR = r"""
from kinedyn import tour
for section in tour.SECTIONS[:5]:
    section()
"""


def _child(code_or_argv, cache: str, **extra) -> tuple[float, str]:
    env = dict(os.environ, NUMBA_CACHE_DIR=cache, **extra)
    argv = code_or_argv if isinstance(code_or_argv, list) else [sys.executable, "-c",
                                                                  code_or_argv]
    t0 = time.perf_counter()
    # In the cache directory: the tour writes its figure into the current directory.
    out = subprocess.run(argv, env=env, capture_output=True, text=True, check=True,
                         cwd=cache).stdout
    return time.perf_counter() - t0, out


def run(quick: bool = False) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        for start in ("cold", "warm"):
            _, out = _child(FIRST_CALLS, cache)
            t_import, t_single, t_batch = (float(x) for x in out.split())
            rows.append({"what": "first calls", "start": start, "import_s": t_import,
                         "single_s": t_single, "batched_s": t_batch,
                         "total_s": t_import + t_single + t_batch})
    if not quick:
        kinedyn = os.path.join(os.path.dirname(sys.executable), "kinedyn")
        for what, job, extra in (
                ("tour, 0.1.0 sections", CORE_TOUR, {}),
                ("kinedyn tour, all", [kinedyn, "tour"], {}),
                ("kinedyn tour, all, no helper", [kinedyn, "tour"],
                 {"KINEDYN_TOUR_PREWARM": "0"})):
            with tempfile.TemporaryDirectory() as cache:
                for start in ("cold", "warm"):
                    wall, _ = _child(job, cache, **extra)
                    rows.append({"what": what, "start": start, "total_s": wall})
    return rows


if __name__ == "__main__":
    for r in run(quick="--quick" in sys.argv):
        print(r)
