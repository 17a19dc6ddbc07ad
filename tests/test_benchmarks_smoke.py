"""The benchmark suite's own logic (no timings: what the benchmarks count, check and print).

- ``bench_coldstart._child`` counts numba's compilations in a child through its
  ``sitecustomize`` hook: one for a first call, none for a load from the disk cache (a
  counter that always said 0 would make "a tour after warmup compiles nothing" vacuous);
- ``_timing.alternate`` interleaves its functions round after round;
- ``bench_dynamics.parallel_rows`` refuses to time a batch that disagrees with Pinocchio's;
- ``bench_versions.find_old`` finds 0.1.0 in the history, and names a missing commit;
- ``run.print_table`` prints the second anchor's columns only where there is one.
"""
from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from benchmarks import _timing, bench_coldstart, bench_versions, run  # noqa: E402

TINY = r"""
import numba

@numba.njit(cache=True)
def twice(x):
    return 2.0 * x

print(twice(1.5))
"""


@pytest.mark.slow
def test_child_counts_compilations_and_not_cache_loads(tmp_path):
    # The script lives in the cache directory, so numba's cache index (keyed by the file)
    # is the same for both runs.
    script = tmp_path / "tiny.py"
    script.write_text(TINY)
    first = bench_coldstart._child([sys.executable, str(script)], str(tmp_path), "first")
    again = bench_coldstart._child([sys.executable, str(script)], str(tmp_path), "again")
    assert first["out"].strip() == again["out"].strip() == "3.0"
    assert first["compiled"] == 1
    assert again["compiled"] == 0
    # The child's CPU is counted (importing numba alone takes well over a millisecond).
    assert first["cpu_s"] > 1e-3 and again["cpu_s"] > 1e-3
    assert (tmp_path / "numba").is_dir()  # the child's own cache, not the user's


def test_child_reports_the_failing_job(tmp_path):
    with pytest.raises(RuntimeError, match=r"broken failed \(3\)"):
        bench_coldstart._child("import sys; sys.exit(3)", str(tmp_path), "broken")


def test_alternate_interleaves_rounds():
    calls = []
    best = _timing.alternate({"a": lambda: calls.append("a"), "b": lambda: calls.append("b")},
                             rounds=3, number=2)
    assert calls == ["a", "b"] + ["a", "a", "b", "b"] * 3  # warm-up, then rounds
    assert set(best) == {"a", "b"} and all(v >= 0 for v in best.values())


def test_threads_sets_and_restores(monkeypatch):
    monkeypatch.setenv("KINEDYN_NUM_THREADS", "5")
    with _timing.threads(2):
        import os

        assert os.environ["KINEDYN_NUM_THREADS"] == "2"
    assert os.environ["KINEDYN_NUM_THREADS"] == "5"


def test_parallel_rows_refuses_a_wrong_batch(monkeypatch):
    pin = pytest.importorskip("pinocchio")
    from benchmarks import bench_dynamics

    model = pin.buildSampleModelManipulator()
    data = model.createData()
    rng = np.random.default_rng(0)
    Q = rng.uniform(-1, 1, (200, model.nq))
    Qd, Qdd = rng.normal(size=(2, 200, model.nv))

    class Arm:
        n = model.nv

    def rnea(robot, q, qd, qdd, out=None, shift=0.0):
        tau = np.array([pin.rnea(model, data, *x) for x in zip(q, qd, qdd)]) + shift
        if out is not None:
            out[...] = tau
            return out
        return tau

    def loop():
        for x in zip(Q, Qd, Qdd):
            pin.rnea(model, data, *x)

    monkeypatch.setitem(bench_dynamics.PARALLEL, "rnea", (rnea, "rneaInParallel"))
    rows = bench_dynamics.parallel_rows("arm", "rnea", Arm(), model, Q, Qd, Qdd, loop, True)
    assert [r["anchor"] for r in rows] == ["pin parallel", "pin parallel, out"]
    assert "loop_us" in rows[0] and "loop_us" not in rows[1]

    def wrong(robot, q, qd, qdd, out=None):
        return rnea(robot, q, qd, qdd, out, shift=1e-7)

    monkeypatch.setitem(bench_dynamics.PARALLEL, "rnea", (wrong, "rneaInParallel"))
    with pytest.raises(AssertionError, match=r"arm rnea: kinedyn's batch and "
                                             r"pin.rneaInParallel differ by"):
        bench_dynamics.parallel_rows("arm", "rnea", Arm(), model, Q, Qd, Qdd, loop, True)


def test_find_old_is_version_0_1_0():
    commit = bench_versions.find_old()
    assert len(commit) == 40
    assert 'version = "0.1.0"' in bench_versions._git("show", f"{commit}:pyproject.toml")
    # 0.1.0 had no regressor (BENCHMARKS.md's comparisons rely on it).
    files = bench_versions._git("ls-tree", "-r", "--name-only", commit, "src/kinedyn")
    assert "regressor" not in files


def test_find_old_names_a_missing_commit():
    with pytest.raises(SystemExit, match="no commit not-a-commit-anywhere"):
        bench_versions.find_old("not-a-commit-anywhere")


def test_print_table_second_anchor_column(capsys):
    base = {"robot": "ur5", "algorithm": "rnea", "kinedyn_us": 0.5, "anchor": "pin parallel",
            "anchor_us": 1.0, "ratio": 0.5}
    run.print_table([dict(base, mode="batch 10000, 2 thr", loop_us=2.0, loop_ratio=0.25),
                     dict(base, mode="per call")])
    head, first, second = capsys.readouterr().out.splitlines()
    assert "pin loop [us]" in head
    assert first.split()[-2:] == ["2.000", "0.25"]
    assert second.split()[-1] == "0.50"
    run.print_table([dict(base, mode="per call")])
    assert "pin loop" not in capsys.readouterr().out
