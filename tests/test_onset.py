"""Onset / cessation detection: segments with pre/post samples, debounce, NaN, abort, re-arming."""

from __future__ import annotations

import numpy as np
import pytest

from hrc_viz.onset import OnsetDetector, detect_segments
from hrc_viz.workcell import Box

START = Box(np.array([0.0, 0.0, 0.0]), np.array([0.2, 0.2, 0.2]))  # x in [-0.1, 0.1]
GOAL = Box(np.array([1.0, 0.0, 0.0]), np.array([0.2, 0.2, 0.2]))  # x in [0.9, 1.1]


def path(xs) -> np.ndarray:
    """Positions moving along x only."""
    xs = np.asarray(xs, dtype=float)
    return np.stack([xs, np.zeros_like(xs), np.zeros_like(xs)], axis=1)


def detector(debounce=2, pre=3, post=3) -> OnsetDetector:
    return OnsetDetector(START, GOAL, debounce, pre, post)


# A reach: 5 samples in the start area, 10 in flight, 6 in the goal area.
REACH = np.r_[np.zeros(5), np.linspace(0.2, 0.8, 10), np.full(6, 1.0)]


def test_segment_covers_pre_and_post_samples():
    # onset at index 5 (first outside), cessation at index 15 (first inside the goal).
    assert detect_segments(path(REACH), detector(pre=3, post=3)) == [(2, 19)]
    assert detect_segments(path(REACH), detector(pre=0, post=0)) == [(5, 16)]


def test_live_events_and_onset_positions():
    det = detector()
    events = [(i, e) for i, c in enumerate(path(REACH)) for e in det.update(c)]
    kinds = [(i, e.kind, e.index) for i, e in events]
    # Debounce 2: each transition is known one sample after it happened.
    assert kinds == [(6, "onset", 5), (16, "cessation", 15), (18, "segment", 2)]
    onset = events[0][1]
    np.testing.assert_array_equal(onset.positions, path(REACH)[2:7])
    assert not det.active


def test_one_frame_jitter_at_a_boundary_changes_nothing():
    jitter = np.r_[
        0.0, 0.0, 0.15, 0.0, 0.0, 0.15, 0.0, 0.0
    ]  # single frames just outside the start area
    det = detector()
    assert [e for c in path(jitter) for e in det.update(c)] == []
    # ... and a flicker at the goal boundary ends the motion once only.
    flicker = np.r_[
        np.zeros(3), np.linspace(0.3, 0.85, 6), 0.95, 0.85, 0.95, 0.95, 0.95, 0.95, 0.95
    ]
    # cessation dated 11 (9 is in, 10 out, 11 and 12 in); post = 1 -> end 13
    assert detect_segments(path(flicker), detector(post=1)) == [(0, 13)]


def test_debounce_one_reacts_to_single_frames():
    jitter = np.r_[0.0, 0.0, 0.15, 0.0]
    det = detector(debounce=1)
    assert [e.kind for c in path(jitter) for e in det.update(c)] == ["onset", "abort"]


def test_nan_samples_neither_count_nor_reset_and_keep_their_index():
    xs = REACH.copy()
    xs[[6, 16]] = np.nan  # lost detections in flight and right after entering the goal
    segments = detect_segments(path(xs), detector(pre=0, post=0))
    # Cessation: 15 inside, 16 missing, 17 inside -> debounced at 17, dated 15.
    assert segments == [(5, 16)]
    det = detector()
    assert [e for c in path([np.nan] * 5) for e in det.update(c)] == []


def test_onset_needs_the_start_area_first():
    assert detect_segments(path(np.r_[np.linspace(0.3, 0.8, 5), np.full(4, 1.0)]), detector()) == []


def test_return_to_start_aborts_then_a_new_reach_counts():
    xs = np.r_[np.zeros(3), 0.3, 0.4, 0.0, 0.0, 0.0, np.linspace(0.2, 0.8, 5), np.full(5, 1.0)]
    det = detector(pre=0, post=0)
    kinds = [e.kind for c in path(xs) for e in det.update(c)]
    assert kinds == ["onset", "abort", "onset", "cessation", "segment"]


def test_two_reaches_need_re_arming_in_between():
    back = np.linspace(0.8, 0.2, 5)
    xs = np.r_[REACH, back, np.zeros(4), REACH[5:]]
    assert detect_segments(path(xs), detector(pre=0, post=0)) == [(5, 16), (30, 41)]


def test_finish_yields_a_segment_cut_short():
    xs = np.r_[np.zeros(3), np.linspace(0.2, 0.8, 4), 1.0, 1.0]
    assert detect_segments(path(xs), detector(pre=0, post=5)) == [(3, 9)]


def test_bad_input():
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        detector().update(np.zeros(2))
    with pytest.raises(ValueError, match="debounce_samples"):
        OnsetDetector(START, GOAL, 0)


def test_labelled_reaches_are_the_supervisors_segments_with_the_slot_each_went_to():
    """Rest, reach to slot_3, back, a motion that turns back (no reach), reach to slot_1, stream ends."""
    from hrc_viz.config import load_config
    from hrc_viz.onset import labelled_reaches
    from hrc_viz.workcell import Workcell

    cfg = load_config()
    cell = Workcell.from_config(cfg.workcell)
    start = np.asarray(cfg.workcell.start_area.center, float)
    slot = [np.asarray(s.position, float) + [0, 0, 0.02] for s in cfg.workcell.slots]
    beside = start + [0.3, 0.0, 0.0]  # outside both areas

    def go(a, b, n):
        return np.linspace(a, b, n + 1)[1:]

    stream = np.concatenate(
        [
            np.tile(start, (6, 1)),
            go(start, slot[2], 12),
            np.tile(slot[2], (5, 1)),
            go(slot[2], start, 12),
            np.tile(start, (6, 1)),
            go(start, beside, 6),
            go(beside, start, 6),  # back to the start area first: an abort
            np.tile(start, (4, 1)),
            go(start, slot[0], 12),
            np.tile(slot[0], (3, 1)),
        ]
    )
    stream[40] = np.nan  # a lost sample on the way back changes nothing
    detector = OnsetDetector.from_config(cell, cfg.onset)
    found = labelled_reaches(stream, detector, cell)
    assert [(a, b) for a, b, _ in found] == detect_segments(stream, detector)
    assert [k for _, _, k in found] == [2, 0]
    assert len(found) == 2 and all(b > a for a, b, _ in found)
    # a hand that enters the goal area near slot_2 and places at slot_4 is slot_4's reach
    drift = np.concatenate(
        [np.tile(start, (6, 1)), go(start, slot[1], 12), go(slot[1], slot[3], 6)]
    )
    assert [k for _, _, k in labelled_reaches(drift, detector, cell)] == [3]
