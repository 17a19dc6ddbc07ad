"""Shared test fixtures: paths of real robot descriptions, random generators."""
from __future__ import annotations

import site
import sysconfig
from pathlib import Path

import numpy as np
import pytest


def erd_urdf(relpath: str) -> str:
    """Path of a URDF of the ``example-robot-data`` package (installed under cmeel.prefix)."""
    for sp in [sysconfig.get_paths()["purelib"], *site.getsitepackages()]:
        p = Path(sp) / "cmeel.prefix" / "share" / "example-robot-data" / "robots" / relpath
        if p.exists():
            return str(p)
    raise FileNotFoundError(f"{relpath} (is example-robot-data installed?)")


PANDA_URDF = "panda_description/urdf/panda.urdf"
UR5_URDF = "ur_description/urdf/ur5_robot.urdf"


@pytest.fixture
def rng():
    return np.random.default_rng(20261212)


# Property tests explore new examples on every developer run, but CI must be reproducible:
# with CI set, hypothesis derives its examples from the test names alone.
import os  # noqa: E402

from hypothesis import settings  # noqa: E402

settings.register_profile("ci", derandomize=True, print_blob=True)
if os.environ.get("CI"):
    settings.load_profile("ci")
