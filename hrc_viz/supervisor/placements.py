"""Who placed what where: the worker's placements seen from the hand, the casting model's occupancy, conflicts.

The worker's part is in the slot nearest the last seen hand position in the
goal area when the hand leaves the casting model after cessation.  A slot
that is taken when an agent arrives is a conflict: nothing is placed twice,
the part stays with its agent.  When every slot is full a new, empty casting
model arrives.

:class:`WorkerHabits` learns, from the order of the worker's own placements,
which slot the worker is likely to go to next (for the ``anticipate`` slot
policy): people who fill a casting model tend to follow an order of their own.
"""

from __future__ import annotations

import numpy as np

from hrc_viz.policy import Occupant, SlotOccupancy
from hrc_viz.supervisor.events import EventKind, EventLog
from hrc_viz.supervisor.metrics import Metrics
from hrc_viz.workcell import Workcell

_PLACE_EVENTS = {Occupant.HUMAN: EventKind.HUMAN_PLACE, Occupant.ROBOT: EventKind.ROBOT_PLACE}


class WorkerHabits:
    """The worker's next slot from the order of their placements: a choice model over the free slots.

    A worker who just placed in slot ``a`` and then goes to ``k`` while ``j``
    was free too has shown that, after ``a``, they take ``k`` before ``j``:
    ``wins[a, k, j] += 1``.  Counting wins only against the slots that were
    free matters: a worker with an order of their own skips a slot the robot
    has filled, and plain transition counts ``a -> k`` would read that skip as
    a preference.  :meth:`next_slot` gives, over the free slots, the
    probability that the worker's next reach goes to each, proportional to
    ``prod_j q(k before j)`` over the other free slots, with
    ``q = (wins[a, k, j] + c) / (wins[a, k, j] + wins[a, j, k] + 2 c)`` and the
    pseudo-count ``c``: uniform before anything is seen, and every free slot
    stays possible, so a worker who changes their habits is followed within a
    few parts.
    """

    def __init__(self, n_slots: int, pseudo_count: float = 0.5) -> None:
        if not pseudo_count > 0:
            raise ValueError(f"pseudo_count must be > 0, got {pseudo_count}")
        self.pseudo_count = float(pseudo_count)
        self.wins = np.zeros((n_slots, n_slots, n_slots))
        self.last: int | None = None
        self.observed = 0

    def observe(self, slot: int, free: list[int] | None = None) -> None:
        """The worker has gone to ``slot`` (placed there, or found it taken); ``free``: the slots
        free then besides it (default: all)."""
        n = len(self.wins)
        others = [j for j in (range(n) if free is None else free) if j != slot]
        if self.last is not None:
            self.wins[self.last, slot, others] += 1.0
        self.last = slot
        self.observed += 1

    def next_slot(self, free: list[int], last: int | None = -1) -> np.ndarray:
        """p (n_slots,) of the worker's next reach over the ``free`` slots (0 elsewhere; all 0 if none is free).

        ``last``: the slot the worker went to last (default: the one observed).
        """
        n = len(self.wins)
        last = self.last if last == -1 else last
        p = np.zeros(n)
        if not free:
            return p
        if last is None:
            p[free] = 1.0
            return p / p.sum()
        c, w = self.pseudo_count, self.wins[last]
        for k in free:
            q = [(w[k, j] + c) / (w[k, j] + w[j, k] + 2 * c) for j in free if j != k]
            p[k] = float(np.prod(q))
        return p / p.sum()

    def within(
        self, free: list[int], reaches: int = 2, first: np.ndarray | None = None
    ) -> np.ndarray:
        """Per slot, the chance that one of the worker's next ``reaches`` reaches goes there.

        The worker's chain of slots is followed through :meth:`next_slot`, each reach filling
        its slot, with nothing else filled meanwhile (the robot sets off for one slot).
        ``first``: p over the slots of the reach under way (default: the habit's next slot).
        """
        n = len(self.wins)

        def chain(last: int | None, left: tuple[int, ...], depth: int, p=None) -> np.ndarray:
            hit = np.zeros(n)
            if depth == 0 or not left:
                return hit
            p = self.next_slot(list(left), last) if p is None else p
            for k in left:
                if p[k] > 0:
                    rest = tuple(j for j in left if j != k)
                    later = chain(k, rest, depth - 1)
                    later[k] = 1.0  # reached now (no later reach goes back to a filled slot)
                    hit += p[k] * later
            return hit

        if first is not None:
            first = np.where(np.isin(np.arange(n), free), np.asarray(first, float), 0.0)
            first = first / first.sum() if first.sum() > 0 else None
        return chain(self.last, tuple(free), reaches, first)

    def soonness(self, free: list[int], first: np.ndarray | None = None) -> np.ndarray:
        """Per slot, ``sum_h within(free, h, first)`` for h = 1 .. len(free): the larger, the sooner the
        worker is expected to reach it (len(free) + 1 minus the expected reach that gets there)."""
        n = len(self.wins)
        return sum((self.within(free, h, first) for h in range(1, len(free) + 1)), np.zeros(n))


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
        self.habits = WorkerHabits(cell.n_slots)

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
            # where the worker went (placed or blocked), and what else was free
            self.habits.observe(self.last_reached, self.occupancy.free_slots())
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
