"""How the people in a dataset move, and how another file's people differ from them.

``python -m hrc_viz.data info TRAIN.npz [OTHER.npz ...]`` prints, per file, a line per person
(reaches, median reach time, start-to-end distance and start point) and, for each further file, how its
reaches differ from the first file's in the two ways training can be told about:

* **pace**: the median over the shared classes of (median reach time in OTHER) / (median reach
  time in TRAIN). Where it is 1.5 or more either way, ``train --time-warp W`` replays the
  training reaches up to ``W`` times slower or faster.
* **place**: how far each shared class's median end point lies from TRAIN's (the table, the
  camera or the whole workplace moved). Where it is 5 cm or more in x or in y,
  ``train --workplace-shift M`` moves the training reaches' world positions by up to ``M``.

Each file's sensor noise is read from its positions (``hrc_viz.data.trim.noise_m``, a median per
axis over its recordings), and a file :data:`NOISE_NOTE` times as noisy as TRAIN, or more, is
noted: a model learnt on TRAIN has not seen such noise (the shipped LSTM, trained at 3 mm, lost
2-4 points at 40-50 % of the motion with 6 mm, 8-17 with 10 mm).

Classes are matched by name. Only original recordings are described where a file also holds
augmented copies (the copies' times and end points are perturbed on purpose).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hrc_viz.data.format import Dataset, DatasetError, fill_missing
from hrc_viz.data.trim import noise_m

PACE_HINT = 1.5  # this many times slower or faster: the warp is worth a try
PLACE_HINT = 0.05  # m in x or y between class end points: the shift is worth a try
NOISE_NOTE = 2.0  # this many times TRAIN's sensor noise: say so


@dataclass(frozen=True)
class Reaches:
    """Per-reach figures of a dataset's original recordings."""

    seconds: np.ndarray  # (M,) reach time, first to last sample: (samples - 1) / rate
    start: np.ndarray  # (M, 3) m
    end: np.ndarray  # (M, 3) m
    labels: np.ndarray  # (M,)
    subject: np.ndarray | None  # (M,)
    class_names: list[str]
    noise_m: np.ndarray  # (M,) m, the sensor noise per axis read from each recording


def reaches(ds: Dataset) -> Reaches:
    keep = np.arange(len(ds))
    if ds.augmented is not None and (~ds.augmented).any():
        keep = np.flatnonzero(~ds.augmented)
    filled = [fill_missing(ds.trajectory(int(j))) for j in keep]
    return Reaches(
        seconds=(ds.lengths[keep] - 1) / ds.rate_hz,
        start=np.array([t[0] for t in filled]).reshape(-1, 3),
        end=np.array([t[-1] for t in filled]).reshape(-1, 3),
        labels=ds.labels[keep],
        subject=None if ds.subject is None else ds.subject[keep],
        class_names=[str(c) for c in ds.class_names],
        noise_m=np.array([noise_m(ds.trajectory(int(j))) for j in keep]),
    )


def people_lines(ds: Dataset) -> list[str]:
    """One line per named person (or one for the whole file): reaches, median time, distance
    from start to end (not the path, which sensor noise lengthens), start."""
    r = reaches(ds)
    if not len(r.labels):
        return ["  how each person moves: no reaches"]
    groups = (
        [("all", np.ones(len(r.labels), bool))]
        if r.subject is None
        else [(str(s), r.subject == s) for s in np.unique(r.subject)]
    )
    lines = ["  how each person moves (medians of the original recordings):"]
    lines.append(f"    {'person':>6} {'reaches':>7} {'time s':>7} {'dist m':>7}  start x, y, z m")
    for name, mask in groups:
        x, y, z = np.median(r.start[mask], axis=0)
        lines.append(
            f"    {name:>6} {int(mask.sum()):>7} {np.median(r.seconds[mask]):>7.2f} "
            f"{np.median(np.linalg.norm(r.end[mask] - r.start[mask], axis=1)):>7.3f}  {x:+.3f}, {y:+.3f}, {z:+.3f}"
        )
    if r.subject is not None and len(groups) > 1:
        times = [float(np.median(r.seconds[m])) for _, m in groups]
        lines.append(
            f"  paces across people: median reach {min(times):.2f}-{max(times):.2f} s "
            f"({max(times) / min(times):.1f}x)"
        )
    lines.append(
        f"  sensor noise read from the positions: a median {1e3 * np.median(r.noise_m):.1f} mm "
        "per axis"
    )
    return lines


@dataclass(frozen=True)
class Comparison:
    shared: list[str]  # class names in both files
    pace: float  # OTHER's reach time / REF's (median over shared classes)
    end_shift: np.ndarray | None  # (3,) m, median over shared classes of OTHER's - REF's end point
    start_shift: np.ndarray  # (3,) m, OTHER's median start - REF's
    noise_m: tuple[float, float]  # m, REF's and OTHER's median sensor noise per axis


def compare(ref: Dataset, other: Dataset) -> Comparison:
    a, b = reaches(ref), reaches(other)
    if not len(a.labels) or not len(b.labels):
        raise DatasetError("a file with no reaches cannot be compared")
    shared = [c for c in a.class_names if c in b.class_names]
    ratios, shifts = [], []
    for c in shared:
        ia = a.labels == a.class_names.index(c)
        ib = b.labels == b.class_names.index(c)
        if ia.any() and ib.any():  # a reach has >= 2 samples (the format), so time > 0
            ratios.append(np.median(b.seconds[ib]) / np.median(a.seconds[ia]))
            shifts.append(np.median(b.end[ib], axis=0) - np.median(a.end[ia], axis=0))
    pace = (
        float(np.median(ratios)) if ratios else float(np.median(b.seconds) / np.median(a.seconds))
    )
    return Comparison(
        shared=shared,
        pace=pace,
        end_shift=np.median(np.array(shifts), axis=0) if shifts else None,
        start_shift=np.median(b.start, axis=0) - np.median(a.start, axis=0),
        noise_m=(float(np.median(a.noise_m)), float(np.median(b.noise_m))),
    )


def _cm(v: np.ndarray) -> str:
    return f"x {100 * v[0]:+.1f}, y {100 * v[1]:+.1f}, z {100 * v[2]:+.1f} cm"


def comparison_lines(ref: Dataset, ref_name: str, other: Dataset, other_name: str) -> list[str]:
    c = compare(ref, other)
    lines = [
        f"{other_name} against {ref_name} ({len(c.shared)} of {ref.n_classes} classes in common):"
    ]
    slower = c.pace if c.pace >= 1.0 else 1.0 / c.pace
    faster = f", {slower:.2f}x faster" if c.pace < 1.0 else ""
    over = "median over the classes in common" if c.shared else "all reaches: no class in common"
    lines.append(f"  pace: its reaches take {c.pace:.2f}x as long{faster} ({over})")
    if c.end_shift is not None:
        lines.append(
            f"  place: its classes end {100 * np.linalg.norm(c.end_shift):.1f} cm from where "
            f"they do in {ref_name} ({_cm(c.end_shift)})"
        )
    else:
        lines.append("  place: not compared (no class in common)")
    lines.append(
        f"  start: its median start is {100 * np.linalg.norm(c.start_shift):.1f} cm from "
        f"{ref_name}'s ({_cm(c.start_shift)})"
    )
    ref_noise, noise = c.noise_m
    lines.append(
        f"  noise: {1e3 * noise:.1f} mm per axis against {1e3 * ref_noise:.1f} mm in {ref_name}"
    )
    noisier = noise / max(ref_noise, 1e-4)  # 0.1 mm: below that, positions are exact
    if noisier >= NOISE_NOTE:
        lines.append(
            f"  note: its positions are {noisier:.1f}x as noisy as "
            f"{ref_name}'s, which a model learnt on {ref_name} has not seen (the shipped LSTM, "
            "learnt at 3 mm, lost 2-4 points at 40-50 % with 6 mm, 8-17 with 10 mm: README, "
            "A noisier sensor)"
        )
    if abs(other.rate_hz - ref.rate_hz) > 1e-9:
        lines.append(
            f"  note: sampled at {other.rate_hz:g} Hz against {ref.rate_hz:g} Hz (the pace above "
            f"is in seconds); a model trained on {ref_name} refuses it: import both at one --rate"
        )
    if slower >= PACE_HINT:
        warp = min(10.0, math.ceil(2 * slower - 0.1) / 2)  # the next half up, 5 % of slack
        lines.append(
            f"  hint: the paces differ {slower:.1f}-fold; `train --time-warp {warp:g}` replays "
            f"{ref_name}'s reaches up to {warp:g}x slower or faster (README: How fast the new "
            "person moves"
            + (
                "; it paid less, and not on every seed, where the new people were the slower)"
                if c.pace > 1.0
                else ")"
            )
        )
    moved = 0.0 if c.end_shift is None else float(np.abs(c.end_shift[:2]).max())  # m, x or y
    if moved >= PLACE_HINT:
        move = min(1.0, round(20 * moved) / 20)  # to 5 cm
        lines.append(
            f"  hint: the end points moved {100 * moved:.0f} cm in x or y; "
            f"`train --workplace-shift {move:g}` moves {ref_name}'s world positions by up to "
            f"{move:g} m in training, where the inputs are start-velocity-world (README: How far "
            "away the new person works)"
        )
    return lines
