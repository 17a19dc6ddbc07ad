"""A :class:`~kinedyn.view.Scene` put into a viser scene tree (shared by the live viewer and
the HTML export, so both show the same thing).

The tree: ``/robot/f{k}`` is frame ``k`` of :func:`kinedyn.link_poses` (0 the base), placed at
its pose in the base frame; each shape is a child of the frame it is attached to, at its
fixed ``X_FV``. Moving the robot moves the ``n + 1`` frames only. Every shape is sent as a
triangle mesh (primitives are tessellated here), so the viewer's conventions for its own
primitives (which axis a cylinder runs along) play no part.
"""
from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from kinedyn.spatial import matrix_to_quat

__all__ = ["Handles", "populate", "set_q", "default_camera", "tessellate", "wxyz_position"]


def wxyz_position(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """viser's ``(wxyz, position)`` of a pose (kinedyn's quaternions are ``[x, y, z, w]``)."""
    x, y, z, w = matrix_to_quat(X[:3, :3])
    return np.array([w, x, y, z]), np.array(X[:3, 3], dtype=float)


def _rgb(c) -> tuple[int, int, int]:
    return tuple(int(round(255 * min(max(float(x), 0.0), 1.0))) for x in c[:3])


def tessellate(g) -> tuple[np.ndarray, np.ndarray]:
    """``(vertices (k, 3) float32, faces (m, 3) uint32)`` of a Geometry, in its own frame."""
    if g.kind == "mesh":
        return g.vertices, g.faces
    if g.kind == "box":
        sx, sy, sz = (0.5 * s for s in g.size)
        v = np.array([[x, y, z] for x in (-sx, sx) for y in (-sy, sy) for z in (-sz, sz)])
        f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1],
                      [2, 3, 7], [2, 7, 6], [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]])
        return v.astype(np.float32), f.astype(np.uint32)
    if g.kind == "cylinder":
        r, length, k = g.size[0], g.size[1], 32
        a = np.linspace(0, 2 * np.pi, k, endpoint=False)
        ring = np.column_stack([r * np.cos(a), r * np.sin(a)])
        v = np.vstack([np.column_stack([ring, np.full(k, -0.5 * length)]),
                       np.column_stack([ring, np.full(k, 0.5 * length)]),
                       [[0, 0, -0.5 * length], [0, 0, 0.5 * length]]])
        i = np.arange(k)
        j = (i + 1) % k
        f = np.vstack([np.column_stack([i, j, k + j]), np.column_stack([i, k + j, k + i]),
                       np.column_stack([np.full(k, 2 * k), j, i]),
                       np.column_stack([np.full(k, 2 * k + 1), k + i, k + j])])
        return v.astype(np.float32), f.astype(np.uint32)
    if g.kind == "sphere":
        r, nu, nv = g.size[0], 24, 12
        th = np.linspace(0, np.pi, nv + 1)
        ph = np.linspace(0, 2 * np.pi, nu, endpoint=False)
        v = np.array([[r * np.sin(t) * np.cos(p), r * np.sin(t) * np.sin(p), r * np.cos(t)]
                      for t in th for p in ph])
        f = []
        for a in range(nv):
            for b in range(nu):
                p0, p1 = a * nu + b, a * nu + (b + 1) % nu
                f += [[p0, p0 + nu, p1 + nu], [p0, p1 + nu, p1]]
        return v.astype(np.float32), np.array(f, dtype=np.uint32)
    raise ValueError(f"no tessellation for a {g.kind!r}")


def _node(text: str) -> str:
    return re.sub(r"[^A-Za-z0-9_.\-/]", "_", text)


@dataclass
class Handles:
    """The viser nodes that move with ``q``."""

    frames: list
    com: object | None
    visuals: list


def default_camera(scene, width: int = 800, height: int = 600) -> dict:
    """A camera that frames the arm at ``scene.q``: ``position``, ``look_at`` [m] (base
    frame), ``up`` (+z), vertical ``fov`` [rad], and the image ``width``, ``height`` [px]."""
    import kinedyn as kd

    X = scene.frame_poses()
    pts = np.vstack([X[:, :3, 3], kd.fk(scene.robot, scene.q)[None, :3, 3]])
    if scene.path is not None:
        pts = np.vstack([pts, scene.path])
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    target = 0.5 * (lo + hi)
    radius = max(0.5 * float(np.linalg.norm(hi - lo)), 0.25 * scene.size) + 0.1 * scene.size
    fov = np.deg2rad(50.0)
    direction = np.array([1.0, 0.75, 0.55])
    direction /= np.linalg.norm(direction)
    dist = radius / np.sin(0.5 * fov) * 1.25  # a margin: the meshes stand out of the frames
    return dict(position=target + dist * direction, look_at=target, up=np.array([0, 0, 1.0]),
                fov=float(fov), width=int(width), height=int(height))


def populate(server, scene, camera: dict | None = None) -> Handles:
    """Put ``scene`` into ``server``'s scene tree at ``scene.q``; set the initial camera."""
    api = server.scene
    api.set_up_direction("+z")
    size = scene.size
    X = scene.frame_poses()
    frames = []
    for k in range(scene.robot.n + 1):
        wxyz, pos = wxyz_position(X[k])
        frames.append(api.add_frame(f"/robot/f{k}", show_axes=bool(scene.frames) and k > 0,
                                    axes_length=size / 8, axes_radius=size / 250,
                                    origin_radius=size / 120, wxyz=wxyz, position=pos))
    visuals = []
    for v in scene.visuals:
        verts, faces = tessellate(v.geometry)
        wxyz, pos = wxyz_position(v.X_FV)
        visuals.append(api.add_mesh_simple(f"/robot/f{v.frame}/{_node(v.name)}", verts, faces,
                            color=_rgb(v.geometry.color),
                            opacity=None if v.geometry.opacity >= 1 else v.geometry.opacity,
                            side="double", wxyz=wxyz, position=pos))
    com = None
    if scene.com:
        from kinedyn.view.meshes import Geometry

        dot = tessellate(Geometry("sphere", (size / 60,)))
        for i, lk in enumerate(scene.robot.links):
            if float(lk.mass) > 0:
                api.add_mesh_simple(f"/robot/f{i + 1}/com", dot[0], dot[1], color=(220, 30, 30),
                                    position=np.asarray(lk.com, float))
        big = tessellate(Geometry("sphere", (size / 30,)))
        _, total = scene.com_positions()
        com = api.add_mesh_simple("/com", big[0], big[1], color=(200, 0, 0), opacity=0.85,
                                  position=total)
    if scene.path is not None and len(scene.path) > 1:
        seg = np.stack([scene.path[:-1], scene.path[1:]], axis=1)
        api.add_line_segments("/tool_path", seg.astype(np.float32), colors=(25, 115, 215),
                              thickness=size / 150)
    if scene.ground:
        api.add_grid("/ground", width=3 * size, height=3 * size, cell_size=size / 8,
                     section_size=size / 2, plane="xy", position=(0.0, 0.0, 0.0))
    cam = camera or default_camera(scene)
    server.initial_camera.position = tuple(cam["position"])
    server.initial_camera.look_at = tuple(cam["look_at"])
    server.initial_camera.up = tuple(cam.get("up", (0.0, 0.0, 1.0)))
    server.initial_camera.fov = float(cam["fov"])
    return Handles(frames, com, visuals)


def set_q(handles: Handles, scene, q) -> None:
    """Move the frames (and the arm's centre of mass) to ``q``."""
    X = scene.frame_poses(q)
    for k, h in enumerate(handles.frames):
        wxyz, pos = wxyz_position(X[k])
        h.wxyz, h.position = wxyz, pos
    if handles.com is not None:
        handles.com.position = scene.com_positions(q)[1]
