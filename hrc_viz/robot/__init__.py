"""The robot: the Franka Panda model (pinocchio + example-robot-data), IK, taught DMPs, meshes, the robot interface."""

from hrc_viz.robot.ik import IKResult, IKSolver
from hrc_viz.robot.interface import Pose, RobotInterface, RobotState, SimulatedPanda
from hrc_viz.robot.panda import Panda, RobotModelError, panda_urdf
from hrc_viz.robot.taught import TaughtMotions, gripper_down, taught_motions

__all__ = [
    "IKResult",
    "IKSolver",
    "Panda",
    "Pose",
    "RobotInterface",
    "RobotModelError",
    "RobotState",
    "SimulatedPanda",
    "TaughtMotions",
    "gripper_down",
    "panda_urdf",
    "taught_motions",
]
