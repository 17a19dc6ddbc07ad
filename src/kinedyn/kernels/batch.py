"""One template for the batched twin of every single-configuration kernel, and one for the
scalar twin of a kernel writing one number.

A kernel ``k(J, G, x_1, ..., x_m, flags, out, ws) -> status`` handles one configuration
(``x_j`` ``(n,)``, status 0 when done) in the caller's workspace ``ws``
(:func:`kinedyn.compiled.workspace`). Its twin ``twin(J, G, X_1, ..., X_m, flags, OUT, ws,
start, stop)`` runs it on rows ``start:stop`` of ``(N, n)`` arrays in one workspace,
without the GIL, and returns the first row whose status was not 0, or -1.
:func:`kinedyn._call.run_batched` shares the rows among threads, one workspace each.

Nothing in a twin or a kernel allocates, so the twins count no references: the caller holds
every array, and without the counts a row costs up to half less (they are atomic operations
on cache lines that every thread shares).

The twin is the template's code object bound to globals that name the kernel: numba caches
it on disk like any function of this module (under the twin's own name), which a closure
over the kernel would not allow. Its cache is keyed by the kernel's sources as well as this
module's (:mod:`kinedyn.kernels._diskcache`), so a changed kernel is never served by a stale
twin.
"""
from __future__ import annotations

import types

import numpy as np

from kinedyn.kernels._jit import kernel as _jit

__all__ = ["twin", "scalar_twin"]

_TWINS: dict = {}
_SCALARS: dict = {}


def _t1(J, G, a, flags, out, ws, start, stop):
    for k in range(start, stop):
        if KERNEL(J, G, a[k], flags, out[k], ws) != 0:  # noqa: F821
            return k
    return -1


def _t2(J, G, a, b, flags, out, ws, start, stop):
    for k in range(start, stop):
        if KERNEL(J, G, a[k], b[k], flags, out[k], ws) != 0:  # noqa: F821
            return k
    return -1


def _t3(J, G, a, b, c, flags, out, ws, start, stop):
    for k in range(start, stop):
        if KERNEL(J, G, a[k], b[k], c[k], flags, out[k], ws) != 0:  # noqa: F821
            return k
    return -1


def _t4(J, G, a, b, c, d, flags, out, ws, start, stop):
    for k in range(start, stop):
        if KERNEL(J, G, a[k], b[k], c[k], d[k], flags, out[k], ws) != 0:  # noqa: F821
            return k
    return -1


_TEMPLATES = {1: _t1, 2: _t2, 3: _t3, 4: _t4}


# The scalar twin of a kernel writing one number: the number itself, NaN when the kernel
# failed (the general path then words the error). One configuration's energy pays for one
# array fewer to unbox and for no numpy allocation (a third of the call). The number goes
# through the workspace's last element, which no kernel's layout reaches.
def _s1(J, G, a, flags, ws):
    out = ws[ws.shape[0] - 1:]
    if KERNEL(J, G, a, flags, out, ws) != 0:  # noqa: F821
        return np.nan
    return out[0]


def _s2(J, G, a, b, flags, ws):
    out = ws[ws.shape[0] - 1:]
    if KERNEL(J, G, a, b, flags, out, ws) != 0:  # noqa: F821
        return np.nan
    return out[0]


_SCALAR_TEMPLATES = {1: _s1, 2: _s2}


def _bind(kernel, template, prefix: str, **opts):
    py_func = kernel.py_func
    name = f"{prefix}_{py_func.__module__.replace('.', '_')}_{py_func.__name__}"
    py = types.FunctionType(template.__code__, {"KERNEL": kernel, "np": np,
                                                "__name__": __name__}, name)
    py.__qualname__ = name
    py.__module__ = __name__
    return _jit(py, **opts)


def twin(kernel, arity: int):
    """The batched twin of ``kernel``, which takes ``arity`` joint arrays (compiled on
    first call, cached on disk)."""
    fn = _TWINS.get(kernel)
    if fn is None:
        fn = _TWINS[kernel] = _bind(kernel, _TEMPLATES[arity], "batched", nogil=True,
                                    fastmath=False, refcount=False)
    return fn


def scalar_twin(kernel, arity: int):
    """``twin(J, G, x_1, ..., x_m, flags, ws) -> float`` of a ``kernel`` writing one number
    (``arity`` joint arrays): that number, or NaN when the kernel's status was not 0."""
    fn = _SCALARS.get(kernel)
    if fn is None:
        fn = _SCALARS[kernel] = _bind(kernel, _SCALAR_TEMPLATES[arity], "scalar",
                                      fastmath=False, refcount=False)
    return fn
