"""What the simulation loop takes from outside, on the layer's kernels: the plant's forward
dynamics and energies, and the controller model's gravity, inverse dynamics and energies.

The loop (:mod:`kinedyn.control._kernels`) is one template. Its text below the line
``PLUGS_END`` is the same in every instance; above it, an instance imports these names from
here (the package's loop, and the loop of one law on any robot), or defines them with the
same signatures from code generated for one robot (:mod:`kinedyn.control._codegen`), where
the law's dynamics may leave ``cos q, sin q`` in ``R[6:8]`` for the plant's ABA at the same
``q``. Here ``R`` is accepted and unused.

Signatures (``J, G`` the plant, ``Jc, Gc`` the controller's model, ``ws`` the caller's
workspace, :func:`kinedyn.compiled.workspace`; each returns the kernel's status, the
energies their value in joules, written through ``W`` ``(1, 1)``):

- ``plant_aba(J, G, q, qd, tau, flags, qdd, R, ws)``
- ``plant_kinetic(J, G, q, qd, W, ws)``, ``plant_potential(J, G, q, W, ws)``
- ``model_gravity(Jc, Gc, q, tau, R, ws)``
- ``model_rnea(Jc, Gc, q, qd, qdd, tau, R, ws)`` (rigid bodies: no drive terms)
- ``model_kinetic(Jc, Gc, q, qd, W, ws)``, ``model_potential(Jc, Gc, q, W, ws)``

and two constants that prune the loop at compile time: ``LAW`` (the one controller code the
instance runs, or ``ANY_LAW``) and ``CLAMP`` (whether it has the hard stops' impulse).
"""
from __future__ import annotations

from kinedyn.dynamics._kernels import aba_ws, gravity_ws, kinetic_ws, potential_ws, rnea_ws
from kinedyn.kernels._jit import kernel

__all__ = ["ANY_LAW", "LAW", "CLAMP", "plant_aba", "plant_kinetic", "plant_potential",
           "model_gravity", "model_rnea", "model_kinetic", "model_potential"]

ANY_LAW = -1
LAW = ANY_LAW  # the package's loop runs every law ...
CLAMP = True   # ... and the hard stops


@kernel(refcount=False, internal=True)
def plant_aba(J, G, q, qd, tau, flags, qdd, R, ws):
    return aba_ws(J, G, q, qd, tau, flags, qdd, ws)


@kernel(refcount=False, internal=True)
def plant_kinetic(J, G, q, qd, W, ws):
    kinetic_ws(J, G, q, qd, 0, W[0], ws)
    return W[0, 0]


@kernel(refcount=False, internal=True)
def plant_potential(J, G, q, W, ws):
    potential_ws(J, G, q, 0, W[0], ws)
    return W[0, 0]


@kernel(refcount=False, internal=True)
def model_gravity(Jc, Gc, q, tau, R, ws):
    return gravity_ws(Jc, Gc, q, 0, tau, ws)


@kernel(refcount=False, internal=True)
def model_rnea(Jc, Gc, q, qd, qdd, tau, R, ws):
    return rnea_ws(Jc, Gc, q, qd, qdd, 0, tau, ws)


model_kinetic = plant_kinetic      # (one robot's energies: which robot is the caller's)
model_potential = plant_potential
