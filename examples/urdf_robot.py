"""A robot from a URDF file: the Franka Panda of example-robot-data (or any URDF you pass).

Run: python examples/urdf_robot.py [path/to/robot.urdf [tip_link]]
"""
import sys

import numpy as np

import kinedyn as kd


path = sys.argv[1] if len(sys.argv) > 1 else kd.models.example_robot_data(
    "panda_description/urdf/panda.urdf")
tip = sys.argv[2] if len(sys.argv) > 2 else None
robot = kd.Robot.from_urdf(path, tip=tip)
print(robot, "joints:", ", ".join(robot.joint_names))
print("bodies lumped into the chain:", robot.lumped or "none")
q = (np.clip(robot.lower, -1, 1) + np.clip(robot.upper, -1, 1)) / 2
print("end-effector pose at mid-range q:\n", kd.fk(robot, q).round(4))
print("gravity torques [N m]:", kd.gravity_vector(robot, q).round(4))
print("kinetic energy at qd = 1 rad/s:", float(kd.kinetic_energy(robot, q, np.ones(robot.n))))
