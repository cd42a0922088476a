"""``train --watch NEW.npz``: a new person's file scored after every epoch, never used to choose it."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import torch

from hrc_viz.config import default_config
from hrc_viz.data.format import from_trajectories
from hrc_viz.intent import checkpoint
from hrc_viz.intent.__main__ import main
from hrc_viz.intent.report import evaluate_file

ENDS = np.array([[0.30, 0.10, 0.0], [0.30, 0.0, 0.0], [0.30, -0.10, 0.0]])


def person(who: int, per_class: int = 6):
    """Bowed minimum-jerk reaches of one person to three end points; person 1 is faster and
    starts elsewhere."""
    rng = np.random.default_rng([7, who])
    where, samples = (np.zeros(3), (26, 34)) if who == 0 else (np.array([0.0, 0.06, 0.0]), (16, 22))
    trajs, labels = [], []
    for k in range(3):
        for _ in range(per_class):
            u = np.linspace(0.0, 1.0, int(rng.integers(*samples)))
            mj = 10 * u**3 - 15 * u**4 + 6 * u**5
            start = where + rng.normal(0.0, 0.01, 3)
            path = start + (ENDS[k] + where + rng.normal(0.0, 0.005, 3) - start) * mj[:, None]
            path[:, 1] += rng.normal(0.0, 0.03) * np.sin(np.pi * u)
            trajs.append(path)
            labels.append(k)
    return from_trajectories(trajs, labels, ["a", "b", "c"], 30.0, subject=[who] * len(trajs))


@pytest.fixture(scope="module")
def files(tmp_path_factory):
    root = tmp_path_factory.mktemp("watch")
    person(0).save(root / "train.npz")
    person(1).save(root / "new.npz")
    (root / "small.yaml").write_text("intent: {model: {d_model: 16}, train: {threads: 1}}\n")
    return root


def train(files, out, *extra: str) -> int:
    return main(["--config", str(files / "small.yaml"), "train", "--data",
                 str(files / "train.npz"), "--arch", "lstm-noprep", "--out", str(out),
                 "--epochs", "3", *extra])  # fmt: skip


def test_watching_logs_every_epoch_and_changes_nothing_that_is_trained(files, tmp_path, capsys):
    assert train(files, tmp_path / "w.pt", "--watch", str(files / "new.npz")) == 0
    out = capsys.readouterr().out
    info = json.loads((tmp_path / "w.json").read_text())
    assert [e["epoch"] for e in info["log"]] == [0, 1, 2, 3]  # epoch 0: the prior alone
    for e in info["log"]:
        assert len(e["watch_accuracy_at"]) == 10 and np.isfinite(e["watch_loss"])
    assert info["watched"]["trajectories"] == 18 and info["watched"]["subjects"] == [1]
    assert "never used to choose the epoch" in out and "kept epoch" in out
    # the figures are the model's on that file: the kept epoch's are what evaluate reports
    kept = next(e for e in info["log"] if e["epoch"] == info["best_epoch"])
    result = evaluate_file(
        str(tmp_path / "w.pt"),
        str(files / "new.npz"),
        str(tmp_path / "e.json"),
        None,
        default_config(),
    )
    np.testing.assert_allclose(kept["watch_accuracy_at"], result["accuracy_at"], atol=1e-4)
    # ... and watching changes nothing that is trained or kept
    assert train(files, tmp_path / "p.pt") == 0
    plain = json.loads((tmp_path / "p.json").read_text())
    assert plain["best_epoch"] == info["best_epoch"] and "watched" in plain
    assert [e["val_loss"] for e in plain["log"]] == [e["val_loss"] for e in info["log"]]
    a, b = (checkpoint.load(tmp_path / f)[0].state_dict() for f in ("w.pt", "p.pt"))
    assert all(torch.equal(v, b[k]) for k, v in a.items())
    # the plot: the watched file and validation at 40 % and 70 %, against the epoch
    img = cv2.imread(str(tmp_path / "w.watch.png"))
    assert img.shape == (420, 760, 3)
    for bgr in ((200, 120, 40), (40, 40, 200)):
        assert np.all(img == bgr, axis=2).sum() > 100  # both cuts' lines are drawn


def test_the_epoch_is_chosen_on_validation_even_where_the_watched_file_disagrees(
    files, tmp_path, capsys
):
    # a "new person" who goes to the other targets: the better training does, the worse on them
    new = person(1)
    swapped = from_trajectories(new.trajectories(), (new.labels + 1) % 3, ["a", "b", "c"], 30.0)
    swapped.save(tmp_path / "swapped.npz")
    (tmp_path / "fast.yaml").write_text(
        "intent: {model: {d_model: 16}, train: {threads: 1, lr: 0.01}}\n"
    )
    rc = main(["--config", str(tmp_path / "fast.yaml"), "train", "--data",
               str(files / "train.npz"), "--arch", "lstm-noprep", "--out", str(tmp_path / "s.pt"),
               "--epochs", "4", "--watch", str(tmp_path / "swapped.npz")])  # fmt: skip
    assert rc == 0
    info = json.loads((tmp_path / "s.json").read_text())
    val = [e["val_loss"] for e in info["log"]]
    watched = [e["watch_loss"] for e in info["log"]]
    assert np.argmin(watched) != np.argmin(val)  # the two disagree here ...
    assert info["best_epoch"] == info["log"][int(np.argmin(val))]["epoch"]  # ... validation decides
    assert int(np.argmin(watched)) == 0  # the prior alone, before training learnt the swap away
    assert "epoch 0 (the prior alone; also the lowest loss on it)" in capsys.readouterr().out


def test_a_file_unlike_the_training_file_or_a_baseline_is_refused_before_training(
    files, tmp_path, capsys
):
    other = person(1)
    other = from_trajectories(other.trajectories(), other.labels, ["x", "y", "z"], 30.0)
    other.save(tmp_path / "other.npz")
    assert train(files, tmp_path / "o.pt", "--watch", str(tmp_path / "other.npz")) != 0
    err = capsys.readouterr().err
    assert "other.npz has classes ['x', 'y', 'z']" in err and "train.npz has" in err
    assert not (tmp_path / "o.pt").exists()
    rc = main(["train", "--data", str(files / "train.npz"), "--arch", "heading", "--out",
               str(tmp_path / "h.pt"), "--watch", str(files / "new.npz")])  # fmt: skip
    assert rc != 0 and "heading has none" in capsys.readouterr().err
