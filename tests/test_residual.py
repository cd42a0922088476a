"""intent.train.residual_l2: a penalty on what the network adds to the end-point prior."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from hrc_viz.data.format import from_trajectories
from hrc_viz.intent.inputs import Normalizer, gamma
from hrc_viz.intent.models import ModelConfig, build_model
from hrc_viz.intent.training import batch_loss, class_end_points, residual_square

SMALL = dict(conv_channels=(8, 16), d_model=16)
ENDS = np.array([[0.30, 0.10, 0.0], [0.30, 0.0, 0.0], [0.30, -0.10, 0.0]])


def reaches(seed: int = 0, per_class: int = 2):
    """Minimum-jerk reaches to three end points 10 cm apart."""
    rng = np.random.default_rng(seed)
    trajs, labels = [], []
    for k in range(3):
        for _ in range(per_class):
            s = np.linspace(0.0, 1.0, int(rng.integers(20, 30)))
            mj = 10 * s**3 - 15 * s**4 + 6 * s**5
            start = rng.normal(0.0, 0.02, 3)
            trajs.append(start + (ENDS[k] - start) * mj[:, None])
            labels.append(k)
    return from_trajectories(trajs, labels, ["a", "b", "c"], 30.0)


def models(arch: str, ds):
    """The LSTM with the prior (head moved off zero) and the same network without it."""
    norm = Normalizer.fit(ds.trajectories(), "velocity")
    torch.manual_seed(0)
    cfg = ModelConfig(arch=arch, n_classes=3, input_dim=6, end_point_prior=True, **SMALL)
    model = build_model(cfg).eval()
    model.prior.set_geometry(class_end_points(ds), norm.mean, norm.std, 3.0)
    bare_cfg = ModelConfig(arch=arch, n_classes=3, input_dim=6, **SMALL)
    bare = build_model(bare_cfg).eval()
    xs = [torch.from_numpy(norm.apply(t)) for t in ds.trajectories()]
    return model, cfg, bare, bare_cfg, xs


@pytest.mark.parametrize("arch", ["lstm", "lstm-noprep"])
def test_the_penalty_is_the_gamma_weighted_mean_square_of_the_networks_own_logits(arch):
    ds = reaches()
    model, cfg, bare, bare_cfg, xs = models(arch, ds)
    labels = ds.labels
    rng = np.random.default_rng

    def loss(*args) -> float:
        with torch.no_grad():
            return float(batch_loss(*args))

    # Before training the FC is zero: the network adds nothing, so neither does the penalty.
    plain = loss(model, cfg, xs, labels, 5.0, 0, rng(0))
    assert loss(model, cfg, xs, labels, 5.0, 0, rng(0), 3.0) == pytest.approx(plain)

    with torch.no_grad():
        model.head.weight.normal_(0.0, 0.5, generator=torch.Generator().manual_seed(1))
        model.head.bias.copy_(torch.tensor([0.7, -0.4, 0.2]))
    # The network alone: the same weights in a model without the prior, each prefix run alone.
    state = {k: v for k, v in model.state_dict().items() if not k.startswith("prior.")}
    bare.load_state_dict(state)
    want = []
    with torch.no_grad():
        for x in xs:
            L = len(x)
            own = torch.stack([bare(x[None, :n])[0, -1] for n in range(1, L + 1)])
            square = ((own - own.mean(dim=1, keepdim=True)) ** 2).mean(dim=1).numpy()
            want.append(float((gamma(L, 5.0) * square).sum() / L))
    want = float(np.mean(want))
    assert want > 0.05  # the network now adds something
    plain = loss(model, cfg, xs, labels, 5.0, 0, rng(0))
    got = loss(model, cfg, xs, labels, 5.0, 0, rng(0), 3.0) - plain
    assert got == pytest.approx(3.0 * want, rel=1e-4)
    if not cfg.one_pass_prefixes:  # sampled prefixes (k = 4) estimate the same, as the CE does
        samples = [
            loss(model, cfg, xs, labels, 5.0, 4, rng(s), 3.0)
            - loss(model, cfg, xs, labels, 5.0, 4, rng(s))
            for s in range(40)
        ]
        assert np.mean(samples) == pytest.approx(3.0 * want, rel=0.15)

    # A constant added to every logit changes no probability, and no penalty.
    with torch.no_grad():
        model.head.bias.add_(5.0)
    shifted = loss(model, cfg, xs, labels, 5.0, 0, rng(0), 3.0)
    assert shifted - loss(model, cfg, xs, labels, 5.0, 0, rng(0)) == pytest.approx(got, rel=1e-4)


def test_without_a_prior_the_penalty_is_on_all_the_logits():
    ds = reaches()
    _, _, bare, bare_cfg, xs = models("lstm-noprep", ds)
    x = xs[0]
    with torch.no_grad():
        logits = bare(x[None])[0]
        got = residual_square(bare, logits, x)
    centred = logits - logits.mean(dim=1, keepdim=True)
    assert torch.allclose(got, (centred**2).mean(dim=1))
    assert float(got.min()) > 0.0


def test_a_strong_penalty_keeps_training_near_the_rule_and_none_lets_it_leave():
    ds = reaches(per_class=4)
    far = {}
    for weight in (0.0, 30.0):
        model, cfg, _, _, xs = models("lstm-noprep", ds)
        model.train()
        optim = torch.optim.Adam(model.parameters(), lr=1e-2)
        for step in range(40):
            loss = batch_loss(
                model, cfg, xs, ds.labels, 5.0, 0, np.random.default_rng(step), weight
            )
            optim.zero_grad()
            loss.backward()
            optim.step()
        model.eval()
        with torch.no_grad():
            far[weight] = max(float(residual_square(model, model(x[None])[0], x).max()) for x in xs)
    assert far[0.0] > 1.0  # the network has learnt logits of its own
    assert far[30.0] < 0.1 * far[0.0]  # held near the rule


def test_the_cli_sets_the_penalty_says_so_and_refuses_a_negative_one(tmp_path, capsys):
    from hrc_viz.intent import checkpoint
    from hrc_viz.intent.__main__ import main

    reaches(per_class=4).save(tmp_path / "r.npz")
    (tmp_path / "small.yaml").write_text("intent: {model: {d_model: 16}}\n")
    args = ["--config", str(tmp_path / "small.yaml"), "train", "--data", str(tmp_path / "r.npz"),
            "--arch", "lstm-noprep", "--epochs", "1"]  # fmt: skip
    assert main(args + ["--out", str(tmp_path / "on.pt"), "--residual-l2", "0.5"]) == 0
    said = "residual penalty: 0.5 x the mean square of what the network adds to the end-point prior"
    assert said in capsys.readouterr().out
    assert checkpoint.load(tmp_path / "on.pt")[1]["train"]["config"]["residual_l2"] == 0.5
    assert main(args + ["--out", str(tmp_path / "off.pt")]) == 0
    assert "residual penalty" not in capsys.readouterr().out  # off by default
    assert checkpoint.load(tmp_path / "off.pt")[1]["train"]["config"]["residual_l2"] == 0.0
    with pytest.raises(SystemExit):
        main(args + ["--out", str(tmp_path / "bad.pt"), "--residual-l2", "-1"])
    assert "--residual-l2: must be 0 to 10000 (0: none), got -1" in capsys.readouterr().err
