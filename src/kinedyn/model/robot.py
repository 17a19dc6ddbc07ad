"""The immutable robot model: :class:`Joint`, :class:`Link` and :class:`Robot`.

A serial chain of ``n`` moving joints. Link ``i`` (``0 <= i < n``) is the body moved by joint
``i``; its frame ``L_i`` is placed in the previous link's frame (the base frame ``B`` for
``i = 0``) by the product of exponentials

    X_{L(i-1) L(i)}(q_i) = origin_i @ exp([S_i] q_i)

where ``origin_i`` ``(4, 4)`` is the pose of ``L_i`` at ``q_i = 0`` and ``S_i`` is the joint's
screw in ``L_i``'s own axes: a rotation about the unit ``axis`` through ``point`` (revolute),
or a translation along ``axis`` (prismatic). URDF joints have ``point = 0`` (the joint sits at
the link origin); standard DH joints move the frame before the link's DH transform and so
have an axis off the origin. The end-effector frame ``E`` is ``tool`` ``(4, 4)`` in the last
link's frame. All frames are expressed relative to the base frame, in which ``gravity`` is
given.

Numbers are float arrays made read-only. A robot may also carry sympy expressions instead
of numbers (``Robot.is_symbolic``); only the symbolic engine accepts those.

Validation (every violation a :class:`~kinedyn.errors.ModelError` naming the joint or link):
joint origins and the tool are rigid transforms (last row ``[0, 0, 0, 1]``, rotation part
orthonormal with determinant +1, to 1e-9), so no pose can come out scaled or sheared;
lengths (origins, axis points, tool, centres of mass) are at most
:data:`~kinedyn.model.MAX_LENGTH` = 1e6 m and the inertial parameters about each link origin
finite, so the dynamics cannot overflow into NaN; inertias are rigid bodies'
(:func:`check_inertia`).
"""
from __future__ import annotations

import dataclasses
import html
import types
from dataclasses import dataclass, field, fields
from typing import Any, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from kinedyn.errors import ModelError, ShapeError
from kinedyn.model._build import (JOINT_KINDS, DHRow, check_inertia, combine_bodies, frozen,
                                  frozen_pose, is_symbolic, to_real)

__all__ = ["Joint", "Link", "Robot", "JOINT_KINDS", "check_inertia"]

# kept under their old names: other packages of kinedyn import them from here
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
        kind: ``"revolute"`` (q in rad) or ``"prismatic"`` (q in m).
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


@dataclass(frozen=True, eq=False)
class Robot:
    """An immutable serial manipulator.

    Attributes:
        name: the robot's name.
        joints: the ``n`` moving joints, base to tip.
        links: the ``n`` links; ``links[i]`` is moved by ``joints[i]``.
        gravity: ``(3,)`` [m/s^2] gravity in the base frame, default ``(0, 0, -9.81)``.
        tool: ``(4, 4)`` pose of the end-effector frame in the last link's frame.
        base_name: name of the base (fixed) link.
        tip_name: name of the end-effector frame.
        lumped: ``(link, into)`` name pairs: bodies rigidly fixed to a chain link (fixed joints,
            or branches locked at zero) whose inertia has been merged into it.
        source: where the kinematic and inertial parameters come from.
        notes: which frames the base and tip are, and how the model differs from the
            manufacturer's description (shown by :meth:`describe`).
        configurations: named configurations ``name -> (n,)`` [rad or m], read-only; always
            holds ``"zero"`` (see :attr:`configurations`).

    ``str(robot)`` (and ``repr``) is a table of the joints (kind, DH row or URDF origin and
    axis, limits), link masses, base and tip; Jupyter shows it as HTML.
    """

    name: str
    joints: tuple[Joint, ...]
    links: tuple[Link, ...]
    gravity: np.ndarray = field(default_factory=lambda: np.array([0.0, 0.0, -9.81]))
    tool: np.ndarray = field(default_factory=lambda: np.eye(4))
    base_name: str = "base"
    tip_name: str = "tool"
    lumped: tuple[tuple[str, str], ...] = ()
    source: str = ""
    notes: str = ""
    configurations: Mapping[str, ArrayLike] = field(default_factory=dict)

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        if not isinstance(self.name, str):
            raise ModelError(f"robot name must be a string, given {self.name!r}", str(self.name))
        set_("joints", tuple(self.joints))
        set_("links", tuple(self.links))
        try:
            lumped = tuple(tuple(p) for p in self.lumped)
        except TypeError:
            lumped = None
        if lumped is None or not all(len(p) == 2 and all(isinstance(x, str) for x in p)
                                     for p in lumped):
            raise ModelError(f"robot {self.name!r}: lumped must be (body, into) pairs of link "
                             f"names, given {self.lumped!r}", self.name, self.lumped)
        set_("lumped", lumped)
        for key in ("base_name", "tip_name", "source", "notes"):
            if not isinstance(getattr(self, key), str):
                raise ModelError(f"robot {self.name!r}: {key} must be a string, given "
                                 f"{getattr(self, key)!r}", self.name, getattr(self, key))
        if len(self.joints) == 0:
            raise ModelError(f"robot {self.name!r} has no moving joint", self.name)
        if len(self.joints) != len(self.links):
            raise ModelError(f"robot {self.name!r}: {len(self.joints)} joints but "
                             f"{len(self.links)} links", self.name)
        for seq, what in ((self.joints, "joint"), (self.links, "link")):
            seen: set[str] = set()
            for item in seq:
                if not isinstance(item, Joint if what == "joint" else Link):
                    raise ModelError(f"robot {self.name!r}: {item!r} is not a {what}", self.name)
                if item.name in seen:
                    raise ModelError(f"robot {self.name!r}: duplicate {what} name {item.name!r}",
                                     item.name)
                seen.add(item.name)
        set_("gravity", _frozen(self.gravity, (3,), "gravity", f"robot {self.name!r}", self.name))
        set_("tool", frozen_pose(self.tool, "tool", f"robot {self.name!r}", self.name))
        set_("configurations", self._named_configurations(self.configurations))
        set_("_cache", {})

    def __reduce__(self):
        # As Joint and Link (by the fields, validated again), without the cache; the
        # read-only configurations as a plain dict.
        rebuild, (cls, kwargs) = _reduce_by_fields(self)
        kwargs["configurations"] = dict(self.configurations)
        return rebuild, (cls, kwargs)

    def _named_configurations(self, given: Any) -> Mapping[str, np.ndarray]:
        if not isinstance(given, Mapping):
            raise ModelError(f"robot {self.name!r}: configurations must be a mapping name -> "
                             f"(n,) array, given {type(given).__name__}", self.name, given)
        out = {"zero": np.zeros(self.n)}
        for key, q in given.items():
            if not isinstance(key, str):
                raise ModelError(f"robot {self.name!r}: configuration name {key!r} is not a "
                                 "string", self.name, key)
            arr = _frozen(q, (self.n,), f"configuration {key!r}", f"robot {self.name!r}",
                          self.name)
            out[key] = arr
        out["zero"].setflags(write=False)
        return types.MappingProxyType(out)

    # -- sizes and names ---------------------------------------------------------------
    @property
    def n(self) -> int:
        """Number of joints (degrees of freedom)."""
        return len(self.joints)

    @property
    def joint_names(self) -> tuple[str, ...]:
        return tuple(j.name for j in self.joints)

    @property
    def kinds(self) -> tuple[str, ...]:
        return tuple(j.kind for j in self.joints)

    @property
    def kind_string(self) -> str:
        """The joint kinds as letters, base to tip: ``"RRPR"`` for a SCARA."""
        return "".join("R" if j.kind == "revolute" else "P" for j in self.joints)

    @property
    def is_symbolic(self) -> bool:
        """True when some parameter is a sympy expression with free symbols."""
        cached = self._cache.get("is_symbolic")
        if cached is None:
            cached = any(
                arr.dtype == object for j in self.joints for arr in (j.origin, j.axis, j.point)
            ) or any(
                _is_symbolic(l.mass) or l.com.dtype == object or l.inertia.dtype == object
                for l in self.links
            ) or self.gravity.dtype == object or self.tool.dtype == object
            self._cache["is_symbolic"] = cached
        return cached

    @property
    def all_revolute(self) -> bool:
        return all(j.kind == "revolute" for j in self.joints)

    @property
    def lower(self) -> np.ndarray:
        """``(n,)`` lower joint limits [rad or m]."""
        return np.array([j.lower for j in self.joints], dtype=float)

    @property
    def upper(self) -> np.ndarray:
        """``(n,)`` upper joint limits [rad or m]."""
        return np.array([j.upper for j in self.joints], dtype=float)

    def joint_index(self, name: str) -> int:
        """Index of the joint called ``name``; ``ModelError`` if there is none."""
        for i, j in enumerate(self.joints):
            if j.name == name:
                return i
        raise ModelError(f"robot {self.name!r} has no joint {name!r} "
                         f"(joints: {', '.join(self.joint_names)})", name)

    # -- inertial parameters -----------------------------------------------------------
    def inertial_parameters(self) -> np.ndarray:
        """``θ`` ``(10 n,)``: per link ``[m, m c, Ixx, Ixy, Iyy, Ixz, Iyz, Izz]`` about the link
        frame origin, concatenated base to tip."""
        return np.concatenate([link.parameters() for link in self.links])

    def with_inertial_parameters(self, theta: np.ndarray) -> "Robot":
        """A new Robot with the inertial parameters ``theta`` ``(10 n,)``; same kinematics.

        Raises ``ModelError`` if some link's parameters are not physically possible.
        """
        theta = np.asarray(theta, dtype=float)
        if theta.shape != (10 * self.n,):
            raise ShapeError("theta", f"({10 * self.n},)", theta.shape)
        links = tuple(Link.from_parameters(l.name, theta[10 * i:10 * i + 10])
                      for i, l in enumerate(self.links))
        return self.replace(links=links)

    def replace(self, **changes: Any) -> "Robot":
        """A copy with some fields changed (the model itself never changes)."""
        return dataclasses.replace(self, **changes)

    # -- checks and variants ------------------------------------------------------------
    def limit_violations(self, q: ArrayLike) -> list[tuple[str, float, float, float]]:
        """The joint values outside their position limits.

        Args:
            q: ``(..., n)`` [rad or m] one or many configurations.

        Returns:
            ``(joint name, value, lower, upper)`` for every violating entry, in the order of
            the flattened batch then the joints (empty when every value is within limits).

        >>> r = Robot.from_dh([dict(a=1.0, lower=-1.0, upper=1.0)])
        >>> r.limit_violations([0.5]), r.limit_violations([[2.0], [0.0]])
        ([], [('joint1', 2.0, -1.0, 1.0)])
        """
        try:
            arr = np.asarray(q, dtype=float)
        except (TypeError, ValueError):
            raise ShapeError("q", f"(..., {self.n})", None,
                             f"not a numeric array: {q!r}") from None
        if arr.ndim == 0 or arr.shape[-1] != self.n:
            raise ShapeError("q", f"(..., {self.n})", arr.shape)
        lo, hi = self.lower, self.upper
        out = []
        for row in arr.reshape(-1, self.n):
            for j, v, a, b in zip(self.joints, row, lo, hi):
                if not (a <= v <= b):  # NaN is a violation too
                    out.append((j.name, float(v), float(a), float(b)))
        return out

    def with_payload(self, mass: float, com: ArrayLike = (0.0, 0.0, 0.0),
                     inertia: ArrayLike | None = None) -> "Robot":
        """A new Robot with a rigid payload fixed to the last link.

        Args:
            mass: [kg], ``> 0``.
            com: ``(3,)`` [m] the payload's centre of mass in the end-effector frame.
            inertia: ``(3, 3)`` [kg m^2] about the payload's centre of mass, in end-effector
                axes; default 0 (a point mass).

        Raises ``ModelError`` for a non-positive or non-finite mass, a bad com or an inertia
        that no body has. The payload is merged into ``links[-1]`` by the parallel-axis
        theorem, so every dynamics function sees it.

        >>> r = Robot.from_dh([dict(a=1.0, mass=1.0, com=(-0.5, 0, 0))])
        >>> r.with_payload(2.0).links[0].mass
        3.0
        """
        if self.is_symbolic:
            raise ModelError(f"robot {self.name!r}: with_payload needs a numeric robot",
                             self.name)
        try:
            m = to_real(mass)
        except TypeError:
            raise ModelError(f"payload: mass is not a number: {mass!r}", "payload",
                             mass) from None
        if not (np.isfinite(m) and m > 0.0):
            raise ModelError(f"payload: mass must be finite and > 0 [kg], given {mass!r}",
                             "payload", mass)
        load = Link("payload", m, com, np.zeros((3, 3)) if inertia is None else inertia)
        last = self.links[-1]
        R, p = self.tool[:3, :3], self.tool[:3, 3]
        bodies = [(last.mass, np.asarray(last.com), np.asarray(last.inertia)),
                  (m, R @ load.com + p, R @ load.inertia @ R.T)]
        merged = Link(last.name, *combine_bodies(bodies))
        return self.replace(links=self.links[:-1] + (merged,),
                            lumped=self.lumped + (("payload", last.name),))

    # -- description -------------------------------------------------------------------
    @property
    def dh_convention(self) -> str | None:
        """``"standard"`` or ``"modified"`` when every joint came from a DH row, else None."""
        conv = {j.dh[4] if j.dh is not None else None for j in self.joints}
        return conv.pop() if len(conv) == 1 else None

    @property
    def dh_rows(self) -> tuple[DHRow, ...] | None:
        """The DH rows the robot was built from (None for a URDF robot):
        ``Robot.from_dh(r.dh_rows, r.dh_convention, tool=r.tool, ...)`` rebuilds it."""
        if self.dh_convention is None:
            return None
        return tuple(DHRow(a=j.dh[0], alpha=j.dh[1], d=j.dh[2], theta=j.dh[3], kind=j.kind,
                           name=j.name, link_name=l.name, mass=l.mass, com=l.com,
                           inertia=l.inertia, lower=j.lower, upper=j.upper,
                           velocity=j.velocity, effort=j.effort, armature=j.armature,
                           damping=j.damping, friction=j.friction, coulomb=j.coulomb)
                     for j, l in zip(self.joints, self.links))

    def describe(self) -> str:
        """A paragraph: what the robot is, its base and tip frames, where its parameters come
        from and how it differs from the manufacturer's description."""
        parts = [f"{self.name}: {self.n} DoF ({self.kind_string}), base frame "
                 f"{self.base_name!r}, tip frame {self.tip_name!r}."]
        if self.source:
            parts.append(f"Source: {self.source}.")
        if self.notes:
            parts.append(self.notes)
        return " ".join(parts)

    def _table(self) -> tuple[list[str], list[list[str]]]:
        conv = self.dh_convention
        if conv is not None:
            head = ["joint", "kind", "a [m]", "alpha", "d [m]", "theta", "limits", "link",
                    "mass [kg]"]
        else:
            head = ["joint", "kind", "xyz [m]", "rpy [rad]", "axis", "limits", "link",
                    "mass [kg]"]
        rows = []
        for j, l in zip(self.joints, self.links):
            unit = "m" if j.kind == "prismatic" else "rad"
            lim = ("-" if not (np.isfinite(j.lower) or np.isfinite(j.upper))
                   else f"[{_num(j.lower)}, {_num(j.upper)}] {unit}")
            if conv is not None:
                geo = [_num(j.dh[0]), _angle(j.dh[1]), _num(j.dh[2]), _angle(j.dh[3])]
            else:
                geo = [_vec(j.origin[:3, 3]), _vec(_rpy(j.origin)), _vec(j.axis)]
            rows.append([j.name, j.kind, *geo, lim, l.name, _num(l.mass)])
        return head, rows

    def __str__(self) -> str:
        head, rows = self._table()
        widths = [max(len(r[k]) for r in [head] + rows) for k in range(len(head))]
        fmt = lambda r: "  ".join(c.ljust(w) for c, w in zip(r, widths)).rstrip()  # noqa: E731
        kind = f", {self.dh_convention} DH" if self.dh_convention else ""
        lines = [f"Robot {self.name!r}: {self.n} joints ({self.kind_string}){kind}",
                 f"  base {self.base_name!r}, tip {self.tip_name!r}"
                 + (f", source: {self.source}" if self.source else ""),
                 "  " + fmt(head), "  " + "  ".join("-" * w for w in widths)]
        lines += ["  " + fmt(r) for r in rows]
        if not _is_identity(self.tool):
            lines.append(f"  tool: xyz {_vec(self.tool[:3, 3])} m, rpy {_vec(_rpy(self.tool))} "
                         "rad in the last link frame")
        if self.lumped:
            lines.append(f"  lumped: {', '.join(f'{a} -> {b}' for a, b in self.lumped)}")
        extra = [k for k in self.configurations if k != "zero"]
        if extra:
            lines.append(f"  configurations: zero, {', '.join(extra)}")
        return "\n".join(lines)

    __repr__ = __str__

    def _repr_html_(self) -> str:
        head, rows = self._table()
        esc = html.escape
        cells = "".join(f"<th>{esc(h)}</th>" for h in head)
        body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in r) + "</tr>"
                       for r in rows)
        cap = (f"Robot {esc(repr(self.name))}: {self.n} joints ({self.kind_string}); base "
               f"{esc(repr(self.base_name))}, tip {esc(repr(self.tip_name))}")
        return (f"<table><caption>{cap}</caption><thead><tr>{cells}</tr></thead>"
                f"<tbody>{body}</tbody></table>")

    # -- constructors ------------------------------------------------------------------
    @classmethod
    def from_dh(cls, rows: Sequence[Any], convention: str = "standard", **kwargs: Any) -> "Robot":
        """A robot from Denavit-Hartenberg rows; see :func:`kinedyn.model.dh.robot_from_dh`."""
        from kinedyn.model.dh import robot_from_dh

        return robot_from_dh(rows, convention=convention, **kwargs)

    @classmethod
    def from_urdf(cls, path_or_xml: Any, base: str | None = None, tip: str | None = None,
                  **kwargs: Any) -> "Robot":
        from kinedyn.model.urdf import robot_from_urdf

        return robot_from_urdf(path_or_xml, base=base, tip=tip, **kwargs)


def _fill_from_urdf_doc() -> None:
    # One docstring for both spellings, so help(Robot.from_urdf) is the full text.
    from kinedyn.model import urdf

    Robot.from_urdf.__func__.__doc__ = urdf.robot_from_urdf.__doc__


def _exact(v: Any) -> bool:
    """A sympy value worth printing as written (a symbol, or an exact number like pi/2)."""
    return hasattr(v, "free_symbols") and not getattr(v, "is_Float", False)


def _num(v: Any) -> str:
    if _exact(v):
        return str(v)
    x = to_real(v)
    if np.isinf(x):
        return "inf" if x > 0 else "-inf"
    return f"{x:.6g}" if x != 0 else "0"


def _angle(v: Any) -> str:
    """An angle [rad], with its value in degrees when that is a round number."""
    if _exact(v):
        return str(v)
    x = to_real(v)
    deg = np.degrees(x)
    if x != 0 and abs(deg - round(deg)) < 1e-9:
        return f"{x:.6g} ({round(deg):d} deg)"
    return _num(x)


def _vec(v: Any) -> str:
    return "(" + ", ".join(_num(x) for x in np.asarray(v).ravel()) + ")"


def _rpy(X: np.ndarray) -> np.ndarray:
    if X.dtype == object:
        return np.array(["?"] * 3, dtype=object)
    from kinedyn.spatial import matrix_to_rpy

    return matrix_to_rpy(np.asarray(X[:3, :3], dtype=float))


def _is_identity(X: np.ndarray) -> bool:
    return X.dtype != object and bool(np.array_equal(X, np.eye(4)))


def _rebuild(cls, kwargs: dict):
    """A pickled :class:`Robot`, :class:`Joint` or :class:`Link` made again from its
    fields (their ``__reduce__``)."""
    return cls(**kwargs)
