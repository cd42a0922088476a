"""Cut each recording to the hand's motion: the rest before it starts moving and after it stops.

``python -m hrc_viz.data trim IN.npz --out OUT.npz [--share 0.01] [--keep 3]``.

In the cell a reach begins 3 samples before the hand began to move from where
it last rested (``hrc_viz.onset``, ``rest_lookback``) and ends 3 samples after
cessation, when the hand enters the goal area still moving.  A lab's export
often holds each trial from a start signal to a stop signal, so its reaches
begin and end with the hand held still for longer.  Those rests change what
every figure means: "40 % of the motion" is then 40 % of a trajectory that may
be a third rest, a network learns from still prefixes it never meets in the
cell, and a person who waits longer looks slower (``info``'s pace).

The motion is found from the positions alone, so it works in any frame (a
motion-capture lab's, not the workcell's areas), and by distance, not speed,
so a still hand's sensor noise never looks like motion (a speed from noisy
positions is never zero: 1 mm of noise at 30 Hz reads as 0.07 m/s):

* the rest position at each end is the median of the first (last)
  :data:`REST_SAMPLES` valid samples, and ``D`` the distance between them;
* the hand's distance from each rest is smoothed by a running median of
  :data:`MEDIAN_SAMPLES` samples, which leaves a steady departure where it
  is and drops a lone outlier (a depth error of a few cm);
* the hand is surely moving once it is :data:`CLEAR` (10 %) of ``D`` from a
  rest.  Walking back from there, the reach leaves the band around the rest
  after the last sample within it, and likewise comes into the band around
  where it came to rest.  This keeps a hesitation mid-reach, and cuts a
  start that went back to rest;
* the band is ``share`` of ``D`` (1 %: 6 mm of a 0.6 m reach) or
  :data:`NOISE_K` times the sensor's noise per axis, whichever is wider (at
  most half of :data:`CLEAR`).  The noise is read from the recording itself
  (:func:`noise_m`).  Once the reach is found, each rest is taken again as
  the median of all its samples, and the reach found again: the median of
  three noisy samples lies up to a noise's width off, and a still hand can
  then lie outside the band throughout;
* a smooth reach is slow at both ends, so its first and last few mm lie
  within the band too.  They are motion, and the cell's reaches have them,
  so the cut is where the reach began, told from how fast it left the
  band (:func:`find_motion`), not where it left it;
* ``keep`` samples are kept before and after, as the onset detector keeps 3
  samples before onset and after cessation.

On 215 of the diverse population's reaches, made without noise, with 0.2-0.8 s
of rest added before and 0.1-0.5 s after and then seen by the camera model (3
mm of noise per axis, depth outliers, dropouts), the first version of this
(the motion began where the hand first left a band of ``share``, anywhere)
left a median 0.50 s of rest before each reach and 0.30 s after: nearly all of
it. This leaves 0.10 s (5th-95th percentile 0.00-0.23 s), and at most 0.07 s
of the motion and the 3 samples kept before it goes. The shipped demo
recordings, which rest 3 samples at each end, lose a median of 0 samples (at
most 1 at the start, 3 at the end). ``import-csv``, ``info``, ``evaluate`` and,
of the file they train on, ``train``, ``loso`` and ``compare`` note a file whose
reaches rest for :data:`REST_NOTE` of a trajectory or more beyond those 3 samples
at each end, one whose reaches begin in mid-motion (:func:`start_note`), which
``trim`` cannot mend, and one whose recordings go on after the target, back towards the
start (:func:`return_note`), which ``trim --to-farthest`` ends where the hand was farthest
from where it began (:func:`farthest_end`), before it cuts the rests.

A trajectory whose ends lie less than :data:`STILL_M` apart has no reach to
find; it is kept whole and counted in the summary, never dropped.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from hrc_viz.data.format import Dataset, DatasetError, fill_missing, from_trajectories

SHARE = 0.01  # of the start-to-end distance: the narrowest band around a rest that is still rest
CLEAR = 0.10  # of the start-to-end distance: this far from a rest the hand is surely moving
NOISE_K = 2.5  # the band is at least this many times the sensor noise (per axis) wide
MEDIAN_SAMPLES = 5  # the running median over the distance from a rest (a lone outlier is dropped)
REST_SAMPLES = 3  # valid samples at each end whose median is where the hand rested
STILL_M = 0.02  # m: ends closer than this: the hand did not reach anywhere
KEEP = 3  # samples kept before the motion starts and after it ends, as onset keeps


def noise_m(trajectory: np.ndarray) -> float:
    """The sensor's noise per axis in ``trajectory`` (m, a standard deviation), read from the data.

    The third difference of white noise of std s has std s * sqrt(20), while a hand's own
    motion adds only its jerk times the sample time cubed: 1 mm at most for a 0.5 m reach in
    1 s at 30 Hz, under 0.1 mm at 100 Hz.  A median absolute deviation takes it over the whole
    trajectory, so outliers and the few fast samples do not count.  0 for fewer than 8 valid
    samples.
    """
    valid = trajectory[np.isfinite(trajectory[:, 0])]
    if len(valid) < 8:
        return 0.0
    third = np.diff(valid, n=3, axis=0)
    mad = np.median(np.abs(third - np.median(third, axis=0)), axis=0) / 0.6745
    return float(np.sqrt(np.mean(mad**2)) / np.sqrt(20.0))


def running_median(values: np.ndarray, width: int = MEDIAN_SAMPLES) -> np.ndarray:
    """``values`` smoothed by a centred running median of ``width`` samples (the ends repeated)."""
    half = width // 2
    padded = np.pad(values, half, mode="edge")
    return np.median(np.lib.stride_tricks.sliding_window_view(padded, 2 * half + 1), axis=1)


def _crossings(
    filled: np.ndarray, rest_start: np.ndarray, rest_end: np.ndarray, distance: float, band: float
) -> tuple[int, int, int, int] | None:
    """Where the motion between the two rests starts and ends (end exclusive, no samples kept),
    and where the hand first left the clear distance of the start and last came within it of the
    end (also exclusive)."""
    from_start = running_median(np.linalg.norm(filled - rest_start, axis=1))
    from_end = running_median(np.linalg.norm(filled - rest_end, axis=1))
    left = np.flatnonzero(from_start > CLEAR * distance)
    arriving = np.flatnonzero(from_end > CLEAR * distance)
    if not len(left) or not len(arriving):
        return None
    resting = np.flatnonzero(from_start[: left[0]] <= band)  # still at the start, before it left
    start = int(resting[-1]) + 1 if len(resting) else 0
    arrived = np.flatnonzero(from_end[arriving[-1] + 1 :] <= band)  # at rest after it came in
    end = int(arriving[-1]) + 1 + int(arrived[0]) if len(arrived) else len(filled)
    return start, end, int(left[0]), int(arriving[-1]) + 1


class Motion(NamedTuple):
    """Where a trajectory's motion lies (samples)."""

    start: int  # the first sample kept: ``keep`` before the motion starts
    end: int  # one past the last sample kept
    rest_before: float  # samples of rest before the motion began (extrapolated, see find_motion)
    rest_after: float  # samples of rest after it ended


def _band(trajectory: np.ndarray, distance: float, share: float) -> float:
    """The band around a rest (m) for a motion of ``distance``: ``share`` of it or
    :data:`NOISE_K` times ``trajectory``'s sensor noise, whichever is wider (at most half of
    :data:`CLEAR`)."""
    return max(share, min(NOISE_K * noise_m(trajectory) / distance, CLEAR / 2)) * distance


def find_motion(trajectory: np.ndarray, share: float = SHARE, keep: int = KEEP) -> Motion | None:
    """The motion in ``trajectory``, or None if it reached nowhere.

    Near a rest a smooth reach's distance grows as the cube of the time since it began (a
    minimum-jerk reach's as 10 D tau^3), so the time it took from the band to :data:`CLEAR`
    says when it began: ``1 / ((CLEAR * D / band) ** (1 / 3) - 1)`` times that time before
    it left the band.  Reaches that rest 0.4 s before and 0.2 s after read true to 0.05 s
    with 1 mm of noise and short by up to 0.12 s with a camera's 3 mm (``tests/test_trim.py``);
    one without rests reads as 0.00 s at the median.
    """
    valid = np.flatnonzero(np.isfinite(trajectory[:, 0]))
    if len(valid) < 2:
        return None
    rest_start = np.median(trajectory[valid[:REST_SAMPLES]], axis=0)
    rest_end = np.median(trajectory[valid[-REST_SAMPLES:]], axis=0)
    distance = float(np.linalg.norm(rest_end - rest_start))
    if distance < STILL_M:
        return None
    band = _band(trajectory, distance, share)
    filled = fill_missing(trajectory)
    found = _crossings(filled, rest_start, rest_end, distance, band)
    if found is None:
        return None
    # where the hand rested, from all its samples there: three noisy ones put it up to a
    # noise's width off, and then a still hand can lie outside the band throughout
    before, after = valid[valid < found[0]], valid[valid >= found[1]]
    if len(before) > REST_SAMPLES:
        rest_start = np.median(trajectory[before], axis=0)
    if len(after) > REST_SAMPLES:
        rest_end = np.median(trajectory[after], axis=0)
    start, end, left, arrived = _crossings(filled, rest_start, rest_end, distance, band) or found
    ratio = (CLEAR * distance / band) ** (1 / 3) - 1
    rest_before = max(0.0, start - (left - start) / ratio)
    rest_after = max(0.0, len(trajectory) - end - (end - arrived) / ratio)
    return Motion(
        max(0, round(rest_before) - keep),
        min(len(trajectory), len(trajectory) - round(rest_after) + keep),
        rest_before,
        rest_after,
    )


def motion_span(
    trajectory: np.ndarray, share: float = SHARE, keep: int = KEEP
) -> tuple[int, int] | None:
    """``(start, end)`` (end exclusive) of the motion in ``trajectory``, or None if it reached nowhere."""
    motion = find_motion(trajectory, share, keep)
    return None if motion is None else (motion.start, motion.end)


def _from_start(trajectory: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """The hand's distance from where it rested at the start after every sample (a running
    median over the missing samples filled), and the valid samples; None with fewer than 2."""
    valid = np.flatnonzero(np.isfinite(trajectory[:, 0]))
    if len(valid) < 2:
        return None
    rest_start = np.median(trajectory[valid[:REST_SAMPLES]], axis=0)
    return running_median(np.linalg.norm(fill_missing(trajectory) - rest_start, axis=1)), valid


def comes_back(trajectory: np.ndarray) -> float | None:
    """How far the hand comes back towards where it began after its farthest point, as a share
    of that farthest distance (0: it ends there or beyond; 1: back at the start), or None for a
    trajectory that never went :data:`STILL_M` from its start.  Both distances are the running
    median's, the end's at the last valid sample (a hand still moving at the end is not read
    as a sample behind it)."""
    found = _from_start(trajectory)
    if found is None:
        return None
    distance, valid = found
    far = float(distance.max())
    if far < STILL_M:
        return None
    return max(0.0, (far - float(distance[valid[-1]])) / far)  # at its last valid sample


def farthest_end(trajectory: np.ndarray, share: float = SHARE) -> int:
    """One past the last sample within the band of the hand's farthest distance from where it
    began (the band as :func:`find_motion` takes it, of that distance), before it leaves it for
    good: where a recording that goes on to a return, or to a move away, is cut before it
    (``trim(..., to_farthest=True)``), its rest at the target kept for :func:`find_motion` to
    cut as it cuts any rest.  The whole trajectory for one that went nowhere, or stays there."""
    found = _from_start(trajectory)
    if found is None or (far := float(found[0].max())) < STILL_M:
        return len(trajectory)
    return int(np.flatnonzero(found[0] >= far - _band(trajectory, far, share))[-1]) + 1


@dataclass(frozen=True)
class Trimmed:
    """A trimmed dataset and what was cut."""

    dataset: Dataset
    cut_start_s: np.ndarray  # (M,) s cut before the motion
    cut_end_s: np.ndarray  # (M,) s cut after it
    still: np.ndarray  # (M,) bool: never moved, kept whole
    rest_before_s: np.ndarray  # (M,) s the hand rested before it began to move (extrapolated)
    rest_after_s: np.ndarray  # (M,) s it rested after it stopped
    noise_m: np.ndarray  # (M,) m: the sensor noise per axis read from each (:func:`noise_m`)
    keep: int  # samples kept before and after each motion


def trim(ds: Dataset, share: float = SHARE, keep: int = KEEP, to_farthest: bool = False) -> Trimmed:
    """Each trajectory of ``ds`` cut to its motion; labels, people, ids and copies kept.  With
    ``to_farthest``, each is first cut after its farthest point from where it began
    (:func:`farthest_end`), so that a return to the start does not count as the reach."""
    if not 0 < share < 1:
        raise DatasetError(
            f"share must be between 0 and 1 of the start-to-end distance, got {share}"
        )
    if keep < 0:
        raise DatasetError(f"keep must be 0 or more samples, got {keep}")
    pieces, cut_start, cut_end, still, rests, noise = [], [], [], [], [], []
    for j in range(len(ds)):
        whole = ds.trajectory(j)
        traj = whole[: farthest_end(whole, share)] if to_farthest else whole
        motion = find_motion(traj, share, keep)
        if motion is not None and int(np.isfinite(traj[motion.start : motion.end, 0]).sum()) < 2:
            motion = None  # the motion lies in missing samples: nothing to cut by
        start, end = (motion.start, motion.end) if motion is not None else (0, len(traj))
        pieces.append(traj[start:end])
        cut_start.append(start / ds.rate_hz)
        cut_end.append((len(whole) - end) / ds.rate_hz)
        still.append(motion is None)
        rests.append((0.0, 0.0) if motion is None else (motion.rest_before, motion.rest_after))
        noise.append(noise_m(whole))
    out = ds.with_trajectories(pieces)
    rests = np.array(rests).reshape(-1, 2) / ds.rate_hz
    return Trimmed(
        out,
        np.array(cut_start),
        np.array(cut_end),
        np.array(still, dtype=bool),
        rests[:, 0],
        rests[:, 1],
        np.array(noise),
        keep,
    )


def rest_shares(ds: Dataset, share: float = SHARE, keep: int = KEEP) -> tuple[float, float, float]:
    """Median s the hand rests before and after the motion (extrapolated: :func:`find_motion`),
    and the median share of a trajectory that rests beyond the ``keep`` samples at each end that
    the cell's reaches have too (over the trajectories that moved)."""
    result = trim(ds, share, keep)
    moved = ~result.still
    if not moved.any():
        return 0.0, 0.0, 0.0
    before, after = result.rest_before_s[moved], result.rest_after_s[moved]
    kept = keep / ds.rate_hz
    beyond = np.maximum(before - kept, 0.0) + np.maximum(after - kept, 0.0)
    frac = beyond * ds.rate_hz / ds.lengths[moved]
    return float(np.median(before)), float(np.median(after)), float(np.median(frac))


def summary(name: str, result: Trimmed) -> str:
    """What ``trim`` cut, in one line (and one more for trajectories kept whole)."""
    n = len(result.still)
    moved = ~result.still

    def median(values: np.ndarray) -> float:
        return float(np.median(values[moved])) if moved.any() else 0.0

    line = (
        f"{name}: {n} trajectories cut to their motion; a median "
        f"{median(result.cut_start_s):.2f} s cut before it and {median(result.cut_end_s):.2f} s "
        f"after it (at most {result.cut_start_s.max(initial=0):.2f} s and "
        f"{result.cut_end_s.max(initial=0):.2f} s), where the hand rested a median "
        f"{median(result.rest_before_s):.2f} s and {median(result.rest_after_s):.2f} s "
        f"({result.keep} samples of it kept at each end, as onset keeps them); the sensor's noise, "
        f"read from the data: a median {1e3 * np.median(result.noise_m):.1f} mm per axis"
    )
    if result.still.any():
        line += (
            f"\n  {int(result.still.sum())} end less than {STILL_M * 100:g} cm from where they began "
            "(or move only where samples are missing): kept whole, trajectories "
            f"{np.flatnonzero(result.still)[:10].tolist()}"
        )
    return line


# median share of a trajectory that rests beyond the 3 samples at each end of the cell's reaches,
# from which import and info say so: reaches without rests, the demo recordings and trimmed files
# read 0-3 %; reaches with 0.25 s of rest before and 0.1 s after 6-9 % with 1 mm of noise and
# 3-8 % under the camera model (3 mm, outliers, dropouts); with 0.4 s and 0.2 s 12-20 %
REST_NOTE = 0.05


def rest_note(ds: Dataset, name: str) -> str:
    """A note where ``ds``'s reaches rest still for :data:`REST_NOTE` or more of them ("" if not)."""
    before, after, frac = rest_shares(ds)
    if frac < REST_NOTE:
        return ""
    return (
        f"note: the hand rests still for a median {before:.2f} s before it moves and {after:.2f} s "
        f"after it stops ({100 * frac:.0f} % of a trajectory beyond the {KEEP} samples at each "
        "end that the cell's reaches have): accuracy at 40 % is then 40 % of "
        "a trajectory, not of the motion, and a network learns from still prefixes that the "
        "cell's reaches, cut 3 samples before the motion and after cessation, never have. "
        f"`python -m hrc_viz.data trim {name} --out TRIMMED.npz` cuts each to its motion"
    )


# the median share of its peak speed at which a file's reaches begin, from which import, info,
# evaluate, train, loso and compare say they begin in mid-motion.  On split 1's test reaches
# (the camera model's noise, and with 3 mm more) as `generate` writes them, as `trim` and the
# cell (from the rest) cut them, and cut where the speed first passes 5 % of its peak: a median
# 0.00-0.12 (90th percentile up to 0.21).  Cut 3 samples before the hand leaves the start area
# (the cell's onset without the rest look-back, and `perception track --segment` before it):
# 0.64-0.66 (10th percentile 0.48)
START_NOTE = 0.3
START_WINDOW_S = 0.1  # the speed is the distance moved over this long, at the start and at most


def start_speeds(ds: Dataset) -> np.ndarray:
    """Per trajectory, how fast the hand moves over its first :data:`START_WINDOW_S` (from its
    first valid sample), as a share of its fastest over any such window; NaN for a trajectory
    shorter than the window or that moves less than :data:`STILL_M`.  A reach cut from rest
    begins near 0; one cut in mid-motion near its speed there."""
    k = max(1, int(round(START_WINDOW_S * ds.rate_hz)))
    out = np.full(len(ds), np.nan)
    for j in range(len(ds)):
        traj = ds.trajectory(j)
        valid = np.flatnonzero(np.isfinite(traj[:, 0]))
        if len(valid) == 0 or len(traj) - valid[0] <= k:
            continue
        x = fill_missing(traj[valid[0] :])
        moved = np.linalg.norm(x[k:] - x[:-k], axis=1)
        if np.linalg.norm(x - x[0], axis=1).max() >= STILL_M:
            out[j] = moved[0] / moved.max()
    return out


def start_median(ds: Dataset) -> float | None:
    """The median of :func:`start_speeds` over ``ds`` (None where no reach counts)."""
    shares = start_speeds(ds)
    return None if np.all(np.isnan(shares)) else float(np.nanmedian(shares))


def recordings(ds: Dataset) -> Dataset:
    """``ds`` without its DMP copies, where it holds recordings too: a copy begins from a
    standstill wherever its recording began (copies of reaches cut 6 cm in read about half of
    what their recordings do), so copies would hide where the recordings were cut."""
    copies = ds.augmented if ds.augmented is not None else np.zeros(len(ds), bool)
    return ds if copies.all() or not copies.any() else ds.subset(np.flatnonzero(~copies))


# how to cut reaches that begin in mid-motion, for both notes below
RECUT = (
    "with some rest before the motion (files that `perception track --segment` "
    "made before the look-back: track the recordings again; a lab's trials cut at a speed "
    "threshold: export them whole and cut them with `python -m hrc_viz.data trim`), or run the "
    "cell with `onset: {rest_lookback: 0}`, which begins a reach 3 samples before the hand "
    "leaves the start area"
)


def start_note(ds: Dataset, name: str) -> str:
    """A note where ``ds``'s reaches begin with the hand already moving ("" if not), read on its
    :func:`recordings`."""
    median = start_median(recordings(ds))
    if median is None or median < START_NOTE:
        return ""
    return (
        f"note: {name}'s reaches begin with the hand already moving: over their first "
        f"{START_WINDOW_S:g} s it moves at a median {100 * median:.0f} % of its peak "
        f"speed (a reach from rest begins near 0; this note from {100 * START_NOTE:.0f} %). The cell "
        "hands a model each reach from where the hand last rested (onset.rest_lookback), so a "
        "model trained on these is given there a start it never learnt from, and accuracy on "
        f"them is read on reaches that skip their start. Cut them again {RECUT}"
    )


def start_record(ds: Dataset) -> dict:
    """What a checkpoint keeps of how its training reaches began (``train["reach_start"]``),
    from which :func:`model_start_note` speaks where the model is used; on its
    :func:`recordings`."""
    real = recordings(ds)
    median = start_median(real)
    return {
        "median_share_of_peak_speed": None if median is None else round(median, 3),
        "window_s": START_WINDOW_S,
        "trajectories": len(real),
        "what": f"over each training recording's first {START_WINDOW_S:g} s (DMP copies left "
        f"out), the hand's speed as a share of its fastest over any {START_WINDOW_S:g} s "
        "(data.trim.start_speeds); the median",
    }


def trained_start(ckpt: dict) -> float | None:
    """The median of :func:`start_record` that checkpoint ``ckpt`` keeps (None for one made
    before it was kept, or of reaches none of which counts)."""
    record = (ckpt.get("train") or {}).get("reach_start") or {}
    return record.get("median_share_of_peak_speed")


def model_start_note(median: float | None, name: str, rest_lookback: float) -> str:
    """A note where model ``name``, whose training reaches began at a median ``median`` of their
    peak speed (:func:`trained_start`), learnt from reaches that began in mid-motion ("" if not,
    or if ``median`` is None), in a cell whose ``onset.rest_lookback`` is ``rest_lookback``: ""
    where the cell itself gives it such reaches (0: no look-back)."""
    if median is None or median < START_NOTE or rest_lookback == 0:
        return ""
    return (
        f"note: {name} learnt from reaches that begin with the hand already moving (over their "
        f"first {START_WINDOW_S:g} s at a median {100 * median:.0f} % of its peak speed; from rest "
        "near 0). The cell hands it each reach from where the hand last rested "
        f"(onset.rest_lookback), a start it never learnt from. Train it again on its reaches cut {RECUT}"
    )


# a recording that ends this share of its farthest distance from the start back towards the start
# came back; from this share of a file's recordings that do, import, info, evaluate, train, loso
# and compare say so.  generate's recordings (the shipped, diverse and 12-target populations,
# and split 1's copies) come back a median 0.1 % (the sensor's noise at the end), at most 2 %;
# the demo recordings at most 0.7 %; a reach followed by half of its return, 50 %
RETURN_SHARE = 0.2
RETURN_NOTE = 0.25


def return_note(ds: Dataset, name: str) -> str:
    """A note where :data:`RETURN_NOTE` or more of ``ds``'s recordings come back towards their
    start after their farthest point (:func:`comes_back`), read on its :func:`recordings`."""
    real = recordings(ds)
    back = [b for j in range(len(real)) if (b := comes_back(real.trajectory(j))) is not None]
    returned = [b for b in back if b >= RETURN_SHARE]
    if not back or len(returned) < RETURN_NOTE * len(back):
        return ""
    return (
        f"note: in {len(returned)} of {len(back)} recordings the hand comes back a median "
        f"{100 * float(np.median(returned)):.0f} % of the way to where it began after its farthest "
        "point (a return to the start after the target, or a move away from it): a reach in the "
        "cell ends at its slot (cessation), so accuracy at 100 % is then of a hand on its way back "
        "and a network learns the way back as part of the reach. "
        f"`python -m hrc_viz.data trim {name} --out TRIMMED.npz --to-farthest` ends each at its "
        "farthest point"
    )


OUT_SHARE = 0.5  # of its farthest distance: the hand is out on a reach from here


def _excursions(trajectory: np.ndarray) -> tuple[np.ndarray, list[tuple[int, int, bool]]]:
    """The hand's distance from where it began (:func:`_from_start`), and each run of samples
    farther than :data:`RETURN_SHARE` of its farthest distance from there, as ``(first, one past
    the last, whether it went :data:`OUT_SHARE` of that distance)``; no runs for a trajectory
    that went nowhere (:data:`STILL_M`)."""
    found = _from_start(trajectory)
    if found is None or (far := float(found[0].max())) < STILL_M:
        return np.zeros(len(trajectory)), []
    distance, first = found[0], int(found[1][0])
    away = np.concatenate([[False], distance[first:] > RETURN_SHARE * far, [False]])
    edges = np.flatnonzero(np.diff(away.astype(np.int8)))
    runs = [
        (
            first + int(a),
            first + int(b),
            bool(distance[first + a : first + b].max() >= OUT_SHARE * far),
        )
        for a, b in zip(edges[::2], edges[1::2])
    ]
    return distance, runs


def outing_spans(trajectory: np.ndarray) -> list[tuple[int, int]]:
    """Each time the hand went out from where it began, as ``(out, back)``: the first sample at
    :data:`OUT_SHARE` of its farthest distance, and the first after it back within
    :data:`RETURN_SHARE` of it (the trajectory's length where it never came back).  The hand
    counts as out again only once it was back, so a hesitation on the way or a reach's own
    return counts once; none for a trajectory that went nowhere (:data:`STILL_M`)."""
    distance, runs = _excursions(trajectory)
    far = distance.max(initial=0.0)
    return [
        (a + int(np.argmax(distance[a:b] >= OUT_SHARE * far)), b) for a, b, counts in runs if counts
    ]


def outings(trajectory: np.ndarray) -> int:
    """How many times the hand went out from where it began (:func:`outing_spans`): 1 for a
    reach, with or without its return, however it hesitates on the way; 2 or more for a
    recording of several reaches, each back to the start (0 for one that went nowhere)."""
    return len(outing_spans(trajectory))


STILL_S = 0.2  # s: a window this long whose samples lie within the band of their median is a rest
STILL_BAND_M = 0.005  # m: the narrowest such band (a noisy sensor widens it, as trim's)
REST_LEAD_S = 0.4  # s of a rest kept before its last window, for find_motion to read it from


def _last_rest(
    trajectory: np.ndarray, lo: int, hi: int, rate_hz: float, noise: float
) -> int | None:
    """Where to begin a piece that holds the last rest of :data:`STILL_S` or more in
    ``trajectory[lo:hi]`` (the hand's positions, a running median of :data:`MEDIAN_SAMPLES` per
    axis so that a lone outlier does not break it, all within :data:`STILL_BAND_M`, or
    :data:`NOISE_K` times the sensor's ``noise``, of their median), or None where the hand never
    rested there.  The last still window may reach up to its own width into the next reach,
    whose first mm are slow, so the piece begins :data:`REST_LEAD_S` and that width before it,
    or where the rest began if that is later: the slow end of the way back may lie within the
    band too, and is better left to the piece before."""
    width = max(3, round(STILL_S * rate_hz))
    if hi - lo < width:
        return None
    band = max(STILL_BAND_M, NOISE_K * np.sqrt(3.0) * noise)
    filled = fill_missing(trajectory)[lo:hi]
    smooth = np.stack([running_median(filled[:, a]) for a in range(3)], axis=1)
    windows = np.lib.stride_tricks.sliding_window_view(smooth, width, axis=0)  # (n, 3, width)
    centre = np.median(windows, axis=2, keepdims=True)
    still = np.linalg.norm(windows - centre, axis=1).max(axis=1) <= band
    if not still.any():
        return None
    last = int(np.flatnonzero(still)[-1])  # begins at most a few samples into the next reach
    moving = np.flatnonzero(~still[:last])  # the rest began after the hand last moved before it
    began = int(moving[-1]) + 1 if len(moving) else 0
    return lo + max(began, last - width - round(REST_LEAD_S * rate_hz))


@dataclass(frozen=True)
class Split:
    """A dataset of sessions cut into one trajectory per reach (:func:`split`)."""

    trimmed: Trimmed  # the reaches, each cut to its farthest point and to its motion
    source: np.ndarray  # (K,) the recording each reach was cut from
    short: np.ndarray  # (M,) times each recording's hand left its start without going out
    targets: bool = False  # whether the targets were known (a near one's reach then counts)


def _at_target(
    trajectory: np.ndarray,
    a: int,
    b: int,
    distance: np.ndarray,
    targets: np.ndarray,
    spacing: float,
) -> bool:
    """Whether the hand, at its farthest from the start in ``trajectory[a:b]`` (the median of
    the :data:`MEDIAN_SAMPLES` samples there), lies within half ``spacing`` of a target."""
    peak = a + int(np.argmax(distance[a:b]))
    half = MEDIAN_SAMPLES // 2
    where = np.median(fill_missing(trajectory)[max(a, peak - half) : peak + half + 1], axis=0)
    return bool(np.linalg.norm(targets - where, axis=1).min() <= spacing / 2)


def _pieces(
    trajectory: np.ndarray,
    rate_hz: float,
    noise: float,
    targets: tuple[np.ndarray, float] | None,
    least: float = 0.0,
) -> list[tuple[int, int, int]]:
    """``trajectory`` cut into one piece per reach (:func:`split`), as ``(first, one past the
    last, how many times the hand went out in it without it counting as a reach)``.  Each piece
    is cut again from where it begins, until each holds one reach: where the hand's rest drifts
    over a session (towards the targets, by more than :data:`RETURN_SHARE` of the farthest
    reach), it never comes back to where the session began, and reaches after that would stay
    in one piece; from the rest each piece begins at, they are told apart again.  There a reach
    must still go ``least`` (m: :data:`OUT_SHARE` of the session's farthest) or end at a target:
    in a piece of a near reach and a false start, the false start goes over half as far as
    the near reach."""
    distance, runs = _excursions(trajectory)
    runs = [(a, b, counts and distance[a:b].max() >= least) for a, b, counts in runs]
    if targets is not None:
        runs = [
            (a, b, counts or _at_target(trajectory, a, b, distance, *targets))
            for a, b, counts in runs
        ]
    out = [(a, b) for a, b, counts in runs if counts]
    if len(out) < 2:
        return [(0, len(trajectory), sum(1 for *_, counts in runs if not counts))]
    cuts = [0]
    for (_, back), (nxt, _) in zip(out, out[1:]):
        rest = _last_rest(trajectory, back, nxt, rate_hz, noise)
        cuts.append(back + int(np.argmin(distance[back:nxt])) if rest is None else rest)
    cuts.append(len(trajectory))
    least = max(least, OUT_SHARE * float(distance.max()))
    found = []
    for a, b in zip(cuts, cuts[1:]):  # each piece is shorter than the whole: this ends
        inner = _pieces(trajectory[a:b], rate_hz, noise, targets, least)
        found += [(a + c, a + d, k) for c, d, k in inner]
    return found


def split(ds: Dataset, share: float = SHARE, keep: int = KEEP, ref: Dataset | None = None) -> Split:
    """Each recording of ``ds`` cut into its reaches (``trim --split``): a session recorded
    whole, the hand out to a target and back to its start each time.

    A reach is each time the hand went out (:func:`outing_spans`, the rule the import's
    several-reaches note counts by).  Between two of them the recording is cut in the hand's
    last rest before the next reach (:func:`_last_rest`), or where the hand came nearest to
    where the recording began if it never rested there.  So each piece holds one reach, its
    return and the way to the next start, and begins at a rest.  Each piece is then cut as
    ``trim --to-farthest`` cuts a recording: at its farthest point, then to its motion (on the
    demo's reaches recorded as sessions, to within 3 samples of what it cuts of each reach's
    trial alone: ``tests/test_trim.py``).  A reach that goes less than :data:`OUT_SHARE` as
    far as the recording's farthest does not count as one, so it stays in the piece before it,
    whose own farthest point is kept: such runs are counted in :attr:`Split.short`.  Where the
    targets are known (``ref``, as for :func:`label_by_end`), such a run counts as a reach
    where the hand's farthest point in it lies within half the targets' spacing of one: a
    reach to a near target, not a false start.  Each piece is cut again by the same rule
    from the rest it begins at (:func:`_pieces`), so that a rest that drifts over a long
    session does not join reaches.  Labels and people are the recording's; each reach
    becomes a recording of its own, without a ``recording_id`` (as an import's: ids of the
    session would name one recording for many, and ids 0..K-1 would meet another file's in
    ``merge``).  A recording that went nowhere is kept whole, as ``trim`` keeps it."""
    copies = ds.augmented if ds.augmented is not None else np.zeros(len(ds), bool)
    if copies.any():
        raise DatasetError(
            f"the dataset holds {int(copies.sum())} DMP copies: split its recordings, then augment"
        )
    targets = None if ref is None else _targets(ref)[1:]
    pieces, source, short = [], [], []
    for j in range(len(ds)):
        traj = ds.trajectory(j)
        found = _pieces(traj, ds.rate_hz, noise_m(traj), targets)
        pieces += [traj[a:b] for a, b, _ in found]
        source += [j] * len(found)
        short.append(sum(k for *_, k in found))
    idx = np.array(source, dtype=np.int64)
    cut = from_trajectories(
        pieces,
        ds.labels[idx],
        ds.class_names,
        ds.rate_hz,
        subject=None if ds.subject is None else ds.subject[idx],
    )
    trimmed = trim(cut, share, keep, to_farthest=True)
    return Split(trimmed, idx, np.array(short, dtype=np.int64), targets is not None)


def end_points(ds: Dataset) -> np.ndarray:
    """``(m, 3)``: where each class's recordings of ``ds`` end (the median of their last valid
    samples; NaN for a class without one)."""
    real = recordings(ds)
    ends = np.array([t[np.isfinite(t[:, 0])][-1] for t in real.trajectories()])
    return np.array(
        [
            np.median(ends[real.labels == c], axis=0) if (real.labels == c).any() else [np.nan] * 3
            for c in range(ds.n_classes)
        ]
    )


class Labelled(NamedTuple):
    """Reaches labelled by where they end (:func:`label_by_end`)."""

    dataset: Dataset
    distance: np.ndarray  # (K,) m from each reach's end to its class's end point
    spacing: float  # m between the two nearest class end points


def _targets(ref: Dataset) -> tuple[np.ndarray, np.ndarray, float]:
    """The classes of ``ref`` that have an end point (:func:`end_points`), those points
    ``(k, 3)``, and the distance between the two nearest; refused with fewer than 2, or two
    within :data:`STILL_M` (a reference whose reaches come back to their start)."""
    ends = end_points(ref)
    known = np.flatnonzero(np.isfinite(ends[:, 0]))
    if len(known) < 2:
        raise DatasetError(
            f"the reference names where {len(known)} class ends: at least 2 are needed to tell "
            "reaches apart by where they end"
        )
    between = np.linalg.norm(ends[known][:, None] - ends[known][None], axis=2)
    spacing = float(between[np.triu_indices(len(known), 1)].min())
    if spacing < STILL_M:
        raise DatasetError(
            f"two classes of the reference end within {100 * spacing:.1f} cm of each other: its "
            "reaches must end at their targets (trim it with --to-farthest where they come back)"
        )
    return known, ends[known], spacing


def label_by_end(ds: Dataset, ref: Dataset) -> Labelled:
    """``ds`` with each trajectory labelled by the class of ``ref`` whose end point
    (:func:`end_points`) lies nearest its last valid sample, with ``ref``'s class names: a
    session's reaches to several targets, labelled from reaches recorded in the same frame
    whose targets are known.  Refused where most reaches end over half the classes' spacing from
    every end point (another frame or unit); a few such reaches are noted
    (:func:`label_summary`)."""
    known, targets, spacing = _targets(ref)
    ends = np.array([t[np.isfinite(t[:, 0])][-1] for t in ds.trajectories()])
    gaps = np.linalg.norm(ends[:, None] - targets[None], axis=2)
    nearest = np.argmin(gaps, axis=1)
    distance = gaps[np.arange(len(ds)), nearest]
    if np.median(distance) > spacing / 2:
        raise DatasetError(
            f"the reaches end a median {100 * np.median(distance):.1f} cm from the reference's "
            f"nearest class end point, over half the {100 * spacing:.1f} cm between its two "
            "nearest: is the reference in the same frame and unit as the reaches?"
        )
    out = ds.with_trajectories(ds.trajectories(), known[nearest], ref.class_names)
    return Labelled(out, distance, spacing)


def split_summary(name: str, result: Split) -> str:
    """What ``trim --split`` cut, in a few lines."""
    m = len(result.short)
    counts = np.bincount(result.source, minlength=m)
    shown = ", ".join(str(int(c)) for c in counts[:10]) + (", ..." if m > 10 else "")
    lines = [
        f"{name}: {m} recording{'s' if m > 1 else ''} cut into {len(result.source)} reaches ({shown})"
    ]
    if result.short.any():
        which = np.flatnonzero(result.short)
        times = int(result.short.sum())
        besides, why = (
            (" or to a target of the reference", "a false start")
            if result.targets
            else (
                "",
                "a false start, or a reach to a target under half as far: --label-by REF.npz, "
                "which knows where the targets are, cuts such reaches",
            )
        )
        lines.append(
            f"  note: in recordings {which[:10].tolist()} (counted from 0) the hand left its start "
            f"{'once' if times == 1 else f'{times} times'} in all and came back without going "
            f"{OUT_SHARE:.0%} as far as its farthest reach{besides}: not cut as a reach ({why}). "
            "Each stays in the reach before it, which ends at its own farthest point"
        )
    return "\n".join(lines)


def label_summary(ref_name: str, result: Labelled) -> str:
    """How well the reaches' ends met ``ref_name``'s class end points, with a note where a label
    is a guess (an end over half the classes' spacing from every end point)."""
    cm = 100 * result.distance
    line = (
        f"each reach labelled with the class of {ref_name} whose reaches end nearest its end: "
        f"a median {np.median(cm):.1f} cm from that end point (at most {cm.max():.1f} cm); "
        f"the classes' end points lie at least {100 * result.spacing:.1f} cm apart"
    )
    far = np.flatnonzero(result.distance > result.spacing / 2)
    if len(far):
        line += (
            f"\n  note: {len(far)} reach{'es' if len(far) > 1 else ''} (trajectories "
            f"{far[:10].tolist()}) {'end' if len(far) > 1 else 'ends'} over half that "
            f"spacing from every end point of {ref_name}: their labels are guesses (is "
            f"{ref_name} in the same frame and unit? did these reaches stop short?)"
        )
    return line


def several_note(ds: Dataset, name: str) -> str:
    """A note naming the recordings of ``ds`` that hold several reaches (:func:`outings`): each
    recording is read as one reach, so every figure of such a file mixes reaches."""
    real = recordings(ds)
    return _several_text([outings(t) for t in real.trajectories()], name)


def _several_text(counts: list[int], name: str) -> str:
    """:func:`several_note`'s text for the recordings' counts of reaches ("" where none has 2)."""
    several = [j for j, k in enumerate(counts) if k >= 2]
    if not several:
        return ""
    which = ", ".join(str(j) for j in several[:5]) + (", ..." if len(several) > 5 else "")
    most = max(counts)
    return (
        f"note: {len(several)} of {len(counts)} recordings of {name} hold several reaches (the "
        f"hand goes out and comes back to where it began up to {most} times; recordings {which}, "
        "counted from 0): each recording is read as one reach, so cut them first: "
        f"`python -m hrc_viz.data trim {name} --out REACHES.npz --split` (add `--label-by "
        "REF.npz` where they went to several targets)"
    )


def notes(ds: Dataset, name: str) -> list[str]:
    """What :func:`rest_note`, :func:`start_note`, :func:`return_note` and
    :func:`several_note` say of ``ds`` (the empty ones left out).  Where some recordings hold
    several reaches, the first three are read on the others alone: a session's rests and
    returns are its reaches' own, and ``trim`` or ``--to-farthest`` would not mend them."""
    real = recordings(ds)
    counts = [outings(t) for t in real.trajectories()]  # read once, for both
    several = _several_text(counts, name)
    single = ds
    if several:
        one = [j for j, k in enumerate(counts) if k < 2]
        single = real.subset(one) if one else None
    found = (
        [] if single is None else [f(single, name) for f in (rest_note, start_note, return_note)]
    )
    return [note for note in [*found, several] if note]
