"""Reference regressors built column by column from RNEA and the energies (test oracle).

The dynamics is linear in the inertial parameters ``θ`` (gravity included: it multiplies the
masses and first moments), so column ``j`` of ``Y(q, q̇, q̈)`` is the RNEA torque of the same
kinematic chain with ``θ`` replaced by the unit vector ``e_j``; likewise for the kinetic and
potential energy regressors. Slow (10 n kernel calls) and obviously right, which is what an
oracle for the compiled regressor should be. The kernels are the layer's single-configuration
ones (``kernel(J, G, x_1, ..., x_m, flags, out) -> status``, status 0 when done) with
``flags = 0``: no drive terms (armature, friction), which are not inertial parameters.
"""
from __future__ import annotations

import numpy as np

from kinedyn.compiled import C_INERTIA, compiled, workspace
from kinedyn.dynamics import _kernels as K


def _unit_models(robot):
    """The packed joint array with ``θ = e_j``, for each ``j`` in ``range(10 n)``."""
    c = compiled(robot)
    for j in range(10 * c.n):
        J = np.array(c.J)  # writable copy of the read-only packed array
        J[:, C_INERTIA:C_INERTIA + 10] = 0.0
        J[j // 10, C_INERTIA + j % 10] = 1.0
        yield j, J, c.G


def _flat(robot, *xs):
    xs = [np.asarray(x, dtype=float) for x in xs]
    shape = np.broadcast_shapes(*(x.shape for x in xs))
    assert shape[-1] == robot.n
    flat = [np.ascontiguousarray(np.broadcast_to(x, shape)).reshape(-1, robot.n) for x in xs]
    return shape[:-1], flat


def regressor_oracle(robot, q, qd, qdd):
    """``Y`` ``(..., n, 10 n)`` with ``Y @ robot.inertial_parameters() == rnea(robot, q, qd, qdd)``
    (rigid-body terms only)."""
    batch, (fq, fqd, fqdd) = _flat(robot, q, qd, qdd)
    n = robot.n
    Y = np.empty((fq.shape[0], n, 10 * n))
    col = np.empty(n)
    ws = workspace(n)
    for j, J, G in _unit_models(robot):
        for k in range(fq.shape[0]):
            assert K.rnea_ws(J, G, fq[k], fqd[k], fqdd[k], 0, col, ws) == 0
            Y[k, :, j] = col
    return Y.reshape(batch + (n, 10 * n))


def kinetic_energy_regressor_oracle(robot, q, qd):
    """``y_K`` ``(..., 10 n)`` with ``y_K @ θ == kinetic_energy(robot, q, qd)``."""
    batch, (fq, fqd) = _flat(robot, q, qd)
    y = np.empty((fq.shape[0], 10 * robot.n))
    out = np.empty(1)
    ws = workspace(robot.n)
    for j, J, G in _unit_models(robot):
        for k in range(fq.shape[0]):
            assert K.kinetic_ws(J, G, fq[k], fqd[k], 0, out, ws) == 0
            y[k, j] = out[0]
    return y.reshape(batch + (10 * robot.n,))


def potential_energy_regressor_oracle(robot, q):
    """``y_P`` ``(..., 10 n)`` with ``y_P @ θ == potential_energy(robot, q)``."""
    batch, (fq,) = _flat(robot, q)
    y = np.empty((fq.shape[0], 10 * robot.n))
    out = np.empty(1)
    ws = workspace(robot.n)
    for j, J, G in _unit_models(robot):
        for k in range(fq.shape[0]):
            assert K.potential_ws(J, G, fq[k], 0, out, ws) == 0
            y[k, j] = out[0]
    return y.reshape(batch + (10 * robot.n,))
