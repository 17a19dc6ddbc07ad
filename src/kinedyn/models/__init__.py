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

__all__ = ["example_robot_data", "load", "names", "describe", "planar2r", "planar3r", "scara", "stanford", "puma560",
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
    factory = _REGISTRY.get(name) if isinstance(name, str) else None
    if factory is None:
        raise ModelError(f"unknown model {name!r}; built-in models: {', '.join(_REGISTRY)}",
                         str(name))
    try:
        return factory(**kwargs)
    except TypeError as exc:  # an unknown or ill-typed keyword
        raise ModelError(f"model {name!r}: {exc}", name) from None


def example_robot_data(relpath: str) -> str:
    """Path of a robot description of the ``example-robot-data`` package (which installs it
    under ``site-packages/cmeel.prefix``), e.g. ``"ur_description/urdf/ur5_robot.urdf"``.

    Raises ``ModelError`` when the file (or the package) is not there.
    """
    import site
    import sysconfig
    from pathlib import Path

    for sp in [sysconfig.get_paths()["purelib"], *site.getsitepackages()]:
        p = Path(sp) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / relpath
        if p.exists():
            return str(p)
    raise ModelError(f"{relpath} not found: is example-robot-data installed? "
                     "(pip install example-robot-data)", relpath)


def describe(name: str) -> str:
    """The first paragraph of the model's docstring: what it is and where it comes from."""
    doc = (_REGISTRY[name].__doc__ or "").strip()
    return " ".join(doc.split("\n\n")[0].split())
