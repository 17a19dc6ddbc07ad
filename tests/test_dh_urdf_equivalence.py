"""One robot, three descriptions: standard DH, modified DH and URDF give the same poses.

Frames: modified DH puts link frame ``i`` on joint ``i``'s axis, as URDF does, so those two
agree link by link. Standard DH puts it at the far end of the link, on joint ``i + 1``'s
axis: ``X_std_i = X_mod_i @ Tx(a_i) Rx(alpha_i)``. The end effector is the last standard DH
frame; the modified DH robot and the URDF carry ``Tx(a_n) Rx(alpha_n)`` as their tool.
"""
from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import kinedyn as kd
from kinedyn.spatial import rot_x

# a [m], alpha [rad], d [m], theta [rad], kind: a 4-joint arm with a prismatic third joint.
ARM = [
    (0.1, np.pi / 2, 0.4, 0.2, "revolute"),
    (0.5, 0.0, 0.05, -0.3, "revolute"),
    (0.0, -np.pi / 2, 0.2, 0.1, "prismatic"),
    (0.08, np.pi / 3, 0.1, 0.0, "revolute"),
]

# The same arm written by hand. Each DH row is a fixed joint Tx(a_{i-1}) Rx(alpha_{i-1})
# (URDF's origin is translation then rotation, and the two commute along x) followed by the
# moving joint at Tz(d_i) Rz(theta_i), about or along its z axis.
ARM_URDF = """<?xml version="1.0"?>
<robot name="dh_arm">
  <link name="base"/>
  <link name="link1"/> <link name="link1_x"/>
  <link name="link2"/> <link name="link2_x"/>
  <link name="link3"/> <link name="link3_x"/>
  <link name="link4"/> <link name="ee"/>
  <joint name="j1" type="revolute">
    <parent link="base"/> <child link="link1"/>
    <origin xyz="0 0 0.4" rpy="0 0 0.2"/> <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <joint name="x1" type="fixed">
    <parent link="link1"/> <child link="link1_x"/>
    <origin xyz="0.1 0 0" rpy="1.5707963267948966 0 0"/>
  </joint>
  <joint name="j2" type="revolute">
    <parent link="link1_x"/> <child link="link2"/>
    <origin xyz="0 0 0.05" rpy="0 0 -0.3"/> <axis xyz="0 0 1"/>
    <limit lower="-3" upper="3" effort="10" velocity="1"/>
  </joint>
  <joint name="x2" type="fixed">
    <parent link="link2"/> <child link="link2_x"/>
    <origin xyz="0.5 0 0" rpy="0 0 0"/>
  </joint>
  <joint name="j3" type="prismatic">
    <parent link="link2_x"/> <child link="link3"/>
    <origin xyz="0 0 0.2" rpy="0 0 0.1"/> <axis xyz="0 0 1"/>
    <limit lower="-0.3" upper="0.3" effort="10" velocity="1"/>
  </joint>
  <joint name="x3" type="fixed">
    <parent link="link3"/> <child link="link3_x"/>
    <origin xyz="0 0 0" rpy="-1.5707963267948966 0 0"/>
  </joint>
  <joint name="j4" type="continuous">
    <parent link="link3_x"/> <child link="link4"/>
    <origin xyz="0 0 0.1" rpy="0 0 0"/> <axis xyz="0 0 1"/>
  </joint>
  <joint name="ee_joint" type="fixed">
    <parent link="link4"/> <child link="ee"/>
    <origin xyz="0.08 0 0" rpy="1.0471975511965976 0 0"/>
  </joint>
</robot>
"""


def tx_rx(a: float, alpha: float) -> np.ndarray:
    X = np.eye(4)
    X[:3, :3] = rot_x(alpha)
    X[0, 3] = a
    return X


def three_robots(table):
    """The standard and the modified DH robots of a standard DH ``table``."""
    std = kd.Robot.from_dh(list(table), "standard")
    # Modified DH row i takes a and alpha from the previous standard row.
    prev = [(0.0, 0.0)] + [(a, al) for a, al, *_ in table[:-1]]
    mod_rows = [(pa, pal, d, th, kind) for (pa, pal), (_, _, d, th, kind) in zip(prev, table)]
    mod = kd.Robot.from_dh(mod_rows, "modified", tool=tx_rx(*table[-1][:2]))
    return std, mod


def configurations(table, rng, k):
    span = np.array([0.3 if row[4] == "prismatic" else np.pi for row in table])
    return rng.uniform(-span, span, size=(k, len(table)))


def check_same_poses(table, urdf_robot, rng, k=8):
    std, mod = three_robots(table)
    Q = configurations(table, rng, k)
    P_std, P_mod = kd.link_poses(std, Q), kd.link_poses(mod, Q)
    offsets = [np.eye(4)] + [tx_rx(a, al) for a, al, *_ in table]
    np.testing.assert_allclose(P_std, P_mod @ np.array(offsets), atol=1e-12)
    np.testing.assert_allclose(kd.fk(mod, Q), kd.fk(std, Q), atol=1e-12)
    np.testing.assert_allclose(kd.fk(std, Q), P_std[:, -1], atol=1e-15)  # tool = identity
    if urdf_robot is not None:
        np.testing.assert_allclose(kd.link_poses(urdf_robot, Q), P_mod, atol=1e-12)
        np.testing.assert_allclose(kd.fk(urdf_robot, Q), kd.fk(std, Q), atol=1e-12)
    for frame in ("world", "local"):
        J = kd.jacobian(std, Q, frame)
        np.testing.assert_allclose(kd.jacobian(mod, Q, frame), J, atol=1e-12)
        if urdf_robot is not None:
            np.testing.assert_allclose(kd.jacobian(urdf_robot, Q, frame), J, atol=1e-12)


def test_hand_written_arm_three_ways(rng):
    robot = kd.Robot.from_urdf(ARM_URDF, tip="ee")
    assert robot.joint_names == ("j1", "j2", "j3", "j4")
    assert robot.kinds == ("revolute", "revolute", "prismatic", "revolute")
    assert [l.name for l in robot.links] == ["link1", "link2", "link3", "link4"]
    check_same_poses(ARM, robot, rng)


def test_hand_written_arm_golden_pose():
    """At q = 0 the standard DH product, multiplied out by hand for this table."""
    std, _ = three_robots(ARM)
    robot = kd.Robot.from_urdf(ARM_URDF, tip="ee")
    X = np.eye(4)
    for a, alpha, d, theta, _ in ARM:
        c, s, ca, sa = np.cos(theta), np.sin(theta), np.cos(alpha), np.sin(alpha)
        X = X @ np.array([[c, -s * ca, s * sa, a * c], [s, c * ca, -c * sa, a * s],
                          [0, sa, ca, d], [0, 0, 0, 1]])
    np.testing.assert_allclose(kd.fk(std, np.zeros(4)), X, atol=1e-15)
    np.testing.assert_allclose(kd.fk(robot, np.zeros(4)), X, atol=1e-12)


def dh_urdf(table) -> str:
    """The URDF of a standard DH ``table``, written with the same template as ARM_URDF."""
    out = ['<robot name="dh">', '<link name="base"/>']
    parent, prev = "base", (0.0, 0.0)
    for i, (a, alpha, d, theta, kind) in enumerate(table, 1):
        out.append(f'<link name="x{i}"/><joint name="fx{i}" type="fixed"><parent link="{parent}"/>'
                   f'<child link="x{i}"/><origin xyz="{prev[0]!r} 0 0" rpy="{prev[1]!r} 0 0"/>'
                   '</joint>')
        out.append(f'<link name="link{i}"/><joint name="j{i}" type="{kind}">'
                   f'<parent link="x{i}"/><child link="link{i}"/>'
                   f'<origin xyz="0 0 {d!r}" rpy="0 0 {theta!r}"/><axis xyz="0 0 1"/>'
                   '<limit lower="-3" upper="3" effort="1" velocity="1"/></joint>')
        parent, prev = f"link{i}", (a, alpha)
    out.append(f'<link name="ee"/><joint name="fee" type="fixed"><parent link="{parent}"/>'
               f'<child link="ee"/><origin xyz="{prev[0]!r} 0 0" rpy="{prev[1]!r} 0 0"/>'
               '</joint></robot>')
    return "".join(out)


def test_template_reproduces_the_hand_written_urdf(rng):
    a = kd.Robot.from_urdf(dh_urdf(ARM), tip="ee")
    b = kd.Robot.from_urdf(ARM_URDF, tip="ee")
    Q = configurations(ARM, rng, 4)
    np.testing.assert_allclose(kd.link_poses(a, Q), kd.link_poses(b, Q), atol=1e-15)


row = st.tuples(st.floats(-1, 1), st.floats(-np.pi, np.pi), st.floats(-1, 1),
                st.floats(-np.pi, np.pi), st.sampled_from(["revolute", "prismatic"]))


@settings(max_examples=30, deadline=None)
@given(table=st.lists(row, min_size=1, max_size=6), seed=st.integers(0, 2**32 - 1))
def test_random_dh_tables_three_ways(table, seed):
    robot = kd.Robot.from_urdf(dh_urdf(table), tip="ee")
    check_same_poses(table, robot, np.random.default_rng(seed), k=4)


def test_dh_and_urdf_robots_reject_the_same_bad_input():
    std, _ = three_robots(ARM)
    robot = kd.Robot.from_urdf(ARM_URDF, tip="ee")
    for r in (std, robot):
        with pytest.raises(kd.ShapeError):
            kd.fk(r, np.zeros(3))
