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
