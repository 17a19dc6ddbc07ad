"""kinedyn: kinematics and dynamics of robot manipulators.

>>> import kinedyn as kd
>>> arm = kd.models.load("planar2r")
>>> arm.n
2
"""
from kinedyn import models
from kinedyn.errors import JointLimitError, KinedynError, ModelError, ShapeError, UnreachableError
from kinedyn.kinematics import fk, jacobian, jacobian_dot_qd, link_poses
from kinedyn.model import DHRow, Joint, Link, Robot

__version__ = "0.1.0"

__all__ = [
    "Robot", "Joint", "Link", "DHRow", "models",
    "KinedynError", "ShapeError", "ModelError", "UnreachableError", "JointLimitError",
    "fk", "link_poses", "jacobian", "jacobian_dot_qd",
]
