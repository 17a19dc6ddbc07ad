"""The one call path (kinedyn._call): every public numeric function's fast path equals its
general path bit for bit, ``out=`` writes in place, batches equal loops, threads share the
batched kernels safely, and the fallbacks (no numba entry point, no writable cache) work."""
from __future__ import annotations

import subprocess
import sys
import threading

import numpy as np
import pytest

import kinedyn as kd
from kinedyn import _call

ROBOT = kd.models.load("puma560")
N = ROBOT.n

# Every public numeric function on the call path: (name, call, number of joint arrays).
FUNCTIONS = [
    ("fk", lambda r, x, **k: kd.fk(r, *x, **k), 1),
    ("fk link", lambda r, x, **k: kd.fk(r, *x, link=2, **k), 1),
    ("link_poses", lambda r, x, **k: kd.link_poses(r, *x, **k), 1),
    ("jacobian", lambda r, x, **k: kd.jacobian(r, *x, **k), 1),
    ("jacobian local", lambda r, x, **k: kd.jacobian(r, *x, "local", **k), 1),
    ("jacobian link", lambda r, x, **k: kd.jacobian(r, *x, link="link3", **k), 1),
    ("jacobian_dot_qd", lambda r, x, **k: kd.jacobian_dot_qd(r, *x, **k), 2),
    ("rnea", lambda r, x, **k: kd.rnea(r, *x, **k), 3),
    ("rnea flags", lambda r, x, **k: kd.rnea(r, *x, armature=True, friction=True, **k), 3),
    ("mass_matrix", lambda r, x, **k: kd.mass_matrix(r, *x, **k), 1),
    ("mass_matrix armature", lambda r, x, **k: kd.mass_matrix(r, *x, armature=True, **k), 1),
    ("coriolis_matrix", lambda r, x, **k: kd.coriolis_matrix(r, *x, **k), 2),
    ("gravity_vector", lambda r, x, **k: kd.gravity_vector(r, *x, **k), 1),
    ("forward_dynamics", lambda r, x, **k: kd.forward_dynamics(r, *x, **k), 3),
    ("forward_dynamics flags",
     lambda r, x, **k: kd.forward_dynamics(r, *x, armature=True, friction=True, **k), 3),
    ("kinetic_energy", lambda r, x, **k: kd.kinetic_energy(r, *x, **k), 2),
    ("kinetic_energy armature", lambda r, x, **k: kd.kinetic_energy(r, *x, armature=True, **k),
     2),
    ("potential_energy", lambda r, x, **k: kd.potential_energy(r, *x, **k), 1),
    ("regressor", lambda r, x, **k: kd.regressor(r, *x, **k), 3),
    ("regressor slotine", lambda r, x, **k: kd.regressor(r, *x[:3], v=x[0], **k), 3),
    ("regressor motor", lambda r, x, **k: kd.regressor(r, *x, armature=True, friction=True,
                                                      **k), 3),
    ("kinetic_energy_regressor", lambda r, x, **k: kd.kinetic_energy_regressor(r, *x, **k), 2),
    ("potential_energy_regressor", lambda r, x, **k: kd.potential_energy_regressor(r, *x, **k),
     1),
]
IDS = [f[0] for f in FUNCTIONS]


def inputs(rng, arity, batch=()):
    return [rng.uniform(-2, 2, batch + (N,)) for _ in range(arity)]


def strided(x):
    """The same values, but not a contiguous array: forces the general path."""
    y = np.empty(x.shape[:-1] + (2 * x.shape[-1],))
    y[..., ::2] = x
    return y[..., ::2]


@pytest.mark.parametrize("name, call, arity", FUNCTIONS, ids=IDS)
def test_fast_path_equals_general_path_bit_for_bit(name, call, arity, rng):
    xs = inputs(rng, arity)
    fast = call(ROBOT, xs)
    for other in ([strided(x) for x in xs], [x.tolist() for x in xs]):
        np.testing.assert_array_equal(call(ROBOT, other), fast)
    # out= (the general path) writes the same numbers into the given array.
    res = np.zeros(np.shape(fast))
    got = call(ROBOT, xs, out=res)
    assert got is res
    np.testing.assert_array_equal(res, fast)
    # A built-in model by name gives the same numbers.
    np.testing.assert_array_equal(call("puma560", xs), fast)


@pytest.mark.parametrize("name, call, arity", FUNCTIONS, ids=IDS)
def test_batch_equals_loop(name, call, arity, rng):
    xs = inputs(rng, arity, (3, 70))  # 210 rows: shared among threads
    got = call(ROBOT, xs)
    for i in (0, 2):
        for k in (0, 33, 69):
            np.testing.assert_array_equal(got[i, k], call(ROBOT, [x[i, k] for x in xs]))
    res = np.empty(np.shape(got))
    assert call(ROBOT, xs, out=res) is res
    np.testing.assert_array_equal(res, got)


@pytest.mark.parametrize("name, call, arity", FUNCTIONS, ids=IDS)
def test_errors_name_the_argument(name, call, arity, rng):
    xs = inputs(rng, arity)
    bad = [x.copy() for x in xs]
    bad[-1][2] = np.nan
    with pytest.raises(kd.ShapeError, match="non-finite"):
        call(ROBOT, bad)
    batch = inputs(rng, arity, (300,))
    batch[0][250, 1] = np.inf  # found by the threaded twin, worded from its row
    with pytest.raises(kd.ShapeError, match=r"non-finite value inf at index \(250, 1\)"):
        call(ROBOT, batch)
    with pytest.raises(kd.ShapeError, match="expected shape"):
        call(ROBOT, [x[:-1] for x in xs])
    with pytest.raises(kd.ShapeError, match="out"):
        call(ROBOT, xs, out=np.empty(3))
    with pytest.raises(kd.ShapeError, match="out"):
        call(ROBOT, xs, out=np.empty(np.shape(call(ROBOT, xs)), dtype=np.float32))


def test_robot_argument_errors():
    q = np.zeros(N)
    with pytest.raises(kd.ArgumentError, match="expected a kinedyn.Robot.*NoneType"):
        kd.fk(None, q)
    with pytest.raises(kd.ArgumentError, match="given ndarray"):
        kd.rnea(q, ROBOT, q, q)
    with pytest.raises(kd.ArgumentError, match="unknown built-in model 'puma650'; nearest: puma560"):
        kd.mass_matrix("puma650", q)


def test_link_frames():
    q = np.array([0.1, -0.4, 0.7, 0.2, -0.3, 0.5])
    poses = kd.link_poses(ROBOT, q)
    for k, link in enumerate(ROBOT.links):
        np.testing.assert_allclose(kd.fk(ROBOT, q, link=k), poses[k + 1], atol=1e-15)
        np.testing.assert_array_equal(kd.fk(ROBOT, q, link=link.name), kd.fk(ROBOT, q, link=k))
        J = kd.jacobian(ROBOT, q, link=k)
        assert np.all(J[:, k + 1:] == 0.0)
        # Finite differences of that link's position.
        eps = 1e-7
        for j in range(k + 1):
            dq = np.zeros(N)
            dq[j] = eps
            dp = (kd.fk(ROBOT, q + dq, link=k)[:3, 3] - kd.fk(ROBOT, q - dq, link=k)[:3, 3])
            np.testing.assert_allclose(J[:3, j], dp / (2 * eps), atol=1e-7)
    np.testing.assert_array_equal(kd.fk(ROBOT, q, link=-1), kd.fk(ROBOT, q, link=N - 1))
    with pytest.raises(kd.ArgumentError, match="no link 'link9'; nearest: link"):
        kd.fk(ROBOT, q, link="link9")
    with pytest.raises(kd.ArgumentError, match="out of range"):
        kd.jacobian(ROBOT, q, link=6)
    with pytest.raises(kd.ArgumentError, match="link name or index"):
        kd.jacobian(ROBOT, q, link=1.5)


def test_manipulability_and_condition():
    arm = kd.models.planar2r(l1=1.0, l2=0.7)
    q2 = np.linspace(-3, 3, 13)
    Q = np.stack([np.full_like(q2, 0.3), q2], -1)
    # Yoshikawa's measure of the planar 2R arm: l1 l2 |sin q2|.
    np.testing.assert_allclose(kd.manipulability(arm, Q, axes=[0, 1]), 0.7 * np.abs(np.sin(q2)),
                               atol=1e-12)
    assert kd.manipulability(arm, [0.3, 0.0], axes="trans") == 0.0  # 2 joints, 3 rows
    c = kd.jacobian_condition(arm, Q[1:3], axes=[0, 1])
    s = np.linalg.svd(kd.jacobian(arm, Q[1:3])[:, :2], compute_uv=False)
    np.testing.assert_allclose(c, s[:, 0] / s[:, 1])
    assert kd.jacobian_condition(arm, [0.3, 0.0], axes=[0, 1]) > 1e15  # singular: 1/round-off
    with pytest.raises(kd.ArgumentError, match="axes"):
        kd.manipulability(arm, Q, axes="xyz")
    with pytest.raises(kd.ArgumentError, match="axes"):
        kd.manipulability(arm, Q, axes=[0, 7])


def test_entry_point_fallback(monkeypatch, rng):
    """Where numba's compiled entry points are missing, the dispatcher serves."""

    class NoOverloads:
        def __init__(self, kernel):
            self.kernel = kernel
            self.overloads = {}

        def __call__(self, *args):
            return self.kernel(*args)

    from kinedyn.dynamics import _kernels as K

    fake = NoOverloads(K.rnea_ws)
    c = _call.packed(ROBOT)
    q = rng.uniform(-1, 1, N)
    out, ws = np.empty(N), c.work
    fn = _call.entry(fake, c.J, c.G, q, q, q, 0, out, ws)
    assert fn is fake
    assert fn(c.J, c.G, q, q, q, 0, out, ws) == 0
    np.testing.assert_array_equal(out, kd.rnea(ROBOT, q, q, q))


def test_threads_share_the_batched_kernels(rng):
    """Batched calls from several Python threads at once: no crash, the serial answers."""
    Q = rng.uniform(-2, 2, (4, 500, N))
    want = [kd.rnea(ROBOT, Q[k], Q[k], Q[k]) for k in range(4)]
    got = [None] * 4

    def work(k):
        for _ in range(5):
            got[k] = kd.rnea(ROBOT, Q[k], Q[k], Q[k])

    threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    for k in range(4):
        np.testing.assert_array_equal(got[k], want[k])


def test_single_thread_setting(monkeypatch, rng):
    monkeypatch.setenv("KINEDYN_NUM_THREADS", "1")
    Q = rng.uniform(-2, 2, (300, N))
    np.testing.assert_array_equal(kd.mass_matrix(ROBOT, Q)[123], kd.mass_matrix(ROBOT, Q[123]))


NO_CACHE = r"""
import sys, warnings
from pathlib import Path
from numba.core import config
import kinedyn.kernels._diskcache as disk
# No cache location of its own, as in a read-only install with an unwritable HOME: only a
# directory named by NUMBA_CACHE_DIR (unset here) would do.
def places():
    if config.CACHE_DIR:
        yield Path(config.CACHE_DIR)
disk._places = places
import tempfile
if sys.argv[1] == "none":  # and no temporary directory either
    tempfile.gettempdir = lambda: "/proc/kinedyn-no-such-dir"
with warnings.catch_warnings(record=True) as caught:
    warnings.simplefilter("always")
    import numpy as np
    import kinedyn as kd
    r = kd.models.load("planar2r")
    tau = kd.rnea(r, [0.1, 0.2], [0.0, 0.0], [0.0, 0.0])
    batch = kd.gravity_vector(r, np.zeros((100, 2)))
mine = [w for w in caught if "kinedyn" in str(w.message)]
assert len(mine) == 1, [str(w.message) for w in caught]
print(("not cached" if sys.argv[1] == "none" else "cached in") in str(mine[0].message),
      round(float(tau[0]), 6), batch.shape)
"""


@pytest.mark.slow  # a cold process: compiles every kernel it calls
@pytest.mark.parametrize("fallback", ["temporary directory", "none"])
def test_import_without_a_writable_cache(fallback, monkeypatch):
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    out = subprocess.run([sys.executable, "-c", NO_CACHE, fallback.split()[0]],
                         capture_output=True, text=True, timeout=600)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.split() == ["True", str(round(float(
        kd.rnea(kd.models.load("planar2r"), [0.1, 0.2], [0.0, 0.0], [0.0, 0.0])[0]), 6)),
        "(100,", "2)"]


def test_generated_symbolic_code_is_on_the_call_path(rng):
    """The generated M, C, g: the same fast path, checks, out= and batches."""
    arm = kd.models.load("planar3r")
    fast = kd.symbolic.derive(arm).to_numeric(backend="numba")
    q, qd = rng.uniform(-2, 2, (2, 3))
    Q, Qd = rng.uniform(-2, 2, (2, 150, 3))
    for name, xs, XS in [("mass_matrix", (q,), (Q,)), ("coriolis_matrix", (q, qd), (Q, Qd)),
                         ("gravity_vector", (q,), (Q,))]:
        f = getattr(fast, name)
        one = f(*xs)
        np.testing.assert_array_equal(f(*[strided(x) for x in xs]), one)
        np.testing.assert_array_equal(f(*[x.tolist() for x in xs]), one)
        np.testing.assert_allclose(one, getattr(kd, name)(arm, *xs), atol=1e-12)
        res = np.empty(np.shape(one))
        assert f(*xs, out=res) is res
        batch = f(*XS)
        np.testing.assert_array_equal(batch[77], f(*[X[77] for X in XS]))
        bad = [X.copy() for X in XS]
        bad[0][140, 2] = np.nan
        with pytest.raises(kd.ShapeError, match=r"q: non-finite value nan at index \(140, 2\)"):
            f(*bad)
        with pytest.raises(kd.ShapeError, match="expected shape"):
            f(*[x[:2] for x in xs])


def test_submodules_are_not_shadowed_by_their_functions():
    import importlib

    for name in ("kinedyn.kinematics.numerical_ik", "kinedyn.kinematics.closed_form_ik",
                 "kinedyn.kinematics.forward", "kinedyn.dynamics.inverse",
                 "kinedyn.dynamics.regressor", "kinedyn.dynamics.derivatives"):
        assert type(importlib.import_module(name)).__name__ == "module", name


WORKQUEUE = r"""
import threading
import numpy as np
import kinedyn as kd
r = kd.models.load("puma560")
rng = np.random.default_rng(0)
Q = rng.uniform(-1, 1, (4, 400, 6))
X = kd.fk(r, Q[0, :40])
want = [kd.mass_matrix(r, Q[k]) for k in range(4)]
errors = []
def work(k):
    try:
        for _ in range(3):
            assert np.array_equal(kd.mass_matrix(r, Q[k]), want[k])
            kd.rnea(r, Q[k], Q[k], Q[k])
            kd.ik(r, X[:8], restarts=2)
            kd.ik_analytic(r, X, full=True, respect_limits=False)
    except Exception as exc:
        errors.append(repr(exc))
threads = [threading.Thread(target=work, args=(k,)) for k in range(4)]
[t.start() for t in threads]
[t.join() for t in threads]
print("ok" if not errors else errors)
"""


def test_concurrent_batches_under_the_workqueue_layer():
    """numba's workqueue threading layer aborts the process when parallel kernels are
    entered from several threads at once; kinedyn's batches use no numba threading layer."""
    import os

    env = dict(os.environ, NUMBA_THREADING_LAYER="workqueue")
    out = subprocess.run([sys.executable, "-c", WORKQUEUE], capture_output=True, text=True,
                         timeout=600, env=env)
    assert out.returncode == 0, out.stderr[-2000:]
    assert out.stdout.strip() == "ok", out.stdout


BATCH_FIRST = r"""
import numpy as np
import kinedyn as kd
r = kd.models.load("planar2r")
Q = np.full((3, 2), 0.3)
calls = [kd.fk, kd.link_poses, kd.jacobian, kd.mass_matrix, kd.gravity_vector,
         kd.potential_energy, kd.potential_energy_regressor, kd.gravity_jacobian,
         kd.mass_matrix_derivatives, kd.mass_matrix_inverse]
calls2 = [kd.jacobian_dot_qd, kd.coriolis_matrix, kd.kinetic_energy,
          kd.kinetic_energy_regressor, kd.mass_matrix_dot]
calls3 = [kd.rnea, kd.forward_dynamics, kd.regressor, kd.rnea_derivatives,
          kd.forward_dynamics_derivatives]
for f in calls:
    f(r, Q)
for f in calls2:
    f(r, Q, Q)
for f in calls3:
    f(r, Q, Q, Q)
print(len(calls + calls2 + calls3))
"""


@pytest.mark.slow  # a cold process: compiles every kernel it calls
def test_batched_first_compiles_every_kernel(tmp_path):
    """The batched twins count no references, yet the kernels they call allocate scratch:
    compiled first from a twin (an empty cache, a batch before any single call), each
    kernel must still count its own."""
    import os

    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    out = subprocess.run([sys.executable, "-c", BATCH_FIRST], capture_output=True, text=True,
                         timeout=900, env=env)
    assert out.returncode == 0, out.stderr[-3000:]
    assert out.stdout.strip() == "20"
