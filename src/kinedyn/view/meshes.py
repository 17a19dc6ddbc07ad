"""A URDF's ``<visual>`` elements, placed on the links of a :class:`~kinedyn.Robot`.

kinedyn's URDF reader keeps only the kinematic and inertial part of a file, and merges fixed
joints and locked branches into the moving links (``robot.lumped``); the viewer reads the
file again for its visuals and hangs each on the robot link (or the base) it is rigidly fixed
to, with the fixed transforms of the merged joints folded into its local pose. That is the
same walk as :func:`kinedyn.model.urdf.urdf_chain`'s, so the meshes of a merged link (a
flange, a hand, the fingers locked at zero) sit where Pinocchio puts those frames.

Meshes (``<mesh filename scale>``: STL, DAE, OBJ, through trimesh) are found by
:func:`resolve`: a plain or ``file://`` path relative to the URDF's folder, or
``package://NAME/rest`` against, in order, a folder ``NAME`` above the URDF, the folders of
``$ROS_PACKAGE_PATH`` (``NAME`` in them, or ``share/NAME``), ``package_paths`` given by the
caller, and the install of example-robot-data (its ``share`` folder).
"""
from __future__ import annotations

import os
import site
import sysconfig
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from kinedyn.errors import ArgumentError

__all__ = ["Geometry", "Visual", "urdf_visuals", "resolve", "load_mesh"]

#: Grey of a visual with no material colour [0-1 RGB].
DEFAULT_COLOR = (0.72, 0.74, 0.78)


@dataclass(frozen=True, eq=False)
class Geometry:
    """One shape in its own frame.

    Attributes:
        kind: ``"mesh"`` (``vertices`` and ``faces``), ``"box"`` (``size`` = three edge
            lengths [m]), ``"cylinder"`` (``size`` = (radius, length) [m], along z, centred),
            ``"sphere"`` (``size`` = (radius,) [m]) or ``"line"`` (``vertices`` (k, 3) [m], a
            polyline).
        size: the primitive's dimensions [m] (empty for a mesh or a line).
        vertices, faces: ``(k, 3)`` float32 [m] and ``(m, 3)`` uint32 for a mesh.
        color: ``(3,)`` RGB in [0, 1].
        opacity: 1 for opaque.
        source: the file a mesh came from ("" for primitives).
    """

    kind: str
    size: tuple = ()
    vertices: np.ndarray | None = None
    faces: np.ndarray | None = None
    color: tuple = DEFAULT_COLOR
    opacity: float = 1.0
    source: str = ""


@dataclass(frozen=True, eq=False)
class Visual:
    """A shape rigidly attached to a frame of the robot.

    Attributes:
        name: unique name in the scene (used as the viewer's node name).
        frame: index into :func:`kinedyn.link_poses`: 0 the base, ``i + 1`` link ``i``.
        X_FV: ``(4, 4)`` pose of the shape in that frame.
        geometry: the :class:`Geometry`.
        body: the URDF link (or the part of the robot) it belongs to.
    """

    name: str
    frame: int
    X_FV: np.ndarray
    geometry: Geometry
    body: str = ""


def _parse_tree(root: ET.Element):
    """URDF links' visual elements, and joints as child -> (parent, origin)."""
    from kinedyn.model.urdf import _pose  # the reader's own <origin> parsing

    parent: dict[str, tuple[str, np.ndarray]] = {}
    for j in root.findall("joint"):
        p, c = j.find("parent"), j.find("child")
        if p is None or c is None:
            continue
        parent[c.get("link", "")] = (p.get("link", ""), _pose(j.find("origin"), "joint", "joint"))
    materials = {m.get("name"): m for m in root.findall("material")}
    return parent, materials


def _color(vis: ET.Element, materials: dict) -> tuple | None:
    m = vis.find("material")
    if m is None:
        return None
    c = m.find("color")
    if c is None and m.get("name") in materials:
        c = materials[m.get("name")].find("color")
    if c is None or not c.get("rgba"):
        return None
    try:
        rgba = [float(x) for x in c.get("rgba").split()]
    except ValueError:
        return None
    return tuple(rgba[:3]) if len(rgba) == 4 else None


def urdf_visuals(robot, urdf=None, *, package_paths: Sequence[str] = (), kind: str = "visual",
                 X_KU: np.ndarray | None = None, link_offsets: Sequence[np.ndarray] | None = None
                 ) -> tuple[list[Visual], list[str]]:
    """The visuals of a URDF on the frames of ``robot``.

    Args:
        robot: a :class:`~kinedyn.Robot` made from this URDF (``Robot.from_urdf``), whose
            links carry the URDF's link names; or, with ``link_offsets``, one whose link
            frames are rigidly offset from the URDF's (a DH model of the same arm).
        urdf: path of the URDF file; default ``robot.source`` (where ``Robot.from_urdf``
            read it).
        package_paths: more folders to look for ``package://NAME`` in.
        kind: ``"visual"`` or ``"collision"``: which elements to draw.
        X_KU: ``(4, 4)`` pose of the URDF's base link in the robot's base frame (identity).
        link_offsets: per robot link ``i``, the ``(4, 4)`` pose of the URDF link frame in the
            robot's link frame ``i`` (identity each, for a robot read from this URDF).

    Returns:
        ``(visuals, problems)``: the placed visuals, and one line per visual that could not
        be drawn (a mesh file not found or not readable).
    """
    from kinedyn.model.urdf import _pose, _read

    if kind not in ("visual", "collision"):
        raise ArgumentError("meshes", kind, "expected 'visual' or 'collision' (or None for "
                            f"primitives), given {kind!r}")
    source = str(urdf) if urdf is not None else robot.source
    if urdf is None and not (source and Path(source).is_file()):
        raise ArgumentError("urdf", None, f"robot {robot.name!r} keeps no URDF file "
                            f"(source {source!r}); pass urdf=PATH")
    root, where = _read(source)
    folder = Path(where).parent if Path(where).is_file() else Path.cwd()
    parent, materials = _parse_tree(root)
    in_file = {e.get("name") for e in root.findall("link")}
    missing = [lk.name for lk in robot.links if lk.name not in in_file]
    if missing:  # the shapes would all land on the base: a URDF of another robot
        raise ArgumentError("urdf", where, f"link {missing[0]!r} of robot {robot.name!r} is "
                            f"not in {where} ({len(missing)} of its {robot.n} links are "
                            "not): not this robot's URDF")
    index = {robot.base_name: 0}
    index.update({lk.name: i + 1 for i, lk in enumerate(robot.links)})
    X_KU = np.eye(4) if X_KU is None else np.asarray(X_KU, float)
    offsets = [np.eye(4)] + ([np.asarray(X, float) for X in link_offsets] if link_offsets
                             is not None else [np.eye(4)] * robot.n)

    def placement(link: str) -> tuple[int, np.ndarray]:
        # Up the tree to the nearest robot link or the base: the joints on the way are fixed
        # or locked at zero (kinedyn lumps such bodies into that link).
        X, seen = np.eye(4), set()
        while link not in index:
            if link not in parent or link in seen:  # above the base: place from the root
                return -1, X
            seen.add(link)
            up, X_pc = parent[link]
            X, link = X_pc @ X, up
        i = index[link]
        return i, offsets[i] @ X

    def from_root(link: str) -> np.ndarray:
        X, seen = np.eye(4), set()
        while link in parent and link not in seen:
            seen.add(link)
            up, X_pc = parent[link]
            X, link = X_pc @ X, up
        return X

    # Bodies above or beside the base (a world link, a stand) are placed through the root.
    X_base_root = np.linalg.inv(from_root(robot.base_name))
    visuals: list[Visual] = []
    problems: list[str] = []
    for e in root.findall("link"):
        name = e.get("name", "")
        i, X_FL = placement(name)
        if i == -1:
            i, X_FL = 0, X_base_root @ from_root(name)
        if i == 0:
            X_FL = X_KU @ X_FL
        for k, vis in enumerate(e.findall(kind)):
            X_LV = _pose(vis.find("origin"), f"link {name!r}", name)
            color = _color(vis, materials)
            try:
                geoms = _geometries(vis.find("geometry"), folder, package_paths, color)
            except (OSError, ValueError, ImportError) as exc:
                problems.append(f"link {name!r}: {exc}")
                continue
            for m, (X_VG, g) in enumerate(geoms):
                visuals.append(Visual(f"{name}/{kind}{k}_{m}", i, X_FL @ X_LV @ X_VG, g, name))
    return visuals, problems


def _geometries(geom: ET.Element | None, folder: Path, package_paths, color
                ) -> list[tuple[np.ndarray, Geometry]]:
    if geom is None or len(geom) == 0:
        return []
    shape = geom[0]
    c = color if color is not None else DEFAULT_COLOR

    def floats(attr, k):
        v = [float(x) for x in (shape.get(attr) or "").split()]
        if len(v) != k:
            raise ValueError(f"<{shape.tag} {attr}={shape.get(attr)!r}> needs {k} numbers")
        return v

    if shape.tag == "box":
        return [(np.eye(4), Geometry("box", tuple(floats("size", 3)), color=c))]
    if shape.tag == "cylinder":
        return [(np.eye(4), Geometry("cylinder", (floats("radius", 1)[0],
                                                  floats("length", 1)[0]), color=c))]
    if shape.tag == "sphere":
        return [(np.eye(4), Geometry("sphere", (floats("radius", 1)[0],), color=c))]
    if shape.tag == "mesh":
        path = resolve(shape.get("filename") or "", folder, package_paths)
        scale = np.array(floats("scale", 3) if shape.get("scale") else (1.0, 1.0, 1.0))
        return [(np.eye(4), g) for g in load_mesh(path, scale, color)]
    raise ValueError(f"<{shape.tag}> geometry is not drawn (box, cylinder, sphere, mesh are)")


def _erd_share() -> list[Path]:
    """example-robot-data's ``share`` folders (it installs under ``cmeel.prefix``)."""
    out = []
    try:  # the package's own answer first, where it has one
        from example_robot_data.robots_loader import getModelPath  # type: ignore
        out.append(Path(getModelPath("ur_description/urdf/ur5_robot.urdf")).parents[2])
    except Exception:  # not installed, or a version without the loader: look for the files
        pass
    for sp in [sysconfig.get_paths()["purelib"], *site.getsitepackages()]:
        p = Path(sp) / "cmeel.prefix" / "share"
        if (p / "example-robot-data").is_dir():
            out.append(p)
    return out


def resolve(filename: str, folder: str | os.PathLike = ".", package_paths: Sequence[str] = ()
            ) -> Path:
    """The file a URDF's mesh ``filename`` names (see the module's docstring for the order).

    Raises:
        FileNotFoundError: naming the file and every place looked in.
    """
    folder = Path(folder)
    if filename.startswith("file://"):
        p = Path(filename[len("file://"):])
        p = p if p.is_absolute() else folder / p
        if p.is_file():
            return p
        raise FileNotFoundError(f"mesh {filename!r} not found (looked at {p})")
    if not filename.startswith("package://"):
        p = Path(filename)
        p = p if p.is_absolute() else folder / p
        if p.is_file():
            return p
        raise FileNotFoundError(f"mesh {filename!r} not found (looked at {p})")
    package, _, rest = filename[len("package://"):].partition("/")
    roots: list[Path] = []
    for up in [folder, *folder.resolve().parents]:
        if up.name == package:
            roots.append(up)
    for entry in [*os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep), *package_paths]:
        if entry:
            roots += [Path(entry) / package, Path(entry) / "share" / package, Path(entry)]
    roots += [share / package for share in _erd_share()]
    for r in roots:
        p = r / rest
        if p.is_file():
            return p
    looked = ", ".join(dict.fromkeys(str(r) for r in roots)) or "nowhere"
    raise FileNotFoundError(f"mesh {filename!r}: package {package!r} not found with {rest!r} "
                            f"in it (looked in: {looked}; set ROS_PACKAGE_PATH or pass "
                            "package_paths=)")


def load_mesh(path: str | os.PathLike, scale=(1.0, 1.0, 1.0), color=None) -> list[Geometry]:
    """The triangle meshes of a file (STL, DAE, OBJ, ...), scaled, one per material, each with
    its own colour (the file's, unless the URDF gives a ``<material>``)."""
    from kinedyn.view._deps import trimesh

    tm = trimesh()
    loaded = tm.load(str(path), force="scene")
    scale = np.asarray(scale, float)
    out = []
    for node in loaded.graph.nodes_geometry:
        X, gname = loaded.graph[node]
        g = loaded.geometry[gname]
        if not hasattr(g, "faces") or len(g.faces) == 0:
            continue
        v = (np.asarray(g.vertices, float) @ X[:3, :3].T + X[:3, 3]) * scale
        c = color if color is not None else _mesh_color(g)
        out.append(Geometry("mesh", (), v.astype(np.float32),
                            np.asarray(g.faces, dtype=np.uint32), c, source=str(path)))
    if not out:
        raise ValueError(f"{path}: no triangles in the file")
    return out


def _mesh_color(g) -> tuple:
    """A mesh's colour as one RGB: its material's main colour, or the mean vertex colour."""
    vis = getattr(g, "visual", None)
    try:
        if getattr(vis, "kind", None) == "texture" and vis.material is not None:
            c = np.asarray(vis.material.main_color, float)[:3] / 255.0
        elif getattr(vis, "kind", None) in ("vertex", "face"):
            c = np.asarray(vis.main_color, float)[:3] / 255.0
        else:
            return DEFAULT_COLOR
    except Exception:  # trimesh raises various errors for odd materials; grey then
        return DEFAULT_COLOR
    return tuple(float(x) for x in c)
