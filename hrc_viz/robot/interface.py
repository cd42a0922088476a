"""The boundary between the supervisor and a robot: ``command(pose)`` once per control step, ``state()``.

The supervisor only talks to a ``RobotInterface``.  ``SimulatedPanda`` is the
default implementation: it tracks each commanded TCP pose with the IK on the
pinocchio model and advances a simulated clock by one control period.  A real
cell's driver (the paper uses the Panda's Cartesian impedance controller at
1 kHz) implements the same two methods and nothing in the supervisor changes.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass

import numpy as np

from hrc_viz.config import Config
from hrc_viz.robot.ik import IKSolver
from hrc_viz.robot.panda import Panda


@dataclass(frozen=True)
class Pose:
    """A TCP pose in the world: ``position`` (3,) m, ``orientation`` (4,) wxyz."""

    position: np.ndarray
    orientation: np.ndarray


@dataclass(frozen=True)
class RobotState:
    """What the robot reports: time s, joints (7,) rad, TCP pose, and how far it is from the last command (m, rad)."""

    time: float
    q: np.ndarray
    tcp: Pose
    position_error: float
    orientation_error: float


class RobotInterface(ABC):
    """A robot that follows Cartesian TCP poses, one per control period ``1 / rate_hz``."""

    rate_hz: float
    # times the robot held a late loop's last target at rest on its own (franky's watchdog): the
    # supervisor then eases its speed back in (``supervisor.resume_after_hold``); 0 for a robot
    # that never does
    holds: int = 0
    # s the arm follows its commands late (franky's queue of targets, ``robot.franky.lead``): the
    # supervisor then reckons the hand's distance from the last command as well as from the TCP
    lead: float = 0.0

    @abstractmethod
    def command(self, pose: Pose) -> None:
        """Move towards ``pose`` for one control period."""

    @abstractmethod
    def state(self) -> RobotState:
        """The robot's state after the last command."""

    @abstractmethod
    def hold(self, period: float) -> None:
        """Keep the last commanded pose for ``period`` s (a robot with its own clock waits here)."""

    def set_speed_scale(self, k_tau: float) -> None:
        """The supervisor's k_tau (0..1) for the commands from now on, once a hand sample.  A robot
        that follows its commands late (``lead`` > 0) plays those it has not yet reached at it
        too, so that a slow-down acts at once (franky's queue); one that does not has nothing
        to do."""
        return None

    def close(self) -> None:
        """Stop moving and let the robot go (a simulated robot has nothing to stop)."""
        return None


class SimulatedPanda(RobotInterface):
    """The pinocchio Panda driven by damped-least-squares IK on a simulated clock."""

    def __init__(self, cfg: Config, start: Pose, panda: Panda | None = None):
        self.panda = panda or Panda.from_config(cfg)
        self.ik = IKSolver(self.panda, cfg.robot)
        self.rate_hz = cfg.control.rate_hz
        solved = self.ik.solve(self.panda.q_rest, start.position, start.orientation)
        if solved.position_error > 1e-4 or solved.orientation_error > 1e-3:
            raise ValueError(
                f"start pose {start.position} m is not reachable: IK ends {solved.position_error * 1e3:.1f} mm, "
                f"{np.degrees(solved.orientation_error):.2f} deg away"
            )
        self._time = 0.0
        self._q = solved.q
        self._errors = (solved.position_error, solved.orientation_error)

    def command(self, pose: Pose) -> None:
        result = self.ik.step(self._q, pose.position, pose.orientation, 1.0 / self.rate_hz)
        self._q = result.q
        self._errors = (result.position_error, result.orientation_error)
        self._time += 1.0 / self.rate_hz

    def hold(self, period: float) -> None:
        self._time += period

    def state(self) -> RobotState:
        position, orientation = self.panda.tcp_pose(self._q)
        return RobotState(self._time, self._q.copy(), Pose(position, orientation), *self._errors)
