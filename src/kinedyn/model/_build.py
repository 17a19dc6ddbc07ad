"""Helpers shared by the model's modules (robot, dh, urdf): number coercion, frozen arrays,
rigid-transform and inertia checks, and the DH row.

This module imports nothing else of :mod:`kinedyn.model`, so that ``robot``, ``dh`` and
``urdf`` all take from it and the package has no import cycle.
"""
from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from decimal import Decimal
from fractions import Fraction
from typing import Any

import numpy as np

from kinedyn.errors import ModelError

__all__ = ["JOINT_KINDS", "MAX_LENGTH", "INERTIA_ATOL", "DHRow", "check_inertia",
           "check_rigid", "is_symbolic", "to_exact", "to_real"]

JOINT_KINDS = ("revolute", "prismatic", "helical")

#: Largest length [m] a model may hold (joint origins and axis points, tool offset, centres of
#: mass). Beyond it the dynamics' products (``m c^2``, ``I qd^2``, the pose chains) leave
#: double precision's useful range long before they overflow, and no manipulator is a
#: thousand kilometres long: a larger value is a unit or typing error.
MAX_LENGTH = 1e6

#: Absolute floor [kg m^2] of the inertia checks' tolerance. URDFs print inertias with a few
#: decimals and sometimes leave crumbs such as iCub's ``ixz = 2.4e-35`` in an otherwise zero
#: tensor; a relative tolerance alone calls those impossible. 1e-12 kg m^2 is a gram at a
#: micrometre, far below any physical link.
INERTIA_ATOL = 1e-12

# Rotation parts of rigid transforms must be orthonormal to this (URDF rpy strings printed to
# 9 digits, such as rpy="1.570796325", still pass: they are rotations, merely not exactly
# the intended ones).
_RIGID_TOL = 1e-9


def _is_sympy(x: Any) -> bool:
    return hasattr(x, "free_symbols") and hasattr(x, "subs")


def is_symbolic(*values: Any) -> bool:
    """True when some value (scalar or array) holds a sympy expression with free symbols."""
    for v in values:
        arr = np.asarray(v, dtype=object) if not isinstance(v, np.ndarray) else v
        if arr.dtype == object and any(_is_sympy(x) and x.free_symbols for x in arr.flat):
            return True
    return False


def _has_sympy(*values: Any) -> bool:
    """True when some value holds any sympy object (a number such as ``sp.pi / 2`` too)."""
    for v in values:
        arr = np.asarray(v, dtype=object) if not isinstance(v, np.ndarray) else v
        if arr.dtype == object and any(_is_sympy(x) for x in arr.flat):
            return True
    return False


def to_real(value: Any) -> float:
    """``value`` as a float: Python and numpy reals, ``Fraction``, ``Decimal`` and sympy numbers
    (``sp.pi / 2``) are accepted; strings, booleans, complex numbers and symbols are not.

    Raises ``TypeError`` (the callers turn it into a :class:`ModelError` naming the culprit).
    """
    if isinstance(value, (str, bytes, bool, np.bool_)) or value is None:
        raise TypeError(f"{value!r} is not a number")
    if isinstance(value, (numbers.Real, Fraction, Decimal)):
        return float(value)
    if _is_sympy(value):
        if value.free_symbols:
            raise TypeError(f"{value!r} has free symbols")
        if not value.is_real:
            raise TypeError(f"{value!r} is not a real number")
        return float(value)
    if isinstance(value, np.ndarray) and value.shape == () and value.dtype.kind in "iuf":
        return float(value)
    raise TypeError(f"{value!r} ({type(value).__name__}) is not a number")


def to_exact(value: Any) -> Any:
    """``value`` for a symbolic robot: ``Fraction`` and ``Decimal`` become exact sympy
    rationals, sympy objects stay as they are, Python and numpy reals become floats."""
    import sympy as sp

    if _is_sympy(value):
        return value
    if isinstance(value, Fraction):
        return sp.Rational(value.numerator, value.denominator)
    if isinstance(value, Decimal):
        return sp.Rational(str(value))
    return to_real(value)


def frozen(value: Any, shape: tuple[int, ...], what: str, label: str,
           element: str | None = None, *, length: bool = False) -> np.ndarray:
    """A read-only float array of ``shape`` (or an object array when it holds symbols).

    ``label`` starts the error message ("joint 'j1'"); ``element`` is the bare name. With
    ``length``, entries are lengths [m] bounded by :data:`MAX_LENGTH`.
    """
    symbolic = is_symbolic(value)
    try:
        if symbolic:
            arr = np.array(value, dtype=object)
        elif isinstance(value, np.ndarray) and value.dtype.kind in "fiu":
            arr = value.astype(float)  # the common case, no per-entry checks needed
        else:
            obj = np.array(value, dtype=object)
            # np.array("1", dtype=float) would quietly parse the string: refuse non-numbers
            arr = np.array([to_real(x) for x in obj.flat], dtype=float).reshape(obj.shape)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{label}: {what} is not numeric ({exc})", element, value) from None
    if arr.shape != shape:
        raise ModelError(f"{label}: {what} must have shape {shape}, given {arr.shape}",
                         element, value)
    if not symbolic:
        if not np.all(np.isfinite(arr)):
            raise ModelError(f"{label}: {what} has non-finite entries {arr.tolist()}",
                             element, value)
        if length and np.max(np.abs(arr), initial=0.0) > MAX_LENGTH:
            raise ModelError(f"{label}: {what} {arr.tolist()} is more than {MAX_LENGTH:g} m "
                             "from the origin (a unit or typing error?)", element, value)
    arr.setflags(write=False)
    return arr


def frozen_pose(value: Any, what: str, label: str, element: str | None = None) -> np.ndarray:
    """A read-only ``(4, 4)`` rigid transform, checked by :func:`check_rigid`."""
    arr = frozen(value, (4, 4), what, label, element)
    check_rigid(arr, what, label, element)
    if arr.dtype != object and np.max(np.abs(arr[:3, 3])) > MAX_LENGTH:
        raise ModelError(f"{label}: {what} translation {arr[:3, 3].tolist()} is more than "
                         f"{MAX_LENGTH:g} m (a unit or typing error?)", element, value)
    return arr


def check_rigid(X: np.ndarray, what: str, label: str, element: str | None = None) -> None:
    """Raise :class:`ModelError` unless ``X`` ``(4, 4)`` is a rigid transform: last row
    ``[0, 0, 0, 1]``, rotation part orthonormal with determinant +1 (to 1e-9). Symbolic
    entries are not checked (their numeric ones are)."""
    if X.dtype == object:
        last = [X[3, k] for k in range(4)]
        for k, v in enumerate(last):
            if not (_is_sympy(v) and v.free_symbols) and to_real(v) != (1.0 if k == 3 else 0.0):
                raise ModelError(f"{label}: {what} is not a rigid transform (last row "
                                 f"{last}, expected [0, 0, 0, 1])", element, X)
        return
    if not np.array_equal(X[3], [0.0, 0.0, 0.0, 1.0]):
        raise ModelError(f"{label}: {what} is not a rigid transform (last row "
                         f"{X[3].tolist()}, expected [0, 0, 0, 1])", element, X)
    R = X[:3, :3]
    err = float(np.max(np.abs(R.T @ R - np.eye(3))))
    if err > _RIGID_TOL or np.linalg.det(R) < 0:
        raise ModelError(f"{label}: {what} is not a rigid transform (its rotation part "
                         f"{R.tolist()} is not a rotation: |R^T R - I| = {err:.3g}, det "
                         f"{np.linalg.det(R):.6g})", element, X)


def combine_bodies(bodies) -> tuple[float, np.ndarray, np.ndarray]:
    """One rigid body from bodies fixed together, each ``(mass [kg], com (3,) [m], inertia
    (3, 3) about its own centre of mass [kg m^2])`` in one frame: ``(mass, com, inertia
    about the common centre of mass)`` by the parallel-axis theorem (massless: at the
    origin)."""
    m = sum(b[0] for b in bodies)
    c = sum(b[0] * b[1] for b in bodies) / m if m > 0.0 else np.zeros(3)
    I_c = np.zeros((3, 3))
    for mb, cb, Ib in bodies:
        d = cb - c
        I_c += Ib + mb * (d @ d * np.eye(3) - np.outer(d, d))
    return m, c, 0.5 * (I_c + I_c.T)


def check_inertia(link: str, mass: float, I_c: np.ndarray, rtol: float = 1e-9, *,
                  atol: float = INERTIA_ATOL, context: str = "") -> None:
    """Raise :class:`ModelError` unless ``(mass, I_c)`` is a physically possible rigid body.

    Checks: mass finite and ``>= 0``; ``I_c`` ``(3, 3)`` [kg m^2] finite, symmetric and
    positive semi-definite, its principal moments obeying the triangle inequality ``I1 + I2 >=
    I3`` (every body's); a massless link has no inertia. The tolerance is ``rtol`` times the
    largest entry plus the absolute floor ``atol`` (:data:`INERTIA_ATOL`), so the round-off
    of a URDF's printed decimals and crumbs such as ``2.4e-35`` pass. ``context`` ends the
    message (e.g. which chain needed the body).

    >>> check_inertia("head", 1.0, [[0, 0, 2.4e-35], [0, 0, 0], [2.4e-35, 0, 0]])
    """
    name = f"link {link!r}"
    tail = f" ({context})" if context else ""
    I_c = np.asarray(I_c, dtype=float)
    if not np.isfinite(mass) or mass < 0:
        raise ModelError(f"{name}: mass must be finite and >= 0, given {mass}{tail}", link, mass)
    if not np.all(np.isfinite(I_c)):
        raise ModelError(f"{name}: inertia has non-finite entries {I_c.tolist()}{tail}",
                         link, I_c)
    tol = rtol * float(np.max(np.abs(I_c))) + atol
    if np.max(np.abs(I_c - I_c.T)) > tol:
        raise ModelError(f"{name}: inertia is not symmetric: {I_c.tolist()}{tail}", link, I_c)
    if mass == 0.0:
        if np.max(np.abs(I_c)) > atol:
            raise ModelError(f"{name}: massless link with non-zero inertia "
                             f"{I_c.tolist()}{tail}", link, I_c)
        return
    moments = np.linalg.eigvalsh(0.5 * (I_c + I_c.T))
    if moments[0] < -tol:
        raise ModelError(f"{name}: inertia is not positive semi-definite "
                         f"(principal moments {moments.tolist()}){tail}", link, I_c)
    if moments[0] + moments[1] < moments[2] - tol:
        raise ModelError(f"{name}: principal moments {moments.tolist()} violate the triangle "
                         f"inequality I1 + I2 >= I3, so no rigid body has them"
                         f"{_planar_hint(I_c, tol)}{tail}", link, I_c)


def _planar_hint(I_c: np.ndarray, tol: float) -> str:
    """The way out for a planar arm's textbook inertia, ``diag(0, 0, I)``: when z is a
    principal axis whose moment alone breaks the triangle inequality, the thin plate
    ``diag(I/2, I/2, I)`` is a rigid body with the same planar dynamics (joints along z
    feel Izz only)."""
    Izz = float(I_c[2, 2])
    if abs(I_c[0, 2]) > tol or abs(I_c[1, 2]) > tol or not Izz > I_c[0, 0] + I_c[1, 1] + tol:
        return ""
    return (f"; for a link of a planar arm (joints all along z, which feel Izz only), the "
            f"textbook diag(0, 0, I) is not a 3-D body but diag(I/2, I/2, I) = "
            f"diag({Izz / 2:.6g}, {Izz / 2:.6g}, {Izz:.6g}) is (a thin plate in the plane) "
            f"and gives the same planar dynamics")


@dataclass(frozen=True)
class DHRow:
    """One DH row: the link's geometry, joint and (optionally) inertial data.

    ``theta`` [rad] and ``d`` [m] are the joint's offsets: the joint variable adds to
    ``theta`` (revolute) or ``d`` (prismatic). ``com`` [m] and ``inertia`` [kg m^2, about the
    centre of mass] are in the DH frame of this link. ``a, alpha, d, theta`` may be floats,
    ``Fraction``, ``Decimal`` or sympy numbers and expressions (``-sp.pi / 2``). The joint
    fields (limits, ``armature``, ``damping``, ``friction``, ``coulomb``) are
    :class:`~kinedyn.Joint`'s.
    """

    a: Any = 0.0
    alpha: Any = 0.0
    d: Any = 0.0
    theta: Any = 0.0
    kind: str = "revolute"
    name: str | None = None
    link_name: str | None = None
    mass: Any = 0.0
    com: Any = (0.0, 0.0, 0.0)
    inertia: Any = field(default_factory=lambda: np.zeros((3, 3)))
    lower: float = -np.inf
    upper: float = np.inf
    velocity: float = np.inf
    effort: float = np.inf
    armature: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    coulomb: tuple[float, float] | None = None
