"""Issue 19, items 5 and 11: a PD controller's equilibrium is checked (converged, stable) or
said to be missing, and a controller run on a plant that is not its model says so."""
import warnings

import numpy as np
import pytest

import kinedyn as kd
from kinedyn.control import PD, PDGravity, SlotineLi, simulate
from kinedyn.control.controllers import _pd_equilibrium, model_difference

ARM = kd.models.planar2r()
PUMA = kd.models.puma560()
UP = np.array([np.pi / 2, 0.0])  # planar2r upright: g(UP) = 0 and P is at its maximum


def _dg_fd(robot, q, h=1e-6):
    """dg/dq by central differences of g (not the analytic gravity_jacobian used inside)."""
    E = h * np.eye(robot.n)
    return np.stack([(kd.gravity_vector(robot, q + e) - kd.gravity_vector(robot, q - e)) / (2 * h)
                     for e in E], axis=-1)


def _assert_stable_equilibrium(robot, ctl):
    q = ctl.equilibrium
    assert np.all(np.isfinite(q))
    residual = ctl.Kp @ (ctl.q_des - q) - kd.gravity_vector(robot, q)
    assert np.linalg.norm(residual) < 1e-9
    H = ctl.Kp + _dg_fd(robot, q)
    assert np.linalg.eigvalsh(0.5 * (H + H.T)).min() > 1e-3
    eq = ctl.equilibrium_result
    assert eq.success and eq.residual <= eq.tolerance and eq.min_eigenvalue > 0
    assert "strict local minimum" in eq.message


# -- item 5: the PD equilibrium -----------------------------------------------------------

# Low gains against gravity: the old undamped Newton from q_des left for 1e7..1e10 rad and
# returned points with residuals of 1.2e8 N m (planar2r) and 3.3e10 N m (puma560).
LOW = [(ARM, 2.0, [0.5, 0.3]),
       (PUMA, 5.0, [1.08, 1.637, -2.452, 0.785, -0.541, 0.718])]


@pytest.mark.parametrize("robot, kp, q_des", LOW, ids=["planar2r", "puma560"])
def test_pd_equilibrium_at_low_gains_is_a_stable_equilibrium(robot, kp, q_des):
    ctl = PD(robot, kp, 1.0, q_des)
    _assert_stable_equilibrium(robot, ctl)


def test_pd_V_of_a_low_gain_run_is_a_lyapunov_function():
    """The run settles on ctl.equilibrium, V >= 0 and non-increasing to ~0 (it went to
    -3.7e15 around the old non-equilibrium)."""
    ctl = PD(ARM, 2.0, 3.0, [0.5, 0.3])
    t = np.linspace(0.0, 40.0, 2001)
    res = simulate(ARM, [0.5, 0.3], [0.0, 0.0], t, ctl, method="rk4", substeps=5)
    assert res.success
    np.testing.assert_allclose(res.q[-1], ctl.equilibrium, atol=1e-8)
    assert res.V.min() > -1e-9 and res.V[-1] < 1e-9
    assert np.all(np.diff(res.V) <= 1e-9 * res.V[0])
    np.testing.assert_allclose(res.V, ctl.V(t, res.q, res.qd), rtol=1e-10, atol=1e-12)


def test_pd_upright_is_not_taken_for_the_equilibrium():
    """A spring too weak to hold the arm up: q_des = upright solves Kp (q_des - q) = g(q)
    exactly (the old Newton stopped there at once), but U has a maximum there; the
    equilibrium is where the arm falls to."""
    Kp = -0.9 * _dg_fd(ARM, UP)  # positive definite; Kp + dg/dq = 0.1 dg/dq < 0 at UP
    Kp = 0.5 * (Kp + Kp.T)
    ctl = PD(ARM, Kp, np.eye(2), UP)
    assert np.abs(ctl.equilibrium - UP).max() > 0.5
    _assert_stable_equilibrium(ARM, ctl)
    # started next to upright, the arm falls to one side or the other: on the equilibrium's
    # side it settles there, on the other on its mirror image (the same U), V >= 0 in both
    side = np.sign(ctl.equilibrium[0] - UP[0])
    q0 = UP + np.array([[1e-3 * side, 0.0], [-1e-3 * side, 0.0]])
    t = np.linspace(0.0, 40.0, 2001)
    res = simulate(ARM, q0, [0.0, 0.0], t, ctl, method="rk4", substeps=5)
    assert res.success.all()
    np.testing.assert_allclose(res.q[0, -1], ctl.equilibrium, atol=1e-3)
    mirror = np.array([np.pi - ctl.equilibrium[0], -ctl.equilibrium[1]])
    np.testing.assert_allclose(res.q[1, -1], mirror, atol=1e-3)
    assert res.V.min() > -1e-9 and np.all(res.V[:, -1] < 1e-3 * res.V[:, 0])


def test_pd_without_a_stable_equilibrium_says_V_is_unavailable():
    """The critical gain Kp = -dg/dq(upright): upright is an equilibrium where the Hessian
    of U vanishes, so second order does not decide; V must not pretend."""
    Kp = -kd.gravity_jacobian(ARM, UP)
    Kp = 0.5 * (Kp + Kp.T)
    with pytest.warns(UserWarning, match=r"PD controller for 'planar2r': no stable "
                      r"equilibrium: .*singular.*not decided at second order.*V is "
                      r"unavailable \(NaN\)"):
        ctl = PD(ARM, Kp, np.eye(2), UP)
    eq = ctl.equilibrium_result
    assert not eq.success and abs(eq.min_eigenvalue) < 1e-6
    np.testing.assert_allclose(eq.q, UP)  # where the search stopped, kept for inspection
    assert np.all(np.isnan(ctl.equilibrium))
    assert np.all(np.isnan(ctl.V(0.0, UP, [0.1, 0.0])))
    t = np.linspace(0.0, 1.0, 11)
    for method in ("rk4", "RK45"):  # the compiled loop and the Python path
        res = simulate(ARM, UP + [0.1, 0.0], [0.0, 0.0], t, ctl, method=method)
        assert res.success and np.all(np.isnan(res.V)) and np.all(np.isfinite(res.Vdot))


def test_pd_equilibrium_that_does_not_converge_says_so():
    eq = _pd_equilibrium(ARM, 2.0 * np.eye(2), np.array([0.5, 0.3]), max_iter=1)
    assert not eq.success
    assert eq.message.startswith("Newton did not converge in 1 iterations")
    assert eq.residual > eq.tolerance and eq.iterations == 1
    assert np.linalg.norm(2.0 * (np.array([0.5, 0.3]) - eq.q)
                          - kd.gravity_vector(ARM, eq.q)) == pytest.approx(eq.residual)


def test_pd_equilibrium_at_high_gains_unchanged():
    """Where the old Newton worked (one equilibrium), the same point to rounding."""
    Kp = np.array([40.0, 25.0])
    ctl = PD(ARM, Kp, [10.0, 5.0], [0.6, 0.4])
    _assert_stable_equilibrium(ARM, ctl)
    assert ctl.equilibrium_result.iterations <= 10


# -- item 11: a controller whose model is not the plant ----------------------------------

T = np.linspace(0.0, 3.0, 301)


def test_controller_on_another_plant_warns_and_V_rises():
    ctl = PDGravity(ARM, 100.0, 20.0, [0.5, 0.3])
    heavy = kd.models.planar2r(m2=2.0)
    with pytest.warns(UserWarning, match=r"pd-gravity controller: its model 'planar2r' "
                      r"differs from the plant 'planar2r' \(link 'link2' m: 1 vs 2\); the "
                      r"law and V use the controller's model.*V .*may rise.*"
                      r"model_mismatch=True"):
        res = simulate(heavy, [0.0, 0.0], [0.0, 0.0], T, ctl, method="rk4", substeps=2)
    assert np.diff(res.V).max() > 1e-3  # what the warning is about
    with pytest.warns(UserWarning, match=r"joint 'q1' origin position: 1 vs 1.2"):
        simulate(kd.models.planar2r(l1=1.2), [0.0, 0.0], [0.0, 0.0], T[:3], ctl)
    moon = ARM.replace(gravity=np.array([0.0, -1.62, 0.0]))
    with pytest.warns(UserWarning, match=r"\(gravity: \[0.0, -9.81, 0.0\] vs \[0.0, -1.62"):
        simulate(moon, [0.0, 0.0], [0.0, 0.0], T[:3], ctl, method="rk4", substeps=4)


def test_controller_on_a_stack_of_plants_warns_once_naming_the_first():
    ctl = PD(ARM, 50.0, 10.0, [0.5, 0.3])
    robots = [kd.models.planar2r(m2=m) for m in (0.5, 1.0, 2.0)]
    with pytest.warns(UserWarning, match=r"differs from 2 of the 3 plants \(first: robot 0, "
                      r"'planar2r'\) \(link 'link2' m: 1 vs 0.5\)") as rec:
        simulate(robots, [0.0, 0.0], [0.0, 0.0], T[:3], ctl, method="rk4", substeps=4)
    assert len([w for w in rec if "model_mismatch" in str(w.message)]) == 1


def test_controller_on_its_own_model_does_not_warn():
    ctl = PDGravity(ARM, 100.0, 20.0, [0.5, 0.3])
    theta = ARM.inertial_parameters()
    adaptive = SlotineLi(ARM, 5.0, 10.0, 0.1, [0.5, 0.3], theta)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        # the same object
        simulate(ARM, [0.0, 0.0], [0.0, 0.0], T[:3], ctl, method="rk4", substeps=4)
        again = kd.models.planar2r()  # an equal robot built again
        assert again is not ARM and model_difference(ARM, again) == ""
        simulate(again, [0.0, 0.0], [0.0, 0.0], T[:3], ctl, method="rk4", substeps=4)
        simulate(again, [0.0, 0.0], [0.0, 0.0], T[:3], ctl)
        simulate(again, [0.0, 0.0], [0.0, 0.0], T[:3], adaptive, method="rk4", substeps=4)
        simulate([ARM, again], [0.0, 0.0], [0.0, 0.0], T[:3], ctl, method="rk4", substeps=4)
        # a plain callable has no model to compare
        simulate(kd.models.planar2r(m2=2.0), [0.0, 0.0], [0.0, 0.0], T[:3],
                 lambda t, q, qd: ctl(t, q, qd), method="rk4", substeps=4)


def test_model_mismatch_true_runs_a_robustness_study_quietly():
    robots = [kd.models.planar2r(m2=m) for m in (0.5, 1.0, 2.0)]
    ctl = PDGravity(ARM, 100.0, 20.0, [0.5, 0.3], model_mismatch=True)
    assert ctl.model_mismatch
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        simulate(robots, [0.0, 0.0], [0.0, 0.0], T[:3], ctl, method="rk4", substeps=4)
        simulate(robots[2], [0.0, 0.0], [0.0, 0.0], T[:3], ctl)


def test_model_mismatch_must_be_a_bool():
    with pytest.raises(kd.ArgumentError, match=r"model_mismatch: model_mismatch must be True "
                       r"or False, given 'yes'"):
        PD(ARM, 50.0, 10.0, [0.5, 0.3], model_mismatch="yes")


def test_model_difference_words_what_differs():
    assert model_difference(ARM, ARM) == ""
    assert model_difference(ARM, PUMA) == "2 joints vs 6"
    assert model_difference(ARM, kd.models.planar2r(lc2=0.4)) == "link 'link2' mcx: -0.5 vs -0.6"
    # rounding is not a difference; friction and armature are not the controllers' model
    assert model_difference(ARM, kd.models.planar2r(l1=1.0 + 1e-13)) == ""
    j = ARM.joints[0]
    rough = ARM.replace(joints=(j.__class__(**{**j.__dict__, "damping": 0.3,
                                               "armature": 0.1}),) + ARM.joints[1:])
    assert model_difference(ARM, rough) == ""
