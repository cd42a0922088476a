"""Motion onset and cessation detection from the hand position (section 3.2.1).

Onset: the hand leaves the start area.  Cessation: the hand enters the goal
area.  ``pre_samples`` samples before onset and ``post_samples`` after
cessation belong to the motion's segment.

**Where a segment begins** (``rest_lookback``).  The hand has moved 5-8 cm
by the time it leaves the start area (in split 1's test reaches, sample 12
of a median 55), but recordings that models are trained on begin where
the hand rested: ``generate`` writes reaches from rest, and ``data trim``
cuts a lab's trials to ``keep`` samples before the motion began.  A model
given its reach from onset then sees displacements from the wrong start and
its prefixes begin in mid-motion.  So with ``rest_lookback`` > 0 (the
shipped ``config.yaml``: 3 s) the detector looks back that long
before onset for where the hand last rested (:func:`rest_start`)
and begins the segment ``pre_samples`` before the hand began to move from
there; where it did not rest within them, ``pre_samples`` before onset, as
with ``rest_lookback: 0`` (the paper's).  Onset itself, and so when the
supervisor begins to predict, is unchanged: the model catches up on the
earlier samples.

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

from hrc_viz.data.format import fill_missing
from hrc_viz.data.trim import NOISE_K, noise_m, running_median
from hrc_viz.workcell import Box, Workcell

REST_SAMPLES = 3  # at least this many samples in a row close to their median: a rest (rest_start)
REST_S = 0.1  # s, and at least this long (a reach's first 0.1 s moves it 3 mm: within the band)
REST_BAND_M = 0.006  # m, the narrowest band around a rest (trim's 1 % of a 0.6 m reach)
REST_BAND_MAX_M = 0.02  # m, the widest, however noisy the sensor
REST_CLEAR = 4.0  # bands from the rest: the hand is surely moving (the cube law's second point)


def rest_start(positions: np.ndarray, onset: int, pre: int, run: int = REST_SAMPLES) -> int | None:
    """Where a segment whose onset is ``positions[onset]`` begins: ``pre`` samples before the hand
    began to move from where it last rested before onset, or None where it did not rest.

    ``positions`` ``(n, 3)`` are the samples seen so far, oldest first (NaN: missing).  Walking
    back from onset, the rest is the first ``run`` samples in a row (:data:`REST_SAMPLES`, or
    :data:`REST_S` at the stream's rate if more) that lie within ``NOISE_K`` times the sensor's
    noise (read from the samples, ``data.trim.noise_m``) of their median, or within half of
    :data:`REST_BAND_M` if that is wider: 3 samples of a reach's slow start can lie within a
    band's width.  The band around the rest is that noise too, at least :data:`REST_BAND_M` and
    at most :data:`REST_BAND_MAX_M`.  The rest is then the median of the run and the samples
    before it within the band, taken again until it stays put: at a high rate the first run
    found still lies in the slow start, beside the rest.
    A smooth reach's first mm lie within the band too, and its distance from the rest grows as
    the cube of the time since it began, so, as ``data trim`` does, the time it took from the
    band to :data:`REST_CLEAR` bands (or to onset, if nearer) dates the motion's start: it began
    ``1 / ((clear / band) ** (1 / 3) - 1)`` times that time before it left the band.  The result
    is never later than ``onset - pre`` and never before 0.
    """
    valid = np.flatnonzero(np.isfinite(positions[: onset + 1, 0]))
    if len(valid) < run + 1:
        return None
    filled = fill_missing(positions[: onset + 1])
    noise = NOISE_K * noise_m(positions[: onset + 1])
    band = min(max(REST_BAND_M, noise), REST_BAND_MAX_M)
    still = min(max(REST_BAND_M / 2, noise), band)  # a rest's samples from their median
    last = None
    for i in range(onset - 1, run - 2, -1):
        window = filled[i - run + 1 : i + 1]
        if np.all(np.linalg.norm(window - np.median(window, axis=0), axis=1) <= still):
            last = i
            break
    if last is None:
        return None
    first = last - run + 1
    rest = np.median(filled[first : last + 1], axis=0)
    for _ in range(4):  # the run may lie in the reach's slow start, beside the rest: re-centre
        while first > 0 and np.linalg.norm(filled[first - 1] - rest) <= band:
            first -= 1
        rest, before = np.median(filled[first : last + 1], axis=0), rest
        if np.linalg.norm(rest - before) < 1e-3 * band:
            break
    far = running_median(np.linalg.norm(filled - rest, axis=1))
    resting = np.flatnonzero(far[first:] <= band) + first
    left = int(resting[-1]) + 1 if len(resting) else first  # the first sample out of the band
    if left >= onset:
        return max(0, onset - pre)
    beyond = np.flatnonzero(far[left : onset + 1] > REST_CLEAR * band)
    clear = left + int(beyond[0]) if len(beyond) else onset
    ratio = (max(far[clear], band * 1.001) / band) ** (1 / 3) - 1
    began = left - (clear - left) / ratio
    return int(min(max(0, round(began) - pre), max(0, onset - pre)))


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
        rest_lookback: float = 0.0,
        rate_hz: float = 30.0,
    ) -> None:
        if debounce_samples < 1:
            raise ValueError(f"debounce_samples must be >= 1, got {debounce_samples}")
        if pre_samples < 0 or post_samples < 0:
            raise ValueError(f"pre/post samples must be >= 0, got {pre_samples}, {post_samples}")
        if rest_lookback < 0:
            raise ValueError(f"rest_lookback must be >= 0 s, got {rest_lookback}")
        self.start_area = start_area
        self.goal_area = goal_area
        self.debounce = debounce_samples
        self.pre = pre_samples
        self.post = post_samples
        self.lookback = float(rest_lookback)
        self._rate = float(rate_hz)
        self.reset()

    @classmethod
    def from_config(cls, workcell, cfg, rate_hz: float = 30.0) -> OnsetDetector:
        """Build from a :class:`~hrc_viz.workcell.Workcell` and an :class:`~hrc_viz.config.OnsetConfig`,
        for hand samples at ``rate_hz``."""
        return cls(
            workcell.start_area,
            workcell.goal_area,
            cfg.debounce_samples,
            cfg.pre_samples,
            cfg.post_samples,
            cfg.rest_lookback,
            rate_hz,
        )

    @property
    def rate_hz(self) -> float:
        """The hand samples' rate (Hz): what ``rest_lookback`` and :data:`REST_S` are counted in."""
        return self._rate

    @rate_hz.setter
    def rate_hz(self, rate: float) -> None:
        if not rate > 0:
            raise ValueError(f"rate_hz must be > 0, got {rate}")
        self._rate = float(rate)
        if self._history.maxlen != self._history_length():
            self._history = deque(self._history, maxlen=self._history_length())

    def _history_length(self) -> int:
        """Enough samples to hand over those before a (debounced) onset, back to the last rest."""
        return max(self.pre, round(self.lookback * self._rate)) + self.debounce + 1

    def reset(self) -> None:
        """Forget everything: the next sample has index 0 and the detector waits for the start area."""
        self.phase = Phase.WAITING
        self.index = -1
        self._enter_start = _Debounce(self.debounce)
        self._leave_start = _Debounce(self.debounce)
        self._enter_goal = _Debounce(self.debounce)
        self._segment_start = -1
        self._segment_end = -1
        self._history: deque[tuple[int, np.ndarray]] = deque(maxlen=self._history_length())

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
                self._segment_start = self._start_of(onset)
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

    def _start_of(self, onset: int) -> int:
        """The first sample of the segment whose onset is sample ``onset`` (module docstring)."""
        paper = max(0, onset - self.pre)
        if self.lookback == 0:
            return paper
        back = round(self.lookback * self._rate)
        seen = [(j, p) for j, p in self._history if j >= onset - back]
        first = seen[0][0]
        run = max(REST_SAMPLES, round(REST_S * self._rate))
        found = rest_start(np.array([p for _, p in seen]), onset - first, self.pre, run)
        return paper if found is None else first + found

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
