"""Analytic derivatives of the dynamics: of inverse and forward dynamics, of ``g`` and of
``M``, ``M^-1``, and the linearisation of the state equation (for LQR).

All compiled (numba), O(n^2) per configuration (``dM/dq``, whose output alone is ``n^3``,
and the products with ``M^-1`` excepted), batched over leading dimensions, and exact: no
finite differences anywhere. The recursions follow Carpentier & Mansard, "Analytical
Derivatives of Rigid Body Dynamics Algorithms", Robotics: Science and Systems (2018), and the
composite-body closed forms of Singh, Russell & Wensing, "Efficient Analytical Derivatives of
Rigid-Body Dynamics using Spatial Vector Algebra", IEEE RA-L (2022), written in the base
frame; :mod:`kinedyn.dynamics._derivative_kernels` derives each formula.

The tuple results are :class:`~typing.NamedTuple` s: they unpack as the tuples of the API
(``dtau_dq, dtau_dqd = rnea_derivatives(...)``) and name their fields. Their fields are
views of one stacked array, which is what their kernel writes (and what ``out=`` takes).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from kinedyn._call import _out, numeric
from kinedyn.dynamics import _derivative_kernels as D
from kinedyn.errors import ModelError

ARMATURE, FRICTION = D.ARMATURE, D.FRICTION

__all__ = ["RneaDerivatives", "ForwardDynamicsDerivatives", "Linearization",
           "rnea_derivatives", "forward_dynamics_derivatives", "gravity_jacobian",
           "mass_matrix_derivatives", "mass_matrix_dot", "mass_matrix_inverse", "linearize"]


class RneaDerivatives(NamedTuple):
    """Partial derivatives of inverse dynamics ``tau(q, qd, qdd)``.

    Attributes:
        dtau_dq: ``(..., n, n)``, ``[..., i, j] = d tau_i / d q_j`` [N m/rad, N/m, ...].
        dtau_dqd: ``(..., n, n)``, ``[..., i, j] = d tau_i / d qd_j`` [N m s/rad, ...].
    """

    dtau_dq: np.ndarray
    dtau_dqd: np.ndarray


class ForwardDynamicsDerivatives(NamedTuple):
    """Partial derivatives of forward dynamics ``qdd(q, qd, tau)``.

    Attributes:
        dqdd_dq: ``(..., n, n)``, ``[..., i, j] = d qdd_i / d q_j`` [1/s^2].
        dqdd_dqd: ``(..., n, n)``, ``[..., i, j] = d qdd_i / d qd_j`` [1/s].
        Minv: ``(..., n, n)``, ``M^-1 = d qdd / d tau`` [1/(kg m^2), ...].
    """

    dqdd_dq: np.ndarray
    dqdd_dqd: np.ndarray
    Minv: np.ndarray


class Linearization(NamedTuple):
    """The state equation ``xdot = f(x, tau)``, ``x = [q; qd]``, linearised at a point:
    ``d xdot = A dx + B d tau``.

    Attributes:
        A: ``(..., 2n, 2n)`` ``[[0, 1], [d qdd/d q, d qdd/d qd]]``.
        B: ``(..., 2n, n)`` ``[[0], [M^-1]]``.
    """

    A: np.ndarray
    B: np.ndarray


FLAGS = {"armature": ARMATURE, "friction": FRICTION}


def _singular(robot, status: int, q) -> ModelError:
    joint = robot.joints[status - 1].name
    return ModelError(f"robot {robot.name!r}: the mass matrix is singular at q = "
                      f"{np.round(q, 6).tolist()}: joint {joint!r} moves no inertia that the "
                      "other joints do not (a massless end of the chain, or point masses at a "
                      "singular configuration?)", joint, q)


@numeric(D.rnea_derivatives_ws, "(2, n, n)", flags=FLAGS)
def _rnea_derivatives(robot, q, qd, qdd, *, armature=False, friction=False, out=None):
    """``(..., 2, n, n)``: ``[..., 0, :, :] = d tau/d q``, ``[..., 1, :, :] = d tau/d qd``."""


def rnea_derivatives(robot, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike, *,
                     armature: bool = False, friction: bool = False,
                     out=None) -> RneaDerivatives:
    """Partial derivatives ``(d tau/d q, d tau/d qd)`` of inverse dynamics
    ``tau = M(q) qdd + C(q, qd) qd + g(q)`` (:func:`kinedyn.rnea`), analytic, O(n^2).

    The recursive algorithm of Carpentier & Mansard (RSS 2018), with the composite-body
    closed forms of Singh, Russell & Wensing (RA-L 2022), in the base frame: one sweep
    out (velocities, accelerations, forces, the rates of the screws) and one back
    (composite inertias, their rates, momenta and forces), then two 6-vector dot products per
    entry (see :mod:`kinedyn.dynamics._derivative_kernels`). ``d tau/d q`` includes gravity.

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s].
        qdd: ``(..., n)`` joint accelerations [rad/s^2 or m/s^2]; the three broadcast.
        armature: the flag of :func:`kinedyn.rnea`; ``armature * qdd`` depends on neither
            ``q`` nor ``qd``, so it changes nothing here (accepted for symmetry).
        friction: the flag of :func:`kinedyn.rnea`: adds the viscous ``damping`` to
            ``d tau_i/d qd_i``. Coulomb friction ``friction * sign(qd)`` is taken with zero
            derivative (its derivative where it has one; at ``qd_i = 0`` it has none).
        out: optional ``(..., 2, n, n)`` float64 C-contiguous array to write into; the
            result's fields are its views ``out[..., 0, :, :]`` and ``out[..., 1, :, :]``.

    Returns:
        :class:`RneaDerivatives` ``(dtau_dq, dtau_dqd)``, each ``(..., n, n)`` with
        ``[..., i, j] = d tau_i / d x_j``.

    Raises:
        ShapeError: a wrong last dimension, batch shapes that do not broadcast, or NaN/inf
            (naming the argument).

    >>> import kinedyn as kd
    >>> from kinedyn.dynamics.derivatives import rnea_derivatives
    >>> arm = kd.models.planar2r()
    >>> dq, dqd = rnea_derivatives(arm, [np.pi / 2, 0.0], [0.0, 0.0], [0.0, 0.0])
    >>> dq.round(6)                          # at rest only gravity varies: dg/dq
    array([[-19.62 ,  -4.905],
           [ -4.905,  -4.905]])
    >>> bool(np.all(dqd == 0.0))
    True
    """
    res = _rnea_derivatives(robot, q, qd, qdd, armature=armature, friction=friction, out=out)
    if res.ndim == 3:  # one configuration: plain indexing is the cheaper view
        return RneaDerivatives(res[0], res[1])
    return RneaDerivatives(res[..., 0, :, :], res[..., 1, :, :])


@numeric(D.gravity_jacobian_ws, "(n, n)")
def gravity_jacobian(robot, q: ArrayLike, *, out=None) -> np.ndarray:
    """``d g / d q``: the Jacobian of the gravity torques :func:`kinedyn.gravity_vector`,
    analytic, O(n^2) (:func:`rnea_derivatives` at rest, where only masses and first
    moments enter). It is symmetric: ``g = dP/dq`` for the potential energy ``P``.

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        out: optional ``(..., n, n)`` float64 array to write into (returned).

    Returns:
        ``(..., n, n)`` with ``[..., i, j] = d g_i / d q_j`` [N m/rad, N/m, ...].

    Raises:
        ShapeError: a wrong last dimension or NaN/inf in ``q``.

    >>> import kinedyn as kd
    >>> from kinedyn.dynamics.derivatives import gravity_jacobian
    >>> gravity_jacobian(kd.models.planar2r(), [np.pi / 2, 0.0]).round(6)
    array([[-19.62 ,  -4.905],
           [ -4.905,  -4.905]])
    """


@numeric(D.mass_derivatives_ws, "(n, n, n)")
def mass_matrix_derivatives(robot, q: ArrayLike, *, out=None) -> np.ndarray:
    """``d M / d q_k`` for every joint ``k``, analytic (rigid turns of the composite
    inertias; no finite differences): ``(..., n, n, n)``, ``n^3`` entries, each one or two
    6-vector products.

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        out: optional ``(..., n, n, n)`` float64 array to write into (returned).

    Returns:
        ``(..., n, n, n)`` with ``[..., k, i, j] = d M_ij / d q_k`` [kg m^2/rad, ...]; each
        ``[..., k, :, :]`` is symmetric. Armature is a constant and does not appear.

    Raises:
        ShapeError: a wrong last dimension or NaN/inf in ``q``.

    >>> import kinedyn as kd
    >>> from kinedyn.dynamics.derivatives import mass_matrix_derivatives
    >>> dM = mass_matrix_derivatives(kd.models.planar2r(), [0.0, np.pi / 2])
    >>> dM[1].round(6)            # M depends on q2 alone: -m2 l1 lc2 sin q2 [[2, 1], [1, 0]]
    array([[-1. , -0.5],
           [-0.5,  0. ]])
    >>> bool(np.all(dM[0] == 0.0))
    True
    """


@numeric(D.mass_dot_ws, "(n, n)")
def mass_matrix_dot(robot, q: ArrayLike, qd: ArrayLike, *, out=None) -> np.ndarray:
    """The exact time derivative ``Mdot(q, qd) = sum_k dM/dq_k qd_k``, O(n^2), from the
    rates of the joint screws and composite inertias. It equals ``C + C^T`` for the
    Christoffel :func:`kinedyn.coriolis_matrix` (SPEC.md property 3).

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s]; broadcast with ``q``.
        out: optional ``(..., n, n)`` float64 array to write into (returned).

    Returns:
        ``(..., n, n)`` symmetric [kg m^2/s, ...].

    Raises:
        ShapeError: a wrong last dimension, batch shapes that do not broadcast, or NaN/inf.

    >>> import kinedyn as kd
    >>> from kinedyn.dynamics.derivatives import mass_matrix_dot
    >>> mass_matrix_dot(kd.models.planar2r(), [0.0, np.pi / 2], [0.0, 1.0]).round(6)
    array([[-1. , -0.5],
           [-0.5,  0. ]])
    """


@numeric(D.mass_inverse_ws, "(n, n)", flags={"armature": ARMATURE}, failure=_singular)
def mass_matrix_inverse(robot, q: ArrayLike, *, armature: bool = False,
                        out=None) -> np.ndarray:
    """``M(q)^-1``, by the Cholesky factor of the composite-inertia (CRBA) mass matrix, in
    the compiled kernel.

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        armature: invert ``M + diag(armature)`` (as :func:`kinedyn.mass_matrix` with the
            flag).
        out: optional ``(..., n, n)`` float64 array to write into (returned).

    Returns:
        ``(..., n, n)`` symmetric positive definite [1/(kg m^2), ...].

    Raises:
        ShapeError: a wrong last dimension or NaN/inf in ``q``.
        ModelError: ``M`` is singular to working precision (no inertia moves with some
            joint: a Cholesky pivot below ``16 n eps`` of its diagonal entry), naming the
            joint and the first singular configuration.

    >>> import kinedyn as kd
    >>> from kinedyn.dynamics.derivatives import mass_matrix_inverse
    >>> arm = kd.models.planar2r()
    >>> (mass_matrix_inverse(arm, [0.0, 0.0]) @ kd.mass_matrix(arm, [0.0, 0.0])).round(12) + 0.0
    array([[1., 0.],
           [0., 1.]])
    """


@numeric(D.forward_derivatives_ws, "(3, n, n)", flags=FLAGS, failure=_singular)
def _forward_dynamics_derivatives(robot, q, qd, tau, *, armature=False, friction=False,
                                  out=None):
    """``(..., 3, n, n)``: ``d qdd/d q``, ``d qdd/d qd``, ``M^-1`` along axis -3."""


def forward_dynamics_derivatives(robot, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, *,
                                 armature: bool = False, friction: bool = False,
                                 out=None) -> ForwardDynamicsDerivatives:
    """Partial derivatives of forward dynamics ``qdd = FD(q, qd, tau)``
    (:func:`kinedyn.forward_dynamics`), analytic.

    As Pinocchio's ``computeABADerivatives``, differentiating the identity
    ``ID(q, qd, FD(q, qd, tau)) = tau``: ``d qdd/d x = -M^-1 d ID/d x`` at ``qdd`` (``x = q,
    qd``; :func:`rnea_derivatives` with the same flags) and ``d qdd/d tau = M^-1``, from the
    Cholesky factor of ``M``, which also gives ``qdd`` itself (equal to
    :func:`kinedyn.forward_dynamics`'s to rounding). O(n^2) for the derivatives of ``ID``,
    plus the ``n^3`` of the factor and of the products with ``M^-1``.

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s].
        tau: ``(..., n)`` joint torques [N m] or forces [N]; the three broadcast.
        armature: the flag of :func:`kinedyn.forward_dynamics`: ``M + diag(armature)``.
        friction: the flag of :func:`kinedyn.forward_dynamics`: viscous damping enters
            ``d qdd/d qd`` (``-M^-1 diag(damping)``); Coulomb friction has zero derivative
            (see :func:`rnea_derivatives`).
        out: optional ``(..., 3, n, n)`` float64 C-contiguous array to write into; the
            result's fields are its views ``out[..., k, :, :]``, ``k = 0, 1, 2``.

    Returns:
        :class:`ForwardDynamicsDerivatives` ``(dqdd_dq, dqdd_dqd, Minv)``, each
        ``(..., n, n)``.

    Raises:
        ShapeError: a wrong last dimension, batch shapes that do not broadcast, or NaN/inf.
        ModelError: ``M`` is singular to working precision (no inertia moves with some
            joint: a Cholesky pivot below ``16 n eps`` of its diagonal entry), naming the
            joint and the first singular configuration.

    >>> import kinedyn as kd
    >>> from kinedyn.dynamics.derivatives import forward_dynamics_derivatives, rnea_derivatives
    >>> arm = kd.models.planar2r()
    >>> q, rest = [np.pi / 2, 0.0], [0.0, 0.0]
    >>> d = forward_dynamics_derivatives(arm, q, rest, rest)
    >>> bool(np.allclose(d.dqdd_dq, -d.Minv @ rnea_derivatives(arm, q, rest, rest).dtau_dq))
    True
    >>> d.dqdd_dq.round(4)           # the upright arm falls away from the vertical
    array([[ 12.6129, -12.6129],
           [-16.8171,  46.2471]])
    """
    res = _forward_dynamics_derivatives(robot, q, qd, tau, armature=armature,
                                        friction=friction, out=out)
    if res.ndim == 3:
        return ForwardDynamicsDerivatives(res[0], res[1], res[2])
    return ForwardDynamicsDerivatives(res[..., 0, :, :], res[..., 1, :, :], res[..., 2, :, :])


def linearize(robot, q: ArrayLike, qd: ArrayLike, tau: ArrayLike, *, armature: bool = False,
              friction: bool = False, out=None) -> Linearization:
    """The state-space linearisation ``(A, B)`` of the robot's dynamics at ``(q, qd, tau)``.

    With the state ``x = [q; qd]`` and ``xdot = [qd; FD(q, qd, tau)]``
    (:func:`kinedyn.forward_dynamics`), ``d xdot = A dx + B d tau`` to first order, with
    ``A = [[0, 1], [d qdd/d q, d qdd/d qd]]`` and ``B = [[0], [M^-1]]``, from
    :func:`forward_dynamics_derivatives` (analytic). At an equilibrium ``(q*, 0, g(q*))``
    this is the model for LQR: ``tau = g(q*) - K (x - x*)`` with ``K`` from the Riccati
    equation (``examples/lqr_planar2r.py`` balances the planar arm upright).

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        qd: ``(..., n)`` joint velocities [rad/s or m/s].
        tau: ``(..., n)`` joint torques [N m] or forces [N]; the three broadcast.
        armature, friction: the flags of :func:`kinedyn.forward_dynamics`.
        out: optional ``(..., 2n, 3n)`` float64 C-contiguous array to write ``[A | B]``
            into; the result's fields are its views ``out[..., :2n]`` and ``out[..., 2n:]``.

    Returns:
        :class:`Linearization` ``(A, B)``: ``A`` ``(..., 2n, 2n)``, ``B`` ``(..., 2n, n)``,
        rows and columns ordered ``[q; qd]``; views of one ``(..., 2n, 3n)`` array
        ``[A | B]``, as ``out=`` takes it.

    Raises:
        ShapeError: a wrong last dimension, batch shapes that do not broadcast, NaN/inf, or
            an ``out`` of the wrong shape, dtype or layout.
        ModelError: ``M`` is singular, naming the joint.

    The upright planar arm, stabilised by LQR (``scipy.linalg.solve_continuous_are``):

    >>> import kinedyn as kd
    >>> from scipy.linalg import solve_continuous_are
    >>> from kinedyn.dynamics.derivatives import linearize
    >>> arm = kd.models.planar2r()
    >>> q_up = np.array([np.pi / 2, 0.0])        # gravity is along -x2: straight up
    >>> A, B = linearize(arm, q_up, [0.0, 0.0], kd.gravity_vector(arm, q_up))
    >>> bool(np.max(np.linalg.eigvals(A).real) > 0)           # unstable open loop
    True
    >>> Q, R = np.eye(4), np.eye(2)
    >>> P = solve_continuous_are(A, B, Q, R)
    >>> K = np.linalg.solve(R, B.T @ P)                       # tau = g(q*) - K (x - x*)
    >>> bool(np.max(np.linalg.eigvals(A - B @ K).real) < 0)   # stable closed loop
    True
    """
    d = forward_dynamics_derivatives(robot, q, qd, tau, armature=armature,
                                     friction=friction)
    n = d.Minv.shape[-1]
    # one array [A | B], as the other tuple results are views of one stacked array
    AB = _out(out, d.Minv.shape[:-2] + (2 * n, 3 * n))
    AB[..., :n, :] = 0.0
    AB[..., :n, n:2 * n] = np.eye(n)
    AB[..., n:, :n] = d.dqdd_dq
    AB[..., n:, n:2 * n] = d.dqdd_dqd
    AB[..., n:, 2 * n:] = d.Minv
    return Linearization(AB[..., :2 * n], AB[..., 2 * n:])
