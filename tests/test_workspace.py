"""Model and Data (kinedyn.compiled): the packed model is read-only and carries the parent of
every body; every public kernel works in its caller's workspace and allocates nothing; a
workspace's old contents never reach a result."""
from __future__ import annotations

import pickle
import sys

import numpy as np
import pytest

import kinedyn as kd
from kinedyn import compiled as P
from kinedyn.kernels._jit import counts_references

ROBOT = kd.models.load("puma560")


def _public_functions() -> list:
    """Every function on the call path (kinedyn._call.numeric), public or private, once."""
    import kinedyn.dynamics.derivatives  # noqa: F401
    import kinedyn.dynamics.regressor  # noqa: F401

    seen, out = set(), []
    for name, mod in sorted(sys.modules.items()):
        if not name.startswith("kinedyn.") or mod is None:
            continue
        for attr in sorted(vars(mod)):
            fn = getattr(mod, attr)
            spec = getattr(fn, "__wrapped_spec__", None)
            if spec is not None and callable(fn) and id(spec) not in seen:
                seen.add(id(spec))
                out.append((f"{name}.{attr}", fn, spec))
    return out


FUNCTIONS = [f for f in _public_functions() if f[0].split(".")[1] in ("dynamics",
                                                                       "kinematics")]


def test_the_call_path_covers_every_algorithm():
    names = {f[0].rsplit(".", 1)[1] for f in FUNCTIONS}
    assert {"rnea", "mass_matrix", "coriolis_matrix", "gravity_vector", "forward_dynamics",
            "fk", "jacobian", "jacobian_dot_qd", "link_poses", "kinetic_energy",
            "mass_matrix_inverse", "_forward_dynamics_derivatives"} <= names


@pytest.mark.skipif(not counts_references(), reason="this numba has no _nrt option")
@pytest.mark.parametrize("name, fn, spec", FUNCTIONS, ids=[f[0] for f in FUNCTIONS])
def test_every_kernel_is_compiled_without_allocation(name, fn, spec):
    # Compiled without reference counting, numba cannot type an allocation at all
    # (np.empty has no implementation there): that the kernel runs proves it allocates
    # nothing.
    assert spec.kernel.targetoptions.get("_nrt") is False, name
    rng = np.random.default_rng(1)
    fn(ROBOT, *(rng.uniform(-1, 1, ROBOT.n) for _ in spec.arrays))


@pytest.mark.parametrize("name, fn, spec", FUNCTIONS, ids=[f[0] for f in FUNCTIONS])
def test_old_workspace_contents_never_reach_a_result(name, fn, spec):
    rng = np.random.default_rng(2)
    xs = [rng.uniform(-1, 1, ROBOT.n) for _ in spec.arrays]
    work = ROBOT.packed.work
    work[:] = np.nan
    a = np.array(fn(ROBOT, *xs))
    work[:] = 1e300
    b = np.array(fn(ROBOT, *xs))
    assert np.isfinite(a).all()
    np.testing.assert_array_equal(a, b)
    # The batched path: each thread's own workspace, the same numbers.
    X = [np.repeat(x[None], 300, axis=0) for x in xs]
    np.testing.assert_array_equal(np.array(fn(ROBOT, *X))[-1], a)


def test_the_packed_model_is_read_only_and_carries_parents():
    c = ROBOT.packed
    assert c is ROBOT.packed and P.compiled(ROBOT) is c
    for arr in (c.J, c.G, c.parent):
        with pytest.raises(ValueError):
            arr[0] = 1
    np.testing.assert_array_equal(c.parent, np.arange(ROBOT.n) - 1)
    np.testing.assert_array_equal(c.J[:, P.C_PARENT], c.parent)
    assert c.work.shape == (P.workspace_size(ROBOT.n),)


def test_a_pickled_model_makes_its_own_workspace():
    c = pickle.loads(pickle.dumps(ROBOT.packed))
    np.testing.assert_array_equal(c.J, ROBOT.packed.J)
    np.testing.assert_array_equal(c.parent, ROBOT.packed.parent)
    assert c.work is not ROBOT.packed.work and c.work.shape == ROBOT.packed.work.shape
    r = pickle.loads(pickle.dumps(ROBOT))
    assert "packed" not in r._memo  # the memo stays behind; the copy packs itself anew


def test_a_symbolic_robot_has_no_packing():
    with pytest.raises(kd.ModelError, match="symbolic parameters"):
        kd.models.load("planar2r", symbolic=True).packed


def test_a_layout_that_outgrows_the_workspace_fails_at_once():
    assert P.fits(P.WS_COLS) == P.WS_COLS
    with pytest.raises(AssertionError, match="exceeds WS_COLS"):
        P.fits(P.WS_COLS + 1)
    with pytest.raises(AssertionError, match="WS_SQUARE"):
        P.fits(10, square=P.WS_SQUARE + 1)


@pytest.mark.parametrize("call", [
    lambda r, q, v: kd.forward_dynamics(r, q, v, np.zeros_like(v)),
    lambda r, q, v: kd.rnea(r, q, v, np.zeros_like(v)),
    lambda r, q, v: kd.jacobian_dot_qd(r, q, v),
    lambda r, q, v: kd.kinetic_energy(r, q, v),
    lambda r, q, v: kd.forward_dynamics_derivatives(r, q, v, np.zeros_like(v)).dqdd_dq,
], ids=["forward_dynamics", "rnea", "jacobian_dot_qd", "kinetic_energy", "aba derivatives"])
def test_finite_inputs_whose_result_overflows_are_an_error_not_nan(call):
    q = np.full(ROBOT.n, 0.3)
    v = np.full(ROBOT.n, 1e160)  # its square is beyond float64 (each of these is quadratic)
    with pytest.raises(kd.ShapeError, match=r"qd: .*overflows float64.*1e\+160"):
        call(ROBOT, q, v)
    # a batch names it too, and a batch whose rows are fine still answers
    with pytest.raises(kd.ShapeError, match="overflows float64"):
        call(ROBOT, np.stack([q, q]), np.stack([np.ones(ROBOT.n), v]))
    assert np.isfinite(call(ROBOT, q, np.full(ROBOT.n, 1e100))).all()
