"""Entry checks shared by the public wrappers: shape, dtype and finiteness, done once."""
from __future__ import annotations

import numpy as np

from kinedyn.errors import ArgumentError, ShapeError


def joint_array(x, n: int, name: str) -> np.ndarray:
    """``x`` as a C-contiguous float64 array of shape ``(..., n)``, finite.

    Raises ShapeError naming the argument, the expected and the given shape.
    """
    if type(x) is not np.ndarray or x.dtype != np.float64 or not x.flags.c_contiguous:
        raw = x
        try:
            x = np.asarray(x)
            # Integers and floats are numbers; complex, bool and text are not joint values,
            # and casting them would be a guess.
            if x.dtype.kind not in "fiu" and x.dtype != object:
                raise TypeError(f"dtype {x.dtype}")
            x = np.asarray(x, dtype=np.float64)
        except (TypeError, ValueError) as exc:
            raise ShapeError(name, f"(..., {n})", None,
                             f"not a real numeric array ({exc}): {raw!r:.80}") from None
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


# -- scalar options and pose targets (inverse kinematics) ------------------------------------

def _real(x):
    """``x`` as a Python float/int if it is a real number (0-d numeric arrays included),
    else None; bool is not a number here."""
    if isinstance(x, (bool, np.bool_)):
        return None
    if isinstance(x, (int, float, np.integer, np.floating)):
        return x
    if isinstance(x, np.ndarray) and x.ndim == 0 and x.dtype.kind in "fiu":
        return x.item()
    return None


def positive_number(x, name: str) -> float:
    """``x`` as a positive finite float; ArgumentError naming ``name`` otherwise."""
    if type(x) is float and 0.0 < x < float("inf"):  # the common case, cheaply
        return x
    v = _real(x)
    if v is None or not (0.0 < v < float("inf")):
        raise ArgumentError(name, x, f"must be a positive finite number, given {x!r:.80}")
    return float(v)


def whole_number(x, name: str, *, none: bool = False, minimum: int | None = 0) -> int | None:
    """``x`` as an int (an integral float such as ``50.0`` counts), at least ``minimum``;
    None passes through when ``none``. ArgumentError naming ``name`` otherwise."""
    if type(x) is int and (minimum is None or x >= minimum):  # the common case, cheaply
        return x
    if x is None and none:
        return None
    v = _real(x)
    if v is not None and isinstance(v, float):
        v = int(v) if np.isfinite(v) and v == int(v) else None
    if v is None or (minimum is not None and v < minimum):
        what = "an int" if minimum is None else ("a non-negative int" if minimum == 0
                                                 else f"an int >= {minimum}")
        raise ArgumentError(name, x, f"must be {what}{' or None' if none else ''}, "
                            f"given {x!r:.80}")
    return int(v)


# How far from orthonormal a pose target's rotation may be [-] (kd.ik, kd.ik_analytic).
RIGID_TOL = 1e-6


def pose_target_error(X, name: str = "target", tol: float = RIGID_TOL,
                      rigid: bool = True) -> ShapeError | None:
    """The error for the first pose of ``X`` ``(..., 4, 4)`` that is not a finite rigid pose
    (rotation orthonormal with det +1 within ``tol``, when ``rigid``; last row exactly
    ``[0, 0, 0, 1]``), or None when every one is.

    Plain numpy: callers with a fast detector call it only to word the error.
    """
    X = np.asarray(X, dtype=np.float64)
    if not np.all(np.isfinite(X)):
        return not_finite(name, X)
    batch = X.shape[:-2]
    flat = X.reshape(-1, 4, 4)
    bad_row = np.any(flat[:, 3] != (0.0, 0.0, 0.0, 1.0), axis=-1)
    bad = bad_row.copy()
    if rigid:
        R = flat[:, :3, :3]
        off = np.max(np.abs(np.swapaxes(R, -1, -2) @ R - np.eye(3)), axis=(-2, -1))
        bad |= (off > tol) | (np.abs(np.linalg.det(R) - 1.0) > tol)
    if not np.any(bad):
        return None
    k = int(np.argmax(bad))
    which = (f"target {tuple(int(i) for i in np.unravel_index(k, batch))}" if batch
             else "the target")
    if bad_row[k]:
        why = f"{which} has last row {flat[k, 3].tolist()}, not [0, 0, 0, 1]"
    else:
        why = f"{which} has a rotation that is not orthonormal with det +1 within {tol:g}"
    return ShapeError(name, "a rigid pose (..., 4, 4)", None,
                      f"not a rigid pose (orthonormal rotation, det +1, last row "
                      f"[0, 0, 0, 1]): {why}")
