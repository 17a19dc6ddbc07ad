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


# -- issue 9: wrist singularities, singular rows, turns, ordering, batches -------------------

from kinedyn.kinematics.closed_form_ik import AnalyticIKResult, ik_analytic  # noqa: E402

WRIST_Q5 = (0.0, 1e-12, -1e-12, 1e-9, -1e-9, 1e-8, -1e-8)
ACCEPT = 1e-9


def _arm(name):
    """The built-ins by name; ``urdf:ur3`` etc. the example-robot-data UR files to tool0."""
    if name.startswith("urdf:"):
        from conftest import erd_urdf

        return kd.Robot.from_urdf(erd_urdf(f"ur_description/urdf/{name[5:]}_robot.urdf"),
                                  tip="tool0")
    return kd.models.load(name)


def _wrist_poses(robot, n_poses, seed):
    """``n_poses`` configurations within the limits (and [-pi, pi]), 6 in 7 of them with q5
    at or within 1e-8 of the wrist singularity q5 = 0, the rest generic."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi),
                    (n_poses, robot.n))
    pick = rng.integers(0, len(WRIST_Q5) + 1, n_poses)
    at = pick < len(WRIST_Q5)
    q[at, 4] = np.array(WRIST_Q5)[pick[at]]
    return q


def _pose_errors(robot, Q, X):
    e = S.pose_error(kd.fk(robot, Q), X)
    return np.linalg.norm(e[..., :3], axis=-1), np.linalg.norm(e[..., 3:], axis=-1)


def test_issue9_ur5_pose_at_the_wrist_singularity():
    r = kd.models.load("ur5")
    q = np.array([-2.28, -0.69, -0.01, -1.35, 0.0, 0.64])
    X = kd.fk(r, q)
    sols = kd.ik_analytic(r, X, respect_limits=False)  # raised UnreachableError (0.0319 m)
    assert_reproduces(r, sols, X)
    res = ik_analytic(r, X, respect_limits=False, full=True, near=q)
    assert isinstance(res, AnalyticIKResult)
    assert contains(res.q, q, 1e-9)  # the continuum's point with q's q6 is q itself
    i = int(np.argmin(np.max(np.abs(wrapped(res.q - q)), axis=1)))
    assert i == 0 and res.singular[i]
    assert res.free[i].tolist() == [False, True, True, True, False, True]


@pytest.mark.parametrize("name", ["ur5", "urdf:ur3", "urdf:ur10", "urdf:ur5", "puma560"])
def test_wrist_singularity_sweep(name):
    """2000 poses at or within 1e-8 of the wrist singularity (and generic ones), one batched
    call: every pose gets its solutions exact to 1e-9, the configuration is among them (at a
    singular row: the continuum's point that ``near`` picks), the singular rows are marked."""
    robot = _arm(name)
    q = _wrist_poses(robot, 2000, seed=9)
    X = kd.fk(robot, q)
    res = ik_analytic(robot, X, respect_limits=False, full=True, near=q)
    assert res.q.shape[:1] == (2000,) and res.q.shape[-1] == 6
    assert np.all(res.count >= 1) and np.all(np.isnan(res.distance))
    assert np.all(res.valid.sum(axis=1) == res.count)
    assert np.all(np.isnan(res.q[~res.valid]))
    Qv, idx = res.q[res.valid], np.nonzero(res.valid)[0]
    pe, ae = _pose_errors(robot, Qv, X[idx])
    assert pe.max() <= ACCEPT and ae.max() <= ACCEPT
    # The row that is q, and whether it is singular: exactly when sin(q5) < 1e-10.
    d = np.where(res.valid, np.max(np.abs(wrapped(res.q - q[:, None])), axis=-1), np.inf)
    best = np.argmin(d, axis=1)
    dmin = d[np.arange(len(q)), best]
    near_sing = np.abs(np.sin(q[:, 4])) < 1e-7
    assert np.all(dmin[~near_sing] < 1e-6), np.sort(dmin[~near_sing])[-3:]
    # Regular rows next to the singularity are exact in the pose, but the joints that would
    # be free at it are ill-conditioned: a pose error e moves them by ~e / sin(q5) along the
    # direction of the continuum. The well-conditioned coordinates must match.
    rows = res.q[np.arange(len(q)), best]
    diff = wrapped(rows - q)
    if name == "puma560":  # the continuum: q4 - t, q6 + t (axes 4 and 6 aligned at q5 = 0)
        fixed = np.column_stack([diff[:, [0, 1, 2, 4]], wrapped(diff[:, 3] + diff[:, 5])])
        assert np.max(np.abs(fixed[near_sing])) < 1e-6
    else:  # a planar 4R: q6 free, q2-q4 following, amplified by 1 / sin(q3) (the triangle)
        s5, s3 = np.abs(np.sin(q[:, 4])), np.maximum(np.abs(np.sin(q[:, 2])), 1e-6)
        bound = 1e-6 + 1e-13 / (np.maximum(s5, 1e-300) * s3)
        assert np.all(dmin[near_sing] < bound[near_sing])
        assert np.max(np.abs(diff[near_sing][:, [0, 4]])) < 1e-6
    singular_pose = np.abs(np.sin(q[:, 4])) < 1e-10
    assert singular_pose.sum() > 400
    np.testing.assert_array_equal(res.singular[np.arange(len(q)), best], singular_pose)
    # With near = q the free joint is q's: the row is q itself, not just on its continuum.
    assert np.all(dmin[singular_pose] < 1e-9)
    # The free joints of a singular row, by structure.
    free = ([False, True, True, True, False, True] if name != "puma560"
            else [False, False, False, True, False, True])
    assert np.all(res.free[res.singular] == free)
    assert not np.any(res.free[~res.singular])
    # Nearest first.
    assert np.all(best == 0)
    # Batched = one target at a time.
    for k in (0, 1, 2, 3, 1999):
        one = ik_analytic(robot, X[k], respect_limits=False, full=True, near=q[k])
        np.testing.assert_array_equal(one.q, res.q[k, :res.count[k]])
        np.testing.assert_array_equal(one.singular, res.singular[k, :res.count[k]])


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_singular_representative_is_deterministic(name):
    """Without ``near`` a singular row has the free joint at 0 (q4 for the spherical wrist,
    q6 for the UR when 0 is on the reachable arc), whatever the pose's own value."""
    robot = kd.models.load(name)
    q = np.array([0.3, -0.9, 0.6, 0.5, 0.0, -0.4]) if name == "ur5" else \
        np.array([0.3, 0.6, -0.9, 0.5, 0.0, -0.4])
    X = kd.fk(robot, q)
    res = ik_analytic(robot, X, respect_limits=False, full=True)
    j = 3 if name == "puma560" else 5
    rows = res.q[res.singular]
    assert len(rows) >= 1
    np.testing.assert_allclose(rows[:, j], 0.0, atol=1e-12)
    assert_reproduces(robot, res.q, X)
    # Along the continuum: puma's q4 + s q6 is fixed (s = +-1, the axes' alignment).
    if name == "puma560":
        s = -1.0 if q[3] + q[5] - (rows[0, 3] + rows[0, 5]) > 1e-3 else 1.0
        for t in (-1.0, 0.4, 2.5):
            moved = rows[0].copy()
            moved[3] += t
            moved[5] -= s * t
            e = S.pose_error(kd.fk(robot, moved), X)
            assert np.linalg.norm(e) < 1e-9


def test_puma560_at_q5_zero_has_seven_rows():
    """One arm branch is at the singularity: its two wrist flips are one continuum (one
    singular row); the other three arm branches have q5 != 0, two wrist flips each."""
    robot = kd.models.load("puma560")
    q = np.array([0.3, 0.6, -0.9, 0.5, 0.0, -0.4])
    res = ik_analytic(robot, kd.fk(robot, q), respect_limits=False, full=True)
    assert len(res) == 7 and res.singular.sum() == 1
    assert np.all(np.abs(np.sin(res.q[~res.singular, 4])) > 1e-3)
    assert "1 of them singular" in res.message


def test_planar_folded_is_singular():
    arm = kd.models.planar2r(l1=0.8, l2=0.8)
    res = ik_analytic(arm, [0.0, 0.0], full=True)
    assert res.singular.tolist() == [True] and res.free.tolist() == [[True, False]]
    res = ik_analytic(arm, [0.0, 0.0], full=True, near=[1.2, 0.0])
    np.testing.assert_allclose(res.q, [[1.2, -np.pi]], atol=1e-12)  # q1 from near
    regular = ik_analytic(arm, [1.0, 0.3], full=True)
    assert not regular.singular.any() and not regular.free.any()
    arm3 = kd.models.load("planar3r")
    res = ik_analytic(arm3, kd.fk(arm3, [0.7, np.pi, 0.4]), full=True)
    assert res.singular.tolist() == [True] and res.free.tolist() == [[True, False, True]]


def test_all_turns_and_near_on_ur5():
    robot = kd.models.load("ur5")  # every joint +-2 pi: two turns of each angle
    q = np.array([0.4, -1.2, 1.1, -0.6, 0.9, 2.0])
    X = kd.fk(robot, q)
    base = ik_analytic(robot, X, full=True)
    assert base.multi_turn.all() and "all_turns=True" in base.message
    assert len(base) == 8
    every = ik_analytic(robot, X, full=True, all_turns=True)
    lo, hi = robot.lower, robot.upper
    assert np.all(every.q >= lo) and np.all(every.q <= hi)
    per_row = [np.prod([len(np.arange(np.ceil((lo[j] - v) / (2 * np.pi)),
                                      np.floor((hi[j] - v) / (2 * np.pi)) + 1))
                        for j, v in enumerate(r)]) for r in base.q]
    assert len(every) == sum(per_row) == 8 * 64
    # Each is a whole-turn shift of a base row, and all are distinct.
    assert np.all(np.min(np.max(np.abs(wrapped(every.q[:, None] - base.q[None])), axis=-1),
                         axis=1) < 1e-12)
    assert len(np.unique(np.round(every.q, 9), axis=0)) == len(every)
    assert_reproduces(robot, every.q[::37], X)
    # near: nearest first, at near's turns.
    cur = q.copy()
    cur[0] -= 2 * np.pi
    cur[5] -= 2 * np.pi
    ordered = ik_analytic(robot, X, near=cur)
    np.testing.assert_allclose(ordered[0], cur, atol=1e-9)
    dist = np.linalg.norm(wrapped(ordered - cur), axis=1)
    assert np.all(np.diff(dist) >= -1e-12)
    turns = ik_analytic(robot, X, all_turns=True, near=cur)
    np.testing.assert_allclose(turns[0], cur, atol=1e-9)
    dw = np.round(np.linalg.norm(wrapped(turns - cur), axis=1), 9)
    assert np.all(np.diff(dw) >= 0)
    # puma560: only q6 ([-266, 266] degrees) spans more than a turn.
    puma = kd.models.load("puma560")
    assert ik_analytic(puma, kd.fk(puma, q), full=True, respect_limits=False) \
        .multi_turn.tolist() == [False] * 5 + [True]


def test_batch_limits_unreachable_and_messages():
    robot = kd.models.load("puma560")
    q_ok = np.array([0.3, 0.6, -0.9, 0.5, 0.8, -0.4])
    q_out = np.array([0.861, -1.446, -2.884, -3.038, 1.968, 2.593])  # all 8 outside limits
    far = S.make_pose(np.eye(3), [3.0, 0.0, 0.5])
    core = S.make_pose(np.eye(3), [0.05, 0.0, 0.6])
    T = np.stack([kd.fk(robot, q_ok), kd.fk(robot, q_out), far, core]).reshape(2, 2, 4, 4)
    res = ik_analytic(robot, T, full=True)
    assert res.count.shape == (2, 2) and res.q.shape[:2] == (2, 2)
    assert res.count[0, 0] >= 1 and res.count.ravel()[1:].tolist() == [0, 0, 0]
    assert np.all(res.q[res.valid] >= robot.lower) and np.all(res.q[res.valid] <= robot.upper)
    np.testing.assert_allclose(res.q[0, 0, :res.count[0, 0]], kd.ik_analytic(robot, T[0, 0]))
    assert np.isnan(res.distance[0, 0]) and np.isnan(res.distance[0, 1])
    assert res.distance[1, 0] > 1.0
    assert res.distance[1, 1] == pytest.approx(0.1, abs=1e-3)
    assert "violate joint limits" in res.message[0, 1]
    assert "beyond the reach" in res.message[1, 0] and "cylinder" in res.message[1, 1]
    every = ik_analytic(robot, T, full=True, respect_limits=False)
    assert every.count.ravel().tolist()[:2] == [8, 8]
    # The UR's unreachable pose names its distance too.
    ur = kd.models.load("ur5")
    with pytest.raises(kd.UnreachableError) as err:
        kd.ik_analytic(ur, S.make_pose(np.eye(3), [2.0, 0.3, 0.4]))
    assert err.value.distance > 0.5


def test_issue9_error_paths():
    robot = kd.models.load("ur5")
    X = kd.fk(robot, np.zeros(6))
    with pytest.raises(kd.ShapeError, match="unless full=True"):
        kd.ik_analytic(robot, np.stack([X, X]))
    with pytest.raises(kd.ShapeError, match="target"):
        ik_analytic(robot, np.zeros((2, 3, 3)), full=True)
    bad = np.stack([X, X, X])
    bad[2, 3, 0] = 0.2
    with pytest.raises(kd.ShapeError, match=r"target \(2,\) has last row"):
        ik_analytic(robot, bad, full=True)
    bad = np.stack([X, X])
    bad[1, 0, 2] = np.nan
    with pytest.raises(kd.ShapeError, match="non-finite"):
        ik_analytic(robot, bad, full=True)
    skew = X.copy()
    skew[:3, :3] *= 1.01
    with pytest.raises(kd.ShapeError, match="rigid"):
        ik_analytic(robot, skew[None], full=True)
    with pytest.raises(kd.ShapeError, match="near"):
        kd.ik_analytic(robot, X, near=np.zeros(5))
    with pytest.raises(kd.ShapeError, match="near"):
        kd.ik_analytic(robot, X, near=[0.0, 0, 0, np.nan, 0, 0])
    with pytest.raises(kd.ShapeError, match="near"):
        ik_analytic(robot, np.stack([X, X]), full=True, near=np.zeros((3, 6)))
    with pytest.raises(kd.ArgumentError, match="all_turns"):
        kd.ik_analytic(robot, X, all_turns="yes")
    with pytest.raises(kd.ArgumentError, match="full"):
        kd.ik_analytic(robot, X, full=1)
    with pytest.raises(kd.ModelError, match="no closed-form"):
        ik_analytic(kd.models.load("panda"), X[None], full=True)


def test_batches_equal_single_calls_planar_and_turns(rng):
    arm = kd.models.planar2r(l1=1.0, l2=0.7)
    P = rng.uniform(-1.2, 1.2, (3, 5, 2))
    P[0, 0] = [3.0, 0.0]  # out of reach
    res = ik_analytic(arm, P, full=True)
    assert res.q.shape[:2] == (3, 5) and res.count[0, 0] == 0
    assert res.distance[0, 0] == pytest.approx(3.0 - 1.7, abs=1e-12)
    assert "outside the workspace" in res.message[0, 0]
    for i, j in np.ndindex(3, 5):
        if (i, j) == (0, 0):
            continue
        try:
            one = kd.ik_analytic(arm, P[i, j])
        except kd.UnreachableError:
            assert res.count[i, j] == 0 and res.distance[i, j] > 0
            continue
        np.testing.assert_array_equal(res.q[i, j, :res.count[i, j]], one)
    # all_turns over a batch: padded to the longest, the same rows as one at a time.
    ur = kd.models.load("ur5")
    q = rng.uniform(-np.pi, np.pi, (3, 6))
    X = kd.fk(ur, q)
    batch = ik_analytic(ur, X, full=True, all_turns=True, near=q)
    for k in range(3):
        one = ik_analytic(ur, X[k], all_turns=True, near=q[k])
        np.testing.assert_allclose(batch.q[k, :batch.count[k]], one, atol=0)
        assert np.all(np.isnan(batch.q[k, batch.count[k]:]))
        np.testing.assert_allclose(one[0], q[k], atol=1e-9)  # nearest first: q itself


def test_unlimited_joints_keep_one_turn():
    arm = kd.models.planar2r()  # no limits: every whole turn is equivalent, none listed
    res = ik_analytic(arm, [1.0, 1.0], full=True, all_turns=True)
    np.testing.assert_array_equal(res.q, kd.ik_analytic(arm, [1.0, 1.0]))
    assert res.multi_turn.all() and "have no limits" in res.message
    near = ik_analytic(arm, [1.0, 1.0], near=[2 * np.pi, 0.1])  # nearest turn of near
    np.testing.assert_allclose(near[0], [2 * np.pi, np.pi / 2], atol=1e-12)


# -- the kernel layer: batches shared among threads ---------------------------------------------

def _mixed_batch(robot, rng, B):
    """``B`` pose targets, most reachable, some out of reach, some at the wrist singularity,
    and a ``near`` per target."""
    q = rng.uniform(-np.pi, np.pi, (B, robot.n))
    q[::7, 4] = 0.0
    X = kd.fk(robot, q)
    X[::11, :3, 3] *= 5.0  # out of reach
    return X, q + rng.normal(0.0, 0.3, q.shape)


def test_batch_split_among_threads_equals_one_thread(rng, monkeypatch):
    """The rows of a batch go to ``solve_rows`` in slices, one per thread: the slices (and
    the per-row ``near`` indexed across them) give the same result, bit for bit, as one
    slice over everything."""
    import sys

    M = sys.modules["kinedyn.kinematics.closed_form_ik"]
    robot = kd.models.load("ur5")
    B = 5 * M.MIN_ROWS + 3
    X, near = _mixed_batch(robot, rng, B)
    results = []
    for threads in ("1", "4"):
        monkeypatch.setenv("KINEDYN_NUM_THREADS", threads)
        results.append((ik_analytic(robot, X, full=True, near=near),
                        ik_analytic(robot, X, full=True, respect_limits=False)))
    for one, split in zip(*results):
        for f in ("q", "singular", "free", "valid", "count", "distance"):
            np.testing.assert_array_equal(getattr(split, f), getattr(one, f), err_msg=f)
    res = results[1][1]
    assert np.all(res.count[::11] == 0) and np.all(res.distance[::11] > 0)
    assert res.singular[::7][res.count[::7] > 0].any()
    assert (res.count > 0).sum() > B // 2


def test_concurrent_batches_from_user_threads(rng):
    """Batched calls from several user threads at once (no numba parallel region: nothing
    to abort under any threading layer) give each thread its own right answer."""
    import threading

    robot = kd.models.load("puma560")
    batches = [_mixed_batch(robot, rng, 150) for _ in range(4)]
    expected = [ik_analytic(robot, X, full=True, near=near).q for X, near in batches]
    got = [None] * len(batches)
    errors = []

    def work(k):
        try:
            for _ in range(3):
                got[k] = ik_analytic(robot, batches[k][0], full=True, near=batches[k][1]).q
        except Exception as exc:  # pragma: no cover (reported below)
            errors.append(exc)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(len(batches))]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors
    for g, e in zip(got, expected):
        np.testing.assert_array_equal(g, e)


def test_bad_options_are_reported_before_the_target():
    """A bad option is an ArgumentError naming it whatever the target; ``near`` is an array
    argument, so a non-numeric one is a ShapeError naming it."""
    robot = kd.models.load("ur5")
    X = kd.fk(robot, np.zeros(6))
    with pytest.raises(kd.ArgumentError, match="full") as err:
        ik_analytic(robot, np.stack([X, X]), full=0)  # not "one target unless full=True"
    assert err.value.name == "full" and err.value.value == 0
    with pytest.raises(kd.ArgumentError, match="respect_limits"):
        kd.ik_analytic(robot, np.zeros((3, 3)), respect_limits="no")
    with pytest.raises(kd.ArgumentError, match="all_turns"):
        kd.ik_analytic(robot, X, all_turns=None)
    with pytest.raises(kd.ShapeError, match="near.*not a real numeric array"):
        kd.ik_analytic(robot, X, near="zeros")
    with pytest.raises(kd.ShapeError, match="near"):
        kd.ik_analytic(robot, X, near=[True] * 6)


@pytest.mark.parametrize("name", ["puma560", "ur5"])
def test_one_pose_fast_path_equals_the_general_path(name):
    """One pose with the defaults runs the batch's kernel on one row, packing and checking
    the pose there (flag F_PACK): the same rows, bit for bit, as the general path, and the
    same errors for a bad pose."""
    robot = kd.models.load(name)
    rng = np.random.default_rng(7)
    lo, hi = np.maximum(robot.lower, -np.pi), np.minimum(robot.upper, np.pi)
    for q in rng.uniform(lo, hi, (20, robot.n)):
        X = kd.fk(robot, q)
        for limits in (False, True):
            try:
                fast = ik_analytic(robot, X, respect_limits=limits)
            except kd.KinedynError as exc:
                with pytest.raises(type(exc)):
                    ik_analytic(robot, X.tolist(), respect_limits=limits)
                continue
            slow = ik_analytic(robot, X.tolist(), respect_limits=limits)  # a list: general
            np.testing.assert_array_equal(fast, slow)
    X = kd.fk(robot, np.zeros(robot.n))
    bad_rotation, nan, bad_row = X.copy(), X.copy(), X.copy()
    bad_rotation[:3, :3] *= 1.01
    nan[0, 3] = np.nan
    bad_row[3, 0] = 0.5
    for B in (bad_rotation, nan, bad_row):
        with pytest.raises(kd.ShapeError) as fast_err:
            ik_analytic(robot, B)
        with pytest.raises(kd.ShapeError) as slow_err:
            ik_analytic(robot, B.tolist())
        assert str(fast_err.value) == str(slow_err.value)
