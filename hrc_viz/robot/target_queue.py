"""The targets a robot with its own clock is sent ahead of it, played at the supervisor's speed now.

:class:`TargetQueue` is the queue of :class:`~hrc_viz.robot.franky.FrankyRobot`
(``robot.franky.lead``), kept apart from franky so that its timing can be
tested on a clock of the test's own:

* **A schedule.**  Each target is due one control period after the one
  before; the loop queues them up to ``lead`` s of robot time ahead.  A loop
  that comes back with the queue played to its end and the arm at rest
  queues ``lead`` s ahead again; one that comes back late while the arm
  still moves has its targets due by now passed over, so the arm catches up
  with them along the path.
* **Played at k_tau now.**  Each target keeps the supervisor's k_tau it was
  made at.  :meth:`TargetQueue.set_speed` gives the k_tau now, and a target
  made at ``k`` is played at ``k_tau / k`` times the pace of its schedule,
  its joint velocity scaled so: the DMP's path at k_tau.  A hand that comes
  near therefore slows the arm on the targets already queued at once, not
  ``lead`` s later; at k_tau 0 the arm stands where it is.  The queue is
  never played ahead of its schedule: where it lags it (after a slow-down),
  a target made at a lower k_tau than now passes faster until it is on time
  again, so the queue stays ``lead`` s long.  A target at rest has nothing
  to slow: where the queue lags, it passes at once.  Catching up, no joint
  is sent faster than ``catch_up_share`` of its speed limit (where the
  limits are given): a joint motion not made at the target's k_tau (an IK
  that pulls towards its rest pose at its own pace) would otherwise be
  played up to :data:`RATE_MAX` times too fast.  The time that takes is
  not made up: the queue stays that much behind its schedule.
* **Dry.**  ``late(now)`` says that the queue was played to its end
  ``hold_after`` s ago with the arm moving: the robot should hold it.

The caller holds a lock around every call; ``send(q, dq)`` gives the
tracker a target (franky's errors are the caller's).
"""

from __future__ import annotations

import collections
import math
from collections.abc import Callable
from typing import NamedTuple

import numpy as np

CLOCK_TICK = 1e-3  # s: the robot's clock counts in ms
RATE_MAX = 1e3  # the fastest a moving target is played, as a share of its schedule's pace
CATCH_UP_SHARE = 0.8  # of a joint's speed limit: the fastest a lagging queue is played to catch up
STILL = 1e-9  # rad: a target that moves no joint further than this is at rest (queued ones merge)


def is_still(speeds: np.ndarray, length: float) -> bool:
    """Whether a target at joint speeds ``speeds`` (rad/s, magnitudes) moves no joint further
    than :data:`STILL` over its ``length`` s."""
    return float(speeds.max()) * length <= STILL


class Target(NamedTuple):
    """A queued target: joints rad and their velocity rad/s, its TCP position m, when it is due and
    how long it lasts (s of robot time on the schedule), the k_tau it was made at, whether it
    moves no joint (:func:`is_still`), and its fastest joint's share of its speed limit (0
    where no limits are given)."""

    q: np.ndarray
    dq: np.ndarray
    position: np.ndarray
    due: float
    length: float
    k_tau: float
    still: bool
    pace: float = 0.0


class TargetQueue:
    """Targets queued ahead of the robot's clock and played at the k_tau now (module docstring)."""

    def __init__(
        self,
        send: Callable[[np.ndarray, np.ndarray], None],
        q: np.ndarray,
        position: np.ndarray,
        now: float,
        lead: float,
        hold_after: float,
        velocity_limit: np.ndarray | None = None,
        catch_up_share: float = CATCH_UP_SHARE,
    ) -> None:
        self.send = send
        self.lead, self.hold_after = lead, hold_after
        self.velocity_limit = None if velocity_limit is None else np.asarray(velocity_limit, float)
        self.catch_up_share = catch_up_share
        self.k = 1.0  # the supervisor's k_tau now
        self.due = now  # the robot's time at which the next target queued is due
        self.sent_q = np.asarray(q, float)  # the target at the tracker, and its TCP position
        self.sent_position = np.asarray(position, float)
        self.moving = False  # whether it was sent with a velocity
        self._queue: collections.deque[Target] = collections.deque()
        self._playing = Target(self.sent_q, np.zeros(7), self.sent_position, now, 0.0, 1.0, True)
        self._played = now  # the time on the schedule the queue is played to
        self._played_at = now  # the robot's time it was played at
        self._dry_at: float | None = now  # the robot's time it was played to its end
        self._rate = 1.0  # the pace the target at the tracker was sent at

    def __len__(self) -> int:
        """Targets queued and not yet reached."""
        return len(self._queue)

    @property
    def lag(self) -> float:
        """s by which the queue is played behind its schedule (after a slow-down)."""
        return max(0.0, self._played_at - self._played)

    def set_speed(self, now: float, k_tau: float) -> None:
        """The supervisor's k_tau from ``now`` on, for the targets queued and those to come."""
        if not 0.0 <= k_tau <= 1.0:  # (NaN too)
            raise ValueError(f"k_tau must lie in 0..1, got {k_tau!r}")
        self.play(now)  # up to now at the speed it had
        self.k = float(k_tau)
        self.play(now)  # the target at the tracker sent at the new one

    def late(self, now: float) -> bool:
        """Whether the arm moves on a queue played to its end ``hold_after`` s ago or more."""
        return self.moving and self._dry_at is not None and now - self._dry_at >= self.hold_after

    def enqueue(
        self, now: float, q: np.ndarray, dq: np.ndarray, position: np.ndarray, length: float
    ) -> None:
        """Queue a target for ``length`` s, due after the one before; with the queue played to its
        end and the arm at rest, ``lead`` s ahead.  A target due now is sent at once."""
        self.play(now)
        if self._dry_at is not None and not self.moving:
            self.due = now + self.lead
        speeds = np.abs(dq)  # (once: each command, 1 kHz)
        pace = 0.0 if self.velocity_limit is None else float(np.max(speeds / self.velocity_limit))
        target = Target(q, dq, position, self.due, length, self.k, is_still(speeds, length), pace)
        self.due += length
        last = self._queue[-1] if self._queue else None
        if last is not None and target.still and last.still:
            # at rest after one at rest (a stop, a wait): one target, not one a ms
            self._queue[-1] = last._replace(length=last.length + length)
        else:
            self._queue.append(target)
        self.play(now)

    def hold(self, now: float) -> None:
        """Hold the target at the tracker at rest: the targets still queued are dropped (queued
        before the hold, they would start the arm again from rest at full speed)."""
        self.send(self.sent_q, np.zeros(7))
        self._queue.clear()
        self._playing = Target(self.sent_q, np.zeros(7), self.sent_position, now, 0.0, self.k, True)
        self._played = self._played_at = self._dry_at = now
        self._rate = 1.0
        self.moving = False

    def clear(self) -> None:
        """Drop the targets not yet reached (the robot stops)."""
        self._queue.clear()

    def _rate_of(self, target: Target) -> float:
        """The pace ``target`` is played at, as a share of its schedule's, at the k_tau now (one at
        rest, where the queue lags, passes at once)."""
        if target.still:
            return math.inf
        if self.k <= 0.0:  # nothing that moves is played at k_tau 0
            return 0.0
        rate = RATE_MAX if target.k_tau <= 0.0 else min(self.k / target.k_tau, RATE_MAX)
        if rate > 1.0 and target.pace > 0.0:  # catching up: within the joints' limits
            rate = min(rate, max(1.0, self.catch_up_share / target.pace))
        return rate

    def play(self, now: float) -> None:
        """Play the queue up to the robot's time ``now``: the tracker gets the last target reached,
        from where the queue is along it, at its velocity at the pace it is played at; targets
        passed over (a late loop's, or ones at rest where the queue lags) are not sent."""
        left = now - self._played_at  # s of the robot's time to play
        self._played_at = max(self._played_at, now)
        target, changed = self._playing, False
        while True:
            while self._queue and self._queue[0].due <= self._played + CLOCK_TICK / 2:
                target, changed, self._dry_at = self._queue.popleft(), True, None
            rate = self._rate_of(target)
            if left <= 0.0 or rate <= 0.0:  # (at k_tau 0 the arm stands where it is on it)
                break
            end = target.due + target.length
            horizon = now  # never ahead of the schedule
            if self._queue:
                horizon = min(horizon, self._queue[0].due)
            elif self._dry_at is None and self._played < end:
                horizon = min(horizon, end)
            step = min(left * rate, horizon - self._played)
            if step <= 0.0:
                break
            self._played += step
            left -= step / rate
            if not self._queue and self._dry_at is None and self._played >= end:
                self._dry_at = now - left
        self._playing = target
        rate = self._rate_of(target)
        if rate > 1.0 and (target.still or self._played >= now - CLOCK_TICK / 2):
            rate = 1.0  # on schedule: at the pace it was made at
        if changed or rate != self._rate:
            along = float(np.clip(self._played - target.due, 0.0, target.length))
            q, dq = target.q + target.dq * along, target.dq * rate
            self.send(q, dq)
            self.sent_q, self.sent_position, self._rate = q, target.position, rate
            self.moving = bool(np.any(dq))
