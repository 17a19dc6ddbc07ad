"""The robot model: Robot, Joint, Link and their constructors (DH, URDF)."""
from kinedyn.model._build import INERTIA_ATOL, MAX_LENGTH, check_inertia
from kinedyn.model.dh import DHRow, dh_transform, robot_from_dh
from kinedyn.model.robot import Joint, Link, Robot, _fill_from_urdf_doc
from kinedyn.model.urdf import MimicJointWarning, robot_from_urdf

_fill_from_urdf_doc()

__all__ = ["Robot", "Joint", "Link", "DHRow", "robot_from_dh", "robot_from_urdf",
           "dh_transform", "check_inertia", "MimicJointWarning", "MAX_LENGTH",
           "INERTIA_ATOL"]
