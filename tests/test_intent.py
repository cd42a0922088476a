"""Intention networks: exact prefix outputs, the receptive field, streaming = batch, checkpoints, loss, metrics."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from hrc_viz.data.format import from_trajectories
from hrc_viz.intent import checkpoint
from hrc_viz.intent.evaluate import metrics, settle_fraction
from hrc_viz.intent.inputs import Normalizer, forward_fill, gamma
from hrc_viz.intent.models import ARCHS, ModelConfig, build_model
from hrc_viz.intent.prefixes import prefix_logits
from hrc_viz.intent.streaming import StreamingPredictor
from hrc_viz.intent.training import batch_loss

SMALL = dict(
    conv_channels=(8, 16), d_model=32, tf_head_dim=32, tf_ff=32, pf_d_model=16, pf_ff=16, pf_mlp=16
)
VARIANTS = [(a, {}) for a in ARCHS] + [
    ("lstm", {"prep_mode": "causal"}),
    ("transformer", {"prep_mode": "causal", "tf_attention": "causal"}),
]


def small_model(arch: str, **extra):
    torch.manual_seed(0)
    cfg = ModelConfig(arch=arch, **SMALL, **extra)
    return build_model(cfg).eval(), cfg


def own_prefix(model, arch: str, x: torch.Tensor, n: int) -> torch.Tensor:
    xb = x[:n][None]
    return model(xb)[0, -1] if arch.startswith("lstm") else model(xb, torch.tensor([n]))[0]


@pytest.mark.parametrize("arch, extra", VARIANTS)
def test_prefix_outputs_equal_each_prefix_run_on_its_own(arch, extra):
    model, _ = small_model(arch, **extra)
    g = torch.Generator().manual_seed(1)
    xs = [torch.randn(45, 3, generator=g), torch.randn(20, 3, generator=g)]
    pairs = [(b, n) for b, x in enumerate(xs) for n in range(1, len(x) + 1)]
    with torch.no_grad():
        got = prefix_logits(model, xs, pairs)
        ref = torch.stack([own_prefix(model, arch, xs[b], n) for b, n in pairs])
    assert float((got - ref).abs().max()) < 1e-5


def test_one_pass_is_wrong_for_the_centred_lstm():
    """The shortcut the exact scheme avoids: with look-ahead, step n-1 of one pass is not prefix n."""
    model, _ = small_model("lstm")
    x = torch.randn(40, 3, generator=torch.Generator().manual_seed(2))
    with torch.no_grad():
        one_pass = model(x[None])[0]
        ref = torch.stack([own_prefix(model, "lstm", x, n) for n in range(1, 41)])
    assert float((one_pass[:-1] - ref[:-1]).abs().max()) > 1e-3
    assert float((one_pass[-1] - ref[-1]).abs().max()) < 1e-5  # the full sequence agrees


@pytest.mark.parametrize("mode, changed", [("centred", 16), ("causal", 1)])
def test_preprocessing_right_receptive_field(mode, changed):
    model, cfg = small_model("lstm", prep_mode=mode)
    x = torch.randn(50, 3, generator=torch.Generator().manual_seed(3))
    with torch.no_grad():
        a = model.front(x[None, :40])[0]
        b = model.front(x[None, :41])[0, :40]  # one more sample arrives
    moved = torch.nonzero((a - b).abs().amax(dim=1) > 1e-7).flatten()
    assert (
        len(moved) == changed - 1
    )  # of the old outputs, the last changed-1 move (plus the new one: changed)
    assert cfg.lookahead + 1 == changed


@pytest.mark.parametrize("arch, extra", VARIANTS)
def test_streaming_equals_full_prefix_processing(arch, extra):
    model, cfg = small_model(arch, **extra)
    rng = np.random.default_rng(4)
    traj = np.cumsum(rng.normal(0.0, 0.02, (50, 3)), axis=0)
    norm = Normalizer.fit([traj], "world")
    stream = StreamingPredictor(model, cfg, norm)
    x = torch.from_numpy(norm.apply(traj))
    with torch.no_grad():
        for n, c in enumerate(traj, start=1):
            p = stream.update(c)
            ref = torch.softmax(own_prefix(model, arch, x, n), dim=0).numpy()
            assert np.abs(p - ref).max() < 1e-5, f"step {n}"
    stream.reset()
    with torch.no_grad():
        first = torch.softmax(own_prefix(model, arch, x, 1), 0).numpy()
    assert np.abs(stream.update(traj[0]) - first).max() < 1e-5


@pytest.mark.parametrize("arch, extra", VARIANTS)
def test_catching_up_in_one_pass_is_updating_sample_by_sample(arch, extra):
    """What the supervisor hands over at onset (``catch_up``): the last p and every later update
    as with one update per sample, a missing sample among them; with 0 or 1 samples too."""
    model, cfg = small_model(arch, **extra)
    rng = np.random.default_rng(6)
    traj = np.cumsum(rng.normal(0.0, 0.02, (40, 3)), axis=0)
    traj[5] = np.nan
    norm = Normalizer.fit([traj[6:]], "velocity" if extra.get("end_point_prior") else "world")
    for k in (0, 1, 22):
        one, each = StreamingPredictor(model, cfg, norm), StreamingPredictor(model, cfg, norm)
        p = one.catch_up(traj[:k])
        ref = [each.update(c) for c in traj[:k]] or [each.p]
        assert np.abs(p - ref[-1]).max() < 1e-6, (arch, k)
        for n, c in enumerate(traj[k:], start=k):
            assert np.abs(one.update(c) - each.update(c)).max() < 1e-6, (arch, k, n)


def test_streaming_nan_policy():
    model, cfg = small_model("lstm")
    rng = np.random.default_rng(5)
    traj = np.cumsum(rng.normal(0.0, 0.02, (30, 3)), axis=0)
    norm = Normalizer.fit([traj], "world")
    stream = StreamingPredictor(model, cfg, norm)
    np.testing.assert_allclose(stream.update(np.full(3, np.nan)), 0.25)  # nothing seen yet: uniform
    with_gap = traj.copy()
    with_gap[10:13] = np.nan
    filled, _ = forward_fill(with_gap)
    ref = StreamingPredictor(model, cfg, norm)
    for c, f in zip(with_gap, filled):
        np.testing.assert_allclose(stream.update(c), ref.update(f), atol=1e-7)
    with pytest.raises(ValueError, match="all finite or all NaN"):
        stream.update(np.array([0.0, np.nan, 0.0]))


def test_gamma_weights():
    g = gamma(11, 5.0)
    assert g[0] == pytest.approx(1 / (1 + np.exp(0.5)))
    assert g[-1] == pytest.approx(1 / (1 + np.exp(-5.0 + 0.5)))
    assert np.all(np.diff(g) > 0)
    assert gamma(1, 5.0).shape == (1,)


def test_sampled_prefix_loss_is_unbiased():
    model, cfg = small_model("pf")
    g = torch.Generator().manual_seed(6)
    xs = [torch.randn(30, 3, generator=g), torch.randn(18, 3, generator=g)]
    labels = np.array([1, 2])
    rng = np.random.default_rng(0)
    with torch.no_grad():
        exact = float(batch_loss(model, cfg, xs, labels, 5.0, 0, rng))
        sampled = np.mean(
            [float(batch_loss(model, cfg, xs, labels, 5.0, 4, rng)) for _ in range(400)]
        )
    assert sampled == pytest.approx(exact, rel=0.02)


def test_checkpoint_round_trip_and_clear_errors(tmp_path):
    model, cfg = small_model("lstm")
    norm = Normalizer("world", (0.0, 0.0, 0.0), (1.0, 1.0, 1.0))
    checkpoint.save(
        tmp_path / "m.pt", model, cfg, norm, ["a", "b", "c", "d"], 30.0, {"budget": None}
    )
    back, ckpt = checkpoint.load(tmp_path / "m.pt")
    assert ckpt["model_config"] == cfg and ckpt["normalizer"] == norm
    x = torch.randn(1, 20, 3)
    with torch.no_grad():
        assert torch.equal(back(x), model(x))
    with pytest.raises(checkpoint.CheckpointError, match="holds a 'lstm' model, expected 'pf'"):
        checkpoint.load(tmp_path / "m.pt", arch="pf")
    raw = torch.load(tmp_path / "m.pt", weights_only=True)
    raw["model_config"]["d_model"] = 64
    torch.save(raw, tmp_path / "bad.pt")
    with pytest.raises(checkpoint.CheckpointError, match="weights do not fit a 'lstm' model"):
        checkpoint.load(tmp_path / "bad.pt")
    (tmp_path / "junk.pt").write_bytes(b"not a model")
    with pytest.raises(checkpoint.CheckpointError, match="not a readable"):
        checkpoint.load(tmp_path / "junk.pt")
    torch.save({"weights": 1}, tmp_path / "other.pt")
    with pytest.raises(checkpoint.CheckpointError, match="not an hrc_viz model checkpoint"):
        checkpoint.load(tmp_path / "other.pt")


def test_settle_fraction_and_metrics():
    assert settle_fraction(np.array([False, True, True, True])) == 0.5
    assert settle_fraction(np.array([True, False, True, True])) == 0.75
    assert settle_fraction(np.array([True, True, False])) is None
    preds = [np.array([0, 0, 1, 1, 1, 1, 1, 1, 1, 1]), np.array([2] * 10)]
    m = metrics(preds, np.array([1, 3]))
    assert m["accuracy_at"][0] == 0.0 and m["accuracy_at"][2] == 0.5 and m["accuracy_at"][9] == 0.5
    assert m["settle"]["median"] == 0.3 and m["settle"]["never"] == 0.5


def test_normalizer_modes():
    a = np.array([[1.0, 2.0, 3.0], [2.0, 2.0, 3.0], [3.0, 2.0, 3.0]])
    world = Normalizer.fit([a], "world")
    np.testing.assert_allclose(world.apply(a)[:, 0], [-1.2247449, 0.0, 1.2247449], atol=1e-6)
    start = Normalizer.fit([a, a + 10.0], "start")
    np.testing.assert_allclose(
        start.prepare(a + 10.0)[0], start.prepare(a)[0]
    )  # where it starts does not matter
    with pytest.raises(ValueError, match="normalisation mode"):
        Normalizer.fit([a], "polar")


def test_dataset_of_any_class_count_trains(tmp_path):
    from hrc_viz.config import default_config
    from hrc_viz.intent.training import train

    rng = np.random.default_rng(7)
    trajs, labels = [], []
    for j in range(24):
        k = j % 3
        t = np.linspace(0, 1, 12 + j % 5)[:, None]
        trajs.append(t * np.array([1.0, k - 1.0, 0.0]) + rng.normal(0, 0.01, (len(t), 3)))
        labels.append(k)
    ds = from_trajectories(trajs, labels, ["l", "m", "r"], 10.0)
    info = train(
        ds,
        None,
        "lstm-noprep",
        default_config().intent,
        str(tmp_path / "m.pt"),
        epochs=3,
        patience=3,
        progress=False,
        model_overrides={"d_model": 16},
    )
    assert info["epochs_run"] == 3 and info["val_held_out_from_train"]
    model, ckpt = checkpoint.load(tmp_path / "m.pt")
    assert model.cfg.n_classes == 3 and ckpt["rate_hz"] == 10.0
    assert info["log"][-1]["train_loss"] < info["log"][0]["train_loss"]


def test_one_pass_training_loss_equals_the_per_prefix_loss():
    """For the one-pass variants the shortcut gives the same loss as computing every prefix on its own."""
    for arch, extra in (
        ("lstm", {"prep_mode": "causal"}),
        ("transformer", {"prep_mode": "causal", "tf_attention": "causal"}),
    ):
        model, cfg = small_model(arch, **extra)
        g = torch.Generator().manual_seed(8)
        xs = [torch.randn(22, 3, generator=g), torch.randn(13, 3, generator=g)]
        labels = np.array([0, 3])
        with torch.no_grad():
            fast = float(batch_loss(model, cfg, xs, labels, 5.0, 0, np.random.default_rng(0)))
            pairs = [(b, n) for b, x in enumerate(xs) for n in range(1, len(x) + 1)]
            ce = torch.nn.functional.cross_entropy(
                prefix_logits(model, xs, pairs),
                torch.tensor([int(labels[b]) for b, _ in pairs]),
                reduction="none",
            )
            w = torch.tensor(
                [gamma(len(xs[b]), 5.0)[n - 1] / len(xs[b]) for b, n in pairs], dtype=torch.float32
            )
            slow = float((w * ce).sum() / len(xs))
        assert fast == pytest.approx(slow, rel=1e-5), arch


def test_both_representations_side_by_side_stream_exactly_and_train(tmp_path):
    """normalisation both: 6 channels (world, then start-relative), the same in training and streaming."""
    a = np.array([[1.0, 2.0, 3.0], [2.0, 2.0, 3.0], [3.0, 2.0, 3.0]])
    both = Normalizer.fit([a, a + 10.0], "both")
    world, start = Normalizer.fit([a, a + 10.0], "world"), Normalizer.fit([a, a + 10.0], "start")
    assert both.channels == 6 and world.channels == 3
    np.testing.assert_allclose(both.apply(a), np.c_[world.apply(a), start.apply(a)], atol=1e-6)
    for arch, extra in (("lstm", {}), ("lstm-noprep", {}), ("pf", {})):
        model, cfg = small_model(arch, input_dim=6, **extra)
        rng = np.random.default_rng(5)
        traj = np.cumsum(rng.normal(0.0, 0.02, (30, 3)), axis=0) + 1.0
        norm = Normalizer.fit([traj], "both")
        stream = StreamingPredictor(model, cfg, norm)
        x = torch.from_numpy(norm.apply(traj))
        with torch.no_grad():
            for n, c in enumerate(traj, start=1):
                ref = torch.softmax(own_prefix(model, arch, x, n), dim=0).numpy()
                assert np.abs(stream.update(c) - ref).max() < 1e-5, (arch, n)
    model, ckpt = trained_with(tmp_path, "both")
    assert model.cfg.input_dim == 6 and ckpt["normalizer"].channels == 6


def trained_with(tmp_path, normalisation: str):
    """A one-epoch lstm-noprep trained with ``normalisation``, loaded back from its checkpoint."""
    from hrc_viz.config import default_config
    from hrc_viz.intent.training import train

    icfg = dataclasses.replace(default_config().intent, normalisation=normalisation)
    trajs = [np.linspace(0, 1, 12)[:, None] * np.array([1.0, k - 1.0, 0.0]) for k in (0, 1, 2) * 6]
    ds = from_trajectories(trajs, [0, 1, 2] * 6, ["l", "m", "r"], 10.0)
    path = str(tmp_path / f"{normalisation}.pt")
    train(ds, None, "lstm-noprep", icfg, path, epochs=1, progress=False,
          model_overrides={"d_model": 16})  # fmt: skip
    return checkpoint.load(path)


def test_velocity_representation_is_causal_streams_exactly_and_trains(tmp_path):
    """normalisation velocity: world xyz and the mean displacement per sample over the last 3 samples."""
    from hrc_viz.intent.inputs import VELOCITY_WINDOW, velocity

    a = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [3.0, 0.0, 0.0], [6.0, 0.0, 0.0], [10.0, 0, 0]])
    v = velocity(a)[:, 0]
    assert VELOCITY_WINDOW == 3
    np.testing.assert_allclose(v, [0.0, 1.0, 1.5, 2.0, 3.0])  # (a_n - a_max(n-3,0)) / (n - that)
    vel = Normalizer.fit([a, a * 2.0], "velocity")
    world = Normalizer.fit([a, a * 2.0], "world")
    x = vel.apply(a)
    assert vel.channels == 6
    np.testing.assert_allclose(x[:, :3], world.apply(a), atol=1e-6)
    np.testing.assert_allclose(x[:, 3] * vel.std[3], v, atol=1e-5)
    # the rows of a later part of the reach, given the samples before it, equal the whole reach's rows
    np.testing.assert_allclose(vel.apply(a[3:], first=a[0], before=a[:3]), x[3:], atol=1e-6)

    for arch, extra in (
        ("lstm", {}),
        ("lstm-noprep", {}),
        ("transformer", {"prep_mode": "causal"}),
    ):
        model, cfg = small_model(arch, input_dim=6, **extra)
        rng = np.random.default_rng(6)
        traj = np.cumsum(rng.normal(0.0, 0.02, (30, 3)), axis=0) + 1.0
        traj[[0, 7, 8, 20]] = np.nan  # missing samples: a leading one and inside
        norm = Normalizer.fit([traj], "velocity")
        stream = StreamingPredictor(model, cfg, norm)
        prepared, lead = norm.prepare(traj)
        x = torch.from_numpy(prepared)
        assert lead == 1
        with torch.no_grad():
            assert np.allclose(stream.update(traj[0]), 0.25)  # nothing seen yet: uniform
            for n, c in enumerate(traj[1:], start=1):
                ref = torch.softmax(own_prefix(model, arch, x, n), dim=0).numpy()
                assert np.abs(stream.update(c) - ref).max() < 1e-5, (arch, n)
    model, ckpt = trained_with(tmp_path, "velocity")
    assert model.cfg.input_dim == 6 and ckpt["normalizer"].mode == "velocity"


def test_goals_representation_adds_the_distance_to_each_class_end_point_and_streams_exactly(
    tmp_path,
):
    """normalisation goals: velocity, then per class the distance from the hand 3 samples ahead to its end."""
    a = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [2.0, 0.0, 0.0], [3.0, 0.0, 0.0]])
    b = np.array([[0.0, 0.0, 0.0], [0.0, 2.0, 0.0], [0.0, 4.0, 0.0]])
    with pytest.raises(ValueError, match="labels"):
        Normalizer.fit([a, b], "goals")
    goals = Normalizer.fit([a, b], "goals", labels=[0, 1])
    vel = Normalizer.fit([a, b], "velocity")
    assert goals.channels == 8 and goals.end_points == ((3.0, 0, 0), (0, 4.0, 0))
    x = goals.apply(a)
    np.testing.assert_allclose(x[:, :6], vel.apply(a), atol=1e-6)
    # at a's third sample (2, 0, 0), velocity 1 per sample: 3 samples ahead is (5, 0, 0)
    d = x[2, 6:] * np.asarray(goals.std[6:]) + np.asarray(goals.mean[6:])
    np.testing.assert_allclose(d, [2.0, np.hypot(5.0, 4.0)], atol=1e-5)
    back = Normalizer.from_dict(goals.as_dict())
    assert back == goals

    rng = np.random.default_rng(9)
    trajs = [np.cumsum(rng.normal(0.0, 0.02, (25, 3)), axis=0) + k for k in (0.0, 1.0, 2.0, 3.0)]
    norm = Normalizer.fit(trajs, "goals", labels=[0, 1, 2, 3])
    traj = trajs[2].copy()
    traj[[0, 5, 6]] = np.nan
    for arch in ("lstm", "lstm-noprep"):
        model, cfg = small_model(arch, input_dim=norm.channels)
        stream = StreamingPredictor(model, cfg, norm)
        prepared, lead = norm.prepare(traj)
        x = torch.from_numpy(prepared)
        with torch.no_grad():
            stream.update(traj[0])
            for n, c in enumerate(traj[1:], start=1):
                ref = torch.softmax(own_prefix(model, arch, x, n), dim=0).numpy()
                assert np.abs(stream.update(c) - ref).max() < 1e-5, (arch, n)
    model, ckpt = trained_with(tmp_path, "goals")
    assert model.cfg.input_dim == 6 + 3 and ckpt["normalizer"].mode == "goals"


def test_model_size_and_dropout_come_from_the_config_and_stream_exactly(tmp_path):
    """intent.model sets the width, depth and dropout of what train builds; dropout acts only in training."""
    from hrc_viz.config import default_config
    from hrc_viz.intent.training import train

    base = default_config().intent
    assert (base.model.d_model, base.model.lstm_layers, base.model.dropout) == (256, 3, 0.0)
    icfg = dataclasses.replace(
        base, model=dataclasses.replace(base.model, d_model=12, lstm_layers=2, dropout=0.5)
    )
    trajs = [np.linspace(0, 1, 12)[:, None] * np.array([1.0, k - 1.0, 0.0]) for k in (0, 1, 2) * 6]
    ds = from_trajectories(trajs, [0, 1, 2] * 6, ["l", "m", "r"], 10.0)
    train(ds, None, "lstm", icfg, str(tmp_path / "m.pt"), epochs=1, progress=False)
    model, ckpt = checkpoint.load(tmp_path / "m.pt")
    cfg = ckpt["model_config"]
    assert (cfg.d_model, cfg.lstm_layers, cfg.dropout) == (12, 2, 0.5)
    assert model.lstm.hidden_size == 12 and model.lstm.num_layers == 2

    x = torch.from_numpy(ckpt["normalizer"].apply(trajs[1]))[None]
    with torch.no_grad():
        model.train()
        torch.manual_seed(0)
        a = model(x)
        assert not torch.allclose(a, model(x))  # a fresh mask per pass while training
        model.eval()
        assert torch.equal(model(x), model(x))
        stream = StreamingPredictor(model, cfg, ckpt["normalizer"])
        for n, c in enumerate(trajs[1], start=1):
            ref = torch.softmax(own_prefix(model, "lstm", x[0], n), dim=0).numpy()
            assert np.abs(stream.update(c) - ref).max() < 1e-5, n
    with pytest.raises(ValueError, match="dropout"):
        ModelConfig(dropout=1.0)
