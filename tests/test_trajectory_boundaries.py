"""Trajectories at and beyond their end points (issue 19, items 2, 3 and 16).

- Every profile's returned derivatives are the requested boundary values at exactly ``t0`` and
  ``t1``, and agree with finite differences of the returned position (and velocity), one-sided
  at the end points; strictly outside ``[t0, t1]`` the trajectory rests at its end positions.
- The compiled simulation loop sees the same boundary values (it evaluates the same arrays).
- A Cartesian circle that crosses +-pi keeps each joint on one turn, and a spline that leaves
  the tool path between the knots is reported, not passed as success.
- A duration (or times) too short for a profile is named, not an internal ``coeffs``.
"""
import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import kinedyn as kd
from kinedyn import trajectory as tj
from kinedyn.trajectory import cartesian

N = 2
coord = st.floats(-3.0, 3.0, allow_nan=False)
rate = st.floats(-2.0, 2.0, allow_nan=False)
vec = st.lists(coord, min_size=N, max_size=N)
vel = st.lists(rate, min_size=N, max_size=N)
acc = st.lists(st.floats(-5.0, 5.0, allow_nan=False), min_size=N, max_size=N)
start = st.floats(-5.0, 5.0, allow_nan=False)
duration = st.floats(0.2, 5.0, allow_nan=False)


@st.composite
def profiles(draw):
    """``(trajectory, boundary)``: ``boundary`` maps ``"q0", "qd0", ...`` to the values the
    profile was asked for (or, rest to rest, implies) at its ends."""
    kind = draw(st.sampled_from(["cubic", "quintic", "lspb", "lspb-limits", "minimum_jerk",
                                 "via_points"]))
    q0, q1, t0 = np.array(draw(vec)), np.array(draw(vec)), draw(start)
    zero = np.zeros(N)
    if kind == "cubic":
        v0, v1, T = np.array(draw(vel)), np.array(draw(vel)), draw(duration)
        return tj.cubic(q0, q1, T, qd0=v0, qd1=v1, t0=t0), dict(q0=q0, q1=q1, qd0=v0, qd1=v1)
    if kind == "quintic":
        v0, v1, T = np.array(draw(vel)), np.array(draw(vel)), draw(duration)
        a0, a1 = np.array(draw(acc)), np.array(draw(acc))
        return (tj.quintic(q0, q1, T, qd0=v0, qd1=v1, qdd0=a0, qdd1=a1, t0=t0),
                dict(q0=q0, q1=q1, qd0=v0, qd1=v1, qdd0=a0, qdd1=a1))
    if kind == "minimum_jerk":
        return (tj.minimum_jerk(q0, q1, draw(duration), t0=t0),
                dict(q0=q0, q1=q1, qd0=zero, qd1=zero, qdd0=zero, qdd1=zero))
    if kind == "lspb":
        return tj.lspb(q0, q1, draw(duration), t0=t0), dict(q0=q0, q1=q1, qd0=zero, qd1=zero)
    if kind == "lspb-limits":
        # A joint's move is 0 or not tiny: a move of 1e-50 rad has blends of 1e-25 s, shorter
        # than the rounding of t0 + tb (their qdd is there at t0 and t1, as it should be,
        # but no difference can see it).
        q1 = np.where(np.abs(q1 - q0) < 1e-3, q0, q1)
        if np.all(q1 == q0):   # no motion to time by the limits (an error, tested below)
            q1 = q1 + 0.5
        v_max, a_max = draw(st.floats(0.2, 3.0)), draw(st.floats(0.5, 10.0))
        return (tj.lspb(q0, q1, v_max=v_max, a_max=a_max, t0=t0),
                dict(q0=q0, q1=q1, qd0=zero, qd1=zero))
    K = draw(st.integers(2, 5))
    P = np.array(draw(st.lists(vec, min_size=K, max_size=K)))
    gaps = np.array(draw(st.lists(st.floats(0.2, 2.0), min_size=K - 1, max_size=K - 1)))
    times = t0 + np.concatenate([[0.0], np.cumsum(gaps)])
    v0, v1 = np.array(draw(vel)), np.array(draw(vel))
    return (tj.via_points(P, times, qd0=v0, qd1=v1),
            dict(q0=P[0], q1=P[-1], qd0=v0, qd1=v1))


def _scales(tr):
    """Velocity, acceleration scales and the shortest segment [s], from differences of the
    positions alone (so that a wrong qd could not widen its own tolerance)."""
    L = float(np.diff(tr.breaks, axis=1)[np.diff(tr.breaks, axis=1) > 0].min())
    t = np.linspace(tr.t0, tr.t1, 4001)
    q = tr.q(t)
    dt = t[1] - t[0]
    V = float(np.abs(np.diff(q, axis=0)).max() / dt)
    A = float(np.abs(np.diff(q, 2, axis=0)).max() / dt**2)
    Q = float(np.abs(q).max())
    return V + 1e-3, A + 1e-3, L, Q + 1.0


@settings(max_examples=150, derandomize=True, deadline=None)
@given(profiles())
def test_derivatives_are_the_boundary_values_and_finite_differences(case):
    tr, want = case
    V, A, L, Q = _scales(tr)
    t0, t1 = tr.t0, tr.t1
    q, qd, qdd = tr(np.array([t0, t1]))
    # the requested boundary values, at exactly t0 and t1
    np.testing.assert_allclose(q, [want["q0"], want["q1"]], atol=1e-12 * Q)
    np.testing.assert_allclose(qd, [want["qd0"], want["qd1"]], atol=1e-11 * (V + Q / L))
    if "qdd0" in want:
        np.testing.assert_allclose(qdd, [want["qdd0"], want["qdd1"]],
                                   atol=1e-10 * (A + V / L + Q / L**2))
    # one-sided second-order differences at the end points, inward
    h = 1e-4 * L
    tol_v = 1e-6 * (V + Q / L)
    tol_a = 1e-6 * (A + V / L + Q / L**2)
    for te, sgn in ((t0, 1.0), (t1, -1.0)):
        qa, qda, qdda = tr(np.array([te, te + sgn * h, te + 2 * sgn * h]))
        fd_v = sgn * (-3 * qa[0] + 4 * qa[1] - qa[2]) / (2 * h)
        fd_a = sgn * (-3 * qda[0] + 4 * qda[1] - qda[2]) / (2 * h)
        np.testing.assert_allclose(qda[0], fd_v, atol=tol_v)
        np.testing.assert_allclose(qdda[0], fd_a, atol=tol_a)
    # central differences inside, away from the segment boundaries (qdd jumps there in LSPB)
    t = np.linspace(t0, t1, 23)[1:-1]
    inner = tr.breaks[:, 1:-1].ravel()
    if inner.size:
        t = t[np.min(np.abs(t[:, None] - inner[None, :]), axis=1) > 3 * h]
    if t.size:
        q_, qd_, qdd_ = tr(t)
        qp, qdp, _ = tr(t + h)
        qm, qdm, _ = tr(t - h)
        np.testing.assert_allclose(qd_, (qp - qm) / (2 * h), atol=tol_v)
        np.testing.assert_allclose(qdd_, (qdp - qdm) / (2 * h), atol=tol_a)
    # strictly outside the span: at rest at the end positions
    q, qd, qdd = tr(np.array([t0 - 1e-9 - 1e-12 * abs(t0), t1 + 1e-9 + 1e-12 * abs(t1),
                              t0 - 10.0, t1 + 10.0]))
    np.testing.assert_allclose(q, [want["q0"], want["q1"], want["q0"], want["q1"]],
                               atol=1e-12 * Q + 1e-9 * V)
    assert np.all(qd == 0.0) and np.all(qdd == 0.0)


def test_cubic_with_an_end_velocity_starts_with_it():
    """The issue's example: qd(0) was 0 for qd0 = 0.5 (the evaluator took t <= t0 as rest)."""
    tr = tj.cubic([0.0], [1.0], 1.0, qd0=0.5, qd1=-0.25)
    q, qd, qdd = tr(0.0)
    assert q[0] == 0.0 and qd[0] == 0.5
    assert qdd[0] == pytest.approx(2 * (3 * 1.0 - 2 * 0.5 + 0.25))   # 2 c2 = 2 (3D - 2v0 - v1)/T^2
    q, qd, _ = tr(1.0)
    assert q[0] == pytest.approx(1.0, abs=1e-15) and qd[0] == pytest.approx(-0.25, abs=1e-15)
    # a scalar time and a batch agree, and the rest begins just outside
    np.testing.assert_array_equal(tr.qd(np.array([0.0, 1.0]))[:, 0], [tr.qd(0.0)[0],
                                                                      tr.qd(1.0)[0]])
    assert tr.qd(-1e-12)[0] == 0.0 and tr.qd(1.0 + 1e-12)[0] == 0.0


@pytest.mark.parametrize("make", [
    lambda: tj.lspb([0.0, 1.0], [1.0, -1.0], 2.0),
    lambda: tj.lspb([0.0, 1.0], [1.0, -1.0], v_max=1.0, a_max=2.0, t0=3.0),
    lambda: tj.cubic([0.0, 1.0], [1.0, -1.0], 2.0),
    lambda: tj.via_points([[0.0, 1.0], [2.0, 0.0], [1.0, -1.0]], [0.0, 1.0, 2.0]),
], ids=["lspb", "lspb-limits", "cubic", "via-points"])
def test_rest_to_rest_profiles_start_and_end_with_their_accelerations(make):
    """At rest at t0 and t1 but accelerating: qdd there is the first / last segment's (the
    blend's a_blend for LSPB), not 0."""
    tr = make()
    _, qd, qdd = tr(np.array([tr.t0, tr.t1]))
    np.testing.assert_allclose(qd, 0.0, atol=1e-14)
    b, c = tr.breaks, tr.coeffs
    first = 2 * c[:, 0, 2]
    u = b[:, -1] - b[:, -2]
    last = 2 * c[:, -1, 2] + 6 * c[:, -1, 3] * u
    np.testing.assert_allclose(qdd, [first, last], rtol=1e-12)
    assert np.all(np.abs(qdd) > 0.1)
    if hasattr(tr, "a_blend"):
        np.testing.assert_allclose(np.abs(qdd), [tr.a_blend, tr.a_blend], rtol=1e-12)


def test_the_compiled_loop_starts_on_the_reference():
    """Computed torque with the exact model, started on a path that starts moving: the error
    stays 0 to the integrator's accuracy. With the reference at rest at t0 (the old
    evaluator), the first step pulled the arm towards qd = 0."""
    arm = kd.models.planar2r()
    v0 = np.array([0.5, -0.3])
    ref = tj.cubic([0.1, 0.2], [1.0, -0.5], 1.0, qd0=v0, qd1=[0.2, 0.4])
    ctl = kd.control.ComputedTorque(arm, 100.0, 20.0, ref)
    t = np.linspace(0.0, 1.0, 101)
    res = kd.simulate(arm, ref.q(0.0), v0, t, ctl, method="rk4", substeps=2)
    assert res.success, res.message
    e = ref.q(t) - res.q
    ed = ref.qd(t) - res.qd
    assert np.abs(e).max() < 1e-7 and np.abs(ed).max() < 1e-6   # (RK4: 5e-9, 8e-8)
    # the torque of the first stage is the path's inverse dynamics (no feedback term)
    want = kd.rnea(arm, ref.q(0.0), v0, ref.qdd(0.0))
    np.testing.assert_allclose(res.tau[0], want, rtol=1e-12, atol=1e-12)


# -- item 3: Cartesian paths across +-pi ------------------------------------------------------

ARM = kd.models.planar2r()
# Around a circle through the negative x axis, from a q0 whose shoulder is near +pi: IK
# wraps q1 into [-pi, pi), and the spline used to turn it a whole revolution between knots.
CROSSING = dict(center=[-1.0, 0.9], radius=0.3, duration=2.0, q0=[3.0, -0.5])


def _circle(arm=ARM, **kw):
    args = dict(CROSSING, **kw)
    return tj.circle(arm, args.pop("center"), args.pop("radius"), args.pop("duration"), **args)


def test_circle_across_pi_stays_on_one_turn_and_on_the_circle():
    c = _circle()
    assert c.success, c.message
    q1 = c.q_knots[:, 0]
    assert q1.max() > np.pi   # it does cross +pi ...
    assert np.abs(np.diff(c.q_knots, axis=0)).max() < 0.1   # ... continuously
    t = np.linspace(0.0, 2.0, 4001)
    q, qd, _ = c(t)
    p = kd.fk(ARM, q)[:, :2, 3]
    np.testing.assert_allclose(np.linalg.norm(p - CROSSING["center"], axis=1), 0.3, atol=1e-5)
    assert np.abs(qd).max() < 5.0   # it was 146 rad/s and more
    assert c.path_error.shape == (len(c.times) - 1,) and c.path_error.max() < 1e-5
    assert c.path_rotation_error is None
    assert "within" in c.message
    # a built-in model's name, as kd.ik takes
    np.testing.assert_array_equal(_circle("planar2r").q_knots, c.q_knots)


def test_a_spline_that_leaves_the_path_is_not_a_success(monkeypatch):
    """The path check alone (the unwrapping switched off) catches the extra revolution."""
    monkeypatch.setattr(cartesian, "_nearest_turn", lambda q, ref, *a: np.array(q))
    c = _circle()
    assert not c.success
    assert not c.failures   # IK converged at every knot: only the check between them sees it
    assert c.path_error.max() > 1.0
    assert "leaves the tool path by" in c.message and "'q1'" in c.message
    assert "rad/s" in c.message


def test_too_few_knots_for_the_curvature_are_reported_and_path_tol_decides():
    c = tj.circle(ARM, [1.0, 0.5], 0.3, 2.0, q0=[0.3, 1.0], samples=9)
    assert not c.success and "leaves the tool path" in c.message and "more samples" in c.message
    worst = c.path_error.max()
    assert 1e-3 < worst < 0.1
    ok = tj.circle(ARM, [1.0, 0.5], 0.3, 2.0, q0=[0.3, 1.0], samples=9, path_tol=2 * worst)
    assert ok.success, ok.message
    # (a pose path is checked in orientation too: test_trajectory's pose line)


def test_nearest_turn_respects_the_joint_limits():
    rev = np.array([True, True, False])
    inf = np.full(3, np.inf)
    q = np.array([-3.0, 3.0, -3.0])
    ref = np.array([3.2, -3.2, 3.2])
    # no limits: the equivalent angle nearest the reference; a prismatic joint never moves
    np.testing.assert_allclose(cartesian._nearest_turn(q, ref, rev, -inf, inf),
                               [-3.0 + 2 * np.pi, 3.0 - 2 * np.pi, -3.0])
    # the nearest one lies beyond a limit: the nearest within the limits
    lo, hi = np.array([-4.0, -7.0, -inf[0]]), np.array([1.0, 7.0, inf[0]])
    np.testing.assert_allclose(cartesian._nearest_turn(q, ref, rev, lo, hi),
                               [-3.0, 3.0 - 2 * np.pi, -3.0])
    # several turns away
    np.testing.assert_allclose(cartesian._nearest_turn(np.array([0.1]), np.array([12.7]),
                                                       rev[:1], -inf[:1], inf[:1]),
                               [0.1 + 4 * np.pi])


def test_a_shoulder_limited_to_pi_cannot_cross_it_and_says_so():
    j = ARM.joints
    arm = ARM.replace(joints=(dataclasses.replace(j[0], lower=-np.pi, upper=np.pi), j[1]))
    c = _circle(arm)
    assert not c.success
    assert np.all(np.abs(c.q_knots[:, 0]) <= np.pi)   # the unwrapping kept within the limits
    assert "IK failed" in c.message


# -- item 16: a too-short duration is named --------------------------------------------------

@pytest.mark.parametrize("make", [
    lambda T: tj.cubic([0.0, 1.0], [1.0, 0.0], T),
    lambda T: tj.cubic([0.0], [0.0], T, qd0=1.0),
    lambda T: tj.quintic([0.0, 1.0], [1.0, 0.0], T),
    lambda T: tj.minimum_jerk([0.0, 1.0], [1.0, 0.0], T),
    lambda T: tj.lspb([0.0, 1.0], [1.0, 0.0], T),
    lambda T: tj.line(ARM, [1.0, 0.5], [0.5, 1.0], T, q0=[0.3, 1.0], samples=3),
    lambda T: tj.circle(ARM, [1.0, 0.5], 0.3, T, q0=[0.3, 1.0], samples=3),
], ids=["cubic", "cubic-qd0", "quintic", "minimum-jerk", "lspb", "line", "circle"])
def test_a_duration_too_short_for_the_move_is_named(make):
    for T in (1e-300, 1e-320):
        with pytest.raises(kd.ArgumentError, match=r"^duration: duration .* too short") as e:
            make(T)
        assert "coeffs" not in str(e.value) and e.value.name == "duration"
        assert e.value.value == T


def test_via_point_times_too_close_are_named():
    for dt in (1e-300, 1e-320):
        with pytest.raises(kd.ArgumentError, match=r"^times: the spacing of times .* too "
                                                   r"short") as e:
            tj.via_points([[0.0], [1.0], [0.0]], [0.0, dt, 2 * dt])
        assert "coeffs" not in str(e.value) and e.value.name == "times"


def test_a_duration_lost_against_t0_and_a_bad_t0_or_path_tol_are_named():
    with pytest.raises(kd.ArgumentError, match=r"^duration: duration 1e-06 s is lost against "
                                               r"the start time t0 = 1e\+12 s"):
        tj.quintic([0.0], [1.0], 1e-6, t0=1e12)
    with pytest.raises(kd.ArgumentError, match=r"^duration: .*lost against the start time"):
        tj.lspb([0.0], [1.0], 1e-6, t0=1e12)
    with pytest.raises(kd.ArgumentError, match=r"^duration: duration 0.001 s is too short for "
                                               r"41 knots after t0 = 1e\+12 s"):
        tj.line(ARM, [1.0, 0.5], [0.5, 1.0], 1e-3, t0=1e12)
    for make in (lambda t0: tj.cubic([0.0], [1.0], 1.0, t0=t0),
                 lambda t0: tj.lspb([0.0], [1.0], 1.0, t0=t0),
                 lambda t0: tj.circle(ARM, [1.0, 0.5], 0.3, 1.0, t0=t0)):
        for bad in (np.nan, np.inf, "0"):
            with pytest.raises(kd.ArgumentError, match=r"^t0: t0 must be a finite number"):
                make(bad)
    for bad in (0.0, -1.0, np.nan, "1"):
        with pytest.raises(kd.ArgumentError, match=r"^path_tol: path_tol must be a positive"):
            tj.line(ARM, [1.0, 0.5], [0.5, 1.0], 1.0, path_tol=bad)


def test_a_fastest_duration_from_huge_limits_is_named_with_the_limits():
    with pytest.raises(kd.ArgumentError, match=r"^duration: duration .* s \(the fastest within "
                                               r"v_max/a_max\) is too short"):
        tj.quintic([0.0], [1.0], v_max=1e305)
    with pytest.raises(kd.ArgumentError, match=r"^duration: duration .* \(the fastest within "
                                               r"v_max/a_max\) is too short"):
        tj.lspb([0.0], [1.0], v_max=1e308, a_max=1e308)
    with pytest.raises(kd.ArgumentError, match=r"\(the fastest within v_max/a_max\) is lost "
                                               r"against the start time"):
        tj.minimum_jerk([0.0], [1e-40], a_max=1.0, t0=1.0)


def test_a_short_but_representable_duration_still_works():
    """The checks do not refuse what floating point can hold: 1e-50 s for a unit move (its
    u^5 coefficient is 6e250)."""
    tr = tj.quintic([0.0], [1.0], 1e-50)
    q, qd, _ = tr(np.array([0.0, 5e-51, 1e-50]))
    np.testing.assert_allclose(q[:, 0], [0.0, 0.5, 1.0], atol=1e-12)
    assert qd[1, 0] == pytest.approx(1.875e50, rel=1e-12)
    # and a zero move with a tiny duration is a constant (0 / T, not 0 / 0)
    tr = tj.quintic([2.0], [2.0], 1e-300)
    assert np.all(tr.coeffs[..., 1:] == 0) and tr.q(1e-300)[0] == 2.0
