"""Slot selection for the robot and slot occupancy of the casting model (section 4.4).

Rule (paper): if the worker's predicted slot is the robot's goal slot or
adjacent to it, the robot switches to the free slot farthest from the worker's
predicted slot (robot at slot 2, worker predicted at slot 1 -> slot 4).

Where the paper is silent, this module decides, and tests each rule:

* A goal slot that has become occupied is replaced like a conflicting one.
* "Farthest" is the Euclidean distance between slot positions.  Ties keep the
  current goal if it is among them, else take the lowest slot index.
* The worker's predicted slot is never a candidate; if no other slot is free
  the robot gets no goal (``None``) and waits at its pick pose above the
  loading area (the supervisor turns a moving robot back there).
* Without a prediction and without a goal the robot takes the lowest free slot.
* When every slot is full a new casting model arrives: occupancy resets.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from enum import IntEnum
from typing import Any, ClassVar

import numpy as np

from hrc_viz.workcell import Workcell


class Occupant(IntEnum):
    """Who filled a slot."""

    FREE = 0
    HUMAN = 1
    ROBOT = 2


class SlotOccupancy:
    """Occupancy of the casting model's slots, ``0 .. n_slots-1``."""

    def __init__(self, n_slots: int) -> None:
        if n_slots < 1:
            raise ValueError(f"n_slots must be >= 1, got {n_slots}")
        self.n_slots = n_slots
        self.models_completed = 0
        self.reset()

    def reset(self) -> None:
        """A new, empty casting model."""
        self.slots = [Occupant.FREE] * self.n_slots

    def is_free(self, slot: int) -> bool:
        self._check(slot)
        return self.slots[slot] is Occupant.FREE

    def free_slots(self) -> list[int]:
        return [i for i, s in enumerate(self.slots) if s is Occupant.FREE]

    def place(self, slot: int, who: Occupant) -> bool:
        """Record a part placed in ``slot`` by ``who``; return True if that completed the model (then reset).

        Placing into an occupied slot is a conflict, never silently recorded:
        it raises ``ValueError``.
        """
        self._check(slot)
        if who is Occupant.FREE:
            raise ValueError("place() needs Occupant.HUMAN or Occupant.ROBOT")
        if self.slots[slot] is not Occupant.FREE:
            raise ValueError(
                f"slot {slot} already holds a part placed by {self.slots[slot].name.lower()}"
            )
        self.slots[slot] = who
        if not self.free_slots():
            self.models_completed += 1
            self.reset()
            return True
        return False

    def _check(self, slot: int) -> None:
        if not 0 <= slot < self.n_slots:
            raise ValueError(f"slot index {slot} out of range 0..{self.n_slots - 1}")


def choose_robot_goal(
    current_goal: int | None,
    predicted_human: int | None,
    occupancy: SlotOccupancy,
    workcell: Workcell,
) -> int | None:
    """The robot's goal slot given its current goal and the worker's predicted slot; ``None`` means wait."""
    candidates = [s for s in occupancy.free_slots() if s != predicted_human]
    if not candidates:
        return None
    conflict = (
        current_goal is None
        or not occupancy.is_free(current_goal)
        or (
            predicted_human is not None
            and (
                current_goal == predicted_human or workcell.adjacent(current_goal, predicted_human)
            )
        )
    )
    if not conflict:
        return current_goal
    if predicted_human is None:
        return current_goal if current_goal in candidates else candidates[0]
    distances = np.linalg.norm(
        workcell.slot_positions[candidates] - workcell.slot_positions[predicted_human], axis=1
    )
    best = [s for s, d in zip(candidates, distances) if d >= distances.max() - 1e-9]
    return current_goal if current_goal in best else best[0]


# ---------------------------------------------------------------------- policies


@dataclass(frozen=True)
class Situation:
    """What a slot policy decides from, once per hand sample while the robot carries a part.

    ``current_goal`` is ``None`` when the robot starts a reach from its pick
    pose; ``human_slot`` is the worker's slot after the supervisor's
    hysteresis; ``p`` the model's p(slot) of the current motion (``None``
    when there is no model or no motion); ``hovered`` the seconds the robot
    has already waited above its current goal; ``habits`` what the order of
    the worker's past placements says (``None`` where nothing tracks it): an
    object whose ``next_slot(free)`` is the chance, per slot, that the
    worker's next reach goes there, and ``soonness(free, first)`` how soon
    the worker is expected to reach each free slot
    (:class:`~hrc_viz.supervisor.placements.WorkerHabits`).
    """

    current_goal: int | None
    human_slot: int | None
    p: np.ndarray | None
    occupancy: SlotOccupancy
    cell: Workcell
    hovered: float = 0.0
    habits: Any = None


# m: a slot closer than this to the worker's is unsafe for the time and confidence policies.  The
# default rules out only the worker's own slot (any other is at least the 7 cm slot spacing away): in
# the collaboration benchmark that kept the robot's parts, where avoiding the neighbours too (0.08)
# cut conflicts further but nearly tripled the switches and cost robot parts (README).
DEFAULT_SEPARATION = 0.05


class SlotPolicy(ABC):
    """The robot's goal slot: a free slot to place in, an occupied one to hover above, or ``None`` (retreat)."""

    name: ClassVar[str]

    @abstractmethod
    def choose(self, situation: Situation) -> int | None:
        """The goal slot; one that is occupied means: go there and wait above it until it is free."""

    def may_place(self, situation: Situation) -> bool:
        """Whether the robot, arrived above its free goal slot, may put its part in now (else it hovers)."""
        return True


class PaperPolicy(SlotPolicy):
    """The paper's rule (:func:`choose_robot_goal`): same or adjacent slot -> the farthest free one, else retreat."""

    name = "paper"

    def choose(self, situation: Situation) -> int | None:
        s = situation
        return choose_robot_goal(s.current_goal, s.human_slot, s.occupancy, s.cell)


def _too_close(cell: Workcell, slot: int, human: int | None, separation: float) -> bool:
    """Whether ``slot`` lies within ``separation`` m of the worker's slot (its own slot always does)."""
    if human is None:
        return False
    gap = float(np.linalg.norm(cell.slot_positions[slot] - cell.slot_positions[human]))
    return slot == human or gap < separation


def _hover_slot(s: Situation, risk: np.ndarray) -> int | None:
    """Where to wait when no free slot is safe: the filled slot least at risk (ties: nearest the current goal).

    Waiting above a filled slot is harmless (no part goes in until it is
    free, i.e. until the next casting model); ``None`` (retreat) only when
    nothing is filled.
    """
    cell = s.cell
    filled = [k for k in range(cell.n_slots) if not s.occupancy.is_free(k)]
    if not filled:
        return None
    here = cell.slot_positions[s.current_goal if s.current_goal is not None else filled[0]]
    return min(
        filled, key=lambda k: (risk[k], float(np.linalg.norm(cell.slot_positions[k] - here)), k)
    )


class TimeAwarePolicy(SlotPolicy):
    """Among the free slots away from the worker's, the one the robot reaches soonest; hover, never retreat.

    A slot is away from the worker's when it lies at least ``separation`` m
    from it (with the default, every slot but the worker's own).

    Every taught motion takes the same time and a switch keeps the phase, so
    from the robot's present state the remaining DMP time is the same for all
    slots; what differs is the extra path after a switch, so the soonest is
    the current goal while it is safe, else the safe free slot nearest to it.
    With no safe free slot the robot goes on and waits above the slot
    farthest from the worker's until a slot comes free (a retreat to the pick
    pose and back costs a whole cycle: the diagnosis in the README).
    """

    name = "time"

    def __init__(self, separation: float = DEFAULT_SEPARATION) -> None:
        self.separation = separation

    def choose(self, situation: Situation) -> int | None:
        s, cell = situation, situation.cell
        free = s.occupancy.free_slots()
        safe = [k for k in free if not _too_close(cell, k, s.human_slot, self.separation)]
        if s.current_goal in safe:
            return s.current_goal
        if safe:
            if s.current_goal is None:
                return safe[0]
            here = cell.slot_positions[s.current_goal]
            return min(
                safe, key=lambda k: (float(np.linalg.norm(cell.slot_positions[k] - here)), k)
            )
        far = np.zeros(cell.n_slots)
        if s.human_slot is not None:
            far = -np.linalg.norm(cell.slot_positions - cell.slot_positions[s.human_slot], axis=1)
        return _hover_slot(s, far)


class ConfidencePolicy(SlotPolicy):
    """Uses the whole p(slot): the free slot with the least chance of meeting the worker, switching only when sure.

    The risk of a slot is the probability that the worker's slot is it or
    lies within ``separation`` m of it, ``sum_w p(w) [k = w or |k - w| < separation]``.  The robot keeps its goal
    while that risk is below ``max_risk``; otherwise it takes the free slot of
    least risk (ties: nearest the current goal).  While ``max(p)`` is below
    ``commit`` a free current goal is kept whatever its risk: acting early on
    an unsure p costs a switch that a later, surer p may undo.  With no free
    slot of acceptable risk it waits above the least risky filled slot, like
    ``time``.  Arrived above its slot while the worker is still reaching, the
    robot places only once that slot's risk is below ``place_risk``, so it
    does not put a part where an undecided worker may be heading (the
    diagnosis: with the LSTM, every remaining conflict was the robot
    arriving at the slot the worker was reaching for, before the prediction).
    Waiting so, it moves on to a free slot of low risk if there is one, and
    after ``max_hold`` s it places anyway: a worker who in turn waits for the
    robot to leave would otherwise never come (the deadlock of a pure yield
    rule, which the benchmark's costly conflict model showed).
    """

    name = "confidence"

    def __init__(
        self,
        separation: float = DEFAULT_SEPARATION,
        max_risk: float = 0.5,
        commit: float = 0.6,
        place_risk: float = 0.2,
        max_hold: float = 1.0,
    ) -> None:
        self.separation = separation
        self.max_risk = max_risk
        self.commit = commit
        self.place_risk = place_risk
        self.max_hold = max_hold
        self._near_for: Workcell | None = None
        self._near_matrix = np.zeros((0, 0))

    def may_place(self, situation: Situation) -> bool:
        s = situation
        if s.p is None or s.current_goal is None or s.hovered >= self.max_hold:
            return True
        return bool(self._risks_of(s.p, s)[s.current_goal] < self.place_risk)

    def belief(self, s: Situation) -> np.ndarray | None:
        """p(worker's slot) that the risks come from: the model's p of the current motion."""
        return s.p

    def risks(self, s: Situation) -> np.ndarray:
        """Per slot, the probability that the worker's slot is it or within ``separation`` of it."""
        return self._risks_of(self.belief(s), s)

    def _risks_of(self, p: np.ndarray | None, s: Situation) -> np.ndarray:
        cell = s.cell
        if p is None:
            p = np.zeros(cell.n_slots)
            if s.human_slot is not None:
                p[s.human_slot] = 1.0
        return self._near(cell) @ np.asarray(p, float)

    def _near(self, cell: Workcell) -> np.ndarray:
        """(n, n) 1.0 where slot k is too close to slot w; the cell's geometry, so computed once."""
        if self._near_for is not cell:
            n = cell.n_slots
            near = [[_too_close(cell, k, w, self.separation) for w in range(n)] for k in range(n)]
            self._near_matrix, self._near_for = np.array(near, float), cell
        return self._near_matrix

    def choose(self, situation: Situation) -> int | None:
        s, cell = situation, situation.cell
        risk = self.risks(s)
        free = s.occupancy.free_slots()
        belief = self.belief(s)
        sure = belief is None or float(np.max(belief)) >= self.commit
        if s.hovered > 0.0 and s.current_goal in free and risk[s.current_goal] >= self.place_risk:
            # waiting above a slot the worker may want: better to go where it surely is not
            elsewhere = [k for k in free if k != s.current_goal and risk[k] < self.place_risk]
            if elsewhere:
                here = cell.slot_positions[s.current_goal]
                return min(
                    elsewhere,
                    key=lambda k: (float(np.linalg.norm(cell.slot_positions[k] - here)), k),
                )
        if s.current_goal in free and (risk[s.current_goal] < self.max_risk or not sure):
            return s.current_goal
        candidates = [k for k in free if risk[k] < self.max_risk]
        if not candidates:
            return _hover_slot(s, risk)
        here = cell.slot_positions[s.current_goal if s.current_goal is not None else candidates[0]]
        return min(
            candidates,
            key=lambda k: (risk[k], float(np.linalg.norm(cell.slot_positions[k] - here)), k),
        )


class AnticipatingPolicy(ConfidencePolicy):
    """``confidence``, knowing the worker's habits too: where they usually go next.

    *The belief* about the worker's slot is Bayes' rule over the motion under
    way and the habit: ``p(slot | motion) * prior(slot)``, normalised (the
    networks are trained on slot-balanced data, so their p is proportional to
    the motion's likelihood); with no motion under way there is none.
    *Setting off* from its pick pose, the robot takes, among the free slots
    safe from the worker's slot, the one the worker is expected to reach last:
    the reach under way goes where the belief says, and the worker's later
    reaches follow the order of their past placements
    (:class:`~hrc_viz.supervisor.placements.WorkerHabits`; ties: the lowest
    index, as the fixed plan).  *On its way*, keeping or leaving a goal follows
    ``confidence`` on the belief; with no motion under way the robot keeps
    its goal (a switch costs path, and the next reach will tell).  *Whether
    to place*, arrived above a slot, is ``confidence``'s on the motion's own
    p: the prior is renormalised over the free slots and grows as they fill,
    so on its own it would hold the robot off the last slots for nothing.  A
    worker without habits gives a flat prior and a set-off by the lowest
    index: the rule is then ``confidence``'s.
    """

    name = "anticipate"

    def belief(self, s: Situation) -> np.ndarray | None:
        if s.p is None or s.habits is None:
            return s.p
        prior = s.habits.next_slot(s.occupancy.free_slots())
        if not prior.any():
            return s.p
        joint = np.asarray(s.p, float) * prior
        total = float(joint.sum())
        # the motion points at a slot the prior rules out (not free): trust the motion
        return joint / total if total > 0 else s.p

    def choose(self, situation: Situation) -> int | None:
        s = situation
        if s.current_goal is None and s.habits is not None:
            free = s.occupancy.free_slots()
            safe = [k for k in free if not _too_close(s.cell, k, s.human_slot, self.separation)]
            if safe:
                first = self.belief(s)
                if first is None and s.human_slot is not None:
                    first = np.eye(s.cell.n_slots)[s.human_slot]
                soon = s.habits.soonness(free, first)
                return min(safe, key=lambda k: (round(float(soon[k]), 9), k))
        return super().choose(s)


POLICIES: dict[str, type[SlotPolicy]] = {
    cls.name: cls for cls in (PaperPolicy, TimeAwarePolicy, ConfidencePolicy, AnticipatingPolicy)
}


def make_policy(name: str, separation: float = DEFAULT_SEPARATION) -> SlotPolicy:
    """The slot policy called ``name`` (``supervisor.policy``), with ``supervisor.slot_separation`` m."""
    if name not in POLICIES:
        raise ValueError(f"unknown slot policy {name!r}; choose from {', '.join(POLICIES)}")
    if name == PaperPolicy.name:
        return PaperPolicy()  # the paper's rule: same or adjacent slot
    return POLICIES[name](separation)
