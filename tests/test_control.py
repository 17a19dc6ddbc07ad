"""Controllers and their Lyapunov functions: what the proofs say happens, happens.

- PD + gravity converges, V is non-increasing, and Vdot = -qd^T Kd qd holds pointwise (the
  derivative recomputed from M, a finite-difference Mdot and the simulated qdd: this is the
  skew-symmetry of Mdot - 2C at work);
- PD alone stops short, at the fixed point Kp (q* - q) = g(q), solved here independently;
- computed torque: the error is the critically damped e(t) = (e0 + (ed0 + w e0) t) e^(-wt);
- PD+ and Slotine-Li (from wrong parameters) track, with V non-increasing.
"""
import numpy as np
import pytest
from scipy.optimize import fsolve

import kinedyn as kd
from kinedyn import trajectory as tj
from kinedyn.control import PD, ComputedTorque, PDGravity, PDPlus, SlotineLi, simulate

ARM = kd.models.planar2r()
PUMA = kd.models.load("puma560")
QP = np.array([0.1, 0.5, -1.0, 0.2, 0.6, 0.1])


def _mdot(robot, q, qd, h=1e-6):
    """dM/dt along qd by central differences of kd.mass_matrix."""
    return (kd.mass_matrix(robot, q + h * qd) - kd.mass_matrix(robot, q - h * qd)) / (2 * h)


def _gains(robot, w):
    m = np.diag(kd.mass_matrix(robot, np.zeros(robot.n)))
    return m * w**2, 2 * m * w


def test_pd_gravity_converges_with_v_decreasing_and_vdot_pointwise():
    Kp, Kd = np.array([60.0, 40.0]), np.array([[12.0, 2.0], [2.0, 8.0]])  # a full Kd
    q_des = np.array([0.8, -0.4])
    ctl = PDGravity(ARM, Kp, Kd, q_des)
    t = np.linspace(0.0, 4.0, 401)
    res = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, ctl, rtol=1e-10, atol=1e-12)
    assert res.success
    np.testing.assert_allclose(res.q[-1], q_des, atol=1e-4)
    assert np.all(np.diff(res.V) <= 1e-10 * res.V[0])
    assert res.V[-1] < 1e-6 * res.V[0]
    # Vdot from the dynamics, without the controller's formula:
    # d/dt (1/2 qd^T M qd + 1/2 e^T Kp e) = qd^T M qdd + 1/2 qd^T Mdot qd - qd^T Kp e
    q, qd, qdd = res.q, res.qd, res.qdd
    M = kd.mass_matrix(ARM, q)
    Md = np.array([_mdot(ARM, q[k], qd[k]) for k in range(len(t))])
    e = q_des - q
    vdot = (np.einsum("ti,tij,tj->t", qd, M, qdd) + 0.5 * np.einsum("ti,tij,tj->t", qd, Md, qd)
            - np.einsum("ti,i,ti->t", qd, Kp, e))
    np.testing.assert_allclose(vdot, -np.einsum("ti,ij,tj->t", qd, Kd, qd), atol=1e-6)
    np.testing.assert_allclose(res.Vdot, vdot, atol=1e-6)
    assert np.abs(res.Vdot).max() > 1.0  # the identity is not trivially 0 = 0
    # and the finite difference of V along the run (dense output)
    np.testing.assert_allclose(np.gradient(res.V, t)[5:-5], res.Vdot[5:-5],
                               atol=5e-3 * np.abs(res.Vdot).max())


def test_pd_gravity_on_puma_compiled():
    q_des = QP
    ctl = PDGravity(PUMA, *_gains(PUMA, 8.0), q_des)
    t = np.linspace(0.0, 3.0, 3001)
    res = simulate(PUMA, np.zeros(6), np.zeros(6), t, ctl, method="rk4")
    assert res.success
    assert np.all(np.diff(res.V) <= 1e-9 * res.V[0])
    np.testing.assert_allclose(res.q[-1], q_des, atol=1e-3)
    np.testing.assert_allclose(res.V, ctl.V(t, res.q, res.qd), rtol=1e-10, atol=1e-14)


def test_pd_alone_stops_short_by_the_predicted_amount():
    Kp, Kd = np.array([40.0, 25.0]), np.array([10.0, 5.0])
    q_des = np.array([0.6, 0.4])
    ctl = PD(ARM, Kp, Kd, q_des)
    t = np.linspace(0.0, 10.0, 5001)
    res = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, ctl, method="rk4", substeps=2)
    assert res.success
    # the theory: the rest point solves Kp (q* - q) = g(q)
    q_bar = fsolve(lambda q: Kp * (q_des - q) - kd.gravity_vector(ARM, q), q_des, xtol=1e-13)
    np.testing.assert_allclose(res.q[-1], q_bar, atol=1e-6)
    np.testing.assert_allclose(ctl.equilibrium, q_bar, atol=1e-10)
    err = q_des - res.q[-1]
    np.testing.assert_allclose(err, kd.gravity_vector(ARM, q_bar) / Kp, atol=1e-6)
    assert np.abs(err).max() > 0.1  # it really stops short
    # V (energy of arm and spring, shifted to 0 at q_bar) non-increasing, to 0
    assert np.all(np.diff(res.V) <= 1e-9)
    assert abs(res.V[-1]) < 1e-9 and res.V.min() > -1e-9
    # PD + gravity with the same gains does reach it
    res2 = simulate(ARM, [0.0, 0.0], [0.0, 0.0], t, PDGravity(ARM, Kp, Kd, q_des),
                    method="rk4", substeps=2)
    np.testing.assert_allclose(res2.q[-1], q_des, atol=1e-6)


@pytest.mark.parametrize("robot", [ARM, PUMA], ids=["planar2r", "puma560"])
def test_computed_torque_error_decays_at_the_designed_rate(robot):
    w = 5.0
    n = robot.n
    ref = tj.quintic(np.zeros(n), QP[:n] * 0.8, 2.0)
    ctl = ComputedTorque(robot, w**2, 2 * w, ref)
    e0, ed0 = np.linspace(0.05, -0.05, n), np.linspace(-0.1, 0.2, n)
    qr, qdr, _ = ref(0.0)
    t = np.linspace(0.0, 2.0, 2001)
    res = simulate(robot, qr - e0, qdr - ed0, t, ctl, method="rk4")
    e = ref.q(t) - res.q
    want = (e0 + (ed0 + w * e0) * t[:, None]) * np.exp(-w * t)[:, None]
    np.testing.assert_allclose(e, want, atol=1e-9)
    assert np.all(np.diff(res.V) <= 1e-12)
    np.testing.assert_allclose(res.Vdot[1:-1], np.gradient(res.V, t)[1:-1],
                               atol=1e-3 * abs(res.Vdot).max())


def test_computed_torque_lyapunov_matrix_solves_the_lyapunov_equation():
    ctl = ComputedTorque(ARM, [25.0, 16.0], [10.0, 8.0], [0.1, 0.2])
    n = 2
    A = np.block([[np.zeros((n, n)), np.eye(n)], [-ctl.Kp, -ctl.Kd]])
    np.testing.assert_allclose(A.T @ ctl.P + ctl.P @ A, -np.eye(2 * n), atol=1e-12)
    assert np.linalg.eigvalsh(ctl.P).min() > 0


def test_pd_plus_tracks_with_v_non_increasing():
    ref = tj.via_points([np.zeros(6), QP, QP * 0.3], [0.0, 1.0, 2.0])
    ctl = PDPlus(PUMA, *_gains(PUMA, 10.0), ref)
    t = np.linspace(0.0, 3.0, 3001)
    res = simulate(PUMA, np.full(6, 0.1), np.zeros(6), t, ctl, method="rk4")
    assert res.success
    # (to RK4's accuracy: the spline's acceleration jumps to 0 where it ends, at t = 2 s)
    assert np.all(np.diff(res.V) <= 1e-7 * res.V[0])
    e = ref.q(t) - res.q
    assert np.abs(e[-1]).max() < 1e-3 * np.abs(e[0]).max()
    # Vdot (proof) against the derivative of V along the dense run
    np.testing.assert_allclose(np.gradient(res.V, t)[3:-3], res.Vdot[3:-3],
                               atol=2e-3 * np.abs(res.Vdot).max())


def _wrong(robot, seed):
    """Inertial parameters off by up to +-50 % (each link scaled: still physical)."""
    rng = np.random.default_rng(seed)
    th = robot.inertial_parameters().reshape(robot.n, 10)
    return (th * rng.uniform(0.5, 1.5, (robot.n, 1))).ravel()


@pytest.mark.parametrize("robot,horizon", [(ARM, 6.0), (PUMA, 3.0)], ids=["planar2r", "puma560"])
def test_slotine_li_from_wrong_parameters(robot, horizon):
    n = robot.n
    ref = tj.quintic(np.zeros(n), QP[:n], 1.5)
    theta0 = _wrong(robot, 3)
    m = np.diag(kd.mass_matrix(robot, np.zeros(n)))
    # adaptation gains scaled to each parameter's size (the wrist's are 1e-4 of the base's)
    Gamma = 2.0 * (np.abs(theta0) + 1e-3)
    ctl = SlotineLi(robot, 8.0, 10 * m + 0.05, Gamma, ref, theta0)
    t = np.linspace(0.0, horizon, int(horizon * 50) + 1)
    res = simulate(robot, np.full(n, 0.05), np.zeros(n), t, ctl, method="rk4", substeps=10)
    assert res.success, res.message
    assert res.theta_hat.shape == (len(t), 10 * n)
    np.testing.assert_array_equal(res.theta_hat[0], theta0)
    assert np.abs(res.theta_hat[-1] - theta0).max() > 1e-3   # it adapted
    assert np.all(np.diff(res.V) <= 1e-7 * res.V[0])
    e = np.abs(ref.q(t) - res.q).max(axis=1)
    assert e[-1] < 2e-2 * e[0]
    # the law's torque with the estimate, not the true parameters
    tau = ctl.torque(t[-1], res.q[-1], res.qd[-1], res.theta_hat[-1])
    np.testing.assert_allclose(res.tau[-1], tau, rtol=1e-12, atol=1e-12)


def test_slotine_li_lyapunov_derivative_pointwise():
    """Vdot = -s^T K s at random states and estimates, from the dynamics and the update law:
    d/dt (1/2 s^T M s) = s^T M sd + 1/2 s^T Mdot s with M sd = tau - C qd - g - M qdd_ref."""
    rng = np.random.default_rng(0)
    ref = tj.quintic(np.zeros(2), [1.0, -0.5], 2.0)
    theta0 = _wrong(ARM, 1)
    ctl = SlotineLi(ARM, [3.0, 2.0], [5.0, 4.0], 0.5, ref, theta0)
    for _ in range(5):
        t = rng.uniform(0, 2)
        q, qd = rng.uniform(-1, 1, 2), rng.uniform(-1, 1, 2)
        z = theta0 + rng.normal(0, 0.1, 20)
        tau = ctl.torque(t, q, qd, z)
        qdd = kd.forward_dynamics(ARM, q, qd, tau)
        qr, qdr, qddr = ref(t)
        s = qd - (qdr + ctl.Lambda @ (qr - q))
        sd = qdd - (qddr + ctl.Lambda @ (qdr - qd))
        M = kd.mass_matrix(ARM, q)
        vdot = s @ M @ sd + 0.5 * s @ _mdot(ARM, q, qd) @ s \
            + (z - ARM.inertial_parameters()) @ ctl.Gamma_inv @ ctl.zdot(t, q, qd, z)
        assert vdot == pytest.approx(-s @ ctl.K @ s, abs=1e-6)
        assert ctl.Vdot(t, q, qd, z) == pytest.approx(-s @ ctl.K @ s, rel=1e-12)


def test_gains_scalar_vector_matrix_equivalent_and_batched_torque():
    a = PDGravity(ARM, 50.0, 10.0, [0.1, 0.2])
    b = PDGravity(ARM, [50.0, 50.0], [10.0, 10.0], [0.1, 0.2])
    c = PDGravity(ARM, 50.0 * np.eye(2), 10.0 * np.eye(2), [0.1, 0.2])
    q, qd = np.random.default_rng(0).uniform(-1, 1, (2, 7, 2))
    t = np.zeros(7)
    ta = a(t, q, qd)
    assert ta.shape == (7, 2)
    np.testing.assert_allclose(ta, b(t, q, qd))
    np.testing.assert_allclose(ta, c(t, q, qd))
    for k in range(7):
        np.testing.assert_allclose(ta[k], a(0.0, q[k], qd[k]))
        # and the textbook formula
        np.testing.assert_allclose(ta[k], 50 * ([0.1, 0.2] - q[k]) - 10 * qd[k]
                                   + kd.gravity_vector(ARM, q[k]))


def test_torque_limits_clip():
    ctl = ComputedTorque(ARM, 100.0, 20.0, [1.0, 1.0], tau_max=[5.0, 2.0])
    tau = ctl(0.0, [0.0, 0.0], [0.0, 0.0])
    np.testing.assert_allclose(np.abs(tau), [5.0, 2.0])


def test_controller_errors():
    with pytest.raises(kd.ArgumentError, match="Kp must be positive definite"):
        PDGravity(ARM, [1.0, -1.0], 1.0, [0.0, 0.0])
    with pytest.raises(kd.ArgumentError, match="Kd must be symmetric"):
        PDGravity(ARM, 1.0, [[1.0, 0.5], [0.0, 1.0]], [0.0, 0.0])
    with pytest.raises(kd.ShapeError, match="Kp"):
        PDGravity(ARM, [1.0, 2.0, 3.0], 1.0, [0.0, 0.0])
    with pytest.raises(kd.ShapeError, match="reference"):
        PDGravity(ARM, 1.0, 1.0, [0.0, 0.0, 0.0])
    with pytest.raises(kd.ShapeError, match="reference"):
        ComputedTorque(ARM, 1.0, 1.0, tj.cubic([0.0], [1.0], 1.0))
    with pytest.raises(kd.ArgumentError, match="tau_max"):
        PDGravity(ARM, 1.0, 1.0, [0.0, 0.0], tau_max=[1.0, 0.0])
    with pytest.raises(kd.ShapeError, match="theta0"):
        SlotineLi(ARM, 1.0, 1.0, 1.0, [0.0, 0.0], np.zeros(19))
    with pytest.raises(kd.ArgumentError, match="Gamma"):
        SlotineLi(ARM, 1.0, 1.0, -1.0, [0.0, 0.0], ARM.inertial_parameters())
    with pytest.raises(kd.ModelError, match="symbolic"):
        PDGravity(kd.models.planar2r(symbolic=True), 1.0, 1.0, [0.0, 0.0])


def test_tour_section_numbers_and_figure(tmp_path, monkeypatch):
    from kinedyn.control._tour import FIGURE, tour_section
    from kinedyn.tour import control_figure

    monkeypatch.chdir(tmp_path)
    text = tour_section(draw=control_figure)
    assert "V never increases" in text and "final error" in text
    gap = float(text.split("largest gap ")[1].split()[0])
    assert gap < 1e-5
    final = float(text.split("final error ")[1].split()[0])
    assert final < 1e-4
    assert str(tmp_path / FIGURE) in text
    from PIL import Image
    im = Image.open(tmp_path / FIGURE)
    assert im.size[0] > 500
