"""The baselines every accuracy table shows: causal, exact where they claim, any class count, saved and evaluated."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from test_data_cli import reaches

from hrc_viz.intent import baselines, checkpoint
from hrc_viz.intent.baselines import BASELINES


@pytest.fixture(scope="module")
def data():
    return reaches(5, 8, 60.0, seed=3)  # 5 classes at 60 Hz, 3 subjects


@pytest.mark.parametrize("kind", BASELINES)
def test_a_prediction_uses_no_later_sample(data, kind):
    model = baselines.fit(kind, data)
    traj = data.trajectory(4).copy()
    before = model.predict_sequence(traj)
    n = len(traj) // 2
    traj[n:] += np.array([0.0, 0.5, 0.0])  # the rest of the motion goes elsewhere
    after = model.predict_sequence(traj)
    assert np.array_equal(before[:n], after[:n]) and not np.array_equal(before, after)


def test_leading_missing_samples_give_no_prediction(data):
    traj = data.trajectory(0).copy()
    traj[:3] = np.nan
    for kind in BASELINES:
        p = baselines.fit(kind, data).predict_sequence(traj)
        assert (p[:3] == -1).all() and (p[3:] >= 0).all(), kind


def test_nearest_neighbour_finds_a_training_trajectory_itself(data):
    model = baselines.fit("nearest-neighbour", data)
    for j in range(len(data)):
        assert model.predict_sequence(data.trajectory(j))[-1] == data.labels[j]


def test_end_point_reads_where_the_hand_ends_and_class_mean_the_mean_path(data):
    ends = baselines.fit("end-point", data)
    means = baselines.fit("class-mean", data)
    for k in range(data.n_classes):
        goal = ends.end_points[k]
        still = np.repeat(goal[None], 10, axis=0)  # a hand resting at class k's end point
        assert ends.predict_sequence(still)[-1] == k
        path = means.curves[k] + np.array([0.3, -0.2, 0.1])  # the mean path, from elsewhere
        assert means.predict_sequence(path)[-1] == k
    wrong = baselines.fit("end-point", data)
    wrong.end_points = wrong.end_points[::-1].copy()  # a deliberately wrong model fails the check
    assert wrong.predict_sequence(np.repeat(ends.end_points[0][None], 10, axis=0))[-1] != 0


def test_end_point_start_reads_displacements_and_does_not_move_with_the_person(data):
    world = baselines.fit("end-point", data)
    start = baselines.fit("end-point-start", data)
    trajs = data.trajectories()
    own = np.array([start.predict_sequence(t)[-1] for t in trajs])
    assert np.mean(own == data.labels) > 0.9
    for k in range(data.n_classes):  # a hand that came class k's mean displacement, from anywhere
        path = np.linspace(0.0, 1.0, 12)[:, None] * start.end_points[k] + [0.7, -0.4, 0.2]
        assert start.predict_sequence(np.r_[path, path[-1:].repeat(4, 0)])[-1] == k
    far = [t + np.array([0.3, -0.2, 0.0]) for t in trajs]  # the same people, elsewhere in the frame
    assert np.array_equal([start.predict_sequence(t)[-1] for t in far], own)
    # the world-frame rule, the deliberately wrong one here, loses them
    assert np.mean([world.predict_sequence(t)[-1] for t in far] == data.labels) < 0.5


def test_heading_reads_the_direction_of_the_first_tenth_of_a_reach_wherever_and_however_far(data):
    heading = baselines.fit("heading", data)
    start = baselines.fit("end-point-start", data)
    tenth = []
    for k in range(data.n_classes):  # a hand that has come a tenth of class k's way, from anywhere
        path = np.linspace(0.0, 0.1, 6)[:, None] * heading.end_points[k] + [0.7, -0.4, 0.2]
        assert heading.predict_sequence(path)[-1] == k
        tenth.append(start.predict_sequence(path)[-1])
    assert tenth != list(range(data.n_classes))  # the end-point rule, wrong this early
    trajs = data.trajectories()
    own = [heading.predict_sequence(t) for t in trajs]
    half = [heading.predict_sequence(0.5 * (t - t[0]) + t[0]) for t in trajs]  # half as far
    assert all(np.array_equal(a, b) for a, b in zip(own, half))
    common = np.bincount(data.labels).argmax()
    assert heading.predict_sequence(np.repeat(trajs[0][:1], 4, axis=0)).tolist() == [common] * 4
    wrong = baselines.fit("heading", data)
    wrong.end_points = -wrong.end_points  # a deliberately wrong model fails the check
    assert wrong.predict_sequence(path)[-1] != data.n_classes - 1


def test_saved_and_read_back_and_refused_as_a_network(data, tmp_path):
    for kind in BASELINES:
        path = tmp_path / f"{kind}.pt"
        baselines.save(path, baselines.fit(kind, data))
        model, ckpt = checkpoint.load_evaluable(path)
        again = baselines.fit(kind, data)
        traj = data.trajectory(7)
        assert np.array_equal(model.predict_sequence(traj), again.predict_sequence(traj))
        assert ckpt["class_names"] == [f"target_{k}" for k in range(5)]
        with pytest.raises(
            checkpoint.CheckpointError,
            match=f"{'an' if kind[0] in 'aeiou' else 'a'} {kind} baseline, not a network",
        ):
            checkpoint.load(path)


def test_a_class_without_training_data_is_refused(data):
    ds = data.subset(np.flatnonzero(data.labels != 2))
    ds = type(ds)(**{**ds.__dict__, "class_names": data.class_names})
    with pytest.raises(ValueError, match="class 'target_2' has no training trajectory"):
        baselines.fit("class-mean", ds)


def minimum_jerk_reach(start, end, duration_s: float, rate: float) -> np.ndarray:
    """A straight minimum-jerk reach, sampled from its first instant to its last."""
    from hrc_viz.safety import minimum_jerk

    t = np.arange(int(round(duration_s * rate)) + 1) / rate
    return start + minimum_jerk(np.clip(t / duration_s, 0.0, 1.0))[:, None] * (end - start)


def test_the_minimum_jerk_phase_is_read_back_from_the_share_covered_in_a_window():
    from hrc_viz.safety import minimum_jerk

    tau = np.linspace(0.01, 1.0, 500)
    for q in (0.2, 0.6, 0.9, 0.97):
        share = 1.0 - minimum_jerk(q * tau) / minimum_jerk(tau)
        assert np.all(np.diff(share) < 0)  # falls, so one share names one phase
        np.testing.assert_allclose(baselines.minimum_jerk_phase(share, q), tau, atol=1e-8)
        assert baselines.minimum_jerk_phase(1.0 - q**3 + 0.01, q) < 1e-9  # faster than any start
        assert baselines.minimum_jerk_phase(1.0 - minimum_jerk(q) - 0.01, q) > 1.0 - 1e-9


@pytest.mark.parametrize(
    "rate, duration, length",
    [(30.0, 1.0, 0.6), (30.0, 2.5, 0.6), (100.0, 1.3, 0.3), (120.0, 3.0, 0.2)],
)
def test_minimum_jerk_ahead_is_where_a_minimum_jerk_reach_stops_at_any_pace_and_length(
    rate, duration, length, monkeypatch
):
    start, way = np.array([0.2, 0.1, 0.0]), np.array([0.3, -0.5, 0.1])
    end = start + way / np.linalg.norm(way) * length
    x = minimum_jerk_reach(start, end, duration, rate)
    k = baselines.horizon_samples(rate)
    readable = (np.arange(len(x)) > k) & (np.linalg.norm(x - start, axis=1) >= baselines.STILL)
    assert readable.mean() > 0.8
    error = np.linalg.norm(baselines.minimum_jerk_ahead(x, rate, end[None]) - end, axis=1) / length
    assert error[readable].max() < 1e-6
    # the end-point rule's 0.1 s look-ahead is a quarter of the reach short at half-way
    half = len(x) // 2
    assert np.linalg.norm(x[half] + (x[half] - x[half - k]) - end) / length > 0.25
    # deliberately wrong: the progress taken as a cube law, tau^3, reads it metres off
    monkeypatch.setattr(baselines, "minimum_jerk", lambda s: np.asarray(s, dtype=float) ** 3)
    wrong = np.linalg.norm(baselines.minimum_jerk_ahead(x, rate, end[None]) - end, axis=1) / length
    assert wrong[readable].max() > 0.05


def test_minimum_jerk_tells_a_far_target_from_a_near_one_on_the_same_line_from_a_third_of_the_reach():
    rate = 60.0
    start = np.zeros(3)
    goals = {
        0: np.array([0.3, 0.0, 0.0]),
        1: np.array([0.6, 0.0, 0.0]),
        2: np.array([0.3, 0.3, 0.0]),
    }
    trajs, labels = [], []
    for k, goal in goals.items():
        for duration in (0.9, 1.2, 1.6):
            trajs.append(minimum_jerk_reach(start, goal, duration, rate))
            labels.append(k)
    from hrc_viz.data.format import from_trajectories

    ds = from_trajectories(trajs, labels, ["near", "far", "aside"], rate)
    shift = np.array([0.4, -0.2, 0.1])  # a person elsewhere, reaching as far
    for kind, offset in (("minimum-jerk", np.zeros(3)), ("minimum-jerk-start", shift)):
        model = baselines.fit(kind, ds)
        for duration in (0.7, 2.2):  # faster and slower than any in training
            far = minimum_jerk_reach(start, goals[1], duration, rate) + offset
            p = model.predict_sequence(far)
            assert (p[int(np.ceil(len(far) / 3)) :] == 1).all(), (kind, duration)
    end_point = baselines.fit("end-point", ds).predict_sequence(
        minimum_jerk_reach(start, goals[1], 1.2, rate)
    )
    assert end_point[int(np.ceil(0.4 * len(end_point)))] == 0  # the 0.1 s rule: still the near one


def test_minimum_jerk_rows_gives_one_row_what_it_gives_many():
    rng = np.random.default_rng(4)
    pos, step, start = rng.normal(0, 0.2, (3, 200, 3))
    step *= 0.05
    pos[:20] = start[:20] + 0.001  # some still, within 1 cm of their start
    n = rng.integers(0, 40, 200)
    ends = np.array([[0.4, 0.0, 0.0], [-0.3, 0.2, 0.0]])
    many = baselines.minimum_jerk_rows(pos, step, start, n, 3, 3.0, ends)
    one = [
        baselines.minimum_jerk_rows(p, s, a, k, 3, 3.0, ends)
        for p, s, a, k in zip(pos, step, start, n)
    ]
    np.testing.assert_allclose(np.array(one), many, rtol=1e-9, atol=1e-12)
    assert not np.allclose(many, pos + 3.0 * step)  # not all rows fell back to the end-point rule


@pytest.mark.parametrize("kind", BASELINES)
def test_a_streamed_baseline_names_what_it_names_offline_after_every_sample(data, kind):
    """The supervisor's one-sample-at-a-time rule (``BaselineStream``) against
    ``predict_sequence`` of the whole prefix: the same class after every sample, with leading
    and scattered missing samples, on reaches longer than any it was fit on (the curves'
    padding), and again after a reset."""
    from hrc_viz.intent.streaming import BaselineStream

    model = baselines.fit(kind, data)
    stream = BaselineStream(model)
    test = reaches(5, 2, 60.0, seed=9)
    rng = np.random.default_rng(1)
    for j in range(len(test)):
        traj = np.r_[test.trajectory(j), np.repeat(test.trajectory(j)[-1:], 90, axis=0)]
        traj[:2] = np.nan
        traj[2:][rng.random(len(traj) - 2) < 0.1] = np.nan
        stream.reset()
        rows = np.array([stream.update(c) for c in traj])
        assert np.allclose(rows[:2], 1 / 5)  # before the first valid sample: uniform
        assert (rows[2:].max(axis=1) == 1.0).all() and (rows[2:].sum(axis=1) == 1.0).all()
        named = np.where(rows.max(axis=1) == 1.0, rows.argmax(axis=1), -1)
        assert np.array_equal(named, model.predict_sequence(traj)), j
    stream.reset()
    assert np.allclose(stream.catch_up(traj[:40]), rows[39])  # catch_up: the same as updates
    with pytest.raises(ValueError, match=r"shape \(3,\), got \(2,\)"):
        stream.update(np.zeros(2))
    with pytest.raises(ValueError, match="all finite or all NaN"):
        stream.update(np.array([0.1, np.nan, 0.2]))


def test_a_baseline_file_opens_as_the_supervisors_model_and_is_refused_where_unfit(tmp_path):
    """``open_model`` takes a baseline's file as the app and the benchmark do: fit on the demo's
    cell-frame reaches it runs; another class count, slots in another order and (for the
    world-frame rules) a lab's frame a metre away are refused, naming the problem."""
    from hrc_viz.config import load_config
    from hrc_viz.data import load
    from hrc_viz.intent.streaming import BaselineStream, StreamingPredictor, open_model
    from hrc_viz.workcell import Workcell

    cfg = load_config(None)
    cell = Workcell.from_config(cfg.workcell)
    demo = load("assets/demo_recordings.npz")
    for kind in ("minimum-jerk", "end-point-start"):
        baselines.save(tmp_path / f"{kind}.pt", baselines.fit(kind, demo))
        stream = open_model(tmp_path / f"{kind}.pt", cell.n_slots, cell)
        assert isinstance(stream, BaselineStream) and stream.rate_hz == demo.rate_hz
        reach = demo.trajectory(0)
        named = [int(np.argmax(stream.update(c))) for c in reach][-1]
        assert named == baselines.fit(kind, demo).predict_sequence(reach)[-1]
    assert isinstance(open_model("models/lstm.pt", cell.n_slots, cell), StreamingPredictor)

    with pytest.raises(ValueError, match="predicts 4 classes but the workcell has 5 slots"):
        open_model(tmp_path / "minimum-jerk.pt", 5)
    away = type(demo)(**{**demo.__dict__, "positions": demo.positions + np.float32([1, 0, 0])})
    baselines.save(tmp_path / "lab.pt", baselines.fit("minimum-jerk", away))
    with pytest.raises(ValueError, match="end points lie around .* from the workcell's middle"):
        open_model(tmp_path / "lab.pt", cell.n_slots, cell)
    baselines.save(tmp_path / "lab-start.pt", baselines.fit("minimum-jerk-start", away))
    assert isinstance(open_model(tmp_path / "lab-start.pt", cell.n_slots, cell), BaselineStream)
    names = list(demo.class_names)
    swapped = type(demo)(
        **{**demo.__dict__, "class_names": np.array([names[1], names[0], *names[2:]])}
    )
    baselines.save(tmp_path / "swapped.pt", baselines.fit("end-point-start", swapped))
    with pytest.raises(ValueError, match=names[1]):
        open_model(tmp_path / "swapped.pt", cell.n_slots, cell)


@pytest.mark.parametrize("kind", BASELINES)
def test_a_streamed_rule_with_probabilities_gives_its_offline_probabilities(data, kind):
    """``BaselineStream(probabilities=True)``: after every sample, ``Baseline.probabilities`` of
    the whole prefix (missing samples and all), the rule's own class the likeliest, and not
    always sure (a rule whose ``p`` stayed one-hot would fail here)."""
    from hrc_viz.intent.streaming import BaselineStream

    model = baselines.fit(kind, data)
    stream = BaselineStream(model, probabilities=True)
    test = reaches(5, 2, 60.0, seed=9)
    rng = np.random.default_rng(1)
    unsure = 0
    for j in range(len(test)):
        traj = test.trajectory(j).copy()
        traj[:2] = np.nan
        traj[2:][rng.random(len(traj) - 2) < 0.1] = np.nan
        stream.reset()
        rows = np.array([stream.update(c) for c in traj])
        offline = model.probabilities(traj)
        np.testing.assert_allclose(rows, offline, rtol=1e-6, atol=1e-9)
        np.testing.assert_allclose(rows.sum(axis=1), 1.0)
        named = model.predict_sequence(traj)[2:]
        best = rows[2:].max(axis=1)
        assert (rows[2:][np.arange(len(named)), named] >= best - 1e-12).all(), j
        unsure += int((best < 0.9).sum())
    assert unsure > 0


def _cross_entropy(model, ds, scale) -> float:
    """Mean -log p(true class) over every prefix of ``ds`` with ``softmax((a + b d) scores)``, as
    ``fit_scale`` counts it: each person's reaches scored by the rule fit on the other people's
    (``ds`` names 2+ people, each needed by no class alone), else by ``model`` itself
    (nearest-neighbour without each trajectory's own curve)."""
    out = []
    a, b = scale
    people = [None] if ds.subject is None else sorted(set(ds.subject.tolist()))
    for person in people:
        if person is None:
            rule, idx = model, range(len(ds))
        else:
            rule = baselines.references(model.kind, ds.subset(np.flatnonzero(ds.subject != person)))
            idx = np.flatnonzero(ds.subject == person)
        for j in idx:
            traj, y = ds.trajectory(j), int(ds.labels[j])
            own = person is None and model.kind == "nearest-neighbour"
            s, still, _, far = rule.scores(traj, exclude=j if own else None)
            keep = ~still & np.isfinite(s[:, y])
            p = baselines.softmax_rows((a + b * far[keep])[:, None] * s[keep])
            out.append(-np.log(np.maximum(p[:, y], 1e-300)))
    return float(np.mean(np.concatenate(out)))


@pytest.mark.parametrize("kind", BASELINES)
@pytest.mark.parametrize("named", [True, False], ids=["people", "no-subject"])
def test_a_rules_scale_is_the_one_that_fits_best(data, kind, named):
    """The fitted ``(a, b)`` gives a lower cross-entropy on the prefixes it is fit on (each
    person's reaches scored by the rule fit on the other people's; without ``subject``, the
    training reaches themselves) than either factor half or twice as large, or than either
    raised from 0 where it is 0 (by a fifth of the factor at the median distance); and far lower
    than the best single factor's (``b = 0``) for the rules that read where the hand is going."""
    if not named:
        data = dataclasses.replace(data, subject=None)
    model = baselines.fit(kind, data)
    assert model.scale_people == (3 if named else 0)
    a, b = model.scale
    best = _cross_entropy(model, data, (a, b))
    median = float(np.median(np.concatenate([model.scores(t)[3] for t in data.trajectories()])))
    typical = a + b * median
    assert typical > 0
    tried = [(a * 0.5, b), (a * 2, b), (a, b * 0.5), (a, b * 2)]
    tried += [(a + 0.2 * typical, b)] if a == 0 else []
    tried += [(a, b + 0.2 * typical / median)] if b == 0 else []
    for other in tried:
        if other != (a, b):
            assert best < _cross_entropy(model, data, other), other
    if kind in ("end-point", "end-point-start", "heading", "minimum-jerk"):
        single = min(_cross_entropy(model, data, (typical * f, 0.0)) for f in (0.25, 0.5, 1, 2, 4))
        assert best < single - 0.05


def test_a_rules_scale_is_saved_and_a_file_without_one_is_refused_probabilities(data, tmp_path):
    from hrc_viz.intent.streaming import BaselineStream

    model = baselines.fit("end-point", data)
    baselines.save(tmp_path / "end-point.pt", model)
    back = baselines.from_dict(checkpoint.read(tmp_path / "end-point.pt"))
    assert back.scale == pytest.approx(model.scale)
    traj = data.trajectory(2)
    np.testing.assert_allclose(back.probabilities(traj), model.probabilities(traj), rtol=1e-5)
    old = {k: v for k, v in model.as_dict().items() if k != "scale"}  # a file of before
    before = baselines.from_dict(old)
    assert np.array_equal(before.predict_sequence(traj), model.predict_sequence(traj))
    for call in (lambda: before.probabilities(traj), lambda: BaselineStream(before, True)):
        with pytest.raises(ValueError, match="fit it again, python -m hrc_viz.intent train"):
            call()


def _people(n_people: int, per_class: int, seed: int, first: int = 0):
    """Reaches to 4 targets at 60 Hz by people unlike each other: each starts from a place of
    their own (4 cm apart), bows their path their own way and moves at their own pace."""
    from hrc_viz.data.format import from_trajectories

    rng = np.random.default_rng(seed)
    trajs, labels, subjects = [], [], []
    for person in range(first, first + n_people):
        start = rng.normal(0.0, 0.04, 3)
        bow = rng.normal(0.0, 0.05, 3)
        pace = rng.uniform(0.7, 1.5)
        for k in range(4):
            goal = np.array([0.5, 0.12 * (k - 1.5), 0.0])
            for _ in range(per_class):
                n = int(60 * pace * rng.uniform(0.9, 1.1))
                s = np.linspace(0.0, 1.0, n)[:, None]
                s = s**2 * (3 - 2 * s)  # smooth start and stop
                path = start + s * (goal - start) + np.sin(np.pi * s) * bow
                trajs.append(path + rng.normal(0, 0.002, (n, 3)))
                labels.append(k)
                subjects.append(person)
    names = [f"target_{k}" for k in range(4)]
    return from_trajectories(trajs, labels, names, 60.0, subject=np.array(subjects))


def _mean_cross_entropy(model, ds) -> float:
    """Mean -log p(true class) of ``model.probabilities`` over every sample of ``ds``."""
    out = [
        -np.log(np.maximum(model.probabilities(t)[:, int(y)], 1e-300))
        for t, y in zip(ds.trajectories(), ds.labels)
    ]
    return float(np.mean(np.concatenate(out)))


@pytest.mark.parametrize("kind", ["nearest-neighbour", "class-mean"])
def test_a_rules_scale_fit_across_people_fits_new_people_better(kind):
    """Fit across people (each scored by the rule fit on the others), a rule's p fits two new
    people better than fit on the training people's own reaches (the file without ``subject``),
    where it is too sure: nearest-neighbour's nearest curve is then a reach of the same person
    (here its cross-entropy on the new people 1.2 against 18; the end-point rules, which
    average over everyone, change little either way)."""
    train, new = _people(5, 4, seed=0), _people(2, 4, seed=1, first=5)
    across = baselines.fit(kind, train)
    within = baselines.fit(kind, dataclasses.replace(train, subject=None))
    assert (across.scale_people, within.scale_people) == (5, 0)
    a, w = _mean_cross_entropy(across, new), _mean_cross_entropy(within, new)
    assert a < w


def test_a_person_a_class_needs_is_not_held_out_and_one_person_is_fit_on_itself(data):
    """A person without whom a class would have no reach is not held out (the rule fit on the
    others could not name it); where no one can be, the rule scores its own training reaches."""
    only = np.flatnonzero((data.labels != 0) | (data.subject == 2))  # class 0: person 2's alone
    some = data.subset(only)
    rows = baselines.scale_rows(baselines.references("end-point", some), some)
    assert rows[3] == 2 and len(rows[0]) == sum(
        len(some.trajectory(j)) for j in np.flatnonzero(some.subject != 2)
    )
    one = data.subset(np.flatnonzero(data.subject == 1))
    model = baselines.fit("nearest-neighbour", one)
    assert model.scale_people == 0
    assert model.scale == pytest.approx(
        baselines.fit("nearest-neighbour", dataclasses.replace(one, subject=None)).scale
    )
