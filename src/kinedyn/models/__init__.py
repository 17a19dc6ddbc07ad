"""Built-in robots with published parameters: ``load(name)``, ``names()`` and factories.

Each factory's docstring cites where its kinematic and inertial parameters come from.
"""
from __future__ import annotations

from typing import Any, Callable

from kinedyn.errors import ArgumentError, ModelError
from kinedyn.model.robot import Robot
from kinedyn.models.iiwa import iiwa
from kinedyn.models.panda import panda
from kinedyn.models.planar import planar2r, planar3r
from kinedyn.models.puma560 import PUMA560_MOTORS, puma560
from kinedyn.models.scara import scara
from kinedyn.models.stanford import stanford
from kinedyn.models.ur5 import ur5

__all__ = ["as_robot", "example_robot_data", "load", "names", "describe", "parameters",
           "planar2r",
           "planar3r", "scara", "stanford", "puma560", "ur5", "panda", "iiwa", "PUMA560_MOTORS"]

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


def _factory(name: Any) -> Callable:
    factory = _REGISTRY.get(name) if isinstance(name, str) else None
    if factory is None:
        import difflib

        near = difflib.get_close_matches(str(name), list(_REGISTRY), n=3, cutoff=0.0)
        raise ModelError(f"unknown model {name!r}; nearest: {', '.join(near)} (built-in "
                         f"models: {', '.join(_REGISTRY)})", str(name))
    return factory


def load(name: str, **params: Any):
    """The built-in robot ``name`` (see :func:`names`) built with the keyword parameters
    ``params`` (see :func:`parameters`).

    Raises ``ModelError`` for an unknown name (listing the nearest ones) and for an unknown
    or invalid parameter (naming it: lengths and masses must be numbers > 0, flags bools).

    >>> load("planar2r", l1=0.26, m2=2.05).links[1].mass
    2.05
    """
    return _factory(name)(**params)


# Built-ins passed by name, loaded once: a loop of calls by name must not rebuild the model
# every time (a Robot never changes, so one instance serves every caller). Two threads
# racing on a first lookup both build it and one result is kept: harmless.
_BY_NAME: dict[str, Robot] = {}


def as_robot(x: Any) -> Robot:
    """``x`` as a :class:`~kinedyn.Robot`: a Robot unchanged, a built-in model's name loaded
    with its defaults (:func:`load`), once per name.

    This is the one lookup every function that takes ``robot`` uses (``kd.as_robot``).

    Raises :class:`~kinedyn.errors.ArgumentError` (name ``"robot"``) for anything else, saying
    what was given, and for an unknown model name, listing the nearest built-in names.

    >>> as_robot("planar2r").n
    2
    >>> as_robot("planar2r") is as_robot("planar2r")
    True
    """
    if isinstance(x, Robot):
        return x
    if isinstance(x, str):
        hit = _BY_NAME.get(x)
        if hit is None:
            if x not in _REGISTRY:
                import difflib

                near = difflib.get_close_matches(x, list(_REGISTRY), n=3, cutoff=0.0)
                raise ArgumentError("robot", x, f"unknown built-in model {x!r}; nearest: "
                                    f"{', '.join(near)} (all: {', '.join(_REGISTRY)}; a URDF "
                                    "file is read by kinedyn.Robot.from_urdf)")
            hit = _BY_NAME[x] = load(x)
        return hit
    text = repr(x)
    if len(text) > 60:
        text = text[:57] + "..."
    raise ArgumentError("robot", x, "expected a kinedyn.Robot or a built-in model name "
                        f"(one of {', '.join(_REGISTRY)}), given {type(x).__name__}: {text}")


def parameters(name: str) -> dict[str, Any]:
    """The keyword parameters of model ``name`` and their defaults (for ``--param``).

    >>> parameters("ur5")
    {'payload': 0.0, 'g0': 9.81}
    """
    return dict(_factory(name).defaults)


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
    """The first paragraph of the model's docstring: what it is and where it comes from
    (``load(name).describe()`` adds its base and tip frames and how it differs from the
    manufacturer's description)."""
    doc = (_factory(name).__doc__ or "").strip()
    return " ".join(doc.split("\n\n")[0].split())
