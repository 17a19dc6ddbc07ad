"""The one kernel layer under kinematics, dynamics, IK and the compiled simulation.

Modules, bottom up: :mod:`~kinedyn.kernels._jit` (the ``kernel`` decorator: numba with a
disk cache that cannot fail import), :mod:`~kinedyn.kernels.algebra` (spatial algebra on
tuples), :mod:`~kinedyn.kernels.joint` (link poses, joint screws, inertias in the base),
:mod:`~kinedyn.kernels.passes` (the kinematic passes that algorithms start from) and
:mod:`~kinedyn.kernels.batch` (the batched twin of any single-configuration kernel).

Conventions: spatial vectors are ``[linear; angular]`` 6-tuples (Pinocchio's order;
Featherstone writes ``[angular; linear]``), poses 12-tuples (rotation row-major, then
position), inertias their 10 parameters (:mod:`kinedyn.compiled`). Every algorithm kernel
has the signature ``kernel(J, G, x_1, ..., x_m, flags, out, ws) -> status`` for one
configuration in the caller's workspace ``ws`` (:func:`kinedyn.compiled.workspace`, where
each kernel lays out its scratch in named columns: no kernel allocates), status 0 when
done, :data:`NONFINITE` when an input holds NaN or inf (checked in the kernel, in one
compiled pass), :data:`OVERFLOW` when finite inputs gave a result that is not, and
positive codes of its own.

Glossary against Featherstone's *Rigid Body Dynamics Algorithms* (2008) and spatial_v2:

==================== =================================================================
kinedyn              Featherstone
==================== =================================================================
``mcross(v, m)``     ``crm(v) * m``, motion cross product ``v x m``
``fcross(v, f)``     ``crf(v) * f``, force cross product ``v x* f``
``imul(I, v)``       ``I * v`` with ``I = mcI(m, c, Ic)`` (parameters about the origin)
``joint_local``      ``XJ * Xtree`` as a pose of the child in the parent
``motion_in(X, m)``  ``Xup * m`` (parent motion in child coordinates)
``force_out(X, f)``  ``Xup' * f`` (child force in parent coordinates)
``screw_local``      ``S`` (motion subspace) in link coordinates
``screw_world``      ``S`` in base coordinates (the "fixed-frame" form)
``link_pass``        the forward sweep of RNEA: ``Xup``, ``v``, ``a``
==================== =================================================================
"""

NONFINITE = -1
# The inputs were finite but the result is not (a velocity of 1e160 squared): no answer in
# float64, which the call path reports rather than returning inf or NaN.
OVERFLOW = -2

__all__ = ["NONFINITE", "OVERFLOW"]
