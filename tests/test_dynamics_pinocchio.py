"""kinedyn's dynamics against Pinocchio: random chains (through ``pin_oracle.to_pinocchio``),
DH robots, random URDFs and the Panda and UR5 URDFs of example-robot-data (through
``pin.buildModelFromUrdf`` on the same file). Everything to 1e-9, relative."""
from __future__ import annotations

import dataclasses

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings, strategies as st

import kinedyn as kd
from conftest import PANDA_URDF, UR5_URDF, erd_urdf
from pin_oracle import link_poses, pin_q, reduced_to, to_pinocchio
from random_robots import TIP, random_robot, random_urdf, robots

FAST = settings(max_examples=50, deadline=None)
RTOL = 1e-9


def close(a, b, what, tol=RTOL):
    a, b = np.asarray(a, float), np.asarray(b, float)
    scale = max(1.0, float(np.max(np.abs(b))))
    err = float(np.max(np.abs(a - b)))
    assert err <= tol * scale, f"{what}: error {err:.3e} > {tol:.0e} x {scale:.3g}"


def pin_dynamics(model, q, qd, qdd, tau):
    data = model.createData()
    q = pin_q(model, q)
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T  # Pinocchio fills only the upper triangle
    return {
        "rnea": pin.rnea(model, data, q, qd, qdd).copy(),
        "M": M,
        "C": pin.computeCoriolisMatrix(model, data, q, qd).copy(),
        "g": pin.computeGeneralizedGravity(model, data, q).copy(),
        "aba": pin.aba(model, data, q, qd, tau).copy(),
        "K": pin.computeKineticEnergy(model, data, q, qd),
        "P": pin.computePotentialEnergy(model, data, q),
    }


def kd_dynamics(robot, q, qd, qdd, tau):
    return {
        "rnea": kd.rnea(robot, q, qd, qdd),
        "M": kd.mass_matrix(robot, q),
        "C": kd.coriolis_matrix(robot, q, qd),
        "g": kd.gravity_vector(robot, q),
        "aba": kd.forward_dynamics(robot, q, qd, tau),
        "K": kd.kinetic_energy(robot, q, qd),
        "P": kd.potential_energy(robot, q),
    }


def check_against(robot, model, rng, trials=3):
    for _ in range(trials):
        q = rng.uniform(-2.5, 2.5, robot.n)
        qd, qdd, tau = rng.normal(0, 1.5, (3, robot.n))
        ref = pin_dynamics(model, q, qd, qdd, tau)
        got = kd_dynamics(robot, q, qd, qdd, tau)
        for key in ref:
            close(got[key], ref[key], f"{robot.name} {key}")


# --- the oracle itself --------------------------------------------------------------------

def check_oracle_kinematics(robot, rng):
    model, fid = to_pinocchio(robot)
    data = model.createData()
    for _ in range(3):
        q = rng.uniform(-2.5, 2.5, robot.n)
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        close(link_poses(robot, model, data), kd.link_poses(robot, q), "link poses", 1e-12)
        close(data.oMf[fid].homogeneous, kd.fk(robot, q), "tool pose", 1e-12)


@FAST
@given(robots(1, 7), st.integers(0, 2**32 - 1))
def test_oracle_kinematics_random_chains(robot, seed):
    check_oracle_kinematics(robot, np.random.default_rng(seed))


def dh_arm():
    """A 6-DoF standard-DH arm with a prismatic joint and off-origin axes (point != 0)."""
    rng = np.random.default_rng(3)
    rows = []
    for i, (a, alpha, d, kind) in enumerate([(0.0, np.pi / 2, 0.4, "revolute"),
                                             (0.43, 0.0, 0.15, "revolute"),
                                             (0.02, -np.pi / 2, 0.0, "prismatic"),
                                             (0.0, np.pi / 2, 0.43, "revolute"),
                                             (0.1, -np.pi / 2, 0.0, "revolute"),
                                             (0.0, 0.0, 0.06, "revolute")]):
        m = rng.uniform(0.5, 5)
        rows.append(kd.DHRow(a=a, alpha=alpha, d=d, theta=0.1 * i, kind=kind, mass=m,
                             com=rng.uniform(-0.1, 0.1, 3), inertia=np.diag([0.05, 0.06, 0.07])))
    return kd.Robot.from_dh(rows, name="dh6", tool=np.diag([1.0, -1.0, -1.0, 1.0]))


def dh_modified_arm():
    rows = [kd.DHRow(a=a, alpha=al, d=d, mass=1.0 + i, com=(0.05, 0.02 * i, -0.03),
                     inertia=np.diag([0.02, 0.03, 0.04]))
            for i, (a, al, d) in enumerate([(0, 0, 0.3), (0.1, -np.pi / 2, 0), (0.4, 0, 0.1),
                                            (0.05, -np.pi / 2, 0.35)])]
    return kd.Robot.from_dh(rows, convention="modified", name="mdh4")


@pytest.mark.parametrize("make", [dh_arm, dh_modified_arm, kd.models.planar2r,
                                  kd.models.planar3r])
def test_oracle_and_dynamics_dh(make, rng):
    robot = make()
    check_oracle_kinematics(robot, rng)
    check_against(robot, to_pinocchio(robot)[0], rng)


# --- random chains -------------------------------------------------------------------------

@FAST
@given(robots(1, 7), st.integers(0, 2**32 - 1))
def test_random_chains(robot, seed):
    check_against(robot, to_pinocchio(robot)[0], np.random.default_rng(seed), trials=2)


@settings(max_examples=20, deadline=None)
@given(st.integers(1, 7), st.integers(0, 2**32 - 1), st.booleans())
def test_random_urdfs(n, seed, prismatic):
    """Mixed joint kinds, rotated inertial frames, fixed joints (merged), locked branches."""
    xml = random_urdf(np.random.default_rng(seed), n, prismatic=prismatic)
    robot = kd.Robot.from_urdf(xml, tip=TIP)
    model = reduced_to(pin.buildModelFromXML(xml), robot)
    check_against(robot, model, np.random.default_rng(seed), trials=2)


def test_armature_against_pinocchio(rng):
    base = random_robot(rng, 6)
    robot = base.replace(joints=tuple(dataclasses.replace(j, armature=rng.uniform(0.05, 0.5))
                                      for j in base.joints))
    model, _ = to_pinocchio(robot)
    data = model.createData()
    q = rng.uniform(-2, 2, 6)
    qd, qdd, tau = rng.normal(size=(3, 6))
    M = pin.crba(model, data, q).copy()
    M = np.triu(M) + np.triu(M, 1).T
    close(kd.mass_matrix(robot, q, armature=True), M, "M with armature")
    close(kd.forward_dynamics(robot, q, qd, tau, armature=True),
          pin.aba(model, data, q, qd, tau), "aba with armature")
    close(kd.rnea(robot, q, qd, qdd, armature=True), pin.rnea(model, data, q, qd, qdd),
          "rnea with armature")


# --- real robots ---------------------------------------------------------------------------

@pytest.mark.parametrize("relpath", [PANDA_URDF, UR5_URDF])
def test_urdf_robots(relpath, rng):
    path = erd_urdf(relpath)
    robot = kd.Robot.from_urdf(path)
    model = reduced_to(pin.buildModelFromUrdf(path), robot)
    check_against(robot, model, rng, trials=5)
    # Batched: the same numbers as Pinocchio configuration by configuration.
    Q = rng.uniform(-2, 2, (4, robot.n))
    Qd = rng.normal(size=(4, robot.n))
    M, C, g = (kd.mass_matrix(robot, Q), kd.coriolis_matrix(robot, Q, Qd),
               kd.gravity_vector(robot, Q))
    data = model.createData()
    for k in range(4):
        qk = pin_q(model, Q[k])
        close(C[k], pin.computeCoriolisMatrix(model, data, qk, Qd[k]), "batched C")
        close(g[k], pin.computeGeneralizedGravity(model, data, qk), "batched g")
        Mk = pin.crba(model, data, qk)
        close(M[k], np.triu(Mk) + np.triu(Mk, 1).T, "batched M")
