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
import os
import types
from dataclasses import dataclass, field
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from numpy.typing import ArrayLike

from kinedyn.compiled import Packed, pack
from kinedyn.errors import ModelError, ShapeError
from kinedyn.model._memo import memo
from kinedyn.model._build import (JOINT_KINDS, DHRow, check_inertia, combine_bodies, frozen,
                                  frozen_pose, is_symbolic, to_real)
from kinedyn.model.dh import dh_chain
from kinedyn.model.parts import Joint, Link, _rebuild, _reduce_by_fields  # noqa: F401
from kinedyn.model.screws import screws_chain
from kinedyn.model.urdf import urdf_chain

__all__ = ["Joint", "Link", "Robot", "JOINT_KINDS", "check_inertia", "robot_from_dh",
           "robot_from_urdf", "robot_from_screws"]

# kept under their old names: other packages of kinedyn import them from here
_is_symbolic = is_symbolic
_frozen = frozen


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
        set_("_memo", {})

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
        """The joint kinds as letters, base to tip: ``"RRPR"`` for a SCARA, ``H`` for a
        helical joint."""
        return "".join({"revolute": "R", "helical": "H"}.get(j.kind, "P") for j in self.joints)

    @property
    def is_symbolic(self) -> bool:
        """True when some parameter is a sympy expression with free symbols."""
        return memo(self, "is_symbolic", lambda: any(
                arr.dtype == object for j in self.joints for arr in (j.origin, j.axis, j.point)
            ) or any(
                _is_symbolic(l.mass) or l.com.dtype == object or l.inertia.dtype == object
                for l in self.links
            ) or self.gravity.dtype == object or self.tool.dtype == object)

    @property
    def packed(self) -> Packed:
        """The robot as the compiled kernels read it (:class:`kinedyn.compiled.Packed`:
        ``n``, ``J``, ``G``, ``parent``), built on first use; ModelError for a robot with
        symbolic parameters."""
        try:
            return self._memo["packed"]
        except KeyError:
            return memo(self, "packed", lambda: pack(self))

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
        # An axis off its frame's origin (screw descriptions, some DH-like models): the
        # point it passes through, without which the table would show it through the origin.
        points = conv is None and any(j.kind != "prismatic" and np.any(j.point != 0)
                                      for j in self.joints)
        if points:
            head.insert(5, "through [m]")
        rows = []
        for j, l in zip(self.joints, self.links):
            unit = "m" if j.kind == "prismatic" else "rad"
            lim = ("-" if not (np.isfinite(j.lower) or np.isfinite(j.upper))
                   else f"[{_num(j.lower)}, {_num(j.upper)}] {unit}")
            if conv is not None:
                geo = [_num(j.dh[0]), _angle(j.dh[1]), _num(j.dh[2]), _angle(j.dh[3])]
            else:
                geo = [_vec(j.origin[:3, 3]), _vec(_rpy(j.origin)), _vec(j.axis)]
                if points:
                    geo.append("-" if j.kind == "prismatic" else _vec(j.point))
            kind = j.kind + (f" {_num(j.pitch)} m/rad" if j.kind == "helical" else "") \
                + (f" gear {_num(j.gear)}" if j.gear != 1.0 else "")
            rows.append([j.name, kind, *geo, lim, l.name, _num(l.mass)])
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
        """A robot from Denavit-Hartenberg rows; see :func:`robot_from_dh`."""
        return robot_from_dh(rows, convention=convention, **kwargs)

    @classmethod
    def from_screws(cls, S: ArrayLike, M: ArrayLike, G: ArrayLike | None = None, *,
                    link_frames: ArrayLike | None = None, frame: str = "space",
                    **kwargs: Any) -> "Robot":
        """A robot from a product of exponentials (Modern Robotics); see
        :func:`robot_from_screws`."""
        return robot_from_screws(S, M, G, link_frames=link_frames, frame=frame, **kwargs)

    @classmethod
    def from_urdf(cls, path_or_xml: Any, base: str | None = None, tip: str | None = None,
                  **kwargs: Any) -> "Robot":
        # (the docstring is robot_from_urdf's, set below)
        return robot_from_urdf(path_or_xml, base=base, tip=tip, **kwargs)


def robot_from_dh(rows: Iterable[Any], convention: str = "standard", *, name: str = "dh_robot",
                  gravity: ArrayLike = (0.0, 0.0, -9.81), tool: ArrayLike | None = None,
                  base_name: str = "base", tip_name: str = "tool", source: str = "",
                  notes: str = "",
                  configurations: Mapping[str, ArrayLike] | None = None) -> Robot:
    """A :class:`Robot` from DH rows.

    Args:
        rows: one per joint, base to tip: :class:`DHRow`, a dict of its fields, or a tuple
            ``(a, alpha, d, theta[, kind])`` [m, rad]. ``a, alpha, d, theta`` may be floats,
            ``Fraction``, ``Decimal`` or sympy numbers (``-sp.pi / 2``): a numeric robot
            turns them into floats; a symbolic robot (one whose rows hold sympy symbols)
            keeps them exact, ``Fraction`` and ``Decimal`` as sympy rationals.
        convention: ``"standard"`` or ``"modified"``.
        gravity: ``(3,)`` [m/s^2] in the base frame.
        tool: ``(4, 4)`` end-effector pose in the last DH frame (identity by default).
        base_name, tip_name, source, notes, configurations: see :class:`Robot`.

    >>> r = robot_from_dh([(1.0, 0, 0, 0), (1.0, 0, 0, 0)], name="two")
    >>> r.n, r.kinds
    (2, ('revolute', 'revolute'))
    """
    joints, links = dh_chain(rows, convention)
    return Robot(name, joints, links, gravity=gravity,
                 tool=np.eye(4) if tool is None else tool, base_name=base_name,
                 tip_name=tip_name, source=source, notes=notes,
                 configurations=configurations or {})


def robot_from_urdf(path_or_xml: str | bytes | os.PathLike, base: str | None = None,
                    tip: str | None = None, *, name: str | None = None,
                    gravity: ArrayLike = (0.0, 0.0, -9.81)) -> Robot:
    """A :class:`~kinedyn.Robot` for the serial chain from link ``base`` to link ``tip`` of a
    URDF.

    Args:
        path_or_xml: a file path (``str`` or ``os.PathLike``), the URDF text itself (a string
            starting with ``<``, after an optional byte-order mark), or its bytes. Files and
            bytes are decoded as their XML declaration says (``encoding="ISO-8859-1"``),
            UTF-8 by default.
        base: the fixed link the chain starts from; default the root link of the tree. The
            base frame is this link's frame; gravity and every pose are given in it.
        tip: the end-effector link; ``robot.tool`` is its pose in the last moving link.
            Default: walking down from ``base``, follow the child whose subtree holds the most
            moving joints; stop where no child adds a moving joint (the tip is then the link
            after the last moving joint, fixed links below it not included) or where two
            children tie (symmetric gripper fingers: the tip is the link they hang from, e.g.
            Panda's ``panda_hand``). The chosen base and tip show in ``print(robot)``.
        name: the robot's name; default the ``<robot name=...>`` attribute.
        gravity: ``(3,)`` [m/s^2] in the base frame.

    How the tree becomes the chain:

    - Joints: the revolute, continuous (revolute with infinite limits) and prismatic joints
      on the path from ``base`` to ``tip``, in order. Each child link is a robot link whose
      frame is the URDF joint frame.
    - Merging: fixed joints on the path are folded into the next moving joint's origin (or
      into ``robot.tool`` after the last one); their child bodies join the moving link they
      are rigidly fixed to.
    - Lumping: every other subtree hanging off a chain link (fingers, sensors, links beyond
      the tip) is locked at zero and its bodies merged into that link (parallel-axis theorem
      and rotation); ``robot.lumped`` lists ``(body, into)``. Bodies fixed to the base
      (before the first moving joint) belong to the ground and are dropped, unchecked.
    - Mimic joints: a follower on the path moves as an independent joint, one on a lumped
      branch is locked at zero. Where that differs from the coupling (a follower on the
      path, or a locked follower whose driver is on the path or whose offset is not 0)
      :class:`MimicJointWarning` names the follower and its driver.
    - Inertia: only the bodies that end up in the chain (its links and everything merged or
      lumped into them) are checked, so an impossible body elsewhere in the file (go1's root
      ``base``, tiago's ``base_antenna_left_link``) does not stop this chain. Each such body
      must have sound numbers (mass >= 0, finite symmetric inertia, centre of mass within
      :data:`kinedyn.model.MAX_LENGTH`); the robot link they are merged into must be a
      physically possible rigid body (positive semi-definite, triangle inequality), with a
      tolerance relative to its largest entry plus an absolute floor
      (:data:`kinedyn.model.INERTIA_ATOL`, so iCub's ``ixz = 2.4e-35`` crumbs pass). A body
      that is impossible on its own but merged into a possible link (PR2's
      ``sensor_mount_link``) is accepted, since the dynamics only see the link; when the
      link is impossible the error names it, the culprit bodies and the chain.
      ``<inertial><origin xyz rpy/>`` places the centre of mass; the inertia about it is
      rotated into link axes.

    Raises:
        ModelError: a missing file, a directory or a device (says which; ``element`` is the
            path); broken or empty XML (``element`` ``"xml"``); a malformed or unsupported
            link or joint (floating or planar joints on the chain or a lumped branch, bad
            numbers, missing limits; names it); a physically impossible body that the chain
            needs (names the body, the link it was merged into and the chain); a ``base`` or
            ``tip`` that is not a link of the file (the message lists the nearest link names)
            or a ``tip`` not below ``base``; no moving joint between them.

    >>> xml = '''<robot name="pendulum">
    ...   <link name="base"/>
    ...   <link name="arm"><inertial><mass value="2"/><origin xyz="0 0 -0.5"/>
    ...     <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/></inertial></link>
    ...   <joint name="hinge" type="continuous"><parent link="base"/><child link="arm"/>
    ...     <axis xyz="0 1 0"/></joint>
    ... </robot>'''
    >>> r = Robot.from_urdf(xml)
    >>> r.n, r.kinds, r.links[0].mass, r.tip_name
    (1, ('revolute',), 2.0, 'arm')
    """
    chain = urdf_chain(path_or_xml, base, tip)
    return Robot(**{**chain, "name": name or chain["name"]}, gravity=gravity)


# One docstring for both spellings, so help(Robot.from_urdf) is the full text.
Robot.from_urdf.__func__.__doc__ = robot_from_urdf.__doc__


def robot_from_screws(S: ArrayLike, M: ArrayLike, G: ArrayLike | None = None, *,
                      link_frames: ArrayLike | None = None, frame: str = "space",
                      name: str = "screws", gravity: ArrayLike = (0.0, 0.0, -9.81),
                      joint_names: Sequence[str] | None = None,
                      link_names: Sequence[str] | None = None,
                      lower: ArrayLike | None = None, upper: ArrayLike | None = None,
                      gear: ArrayLike | None = None,
                      source: str = "product of exponentials (screw axes, home pose)",
                      **kwargs: Any) -> Robot:
    """A robot from its screw axes and home pose (Modern Robotics' ``Slist``/``Blist``, ``M``,
    ``Mlist``, ``Glist``).

    ``kd.fk`` of the robot is FKinSpace (FKinBody), and ``kd.jacobian`` is the space Jacobian
    moved to the tool point with rows ``[v; w]`` (``frame="local"``: the body Jacobian, rows
    ``[v; w]``); the dynamics are InverseDynamics' with ``gravity`` as ``g``.

    Args:
        S: ``(6, n)`` screw axes as columns, ``[w; v]`` (angular part first), in the space
            frame at home (``frame="space"``) or in the tool frame (``frame="body"``). A
            column with a unit ``w`` is revolute, or helical of pitch ``w . v`` [m/rad]; one
            with ``w = 0`` and a unit ``v`` is prismatic.
        M: ``(4, 4)`` home pose of the tool in the space frame.
        G: ``(n, 6, 6)`` spatial inertias of the links in their ``link_frames`` (Modern
            Robotics' ``Glist``, rows ``[w; v]``), or None for massless links.
        link_frames: ``(n, 4, 4)`` home poses of the links' frames in the space frame
            (``Mlist`` composed: ``M_01``, ``M_01 @ M_12``, ...; ``Mlist``'s last entry
            belongs to ``M``). Needed with ``G``; by default every link frame is the space
            frame at home.
        frame: ``"space"`` or ``"body"``, the frame the columns of ``S`` are given in.
        name, gravity, source, and further keyword arguments: those of :class:`Robot`.
        joint_names, link_names: ``n`` names each (default ``joint1``..., ``link1``...).
        lower, upper: ``(n,)`` joint limits [rad or m] (default unlimited).
        gear: ``(n,)`` gear ratios ``> 0`` (default 1): column ``i`` of ``S`` is ``gear[i]``
            times a unit screw, and the joint moves ``gear[i] * q_i`` (``Joint.gear``).

    Raises:
        ShapeError: ``S``, ``M``, ``G``, ``link_frames``, names or limits of the wrong shape.
        ModelError: a column of ``S`` that is no unit screw (named by joint and column),
            a pose that is not rigid, a ``G_i`` that is not a rigid body's spatial inertia.
        ArgumentError: an unknown ``frame``, or ``G`` without ``link_frames``.

    >>> import numpy as np
    >>> S = np.array([[0, 0, 1, 4, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, -1, -6, 0, -0.1]]).T
    >>> M = np.array([[-1, 0, 0, 0], [0, 1, 0, 6], [0, 0, -1, 2], [0, 0, 0, 1]])
    >>> r = robot_from_screws(S, M)
    >>> r.kind_string, r.joints[2].pitch
    ('RPH', 0.1)
    """
    chain = screws_chain(S, M, G, link_frames=link_frames, frame=frame,
                         joint_names=joint_names, link_names=link_names, lower=lower,
                         upper=upper, gear=gear)
    kwargs.setdefault("base_name", "space")
    return Robot(name, **chain, gravity=gravity, source=source, **kwargs)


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
