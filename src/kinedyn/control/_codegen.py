"""The compiled simulation loop specialised to one robot and one control law
(``simulate(..., codegen=True)``).

The loop of :mod:`kinedyn.control._kernels` calls the layer's ``aba`` for the plant and
``gravity`` for the controller's model, and ``control`` dispatches on the law. Here ABA
and gravity (and the energies, when the controller's model is the plant) are generated
for the robots at hand (:mod:`kinedyn.dynamics._generated`),
``control`` calls the one law, and the loop's source is compiled again with these in
place, as a module written to a cache directory: numba caches its compiled code beside it,
so a robot and law compile once per machine. The module's name is a hash of its source,
which holds the robot's numbers and the loop as this version of kinedyn has it; the
cache of its functions is stamped with the kinedyn modules it imports
(:mod:`kinedyn.kernels._diskcache`), so a changed callee recompiles it.

With a law that allocates nothing (none, PD, PD + gravity and computed torque, on the
generated gravity and RNEA) and no hard stops, the steps and the law (and the records,
when the energies are generated) are compiled without reference counting
(:func:`kinedyn.kernels._jit.kernel`'s ``refcount=False``): numba's increfs and decrefs of
the array arguments were a third of a step. PD + gravity and computed torque share the
trigonometry of their dynamics with the plant's ABA at the same ``q``.

The directory is ``generated`` under kinedyn's cache (:mod:`kinedyn._cache`:
``$KINEDYN_CACHE``, else the user's cache directory).
"""
from __future__ import annotations

import inspect
import re
import threading

from kinedyn._cache import load_module
from kinedyn.compiled import C_GEAR, C_KIND
from kinedyn.errors import KinedynError
from kinedyn.control._kernels import (
    CARTESIAN_PD,
    COMPUTED_TORQUE,
    IMPEDANCE,
    NONE,
    OPERATIONAL_SPACE,
    PD,
    PD_GRAVITY,
    PD_PLUS,
    SLOTINE_LI,
)

__all__ = ["simulate_kernel", "law_kernel", "dynamics_kernels", "load"]

# The loop's import of the layer's kernels, which the specialised module replaces.
_LOOP_IMPORT = ("from kinedyn.dynamics._kernels import aba, coriolis, crba, gravity, kinetic, "
                "potential, rnea\n")
# What the generated kernels' source needs.
_IMPORTS = """from math import cos, sin  # noqa: E402

from kinedyn.kernels import NONFINITE  # noqa: E402
from kinedyn.kernels.algebra import all_finite as finite  # noqa: E402

"""
# The names those imports bind, in the module they share with the loop's source.
_IMPORTED = ("cos", "sin", "NONFINITE", "finite")
_HEADER = """

# --- generated for one robot and law by kinedyn.control._codegen -------------------------
from kinedyn.dynamics._kernels import {generic}  # noqa: E402
""" + _IMPORTS
# The law each controller code calls (the branches of the loop's ``control``).
_LAWS = {
    NONE: None,
    PD: "_law_pd(False, Jc, Gc, q, qd, Kp, Kd, R, tau)",
    PD_GRAVITY: "_law_pd(True, Jc, Gc, q, qd, Kp, Kd, R, tau)",
    COMPUTED_TORQUE: "_law_computed_torque(Jc, Gc, q, qd, Kp, Kd, R, tau)",
    PD_PLUS: "_law_pd_plus(Jc, Gc, q, qd, Kp, Kd, Cm, R, tau)",
    SLOTINE_LI: "_law_slotine_li(Jc, Gc, q, qd, z, Kp, Kd, Gam, R, Y, ys, tau, zd)",
    CARTESIAN_PD: "_law_cartesian_pd(Jc, Gc, t, q, qd, Kp, Kd, Gam, S, tau)",
    OPERATIONAL_SPACE: "_law_operational_space(Jc, Gc, t, q, qd, Kp, Kd, Gam, Cm, S, tau)",
    IMPEDANCE: "_law_operational_space(Jc, Gc, t, q, qd, Kp, Kd, Gam, Cm, S, tau)",
}
_ALLOCATION_FREE = {NONE, PD, PD_GRAVITY, COMPUTED_TORQUE}
_STEP = ("_advance",)
# Per law: the function and call of its dynamics at the state's q, the call to the same
# dynamics generated (by the named function of kinedyn.dynamics._generated, as
# ``gravity_sharing``, ...) to leave cos q, sin q in R[6:8] for the plant's ABA.
_SHARING = {
    PD_GRAVITY: ("_law_pd", "gravity(Jc, Gc, q, 0, tau)",
                 "gravity_sharing(Jc, Gc, q, 0, tau, R[6:8])", "gravity_source"),
    COMPUTED_TORQUE: ("_law_computed_torque", "rnea(Jc, Gc, q, qd, R[2], 0, tau)",
                      "rnea_sharing(Jc, Gc, q, qd, R[2], 0, tau, R[6:8])", "rnea_source"),
}
# The plant's ABA calls at the same q, taking them.
_REUSE = (
    ("_advance", "aba(J, G, qa, va, tau, flags, Kv[j])",
     "aba_reusing(J, G, qa, va, tau, flags, Kv[j], R[6:8])"),
    ("_deriv", "aba(J, G, q, qd, tau, flags, qdd)",
     "aba_reusing(J, G, q, qd, tau, flags, qdd, R[6:8])"),
)
_RUN = ("_run", "_record", "_deriv", "_lyapunov", "_kinetic", "_potential")
_NO_CLAMP = """
@kernel(refcount=False, internal=True)
def _clamp(J, G, flags, q, qd, lower, upper, M, L, idx, b):
    pass  # this module is generated for runs without hard stops: never called

"""
_CONTROL = """
@kernel(refcount={refcount}, internal=True)
def control(ctrl, Jc, Gc, t, q, qd, z, Kp, Kd, Gam, breaks, coeffs, tau_ff, tau_max, Cm, R, Y,
            ys, tau, zd, S):
    for i in range(q.shape[0]):
        tau[i] = 0.0
{law}    _saturate(tau, tau_max, tau_ff)

"""
_loops: dict = {}  # the robots' numbers -> the module's loop
_lock = threading.Lock()


def _control(ctrl: int, refcount: bool) -> str:
    """The source of a ``control`` that calls the law ``ctrl`` alone."""
    law = "" if _LAWS[ctrl] is None else ("    _reference(breaks, coeffs, t, q, qd, R)\n"
                                          f"    {_LAWS[ctrl]}\n")
    return _CONTROL.format(refcount=refcount, law=law)


def _light(source: str, light: bool) -> str:
    """A loop function's source decorated for the specialised module."""
    head, rest = source.split("\n", 1)
    if not head.startswith("@"):
        raise RuntimeError(f"kinedyn.control._codegen: no decorator on {head!r}")
    return f"@kernel(refcount={not light}, internal=True)\n{rest}\n"


def _source(J, G, flags: int, Jc, Gc, ctrl: int, clamp: bool) -> str:
    from kinedyn.control import _kernels
    from kinedyn.dynamics import _generated as g

    loop = inspect.getsource(_kernels)
    if loop.count(_LOOP_IMPORT) != 1:  # the loop changed: keep this module in step
        raise RuntimeError("kinedyn.control._codegen: the loop's import of aba and gravity "
                           "was not found")
    # A global of the loop that the header's imports rebind would change meaning silently
    # (the loop's status NONFINITE = -1000 became the kernels' -1: a blown-up run read as a
    # singular mass matrix).
    clash = [name for name in _IMPORTED if re.search(rf"^{name}\b\s*=", loop, re.M)]
    if clash:
        raise RuntimeError(f"kinedyn.control._codegen: the loop defines {clash}, which the "
                           "generated kernels' imports rebind")
    generated = [g.aba_source(J, G, flags)[0], g.gravity_source(Jc, Gc)[0]]
    generic = ["coriolis", "crba", "kinetic", "potential", "rnea"]
    same = J.shape == Jc.shape and bool((J == Jc).all() and (G == Gc).all())
    if same:
        # the energies are the plant's (E) and the controller's (V): one robot, generated
        generated += [g.kinetic_source(J, G)[0], g.potential_source(J, G)[0]]
        generic.remove("kinetic")
        generic.remove("potential")
    if ctrl in (COMPUTED_TORQUE, PD_PLUS):  # the laws' inverse dynamics, of their model
        generated.append(g.rnea_source(Jc, Gc)[0])
        generic.remove("rnea")
    # The hard stops' impulse needs the (allocating) CRBA: with them, reference counting.
    light = ctrl in _ALLOCATION_FREE and not clamp
    # Later definitions replace the loop's own (names are looked up when compiled). The
    # steps run without reference counting when the law allows; the whole run (records
    # too) when the energies are generated as well.
    names = _STEP + (_RUN if same else ())
    sources = {name: inspect.getsource(getattr(_kernels, name)) for name in names}
    # (the cos and sin are of gear * q: the gears must agree too)
    if ctrl in _SHARING and (J[:, [C_KIND, C_GEAR]] == Jc[:, [C_KIND, C_GEAR]]).all():
        # The law's dynamics and the plant's ABA are at the same q: one cos and sin each.
        law_fn, old, new, source_fn = _SHARING[ctrl]
        shared = getattr(g, source_fn)(Jc, Gc, new.split("(")[0], "share")[0]
        generated += [g.aba_source(J, G, flags, "aba_reusing", "reuse")[0], shared]
        sources[law_fn] = inspect.getsource(getattr(_kernels, law_fn))
        for name, old, new in [(law_fn, old, new), *_REUSE]:
            if name in sources:
                if sources[name].count(old) != 1:
                    raise RuntimeError(f"kinedyn.control._codegen: {old!r} not in {name}")
                sources[name] = sources[name].replace(old, new)
    tail = [_control(ctrl, refcount=not light)]
    tail += [_light(src, light) for src in sources.values()]
    if light:
        tail.append(_NO_CLAMP)
    return (loop.replace(_LOOP_IMPORT, "") + "\n"
            + _HEADER.format(generic=", ".join(generic))
            + "\n\n".join(generated) + "\n" + "\n".join(tail))


def load(src: str):
    """The module of source ``src`` (written once to the cache, :mod:`kinedyn._cache`)."""
    return load_module(src, "generated", "kinedyn_generated")


def dynamics_kernels(J, G, flags: int = 0):
    """A module with the generated ``aba`` (drive terms of ``flags``), ``rnea`` (rigid
    bodies), ``gravity``, ``kinetic`` and ``potential`` of the robot packed as ``J, G``,
    each with the layer's signature (:mod:`kinedyn.dynamics._generated`)."""
    from kinedyn.dynamics import _generated as g

    return load("from kinedyn.kernels._jit import kernel\n" + _IMPORTS + "\n\n".join(
        [g.aba_source(J, G, flags)[0], g.rnea_source(J, G)[0], g.gravity_source(J, G)[0],
         g.kinetic_source(J, G)[0], g.potential_source(J, G)[0]]))


def law_kernel(ctrl: int, clamp: bool):
    """``simulate_rows`` for the law ``ctrl`` alone, on the layer's kernels (any robot):
    the generic loop with ``control`` calling that law, and without the hard stops' impulse
    unless ``clamp``. The loop of every law compiles every law's dynamics (the regressor,
    the Coriolis matrix, ...) into each of its functions; one law's loop compiles in about
    half the time. Without a writable cache directory, the package's loop of every law."""
    key = ("law", ctrl, bool(clamp))
    with _lock:
        if key in _loops:
            return _loops[key]
    from kinedyn.control import _kernels

    loop = inspect.getsource(_kernels)
    tail = _control(ctrl, refcount=True) + ("" if clamp else _NO_CLAMP)
    try:
        kernel = load(loop + "\n"
                      "# --- one law, on the layer's kernels (kinedyn.control._codegen) ---\n"
                      + tail).simulate_rows
    except KinedynError:
        kernel = _kernels.simulate_rows
    with _lock:
        _loops[key] = kernel
    return kernel


def simulate_kernel_is_compiled(J, G, flags: int, Jc, Gc, ctrl: int, clamp: bool) -> bool:
    """Whether :func:`simulate_kernel` of these numbers is compiled already, in this process
    or in the disk cache (then a run loads it instead of compiling): the index of its
    cache entry is read, nothing is compiled."""
    from kinedyn.kernels._jit import ensure_cache

    try:
        loop = simulate_kernel(J, G, flags, Jc, Gc, ctrl, clamp)
        if loop.overloads:
            return True
        return bool(ensure_cache(loop)._cache_file._load_index())
    except Exception:  # nowhere to write generated code, or no disk cache: not compiled
        return False


def simulate_kernel(J, G, flags: int, Jc, Gc, ctrl: int, clamp: bool):
    """``simulate_rows`` (the loop's signature) with the ABA of the plant ``J, G`` (drive
    terms of ``flags``) and the gravity of the controller's model ``Jc, Gc`` generated,
    for the law ``ctrl`` (a code of :mod:`kinedyn.control._kernels`) alone, and for runs
    with hard stops (``clamp``, limit mode CLAMP_AT_LIMITS) or without."""
    numbers = (J.tobytes(), J.shape, G.tobytes(), flags, Jc.tobytes(), Jc.shape, Gc.tobytes(),
               ctrl, bool(clamp))
    with _lock:
        if numbers in _loops:  # (tracing and hashing cost ~10 ms: once per process)
            return _loops[numbers]
    loop = load(_source(J, G, flags, Jc, Gc, ctrl, clamp)).simulate_rows
    with _lock:
        _loops[numbers] = loop
    return loop
