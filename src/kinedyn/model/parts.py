"""The parts of a robot: :class:`Joint` and :class:`Link`, immutable and validated.

The readers (:mod:`kinedyn.model.dh`, :mod:`kinedyn.model.urdf`) build them and the
:class:`~kinedyn.model.robot.Robot` assembles them: living below both is what keeps the
imports of ``kinedyn.model`` one way (``_build`` <- ``parts`` <- ``dh``, ``urdf`` <- ``robot``;
tests/test_layers.py).
"""
from __future__ import annotations

from dataclasses import dataclass, field, fields

import numpy as np

from kinedyn.errors import ModelError, ShapeError
from kinedyn.model._build import (JOINT_KINDS, check_inertia, frozen, frozen_pose, is_symbolic,
                                  to_real)

__all__ = ["Joint", "Link"]

_is_symbolic = is_symbolic
_frozen = frozen


def _reduce_by_fields(self):
    # Pickled by its fields and made again through __init__, so that unpickling (process
    # pools, dask) and copy.deepcopy validate again and return read-only arrays.
    return (_rebuild, (type(self), {f.name: getattr(self, f.name) for f in fields(self)
                                    if f.init}))


@dataclass(frozen=True, eq=False)
class Joint:
    """A 1-DoF joint.

    Attributes:
        name: unique joint name.
        kind: ``"revolute"`` (q in rad), ``"prismatic"`` (q in m) or ``"helical"`` (a screw:
            q [rad] turns about ``axis`` through ``point`` and translates ``pitch * q`` [m]
            along it).
        origin: ``(4, 4)`` pose of the child link frame in the parent link frame at q = 0.
        axis: ``(3,)`` unit axis in the child link frame.
        point: ``(3,)`` [m] a point of a revolute axis, in the child link frame.
        lower, upper: position limits [rad or m]; infinite for a continuous joint.
        velocity, effort: velocity [rad/s or m/s] and effort [N m or N] limits (inf if unknown).
        armature: reflected rotor inertia ``G^2 J_m`` [kg m^2 or kg], added to ``M_ii`` only
            when asked (see the dynamics functions' ``armature`` flag).
        damping: viscous friction coefficient [N m s/rad or N s/m].
        friction: Coulomb friction torque [N m or N], the same magnitude in both directions
            (what the dynamics' ``friction=True`` uses).
        dh: the DH row the joint came from ``(a, alpha, d, theta, convention)``, or None.
        coulomb: ``(Fc_plus, Fc_minus)`` [N m or N], the published Coulomb friction for
            positive and negative velocity when it is asymmetric (``Fc_plus >= 0 >=
            Fc_minus``; the friction torque to overcome is ``Fc_plus`` for ``qd > 0`` and
            ``Fc_minus`` for ``qd < 0``, as in the Robotics Toolbox's ``Tc``), or None for the
            symmetric ``(friction, -friction)``. Carried by the model for the dynamics to
            use; see :attr:`coulomb_pair`.
        pitch: [m/rad] translation along the axis per radian of a helical joint (its screw
            is ``(point x axis + pitch * axis, axis)``, rows [v; w]); 0 for the other kinds.
        gear: [-] the joint's motion per unit of ``q``, ``> 0`` (1 by default): the joint turns
            ``gear * q`` rad (or slides ``gear * q`` m), as a screw axis of norm ``gear``
            does in Modern Robotics' ``exp([S] q)``. Limits, rates and efforts stay in units
            of ``q``.
    """

    name: str
    kind: str
    origin: np.ndarray
    axis: np.ndarray
    point: np.ndarray = field(default_factory=lambda: np.zeros(3))
    lower: float = -np.inf
    upper: float = np.inf
    velocity: float = np.inf
    effort: float = np.inf
    armature: float = 0.0
    damping: float = 0.0
    friction: float = 0.0
    dh: tuple | None = None
    coulomb: tuple[float, float] | None = None
    pitch: float = 0.0
    gear: float = 1.0

    __reduce__ = _reduce_by_fields

    def __post_init__(self) -> None:
        name = f"joint {self.name!r}"
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"joint name must be a non-empty string, given {self.name!r}",
                             str(self.name), self.name)
        if self.kind not in JOINT_KINDS:
            raise ModelError(f"{name}: unknown joint kind {self.kind!r} "
                             f"(expected one of {', '.join(JOINT_KINDS)})", self.name, self.kind)
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("origin", frozen_pose(self.origin, "origin", name, self.name))
        axis = _frozen(self.axis, (3,), "axis", name, self.name)
        if axis.dtype != object:
            norm = float(np.linalg.norm(axis))
            if norm < 1e-12:
                raise ModelError(f"{name}: axis is the zero vector", self.name, axis.tolist())
            axis = axis / norm
            axis.setflags(write=False)
        set_("axis", axis)
        set_("point", _frozen(self.point, (3,), "point", name, self.name, length=True))
        for k in ("lower", "upper", "velocity", "effort", "armature", "damping", "friction"):
            v = getattr(self, k)
            if _is_symbolic(v):
                continue
            try:
                v = to_real(v)
            except (TypeError, ValueError):
                raise ModelError(f"{name}: {k} is not a number: {v!r}", self.name, v) from None
            if np.isnan(v):
                raise ModelError(f"{name}: {k} is NaN", self.name, v)
            set_(k, v)
        if not _is_symbolic(self.lower, self.upper) and self.lower > self.upper:
            raise ModelError(f"{name}: lower limit {self.lower} exceeds upper limit {self.upper}",
                             self.name, (self.lower, self.upper))
        for k in ("velocity", "effort", "armature", "damping", "friction"):
            v = getattr(self, k)
            if not _is_symbolic(v) and v < 0:
                raise ModelError(f"{name}: {k} must be >= 0, given {v}", self.name, v)
        if self.coulomb is not None:
            try:
                plus, minus = (to_real(v) for v in self.coulomb)
            except (TypeError, ValueError):
                raise ModelError(f"{name}: coulomb must be two numbers (Fc_plus, Fc_minus), "
                                 f"given {self.coulomb!r}", self.name, self.coulomb) from None
            if not (np.isfinite(plus) and np.isfinite(minus) and plus >= 0.0 >= minus):
                raise ModelError(f"{name}: coulomb (Fc_plus, Fc_minus) must be finite with "
                                 f"Fc_plus >= 0 >= Fc_minus, given {self.coulomb!r}",
                                 self.name, self.coulomb)
            set_("coulomb", (plus, minus))
        try:
            pitch = to_real(self.pitch)
        except (TypeError, ValueError):
            raise ModelError(f"{name}: pitch is not a number: {self.pitch!r}", self.name,
                             self.pitch) from None
        if not np.isfinite(pitch):
            raise ModelError(f"{name}: pitch must be finite [m/rad], given {pitch}", self.name,
                             pitch)
        if pitch != 0.0 and self.kind != "helical":
            raise ModelError(f"{name}: a {self.kind} joint has no pitch (given {pitch} m/rad; "
                             "use kind='helical' for a screw joint)", self.name, pitch)
        set_("pitch", pitch)
        try:
            gear = to_real(self.gear)
        except (TypeError, ValueError):
            raise ModelError(f"{name}: gear is not a number: {self.gear!r}", self.name,
                             self.gear) from None
        if not (np.isfinite(gear) and gear > 0.0):
            raise ModelError(f"{name}: gear must be finite and > 0, given {gear} (reverse "
                             "the axis for a negative ratio)", self.name, gear)
        set_("gear", gear)

    @property
    def coulomb_pair(self) -> tuple[float, float]:
        """``(Fc_plus, Fc_minus)`` [N m or N]: :attr:`coulomb`, or ``(friction, -friction)``."""
        if self.coulomb is not None:
            return self.coulomb
        return (self.friction, -self.friction)

    @property
    def is_revolute(self) -> bool:
        return self.kind == "revolute"


@dataclass(frozen=True, eq=False)
class Link:
    """A rigid link.

    Attributes:
        name: unique link name.
        mass: [kg], > 0, or exactly 0 for a massless frame (then inertia must be 0).
        com: ``(3,)`` [m] centre of mass in the link frame.
        inertia: ``(3, 3)`` [kg m^2] rotational inertia about the centre of mass, in the link
            frame's axes; symmetric positive semi-definite, principal moments obeying the
            triangle inequality.
    """

    name: str
    mass: float = 0.0
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    __reduce__ = _reduce_by_fields

    def __post_init__(self) -> None:
        name = f"link {self.name!r}"
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        if not isinstance(self.name, str) or not self.name:
            raise ModelError(f"link name must be a non-empty string, given {self.name!r}",
                             str(self.name), self.name)
        set_("com", _frozen(self.com, (3,), "com", name, self.name, length=True))
        set_("inertia", _frozen(self.inertia, (3, 3), "inertia", name, self.name))
        if _is_symbolic(self.mass) or self.com.dtype == object or self.inertia.dtype == object:
            return
        try:
            mass = to_real(self.mass)
        except (TypeError, ValueError):
            raise ModelError(f"{name}: mass is not a number: {self.mass!r}", self.name,
                             self.mass) from None
        set_("mass", mass)
        check_inertia(self.name, mass, self.inertia)
        # The dynamics work with the inertia about the link origin and the first moment m c;
        # both must be finite numbers (a mass of 1e300 at 1e6 m is not).
        with np.errstate(over="ignore", invalid="ignore"):
            theta = self.parameters()
        if not np.all(np.isfinite(theta)) or np.max(np.abs(theta)) > 1e150:
            raise ModelError(f"{name}: inertial parameters about the link origin {theta.tolist()} "
                             "are out of range (mass or inertia absurdly large)", self.name,
                             theta)

    def parameters(self) -> np.ndarray:
        """Inertial parameters ``(10,)``: ``[m, m cx, m cy, m cz, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]``
        with the inertia about the link frame origin (Pinocchio's order)."""
        m, c = self.mass, self.com
        lib = _lib(m, c, self.inertia)
        I_o = self.inertia + m * (lib.dot(c, c) * lib.eye(3) - lib.outer(c, c))
        return lib.array([m, m * c[0], m * c[1], m * c[2], I_o[0, 0], I_o[0, 1], I_o[1, 1],
                          I_o[0, 2], I_o[1, 2], I_o[2, 2]])

    @classmethod
    def from_parameters(cls, name: str, theta: np.ndarray) -> "Link":
        """The link whose :meth:`parameters` are ``theta`` ``(10,)``."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (10,):
            raise ShapeError(f"parameters of link {name!r}", "(10,)", theta.shape)
        m = theta[0]
        if not np.all(np.isfinite(theta)):
            raise ModelError(f"link {name!r}: non-finite inertial parameters", name, theta)
        if m < 0:
            raise ModelError(f"link {name!r}: mass must be >= 0, given {m}", name, m)
        c = theta[1:4] / m if m > 0 else np.zeros(3)
        if m == 0 and np.any(theta[1:4] != 0):
            raise ModelError(f"link {name!r}: first moment {theta[1:4]} with zero mass", name,
                             theta)
        I_o = _sym3(theta[4:10])
        I_c = I_o - m * (c @ c * np.eye(3) - np.outer(c, c))
        return cls(name, m, c, I_c)


class _np_lib:
    dot, eye, outer = staticmethod(np.dot), staticmethod(np.eye), staticmethod(np.outer)
    array = staticmethod(np.array)


class _obj_lib(_np_lib):
    @staticmethod
    def dot(a, b):
        return sum(x * y for x, y in zip(a, b))

    @staticmethod
    def eye(k):
        return np.eye(k, dtype=object) * 1

    @staticmethod
    def outer(a, b):
        return np.array([[x * y for y in b] for x in a], dtype=object)

    @staticmethod
    def array(v):
        return np.array(v, dtype=object)


def _lib(*values):
    return _obj_lib if _is_symbolic(*values) else _np_lib


def _sym3(p: np.ndarray) -> np.ndarray:
    """The symmetric 3x3 matrix of ``[xx, xy, yy, xz, yz, zz]``."""
    xx, xy, yy, xz, yz, zz = p
    return np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])


def _rebuild(cls, kwargs: dict):
    """A pickled :class:`Robot`, :class:`Joint` or :class:`Link` made again from its
    fields (their ``__reduce__``)."""
    return cls(**kwargs)
