"""Where kinedyn keeps the code it generates, and how it imports it.

Generated modules (the symbolic model's kernels, :mod:`kinedyn.symbolic._codegen`; the
simulation loop specialised to a robot, :mod:`kinedyn.control._codegen`) are written to a
file named by a hash of their source, so that numba's on-disk cache, which needs a source
file, works for them and a second process compiles nothing. The directory is
``$KINEDYN_CACHE/<kind>`` if set, else ``$XDG_CACHE_HOME/kinedyn/<kind>`` (or
``~/.cache/kinedyn/<kind>``), else one under the system's temporary directory.
"""
from __future__ import annotations

import hashlib
import importlib.util
import os
import sys
import tempfile
import threading
import time
from pathlib import Path

from kinedyn.errors import KinedynError

__all__ = ["cache_dir", "load_module", "prune"]

_lock = threading.Lock()


def _after_fork_in_child() -> None:
    global _lock
    _lock = threading.Lock()  # another thread may have held it at the fork


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


def cache_dir(kind: str) -> Path:
    """The first writable of the directories the module docstring lists, for ``kind``."""
    home = os.environ.get("XDG_CACHE_HOME") or os.path.join(os.path.expanduser("~"), ".cache")
    places = [os.environ.get("KINEDYN_CACHE"), os.path.join(home, "kinedyn"),
              os.path.join(tempfile.gettempdir(), f"kinedyn-{os.getuid()}")]
    for place in places:
        if not place:
            continue
        path = Path(place) / kind
        try:
            path.mkdir(parents=True, exist_ok=True)
            with tempfile.TemporaryFile(dir=path):
                pass
            return path
        except OSError:
            continue
    raise KinedynError("kinedyn needs a writable directory for the code it generates: set "
                       "KINEDYN_CACHE to one")


KEEP_DAYS = 30            # a generated module unused this long is deleted
MAX_BYTES = 64 * 2**20    # and the oldest go first while a kind's folder is larger
_pruned: set = set()


def prune(path: Path, keep_days: float = KEEP_DAYS, max_bytes: int = MAX_BYTES) -> None:
    """Delete the files of ``path`` (and of its ``__pycache__``) older than ``keep_days``,
    then the oldest while they add up to more than ``max_bytes``. Generated sources are
    named by their hash, so a deleted one is written again when next needed; their
    compiled code lives with the package's kernels (:mod:`kinedyn.kernels._diskcache`)."""
    files = []
    for folder in (path, path / "__pycache__"):
        try:
            files += [(e.stat().st_mtime, e.stat().st_size, e) for e in folder.iterdir()
                      if e.is_file()]
        except OSError:
            continue
    files.sort(key=lambda f: f[0])
    total = sum(f[1] for f in files)
    horizon = time.time() - keep_days * 86400.0
    for mtime, size, entry in files:
        if mtime >= horizon and total <= max_bytes:
            break
        try:
            entry.unlink()
            total -= size
        except OSError:
            continue


def load_module(source: str, kind: str, prefix: str):
    """The module of ``source``, written once to :func:`cache_dir` as ``prefix_<hash>.py``
    (a rewrite would change the file's stamp and void numba's cache) and imported once per
    process."""
    name = f"{prefix}_{hashlib.sha256(source.encode()).hexdigest()[:20]}"
    with _lock:
        if name in sys.modules:
            return sys.modules[name]
        folder = cache_dir(kind)
        if kind not in _pruned:
            _pruned.add(kind)
            prune(folder)
        path = folder / f"{name}.py"
        try:
            same = path.read_text(encoding="utf-8") == source
        except OSError:
            same = False
        if not same:
            tmp = path.with_suffix(f".{os.getpid()}.{threading.get_ident()}.tmp")
            tmp.write_text(source, encoding="utf-8")
            os.replace(tmp, path)
        spec = importlib.util.spec_from_file_location(name, path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[name] = module
        try:
            spec.loader.exec_module(module)
        except BaseException:
            del sys.modules[name]
            raise
        return module
