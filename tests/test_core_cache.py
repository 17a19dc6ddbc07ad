"""The compiled kernels' disk cache cannot go stale, and batches survive fork, spawn and
threads (issue 18, items 4 and 5).

The cold-process tests compile in fresh interpreters, on a copy of the package: ``slow``.
"""
from __future__ import annotations

import concurrent.futures as cf
import multiprocessing as mp
import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

import kinedyn as kd
from kinedyn._cache import prune
from kinedyn.kernels import _diskcache

PACKAGE = Path(kd.__file__).resolve().parent

# One process's gravity vector, single and batched, printed as exact reprs.
_PROBE = textwrap.dedent("""
    import numpy as np, kinedyn as kd
    from kinedyn.kernels._diskcache import cache_root
    r = kd.models.load("planar2r")
    Q = np.tile([0.3, -0.7], (300, 1))
    print(repr(float(kd.gravity_vector(r, [0.3, -0.7])[1])))
    print(repr(float(kd.gravity_vector(r, Q)[-1, 1])))
    print(cache_root())
""")


def _copy_package(tmp_path: Path) -> Path:
    shutil.copytree(PACKAGE, tmp_path / "kinedyn",
                    ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
    return tmp_path


def _probe(root: Path) -> tuple[float, float, Path]:
    env = dict(os.environ, PYTHONPATH=str(root), KINEDYN_CACHE=str(root / "cache"))
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", _PROBE], env=env, cwd=root, check=True,
                         capture_output=True, text=True, timeout=600).stdout.split()
    return float(out[0]), float(out[1]), Path(out[2])


@pytest.mark.slow
def test_an_edited_helper_reaches_the_next_process(tmp_path):
    """Warm ``gravity_vector`` in a copy of the package, then edit ``kernels/algebra.cross``
    (a helper in another file than the kernel): the next process must compute with the
    new helper, single and batched (numba alone checks only the kernel's own file)."""
    root = _copy_package(tmp_path)
    g1, gb1, cache1 = _probe(root)
    assert g1 == gb1
    assert cache1 == root / "kinedyn" / "__pycache__" / "numba"
    assert any(cache1.rglob("_kernels.gravity_ws-*.nbi"))   # the cache was written and used

    algebra = root / "kinedyn" / "kernels" / "algebra.py"
    src = algebra.read_text()
    old = "return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0"
    assert old in src
    algebra.write_text(src.replace(old, "return 0.0, 0.0, 0.0"))
    g2, gb2, cache2 = _probe(root)

    assert cache2 == cache1 and g2 == gb2
    # With no moment arm from the cross product, gravity loads no joint: g = 0.
    assert g1 != 0.0 and g2 == 0.0


_RACE = textwrap.dedent("""
    import sys, pathlib
    import kinedyn as kd
    import kinedyn.dynamics.gravity  # the kernels imported, not yet compiled
    algebra = pathlib.Path(sys.argv[1])
    algebra.write_text(algebra.read_text().replace(sys.argv[2], "return 0.0, 0.0, 0.0"))
    # compiled now from the code this process imported: the old cross product
    print(repr(float(kd.gravity_vector(kd.models.load("planar2r"), [0.3, -0.7])[1])))
""")


@pytest.mark.slow
def test_a_process_whose_sources_changed_under_it_caches_nothing(tmp_path):
    """An upgrade under a running process: it imported the old helper, the files change,
    then it compiles. Its machine code must not be saved under the new files' stamp, or the
    next process would load the old helper (a silent wrong answer)."""
    root = _copy_package(tmp_path)
    algebra = root / "kinedyn" / "kernels" / "algebra.py"
    old = "return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0"
    env = dict(os.environ, PYTHONPATH=str(root), KINEDYN_CACHE=str(root / "cache"))
    env.pop("NUMBA_CACHE_DIR", None)
    out = subprocess.run([sys.executable, "-c", _RACE, str(algebra), old], env=env, cwd=root,
                         check=True, capture_output=True, text=True, timeout=600).stdout
    assert float(out.split()[0]) != 0.0  # the process ran what it had imported
    g, gb, _ = _probe(root)
    assert g == gb == 0.0  # the next one runs what the files say


def _stamp(root: Path, rel: str) -> str:
    _diskcache._imports_of.clear()
    _diskcache._stamps.clear()
    return _diskcache.source_stamp(root / rel)


def test_stamp_covers_the_imported_closure_and_nothing_else(tmp_path, monkeypatch):
    root = _copy_package(tmp_path) / "kinedyn"
    monkeypatch.setattr(_diskcache, "PACKAGE", root)
    kernel = "dynamics/_kernels.py"
    s0 = _stamp(root, kernel)
    assert s0 == _stamp(root, kernel)
    # An unrelated module (nothing the dynamics kernels import) recompiles nothing.
    (root / "identification" / "estimate.py").write_text(
        (root / "identification" / "estimate.py").read_text() + "\n# an edit\n")
    assert _stamp(root, kernel) == s0
    # A helper two imports away (dynamics/_kernels -> kernels.passes -> kernels.algebra).
    (root / "kernels" / "algebra.py").write_text(
        (root / "kernels" / "algebra.py").read_text() + "\n# an edit\n")
    s1 = _stamp(root, kernel)
    assert s1 != s0
    # A relative import and a function-level import count too.
    extra = root / "kernels" / "_probe_mod.py"
    extra.write_text("def f():\n    from .joint import link_pose\n    return link_pose\n")
    p0 = _stamp(root, "kernels/_probe_mod.py")
    (root / "kernels" / "joint.py").write_text(
        (root / "kernels" / "joint.py").read_text() + "\n# an edit\n")
    assert _stamp(root, "kernels/_probe_mod.py") != p0


def test_a_twin_is_stamped_with_the_kernel_it_binds():
    from kinedyn.dynamics import _kernels
    from kinedyn.kernels import batch

    tw = batch.twin(_kernels.gravity_ws, 1)
    files = _diskcache._bound_kernel_files(tw.py_func)
    assert Path(_kernels.__file__).resolve() in {Path(f).resolve() for f in files}


def test_cache_root_follows_numba_cache_dir(tmp_path, monkeypatch):
    monkeypatch.setattr(_diskcache, "_state", {})
    monkeypatch.setattr(_diskcache.config, "CACHE_DIR", str(tmp_path / "nb"))
    assert _diskcache.cache_root() == tmp_path / "nb" and (tmp_path / "nb").is_dir()
    monkeypatch.setattr(_diskcache.config, "CACHE_DIR", "")
    assert _diskcache.cache_root() == _diskcache.PACKAGE / "__pycache__" / "numba"


def test_generated_modules_are_pruned_by_age_and_size(tmp_path):
    folder = tmp_path / "generated"
    (folder / "__pycache__").mkdir(parents=True)
    now = os.stat(folder).st_mtime
    for k, (age_days, size) in enumerate([(40, 10), (1, 300), (2, 300), (0, 300)]):
        f = folder / f"m{k}.py"
        f.write_bytes(b"#" * size)
        os.utime(f, (now - age_days * 86400, now - age_days * 86400))
    stale = folder / "__pycache__" / "m0.cpython-311.pyc"
    stale.write_bytes(b"x")
    os.utime(stale, (now - 40 * 86400, now - 40 * 86400))
    prune(folder, keep_days=30, max_bytes=700)
    # m0 and its bytecode are too old; then m2 (the oldest left) goes until 600 <= 700.
    assert sorted(p.name for p in folder.iterdir() if p.is_file()) == ["m1.py", "m3.py"]
    assert not stale.exists()


# --- fork, spawn, forkserver, threads ---------------------------------------------------

def _batched_rnea(seed: int) -> np.ndarray:
    r = kd.models.load("ur5")
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-1, 1, (4 * 256, r.n))
    return kd.rnea(r, Q, Q, Q)


def _expected(seed: int) -> np.ndarray:
    r = kd.models.load("ur5")
    rng = np.random.default_rng(seed)
    Q = rng.uniform(-1, 1, (4 * 256, r.n))
    return np.array([kd.rnea(r, x, x, x) for x in Q])


@pytest.fixture(scope="module")
def parent_used_the_pool():
    from kinedyn import _call

    if _call._threads() < 2:
        pytest.skip("one core: no thread pool to inherit")
    _batched_rnea(0)            # the parent's pool now has live threads
    assert _call._pool


def test_fork_pool_after_a_batched_call_returns(parent_used_the_pool):
    ctx = mp.get_context("fork")
    with ctx.Pool(2) as pool:
        res = pool.map_async(_batched_rnea, [1, 2])
        out = res.get(timeout=300)      # a hang before the fix; a failure, not a stall
    for seed, got in zip([1, 2], out):
        np.testing.assert_allclose(got, _expected(seed), rtol=0, atol=1e-12)


@pytest.mark.slow
@pytest.mark.parametrize("method", ["spawn", "forkserver"])
def test_spawned_workers_batch(method):
    ctx = mp.get_context(method)
    with cf.ProcessPoolExecutor(1, mp_context=ctx) as ex:
        got = ex.submit(_batched_rnea, 3).result(timeout=600)
    np.testing.assert_allclose(got, _expected(3), rtol=0, atol=1e-12)


def test_batches_from_several_threads_at_once(parent_used_the_pool):
    with cf.ThreadPoolExecutor(4) as ex:
        outs = list(ex.map(_batched_rnea, range(4, 12)))
    for seed, got in zip(range(4, 12), outs):
        np.testing.assert_allclose(got, _expected(seed), rtol=0, atol=1e-12)


# --- compilation on a budget: one compiler per function, warm-up, the first-compile line --

# A child's prologue: the qualified names of the functions numba compiles, into ``names``.
_LISTEN = """
    from numba.core import event
    names = []
    class Count(event.Listener):
        def on_start(self, ev):
            names.append(ev.data["dispatcher"].py_func.__qualname__)
        def on_end(self, ev):
            pass
    event.register("numba:compile", Count())
"""

_COUNT = textwrap.dedent(_LISTEN + """
    import sys, time
    while time.time() < float(sys.argv[1]):   # both processes start compiling together
        time.sleep(0.01)
    import kinedyn as kd
    kd.gravity_vector(kd.models.load("planar2r"), [0.1, 0.2])
    print(" ".join(names))
""")


@pytest.mark.slow
def test_two_cold_processes_never_compile_the_same_function(tmp_path):
    import time

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), KINEDYN_QUIET="1")
    start = str(time.time() + 3.0)
    procs = [subprocess.Popen([sys.executable, "-c", _COUNT, start], env=env,
                              stdout=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=600)[0].split() for p in procs]
    assert all(p.returncode == 0 for p in procs)
    both = outs[0] + outs[1]
    assert "gravity_ws" in both
    # Each function compiled by one process alone; the other loaded it from the disk.
    assert len(both) == len(set(both)), sorted(both)


@pytest.mark.slow
def test_a_tour_section_after_warmup_compiles_nothing(tmp_path):
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path), KINEDYN_QUIET="1")
    warm = subprocess.run([sys.executable, "-m", "kinedyn", "warmup", "--no-progress"],
                          env=dict(env, KINEDYN_WARMUP_JOBS="tour: symbolic,core: kinematics"),
                          capture_output=True, text=True, timeout=900)
    assert warm.returncode == 0, warm.stderr[-2000:]
    assert "2 jobs" in warm.stdout and "FAILED" not in warm.stdout
    probe = _COUNT.replace(
        'kd.gravity_vector(kd.models.load("planar2r"), [0.1, 0.2])',
        'from kinedyn import tour; tour.symbolic(); tour.kinematics()')
    out = subprocess.run([sys.executable, "-c", probe, "0"], env=env, capture_output=True,
                         text=True, timeout=900)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == []          # loaded, not one function compiled


def test_warmup_arguments_are_checked():
    with pytest.raises(kd.ArgumentError, match="unknown warm-up job"):
        kd.warmup(jobs=["no such job"])
    with pytest.raises(kd.ArgumentError, match="processes"):
        kd.warmup(processes=0)
    res = kd.warmup(jobs=["tour: kinematics"], processes=1, progress=False)
    assert res.success and [j[0] for j in res.jobs] == ["tour: kinematics"]
    assert "1 jobs" in str(res)


class _Stream:
    def __init__(self, tty: bool):
        self.tty, self.text = tty, ""

    def isatty(self):
        return self.tty

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_the_first_compile_is_announced_once_and_only_at_a_terminal(monkeypatch):
    monkeypatch.setattr(_diskcache, "_state", dict(_diskcache._state))
    monkeypatch.delenv("KINEDYN_QUIET", raising=False)
    _diskcache._state.pop("announced", None)
    pipe = _Stream(tty=False)
    assert not _diskcache.announce(pipe) and pipe.text == ""
    monkeypatch.setenv("KINEDYN_QUIET", "1")
    tty = _Stream(tty=True)
    assert not _diskcache.announce(tty) and tty.text == ""
    monkeypatch.delenv("KINEDYN_QUIET")
    assert _diskcache.announce(tty) and tty.text == _diskcache.ANNOUNCE + "\n"
    assert "kinedyn warmup" in tty.text
    assert not _diskcache.announce(tty) and tty.text.count("\n") == 1   # once per process


def test_generated_wrappers_show_their_source_and_traceback_lines():
    import inspect
    import traceback

    src = inspect.getsource(kd.rnea)
    assert src.startswith("def rnea(robot, q, qd, qdd") and "general(" in src
    try:
        kd.rnea(kd.models.load("planar2r"), [0.1], [0.0, 0.0], [0.0, 0.0])
    except kd.ShapeError as exc:
        frames = traceback.extract_tb(exc.__traceback__)
    wrapper = [f for f in frames if f.filename == "<kinedyn wrapper rnea>"]
    assert wrapper and all(f.line for f in wrapper)


_BATCHED = textwrap.dedent(_LISTEN + """
    import numpy as np, kinedyn as kd
    from kinedyn.control import _codegen
    r = kd.models.load("planar2r")
    Q = np.zeros((1000, 2))
    kd.gravity_vector(r, Q)                          # a batch over two threads
    _codegen.dynamics_kernels(r.packed.J, r.packed.G)  # what code generation calls first
    print(" ".join(names) or "-")
""")


@pytest.mark.slow
def test_a_second_process_compiles_nothing_of_a_batch_or_of_code_generation(tmp_path):
    # The threads of a batch each met the twin's cache half made (one compiled with none,
    # in every process), and code generation called a helper from Python (whose entry is
    # never cached): a tour after `kinedyn warmup` compiled both again.
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path / "nb"), KINEDYN_QUIET="1",
               KINEDYN_CACHE=str(tmp_path / "kc"), KINEDYN_NUM_THREADS="2")
    runs = [subprocess.run([sys.executable, "-c", _BATCHED], env=env, capture_output=True,
                           text=True, timeout=600, check=True).stdout.split()
            for _ in range(2)]
    assert any(name.startswith("batched_") for name in runs[0])  # the first one compiled
    assert runs[1] == ["-"], runs[1]


_IS_CACHED = textwrap.dedent("""
    import kinedyn as kd
    from kinedyn.dynamics._kernels import gravity_ws
    from kinedyn.kernels._jit import is_cached
    before = is_cached(gravity_ws)
    kd.gravity_vector(kd.models.load("planar2r"), [0.3, -0.7])
    print(before, is_cached(gravity_ws))
""")


@pytest.mark.slow  # fresh interpreters, one of them compiling gravity
def test_is_cached_says_whether_a_call_would_compile(tmp_path):
    """``kinedyn.kernels._jit.is_cached``: no in an empty cache; yes once compiled; yes in
    the next process before any call (the entry is on disk for these sources); no again
    once the kernel's source changed."""
    root = _copy_package(tmp_path)
    env = dict(os.environ, PYTHONPATH=str(root), KINEDYN_CACHE=str(root / "cache"))
    env.pop("NUMBA_CACHE_DIR", None)

    def run():
        return subprocess.run([sys.executable, "-c", _IS_CACHED], env=env, cwd=root,
                              check=True, capture_output=True, text=True,
                              timeout=600).stdout.split()

    assert run() == ["False", "True"]
    assert run() == ["True", "True"]
    kernel = root / "kinedyn" / "dynamics" / "_kernels.py"
    kernel.write_text(kernel.read_text() + "\n# an edit\n")
    assert run() == ["False", "True"]


def test_is_cached_of_a_plain_function_is_false():
    """Under ``NUMBA_DISABLE_JIT`` a kernel is its Python function: not cached, no error
    (the tour's prewarm check and ``codegen="auto"`` ask it)."""
    from kinedyn.kernels._jit import is_cached

    assert is_cached(lambda x: x) is False
