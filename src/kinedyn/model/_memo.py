"""What is derived from an immutable Robot once and kept with it: its packing for the kernels,
its IK structure, whether it is symbolic.

A Robot never changes after construction, so anything computed from it alone stays true; it
is kept in the robot's private ``_memo`` dict, which only :func:`memo` writes (and which a
pickled robot leaves behind). Callers name what they keep by a key of their own.
"""
from __future__ import annotations

from typing import Callable, TypeVar

T = TypeVar("T")

__all__ = ["memo"]


def memo(robot, key, build: Callable[[], T]) -> T:
    """``build()``, computed on the first call for this ``robot`` and ``key``, then kept."""
    store = robot._memo
    try:
        return store[key]
    except KeyError:
        value = store[key] = build()
        return value
