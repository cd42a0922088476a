"""The robot's work cycle on taught DMPs: pick -> DMP to a slot -> place -> return DMP -> pick again.

On its way to a slot the robot's goal is re-chosen by the slot policy
(``hrc_viz.policy``) every hand sample; a new goal is reached through the
smooth switch of eqs. 10-12, and no goal (``None``) turns the robot back to
its pick pose along the return DMP (with its part, straight on to a slot
again when one is free).  A goal that is already filled means: go there and
hover above it (``HOVERING``) until the policy picks a free slot or that one
comes free (a new casting model); a policy may also hold the robot above a
free goal (``SlotPolicy.may_place``) while the worker may still be heading
there.  Dwell times (pick, place) run at k_tau's pace, so a stopped robot
does not finish a placement.  A slot that is taken when the
robot has placed is a conflict: the part goes back with it.

Without a :class:`~hrc_viz.robot.interface.RobotInterface` the TCP is the
DMP's pose (ideal tracking); with one, every 1 kHz control step commands it
and the TCP is the pose it reports.  A robot that held a late loop's target
at rest on its own (``RobotInterface.holds``, franky's watchdog) gets no more
of that sample's targets: they would restart the arm from rest at full speed
at once.  The DMP stays where the robot was last sent, the robot holds for
the rest of the period, and :meth:`RobotCycle.robot_held` tells the
supervisor, which eases the speed back in.
"""

from __future__ import annotations

from enum import Enum

import numpy as np

from hrc_viz.config import SupervisorConfig
from hrc_viz.dmp import CartesianDMP, DMPState, switch_state
from hrc_viz.policy import Occupant, PaperPolicy, Situation, SlotPolicy
from hrc_viz.robot.interface import Pose, RobotInterface
from hrc_viz.robot.taught import TaughtMotions
from hrc_viz.supervisor.events import EventKind, EventLog
from hrc_viz.supervisor.metrics import Metrics
from hrc_viz.supervisor.placements import Placements


class RobotPhase(Enum):
    PICKING = "picking"
    TO_SLOT = "to_slot"
    PLACING = "placing"
    RETURNING = "returning"
    WAITING = "waiting"  # at the pick pose, no free slot for it
    HOVERING = "hovering"  # above its goal slot until it may place there (or goes on)


MOVING = (RobotPhase.TO_SLOT, RobotPhase.RETURNING)


class RobotCycle:
    """Phase, goal slot, DMP and its state of the robot; ``tcp`` is its pose (position m, wxyz)."""

    def __init__(
        self,
        motions: TaughtMotions,
        sup: SupervisorConfig,
        placements: Placements,
        log: EventLog,
        metrics: Metrics,
        robot: RobotInterface | None = None,
        policy: SlotPolicy | None = None,
    ) -> None:
        self.motions = motions
        self.policy = policy or PaperPolicy()
        self.sup = sup
        self.placements = placements
        self.log = log
        self.metrics = metrics
        self.robot = robot
        self.goal: int | None = None
        self.carrying = False
        self.dmp: CartesianDMP | None = None
        self.state: DMPState | None = None
        self.plan_version = 0  # changes whenever the planned motion (DMP or phase) does
        self.tcp = (motions.pick_position.copy(), motions.pick_orientation.copy())
        # the last position commanded (a robot that queues its targets gets there later)
        self.commanded = self.tcp[0].copy()
        self._timer = 0.0
        self._hovered = 0.0  # s above the current goal in HOVERING
        self._next_motions: TaughtMotions | None = None
        self._holds_seen = robot.holds if robot is not None else 0
        self.phase = RobotPhase.PICKING
        self._set_phase(RobotPhase.PICKING)

    @property
    def moving(self) -> bool:
        return self.state is not None and self.phase in MOVING

    def replace_motions(self, motions: TaughtMotions) -> None:
        """Use re-fitted taught motions from the robot's next reach on; the current one ends as fitted."""
        self._next_motions = motions

    def tcp_speed(self, k_tau: float) -> float:
        """The TCP's speed m/s on its DMP at temporal scaling ``k_tau`` (0 when not moving)."""
        if not self.moving:
            return 0.0
        return float(np.linalg.norm(self.state.v)) * k_tau / self.dmp.tau_

    def robot_held(self) -> int:
        """How often the robot held a late loop's target at rest since the last call (0 without one)."""
        if self.robot is None:
            return 0
        held, self._holds_seen = self.robot.holds - self._holds_seen, self.robot.holds
        return held

    def decide(self, human_slot: int | None, p: np.ndarray | None = None) -> None:
        """The slot policy, once per hand sample: switch, retreat, place, or start when a slot has come free."""
        if self.phase in (RobotPhase.TO_SLOT, RobotPhase.HOVERING):
            new_goal = self.policy.choose(self._situation(self.goal, human_slot, p))
            if new_goal is None:
                self.log.add(EventKind.RETREAT, slot=self.goal)
                self._switch(self.motions.back[self.goal], RobotPhase.RETURNING)
                self.goal = None
            elif new_goal != self.goal:
                x = round(self.state.x, 4)
                self.log.add(EventKind.SWITCH, from_slot=self.goal, to_slot=new_goal, x=x)
                self.metrics.switches += 1
                self._switch(self.motions.to_slot[new_goal], RobotPhase.TO_SLOT)
                self.goal = new_goal
            elif self.phase is RobotPhase.HOVERING and self._may_place(human_slot, p):
                self._timer = 0.0
                self._set_phase(RobotPhase.PLACING, slot=self.goal)
        elif self.phase is RobotPhase.WAITING:
            self._start_reach(human_slot, p)

    def advance(self, period: float, dt: float, k_tau: float) -> np.ndarray | None:
        """Run the robot ``period`` s in control steps of ``dt`` at ``k_tau``; returns the TCP path if it moved."""
        n = max(1, int(round(period / dt)))
        positions = None
        if self.phase in MOVING and k_tau > 0.0:
            before = self.state
            self.state, positions, orientations = self.dmp.advance(
                self.state, dt, n, tau_scale=k_tau
            )
            if self.robot is not None:
                for i, (y, q) in enumerate(zip(positions, orientations)):
                    if self.robot.holds != self._holds_seen:
                        positions = self._held_at(before, dt, i, k_tau)
                        self.robot.hold((n - i) * dt)
                        break
                    self.robot.command(Pose(y, q))
                    self.commanded = y
                tcp = self.robot.state().tcp
                self.tcp = (tcp.position, tcp.orientation)
            else:
                self.tcp = (positions[-1], orientations[-1])
            return positions
        if self.phase in (RobotPhase.PICKING, RobotPhase.PLACING):
            self._timer += period * k_tau
        elif self.phase is RobotPhase.HOVERING:
            self._hovered += period
        if self.robot is not None:  # stopped or at a station: the robot holds for the period
            self.robot.hold(period)
            tcp = self.robot.state().tcp
            self.tcp = (tcp.position, tcp.orientation)
        return positions

    def progress(self, human_slot: int | None, p: np.ndarray | None = None) -> None:
        """The cycle's next phase when the current one is done."""
        sup = self.sup
        if self.phase is RobotPhase.PICKING and self._timer >= sup.pick_time:
            self.carrying = True
            self._start_reach(human_slot, p)
        elif self.phase is RobotPhase.TO_SLOT and self._arrived():
            self._timer = 0.0
            if self._may_place(human_slot, p):
                self._set_phase(RobotPhase.PLACING, slot=self.goal)
            else:
                self._set_phase(RobotPhase.HOVERING, slot=self.goal)
        elif self.phase is RobotPhase.PLACING and self._timer >= sup.place_time:
            slot = self.goal
            if self.placements.place(slot, Occupant.ROBOT):
                self.carrying = False
            self.dmp = self.motions.back[slot]
            self.state = self.dmp.initial_state()
            self.goal = None
            self._set_phase(RobotPhase.RETURNING)
        elif self.phase is RobotPhase.RETURNING and self._arrived():
            self._timer = 0.0
            if self.carrying:
                self._start_reach(human_slot, p)  # still holding the part: straight to a slot again
            else:
                self._set_phase(RobotPhase.PICKING)

    def remaining_path(self, sample_dt: float = 0.01, overshoot: float = 1.2) -> np.ndarray | None:
        """Where the DMP goes from here at full speed: (n, 3) m every ``sample_dt`` s over ``overshoot`` tau."""
        if not self.moving:
            return None
        n = int(overshoot * self.dmp.tau_ / sample_dt)
        _, positions, _ = self.dmp.advance(self.state, sample_dt, n)
        return positions

    # ------------------------------------------------------------------ steps

    def _held_at(self, before: DMPState, dt: float, sent: int, k_tau: float) -> np.ndarray | None:
        """The robot held its target at rest after ``sent`` of this sample's steps: the DMP
        goes back to where the last one sent left it; the path it went through (or ``None``)."""
        if sent == 0:
            self.state = before
            return None
        self.state, positions, _ = self.dmp.advance(before, dt, sent, tau_scale=k_tau)
        return positions

    def _switch(self, dmp: CartesianDMP, phase: RobotPhase) -> None:
        self.state = switch_state(self.state, self.dmp, dmp)
        self.dmp = dmp
        self.phase = phase
        self.plan_version += 1

    def _may_place(self, human_slot: int | None, p: np.ndarray | None) -> bool:
        if not self.placements.occupancy.is_free(self.goal):
            return False
        return self.policy.may_place(self._situation(self.goal, human_slot, p))

    def _situation(
        self, goal: int | None, human_slot: int | None, p: np.ndarray | None
    ) -> Situation:
        placements = self.placements
        hovered = self._hovered if self.phase is RobotPhase.HOVERING else 0.0
        return Situation(
            goal,
            human_slot,
            p,
            placements.occupancy,
            placements.cell,
            hovered,
            habits=placements.habits,  # what a policy asks of it, it computes when it asks
        )

    def _start_reach(self, human_slot: int | None, p: np.ndarray | None) -> None:
        if self._next_motions is not None:
            self.motions, self._next_motions = self._next_motions, None
            self.log.add(EventKind.MOTIONS_REFITTED)
        goal = self.policy.choose(self._situation(None, human_slot, p))
        if goal is None:
            if self.phase is not RobotPhase.WAITING:
                self._set_phase(RobotPhase.WAITING)
            return
        self.goal = goal
        self.dmp = self.motions.to_slot[goal]
        self.state = self.dmp.initial_state()
        self._set_phase(RobotPhase.TO_SLOT, goal=goal)

    def _set_phase(self, phase: RobotPhase, **payload) -> None:
        self.phase = phase
        self._hovered = 0.0
        self.plan_version += 1
        self.log.add(EventKind.ROBOT_PHASE, phase=phase.value, **payload)

    def _arrived(self) -> bool:
        error = float(np.linalg.norm(self.state.y - self.dmp.g_))
        speed = float(np.linalg.norm(self.state.v)) / self.dmp.tau_
        return error < self.sup.arrive_tolerance and speed < self.sup.arrive_speed
