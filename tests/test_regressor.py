"""The regressors: ``Y theta = rnea`` (and its Slotine-Li and energy forms) on every built-in
robot, random chains and URDFs; ``Y`` equal to Pinocchio's ``computeJointTorqueRegressor``
column for column; and a reference ``Y`` built column by column from RNEA by linearity."""
from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings, strategies as st

import kinedyn as kd
from kinedyn.compiled import C_INERTIA, compiled, workspace
from kinedyn.dynamics import _kernels as DK
from kinedyn.dynamics.regressor import motor_parameters
from conftest import PANDA_URDF, UR5_URDF, erd_urdf
from pin_oracle import pin_q, reduced_to
from random_robots import TIP, random_urdf, robots

FAST = settings(max_examples=30, deadline=None)


def close(a, b, what, tol=1e-10):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(1.0, float(np.max(np.abs(b))))
    err = float(np.max(np.abs(a - b)))
    assert err <= tol * scale, f"{what}: error {err:.3e} > {tol:.0e} x {scale:.3g}"


def regressor_by_columns(robot, q, qd, qdd):
    """Reference ``Y``: column ``j`` is RNEA with the parameters set to the unit vector
    ``e_j`` (RNEA is linear in them, gravity included), on a writable copy of the packing."""
    c = compiled(robot)
    n = robot.n
    Y = np.empty((n, 10 * n))
    for j in range(10 * n):
        J = np.array(c.J)
        J[:, C_INERTIA:C_INERTIA + 10] = 0.0
        J[j // 10, C_INERTIA + j % 10] = 1.0
        DK.rnea_ws(J, c.G, q, qd, qdd, 0, Y[:, j], workspace(n))
    return Y


def state(rng, n, batch=()):
    q = rng.uniform(-2.5, 2.5, batch + (n,))
    qd, qdd, v = rng.normal(0, 1.5, (3,) + batch + (n,))
    return q, qd, qdd, v


def check_identities(robot, rng, batch=(4,)):
    th = robot.inertial_parameters()
    q, qd, qdd, v = state(rng, robot.n, batch)
    Y = kd.regressor(robot, q, qd, qdd)
    assert Y.shape == batch + (robot.n, 10 * robot.n)
    close(Y @ th, kd.rnea(robot, q, qd, qdd), f"{robot.name}: Y theta = rnea")
    Ys = kd.regressor(robot, q, qd, qdd, v=v)
    M, C, g = kd.mass_matrix(robot, q), kd.coriolis_matrix(robot, q, qd), kd.gravity_vector(robot, q)
    ref = (M @ qdd[..., None])[..., 0] + (C @ v[..., None])[..., 0] + g
    close(Ys @ th, ref, f"{robot.name}: Slotine-Li Y theta = M a + C v + g")
    close(kd.regressor(robot, q, qd, qdd, v=qd), Y, "v = qd is the plain regressor", 1e-12)
    close(kd.kinetic_energy_regressor(robot, q, qd) @ th, kd.kinetic_energy(robot, q, qd),
          f"{robot.name}: y_K theta = K")
    close(kd.potential_energy_regressor(robot, q) @ th, kd.potential_energy(robot, q),
          f"{robot.name}: y_P theta = P")
    for k in range(batch[0] if batch else 0):
        close(Y[k], regressor_by_columns(robot, q[k], qd[k], qdd[k]),
              f"{robot.name}: Y against the column-by-column reference", 1e-12)


@pytest.mark.parametrize("name", kd.models.names())
def test_builtin_robots(name, rng):
    check_identities(kd.models.load(name), rng)


@FAST
@given(robots(1, 7), st.integers(0, 2**32 - 1))
def test_random_chains(robot, seed):
    check_identities(robot, np.random.default_rng(seed), batch=(2,))


def pin_regressor_check(robot, model, rng, trials=3):
    data = model.createData()
    theta_pin = np.concatenate([model.inertias[j].toDynamicParameters()
                                for j in range(1, model.njoints)])
    close(robot.inertial_parameters(), theta_pin, "theta in Pinocchio's order", 1e-12)
    for _ in range(trials):
        q, qd, qdd, _ = state(rng, robot.n)
        ref = pin.computeJointTorqueRegressor(model, data, pin_q(model, q), qd, qdd)
        close(kd.regressor(robot, q, qd, qdd), ref, f"{robot.name}: Y = Pinocchio's")


@pytest.mark.parametrize("relpath", [PANDA_URDF, UR5_URDF,
                                     "ur_description/urdf/ur10_robot.urdf",
                                     "kinova_description/robots/kinova.urdf"])
def test_pinocchio_urdf_robots(relpath, rng):
    path = erd_urdf(relpath)
    robot = kd.Robot.from_urdf(path)
    pin_regressor_check(robot, reduced_to(pin.buildModelFromUrdf(path), robot), rng)


@settings(max_examples=15, deadline=None)
@given(st.integers(1, 7), st.integers(0, 2**32 - 1), st.booleans())
def test_pinocchio_random_urdfs(n, seed, prismatic):
    xml = random_urdf(np.random.default_rng(seed), n, prismatic=prismatic)
    robot = kd.Robot.from_urdf(xml, tip=TIP)
    pin_regressor_check(robot, reduced_to(pin.buildModelFromXML(xml), robot),
                        np.random.default_rng(seed), trials=2)


def test_motor_columns(rng):
    robot = kd.models.load("puma560")
    n = robot.n
    q, qd, qdd, _ = state(rng, n, (3,))
    qd[0, 2] = 0.0  # sign(0) = 0: no Coulomb torque at rest, as rnea
    for armature, friction in [(True, False), (False, True), (True, True)]:
        Y = kd.regressor(robot, q, qd, qdd, armature=armature, friction=friction)
        extra = (n if armature else 0) + (2 * n if friction else 0)
        assert Y.shape == (3, n, 10 * n + extra)
        theta = np.concatenate([robot.inertial_parameters(),
                                motor_parameters(robot, armature=armature, friction=friction)])
        close(Y @ theta, kd.rnea(robot, q, qd, qdd, armature=armature, friction=friction),
              f"motor columns armature={armature} friction={friction}")
    assert motor_parameters(robot).shape == (0,)


def test_broadcast_and_batch_equal_loop(rng):
    robot = kd.models.load("ur5")
    q, qd, qdd, _ = state(rng, robot.n, (2, 3))
    Y = kd.regressor(robot, q, qd[0, 0], qdd)  # qd broadcast over the batch
    assert Y.shape == (2, 3, 6, 60)
    for i in range(2):
        for k in range(3):
            np.testing.assert_array_equal(Y[i, k], kd.regressor(robot, q[i, k], qd[0, 0],
                                                                qdd[i, k]))
    assert kd.kinetic_energy_regressor(robot, q, qd).shape == (2, 3, 60)
    assert kd.potential_energy_regressor(robot, q[0]).shape == (3, 60)


def test_errors():
    robot = kd.models.load("planar2r")
    with pytest.raises(kd.ShapeError, match="qd"):
        kd.regressor(robot, [0, 0], [0, 0, 0], [0, 0])
    with pytest.raises(kd.ShapeError, match="qdd.*non-finite"):
        kd.regressor(robot, [0, 0], [0, 0], [np.nan, 0])
    with pytest.raises(kd.ShapeError, match="v"):
        kd.regressor(robot, [0, 0], [0, 0], [0, 0], v=[1.0])
    with pytest.raises(kd.ShapeError, match="v.*non-finite"):
        kd.regressor(robot, [0, 0], [0, 0], [0, 0], v=[np.inf, 0])
    with pytest.raises(kd.ShapeError, match="q"):
        kd.potential_energy_regressor(robot, 0.0)
    with pytest.raises(kd.ShapeError, match="broadcast"):
        kd.regressor(robot, np.zeros((3, 2)), np.zeros((4, 2)), [0, 0])
    with pytest.raises(kd.ModelError, match="symbolic"):
        kd.regressor(kd.models.planar2r(symbolic=True), [0, 0], [0, 0], [0, 0])
