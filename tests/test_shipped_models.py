"""The shipped models come from the data and the config that ``models/README.md`` says.

The defaults moved on after the shipped models were trained (path shapes mixed
into the copies, other inputs): ``models/shipped.yaml`` lays back over
``config.yaml`` what they were trained with.  Each checkpoint's input
statistics are fit on its training set, so they tell which data it saw.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import torch

from hrc_viz.config import load_config
from hrc_viz.data import load
from hrc_viz.data.generate import generate
from hrc_viz.intent.inputs import Normalizer
from hrc_viz.intent.shipped import SHIPPED, model_file

ROOT = Path(__file__).resolve().parent.parent


@pytest.fixture(scope="module")
def split_1(tmp_path_factory):
    """Split 1 as ``models/README.md``'s first command makes it."""
    cfg = load_config(ROOT / "models" / "shipped.yaml")
    out = tmp_path_factory.mktemp("shipped_data")
    generate(cfg, out, seed=0, progress=False)
    return cfg, load(out / "split_1" / "train.npz"), load(out / "split_1" / "val.npz")


@pytest.mark.parametrize("name", SHIPPED)
def test_each_shipped_model_was_trained_on_split_1_as_shipped_yaml_makes_it(split_1, name):
    cfg, train, val = split_1
    ckpt = torch.load(model_file(name), map_location="cpu", weights_only=False)
    mode = ckpt["normalizer"]["mode"]
    assert mode == cfg.intent.normalisation
    fitted = Normalizer.fit(train.trajectories(), mode)
    # the statistics of exactly these recordings (today's defaults give others: 2e-3 m apart)
    np.testing.assert_allclose(ckpt["normalizer"]["mean"], fitted.mean, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ckpt["normalizer"]["std"], fitted.std, rtol=0, atol=1e-12)
    assert (ckpt["train"]["train_trajectories"], ckpt["train"]["val_trajectories"]) == (
        len(train),
        len(val),
    )
    trained = ckpt["train"]["config"]
    for key in ("lr", "batch_size", "gamma_alpha", "seed"):
        assert trained[key] == getattr(cfg.intent.train, key), key
    sizes = cfg.intent.model
    model = ckpt["model_config"]
    assert (model["d_model"], model["lstm_layers"]) == (sizes.d_model, sizes.lstm_layers)
    assert not model.get("end_point_prior", False)  # world inputs: the prior is off


def test_the_model_for_new_people_was_trained_on_six_diverse_people_as_models_readme_says():
    """``lstm-people``: the diverse population's people 0-5 (``subset``), two of them held out
    whole for early stopping, the other four grown to 1,190 by ``train --augment``, with today's
    default config; people 6 and 7, on whom models/README.md measures it, are in none of it."""
    from hrc_viz.data.augment import augment_dataset
    from hrc_viz.data.synthetic import generate_recordings
    from hrc_viz.intent.training import hold_out
    from hrc_viz.workcell import Workcell

    diverse = load_config(ROOT / "assets" / "populations" / "diverse.yaml")
    cell = Workcell.from_config(diverse.workcell)
    recordings = generate_recordings(cell, diverse.synthetic, diverse.camera.rate_hz, 0)
    six = recordings.subset(np.flatnonzero(recordings.subject <= 5))
    cfg = load_config()  # train ran without --config
    tcfg = cfg.intent.train
    train, val = hold_out(six, tcfg.val_fraction, tcfg.seed, tcfg.val_by)
    grown = augment_dataset(train, 1190, cfg.augment, cfg.dmp, np.random.default_rng(0))
    ckpt = torch.load(model_file("lstm-people"), map_location="cpu", weights_only=False)
    log = ckpt["train"]
    assert log["normalisation_auto"]["chosen"] == ckpt["normalizer"]["mode"] == "velocity"
    fitted = Normalizer.fit(grown.trajectories(), "velocity", grown.labels)
    np.testing.assert_allclose(ckpt["normalizer"]["mean"], fitted.mean, rtol=0, atol=1e-12)
    np.testing.assert_allclose(ckpt["normalizer"]["std"], fitted.std, rtol=0, atol=1e-12)
    assert (log["train_trajectories"], log["val_trajectories"]) == (len(grown), len(val))
    assert log["val_subjects"] == sorted(np.unique(val.subject).tolist())
    assert set(grown.subject.tolist()) | set(log["val_subjects"]) == {0, 1, 2, 3, 4, 5}
    for key in ("lr", "batch_size", "gamma_alpha", "seed", "val_by"):
        assert log["config"][key] == getattr(tcfg, key), key
    assert log["config"]["normalisation"] == cfg.intent.normalisation == "auto"
    model, sizes = ckpt["model_config"], cfg.intent.model
    assert (model["d_model"], model["lstm_layers"]) == (sizes.d_model, sizes.lstm_layers)
    assert model["end_point_prior"] == sizes.end_point_prior is True
