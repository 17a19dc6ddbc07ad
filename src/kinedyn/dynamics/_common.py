"""Entry checks and batching shared by the dynamics wrappers (lean: they run on every call)."""
from __future__ import annotations

import numpy as np

from kinedyn._fastcall import FAST, fast  # noqa: F401  (re-exported to the wrappers)
from kinedyn._validate import joint_array, not_finite
from kinedyn.compiled import C_ARMATURE
from kinedyn.errors import ShapeError

# The wrappers' fast path (one float64 vector per argument) tests ``type(x) is ND and
# x.dtype is F64`` inline: identity tests cost a few ns, ``joint_array`` a few hundred.
ND = np.ndarray
F64 = np.dtype(np.float64)

def arrays(n: int, values: tuple, names: tuple[str, ...]) -> list[np.ndarray]:
    """Each value as a C-contiguous float64 ``(..., n)`` array (ShapeError names the culprit)."""
    return [joint_array(x, n, name) for x, name in zip(values, names)]


def broadcast(xs: list[np.ndarray], names: tuple[str, ...]):
    """``xs`` broadcast to one batch shape and flattened to ``(N, n)`` C-contiguous arrays.

    Returns ``(batch_shape, flat_arrays)``. A batch mismatch raises ShapeError naming the
    first argument that does not fit the others.
    """
    shape = xs[0].shape
    for x, name in zip(xs[1:], names[1:]):
        if x.shape != shape:
            try:
                shape = np.broadcast_shapes(shape, x.shape)
            except ValueError:
                raise ShapeError(name, f"broadcastable with {names[0]} {xs[0].shape}", x.shape,
                                 "batch dimensions do not broadcast") from None
    n = shape[-1]
    flat = [np.ascontiguousarray(np.broadcast_to(x, shape)).reshape(-1, n)
            if x.shape != shape else x.reshape(-1, n) for x in xs]
    return shape[:-1], flat


def culprit(xs, names) -> ShapeError:
    """The error for the first argument holding NaN or inf."""
    for x, name in zip(xs, names):
        if not np.all(np.isfinite(x)):
            return not_finite(name, x)
    return not_finite(names[0], xs[0])  # pragma: no cover (a kernel flagged it)


def armature(c) -> np.ndarray:
    """``(n,)`` reflected rotor inertias of the packed robot ``c``."""
    return c.J[:, C_ARMATURE]
