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
- Only the bodies the chain carries are validated, and the merged links must be rigid
  bodies (see :func:`kinedyn.model.robot_from_urdf`).

Inertia: ``<inertial><origin xyz rpy/>`` places the inertial frame ``C`` in the link frame
``L``; the centre of mass is ``xyz`` and the inertia about it, in link axes, is
``R_LC I_C R_LC^T`` with ``R_LC = Rz(yaw) Ry(pitch) Rx(roll)``.
"""
from __future__ import annotations

import difflib
import os
import stat
import warnings
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from kinedyn.errors import ModelError
from kinedyn.model._build import INERTIA_ATOL, combine_bodies
from kinedyn.model.parts import Joint, Link
from kinedyn.spatial import rpy_to_matrix

__all__ = ["urdf_chain", "MimicJointWarning"]


class MimicJointWarning(UserWarning):
    """A URDF mimic joint (one that follows another, its driver) became part of a kinedyn
    chain: kinedyn has no coupled joints, so the follower either moves as an independent
    joint (on the chain) or is locked at zero (on a lumped branch), whatever its driver does.

    Attributes:
        follower: the mimic joint's name.
        driver: the joint it follows.
    """

    def __init__(self, message: str, follower: str, driver: str) -> None:
        self.follower = follower
        self.driver = driver
        super().__init__(message)

_MOVING = ("revolute", "continuous", "prismatic")
_KNOWN = _MOVING + ("fixed", "floating", "planar")


@dataclass(frozen=True)
class _UBody:
    """A URDF link's inertial data as written, checked only if a chain needs the body."""

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray  # about the centre of mass, in link axes


@dataclass(frozen=True)
class _UJoint:
    """A URDF joint as written (before any merging)."""

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray  # (4, 4) child frame in parent frame at q = 0
    element: ET.Element
    mimic: str | None  # the driver's name, for a mimic joint
    mimic_offset: float = 0.0

    @property
    def moving(self) -> bool:
        return self.type in _MOVING


def urdf_chain(path_or_xml: str | bytes | os.PathLike, base: str | None = None,
               tip: str | None = None) -> dict[str, Any]:
    """The fields of the :class:`~kinedyn.Robot` of the chain from ``base`` to ``tip``
    (``name`` from the file, ``joints``, ``links``, ``tool``, ``base_name``, ``tip_name``,
    ``lumped``, ``source``): see :func:`kinedyn.model.robot_from_urdf`, which makes it."""
    root, source = _read(path_or_xml)
    bodies: dict[str, _UBody] = {}
    for e in root.findall("link"):
        body = _link(e)
        if body.name in bodies:
            raise ModelError(f"link {body.name!r}: defined twice", body.name)
        bodies[body.name] = body
    if not bodies:
        raise ModelError(f"xml: the URDF ({source}) has no <link>", "xml", source)
    joints = [_joint(e, bodies) for e in root.findall("joint")]
    by_child: dict[str, _UJoint] = {}
    children: dict[str, list[_UJoint]] = {k: [] for k in bodies}
    by_name: dict[str, _UJoint] = {}
    for j in joints:
        if j.name in by_name:
            raise ModelError(f"joint {j.name!r}: duplicate joint name", j.name)
        by_name[j.name] = j
        if j.child in by_child:
            raise ModelError(f"joint {j.name!r}: link {j.child!r} already has parent joint "
                             f"{by_child[j.child].name!r} (a URDF is a tree)", j.name, j.child)
        by_child[j.child] = j
        children[j.parent].append(j)
    root_link = _root(bodies, by_child, children)

    base = root_link if base is None else base
    _known_link(base, "base", bodies)
    tip = _default_tip(base, children) if tip is None else tip
    _known_link(tip, "tip", bodies)
    path = _path(base, tip, by_child)
    chain = f"chain {base!r} -> {tip!r}"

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
            if j.mimic is not None:
                _warn_mimic(j, by_name, on_chain=True)
            rjoints.append(_moving_joint(j, X @ j.origin))
            names.append(j.child)
            X = np.eye(4)
        else:
            X = X @ j.origin
        owner[j.child] = (len(rjoints) - 1, X)
    if not rjoints:
        raise ModelError(f"link {tip!r}: no moving joint between base {base!r} and tip {tip!r}",
                         tip)

    # Gather every body rigidly attached to each robot link: the chain links themselves, the
    # fixed links between them, and the locked subtrees hanging off any of them.
    parts: list[list[tuple[_UBody, np.ndarray]]] = [[] for _ in rjoints]
    suspects: list[list[str]] = [[] for _ in rjoints]
    lumped: list[tuple[str, str]] = []
    on_path = {j.name for j in path}
    moving = {j.name for j in path if j.moving}
    stack = [(lk, owner[lk][0], owner[lk][1]) for lk in [base] + [j.child for j in path]]
    for link, i, X_ol in stack:  # the stack grows while we walk it
        if i >= 0:
            into = names[i]
            parts[i].append((bodies[link], X_ol))
            if not _check_body(bodies[link], into, chain):
                suspects[i].append(link)
            if link != into:
                lumped.append((link, into))
        for j in children[link]:
            if j.name in on_path:
                continue
            if j.type in ("floating", "planar"):
                raise ModelError(f"joint {j.name!r}: {j.type} joints are not supported, even "
                                 "on a lumped branch", j.name, j.type)
            # a locked follower is wrong when its driver moves or its offset is not 0
            if i >= 0 and j.mimic is not None and (j.mimic in moving or j.mimic_offset != 0.0):
                _warn_mimic(j, by_name, on_chain=False)
            stack.append((j.child, i, X_ol @ j.origin))
    links = [_merge(names[i], parts[i], chain, suspects[i]) for i in range(len(rjoints))]
    return dict(name=root.get("name") or "urdf_robot", joints=tuple(rjoints),
                links=tuple(links), tool=X, base_name=base, tip_name=tip, lumped=tuple(lumped),
                source=source)


def _known_link(link: Any, role: str, bodies: dict[str, _UBody]) -> None:
    if isinstance(link, str) and link in bodies:
        return
    near = difflib.get_close_matches(str(link), list(bodies), n=5, cutoff=0.0)
    raise ModelError(f"{role} link {link!r} not found in the URDF; nearest: {', '.join(near)}",
                     str(link), near)


def _warn_mimic(j: _UJoint, by_name: dict[str, _UJoint], on_chain: bool) -> None:
    driver = j.mimic or "?"
    if on_chain:
        what = "moves as an independent joint"
    else:
        what = ("is locked at zero on a lumped branch, while its driver moves" if
                j.mimic_offset == 0.0 else "is locked at zero on a lumped branch, not at its "
                f"offset {j.mimic_offset:g}")
    how = "" if driver in by_name else f" (no joint {driver!r} in the file)"
    warnings.warn(MimicJointWarning(
        f"joint {j.name!r} mimics joint {driver!r}{how}; kinedyn has no coupled joints, so "
        f"it {what}", j.name, driver), stacklevel=3)


def _check_body(body: _UBody, into: str, chain: str) -> bool:
    """Validate a body the chain needs; the error names it, where it went and the chain.

    Returns False for a body whose inertia alone is not physically possible (not positive
    semi-definite, breaking the triangle inequality, or on a massless body) but is otherwise
    sound (finite, symmetric): what the
    dynamics use is the merged link, which :func:`_merge` checks, and real files lump such
    bodies (PR2's 0.01 kg-m^2 ``sensor_mount_link``) into links that make the sum possible.
    """
    where = chain if body.name == into else f"lumped into {into!r} of the {chain}"
    try:
        Link(body.name, body.mass, body.com, body.inertia)
    except ModelError as exc:
        I = body.inertia
        sound = (np.all(np.isfinite(I)) and np.max(np.abs(I - I.T))
                 <= 1e-9 * np.max(np.abs(I)) + INERTIA_ATOL)
        try:  # sound numbers, so only the inertia's physics failed: leave it to the sum
            Link(body.name, body.mass, body.com)
        except ModelError:
            sound = False
        if not sound:
            raise ModelError(f"{exc} (needed by the {where})", body.name, exc.value) from None
        return False
    return True


# -- reading ------------------------------------------------------------------------------
def _read(path_or_xml: Any) -> tuple[ET.Element, str]:
    """The parsed ``<robot>`` element and a description of where it came from."""
    if isinstance(path_or_xml, (bytes, bytearray)):
        data, source = bytes(path_or_xml), "URDF bytes"
    elif isinstance(path_or_xml, str) and path_or_xml.lstrip("\ufeff \t\r\n").startswith("<"):
        # expat decodes nothing in a str; drop a byte-order mark and any declared encoding
        # (the text is already decoded) by handing it over as UTF-8 bytes
        text = path_or_xml.lstrip("\ufeff")
        data, source = _reencoded(text), "URDF text"
    elif isinstance(path_or_xml, str) and ("\n" in path_or_xml or len(path_or_xml) > 1024):
        shown = repr(path_or_xml[:40]) + ("..." if len(path_or_xml) > 40 else "")
        raise ModelError(f"xml: {shown} is neither a URDF file path nor XML text (which starts "
                         "with '<')", "xml", path_or_xml[:200])
    elif isinstance(path_or_xml, (str, os.PathLike)):
        data, source = _file_bytes(path_or_xml), str(path_or_xml)
    else:
        raise ModelError(f"xml: expected a URDF path or XML text, given "
                         f"{type(path_or_xml).__name__}", "xml", path_or_xml)
    try:
        root = ET.fromstring(data)
    except ET.ParseError as exc:
        raise ModelError(f"xml: not well-formed XML in {source} ({exc})", "xml", str(exc)) from None
    if root.tag != "robot":
        raise ModelError(f"xml: root element is <{root.tag}>, a URDF's is <robot>", "xml",
                         root.tag)
    return root, source


def _reencoded(text: str) -> bytes:
    head = text.lstrip()
    if head.startswith("<?xml"):
        end = head.find("?>")
        if end > 0:
            head = head[end + 2:]
    return ('<?xml version="1.0" encoding="UTF-8"?>' + head).encode("utf-8")


def _file_bytes(path: Any) -> bytes:
    text = str(path)
    shown = text if len(text) <= 80 and "\n" not in text else repr(text[:77]) + "..."
    p = Path(path)
    try:
        st = p.stat()
    except FileNotFoundError:
        raise ModelError(f"URDF file not found: {shown} (nor is it XML text, which starts "
                         "with '<')", text, text) from None
    except OSError as exc:
        raise ModelError(f"URDF file {shown}: cannot be read ({exc.strerror})", text,
                         text) from None
    if stat.S_ISDIR(st.st_mode):
        raise ModelError(f"URDF path {shown} is a directory, not a file", text, text)
    if not stat.S_ISREG(st.st_mode):
        kind = ("a character device" if stat.S_ISCHR(st.st_mode) else
                "a block device" if stat.S_ISBLK(st.st_mode) else
                "a named pipe" if stat.S_ISFIFO(st.st_mode) else
                "a socket" if stat.S_ISSOCK(st.st_mode) else "not a regular file")
        raise ModelError(f"URDF path {shown} is {kind}, not a regular file", text, text)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ModelError(f"URDF file {shown}: cannot be read ({exc.strerror})", text,
                         text) from None
    if not data.strip():
        raise ModelError(f"URDF file {shown} is empty", text, text)
    return data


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


def _link(e: ET.Element) -> _UBody:
    name = _named(e, "link")
    where = f"link {name!r}"
    inertial = e.find("inertial")
    if inertial is None:
        return _UBody(name, 0.0, np.zeros(3), np.zeros((3, 3)))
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
    return _UBody(name, float(mass), X_LC[:3, 3], R @ I_C @ R.T)


def _joint(e: ET.Element, bodies: dict[str, _UBody]) -> _UJoint:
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
    mimic = e.find("mimic")
    offset = 0.0 if mimic is None else float(_floats(mimic, "offset", 1, 0.0, where, name)[0])
    return _UJoint(name, kind, ends[0], ends[1], _pose(e.find("origin"), where, name), e,
                   None if mimic is None else (mimic.get("joint") or ""), offset)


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
def _root(bodies: dict[str, _UBody], by_child: dict[str, _UJoint],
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
    # depth[link]: most moving joints on a path down from link. Floating and planar joints
    # count, so that a chain through them fails later with a clear message. Post-order
    # without recursion: URDF chains can be thousands of links long.
    depth: dict[str, int] = {}
    stack = [(base, False)]
    while stack:
        link, expanded = stack.pop()
        if expanded:
            depth[link] = max(((j.type != "fixed") + depth[j.child] for j in children[link]),
                              default=0)
        elif link not in depth:
            stack.append((link, True))
            stack.extend((j.child, False) for j in children[link])

    link = base
    while True:
        scores = [((j.type != "fixed") + depth[j.child], j.child) for j in children[link]]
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
            raise ModelError(f"link {tip!r}: tip is not below base {base!r} in the URDF tree "
                             f"(the path up from it ends at {link!r})", tip, base)
        path.append(j)
        link = j.parent
    return path[::-1]


def _merge(name: str, parts: list[tuple[_UBody, np.ndarray]], chain: str,
           suspects: list[str]) -> Link:
    """One link from bodies ``(body, X_LB)`` rigidly fixed to link frame ``L``; ``suspects``
    are the parts whose inertia alone is impossible (named if the sum is too)."""
    moved = [(b.mass, X[:3, :3] @ b.com + X[:3, 3], X[:3, :3] @ b.inertia @ X[:3, :3].T)
             for b, X in parts]
    m, c, I_c = combine_bodies(moved)
    try:
        return Link(name, m, c, I_c)
    except ModelError as exc:
        if suspects == [name] and len(parts) == 1:
            detail = f"needed by the {chain}"
        else:
            culprits = (f"; impossible on their own: {', '.join(map(repr, suspects))}"
                        if suspects else "")
            detail = (f"with the bodies merged into it "
                      f"({', '.join(repr(b.name) for b, _ in parts)}){culprits}; needed by the "
                      f"{chain}")
        raise ModelError(f"{exc} ({detail})", suspects[0] if len(suspects) == 1 else name,
                         exc.value) from None
