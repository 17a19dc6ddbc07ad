"""kinedyn now against 0.1.0: every batched function, timed alternately in one run.

    python benchmarks/bench_versions.py [--quick] [--old REF] [--new SRC] [--rounds R]
    python benchmarks/run.py --only versions [--quick]

0.1.0 is checked out from this repository's history into a temporary ``git worktree``
under ``/tmp`` (removed afterwards): the tag ``v0.1.0`` or ``0.1.0`` if there is one, else
commit b036224 (``OLD``: why that one is said there); ``--old`` names another commit. "Now"
is this work tree's ``src`` with whatever edits it holds, or ``--new`` another ``src``.

Each version runs in a worker process of its own (``PYTHONPATH`` its ``src``, ahead of the
editable install), each with its own empty ``NUMBA_CACHE_DIR`` and ``KINEDYN_CACHE`` under
the temporary directory, so that neither loads what the other compiled; both are on two
threads (``KINEDYN_NUM_THREADS``, ``NUMBA_NUM_THREADS``: 0.1.0's batches are numba
``prange`` loops). The workers first compile (warm up) every function, in parallel, then
write their results on the same states, which must agree to 1e-10 (relative to 1 + |x|)
before anything is timed. Then, round after round, each function's batch of 10^4
configurations (10^3 with ``--quick``) of ur5 and panda (example-robot-data) is timed in
one worker and at once in the other (which goes first alternates between rounds); each
keeps its best round. The ratio is now / 0.1.0 (below 1: faster now).

Functions: ``fk``, ``jacobian``, ``rnea``, ``mass_matrix``, ``coriolis_matrix``,
``gravity_vector``, ``forward_dynamics``. Not in ``run.py``'s default areas: it needs the
repository's history (a source archive has none), and with the two warm-ups (both versions
compile from empty caches, at once) it takes 20 s on an idle 2-core machine, 50 to 55 s on
a loaded one (2026-12-18).
"""
from __future__ import annotations

import argparse
import contextlib
import json
import os
import shutil
import site
import subprocess
import sys
import sysconfig
import tempfile
from pathlib import Path

import numpy as np

try:
    from benchmarks._timing import row
except ImportError:  # run as a script from benchmarks/
    from _timing import row

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
THREADS = 2
ROBOTS = {
    "ur5": "ur_description/urdf/ur5_robot.urdf",
    "panda": "panda_description/urdf/panda.urdf",
}
# name: (arrays it takes of Q, Qd, Qdd), the public signature of both versions.
FUNCTIONS = {
    "fk": 1, "jacobian": 1, "rnea": 3, "mass_matrix": 1, "coriolis_matrix": 2,
    "gravity_vector": 1, "forward_dynamics": 3,
}
# 0.1.0 has no tag. It is the last commit of the 0.1.0 work (its CHANGELOG section: no
# regressor, no kernel layer), the commit BENCHMARKS.md's earlier comparisons call 0.1.0.
# Not "the last commit whose pyproject.toml says 0.1.0": the version line was bumped only
# after the first commits of 0.2.0 (the kernel layer, the regressor) had landed.
OLD = "b036224f7653f491a0077e4ab748611c31b9a4c8"
CHECK_ROWS = 200  # the states whose results the two versions must agree on

# The worker: reads JSON requests on stdin, answers one JSON line each on stdout. Written
# against the public API only, which 0.1.0 and now share.
WORKER = r"""
import json, os, sys, time
import numpy as np
import kinedyn as kd

src = os.path.realpath(sys.argv[1])
if not os.path.realpath(kd.__file__).startswith(src + os.sep):
    raise SystemExit(f"kinedyn imported from {kd.__file__}, not from {src}")
batch = int(sys.argv[2])
robots = {name: kd.Robot.from_urdf(path) for name, path in json.loads(sys.argv[3]).items()}
functions = json.loads(sys.argv[4])
# The same states in both versions: one seed, drawn in the same order.
rng = np.random.default_rng(0)
states = {}
for name, r in robots.items():
    Q = rng.uniform(-np.pi, np.pi, (batch, r.n))
    Qd, Qdd = rng.normal(size=(2, batch, r.n))
    states[name] = [Q, Qd, Qdd]

def call(name, fn, rows=None):
    xs = states[name][:functions[fn]]
    if rows is not None:
        xs = [x[:rows] for x in xs]
    return getattr(kd, fn)(robots[name], *xs)

t0 = time.perf_counter()
for name in robots:
    for fn in functions:
        call(name, fn)
print(json.dumps({"version": kd.__version__, "file": kd.__file__,
                  "n": {name: r.n for name, r in robots.items()},
                  "warmup_s": time.perf_counter() - t0}), flush=True)
for line in sys.stdin:
    req = json.loads(line)
    if req["op"] == "check":
        out = {f"{name}_{fn}": call(name, fn, req["rows"]) for name in robots
               for fn in functions}
        np.savez(req["path"], **out)
        print(json.dumps({"ok": True}), flush=True)
    elif req["op"] == "time":
        number, N = req["number"], len(states[req["robot"]][0])
        t0 = time.perf_counter()
        for _ in range(number):
            call(req["robot"], req["fn"])
        print(json.dumps({"us": (time.perf_counter() - t0) / number / N * 1e6}), flush=True)
"""


def _git(*args: str) -> str:
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True,
                          check=True).stdout.strip()


def find_old(ref: str | None = None) -> str:
    """The commit of 0.1.0 (see ``OLD``), or of ``ref``, as a full hash."""
    if ref is None:
        tags = set(_git("tag", "-l").split())
        ref = next((t for t in ("v0.1.0", "0.1.0") if t in tags), OLD)
    try:
        return _git("rev-parse", "--verify", "--quiet", ref + "^{commit}")
    except subprocess.CalledProcessError:
        raise SystemExit(f"no commit {ref} in {ROOT} (a shallow clone?): fetch the history "
                         "or pass --old REF") from None


@contextlib.contextmanager
def worktree(commit: str, parent: str):
    """``commit`` checked out (detached) in a new directory under ``parent``, removed after."""
    path = os.path.join(parent, "src-" + commit[:10])
    _git("worktree", "add", "--detach", "--quiet", path, commit)
    try:
        yield path
    finally:
        subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", path],
                       capture_output=True)
        shutil.rmtree(path, ignore_errors=True)
        subprocess.run(["git", "-C", str(ROOT), "worktree", "prune"], capture_output=True)


def erd_path(relpath: str) -> str:
    """Path of an ``example-robot-data`` URDF (the lookup of ``kd.models.example_robot_data``,
    here so that this process needs neither version of kinedyn)."""
    for sp in [sysconfig.get_paths()["purelib"], *site.getsitepackages()]:
        p = Path(sp) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / relpath
        if p.exists():
            return str(p)
    raise ModuleNotFoundError(f"example-robot-data ({relpath} not found)")


class Worker:
    """One version's worker process (see ``WORKER``)."""

    def __init__(self, label: str, src: str, tmp: str, batch: int, paths: dict):
        self.label = label
        env = dict(os.environ, PYTHONPATH=src, KINEDYN_NUM_THREADS=str(THREADS),
                   NUMBA_NUM_THREADS=str(THREADS), OMP_NUM_THREADS=str(THREADS),
                   NUMBA_CACHE_DIR=os.path.join(tmp, f"numba-{label}"),
                   KINEDYN_CACHE=os.path.join(tmp, f"kinedyn-{label}"))
        self.proc = subprocess.Popen(
            [sys.executable, "-c", WORKER, src, str(batch), json.dumps(paths),
             json.dumps(FUNCTIONS)], env=env, cwd=tmp, stdin=subprocess.PIPE,
            stdout=subprocess.PIPE, text=True)

    def answer(self) -> dict:
        line = self.proc.stdout.readline()
        if not line:
            raise RuntimeError(f"the {self.label} worker stopped (exit code "
                               f"{self.proc.wait()}; its error is above)")
        return json.loads(line)

    def ask(self, **req) -> dict:
        self.proc.stdin.write(json.dumps(req) + "\n")
        self.proc.stdin.flush()
        return self.answer()

    def close(self) -> None:
        if self.proc.poll() is None:
            self.proc.stdin.close()
            try:
                self.proc.wait(timeout=30)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()


def run(quick: bool = False, old: str | None = None, rounds: int | None = None,
        new: str | None = None) -> list[dict]:
    batch = 1_000 if quick else 10_000
    new_src = os.path.realpath(new or ROOT / "src")
    rounds = rounds or (3 if quick else 7)
    commit = find_old(old)
    head = subprocess.run(["git", "-C", new_src, "rev-parse", "HEAD"], capture_output=True,
                          text=True).stdout.strip() or "?"
    dirty = subprocess.run(["git", "-C", new_src, "status", "--porcelain",
                            "--untracked-files=no", "--", "."], capture_output=True,
                           text=True).stdout.strip()
    print(f"  now: {new_src} at {head[:10]}{' with uncommitted edits' if dirty else ''}; "
          f"old: {commit[:10]}; {batch} configurations, {THREADS} threads, best of {rounds} "
          f"alternating rounds")
    paths = {name: erd_path(rel) for name, rel in ROBOTS.items()}
    with tempfile.TemporaryDirectory(prefix="kinedyn-versions-", dir="/tmp") as tmp, \
            worktree(commit, tmp) as old_root:
        # Both start (and compile) at once; each then says it is ready.
        workers = [Worker("now", new_src, tmp, batch, paths),
                   Worker("0.1.0", os.path.join(old_root, "src"), tmp, batch, paths)]
        try:
            infos = [w.answer() for w in workers]
            for w, info in zip(workers, infos):
                print(f"  {w.label}: kinedyn {info['version']} from {info['file']}, warm-up "
                      f"{info['warmup_s']:.1f} s (compiling, both at once)")
            if infos[0]["n"] != infos[1]["n"]:
                raise AssertionError(f"the versions read different robots: now "
                                     f"{infos[0]['n']} joints, 0.1.0 {infos[1]['n']}")
            results = []
            for w in workers:
                path = os.path.join(tmp, f"check-{w.label}.npz")
                w.ask(op="check", rows=CHECK_ROWS, path=path)
                results.append(np.load(path))
            # Timing a wrong answer measures nothing: both versions agree first.
            for key in results[0].files:
                a, b = results[0][key], results[1][key]
                err = np.max(np.abs(a - b) / (1.0 + np.abs(b)))
                if not err <= 1e-10:
                    raise AssertionError(f"{key}: now and 0.1.0 differ by {err:.3g} "
                                         "(relative, over 1e-10)")
            best = {}
            for r in range(rounds):
                for name in ROBOTS:
                    for fn in FUNCTIONS:
                        for w in (workers if r % 2 == 0 else workers[::-1]):
                            us = w.ask(op="time", robot=name, fn=fn, number=3)["us"]
                            key = (name, fn, w.label)
                            best[key] = min(best.get(key, float("inf")), us)
        finally:
            for w in workers:
                w.close()
    return [row(name, fn, f"batch {batch}, {THREADS} thr", best[name, fn, "now"],
                "kinedyn 0.1.0", best[name, fn, "0.1.0"])
            for name in ROBOTS for fn in FUNCTIONS]


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--quick", action="store_true", help="10^3 configurations, 3 rounds")
    p.add_argument("--old", help="the commit to compare with (default: 0.1.0)")
    p.add_argument("--new", help="the src directory to measure (default: this work tree's)")
    p.add_argument("--rounds", type=int, help="alternating rounds (default 7, quick 3)")
    args = p.parse_args(argv)
    sys.path.insert(0, str(ROOT))
    from benchmarks.run import print_table

    print_table(run(args.quick, args.old, args.rounds, args.new))
    return 0


if __name__ == "__main__":
    sys.exit(main())
