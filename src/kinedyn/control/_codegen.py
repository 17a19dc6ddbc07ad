"""Instances of the simulation loop's template (:mod:`kinedyn.control._kernels`): one law on
the layer's kernels (``simulate(..., codegen=False)``), or one robot and one law on dynamics
generated for it (``codegen=True``).

An instance is the loop's text below its line ``PLUGS_END``, the same in every instance,
under a block of its own that binds the names the loop takes from outside
(:mod:`kinedyn.control._plugs` has them): ``LAW`` and ``CLAMP``, which numba reads as
constants (the other laws and the hard stops are not compiled), and the plant's and the
controller model's dynamics. For one robot these are ABA, gravity, RNEA and the energies
generated as straight-line code for its numbers (:mod:`kinedyn.dynamics._generated`); PD +
gravity and computed torque generate their dynamics to leave ``cos q, sin q`` in ``R[6:8]``,
where the plant's ABA at the same ``q`` reads them. Nothing in the loop's text is edited.

Each instance is a module written to a cache directory, named by a hash of its text (which
holds the robot's numbers and the loop as this version of kinedyn has it); numba caches its
compiled code beside it, stamped with the kinedyn modules it imports
(:mod:`kinedyn.kernels._diskcache`), so a changed callee recompiles it. The directory is
``generated`` under kinedyn's cache (:mod:`kinedyn._cache`: ``$KINEDYN_CACHE``, else the
user's cache directory).
"""
from __future__ import annotations

import ast
import hashlib
import inspect
import os
import sys
import threading
from pathlib import Path

import numpy as np

from kinedyn._cache import cache_dir, load_module
from kinedyn.compiled import C_GEAR, C_KIND
from kinedyn.errors import KinedynError
from kinedyn.control._kernels import COMPUTED_TORQUE, PD_GRAVITY, PD_PLUS

__all__ = ["simulate_kernel", "law_kernel", "dynamics_kernels", "load"]

PLUGS_END = "# --- PLUGS_END"
# What the generated kernels' source needs.
_IMPORTS = """from math import cos, sin

from kinedyn.kernels import NONFINITE
from kinedyn.kernels._jit import kernel
from kinedyn.kernels.algebra import all_finite as finite
"""
# An instance on the layer's kernels: one law, with or without the hard stops.
_LAYER_PLUGS = """from kinedyn.control._plugs import (model_gravity, model_kinetic, model_potential,
                                    model_rnea, plant_aba, plant_kinetic, plant_potential)

LAW = {law}
CLAMP = {clamp}
"""
# The plugs over generated kernels ({aba}: its name, {cs}: ", R[6:8]" when it reads the
# law's cos q, sin q; the same for the law's gravity and RNEA, which may be the layer's).
_GENERATED_PLUGS = """

@kernel(refcount=False, internal=True)
def plant_aba(J, G, q, qd, tau, flags, qdd, R, ws):
    return {aba}(J, G, q, qd, tau, flags, qdd{aba_cs})


@kernel(refcount=False, internal=True)
def model_gravity(Jc, Gc, q, tau, R, ws):
    return {gravity}(Jc, Gc, q, 0, tau{gravity_cs})


@kernel(refcount=False, internal=True)
def model_rnea(Jc, Gc, q, qd, qdd, tau, R, ws):
    return {rnea}(Jc, Gc, q, qd, qdd, 0, tau{rnea_cs})


@kernel(refcount=False, internal=True)
def plant_kinetic(J, G, q, qd, W, ws):
    kinetic(J, G, q, qd, 0, W[0])
    return W[0, 0]


@kernel(refcount=False, internal=True)
def plant_potential(J, G, q, W, ws):
    potential(J, G, q, 0, W[0])
    return W[0, 0]


LAW = {law}
CLAMP = {clamp}
"""
_loops: dict = {}  # the robots' numbers -> the module's loop
_lock = threading.Lock()


def _body() -> str:
    """The loop's text below ``PLUGS_END`` (that line included)."""
    from kinedyn.control import _kernels

    text = inspect.getsource(_kernels)
    if text.count(PLUGS_END) != 1:
        raise RuntimeError("kinedyn.control._codegen: the loop has no single PLUGS_END line")
    return text[text.index(PLUGS_END):]


def _bound(source: str) -> set:
    """The names a module's top level binds."""
    names = set()
    for node in ast.parse(source).body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, (ast.Import, ast.ImportFrom)):
            names.update((a.asname or a.name).split(".")[0] for a in node.names)
        elif isinstance(node, ast.Assign):
            for t in node.targets:
                names.update(n.id for n in ast.walk(t) if isinstance(n, ast.Name))
    return names


def _instance(plugs: str) -> str:
    """The loop's text under the block ``plugs``."""
    body = _body()
    # A name of the plugs that the loop binds again would change meaning silently (the
    # loop's status NONFINITE = -1000 read as the kernels' -1 made a blown-up run a
    # singular mass matrix). The loop's own imports of the same objects are fine.
    clash = (_bound(plugs) & _bound(body)) - {"kernel", "np"}
    if clash:
        raise RuntimeError(f"kinedyn.control._codegen: the loop binds {sorted(clash)}, which "
                           "an instance's plugs define")
    return plugs + "\n" + body


def _generated_plugs(J, G, flags: int, Jc, Gc, ctrl: int, clamp: bool) -> str:
    """The plugs of the loop for the plant ``J, G`` (drive terms of ``flags``) under the law
    ``ctrl`` on the model ``Jc, Gc``: ABA, the model's gravity (its RNEA for the laws that
    use it) and the plant's energies generated; the rest the layer's."""
    from kinedyn.dynamics import _generated as g

    same = J.shape == Jc.shape and bool((J == Jc).all() and (G == Gc).all())
    # The law's dynamics and the plant's ABA at the same q: one cos and sin each (they are
    # of gear * q: the gears must agree too).
    share = ctrl in (PD_GRAVITY, COMPUTED_TORQUE) and bool(
        (J[:, [C_KIND, C_GEAR]] == Jc[:, [C_KIND, C_GEAR]]).all())
    shared = ("gravity" if ctrl == PD_GRAVITY else "rnea") if share else None
    names = {"law": ctrl, "clamp": bool(clamp), "aba": "aba", "aba_cs": "",
             "gravity": "gravity", "gravity_cs": "", "rnea": "rnea_ws", "rnea_cs": ", ws"}
    head = ""
    if share:
        names["aba"], names["aba_cs"] = "aba_reusing", ", R[6:8]"
        names[shared], names[f"{shared}_cs"] = f"{shared}_sharing", ", R[6:8]"
    sources = [g.aba_source(J, G, flags, names["aba"], "reuse" if share else "compute"),
               g.gravity_source(Jc, Gc, names["gravity"],
                                "share" if shared == "gravity" else "compute")]
    if ctrl in (COMPUTED_TORQUE, PD_PLUS):
        if shared != "rnea":
            names["rnea"], names["rnea_cs"] = "rnea", ""
        sources.append(g.rnea_source(Jc, Gc, names["rnea"],
                                     "share" if shared == "rnea" else "compute"))
    else:
        head += "from kinedyn.dynamics._kernels import rnea_ws\n"
    sources += [g.kinetic_source(J, G), g.potential_source(J, G)]
    # The controller's V is of its model: the plant's generated energies when it is the
    # plant, else the layer's.
    if same:
        tail = "\nmodel_kinetic = plant_kinetic\nmodel_potential = plant_potential\n"
    else:
        head += ("from kinedyn.control._plugs import model_kinetic, model_potential  "
                 "# noqa: F401\n")
        tail = ""
    return ('"""The simulation loop for one robot and one law (kinedyn.control._codegen)."""\n'
            + _IMPORTS + head + "\n\n" + "\n\n".join(src for src, _ in sources)
            + _GENERATED_PLUGS.format(**names) + tail)


def load(src: str):
    """The module of source ``src`` (written once to the cache, :mod:`kinedyn._cache`)."""
    return load_module(src, "generated", "kinedyn_generated")


def dynamics_kernels(J, G, flags: int = 0):
    """A module with the generated ``aba`` (drive terms of ``flags``), ``rnea`` (rigid
    bodies), ``gravity``, ``kinetic`` and ``potential`` of the robot packed as ``J, G``,
    each with the layer's signature (:mod:`kinedyn.dynamics._generated`)."""
    from kinedyn.dynamics import _generated as g

    return load(_IMPORTS + "\n\n" + "\n\n".join(
        [g.aba_source(J, G, flags)[0], g.rnea_source(J, G)[0], g.gravity_source(J, G)[0],
         g.kinetic_source(J, G)[0], g.potential_source(J, G)[0]]))


def law_kernel(ctrl: int, clamp: bool):
    """``simulate_rows`` for the law ``ctrl`` alone, on the layer's kernels (any robot), and
    without the hard stops' impulse unless ``clamp``: the loop of every law compiles every
    law's dynamics (the regressor, the Coriolis matrix, ...); one law's loop compiles in
    about half the time. Without a writable cache directory, the package's loop of every
    law."""
    key = ("law", ctrl, bool(clamp))
    with _lock:
        if key in _loops:
            return _loops[key]
    from kinedyn.control import _kernels

    try:
        kernel = load(_instance(_LAYER_PLUGS.format(law=ctrl, clamp=bool(clamp)))).simulate_rows
    except KinedynError:
        kernel = _kernels.simulate_rows
    with _lock:
        _loops[key] = kernel
    return kernel


def _numbers_key(J, G, flags: int, Jc, Gc, ctrl: int, clamp: bool) -> str:
    """A digest of what :func:`source` makes its text from: the numbers, and the sources of
    the loop and of the generator (so that an edit or upgrade never finds an old entry)."""
    from kinedyn.control import _kernels
    from kinedyn.dynamics import _generated
    from kinedyn.kernels import joint, tape

    h = hashlib.sha256()
    for a in (J, G, Jc, Gc):
        h.update(repr(a.shape).encode())
        h.update(np.ascontiguousarray(a, dtype=float).tobytes())
    h.update(f"{flags} {ctrl} {bool(clamp)}".encode())
    for module in (_kernels, _generated, joint, tape, sys.modules[__name__]):
        h.update(inspect.getsource(module).encode())
    return h.hexdigest()[:24]


def _index(key: str) -> Path:
    """The file naming the module of the numbers digested as ``key``."""
    return cache_dir("generated") / f"index_{key}.txt"


def simulate_kernel_is_compiled(J, G, flags: int, Jc, Gc, ctrl: int, clamp: bool) -> bool:
    """Whether :func:`simulate_kernel` of these numbers is compiled already, in this process
    or in the disk cache (then a run loads it instead of compiling). Nothing is traced,
    written or compiled: the index that :func:`simulate_kernel` left names the module, and
    numba's index of its cache entry is read."""
    from kinedyn.kernels._jit import is_cached

    numbers = _numbers(J, G, flags, Jc, Gc, ctrl, clamp)
    with _lock:
        loop = _loops.get(numbers)
    try:
        if loop is None:
            path = _index(_numbers_key(J, G, flags, Jc, Gc, ctrl, clamp))
            name = path.read_text(encoding="utf-8").strip()
            module = sys.modules.get(name)  # (imported here from another cache directory)
            if module is None:
                module = load(path.with_name(name + ".py").read_text(encoding="utf-8"))
            loop = module.simulate_rows
        return is_cached(loop)
    except Exception:  # never generated, pruned, nowhere to write, no disk cache: no
        return False


def source(J, G, flags: int, Jc, Gc, ctrl: int, clamp: bool) -> str:
    """The text of :func:`simulate_kernel`'s module."""
    return _instance(_generated_plugs(J, G, flags, Jc, Gc, ctrl, clamp))


def _numbers(J, G, flags, Jc, Gc, ctrl, clamp) -> tuple:
    return (J.tobytes(), J.shape, G.tobytes(), flags, Jc.tobytes(), Jc.shape, Gc.tobytes(),
            ctrl, bool(clamp))


def simulate_kernel(J, G, flags: int, Jc, Gc, ctrl: int, clamp: bool):
    """``simulate_rows`` (the loop's signature) with the ABA of the plant ``J, G`` (drive
    terms of ``flags``) and the gravity of the controller's model ``Jc, Gc`` generated,
    for the law ``ctrl`` (a code of :mod:`kinedyn.control._kernels`) alone, and for runs
    with hard stops (``clamp``, limit mode CLAMP_AT_LIMITS) or without."""
    numbers = _numbers(J, G, flags, Jc, Gc, ctrl, clamp)
    with _lock:
        if numbers in _loops:  # (tracing and hashing cost ~10 ms: once per process)
            return _loops[numbers]
    module = load(source(J, G, flags, Jc, Gc, ctrl, clamp))
    # where simulate_kernel_is_compiled finds the module without tracing
    name = module.__name__
    try:
        path = _index(_numbers_key(J, G, flags, Jc, Gc, ctrl, clamp))
        if not path.is_file() or path.read_text(encoding="utf-8") != name:
            tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
            tmp.write_text(name, encoding="utf-8")
            os.replace(tmp, path)
    except (OSError, KinedynError):  # only the check is slower
        pass
    loop = module.simulate_rows
    with _lock:
        _loops[numbers] = loop
    return loop
