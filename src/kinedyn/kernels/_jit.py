"""The one decorator of kinedyn's compiled kernels: numba's ``njit`` with an on-disk cache
that can never make ``import kinedyn`` fail, and never go stale (it is keyed by every source
of the package: :mod:`kinedyn.kernels._diskcache`).

numba refuses to decorate a ``cache=True`` function (``RuntimeError: cannot cache function
...``) when neither the package's ``__pycache__`` nor a user cache directory is writable: a
read-only install with an unwritable HOME. kinedyn then caches in a private directory under
the system's temporary directory, and where even that is impossible compiles without a
cache; either way it warns once.
"""
from __future__ import annotations

import os
import tempfile
import threading
import warnings

import numba
from numba.core import sigutils
from numba.core.compiler_lock import global_compiler_lock
from numba.core import types as nbtypes
from numba.core.caching import NullCache
from numba.core.registry import CPUDispatcher

from kinedyn.kernels._diskcache import PackageCache

# Let LLVM fuse multiply-adds (FMA); no reassociation, no NaN/inf assumptions.
FM = frozenset({"contract"})

__all__ = ["kernel", "InternalDispatcher", "FM", "ensure_cache", "is_cached"]

_fallback: dict = {}  # "cache": the option that works when numba's own locations do not
_cache_lock = threading.Lock()  # making a dispatcher's disk cache (ensure_cache)


def _after_fork_in_child() -> None:
    global _cache_lock
    _cache_lock = threading.Lock()  # another thread may have held it at the fork


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


class LayerDispatcher(CPUDispatcher):
    """A dispatcher that compiles one specialisation for a call from compiled code with
    constant arguments, not one per constant.

    numba types a constant argument (``link_pose(J, 0, ...)``, a module-level column offset)
    as a literal, and compiles the callee anew for every literal value: ``link_pose`` was
    compiled seven times for a first ``kinedyn tour``, once per joint index written in the
    closed-form IK. The kernels never need a literal, so the arguments are widened to their
    plain types first.
    """

    def compile(self, sig):
        # Across processes, one compiles a function while the others wait and load it
        # (kinedyn warmup's workers, a Dask cluster's cold workers). A signature compiled
        # already in this process needs no lock.
        cache = ensure_cache(self)
        if (not isinstance(cache, PackageCache)
                or tuple(sigutils.normalize_signature(sig)[0]) in self.overloads):
            return super().compile(sig)
        # numba's own (reentrant) lock first: a thread waiting for another process's file
        # lock must not hold a file lock that a thread of this process, compiling, needs.
        with global_compiler_lock, cache.locked():
            return super().compile(sig)

    def get_call_template(self, args, kws):
        args = tuple(nbtypes.unliteral(a) for a in args)
        kws = {k: nbtypes.unliteral(v) for k, v in kws.items()}
        return super().get_call_template(args, kws)


# numba's options for a function with no entry from Python: neither the wrapper that
# unboxes Python arguments nor the C-callable one is built.
_NO_ENTRY = ("no_cpython_wrapper", "no_cfunc_wrapper")


class InternalDispatcher(LayerDispatcher):
    """The dispatcher of a kernel called only from compiled code (``kernel(internal=True)``).

    numba builds no entry from Python for it: for a small helper the two wrappers are about
    a third of its compilation, and kinedyn has some ninety such helpers (the algebra, the
    joint geometry, the passes, the solvers' sub-problems, the simulation loop's pieces). A call from Python (a test, an
    interactive session) is served by a twin compiled on demand with the entries (not
    cached on disk, where it would share the kernel's file): the same compiled code,
    slower to reach the first time.
    """

    _public = None

    def with_entry(self) -> LayerDispatcher:
        """The twin with entries from Python (compiled on its first call)."""
        if self._public is None:
            opts = {k: v for k, v in self.targetoptions.items() if k not in _NO_ENTRY}
            self._public = LayerDispatcher(py_func=self.py_func, locals={}, targetoptions=opts)
        return self._public

    def __call__(self, *args, **kws):
        return self.with_entry()(*args, **kws)


def _njit(f, opts: dict):
    """``numba.njit(**opts)(f)``, with :class:`LayerDispatcher`."""
    if numba.config.DISABLE_JIT:
        return f
    targetoptions = {k: v for k, v in opts.items() if k not in ("cache", "internal")}
    targetoptions["nopython"] = True
    cls = LayerDispatcher
    if opts.get("internal"):
        targetoptions.update(dict.fromkeys(_NO_ENTRY, True))
        cls = InternalDispatcher
    disp = cls(py_func=f, locals={}, targetoptions=targetoptions)
    # The disk cache is made on the first compilation (ensure_cache): its stamp reads the
    # sources the function depends on, which need not cost every `import kinedyn`.
    disp._cache_pending = bool(opts.get("cache"))
    return disp


def ensure_cache(disp):
    """The disk cache of a kernel's dispatcher, made on first need: a :class:`PackageCache`
    stamped with every source the kernel depends on; where no location is writable, one
    in a private temporary directory, else none (numba's ``NullCache``), with one warning.

    Thread-safe: the batched twins are first called from every thread of a batch at once,
    and a thread that saw the cache pending but not yet made went on with numba's
    ``NullCache``: it compiled instead of loading, in every process (a tour after
    ``kinedyn warmup`` compiled the twins again)."""
    if getattr(disp, "_cache_pending", False):
        with _cache_lock:
            if disp._cache_pending:
                disp._cache = _make_cache(disp.py_func)
                disp._cache_pending = False
    return disp._cache


def is_cached(disp) -> bool:
    """Whether a kernel's next call runs without compiling: compiled in this process, or
    its machine code on disk for the current sources. Reads the cache's index only. False
    for a plain function (``NUMBA_DISABLE_JIT``), as the checks it replaced answered."""
    if not hasattr(disp, "overloads"):
        return False
    if disp.overloads:
        return True
    cache = ensure_cache(disp)
    return isinstance(cache, PackageCache) and cache.has_entries()


def _make_cache(f):
    if _fallback.get("cache") is not False:
        for attempt in range(2):
            try:
                return PackageCache(f)
            except RuntimeError as exc:
                if "cannot cache" not in str(exc) or attempt or not _fallback_cache():
                    break
        _fallback["cache"] = False
    return NullCache()


def _fallback_cache() -> bool:
    """Point numba at a writable private directory; False when there is none."""
    if "cache" not in _fallback:
        path = os.path.join(tempfile.gettempdir(), f"kinedyn-numba-{os.getuid()}")
        try:
            os.makedirs(path, exist_ok=True)
            with tempfile.TemporaryFile(dir=path):
                pass
            numba.core.config.CACHE_DIR = path
            _fallback["cache"] = True
            why = f"compiled kernels are cached in {path}"
        except OSError:
            _fallback["cache"] = False
            why = "compiled kernels are not cached (each process compiles on first use)"
        warnings.warn(f"kinedyn: no writable numba cache location (a read-only install?); "
                      f"{why}. Set NUMBA_CACHE_DIR to a writable directory to choose one.",
                      RuntimeWarning, stacklevel=4)
    return _fallback["cache"]


def counts_references() -> bool:
    """Whether this numba takes the option ``_nrt=False`` (no reference counting), which
    :func:`kernel` passes for ``refcount=False``."""
    from numba.core.options import DefaultOptions

    return hasattr(DefaultOptions, "_nrt")


def kernel(fn=None, *, fastmath: bool = True, nogil: bool = False, inline: bool = False,
           refcount: bool = True, internal: bool = False):
    """``numba.njit(cache=True)`` with FMA contraction (``fastmath=False``: none), falling
    back as the module docstring says when no cache location is writable.

    ``refcount=False`` compiles the function without numba's reference counting of arrays
    (its option ``_nrt=False``, which numba uses for its own hot string helpers; ignored by
    a numba without it): numba increfs and decrefs every array argument of a function with
    branches, two atomic operations each, which cost a short kernel more than its
    arithmetic. Only for a function that allocates nothing itself and whose arrays outlive
    it (its caller holds them): the algorithm kernels, which work in their caller's
    workspace, their batched twins (:mod:`kinedyn.kernels.batch`) and the specialised loop
    of :mod:`kinedyn.control._codegen`. A function it calls that is compiled within its
    compilation inherits the option unless it sets its own; a function that allocates must
    therefore never be called from one (numba would compile it without the counts its
    arrays need).

    ``internal=True``: the function is called only from compiled code, and numba builds
    no entry from Python for it (see :class:`InternalDispatcher`).

    ``inline=True`` inlines the function into its callers at numba's level, where it is
    typed anew at every call site: only for a few helpers whose inlining LLVM misses (the
    regressor's ``_spread``). Constant arguments need no inlining (see
    :class:`LayerDispatcher`).
    """
    def wrap(f):
        # error_model="numpy": a division by zero gives inf or NaN (the kernels guard their
        # divisions and report), not a Python exception from inside compiled code.
        opts = {"cache": True, "nogil": nogil, "fastmath": set(FM) if fastmath else False,
                "error_model": "numpy"}
        if inline:
            opts["inline"] = "always"
        elif internal:
            opts["internal"] = True
        if not refcount and counts_references():
            opts["_nrt"] = False
        return _njit(f, opts)
    return wrap if fn is None else wrap(fn)
