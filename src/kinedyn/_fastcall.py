"""Calling compiled kernels with less overhead than numba's dispatcher.

A numba dispatcher resolves the argument types on every call (about 0.15 µs for four
arrays). The public wrappers have already checked dtype, layout and shape, so they can call
the compiled entry point for those exact types directly. ``entry(kernel, *args)`` compiles
(or loads from the disk cache) on first use and returns that entry point; later calls are a
dict look-up.
"""
from __future__ import annotations

from typing import Any, Callable

import numba

_ENTRIES: dict[tuple, Callable] = {}


def entry(kernel, *args: Any) -> Callable:
    """The compiled entry point of ``kernel`` for the types of ``args`` (compiling once).

    Only call the result with arguments of the same types (dtype, ndim, layout,
    writability) as ``args``: it does no type checking.
    """
    types = tuple(numba.typeof(a) for a in args)
    key = (kernel, types)
    fn = _ENTRIES.get(key)
    if fn is None:
        kernel(*args)
        fn = kernel.overloads[types].entry_point
        _ENTRIES[key] = fn
    return fn


# Entry points of the single-configuration kernels for the canonical argument types (the
# packed J, G; contiguous float64 vectors; plain flags; a fresh output), keyed by kernel
# alone so that the fast paths skip even ``numba.typeof``. Only the fast paths use them,
# after checking exactly those types.
FAST: dict = {}


def fast(kernel, *args: Any) -> Callable:
    """The entry point of ``kernel`` for the canonical types of ``args`` (see ``FAST``)."""
    fn = FAST.get(kernel)
    if fn is None:
        fn = FAST[kernel] = entry(kernel, *args)
    return fn
