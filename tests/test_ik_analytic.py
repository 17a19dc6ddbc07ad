"""Closed-form inverse kinematics: SPEC.md's planar formulas, every branch reproduces the
target, the configuration a pose was made from is among the solutions, honest failures."""
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

import kinedyn as kd
from kinedyn import spatial as S
from kinedyn.model.dh import DHRow

FK_TOL = 1e-10


def wrapped(a):
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def assert_reproduces(robot, sols, X_t, position_only=False):
    assert sols.ndim == 2 and sols.shape[1] == robot.n
    for q in sols:
        e = S.pose_error(kd.fk(robot, q), X_t)
        assert np.linalg.norm(e[:3]) <= FK_TOL, (q, e)
        if not position_only:
            assert np.linalg.norm(e[3:]) <= FK_TOL, (q, e)


def contains(sols, q, tol=1e-7):
    return bool(np.any(np.max(np.abs(wrapped(sols - q)), axis=1) < tol))


def spec_2r(l1, l2, x1, x2):
    """SPEC.md section 2, both signs."""
    out = []
    for sign in (1.0, -1.0):
        q2 = sign * np.arccos((x1 ** 2 + x2 ** 2 - l1 ** 2 - l2 ** 2) / (2 * l1 * l2))
        q1 = np.arctan2(x2, x1) - np.arctan2(l2 * np.sin(q2), l1 + l2 * np.cos(q2))
        out.append((q1, q2))
    return np.array(out)


# -- planar 2R -----------------------------------------------------------------------------

def test_planar2r_matches_spec_formulas(rng):
    for _ in range(30):
        l1, l2 = rng.uniform(0.2, 2.0, 2)
        arm = kd.models.planar2r(l1=l1, l2=l2)
        r = rng.uniform(abs(l1 - l2) + 1e-3, l1 + l2 - 1e-3)
        th = rng.uniform(-np.pi, np.pi)
        x1, x2 = r * np.cos(th), r * np.sin(th)
        sols = kd.ik_analytic(arm, [x1, x2])
        want = spec_2r(l1, l2, x1, x2)
        assert sols.shape == (2, 2)
        for w in want:
            assert contains(sols, w, 1e-12)
        # The elbow-up branch (q2 > 0) comes first, as the + sign of SPEC.md.
        assert sols[0, 1] > 0 > sols[1, 1]
        for q in sols:
            np.testing.assert_allclose(kd.fk(arm, q)[:2, 3], [x1, x2], atol=FK_TOL)


def test_planar2r_target_forms_agree(rng):
    arm = kd.models.planar2r(l1=1.0, l2=0.7)
    q = np.array([0.4, -1.1])
    X = kd.fk(arm, q)
    a = kd.ik_analytic(arm, X[:2, 3])
    b = kd.ik_analytic(arm, X[:3, 3])
    c = kd.ik_analytic(arm, X)  # a pose: its orientation q1 + q2 keeps the one branch
    np.testing.assert_allclose(a, b, atol=1e-14)
    assert len(a) == 2 and contains(a, q)
    assert c.shape == (1, 2) and contains(c, q)
    assert_reproduces(arm, c, X)


def test_planar2r_stretched_and_folded_have_one_solution():
    arm = kd.models.planar2r(l1=1.0, l2=0.5)
    stretched = kd.ik_analytic(arm, [0.0, 1.5])
    np.testing.assert_allclose(stretched, [[np.pi / 2, 0.0]], atol=1e-7)
    folded = kd.ik_analytic(arm, [0.5, 0.0])
    assert folded.shape == (1, 2)
    np.testing.assert_allclose(np.abs(wrapped(folded[0])), [0.0, np.pi], atol=1e-7)
    assert_reproduces(arm, folded, kd.fk(arm, folded[0]), position_only=True)


def test_planar2r_equal_links_folded_onto_the_base_axis():
    """l1 == l2 at (0, 0): every q1 is a solution; one representative, q1 = 0, folded."""
    arm = kd.models.planar2r(l1=0.8, l2=0.8)
    for target in ([0.0, 0.0], [0.0, 0.0, 0.0], [1e-12, -1e-12]):
        sols = kd.ik_analytic(arm, target)
        assert sols.shape == (1, 2)
        np.testing.assert_allclose(sols[0], [0.0, -np.pi], atol=1e-12)
        np.testing.assert_allclose(kd.fk(arm, sols[0])[:3, 3], 0.0, atol=1e-12)
    # Every q1 folded reproduces the target: the representative is not special but valid.
    for q1 in (-2.0, 0.7, 3.0):
        np.testing.assert_allclose(kd.fk(arm, [q1, np.pi])[:3, 3], 0.0, atol=1e-12)
    # With limits on q1 the representative is the value within them nearest 0.
    limited = arm.replace(joints=(
        arm.joints[0].__class__(arm.joints[0].name, "revolute", arm.joints[0].origin,
                                arm.joints[0].axis, arm.joints[0].point, lower=0.5,
                                upper=1.0),) + arm.joints[1:])
    np.testing.assert_allclose(kd.ik_analytic(limited, [0.0, 0.0]), [[0.5, -np.pi]],
                               atol=1e-12)
    # A hair away from the axis the solutions are determined again: two, both valid.
    near = kd.ik_analytic(arm, [1e-6, 0.0])
    assert near.shape == (2, 2)
    for q in near:
        np.testing.assert_allclose(kd.fk(arm, q)[:2, 3], [1e-6, 0.0], atol=1e-12)


def test_planar3r_wrist_on_the_first_axis_has_one_representative():
    arm = kd.models.load("planar3r")  # links 1, 1, 0.5: the first two are equal
    X = kd.fk(arm, [0.7, np.pi, 0.4])  # joint 3 on axis 1: q1 free, q3 = 1.1 - q1
    sols = kd.ik_analytic(arm, X)
    assert sols.shape == (1, 3)
    np.testing.assert_allclose(sols[0], [0.0, -np.pi, 1.1], atol=1e-9)
    assert_reproduces(arm, sols, X)


def test_planar2r_unreachable_distance():
    arm = kd.models.planar2r(l1=1.0, l2=0.5)
    with pytest.raises(kd.UnreachableError) as err:
        kd.ik_analytic(arm, [2.0, 0.0])
    assert err.value.distance == pytest.approx(0.5, abs=1e-12)
    with pytest.raises(kd.UnreachableError) as err:  # the hole of radius l1 - l2
        kd.ik_analytic(arm, [0.0, 0.2])
    assert err.value.distance == pytest.approx(0.3, abs=1e-12)
    with pytest.raises(kd.UnreachableError) as err:  # off the plane of motion
        kd.ik_analytic(arm, [1.0, 0.0, 0.25])
    assert err.value.distance == pytest.approx(0.25, abs=1e-12)
    # A clear error, never a NaN, just outside the reach.
    with pytest.raises(kd.UnreachableError):
        kd.ik_analytic(arm, [1.5 + 1e-6, 0.0])


@settings(max_examples=40, deadline=None)
@given(l1=st.floats(0.1, 3.0), l2=st.floats(0.1, 3.0), q1=st.floats(-3.1, 3.1),
       q2=st.floats(-3.1, 3.1))
def test_planar2r_property(l1, l2, q1, q2):
    arm = kd.models.planar2r(l1=l1, l2=l2)
    X = kd.fk(arm, [q1, q2])
    sols = kd.ik_analytic(arm, X[:2, 3])
    assert 1 <= len(sols) <= 2
    assert_reproduces(arm, sols, X, position_only=True)
    if abs(np.sin(q2)) > 1e-3:  # away from stretched/folded the branches are distinct
        assert len(sols) == 2 and contains(sols, [q1, q2], 1e-6)


# -- planar 3R -----------------------------------------------------------------------------

def test_planar3r_both_branches(rng):
    arm = kd.models.load("planar3r")
    for _ in range(30):
        q = rng.uniform(-np.pi, np.pi, 3)
        X = kd.fk(arm, q)
        sols = kd.ik_analytic(arm, X)
        assert_reproduces(arm, sols, X)
        assert contains(sols, q)
        assert len(sols) == (2 if abs(np.sin(q[1])) > 1e-6 else 1)


def test_planar3r_unreachable_and_position_target():
    arm = kd.models.load("planar3r")  # links 1, 1, 0.5
    with pytest.raises(kd.UnreachableError) as err:
        kd.ik_analytic(arm, S.make_pose(np.eye(3), [3.0, 0.0, 0.0]))
    assert err.value.distance == pytest.approx(0.5, abs=1e-12)
    # Orientation out of the plane: the planar arm cannot tilt.
    with pytest.raises(kd.UnreachableError):
        kd.ik_analytic(arm, S.make_pose(S.rot_x(0.3), [1.0, 0.5, 0.0]))
    with pytest.raises(kd.ShapeError):  # a position leaves one degree of freedom free
        kd.ik_analytic(arm, [1.0, 0.5, 0.0])


# -- six-axis arms -------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_six_axis_recovers_the_configuration(name, rng):
    robot = kd.models.load(name)
    lo, hi = robot.lower, robot.upper
    counts = []
    for _ in range(60):
        q = rng.uniform(lo, hi)
        X = kd.fk(robot, q)
        every = kd.ik_analytic(robot, X, respect_limits=False)
        assert 1 <= len(every) <= 8
        assert_reproduces(robot, every, X)
        assert contains(every, q), (q, every)
        inside = kd.ik_analytic(robot, X)
        assert contains(inside, q)
        assert np.all(inside >= lo) and np.all(inside <= hi)
        assert len(inside) <= len(every)
        counts.append(len(every))
    if name == "puma560":
        assert min(counts) == 8  # a generic pose of a spherical-wrist arm has all eight
    else:
        assert max(counts) == 8


def test_puma560_known_pose_has_eight():
    robot = kd.models.load("puma560")
    q = np.array([0.3, 0.6, -0.9, 0.5, 0.8, -0.4])
    sols = kd.ik_analytic(robot, kd.fk(robot, q), respect_limits=False)
    assert sols.shape == (8, 6)
    assert contains(sols, q)
    # All eight distinct: shoulder x elbow x wrist.
    d = np.max(np.abs(wrapped(sols[:, None] - sols[None])), axis=-1)
    assert np.all(d[~np.eye(8, dtype=bool)] > 1e-3)


def _spherical_arm(rng):
    """A random six-axis arm with a spherical wrist (standard DH)."""
    a1, a2, a3 = rng.uniform(-0.3, 0.3), rng.uniform(0.2, 0.8), rng.uniform(-0.2, 0.2)
    d1, d2, d3, d4, d6 = rng.uniform(-0.3, 0.3, 5)
    d4 += np.sign(d4) * 0.2
    s = lambda: rng.choice([-1.0, 1.0])  # noqa: E731
    rows = [DHRow(a1, s() * np.pi / 2, d1, rng.uniform(-1, 1)),
            DHRow(a2, 0.0, d2, rng.uniform(-1, 1)),
            DHRow(a3, s() * np.pi / 2, d3, rng.uniform(-1, 1)),
            DHRow(0.0, s() * np.pi / 2, d4, 0.0),
            DHRow(0.0, s() * np.pi / 2, 0.0, 0.0),
            DHRow(0.0, 0.0, d6, 0.0)]
    tool = S.make_pose(S.exp_so3(rng.normal(size=3)), rng.normal(size=3) * 0.1)
    return kd.Robot.from_dh(rows, name="spherical", tool=tool)


def _ur_arm(rng):
    """A random arm of the UR layout (standard DH, UR's alphas, random lengths)."""
    a2, a3 = -rng.uniform(0.2, 0.7), -rng.uniform(0.2, 0.7)
    d1, d4, d5, d6 = rng.uniform(0.05, 0.2, 4)
    al = (np.pi / 2, 0.0, 0.0, np.pi / 2, -np.pi / 2, 0.0)
    rows = [DHRow(a, alpha, d, 0.0) for a, alpha, d in
            zip((0.0, a2, a3, 0.0, 0.0, 0.0), al, (d1, 0.0, 0.0, d4, d5, d6))]
    return kd.Robot.from_dh(rows, name="ur_like")


@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2 ** 31), which=st.sampled_from(["spherical", "ur"]))
def test_random_six_axis_arms(seed, which):
    rng = np.random.default_rng(seed)
    robot = _spherical_arm(rng) if which == "spherical" else _ur_arm(rng)
    for _ in range(4):
        q = rng.uniform(-np.pi, np.pi, 6)
        X = kd.fk(robot, q)
        sols = kd.ik_analytic(robot, X)
        assert_reproduces(robot, sols, X)
        assert contains(sols, q, 1e-6)


def test_urdf_ur5_is_recognised_from_geometry():
    from conftest import UR5_URDF, erd_urdf

    robot = kd.Robot.from_urdf(erd_urdf(UR5_URDF))
    rng = np.random.default_rng(3)
    for _ in range(10):
        q = rng.uniform(-np.pi, np.pi, robot.n)
        X = kd.fk(robot, q)
        sols = kd.ik_analytic(robot, X, respect_limits=False)
        assert_reproduces(robot, sols, X)
        assert contains(sols, q)


def test_puma560_unreachable_beyond_reach_and_core():
    robot = kd.models.load("puma560")
    far = S.make_pose(np.eye(3), [3.0, 0.0, 0.5])
    with pytest.raises(kd.UnreachableError) as err:
        kd.ik_analytic(robot, far)
    assert err.value.distance > 1.0
    # puma560's shoulder offset (d2 + d3 = 0.15 m) leaves a cylinder about axis 1 that the
    # wrist centre (the end-effector origin: no tool) cannot enter.
    offset = robot.joints[1].dh[2] + robot.joints[2].dh[2]
    assert offset == pytest.approx(0.15, abs=1e-3)
    core = S.make_pose(np.eye(3), [0.05, 0.0, 0.6])
    with pytest.raises(kd.UnreachableError, match="cylinder") as err:
        kd.ik_analytic(robot, core)
    assert err.value.distance == pytest.approx(offset - 0.05, abs=1e-9)
    # ... and the numerical solver agrees: no success, ever.
    res = kd.ik(robot, np.stack([far, core]), restarts=10)
    assert not np.any(res.success)


def test_limits_option_drops_or_keeps():
    arm = kd.models.planar2r().replace(joints=tuple(
        j.__class__(j.name, j.kind, j.origin, j.axis, j.point, lower=-0.3, upper=0.6)
        for j in kd.models.planar2r().joints))
    q = np.array([-0.2, 0.5])
    sols = kd.ik_analytic(arm, kd.fk(arm, q)[:2, 3])
    np.testing.assert_allclose(sols, [q], atol=1e-12)  # the other branch is outside
    every = kd.ik_analytic(arm, kd.fk(arm, q)[:2, 3], respect_limits=False)
    assert len(every) == 2
    # Reachable, but only outside the limits: an error, never an empty array.
    with pytest.raises(kd.JointLimitError, match="all 2 closed-form solutions"):
        kd.ik_analytic(arm, [0.0, 1.2])
    assert len(kd.ik_analytic(arm, [0.0, 1.2], respect_limits=False)) == 2


def test_every_solution_outside_the_limits_raises():
    """The review's puma560 case: all eight solutions violate the limits."""
    robot = kd.models.load("puma560")
    q = np.array([0.861, -1.446, -2.884, -3.038, 1.968, 2.593])
    X = kd.fk(robot, q)
    every = kd.ik_analytic(robot, X, respect_limits=False)
    assert every.shape == (8, 6) and contains(every, q)
    with pytest.raises(kd.JointLimitError, match="all 8 closed-form solutions violate joint "
                       "limits; the nearest violates joint") as err:
        kd.ik_analytic(robot, X)
    e = err.value
    assert "respect_limits=False" in str(e)
    k = [j.name for j in robot.joints].index(e.joint)
    assert (e.lower, e.upper) == (robot.lower[k], robot.upper[k])
    assert not (e.lower <= e.value <= e.upper)
    # The value named is a whole-turn shift of that joint in the solution least outside the
    # limits (the sum of the excesses, each joint at
    # its turn nearest to its interval), and no joint before it is at fault.
    lo, hi = robot.lower, robot.upper

    def excess(qs):
        turns = qs[:, None] + 2 * np.pi * np.arange(-2, 3)[None]
        out = np.maximum(np.maximum(lo[:, None] - turns, turns - hi[:, None]), 0.0)
        return out.min(axis=1)

    ex = np.array([excess(s) for s in every])
    best = np.argmin(ex.sum(axis=1))
    assert k == int(np.argmax(ex[best] > 0))
    assert abs(wrapped(e.value - every[best, k])) < 1e-9
    assert max(e.lower - e.value, e.value - e.upper) == pytest.approx(ex[best, k], abs=1e-9)


def test_the_only_solution_outside_the_limits_raises():
    arm = kd.models.planar2r().replace(joints=tuple(
        j.__class__(j.name, j.kind, j.origin, j.axis, j.point, lower=-0.3, upper=0.6)
        for j in kd.models.planar2r().joints))
    X = kd.fk(arm, [1.0, 0.2])  # a pose keeps one branch, and q1 = 1 is outside
    with pytest.raises(kd.JointLimitError, match="the only closed-form solution") as err:
        kd.ik_analytic(arm, X)
    assert err.value.joint == arm.joints[0].name
    assert err.value.value == pytest.approx(1.0, abs=1e-9)


def test_wraps_into_limits_by_whole_turns():
    robot = kd.models.load("puma560")  # joint 2 spans [-45, 225] degrees
    q = np.array([0.3, 3.5, -0.9, 0.5, 0.8, 0.4])
    sols = kd.ik_analytic(robot, kd.fk(robot, q))
    assert np.any(np.max(np.abs(sols - q), axis=1) < 1e-7)  # 3.5, not 3.5 - 2 pi
    assert np.all(sols >= robot.lower) and np.all(sols <= robot.upper)


# -- error paths ---------------------------------------------------------------------------

def test_no_closed_form_is_a_model_error():
    with pytest.raises(kd.ModelError, match="no closed-form"):
        kd.ik_analytic(kd.models.load("panda"), np.eye(4))
    with pytest.raises(kd.ModelError, match="prismatic"):
        kd.ik_analytic(kd.models.load("stanford"), np.eye(4))
    zero = kd.Robot.from_dh([(1.0, 0, 0, 0), (0.0, 0, 0, 0)])  # the tip on axis 2
    with pytest.raises(kd.ModelError, match="zero length"):
        kd.ik_analytic(zero, [0.5, 0.5])
    four = kd.Robot.from_dh([(1.0, 0, 0, 0)] * 4)
    with pytest.raises(kd.ModelError, match="kd.ik"):
        kd.ik_analytic(four, np.eye(4))


def test_bad_targets():
    robot = kd.models.load("puma560")
    X = kd.fk(robot, np.zeros(6))
    bad = X.copy()
    bad[0, 0] = np.nan
    with pytest.raises(kd.ShapeError, match=r"non-finite value nan at index \(0, 0\)"):
        kd.ik_analytic(robot, bad)
    skew = X.copy()
    skew[:3, :3] *= 1.1
    with pytest.raises(kd.ShapeError, match="rigid"):
        kd.ik_analytic(robot, skew)
    bottom = X.copy()
    bottom[3, 0] = 0.5
    with pytest.raises(kd.ShapeError, match="rigid"):
        kd.ik_analytic(robot, bottom)
    with pytest.raises(kd.ShapeError):
        kd.ik_analytic(robot, X[:3, 3])  # a six-axis arm needs a pose
    with pytest.raises(kd.ShapeError, match="one target"):
        kd.ik_analytic(robot, np.stack([X, X]))
    with pytest.raises(kd.ShapeError, match=r"non-finite value nan at index \(0,\)") as err:
        kd.ik_analytic(kd.models.planar2r(), [np.nan, 1.0])
    assert "expected shape finite values" not in str(err.value)
    with pytest.raises(kd.ShapeError, match="non-finite value inf"):
        kd.ik_analytic(kd.models.planar2r(), [0.5, 1.0, np.inf])
    with pytest.raises(kd.ShapeError):
        kd.ik_analytic(kd.models.planar2r(), "abc")
    # A 2-D target needs an arm moving in the base x-y plane (the same check as kd.ik).
    import dataclasses

    arm = kd.models.planar2r()
    j0 = arm.joints[0]
    tilted = arm.replace(joints=(dataclasses.replace(j0, origin=S.make_pose(S.rot_x(0.5))
                                                     @ j0.origin),) + arm.joints[1:])
    with pytest.raises(kd.ShapeError, match="planar arm moving in the base x-y plane"):
        kd.ik_analytic(tilted, [0.5, 0.5])
    with pytest.raises(kd.ShapeError, match="planar arm moving in the base x-y plane"):
        kd.ik(tilted, [0.5, 0.5])
    assert len(kd.ik_analytic(tilted, kd.fk(tilted, [0.3, 0.4])[:3, 3])) == 2


def test_pose_target_messages_shared_with_ik():
    """The same bad pose gets the same words from both solvers."""
    robot = kd.models.load("puma560")
    X = kd.fk(robot, np.zeros(6))
    bottom, skew, nan = X.copy(), X.copy(), X.copy()
    bottom[3, 0] = 0.5
    skew[:3, :3] *= 1.1
    nan[2, 3] = np.nan
    for bad in (bottom, skew, nan):
        with pytest.raises(kd.ShapeError) as a:
            kd.ik_analytic(robot, bad)
        with pytest.raises(kd.ShapeError) as b:
            kd.ik(robot, bad)
        assert str(a.value) == str(b.value)
    with pytest.raises(kd.ShapeError, match=r"last row \[0.5, 0.0, 0.0, 1.0\], not"):
        kd.ik_analytic(robot, bottom)
    with pytest.raises(kd.ShapeError, match=r"not orthonormal with det \+1"):
        kd.ik_analytic(robot, skew)
