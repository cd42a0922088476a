"""The whole data protocol: recordings, their figure, five augmented splits, and the reference difficulty curve."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from tqdm import tqdm

from hrc_viz.config import Config
from hrc_viz.data.augment import encode, grow, training_stats
from hrc_viz.data.format import FRACTIONS, Dataset
from hrc_viz.data.plot import plot_by_class
from hrc_viz.data.reference import NearestMeanPrefix, accuracy_at
from hrc_viz.data.splits import make_splits
from hrc_viz.data.synthetic import generate_recordings
from hrc_viz.workcell import Workcell

SUBSETS = ("train", "val", "test")


def generate(cfg: Config, out_dir: str | Path, seed: int, progress: bool = True) -> dict:
    """Write ``recordings.npz``, ``recordings_xy.png``, ``split_{i}/{train,val,test}.npz`` and ``reference.json``.

    Returns the reference classifier's accuracies (also in ``reference.json``).
    The same config and seed give byte-identical files.
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cell = Workcell.from_config(cfg.workcell)
    rate = cfg.camera.rate_hz
    recordings = generate_recordings(cell, cfg.synthetic, rate, seed)
    recordings.save(out / "recordings.npz")
    plot_by_class(
        recordings,
        out / "recordings_xy.png",
        f"{len(recordings)} synthetic recordings (seed {seed}), xy-plane",
        cell.slot_positions,
    )
    splits = make_splits(
        len(recordings),
        cfg.splits.n_splits,
        cfg.splits.val_recordings,
        cfg.splits.test_recordings,
        seed,
    )
    sizes = {"train": cfg.augment.train, "val": cfg.augment.val, "test": cfg.augment.test}
    n_copies = sum(sizes[name] - len(idx) for split in splits for name, idx in zip(SUBSETS, split))
    with tqdm(
        total=len(recordings) + n_copies, desc="encode + augment", unit="traj", disable=not progress
    ) as bar:
        encodings = []
        for traj in recordings.trajectories():
            encodings.append(encode(traj, rate, cfg.augment.smoothing, cfg.dmp))
            bar.update(1)
        reference = {}
        for i, split in enumerate(splits, start=1):
            train_idx = split[0]
            stats = training_stats(
                [encodings[j] for j in train_idx],
                recordings.labels[train_idx],
                recordings.n_classes,
            )
            for code, (name, idx) in enumerate(zip(SUBSETS, split)):
                rng = np.random.default_rng([seed, i, code])
                grown = grow(
                    recordings.subset(idx),
                    [encodings[j] for j in idx],
                    sizes[name],
                    stats,
                    cfg.augment,
                    rng,
                    bar,
                )
                grown.save(out / f"split_{i}" / f"{name}.npz")
            reference[f"split_{i}"] = _reference(
                recordings.subset(split[0]), recordings.subset(split[2])
            )
    curves = np.array(list(reference.values()))
    report = {
        "classifier": "nearest class-mean prefix (hrc_viz.data.reference), fit on each split's training recordings, "
        "scored on its held-out test recordings",
        "seed": seed,
        "fractions": FRACTIONS.tolist(),
        "accuracy_at_mean": np.round(curves.mean(axis=0), 4).tolist(),
        "accuracy_at": {k: np.round(v, 4).tolist() for k, v in reference.items()},
    }
    (out / "reference.json").write_text(json.dumps(report, indent=2) + "\n")
    return report


def _reference(train: Dataset, test: Dataset) -> np.ndarray:
    return accuracy_at(NearestMeanPrefix().fit(train), test)


def demo_set(cfg: Config, seed: int, per_slot: int) -> Dataset:
    """The first ``per_slot`` recordings of each slot of the seeded recording set (for replay in the app)."""
    cell = Workcell.from_config(cfg.workcell)
    recordings = generate_recordings(cell, cfg.synthetic, cfg.camera.rate_hz, seed)
    picks = [
        j
        for k in range(recordings.n_classes)
        for j in np.flatnonzero(recordings.labels == k)[:per_slot]
    ]
    return recordings.subset(sorted(picks))
