"""Entry checks shared by the public wrappers: shape, dtype and finiteness, done once."""
from __future__ import annotations

import numpy as np

from kinedyn.errors import ShapeError


def joint_array(x, n: int, name: str) -> np.ndarray:
    """``x`` as a C-contiguous float64 array of shape ``(..., n)``, finite.

    Raises ShapeError naming the argument, the expected and the given shape.
    """
    if type(x) is not np.ndarray or x.dtype != np.float64 or not x.flags.c_contiguous:
        try:
            x = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError):
            raise ShapeError(name, f"(..., {n})", None,
                             f"not a numeric array: {x!r:.80}") from None
    if x.ndim == 0 or x.shape[-1] != n:
        raise ShapeError(name, f"(..., {n})", x.shape)
    return x if x.flags.c_contiguous else np.ascontiguousarray(x)


def not_finite(name: str, x: np.ndarray) -> ShapeError:
    """The error for an input holding NaN or inf (the kernels detect it)."""
    bad = np.argwhere(~np.isfinite(x))
    where = tuple(int(i) for i in bad[0]) if len(bad) else ()
    value = float(x[where]) if where else x
    return ShapeError(name, "finite values", None,
                      f"non-finite value {value} at index {where} (shape {x.shape})")


def batch_pair(a: np.ndarray, b: np.ndarray, names: tuple[str, str]):
    """Broadcast two ``(..., n)`` arrays to a common batch shape (C-contiguous copies)."""
    if a.shape == b.shape:
        return a, b
    try:
        shape = np.broadcast_shapes(a.shape, b.shape)
    except ValueError:
        raise ShapeError(names[1], f"broadcastable with {names[0]} {a.shape}", b.shape) from None
    return (np.ascontiguousarray(np.broadcast_to(a, shape)),
            np.ascontiguousarray(np.broadcast_to(b, shape)))
