"""The queue of targets sent ahead of a Franka (``hrc_viz.robot.target_queue``) on a clock of the test's own.

Each test drives the queue as ``FrankyRobot`` does: the loop queues one
target a millisecond, ``lead`` ahead of the robot's clock; the watchdog plays
the queue every half millisecond; ``send`` records what the tracker got.
"""

from __future__ import annotations

import numpy as np
import pytest

from hrc_viz.robot.target_queue import TargetQueue

DT = 1e-3  # s, one control period
LEAD, HOLD_AFTER = 0.05, 0.01
STEP = np.array([1.0, 0, 0, 0, 0, 0, 0]) * 1e-3  # rad a target at k_tau 1 moves joint 1


class Cell:
    """A queue, the tracker's record, the robot's clock and the loop's joint position."""

    def __init__(self, velocity_limit: np.ndarray | None = None) -> None:
        self.sent: list[tuple[float, np.ndarray, np.ndarray]] = []  # (time, q, dq)
        self.now = 0.0
        self.q = np.zeros(7)
        self.queue = TargetQueue(
            self.send, self.q, np.zeros(3), 0.0, LEAD, HOLD_AFTER, velocity_limit
        )

    def send(self, q: np.ndarray, dq: np.ndarray) -> None:
        self.sent.append((self.now, q.copy(), dq.copy()))

    def run(self, seconds: float) -> None:
        """The robot's clock on by ``seconds``, the watchdog playing every 0.5 ms."""
        for _ in range(int(round(seconds / 5e-4))):
            self.now += 5e-4
            self.queue.play(self.now)

    def loop(self, seconds: float, k_tau: float | None = None, drift: float = 0.0) -> None:
        """The loop for ``seconds`` of the robot's clock: a target a ms at the k_tau now (its DMP
        moves k_tau times as far, joint 7 ``drift`` rad/s whatever k_tau), and as the robot
        does, no further ahead than ``lead``."""
        end = self.now + seconds
        while self.now < end - 1e-12:
            if k_tau is not None:
                self.queue.set_speed(self.now, k_tau)
            step = STEP * self.queue.k
            step[6] = drift * DT
            self.q = self.q + step
            self.queue.enqueue(self.now, self.q, step / DT, np.zeros(3), DT)
            while self.queue.due - LEAD > self.now + 1e-9:
                self.run(5e-4)

    def speeds(self, since: float) -> list[float]:
        """Joint 1's velocity of each target sent since ``since``."""
        return [float(dq[0]) for t, _, dq in self.sent if t >= since - 1e-12]


def test_at_full_speed_each_target_is_sent_at_its_time_lead_s_after_it_was_queued():
    cell = Cell()
    cell.loop(0.2)
    moving = [(t, q) for t, q, dq in cell.sent if dq[0] > 0]
    first_time, first_q = moving[0]
    assert first_time == pytest.approx(LEAD, abs=1e-3)  # queued at 0, sent lead later
    assert first_q[0] == pytest.approx(STEP[0])
    # one a ms after, at the velocity it was made with, lead behind the loop
    assert len(moving) == pytest.approx((0.2 - LEAD) / DT, abs=2)
    assert set(np.round(cell.speeds(LEAD), 9)) == {1.0}
    assert len(cell.queue) == pytest.approx(LEAD / DT, abs=1)
    assert cell.queue.lag == pytest.approx(0.0, abs=1e-9)


def test_a_slow_down_slows_the_targets_already_queued_at_once():
    """k_tau 1 -> 0.25: the target at the tracker is sent again at a quarter of its velocity in
    the same call, and the targets queued at full speed pass at a quarter of their pace.  Played
    at the pace they were made at, they would go on at full speed for lead (50 ms) more."""
    cell = Cell()
    cell.loop(0.2)
    slowed = cell.now
    cell.queue.set_speed(slowed, 0.25)
    assert cell.sent[-1][0] == slowed and cell.sent[-1][2][0] == pytest.approx(0.25)
    cell.loop(0.1, k_tau=0.25)
    after = [(t, dq[0]) for t, _, dq in cell.sent if t >= slowed]
    assert max(v for _, v in after) == pytest.approx(0.25)  # nothing faster since
    # the queued targets (made at 1) pass one in 4 ms: 25 in the 0.1 s, all still queued ahead
    reached = [t for t, _ in after[1:]]
    assert np.diff(reached) == pytest.approx(np.full(len(reached) - 1, 4 * DT), abs=6e-4)
    assert cell.queue.lag == pytest.approx(0.075, abs=1e-3)  # 0.1 s played as 25 ms of schedule


def test_at_k_tau_0_the_arm_stands_on_the_target_it_is_at_and_is_not_held():
    cell = Cell()
    cell.loop(0.2)
    cell.queue.set_speed(cell.now, 0.0)
    stood_at = cell.sent[-1][1].copy()
    assert cell.sent[-1][2][0] == 0.0 and not cell.queue.moving
    cell.loop(2.0, k_tau=0.0)  # the supervisor holds (its DMP does not move at 0)
    assert cell.sent[-1][1] == pytest.approx(stood_at) and cell.sent[-1][2][0] == 0.0
    assert not cell.queue.late(cell.now)  # not moving: nothing to hold
    # 2 s of targets at rest are one queued target, not 2000
    assert len(cell.queue) <= LEAD / DT + 2


def test_after_a_stop_the_queue_is_on_its_schedule_again_within_lead():
    """2 s at k_tau 0, then 1: the targets queued at full speed before the stop go on at full
    speed, the 2 s at rest pass at once, and the arm moves on the targets queued since within
    lead of the restart, not 2 s later; never played ahead of the schedule."""
    cell = Cell()
    cell.loop(0.2)
    cell.loop(2.0, k_tau=0.0)
    restart = cell.now
    cell.loop(0.2, k_tau=1.0)
    lagged = cell.queue.lag
    assert lagged == pytest.approx(0.0, abs=1e-9), lagged
    speeds = cell.speeds(restart)
    assert max(speeds) == pytest.approx(1.0)  # at k_tau 1, as made
    # the targets made after the restart were reached from lead on
    made_after = cell.q[0] - 0.2 / DT * STEP[0]
    reached = [t for t, q, _ in cell.sent if t >= restart and q[0] > made_after + 1e-12]
    assert reached and reached[0] - restart <= LEAD + 2e-3, reached[:1]


def test_after_a_slow_down_the_queue_catches_up_at_the_speed_now_and_no_faster():
    """0.2 s at k_tau 0.5 leaves the queue 50 ms behind its schedule; back at 1, the targets
    made at 0.5 pass at twice their pace (the DMP's path at k_tau 1) until it is on time, then
    at their own: never faster than k_tau now allows, never ahead of the schedule."""
    cell = Cell()
    cell.loop(0.2)
    cell.loop(0.2, k_tau=0.5)
    assert cell.queue.lag == pytest.approx(LEAD, abs=2e-3)
    back = cell.now
    cell.loop(0.3, k_tau=1.0)
    assert cell.queue.lag == pytest.approx(0.0, abs=1e-9)
    speeds = cell.speeds(back)
    assert max(speeds) <= 1.0 + 1e-9  # the speed k_tau 1 gives, at most
    assert len(cell.queue) == pytest.approx(LEAD / DT, abs=1)  # lead s queued again


def test_catching_up_no_joint_goes_faster_than_its_catch_up_share_of_its_limit():
    """At k_tau 0.001 for 1 s, joint 7 drifts at 0.05 rad/s whatever k_tau (as an IK's pull
    towards its rest pose at its own pace would), and the queue lags 1 s behind its schedule.
    Back at 1, the targets made at 0.001 would be played 1000 times their pace, joint 7 at
    50 rad/s: catching up, no joint is sent faster than 0.8 of its limit (2.62 rad/s here).
    The time that takes (1 s at 42 times its pace) is not made up: the queue stays 24 ms
    behind its schedule.  (FrankyRobot runs its IK at k_tau, so that it makes no such drift.)
    Without the joints' limits given, 50 rad/s is sent (checked)."""
    limit = np.full(7, 2.62)
    for limits in (limit, None):
        cell = Cell(limits)
        cell.loop(0.2)
        cell.loop(1.0, k_tau=0.001, drift=0.05)
        assert cell.queue.lag > 0.9
        back = cell.now
        cell.loop(0.2, k_tau=1.0, drift=0.05)
        fastest = max(float(np.max(np.abs(dq) / limit)) for t, _, dq in cell.sent if t >= back)
        if limits is None:
            assert fastest > 10.0, fastest  # 1000 x 0.05 rad/s
            continue
        assert fastest <= 0.8 + 1e-9, fastest
        assert cell.queue.lag == pytest.approx(1.0 * 0.05 / 2.62 / 0.8, abs=2e-3), cell.queue.lag


def test_at_k_tau_0_a_target_that_moves_is_not_played_whatever_k_tau_it_was_made_at():
    cell = Cell()
    cell.loop(0.2)
    cell.queue.set_speed(cell.now, 0.0)
    stood_at = cell.sent[-1][1].copy()
    cell.loop(0.5, drift=0.05)  # commands at k_tau 0 that move (not the supervisor's)
    assert cell.sent[-1][1] == pytest.approx(stood_at) and cell.sent[-1][2][6] == 0.0


def test_a_late_loop_with_the_arm_moving_is_late_after_hold_after_and_catches_up_before():
    cell = Cell()
    cell.loop(0.2)
    cell.run(LEAD + 0.005)  # the loop away: its queue played to the end, 5 ms since
    assert cell.queue.moving and not cell.queue.late(cell.now)
    last_q = cell.sent[-1][1][0]
    cell.loop(0.05)  # back within hold_after: the targets due by now are passed over
    assert cell.sent[-1][1][0] > last_q + 4 * STEP[0]
    cell.run(LEAD + HOLD_AFTER + 1e-3)
    assert cell.queue.late(cell.now)
    cell.queue.hold(cell.now)
    assert cell.sent[-1][2][0] == 0.0 and not cell.queue.moving and len(cell.queue) == 0
    held = cell.now
    cell.loop(0.1)  # from rest: lead s ahead again
    moving = [t for t, _, dq in cell.sent if t > held and dq[0] > 0]
    assert moving[0] - held == pytest.approx(LEAD, abs=1.5e-3)


def test_a_k_tau_outside_0_to_1_is_refused():
    cell = Cell()
    for bad in (-0.1, 1.5, float("nan")):
        with pytest.raises(ValueError, match="k_tau must lie in 0..1"):
            cell.queue.set_speed(0.0, bad)
