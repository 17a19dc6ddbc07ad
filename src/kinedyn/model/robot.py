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
"""
from __future__ import annotations

import dataclasses
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from kinedyn.errors import ModelError, ShapeError

__all__ = ["Joint", "Link", "Robot", "JOINT_KINDS"]

JOINT_KINDS = ("revolute", "prismatic")


def _is_symbolic(*values: Any) -> bool:
    for v in values:
        arr = np.asarray(v, dtype=object) if not isinstance(v, np.ndarray) else v
        if arr.dtype == object and any(hasattr(x, "free_symbols") and x.free_symbols
                                       for x in arr.flat):
            return True
    return False


def _frozen(value: Any, shape: tuple[int, ...], what: str, label: str,
            element: str | None = None) -> np.ndarray:
    """A read-only float array of ``shape`` (or an object array when it holds symbols).

    ``label`` starts the error message ("joint 'j1'"); ``element`` is the bare name.
    """
    symbolic = _is_symbolic(value)
    try:
        arr = np.array(value, dtype=object if symbolic else float)
    except (TypeError, ValueError) as exc:
        raise ModelError(f"{label}: {what} is not numeric ({exc})", element, value) from None
    if arr.shape != shape:
        raise ModelError(f"{label}: {what} must have shape {shape}, given {arr.shape}",
                         element, value)
    if not symbolic and not np.all(np.isfinite(arr)):
        raise ModelError(f"{label}: {what} has non-finite entries {arr.tolist()}",
                         element, value)
    arr.setflags(write=False)
    return arr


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
        friction: Coulomb friction torque [N m or N].
        dh: the DH row the joint came from ``(a, alpha, d, theta, convention)``, or None.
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

    def __post_init__(self) -> None:
        name = f"joint {self.name!r}"
        if self.kind not in JOINT_KINDS:
            raise ModelError(f"{name}: unknown joint kind {self.kind!r} "
                             f"(expected one of {', '.join(JOINT_KINDS)})", self.name, self.kind)
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("origin", _frozen(self.origin, (4, 4), "origin", name, self.name))
        axis = _frozen(self.axis, (3,), "axis", name, self.name)
        if axis.dtype != object:
            norm = float(np.linalg.norm(axis))
            if norm < 1e-12:
                raise ModelError(f"{name}: axis is the zero vector", self.name, axis.tolist())
            axis = axis / norm
            axis.setflags(write=False)
        set_("axis", axis)
        set_("point", _frozen(self.point, (3,), "point", name, self.name))
        for k in ("lower", "upper", "velocity", "effort", "armature", "damping", "friction"):
            v = getattr(self, k)
            if _is_symbolic(v):
                continue
            try:
                v = float(v)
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

    def __post_init__(self) -> None:
        name = f"link {self.name!r}"
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("com", _frozen(self.com, (3,), "com", name, self.name))
        set_("inertia", _frozen(self.inertia, (3, 3), "inertia", name, self.name))
        if _is_symbolic(self.mass) or self.com.dtype == object or self.inertia.dtype == object:
            return
        try:
            mass = float(self.mass)
        except (TypeError, ValueError):
            raise ModelError(f"{name}: mass is not a number: {self.mass!r}", self.name,
                             self.mass) from None
        set_("mass", mass)
        check_inertia(self.name, mass, self.inertia)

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


def check_inertia(link: str, mass: float, I_c: np.ndarray, rtol: float = 1e-9) -> None:
    """Raise :class:`ModelError` unless ``(mass, I_c)`` is a physically possible rigid body.

    Checks: mass finite and ``>= 0``; ``I_c`` symmetric and positive semi-definite, its
    principal moments obeying the triangle inequality ``I1 + I2 >= I3`` (every body's); a
    massless link has no inertia. ``rtol`` is relative to the largest moment, so the round-off
    of a URDF's printed decimals passes.
    """
    name = f"link {link!r}"
    if not np.isfinite(mass) or mass < 0:
        raise ModelError(f"{name}: mass must be finite and >= 0, given {mass}", link, mass)
    scale = max(float(np.max(np.abs(I_c))), 1e-300)
    tol = rtol * scale
    if np.max(np.abs(I_c - I_c.T)) > tol:
        raise ModelError(f"{name}: inertia is not symmetric: {I_c.tolist()}", link, I_c)
    if mass == 0.0:
        if np.max(np.abs(I_c)) > 0.0:
            raise ModelError(f"{name}: massless link with non-zero inertia {I_c.tolist()}",
                             link, I_c)
        return
    moments = np.linalg.eigvalsh(0.5 * (I_c + I_c.T))
    if moments[0] < -tol:
        raise ModelError(f"{name}: inertia is not positive semi-definite "
                         f"(principal moments {moments.tolist()})", link, I_c)
    if moments[0] + moments[1] < moments[2] - tol:
        raise ModelError(f"{name}: principal moments {moments.tolist()} violate the triangle "
                         "inequality I1 + I2 >= I3, so no rigid body has them", link, I_c)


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

    def __post_init__(self) -> None:
        set_ = lambda k, v: object.__setattr__(self, k, v)  # noqa: E731
        set_("joints", tuple(self.joints))
        set_("links", tuple(self.links))
        set_("lumped", tuple(tuple(p) for p in self.lumped))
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
        set_("tool", _frozen(self.tool, (4, 4), "tool", f"robot {self.name!r}", self.name))
        set_("_cache", {})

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

    # -- constructors ------------------------------------------------------------------
    @classmethod
    def from_dh(cls, rows: Sequence[Any], convention: str = "standard", **kwargs: Any) -> "Robot":
        """A robot from Denavit-Hartenberg rows; see :func:`kinedyn.model.dh.robot_from_dh`."""
        from kinedyn.model.dh import robot_from_dh

        return robot_from_dh(rows, convention=convention, **kwargs)

    @classmethod
    def from_urdf(cls, path_or_xml: Any, base: str | None = None, tip: str | None = None,
                  **kwargs: Any) -> "Robot":
        """A serial chain from a URDF; see :func:`kinedyn.model.urdf.robot_from_urdf`."""
        from kinedyn.model.urdf import robot_from_urdf

        return robot_from_urdf(path_or_xml, base=base, tip=tip, **kwargs)

    def __repr__(self) -> str:
        return f"Robot({self.name!r}, n={self.n}, joints={self.kind_string})"
