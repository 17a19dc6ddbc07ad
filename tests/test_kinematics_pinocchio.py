"""kinedyn's URDF robots against Pinocchio on the same file: every link pose, fk, the
Jacobian in both frames, and the inertial data the dynamics rely on.

Pinocchio keeps every joint of the URDF, branches included; we lock those that are not on
kinedyn's chain at zero with ``pin.buildReducedModel``, which lumps their bodies into the
parent joint the way kinedyn's parser must (so ``model.inertias`` checks the merging).
"""
from __future__ import annotations

import xml.etree.ElementTree as ET

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import kinedyn as kd
from conftest import PANDA_URDF, UR5_URDF, erd_urdf
from random_robots import TIP, random_robot, random_urdf

pin = pytest.importorskip("pinocchio")

TOL = 1e-10


def pin_model(source: str, robot: kd.Robot, is_xml: bool = False):
    """Pinocchio's model of ``source`` with the joints kinedyn does not move locked at 0."""
    full = pin.buildModelFromXML(source) if is_xml else pin.buildModelFromUrdf(source)
    lock = [j for j in range(1, full.njoints) if full.names[j] not in robot.joint_names]
    model = pin.buildReducedModel(full, lock, pin.neutral(full)) if lock else full
    assert tuple(model.names[1:]) == robot.joint_names
    return model


def pin_q(model, q: np.ndarray) -> np.ndarray:
    """Pinocchio's configuration for kinedyn's ``q``: continuous joints are (cos, sin)."""
    out = pin.neutral(model)
    for i, jm in enumerate(model.joints[1:]):
        if jm.nq == 1:
            out[jm.idx_q] = q[i]
        else:
            out[jm.idx_q:jm.idx_q + 2] = np.cos(q[i]), np.sin(q[i])
    return out


def random_q(robot: kd.Robot, rng: np.random.Generator, k: int) -> np.ndarray:
    span = np.where([j.kind == "prismatic" for j in robot.joints], 0.5, np.pi)
    return rng.uniform(-span, span, size=(k, robot.n))


def frame_jacobian(model, data, frame_id, reference, cols) -> np.ndarray:
    """Pinocchio's frame Jacobian ``(6, n)``, columns in kinedyn's joint order (Pinocchio
    hands a 1-DoF Jacobian back as a flat 6-vector)."""
    J = np.asarray(pin.getFrameJacobian(model, data, frame_id, reference)).reshape(6, -1)
    return J[:, cols]


def check_against_pinocchio(robot: kd.Robot, model, rng: np.random.Generator, k: int = 4):
    """Link poses, fk and both Jacobians at ``k`` random configurations, batched and single."""
    data = model.createData()
    fid = lambda name: model.getFrameId(name, pin.BODY)  # noqa: E731
    Q = random_q(robot, rng, k)
    poses, ee, Jw, Jl = (kd.link_poses(robot, Q), kd.fk(robot, Q), kd.jacobian(robot, Q),
                         kd.jacobian(robot, Q, frame="local"))
    cols = [jm.idx_v for jm in model.joints[1:]]
    for q, P, X, Jw_k, Jl_k in zip(Q, poses, ee, Jw, Jl):
        qp = pin_q(model, q)
        pin.computeJointJacobians(model, data, qp)
        pin.updateFramePlacements(model, data)
        X_WB = data.oMf[fid(robot.base_name)].homogeneous
        X_BW = np.linalg.inv(X_WB)
        for i, link in enumerate(robot.links):
            np.testing.assert_allclose(P[i + 1], X_BW @ data.oMf[fid(link.name)].homogeneous,
                                       atol=TOL, err_msg=f"pose of {link.name}")
        np.testing.assert_allclose(P[0], np.eye(4), atol=0)
        X_BE = X_BW @ data.oMf[fid(robot.tip_name)].homogeneous
        np.testing.assert_allclose(X, X_BE, atol=TOL, err_msg="fk")
        np.testing.assert_allclose(kd.fk(robot, q), X, atol=1e-14)
        # Pinocchio's LOCAL_WORLD_ALIGNED uses world axes; kinedyn's "world" is base axes.
        R_BW = X_BW[:3, :3]
        J_pin = frame_jacobian(model, data, fid(robot.tip_name), pin.LOCAL_WORLD_ALIGNED, cols)
        J_pin = np.vstack([R_BW @ J_pin[:3], R_BW @ J_pin[3:]])
        np.testing.assert_allclose(Jw_k, J_pin, atol=TOL, err_msg="world Jacobian")
        J_loc = frame_jacobian(model, data, fid(robot.tip_name), pin.LOCAL, cols)
        np.testing.assert_allclose(Jl_k, J_loc, atol=TOL, err_msg="local Jacobian")
        np.testing.assert_allclose(kd.jacobian(robot, q), Jw_k, atol=1e-14)


def check_inertias(robot: kd.Robot, model):
    """Per-link spatial inertia and joint data equal Pinocchio's (merging and lumping)."""
    for i, (joint, link) in enumerate(zip(robot.joints, robot.links)):
        jid = model.getJointId(joint.name)
        np.testing.assert_allclose(link.parameters(), model.inertias[jid].toDynamicParameters(),
                                   atol=TOL, err_msg=f"inertia of {link.name}")
        jm = model.joints[jid]
        assert joint.damping == pytest.approx(model.damping[jm.idx_v], abs=1e-15)
        assert joint.friction == pytest.approx(model.friction[jm.idx_v], abs=1e-15)
        assert joint.effort == pytest.approx(model.effortLimit[jm.idx_v])
        assert joint.velocity == pytest.approx(model.velocityLimit[jm.idx_v])
        if jm.nq == 1:  # continuous joints have nq = 2 and (cos, sin) "limits" in Pinocchio
            assert joint.lower == pytest.approx(model.lowerPositionLimit[jm.idx_q])
            assert joint.upper == pytest.approx(model.upperPositionLimit[jm.idx_q])
        else:
            assert (joint.lower, joint.upper) == (-np.inf, np.inf)
    moving_mass = sum(l.mass for l in robot.links)
    assert moving_mass == pytest.approx(pin.computeTotalMass(model),  # without the universe
                                        abs=1e-12)


def urdf_mass(root: ET.Element, exclude: set[str]) -> float:
    """Sum of the ``<mass>`` of every link not in ``exclude``, read straight off the XML."""
    total = 0.0
    for e in root.findall("link"):
        m = e.find("inertial/mass")
        if m is not None and e.get("name") not in exclude:
            total += float(m.get("value"))
    return total


# -- example-robot-data ---------------------------------------------------------------------
REAL = [
    (PANDA_URDF, None, None),
    (PANDA_URDF, None, "panda_hand_tcp"),
    (PANDA_URDF, None, "panda_link8"),
    (PANDA_URDF, "panda_link2", "panda_leftfinger"),  # 6 DoF, a finger as the tip
    (UR5_URDF, None, None),
    (UR5_URDF, None, "tool0"),
    (UR5_URDF, "base_link", "ee_link"),
]


@pytest.mark.parametrize("relpath, base, tip", REAL)
def test_real_robots_match_pinocchio(relpath, base, tip, rng):
    path = erd_urdf(relpath)
    robot = kd.Robot.from_urdf(path, base=base, tip=tip)
    model = pin_model(path, robot)
    check_against_pinocchio(robot, model, rng, k=6)
    check_inertias(robot, model)


def test_panda_defaults_and_lumped_hand():
    path = erd_urdf(PANDA_URDF)
    robot = kd.Robot.from_urdf(path)
    assert (robot.n, robot.base_name, robot.tip_name) == (7, "panda_link0", "panda_hand")
    into = dict(robot.lumped)
    for body in ("panda_link8", "panda_hand", "panda_hand_tcp", "panda_leftfinger",
                 "panda_rightfinger"):
        assert into[body] == "panda_link7"
    # The hand and fingers keep their mass: every link but the fixed base moves.
    root = ET.parse(path).getroot()
    assert sum(l.mass for l in robot.links) == pytest.approx(urdf_mass(root, {"panda_link0"}))
    assert robot.links[-1].mass > 1.4  # link7 0.735 kg + hand 0.73 + fingers 0.03


def test_ur5_defaults_and_tools():
    path = erd_urdf(UR5_URDF)
    robot = kd.Robot.from_urdf(path)
    assert (robot.n, robot.base_name, robot.tip_name) == (6, "world", "wrist_3_link")
    np.testing.assert_array_equal(robot.tool, np.eye(4))
    tool0 = kd.Robot.from_urdf(path, tip="tool0")
    expected = np.array([[1, 0, 0, 0], [0, 0, 1, 0.0823], [0, -1, 0, 0], [0, 0, 0, 1.0]])
    np.testing.assert_allclose(tool0.tool, expected, atol=1e-11)
    root = ET.parse(path).getroot()
    assert sum(l.mass for l in robot.links) == pytest.approx(
        urdf_mass(root, {"world", "base_link", "base"}))


# -- random URDFs ---------------------------------------------------------------------------
@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 7), prismatic=st.booleans(),
       fixed=st.booleans(), branches=st.booleans())
def test_random_urdfs_match_pinocchio(seed, n, prismatic, fixed, branches):
    rng = np.random.default_rng(seed)
    xml = random_urdf(rng, n, prismatic=prismatic, fixed=fixed, branches=branches)
    robot = kd.Robot.from_urdf(xml, tip=TIP)
    assert robot.n == n and robot.base_name == "base"
    # The default tip: the fingers' hand, else the last moving link.
    default = TIP if branches or not fixed else f"link{n}"
    assert kd.Robot.from_urdf(xml).tip_name == default
    model = pin_model(xml, robot, is_xml=True)
    check_against_pinocchio(robot, model, rng, k=3)
    check_inertias(robot, model)
    ground = {"base", "mount"}
    assert sum(l.mass for l in robot.links) == pytest.approx(
        urdf_mass(ET.fromstring(xml), ground), rel=1e-13)


@settings(max_examples=10, deadline=None)
@given(seed=st.integers(0, 2**32 - 1))
def test_random_urdf_with_a_base_inside_the_tree(seed):
    rng = np.random.default_rng(seed)
    xml = random_urdf(rng, 5)
    robot = kd.Robot.from_urdf(xml, base="link2", tip="link4")
    assert robot.joint_names == ("j3", "j4")
    model = pin_model(xml, robot, is_xml=True)
    check_against_pinocchio(robot, model, rng, k=2)
    check_inertias(robot, model)


# -- robots built directly (revolute axes off the link origin) -------------------------------
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), n=st.integers(1, 7))
def test_random_robots_match_pinocchio(seed, n):
    oracle = pytest.importorskip("pin_oracle")  # builds the same chain joint by joint
    rng = np.random.default_rng(seed)
    robot = random_robot(rng, n)
    assert all(np.any(j.point != 0) for j in robot.joints if j.kind == "revolute")
    model, fid = oracle.to_pinocchio(robot)
    data = model.createData()
    for q in random_q(robot, rng, 3):
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        np.testing.assert_allclose(kd.link_poses(robot, q), oracle.link_poses(robot, model, data),
                                   atol=TOL)
        np.testing.assert_allclose(kd.fk(robot, q), data.oMf[fid].homogeneous, atol=TOL)
        np.testing.assert_allclose(kd.jacobian(robot, q),
                                   frame_jacobian(model, data, fid, pin.LOCAL_WORLD_ALIGNED,
                                                  list(range(n))), atol=TOL)
        np.testing.assert_allclose(kd.jacobian(robot, q, "local"),
                                   frame_jacobian(model, data, fid, pin.LOCAL, list(range(n))),
                                   atol=TOL)
