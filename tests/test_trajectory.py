"""Trajectories: boundary conditions exact, limits respected, continuity at via points,
derivatives consistent with the positions, Cartesian paths on the path (or failures named)."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import kinedyn as kd
from kinedyn import trajectory as tj

Q0 = np.array([0.2, -1.0, 0.5])
Q1 = np.array([1.4, 0.3, 0.5])  # the third joint does not move


def _fd_check(tr, t, tol=1e-6):
    """qd and qdd agree with central differences of q and qd."""
    h = 1e-6
    q, qd, qdd = tr(t)
    qp, qdp, _ = tr(t + h)
    qm, qdm, _ = tr(t - h)
    np.testing.assert_allclose(qd, (qp - qm) / (2 * h), atol=tol)
    np.testing.assert_allclose(qdd, (qdp - qdm) / (2 * h), atol=tol * 10)


@pytest.mark.parametrize("make", [tj.cubic, tj.quintic, tj.minimum_jerk])
def test_polynomial_boundary_conditions_exact(make):
    tr = make(Q0, Q1, 2.0, t0=0.5)
    q, qd, qdd = tr(np.array([0.5, 2.5]))
    assert q.shape == (2, 3)
    np.testing.assert_allclose(q[0], Q0, atol=1e-15)
    np.testing.assert_allclose(q[1], Q1, atol=1e-14)
    np.testing.assert_allclose(qd, 0.0, atol=1e-14)
    if make is not tj.cubic:
        np.testing.assert_allclose(qdd, 0.0, atol=1e-13)
    _fd_check(tr, np.linspace(0.6, 2.4, 17))
    # rests at its ends outside its span
    q, qd, qdd = tr(np.array([-1.0, 10.0]))
    np.testing.assert_allclose(q, [Q0, Q1], atol=1e-14)
    assert np.all(qd == 0) and np.all(qdd == 0)


def test_cubic_and_quintic_with_end_velocities_and_accelerations():
    v0, v1 = np.array([0.5, -0.2, 0.0]), np.array([-1.0, 0.3, 0.2])
    a0, a1 = np.array([1.0, 0.0, -2.0]), np.array([0.0, 3.0, 1.0])
    T = 1.5
    tr = tj.cubic(Q0, Q1, T, qd0=v0, qd1=v1)
    e = 1e-12  # just inside the span (outside it the trajectory rests)
    _, qd, _ = tr(np.array([e, T - e]))
    np.testing.assert_allclose(qd, [v0, v1], atol=1e-9)
    tr = tj.quintic(Q0, Q1, T, qd0=v0, qd1=v1, qdd0=a0, qdd1=a1)
    q, qd, qdd = tr(np.array([e, T - e]))
    np.testing.assert_allclose(q, [Q0, Q1], atol=1e-9)
    np.testing.assert_allclose(qd, [v0, v1], atol=1e-9)
    np.testing.assert_allclose(qdd, [a0, a1], atol=1e-8)
    _fd_check(tr, np.linspace(0.1, 1.4, 9))


def test_minimum_jerk_is_the_closed_form_and_the_rest_to_rest_quintic():
    T = 2.0
    t = np.linspace(0, T, 11)
    u = t / T
    s = 10 * u**3 - 15 * u**4 + 6 * u**5
    mj = tj.minimum_jerk(Q0, Q1, T)
    np.testing.assert_allclose(mj.q(t), Q0 + s[:, None] * (Q1 - Q0), atol=1e-14)
    np.testing.assert_allclose(mj.q(t), tj.quintic(Q0, Q1, T).q(t), atol=1e-14)


@pytest.mark.parametrize("make,kv,ka", [(tj.cubic, 1.5, 6.0),
                                         (tj.minimum_jerk, 1.875, 10 / np.sqrt(3)),
                                         (tj.quintic, 1.875, 10 / np.sqrt(3))])
def test_fastest_within_limits_touches_a_limit_and_respects_both(make, kv, ka):
    v_max, a_max = np.array([1.0, 0.5, 1.0]), np.array([3.0, 3.0, 3.0])
    tr = make(Q0, Q1, v_max=v_max, a_max=a_max)
    D = np.abs(Q1 - Q0)
    T = max(np.max(kv * D / v_max), np.sqrt(np.max(ka * D / a_max)))
    assert tr.duration == pytest.approx(T, rel=1e-12)
    vp, ap = tr.peaks()
    assert np.all(vp <= v_max * (1 + 1e-9)) and np.all(ap <= a_max * (1 + 1e-9))
    # tight: one limit is reached
    assert max(np.max(vp / v_max), np.max(ap / a_max)) == pytest.approx(1.0, rel=1e-4)
    with pytest.raises(kd.ArgumentError, match="shortest feasible one is"):
        make(Q0, Q1, 0.9 * T, v_max=v_max, a_max=a_max)


def test_lspb_shape_limits_and_synchronisation():
    v_max, a_max = 1.0, 2.0
    tr = tj.lspb(Q0, Q1, v_max=v_max, a_max=a_max)
    D = np.abs(Q1 - Q0)
    # the slowest joint (1.3 rad) is trapezoidal: T = D / v + v / a
    assert tr.duration == pytest.approx(D.max() / v_max + v_max / a_max, rel=1e-12)
    vp, ap = tr.peaks()
    assert np.all(vp <= v_max + 1e-9) and np.all(ap <= a_max + 1e-9)
    assert vp[1] == pytest.approx(v_max, rel=1e-9)
    q, qd, qdd = tr(np.array([0.0, tr.duration]))
    np.testing.assert_allclose(q, [Q0, Q1], atol=1e-14)
    assert np.all(qd == 0)
    # constant acceleration in the blends, constant velocity in between
    t = np.linspace(0, tr.duration, 2001)
    _, qd, qdd = tr(t[1:-1])
    for j in (0, 1):
        vals = np.unique(np.round(np.abs(qdd[:, j]), 9))
        assert set(vals) <= {0.0, round(float(tr.a_blend[j]), 9)}
        assert np.max(np.abs(qd[:, j])) == pytest.approx(abs(tr.v_cruise[j]), rel=1e-9)
    _fd_check(tr, np.array([0.1, 0.7, 1.2]))  # away from the blend boundaries


def test_lspb_triangular_when_too_short_for_v_max():
    tr = tj.lspb([0.0], [0.5], v_max=2.0, a_max=2.0)
    assert tr.duration == pytest.approx(2 * np.sqrt(0.5 / 2.0))
    vp, ap = tr.peaks()
    assert vp[0] == pytest.approx(np.sqrt(0.5 * 2.0), rel=1e-6) and vp[0] < 2.0


def test_lspb_given_duration():
    tr = tj.lspb(Q0, Q1, 3.0)
    vp, _ = tr.peaks()
    np.testing.assert_allclose(vp, 1.5 * np.abs(Q1 - Q0) / 3.0, rtol=1e-9)
    tr = tj.lspb(Q0, Q1, 3.0, a_max=2.0)
    _, ap = tr.peaks()
    np.testing.assert_allclose(ap[:2], 2.0, rtol=1e-9)
    np.testing.assert_allclose(tr.q(3.0), Q1, atol=1e-12)
    with pytest.raises(kd.ArgumentError, match="shortest feasible"):
        tj.lspb(Q0, Q1, 1.0, a_max=2.0)
    with pytest.raises(kd.ArgumentError, match="shortest feasible"):
        tj.lspb(Q0, Q1, 1.0, v_max=1.0)


def test_via_points_pass_through_and_are_c2():
    P = np.array([[0.0, 1.0], [0.8, -0.5], [0.3, 0.6], [0.5, 0.2]])
    times = np.array([0.0, 1.0, 2.5, 3.0])
    tr = tj.via_points(P, times, qd1=[0.1, -0.2])
    np.testing.assert_allclose(tr.q(times), P, atol=1e-14)
    e = 1e-9
    for tk in times[1:-1]:
        q_m, qd_m, qdd_m = tr(tk - e)
        q_p, qd_p, qdd_p = tr(tk + e)
        np.testing.assert_allclose(q_m, q_p, atol=1e-8)
        np.testing.assert_allclose(qd_m, qd_p, atol=1e-7)
        np.testing.assert_allclose(qdd_m, qdd_p, atol=1e-6)
    np.testing.assert_allclose(tr.qd(e), 0.0, atol=1e-7)
    np.testing.assert_allclose(tr.qd(3.0 - e), [0.1, -0.2], atol=1e-7)
    _fd_check(tr, np.array([0.3, 1.7, 2.8]))


@settings(max_examples=15, derandomize=True, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=2, max_size=2),
       st.lists(st.floats(-3, 3), min_size=2, max_size=2),
       st.floats(0.1, 5.0), st.floats(-2.0, 2.0))
def test_evaluator_equals_numpy_polynomials(q0, q1, T, t):
    """The compiled evaluator against numpy's polynomials on each segment's coefficients."""
    P = np.polynomial.Polynomial
    for tr in (tj.quintic(q0, q1, T), tj.lspb(q0, q1, T),
               tj.via_points([q0, q1, q0], [0.0, T, 2 * T])):
        for tt in (t, t * T, 0.999 * T, T + 0.3, -0.1):
            q, qd, qdd = tr(tt)
            for j in range(2):
                b, c = tr.breaks[j], tr.coeffs[j]
                if tt < b[0] or tt > b[-1]:   # at rest strictly outside the span only
                    s = 0 if tt < b[0] else len(c) - 1
                    u = 0.0 if tt < b[0] else b[-1] - b[-2]
                    want = (P(c[s])(u), 0.0, 0.0)
                else:   # at b[-1] itself: the last segment's left limit
                    s = min(np.searchsorted(b, tt, side="right") - 1, len(c) - 1)
                    p = P(c[s])
                    want = (p(tt - b[s]), p.deriv()(tt - b[s]), p.deriv(2)(tt - b[s]))
                np.testing.assert_allclose([q[j], qd[j], qdd[j]], want, rtol=1e-11,
                                           atol=1e-11)
            # the batched form is the same
            qa, _, _ = tr(np.array([tt, tt]))
            np.testing.assert_array_equal(qa[0], q)


def test_batched_shapes():
    tr = tj.cubic(Q0, Q1, 1.0)
    q, qd, qdd = tr(np.zeros((4, 5)))
    assert q.shape == qd.shape == qdd.shape == (4, 5, 3)
    assert tr(0.3)[0].shape == (3,)


def test_cartesian_line_on_the_line_and_circle_on_the_circle():
    arm = kd.models.planar2r()
    a, b = np.array([1.2, 0.3]), np.array([0.4, 1.1])
    tr = tj.line(arm, a, b, 2.0, q0=[0.0, 1.0])
    assert tr.success, tr.message
    p = kd.fk(arm, tr.q_knots)[:, :2, 3]
    np.testing.assert_allclose(p, tr.targets, atol=1e-8)
    # between the knots, still close to the segment (spline through IK points)
    t = np.linspace(0, 2, 301)
    pt = kd.fk(arm, tr.q(t))[:, :2, 3]
    d = b - a
    off = np.abs((pt - a) @ np.array([-d[1], d[0]])) / np.linalg.norm(d)
    assert off.max() < 2e-3
    np.testing.assert_allclose(pt[[0, -1]], [a, b], atol=1e-8)
    np.testing.assert_allclose(tr.qd(np.array([0.0, 2.0])), 0.0, atol=1e-12)

    c = tj.circle(arm, [1.0, 0.5], 0.3, 2.0, q0=[0.3, 1.0])
    assert c.success
    pt = kd.fk(arm, c.q(t))[:, :2, 3]
    np.testing.assert_allclose(np.linalg.norm(pt - [1.0, 0.5], axis=1), 0.3, atol=2e-3)
    np.testing.assert_allclose(np.linalg.norm(kd.fk(arm, c.q_knots)[:, :2, 3] - [1.0, 0.5],
                                              axis=1), 0.3, atol=1e-8)


def test_cartesian_pose_line_for_a_6dof_arm():
    puma = kd.models.load("puma560")
    q0 = np.array([0.1, 0.5, -1.0, 0.2, 0.6, 0.1])
    X0 = kd.fk(puma, q0)
    X1 = X0.copy()
    X1[:3, 3] += [0.05, 0.08, -0.05]
    X1[:3, :3] = kd.spatial.rpy_to_matrix(np.array([0.2, -0.1, 0.1])) @ X0[:3, :3]
    tr = tj.line(puma, X0, X1, 1.0, q0=q0, samples=11)
    assert tr.success, tr.message
    err = kd.spatial.pose_error(kd.fk(puma, tr.q_knots), tr.targets)
    assert np.abs(err).max() < 1e-7
    # between the knots, the spline is checked in orientation too
    assert tr.path_rotation_error.shape == (10,) and tr.path_rotation_error.max() < 1e-3


def test_cartesian_failure_is_reported_where_it_happens():
    arm = kd.models.planar2r()  # reach 2 m
    tr = tj.line(arm, [1.0, 0.5], [2.5, 0.5], 2.0, q0=[0.3, 1.0])
    assert not tr.success
    times = np.array([f[0] for f in tr.failures])
    pts = np.array([f[1] for f in tr.failures])
    assert np.all(np.linalg.norm(pts, axis=1) > 2.0 - 1e-6)   # the unreachable part only
    assert "IK failed" in tr.message and f"t = {times[0]:.4g} s" in tr.message


def test_errors():
    with pytest.raises(kd.ShapeError, match="q1"):
        tj.cubic([0, 0], [1, 1, 1], 1.0)
    with pytest.raises(kd.ArgumentError, match="duration"):
        tj.cubic([0.0], [1.0], -1.0)
    with pytest.raises(kd.ArgumentError, match="duration"):
        tj.quintic([0.0], [1.0])
    with pytest.raises(kd.ArgumentError, match="v_max"):
        tj.cubic([0.0], [1.0], v_max=-1.0)
    with pytest.raises(kd.ArgumentError, match="rest-to-rest"):
        tj.cubic([0.0], [1.0], qd0=[1.0], v_max=1.0)
    with pytest.raises(kd.ArgumentError, match="both v_max and a_max"):
        tj.lspb([0.0], [1.0], v_max=1.0)
    with pytest.raises(kd.ArgumentError, match="no motion"):
        tj.minimum_jerk([1.0], [1.0], v_max=1.0)
    with pytest.raises(kd.ArgumentError, match="increase"):
        tj.via_points([[0.0], [1.0]], [1.0, 1.0])
    with pytest.raises(kd.ShapeError, match="times"):
        tj.via_points([[0.0], [1.0]], [0.0, 1.0, 2.0])
    with pytest.raises(kd.ShapeError, match="finite"):
        tj.cubic([np.nan], [1.0], 1.0)
    with pytest.raises(kd.ShapeError, match="t"):
        tj.cubic([0.0], [1.0], 1.0)(np.nan)
    with pytest.raises(kd.ArgumentError, match="samples"):
        tj.line(kd.models.planar2r(), [1.0, 0.0], [1.0, 0.5], 1.0, samples=1)
    with pytest.raises(kd.ShapeError, match="start"):
        tj.line(kd.models.planar2r(), [1.0, 0.0, 0.0, 0.0], [1.0, 0.5], 1.0)


@pytest.mark.parametrize("move", [4.7e-281, 1e-12, 1e-3])
def test_lspb_of_a_tiny_move_is_finite_and_exact(move):
    """A move of 1e-281 made v^2 underflow (NaN coefficients); with an acceleration limit a
    short move lost its digits to cancellation."""
    from kinedyn import trajectory as tj

    for kw in ({}, {"a_max": [2.0, 2.0]}):
        tr = tj.lspb([0.0, 0.0], [0.0, move], 1.0, **kw)
        q, qd, qdd = tr(np.linspace(0.0, 1.0, 11))
        assert np.all(np.isfinite(q)) and np.all(np.isfinite(qd)) and np.all(np.isfinite(qdd))
        # at t1 the last blend's own end velocity: zero to rounding of the move's scale
        assert q[-1, 1] == pytest.approx(move, rel=1e-12) and abs(qd[-1, 1]) <= 1e-15 * move
