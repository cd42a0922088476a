"""The lost-tracking fail-safe: the last seen hand, and a cap on k_tau that falls when the hand is not seen.

A missing sample keeps the last seen position for the distance (a short
gap).  After ``slow_after`` s without the hand, k_tau is capped at
``safe_speed``; after ``stop_after`` s the robot stops (cap 0: the DMP is not
advanced).  When the hand is back the cap rises linearly to 1 over
``resume_time``, so the robot restarts smoothly; it falls at once.  Before
the hand is first seen it counts as missing since t = 0.
"""

from __future__ import annotations

import math
from collections import deque
from enum import Enum

import numpy as np

from hrc_viz.config import LostTrackingConfig
from hrc_viz.supervisor.events import EventKind, EventLog


class Tracking(Enum):
    OK = "ok"
    GAP = "gap"  # missing for less than slow_after: the last seen position stands in
    SLOW = "slow"
    STOP = "stop"


_EVENTS = {Tracking.SLOW: EventKind.TRACKING_SLOW, Tracking.STOP: EventKind.TRACKING_STOP}


class TrackingGuard:
    """Follows whether the hand is seen; ``cap`` bounds k_tau, ``hand`` is the last seen position (or ``None``)."""

    def __init__(self, lost: LostTrackingConfig, log: EventLog) -> None:
        self.lost = lost
        self.log = log
        self.state = Tracking.OK
        self.hand: np.ndarray | None = None
        self.cap = 1.0
        self.stops = 0  # times the robot was stopped for want of the hand
        self._last_seen_t: float | None = None
        self._lost_since = 0.0

    def missing_for(self, t: float) -> float:
        """Seconds since the hand was last seen at time ``t`` (since 0 if never)."""
        return t - self._last_seen_t if self._last_seen_t is not None else t

    def update(self, hand: np.ndarray | None, t: float, period: float) -> None:
        """The sample at ``t``: ``hand`` (3,) m if seen, ``None`` if not; ``period`` s until the next one."""
        lost = self.lost
        if hand is not None:
            self.hand = hand
            self._last_seen_t = t
            if self.state in (Tracking.SLOW, Tracking.STOP):
                self.log.add(EventKind.TRACKING_BACK, after=round(t - self._lost_since, 4))
            self.state = Tracking.OK
            rate = 1.0 / lost.resume_time if lost.resume_time > 0 else math.inf
            self.cap = min(1.0, self.cap + rate * period)
            return
        missing = self.missing_for(t)
        if self.state is Tracking.OK:
            self._lost_since = t
        if missing >= lost.stop_after:
            state = Tracking.STOP
        elif missing >= lost.slow_after:
            state = Tracking.SLOW
        else:
            state = Tracking.GAP
        if state is not self.state and state is not Tracking.GAP:
            self.log.add(_EVENTS[state], missing_for=round(missing, 4))
            self.stops += state is Tracking.STOP
        self.state = state
        cap = {Tracking.STOP: 0.0, Tracking.SLOW: lost.safe_speed}.get(state, 1.0)
        self.cap = min(self.cap, cap)


DROP_WINDOW_S = 2.0  # s of samples over which a live camera's dropped frames are counted
DROP_SHARE = 0.1  # of them dropped: logged (frames_dropped); back under half of it: frames_kept


class FrameDrops:
    """Counts the samples a live camera dropped while the tracker was busy, over the last
    :data:`DROP_WINDOW_S`, and of them those the camera did not make (``unmade``: it ran
    below its rate, as a long exposure makes it).

    A dropped frame is a sample not seen (the lost-tracking fail-safe counts it, and the
    clocks go on as the world's did); this says how often it happens.  Once
    :data:`DROP_SHARE` or more of a full window's samples were dropped, ``frames_dropped``
    is logged with the ``share`` (and ``unmade_share``, of the window's samples); once
    under half of that, ``frames_kept``.
    """

    def __init__(self, log: EventLog) -> None:
        self.log = log
        self.total = 0
        self.unmade = 0
        self.dropping = False
        self._window: deque[int] = deque()  # 0 read, 1 dropped, 2 not made by the camera

    @property
    def share(self) -> float:
        """The share of the last window's samples that were dropped (0 before any)."""
        return sum(k > 0 for k in self._window) / len(self._window) if self._window else 0.0

    @property
    def unmade_share(self) -> float:
        """The share of the last window's samples the camera did not make (0 before any)."""
        return sum(k == 2 for k in self._window) / len(self._window) if self._window else 0.0

    def update(self, dropped: bool, period: float, unmade: bool = False) -> None:
        if unmade and not dropped:
            raise ValueError("a sample the camera did not make is a dropped one: give dropped")
        n = max(1, int(round(DROP_WINDOW_S / period)))
        self._window.append(2 if unmade else int(bool(dropped)))
        while len(self._window) > n:
            self._window.popleft()
        self.total += bool(dropped)
        self.unmade += bool(unmade)
        if len(self._window) < n:
            return
        share = self.share
        if not self.dropping and share >= DROP_SHARE:
            self.dropping = True
            self.log.add(
                EventKind.FRAMES_DROPPED,
                share=round(share, 4),
                unmade_share=round(self.unmade_share, 4),
                hand_hz=round(1 / period, 4),
            )
        elif self.dropping and share < DROP_SHARE / 2:
            self.dropping = False
            self.log.add(EventKind.FRAMES_KEPT, share=round(share, 4), hand_hz=round(1 / period, 4))
