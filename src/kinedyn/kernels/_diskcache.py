"""numba's on-disk cache for kinedyn's kernels, stamped with every source they depend on.

numba checks a cached function against the file that defines it and nothing else. A kernel
calls helpers in other files (the spatial algebra, the joint geometry, the passes), a
batched twin calls the kernel it was made for, and code generated for one robot calls the
package's kernels: edit ``kernels/algebra.cross``, or upgrade over an old install, and numba
would go on loading machine code compiled from the old helper, a silent wrong answer.

So each cached function's stamp is a hash of its own file and of every kinedyn module that
file imports, transitively (read from the import statements, at module and function level;
a twin adds the modules of the kernels it binds). An edit anywhere in that closure makes the
entry stale, and numba compiles it again and overwrites it; an edit elsewhere (the
identification, the plots) recompiles nothing. The closure over-approximates what the
machine code depends on, which is the safe side. And since numba compiles the code a process
imported, not the files, a process whose sources changed on disk after it started (an
upgrade under a running notebook) neither loads nor saves: its stamp would vouch for code
the files no longer hold.

Where the cache lives, the first that works: ``$NUMBA_CACHE_DIR`` when numba is told a
directory (also set by :mod:`kinedyn.kernels._jit` when nothing else is writable), else
``<package>/__pycache__/numba`` beside the package as numba's default, else
``kinedyn._cache.cache_dir("numba")`` (``$KINEDYN_CACHE``, the user's cache); within it a
folder per source folder, named as numba names them (a hash of the folder's path), so that
two installs sharing a directory never share an entry.
"""
from __future__ import annotations

import ast
import contextlib
import hashlib
import os
import sys
from pathlib import Path

from numba.core import config
from numba.core.caching import CompileResultCacheImpl, FunctionCache, _CacheLocator

__all__ = ["PackageCache", "source_stamp", "cache_root", "ANNOUNCE", "announce"]

PACKAGE = Path(__file__).resolve().parent.parent

_state: dict = {}
_imports_of: dict = {}   # (path, mtime_ns, size) -> the kinedyn module files it imports
_stamps: dict = {}       # files -> source_stamp, once per process (a process runs one source)


def _stat(path) -> tuple | None:
    try:
        st = os.stat(path)
    except OSError:
        return None
    return st.st_mtime_ns, st.st_size


def _snapshot() -> dict:
    """(mtime, size) of every source of the package as this process found them: a kernel is
    compiled from the code the process imported, so a file changed since (an upgrade under
    a running notebook, an edit) must not lend its hash to that code."""
    out = {}
    for folder, _, names in os.walk(PACKAGE):
        for name in names:
            if name.endswith(".py"):
                path = Path(folder, name)
                out[path] = _stat(path)
    return out


_IMPORTED = _snapshot()
STALE = "stale"  # the stamp of code older than its sources on disk: never saved or loaded


def _module_file(name: str) -> Path | None:
    """The file of module ``kinedyn.a.b`` (a package's ``__init__.py``), or None."""
    parts = name.split(".")
    if parts[0] != "kinedyn":
        return None
    base = PACKAGE.joinpath(*parts[1:])
    for candidate in (base / "__init__.py", base.with_suffix(".py")):
        if candidate.is_file():
            return candidate
    return None


def _package_of(path: Path) -> str | None:
    try:
        rel = path.relative_to(PACKAGE).with_suffix("")
    except ValueError:
        return None
    parts = ["kinedyn", *rel.parts]
    return ".".join(parts[:-1])  # a module's package; an __init__'s own package


def _imports(path: Path) -> set:
    """The kinedyn module files that ``path`` imports anywhere (``import kinedyn.x``,
    ``from kinedyn.x import y`` with ``y`` a module or a name, relative imports)."""
    st = path.stat()
    key = (str(path), st.st_mtime_ns, st.st_size)
    hit = _imports_of.get(key)
    if hit is not None:
        return hit
    found = set()
    package = _package_of(path)
    for node in ast.walk(ast.parse(path.read_bytes(), filename=str(path))):
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            module = node.module or ""
            if node.level:
                if package is None:
                    continue
                base = package.split(".")[: len(package.split(".")) - node.level + 1]
                module = ".".join(base + ([module] if module else []))
            names = [module] + [f"{module}.{a.name}" for a in node.names]
        else:
            continue
        for name in names:
            f = _module_file(name)
            if f is not None:
                found.add(f)
    _imports_of[key] = found
    return found


def source_stamp(*files) -> str:
    """A hash of ``files`` and of every kinedyn module they import, transitively: what the
    cached machine code of a function defined in them can depend on."""
    todo = [Path(f).resolve() for f in files]
    key = tuple(sorted(set(todo)))
    hit = _stamps.get(key)
    if hit is not None:
        return hit
    seen = set()
    while todo:
        f = todo.pop()
        if f in seen:
            continue
        seen.add(f)
        todo.extend(_imports(f) - seen)
    if any(f in _IMPORTED and _stat(f) != _IMPORTED[f] for f in seen):
        # This process runs code older than the files: cache nothing for it (a later
        # process, which imports the new files, compiles and saves them).
        _stamps[key] = STALE
        return STALE
    h = hashlib.sha256()
    for f in sorted(seen):
        h.update(str(f.relative_to(PACKAGE) if f.is_relative_to(PACKAGE) else f.name).encode())
        h.update(b"\0")
        h.update(f.read_bytes())
        h.update(b"\0")
    _stamps[key] = stamp = h.hexdigest()
    return stamp


def _writable(path: Path) -> bool:
    try:
        path.mkdir(parents=True, exist_ok=True)
        probe = path / f".probe-{os.getpid()}"
        probe.touch()
        probe.unlink()
        return True
    except OSError:
        return False


def _places():
    if config.CACHE_DIR:
        yield Path(config.CACHE_DIR)
    yield PACKAGE / "__pycache__" / "numba"
    try:
        from kinedyn._cache import cache_dir

        yield cache_dir("numba")
    except Exception:  # no writable user cache either
        return


def cache_root() -> Path | None:
    """The directory of the compiled kernels (see the module docstring), created and
    checked writable, or None when none is. Follows ``numba.config.CACHE_DIR`` if that
    changes (the fallback of :mod:`kinedyn.kernels._jit`)."""
    key = ("root", config.CACHE_DIR)
    if key not in _state:
        _state[key] = next((p for p in _places() if _writable(p)), None)
    return _state[key]


def _bound_kernel_files(py_func) -> list:
    """Files of the kinedyn kernels a function reaches through globals it was given rather
    than imported (a batched twin's ``KERNEL``)."""
    files = []
    for value in py_func.__globals__.values():
        inner = getattr(value, "py_func", None)
        mod = sys.modules.get(getattr(inner, "__module__", None) or "")
        f = getattr(mod, "__file__", None)
        if f and Path(f).resolve().is_relative_to(PACKAGE):
            files.append(f)
    return files


class _StampLocator(_CacheLocator):
    """Cache path under :func:`cache_root`; the stamp is :func:`source_stamp` of the
    function's file (and of the kernels bound into its globals)."""

    def __init__(self, py_func, py_file, root: Path):
        self._py_file = os.path.abspath(py_file)
        self._lineno = py_func.__code__.co_firstlineno
        self._cache_path = str(root / self.get_suitable_cache_subpath(self._py_file))
        self._stamp = source_stamp(self._py_file, *_bound_kernel_files(py_func))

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
    _locator_classes = [_StampLocator]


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
    """numba's ``FunctionCache`` located and stamped by :class:`_StampLocator`; construction raises
    ``RuntimeError("cannot cache function ...")`` like numba's when no place is writable.
    A miss (a compilation follows) is announced once per process (:func:`announce`)."""

    _impl_class = _Impl

    def load_overload(self, sig, target_context):
        if self._impl.locator.get_source_stamp() == STALE:
            announce()
            return None
        cres = super().load_overload(sig, target_context)
        if cres is None:
            announce()
        return cres

    def save_overload(self, sig, data):
        if self._impl.locator.get_source_stamp() != STALE:
            super().save_overload(sig, data)

    def has_entries(self) -> bool:
        """Whether this function has machine code on disk for the current sources (its
        index is empty when the stamp has changed): a call would load, not compile."""
        if self._impl.locator.get_source_stamp() == STALE:
            return False
        try:
            return bool(self._cache_file._load_index())
        except Exception:  # an unreadable index: a call would compile
            return False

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
