"""``kd.simulate(..., codegen="auto")``, the default: code generated for the robot and law
where it is compiled already or the run is long enough to pay for it (issue 18, item 3)."""
from __future__ import annotations

import numpy as np
import pytest

import kinedyn as kd
from kinedyn import control
import importlib

sim = importlib.import_module("kinedyn.control.simulate")
run_mod = importlib.import_module("kinedyn.control._compiled_run")


def _run(arm, t, **kw):
    ctl = control.PDGravity(arm, Kp=[120, 60], Kd=[25, 10], q_des=[0.7, 0.4])
    return kd.simulate(arm, [-1.2, 0.1], [0.0, 0.0], t, ctl, method="rk4", **kw)


@pytest.mark.slow
def test_auto_generates_for_a_long_run_then_reuses_what_is_compiled(monkeypatch):
    # Numbers no other test uses: nothing generated for this robot is compiled yet.
    arm = kd.models.planar2r(m1=2.3456789, m2=1.2345678)
    other = kd.models.planar2r(m1=2.3456788, m2=1.2345678)
    t = np.linspace(0.0, 0.5, 501)
    generic = _run(arm, t, codegen=False)
    assert not generic.codegen

    short = _run(other, t)                                  # short, nothing compiled
    assert not short.codegen and short.success

    monkeypatch.setattr(run_mod, "AUTO_CODEGEN_STEPS", 400)     # "long enough" for this run
    long = _run(arm, t)
    assert long.codegen and long.success
    np.testing.assert_allclose(long.q, generic.q, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(long.V, generic.V, rtol=1e-10, atol=1e-12)

    monkeypatch.setattr(run_mod, "AUTO_CODEGEN_STEPS", 10**12)  # never long enough now
    again = _run(arm, t[:50])                               # but compiled: it is used
    assert again.codegen
    np.testing.assert_allclose(again.q, generic.q[:50], rtol=1e-12, atol=1e-12)
    assert not _run(other, t[:50]).codegen                  # the other robot: still not


def test_auto_runs_a_stack_and_the_python_paths_without_generated_code():
    arms = [kd.models.planar2r(m2=m) for m in (1.0, 1.5)]
    ctl = control.PDGravity(arms[0], Kp=[120, 60], Kd=[25, 10], q_des=[0.7, 0.4],
                            model_mismatch=True)
    t = np.linspace(0.0, 0.2, 21)
    stack = kd.simulate(arms, [-1.2, 0.1], [0.0, 0.0], t, ctl, method="rk4")
    assert not stack.codegen and stack.success.all()
    adaptive = kd.simulate(arms[0], [-1.2, 0.1], [0.0, 0.0], t, ctl)
    assert not adaptive.codegen


def test_codegen_takes_true_false_or_auto():
    arm = kd.models.load("planar2r")
    with pytest.raises(kd.ArgumentError, match="codegen must be True, False or 'auto'"):
        kd.simulate(arm, [0.0, 0.0], [0.0, 0.0], [0.0, 0.1], method="rk4", codegen="yes")
    with pytest.raises(kd.ArgumentError, match="compiled loop only"):
        kd.simulate(arm, [0.0, 0.0], [0.0, 0.0], [0.0, 0.1], codegen=True)
