"""Cut each recording to the hand's motion: the rest before it starts moving and after it stops.

``python -m hrc_viz.data trim IN.npz --out OUT.npz [--share 0.01] [--keep 3]``.

In the cell a reach starts at onset, when the hand leaves the start area, and
ends at cessation (``hrc_viz.onset``): the hand is moving at both ends.  A
lab's export often holds each trial from a start signal to a stop signal, so
its reaches begin and end with the hand held still.  Those rests change what
every figure means: "40 % of the motion" is then 40 % of a trajectory that may
be a third rest, a network learns from still prefixes it never meets in the
cell, and a person who waits longer looks slower (``info``'s pace).

The motion is found from the positions alone, so it works in any frame (a
motion-capture lab's, not the workcell's areas), and by distance, not speed,
so a still hand's sensor noise never looks like motion (a speed from noisy
positions is never zero: 1 mm of noise at 30 Hz reads as 0.07 m/s):

* the rest position at each end is the median of the first (last)
  :data:`REST_SAMPLES` valid samples, and ``D`` the distance between them;
* the motion starts where the hand is first further than ``share`` of ``D``
  (1 %: 6 mm of a 0.6 m reach) from where it rested, and ends where it last
  was that far from where it came to rest (a hesitation mid-reach is kept).
  A sensor noisier than a few mm makes a still hand look as if it moved,
  so less rest is cut, never any motion: raise ``share`` for it.  A smooth
  reach is slow at both ends, so its first and last few mm go too: the
  shipped demo recordings (from 3 samples before onset to 3 after
  cessation) lose a median of 1 sample (0-5 of 37-73).  At 5 % they lost
  0.2 s at each end, as a smooth reach covers its first 5 % of the way in
  its first sixth of the time;
* ``keep`` samples are kept before and after, as the onset detector keeps 3
  samples before onset and after cessation.

A trajectory whose ends lie less than :data:`STILL_M` apart has no reach to
find; it is kept whole and counted in the summary, never dropped.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_viz.data.format import Dataset, DatasetError, fill_missing, from_trajectories

SHARE = 0.01  # of the start-to-end distance: further than this from a rest is moving
REST_SAMPLES = 3  # valid samples at each end whose median is where the hand rested
STILL_M = 0.02  # m: ends closer than this: the hand did not reach anywhere
KEEP = 3  # samples kept before the motion starts and after it ends, as onset keeps


def motion_span(
    trajectory: np.ndarray, share: float = SHARE, keep: int = KEEP
) -> tuple[int, int] | None:
    """``(start, end)`` (end exclusive) of the motion in ``trajectory``, or None if it reached nowhere."""
    valid = np.flatnonzero(np.isfinite(trajectory[:, 0]))
    if len(valid) < 2:
        return None
    rest_start = np.median(trajectory[valid[:REST_SAMPLES]], axis=0)
    rest_end = np.median(trajectory[valid[-REST_SAMPLES:]], axis=0)
    distance = float(np.linalg.norm(rest_end - rest_start))
    if distance < STILL_M:
        return None
    filled = fill_missing(trajectory)
    away = np.flatnonzero(np.linalg.norm(filled - rest_start, axis=1) > share * distance)
    short = np.flatnonzero(np.linalg.norm(filled - rest_end, axis=1) > share * distance)
    if not len(away) or not len(short):
        return None
    start = max(0, int(away[0]) - keep)  # the first sample away from the rest, less keep
    end = min(len(trajectory), int(short[-1]) + 1 + keep)  # the last one short of it, and keep
    return start, end


@dataclass(frozen=True)
class Trimmed:
    """A trimmed dataset and what was cut."""

    dataset: Dataset
    cut_start_s: np.ndarray  # (M,) s cut before the motion
    cut_end_s: np.ndarray  # (M,) s cut after it
    still: np.ndarray  # (M,) bool: never moved, kept whole


def trim(ds: Dataset, share: float = SHARE, keep: int = KEEP) -> Trimmed:
    """Each trajectory of ``ds`` cut to its motion; labels, people, ids and copies kept."""
    if not 0 < share < 1:
        raise DatasetError(
            f"share must be between 0 and 1 of the start-to-end distance, got {share}"
        )
    if keep < 0:
        raise DatasetError(f"keep must be 0 or more samples, got {keep}")
    pieces, cut_start, cut_end, still = [], [], [], []
    for j in range(len(ds)):
        traj = ds.trajectory(j)
        span = motion_span(traj, share, keep)
        if span is not None and int(np.isfinite(traj[span[0] : span[1], 0]).sum()) < 2:
            span = None  # the motion lies in missing samples: nothing to cut by
        start, end = span if span is not None else (0, len(traj))
        pieces.append(traj[start:end])
        cut_start.append(start / ds.rate_hz)
        cut_end.append((len(traj) - end) / ds.rate_hz)
        still.append(span is None)
    out = from_trajectories(
        pieces,
        ds.labels,
        ds.class_names,
        ds.rate_hz,
        subject=ds.subject,
        recording_id=ds.recording_id,
        augmented=ds.augmented,
    )
    return Trimmed(out, np.array(cut_start), np.array(cut_end), np.array(still, dtype=bool))


def rest_shares(ds: Dataset, share: float = SHARE, keep: int = KEEP) -> tuple[float, float, float]:
    """Median s of rest before and after the motion, and the median share of a trajectory they make
    (over the trajectories that moved)."""
    result = trim(ds, share, keep)
    moved = ~result.still
    if not moved.any():
        return 0.0, 0.0, 0.0
    frac = (ds.lengths - result.dataset.lengths)[moved] / ds.lengths[moved]
    before, after = result.cut_start_s[moved], result.cut_end_s[moved]
    return float(np.median(before)), float(np.median(after)), float(np.median(frac))


def summary(name: str, result: Trimmed) -> str:
    """What ``trim`` cut, in one line (and one more for trajectories kept whole)."""
    n = len(result.still)
    moved = ~result.still
    line = (
        f"{name}: {n} trajectories cut to their motion; median rest cut "
        f"{np.median(result.cut_start_s[moved]) if moved.any() else 0:.2f} s before it, "
        f"{np.median(result.cut_end_s[moved]) if moved.any() else 0:.2f} s after it "
        f"(at most {result.cut_start_s.max(initial=0):.2f} s and {result.cut_end_s.max(initial=0):.2f} s)"
    )
    if result.still.any():
        line += (
            f"\n  {int(result.still.sum())} end less than {STILL_M * 100:g} cm from where they began "
            "(or move only where samples are missing): kept whole, trajectories "
            f"{np.flatnonzero(result.still)[:10].tolist()}"
        )
    return line


REST_NOTE = 0.10  # median share of a trajectory at rest from which import and info say so


def rest_note(ds: Dataset, name: str) -> str:
    """A note where ``ds``'s reaches rest still for :data:`REST_NOTE` or more of them ("" if not)."""
    before, after, frac = rest_shares(ds)
    if frac < REST_NOTE:
        return ""
    return (
        f"note: the hand rests still for a median {before:.2f} s before it moves and {after:.2f} s "
        f"after it stops ({100 * frac:.0f} % of a trajectory): accuracy at 40 % is then 40 % of "
        "a trajectory, not of the motion, and a network learns from still prefixes that the "
        "cell's reaches, cut at onset and cessation, never have. "
        f"`python -m hrc_viz.data trim {name} --out TRIMMED.npz` cuts each to its motion"
    )
