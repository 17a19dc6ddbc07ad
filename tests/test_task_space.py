"""Task-space control (kinedyn.control.task_space): what the proofs say happens, happens.

- operational-space control of the Panda tracks a Cartesian circle to below 1e-6 m, and its
  null-space posture converges (N_bar (q0 - q) -> 0) without disturbing the task;
- V of Cartesian PD + gravity never increases in regulation, and its Vdot = -(J qd)^T Kd
  (J qd) is the derivative of the simulated V;
- impedance control gives the desired closed loop Md e'' + Dd e' + Kd e = 0;
- the compiled loop's torque, V and Vdot equal the Python twins' (bit-close), and a batch
  equals its rows one by one;
- at a singular configuration damping acts, is reported, and nothing is NaN;
- every bad argument is a typed error naming it.
"""
import numpy as np
import pytest

import kinedyn as kd
from kinedyn.control import (CartesianPD, Impedance, OperationalSpace, cartesian_circle,
                             simulate)
from kinedyn.control import _kernels as CK

PANDA = kd.models.panda()
UR5 = kd.models.load("ur5")
Q_READY = PANDA.configurations["ready"]
Q_UR5 = np.array([0.3, -1.0, 0.9, -1.2, 1.2, 0.2])
FAST = dict(method="rk4", codegen=False)  # the generic compiled loop, whatever is cached


def _null_projection(robot, q):
    """``N_bar = I - Jbar J`` with ``Jbar = M^-1 J^T (J M^-1 J^T)^-1`` (independently of
    the controller: NumPy on the public M and J)."""
    J, M = kd.jacobian(robot, q), kd.mass_matrix(robot, q)
    MiJt = np.linalg.solve(M, J.T)
    Jbar = MiJt @ np.linalg.inv(J @ MiJt)
    return np.eye(robot.n) - Jbar @ J


def test_circle_reference_derivatives():
    R = kd.spatial.rot_x(np.pi)
    ref = cartesian_circle([0.4, 0.1, 0.5], 0.05, 0.8, normal=[0.0, 1.0, 1.0],
                           orientation=R, start_angle=0.3, t0=0.2)
    t = np.linspace(0.0, 2.0, 41)
    p, v, a = ref.at(t)
    h = 1e-5
    np.testing.assert_allclose(v, (ref.at(t + h)[0] - ref.at(t - h)[0]) / (2 * h), atol=1e-8)
    np.testing.assert_allclose(a, (ref.at(t + h)[1] - ref.at(t - h)[1]) / (2 * h), atol=1e-6)
    np.testing.assert_allclose(np.linalg.norm(p - ref.center, axis=-1), 0.05, rtol=1e-12)
    np.testing.assert_allclose((p - ref.center) @ ref.normal, 0.0, atol=1e-15)
    np.testing.assert_allclose(ref.pose(t)[5, :3, :3], R)


def test_panda_operational_space_tracks_a_circle_below_a_micrometre():
    X0 = kd.fk(PANDA, Q_READY)
    # starts on the circle at rest: the reference moves at 0.31 m/s, the controller catches it
    ref = cartesian_circle(X0[:3, 3] - [0.05, 0.0, 0.0], 0.05, 1.0, orientation=X0[:3, :3])
    ctl = OperationalSpace(PANDA, 400.0, 40.0, ref, posture=Q_READY, posture_Kp=100.0,
                           posture_Kd=20.0)
    t = np.linspace(0.0, 1.5, 301)
    res = simulate(PANDA, Q_READY, np.zeros(7), t, ctl, substeps=5, **FAST)
    assert res.success and res.task.success
    pe = res.task.position_error
    assert pe[10] > 1e-3  # the transient is real ...
    steady = t >= 1.0
    assert pe[steady].max() < 1e-6  # ... and at steady state the error is below 1 um
    # the same error recomputed from fk and the reference, not from the report
    p_ref = ref.at(t[steady])[0]
    p = kd.fk(PANDA, res.q[steady])[:, :3, 3]
    assert np.linalg.norm(p - p_ref, axis=-1).max() < 1e-6
    assert np.abs(res.task.error[steady, 3:]).max() < 1e-6  # the orientation is held
    assert not res.task.damping_used and res.task.min_singular_value > 0.05
    assert res.reference is None  # the joint reference slot is not what it tracks


def test_panda_null_space_posture_converges_without_moving_the_tool():
    X0 = kd.fk(PANDA, Q_READY)
    N = _null_projection(PANDA, Q_READY)
    u = np.linalg.svd(N)[0][:, 0]  # the self-motion direction at the start
    q_post = Q_READY + 0.4 * u
    ctl = OperationalSpace(PANDA, 400.0, 40.0, X0, posture=q_post, posture_Kp=100.0,
                           posture_Kd=20.0)
    t = np.linspace(0.0, 2.0, 201)
    res = simulate(PANDA, Q_READY, np.zeros(7), t, ctl, substeps=5, **FAST)
    assert res.success
    gap = [np.linalg.norm(_null_projection(PANDA, q) @ (q_post - q)) for q in res.q]
    assert gap[0] > 0.3
    assert gap[-1] < 1e-6  # the posture converged, as far as the task allows
    assert np.linalg.norm(res.q[-1] - res.q[0]) > 0.3  # by moving in the null space ...
    assert np.abs(res.task.error).max() < 1e-9  # ... while the tool stayed put


def test_cartesian_pd_gravity_V_never_increases_in_regulation():
    X = kd.fk(PANDA, Q_READY + 0.2)  # a pose 0.2 rad a joint away, orientation included
    Kp = np.diag([200.0, 200.0, 200.0, 20.0, 20.0, 20.0])
    Kd = np.array(np.diag([40.0, 40.0, 40.0, 4.0, 4.0, 4.0]))
    Kd[0, 1] = Kd[1, 0] = 5.0  # any s.p.d. damping
    ctl = CartesianPD(PANDA, Kp, Kd, X)
    assert ctl.V_proved
    t = np.linspace(0.0, 1.0, 1001)
    res = simulate(PANDA, Q_READY, np.zeros(7), t, ctl, **FAST)
    assert res.success
    assert res.V[0] > 1.0 and res.V[-1] < 0.05 * res.V[0]
    assert np.all(np.diff(res.V) <= 1e-12 * res.V[0])  # never increases, to round-off
    # the proof's Vdot integrates to the simulated V (this is the SO(3) log's
    # phi^T J_r^-1 = phi^T at work: a wrong orientation term would not match)
    from scipy.integrate import cumulative_trapezoid

    np.testing.assert_allclose(res.V - res.V[0], cumulative_trapezoid(res.Vdot, t, initial=0),
                               rtol=0, atol=1e-4 * res.V[0])
    # an anisotropic rotational stiffness is the same law without the proof
    assert not CartesianPD(PANDA, np.diag([200.0] * 3 + [20.0, 30.0, 20.0]), 10.0, X).V_proved
    assert CartesianPD(PANDA, np.diag([200.0, 300.0, 100.0]), 10.0, X[:3, 3],
                       axes="position").V_proved


def test_impedance_gives_the_desired_closed_loop():
    X0 = kd.fk(UR5, Q_UR5)
    p_d = X0[:3, 3] + [0.02, -0.01, 0.015]
    Md, Dd, K = 2.0, 40.0, 200.0  # w = 10 rad/s, critically damped
    ctl = Impedance(UR5, Md, Dd, K, p_d, axes="position", posture=Q_UR5, posture_Kp=25.0,
                    posture_Kd=10.0)
    t = np.linspace(0.0, 0.6, 121)
    res = simulate(UR5, Q_UR5, np.zeros(6), t, ctl, substeps=5, **FAST)
    assert res.success
    w = 10.0
    e0 = p_d - X0[:3, 3]
    expected = e0 * ((1.0 + w * t) * np.exp(-w * t))[:, None]
    np.testing.assert_allclose(res.task.error, expected, atol=1e-9)
    # its V, the impedance's energy, never increases
    assert np.all(np.diff(res.V) <= 1e-12 * res.V[0])


def _laws():
    X0 = kd.fk(UR5, Q_UR5)
    Xd = X0.copy()
    Xd[:3, 3] += [0.03, 0.02, -0.02]
    Xd[:3, :3] = kd.spatial.rot_z(0.2) @ X0[:3, :3]
    ref = cartesian_circle(X0[:3, 3] + [0.0, 0.03, 0.0], 0.03, 0.7, orientation=X0[:3, :3])
    Kp6 = np.diag([300.0, 250.0, 200.0, 30.0, 30.0, 30.0])
    return {
        "cartesian-pd": CartesianPD(UR5, Kp6, np.full(6, 12.0), Xd),
        "cartesian-pd-local": CartesianPD(UR5, Kp6, 15.0, Xd, frame="local"),
        "osc": OperationalSpace(UR5, 100.0, 20.0, ref, posture=Q_UR5),
        "osc-local-position": OperationalSpace(UR5, np.diag([100.0, 80.0, 60.0]), 20.0,
                                               Xd[:3, 3], axes="position", frame="local",
                                               posture=Q_UR5, posture_Kp=4.0),
        "impedance": Impedance(UR5, np.diag([2.0, 2.0, 2.0, 0.2, 0.2, 0.2]), 30.0,
                               np.diag([200.0, 200.0, 200.0, 10.0, 10.0, 10.0]), ref),
    }


@pytest.mark.parametrize("law", list(_laws()))
def test_compiled_loop_equals_python_twin_and_batch_equals_rows(law):
    ctl = _laws()[law]
    t = np.linspace(0.0, 0.1, 11)
    rng = np.random.default_rng(3)
    Q0 = Q_UR5 + 0.05 * rng.standard_normal((3, 6))
    QD0 = 0.2 * rng.standard_normal((3, 6))
    res = simulate(UR5, Q0, QD0, t, ctl, substeps=4, **FAST)
    assert res.success.all()
    assert res.q.shape == (3, 11, 6) and res.task.error.shape[:2] == (3, 11)
    assert np.abs(res.q[:, -1] - res.q[:, 0]).max() > 1e-3  # it moved
    # the loop's torque, V and Vdot at the recorded states are the Python twins'
    tau = ctl.torque(t, res.q, res.qd)
    np.testing.assert_allclose(res.tau, tau, rtol=1e-12, atol=1e-12 * np.abs(tau).max())
    for name in ("V", "Vdot"):
        py = getattr(ctl, name)(t, res.q, res.qd)
        np.testing.assert_allclose(getattr(res, name), py, rtol=1e-11,
                                   atol=1e-12 * np.abs(py).max(), err_msg=name)
    # a batch is its rows, bit for bit
    for b in range(3):
        one = simulate(UR5, Q0[b], QD0[b], t, ctl, substeps=4, **FAST)
        for name in ("q", "qd", "tau", "V", "Vdot"):
            np.testing.assert_array_equal(getattr(res, name)[b], getattr(one, name))
        np.testing.assert_array_equal(res.task.sigma_min[b], one.task.sigma_min)


def test_python_path_runs_the_twin():
    ctl = _laws()["osc"]
    t = np.linspace(0.0, 0.05, 6)
    fast = simulate(UR5, Q_UR5, np.zeros(6), t, ctl, substeps=4, **FAST)
    slow = simulate(UR5, Q_UR5, np.zeros(6), t, ctl, rtol=1e-11, atol=1e-12)
    assert slow.success and slow.task is not None
    np.testing.assert_allclose(slow.q, fast.q, atol=1e-8)


def test_singular_ur5_is_damped_reported_and_finite():
    q_s = np.array([0.3, -1.0, 0.0, -1.2, 1.2, 0.2])  # elbow straight
    assert np.linalg.svd(kd.jacobian(UR5, q_s), compute_uv=False)[-1] < 1e-12
    target = kd.fk(UR5, q_s + [0.0, 0.0, 0.4, 0.0, 0.0, 0.0])
    ctl = OperationalSpace(UR5, 100.0, 20.0, target, singular_threshold=0.05, damping=0.1)
    # the law at the singular point: finite, damped, and the same in Python and compiled
    tau, sigma, lam2 = ctl._law(0.0, q_s, np.zeros(6))
    assert np.all(np.isfinite(tau)) and sigma < 1e-12 and lam2 == pytest.approx(0.01)
    t = np.linspace(0.0, 0.5, 101)
    res = simulate(UR5, q_s, np.zeros(6), t, ctl, substeps=5, **FAST)
    assert res.success and np.all(np.isfinite(res.tau)) and np.all(np.isfinite(res.q))
    np.testing.assert_allclose(res.tau[0], tau, rtol=1e-12, atol=1e-12)
    rep = res.task
    assert rep.damping_used and rep.damped[0] and rep.min_singular_value < 1e-12
    assert not rep.damped[-1]  # it left the singularity ...
    assert rep.position_error[-1] < 0.1 * rep.position_error[0]  # ... toward the target
    assert "damped" in rep.message and "damped" in repr(res)
    # Cartesian PD inverts nothing: no damping, the singular value still reported
    pd = simulate(UR5, q_s, np.zeros(6), t[:11], CartesianPD(UR5, 200.0, 20.0, target),
                  substeps=5, **FAST)
    assert not pd.task.damping_used and pd.task.min_singular_value < 1e-12


# -- errors ---------------------------------------------------------------------------------

X_UR5 = kd.fk(UR5, Q_UR5)


@pytest.mark.parametrize("make, error, match", [
    (lambda: CartesianPD(UR5, np.eye(5), 1.0, X_UR5), kd.ShapeError, "Kp"),
    (lambda: CartesianPD(UR5, 1.0, np.diag([1.0, -1.0, 1.0]), X_UR5[:3, 3], axes="position"),
     kd.ArgumentError, "Kd: Kd must be positive definite"),
    (lambda: CartesianPD(UR5, -np.eye(6), 1.0, X_UR5), kd.ArgumentError,
     "Kp must be positive definite"),
    (lambda: OperationalSpace(UR5, np.triu(np.ones((6, 6))) + 5 * np.eye(6), 1.0, X_UR5),
     kd.ArgumentError, "Kp must be symmetric"),
    (lambda: Impedance(UR5, [1.0, 1.0, 1.0, 1.0, 1.0, 0.0], 1.0, 1.0, X_UR5),
     kd.ArgumentError, "Md must be positive definite"),
    (lambda: Impedance(UR5, 1.0, 1.0, np.ones(4), X_UR5), kd.ShapeError, "Kd"),
    (lambda: CartesianPD(UR5, 1.0, 1.0, X_UR5[:3, :3]), kd.ShapeError, "target"),
    (lambda: CartesianPD(UR5, 1.0, 1.0, 2.0 * X_UR5), kd.ArgumentError,
     "target: not in SE.3.: its last row"),
    (lambda: CartesianPD(UR5, 1.0, 1.0, np.diag([1.0, 2.0, 1.0, 1.0])), kd.ArgumentError,
     r"target: not a rotation: \|R\^T R - I\|"),
    (lambda: CartesianPD(UR5, 1.0, 1.0, np.diag([1.0, 1.0, -1.0, 1.0])), kd.ArgumentError,
     "det R = -1"),
    (lambda: CartesianPD(UR5, 1.0, 1.0, np.full((4, 4), np.nan)), kd.ShapeError, "finite"),
    (lambda: CartesianPD(UR5, 1.0, 1.0, X_UR5[:3, 3]), kd.ShapeError, "target"),
    (lambda: CartesianPD(UR5, 1.0, 1.0, X_UR5, frame="tool"), kd.ArgumentError,
     "frame must be one of"),
    (lambda: OperationalSpace(UR5, 1.0, 1.0, X_UR5, axes="orientation"), kd.ArgumentError,
     "axes must be one of"),
    (lambda: CartesianPD(UR5, 1.0, 1.0, cartesian_circle(X_UR5[:3, 3], 0.1, 1.0,
                                                          orientation=np.eye(3))),
     kd.ArgumentError, "regulation"),
    (lambda: OperationalSpace(UR5, 1.0, 1.0, cartesian_circle(X_UR5[:3, 3], 0.1, 1.0)),
     kd.ArgumentError, "reference: a pose task needs the orientation"),
    (lambda: OperationalSpace(UR5, 1.0, 1.0, X_UR5, posture=np.zeros(5)), kd.ShapeError,
     "posture"),
    (lambda: OperationalSpace(UR5, 1.0, 1.0, X_UR5, posture_Kp=3.0), kd.ArgumentError,
     "posture gains were given without a posture"),
    (lambda: OperationalSpace(UR5, 1.0, 1.0, X_UR5, posture=Q_UR5, posture_Kd=-1.0),
     kd.ArgumentError, "posture_Kd must be positive definite"),
    (lambda: OperationalSpace(UR5, 1.0, 1.0, X_UR5, singular_threshold=0.0),
     kd.ArgumentError, "singular_threshold"),
    (lambda: Impedance(UR5, 1.0, 1.0, 1.0, X_UR5, damping=-0.1), kd.ArgumentError,
     "damping"),
    (lambda: cartesian_circle([0.0, 0.0], 0.1, 1.0), kd.ShapeError, "center"),
    (lambda: cartesian_circle([0.0, 0.0, 0.5], -0.1, 1.0), kd.ArgumentError, "radius"),
    (lambda: cartesian_circle([0.0, 0.0, 0.5], 0.1, 0.0), kd.ArgumentError, "period"),
    (lambda: cartesian_circle([0.0, 0.0, 0.5], 0.1, 1.0, normal=[0.0, 0.0, 0.0]),
     kd.ArgumentError, "normal"),
    (lambda: cartesian_circle([0.0, 0.0, 0.5], 0.1, 1.0, orientation=2 * np.eye(3)),
     kd.ArgumentError, "orientation: not a rotation"),
    (lambda: cartesian_circle([0.0, 0.0, 0.5], 0.1, 1.0, start_angle=np.inf),
     kd.ArgumentError, "start_angle"),
])
def test_errors(make, error, match):
    with pytest.raises(error, match=match):
        make()


def test_min_eigenvalue_kernel_against_lapack():
    rng = np.random.default_rng(7)
    for k in (1, 3, 6):
        for _ in range(20):
            A = rng.standard_normal((k, 7))
            E = A @ A.T if rng.random() < 0.5 else A[:, :k] + A[:, :k].T
            E[0] *= 1e-3 * rng.random()  # badly scaled rows too
            E[:, 0] = E[0]
            want = np.linalg.eigvalsh(E)[0]
            got = CK.min_eigenvalue(np.array(E), k)
            assert got == pytest.approx(want, abs=1e-13 * np.abs(E).max())
    # a rank-deficient J J^T: zero to round-off
    J = kd.jacobian(UR5, [0.3, -1.0, 0.0, -1.2, 1.2, 0.2])
    assert abs(CK.min_eigenvalue(J @ J.T, 6)) < 1e-14


def test_the_loop_knows_the_task_laws():
    assert {CartesianPD.code, OperationalSpace.code, Impedance.code} == set(CK.TASK_LAWS)
    # the posture and its gains sit where the kernel reads them
    ctl = _laws()["osc"]
    p = ctl._params()
    n = UR5.n
    np.testing.assert_array_equal(p[CK.T_Q0:CK.T_Q0 + n], Q_UR5)
    np.testing.assert_array_equal(p[CK.T_Q0 + n:CK.T_Q0 + n + n * n].reshape(n, n),
                                  ctl.posture_Kp)
    assert p.size == CK.T_Q0 + n + 2 * n * n


@pytest.mark.slow  # compiles the loop generated for the UR5 and each law (about a minute each)
@pytest.mark.parametrize("law", ["cartesian-pd", "osc"])
def test_codegen_loop_equals_the_generic_loop(law):
    ctl = _laws()[law]
    t = np.linspace(0.0, 0.1, 11)
    kw = dict(method="rk4", substeps=4)
    gen = simulate(UR5, Q_UR5, np.full(6, 0.1), t, ctl, codegen=True, **kw)
    generic = simulate(UR5, Q_UR5, np.full(6, 0.1), t, ctl, codegen=False, **kw)
    assert gen.codegen and not generic.codegen and gen.success
    for name in ("q", "qd", "tau", "V", "Vdot"):
        np.testing.assert_allclose(getattr(gen, name), getattr(generic, name), rtol=1e-11,
                                   atol=1e-11, err_msg=name)


def test_cli_simulate_task_space_laws(capsys):
    from kinedyn import cli

    start = ["--from", *map(str, Q_UR5)]
    goal = ["--to", *map(str, Q_UR5 + 0.1)]
    for law in ("cartesian-pd", "operational-space", "impedance"):
        assert cli.main(["simulate", "ur5", "--controller", law, *start, *goal,
                         "--duration", "0.5"]) == 0
        out = capsys.readouterr().out
        assert "tool (pose): position error at the end" in out and "(non-increasing)" in out
    assert cli.main(["simulate", "ur5", "--controller", "impedance", *goal, "--kp", "1",
                     "2"]) == 1
    assert "--kp takes one value or 6 (one per task row of the pose), given 2" in \
        capsys.readouterr().err
