"""``kinedyn tour``: a guided run over the built-in models that shows, with real numbers,
what kinedyn does. Each section returns text; the command line prints it."""
from __future__ import annotations

import contextlib
import os
import subprocess
import sys
import tempfile
import time
from typing import Callable, Iterator

import numpy as np

import kinedyn as kd
from kinedyn.spatial import matrix_to_rpy


def _seconds(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def _head(title: str) -> str:
    return f"== {title} " + "=" * max(0, 74 - len(title))


#: The tour's opening picture, written to the current folder.
PICTURE = "kinedyn-tour-puma560.html"
#: The configuration the kinematics section puts the PUMA 560 in [rad].
PUMA_Q = (0.0, 0.7854, 3.1416, 0.0, 0.7854, 0.0)


def picture(folder: str | None = None) -> str:
    """The arm the tour talks about (the PUMA 560, at the kinematics section's q) as one
    HTML page that opens offline in a browser (:func:`kinedyn.view.to_html`): written to
    :data:`PICTURE` in ``folder`` (default the current one). Nothing is opened or kept
    running; without the ``view`` extra the text says how to get it."""
    path = os.path.join(folder or os.getcwd(), PICTURE)
    head = _head("The arm of this tour")
    try:
        from kinedyn.view import _deps

        _deps.viser()
        _deps.trimesh()
    except ImportError:
        return f"{head}\n  (install kinedyn[view] for a 3-D picture of the puma560 in HTML)"
    scene = kd.view.scene("puma560", np.array(PUMA_Q))
    try:
        page = scene.to_html(path)
    except OSError as exc:  # a read-only folder: the tour goes on without its picture
        return f"{head}\n  (could not write {path}: {exc.strerror})"
    return (f"{head}\npuma560 at q = {np.array(PUMA_Q)}, its frames and centres of mass: "
            f"{path}\n  ({len(page) / 1e6:.1f} MB, one self-contained page: open it in a "
            "browser, no network needed; `kinedyn view MODEL` shows any arm with sliders)")


def models() -> str:
    lines = [_head("Built-in robots (kd.models)")]
    for name in kd.models.names():
        r = kd.models.load(name)
        lines.append(f"  {name:<9} {r.n} DoF  {r.kind_string:<7} {r.source}")
    return "\n".join(lines)


def kinematics() -> str:
    arm = kd.models.planar2r(l1=1.0, l2=0.8)
    q = np.array([0.4, 0.9])
    X = kd.fk(arm, q)
    x1 = np.cos(q[0]) + 0.8 * np.cos(q.sum())
    x2 = np.sin(q[0]) + 0.8 * np.sin(q.sum())
    puma = kd.models.load("puma560")
    qp = np.array(PUMA_Q)
    Xp = kd.fk(puma, qp)
    J = kd.jacobian(puma, qp)
    sv = np.linalg.svd(J, compute_uv=False)
    batch = np.random.default_rng(0).uniform(-np.pi, np.pi, (10_000, 6))
    first = _seconds(lambda: kd.fk(puma, batch[:2]))  # compiles, or loads the disk cache
    dt = _seconds(lambda: kd.fk(puma, batch))
    return "\n".join([
        _head("Forward kinematics and Jacobians"),
        f"planar2r (l1 = 1, l2 = 0.8) at q = {q}:",
        f"  kd.fk -> x1 = {X[0, 3]:.12f}, x2 = {X[1, 3]:.12f}, x3 = {matrix_to_rpy(X[:3, :3])[2]:.12f}",
        f"  SPEC  -> x1 = {x1:.12f}, x2 = {x2:.12f}, x3 = q1 + q2 = {q.sum():.12f}",
        f"puma560 at q = {qp}:",
        f"  position [m] {Xp[:3, 3]}, rpy [rad] {matrix_to_rpy(Xp[:3, :3])}",
        f"  Jacobian singular values {sv}  (manipulability {np.prod(sv):.4g})",
        f"  10 000 poses in one batched call: {dt * 1e3:.2f} ms "
        f"(the first call, {first:.2f} s, compiled the kernel or loaded it from the disk cache)",
    ])


def dynamics() -> str:
    l1, lc1, lc2, m1, m2, I1, I2, g0 = 1.0, 0.5, 0.4, 2.0, 1.5, 0.2, 0.1, 9.81
    arm = kd.models.planar2r(l1=l1, l2=0.8, lc1=lc1, lc2=lc2, m1=m1, m2=m2, I1=I1, I2=I2)
    q, qd = np.array([0.4, 0.9]), np.array([0.5, -1.2])
    M = kd.mass_matrix(arm, q)
    C = kd.coriolis_matrix(arm, q, qd)
    g = kd.gravity_vector(arm, q)
    h = m2 * l1 * lc2 * np.sin(q[1])
    M11 = m1 * lc1**2 + m2 * (l1**2 + lc2**2 + 2 * l1 * lc2 * np.cos(q[1])) + I1 + I2
    C_spec = np.array([[-h * qd[1], -h * qd.sum()], [h * qd[0], 0.0]])
    panda = kd.models.load("panda")
    qp = np.array([0.0, -0.5, 0.0, -2.0, 0.0, 1.6, 0.8])
    tau = kd.rnea(panda, qp, np.zeros(7), np.zeros(7))
    qdd = kd.forward_dynamics(panda, qp, np.full(7, 0.3), np.zeros(7))
    back = kd.rnea(panda, qp, np.full(7, 0.3), qdd)
    Mdot_minus_2C_skew = _skew_check(arm, q, qd)
    return "\n".join([
        _head("Dynamics: M(q) qdd + C(q, qd) qd + g(q) = tau"),
        f"planar2r at q = {q}, qd = {qd}:",
        f"  M = {_mat(M)}",
        f"      SPEC M11 = {M11:.12f}",
        f"  C (Christoffel) = {_mat(C)}",
        f"      SPEC C      = {_mat(C_spec)}",
        f"  g = {g}   (SPEC g1 = {(m1 * lc1 + m2 * l1) * g0 * np.cos(q[0]) + m2 * lc2 * g0 * np.cos(q.sum()):.10f})",
        f"  max |(Mdot - 2C) + (Mdot - 2C)^T| = {Mdot_minus_2C_skew:.1e}  (skew-symmetric; "
        "Mdot by central differences)",
        f"panda holding q = {qp}: gravity torques tau = {tau} N m",
        f"  falling freely from qd = 0.3 rad/s: qdd = forward_dynamics(...) = {qdd}",
        f"  rnea(q, qd, qdd) gives back tau = 0 to {np.max(np.abs(back)):.1e} N m",
    ])


def _mat(A) -> str:
    return np.array2string(np.asarray(A), precision=12, floatmode="fixed", suppress_small=True,
                           separator=", ", max_line_width=200).replace("\n", "")


def _skew_check(arm, q, qd, h=1e-6) -> float:
    Mdot = (kd.mass_matrix(arm, q + h * qd) - kd.mass_matrix(arm, q - h * qd)) / (2 * h)
    N = Mdot - 2 * kd.coriolis_matrix(arm, q, qd)
    return float(np.max(np.abs(N + N.T)))


def inverse_kinematics() -> str:
    arm = kd.models.planar2r(l1=1.0, l2=0.8)
    sols = kd.ik_analytic(arm, np.array([1.2, 0.9]))
    puma = kd.models.load("puma560")
    q_true = np.array([0.3, -0.6, 0.4, 0.5, -0.7, 0.2])
    X = kd.fk(puma, q_true)
    all8 = kd.ik_analytic(puma, X, respect_limits=False)
    err = max(np.max(np.abs(kd.fk(puma, s) - X)) for s in all8)
    panda = kd.models.load("panda")
    Xp = kd.fk(panda, np.array([0.3, -0.4, 0.2, -2.1, 0.1, 1.9, 0.5]))
    kd.ik(panda, Xp, seed=1)  # the first call compiles the solver (or loads it from disk)
    t0 = time.perf_counter()
    res = kd.ik(panda, Xp, seed=1)
    dt = time.perf_counter() - t0
    try:
        kd.ik_analytic(arm, np.array([2.5, 0.0]))
        far = "no error?"
    except kd.UnreachableError as e:
        far = f"UnreachableError: {e}"
    lines = [_head("Inverse kinematics"),
             "planar2r, target (1.2, 0.9): both branches (elbow down, elbow up):"]
    lines += [f"  q = {s}  -> fk {kd.fk(arm, s)[:2, 3]}" for s in sols]
    lines += [f"  target (2.5, 0): {far}",
              f"puma560: {len(all8)} closed-form solutions of one pose, all reproduce it to "
              f"{err:.1e}:"]
    lines += [f"  {s}" for s in all8]
    lines += [f"panda (7 DoF, no closed form), numerical: success={res.success}, "
              f"residual {float(res.residual):.1e}, {res.iterations} iterations, "
              f"{dt * 1e3:.3f} ms ({res.message})"]
    return "\n".join(lines)


def symbolic() -> str:
    from kinedyn import symbolic as sym
    import sympy as sp

    dyn = sym.derive(kd.models.planar2r(symbolic=True))
    lines = [_head("Symbolic Euler-Lagrange (kd.symbolic.derive)"),
             "planar2r with symbols l1, l2, lc1, lc2, m1, m2, I1, I2, g0:"]
    for name, mat in (("M", dyn.M), ("C", dyn.C), ("g", dyn.g)):
        for i in range(mat.shape[0]):
            for j in range(mat.shape[1]):
                lines.append(f"  {name}[{i + 1}{j + 1 if mat.shape[1] > 1 else ''}] = "
                             f"{sp.sstr(mat[i, j])}")
    lines.append("  (kinedyn derive planar2r --latex prints it as LaTeX)")
    return "\n".join(lines)


def identification() -> str:
    from kinedyn.identification._tour import tour_section

    return tour_section()


def certificates() -> str:
    from kinedyn.properties._tour import tour_section

    return tour_section()


def control() -> str:
    from kinedyn.control._tour import tour_section

    return tour_section(draw=control_figure)


def control_figure(robot, result, path: str) -> None:
    """The control section's figure (q, tau, V and the arm) written to ``path``; drawn here,
    on the tour's floor, since the control floor does not import :mod:`kinedyn.plot`.
    ImportError without matplotlib."""
    from kinedyn import plot

    fig = plot.summary(robot, result, title="planar2r under PD + gravity: V(t) never increases")
    fig.savefig(path, dpi=110)


SECTIONS: tuple[Callable[[], str], ...] = (models, kinematics, dynamics, inverse_kinematics,
                                           symbolic, identification, certificates, control)


def _warm() -> None:
    """The helper process of :func:`prewarm`: the sections from the last one back, their
    text discarded (a failure here only means less is warm)."""
    for section in reversed(SECTIONS[1:]):
        with contextlib.suppress(Exception):
            section()


def _warm_already() -> bool:
    """Whether the two costliest compilations of the tour, the simulation loop and the
    closed-form IK, are in the disk cache for this source: then the cache is warm and a
    helper would only compete for the cores."""
    from kinedyn.control._codegen import law_kernel
    from kinedyn.control._kernels import PD_GRAVITY
    from kinedyn.kinematics._ik_analytic_kernels import solve_rows

    from kinedyn.kernels._jit import is_cached

    return all(is_cached(k) for k in (law_kernel(PD_GRAVITY, False), solve_rows))


def _cores() -> int:
    try:
        return len(os.sched_getaffinity(0))  # the cores this process may use
    except AttributeError:
        return os.cpu_count() or 1


@contextlib.contextmanager
def prewarm():
    """Compile the tour's later sections in a second process while this one runs the first.

    A first tour is mostly numba compiling kernels. With two cores or more, a helper
    process runs the sections from the last one back (output discarded, figure written in
    a temporary directory), so that their kernels are in numba's on-disk cache when this
    process reaches them: it loads them instead of compiling. When the cache is already
    warm (the simulation loop and the closed-form IK are cached) no helper starts; nor with
    one core, without a writable cache, in a frozen application, or with
    ``KINEDYN_TOUR_PREWARM=0``. The helper is stopped when the
    block ends.
    """
    import numba

    from kinedyn.kernels._jit import _fallback

    if (os.environ.get("KINEDYN_TOUR_PREWARM", "1") == "0" or _cores() < 2
            or numba.config.DISABLE_JIT or _fallback.get("cache") is False
            or not sys.executable or getattr(sys, "frozen", False) or _warm_already()):
        yield None
        return
    env = dict(os.environ, KINEDYN_NUM_THREADS="1", KINEDYN_TOUR_PREWARM="0")
    with tempfile.TemporaryDirectory(prefix="kinedyn-tour-") as tmp:
        try:
            proc = subprocess.Popen([sys.executable, "-c",
                                     "from kinedyn.tour import _warm; _warm()"], cwd=tmp,
                                    env=env, stdin=subprocess.DEVNULL,
                                    stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        except OSError:
            proc = None
        try:
            yield proc
        finally:
            if proc is not None and proc.poll() is None:
                proc.terminate()
                try:
                    proc.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    proc.kill()
                    proc.wait()


def sections() -> Iterator[str]:
    """The tour's text blocks, in order. The first call of each algorithm compiles it (then
    cached on disk), so a first tour takes longer than the next ones."""
    t0 = time.perf_counter()
    with np.printoptions(precision=4, suppress=True):
        yield picture()
        for section in SECTIONS:
            yield section()
    yield f"(tour done in {time.perf_counter() - t0:.1f} s)"
