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

from enum import IntEnum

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
