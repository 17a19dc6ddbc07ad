"""Robots from a product of exponentials: the screw axes of Modern Robotics (Lynch & Park).

A chain of ``n`` joints is given by its screw axes ``S_i = [w_i; v_i]`` (the Modern Robotics
order: angular part first) in the space frame ``s`` at the home configuration, and the home
pose ``M`` of the tool, so that

    T_se(q) = exp([S_1] q_1) ... exp([S_n] q_n) M              (FKinSpace)

or by the body screws ``B_i = Ad(M^-1) S_i`` (``T = M exp([B_1] q_1) ... exp([B_n] q_n)``,
FKinBody). Each column is read as one joint:

- ``|w| = 1`` and ``w . v = 0``: a revolute joint about ``w`` through ``w x v``;
- ``|w| = 1`` and ``h = w . v != 0``: a helical joint of pitch ``h`` [m/rad];
- ``w = 0`` and ``|v| = 1``: a prismatic joint along ``v``.

Any other column is an error: a non-unit axis is never normalised (scaling the screw
scales the joint variable, a gear ratio the model would otherwise hide). A screw of norm
``k`` on purpose (``exp([k S] q)``: the joint moves ``k q``) is an explicit ``gear`` ratio:
``gear[i] = k``, and the column must then have that norm.

For dynamics, ``link_frames`` are the home poses of the links' frames in ``s`` (Modern
Robotics' ``Mlist`` composed: ``M_01, M_01 M_12, ...``) and ``G`` their ``(6, 6)`` spatial
inertias in those frames (``Glist``, rows ``[w; v]``: ``[[I, m [c]], [m [c]^T, m 1]]``, which
is ``diag(I_c, m 1)`` in a centre-of-mass frame). kinedyn's link ``i`` frame is then that
frame, so the link's centre of mass and inertia are read off ``G_i`` directly.
"""
from __future__ import annotations

from typing import Any, Sequence

import numpy as np
from numpy.typing import ArrayLike

from kinedyn.errors import ArgumentError, ModelError, ShapeError
from kinedyn.model._build import check_rigid
from kinedyn.model.parts import Joint, Link

__all__ = ["screws_chain", "adjoint"]

#: How far from 1 the norm of a revolute or helical axis (or of a prismatic direction) may be.
UNIT_TOL = 1e-9
#: A pitch ``|w . v|`` at most this (times ``1 + |v|``) is rounding of ``v = -w x q``, not a
#: screw: the joint is revolute.
PITCH_TOL = 1e-12


def adjoint(T: np.ndarray) -> np.ndarray:
    """``Ad_T`` ``(6, 6)`` for twists in the Modern Robotics order ``[w; v]``."""
    R, p = T[:3, :3], T[:3, 3]
    P = np.array([[0.0, -p[2], p[1]], [p[2], 0.0, -p[0]], [-p[1], p[0], 0.0]])
    out = np.zeros((6, 6))
    out[:3, :3] = R
    out[3:, 3:] = R
    out[3:, :3] = P @ R
    return out


def _inv(T: np.ndarray) -> np.ndarray:
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def _pose(value: Any, what: str) -> np.ndarray:
    try:
        X = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(what, value, f"{what} must be a (4, 4) rigid transform of "
                            "numbers") from None
    if X.shape != (4, 4):
        raise ShapeError(what, "(4, 4)", X.shape)
    if not np.all(np.isfinite(X)):
        raise ModelError(f"{what} has non-finite entries {X.tolist()}", what, X)
    check_rigid(X, "pose", what, what)
    return X


def _link_inertia(Gi: np.ndarray, name: str, k: int) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass, centre of mass and inertia about it of the spatial inertia ``Gi`` ``(6, 6)``
    (rows ``[w; v]``, in the link's own frame)."""
    label = f"G[{k}] (link {name!r})"
    scale = max(1.0, float(np.max(np.abs(Gi))))
    tol = 1e-9 * scale
    if np.max(np.abs(Gi - Gi.T)) > tol:
        raise ModelError(f"{label} is not a spatial inertia: not symmetric", name, Gi)
    m = float(Gi[3, 3])
    if np.max(np.abs(Gi[3:, 3:] - m * np.eye(3))) > tol or m < -tol:
        raise ModelError(f"{label} is not a spatial inertia: its lower-right block must be "
                         f"m * identity with m >= 0 [kg], given {Gi[3:, 3:].tolist()}", name, Gi)
    H = Gi[:3, 3:]  # m [c]
    if np.max(np.abs(H + H.T)) > tol:
        raise ModelError(f"{label} is not a spatial inertia: its upper-right block must be "
                         f"m [c] (skew-symmetric), given {H.tolist()}", name, Gi)
    if m <= tol:
        if np.max(np.abs(H)) > tol:
            raise ModelError(f"{label} is not a spatial inertia: a first moment "
                             f"{H.tolist()} with zero mass", name, Gi)
        m, c = 0.0, np.zeros(3)
    else:
        c = np.array([H[2, 1], H[0, 2], H[1, 0]]) / m
    I_o = 0.5 * (Gi[:3, :3] + Gi[:3, :3].T)
    I_c = I_o - m * (c @ c * np.eye(3) - np.outer(c, c))
    return m, c, I_c


def screws_chain(S: ArrayLike, M: ArrayLike, G: ArrayLike | None = None, *,
                 link_frames: ArrayLike | None = None, frame: str = "space",
                 joint_names: Sequence[str] | None = None,
                 link_names: Sequence[str] | None = None,
                 lower: ArrayLike | None = None, upper: ArrayLike | None = None,
                 gear: ArrayLike | None = None) -> dict[str, Any]:
    """The ``joints``, ``links`` and ``tool`` of the :class:`~kinedyn.Robot` of screw axes
    ``S`` and home pose ``M``: see :func:`kinedyn.model.robot_from_screws`, which makes it."""
    if frame not in ("space", "body"):
        raise ArgumentError("frame", frame, f"expected 'space' or 'body', given {frame!r}")
    try:
        S = np.array(S, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError("S", S, "S must be a (6, n) array of numbers") from None
    if S.ndim != 2 or S.shape[0] != 6 or S.shape[1] == 0:
        raise ShapeError("S", "(6, n) with n >= 1 (one screw axis per column)", S.shape)
    if not np.all(np.isfinite(S)):
        raise ModelError(f"S has non-finite entries {S.tolist()}", "S", S)
    n = S.shape[1]
    M = _pose(M, "M")
    if frame == "body":
        S = adjoint(M) @ S  # S_i = Ad_M B_i

    names = _names(joint_names, "joint_names", "joint", n)
    lnames = _names(link_names, "link_names", "link", n)
    lo = _limits(lower, "lower", -np.inf, n)
    hi = _limits(upper, "upper", np.inf, n)
    ratio = _limits(gear, "gear", 1.0, n)
    if not np.all(np.isfinite(ratio) & (ratio > 0.0)):
        raise ArgumentError("gear", gear, f"gear ratios must be finite and > 0, given "
                            f"{ratio.tolist()}")

    if link_frames is None:
        if G is not None:
            raise ArgumentError("link_frames", None, "G needs the frames its inertias are "
                                "expressed in: give link_frames (n, 4, 4), the home poses "
                                "of the links' frames (Mlist composed: M01, M01 @ M12, ...)")
        F = np.broadcast_to(np.eye(4), (n, 4, 4))
    else:
        try:
            F = np.array(link_frames, dtype=float)
        except (TypeError, ValueError):
            raise ArgumentError("link_frames", link_frames, "link_frames must be an "
                                "(n, 4, 4) array of rigid transforms") from None
        if F.shape != (n, 4, 4):
            hint = (" (Mlist's last entry, the tool's frame, belongs to M)"
                    if F.ndim == 3 and F.shape[0] == n + 1 else "")
            raise ShapeError("link_frames", f"({n}, 4, 4), one per joint of S", F.shape,
                             hint)
        for i in range(n):
            _pose(F[i], f"link_frames[{i}]")

    inertias = None
    if G is not None:
        try:
            Ga = np.array(G, dtype=float)
        except (TypeError, ValueError):
            raise ArgumentError("G", G, "G must be an (n, 6, 6) array of numbers") from None
        if Ga.shape != (n, 6, 6):
            raise ShapeError("G", f"({n}, 6, 6), one spatial inertia per joint of S",
                             Ga.shape)
        if not np.all(np.isfinite(Ga)):
            raise ModelError(f"G has non-finite entries", "G", Ga)
        inertias = [_link_inertia(Ga[i], lnames[i], i) for i in range(n)]

    joints, links = [], []
    prev = np.eye(4)
    for i in range(n):
        k = float(ratio[i])
        w, v = S[:3, i] / k, S[3:, i] / k
        nw, nv = float(np.linalg.norm(w)), float(np.linalg.norm(v))
        label = f"joint {names[i]!r} (column {i} of S)"
        unit = "unit" if k == 1.0 else f"norm of gear[{i}] = {k:.12g}:"
        if nw <= PITCH_TOL:
            if abs(nv - 1.0) > UNIT_TOL:
                raise ModelError(f"{label}: a prismatic screw [0; v] needs a {unit} v, given "
                                 f"|v| = {nv * k:.12g} (kinedyn does not normalise it: if "
                                 "the scale is a gear ratio, pass it as gear)", names[i],
                                 S[:, i].tolist())
            kind = "prismatic"
        elif abs(nw - 1.0) > UNIT_TOL:
            raise ModelError(f"{label}: a revolute or helical screw [w; v] needs a {unit} w, "
                             f"given |w| = {nw * k:.12g} (kinedyn does not normalise it: if "
                             "the scale is a gear ratio, pass it as gear)", names[i],
                             S[:, i].tolist())
        else:
            h = float(w @ v)
            kind = "revolute" if abs(h) <= PITCH_TOL * (1.0 + nv) else "helical"
        X = F[i]
        origin = _inv(prev) @ X
        # the screw in link i's own frame at home: Ad(X^-1) S_i
        A = adjoint(_inv(X)) @ np.concatenate([w, v])
        aw, av = A[:3], A[3:]
        if kind == "prismatic":
            axis, point, pitch = av, np.zeros(3), 0.0
        else:
            pitch = float(aw @ av) if kind == "helical" else 0.0
            # v = -w x r + h w, so the foot of the axis on the origin is r = w x v
            axis, point = aw, np.cross(aw, av)
        joints.append(Joint(names[i], kind, origin, axis, point, lower=lo[i], upper=hi[i],
                            pitch=pitch, gear=k))
        if inertias is None:
            links.append(Link(lnames[i]))
        else:
            links.append(Link(lnames[i], *inertias[i]))
        prev = X
    return dict(joints=tuple(joints), links=tuple(links), tool=_inv(prev) @ M)


def _names(given, what: str, stem: str, n: int) -> list[str]:
    if given is None:
        return [f"{stem}{i + 1}" for i in range(n)]
    out = list(given)
    if len(out) != n:
        raise ShapeError(what, f"{n} names", len(out))
    return out


def _limits(given, what: str, default: float, n: int) -> np.ndarray:
    if given is None:
        return np.full(n, default)
    arr = np.array(given, dtype=float)
    if arr.shape != (n,):
        raise ShapeError(what, f"({n},)", arr.shape)
    return arr
