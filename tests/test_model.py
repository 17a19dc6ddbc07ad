"""The Robot model: validation, DH construction, inertial parameters."""
import numpy as np
import pytest

import kinedyn as kd
from kinedyn.model import Joint, Link, Robot
from kinedyn.model.dh import DHRow, dh_transform


def _joint(**kw):
    args = dict(name="j", kind="revolute", origin=np.eye(4), axis=[0, 0, 1])
    args.update(kw)
    return Joint(**args)


def test_joint_axis_is_normalised_and_frozen():
    j = _joint(axis=[0, 0, 2.0])
    np.testing.assert_allclose(j.axis, [0, 0, 1])
    with pytest.raises(ValueError):
        j.axis[0] = 1.0
    with pytest.raises(Exception):
        j.name = "other"


@pytest.mark.parametrize("kw, fragment", [
    (dict(kind="spherical"), "unknown joint kind 'spherical'"),
    (dict(axis=[0, 0, 0]), "zero vector"),
    (dict(axis=[0, np.nan, 1]), "non-finite"),
    (dict(origin=np.eye(3)), "shape (4, 4)"),
    (dict(lower=1.0, upper=-1.0), "exceeds upper"),
    (dict(damping=-1.0), "damping must be >= 0"),
    (dict(lower="abc"), "not a number"),
])
def test_joint_errors_name_the_joint(kw, fragment):
    with pytest.raises(kd.ModelError, match="joint 'j'") as info:
        _joint(**kw)
    assert fragment in str(info.value)
    assert info.value.element == "j"


@pytest.mark.parametrize("mass, com, inertia, fragment", [
    (-1.0, [0, 0, 0], np.eye(3), "mass must be finite and >= 0"),
    (1.0, [0, 0, 0], [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]], "not symmetric"),
    (1.0, [0, 0, 0], np.diag([1.0, 1.0, -1.0]), "not positive semi-definite"),
    (1.0, [0, 0, 0], np.diag([1.0, 1.0, 3.0]), "triangle inequality"),
    (0.0, [0, 0, 0], np.eye(3), "massless link with non-zero inertia"),
    (1.0, [0, 0, np.inf], np.eye(3), "non-finite"),
])
def test_physically_impossible_inertia_is_a_model_error(mass, com, inertia, fragment):
    with pytest.raises(kd.ModelError, match="link 'L'") as info:
        Link("L", mass, com, inertia)
    assert fragment in str(info.value)


def test_robot_structure_errors():
    link = Link("a", 1.0, [0, 0, 0], np.eye(3) * 0.1)
    with pytest.raises(kd.ModelError, match="no moving joint"):
        Robot("r", (), ())
    with pytest.raises(kd.ModelError, match="2 joints but 1 links"):
        Robot("r", (_joint(name="a"), _joint(name="b")), (link,))
    with pytest.raises(kd.ModelError, match="duplicate joint name 'j'"):
        Robot("r", (_joint(), _joint()), (link, Link("b")))
    r = Robot("r", (_joint(),), (link,))
    with pytest.raises(kd.ModelError, match="no joint 'x'"):
        r.joint_index("x")
    assert r.joint_index("j") == 0


def test_inertial_parameters_round_trip(rng):
    arm = kd.models.planar3r()
    theta = arm.inertial_parameters()
    assert theta.shape == (30,)
    again = arm.with_inertial_parameters(theta)
    np.testing.assert_allclose(again.inertial_parameters(), theta, atol=1e-15)
    for a, b in zip(arm.links, again.links):
        np.testing.assert_allclose(a.com, b.com, atol=1e-15)
        np.testing.assert_allclose(a.inertia, b.inertia, atol=1e-14)
    # Parallel-axis theorem by hand for the first link: a rod of length 1 with COM at -0.5 x.
    m, l = 1.0, 1.0
    np.testing.assert_allclose(theta[:10], [m, -0.5, 0, 0, 0, 0, m * l**2 / 3, 0, 0,
                                             m * l**2 / 3], atol=1e-15)
    with pytest.raises(kd.ShapeError, match=r"expected shape \(30,\)"):
        arm.with_inertial_parameters(theta[:-1])
    bad = theta.copy()
    bad[9] = 100.0  # Izz far above Ixx + Iyy
    with pytest.raises(kd.ModelError, match="link 'link1'"):
        arm.with_inertial_parameters(bad)


def test_dh_transform_conventions():
    a, alpha, d, theta = 0.3, 0.4, 0.5, 0.6
    from kinedyn.spatial import make_pose, rot_x, rot_z

    def T(x=0.0, z=0.0):
        return make_pose(np.eye(3), [x, 0, z])

    std = make_pose(rot_z(theta)) @ T(z=d) @ T(x=a) @ make_pose(rot_x(alpha))
    mod = make_pose(rot_x(alpha)) @ T(x=a) @ make_pose(rot_z(theta)) @ T(z=d)
    np.testing.assert_allclose(dh_transform(a, alpha, d, theta, "standard"), std, atol=1e-15)
    np.testing.assert_allclose(dh_transform(a, alpha, d, theta, "modified"), mod, atol=1e-15)
    with pytest.raises(kd.ModelError, match="unknown DH convention 'craig'"):
        dh_transform(a, alpha, d, theta, "craig")


def test_from_dh_row_forms_and_errors():
    r = kd.Robot.from_dh([(1.0, 0, 0, 0), {"a": 0.5, "kind": "prismatic"},
                          DHRow(a=0.2, name="wrist")])
    assert r.kinds == ("revolute", "prismatic", "revolute")
    assert r.joint_names == ("joint1", "joint2", "wrist")
    with pytest.raises(kd.ModelError, match="unknown keys"):
        kd.Robot.from_dh([{"a": 1.0, "lenght": 2}])
    with pytest.raises(kd.ModelError, match="DH row 0: unknown joint kind 'helical'"):
        kd.Robot.from_dh([(1.0, 0, 0, 0, "helical")])
    with pytest.raises(kd.ModelError, match="no DH rows"):
        kd.Robot.from_dh([])
    with pytest.raises(kd.ModelError, match="DH row 0: expected"):
        kd.Robot.from_dh([42])
    with pytest.raises(kd.ModelError, match="unknown DH convention"):
        kd.Robot.from_dh([(1.0, 0, 0, 0)], convention="craig")
    with pytest.raises(kd.ModelError, match="DH row 1: alpha must be a finite real number"):
        kd.Robot.from_dh([(1.0, 0, 0, 0), (1.0, "x", 0, 0)])
    with pytest.raises(kd.ModelError, match="DH row 0: d must be a finite real number"):
        kd.Robot.from_dh([(1.0, 0, np.nan, 0)])
    # Any iterable of rows will do, a generator included.
    assert kd.Robot.from_dh((1.0, 0, 0, 0) for _ in range(3)).n == 3


def test_unknown_model_lists_the_names():
    with pytest.raises(kd.ModelError, match="planar2r"):
        kd.models.load("nonexistent")
    with pytest.raises(kd.ModelError, match="unknown model"):
        kd.models.load(["ur5"])
    with pytest.raises(kd.ModelError, match="model 'ur5': .*unexpected keyword"):
        kd.models.load("ur5", foo=1)


def test_joint_limit_error_carries_values():
    e = kd.JointLimitError("elbow", 3.5, -3.0, 3.0)
    assert (e.joint, e.value, e.lower, e.upper) == ("elbow", 3.5, -3.0, 3.0)
    assert "joint 'elbow': value 3.5 outside its limits [-3, 3]" == str(e)
    assert str(kd.JointLimitError("elbow", 3.5, -3, 3, message="custom")) == "custom"
    assert isinstance(e, kd.KinedynError) and isinstance(e, ValueError)


def test_symbolic_robot_refuses_numeric_algorithms():
    arm = kd.models.planar2r(symbolic=True)
    assert arm.is_symbolic
    with pytest.raises(kd.ModelError, match="symbolic parameters"):
        kd.fk(arm, [0.0, 0.0])
