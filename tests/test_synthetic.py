"""The synthetic worker: timing, shape, coarse-to-fine divergence, subjects, sensor effects, determinism."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from hrc_viz.config import default_config
from hrc_viz.data.synthetic import (
    Subject,
    _motion_time,
    clean_reach,
    draw_subjects,
    generate_recordings,
)
from hrc_viz.onset import OnsetDetector, detect_segments
from hrc_viz.workcell import Workcell

RATE = 30.0
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def cell():
    return Workcell.from_config(default_config().workcell)


@pytest.fixture(scope="module")
def recordings(cell):
    return generate_recordings(cell, default_config().synthetic, RATE, seed=0)


def clean_set(cell, n_per_slot=40, seed=1):
    cfg = default_config().synthetic
    rng = np.random.default_rng(seed)
    subjects = draw_subjects(cfg, rng)
    return [
        (k, clean_reach(cell, cfg, subjects[i % len(subjects)], k, RATE, rng))
        for k in range(cell.n_slots)
        for i in range(n_per_slot)
    ]


def test_paper_sized_balanced_set_with_subjects(recordings):
    assert len(recordings) == 215
    assert sorted(np.bincount(recordings.labels).tolist()) == [53, 54, 54, 54]
    assert len(np.unique(recordings.subject)) == 8
    assert recordings.rate_hz == RATE
    np.testing.assert_array_equal(recordings.recording_id, np.arange(215))


def test_durations_within_limits(recordings):
    cfg = default_config().synthetic
    motion = (recordings.lengths - 2 * cfg.rest_samples - 1) / RATE
    assert (
        motion.min() >= cfg.duration_limits[0] - 1 / RATE
        and motion.max() <= cfg.duration_limits[1] + 1 / RATE
    )
    assert motion.std() > 0.2  # subjects differ in speed


def test_reaches_start_in_the_start_area_end_at_the_slot_and_are_lifted(cell):
    for k, reach in clean_set(cell, 10):
        assert cell.start_area.contains(reach[0])
        assert cell.goal_area.contains(reach[-1])
        assert np.linalg.norm(reach[-1, :2] - cell.slot_positions[k, :2]) < 0.02
        assert reach[len(reach) // 2, 2] > max(reach[0, 2], reach[-1, 2]) + 0.04


def test_speed_profile_is_bell_shaped(cell):
    _, reach = clean_set(cell, 1)[0]
    speed = np.linalg.norm(np.diff(reach, axis=0), axis=1)
    moving = speed[3:-3]
    peak = np.argmax(moving)
    assert 0.2 * len(moving) < peak < 0.6 * len(moving)
    assert moving[0] < 0.2 * moving[peak] and moving[-1] < 0.2 * moving[peak]


def test_slots_separate_late_not_early(cell):
    """Between-slot spread over within-slot spread, at 30 % and at 90 % of the reach (clean paths)."""
    reaches = clean_set(cell, 40)

    def separation(fraction: float) -> float:
        points = {k: [] for k in range(cell.n_slots)}
        for k, r in reaches:
            points[k].append(r[int(round(fraction * (len(r) - 1)))])
        means = np.array([np.mean(points[k], axis=0) for k in points])
        within = np.mean([np.linalg.norm(np.std(points[k], axis=0)) for k in points])
        return float(np.linalg.norm(np.std(means, axis=0)) / within)

    early, late = separation(0.3), separation(0.9)
    assert early < 0.5 < 2.0 < late


def test_onset_and_cessation_are_found_in_clean_reaches(cell):
    detector = OnsetDetector.from_config(cell, default_config().onset)
    found = [len(detect_segments(r, detector)) for _, r in clean_set(cell, 10)]
    assert found == [1] * len(found)


def test_sensor_effects_present(recordings):
    p = recordings.positions
    missing = np.isnan(p[:, 0])
    assert 0 < missing.mean() < 0.03
    # Depth outliers: jumps far above the noise level, along the camera ray.
    steps = np.linalg.norm(np.diff(p, axis=0), axis=1)
    assert np.nanmax(steps) > 0.05
    # Gaussian noise of a few mm: the resting samples at a recording's start are not identical.
    first = recordings.trajectory(0)[:3]
    spread = np.linalg.norm(np.std(first, axis=0))
    assert 1e-3 < spread < 1e-2


def test_same_seed_same_bytes_other_seed_differs(cell, tmp_path):
    cfg = default_config().synthetic
    for name, seed in (("a", 5), ("b", 5), ("c", 6)):
        generate_recordings(cell, cfg, RATE, seed).save(tmp_path / f"{name}.npz")
    digest = {n: hashlib.sha256((tmp_path / f"{n}.npz").read_bytes()).hexdigest() for n in "abc"}
    assert digest["a"] == digest["b"] != digest["c"]


# ---------------------------------------------------------------- the diverse population's factors

# sha256 of the shipped population (seed 0): positions, labels and subjects as generated before the
# diverse factors existed.  The shipped models and every README figure come from these recordings.
SHIPPED_SEED0 = "c17d26150d923eb715387789dc85700148aa070509f8e28b25e16b69a4177b29"


def test_the_shipped_population_is_unchanged_bit_for_bit(recordings):
    blob = (
        recordings.positions.tobytes()
        + recordings.labels.astype(np.int64).tobytes()
        + recordings.subject.astype(np.int64).tobytes()
    )
    assert hashlib.sha256(blob).hexdigest() == SHIPPED_SEED0


def _subject(**kw):
    base = dict(duration=1.4, lift=0.12, bow=0.0, divergence=0.1, start_offset=np.zeros(3))
    return Subject(**{**base, **kw})


def test_a_swerve_is_an_s_shaped_sideways_deviation(cell):
    cfg = default_config().synthetic
    plain = clean_reach(cell, cfg, _subject(), 1, RATE, np.random.default_rng(3))
    swerved = clean_reach(cell, cfg, _subject(swerve=0.05), 1, RATE, np.random.default_rng(3))
    diff = swerved - plain
    assert np.abs(diff[:, 2]).max() < 1e-12  # sideways only: in the xy-plane
    side = np.linalg.norm(diff, axis=1)
    assert 0.045 < side.max() <= 0.05 + 1e-9
    assert side[0] < 1e-9 and side[-1] < 1e-9  # same start and end
    # one way in the first half of the motion, the other way in the second
    signed = diff[:, :2] @ (diff[np.argmax(side), :2] / side.max())
    assert signed.min() < -0.045


def test_an_end_offset_moves_where_a_subject_ends_over_the_slot(cell):
    cfg = default_config().synthetic
    offset = np.array([0.02, -0.01, 0.003])
    ends = np.array(
        [
            clean_reach(cell, cfg, _subject(end_offset=offset), 2, RATE, np.random.default_rng(j))[
                -1
            ]
            for j in range(20)
        ]
    )
    slot_top = cell.slot_positions[2] + np.array([0.0, 0.0, cfg.fingertip_height])
    np.testing.assert_allclose(ends.mean(axis=0) - slot_top, offset, atol=0.003)


def test_a_hesitation_costs_its_pause_and_slows_the_hand_mid_reach(cell):
    cfg = default_config().synthetic
    quick = clean_reach(cell, cfg, _subject(), 0, RATE, np.random.default_rng(4))
    slow = clean_reach(
        cell, cfg, _subject(pause=0.4, pause_at=0.3), 0, RATE, np.random.default_rng(4)
    )
    assert len(slow) - len(quick) == 12  # 0.4 s at 30 Hz
    np.testing.assert_allclose(slow[0], quick[0])
    np.testing.assert_allclose(slow[-1], quick[-1], atol=1e-9)

    def deepest_dip_between_fast_stretches(reach):
        """Slowest speed between the first and the last sample faster than half the peak, over the peak."""
        speed = np.linalg.norm(np.diff(reach, axis=0), axis=1)
        fast = np.flatnonzero(speed > 0.5 * speed.max())
        return speed[fast[0] : fast[-1] + 1].min() / speed.max()

    assert deepest_dip_between_fast_stretches(quick) >= 0.5  # bell-shaped: one fast stretch
    assert deepest_dip_between_fast_stretches(slow) < 0.3  # slows, then goes on


def test_motion_time_without_pause_is_linear_and_with_one_is_monotone():
    np.testing.assert_array_equal(_motion_time(31, 1.0, 0.0, 0.3), np.linspace(0.0, 1.0, 31))
    s = _motion_time(43, 1.0, 0.4, 0.3)
    assert s[0] == 0.0 and s[-1] == pytest.approx(1.0)
    assert np.all(np.diff(s) > 0)


def test_the_diverse_population_is_harder_on_a_new_person_than_on_random_splits(cell):
    """Calibration (README, "A harder synthetic population"): where the shipped population is easy
    for any classifier, the diverse one breaks start-relative nearest neighbour on a new person."""
    from hrc_viz.config import load_config
    from hrc_viz.data.splits import make_splits
    from hrc_viz.intent import baselines
    from hrc_viz.intent.evaluate import metrics

    def nn_accuracy(rec, folds):
        accs = []
        for train, test in folds:
            b = baselines.fit("nearest-neighbour", rec.subset(train))
            t = rec.subset(test)
            accs.append(
                metrics([b.predict_sequence(x) for x in t.trajectories()], t.labels)["accuracy_at"]
            )
        return np.mean(accs, axis=0)

    scores = {}
    for name, path in (("shipped", None), ("diverse", ROOT / "assets/populations/diverse.yaml")):
        cfg = load_config(path)
        rec = generate_recordings(cell, cfg.synthetic, RATE, seed=0)
        random = [(s[0], s[2]) for s in make_splits(len(rec), 5, 43, 43, seed=0)]
        loso = [
            (np.flatnonzero(rec.subject != s), np.flatnonzero(rec.subject == s))
            for s in np.unique(rec.subject)
        ]
        scores[name] = (nn_accuracy(rec, random)[9], nn_accuracy(rec, loso)[9])
    (ship_random, ship_loso), (div_random, div_loso) = scores["shipped"], scores["diverse"]
    assert ship_loso > 0.85 and ship_random > 0.85  # the shipped people are alike
    assert div_random > 0.6  # the same people seen in training: still mostly right at the end
    assert div_loso < 0.5  # a new person: wrong at the end more often than right


def test_the_diverse_population_starts_in_the_start_area_and_ends_in_the_goal_area(cell):
    """So the app's onset and cessation detection see its reaches, as they see the shipped ones."""
    from hrc_viz.config import load_config

    cfg = load_config(ROOT / "assets/populations/diverse.yaml").synthetic
    rng = np.random.default_rng(2)
    subjects = draw_subjects(cfg, rng)
    detector = OnsetDetector.from_config(cell, default_config().onset)
    assert max(np.abs(s.end_offset).max() for s in subjects) > 0.01  # the factors are on
    assert max(abs(s.swerve) for s in subjects) > 0.01 and max(s.pause for s in subjects) > 0.1
    for person in subjects:
        for k in range(cell.n_slots):
            for _ in range(5):
                reach = clean_reach(cell, cfg, person, k, RATE, rng)
                assert cell.start_area.contains(reach[0])
                assert cell.goal_area.contains(reach[-1])
                assert len(detect_segments(reach, detector)) == 1


def test_a_workplace_moves_a_subjects_whole_reach_and_nothing_else(cell):
    import dataclasses

    cfg = dataclasses.replace(
        default_config().synthetic, n_recordings=40, n_subjects=4, outlier_prob=0.0
    )
    here = generate_recordings(cell, cfg, RATE, seed=2)
    there = generate_recordings(
        cell, dataclasses.replace(cfg, subject_workplace=0.04), RATE, seed=2
    )
    assert np.array_equal(here.labels, there.labels)
    assert np.array_equal(here.subject, there.subject)
    places = []
    for s in range(4):
        mine = np.flatnonzero(here.subject == s)
        moves = np.concatenate([there.trajectory(j) - here.trajectory(j) for j in mine])
        moves = moves[np.isfinite(moves[:, 0])]
        place = moves[0]
        np.testing.assert_allclose(moves, np.broadcast_to(place, moves.shape), atol=1e-6)  # float32
        assert place[2] == 0.0 and np.abs(place[:2]).max() <= 0.04
        places.append(place)
    assert len({tuple(np.round(p, 6)) for p in places}) == 4  # each person works elsewhere
    assert np.isnan(here.positions[:, 0]).sum() == np.isnan(there.positions[:, 0]).sum()


def test_the_twelve_target_two_person_proxy_moves_the_world_rule_off_and_keeps_the_start_one():
    """assets/populations/twelve_two_people.yaml: one person's world end points miss the other's targets,
    their displacements do not (README, Where a person works)."""
    import dataclasses

    from hrc_viz.config import load_config
    from hrc_viz.intent import baselines

    cfg = load_config(ROOT / "assets/populations/twelve_two_people.yaml")
    cell = Workcell.from_config(cfg.workcell)
    assert cell.n_slots == 12 and cfg.synthetic.n_subjects == 2
    ds = generate_recordings(cell, dataclasses.replace(cfg.synthetic, n_recordings=240), RATE, 0)
    one, other = (ds.subset(np.flatnonzero(ds.subject == s)) for s in (0, 1))

    def at_the_end(kind, train):
        rule = baselines.fit(kind, train)
        return np.mean([rule.predict_sequence(t)[-1] for t in other.trajectories()] == other.labels)

    assert at_the_end("end-point-start", one) > 0.9
    assert at_the_end("end-point", one) < 0.6
    assert at_the_end("end-point", other) > 0.9  # the world rule itself is fine within a person


def test_on_the_straight_proxy_the_heading_tells_a_new_persons_target_early_and_not_on_the_other():
    """assets/populations/twelve_straight.yaml: people who go straight for the target show it in the
    direction they have come by 40 % of the motion; on twelve_two_people.yaml, whose people aim at the
    grid's middle first, bow and hesitate, it does not (README, Heading)."""
    import dataclasses

    from hrc_viz.config import load_config
    from hrc_viz.data.format import prefix_length
    from hrc_viz.intent import baselines

    def at_40(name):
        cfg = load_config(ROOT / f"assets/populations/{name}.yaml")
        cell = Workcell.from_config(cfg.workcell)
        ds = generate_recordings(
            cell, dataclasses.replace(cfg.synthetic, n_recordings=360), RATE, 0
        )
        one, other = (ds.subset(np.flatnonzero(ds.subject == s)) for s in (0, 1))
        out = {}
        for kind in ("heading", "end-point-start"):
            rule = baselines.fit(kind, one)
            cut = [
                rule.predict_sequence(t)[prefix_length(len(t), 0.4) - 1]
                for t in other.trajectories()
            ]
            out[kind] = np.mean(np.array(cut) == other.labels)
        return out

    straight, bowed = at_40("twelve_straight"), at_40("twelve_two_people")
    assert straight["heading"] > 0.3 and straight["end-point-start"] < 0.25  # chance: 1 in 12
    assert bowed["heading"] < 0.2
