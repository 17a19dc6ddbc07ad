"""The one call path from every public numeric function to its compiled kernel.

A public function is declared by its signature and docstring, decorated with
:func:`numeric`, which names the kernel (the layer's ``kernel(J, G, x_1, ..., x_m, flags,
out, ws) -> status``), the per-configuration output shape and the keyword flags. The
decorator generates the wrapper from one template:

- the **fast path**: one contiguous float64 configuration per argument and no ``out``; the
  compiled entry point for exactly those types is called directly (numba's dispatcher
  would resolve the types again on every call, ~0.15 us for four arrays), in the packed
  model's own workspace (:class:`kinedyn.compiled.Packed`);
- otherwise the **general path** (:func:`general`): any array-like, checked once
  (ShapeError naming the argument), broadcast over leading batch dimensions, written into
  ``out=`` when given; batches run on the kernel's batched twin
  (:func:`kinedyn.kernels.batch.twin`), shared among threads (:func:`run_batched`), one
  workspace per thread.

Both paths run the same compiled kernel on the same numbers, so their results are equal
bit for bit. A kernel that fails (NaN or inf in an input, a singular mass matrix) is run
again on the general path, which words the error.
"""
from __future__ import annotations

import inspect
import linecache
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from typing import Callable

import numba
import numpy as np

from kinedyn._validate import joint_array, not_finite
from kinedyn.compiled import G_TOOL_P, G_TOOL_R, Packed, compiled, workspace
from kinedyn.errors import ArgumentError, ShapeError
from kinedyn.kernels import NONFINITE, OVERFLOW
from kinedyn.kernels._jit import InternalDispatcher
from kinedyn.kernels.batch import scalar_twin, twin
from kinedyn.model._memo import memo
# the one name lookup (a Robot, or a built-in model's name), re-exported for the floors
from kinedyn.models import as_robot

__all__ = ["numeric", "general", "run_batched", "parallel_rows", "entry", "packed", "as_robot",
           "broadcast"]

ND = np.ndarray
F64 = np.dtype(np.float64)


# --- the robot argument ------------------------------------------------------------------

def packed(robot):
    """The packed arrays of ``robot`` (a Robot, or a built-in model's name)."""
    return compiled(as_robot(robot))


def frame_packed(robot, c, link):
    """The packing whose end-effector frame is ``link`` (an index into ``robot.links`` or a
    link name; the tip's name means the end-effector frame itself): the chain up to that
    link, with no tool. It keeps ``n``, so kernels read the full ``q`` and fill the columns
    of joints beyond the link with zeros."""
    robot = as_robot(robot)
    return memo(robot, ("frame", link), lambda: _frame_packed(robot, c, link))


def _frame_packed(robot, c, link):
    names = [lk.name for lk in robot.links]
    if isinstance(link, str):
        if link == getattr(robot, "tip_name", None) and link not in names:
            return c
        if link not in names:
            import difflib
            near = difflib.get_close_matches(link, names, n=3, cutoff=0.0)
            raise ArgumentError("link", link, f"robot {robot.name!r} has no link {link!r}; "
                                f"nearest: {', '.join(near)} (links: {', '.join(names)})")
        k = names.index(link)
    elif isinstance(link, (int, np.integer)) and not isinstance(link, bool):
        if not -len(names) <= link < len(names):
            raise ArgumentError("link", link, f"link index {link} out of range for "
                                f"{robot.name!r} with {len(names)} links")
        k = int(link) % len(names)
    else:
        raise ArgumentError("link", link, "expected a link name or index, given "
                            f"{type(link).__name__}: {link!r:.60}")
    G = np.array(c.G)
    G[G_TOOL_R:G_TOOL_R + 9] = np.eye(3).ravel()
    G[G_TOOL_P:G_TOOL_P + 3] = 0.0
    G.setflags(write=False)
    return Packed(c.n, c.J[:k + 1], G, c.parent[:k + 1])


# --- compiled entry points ---------------------------------------------------------------

_ENTRIES: dict = {}


def entry(kernel, *args) -> Callable:
    """The compiled entry point of ``kernel`` for the types of ``args`` (compiling once).

    Only call the result with arguments of the same types (dtype, ndim, layout) as
    ``args``: it checks nothing. Where numba's internals offer no entry point the
    dispatcher itself is returned (slower, equally right).
    """
    key = (kernel, tuple(numba.typeof(a) for a in args))
    fn = _ENTRIES.get(key)
    if fn is None:
        if isinstance(kernel, InternalDispatcher):  # its own overloads have no entry
            kernel = kernel.with_entry()
        kernel(*args)
        try:
            fn = kernel.overloads[key[1]].entry_point
        except (AttributeError, KeyError):
            fn = kernel
        _ENTRIES[key] = fn
    return fn


# Entry points for the fast path's canonical types, keyed by kernel alone so that the fast
# path skips even ``numba.typeof``.
FAST: dict = {}


def fast(kernel, *args) -> Callable:
    fn = FAST.get(kernel)
    if fn is None:
        fn = FAST[kernel] = entry(kernel, *args)
    return fn


# --- batches ------------------------------------------------------------------------------

# Below this many configurations a batch runs in the calling thread: handing rows to the
# pool costs ~20 us, about as much as a hundred configurations of a 7-DoF RNEA.
MIN_PER_THREAD = 64
_pool: list = []
_pool_lock = threading.Lock()


def _after_fork_in_child() -> None:
    # A forked child has none of the parent's threads: its copy of the pool would queue
    # work that no thread ever takes (a hang), and the lock may have been held mid-call.
    global _pool_lock
    _pool.clear()
    _pool_lock = threading.Lock()


if hasattr(os, "register_at_fork"):
    os.register_at_fork(after_in_child=_after_fork_in_child)


def _threads() -> int:
    return max(1, int(os.environ.get("KINEDYN_NUM_THREADS", 0) or (os.cpu_count() or 1)))


def parallel_rows(fn, args: tuple, N: int, min_rows: int = MIN_PER_THREAD) -> list:
    """``fn(*args, start, stop)`` over rows ``0:N`` in contiguous slices, one per thread (up
    to ``KINEDYN_NUM_THREADS``, default the cores; slices of at least ``min_rows`` rows),
    the first in the calling thread. ``fn`` must release the GIL (a ``nogil`` kernel).
    Returns each slice's result, in order."""
    T = min(_threads(), N // max(1, min_rows))
    if T <= 1:
        return [fn(*args, 0, N)]
    with _pool_lock:
        if not _pool:
            _pool.append(ThreadPoolExecutor(_threads(), thread_name_prefix="kinedyn"))
    bounds = [N * k // T for k in range(T + 1)]
    futures = [_pool[0].submit(fn, *args, bounds[k], bounds[k + 1]) for k in range(1, T)]
    return [fn(*args, 0, bounds[1])] + [f.result() for f in futures]


def run_batched(kernel, arity: int, J, G, xs, flags: int, out, n: int) -> int:
    """Run ``kernel``'s batched twin over the rows of ``xs`` (``(N, n)`` arrays) into
    ``out`` (``(N, ...)``) with :func:`parallel_rows`, each slice in a workspace of its own
    for ``n`` joints. Returns the first failing row, or -1."""
    fn = twin(kernel, arity)

    def rows(*args):  # the slice's own workspace, made in the thread that uses it
        return fn(*args[:-2], workspace(n), args[-2], args[-1])

    bad = [b for b in parallel_rows(rows, (J, G, *xs, flags, out), len(out)) if b >= 0]
    return min(bad) if bad else -1


# --- the general path ---------------------------------------------------------------------

@dataclass(frozen=True)
class Spec:
    """How a public function calls its kernel (see :func:`numeric`)."""

    name: str
    kernel: object
    arrays: tuple[str, ...]
    shape: Callable[[int], tuple]
    scalar: bool
    failure: Callable | None


def _culprit(xs, names) -> ShapeError:
    for x, name in zip(xs, names):
        if not np.all(np.isfinite(x)):
            return not_finite(name, x)
    return not_finite(names[0], xs[0])  # pragma: no cover (a kernel flagged it)


def _fail(spec: Spec, robot, status: int, xs, row) -> Exception:
    # NaN anywhere in a batch is named before an earlier row's own failure.
    if not all(np.isfinite(x).all() for x in xs):
        return _culprit(xs, spec.arrays)
    if status == OVERFLOW:
        return _overflow(spec, xs)
    if status == NONFINITE or spec.failure is None:
        return _culprit(xs, spec.arrays)
    return spec.failure(as_robot(robot), status, row)


def _overflow(spec: Spec, xs) -> ShapeError:
    """The error for finite inputs whose result is not finite in float64, naming the input
    of largest magnitude (a ShapeError, as for non-finite inputs: values no answer can be
    computed from)."""
    sizes = [float(np.max(np.abs(x))) if x.size else 0.0 for x in xs]
    k = int(np.argmax(sizes))
    return ShapeError(spec.arrays[k], "values whose result is finite", None,
                      f"{spec.name}: the result overflows float64 (it is not finite) for "
                      f"finite inputs; the largest is {spec.arrays[k]}, with magnitudes up "
                      f"to {sizes[k]:.3g}: no answer can be given in double precision")


def broadcast(xs: list, names):
    """``xs`` broadcast to one batch shape and flattened to ``(N, n)`` C-contiguous arrays:
    ``(batch_shape, flat_arrays)``. ShapeError names the first argument that does not fit."""
    shape = xs[0].shape
    for x, name in zip(xs[1:], names[1:]):
        if x.shape != shape:
            try:
                shape = np.broadcast_shapes(shape, x.shape)
            except ValueError:
                raise ShapeError(name, f"broadcastable with {names[0]} {xs[0].shape}", x.shape,
                                 "batch dimensions do not broadcast") from None
    n = shape[-1]
    flat = [np.ascontiguousarray(np.broadcast_to(x, shape)).reshape(-1, n)
            if x.shape != shape else x.reshape(-1, n) for x in xs]
    return shape[:-1], flat


def _out(out, shape: tuple) -> np.ndarray:
    if out is None:
        return np.empty(shape)
    if (type(out) is not ND or out.dtype != F64 or out.shape != shape
            or not out.flags.c_contiguous or not out.flags.writeable):
        given = out.shape if isinstance(out, ND) else type(out).__name__
        raise ShapeError("out", f"{shape}, float64, C-contiguous and writeable", given,
                         "out= must be an array the result can be written into")
    return out


def general(spec: Spec, robot, c, xs, flags: int, out):
    """The checked path for any input; see the module docstring. ``robot`` is only read
    to word a kernel's own failure (``spec.failure``)."""
    n = c.n
    names = spec.arrays
    xs = [joint_array(x, n, name) for x, name in zip(xs, names)]
    batch, flat = broadcast(xs, names)
    one = spec.shape(n)
    res = _out(out, batch + (() if spec.scalar else one))
    if batch == ():
        target = res.reshape(one) if spec.scalar else res
        status = spec.kernel(c.J, c.G, *(f[0] for f in flat), flags, target, c.work)
        if status:
            raise _fail(spec, robot, status, xs, flat[0][0])
        return float(res) if spec.scalar and out is None else res
    N = flat[0].shape[0]
    bad = run_batched(spec.kernel, len(names), c.J, c.G, flat, flags, res.reshape((N,) + one),
                      n)
    if bad >= 0:
        status = spec.kernel(c.J, c.G, *(f[bad] for f in flat), flags, np.empty(one), c.work)
        raise _fail(spec, robot, status, xs, flat[0][bad])
    return res


def _choice(choices: dict, name: str, value) -> int:
    try:
        return choices[name][value]
    except (KeyError, TypeError):
        raise ArgumentError(name, value, f"unknown {name} {value!r:.60}: expected one of "
                            f"{', '.join(map(repr, choices[name]))}") from None


# --- the generated wrappers ---------------------------------------------------------------

_TEMPLATE = '''
def {name}(robot, {args}{choices}{kwargs}, out=None):
    try:
        c = robot._memo["packed"]
    except (AttributeError, KeyError, TypeError):
        c = packed(robot)
{frame}    n = c.n
    flags = {flags}
    if out is None and {checks}:
{fast}    return general(SPEC, robot, c, ({args},), flags, out)
'''
# The fast path: into a new array; or, for one number, the scalar twin's float (NaN: the
# kernel failed, and the general path words it).
_ARRAY = '''        res = empty({shape})
        k = FAST.get(KERNEL) or fast(KERNEL, c.J, c.G, {args}, flags, res, c.work)
        if k(c.J, c.G, {args}, flags, res, c.work) == 0:
            return res
'''
_SCALAR = '''        k = FAST.get(SCALAR) or fast(SCALAR, c.J, c.G, {args}, flags, c.work)
        v = k(c.J, c.G, {args}, flags, c.work)
        if v == v:
            return v
'''


def numeric(kernel, shape: str | Callable[[int], tuple], *, flags: dict | None = None,
            choices: dict | None = None, fixed: int = 0, scalar: bool = False,
            failure: Callable | None = None, frames: bool = False):
    """Make the decorated stub (signature and docstring only) a public numeric function.

    Args:
        kernel: the compiled single-configuration kernel.
        shape: per-configuration output shape, an expression in ``n`` such as
            ``"(n, n)"`` (inlined into the wrapper: no call on the fast path), or a function
            of ``n``; ``"(1,)"`` with ``scalar``.
        flags: keyword-only boolean arguments of the stub and the kernel flag bit of each.
        choices: arguments taking one of a few strings, each ``{value: flag bits}`` (an
            unknown value is an ArgumentError).
        fixed: flag bits always passed (for a variant whose output shape they change).
        scalar: the kernel writes one number: the function returns a float for one
            configuration, an array of the batch shape otherwise.
        failure: ``failure(robot, status, q) -> Exception`` for the kernel's positive
            status codes.
        frames: the stub has a keyword ``link=None`` choosing the end-effector frame
            (:func:`frame_packed`); the kernel must zero the columns of joints beyond it.

    The stub's positional parameters after ``robot`` are the ``(..., n)`` arrays, its
    keyword-only ones the flags; ``out=`` is added.
    """
    flags = flags or {}
    choices = choices or {}

    def wrap(stub):
        params = list(inspect.signature(stub).parameters.values())
        arrays = tuple(p.name for p in params[1:]
                       if p.kind is p.POSITIONAL_OR_KEYWORD and p.name not in choices)
        chosen = [p for p in params[1:] if p.name in choices]
        kws = [p for p in params if p.kind is p.KEYWORD_ONLY and p.name not in ("out", "link")]
        if set(p.name for p in kws) != set(flags):
            raise TypeError(f"{stub.__name__}: keyword arguments {[p.name for p in kws]} "
                            f"do not match the flags {list(flags)}")
        shape_src = shape if isinstance(shape, str) else "SHAPE(n)"
        shape_fn = eval(f"lambda n: {shape}") if isinstance(shape, str) else shape  # noqa: S307
        spec = Spec(stub.__name__, kernel, arrays, shape_fn, scalar, failure)
        checks = " and ".join(
            f"type({a}) is ND and {a}.dtype is F64 and {a}.ndim == 1 and {a}.shape[0] == n "
            f"and {a}.strides[0] == 8" for a in arrays)
        flag_expr = " | ".join([f"({flags[p.name]} if {p.name} else 0)" for p in kws]
                               + [f"choice(CHOICES, {p.name!r}, {p.name})" for p in chosen])
        flag_expr = " | ".join(([str(fixed)] if fixed else []) + ([flag_expr] if flag_expr
                                                                     else [])) or "0"
        src = _TEMPLATE.format(
            name=stub.__name__, args=", ".join(arrays),
            choices="".join(f", {p.name}={p.default!r}" for p in chosen),
            kwargs=("".join(f", {'*, ' if i == 0 else ''}{p.name}={p.default!r}"
                            for i, p in enumerate(kws)) or ", *")
                   + (", link=None" if frames else ""),
            frame=("    if link is not None:\n        c = frame_packed(robot, c, link)\n"
                   if frames else ""),
            flags=flag_expr, checks=checks,
            fast=(_SCALAR if scalar else _ARRAY).format(args=", ".join(arrays),
                                                        shape=shape_src))
        env = {"ND": ND, "F64": F64, "FAST": FAST, "fast": fast, "KERNEL": kernel,
               "SPEC": spec, "SHAPE": shape_fn, "general": general, "packed": packed,
               "frame_packed": frame_packed, "CHOICES": choices, "choice": _choice,
               "empty": np.empty,
               "SCALAR": scalar_twin(kernel, len(arrays)) if scalar else None}
        filename = f"<kinedyn wrapper {stub.__name__}>"
        # Registered with linecache (no mtime: never checked against a file), so that
        # inspect.getsource and tracebacks show the wrapper's lines.
        linecache.cache[filename] = (len(src), None, src.splitlines(True), filename)
        exec(compile(src, filename, "exec"), env)
        fn = env[stub.__name__]
        fn.__doc__ = stub.__doc__
        fn.__module__ = stub.__module__
        fn.__qualname__ = stub.__qualname__
        fn.__annotations__ = dict(stub.__annotations__)
        fn.__wrapped_spec__ = spec
        fn.__signature__ = inspect.signature(fn)
        return fn
    return wrap
