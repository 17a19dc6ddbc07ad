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


# -- issue 9 ---------------------------------------------------------------------------------
from decimal import Decimal  # noqa: E402
from fractions import Fraction  # noqa: E402

import sympy as sp  # noqa: E402

from kinedyn.model import MAX_LENGTH  # noqa: E402
from kinedyn.models import as_robot  # noqa: E402


@pytest.mark.parametrize("alpha, a, d", [
    (sp.pi / 2, Fraction(1, 2), Decimal("0.3")),
    (-sp.pi / 2, sp.Rational(1, 2), sp.Float(0.3)),
    (sp.pi / 3, sp.Integer(1) / 2, 0.3),
])
def test_from_dh_takes_sympy_numbers_fraction_decimal(alpha, a, d):
    r = Robot.from_dh([dict(a=a, alpha=alpha, d=d), dict(a=1.0, theta=sp.pi / 6)])
    ref = Robot.from_dh([dict(a=0.5, alpha=float(alpha), d=0.3), dict(a=1.0, theta=np.pi / 6)])
    assert not r.is_symbolic
    assert all(type(v) is float for j in r.joints for v in j.dh[:4])
    q = np.array([[0.3, -1.1], [2.0, 0.4]])
    np.testing.assert_allclose(kd.fk(r, q), kd.fk(ref, q), atol=1e-15)


def test_symbolic_dh_robot_keeps_exact_numbers():
    l1 = sp.Symbol("l1", positive=True)
    r = Robot.from_dh([dict(a=l1, alpha=-sp.pi / 2, d=Fraction(1, 3)),
                       dict(a=Decimal("0.25"), alpha=sp.pi / 2)])
    assert r.is_symbolic
    a, alpha, d, theta, _ = r.joints[0].dh
    assert (a, alpha, d) == (l1, -sp.pi / 2, sp.Rational(1, 3))
    assert r.joints[1].dh[0] == sp.Rational(1, 4) and r.joints[1].dh[1] == sp.pi / 2
    # exact transform: cos(-pi/2) is 0, not 6e-17
    T = dh_transform(*r.joints[0].dh[:4])
    assert T[1, 1] == 0 and T[2, 1] == -1 and T[2, 3] == sp.Rational(1, 3)
    # a symbolic derivation runs and, with l1 = 0.5, equals the numeric robot's dynamics
    dyn = kd.symbolic.derive(r.replace(links=(Link("link1", 1.0, (0.1, 0, 0), np.eye(3)),
                                              Link("link2", 2.0, (0, 0.2, 0), np.eye(3)))))
    num = Robot.from_dh([dict(a=0.5, alpha=-np.pi / 2, d=1 / 3, mass=1.0, com=(0.1, 0, 0),
                              inertia=np.eye(3)),
                         dict(a=0.25, alpha=np.pi / 2, mass=2.0, com=(0, 0.2, 0),
                              inertia=np.eye(3))])
    q = [0.4, -0.7]
    subs = dict(zip(dyn.q, q)) | {l1: 0.5}
    np.testing.assert_allclose(np.array(dyn.M.subs(subs).evalf(), dtype=float),
                               kd.mass_matrix(num, q), atol=1e-12)
    np.testing.assert_allclose(np.array(dyn.g.subs(subs).evalf(), dtype=float).ravel(),
                               kd.gravity_vector(num, q), atol=1e-12)


@pytest.mark.parametrize("value", ["0.5", None, True, 1j, [1.0]])
def test_from_dh_non_numbers_are_model_errors(value):
    with pytest.raises(kd.ModelError, match="DH row 0: alpha must be a finite real number"):
        Robot.from_dh([dict(a=1.0, alpha=value)])


@pytest.mark.parametrize("bad, what", [
    (np.diag([2.0, 2.0, 2.0, 1.0]), "rotation part"),
    (np.vstack([np.eye(4)[:3], [[0.1, 0, 0, 1]]]), "last row"),
    (np.vstack([np.eye(4)[:3], [[0, 0, 0, 2]]]), "last row"),
    (np.diag([1.0, 1.0, -1.0, 1.0]), "det"),  # a reflection is no rigid motion
])
def test_non_rigid_origin_and_tool_are_model_errors(bad, what):
    with pytest.raises(kd.ModelError, match=f"joint 'j': origin is not a rigid transform.*{what}"):
        Joint("j", "revolute", bad, [0, 0, 1])
    with pytest.raises(kd.ModelError, match=f"robot 'r': tool is not a rigid transform.*{what}"):
        Robot("r", (Joint("j", "revolute", np.eye(4), [0, 0, 1]),), (Link("l"),), tool=bad)
    with pytest.raises(kd.ModelError, match="tool is not a rigid transform"):
        Robot.from_dh([(1.0, 0, 0, 0)], tool=bad)


def test_rigid_check_passes_printed_rotations():
    # a URDF's rpy="1.570796325" is a rotation, merely not the intended one
    from kinedyn.spatial import make_pose, rpy_to_matrix

    Joint("j", "revolute", make_pose(rpy_to_matrix(np.array([1.570796325, 0, 0]))), [0, 0, 1])


@pytest.mark.parametrize("com", [(1e200, 0, 0), (0, 0, 2 * MAX_LENGTH)])
def test_absurd_centre_of_mass_is_a_model_error(com):
    with pytest.raises(kd.ModelError, match="link 'l': com .* more than 1e\\+06 m"):
        Link("l", 1.0, com)
    # just inside the bound, the dynamics stay finite
    r = Robot("r", (Joint("j", "revolute", np.eye(4), [0, 0, 1]),),
              (Link("l", 1.0, (MAX_LENGTH, 0, 0)),), gravity=(0, -9.81, 0))
    assert np.all(np.isfinite(kd.rnea(r, [0.3], [1.0], [0.5])))


def test_absurd_offsets_and_masses_are_model_errors():
    far = np.eye(4)
    far[0, 3] = 1e200
    with pytest.raises(kd.ModelError, match="origin translation .* more than 1e\\+06 m"):
        Joint("j", "revolute", far, [0, 0, 1])
    with pytest.raises(kd.ModelError, match="point .* more than"):
        Joint("j", "revolute", np.eye(4), [0, 0, 1], point=(0, 1e9, 0))
    with pytest.raises(kd.ModelError, match="inertial parameters .* out of range"):
        Link("l", 1e300, (1e5, 0, 0))


class _NotARobot:
    pass


@pytest.mark.parametrize("given, text", [
    (None, "given NoneType: None"),
    (np.zeros(6), "given ndarray: array"),
    (_NotARobot(), "given _NotARobot"),
    (42, "given int: 42"),
])
def test_as_robot_says_what_was_given(given, text):
    with pytest.raises(kd.ArgumentError, match="robot: expected a kinedyn.Robot or a built-in "
                                               f"model name .*{text}") as info:
        as_robot(given)
    assert info.value.name == "robot" and info.value.value is given


def test_as_robot_loads_names_and_passes_robots():
    r = kd.models.load("planar3r")
    assert as_robot(r) is r
    assert as_robot("puma560").name == "puma560"
    with pytest.raises(kd.ArgumentError, match="unknown built-in model 'puma'; nearest: "
                                               "puma560"):
        as_robot("puma")


def test_limit_violations():
    r = kd.models.load("puma560")
    assert r.limit_violations(np.zeros(6)) == []
    q = np.deg2rad([[0, 45, 180, 0, 45, 0], [0, 0, 0, 0, 0, 300]])
    out = r.limit_violations(q)
    assert [(name, round(np.rad2deg(v))) for name, v, _, _ in out] == [("q3", 180), ("q6", 300)]
    name, v, lo, hi = out[0]
    assert (lo, hi) == (r.joints[2].lower, r.joints[2].upper)
    assert r.limit_violations(np.zeros((2, 3, 6))) == []
    assert r.limit_violations([np.nan, 0, 0, 0, 0, 0])[0][0] == "q1"
    with pytest.raises(kd.ShapeError, match="q: expected shape \\(..., 6\\), given \\(5,\\)"):
        r.limit_violations(np.zeros(5))
    # continuous joints never violate
    assert kd.models.load("planar2r").limit_violations([1e3, -1e3]) == []


def test_payload_gravity_torque_is_jacobian_transpose_of_its_weight():
    for name in ("puma560", "ur5", "panda", "planar3r"):
        r = kd.models.load(name)
        m, c = 2.5, np.array([0.01, -0.02, 0.05])
        loaded = r.with_payload(m, c)
        q = np.random.default_rng(3).uniform(-1, 1, (4, r.n))
        for qi in q:
            X = kd.fk(r, qi)
            # the payload's position moves with the tip: J_v of a point c in the tip frame
            p_c = X[:3, :3] @ c
            J = kd.jacobian(r, qi)
            J_c = J[:3] - np.cross(p_c, J[3:].T).T  # v_c = v_E + w x p_c
            tau = kd.gravity_vector(loaded, qi) - kd.gravity_vector(r, qi)
            np.testing.assert_allclose(tau, -J_c.T @ (m * np.asarray(r.gravity)), atol=1e-10)
    assert loaded.lumped[-1] == ("payload", loaded.links[-1].name)
    assert loaded.links[-1].mass == pytest.approx(r.links[-1].mass + m)


def test_payload_with_inertia_adds_its_rotational_inertia():
    r = kd.models.load("planar2r")
    disc = np.diag([0.15, 0.15, 0.3])  # about its com, tip axes; the arm turns about z
    q = [0.2, 0.5]
    point = kd.mass_matrix(r.with_payload(1.0, (0.1, 0, 0)), q)
    solid = kd.mass_matrix(r.with_payload(1.0, (0.1, 0, 0), disc), q)
    np.testing.assert_allclose(solid - point, 0.3 * np.ones((2, 2)), atol=1e-12)


@pytest.mark.parametrize("mass, com, inertia, match", [
    (0.0, (0, 0, 0), None, "mass must be finite and > 0"),
    (-1.0, (0, 0, 0), None, "mass must be finite and > 0"),
    ("2", (0, 0, 0), None, "mass is not a number"),
    (1.0, (0, 0), None, "com must have shape \\(3,\\)"),
    (1.0, (0, 0, 0), np.diag([1.0, 1.0, 5.0]), "triangle"),
    (1.0, (np.nan, 0, 0), None, "non-finite"),
])
def test_bad_payloads_are_model_errors(mass, com, inertia, match):
    with pytest.raises(kd.ModelError, match=match):
        kd.models.load("ur5").with_payload(mass, com, inertia)


def test_printout_of_a_urdf_robot_shows_frames_origins_axes_and_masses():
    xml = ('<robot name="p"><link name="base"/><link name="arm"><inertial><mass value="2"/>'
           '<inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/></inertial></link>'
           '<joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>'
           '<origin xyz="0 0 0.5" rpy="0 0.25 0"/><axis xyz="0 1 0"/>'
           '<limit lower="-1" upper="2" effort="1" velocity="1"/></joint></robot>')
    r = Robot.from_urdf(xml)
    text = str(r)
    assert text.splitlines()[0] == "Robot 'p': 1 joints (R)"
    assert "base 'base', tip 'arm'" in text
    row = [line for line in text.splitlines() if line.strip().startswith("hinge")][0].split()
    assert row[:2] == ["hinge", "revolute"]
    assert "(0, 0, 0.5)" in " ".join(row) and "(0, 0.25, 0)" in " ".join(row)
    assert "(0, 1, 0)" in " ".join(row) and "[-1, 2] rad" in " ".join(row)
    assert row[-2:] == ["arm", "2"]
    assert repr(r) == text
    html = r._repr_html_()
    assert html.startswith("<table>") and "<td>hinge</td>" in html and "tip &#x27;arm&#x27;" in html


def test_dh_rows_round_trip_and_model_has_no_import_cycle():
    r = kd.models.load("stanford")
    again = Robot.from_dh(r.dh_rows, r.dh_convention, tool=r.tool)
    q = np.random.default_rng(1).uniform(-1, 1, (3, 6))
    np.testing.assert_allclose(kd.fk(again, q), kd.fk(r, q), atol=1e-15)
    np.testing.assert_allclose(kd.mass_matrix(again, q), kd.mass_matrix(r, q), atol=1e-12)
    assert Robot.from_urdf(
        '<robot name="x"><link name="a"/><link name="b"/><joint name="j" type="continuous">'
        '<parent link="a"/><child link="b"/></joint></robot>').dh_rows is None
    # module-level imports inside kinedyn.model form no cycle
    import ast
    from pathlib import Path

    pkg = Path(kd.model.__file__).parent
    deps = {}
    for f in pkg.glob("*.py"):
        mod = f"kinedyn.model.{f.stem}" if f.stem != "__init__" else "kinedyn.model"
        tree = ast.parse(f.read_text())
        deps[mod] = {n.module for n in tree.body if isinstance(n, ast.ImportFrom)
                     and n.module and n.module.startswith("kinedyn.model.")}
    seen, done = set(), set()

    def visit(m, stack):
        assert m not in stack, f"import cycle {stack + [m]}"
        if m in done:
            return
        for d in deps.get(m, ()):
            visit(d, stack + [m])
        done.add(m)

    for m in deps:
        visit(m, [])
    assert "kinedyn.model.robot" not in deps["kinedyn.model.dh"] or \
        "kinedyn.model.dh" not in deps["kinedyn.model.robot"]
    assert deps["kinedyn.model._build"] == set()


def test_public_signatures_are_typed():
    import inspect

    for fn in (Robot.with_payload, Robot.limit_violations, as_robot, kd.model.robot_from_dh,
               kd.model.robot_from_urdf, dh_transform):
        sig = inspect.signature(fn)
        assert sig.return_annotation is not inspect.Signature.empty, fn
        for p in sig.parameters.values():
            if p.name not in ("self", "cls"):
                assert p.annotation is not inspect.Parameter.empty, (fn, p.name)


def test_no_raw_type_error_from_any_dh_field():
    junk = [None, "1", b"1", True, 1j, sp.I, sp.zoo, sp.nan, [1], (1, 2), {}, object(),
            float("nan"), float("inf"), np.array([1.0])]
    fields = ["a", "alpha", "d", "theta", "mass", "com", "inertia", "lower", "upper",
              "velocity", "effort", "armature", "damping", "friction", "kind", "name",
              "link_name"]
    for key in fields:
        for value in junk:
            row = {"a": 1.0, key: value}
            try:
                Robot.from_dh([row])
            except kd.KinedynError:
                pass


def test_robot_text_fields_and_lumped_pairs_are_validated():
    r = kd.models.load("planar2r")
    for bad in (None, [1], "ab", [("a",)]):
        with pytest.raises(kd.ModelError, match="lumped must be \\(body, into\\) pairs"):
            r.replace(lumped=bad)
    with pytest.raises(kd.ModelError, match="tip_name must be a string"):
        r.replace(tip_name=3)
    with pytest.raises(kd.ModelError, match="configurations must be a mapping"):
        r.replace(configurations=[1, 2])
    with pytest.raises(kd.ModelError, match="configuration 'up' must have shape \\(2,\\)"):
        r.replace(configurations={"up": [1.0]})
    assert r.replace(configurations={"up": [0.0, 1.0]}).configurations["up"][1] == 1.0


def _mass_matrix_in_child(robot):
    import kinedyn

    return kinedyn.mass_matrix(robot, np.full(robot.n, 0.3))


def test_robot_pickles_for_processes_and_deepcopy():
    """A Robot goes to other processes (multiprocessing, dask) and through copy.deepcopy:
    its fields, named configurations and results are those of the original."""
    import copy
    import pickle
    from concurrent.futures import ProcessPoolExecutor

    robot = kd.models.load("puma560")
    for other in (pickle.loads(pickle.dumps(robot)), copy.deepcopy(robot)):
        from kinedyn.compiled import compiled

        assert other is not robot and str(other) == str(robot)
        np.testing.assert_array_equal(compiled(other).J, compiled(robot).J)
        np.testing.assert_array_equal(compiled(other).G, compiled(robot).G)
        assert list(other.configurations) == list(robot.configurations)
        for k, q in robot.configurations.items():
            np.testing.assert_array_equal(other.configurations[k], q)
            assert not other.configurations[k].flags.writeable
        np.testing.assert_array_equal(kd.rnea(other, *(np.full((3, 6), 0.2),) * 3),
                                      kd.rnea(robot, *(np.full((3, 6), 0.2),) * 3))
        # and it is as immutable as the original: its joints' and links' arrays too
        for j in other.joints:
            assert not (j.origin.flags.writeable or j.axis.flags.writeable)
        for lk in other.links:
            assert not (lk.com.flags.writeable or lk.inertia.flags.writeable)
        with pytest.raises(ValueError):
            other.links[1].inertia[2, 2] += 1.0
    sym = pickle.loads(pickle.dumps(kd.models.planar2r(symbolic=True)))
    assert sym.is_symbolic
    with ProcessPoolExecutor(1) as pool:
        M = pool.submit(_mass_matrix_in_child, robot).result(timeout=300)
    np.testing.assert_array_equal(M, kd.mass_matrix(robot, np.full(6, 0.3)))
