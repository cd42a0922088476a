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


# ------------------------------------------------------- where a segment begins: the last rest


def mj_reach(rest: int, rate: float = 30.0, duration: float = 1.5, noise: float = 0.0, seed=0):
    """``rest`` still samples at x = 0, then a minimum-jerk reach to the goal area (x = 1) and a rest there."""
    t = np.arange(int(round(duration * rate)) + 1) / rate / duration
    xs = np.r_[np.zeros(rest), 10 * t**3 - 15 * t**4 + 6 * t**5, np.ones(5)]
    out = path(xs)
    return out + np.random.default_rng(seed).normal(0.0, noise, out.shape)


def rest_detector(lookback=3.0, pre=3, rate=30.0) -> OnsetDetector:
    return OnsetDetector(START, GOAL, 2, pre, 3, rest_lookback=lookback, rate_hz=rate)


@pytest.mark.parametrize("rate", [30.0, 60.0, 100.0])
@pytest.mark.parametrize("rest_s", [0.15, 0.7, 2.0])
def test_a_segment_begins_pre_samples_before_the_hand_left_its_rest(rate, rest_s):
    """The hand has gone 10 cm (0.19 of the reach's time) when it leaves the start area; the
    segment begins ``pre`` samples before the motion, within a sample, at any rest and rate."""
    rest = round(rest_s * rate)
    stream = mj_reach(rest, rate)
    ((start, _),) = detect_segments(stream, rest_detector(rate=rate))
    assert abs(start - (rest - 3)) <= 1
    ((paper, _),) = detect_segments(stream, rest_detector(lookback=0, rate=rate))
    assert paper - start >= 0.15 * rate  # the paper's segment begins in mid-motion


@pytest.mark.parametrize("noise, late", [(0.001, 2), (0.003, 6)])
def test_the_rest_is_found_under_a_cameras_noise_an_outlier_and_a_lost_sample(noise, late):
    """With 1 mm of noise per axis the segment begins within 2 samples (0.07 s) of ``pre`` before
    the motion; with a camera's 3 mm the band is wider and hides more of the slow start, up to 6
    samples (0.2 s) late.  The paper's segment begins 9 samples late here."""
    off = []
    for seed in range(20):
        stream = mj_reach(30, noise=noise, seed=seed)
        stream[12] += [0.0, 0.0, 0.06]  # a depth outlier while the hand rests
        stream[20] = np.nan
        ((start, _),) = detect_segments(stream, rest_detector())
        ((paper, _),) = detect_segments(stream, rest_detector(lookback=0))
        assert paper - (30 - 3) >= 9
        off.append(start - (30 - 3))
    assert -1 <= min(off) and max(off) <= late, off
    assert np.median(off) <= late / 2, off


def test_without_a_rest_within_the_lookback_the_segment_begins_as_the_papers():
    moving = path(np.r_[np.linspace(-0.09, 0.09, 40), np.linspace(0.1, 1.0, 20), np.ones(4)])
    moving[:, 1] = 0.05 * np.sin(np.arange(len(moving)))  # never still: 5 cm swings
    assert detect_segments(moving, rest_detector()) == detect_segments(moving, rest_detector(0))
    # ... and a rest further back than the lookback is not looked for
    stream = mj_reach(40)
    ((start, _),) = detect_segments(stream, rest_detector(lookback=0.2))
    ((paper, _),) = detect_segments(stream, rest_detector(lookback=0))
    assert start == paper


def test_the_onset_event_hands_the_model_the_samples_from_the_rest():
    stream = mj_reach(20)
    det = rest_detector()
    events = [(i, e) for i, c in enumerate(stream) for e in det.update(c)]
    i, onset = next((i, e) for i, e in events if e.kind == "onset")
    assert onset.start <= 18 and onset.index > 20  # onset itself is where it was
    np.testing.assert_array_equal(onset.positions, stream[onset.start : i + 1])
    (segment,) = [e for _, e in events if e.kind == "segment"]
    assert segment.start == onset.start


def test_the_shipped_config_looks_back_for_the_rest():
    from hrc_viz.config import load_config
    from hrc_viz.workcell import Workcell

    cfg = load_config()
    det = OnsetDetector.from_config(Workcell.from_config(cfg.workcell), cfg.onset)
    assert det.lookback == cfg.onset.rest_lookback > 0
    with pytest.raises(ValueError, match="rest_lookback"):
        OnsetDetector(START, GOAL, 2, 3, 3, rest_lookback=-1)
    with pytest.raises(ValueError, match="rate_hz"):
        det.rate_hz = 0.0
