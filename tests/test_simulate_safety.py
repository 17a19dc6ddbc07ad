"""kinedyn.control.simulate, issue 19: no silent wrong answers in the simulation.

Each robot of a Monte Carlo stack stops and clamps at its own limits; a fixed step beyond
the closed loop's stability limit warns, and a run that blows up says so (success False,
with the step and the time constant), on every fixed-step path; Ctrl-C, max_steps and the
memory check end a long run with a result or a clear error; the progress bar appears by
itself on a long run."""
import importlib
import signal
import warnings

import numpy as np
import pytest

import kinedyn as kd
from kinedyn.control import PDGravity, simulate
from kinedyn.control.simulate import StepSizeWarning, check_result_size

SIM = importlib.import_module("kinedyn.control.simulate")  # the module, not the function
RUN = importlib.import_module("kinedyn.control._compiled_run")
COMMON = importlib.import_module("kinedyn.control._common")
ARM = kd.models.planar2r()


def _with_limits(robot, lower, upper):
    return robot.replace(joints=tuple(
        j.__class__(**{**j.__dict__, "lower": lo, "upper": hi})
        for j, lo, hi in zip(robot.joints, lower, upper)))


# -- item 4: each robot of a stack its own limits -------------------------------------------

def test_monte_carlo_stops_and_clamps_each_robot_at_its_own_limits():
    # The arm falls from the horizontal: q1 passes -0.5 rad within 0.6 s, not -3 rad.
    tight = _with_limits(ARM, [-0.5, -3.0], [0.5, 3.0])
    loose = _with_limits(ARM, [-3.0, -3.0], [3.0, 3.0])
    t = np.linspace(0.0, 0.6, 61)
    for method in ("rk4", "semi-implicit-euler"):
        for robots in ([tight, loose], [loose, tight]):  # either one first
            stop = simulate(robots, [0.0, 0.0], [0.0, 0.0], t, method=method,
                            joint_limits="stop")
            clamp = simulate(robots, [0.0, 0.0], [0.0, 0.0], t, method=method,
                             joint_limits="clamp")
            for b, r in enumerate(robots):
                alone = simulate(r, [0.0, 0.0], [0.0, 0.0], t, method=method,
                                 joint_limits="stop", codegen=False)  # the stack's loop
                assert bool(stop.success[b]) == alone.success
                np.testing.assert_array_equal(stop.q[b], alone.q)
                lo = clamp.q[b, :, 0].min()
                if r is tight:
                    assert not stop.success[b] and "left its limits [-0.5, 0.5]" in stop.message
                    assert lo == pytest.approx(-0.5, abs=1e-12)
                else:
                    assert stop.success[b] and np.all(np.isfinite(stop.q[b]))
                    assert lo < -0.8  # it fell past the other robot's stop
                alone = simulate(r, [0.0, 0.0], [0.0, 0.0], t, method=method,
                                 joint_limits="clamp", codegen=False)
                np.testing.assert_array_equal(clamp.q[b], alone.q)


# -- item 6 and 16: a blow-up is a failure, and says what happened --------------------------

def test_one_huge_rk4_step_is_not_a_success():
    for method in ("rk4", "semi-implicit-euler"):
        with pytest.warns(StepSizeWarning, match=r"step is h = 1e\+09 s; the closed loop's "
                                                  r"fastest time constant at the start is"):
            res = simulate(ARM, [0.1, 0.2], [0.0, 0.0], [0.0, 1e9], method=method)
        assert np.all(np.isfinite(res.energy))  # finite, and absurd
        assert res.energy[-1] > 1e6 * res.energy[0]
        assert not res.success and not res
        assert "blew up" in res.message and "h = 1e+09 s" in res.message
        assert "time constant" in res.message
    # the same on the Python path (a torque function)
    with pytest.warns(StepSizeWarning):
        res = simulate(ARM, [0.1, 0.2], [0.0, 0.0], [0.0, 1e9], method="rk4",
                       tau=lambda t: np.zeros(2))
    assert not res.success and "blew up" in res.message
    # a batch says which
    with pytest.warns(StepSizeWarning):
        res = simulate(ARM, [[0.1, 0.2], [0.3, 0.0]], [0.0, 0.0], [0.0, 1e9], method="rk4")
    assert not res.success.any() and "blew up" in res.message


def test_the_step_the_warning_asks_for_is_stable():
    # a stiff loop sampled at 10 Hz: the warning names the substeps that keep it
    ctl = PDGravity(ARM, 1e4, 200.0, [0.5, 0.3])
    t = np.linspace(0.0, 1.0, 11)
    with pytest.warns(StepSizeWarning) as caught:
        bad = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, ctl, method="rk4")
    assert not bad.success
    need = int(str(caught[0].message).split("substeps >= ")[1])
    assert need > 1
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no warning, no blow-up
        good = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, ctl, method="rk4", substeps=need)
    assert good.success
    np.testing.assert_allclose(good.q[-1], [0.5, 0.3], atol=1e-3)


def test_fast_but_stable_runs_do_not_warn():
    t = np.linspace(0.0, 2.0, 2001)
    ctl = PDGravity(ARM, 100.0, 20.0, [0.5, 0.3])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for method in ("rk4", "semi-implicit-euler"):
            assert simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, ctl, method=method).success
            # free motion spun up fast: the energy is large, the step still follows it
            res = simulate(ARM, [0.0, 0.0], [30.0, -30.0], t, method=method, substeps=4)
            assert res.success


def test_python_fixed_step_blow_up_names_the_time_and_the_step():
    t = np.linspace(0.0, 1e9, 5)
    with pytest.warns(StepSizeWarning):
        res = simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, method="rk4",
                       tau=lambda tt: np.zeros(2))
    assert not res.success
    assert "stopped at t = 5e+08 s: the state became non-finite" in res.message
    assert "h = 2.5e+08 s" in res.message and "time constant" in res.message
    assert "tau" not in res.message


def test_codegen_blow_up_is_not_a_singular_mass_matrix():
    t = np.linspace(0.0, 1e9, 5)
    with pytest.warns(StepSizeWarning):
        res = simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, method="rk4", codegen=True)
    assert not res.success
    assert "singular" not in res.message
    assert "stopped at t = 5e+08 s: the state became non-finite" in res.message
    assert "h = 2.5e+08 s" in res.message


# -- item 14: long runs: progress, Ctrl-C, max_steps, memory --------------------------------

def _interrupt_after(t_cut):
    def controller(t, q, qd):
        if t > t_cut:
            raise KeyboardInterrupt
        return np.zeros(2)
    return controller


@pytest.mark.parametrize("method", ["rk4", "RK45"])
def test_ctrl_c_returns_the_run_so_far(method):
    t = np.linspace(0.0, 1.0, 101)
    res = simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, _interrupt_after(0.5), method=method)
    assert not res.success
    assert res.message.startswith("interrupted (KeyboardInterrupt) at t = ")
    assert 0.3 <= res.stop_time <= 0.5
    k = int(np.searchsorted(t, res.stop_time))
    assert np.all(np.isfinite(res.q[:k + 1])) and np.all(np.isnan(res.q[k + 1:]))
    # the samples kept are the uninterrupted run's
    full = simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, lambda tt, q, qd: np.zeros(2),
                    method=method)
    np.testing.assert_allclose(res.q[:k + 1], full.q[:k + 1], rtol=1e-6, atol=1e-9)
    # in a batch, Ctrl-C ends the batch
    res = simulate(ARM, [[0.1, 0.2], [0.2, 0.1]], [0.0, 0.0], t, _interrupt_after(0.5),
                   method=method)
    assert not res.success.any()
    assert "interrupted" in res.message
    assert np.all(np.isnan(res.q[1]))


def test_ctrl_c_stops_the_compiled_loop_at_its_next_chunk(monkeypatch):
    from kinedyn.control import _codegen

    real = _codegen.law_kernel
    calls = []

    def law_kernel(ctrl, clamp):
        kernel = real(ctrl, clamp)

        def interrupted(*args):
            calls.append(args[-1])
            out = kernel(*args)
            signal.raise_signal(signal.SIGINT)  # Ctrl-C during the first chunk
            return out
        return interrupted

    monkeypatch.setattr(_codegen, "law_kernel", law_kernel)
    monkeypatch.setattr(RUN, "CHUNK_STEPS", 16)
    t = np.linspace(0.0, 1.0, 101)
    res = simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, method="rk4", codegen=False)
    assert len(calls) == 1  # one chunk ran, the next did not start
    assert not res.success and "interrupted (KeyboardInterrupt) at t = 0.15 s" in res.message
    assert np.all(np.isfinite(res.q[:16])) and np.all(np.isnan(res.q[16:]))
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    monkeypatch.undo()
    full = simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, method="rk4", codegen=False)
    np.testing.assert_array_equal(res.q[:16], full.q[:16])


def test_max_steps_ends_an_endless_adaptive_run():
    res = simulate(ARM, [0.1, 0.2], [0.0, 0.0], [0.0, 1e9], max_steps=50)
    assert not res.success
    assert "after max_steps = 50 steps of RK45" in res.message
    assert 0.0 < res.stop_time < 1.0
    assert np.isnan(res.q[-1]).all()
    # a run within its budget is the same as without one
    t = np.linspace(0.0, 1.0, 11)
    a = simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, max_steps=10_000)
    b = simulate(ARM, [0.1, 0.2], [0.0, 0.0], t)
    assert a.success and b.success
    np.testing.assert_array_equal(a.q, b.q)
    for bad in (0, -3, 2.5, True, "10"):
        with pytest.raises(kd.ArgumentError, match="max_steps must be None or an int"):
            simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, max_steps=bad)
    with pytest.raises(kd.ArgumentError, match="progress must be None, True or False"):
        simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, progress="yes")


def test_adaptive_run_matches_solve_ivp_with_the_event():
    # the adaptive loop written out is solve_ivp's, to the bit, stops included
    from scipy.integrate import solve_ivp

    arm = _with_limits(ARM, [-0.5, -3.0], [0.5, 3.0])
    t = np.linspace(0.0, 1.0, 51)
    res = simulate(arm, [0.0, 0.0], [0.0, 0.0], t, joint_limits="stop")

    def f(tt, x):
        return np.concatenate([x[2:], kd.forward_dynamics(arm, x[:2], x[2:], np.zeros(2))])

    def limit(tt, x):
        return float(np.min(np.concatenate([x[:2] - arm.lower, arm.upper - x[:2]])))
    limit.terminal = True
    ref = solve_ivp(f, (0.0, 1.0), np.zeros(4), t_eval=t, rtol=1e-8, atol=1e-10,
                    events=[limit])
    assert not res.success and res.stop_time == ref.t_events[0][0]
    np.testing.assert_array_equal(res.q[:ref.y.shape[1]], ref.y[:2].T)


def test_automatic_progress_bar_on_a_long_run(monkeypatch, capsys):
    monkeypatch.setattr(COMMON, "PROGRESS_DELAY", 0.0)  # every run is "long"
    t = np.linspace(0.0, 1.0, 11)
    simulate(ARM, [0.1, 0.2], [0.0, 0.0], t)  # default: progress=None
    assert "simulate (RK45)" in capsys.readouterr().err
    simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, progress=False)
    assert capsys.readouterr().err == ""
    monkeypatch.setattr(COMMON, "PROGRESS_DELAY", 1e9)  # a short run shows nothing
    simulate(ARM, [0.1, 0.2], [0.0, 0.0], t)
    assert capsys.readouterr().err == ""


def test_result_larger_than_memory_is_refused_before_allocating(monkeypatch):
    with pytest.raises(kd.ArgumentError, match=r"t: 1000000000000 output times = "
                                               r"1000000000000 samples of 11 float64 numbers "
                                               r"need 8\.2e\+04 GiB"):
        check_result_size(10 ** 12, 1, 2)
    monkeypatch.setattr(SIM, "_available_memory", lambda: 10_000.0)
    t = np.linspace(0.0, 1.0, 1001)
    for kw in ({"method": "rk4"}, {"method": "RK45"},
               {"method": "rk4", "tau": lambda tt: np.zeros(2)}):
        with pytest.raises(kd.ArgumentError, match=r"1001 output times = 1001 samples of 11 "
                                                   r"float64 numbers need .* \(88088 bytes\)"):
            simulate(ARM, [0.1, 0.2], [0.0, 0.0], t, **kw)
    with pytest.raises(kd.ArgumentError, match=r"t: 3 runs x 1001 output times = 3003 "
                                               "samples"):
        simulate(ARM, np.zeros((3, 2)), [0.0, 0.0], t, method="rk4")
    monkeypatch.setattr(SIM, "_available_memory", lambda: None)  # unknown: no check
    assert simulate(ARM, [0.1, 0.2], [0.0, 0.0], t[:11], method="rk4").success
