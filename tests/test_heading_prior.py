"""The heading term of the end-point prior: alone it is the heading rule; it streams exactly; the fit
uses it where it pays; training says when it cannot be used."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from hrc_viz.config import default_config
from hrc_viz.data.format import FRACTIONS, from_trajectories, prefix_length
from hrc_viz.intent import baselines, checkpoint
from hrc_viz.intent.evaluate import predict_all
from hrc_viz.intent.inputs import Normalizer
from hrc_viz.intent.models import ModelConfig, build_model
from hrc_viz.intent.training import class_end_points, fit_prior, prior_loss

SMALL = dict(conv_channels=(8, 16), d_model=16)
# five targets 20 degrees apart, the middle one nearest the start and the outer ones farthest (as on
# a grid): early in a reach the end point nearest the hand is the middle one, whichever the target
ANGLES = np.radians([-40.0, -20.0, 0.0, 20.0, 40.0])
ENDS = (
    np.array([0.32, 0.26, 0.18, 0.26, 0.32])[:, None]
    * np.c_[np.cos(ANGLES), np.sin(ANGLES), np.zeros(5)]
)


def straight(person: int, per_class: int = 6, seed: int = 0):
    """Straight minimum-jerk reaches of one person to the five targets.  Person 1 starts 8 cm
    elsewhere, reaches 1.4 times faster and to targets 15 % nearer: only the direction carries over."""
    rng = np.random.default_rng([seed, person])
    where = np.array([0.0, 0.08, 0.0]) * person
    scale, samples = (1.0, (28, 36)) if person == 0 else (0.85, (20, 26))
    trajs, labels = [], []
    for k in range(len(ENDS)):
        for _ in range(per_class):
            u = np.linspace(0.0, 1.0, int(rng.integers(*samples)))
            mj = 10 * u**3 - 15 * u**4 + 6 * u**5
            start = where + rng.normal(0.0, 0.005, 3)
            end = start + scale * ENDS[k] + rng.normal(0.0, 0.01, 3)
            trajs.append(start + (end - start) * mj[:, None] + rng.normal(0.0, 0.001, (len(u), 3)))
            labels.append(k)
    names = [f"t{k}" for k in range(len(ENDS))]
    return from_trajectories(trajs, labels, names, 30.0, subject=[person] * len(trajs))


def prior_model(ds, heading: bool = True, ends=None, arch: str = "lstm-noprep"):
    """An untrained LSTM with the prior (and its heading term) on ``ds``'s displacements."""
    norm = Normalizer.fit(ds.trajectories(), "start-velocity")
    torch.manual_seed(0)
    cfg = ModelConfig(arch=arch, n_classes=ds.n_classes, input_dim=6, end_point_prior=True,
                      heading_prior=heading, **SMALL)  # fmt: skip
    model = build_model(cfg).eval()
    ends = class_end_points(ds, relative=True) if ends is None else ends
    model.prior.set_geometry(ends, norm.mean, norm.std, 3.0)
    return model, norm


@pytest.mark.parametrize("arch", ["lstm", "lstm-noprep"])
def test_the_heading_term_alone_predicts_what_the_heading_baseline_does(arch):
    ds = straight(0)
    rule = baselines.fit("heading", ds)
    model, norm = prior_model(ds, arch=arch)
    with torch.no_grad():
        model.prior.log_gain.fill_(-60.0)  # the end-point term silenced: e^-60 of the heading's
        model.prior.log_heading_gain.fill_(0.0)
    got = predict_all(model, norm, ds)
    want = [rule.predict_sequence(t) for t in ds.trajectories()]
    # from the second sample on: at the first the hand has not moved and the rule names the most
    # common class, the term gives every class 0
    assert all(np.array_equal(g[1:], w[1:]) for g, w in zip(got, want))
    # the comparison can fail: the term pointed at the world end points instead of the displacements
    wrong, _ = prior_model(ds, ends=class_end_points(ds) + [0.0, 0.4, 0.0], arch=arch)
    with torch.no_grad():
        wrong.prior.log_gain.fill_(-60.0)
    assert not all(np.array_equal(g[1:], w[1:]) for g, w in zip(predict_all(wrong, norm, ds), want))


def test_the_heading_term_is_unsure_before_the_hand_has_moved_and_sure_once_it_has():
    model, norm = prior_model(straight(0))
    with torch.no_grad():
        model.prior.log_gain.fill_(-60.0)
        model.prior.log_heading_gain.fill_(np.log(20.0))
        model.prior.log_heading_radius.fill_(np.log(0.02))
    still = norm.apply(np.zeros((3, 3)))[-1]
    moved = norm.apply(np.array([[0.0, 0.0, 0.0], [0.05, 0.0, 0.0], [0.10, 0.0, 0.0]]))[-1]
    p_still, p_moved = (
        torch.softmax(model.prior(torch.from_numpy(x)), 0).detach().numpy() for x in (still, moved)
    )
    np.testing.assert_allclose(p_still, 0.2, atol=1e-6)  # five classes, no way yet: uniform
    assert np.argmax(p_moved) == 2 and p_moved[2] > 0.5  # straight ahead: the middle target


def test_a_model_with_the_heading_term_streams_exactly_and_round_trips(
    tmp_path, streamed_against_batch
):
    from hrc_viz.intent.training import train

    ds = straight(0, per_class=4)
    icfg = default_config().intent
    icfg = dataclasses.replace(
        icfg,
        normalisation="start-velocity-world",
        model=dataclasses.replace(icfg.model, heading_prior=True, d_model=16),
    )
    info = train(ds, None, "lstm", icfg, str(tmp_path / "h.pt"), epochs=1, progress=False)
    assert set(info["heading_prior"]) == {"gain", "radius_m"}
    model, ckpt = checkpoint.load(tmp_path / "h.pt")
    assert ckpt["model_config"].heading_prior and model.prior.heading
    saved = ckpt["train"]["heading_prior"]
    assert saved["gain"] == pytest.approx(
        float(model.prior.log_heading_gain.detach().exp()), rel=1e-3
    )
    with torch.no_grad():  # the network has a say as well, so streaming must add all three parts
        model.head.weight.normal_(0.0, 0.5)
    traj = straight(1).trajectories()[3].astype(np.float64)
    traj[[0, 5, 6]] = np.nan
    gap, stream, ref = streamed_against_batch(model, ckpt, traj)
    assert gap < 1e-5
    # the check can fail: a stream whose heading term is dropped differs
    stream.prior.heading = None
    stream.reset()
    stream.update(traj[0])
    off = np.array([stream.update(c) for c in traj[1:]])
    assert float(np.abs(off - ref).max()) > 1e-3


def accuracy_at(model, norm, ds) -> np.ndarray:
    got = predict_all(model, norm, ds)
    return np.array(
        [
            np.mean([g[prefix_length(len(g), f) - 1] == k for g, k in zip(got, ds.labels)])
            for f in FRACTIONS
        ]
    )


def test_fit_prior_uses_the_heading_term_where_direction_tells_the_targets_apart_early():
    train_ds, new_person = straight(0), straight(1)
    xs = lambda norm, ds: [torch.from_numpy(norm.prepare(t)[0]) for t in ds.trajectories()]  # noqa: E731
    plain, norm = prior_model(train_ds, heading=False)
    plain_loss = fit_prior(plain.prior, xs(norm, train_ds), train_ds.labels, 5.0)
    both, _ = prior_model(train_ds)
    both_loss = fit_prior(both.prior, xs(norm, train_ds), train_ds.labels, 5.0)
    # the loss returned is that of the values set, and the second term lowers it
    assert both_loss == pytest.approx(
        prior_loss(both.prior, xs(norm, train_ds), train_ds.labels, 5.0), rel=1e-4
    )
    assert both_loss < 0.9 * plain_loss
    # on the other person, early in the reach: the end-point rule still sees the hand nearest
    # whatever is nearest the start, the heading term already sees which way it goes
    a_plain, a_both = accuracy_at(plain, norm, new_person), accuracy_at(both, norm, new_person)
    assert a_both[2:5].mean() > a_plain[2:5].mean() + 0.2, (a_plain, a_both)  # 30-50 %
    assert a_both[-1] >= 0.9  # and the reach still ends right


def test_the_heading_term_is_refused_or_said_to_be_off_where_it_cannot_work(tmp_path, capsys):
    from hrc_viz.intent.training import train

    with pytest.raises(ValueError, match="needs end_point_prior"):
        ModelConfig(arch="lstm", input_dim=6, heading_prior=True)
    ds = straight(0, per_class=3)
    base = default_config().intent
    assert not base.model.heading_prior  # off by default
    icfg = dataclasses.replace(
        base,
        normalisation="velocity",  # world positions: no displacement for the term to read
        model=dataclasses.replace(base.model, heading_prior=True, d_model=16),
    )
    info = train(ds, None, "lstm-noprep", icfg, str(tmp_path / "v.pt"), epochs=1, progress=False)
    assert "heading_prior is off" in info["heading_prior"] and "velocity" in info["heading_prior"]
    assert "heading_prior is off" in capsys.readouterr().out
    model, ckpt = checkpoint.load(tmp_path / "v.pt")
    assert model.prior is not None and not model.prior.heading
    # a checkpoint written before the term existed has no key for it: it loads without the term
    d = ckpt["model_config"].as_dict()
    del d["heading_prior"]
    assert not ModelConfig.from_dict(d).heading_prior
