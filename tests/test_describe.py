"""``info``'s people: each person's pace and place, and how another file's people differ, with
the train option that answers each difference (``hrc_viz.data.describe``)."""

from __future__ import annotations

import dataclasses
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from hrc_viz.data import DatasetError, from_trajectories
from hrc_viz.data.describe import compare, comparison_lines, people_lines

ROOT = Path(__file__).resolve().parent.parent
ENDS = {"left": (0.3, 0.2, 0.0), "middle": (0.4, 0.0, 0.0), "right": (0.3, -0.2, 0.0)}


def straight(names, samples, shift=(0.0, 0.0, 0.0), per_class=4, seed=0, **extra):
    """``per_class`` straight reaches per class from near the origin to ENDS[name] + shift, of
    ``samples`` samples (or ``samples[name]``)."""
    rng = np.random.default_rng(seed)
    trajs, labels = [], []
    for k, name in enumerate(names):
        for _ in range(per_class[k] if isinstance(per_class, list) else per_class):
            start = rng.normal(0.0, 0.005, 3) + shift
            end = np.array(ENDS[name]) + shift + rng.normal(0.0, 0.005, 3)
            n = samples[name] if isinstance(samples, dict) else samples
            s = np.linspace(0.0, 1.0, n)[:, None]
            trajs.append(start + s * (end - start))
            labels.append(k)
    return from_trajectories(trajs, labels, names, 30.0, **extra)


NAMES = list(ENDS)


def test_pace_and_place_of_another_person():
    ref = straight(NAMES, 21)  # 20 sample intervals
    slow = straight(NAMES, 45, shift=(0.1, -0.02, 0.0), seed=1)
    c = compare(ref, slow)
    assert c.shared == NAMES
    assert c.pace == pytest.approx(44 / 20)
    np.testing.assert_allclose(c.end_shift, [0.1, -0.02, 0.0], atol=0.006)
    text = "\n".join(comparison_lines(ref, "a.npz", slow, "b.npz"))
    assert "take 2.20x as long" in text
    assert "`train --time-warp 2.5`" in text  # rounded up to the next half
    assert "not on every seed, where the new people were the slower" in text
    assert "`train --workplace-shift 0.1`" in text

    fast = straight(NAMES, 11, seed=2)
    assert compare(ref, fast).pace == pytest.approx(0.5)
    text = "\n".join(comparison_lines(ref, "a.npz", fast, "b.npz"))
    assert "2.00x faster" in text and "`train --time-warp 2`" in text
    assert "not on every seed" not in text
    assert "--workplace-shift" not in text  # the same place
    assert "Hz" not in text

    # the same reaches at 60 Hz: twice the samples, the same pace
    at60 = dataclasses.replace(straight(NAMES, 41, seed=7), rate_hz=60.0)
    text = "\n".join(comparison_lines(ref, "a.npz", at60, "b.npz"))
    assert "take 1.00x as long" in text and "hint" not in text
    assert "sampled at 60 Hz against 30 Hz" in text


def test_alike_people_get_no_hint():
    ref = straight(NAMES, 31)
    alike = straight(NAMES, 34, shift=(0.03, 0.02, 0.0), seed=3)  # 1.1x, 3 cm: within the hints
    text = "\n".join(comparison_lines(ref, "a.npz", alike, "b.npz"))
    assert "take 1.10x as long" in text
    assert "hint" not in text


def test_classes_are_matched_by_name():
    """A file that lists its classes in another order, and lacks one, is compared class by class:
    far targets take longer, so a file of far reaches alone is not a slower person."""
    samples = {"left": 20, "middle": 40, "right": 60}
    ref = straight(NAMES, samples)
    other = straight(["right", "left"], samples, per_class=[6, 1], seed=4)
    c = compare(ref, other)
    assert c.shared == ["left", "right"]
    np.testing.assert_allclose(c.end_shift, 0.0, atol=0.006)
    assert c.pace == pytest.approx(1.0)
    text = "\n".join(comparison_lines(ref, "a.npz", other, "b.npz"))
    assert "(2 of 3 classes in common)" in text and "hint" not in text


def test_augmented_copies_are_left_out():
    """Copies are perturbed on purpose: only the recordings say how a person moves."""
    rec = straight(NAMES, 20)
    long_copies = straight(NAMES, 60, shift=(0.2, 0.0, 0.0), seed=5)
    from hrc_viz.data.format import merge

    both = merge(
        [
            (
                "recordings",
                from_trajectories(
                    rec.trajectories(), rec.labels, NAMES, 30.0, augmented=np.zeros(len(rec), bool)
                ),
            ),
            (
                "copies",
                from_trajectories(
                    long_copies.trajectories(),
                    long_copies.labels,
                    NAMES,
                    30.0,
                    augmented=np.ones(len(long_copies), bool),
                ),
            ),
        ]
    )
    c = compare(rec, both)
    assert c.pace == pytest.approx(1.0)
    np.testing.assert_allclose(c.end_shift, 0.0, atol=0.006)


def test_an_empty_file_is_described_and_refused_for_comparison():
    empty = from_trajectories([], [], NAMES, 30.0)
    assert people_lines(empty) == ["  how each person moves: no reaches"]
    with pytest.raises(DatasetError, match="no reaches cannot be compared"):
        compare(straight(NAMES, 20), empty)


def test_people_lines_one_row_per_person():
    ds = from_trajectories(
        straight(NAMES, 21).trajectories() + straight(NAMES, 51, seed=6).trajectories(),
        np.tile(np.repeat(np.arange(3), 4), 2),
        NAMES,
        30.0,
        subject=np.repeat([7, 9], 12),
    )
    lines = people_lines(ds)
    rows = {line.split()[0]: line.split() for line in lines[2:4]}
    assert rows["7"][1:3] == ["12", f"{20 / 30:.2f}"]  # first to last sample
    assert rows["9"][1:3] == ["12", f"{50 / 30:.2f}"]
    assert lines[-2].endswith("(2.5x)")
    assert lines[-1] == "  sensor noise read from the positions: a median 0.0 mm per axis"


def test_a_noisier_file_is_noted():
    """Noise read from the positions: 3 mm against 1 mm is noted, 1.5 mm against 1 mm is not."""
    rng = np.random.default_rng(3)

    def noisy(ds, noise_m):
        trajs = [t + rng.normal(0.0, noise_m, t.shape) for t in ds.trajectories()]
        return from_trajectories(trajs, ds.labels, NAMES, 30.0)

    ref = noisy(straight(NAMES, 31, per_class=8), 0.001)
    assert "a median 1.0 mm per axis" in people_lines(ref)[-1]
    for noise_m, noted in ((0.003, True), (0.0015, False)):
        other = noisy(straight(NAMES, 31, per_class=8, seed=1), noise_m)
        c = compare(ref, other)
        assert c.noise_m[0] == pytest.approx(0.001, rel=0.15)
        assert c.noise_m[1] == pytest.approx(noise_m, rel=0.15)
        text = "\n".join(comparison_lines(ref, "a.npz", other, "b.npz"))
        assert f"noise: {1e3 * c.noise_m[1]:.1f} mm per axis against" in text
        assert ("as noisy as a.npz's" in text) == noted, text


def info_cli(cwd: Path, *files: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hrc_viz.data", "info", *files],
        cwd=cwd,
        capture_output=True,
        text=True,
        timeout=120,
        env={"PYTHONPATH": str(ROOT), "PATH": ""},
    )


def test_info_cli_compares_files(tmp_path):
    straight(NAMES, 21, subject=np.zeros(12, np.int64)).save(tmp_path / "train.npz")
    straight(NAMES, 45, shift=(0.1, 0.0, 0.0), seed=1).save(tmp_path / "new.npz")
    proc = info_cli(tmp_path, "train.npz", "new.npz")
    assert proc.returncode == 0, proc.stderr
    out = proc.stdout
    assert out.index("train.npz: 12 trajectories") < out.index("new.npz: 12 trajectories")
    assert "new.npz against train.npz (3 of 3 classes in common)" in out
    assert "--time-warp 2.5" in out and "--workplace-shift 0.1" in out
    assert "how each person moves" in out and "\n       all      12" in out

    from_trajectories([], [], NAMES, 30.0).save(tmp_path / "empty.npz")
    proc = info_cli(tmp_path, "train.npz", "empty.npz")
    assert proc.returncode == 2 and "empty.npz: 0 trajectories at 30 Hz, 3 classes" in proc.stdout
    assert "error: a file with no reaches cannot be compared" in proc.stderr
