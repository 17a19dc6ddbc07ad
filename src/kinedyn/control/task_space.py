"""Task-space controllers: Cartesian PD + gravity, operational-space control and impedance
control of the end-effector frame, each with the Lyapunov function of its proof.

**The task, its error and its Jacobian.** The task is the end-effector frame's pose
(``axes="pose"``, ``m = 6``) or its position alone (``axes="position"``, ``m = 3``). With
``X = (R, p)`` the frame's pose (:func:`kinedyn.fk`) and ``X_d = (R_d, p_d)`` the reference's,
the pose error on SE(3) is

    ``e = [p_d - p; log(R_d R^T)]``  (:func:`kinedyn.spatial.pose_error`),

the rotation vector taking the frame's orientation to the reference's, in **base axes**,
and the twist error is ``ed = [v_d - v; w_d - w]`` with ``[v; w] = J(q) qd``, ``J`` the
geometric world Jacobian of the frame's origin (:func:`kinedyn.jacobian`, ``frame="world"``:
base axes, rows ``[v; w]``). Error, twist and Jacobian are thus all in the base frame; the
references here hold the orientation (``w_d = 0``). With ``frame="local"`` the gains act in
the end-effector's axes: each 3-block of ``e``, ``ed`` and of the reference's acceleration is
written in them (``R^T`` times it), and the force or acceleration the gains give is turned
back to base axes (``R`` times it) before ``J^T``.

**Singularities.** Operational-space and impedance control invert the task inertia. Near a
singular configuration ``Lambda = (J M^-1 J^T + lambda^2 I)^-1`` with the damping
``lambda^2 = damping^2 (1 - (sigma / eps)^2)`` while the smallest singular value ``sigma`` of
the task's rows of ``J`` is below ``eps = singular_threshold`` (0 above it: the exact law).
A simulation reports ``sigma`` at every sample and where damping acted
(``SimulationResult.task``, a :class:`TaskReport`).

All laws use the controller's rigid-body model (no armature, no friction), take leading
batch dimensions, and run inside the compiled loop of :func:`kinedyn.simulate` (codes 6, 7
and 8 of :mod:`kinedyn.control._kernels`); the methods here are their Python twins.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from kinedyn.control import _kernels as _codes
from kinedyn.control.controllers import Controller, _gain, _quad
from kinedyn.errors import ArgumentError, ShapeError

__all__ = ["TaskReference", "PoseTarget", "CartesianCircle", "cartesian_circle", "CartesianPD",
           "OperationalSpace", "Impedance", "TaskReport"]

AXES = {"pose": 6, "position": 3}
FRAMES = ("world", "local")


def _rotation_check(R, name: str) -> np.ndarray:
    R = np.asarray(R, dtype=float)
    if R.shape != (3, 3):
        raise ShapeError(name, "(3, 3)", R.shape)
    if not np.all(np.isfinite(R)):
        raise ShapeError(name, "finite values", None, f"{name} must be finite")
    off = float(np.abs(R.T @ R - np.eye(3)).max())
    det = float(np.linalg.det(R))
    if off > 1e-9 or det < 0:
        raise ArgumentError(name, R, f"not a rotation: |R^T R - I| = {off:.3g} (at most 1e-9), "
                            f"det R = {det:.6g} (+1)")
    return R


def _pose_check(X, name: str) -> np.ndarray:
    """``X`` as a (4, 4) element of SE(3); ShapeError / ArgumentError naming ``name``."""
    X = np.asarray(X, dtype=float)
    if X.shape != (4, 4):
        raise ShapeError(name, "(4, 4) pose", X.shape)
    if not np.all(np.isfinite(X)):
        raise ShapeError(name, "finite values", None, f"{name} must be finite")
    if np.abs(X[3] - [0.0, 0.0, 0.0, 1.0]).max() > 1e-12:
        raise ArgumentError(name, X, f"not in SE(3): its last row is {X[3].tolist()}, "
                            "not [0, 0, 0, 1]")
    _rotation_check(X[:3, :3], name)
    return X


class TaskReference:
    """The end-effector's reference in the base frame: ``p_d(t)``, ``v_d(t)``, ``a_d(t)`` and
    a held orientation ``R_d``. ``at(t)`` -> ``(p_d, v_d, a_d)`` each ``t.shape + (3,)``;
    ``pose(t)`` -> ``t.shape + (4, 4)``."""

    kind = 0
    R = np.eye(3)

    def at(self, t):
        raise NotImplementedError

    def pose(self, t) -> np.ndarray:
        p, _, _ = self.at(t)
        X = np.zeros(p.shape[:-1] + (4, 4))
        X[..., :3, :3] = self.R
        X[..., :3, 3] = p
        X[..., 3, 3] = 1.0
        return X

    def _pack(self) -> np.ndarray:
        """Entries ``T_KIND .. T_T0`` of the compiled loop's parameters."""
        raise NotImplementedError


class PoseTarget(TaskReference):
    """A set point: the pose ``X`` (4, 4) (or a position with ``R_d = I``, for a position
    task)."""

    def __init__(self, X):
        self.X = np.array(X, dtype=float)
        self.p, self.R = self.X[:3, 3].copy(), self.X[:3, :3].copy()

    def at(self, t):
        t = np.asarray(t, dtype=float)
        p = np.broadcast_to(self.p, t.shape + (3,)).copy()
        return p, np.zeros_like(p), np.zeros_like(p)

    def _pack(self):
        x = np.zeros(_codes.T_T0 + 1)
        x[_codes.T_P:_codes.T_P + 3] = self.p
        x[_codes.T_R:_codes.T_R + 9] = self.R.ravel()
        return x

    def __repr__(self):
        return f"PoseTarget(p={np.round(self.p, 6).tolist()})"


class CartesianCircle(TaskReference):
    """The origin around a circle at a constant rate, the orientation held:
    ``p_d(t) = c + r (cos th e1 + sin th e2)``, ``th = start_angle + w (t - t0)``,
    ``w = 2 pi / period`` [rad/s] (positive about ``normal``); velocity and acceleration
    analytic. Made by :func:`cartesian_circle`."""

    kind = _codes.TASK_CIRCLE

    def __init__(self, center, radius, period, normal, orientation, start_angle, t0):
        self.center = np.array(center, dtype=float)
        self.radius, self.period = float(radius), float(period)
        self.rate = 2.0 * np.pi / self.period
        self.start_angle, self.t0 = float(start_angle), float(t0)
        nrm = np.asarray(normal, dtype=float)
        nrm = nrm / np.linalg.norm(nrm)
        # the in-plane axes as kinedyn.trajectory.circle takes them
        e1 = np.array([1.0, 0.0, 0.0]) - nrm[0] * nrm
        if np.linalg.norm(e1) < 1e-9:
            e1 = np.array([0.0, 1.0, 0.0]) - nrm[1] * nrm
        self.e1 = e1 / np.linalg.norm(e1)
        self.e2 = np.cross(nrm, self.e1)
        self.normal = nrm
        self.has_orientation = orientation is not None
        self.R = np.eye(3) if orientation is None else np.array(orientation, dtype=float)

    def at(self, t):
        t = np.asarray(t, dtype=float)
        th = self.start_angle + self.rate * (t - self.t0)
        c, s = np.cos(th)[..., None], np.sin(th)[..., None]
        r, w = self.radius, self.rate
        p = self.center + r * (c * self.e1 + s * self.e2)
        v = r * w * (c * self.e2 - s * self.e1)
        a = -r * w * w * (c * self.e1 + s * self.e2)
        return p, v, a

    def _pack(self):
        x = np.zeros(_codes.T_T0 + 1)
        x[_codes.T_KIND] = self.kind
        x[_codes.T_P:_codes.T_P + 3] = self.center
        x[_codes.T_R:_codes.T_R + 9] = self.R.ravel()
        x[_codes.T_E1:_codes.T_E1 + 3] = self.e1
        x[_codes.T_E2:_codes.T_E2 + 3] = self.e2
        x[_codes.T_RADIUS], x[_codes.T_RATE] = self.radius, self.rate
        x[_codes.T_PHASE], x[_codes.T_T0] = self.start_angle, self.t0
        return x

    def __repr__(self):
        return (f"CartesianCircle(center={np.round(self.center, 6).tolist()}, "
                f"radius={self.radius:g}, period={self.period:g})")


def cartesian_circle(center, radius, period, *, normal=(0.0, 0.0, 1.0), orientation=None,
           start_angle: float = 0.0, t0: float = 0.0) -> CartesianCircle:
    """A Cartesian circle reference for the task-space controllers.

    Args:
        center: ``(3,)`` [m] in the base frame.
        radius: [m] > 0.
        period: [s] > 0, one turn (a constant rate, no start-up ramp: start the arm on the
            circle, or let the controller catch it).
        normal: ``(3,)`` the plane's normal; the angle is measured from ``e1`` (the base x
            axis projected on the plane, or y if x is normal to it), positive about it.
        orientation: ``(3, 3)`` the rotation held along the circle (required for a pose
            task; a position task ignores it).
        start_angle: [rad] the angle at ``t0`` [s].

    Returns:
        :class:`CartesianCircle`.

    >>> ref = cartesian_circle([0.4, 0.0, 0.5], 0.05, 2.0)
    >>> p, v, a = ref.at(0.0)
    >>> p.round(6).tolist(), v.round(6).tolist()
    ([0.45, 0.0, 0.5], [0.0, 0.15708, 0.0])
    """
    from kinedyn._validate import positive_number

    c = np.asarray(center, dtype=float)
    if c.shape != (3,) or not np.all(np.isfinite(c)):
        raise ShapeError("center", "(3,) finite", c.shape)
    radius = positive_number(radius, "radius")
    period = positive_number(period, "period")
    nrm = np.asarray(normal, dtype=float)
    if nrm.shape != (3,) or not np.all(np.isfinite(nrm)) or not np.linalg.norm(nrm) > 0:
        raise ArgumentError("normal", normal, "normal must be a finite non-zero 3-vector")
    if orientation is not None:
        orientation = _rotation_check(orientation, "orientation")
    for name, x in (("start_angle", start_angle), ("t0", t0)):
        if not np.isfinite(float(x)):
            raise ArgumentError(name, x, f"{name} must be finite")
    return CartesianCircle(c, radius, period, nrm, orientation, start_angle, t0)


def _target(target, m: int, *, trajectory: bool) -> TaskReference:
    if isinstance(target, TaskReference):
        if not trajectory and not isinstance(target, PoseTarget):
            raise ArgumentError("target", target, "a set point (a (4, 4) pose, or a (3,) "
                                "position for axes='position'): this law's Lyapunov proof "
                                "is for regulation")
        if m == 6 and isinstance(target, CartesianCircle) and not target.has_orientation:
            raise ArgumentError("reference", target, "a pose task needs the orientation the "
                                "circle holds: cartesian_circle(..., orientation=R)")
        return target
    x = np.asarray(target, dtype=float)
    if x.shape == (3,) and m == 3:
        if not np.all(np.isfinite(x)):
            raise ShapeError("target", "finite values", None, "the target must be finite")
        X = np.eye(4)
        X[:3, 3] = x
        return PoseTarget(X)
    if x.shape != (4, 4):
        raise ShapeError("target", "(4, 4) pose" + (" or (3,) position" if m == 3 else "")
                         + (" or a kinedyn.control.cartesian_circle" if trajectory else ""),
                         x.shape)
    return PoseTarget(_pose_check(x, "target"))


def _mv(A, x):
    return np.einsum("ij,...j->...i", A, x)


def _rot(R, x, transpose):
    """Each 3-block of ``x`` (..., m) times ``R`` (``R^T``), ``R`` (..., 3, 3)."""
    blocks = x.reshape(x.shape[:-1] + (-1, 3))
    sub = "...ki,...bk->...bi" if transpose else "...ik,...bk->...bi"
    return np.einsum(sub, R, blocks).reshape(x.shape)


@dataclass
class TaskReport:
    """How a task-space controller did along a simulation (``SimulationResult.task``).

    For a batch every array gains a leading ``B`` axis (``min_singular_value`` and
    ``damping_used`` become ``(B,)``).

    Attributes:
        error: ``(T, m)`` [m, rad] the pose error ``e`` at the samples (in the task's axes:
            position rows first).
        position_error: ``(T,)`` [m] ``|p_d - p|``.
        sigma_min: ``(T,)`` the smallest singular value of the task's rows of ``J``.
        damped: ``(T,)`` whether the damping ``lambda^2 > 0`` acted at the sample
            (``sigma_min < singular_threshold``; always False for Cartesian PD, which
            inverts nothing).
        min_singular_value: the smallest ``sigma_min`` seen.
        damping_used: whether damping acted at any sample.
        singular_threshold: ``eps`` (None for Cartesian PD).
        success: True when the run's torques stayed finite.
        message: in words.
    """

    error: np.ndarray
    position_error: np.ndarray
    sigma_min: np.ndarray
    damped: np.ndarray
    min_singular_value: object
    damping_used: object
    singular_threshold: object
    success: object
    message: str


class _TaskController(Controller):
    """The task, its errors and the report, shared by the three laws."""

    inverts = False  # the law inverts the task inertia (and so is damped near singularities)

    def __init__(self, robot, target, *, axes, frame, trajectory, posture=None,
                 posture_Kp=None, posture_Kd=None, singular_threshold=0.05, damping=0.1,
                 tau_max=None, model_mismatch=False):
        from kinedyn._validate import positive_number

        if axes not in AXES:
            raise ArgumentError("axes", axes, f"axes must be one of {tuple(AXES)}, given "
                                f"{axes!r:.60}")
        if frame not in FRAMES:
            raise ArgumentError("frame", frame, f"frame must be one of {FRAMES} (the axes of "
                                f"the error and the gains), given {frame!r:.60}")
        n = robot.n
        if posture is None:
            q0 = np.zeros(n)
        else:
            q0 = np.asarray(posture, dtype=float)
            if q0.shape != (n,):
                raise ShapeError("posture", f"({n},)", q0.shape)
            if not np.all(np.isfinite(q0)):
                raise ShapeError("posture", "finite values", None, "posture must be finite")
        # The joint reference slot of the loop holds the posture (a constant): the task's
        # reference is the controller's own (``target``).
        super().__init__(robot, q0, tau_max, model_mismatch)
        self.m = AXES[axes]
        self.axes, self.frame = axes, frame
        self.local = frame == "local"
        self.target = _target(target, self.m, trajectory=trajectory)
        self.posture = None if posture is None else q0
        if posture is None and (posture_Kp is not None or posture_Kd is not None):
            raise ArgumentError("posture", None, "posture gains were given without a posture "
                                "q0 to drive: posture=...")
        self.posture_Kp = _gain(1.0 if posture_Kp is None else posture_Kp, n, "posture_Kp")
        self.posture_Kd = _gain(1.0 if posture_Kd is None else posture_Kd, n, "posture_Kd")
        self.singular_threshold = positive_number(singular_threshold, "singular_threshold")
        self.damping = positive_number(damping, "damping")

    # -- the task ---------------------------------------------------------------------

    def _errors(self, t, q, qd):
        """``(e, ed, xdd, J, R)``: errors and reference acceleration ``(..., m)`` in the
        task's axes, the world Jacobian ``(..., 6, n)`` and the frame's rotation."""
        from kinedyn.kinematics import fk, jacobian
        from kinedyn.spatial import log_so3

        q, qd = np.asarray(q, float), np.asarray(qd, float)
        X = fk(self.robot, q)
        J = jacobian(self.robot, q)
        R = X[..., :3, :3]
        pd, vd, ad = self.target.at(np.broadcast_to(np.asarray(t, float), q.shape[:-1]))
        tw = np.einsum("...ij,...j->...i", J, qd)
        e, ed, xdd = [pd - X[..., :3, 3]], [vd - tw[..., :3]], [ad]
        if self.m == 6:
            e.append(log_so3(self.target.R @ np.swapaxes(R, -1, -2)))
            ed.append(-tw[..., 3:])
            xdd.append(np.zeros_like(ad))
        e, ed, xdd = (np.concatenate(x, axis=-1) for x in (e, ed, xdd))
        if self.local:
            e, ed, xdd = (_rot(R, x, True) for x in (e, ed, xdd))
        return e, ed, xdd, J, R

    def _sigma(self, J):
        Jm = J[..., :self.m, :]
        lam = np.linalg.eigvalsh(Jm @ np.swapaxes(Jm, -1, -2))[..., 0]
        return np.sqrt(np.maximum(lam, 0.0))

    def _params(self) -> np.ndarray:
        n = self.n
        x = np.zeros(_codes.T_Q0 + n + 2 * n * n)
        x[:_codes.T_T0 + 1] = self.target._pack()
        x[_codes.T_M] = self.m
        x[_codes.T_LOCAL] = 1.0 if self.local else 0.0
        x[_codes.T_EPS] = self.singular_threshold
        x[_codes.T_LAMBDA2] = self.damping ** 2
        if self.posture is not None:
            x[_codes.T_POSTURE] = 1.0
            x[_codes.T_Q0:_codes.T_Q0 + n] = self.posture
            x[_codes.T_Q0 + n:_codes.T_Q0 + n + n * n] = self.posture_Kp.ravel()
            x[_codes.T_Q0 + n + n * n:] = self.posture_Kd.ravel()
        return x

    def _adaptation(self):
        # (the compiled loop's Gam slot carries the task's parameters, in its row 0)
        return self._params()[None, :], np.zeros(0)

    def task_report(self, t, q, qd, tau=None) -> TaskReport:
        """:class:`TaskReport` of the samples ``q, qd`` ``(..., T, n)`` at ``t`` ``(T,)``."""
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        t = np.broadcast_to(np.asarray(t, float), q.shape[:-1])
        ok = np.all(np.isfinite(q), axis=-1) & np.all(np.isfinite(qd), axis=-1)
        qs, qds = np.where(ok[..., None], q, 0.0), np.where(ok[..., None], qd, 0.0)
        e, _, _, J, R = self._errors(t, qs, qds)
        sigma = self._sigma(J)
        # |p_d - p| is the same in either axes; in the local ones, turned back first
        pe = np.linalg.norm((_rot(R, e, False) if self.local else e)[..., :3], axis=-1)
        e[~ok], sigma, pe = np.nan, np.where(ok, sigma, np.nan), np.where(ok, pe, np.nan)
        damped = (sigma < self.singular_threshold) & ok if self.inverts else np.zeros_like(ok)
        smin = np.nanmin(sigma, axis=-1) if np.any(ok) else np.nan
        used = damped.any(axis=-1)
        fin = ok.all(axis=-1) if tau is None else (ok & np.all(np.isfinite(tau), -1)).all(-1)
        s0, u0 = np.nanmin(smin), bool(np.ravel(used).any())
        if self.inverts:
            msg = (f"smallest singular value of J {float(np.nanmin(smin)):.3g}; " + (
                f"damped (below singular_threshold = {self.singular_threshold:g}) at "
                f"{int(damped.sum())} of {damped.size} samples" if u0 else
                f"never below singular_threshold = {self.singular_threshold:g}: no damping"))
        else:
            msg = f"smallest singular value of J {float(s0):.3g} (Cartesian PD inverts nothing)"
        return TaskReport(e, pe, sigma, damped, smin, used,
                          self.singular_threshold if self.inverts else None, fin, msg)

    def __repr__(self) -> str:
        return (f"<{type(self).__name__} for {self.robot.name!r}: {self.axes} in {self.frame} "
                f"axes, {self.target!r}>")


class CartesianPD(_TaskController):
    """Cartesian PD plus gravity compensation to a pose (regulation):
    ``tau = J^T (Kp e + Kd ed) + g(q)``, with ``e = [p_d - p; log(R_d R^T)]`` and
    ``ed = -J qd`` (the set point is at rest), all in base axes (``frame="world"``; see the
    module's docstring for ``"local"``).

    Lyapunov function ``V = 1/2 qd^T M(q) qd + 1/2 e^T Kp e``. Along the closed loop
    ``M qdd + C qd = J^T (Kp e - Kd J qd)``, so by the skew-symmetry of ``Mdot - 2C``,
    ``Vdot = qd^T J^T (Kp e - Kd J qd) + d/dt (1/2 e^T Kp e)``. The position part gives
    ``d/dt (1/2 e_p^T K_p e_p) = -e_p^T K_p v`` exactly. For the orientation, with
    ``phi = log(R_e)``, ``R_e = R_d R^T``: ``R_e' = -R_e [w]``, so ``phi' = -J_r(phi)^-1 w``
    (``J_r`` the right Jacobian of SO(3)) and, as ``phi^T J_r(phi)^-1 = phi^T`` (its skew
    terms vanish on ``phi``), ``d/dt (1/2 k phi^T phi) = -k phi^T w`` **exactly** for an
    isotropic rotational stiffness ``k I``. Hence, when ``Kp = [[K_p, 0], [0, k I]]``
    (any s.p.d. ``K_p`` [N/m]; ``k`` [N m/rad]), ``Vdot = -(J qd)^T Kd (J qd) <= 0`` for
    any s.p.d. ``Kd``, on all of SE(3) away from the half-turn ``|phi| = pi`` where the log
    jumps: :attr:`V_proved` is True. LaSalle: ``J qd -> 0``, and where ``J`` has full row
    rank the arm rests with ``J^T Kp e = 0``, i.e. ``e = 0``. For other ``Kp`` (coupled,
    or an anisotropic rotational block) the law is the same but ``V`` is not shown to be
    non-increasing: :attr:`V_proved` is False (a position task, ``axes="position"``, is
    always proved). With ``frame="local"`` the proof holds when each 3-block of ``Kp`` is
    isotropic.

    Args:
        robot: the controller's model.
        Kp: ``(m, m)`` s.p.d. stiffness (scalar or ``(m,)`` diagonal) [N/m, N m/rad].
        Kd: ``(m, m)`` s.p.d. damping [N s/m, N m s/rad].
        target: ``(4, 4)`` pose in SE(3) (or ``(3,)`` position for ``axes="position"``).
        axes: ``"pose"`` (m = 6) or ``"position"`` (m = 3).
        frame: ``"world"`` (base axes) or ``"local"`` (the end-effector's axes).
        tau_max, model_mismatch: as the joint-space laws.
    """

    code = _codes.CARTESIAN_PD
    name = "cartesian-pd"

    def __init__(self, robot, Kp, Kd, target, *, axes="pose", frame="world", tau_max=None,
                 model_mismatch=False):
        super().__init__(robot, target, axes=axes, frame=frame, trajectory=False,
                         tau_max=tau_max, model_mismatch=model_mismatch)
        self.Kp = _gain(Kp, self.m, "Kp")
        self.Kd = _gain(Kd, self.m, "Kd")
        self.V_proved = _iso_blocks(self.Kp, self.m, position_free=not self.local)

    def torque(self, t, q, qd, z=None):
        from kinedyn.dynamics import gravity_vector

        q = np.asarray(q, float)
        e, ed, _, J, R = self._errors(t, q, qd)
        F = _mv(self.Kp, e) + _mv(self.Kd, ed)
        if self.local:
            F = _rot(R, F, False)
        tau = np.einsum("...ki,...k->...i", J[..., :self.m, :], F) + gravity_vector(
            self.robot, q)
        return self._saturate(tau)

    def V(self, t, q, qd, z=None):
        from kinedyn.dynamics import kinetic_energy

        e, _, _, _, _ = self._errors(t, q, qd)
        return kinetic_energy(self.robot, q, qd) + 0.5 * _quad(self.Kp, e)

    def Vdot(self, t, q, qd, z=None):
        _, ed, _, _, _ = self._errors(t, q, qd)
        return -_quad(self.Kd, ed)

    def _spec(self):
        return self.Kp, self.Kd, np.zeros((0, 0)), 0.0


def _iso_blocks(K, m, position_free):
    """``K`` block-diagonal in 3-blocks, each a multiple of ``I`` (the first may be any
    s.p.d. block when ``position_free``)."""
    for b in range(0, m, 3):
        for c in range(0, m, 3):
            blk = K[b:b + 3, c:c + 3]
            if b != c and np.any(blk):
                return False
            if b == c and not (b == 0 and position_free) and not np.allclose(
                    blk, blk[0, 0] * np.eye(3), rtol=1e-12, atol=0.0):
                return False
    return True


class OperationalSpace(_TaskController):
    """Operational-space control (Khatib 1987) tracking a task reference:

        ``tau = J^T Lambda (a - Jdot qd) + C(q, qd) qd + g(q) + N^T M a0``,
        ``a = xdd_d + Kd ed + Kp e``, ``Lambda = (J M^-1 J^T)^-1``,

    ``N^T = I - J^T Jbar^T`` with ``Jbar = M^-1 J^T Lambda`` the dynamically consistent
    projector, and ``a0 = Kp0 (q0 - q) - Kd0 qd`` the posture's joint acceleration (so
    ``N^T M a0 = (M - J^T Lambda J) a0``; only with ``posture=q0``). This is the full form
    of ``J^T (Lambda (a - Jdot qd) + mu + p)``: the ``J^T mu + J^T p = J^T Lambda J M^-1 (C
    qd + g)`` terms and the null-space part ``N^T (C qd + g)`` together are ``C qd + g``.

    With the exact model and ``J`` of full row rank, ``xdd = J qdd + Jdot qd = a`` exactly
    (``J M^-1 N^T = 0``): the position error obeys ``e_p'' + Kd e_p' + Kp e_p = 0`` (for
    block-diagonal gains), linear and exponentially stable; the orientation error ``phi``
    obeys it with ``phi' = ed`` to first order in ``phi`` (``phi' = -J_r(phi)^-1 w``): locally
    exponentially stable. The posture moves only in the null space: ``N_bar (qdd - a0) = 0``
    with ``N_bar = I - Jbar J``, so at rest ``N_bar (q0 - q) = 0``: the posture converges
    to the nearest the task allows. Lyapunov function (of the task error, the proof of
    the position part; local for the orientation): ``V = x^T P x``, ``x = (e, ed)``, ``P``
    solving ``A^T P + P A = -I`` with ``A = [[0, I], [-Kp, -Kd]]``; ``Vdot = -x^T x``.

    Near a singularity ``Lambda`` is damped (module docstring): the task is then followed
    only approximately, along the singular direction not at all, and the report says
    where (``SimulationResult.task``).

    Args:
        robot: the controller's model.
        Kp, Kd: ``(m, m)`` s.p.d. gains [1/s^2, 1/s] (scalars or diagonals).
        reference: a :func:`cartesian_circle`, a :class:`PoseTarget`, or a ``(4, 4)`` pose
            (``(3,)`` position for ``axes="position"``).
        axes, frame: as :class:`CartesianPD`.
        posture: ``(n,)`` [rad or m] the null-space posture ``q0`` (redundant arms), or None.
        posture_Kp, posture_Kd: its gains [1/s^2, 1/s] (scalar, ``(n,)`` or ``(n, n)``
            s.p.d.; default 1).
        singular_threshold: ``eps``, where damping starts (on ``sigma_min(J)``).
        damping: ``lambda_max`` [the units of ``(J M^-1 J^T)^(1/2)``].
        tau_max, model_mismatch: as the joint-space laws.
    """

    code = _codes.OPERATIONAL_SPACE
    name = "operational-space"
    inverts = True

    def __init__(self, robot, Kp, Kd, reference, *, axes="pose", frame="world", posture=None,
                 posture_Kp=None, posture_Kd=None, singular_threshold=0.05, damping=0.1,
                 tau_max=None, model_mismatch=False):
        super().__init__(robot, reference, axes=axes, frame=frame, trajectory=True,
                         posture=posture, posture_Kp=posture_Kp, posture_Kd=posture_Kd,
                         singular_threshold=singular_threshold, damping=damping,
                         tau_max=tau_max, model_mismatch=model_mismatch)
        self._gains(_gain(Kp, self.m, "Kp"), _gain(Kd, self.m, "Kd"))

    def _gains(self, Kp, Kd):
        from scipy.linalg import solve_continuous_lyapunov

        self.Kp, self.Kd = Kp, Kd
        m = self.m
        A = np.block([[np.zeros((m, m)), np.eye(m)], [-Kp, -Kd]])
        P = solve_continuous_lyapunov(A.T, -np.eye(2 * m))
        self.P = np.ascontiguousarray(0.5 * (P + P.T))

    def _law(self, t, q, qd):
        """``(tau, sigma, lambda^2)`` of the law (unsaturated)."""
        from kinedyn.dynamics import mass_matrix, rnea
        from kinedyn.kinematics import jacobian_dot_qd

        q, qd = np.asarray(q, float), np.asarray(qd, float)
        m = self.m
        e, ed, xdd, J, R = self._errors(t, q, qd)
        a = xdd + _mv(self.Kd, ed) + _mv(self.Kp, e)
        if self.local:
            a = _rot(R, a, False)
        Jm = J[..., :m, :]
        JmT = np.swapaxes(Jm, -1, -2)
        f = a - jacobian_dot_qd(self.robot, q, qd)[..., :m]
        M = mass_matrix(self.robot, q)
        A = Jm @ np.linalg.solve(M, JmT)
        sigma = self._sigma(J)
        x = sigma / self.singular_threshold
        lam2 = np.where(sigma < self.singular_threshold, self.damping ** 2 * (1.0 - x * x), 0.0)
        A = A + lam2[..., None, None] * np.eye(m)
        y = np.linalg.solve(A, f[..., None])[..., 0]
        tau = rnea(self.robot, q, qd, np.zeros_like(q)) + np.einsum("...ik,...k->...i", JmT, y)
        if self.posture is not None:
            a0 = _mv(self.posture_Kp, self.posture - q) - _mv(self.posture_Kd, qd)
            w = np.linalg.solve(A, np.einsum("...kj,...j->...k", Jm, a0)[..., None])[..., 0]
            tau = tau + np.einsum("...ij,...j->...i", M, a0) - np.einsum(
                "...ik,...k->...i", JmT, w)
        return tau, sigma, lam2

    def torque(self, t, q, qd, z=None):
        return self._saturate(self._law(t, q, qd)[0])

    def V(self, t, q, qd, z=None):
        e, ed, _, _, _ = self._errors(t, q, qd)
        return _quad(self.P, np.concatenate([e, ed], axis=-1))

    def Vdot(self, t, q, qd, z=None):
        e, ed, _, _, _ = self._errors(t, q, qd)
        x = np.concatenate([e, ed], axis=-1)
        return -np.einsum("...i,...i->...", x, x)

    def _spec(self):
        return self.Kp, self.Kd, self.P, 0.0


class Impedance(OperationalSpace):
    """Impedance control (Hogan 1985) with a desired mass ``Md``, damping ``Dd`` and
    stiffness ``Kd`` of the task: the closed loop ``Md e'' + Dd e' + Kd e = 0`` about the
    reference (for an external wrench ``F`` on the tool, measured by nothing here, it is
    ``Md e'' + Dd e' + Kd e = -Md Lambda^-1 F``: the apparent mass stays the arm's ``Lambda``
    along ``F``). The law is :class:`OperationalSpace`'s with the acceleration gains
    ``Kp = Md^-1 Kd`` and ``Kd = Md^-1 Dd`` (the attributes ``Kp``, ``Kd``; the arguments
    are kept as ``Md``, ``Dd`` and ``stiffness``), the posture, the damping near
    singularities and the report alike.

    Lyapunov function, the impedance's energy: ``V = 1/2 ed^T Md ed + 1/2 e^T Kd e`` with
    ``Vdot = ed^T (Md ed' + Kd e) = -ed^T Dd ed <= 0``: exact for the position part (``e_p' =
    ed_p``), to first order in the rotation error for the orientation (``phi' = ed_w`` up to
    ``O(|phi|)``).

    Args:
        robot: the controller's model.
        Md: ``(m, m)`` s.p.d. desired mass [kg, kg m^2].
        Dd: ``(m, m)`` s.p.d. desired damping [N s/m, N m s/rad].
        Kd: ``(m, m)`` s.p.d. desired stiffness [N/m, N m/rad].
        reference, and the rest: as :class:`OperationalSpace`.
    """

    code = _codes.IMPEDANCE
    name = "impedance"

    def __init__(self, robot, Md, Dd, Kd, reference, *, axes="pose", frame="world",
                 posture=None, posture_Kp=None, posture_Kd=None, singular_threshold=0.05,
                 damping=0.1, tau_max=None, model_mismatch=False):
        _TaskController.__init__(self, robot, reference, axes=axes, frame=frame,
                                 trajectory=True, posture=posture, posture_Kp=posture_Kp,
                                 posture_Kd=posture_Kd, singular_threshold=singular_threshold,
                                 damping=damping, tau_max=tau_max, model_mismatch=model_mismatch)
        m = self.m
        self.Md = _gain(Md, m, "Md")
        self.Dd = _gain(Dd, m, "Dd")
        self.stiffness = _gain(Kd, m, "Kd")
        Mi = np.linalg.inv(self.Md)
        self.Kp = np.ascontiguousarray(Mi @ self.stiffness)
        self.Kd = np.ascontiguousarray(Mi @ self.Dd)

    def V(self, t, q, qd, z=None):
        e, ed, _, _, _ = self._errors(t, q, qd)
        return 0.5 * (_quad(self.Md, ed) + _quad(self.stiffness, e))

    def Vdot(self, t, q, qd, z=None):
        _, ed, _, _, _ = self._errors(t, q, qd)
        return -_quad(self.Dd, ed)

    def _spec(self):
        return self.Kp, self.Kd, self.Md, 0.0
