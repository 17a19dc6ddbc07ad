"""Cold start: the cost of compiling kinedyn's kernels in a fresh install (empty caches).

Each measurement runs in a child process whose caches are new empty directories
(``NUMBA_CACHE_DIR``, ``KINEDYN_CACHE``, ``XDG_CACHE_HOME``), so nothing compiled before is
reused. Every row reports the wall time and the CPU time (user + system) of the child and
of every process it waited for (the tour's prewarm helper, warm-up's workers), from
``resource.getrusage(RUSAGE_CHILDREN)`` around the child: CPU time is what the load of
other processes inflates little, wall time is what a user waits. ``compiled`` counts
numba's compilations (``numba:compile`` events, one per function and signature, callees
included; loads from the disk cache are not compilations) in all those processes, through
a ``sitecustomize`` put ahead on the children's ``PYTHONPATH``.

- the first call of every public numeric function of the core (one configuration, then a
  batch), cold then warm;
- the tour's first five sections (the whole tour of 0.1.0: models, kinematics, dynamics,
  IK, symbolic), and the whole ``kinedyn tour``, with its prewarm helper (on two cores or
  more) and without, each cold then warm;
- ``kinedyn warmup`` in an empty cache, then, in the cache it filled, ``kinedyn tour`` (it
  should compile nothing) and the code generation below (the generated loop's own cost);
- code generation for one robot and law: ``kd.simulate(ur5, ..., controller=PDGravity,
  method="rk4", codegen=True)``, 2 s at 1 kHz, cold then warm; ``call_cpu_s`` and
  ``call_s`` are that call's own CPU and wall time inside the child (without the
  interpreter's start and ``import kinedyn``).

Issue 18's goals: a first ``kinedyn tour`` at most 35 s of CPU, code generation for one
robot and law at most 5 s, a tour after ``kinedyn warmup`` compiling nothing. Run it
against another checkout with ``PYTHONPATH=that/src`` (kept behind the counting hook).
``--quick`` measures only the first calls.
"""
from __future__ import annotations

import os
import resource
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


CODEGEN = r"""
import time
import numpy as np
import kinedyn as kd
from kinedyn.control import PDGravity

robot = kd.models.load("ur5")
m = np.diag(kd.mass_matrix(robot, np.zeros(robot.n)))
ctl = PDGravity(robot, 64.0 * m, 16.0 * m, np.linspace(0.3, -0.3, robot.n))
t = np.linspace(0.0, 2.0, 2001)
z = np.zeros(robot.n)
c0, w0 = time.process_time(), time.perf_counter()
res = kd.simulate(robot, z, z, t, ctl, method="rk4", codegen=True)
c1, w1 = time.process_time(), time.perf_counter()
assert res.success and res.codegen, res.message
print(c1 - c0, w1 - w0)
"""

# Put ahead on the children's PYTHONPATH: every Python process of a job appends one line
# per numba compilation to $KINEDYN_BENCH_COMPILE_LOG. The listener is registered when
# numba.core.event is first imported, so a process that never imports numba pays nothing.
COUNTER = r"""
import os
import sys

_log = os.environ.get("KINEDYN_BENCH_COMPILE_LOG")
if _log:
    import importlib.abc
    import importlib.util

    def _register(event):
        class _Count(event.Listener):
            def on_start(self, ev):
                pass

            def on_end(self, ev):
                f = ev.data["dispatcher"].py_func
                with open(_log, "a") as out:
                    out.write(f"{os.getpid()} {f.__module__}.{f.__qualname__}\n")

        event.register("numba:compile", _Count())

    class _Hook(importlib.abc.MetaPathFinder):
        def find_spec(self, name, path, target=None):
            if name != "numba.core.event":
                return None
            sys.meta_path.remove(self)
            spec = importlib.util.find_spec(name)
            run = spec.loader.exec_module

            def exec_module(module):
                run(module)
                _register(module)

            spec.loader.exec_module = exec_module
            return spec

    sys.meta_path.insert(0, _Hook())
"""


def _child(code_or_argv, cache: str, label: str, **extra) -> dict:
    """Run one job in a child process with its caches under ``cache`` (working directory
    too: the tour writes its figure there). Returns its ``wall_s``, ``cpu_s`` (user + system
    of the child and the processes it waited for), ``compiled`` (numba compilations in all
    of them) and ``out`` (its standard output)."""
    hook = os.path.join(cache, "hook")
    os.makedirs(hook, exist_ok=True)
    with open(os.path.join(hook, "sitecustomize.py"), "w") as f:
        f.write(COUNTER)
    log = os.path.join(cache, f"compiled-{label}.log")
    open(log, "w").close()
    path = os.pathsep.join([hook] + ([os.environ["PYTHONPATH"]]
                                     if os.environ.get("PYTHONPATH") else []))
    env = dict(os.environ, NUMBA_CACHE_DIR=os.path.join(cache, "numba"),
               KINEDYN_CACHE=os.path.join(cache, "kinedyn"),
               XDG_CACHE_HOME=os.path.join(cache, "xdg"), PYTHONPATH=path,
               KINEDYN_BENCH_COMPILE_LOG=log, **extra)
    argv = code_or_argv if isinstance(code_or_argv, list) else [sys.executable, "-c",
                                                                  code_or_argv]
    # Children run one at a time: the difference of RUSAGE_CHILDREN is this one's (and its
    # own waited-for children's) CPU.
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, cwd=cache)
    wall = time.perf_counter() - t0
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    if proc.returncode:
        raise RuntimeError(f"{label} failed ({proc.returncode}):\n{proc.stderr[-3000:]}")
    with open(log) as f:
        names = [line.split()[1] for line in f]
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return {"wall_s": wall, "cpu_s": cpu, "compiled": len(names), "names": names,
            "out": proc.stdout}


def _row(what: str, start: str, res: dict, **more) -> dict:
    row = {"what": what, "start": start, "wall_s": res["wall_s"], "cpu_s": res["cpu_s"],
           "compiled": res["compiled"], **more}
    if start != "cold" and 0 < res["compiled"] <= 20:
        # What a warm cache did not hold: the functions to look at.
        row["which"] = " ".join(sorted(set(res["names"])))
    return row


def run(quick: bool = False) -> list[dict]:
    rows = []
    with tempfile.TemporaryDirectory() as cache:
        for start in ("cold", "warm"):
            res = _child(FIRST_CALLS, cache, f"first-calls-{start}")
            t_import, t_single, t_batch = (float(x) for x in res["out"].split("\n")[-2].split())
            rows.append(_row("first calls", start, res, import_s=t_import,
                             single_s=t_single, batched_s=t_batch))
    if quick:
        return rows
    kinedyn = os.path.join(os.path.dirname(sys.executable), "kinedyn")
    for what, job, extra in (
            ("tour, 0.1.0 sections", CORE_TOUR, {}),
            ("kinedyn tour, all", [kinedyn, "tour"], {}),
            ("kinedyn tour, all, no helper", [kinedyn, "tour"],
             {"KINEDYN_TOUR_PREWARM": "0"})):
        with tempfile.TemporaryDirectory() as cache:
            for start in ("cold", "warm"):
                rows.append(_row(what, start, _child(job, cache, start, **extra)))
    with tempfile.TemporaryDirectory() as cache:
        rows.append(_row("kinedyn warmup", "cold", _child([kinedyn, "warmup", "--no-progress"],
                                                          cache, "warmup")))
        rows.append(_row("kinedyn tour, all", "after warmup",
                         _child([kinedyn, "tour"], cache, "tour")))
        res = _child(CODEGEN, cache, "codegen")
        call_cpu, call_wall = (float(x) for x in res["out"].split("\n")[-2].split())
        rows.append(_row("codegen ur5 PD+g", "after warmup", res, call_cpu_s=call_cpu,
                         call_s=call_wall))
    with tempfile.TemporaryDirectory() as cache:
        for start in ("cold", "warm"):
            res = _child(CODEGEN, cache, start)
            call_cpu, call_wall = (float(x) for x in res["out"].split("\n")[-2].split())
            rows.append(_row("codegen ur5 PD+g", start, res, call_cpu_s=call_cpu,
                             call_s=call_wall))
    return rows


if __name__ == "__main__":
    try:
        from benchmarks.run import print_table
    except ImportError:
        from run import print_table
    print_table(run(quick="--quick" in sys.argv))
