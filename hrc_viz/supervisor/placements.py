"""Who placed what where: the worker's placements seen from the hand, the casting model's occupancy, conflicts.

The worker's part is in the slot nearest the last seen hand position in the
goal area when the hand leaves the casting model after cessation.  A slot
that is taken when an agent arrives is a conflict: nothing is placed twice,
the part stays with its agent.  When every slot is full a new, empty casting
model arrives.
"""

from __future__ import annotations

import numpy as np

from hrc_viz.policy import Occupant, SlotOccupancy
from hrc_viz.supervisor.events import EventKind, EventLog
from hrc_viz.supervisor.metrics import Metrics
from hrc_viz.workcell import Workcell

_PLACE_EVENTS = {Occupant.HUMAN: EventKind.HUMAN_PLACE, Occupant.ROBOT: EventKind.ROBOT_PLACE}


class Placements:
    """Occupancy of the casting model, fed by the worker's hand and by the robot's cycle."""

    def __init__(self, cell: Workcell, log: EventLog, metrics: Metrics) -> None:
        self.cell = cell
        self.log = log
        self.metrics = metrics
        self.occupancy = SlotOccupancy(cell.n_slots)
        self._at_model = False  # the worker's hand is at the casting model (after cessation)
        self._place_point: np.ndarray | None = None  # last seen hand position in the goal area
        self.last_reached: int | None = None  # the slot the worker's last reach went to, if seen

    def worker_arrived(self) -> None:
        """Cessation: the worker's hand is at the casting model."""
        self._at_model, self._place_point = True, None

    def follow_hand(self, c: np.ndarray) -> bool:
        """A seen hand sample (3,) m; True when it left the casting model, i.e. the worker has placed (or tried)."""
        if not self._at_model:
            return False
        if self.cell.goal_area.contains(c):
            self._place_point = c
            return False
        self._at_model = False
        if self._place_point is None:
            self.last_reached = None
            self.log.add(EventKind.HUMAN_PLACE_UNKNOWN)
        else:
            self.last_reached = self.cell.nearest_slot(self._place_point)
            self.place(self.last_reached, Occupant.HUMAN)
        return True

    def place(self, slot: int, who: Occupant) -> bool:
        """Put ``who``'s part in ``slot`` if it is free (a full model is replaced); else log a conflict."""
        m = self.metrics
        if not self.occupancy.is_free(slot):
            m.conflicts += 1
            holder = self.occupancy.slots[slot].name.lower()
            self.log.add(EventKind.CONFLICT, slot=slot, by=who.name.lower(), holder=holder)
            return False
        if who is Occupant.HUMAN:
            m.human_parts += 1
        else:
            m.robot_parts += 1
        self.log.add(_PLACE_EVENTS[who], slot=slot)
        if self.occupancy.place(slot, who):
            m.casting_models += 1
            self.log.add(EventKind.NEW_CASTING_MODEL, completed=self.occupancy.models_completed)
        return True
