"""Robots from URDF: a serial chain between two links of the tree.

Parsed with the standard library's :mod:`xml.etree.ElementTree`: the kinematic and inertial
part of a URDF is a few dozen elements, so no URDF package (and none of the mesh libraries
they pull in) is needed. Only the direct children ``<link>`` and ``<joint>`` of ``<robot>``
are read; ``<transmission>``, ``<gazebo>``, visuals and collisions are ignored.

How the tree becomes a :class:`~kinedyn.Robot`:

- The chain is the path from ``base`` to ``tip``. Its revolute, continuous (revolute with
  infinite limits) and prismatic joints are the robot's joints, in order; the child link of
  each is a robot link, whose frame is the URDF joint frame (so ``point = 0``).
- Fixed joints are merged: their origins are folded into the next moving joint's origin
  (or into ``robot.tool`` after the last one), and their child's inertia is moved into the
  moving link it is rigidly fixed to, with the parallel-axis theorem and the rotation.
- Every other subtree hanging off a chain link (a gripper's fingers, a sensor, links beyond
  the tip) is lumped into that link with all its joints locked at zero. ``robot.lumped``
  lists ``(link, into)`` for every body merged into a robot link. Bodies fixed to the base
  (before the first moving joint) are part of the ground: they move nothing and are dropped.
- ``robot.tool`` is the fixed transform from the last moving link to ``tip``.

Inertia: ``<inertial><origin xyz rpy/>`` places the inertial frame ``C`` in the link frame
``L``; the centre of mass is ``xyz`` and the inertia about it, in link axes, is
``R_LC I_C R_LC^T`` with ``R_LC = Rz(yaw) Ry(pitch) Rx(roll)``.
"""
from __future__ import annotations

import os
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kinedyn.errors import ModelError
from kinedyn.model.robot import Joint, Link, Robot
from kinedyn.spatial import rpy_to_matrix

__all__ = ["robot_from_urdf"]

_MOVING = ("revolute", "continuous", "prismatic")
_KNOWN = _MOVING + ("fixed", "floating", "planar")


@dataclass(frozen=True)
class _UJoint:
    """A URDF joint as written (before any merging)."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4) child frame in parent frame at q = 0
    element: ET.Element
    mimic: bool

    @property
    def moving(self) -> bool:
        return self.type in _MOVING


def robot_from_urdf(path_or_xml: Any, base: str | None = None, tip: str | None = None, *,
                    name: str | None = None, gravity: Any = (0.0, 0.0, -9.81)) -> Robot:
    """A :class:`~kinedyn.Robot` for the serial chain from ``base`` to ``tip`` of a URDF.

    Args:
        path_or_xml: a file path (``str`` or ``os.PathLike``), or the URDF text itself (a
            string starting with ``<``).
        base: the fixed link the chain starts from; default the root link of the tree.
        tip: the end-effector link; ``robot.tool`` is its pose in the last moving link.
            Default: walking from ``base``, follow the child whose subtree holds the most
            moving joints; stop where no child adds a moving joint (the tip is then the child
            link of the last moving joint) or where two children tie (symmetric gripper
            fingers: the tip is the link they hang from, e.g. Panda's ``panda_hand``).
        name: the robot's name; default the ``<robot name=...>`` attribute.
        gravity: ``(3,)`` [m/s^2] in the base frame.

    Raises:
        ModelError: missing file (names the path), broken XML (element ``"xml"``), a link or
            joint that is malformed or unsupported (floating, planar, or mimic joints on the
            chain; names it), a physically impossible inertia (names the link), a ``base`` or
            ``tip`` that does not exist or a ``tip`` not below ``base``.

    >>> xml = '''<robot name="pendulum">
    ...   <link name="base"/>
    ...   <link name="arm"><inertial><mass value="2"/><origin xyz="0 0 -0.5"/>
    ...     <inertia ixx="0.1" ixy="0" ixz="0" iyy="0.1" iyz="0" izz="0.01"/></inertial></link>
    ...   <joint name="hinge" type="continuous"><parent link="base"/><child link="arm"/>
    ...     <axis xyz="0 1 0"/></joint>
    ... </robot>'''
    >>> r = robot_from_urdf(xml)
    >>> r.n, r.kinds, r.links[0].mass, r.tip_name
    (1, ('revolute',), 2.0, 'arm')
    """
    root, source = _read(path_or_xml)
    bodies: dict[str, Link] = {}
    for e in root.findall("link"):
        body = _link(e)
        if body.name in bodies:
            raise ModelError(f"link {body.name!r}: defined twice", body.name)
        bodies[body.name] = body
    joints = [_joint(e, bodies) for e in root.findall("joint")]
    by_child: dict[str, _UJoint] = {}
    children: dict[str, list[_UJoint]] = {k: [] for k in bodies}
    seen: set[str] = set()
    for j in joints:
        if j.name in seen:
            raise ModelError(f"joint {j.name!r}: duplicate joint name", j.name)
        seen.add(j.name)
        if j.child in by_child:
            raise ModelError(f"joint {j.name!r}: link {j.child!r} already has parent joint "
                             f"{by_child[j.child].name!r} (a URDF is a tree)", j.name, j.child)
        by_child[j.child] = j
        children[j.parent].append(j)
    root_link = _root(bodies, by_child, children)

    base = root_link if base is None else base
    if base not in bodies:
        raise ModelError(f"link {base!r}: base link not in the URDF", base)
    tip = _default_tip(base, children) if tip is None else tip
    if tip not in bodies:
        raise ModelError(f"link {tip!r}: tip link not in the URDF", tip)
    path = _path(base, tip, by_child)

    # Walk the chain. owner[link] = (index of the robot link it is rigidly fixed to, or -1
    # for the base; pose of that link in the owner's frame).
    rjoints: list[Joint] = []
    names: list[str] = []
    owner: dict[str, tuple[int, np.ndarray]] = {base: (-1, np.eye(4))}
    X = np.eye(4)  # pose of the current path link in the last moving link (or base)
    for j in path:
        if j.type in ("floating", "planar"):
            raise ModelError(f"joint {j.name!r}: {j.type} joints are not supported (choose a "
                             "base link below it)", j.name, j.type)
        if j.moving:
            if j.mimic:
                raise ModelError(f"joint {j.name!r}: mimic joints are not supported on the "
                                 "chain (only on lumped branches, where they are locked)",
                                 j.name)
            rjoints.append(_moving_joint(j, X @ j.origin))
            names.append(j.child)
            X = np.eye(4)
        else:
            X = X @ j.origin
        owner[j.child] = (len(rjoints) - 1, X)
    if not rjoints:
        raise ModelError(f"link {tip!r}: no moving joint between base {base!r} and tip {tip!r} "
                         "(pass tip=)", tip)

    # Gather every body rigidly attached to each robot link: the chain links themselves, the
    # fixed links between them, and the locked subtrees hanging off any of them.
    parts: list[list[tuple[Link, np.ndarray]]] = [[] for _ in rjoints]
    lumped: list[tuple[str, str]] = []
    on_path = {j.name for j in path}
    stack = [(lk, owner[lk][0], owner[lk][1]) for lk in [base] + [j.child for j in path]]
    for link, i, X_ol in stack:  # the stack grows while we walk it
        if i >= 0:
            parts[i].append((bodies[link], X_ol))
            if link != names[i]:
                lumped.append((link, names[i]))
        for j in children[link]:
            if j.name in on_path:
                continue
            if j.type in ("floating", "planar"):
                raise ModelError(f"joint {j.name!r}: {j.type} joints are not supported, even "
                                 "on a lumped branch", j.name, j.type)
            stack.append((j.child, i, X_ol @ j.origin))
    links = [_merge(names[i], parts[i]) for i in range(len(rjoints))]
    return Robot(name or root.get("name") or "urdf_robot", tuple(rjoints), tuple(links),
                 gravity=gravity, tool=X, base_name=base, tip_name=tip, lumped=tuple(lumped),
                 source=source)


# -- reading ------------------------------------------------------------------------------
def _read(path_or_xml: Any) -> tuple[ET.Element, str]:
    if isinstance(path_or_xml, bytes):
        path_or_xml = path_or_xml.decode("utf-8", errors="replace")
    if isinstance(path_or_xml, str) and path_or_xml.lstrip().startswith("<"):
        text, source = path_or_xml, "URDF text"
    elif isinstance(path_or_xml, (str, os.PathLike)):
        p = Path(path_or_xml)
        if not p.is_file():
            raise ModelError(f"URDF file not found: {str(p)!r}", str(p), str(p))
        text, source = p.read_text(encoding="utf-8", errors="replace"), str(p)
    else:
        raise ModelError(f"xml: expected a URDF path or XML text, given {type(path_or_xml)}",
                         "xml", path_or_xml)
    try:
        root = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"xml: not well-formed XML in {source} ({exc})", "xml", str(exc)) from None
    if root.tag != "robot":
        raise ModelError(f"xml: root element is <{root.tag}>, a URDF's is <robot>", "xml",
                         root.tag)
    return root, source


def _floats(e: ET.Element | None, attr: str, k: int, default: Any, where: str,
            element: str) -> np.ndarray:
    """Attribute ``attr`` of ``e`` as ``k`` floats; ``default`` when absent (None: required)."""
    text = None if e is None else e.get(attr)
    if text is None:
        if default is None:
            tag = "element" if e is None else f"<{e.tag}>"
            raise ModelError(f"{where}: {tag} is missing attribute {attr!r}", element, attr)
        return np.array(default, dtype=float).reshape(k)
    try:
        v = np.array([float(x) for x in text.split()], dtype=float)
    except ValueError:
        raise ModelError(f"{where}: <{e.tag} {attr}={text!r}> is not a number list", element,
                         text) from None
    if v.shape != (k,):
        raise ModelError(f"{where}: <{e.tag} {attr}={text!r}> needs {k} numbers", element, text)
    return v


def _pose(e: ET.Element | None, where: str, element: str) -> np.ndarray:
    """The ``(4, 4)`` pose of an ``<origin xyz rpy>`` (identity when absent)."""
    X = np.eye(4)
    X[:3, :3] = rpy_to_matrix(_floats(e, "rpy", 3, (0, 0, 0), where, element))
    X[:3, 3] = _floats(e, "xyz", 3, (0, 0, 0), where, element)
    return X


def _named(e: ET.Element, what: str) -> str:
    n = e.get("name")
    if not n:
        raise ModelError(f"xml: a <{what}> has no name attribute", "xml", ET.tostring(e)[:80])
    return n


def _link(e: ET.Element) -> Link:
    name = _named(e, "link")
    where = f"link {name!r}"
    inertial = e.find("inertial")
    if inertial is None:
        return Link(name)
    mass_e, inertia_e = inertial.find("mass"), inertial.find("inertia")
    if mass_e is None or inertia_e is None:
        missing = "<mass>" if mass_e is None else "<inertia>"
        raise ModelError(f"{where}: <inertial> has no {missing}", name, missing)
    mass = _floats(mass_e, "value", 1, None, where, name)[0]
    xx, xy, xz, yy, yz, zz = (_floats(inertia_e, a, 1, None, where, name)[0]
                              for a in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz"))
    I_C = np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]])
    X_LC = _pose(inertial.find("origin"), where, name)
    R = X_LC[:3, :3]
    return Link(name, mass, X_LC[:3, 3], R @ I_C @ R.T)  # Link validates and names the link


def _joint(e: ET.Element, bodies: dict[str, Link]) -> _UJoint:
    name = _named(e, "joint")
    where = f"joint {name!r}"
    kind = e.get("type")
    if kind is None:
        raise ModelError(f"{where}: missing attribute 'type'", name, None)
    if kind not in _KNOWN:
        raise ModelError(f"{where}: unknown joint type {kind!r} (known: {', '.join(_KNOWN)})",
                         name, kind)
    ends = []
    for tag in ("parent", "child"):
        t = e.find(tag)
        link = None if t is None else t.get("link")
        if link is None:
            raise ModelError(f"{where}: missing <{tag} link=...>", name, tag)
        if link not in bodies:
            raise ModelError(f"{where}: {tag} link {link!r} is not in the URDF", name, link)
        ends.append(link)
    return _UJoint(name, kind, ends[0], ends[1], _pose(e.find("origin"), where, name), e,
                   e.find("mimic") is not None)


def _moving_joint(j: _UJoint, origin: np.ndarray) -> Joint:
    """The kinedyn Joint of a URDF moving joint, with its (fixed-merged) ``origin``."""
    e, where = j.element, f"joint {j.name!r}"
    axis = _floats(e.find("axis"), "xyz", 3, (1, 0, 0), where, j.name)
    lim, dyn = e.find("limit"), e.find("dynamics")
    if j.type == "continuous":
        lower, upper = -np.inf, np.inf
    elif lim is None:
        raise ModelError(f"{where}: a {j.type} joint needs <limit lower upper effort velocity> "
                         "(use type 'continuous' for an unlimited revolute joint)", j.name)
    else:
        lower = _floats(lim, "lower", 1, 0.0, where, j.name)[0]
        upper = _floats(lim, "upper", 1, 0.0, where, j.name)[0]

    def num(el: ET.Element | None, attr: str, default: float) -> float:
        return float(_floats(el, attr, 1, default, where, j.name)[0]) if el is not None \
            else default

    return Joint(j.name, "prismatic" if j.type == "prismatic" else "revolute", origin, axis,
                 lower=lower, upper=upper, velocity=num(lim, "velocity", np.inf),
                 effort=num(lim, "effort", np.inf), damping=num(dyn, "damping", 0.0),
                 friction=num(dyn, "friction", 0.0))


# -- the tree -------------------------------------------------------------------------------
def _root(bodies: dict[str, Link], by_child: dict[str, _UJoint],
          children: dict[str, list[_UJoint]]) -> str:
    roots = [k for k in bodies if k not in by_child]
    if len(roots) != 1:
        raise ModelError(f"xml: a URDF is one tree with one root link, found "
                         f"{len(roots)} ({', '.join(roots) or 'a cycle'})", "xml", roots)
    reached, stack = set(), [roots[0]]
    while stack:
        k = stack.pop()
        reached.add(k)
        stack.extend(j.child for j in children[k])
    if len(reached) != len(bodies):
        stray = sorted(set(bodies) - reached)
        raise ModelError(f"xml: links {stray} are not connected to the root {roots[0]!r} "
                         "(a cycle of joints?)", "xml", stray)
    return roots[0]


def _default_tip(base: str, children: dict[str, list[_UJoint]]) -> str:
    """The link where the walk down the deepest moving chain from ``base`` stops."""
    depth: dict[str, int] = {}

    def score(j: _UJoint) -> int:  # floating and planar count, to fail with a clear message
        return (j.type != "fixed") + moving_depth(j.child)

    def moving_depth(link: str) -> int:  # most moving joints on a path down from link
        if link not in depth:
            depth[link] = max((score(j) for j in children[link]), default=0)
        return depth[link]

    link = base
    while True:
        scores = [(score(j), j.child) for j in children[link]]
        best = max((s for s, _ in scores), default=0)
        leaders = [c for s, c in scores if s == best]
        if best == 0 or len(leaders) > 1:
            return link
        link = leaders[0]


def _path(base: str, tip: str, by_child: dict[str, _UJoint]) -> list[_UJoint]:
    """The joints from ``base`` down to ``tip``."""
    path, link = [], tip
    while link != base:
        j = by_child.get(link)
        if j is None:
            raise ModelError(f"link {tip!r}: tip is not below base {base!r} in the URDF tree",
                             tip, base)
        path.append(j)
        link = j.parent
    return path[::-1]


def _merge(name: str, parts: list[tuple[Link, np.ndarray]]) -> Link:
    """One link from bodies ``(body, X_LB)`` rigidly fixed to link frame ``L``."""
    moved = [(b.mass, X[:3, :3] @ b.com + X[:3, 3], X[:3, :3] @ b.inertia @ X[:3, :3].T)
             for b, X in parts]
    m = sum(mi for mi, _, _ in moved)
    if m == 0.0:
        return Link(name)
    c = sum(mi * ci for mi, ci, _ in moved) / m
    I_c = np.zeros((3, 3))
    for mi, ci, Ii in moved:
        d = ci - c
        I_c += Ii + mi * (d @ d * np.eye(3) - np.outer(d, d))
    return Link(name, m, c, 0.5 * (I_c + I_c.T))
