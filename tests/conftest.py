"""Shared test fixtures: paths of real robot descriptions, random generators."""
from __future__ import annotations

import numpy as np
import pytest

import kinedyn as kd


def erd_urdf(relpath: str) -> str:
    """Path of a URDF of the ``example-robot-data`` package."""
    return kd.models.example_robot_data(relpath)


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
    # The oracles' tests skip where an oracle is missing; in CI that would hide them.
    import pinocchio  # noqa: F401
    import roboticstoolbox  # noqa: F401
