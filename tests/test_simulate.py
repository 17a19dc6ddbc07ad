"""kinedyn.control.simulate: energy conservation in free motion, the compiled loop against
the same steps in Python and against the adaptive integrator, batches and Monte Carlo,
joint limits, friction and armature, progress bar, and every error path."""
import numpy as np
import pytest

import kinedyn as kd
from kinedyn import trajectory as tj
from kinedyn.control import (PD, ComputedTorque, PDGravity, PDPlus, SimulationResult,
                             simulate)

ARM = kd.models.planar2r()
PUMA = kd.models.load("puma560")
QP = np.array([0.1, 0.5, -1.0, 0.2, 0.6, 0.1])


def _drift(E):
    return np.abs(E - E[0]).max() / abs(E[0])


@pytest.mark.parametrize("robot,q0", [(ARM, [0.3, -0.5]), (PUMA, QP)],
                         ids=["planar2r", "puma560"])
def test_free_motion_conserves_energy_adaptive(robot, q0):
    t = np.linspace(0.0, 10.0, 201)
    res = simulate(robot, q0, np.full(robot.n, 0.5), t, method="DOP853", rtol=1e-10,
                   atol=1e-12)
    assert res.success and res.V is None
    assert _drift(res.energy) < 1e-6
    # the energy is K + P of the state, computed independently
    E = kd.kinetic_energy(robot, res.q, res.qd) + kd.potential_energy(robot, res.q)
    np.testing.assert_allclose(res.energy, E, rtol=1e-14)
    np.testing.assert_allclose(res.tau, 0.0)
    # and the arm really moved (a test that could not fail otherwise)
    assert np.ptp(res.q, axis=0).min() > 0.1


def test_free_motion_rk4_at_1khz_drifts_less_than_1e6():
    t = np.linspace(0.0, 10.0, 10001)
    res = simulate(ARM, [0.3, -0.5], [0.5, 0.5], t, method="rk4")
    assert res.success
    assert _drift(res.energy) < 1e-6
    # semi-implicit Euler is symplectic: bounded error of order h, no secular drift
    res2 = simulate(ARM, [0.3, -0.5], [0.5, 0.5], t, method="semi-implicit-euler")
    half = _drift(res2.energy[:5000])
    assert 1e-6 < _drift(res2.energy) < 3 * half + 1e-3


def test_rk4_converges_at_fourth_order():
    """Halving the step divides the error by about 16 (a reference from DOP853)."""
    t = np.linspace(0.0, 1.0, 11)
    ref = simulate(ARM, [0.3, -0.5], [1.0, 0.5], t, method="DOP853", rtol=1e-12, atol=1e-13)
    e = [np.abs(simulate(ARM, [0.3, -0.5], [1.0, 0.5], t, method="rk4", substeps=s).q
                - ref.q).max() for s in (5, 10)]
    assert 12 < e[0] / e[1] < 20


def _gains(robot, w):
    """Diagonal gains that place each joint's poles near ``-w`` (the puma's wrist inertia is
    1e4 times its shoulder's: one gain for all would make the loop stiff)."""
    m = np.diag(kd.mass_matrix(robot, np.zeros(robot.n)))
    return m * w**2, 2 * m * w


CONTROLLERS = [
    lambda r, qs: PD(r, *_gains(r, 20.0), qs),
    lambda r, qs: PDGravity(r, *_gains(r, 10.0), qs),
    lambda r, qs: ComputedTorque(r, 25.0, 10.0, tj.quintic(np.zeros(r.n), qs, 1.0)),
    lambda r, qs: PDPlus(r, *_gains(r, 10.0), tj.minimum_jerk(np.zeros(r.n), qs, 1.0)),
]


@pytest.mark.parametrize("make", CONTROLLERS, ids=["pd", "pd-gravity", "computed-torque",
                                                   "pd-plus"])
@pytest.mark.parametrize("method", ["rk4", "semi-implicit-euler"])
def test_compiled_loop_equals_python_loop(make, method):
    """The compiled controllers, trajectories and integrators against the Python ones: the
    same steps through kd.forward_dynamics and the controllers' Python torque."""
    qs = QP * 0.5
    ctl = make(PUMA, qs)
    t = np.linspace(0.0, 0.5, 51)
    fast = simulate(PUMA, np.zeros(6), np.zeros(6), t, ctl, method=method, substeps=4)

    def slow_ctl(tt, q, qd):  # not a built-in: forces the Python loop
        return ctl(tt, q, qd)

    slow = simulate(PUMA, np.zeros(6), np.zeros(6), t, slow_ctl, method=method, substeps=4)
    assert slow.V is None and fast.V is not None
    for name in ("q", "qd", "qdd", "tau", "energy"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-9,
                                   atol=1e-9, err_msg=name)
    np.testing.assert_allclose(fast.V, ctl.V(t, fast.q, fast.qd), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(fast.Vdot, ctl.Vdot(t, fast.q, fast.qd), rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("robot", [ARM, PUMA], ids=["planar2r", "puma560"])
@pytest.mark.parametrize("method", ["rk4", "semi-implicit-euler"])
def test_compiled_slotine_li_equals_python_loop(robot, method, monkeypatch):
    """The adaptive law in the compiled loop (regressor, update and estimate integrated with
    the state) against the same steps in Python, and RK4 against the adaptive integrator."""
    import sys

    from kinedyn.control import SlotineLi

    S = sys.modules["kinedyn.control.simulate"]
    n = robot.n
    ref = tj.quintic(np.zeros(n), QP[:n], 1.0)
    th = robot.inertial_parameters()
    theta0 = th * np.repeat(np.linspace(0.6, 1.4, n), 10)
    m = np.diag(kd.mass_matrix(robot, np.zeros(n)))
    ctl = SlotineLi(robot, 6.0, 8 * m + 0.05, 2.0 * (np.abs(theta0) + 1e-3), ref, theta0)
    t = np.linspace(0.0, 0.5, 26)
    q0 = np.full(n, 0.05)
    h = 40  # 0.5 ms: the wrist's loop is fast (its inertia is 1e-4 of the shoulder's)
    python_run = S._python_run
    with monkeypatch.context() as mp:  # the fixed-step run must not take the Python loop
        mp.setattr(S, "_python_run", None)
        fast = simulate(robot, q0, np.zeros(n), t, ctl, method=method, substeps=h)
    slow = python_run(robot, q0, np.zeros(n), t, ctl, None, np.zeros(n), method, 1e-8,
                         1e-10, h, False, False, "ignore", False)
    assert fast.success and slow.success, (fast.message, slow.message)
    for name in ("q", "qd", "qdd", "tau", "energy", "V", "Vdot", "theta_hat"):
        np.testing.assert_allclose(getattr(fast, name), getattr(slow, name), rtol=1e-9,
                                   atol=1e-10, err_msg=name)
    assert np.abs(fast.theta_hat[-1] - theta0).max() > 1e-4  # it adapted
    np.testing.assert_allclose(fast.V, ctl.V(t, fast.q, fast.qd, fast.theta_hat), rtol=1e-9)
    if method == "rk4":
        ref_run = simulate(robot, q0, np.zeros(n), t, ctl, method="DOP853", rtol=1e-11,
                           atol=1e-12)
        np.testing.assert_allclose(fast.q, ref_run.q, atol=1e-6)
        np.testing.assert_allclose(fast.theta_hat, ref_run.theta_hat,
                                   atol=1e-5 * np.abs(theta0).max())
    # a batch runs each initial condition as its own simulation
    Q0 = np.stack([q0, -q0])
    both = simulate(robot, Q0, np.zeros((2, n)), t, ctl, method=method, substeps=h)
    np.testing.assert_array_equal(both.theta_hat[0], fast.theta_hat)
    assert both.theta_hat.shape == (2, t.size, 10 * n)


def test_compiled_rk4_agrees_with_adaptive():
    ctl = PDGravity(ARM, 100.0, 20.0, [0.5, 0.3])
    t = np.linspace(0.0, 1.0, 101)
    a = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, ctl, method="rk4", substeps=10)
    b = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, ctl, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a.q, b.q, atol=1e-7)   # RK4's error at h = 1 ms
    np.testing.assert_allclose(a.V, b.V, atol=1e-6)


def test_batch_over_initial_conditions_equals_single_runs():
    rng = np.random.default_rng(1)
    q0 = rng.uniform(-1, 1, (5, 2))
    qd0 = rng.uniform(-1, 1, (5, 2))
    ctl = PDGravity(ARM, 50.0, 10.0, [0.5, 0.3])
    t = np.linspace(0.0, 0.5, 51)
    batch = simulate(ARM, q0, qd0, t, ctl, method="rk4", substeps=2)
    assert batch.q.shape == (5, 51, 2) and batch.V.shape == (5, 51)
    assert batch.success.shape == (5,) and batch.success.all()
    for b in range(5):
        one = simulate(ARM, q0[b], qd0[b], t, ctl, method="rk4", substeps=2)
        np.testing.assert_array_equal(batch.q[b], one.q)
        np.testing.assert_array_equal(batch.V[b], one.V)
    # a batch under the adaptive integrator too (one solve_ivp per run)
    ad = simulate(ARM, q0[:2], qd0[:2], t, ctl)
    np.testing.assert_allclose(ad.q, batch.q[:2], atol=1e-5)


def test_monte_carlo_over_robot_parameters():
    robots = [kd.models.planar2r(m2=m) for m in (0.5, 1.0, 2.0)]
    t = np.linspace(0.0, 3.0, 301)
    ctl = PDGravity(ARM, 100.0, 20.0, [0.5, 0.3], model_mismatch=True)  # the nominal model
    mc = simulate(robots, [0.0, 0.0], [0.0, 0.0], t, ctl, method="rk4", substeps=10)
    assert mc.q.shape == (3, 301, 2)
    for b, r in enumerate(robots):
        def law(tt, q, qd):
            return ctl(tt, q, qd)
        one = simulate(r, [0.0, 0.0], [0.0, 0.0], t, law, method="rk4", substeps=10)
        np.testing.assert_allclose(mc.q[b], one.q, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(mc.energy[b], one.energy, rtol=1e-12)
    # only the nominal arm settles on the set point: the others keep a gravity error
    assert np.abs(mc.q[1, -1] - [0.5, 0.3]).max() < 1e-3
    assert np.abs(mc.q[2, -1] - [0.5, 0.3]).max() > 0.05


def test_joint_limits_stop_the_run_and_say_where():
    arm = kd.models.planar2r()
    arm = arm.replace(joints=tuple(j.__class__(**{**j.__dict__, "lower": -0.5, "upper": 0.5})
                                   for j in arm.joints))
    t = np.linspace(0.0, 3.0, 301)
    for method in ("rk4", "RK45"):
        res = simulate(arm, [0.0, 0.0], [0.0, 0.0], t, method=method, joint_limits="stop")
        assert not res.success
        assert "left its limits [-0.5, 0.5]" in res.message
        assert 0.0 < res.stop_time < 3.0
        k = np.searchsorted(t, res.stop_time)
        # the joint named is the one at its limit when the run stopped
        j = int(res.message.split("joint 'q")[1][0]) - 1
        last = res.q[k - 1]
        assert abs(last[j]) == pytest.approx(0.5, abs=0.05) and abs(last[1 - j]) < 0.5
        assert np.all(np.isnan(res.q[k + 1:]))
        assert np.all(np.abs(res.q[:k - 1]) <= 0.5 + 1e-9)
    free = simulate(arm, [0.0, 0.0], [0.0, 0.0], t, method="rk4")
    assert free.success and np.abs(free.q).max() > 0.5


def test_joint_limits_clamp_holds_the_arm_at_its_stops():
    """Hard inelastic stops: the hanging arm falls onto its limits and rests there; nothing
    passes a limit, the velocity into a stop is zero there, the energy only drops; compiled
    and Python loops agree; adaptive integrators refuse."""
    import sys

    S = sys.modules["kinedyn.control.simulate"]
    arm = kd.models.planar2r()
    arm = arm.replace(joints=tuple(j.__class__(**{**j.__dict__, "lower": -0.5, "upper": 0.5})
                                   for j in arm.joints))
    t = np.linspace(0.0, 3.0, 301)
    for method in ("rk4", "semi-implicit-euler"):
        res = simulate(arm, [0.0, 0.0], [0.0, 0.0], t, method=method, substeps=5,
                       joint_limits="clamp")
        assert res.success
        assert np.all(np.abs(res.q) <= 0.5)
        at = np.isclose(np.abs(res.q), 0.5, rtol=0, atol=1e-15)
        assert at.any()                                   # it reached a stop ...
        assert np.all(res.qd[at] * np.sign(res.q[at]) <= 0.0)  # ... and does not push on
        # free motion, only the stops act: they take energy; resting on them, the steps
        # chatter, which returns energy of the order of the step (first order: a tenth of
        # it with a step ten times shorter)
        assert res.energy[-1] < res.energy[0] - 1.0
        rise = np.diff(res.energy).max()
        assert rise < 5e-3
        fine = simulate(arm, [0.0, 0.0], [0.0, 0.0], t, method=method, substeps=50,
                        joint_limits="clamp")
        assert np.diff(fine.energy).max() < 0.2 * rise
        slow = S._python_run(arm, np.zeros(2), np.zeros(2), t, None, None, np.zeros(2),
                             method, 1e-8, 1e-10, 5, False, False, "clamp", False)
        np.testing.assert_allclose(res.q, slow.q, atol=1e-12)
        np.testing.assert_allclose(res.qd, slow.qd, atol=1e-10)
    # a joint resting exactly on its stop and moving into it is stopped by both loops
    puma = kd.models.load("puma560")
    x = np.concatenate([np.zeros(6), np.full(6, 0.3)])
    x[1], x[7] = puma.lower[1], -1.0
    from kinedyn.control import _kernels as K
    from kinedyn.compiled import compiled
    q, qd = x[:6].copy(), x[6:].copy()
    K._clamp(compiled(puma).J, compiled(puma).G, 0, q, qd, puma.lower, puma.upper,
             np.empty((6, 6)), np.empty((6, 6)), np.empty(6, dtype=np.int64), np.empty(6),
             compiled(puma).work)
    from kinedyn.control._python_run import _clamp
    y = _clamp(puma, False, x, 6, puma.lower, puma.upper)
    assert qd[1] == 0.0 and y[7] == 0.0 and np.abs(qd).max() > 0.1
    np.testing.assert_allclose(y[6:], qd, rtol=1e-12, atol=1e-14)
    # the first joint ends on a stop (gravity pulls the arm down, past q1 = -0.5)
    assert res.q[-1, 0] == -0.5
    with pytest.raises(kd.ArgumentError, match="fixed-step"):
        simulate(arm, [0.0, 0.0], [0.0, 0.0], t, joint_limits="clamp")


def test_friction_dissipates_and_armature_is_conserved():
    puma = kd.models.puma560(motor=True)
    t = np.linspace(0.0, 2.0, 2001)
    q0, qd0 = QP, np.full(6, 0.5)
    # (with the rotor inertias: the wrist alone is too light for its motor's damping)
    res = simulate(puma, q0, qd0, t, method="rk4", friction=True, armature=True)
    assert res.success
    # dE/dt = -qd^T (D qd + F sign qd) <= 0 (up to RK4 steps across a sign change)
    E = res.energy
    assert np.all(np.diff(E) <= 1e-7 * E[0])
    D = np.array([j.damping for j in puma.joints])
    F = np.array([j.friction for j in puma.joints])
    power = np.sum(res.qd * (D * res.qd + F * np.sign(res.qd)), axis=1)
    lost = np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(t))
    assert E[0] - E[-1] == pytest.approx(lost, rel=5e-3)  # Coulomb sign sampled at 1 ms
    assert E[0] - E[-1] > 10.0
    arm = simulate(puma, q0, qd0, t, method="rk4", armature=True)
    assert _drift(arm.energy) < 1e-6
    np.testing.assert_allclose(
        arm.qdd[5], kd.forward_dynamics(puma, arm.q[5], arm.qd[5], np.zeros(6), armature=True),
        atol=1e-9)


def test_progress_bar(capsys):
    t = np.linspace(0.0, 2.0, 20001)
    simulate(PUMA, QP, np.zeros(6), t, method="rk4", substeps=2, progress=True)
    assert "simulate" in capsys.readouterr().err


def test_unstable_run_is_reported():
    # a huge step on a stiff loop blows up
    ctl = PDGravity(ARM, 1e6, 1e4, [0.5, 0.3])
    res = simulate(ARM, [0.0, 0.0], [0.0, 0.0], np.linspace(0.0, 1.0, 11), ctl, method="rk4")
    assert not res.success and "non-finite" in res.message


def test_torque_limits_saturate():
    ctl = PDGravity(ARM, 200.0, 20.0, [1.5, 0.0], tau_max=[12.0, 4.0])
    res = simulate(ARM, [0.0, 0.0], [0.0, 0.0], np.linspace(0.0, 1.0, 101), ctl, method="rk4")
    assert np.all(np.abs(res.tau) <= [12.0, 4.0])
    assert np.abs(res.tau[:, 0]).max() == pytest.approx(12.0)
    # the limits are the controller's; a feed-forward torque adds after them, the same in
    # the compiled loop and in Python's
    ff = np.array([1.0, -0.5])
    t = np.linspace(0.0, 1.0, 101)
    fast = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, ctl, tau=ff, method="rk4")
    slow = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, lambda tt, q, qd: ctl(tt, q, qd), tau=ff,
                    method="rk4")
    np.testing.assert_allclose(fast.tau, slow.tau, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(fast.q, slow.q, rtol=1e-9, atol=1e-12)
    assert fast.tau[:, 0].max() == pytest.approx(13.0)


def test_errors():
    t = np.linspace(0.0, 1.0, 11)
    z = np.zeros(2)
    with pytest.raises(kd.ArgumentError, match="method"):
        simulate(ARM, z, z, t, method="euler")
    with pytest.raises(kd.ArgumentError, match="joint_limits"):
        simulate(ARM, z, z, t, joint_limits="bounce")
    with pytest.raises(kd.ArgumentError, match="substeps"):
        simulate(ARM, z, z, t, method="rk4", substeps=0)
    with pytest.raises(kd.ArgumentError, match="increase"):
        simulate(ARM, z, z, t[::-1])
    with pytest.raises(kd.ShapeError, match="t"):
        simulate(ARM, z, z, [0.0])
    with pytest.raises(kd.ShapeError, match="q0"):
        simulate(ARM, np.zeros(3), z, t)
    with pytest.raises(kd.ShapeError, match="qd0"):
        simulate(ARM, np.zeros((3, 2)), np.zeros((2, 2)), t)
    with pytest.raises(kd.ShapeError, match="finite"):
        simulate(ARM, [np.nan, 0.0], z, t)
    with pytest.raises(kd.ShapeError, match="tau"):
        simulate(ARM, z, z, t, tau=np.zeros(3))
    with pytest.raises(kd.ShapeError, match="controller"):
        simulate(ARM, z, z, t, PDGravity(PUMA, 1.0, 1.0, np.zeros(6)))
    with pytest.raises(kd.ArgumentError, match="callable"):
        simulate(ARM, z, z, t, controller=3.0)
    with pytest.raises(kd.ModelError, match="one structure"):
        simulate([ARM, kd.models.load("planar3r")], z, z, t, method="rk4")
    with pytest.raises(kd.ArgumentError, match="rtol"):
        simulate(ARM, z, z, t, rtol=-1.0)


def test_constant_and_callable_feedforward_torque():
    t = np.linspace(0.0, 0.2, 21)
    g0 = kd.gravity_vector(ARM, [0.3, 0.2])
    res = simulate(ARM, [0.3, 0.2], [0.0, 0.0], t, tau=g0, method="rk4")
    np.testing.assert_allclose(res.q, np.broadcast_to([0.3, 0.2], res.q.shape), atol=1e-12)
    res2 = simulate(ARM, [0.3, 0.2], [0.0, 0.0], t, tau=lambda tt: g0, method="rk4")
    np.testing.assert_allclose(res2.q, res.q, atol=1e-14)
    assert isinstance(res, SimulationResult) and bool(res)


# -- the command line --------------------------------------------------------------------------

def test_cli_simulate(tmp_path, capsys):
    import json

    from kinedyn import cli

    assert cli.main(["simulate", "planar2r", "--to", "0.8", "-0.4", "--duration", "3",
                     "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["success"] and data["controller"] == "pd-gravity"
    assert data["error_norm"] < 1e-4 and data["V_max_increase"] <= 1e-9
    assert data["V_end"] < 1e-6 * data["V_start"]
    # PD alone: the command prints the theory's steady-state error, and the run shows it
    assert cli.main(["simulate", "planar2r", "--controller", "pd", "--to", "0.8", "-0.4",
                     "--duration", "6", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    np.testing.assert_allclose(data["error"], data["predicted_error"], atol=1e-5)
    assert np.linalg.norm(data["error"]) > 0.05
    png, gif = tmp_path / "run.png", tmp_path / "run.gif"
    assert cli.main(["simulate", "planar2r", "--controller", "computed-torque", "--to", "0.5",
                     "0.5", "--duration", "1", "--rate", "500", "--plot", str(png),
                     "--animate", str(gif), "--frames", "8"]) == 0
    out = capsys.readouterr().out
    assert "non-increasing" in out and str(png) in out and str(gif) in out
    from PIL import Image
    assert Image.open(png).size[0] > 100 and Image.open(gif).n_frames == 8
    # hard stops from the command line: panda's joint 4 has upper limit -0.0698 rad
    assert cli.main(["simulate", "panda", "--to", "0", "0", "0", "0.5", "0", "1", "0",
                     "--duration", "1", "--joint-limits", "clamp", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["success"]
    assert data["q_final"][3] <= kd.models.load("panda").upper[3] + 1e-12
    assert data["joints_at_stops"] == ["panda_joint4"]


def test_cli_simulate_errors(capsys):
    from kinedyn import cli

    cases = [
        (["simulate", "planar2r", "--to", "0.8"], "--to needs 2 values"),
        (["simulate", "planar2r", "--to", "0.8", "0.1", "--controller", "lqr"], "invalid choice"),
        (["simulate", "planar2r", "--to", "0.8", "0.1", "--duration", "-1"], "--duration must"),
        (["simulate", "planar2r", "--to", "0.8", "0.1", "--duration", "0.001", "--rate", "1000"],
         "fewer than 2 steps"),
        (["simulate", "planar2r", "--to", "0.8", "0.1", "--animate", "a.mp4"], ".gif or .html"),
        (["simulate", "planar2r", "--to", "0.8", "0.1", "--kp", "1", "2", "3"], "--kp needs 2"),
        (["simulate", "planar2r", "--to", "0.8", "0.1", "--kp", "-1"], "Kp must be positive"),
        (["simulate", "nosuchrobot", "--to", "0.8", "0.1"], "nosuchrobot"),
        (["simulate", "planar2r"], "--to"),
        (["simulate", "planar2r", "--to", "0.8", "0.1", "--frames", "1"], "--frames must"),
    ]
    for argv, msg in cases:
        assert cli.main(argv) == 1, argv
        err = capsys.readouterr().err
        assert msg in err and err.count("\n") == 1, (argv, err)
    # an unstable run exits 1 and says why
    assert cli.main(["simulate", "planar2r", "--to", "0.8", "0.1", "--kp", "1e7", "--kd", "1e5",
                     "--rate", "100"]) == 1
    assert "non-finite" in capsys.readouterr().out
