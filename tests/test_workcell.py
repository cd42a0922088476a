"""Workcell geometry from config: the layout of the paper's Figures 1 and 4."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_viz.config import default_config
from hrc_viz.workcell import Box, Workcell


@pytest.fixture
def cell() -> Workcell:
    return Workcell.from_config(default_config().workcell)


def test_start_is_bottom_left_of_the_slots_in_xy(cell):
    start = cell.start_area.center
    assert np.all(cell.slot_positions[:, 0] > start[0] + 0.2)
    assert np.all(cell.slot_positions[:, 1] > start[1] + 0.2)


def test_slots_are_close_together_compared_with_the_reach(cell):
    # Distinguishable only late: neighbours are a few cm apart, the reach is over half a metre.
    gaps = np.linalg.norm(np.diff(cell.slot_positions, axis=0), axis=1)
    reach = np.linalg.norm(cell.slot_positions.mean(axis=0) - cell.start_area.center)
    assert np.all(gaps < 0.1) and reach > 0.5


def test_every_slot_lies_in_the_goal_area_and_not_in_the_start_area(cell):
    assert np.all(cell.goal_area.contains(cell.slot_positions))
    assert not np.any(cell.start_area.contains(cell.slot_positions))


def test_adjacency_follows_config_order(cell):
    assert cell.adjacent(0, 1) and cell.adjacent(2, 1)
    assert not cell.adjacent(0, 2) and not cell.adjacent(1, 1)
    with pytest.raises(ValueError, match="out of range"):
        cell.adjacent(0, 4)


def test_robot_base_transform(cell):
    cfg = default_config().workcell.robot_base
    np.testing.assert_allclose(cell.robot_base[:3, 3], cfg.position)
    np.testing.assert_allclose(
        cell.robot_base[:3, :3] @ cell.robot_base[:3, :3].T, np.eye(3), atol=1e-12
    )
    # The base's x axis points towards the casting model (within 20 degrees).
    to_slots = cell.slot_positions.mean(axis=0) - cell.robot_base[:3, 3]
    to_slots[2] = 0
    cos = cell.robot_base[:3, 0] @ to_slots / np.linalg.norm(to_slots)
    assert cos > np.cos(np.radians(20))


def test_box_contains_and_nan():
    box = Box(np.zeros(3), np.ones(3))
    assert box.contains(np.array([0.5, 0.5, 0.5]))  # boundary counts
    assert not box.contains(np.array([0.51, 0, 0]))
    assert not box.contains(np.array([np.nan, 0, 0]))
    np.testing.assert_array_equal(box.contains(np.zeros((4, 3))), [True] * 4)


def test_nearest_slot(cell):
    assert cell.nearest_slot(cell.slot_positions[2] + 0.01) == 2
    with pytest.raises(ValueError, match="finite"):
        cell.nearest_slot(np.array([np.nan, 0, 0]))


def test_classes_named_after_the_slots_in_another_order_are_refused_and_other_names_noted(cell):
    """A class is taken as the slot of its index: the slots' names in another order would name
    the wrong slots (refused), other names are taken by index (noted, pairs spelt out)."""
    from hrc_viz.workcell import slot_names_note, slot_order_problem

    slots = cell.slot_names
    assert slot_order_problem(slots, slots, "m.pt") == "" == slot_names_note(slots, slots, "m.pt")
    swapped = [slots[1], slots[0], *slots[2:]]
    problem = slot_order_problem(swapped, slots, "m.pt", model=True)
    assert problem.startswith("m.pt has the workcell's slots as its classes in another order")
    assert f"Train it again on recordings imported with --class-names {','.join(slots)}" in problem
    assert "Import it again" in slot_order_problem(swapped, slots, "r.npz")
    assert slot_names_note(swapped, slots, "m.pt") == ""  # refused, not noted
    numbers = ["1", "2", "3", "4"]
    assert slot_order_problem(numbers, slots, "m.pt") == ""
    assert slot_names_note(numbers, slots, "m.pt") == (
        "note: m.pt's classes are not named after the workcell's slots, so each is taken as the "
        "slot of its index: 1 -> slot_1, 2 -> slot_2, 3 -> slot_3, 4 -> slot_4"
    )
