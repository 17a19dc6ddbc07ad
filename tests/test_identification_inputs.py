"""Identification's inputs (issue 19, items 7-10 and 15): base parameters that do not depend
on a degenerate joint box, a ``base`` that must fit the robot and the flags, honest standard
deviations with a different noise level per joint, torques that are not broadcast, excitation
limits that bound a path, built-in names, and a typed error for every bad argument."""
from __future__ import annotations

import dataclasses
import glob
import os
import sys

import numpy as np
import pytest

import kinedyn as kd
from kinedyn.errors import ArgumentError, ShapeError
from kinedyn.identification import (base_parameters, fourier_excitation, identify,
                                    identify_energy)
from kinedyn.identification.base import random_motion

# Two links swinging about x, the limits left at their URDF default lower = upper = 0 (as
# example-robot-data's double_pendulum.urdf writes them, with effort and velocity 0 too).
_PENDULUM = """<robot name="pendulum0">
  <link name="base"/>
  <link name="l1"><inertial><origin xyz="0 0.01 0.2"/><mass value="1.2"/>
    <inertia ixx="0.02" ixy="0" ixz="0" iyy="0.018" iyz="0" izz="0.004"/></inertial></link>
  <link name="l2"><inertial><origin xyz="0 -0.02 0.15"/><mass value="0.8"/>
    <inertia ixx="0.01" ixy="0" ixz="0" iyy="0.009" iyz="0" izz="0.002"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="l1"/>
    <origin xyz="0 0 0.05"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/></joint>
  <joint name="j2" type="revolute"><parent link="l1"/><child link="l2"/>
    <origin xyz="0 0 0.4"/><axis xyz="1 0 0"/>
    <limit lower="0" upper="0" effort="0" velocity="0"/></joint>
</robot>"""


def _double_pendulum_urdf():
    """example-robot-data's double_pendulum.urdf where the test environment has it."""
    for root in {sys.prefix, os.path.dirname(os.path.dirname(kd.__file__))}:
        hits = glob.glob(os.path.join(root, "**", "double_pendulum_description", "urdf",
                                      "double_pendulum.urdf"), recursive=True)
        if hits:
            return hits[0]
    return None


def _torus_rank(robot, samples=80, seed=3):
    """An independent rank: SVD of the regressor, columns scaled to unit norm, stacked over
    states uniform on the torus (every revolute joint over a full turn)."""
    rng = np.random.default_rng(seed)
    q = rng.uniform(-np.pi, np.pi, (samples, robot.n))
    qd, qdd = rng.normal(size=(2, samples, robot.n))
    W = kd.regressor(robot, q, qd, qdd).reshape(-1, 10 * robot.n)
    norms = np.linalg.norm(W, axis=0)
    W = W[:, norms > 1e-12 * norms.max()]
    s = np.linalg.svd(W / np.linalg.norm(W, axis=0), compute_uv=False)
    return int(np.sum(s > 1e-9 * s[0]))


# -- item 7: zero-width joint limits --------------------------------------------------------

@pytest.mark.parametrize("source", ["inline", "example-robot-data"])
def test_zero_width_limits_do_not_hide_base_parameters(source):
    """lower == upper froze both joints of the sampling: 5 base parameters instead of 6, and
    identify then fitted 57 % off and said success. The count is structural."""
    if source == "inline":
        robot = kd.Robot.from_urdf(_PENDULUM)
    else:
        path = _double_pendulum_urdf()
        if path is None:
            pytest.skip("example-robot-data is not installed")
        robot = kd.Robot.from_urdf(path)
    assert np.all(robot.lower == robot.upper)
    bp = base_parameters(robot)
    assert bp.rank == _torus_rank(robot) == 6
    # ... and the data, moving well outside that box, are fitted exactly.
    rng = np.random.default_rng(0)
    q, qd, qdd = rng.uniform(-2, 2, (3, 100, 2))
    tau = kd.rnea(robot, q, qd, qdd)
    res = identify(robot, q, qd, qdd, tau)
    assert res.success, res.message
    assert np.linalg.norm(res.residual) <= 1e-10 * np.linalg.norm(tau)
    assert np.allclose(res.theta_base, bp(robot.inertial_parameters()), rtol=1e-8, atol=1e-12)


def test_base_parameters_match_an_independent_rank_on_the_built_in_arms():
    for name in ("planar2r", "planar3r", "scara", "stanford", "puma560"):
        robot = kd.models.load(name)
        assert base_parameters(robot).rank == _torus_rank(robot), name


def test_a_base_missing_a_parameter_is_refused():
    """The 5-parameter base that the frozen box produced (b2 = MZ1 + 0.1 m2 lost) makes
    the fit 57 % off: identify refuses it, naming base."""
    robot = kd.Robot.from_urdf(_PENDULUM)
    bp = base_parameters(robot)
    keep = [k for k in range(bp.rank) if not bp.names[k].startswith("MZ1")]
    assert len(keep) == 5
    lame = dataclasses.replace(bp, rank=5, independent=bp.independent[keep],
                               regroup=bp.regroup[keep], names=tuple(bp.names[k] for k in keep))
    q, qd, qdd = np.random.default_rng(2).uniform(-2, 2, (3, 50, 2))
    tau = kd.rnea(robot, q, qd, qdd)
    with pytest.raises(ArgumentError, match="regrouping does not hold") as err:
        identify(robot, q, qd, qdd, tau, base=lame)
    assert err.value.name == "base"


def test_a_poor_fit_is_not_a_success():
    """Torques the model cannot explain (a large viscous friction left out of the
    model) give an estimate, but not success."""
    robot = kd.models.planar2r()
    q, qd, qdd = random_motion(robot, 100, seed=4)
    tau = kd.rnea(robot, q, qd, qdd)
    good = identify(robot, q, qd, qdd, tau + 0.01 * np.random.default_rng(1).normal(
        size=tau.shape))
    assert good.success and "residual" in good.message
    rel_rms = np.linalg.norm(30.0 * qd) / np.linalg.norm(tau)
    assert rel_rms > 1.0
    bad = identify(robot, q, qd, qdd, tau + 30.0 * qd)
    assert not bad.success
    assert "poor fit" in bad.message and "friction" in bad.message
    # With the friction columns the same data are explained again.
    fixed = identify(robot, q, qd, qdd, tau + 30.0 * qd, friction=True)
    assert fixed.success, fixed.message


def test_zero_width_limits_cannot_be_excited_without_limits():
    robot = kd.Robot.from_urdf(_PENDULUM)
    with pytest.raises(ArgumentError, match=r"joint 1 \('j1'\).*lower == upper") as err:
        fourier_excitation(robot, optimize=False)
    assert err.value.name == "limits"
    lim = (np.full(2, -1.0), np.full(2, 1.0), np.full(2, 2.0), np.full(2, 10.0))
    ex = fourier_excitation(robot, optimize=False, limits=lim)
    q, _, _ = ex(ex.times(rate=20))
    assert np.all((q >= -1.0) & (q <= 1.0)) and np.isfinite(ex.cond)


# -- item 8: base against the flags and the robot ---------------------------------------------

def test_flags_a_base_cannot_honour_are_an_error():
    robot = kd.models.planar2r()
    bp = base_parameters(robot)
    q, qd, qdd = random_motion(robot, 40, seed=0)
    tau = kd.rnea(robot, q, qd, qdd)
    with pytest.raises(ArgumentError, match="armature=True was asked.*friction=True was "
                                            "asked") as err:
        identify(robot, q, qd, qdd, tau, base=bp, armature=True, friction=True)
    assert err.value.name == "base"
    bpd = base_parameters(robot, armature=True)
    with pytest.raises(ArgumentError, match="armature=False was asked") as err:
        identify(robot, q, qd, qdd, tau, base=bpd, armature=False)
    assert err.value.name == "base"
    t = np.arange(40) * 0.01
    with pytest.raises(ArgumentError, match="friction=True was asked") as err:
        identify_energy(robot, t, q, qd, tau, base=bp, friction=True)
    assert err.value.name == "base"
    # Flags left out follow the base; flags that agree are fine.
    assert identify(robot, q, qd, qdd, tau, base=bpd).base.armature
    assert identify(robot, q, qd, qdd, tau, base=bpd, armature=True).success
    with pytest.raises(ArgumentError) as err:
        identify(robot, q, qd, qdd, tau, armature="yes")
    assert err.value.name == "armature"


def test_a_base_of_another_robot_is_an_error():
    ur5, puma = kd.models.load("ur5"), kd.models.load("puma560")
    bp_puma = base_parameters(puma)
    q, qd, qdd = random_motion(ur5, 30, seed=1)
    tau = kd.rnea(ur5, q, qd, qdd)
    for call in (lambda: identify(ur5, q, qd, qdd, tau, base=bp_puma),
                 lambda: identify_energy(ur5, np.arange(30) * 0.01, q, qd, tau, window=2,
                                         base=bp_puma),
                 lambda: fourier_excitation(ur5, base=bp_puma, optimize=False)):
        with pytest.raises(ArgumentError, match="computed for 'puma560'.*does not fit robot "
                                                "'ur5'") as err:
            call()
        assert err.value.name == "base"
    # Another number of joints: the size says it.
    arm = kd.models.planar2r()
    with pytest.raises(ArgumentError, match="60 standard parameters.*has 20") as err:
        identify(arm, q[:, :2], qd[:, :2], qdd[:, :2], tau[:, :2], base=bp_puma)
    assert err.value.name == "base"
    with pytest.raises(ArgumentError, match="needs the BaseParameters") as err:
        identify(arm, q[:, :2], qd[:, :2], qdd[:, :2], tau[:, :2], base=np.eye(3))
    assert err.value.name == "base"


# -- item 9: per-joint noise in the standard deviations ---------------------------------------

@pytest.mark.parametrize("method,weights", [("ols", None), ("wls", (1.0, 1.0))])
def test_intervals_cover_with_a_different_noise_per_joint(method, weights):
    """Joint 1's torque is 20 times noisier than joint 2's. The parameters that joint 1's
    rows alone determine (b1..b3) had a std from one pooled σ, 1/√2 of their true spread:
    their 95 % intervals covered 84 % of 200 experiments (65 % on a 6-joint arm). With each
    joint's own σ every parameter's interval covers about 95 % (binomial scatter 1.5 %).
    Weights given that are not 1/σ_j get the same honest covariance."""
    robot = kd.models.planar2r()
    bp = base_parameters(robot)
    q, qd, qdd = random_motion(robot, 60, seed=7)
    tau = kd.rnea(robot, q, qd, qdd)
    true = bp(robot.inertial_parameters())
    sigma = np.array([2.0, 0.1])
    rng = np.random.default_rng(19)
    inside = []
    for _ in range(200):
        res = identify(robot, q, qd, qdd, tau + rng.normal(size=tau.shape) * sigma,
                       method=method, weights=weights, base=bp)
        inside.append(np.abs(res.theta_base - true) <= 1.96 * res.std)
    coverage = np.mean(inside, axis=0)
    assert np.all(coverage >= 0.9), coverage
    assert np.all(coverage <= 0.99), coverage


# -- item 10: shapes and excitation bounds ---------------------------------------------------

def test_one_torque_is_not_broadcast_over_many_samples():
    robot = kd.models.planar2r()
    q, qd, qdd = random_motion(robot, 30, seed=0)
    tau = kd.rnea(robot, q, qd, qdd)
    with pytest.raises(ShapeError, match=r"tau: expected shape \(30, 2\), given \(2,\).*not "
                                         "broadcast") as err:
        identify(robot, q, qd, qdd, tau[0])
    assert err.value.name == "tau"
    with pytest.raises(ShapeError, match=r"tau: expected shape \(30, 2\)"):
        identify_energy(robot, np.arange(30) * 0.01, q, qd, tau[:1])


def test_motions_broadcast_but_torques_do_not():
    """qd = qdd = 0 given once for a static experiment is fine (the gravity parameters are
    what it can see: a rank error names q, not tau)."""
    robot = kd.models.planar2r()
    q, _, _ = random_motion(robot, 30, seed=0)
    zero = np.zeros(2)
    tau = kd.rnea(robot, q, np.zeros_like(q), np.zeros_like(q))
    with pytest.raises(ArgumentError, match="rank-deficient") as err:
        identify(robot, q, zero, zero, tau)
    assert err.value.name == "q"


@pytest.mark.parametrize("which,value,match", [(2, 0.0, "qd_max"), (2, -1.0, "qd_max"),
                                               (3, 0.0, "qdd_max"), (2, np.nan, "qd_max"),
                                               (0, -np.inf, "finite lower < upper")])
def test_excitation_limits_must_bound_a_path(which, value, match):
    robot = kd.models.planar2r()
    lim = [np.full(2, -1.0), np.full(2, 1.0), np.full(2, 2.0), np.full(2, 10.0)]
    lim[which] = np.array([lim[which][0], value])
    with pytest.raises(ArgumentError, match=rf"joint 2 \('[^']*'\): .*{match}") as err:
        fourier_excitation(robot, optimize=False, limits=tuple(lim))
    assert err.value.name == "limits"


def test_excitation_needs_enough_samples():
    robot = kd.models.planar2r()
    for samples, harmonics in ((2, 1), (3, 1), (10, 5)):   # rows < p_b, or aliasing
        with pytest.raises(ArgumentError, match="needs at least") as err:
            fourier_excitation(robot, samples=samples, harmonics=harmonics, optimize=False)
        assert err.value.name == "samples"
    ex = fourier_excitation(robot, samples=11, harmonics=5, optimize=False)
    assert np.isfinite(ex.cond)


# -- item 15: drive columns, names, typed errors ---------------------------------------------

def test_excitation_with_drive_columns():
    robot = kd.models.planar2r()
    bp = base_parameters(robot, armature=True, friction=True)
    ex = fourier_excitation(robot, base=bp, optimize=False, samples=40)
    q, qd, qdd = ex(np.arange(40) * ex.period / 40)
    W = kd.regressor(robot, q, qd, qdd, armature=True, friction=True)
    W = W[..., bp.independent].reshape(-1, bp.rank)
    assert ex.cond == pytest.approx(np.linalg.cond(W), rel=1e-6)


def test_built_in_names_are_accepted():
    arm = kd.models.planar2r()
    bp = base_parameters("planar2r")
    assert bp.rank == base_parameters(arm).rank and bp.robot_name == "planar2r"
    q, qd, qdd = random_motion("planar2r", 30, seed=0)
    tau = kd.rnea(arm, q, qd, qdd)
    res = identify("planar2r", q, qd, qdd, tau, base=bp)
    assert res.success and np.allclose(res.theta_base, bp(arm.inertial_parameters()))
    ex = fourier_excitation("planar2r", optimize=False)
    qe, qde, _ = ex(ex.times(rate=50))
    t = ex.times(rate=50)
    te = kd.rnea(arm, *ex(t))
    assert identify_energy("planar2r", t, qe, qde, te).success
    with pytest.raises(ArgumentError, match="unknown built-in model") as err:
        base_parameters("planar9r")
    assert err.value.name == "robot"
    with pytest.raises(ArgumentError) as err:
        identify(42, q, qd, qdd, tau)
    assert err.value.name == "robot"


def test_all_zero_torques_are_an_error():
    robot = kd.models.planar2r()
    q, qd, qdd = random_motion(robot, 30, seed=0)
    for method in ("ols", "wls"):
        with pytest.raises(ArgumentError, match="every one of the 60 torques is 0") as err:
            identify(robot, q, qd, qdd, np.zeros_like(q), method=method)
        assert err.value.name == "tau"


def test_wls_with_a_joint_fitted_exactly():
    """(A guard for the weights' new floor, not an old failure.) A joint with no noise at
    all weighs at most 1e12 times the others, and the estimate stays finite."""
    robot = kd.models.planar2r()
    q, qd, qdd = random_motion(robot, 40, seed=0)
    tau = kd.rnea(robot, q, qd, qdd)
    tau[:, 0] += np.random.default_rng(0).normal(size=40) * 0.5
    res = identify(robot, q, qd, qdd, tau, method="wls")
    assert np.all(np.isfinite(res.theta_base)) and np.all(np.isfinite(res.std))


def test_physical_arguments_are_checked_before_the_solver():
    robot = kd.models.planar2r()
    q, qd, qdd = random_motion(robot, 30, seed=0)
    tau = kd.rnea(robot, q, qd, qdd)
    prior = robot.inertial_parameters().copy()
    prior[3] = np.nan
    with pytest.raises(ShapeError, match="prior: non-finite value nan at index \\(3,\\)"):
        identify(robot, q, qd, qdd, tau, method="physical", prior=prior)
    for name, value in (("regularization", -1e-3), ("regularization", np.nan),
                        ("regularization", "big"), ("margin", -1.0), ("margin", np.inf)):
        with pytest.raises(ArgumentError, match="needs a finite number >= 0") as err:
            identify(robot, q, qd, qdd, tau, method="physical", **{name: value})
        assert err.value.name == name


@pytest.mark.parametrize("seed", ["x", -1, 1.5, [1, 2]])
def test_bad_seeds_are_argument_errors(seed):
    robot = kd.models.planar2r()
    for call in (lambda: base_parameters(robot, seed=seed),
                 lambda: fourier_excitation(robot, seed=seed, optimize=False),
                 lambda: random_motion(robot, 5, seed=seed)):
        with pytest.raises(ArgumentError) as err:
            call()
        assert err.value.name == "seed"


def test_good_seeds_still_work():
    robot = kd.models.planar2r()
    assert base_parameters(robot, seed=None).rank == 6
    assert base_parameters(robot, seed=np.random.default_rng(5)).rank == 6
    assert base_parameters(robot, seed=np.int64(3)).rank == 6
    with pytest.raises(ArgumentError) as err:
        base_parameters(robot, armature=1)
    assert err.value.name == "armature"
