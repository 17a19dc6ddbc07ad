"""Built-in robots with published parameters: ``load(name)``, ``names()`` and factories.

Each factory's docstring cites where its kinematic and inertial parameters come from.
"""
from __future__ import annotations

from typing import Callable

from kinedyn.errors import ModelError
from kinedyn.models.iiwa import iiwa
from kinedyn.models.panda import panda
from kinedyn.models.planar import planar2r, planar3r
from kinedyn.models.puma560 import PUMA560_MOTORS, puma560
from kinedyn.models.scara import scara
from kinedyn.models.stanford import stanford
from kinedyn.models.ur5 import ur5

__all__ = ["load", "names", "describe", "planar2r", "planar3r", "scara", "stanford", "puma560",
           "ur5", "panda", "iiwa", "PUMA560_MOTORS"]

_REGISTRY: dict[str, Callable] = {
    "planar2r": planar2r,
    "planar3r": planar3r,
    "scara": scara,
    "stanford": stanford,
    "puma560": puma560,
    "ur5": ur5,
    "panda": panda,
    "iiwa": iiwa,
}


def names() -> list[str]:
    """Names of the built-in robots, for :func:`load`."""
    return list(_REGISTRY)


def load(name: str, **kwargs):
    """The built-in robot ``name`` (see :func:`names`), with its factory's keyword arguments."""
    try:
        factory = _REGISTRY[name]
    except KeyError:
        raise ModelError(f"unknown model {name!r}; built-in models: {', '.join(_REGISTRY)}",
                         name) from None
    return factory(**kwargs)


def describe(name: str) -> str:
    """The first paragraph of the model's docstring: what it is and where it comes from."""
    doc = (load.__globals__["_REGISTRY"][name].__doc__ or "").strip()
    return " ".join(doc.split("\n\n")[0].split())
