"""Kinematics: forward kinematics, Jacobians, inverse kinematics."""
from kinedyn.kinematics.forward import fk, jacobian, jacobian_dot_qd, link_poses

__all__ = ["fk", "link_poses", "jacobian", "jacobian_dot_qd"]
