"""The robot model: Robot, Joint, Link and their constructors (DH, URDF)."""
from kinedyn.model._build import INERTIA_ATOL, MAX_LENGTH, check_inertia
from kinedyn.model.dh import DHRow, dh_transform
from kinedyn.model.parts import Joint, Link
from kinedyn.model.robot import Robot, robot_from_dh, robot_from_urdf
from kinedyn.model.urdf import MimicJointWarning

__all__ = ["Robot", "Joint", "Link", "DHRow", "robot_from_dh", "robot_from_urdf",
           "dh_transform", "check_inertia", "MimicJointWarning", "MAX_LENGTH",
           "INERTIA_ATOL"]
