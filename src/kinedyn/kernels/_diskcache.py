"""numba's on-disk cache for kinedyn's kernels, keyed by every source of the package.

numba checks a cached function against the file that defines it and nothing else. A kernel
calls helpers in other files (the spatial algebra, the joint geometry, the passes), and code
generated for one robot calls the package's kernels: edit ``kernels/algebra.cross``, or
upgrade over an old install, and numba would go on loading machine code compiled from the
old helper, a silent wrong answer.

So every kernel of kinedyn, and every function of the modules it generates, is cached under
one directory per *package digest* (a hash of all of the package's ``.py`` files, with
the path of each), and the digest is also each index's source stamp: any edit anywhere in
the package makes every cached kernel unreachable, and the next process compiles afresh.
Directories of other digests are pruned: at once in the package's own tree (only one
version of the package lives there), after :data:`KEEP_DAYS` days unused in a directory
that several installs may share.

Where the cache lives, the first that works:

- ``$NUMBA_CACHE_DIR/kinedyn-<digest>`` when numba is told a directory (also set by
  :func:`kinedyn.kernels._jit` when nothing else is writable);
- ``<package>/__pycache__/numba-<digest>``, beside the package as numba's own default;
- ``kinedyn._cache.cache_dir("numba")/<digest>`` (``$KINEDYN_CACHE``, the user's cache).

Within it, functions of the package sit in a folder per subpackage (``dynamics``,
``kernels``: module names repeat across them) and generated modules in ``ext/``.
"""
from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
import sys
import time
from pathlib import Path

from numba.core import config
from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator

__all__ = ["PackageCache", "package_digest", "cache_root", "compile_lock", "ANNOUNCE"]

PACKAGE = Path(__file__).resolve().parent.parent
KEEP_DAYS = 7

_state: dict = {}


def package_digest() -> str:
    """A hash of every ``.py`` file of the installed package (its path inside the package
    and its bytes): 16 hex digits, computed once per process."""
    digest = _state.get("digest")
    if digest is None:
        h = hashlib.sha256()
        for path in sorted(PACKAGE.rglob("*.py")):
            if "__pycache__" in path.parts:
                continue
            h.update(path.relative_to(PACKAGE).as_posix().encode())
            h.update(b"\0")
            h.update(path.read_bytes())
            h.update(b"\0")
        digest = _state["digest"] = h.hexdigest()[:16]
    return digest


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".probe-{os.getpid()}"
        probe.touch()
        probe.unlink()
        return True
    except OSError:
        return False


def _prune(parent: Path, prefix: str, keep: str, max_age_s: float) -> None:
    """Remove ``parent/prefix*`` directories other than ``keep`` unused for ``max_age_s``."""
    now = time.time()
    try:
        entries = list(parent.iterdir())
    except OSError:
        return
    for entry in entries:
        if not entry.name.startswith(prefix) or entry.name == keep or not entry.is_dir():
            continue
        try:
            if now - entry.stat().st_mtime >= max_age_s:
                shutil.rmtree(entry, ignore_errors=True)
        except OSError:
            continue


def _places():
    """(parent, prefix, days kept) of the places the module docstring lists, in order."""
    shared = KEEP_DAYS * 86400.0
    if config.CACHE_DIR:
        yield Path(config.CACHE_DIR), "kinedyn-", shared
    yield PACKAGE / "__pycache__", "numba-", 0.0
    try:
        from kinedyn._cache import cache_dir

        yield cache_dir("numba"), "", shared
    except Exception:  # no writable user cache either
        return


def cache_root() -> Path | None:
    """The directory of this package digest's compiled kernels (created, checked writable,
    older digests pruned; see the module docstring), or None when none is writable. Follows
    ``numba.config.CACHE_DIR`` if that changes (the fallback of :mod:`kinedyn.kernels._jit`)."""
    key = ("root", config.CACHE_DIR)
    if key in _state:
        return _state[key]
    digest = package_digest()
    root = None
    for parent, prefix, age in _places():
        candidate = parent / f"{prefix}{digest}"
        if _writable(candidate):
            root = candidate
            try:
                os.utime(candidate)  # in use: a shared directory keeps it KEEP_DAYS more
            except OSError:
                pass
            _prune(parent, prefix, candidate.name, age)
            break
    _state[key] = root
    return root


class _DigestLocator(_CacheLocator):
    """Cache path under :func:`cache_root`; the stamp is the package digest with the hash
    of the function's own file (a generated module lives outside the package)."""

    def __init__(self, py_func, py_file, root: Path):
        self._py_file = os.path.abspath(py_file)
        self._lineno = py_func.__code__.co_firstlineno
        try:
            sub = Path(self._py_file).parent.relative_to(PACKAGE).as_posix() or "_"
            self._cache_path = str(root / "pkg" / sub)
        except ValueError:
            self._cache_path = str(root / "ext" / self.get_suitable_cache_subpath(py_file))
        with open(self._py_file, "rb") as f:
            own = hashlib.sha256(f.read()).hexdigest()
        self._stamp = (package_digest(), own)

    def get_cache_path(self):
        return self._cache_path

    def get_source_stamp(self):
        return self._stamp

    def get_disambiguator(self):
        return str(self._lineno)

    @classmethod
    def from_function(cls, py_func, py_file):
        root = cache_root()
        if root is None or not os.path.exists(py_file):
            return None
        self = cls(py_func, py_file, root)
        try:
            self.ensure_cache_path()
        except OSError:
            return None
        return self


class _Impl(CompileResultCacheImpl):
    _locator_classes = [_DigestLocator]


ANNOUNCE = ("kinedyn: compiling its kernels for this machine, once (cached on disk; "
            "'kinedyn warmup' compiles them all)")


def announce(stream=None) -> bool:
    """Say :data:`ANNOUNCE` once per process on ``stream`` (standard error), and only to a
    person at a terminal: not under ``KINEDYN_QUIET=1``, not into a pipe or a log, where a
    line nobody asked for would break what reads it. Returns whether it was said."""
    stream = sys.stderr if stream is None else stream
    if _state.get("announced") or os.environ.get("KINEDYN_QUIET", "0") not in ("", "0"):
        return False
    try:
        if not stream.isatty():
            return False
        _state["announced"] = True
        stream.write(ANNOUNCE + "\n")
        stream.flush()
    except (AttributeError, OSError, ValueError):
        return False
    return True


class PackageCache(FunctionCache):
    """numba's ``FunctionCache`` located by :class:`_DigestLocator`; construction raises
    ``RuntimeError("cannot cache function ...")`` like numba's when no place is writable.
    A miss (a compilation follows) is announced once per process (:func:`announce`)."""

    _impl_class = _Impl

    def load_overload(self, sig, target_context):
        cres = super().load_overload(sig, target_context)
        if cres is None:
            announce()
        return cres

    @contextlib.contextmanager
    def locked(self):
        """Hold an exclusive lock on this function's cache entry across processes, so that
        two processes never compile the same function at once: the second waits, then
        loads what the first saved. numba compiles a function's callees within its own
        compilation, and kinedyn's call graph has no cycle, so the locks cannot deadlock."""
        try:
            import fcntl
        except ImportError:  # no POSIX locks (Windows): each process compiles its own
            yield
            return
        path = os.path.join(self.cache_path, self._cache_file._index_name + ".lock")
        try:
            os.makedirs(self.cache_path, exist_ok=True)
            fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o644)
        except OSError:
            yield
            return
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
            yield
        finally:
            os.close(fd)  # releases the lock
