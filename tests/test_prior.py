"""The end-point prior: untrained, the LSTM with it is the end-point rule; it streams exactly; it can be kept."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from hrc_viz.config import default_config
from hrc_viz.data.format import from_trajectories
from hrc_viz.intent import baselines, checkpoint
from hrc_viz.intent.evaluate import predict_all
from hrc_viz.intent.inputs import Normalizer, gamma
from hrc_viz.intent.models import ModelConfig, build_model
from hrc_viz.intent.training import class_end_points, fit_prior, hold_out, train

SMALL = dict(conv_channels=(8, 16), d_model=16)
ENDS = np.array([[0.30, 0.10, 0.0], [0.30, 0.0, 0.0], [0.30, -0.10, 0.0]])


def reaches(seed: int = 0, per_class: int = 6, rate: float = 30.0):
    """Minimum-jerk reaches of three people to three end points 10 cm apart, bowed sideways."""
    rng = np.random.default_rng(seed)
    trajs, labels, subjects = [], [], []
    for k in range(3):
        for j in range(per_class):
            s = np.linspace(0.0, 1.0, int(rng.integers(20, 35)))
            mj = 10 * s**3 - 15 * s**4 + 6 * s**5
            start = rng.normal(0.0, 0.02, 3)
            path = start + (ENDS[k] + rng.normal(0.0, 0.005, 3) - start) * mj[:, None]
            path[:, 1] += rng.normal(0.0, 0.04) * np.sin(np.pi * s)
            trajs.append(path)
            labels.append(k)
            subjects.append(j % 3)
    return from_trajectories(trajs, labels, ["a", "b", "c"], rate, subject=subjects)


def untrained(arch: str, ds, lead: float, minimum_jerk: bool = False):
    norm = Normalizer.fit(ds.trajectories(), "velocity")
    torch.manual_seed(0)
    cfg = ModelConfig(
        arch=arch, n_classes=3, input_dim=6, end_point_prior=True,
        minimum_jerk_prior=minimum_jerk, **SMALL,
    )  # fmt: skip
    model = build_model(cfg).eval()
    model.prior.set_geometry(class_end_points(ds), norm.mean, norm.std, lead)
    return model, norm


@pytest.mark.parametrize("arch", ["lstm", "lstm-noprep"])
def test_an_untrained_lstm_with_the_prior_predicts_what_the_end_point_baseline_does(arch):
    ds = reaches()
    rule = baselines.fit("end-point", ds)
    want = [rule.predict_sequence(t) for t in ds.trajectories()]
    model, norm = untrained(arch, ds, lead=3.0)  # 0.1 s at 30 Hz, the baseline's horizon
    assert float(model.head.weight.detach().abs().max()) == 0.0  # the network adds nothing yet
    got = predict_all(model, norm, ds)
    assert all(np.array_equal(g, w) for g, w in zip(got, want))
    # the comparison can fail: a prior that looks one sample ahead instead of three disagrees
    wrong, _ = untrained(arch, ds, lead=1.0)
    assert not all(np.array_equal(g, w) for g, w in zip(predict_all(wrong, norm, ds), want))


@pytest.mark.parametrize("arch", ["lstm", "lstm-noprep"])
def test_an_untrained_lstm_with_the_minimum_jerk_prior_predicts_what_that_baseline_does(arch):
    ds = reaches()
    rule = baselines.fit("minimum-jerk", ds)
    want = [rule.predict_sequence(t) for t in ds.trajectories()]
    model, norm = untrained(arch, ds, lead=3.0, minimum_jerk=True)
    got = predict_all(model, norm, ds)  # every prefix, as training and evaluation compute it
    assert all(np.array_equal(g, w) for g, w in zip(got, want))
    # and the comparison can fail: the prior that looks 0.1 s ahead disagrees with this rule
    plain, _ = untrained(arch, ds, lead=3.0)
    assert not all(np.array_equal(g, w) for g, w in zip(predict_all(plain, norm, ds), want))
    with pytest.raises(ValueError, match="first row and index"):
        model.prior(torch.zeros(4, 6))  # a row alone says nothing of where its reach began
    with pytest.raises(ValueError, match="needs end_point_prior"):
        ModelConfig(n_classes=3, input_dim=6, minimum_jerk_prior=True)


def test_the_prior_is_unsure_far_from_the_end_points_and_sure_near_one():
    ds = reaches()
    model, norm = untrained("lstm-noprep", ds, lead=3.0)
    with torch.no_grad():
        model.prior.log_gain.fill_(np.log(2.0))
        model.prior.log_radius.fill_(np.log(0.02))
    far = norm.apply(np.array([[-0.3, 0.05, 0.0]] * 4))[-1]  # 60 cm away, at rest
    near = norm.apply(np.array([ENDS[0] + [0.0, -0.01, 0.0]] * 4))[-1]  # 1 cm from a's end, at rest
    p_far, p_near = (
        torch.softmax(model.prior(torch.from_numpy(x)), dim=0).detach().numpy() for x in (far, near)
    )
    assert np.argmax(p_near) == 0 and p_near[0] > 0.9
    assert p_far.max() < 0.45  # three classes: not far from uniform


@pytest.mark.parametrize("minimum_jerk", [False, True])
def test_the_prior_model_streams_exactly_and_adapts_with_the_prior_as_a_fixed_offset(
    tmp_path, streamed_against_batch, minimum_jerk
):
    ds = reaches()
    icfg = default_config().intent
    model_cfg = dataclasses.replace(
        icfg.model, end_point_prior=True, d_model=16, minimum_jerk_prior=minimum_jerk
    )
    icfg = dataclasses.replace(icfg, model=model_cfg)
    info = train(ds, None, "lstm-noprep", icfg, str(tmp_path / "p.pt"), epochs=2, patience=5,
                 progress=False)  # fmt: skip
    assert info["log"][0]["epoch"] == 0 and info["epochs_run"] == 2
    model, ckpt = checkpoint.load(tmp_path / "p.pt")
    assert ckpt["model_config"].end_point_prior and model.prior is not None
    assert ckpt["model_config"].minimum_jerk_prior == minimum_jerk == model.prior.minimum_jerk
    assert info["end_point_prior"]["minimum_jerk"] == minimum_jerk
    t = icfg.train
    kept, _ = hold_out(
        ds, t.val_fraction, t.seed, t.val_by
    )  # the end points of the people trained on
    np.testing.assert_allclose(model.prior.end_points.numpy(), class_end_points(kept), atol=1e-6)
    with torch.no_grad():  # give the network a say, so that streaming must add both parts
        model.head.weight.normal_(0.0, 0.5)
    traj = ds.trajectories()[7].astype(np.float64)
    traj[[0, 9, 10]] = np.nan
    gap, stream, _ = streamed_against_batch(model, ckpt, traj)
    assert gap < 1e-5
    stream.reset()  # the onset catch-up in one pass: the prior's rows as sample by sample
    each = [stream.update(c) for c in traj]
    stream.reset()
    np.testing.assert_allclose(stream.catch_up(traj[:15]), each[14], atol=1e-6)
    np.testing.assert_allclose([stream.update(c) for c in traj[15:]], each[15:], atol=1e-6)

    stream.reset()
    plain = np.array([stream.update(c) for c in ds.trajectories()[7]])
    stream.enable_adaptation(icfg.adapt)
    stream.reset()
    seen = np.array([stream.update(c) for c in ds.trajectories()[7]])
    np.testing.assert_allclose(seen, plain, atol=1e-6)  # the adapter starts as the trained model
    # the loss the adapter reports before its first step is that of what was streamed, prior included
    w = gamma(len(seen), 5.0)
    expected = float(-(w / w.sum() * np.log(seen[:, 1] + 1e-12)).sum())
    z, offset = np.array(stream._z), np.array(stream._offset)
    assert offset.shape == (len(seen), 3)
    assert stream.adapter.learn(z, 1, offset) == pytest.approx(expected, rel=1e-6)
    with pytest.raises(ValueError, match="offset"):
        stream.adapter.learn(z, 1, offset[:, :2])


def test_early_stopping_keeps_the_rule_itself_when_training_only_hurts_new_people(tmp_path, capsys):
    from hrc_viz.intent.__main__ import main

    ds = reaches()
    ds.save(tmp_path / "train.npz")
    icfg = default_config().intent
    assert icfg.model.end_point_prior  # the default
    (tmp_path / "wreck.yaml").write_text(  # steps this large only wreck the network
        "intent: {model: {d_model: 16}, train: {lr: 1.0}}\n"
    )
    rc = main(["--config", str(tmp_path / "wreck.yaml"), "train", "--data",
               str(tmp_path / "train.npz"), "--arch", "lstm-noprep", "--out",
               str(tmp_path / "p.pt"), "--epochs", "3", "--patience", "2"])  # fmt: skip
    assert rc == 0
    assert (
        "best epoch 0 (before any epoch: the end-point prior alone) of 2" in capsys.readouterr().out
    )
    info = checkpoint.load(tmp_path / "p.pt")[1]["train"]
    assert info["best_epoch"] == 0 and info["epochs_run"] == 2
    assert info["val_held_out_by"] == "subject"
    prior = info["end_point_prior"]
    assert 0.05 <= prior["gain"] <= 200.0 and 0.005 <= prior["radius_m"] <= 0.64
    model, ckpt = checkpoint.load(tmp_path / "p.pt")
    assert (
        float(model.head.weight.detach().abs().max()) == 0.0
    )  # the kept model is the untrained one
    t = icfg.train
    rule = baselines.fit("end-point", hold_out(ds, t.val_fraction, t.seed, t.val_by)[0])
    got = predict_all(model, ckpt["normalizer"], ds)
    assert all(np.array_equal(g, rule.predict_sequence(t)) for g, t in zip(got, ds.trajectories()))


def test_fit_prior_returns_the_loss_of_what_it_chose_and_beats_the_starting_values():
    ds = reaches(seed=3)
    model, norm = untrained("lstm-noprep", ds, lead=3.0)
    xs = [torch.from_numpy(norm.prepare(t)[0]) for t in ds.trajectories()]
    labels = ds.labels

    def loss() -> float:
        with torch.no_grad():
            total = 0.0
            for x, k in zip(xs, labels):
                ce = torch.nn.functional.cross_entropy(
                    model.prior(x), torch.full((len(x),), int(k)), reduction="none"
                )
                total += float((torch.as_tensor(gamma(len(x), 5.0)) * ce).sum()) / len(x)
            return total / len(xs)

    start = loss()
    fitted = fit_prior(model.prior, xs, labels, 5.0)
    assert fitted == pytest.approx(loss(), rel=1e-4)
    assert fitted < start


def test_the_prior_is_refused_or_said_to_be_off_where_it_cannot_work(tmp_path, capsys):
    with pytest.raises(ValueError, match="LSTM"):
        ModelConfig(arch="transformer", end_point_prior=True, input_dim=6)
    with pytest.raises(ValueError, match="velocity"):
        ModelConfig(arch="lstm", end_point_prior=True, input_dim=3)
    ds = reaches(per_class=3)
    base = default_config().intent
    icfg = dataclasses.replace(
        base,
        normalisation="world",
        model=dataclasses.replace(
            base.model, end_point_prior=True, minimum_jerk_prior=True, d_model=16
        ),
    )
    info = train(ds, None, "lstm-noprep", icfg, str(tmp_path / "w.pt"), epochs=1, progress=False)
    assert (
        "end_point_prior is off" in info["end_point_prior"] and "world" in info["end_point_prior"]
    )
    out = capsys.readouterr().out
    assert "end_point_prior is off" in out and "minimum_jerk_prior is off" in out
    model, ckpt = checkpoint.load(tmp_path / "w.pt")
    assert model.prior is None and not ckpt["model_config"].end_point_prior
    assert not ckpt["model_config"].minimum_jerk_prior


def shifted(ds, by):
    """``ds`` with every sample moved by the vector ``by``: the same people, working elsewhere in the frame."""
    return from_trajectories(
        [t + np.asarray(by) for t in ds.trajectories()],
        ds.labels,
        list(ds.class_names),
        ds.rate_hz,
        subject=ds.subject,
    )


def test_start_velocity_inputs_and_their_prior_do_not_move_with_where_a_person_works(
    tmp_path, streamed_against_batch
):
    """normalisation start-velocity: displacement from the reach's first sample, and the velocity."""
    from hrc_viz.intent.inputs import velocity

    a = np.array([[1.0, 2.0, 0.0], [2.0, 2.0, 0.0], [4.0, 3.0, 0.0], [7.0, 3.0, 0.0], [11.0, 5, 0]])
    sv = Normalizer.fit([a, a * 2.0], "start-velocity")
    x = sv.apply(a)
    assert sv.channels == 6 and sv.mean == (0.0,) * 6
    np.testing.assert_allclose(x[:, :3] * np.asarray(sv.std[:3]), a - a[0], atol=1e-5)
    np.testing.assert_allclose(x[:, 3:] * np.asarray(sv.std[3:]), velocity(a), atol=1e-5)
    np.testing.assert_allclose(sv.apply(a[3:], first=a[0], before=a[:3]), x[3:], atol=1e-6)
    # start-velocity-world: the same six channels first (what the prior reads), world position after
    svw = Normalizer.fit([a, a * 2.0], "start-velocity-world")
    both = svw.apply(a)
    assert svw.channels == 9
    np.testing.assert_allclose(both[:, :6], x, atol=1e-6)
    np.testing.assert_allclose(
        both[:, 6:], Normalizer.fit([a, a * 2.0], "world").apply(a), atol=1e-6
    )

    ds = reaches()
    far = shifted(ds, [0.03, -0.08, 0.0])  # most of the 10 cm between end points
    norm = Normalizer.fit(ds.trajectories(), "start-velocity")
    torch.manual_seed(0)
    cfg = ModelConfig(arch="lstm-noprep", n_classes=3, input_dim=6, end_point_prior=True, **SMALL)
    model = build_model(cfg).eval()
    ends = class_end_points(ds, relative=True)
    model.prior.set_geometry(ends, norm.mean, norm.std, 3.0)
    here, there = predict_all(model, norm, ds), predict_all(model, norm, far)
    assert all(np.array_equal(h, t) for h, t in zip(here, there))
    # at the end of a reach the rule names the class whose mean displacement is nearest to where the
    # hand is heading (3 samples ahead at its velocity)
    ahead = [t[-1] - t[0] + 3 * velocity(t)[-1] for t in far.trajectories()]
    last = [np.argmin(np.linalg.norm(h - ends, axis=1)) for h in ahead]
    assert [p[-1] for p in there] == last
    assert np.mean(np.array(last) == far.labels) > 0.9
    # the check can fail: the world-frame prior sends the shifted people to the wrong end points
    world, _ = untrained("lstm-noprep", ds, lead=3.0)
    vel = Normalizer.fit(ds.trajectories(), "velocity")
    moved = [p[-1] for p in predict_all(world, vel, far)]
    assert np.mean(np.array(moved) == far.labels) < 0.5

    for mode in ("start-velocity", "start-velocity-world"):  # both put displacements first
        icfg = default_config().intent
        icfg = dataclasses.replace(
            icfg,
            normalisation=mode,
            model=dataclasses.replace(icfg.model, end_point_prior=True, d_model=16),
        )
        train(ds, None, "lstm-noprep", icfg, str(tmp_path / f"{mode}.pt"), epochs=1, patience=5,
              progress=False)  # fmt: skip
        model, ckpt = checkpoint.load(tmp_path / f"{mode}.pt")
        assert ckpt["normalizer"].mode == mode and model.prior is not None
        t = icfg.train
        kept, _ = hold_out(ds, t.val_fraction, t.seed, t.val_by)
        np.testing.assert_allclose(
            model.prior.end_points.numpy(), class_end_points(kept, relative=True), atol=1e-6
        )
        with torch.no_grad():
            model.head.weight.normal_(0.0, 0.5)
        traj = far.trajectories()[4].astype(np.float64)
        traj[[0, 6]] = np.nan
        assert streamed_against_batch(model, ckpt, traj)[0] < 1e-5


def people(frame_moves: bool, n_subjects: int = 4, seed: int = 0):
    """Reaches of ``n_subjects`` people to three end points 10 cm apart.  Each person starts 6 cm from the
    others; with ``frame_moves`` their end points move with them (each works elsewhere in the frame)."""
    rng = np.random.default_rng(seed)
    trajs, labels, subjects = [], [], []
    for s in range(n_subjects):
        where = rng.uniform(-0.06, 0.06, 3) * [1.0, 1.0, 0.0]
        for k in range(3):
            for _ in range(5):
                u = np.linspace(0.0, 1.0, int(rng.integers(20, 35)))
                mj = 10 * u**3 - 15 * u**4 + 6 * u**5
                start = where + rng.normal(0.0, 0.01, 3)
                end = ENDS[k] + (where if frame_moves else 0.0) + rng.normal(0.0, 0.005, 3)
                trajs.append(start + (end - start) * mj[:, None])
                labels.append(k)
                subjects.append(s)
    return from_trajectories(trajs, labels, ["a", "b", "c"], 30.0, subject=subjects)


@pytest.mark.parametrize("frame_moves, want", [(False, "velocity"), (True, "start-velocity-world")])
def test_normalisation_auto_picks_the_frame_whose_rule_holds_on_held_out_people(
    tmp_path, capsys, frame_moves, want
):
    from hrc_viz.intent.training import choose_frame

    ds = people(frame_moves)
    t = default_config().intent.train
    kept, val = hold_out(ds, t.val_fraction, t.seed, t.val_by)
    assert not set(kept.subject) & set(val.subject)  # whole people held out
    mode, why = choose_frame(kept, val, 5.0, torch.device("cpu"))
    assert mode == want, why
    losses = why["held_out_loss"]
    assert min(losses, key=losses.get) == want and losses[want] < 0.8 * max(losses.values())

    auto_trains_what_the_named_mode_does(ds, want, tmp_path, capsys)


def auto_trains_what_the_named_mode_does(ds, want: str, tmp_path, capsys) -> None:
    """``train`` with ``normalisation: auto`` on ``ds`` says and keeps ``want``, and its model is
    the one that mode trains when named: choosing draws no random numbers."""
    from hrc_viz.intent.__main__ import main

    ds.save(tmp_path / "train.npz")
    (tmp_path / "auto.yaml").write_text("intent: {normalisation: auto, model: {d_model: 16}}\n")
    rc = main(["--config", str(tmp_path / "auto.yaml"), "train", "--data",
               str(tmp_path / "train.npz"), "--arch", "lstm-noprep", "--out",
               str(tmp_path / "a.pt"), "--epochs", "1"])  # fmt: skip
    assert rc == 0 and f"normalisation auto: {want} (" in capsys.readouterr().out
    model, ckpt = checkpoint.load(tmp_path / "a.pt")
    assert ckpt["normalizer"].mode == want and model.prior is not None
    assert ckpt["train"]["normalisation_auto"]["chosen"] == want
    (tmp_path / "named.yaml").write_text(
        f"intent: {{normalisation: {want}, model: {{d_model: 16}}}}\n"
    )
    main(["--config", str(tmp_path / "named.yaml"), "train", "--data", str(tmp_path / "train.npz"),
          "--arch", "lstm-noprep", "--out", str(tmp_path / "n.pt"), "--epochs", "1"])  # fmt: skip
    named = checkpoint.load(tmp_path / "n.pt")[0].state_dict()
    assert all(torch.equal(v, named[k]) for k, v in model.state_dict().items())


def test_normalisation_auto_without_people_held_out_for_early_stopping(tmp_path, capsys):
    from hrc_viz.intent.training import WORLD_MARGIN, choose_frame

    one = people(False, n_subjects=1)  # one person: a random share is all validation can be
    t = default_config().intent.train
    kept, val = hold_out(one, t.val_fraction, t.seed, t.val_by)
    mode, why = choose_frame(kept, val, 5.0, torch.device("cpu"))
    assert mode == "start-velocity-world" and "names 1 person and none is held out" in why["why"]
    unnamed_one = dataclasses.replace(one, subject=None)
    kept, val = hold_out(unnamed_one, t.val_fraction, t.seed, t.val_by)
    mode, why = choose_frame(kept, val, 5.0, torch.device("cpu"))
    assert mode == "start-velocity-world" and "names no people" in why["why"]
    loss = why["held_out_loss"]  # world a little better within one person: not enough to say
    assert 0 < 1 - loss["velocity"] / loss["start-velocity-world"] < WORLD_MARGIN
    # several people in one file without their names: a random share mixes them, and where they
    # start in different places but share the targets, world end points are clearly better there
    unnamed = dataclasses.replace(people(False), subject=None)
    kept, val = hold_out(unnamed, t.val_fraction, t.seed, t.val_by)
    mode, why = choose_frame(kept, val, 5.0, torch.device("cpu"))
    assert mode == "velocity" and "targets stay put" in why["why"], why
    auto_trains_what_the_named_mode_does(unnamed, "velocity", tmp_path, capsys)
    # two people: too few to hold one out for early stopping, so the rule is fitted on each and
    # scored on the other (6 cm apart here), in both kinds of population
    for moves, want in ((False, "velocity"), (True, "start-velocity-world")):
        two = people(moves, n_subjects=2, seed=2)
        kept, val = hold_out(two, t.val_fraction, t.seed, t.val_by)
        mode, why = choose_frame(kept, val, 5.0, torch.device("cpu"))
        assert mode == want and "fitted on each (0, 1) and scored on the other" in why["why"]
        loss = why["held_out_loss"]
        assert loss[want] < 0.2 * max(loss.values())
    # ... unless one of them lacks a class: then there is no rule to fit on them
    lacking = two.subset(np.flatnonzero((two.subject == 0) | (two.labels != 2)))
    kept, val = hold_out(lacking, t.val_fraction, t.seed, t.val_by)
    mode, why = choose_frame(kept, val, 5.0, torch.device("cpu"))
    assert mode == "start-velocity-world" and "names 2 people and none is held out" in why["why"]
    # the same recordings said to be one person's: then nothing says how another person works
    said_one = dataclasses.replace(unnamed, subject=np.zeros(len(unnamed), np.int64))
    kept, val = hold_out(said_one, t.val_fraction, t.seed, t.val_by)
    assert choose_frame(kept, val, 5.0, torch.device("cpu"))[0] == "start-velocity-world"
    # ... and where each person's targets move with them, displacements stay
    unnamed = dataclasses.replace(people(True), subject=None)
    kept, val = hold_out(unnamed, t.val_fraction, t.seed, t.val_by)
    assert choose_frame(kept, val, 5.0, torch.device("cpu"))[0] == "start-velocity-world"
    # the same kind of reaches with people to hold out give velocity: the answer above is the rule's
    many = people(False)
    kept, val = hold_out(many, t.val_fraction, t.seed, t.val_by)
    assert choose_frame(kept, val, 5.0, torch.device("cpu"))[0] == "velocity"
    with pytest.raises(ValueError, match="auto"):
        Normalizer.fit(one.trajectories(), "auto")
