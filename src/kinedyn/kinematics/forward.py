"""Forward kinematics and Jacobians, on the one call path of :mod:`kinedyn._call`."""
from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from kinedyn._call import numeric
from kinedyn.errors import ArgumentError
from kinedyn.kinematics import _kernels as K

__all__ = ["fk", "link_poses", "jacobian", "jacobian_dot_qd", "manipulability",
           "jacobian_condition"]


@numeric(K.fk_ws, "(4, 4)", frames=True)
def fk(robot, q: ArrayLike, *, link=None, out=None) -> np.ndarray:
    """End-effector pose ``X_BE`` in the base frame (or the pose ``X_BL`` of any link).

    Args:
        robot: the :class:`~kinedyn.Robot` (or a built-in model's name).
        q: ``(..., n)`` joint positions [rad or m].
        link: None for the end-effector frame (the tip, with the robot's tool), or a link
            (index into ``robot.links`` or name) for that link's frame.
        out: optional ``(..., 4, 4)`` float64 array to write into (returned).

    Returns:
        ``(..., 4, 4)`` homogeneous poses.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r(l1=1.0, l2=0.5)
    >>> kd.fk(arm, [0.0, np.pi / 2])[:3, 3].round(12)
    array([1. , 0.5, 0. ])
    >>> kd.fk(arm, [0.0, np.pi / 2], link=0)[:3, 3].round(12)   # the elbow's frame
    array([0., 0., 0.])
    """


@numeric(K.link_poses_ws, "(n + 1, 4, 4)")
def link_poses(robot, q: ArrayLike, *, out=None) -> np.ndarray:
    """Poses of the base and of every link frame, in the base frame.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        out: optional ``(..., n + 1, 4, 4)`` float64 array to write into.

    Returns:
        ``(..., n + 1, 4, 4)``: index 0 is the base (identity), index ``i + 1`` link ``i``.
    """


@numeric(K.jacobian_ws, "(6, n)", choices={"frame": {"world": 0, "local": K.LOCAL}},
         frames=True)
def jacobian(robot, q: ArrayLike, frame: str = "world", *, link=None, out=None) -> np.ndarray:
    """Geometric Jacobian of the end-effector frame origin (or of a link's), rows ``[v; w]``.

    ``J_BE_B`` for ``frame="world"`` (base axes), ``J_BE_E`` for ``frame="local"``
    (end-effector axes): ``[v; w] = J q_dot`` with ``v`` [m/s] the velocity of the
    end-effector origin and ``w`` [rad/s] its angular velocity.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` joint positions [rad or m].
        frame: ``"world"`` or ``"local"``.
        link: None for the end-effector frame, or a link (index or name): then the
            Jacobian of that link's origin, zero in the columns of the joints beyond it.
        out: optional ``(..., 6, n)`` float64 array to write into.

    Returns:
        ``(..., 6, n)``.

    >>> import kinedyn as kd
    >>> kd.jacobian(kd.models.planar2r(), [0.0, 0.0], link=0).round(12)[:, :]
    array([[0., 0.],
           [0., 0.],
           [0., 0.],
           [0., 0.],
           [0., 0.],
           [1., 0.]])
    """


@numeric(K.jacobian_dot_qd_ws, "(6,)")
def jacobian_dot_qd(robot, q: ArrayLike, qd: ArrayLike, *, out=None) -> np.ndarray:
    """``J_dot(q, qd) @ qd`` for the world-frame Jacobian.

    The end-effector origin's acceleration ``[a; alpha]`` (classical, base axes) when
    ``qdd = 0``, so that ``[a; alpha] = J qdd + J_dot qd``.

    Args:
        robot: the :class:`~kinedyn.Robot`.
        q: ``(..., n)`` [rad or m]; qd: ``(..., n)`` [rad/s or m/s], broadcast together.
        out: optional ``(..., 6)`` float64 array to write into.

    Returns:
        ``(..., 6)``.
    """


_AXES = {"all": slice(0, 6), "trans": slice(0, 3), "rot": slice(3, 6)}


def _rows(J: np.ndarray, axes) -> np.ndarray:
    if isinstance(axes, str):
        if axes not in _AXES:
            raise ArgumentError("axes", axes, "expected 'all', 'trans', 'rot' or a list of "
                                f"Jacobian rows (0-5), given {axes!r}")
        return J[..., _AXES[axes], :]
    rows = np.asarray(axes)
    if rows.ndim != 1 or rows.dtype.kind not in "iu" or len(rows) == 0 or \
            np.any((rows < 0) | (rows > 5)):
        raise ArgumentError("axes", axes, "expected 'all', 'trans', 'rot' or a list of "
                            f"Jacobian rows (0-5), given {axes!r}")
    return J[..., rows, :]


def manipulability(robot, q: ArrayLike, *, axes="all", link=None) -> np.ndarray:
    """Yoshikawa's manipulability ``w = sqrt(det(J J^T))`` of the world Jacobian's rows
    ``axes`` (``"all"``, ``"trans"``, ``"rot"`` or row indices, e.g. ``[0, 1, 5]`` for a
    planar arm); 0 at a singularity, and for fewer joints than rows.

    Args:
        q: ``(..., n)`` [rad or m].

    Returns:
        ``(...)``: a float for one configuration.

    >>> import kinedyn as kd
    >>> arm = kd.models.planar2r(l1=1.0, l2=1.0)
    >>> round(kd.manipulability(arm, [0.0, np.pi / 2], axes=[0, 1]), 12)   # l1 l2 |sin q2|
    1.0
    """
    Jr = _rows(jacobian(robot, q, link=link), axes)
    # The product of the singular values: sqrt(det(J J^T)) would turn round-off of 1e-16
    # at a singularity into 1e-8.
    s = np.linalg.svd(Jr, compute_uv=False)
    w = np.prod(s, axis=-1) if Jr.shape[-2] <= Jr.shape[-1] else np.zeros(Jr.shape[:-2])
    return float(w) if np.ndim(w) == 0 else w


def jacobian_condition(robot, q: ArrayLike, *, axes="all", link=None) -> np.ndarray:
    """Condition number ``sigma_max / sigma_min`` of the world Jacobian's rows ``axes``
    (as :func:`manipulability`); ``inf``, or 1 / round-off, at a singularity. Rows mix [m]
    and [rad]: compare like with like, or pick ``axes``.

    Returns:
        ``(...)``: a float for one configuration.
    """
    Jr = _rows(jacobian(robot, q, link=link), axes)
    s = np.linalg.svd(Jr, compute_uv=False)
    k = min(Jr.shape[-2], Jr.shape[-1])
    with np.errstate(divide="ignore"):
        c = np.where(s[..., k - 1] > 0.0, s[..., 0] / s[..., k - 1], np.inf)
    return float(c) if c.ndim == 0 else c
