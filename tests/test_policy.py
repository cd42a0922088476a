"""Slot policy (paper's rule, ties, no free slot) and occupancy (placing, conflicts, new casting model)."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_viz.config import default_config
from hrc_viz.policy import Occupant, SlotOccupancy, choose_robot_goal
from hrc_viz.workcell import Workcell


@pytest.fixture
def cell() -> Workcell:
    return Workcell.from_config(default_config().workcell)


def occupancy(*filled: int) -> SlotOccupancy:
    occ = SlotOccupancy(4)
    for s in filled:
        occ.slots[s] = Occupant.HUMAN
    return occ


# Slots are 0-based here; the paper's slot k is index k - 1.


def test_paper_example_robot_at_2_human_at_1_goes_to_4(cell):
    assert choose_robot_goal(1, 0, occupancy(), cell) == 3


def test_same_slot_switches_to_farthest(cell):
    assert choose_robot_goal(2, 2, occupancy(), cell) == 0


def test_far_prediction_keeps_the_goal(cell):
    assert choose_robot_goal(0, 3, occupancy(), cell) == 0
    assert choose_robot_goal(0, 2, occupancy(), cell) == 0  # two apart: not adjacent


def test_farthest_free_slot_skips_occupied_ones(cell):
    assert choose_robot_goal(1, 0, occupancy(3), cell) == 2


def test_tie_keeps_current_goal_if_among_the_best(cell):
    # Human predicted at slot index 1 with only its neighbours 0 and 2 free: equal distances.
    occ = occupancy(3)
    assert choose_robot_goal(2, 1, occ, cell) == 2
    assert choose_robot_goal(0, 1, occ, cell) == 0


def test_tie_without_current_goal_takes_the_lowest_index(cell):
    occ = occupancy(3)
    assert choose_robot_goal(None, 1, occ, cell) == 0


def test_occupied_goal_is_replaced(cell):
    assert choose_robot_goal(0, None, occupancy(0), cell) == 1
    assert choose_robot_goal(0, 3, occupancy(0), cell) == 1  # farthest from 3 among {1, 2}


def test_no_free_slot_besides_the_humans_means_wait(cell):
    assert choose_robot_goal(1, 2, occupancy(0, 1, 3), cell) is None
    assert choose_robot_goal(None, None, occupancy(0, 1, 2, 3), cell) is None


def test_start_without_prediction_takes_lowest_free(cell):
    assert choose_robot_goal(None, None, occupancy(0), cell) == 1


def test_farthest_is_by_position_not_index(cell):
    # Move slot 4 right next to slot 1: then slot 3 is the farthest from slot 1.
    positions = cell.slot_positions.copy()
    positions[3] = positions[0] + np.array([0.0, 0.02, 0.0])
    moved = Workcell(**{**cell.__dict__, "slot_positions": positions})
    assert choose_robot_goal(1, 0, occupancy(), moved) == 2


def test_occupancy_place_conflict_and_new_model():
    occ = SlotOccupancy(4)
    assert occ.place(0, Occupant.HUMAN) is False
    with pytest.raises(ValueError, match="slot 0 already holds a part placed by human"):
        occ.place(0, Occupant.ROBOT)
    assert occ.place(1, Occupant.ROBOT) is False
    assert occ.place(2, Occupant.ROBOT) is False
    assert occ.free_slots() == [3]
    assert occ.place(3, Occupant.HUMAN) is True  # the model is full: a new one arrives
    assert occ.free_slots() == [0, 1, 2, 3]
    assert occ.models_completed == 1


def test_occupancy_bad_input():
    occ = SlotOccupancy(4)
    with pytest.raises(ValueError, match="out of range 0..3"):
        occ.place(4, Occupant.HUMAN)
    with pytest.raises(ValueError, match="HUMAN or Occupant.ROBOT"):
        occ.place(0, Occupant.FREE)


# ---------------------------------------------------------------------- the policies behind one interface


def situation(cell, goal, human, occ, p=None):
    from hrc_viz.policy import Situation

    return Situation(goal, human, None if p is None else np.asarray(p, float), occ, cell)


def test_every_policy_is_named_in_the_config_and_made_by_name():
    import typing

    from hrc_viz.config import PolicyName
    from hrc_viz.policy import POLICIES, make_policy

    assert set(typing.get_args(PolicyName)) == set(POLICIES)
    for name in POLICIES:
        assert make_policy(name).name == name
    with pytest.raises(ValueError, match="unknown slot policy 'yield'; choose from paper"):
        make_policy("yield")


def test_paper_policy_is_the_papers_rule(cell):
    from hrc_viz.policy import PaperPolicy

    policy = PaperPolicy()
    assert policy.choose(situation(cell, 1, 0, occupancy())) == 3
    assert policy.choose(situation(cell, 1, 2, occupancy(0, 1, 3))) is None  # retreats


ADJACENT = 0.08  # m: with the 7 cm slot spacing, a separation that also rules out the neighbours


def test_time_policy_keeps_a_safe_goal_else_the_nearest_safe_slot_and_hovers_not_retreats(cell):
    from hrc_viz.policy import TimeAwarePolicy

    policy = TimeAwarePolicy(separation=ADJACENT)
    assert policy.choose(situation(cell, 3, 0, occupancy())) == 3  # two away from the worker: kept
    # robot heading for slot 3 (index 2), worker predicted at slot 2 (index 1): 0, 1, 2 are too close
    assert policy.choose(situation(cell, 2, 1, occupancy())) == 3
    # worker at slot 1 (index 0): 2 (index 1) is adjacent, so the nearest safe slot to index 1 is 2
    assert policy.choose(situation(cell, 1, 0, occupancy())) == 2
    # only the worker's slot is free: wait above the filled slot farthest from it, never retreat
    assert policy.choose(situation(cell, 1, 2, occupancy(0, 1, 3))) == 0
    assert policy.choose(situation(cell, None, None, occupancy(1))) == 0  # start: lowest free
    # the default separation rules out the worker's own slot only: a neighbour's goal is kept
    own_only = TimeAwarePolicy()
    assert own_only.choose(situation(cell, 1, 0, occupancy())) == 1
    assert own_only.choose(situation(cell, 1, 1, occupancy())) in (0, 2)  # a nearest other slot


def test_confidence_policy_uses_the_whole_distribution(cell):
    from hrc_viz.policy import ConfidencePolicy

    policy = ConfidencePolicy(separation=ADJACENT, max_risk=0.5, commit=0.6)
    # p split between slots 1 and 2 (indices 0, 1): the risk is high for indices 0..2, low for 3
    split = [0.45, 0.45, 0.05, 0.05]
    risks = policy.risks(situation(cell, 0, None, occupancy(), split))
    np.testing.assert_allclose(risks, [0.9, 0.95, 0.55, 0.1])
    # unsure (max p < commit): the current goal stays, even a risky one (no switch on a coin toss)
    assert policy.choose(situation(cell, 0, None, occupancy(), split)) == 0
    # sure of slot 2 (index 1): the goal at index 0 is adjacent, so it moves to the least risky slot
    sure = [0.05, 0.9, 0.03, 0.02]
    assert policy.choose(situation(cell, 0, 1, occupancy(), sure)) == 3
    # what argmax alone cannot see: the same argmax with the rest of p on slot 4 keeps index 2 out
    lean = [0.0, 0.62, 0.0, 0.38]
    r = policy.risks(situation(cell, 0, 1, occupancy(), lean))
    assert r[3] < 0.5 and r[2] == pytest.approx(1.0)
    assert policy.choose(situation(cell, 0, 1, occupancy(), lean)) == 3
    # no slot of acceptable risk free: hover above the least risky filled slot
    assert policy.choose(situation(cell, 2, 1, occupancy(3), sure)) == 3
    # with the default separation only p of the slot itself counts
    own_only = ConfidencePolicy()
    np.testing.assert_allclose(own_only.risks(situation(cell, 0, None, occupancy(), split)), split)


def test_confidence_policy_holds_off_placing_where_an_undecided_worker_may_be_heading(cell):
    from hrc_viz.policy import ConfidencePolicy, TimeAwarePolicy

    policy = ConfidencePolicy(place_risk=0.2)
    undecided = [0.3, 0.3, 0.2, 0.2]  # the robot arrived above slot 1 (index 0)
    assert not policy.may_place(situation(cell, 0, None, occupancy(), undecided))
    assert policy.may_place(situation(cell, 0, None, occupancy(), [0.05, 0.05, 0.45, 0.45]))
    assert policy.may_place(situation(cell, 0, None, occupancy()))  # no motion, no p: place
    assert TimeAwarePolicy().may_place(situation(cell, 0, None, occupancy(), undecided))


def test_worker_habits_learn_an_order_and_keep_every_free_slot_possible():
    from hrc_viz.supervisor.placements import WorkerHabits

    habits = WorkerHabits(4, pseudo_count=0.5)
    np.testing.assert_allclose(habits.next_slot([0, 1, 2, 3]), 0.25)  # nothing seen: flat
    for slot in [2, 0, 3, 1] * 3:  # the worker's own order, three times over, all slots free
        habits.observe(slot)
    p = habits.next_slot([0, 1, 2, 3])  # last placed: 1, so next is 2
    assert int(np.argmax(p)) == 2 and p[2] > 0.8 and p.min() > 0
    assert p.sum() == pytest.approx(1.0)
    p = habits.next_slot([0, 3])  # 2 taken: only free slots, normalised
    assert p[1] == p[2] == 0.0 and p.sum() == pytest.approx(1.0)
    assert habits.next_slot([]).sum() == 0.0
    with pytest.raises(ValueError, match="pseudo_count must be > 0"):
        WorkerHabits(4, pseudo_count=0.0)


def test_worker_habits_do_not_read_a_skipped_taken_slot_as_a_preference():
    """Order 0, 1, 2, 3, but the robot keeps taking slot 2 (index 1) first: the worker goes 0 -> 2."""
    from hrc_viz.supervisor.placements import WorkerHabits

    habits = WorkerHabits(4)
    for _ in range(5):
        habits.observe(0, [0, 2, 3])  # index 1 filled by the robot
        habits.observe(2, [2, 3])
        habits.observe(3, [3])
    habits.observe(0, [0, 1, 2, 3])
    p = habits.next_slot([1, 2, 3])
    # nothing says whether the worker takes index 1 or 2 first after 0 (1 was never free there), so
    # 1 stays likely; counting transitions 0 -> 2 would make it 11 times less likely than 2 ...
    assert p[1] > 0.5 * p[2]
    # ... but 2 before 3 was seen every time
    assert p[2] > 3 * p[3]


def anticipating_situation(cell, goal, occ, p=None, prior=None, human=None, soon=None):
    from hrc_viz.policy import Situation

    return Situation(
        goal,
        human,
        None if p is None else np.asarray(p, float),
        occ,
        cell,
        habits=None if prior is None and soon is None else FixedHabits(prior, soon),
    )


class FixedHabits:
    """A worker's habits as given: the next-slot prior (``next_slot``) and how soon the worker reaches
    each slot (``soonness``; without one given, the reach under way is the soonest)."""

    def __init__(self, prior, soon):
        self.prior = None if prior is None else np.asarray(prior, float)
        self.soon = None if soon is None else np.asarray(soon, float)
        self.first = []

    def next_slot(self, free):
        return np.full(4, 0.25) if self.prior is None else self.prior

    def soonness(self, free, first=None):
        self.first.append(first)
        rank = self.soon if self.soon is not None else (np.zeros(4) if first is None else first)
        return np.where(np.isin(np.arange(4), free), rank, 0.0)


def test_anticipate_policy_sets_off_away_from_where_the_worker_usually_goes_next(cell):
    from hrc_viz.policy import AnticipatingPolicy, ConfidencePolicy

    policy, plain = AnticipatingPolicy(), ConfidencePolicy()
    habit = [0.85, 0.05, 0.05, 0.05]  # the worker goes to slot 1 (index 0) next, most likely
    # at the pick pose, no motion under way: the fixed plan and confidence take the lowest free slot
    assert plain.choose(anticipating_situation(cell, None, occupancy(), prior=habit)) == 0
    soon = [3.0, 1.0, 1.5, 1.2]  # the worker will reach slot 1 (index 0) first
    assert (
        policy.choose(anticipating_situation(cell, None, occupancy(), prior=habit, soon=soon)) == 1
    )
    # on its way, the habit alone does not make it switch (a switch costs path; a reach will tell)
    assert policy.choose(anticipating_situation(cell, 0, occupancy(), prior=habit)) == 0
    # setting off: the free slot the worker is expected to reach last, never the worker's decided slot
    soon = [2.0, 1.0, 3.0, 4.0]  # WorkerHabits.soonness: the worker goes 4, 3, 1, then 2
    assert policy.choose(anticipating_situation(cell, None, occupancy(), soon=soon)) == 1
    assert policy.choose(anticipating_situation(cell, None, occupancy(1), soon=soon)) == 0
    s = anticipating_situation(cell, None, occupancy(1), None, None, 0, soon=soon)
    assert policy.choose(s) == 2  # slot 1 (index 0) is the worker's, decided
    assert list(s.habits.first[-1]) == [1.0, 0.0, 0.0, 0.0]  # ... and its reach is under way
    # a reach under way: its belief (motion x habit) is where the chain of later reaches starts
    prior, p = [0.25] * 4, [0.1, 0.6, 0.2, 0.1]
    s = anticipating_situation(cell, None, occupancy(), p, prior, soon=soon)
    policy.choose(s)
    np.testing.assert_allclose(s.habits.first[-1], p)
    # a flat prior (a worker without habits) is confidence's rule
    flat = [0.25] * 4
    for goal in (None, 0, 2):
        for p in (None, [0.1, 0.7, 0.1, 0.1], [0.4, 0.4, 0.1, 0.1]):
            s = anticipating_situation(cell, goal, occupancy(), p, flat)
            assert policy.choose(s) == plain.choose(s), (goal, p)


def test_anticipate_policy_is_bayes_rule_over_the_motion_and_the_habit(cell):
    from hrc_viz.policy import AnticipatingPolicy

    policy = AnticipatingPolicy()
    p, prior = [0.4, 0.4, 0.1, 0.1], [0.1, 0.7, 0.1, 0.1]
    s = anticipating_situation(cell, 3, occupancy(), p, prior)
    joint = np.array(p) * np.array(prior)
    np.testing.assert_allclose(policy.belief(s), joint / joint.sum())
    # the motion undecided between slots 1 and 2, the habit says 2: goal 2 is left, goal 1 kept
    assert policy.choose(anticipating_situation(cell, 1, occupancy(), p, prior)) != 1
    assert policy.choose(anticipating_situation(cell, 0, occupancy(), p, prior)) == 0
    # a motion towards a slot the habit rules out (not free any more): the motion is trusted
    s = anticipating_situation(cell, 2, occupancy(), [1.0, 0.0, 0.0, 0.0], [0.0, 0.5, 0.0, 0.5])
    np.testing.assert_allclose(policy.belief(s), [1.0, 0.0, 0.0, 0.0])
    # no motion but a decided worker's slot (no model): the slot, as confidence does
    s = anticipating_situation(cell, 1, occupancy(), None, prior, human=1)
    assert policy.belief(s) is None and policy.risks(s)[1] == 1.0


def test_the_worker_placements_feed_the_habits_and_the_robot_s_situation(cell):
    from hrc_viz.config import default_config
    from hrc_viz.robot import taught_motions
    from hrc_viz.supervisor.events import EventLog
    from hrc_viz.supervisor.metrics import Metrics
    from hrc_viz.supervisor.placements import Placements
    from hrc_viz.supervisor.robot_cycle import RobotCycle

    placements = Placements(cell, EventLog(), Metrics())
    outside = cell.start_area.center
    for slot in (2, 0, 3, 1, 2, 0, 3):  # a worker with an order of their own
        placements.worker_arrived()
        placements.follow_hand(cell.slot_positions[slot] + np.array([0.0, 0.0, 0.03]))
        assert placements.follow_hand(outside)
    assert placements.habits.last == 3 and placements.habits.observed == 7
    cfg = default_config()
    cycle = RobotCycle(
        taught_motions(cfg, cell), cfg.supervisor, placements, EventLog(), Metrics(), None, None
    )
    situation = cycle._situation(None, None, None)
    # slot 3 (index 3) filled last, then 1 (index 1) is the habit; slots 2, 0, 3 of this model are full
    assert placements.occupancy.free_slots() == [1]
    np.testing.assert_allclose(situation.habits.next_slot([1]), [0.0, 1.0, 0.0, 0.0])


def test_worker_habits_rank_the_free_slots_by_how_soon_the_worker_reaches_them():
    from hrc_viz.supervisor.placements import WorkerHabits

    habits = WorkerHabits(4, pseudo_count=0.1)
    for slot in [2, 0, 3, 1] * 4:
        habits.observe(slot)
    free = [0, 1, 2, 3]
    np.testing.assert_allclose(habits.within(free, 1), habits.next_slot(free))
    two = habits.within(free, 2)
    assert two[2] > 0.9 and two[0] > 0.9 and two[3] < 0.1 and two[1] < 0.1
    assert habits.within(free, 4) == pytest.approx(np.ones(4))  # four reaches fill four slots
    soon = habits.soonness(free)
    assert sorted(free, key=lambda k: -soon[k]) == [2, 0, 3, 1]  # the order, from the last slot on
    # slot 0 taken: 2 first; then 3 or 1 alike, as a first-order model never saw 2 -> 3 (the worker
    # skipping a taken slot)
    soon = habits.soonness([1, 2, 3])
    assert soon[0] == 0.0 and soon[2] > soon[1] + 0.8 and abs(soon[1] - soon[3]) < 0.1
