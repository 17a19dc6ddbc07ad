"""The robot model: Robot, Joint, Link and their constructors (DH, URDF)."""
from kinedyn.model.dh import DHRow, dh_transform, robot_from_dh
from kinedyn.model.robot import Joint, Link, Robot, check_inertia

__all__ = ["Robot", "Joint", "Link", "DHRow", "robot_from_dh", "dh_transform", "check_inertia"]
