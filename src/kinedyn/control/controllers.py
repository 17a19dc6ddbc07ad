"""Joint-space controllers of the course, each with the Lyapunov function of its proof.

A controller is a callable ``controller(t, q, qd) -> tau`` [N m or N] with
``controller.V(t, q, qd)`` (its Lyapunov function) and ``controller.Vdot(t, q, qd)`` (the
derivative of V along the closed loop *as the proof writes it*, e.g. ``-qd^T Kd qd``; a
simulation can check it against the actual derivative). All of them take leading batch
dimensions (``t`` of shape ``(...)`` with ``q, qd`` ``(..., n)``).

Notation: ``q_r(t)`` the reference, ``e = q_r - q``, ``ed = qd_r - qd``. Gains are scalars,
vectors ``(n,)`` (diagonal) or symmetric positive-definite matrices ``(n, n)``. With
``tau_max`` the torque is saturated at ``+-tau_max`` (the proofs then hold only while it
does not saturate). The controllers use the robot's rigid-body model (no armature, no
friction).

The robot a controller is built with is its *model*: the law and ``V`` use it. When
:func:`kinedyn.simulate` runs it on a plant whose rigid-body model differs (geometry, joint
kinds, inertial parameters or gravity: :func:`model_difference`), ``V`` is no longer the
closed loop's Lyapunov function and may rise, so ``simulate`` warns (a ``UserWarning``
naming both robots and the first difference). A robustness study, where the controller's
model is deliberately an estimate or a nominal arm, says so with ``model_mismatch=True``
when it builds the controller, and runs without the warning.
"""
from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from kinedyn.control import _kernels as _codes  # the compiled loop's law codes
from kinedyn.errors import ArgumentError, ShapeError

__all__ = ["Controller", "PD", "PDGravity", "ComputedTorque", "PDPlus", "SlotineLi",
           "Equilibrium", "model_difference"]

_PARAMETERS = ("m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz")


def model_difference(model, plant, *, rtol: float = 1e-9) -> str:
    """What differs between two robots' rigid-body models, ``""`` when nothing does.

    Compares what the controllers' laws and Lyapunov functions read: the joints' geometry
    (origins, axes, kinds), the links' inertial parameters and gravity, each entry to
    ``rtol`` relative (absolute below 1), so that a robot built again, or read from another
    description of the same arm, is the same model. Armature, friction, joint limits and
    the tool frame are not part of it (the controllers do not use them).

    Args:
        model, plant: two :class:`~kinedyn.Robot`.
        rtol: relative tolerance of each packed entry.

    Returns:
        ``""``, or the first difference in words, e.g. ``"link 'link2' m: 1 vs 2"``.

    >>> import kinedyn as kd
    >>> model_difference(kd.models.planar2r(), kd.models.planar2r())
    ''
    >>> model_difference(kd.models.planar2r(), kd.models.planar2r(m2=2.0))
    "link 'link2' m: 1 vs 2"
    """
    from kinedyn.compiled import (C_ARMATURE, C_AXIS, C_INERTIA, C_KIND, C_P, C_POINT,
                                  G_GRAVITY, compiled)

    if model is plant:
        return ""
    a, b = compiled(model), compiled(plant)
    if a.n != b.n:
        return f"{a.n} joints vs {b.n}"

    def off(x, y):
        return np.abs(x - y) > rtol * np.maximum(1.0, np.maximum(np.abs(x), np.abs(y)))

    bad = off(a.J[:, :C_ARMATURE], b.J[:, :C_ARMATURE])
    if bad.any():
        i, c = np.argwhere(bad)[0]
        x, y = a.J[i, c], b.J[i, c]
        joint, link = model.joints[i].name, model.links[i].name
        if c >= C_INERTIA:
            return f"link {link!r} {_PARAMETERS[c - C_INERTIA]}: {x:.6g} vs {y:.6g}"
        what = ("kind" if c == C_KIND else "axis point" if c >= C_POINT else
                "axis" if c >= C_AXIS else "origin position" if c >= C_P else
                "origin rotation")
        return f"joint {joint!r} {what}: {x:.6g} vs {y:.6g}"
    from kinedyn.compiled import C_PITCH

    bad = off(a.J[:, C_PITCH], b.J[:, C_PITCH])
    if bad.any():
        i = int(np.argmax(bad))
        return (f"joint {model.joints[i].name!r} pitch: {a.J[i, C_PITCH]:.6g} vs "
                f"{b.J[i, C_PITCH]:.6g}")
    ga, gb = a.G[G_GRAVITY:G_GRAVITY + 3], b.G[G_GRAVITY:G_GRAVITY + 3]
    bad = off(ga, gb)
    if bad.any():
        return f"gravity: {np.round(ga, 6).tolist()} vs {np.round(gb, 6).tolist()}"
    return ""


def _gain(K, n: int, name: str, *, semidefinite: bool = False) -> np.ndarray:
    """A gain as an ``(n, n)`` symmetric positive-(semi)definite matrix."""
    try:
        A = np.asarray(K, dtype=float)
    except (TypeError, ValueError):
        raise ArgumentError(name, K, f"{name} must be numbers, given {K!r:.60}") from None
    if A.ndim == 0:
        A = A * np.eye(n)
    elif A.shape == (n,):
        A = np.diag(A)
    elif A.shape != (n, n):
        raise ShapeError(name, f"a scalar, ({n},) or ({n}, {n})", A.shape)
    if not np.all(np.isfinite(A)):
        raise ShapeError(name, "finite values", None, f"{name} must be finite")
    if not np.allclose(A, A.T, rtol=1e-12, atol=1e-12 * max(1.0, np.abs(A).max())):
        raise ArgumentError(name, K, f"{name} must be symmetric")
    lam = np.linalg.eigvalsh(A).min()
    if lam < 0 or (lam == 0 and not semidefinite):
        raise ArgumentError(name, K, f"{name} must be positive {'semi' if semidefinite else ''}"
                            f"definite (smallest eigenvalue {lam:.3g})")
    A = np.ascontiguousarray(A)
    A.setflags(write=False)
    return A


def _tau_max(x, n: int) -> np.ndarray:
    if x is None:
        return np.full(n, np.inf)
    v = np.broadcast_to(np.asarray(x, dtype=float), (n,)) if np.ndim(x) == 0 \
        else np.asarray(x, dtype=float)
    if v.shape != (n,):
        raise ShapeError("tau_max", f"a scalar or ({n},)", v.shape)
    if not np.all(v > 0):
        raise ArgumentError("tau_max", x, "tau_max must be positive")
    return np.array(v)


def _reference(ref, n: int):
    from kinedyn.trajectory import Trajectory, constant

    if isinstance(ref, Trajectory):
        if ref.n != n:
            raise ShapeError("reference", f"a trajectory of {n} joints", ref.n)
        return ref
    x = np.asarray(ref, dtype=float)
    if x.shape != (n,):
        raise ShapeError("reference", f"({n},) set point or a kinedyn.trajectory object",
                         x.shape)
    if not np.all(np.isfinite(x)):
        raise ShapeError("reference", "finite values", None, "the set point must be finite")
    return constant(x)


def _quad(A, x):
    return np.einsum("...i,ij,...j->...", x, A, x)


def _mv(A, x):
    return np.einsum("ij,...j->...i", A, x)


def _kinetic(robot, q, v):
    from kinedyn.dynamics import kinetic_energy

    return kinetic_energy(robot, q, v)


@dataclass(frozen=True)
class Equilibrium:
    """A rest point of PD control (:func:`_pd_equilibrium`), and how it was found.

    Attributes:
        q: ``(n,)`` [rad or m] the point (where the search stopped, when it failed).
        success: True when ``q`` is an equilibrium (``residual <= tolerance``) and a strict
            local minimum of ``U`` (``min_eigenvalue > 0`` beyond rounding): stable.
        message: what was found, or why not.
        residual: [N m or N] ``|Kp (q_des - q) - g(q)|`` at ``q``.
        tolerance: [N m or N] the largest residual taken as an equilibrium.
        min_eigenvalue: [N m/rad, ...] smallest eigenvalue of the Hessian of ``U``,
            ``Kp + dg/dq``, at ``q``.
        iterations: Newton steps taken.
    """

    q: np.ndarray
    success: bool
    message: str
    residual: float
    tolerance: float
    min_eigenvalue: float
    iterations: int


def _pd_equilibrium(robot, Kp, q_des, *, max_iter: int = 200) -> Equilibrium:
    """The stable rest point of ``tau = Kp (q_des - q) - Kd qd`` under gravity.

    Its equilibria solve ``Kp (q_des - q) = g(q)``: they are the critical points of
    ``U(q) = 1/2 (q_des - q)^T Kp (q_des - q) + P(q)`` (``P`` the potential energy,
    ``dP/dq = g``), stable where the Hessian ``Kp + dg/dq`` is positive definite. ``U`` is
    coercive (``Kp > 0``, ``P`` at most linear), so it has a minimum; this finds a strict
    local one by a damped Newton descent on ``U`` from ``q_des`` (steps along ``|H|^-1``,
    so that saddles repel; an equilibrium that is a saddle or a maximum, such as an arm
    held upright by a weak spring, is left along its direction of negative curvature), and
    checks the residual and the Hessian where it stops.

    Args:
        robot: the controller's model (a :class:`~kinedyn.Robot`).
        Kp: ``(n, n)`` symmetric positive definite [N m/rad, ...].
        q_des: ``(n,)`` the set point [rad or m].
        max_iter: Newton steps at most.

    Returns:
        :class:`Equilibrium` (``success`` False with a message when the search does not
        converge, or ends where ``Kp + dg/dq`` is singular or indefinite).

    >>> import numpy as np, kinedyn as kd
    >>> arm = kd.models.planar2r()
    >>> eq = _pd_equilibrium(arm, np.diag([40.0, 25.0]), np.array([0.6, 0.4]))
    >>> eq.success, bool(eq.residual < 1e-9), bool(eq.min_eigenvalue > 0)
    (True, True, True)
    """
    from kinedyn.dynamics import gravity_vector, potential_energy
    from kinedyn.dynamics.derivatives import gravity_jacobian

    Kp = np.asarray(Kp, dtype=float)
    q_des = np.asarray(q_des, dtype=float)
    n = q_des.size
    kp = float(np.linalg.norm(Kp, 2))

    def U(q):
        e = q_des - q
        return 0.5 * e @ Kp @ e + float(potential_energy(robot, q))

    def grad(q):  # dU/dq = g(q) - Kp (q_des - q): minus the equilibrium equation's residual
        g = gravity_vector(robot, q)
        return g - Kp @ (q_des - q), g

    def tolerance(q, g):
        # rounding of Kp (q_des - q) and of g: relative to the terms, not to their difference
        return 1e-10 * max(1.0, kp * (np.abs(q_des).max() + np.abs(q).max()),
                           float(np.abs(g).max()))

    def hessian(q):
        H = Kp + gravity_jacobian(robot, q)
        lam, W = np.linalg.eigh(0.5 * (H + H.T))
        return lam, W, 1e-8 * max(kp, float(np.abs(lam).max()))

    q = q_des.copy()
    u = U(q)
    r, g = grad(q)
    it = polish = 0
    reason = ""
    while True:
        lam, W, flat = hessian(q)
        res, tol = float(np.linalg.norm(r)), tolerance(q, g)
        if res <= tol:
            if lam[0] > flat and polish < 5:
                # within the tolerance: full Newton steps while they still gain digits
                qn = q - W @ ((W.T @ r) / lam)
                rn, gn = grad(qn)
                if np.linalg.norm(rn) < 0.5 * res:
                    q, r, g, u = qn, rn, gn, U(qn)
                    polish += 1
                    continue
            if lam[0] >= -flat:
                break  # a strict minimum, or a singular Hessian (told apart below)
            # an unstable equilibrium: leave it downhill along the negative curvature
            d = W[:, 0]
            step = None
            for a in 0.5 ** np.arange(0, 30):
                for s in (a * d, -a * d):
                    if U(q + s) < u - 1e-12 * max(1.0, abs(u)):
                        step = s
                        break
                if step is not None:
                    break
            if step is None:
                reason = "no descent from this unstable equilibrium was found"
                break
        else:
            if it >= max_iter:
                reason = f"Newton did not converge in {max_iter} iterations"
                break
            # Newton on |H|: a descent direction even where H is indefinite
            p = -W @ ((W.T @ r) / np.maximum(np.abs(lam), flat))
            cap = np.sqrt(n)  # at most ~1 rad (or m) a joint: U is not quadratic far away
            if np.linalg.norm(p) > cap:
                p *= cap / np.linalg.norm(p)
            slope = float(r @ p)
            noise = 1e-13 * max(1.0, abs(u), 0.5 * kp * float(q_des @ q_des))
            step = None
            a = 1.0
            while a > 1e-12:
                if U(q + a * p) <= u + 1e-4 * a * slope + noise:
                    step = a * p
                    break
                a *= 0.5
            if step is None:
                reason = "the line search found no decrease of U"
                break
        q = q + step
        u = U(q)
        r, g = grad(q)
        it += 1
        if it > max_iter + 30:  # escapes and steps together
            reason = f"Newton did not converge in {max_iter} iterations"
            break
    lam, _, flat = hessian(q)
    res, tol = float(np.linalg.norm(r)), tolerance(q, g)
    lmin = float(lam[0])
    where = f"residual |Kp (q_des - q) - g(q)| = {res:.3g} (tolerance {tol:.3g})"
    if res > tol:
        msg, ok = f"{reason or 'not converged'}: {where}", False
    elif lmin > flat:
        msg, ok = (f"a strict local minimum of U after {it + polish} Newton steps: {where}, "
                   f"smallest eigenvalue of Kp + dg/dq {lmin:.6g}"), True
    elif lmin >= -flat:
        msg, ok = (f"an equilibrium ({where}) where Kp + dg/dq is singular (smallest "
                   f"eigenvalue {lmin:.3g}): its stability is not decided at second order"), \
            False
    else:
        msg, ok = (f"an unstable equilibrium ({where}; Kp + dg/dq has the eigenvalue "
                   f"{lmin:.6g}): {reason}"), False
    q.setflags(write=False)
    return Equilibrium(q, ok, msg, res, tol, lmin, it + polish)


class Controller:
    """Base of the built-in controllers. ``nz`` extra states (the adaptive estimates),
    starting at ``z0``; ``torque(t, q, qd, z)`` and ``zdot(t, q, qd, z)`` are the law.

    Every built-in controller takes ``model_mismatch`` (keyword, default False): True says
    that ``robot`` is deliberately not the plant it will run on (an estimated or nominal
    model, for a robustness study), and :func:`kinedyn.simulate` then runs it on a plant
    whose rigid-body model differs without warning that ``V`` uses the controller's model.
    """

    nz = 0
    code = None  # the compiled loop's controller code (see control/_kernels.py)
    name = "controller"

    def __init__(self, robot, reference, tau_max=None, model_mismatch=False):
        from kinedyn.compiled import compiled

        compiled(robot)  # a symbolic robot fails here, with its message
        if not isinstance(model_mismatch, (bool, np.bool_)):
            raise ArgumentError("model_mismatch", model_mismatch, "model_mismatch must be True "
                                f"or False, given {model_mismatch!r:.60}")
        self.robot = robot
        self.n = robot.n
        self.reference = _reference(reference, robot.n)
        self.tau_max = _tau_max(tau_max, robot.n)
        self.z0 = np.zeros(0)
        self.model_mismatch = bool(model_mismatch)

    def _check_plant(self, plants) -> None:
        """Warn when a plant ``kinedyn.simulate`` runs this controller on is not its model
        (unless it was built with ``model_mismatch=True``). ``plants``: the list of robots
        simulated. Called at the entry of ``simulate``, so ``stacklevel`` names its caller."""
        if self.model_mismatch:
            return
        diffs = [(b, r, d) for b, r in enumerate(plants)
                 if (d := model_difference(self.robot, r))]
        if not diffs:
            return
        b, r, d = diffs[0]
        which = (f"the plant {r.name!r}" if len(plants) == 1 else
                 f"{len(diffs)} of the {len(plants)} plants (first: robot {b}, {r.name!r})")
        warnings.warn(f"{self.name} controller: its model {self.robot.name!r} differs from "
                      f"{which} ({d}); the law and V use the controller's model, so V is not "
                      "the closed loop's Lyapunov function and may rise. For a robustness "
                      "study with an estimated or nominal model, build the controller with "
                      "model_mismatch=True", UserWarning, stacklevel=3)

    def _ref(self, t, q):
        t = np.asarray(t, dtype=float)
        qr, qdr, qddr = self.reference(t)
        return qr, qdr, qddr

    def _saturate(self, tau):
        return np.clip(tau, -self.tau_max, self.tau_max)

    def __call__(self, t, q, qd):
        """``tau`` ``(..., n)`` [N m or N] at time ``t`` [s] and state ``q, qd``."""
        return self.torque(t, q, qd, self.z0)

    def torque(self, t, q, qd, z=None):
        raise NotImplementedError

    def zdot(self, t, q, qd, z):
        return np.zeros(np.shape(q)[:-1] + (0,))

    def V(self, t, q, qd, z=None):
        raise NotImplementedError

    def Vdot(self, t, q, qd, z=None):
        raise NotImplementedError

    def _spec(self):
        """The arrays of the compiled loop: ``(Kp, Kd, P, v0)``; None if it has no twin."""
        return None

    def _adaptation(self):
        """The adaptive law's gain ``Gamma`` ``(nz, nz)`` and the true parameters ``(nz,)``
        (for ``V``) of the compiled loop; empty when there is no estimate."""
        return np.zeros((0, 0)), np.zeros(0)

    def __repr__(self) -> str:
        return f"<{type(self).__name__} for {self.robot.name!r}>"


class PD(Controller):
    """PD alone, to a set point ``q_des``: ``tau = Kp (q_des - q) - Kd qd``.

    Under gravity it stops short. Its equilibrium ``q_bar`` solves ``Kp (q_des - q_bar) =
    g(q_bar)``, so the steady-state error is ``Kp^-1 g(q_bar)``. Lyapunov function (total
    energy of the arm and the spring): ``V = 1/2 qd^T M qd + U(q) - U(q_bar)`` with
    ``U(q) = 1/2 e^T Kp e + P(q)``, and ``Vdot = qd^T (tau - g) - qd^T Kp e + ... =
    -qd^T Kd qd`` (``d/dt 1/2 qd^T M qd = qd^T (tau - C qd - g) + 1/2 qd^T Mdot qd`` and
    ``Mdot - 2C`` is skew). LaSalle: ``qd -> 0`` forces ``q`` to an equilibrium.

    The equilibria are the critical points of ``U``; ``q_bar`` is the strict local minimum
    of ``U`` that a damped Newton descent from ``q_des`` reaches (:func:`_pd_equilibrium`:
    checked to converge, and stable, ``Kp + dg/dq`` positive definite there).
    :attr:`equilibrium_result` says how it was found; :attr:`equilibrium` is ``q_bar``
    ``(n,)``. ``V >= 0`` near ``q_bar``, and everywhere when ``Kp`` dominates the gravity
    Lipschitz constant (``lambda_min(Kp) > k_g``: ``U`` strictly convex, one equilibrium);
    with weaker gains ``U`` may have other wells, and a run that settles in a lower one
    ends with ``V < 0``. When no stable equilibrium is found (the descent does not
    converge, or ends where ``Kp + dg/dq`` is singular, so that second order does not
    decide), the constructor warns, :attr:`equilibrium` is NaN and ``V`` is unavailable:
    NaN, in :meth:`V` and in a simulation.
    """

    code = _codes.PD
    name = "pd"

    def __init__(self, robot, Kp, Kd, q_des, *, tau_max=None, model_mismatch=False):
        super().__init__(robot, q_des, tau_max, model_mismatch)
        self.Kp = _gain(Kp, self.n, "Kp")
        self.Kd = _gain(Kd, self.n, "Kd")
        self.q_des = self.reference.q(0.0)
        self.equilibrium_result = _pd_equilibrium(self.robot, self.Kp, self.q_des)
        if self.equilibrium_result.success:
            self.equilibrium = self.equilibrium_result.q
            self._U0 = float(self._U(self.equilibrium))
        else:
            # V = ... - U(q_bar) around a point that is not a stable equilibrium would look
            # like a Lyapunov function and not be one: NaN says so in every sample
            self.equilibrium = np.full(self.n, np.nan)
            self._U0 = np.nan
            warnings.warn(f"PD controller for {self.robot.name!r}: no stable equilibrium: "
                          f"{self.equilibrium_result.message}; V is unavailable (NaN)",
                          UserWarning, stacklevel=2)

    def _U(self, q):
        from kinedyn.dynamics import potential_energy

        e = self.q_des - q
        return 0.5 * _quad(self.Kp, e) + potential_energy(self.robot, q)

    def torque(self, t, q, qd, z=None):
        q, qd = np.asarray(q, float), np.asarray(qd, float)
        return self._saturate(_mv(self.Kp, self.q_des - q) - _mv(self.Kd, qd))

    def V(self, t, q, qd, z=None):
        return _kinetic(self.robot, q, qd) + self._U(np.asarray(q, float)) - self._U0

    def Vdot(self, t, q, qd, z=None):
        return -_quad(self.Kd, np.asarray(qd, float))

    def _spec(self):
        return self.Kp, self.Kd, np.zeros((0, 0)), self._U0


class PDGravity(Controller):
    """PD plus gravity compensation to a set point (Takegaki & Arimoto):
    ``tau = Kp (q_des - q) - Kd qd + g(q)``.

    Lyapunov function ``V = 1/2 qd^T M(q) qd + 1/2 e^T Kp e`` (``e = q_des - q``). Along the
    closed loop ``M qdd + C qd = Kp e - Kd qd``, so
    ``Vdot = qd^T M qdd + 1/2 qd^T Mdot qd - qd^T Kp e = -qd^T Kd qd + 1/2 qd^T (Mdot - 2C) qd
    = -qd^T Kd qd`` by the skew-symmetry of ``Mdot - 2C`` (property 3). ``Vdot <= 0``, and by
    LaSalle the only invariant set in ``{qd = 0}`` is ``e = 0``: global asymptotic
    stability of the set point.

    >>> import numpy as np, kinedyn as kd
    >>> from kinedyn.control import PDGravity
    >>> arm = kd.models.planar2r()
    >>> c = PDGravity(arm, Kp=50.0, Kd=10.0, q_des=[0.5, 0.3])
    >>> np.allclose(c(0.0, [0.5, 0.3], [0.0, 0.0]), kd.gravity_vector(arm, [0.5, 0.3]))
    True
    """

    code = _codes.PD_GRAVITY
    name = "pd-gravity"

    def __init__(self, robot, Kp, Kd, q_des, *, tau_max=None, model_mismatch=False):
        super().__init__(robot, q_des, tau_max, model_mismatch)
        self.Kp = _gain(Kp, self.n, "Kp")
        self.Kd = _gain(Kd, self.n, "Kd")
        self.q_des = self.reference.q(0.0)

    def torque(self, t, q, qd, z=None):
        from kinedyn.dynamics import gravity_vector

        q, qd = np.asarray(q, float), np.asarray(qd, float)
        return self._saturate(_mv(self.Kp, self.q_des - q) - _mv(self.Kd, qd)
                              + gravity_vector(self.robot, q))

    def V(self, t, q, qd, z=None):
        q = np.asarray(q, float)
        return _kinetic(self.robot, q, qd) + 0.5 * _quad(self.Kp, self.q_des - q)

    def Vdot(self, t, q, qd, z=None):
        return -_quad(self.Kd, np.asarray(qd, float))

    def _spec(self):
        return self.Kp, self.Kd, np.zeros((0, 0)), 0.0


class ComputedTorque(Controller):
    """Computed torque (inverse dynamics, feedback linearisation) tracking ``reference``:
    ``tau = M(q) (qdd_r + Kd ed + Kp e) + C(q, qd) qd + g(q)``.

    With the exact model the closed loop is linear, ``edd + Kd ed + Kp e = 0``: with
    ``Kp = w^2``, ``Kd = 2 w`` each joint's error is critically damped at the rate ``w``.
    Lyapunov function ``V = x^T P x``, ``x = (e, ed)``, where ``P`` solves
    ``A^T P + P A = -I`` for ``A = [[0, I], [-Kp, -Kd]]`` (Hurwitz as ``Kp, Kd > 0``);
    ``Vdot = -x^T x``.
    """

    code = _codes.COMPUTED_TORQUE
    name = "computed-torque"

    def __init__(self, robot, Kp, Kd, reference, *, tau_max=None, model_mismatch=False):
        from scipy.linalg import solve_continuous_lyapunov

        super().__init__(robot, reference, tau_max, model_mismatch)
        self.Kp = _gain(Kp, self.n, "Kp")
        self.Kd = _gain(Kd, self.n, "Kd")
        n = self.n
        A = np.block([[np.zeros((n, n)), np.eye(n)], [-self.Kp, -self.Kd]])
        P = solve_continuous_lyapunov(A.T, -np.eye(2 * n))
        self.P = np.ascontiguousarray(0.5 * (P + P.T))

    def torque(self, t, q, qd, z=None):
        from kinedyn.dynamics import rnea

        q, qd = np.asarray(q, float), np.asarray(qd, float)
        qr, qdr, qddr = self._ref(t, q)
        a = qddr + _mv(self.Kd, qdr - qd) + _mv(self.Kp, qr - q)
        return self._saturate(rnea(self.robot, q, qd, a))

    def _x(self, t, q, qd):
        qr, qdr, _ = self._ref(t, q)
        return np.concatenate([qr - np.asarray(q, float), qdr - np.asarray(qd, float)], axis=-1)

    def V(self, t, q, qd, z=None):
        return _quad(self.P, self._x(t, q, qd))

    def Vdot(self, t, q, qd, z=None):
        x = self._x(t, q, qd)
        return -np.einsum("...i,...i->...", x, x)

    def _spec(self):
        return self.Kp, self.Kd, self.P, 0.0


class PDPlus(Controller):
    """PD+ (Paden & Panja 1988) tracking ``reference``:
    ``tau = M(q) qdd_r + C(q, qd) qd_r + g(q) + Kp e + Kd ed``.

    Closed loop ``M ed' + C ed + Kd ed + Kp e = 0``. Lyapunov function
    ``V = 1/2 ed^T M(q) ed + 1/2 e^T Kp e``:
    ``Vdot = ed^T M edd + 1/2 ed^T Mdot ed + ed^T Kp e = -ed^T Kd ed +
    1/2 ed^T (Mdot - 2C) ed = -ed^T Kd ed`` (skew-symmetry), so ``V`` is non-increasing and
    (a time-varying LaSalle / Matrosov argument) ``e, ed -> 0``.
    """

    code = _codes.PD_PLUS
    name = "pd-plus"

    def __init__(self, robot, Kp, Kd, reference, *, tau_max=None, model_mismatch=False):
        super().__init__(robot, reference, tau_max, model_mismatch)
        self.Kp = _gain(Kp, self.n, "Kp")
        self.Kd = _gain(Kd, self.n, "Kd")

    def torque(self, t, q, qd, z=None):
        from kinedyn.dynamics import coriolis_matrix, rnea

        q, qd = np.asarray(q, float), np.asarray(qd, float)
        qr, qdr, qddr = self._ref(t, q)
        e, ed = qr - q, qdr - qd
        C = coriolis_matrix(self.robot, q, qd)
        tau = rnea(self.robot, q, qd, qddr) + np.einsum("...ij,...j->...i", C, ed)
        return self._saturate(tau + _mv(self.Kp, e) + _mv(self.Kd, ed))

    def V(self, t, q, qd, z=None):
        qr, qdr, _ = self._ref(t, q)
        q = np.asarray(q, float)
        return _kinetic(self.robot, q, qdr - np.asarray(qd, float)) + 0.5 * _quad(self.Kp, qr - q)

    def Vdot(self, t, q, qd, z=None):
        _, qdr, _ = self._ref(t, q)
        return -_quad(self.Kd, qdr - np.asarray(qd, float))

    def _spec(self):
        return self.Kp, self.Kd, np.zeros((0, 0)), 0.0


class SlotineLi(Controller):
    """Adaptive tracking controller of Slotine & Li (1987), estimating the inertial
    parameters ``theta`` ``(10 n,)`` (``robot.inertial_parameters()`` order).

    With ``qd_ref = qd_r + Lambda e``, ``qdd_ref = qdd_r + Lambda ed`` and the sliding
    variable ``s = qd - qd_ref = -(ed + Lambda e)``:
    ``tau = Y(q, qd, qd_ref, qdd_ref) theta_hat - K s`` and
    ``d theta_hat / dt = -Gamma Y^T s``, where ``Y theta = M qdd_ref + C qd_ref + g`` is the
    Slotine-Li regressor (:func:`kinedyn.dynamics.regressor.regressor` with ``v``).

    Closed loop ``M sd + C s + K s = Y theta_tilde`` (``theta_tilde = theta_hat - theta``).
    Lyapunov function ``V = 1/2 s^T M s + 1/2 theta_tilde^T Gamma^-1 theta_tilde``:
    ``Vdot = s^T (Y theta_tilde - K s - C s) + 1/2 s^T Mdot s + theta_tilde^T Gamma^-1
    theta_hat' = -s^T K s`` (skew-symmetry, and the update law cancels the parameter
    term). So ``V`` is non-increasing, ``s`` is square-integrable and, by Barbalat,
    ``s -> 0``, hence ``e -> 0``; ``theta_hat`` need not converge to ``theta``. ``V`` uses
    the robot's true parameters (it is an analysis quantity; the law never reads them).

    Args:
        robot: the plant (its structure is the model's; its parameters define ``V``).
        Lambda: ``(n, n)`` positive definite (or scalar / vector) [1/s].
        K: ``(n, n)`` positive definite [N m s/rad].
        Gamma: ``(10 n, 10 n)`` positive definite adaptation gain (or scalar / vector).
        reference: a :mod:`kinedyn.trajectory` object or a set point ``(n,)``.
        theta0: ``(10 n,)`` the initial estimate.
        model_mismatch: True when the plant simulated is deliberately another arm than
            ``robot`` (whose parameters ``V`` then still uses): no warning from ``simulate``.

    ``controller(t, q, qd)`` gives the torque with the initial estimate; a simulation
    integrates ``theta_hat`` with the state (``SimulationResult.theta_hat``), and
    ``torque(t, q, qd, theta_hat)`` is the law at any estimate. With a fixed-step method
    the law, the regressor and the update run inside the compiled loop.
    """

    name = "slotine-li"
    code = _codes.SLOTINE_LI

    def __init__(self, robot, Lambda, K, Gamma, reference, theta0, *, tau_max=None,
                 model_mismatch=False):
        super().__init__(robot, reference, tau_max, model_mismatch)
        n = self.n
        self.Lambda = _gain(Lambda, n, "Lambda")
        self.K = _gain(K, n, "K")
        self.Gamma = _gain(Gamma, 10 * n, "Gamma")
        self.Gamma_inv = np.linalg.inv(self.Gamma)
        th = np.asarray(theta0, dtype=float)
        if th.shape != (10 * n,):
            raise ShapeError("theta0", f"({10 * n},)", th.shape)
        if not np.all(np.isfinite(th)):
            raise ShapeError("theta0", "finite values", None, "theta0 must be finite")
        self.theta = robot.inertial_parameters()
        self.z0 = th.copy()
        self.nz = 10 * n

    def _parts(self, t, q, qd):
        from kinedyn.dynamics.regressor import regressor

        q, qd = np.asarray(q, float), np.asarray(qd, float)
        qr, qdr, qddr = self._ref(t, q)
        e, ed = qr - q, qdr - qd
        v = qdr + _mv(self.Lambda, e)
        a = qddr + _mv(self.Lambda, ed)
        s = qd - v
        Y = regressor(self.robot, q, qd, a, v=v)
        return Y, s

    def torque(self, t, q, qd, z=None):
        z = self.z0 if z is None else np.asarray(z, float)
        Y, s = self._parts(t, q, qd)
        return self._saturate(np.einsum("...ij,...j->...i", Y, z) - _mv(self.K, s))

    def zdot(self, t, q, qd, z):
        Y, s = self._parts(t, q, qd)
        return -_mv(self.Gamma, np.einsum("...ij,...i->...j", Y, s))

    def V(self, t, q, qd, z=None):
        z = self.z0 if z is None else np.asarray(z, float)
        _, s = self._parts(t, q, qd)
        d = z - self.theta
        return _kinetic(self.robot, np.asarray(q, float), s) + 0.5 * _quad(self.Gamma_inv, d)

    def Vdot(self, t, q, qd, z=None):
        _, s = self._parts(t, q, qd)
        return -_quad(self.K, s)

    def _spec(self):
        # The compiled loop's slots (control/_kernels.py): Kp = Lambda, Kd = K, P = Gamma^-1.
        return self.Lambda, self.K, self.Gamma_inv, 0.0

    def _adaptation(self):
        return self.Gamma, self.theta
