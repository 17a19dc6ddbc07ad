"""Robots from Denavit-Hartenberg parameters, standard or modified (Craig's) convention.

Standard DH (Spong, Corke): the link transform is ``Rz(theta) Tz(d) Tx(a) Rx(alpha)``, the
joint moving ``theta`` (revolute) or ``d`` (prismatic) about or along the z axis of the
*previous* frame. Modified DH (Craig, Khalil): ``Rx(alpha) Tx(a) Rz(theta) Tz(d)``, with
``alpha, a`` those of the previous link and the joint on the z axis of its *own* frame.

In both, kinedyn's link frame ``i`` is DH frame ``i``, and the link's centre of mass and
inertia are given in it.
"""
from __future__ import annotations

from dataclasses import fields
from typing import Any, Iterable, Mapping

import numpy as np

from kinedyn.errors import ModelError
from kinedyn.model._build import (JOINT_KINDS, DHRow, _has_sympy, is_symbolic, to_exact,
                                  to_real)
from kinedyn.model.parts import Joint, Link

__all__ = ["DHRow", "dh_chain", "dh_transform"]


_ROW_FIELDS = {f.name for f in fields(DHRow)}
_DH_KINDS = tuple(k for k in JOINT_KINDS if k != "helical")


def _as_row(row: Any, i: int) -> DHRow:
    if isinstance(row, DHRow):
        return row
    if isinstance(row, Mapping):
        unknown = set(row) - _ROW_FIELDS
        if unknown:
            raise ModelError(f"DH row {i}: unknown keys {sorted(unknown)} "
                             f"(known: {sorted(_ROW_FIELDS)})", f"row {i}", row)
        return DHRow(**row)
    if isinstance(row, (tuple, list)) and 4 <= len(row) <= 5:
        return DHRow(*row)
    raise ModelError(f"DH row {i}: expected a DHRow, a dict or a tuple "
                     f"(a, alpha, d, theta[, kind]), given {row!r}", f"row {i}", row)


def _math(exact: bool):
    if exact:
        import sympy as sp

        return sp.cos, sp.sin, lambda rows: np.array(rows, dtype=object)
    return np.cos, np.sin, lambda rows: np.array(rows, dtype=float)


def dh_transform(a: Any, alpha: Any, d: Any, theta: Any,
                 convention: str = "standard") -> np.ndarray:
    """The ``(4, 4)`` DH link transform.

    Numbers (floats, ``Fraction``, ``Decimal``) give a float array; sympy values (symbols, or
    exact numbers such as ``sp.pi / 2``) give an object array of sympy expressions.

    >>> import sympy as sp
    >>> dh_transform(0, sp.pi / 2, 0, 0)[1:3, 1:3].tolist()
    [[0, -1], [1, 0]]
    """
    exact = _has_sympy(a, alpha, d, theta)
    if exact:
        a, alpha, d, theta = (to_exact(v) for v in (a, alpha, d, theta))
    else:
        a, alpha, d, theta = (to_real(v) for v in (a, alpha, d, theta))
    cos, sin, arr = _math(exact)
    ct, st, ca, sa = cos(theta), sin(theta), cos(alpha), sin(alpha)
    if convention == "standard":  # Rz(theta) Tz(d) Tx(a) Rx(alpha)
        return arr([[ct, -st * ca, st * sa, a * ct],
                    [st, ct * ca, -ct * sa, a * st],
                    [0, sa, ca, d],
                    [0, 0, 0, 1]])
    if convention == "modified":  # Rx(alpha) Tx(a) Rz(theta) Tz(d)
        return arr([[ct, -st, 0, a],
                    [st * ca, ct * ca, -sa, -d * sa],
                    [st * sa, ct * sa, ca, d * ca],
                    [0, 0, 0, 1]])
    raise ModelError(f"unknown DH convention {convention!r} (expected 'standard' or "
                     "'modified')", "convention", convention)


def _row_symbolic(row: DHRow) -> bool:
    return is_symbolic(row.a, row.alpha, row.d, row.theta, row.mass, row.com, row.inertia)


def dh_chain(rows: Iterable[Any], convention: str = "standard"
             ) -> tuple[tuple[Joint, ...], tuple[Link, ...]]:
    """The joints and links of the DH ``rows`` (see :func:`kinedyn.model.robot_from_dh`,
    which makes the :class:`~kinedyn.Robot` of them)."""
    if convention not in ("standard", "modified"):
        raise ModelError(f"unknown DH convention {convention!r} (expected 'standard' or "
                         "'modified')", "convention", convention)
    rows = list(rows)
    if len(rows) == 0:
        raise ModelError("robot_from_dh: no DH rows given", "rows")
    parsed = [_as_row(raw, i) for i, raw in enumerate(rows)]
    symbolic = any(_row_symbolic(r) for r in parsed)
    joints, links = [], []
    for i, row in enumerate(parsed):
        if row.kind not in _DH_KINDS:
            # (a DH row has no pitch: a helical joint is built by Robot.from_screws)
            raise ModelError(f"DH row {i}: unknown joint kind {row.kind!r} (expected one of "
                             f"{', '.join(_DH_KINDS)}; a helical joint: Robot.from_screws)",
                             f"row {i}", row.kind)
        geo = {}
        for key in ("a", "alpha", "d", "theta"):
            value = getattr(row, key)
            try:
                geo[key] = to_exact(value) if symbolic else to_real(value)
            except (TypeError, ValueError):
                raise ModelError(f"DH row {i}: {key} must be a finite real number or a sympy "
                                 f"expression, given {value!r}", f"row {i}", value) from None
            if not is_symbolic(geo[key]) and not np.isfinite(to_real(geo[key])):
                raise ModelError(f"DH row {i}: {key} must be a finite real number or a sympy "
                                 f"expression, given {value!r}", f"row {i}", value)
        a, alpha, d, theta = geo["a"], geo["alpha"], geo["d"], geo["theta"]
        F = dh_transform(a, alpha, d, theta, convention)
        if convention == "modified":
            axis, point = np.array([0.0, 0.0, 1.0]), np.zeros(3)
        else:
            # The joint moves before F, about the previous frame's z: in this link's axes that
            # is the axis R^T z through the previous origin -R^T p.
            R, p = F[:3, :3], F[:3, 3]
            axis = R.T @ np.array([0, 0, 1])
            point = -(R.T @ p)
            if row.kind == "prismatic":
                point = np.zeros(3)
        jname = row.name or f"joint{i + 1}"
        joints.append(Joint(
            jname, row.kind, F, axis, point, lower=row.lower, upper=row.upper,
            velocity=row.velocity, effort=row.effort, armature=row.armature,
            damping=row.damping, friction=row.friction, coulomb=row.coulomb,
            dh=(a, alpha, d, theta, convention)))
        links.append(Link(row.link_name or f"link{i + 1}", row.mass, row.com, row.inertia))
    return tuple(joints), tuple(links)
