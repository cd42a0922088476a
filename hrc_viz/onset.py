"""Motion onset and cessation detection from the hand position (section 3.2.1).

Onset: the hand leaves the start area.  Cessation: the hand enters the goal
area.  ``pre_samples`` samples before onset and ``post_samples`` after
cessation belong to the motion's segment.

Robustness, as documented behaviour:

* **Debounce.**  A transition counts only after ``debounce_samples`` valid
  samples in a row on the new side; the event is dated to the first of them.
  One frame of jitter across a boundary therefore changes nothing.
* **Missing samples** (NaN, a lost detection) are neither inside nor outside:
  they do not advance or reset a debounce count, but they keep their index, so
  segments cover them (the intention model has its own NaN policy).
* **Arming.**  Onset needs the hand to have been seen in the start area first
  (a hand that is first seen elsewhere starts no motion).  After a segment the
  detector waits for the hand to return to the start area.
* **Abort.**  A hand that goes back into the start area before reaching the
  goal area ends the motion with an ``abort`` event and no segment.

Segments are half-open index ranges ``[start, end)`` over the samples given
to :meth:`OnsetDetector.update` since the last :meth:`~OnsetDetector.reset`.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from hrc_viz.workcell import Box, Workcell


class Phase(Enum):
    """Detector state."""

    WAITING = "waiting"  # not yet seen in the start area
    ARMED = "armed"  # in the start area, ready for onset
    ACTIVE = "active"  # moving: between onset and cessation
    ENDING = "ending"  # cessation seen; collecting post samples


@dataclass(frozen=True)
class MotionEvent:
    """``kind`` is ``onset``, ``cessation``, ``abort`` or ``segment``.

    ``index``: the sample the event is dated to.  For ``onset``, ``positions``
    holds the segment's samples so far (from ``start`` up to the current one),
    so a predictor can catch up.  For ``segment``, ``start``/``end`` delimit it.
    """

    kind: str
    index: int
    start: int | None = None
    end: int | None = None
    positions: np.ndarray | None = field(default=None, repr=False)


class OnsetDetector:
    """Streaming onset / cessation detector: feed one hand sample at a time to :meth:`update`."""

    def __init__(
        self,
        start_area: Box,
        goal_area: Box,
        debounce_samples: int = 2,
        pre_samples: int = 3,
        post_samples: int = 3,
    ) -> None:
        if debounce_samples < 1:
            raise ValueError(f"debounce_samples must be >= 1, got {debounce_samples}")
        if pre_samples < 0 or post_samples < 0:
            raise ValueError(f"pre/post samples must be >= 0, got {pre_samples}, {post_samples}")
        self.start_area = start_area
        self.goal_area = goal_area
        self.debounce = debounce_samples
        self.pre = pre_samples
        self.post = post_samples
        self.reset()

    @classmethod
    def from_config(cls, workcell, cfg) -> OnsetDetector:
        """Build from a :class:`~hrc_viz.workcell.Workcell` and an :class:`~hrc_viz.config.OnsetConfig`."""
        return cls(
            workcell.start_area,
            workcell.goal_area,
            cfg.debounce_samples,
            cfg.pre_samples,
            cfg.post_samples,
        )

    def reset(self) -> None:
        """Forget everything: the next sample has index 0 and the detector waits for the start area."""
        self.phase = Phase.WAITING
        self.index = -1
        self._enter_start = _Debounce(self.debounce)
        self._leave_start = _Debounce(self.debounce)
        self._enter_goal = _Debounce(self.debounce)
        self._segment_start = -1
        self._segment_end = -1
        # Enough history to hand the pre-onset samples over at a (debounced) onset.
        self._history: deque[tuple[int, np.ndarray]] = deque(maxlen=self.pre + self.debounce + 1)

    @property
    def active(self) -> bool:
        """Whether a motion is in progress (between onset and the end of its segment)."""
        return self.phase in (Phase.ACTIVE, Phase.ENDING)

    def update(self, c: np.ndarray) -> list[MotionEvent]:
        """Process one hand position ``c`` (3,) metres, NaN for a missing sample; return the events it caused."""
        c = np.asarray(c, dtype=float)
        if c.shape != (3,):
            raise ValueError(f"hand sample must have shape (3,), got {c.shape}")
        self.index += 1
        i = self.index
        self._history.append((i, c.copy()))
        valid = bool(np.all(np.isfinite(c)))
        in_start = valid and bool(self.start_area.contains(c))
        in_goal = valid and bool(self.goal_area.contains(c))
        events: list[MotionEvent] = []

        if self.phase is Phase.WAITING:
            if self._enter_start.update(valid, in_start, i) is not None:
                self._arm()
        elif self.phase is Phase.ARMED:
            onset = self._leave_start.update(valid, not in_start, i)
            if onset is not None:
                self._segment_start = max(0, onset - self.pre)
                samples = np.array([p for j, p in self._history if j >= self._segment_start])
                events.append(
                    MotionEvent("onset", onset, start=self._segment_start, positions=samples)
                )
                self.phase = Phase.ACTIVE
                self._enter_goal.clear()
                self._enter_start.clear()
        elif self.phase is Phase.ACTIVE:
            cessation = self._enter_goal.update(valid, in_goal, i)
            back = self._enter_start.update(valid, in_start, i)
            if cessation is not None:
                self._segment_end = cessation + self.post + 1
                events.append(MotionEvent("cessation", cessation))
                self.phase = Phase.ENDING
            elif back is not None:
                events.append(MotionEvent("abort", back))
                self._arm()
        if self.phase is Phase.ENDING and i + 1 >= self._segment_end:
            events.append(self._segment_event(self._segment_end))
        return events

    def finish(self) -> list[MotionEvent]:
        """End of the stream: a motion whose post samples were cut short still yields its segment."""
        if self.phase is Phase.ENDING:
            return [self._segment_event(self.index + 1)]
        return []

    # ------------------------------------------------------------------ internals

    def _arm(self) -> None:
        self.phase = Phase.ARMED
        self._leave_start.clear()

    def _segment_event(self, end: int) -> MotionEvent:
        event = MotionEvent("segment", self._segment_start, start=self._segment_start, end=end)
        self.phase = Phase.WAITING
        self._enter_start.clear()
        return event


class _Debounce:
    """Counts valid samples in a row on one side of a boundary; NaN samples neither count nor reset."""

    def __init__(self, needed: int) -> None:
        self.needed = needed
        self.clear()

    def clear(self) -> None:
        self.count = 0
        self.first = -1

    def update(self, valid: bool, on_side: bool, i: int) -> int | None:
        """The index of the first sample of the run once ``needed`` are in a row, else None."""
        if not valid:
            return None
        if not on_side:
            self.clear()
            return None
        if self.count == 0:
            self.first = i
        self.count += 1
        if self.count >= self.needed:
            first = self.first
            self.clear()
            return first
        return None


def detect_segments(positions: np.ndarray, detector: OnsetDetector) -> list[tuple[int, int]]:
    """Run ``detector`` (reset first) over a whole trajectory ``(n, 3)``; return its segments ``[start, end)``."""
    return [(e.start, e.end) for e in _run(positions, detector)[1] if e.kind == "segment"]


def _run(positions: np.ndarray, detector: OnsetDetector) -> tuple[np.ndarray, list[MotionEvent]]:
    """``positions`` checked as ``(n, 3)``, and every event ``detector`` (reset first) gives on them."""
    positions = np.asarray(positions, dtype=float)
    if positions.ndim != 2 or positions.shape[1] != 3:
        raise ValueError(f"positions must have shape (n, 3), got {positions.shape}")
    detector.reset()
    return positions, [e for c in positions for e in detector.update(c)] + detector.finish()


def labelled_reaches(
    positions: np.ndarray, detector: OnsetDetector, cell: Workcell
) -> list[tuple[int, int, int]]:
    """The reaches in a stream of hand positions ``(n, 3)``, as the supervisor sees them.

    Each is ``(start, end, slot)``: its segment (``[start, end)``, pre and post
    samples included, what the intention model is given live) and the slot it
    went to: the slot of ``cell`` nearest to the last hand position seen in
    the goal area between cessation and the hand leaving it, as the
    supervisor labels a finished reach.
    Aborted motions (back to the start area first) are not reaches.
    """
    positions, events = _run(positions, detector)
    out: list[tuple[int, int, int]] = []
    cessation = None
    for event in events:
        if event.kind == "cessation":
            cessation = event.index
        elif event.kind == "segment":
            point = None
            for c in positions[cessation:]:
                if not np.all(np.isfinite(c)):
                    continue  # a lost sample neither places nor leaves
                if not cell.goal_area.contains(c):
                    break
                point = c
            out.append((event.start, event.end, cell.nearest_slot(point)))
    return out
