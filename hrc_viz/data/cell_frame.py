"""Recordings moved into the workcell's frame: ``python -m hrc_viz.data to-cell IN.npz --out OUT.npz``.

A lab records a worker at the casting model with its own motion-capture system, whose
origin lies wherever the system was calibrated, often a metre or more away, with y up
instead of z.  A model trained on those recordings learns where the hand is in that frame,
so in the cell every hand lies outside all it saw (the app refuses it:
:func:`hrc_viz.intent.streaming.frame_problem`).

Where the recordings were made at the cell's own layout, their targets are its slots, so
the frame is found from the recordings themselves.  Class ``c`` is slot ``c`` (as
everywhere in the project), so its reaches' end point (:func:`hrc_viz.data.trim.end_points`)
is the slot's position raised by the fingertip's height over it at the end of a reach
(``synthetic.fingertip_height``), and the recordings' start point (the median of their first
samples) is the start area's centre.  The proper rotation and shift that fit these points
best, in least squares (Kabsch's method, on the SVD of their covariance), move every sample.

What the fit cannot tell, it checks:

* the residual at each point: over half the spacing of the two nearest slots, a reach
  would come down nearer another slot than its own, so the file is refused, with the residual
  at each point (a file in mm, a layout not the cell's, or reaches that come back to the start);
* which way is up.  The slots lie on a line and the start area's centre is nearly as far from
  each end of it, so the classes in the reverse order fit almost as well, with the cell turned
  upside down.  Reaches rise over the table on their way, so where they dip instead (a median
  of :data:`DIP_M` or more below the straight line from start to end at mid-reach), the file
  is refused, naming the class order as the likely cause and how well the reverse order fits;
  ``--order`` (:func:`reordered`) gives the file's class at each slot.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_viz.data.format import Dataset, DatasetError
from hrc_viz.data.trim import end_points, recordings
from hrc_viz.workcell import Workcell

FRAME_M = 0.5  # m: reaches centred this far from the workcell's middle were in another frame
DIP_M = 0.01  # m: reaches that dip this far below the chord at mid-reach are upside down
FLAT_M = 0.01  # m: reaches that rise less than this at mid-reach say nothing of which way is up


@dataclass(frozen=True)
class Fit:
    """The rigid motion that moves a file's recordings into the workcell's frame."""

    rotation: np.ndarray  # (3, 3) proper rotation: cell <- file
    translation: np.ndarray  # (3,) m
    residual_m: np.ndarray  # (m + 1,) m at each slot's end point, then at the start
    names: tuple[str, ...]  # what each residual is of
    limit_m: float  # the largest residual accepted: half the two nearest slots' spacing
    rise_m: float  # median height of the reaches over their chord at mid-reach, after the move

    def apply(self, points: np.ndarray) -> np.ndarray:
        """``points`` ``(n, 3)`` in the cell's frame (NaN rows stay NaN)."""
        return points @ self.rotation.T + self.translation

    @property
    def angle_deg(self) -> float:
        cos = (np.trace(self.rotation) - 1.0) / 2.0
        return float(np.degrees(np.arccos(np.clip(cos, -1.0, 1.0))))


def kabsch(source: np.ndarray, target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The proper rotation ``R`` and shift ``t`` minimising ``sum |R p + t - q|^2`` over the
    rows of ``source`` (p) and ``target`` (q)."""
    p0, q0 = source.mean(axis=0), target.mean(axis=0)
    u, _, vt = np.linalg.svd((source - p0).T @ (target - q0))
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    rotation = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return rotation, q0 - rotation @ p0


def _starts(ds: Dataset) -> np.ndarray:
    return np.array([t[np.isfinite(t[:, 0])][0] for t in ds.trajectories()])


def _rise(ds: Dataset, rotation: np.ndarray) -> float:
    """The median, over the recordings, of how far the hand lies above (cell z, after
    ``rotation``) the straight line from its first to its last sample, over the middle third of
    the reach (the mean there)."""
    rises = []
    for t in ds.trajectories():
        valid = t[np.isfinite(t[:, 0])] @ rotation.T
        if len(valid) < 6:
            continue
        share = np.linspace(0.0, 1.0, len(valid))[:, None]
        chord = valid[0] + share * (valid[-1] - valid[0])
        middle = slice(len(valid) // 3, max(len(valid) // 3 + 1, 2 * len(valid) // 3))
        rises.append(float(np.mean(valid[middle, 2] - chord[middle, 2])))
    return float(np.median(rises)) if rises else 0.0


def reordered(ds: Dataset, order: list[int]) -> Dataset:
    """``ds`` with its class ``order[k]`` as class ``k`` (slot ``k``), names and all."""
    if sorted(order) != list(range(ds.n_classes)):
        raise DatasetError(
            f"--order must name each of the file's {ds.n_classes} classes (0..{ds.n_classes - 1}) "
            f"once, in the slots' order; got {','.join(map(str, order))}"
        )
    new = np.argsort(order)  # the file's class c becomes class new[c]
    return ds.with_trajectories(ds.trajectories(), new[ds.labels], ds.class_names[order])


def fit_to_cell(ds: Dataset, cell: Workcell, fingertip_height: float) -> Fit:
    """The rigid motion that takes ``ds``'s class end points to ``cell``'s slots (raised by
    ``fingertip_height``) and its start point to the start area's centre; refused where the
    points do not fit, or the reaches come out upside down (module docstring)."""
    fit = _fit(ds, cell, fingertip_height)
    if fit.rise_m <= -DIP_M:
        reverse = list(range(ds.n_classes))[::-1]
        try:
            other = _fit(reordered(ds, reverse), cell, fingertip_height)
        except DatasetError:  # the reverse order does not fit the points: nothing to offer
            other = None
        instead = (
            f" In the reverse order (--order {','.join(map(str, reverse))}) the points fit to "
            f"{100 * other.residual_m.max():.1f} cm and the reaches rise {100 * other.rise_m:.1f} "
            "cm."
            if other is not None and other.rise_m > DIP_M
            else ""
        )
        raise DatasetError(
            f"moved into the workcell's frame, the reaches dip a median {100 * -fit.rise_m:.1f} cm "
            "below the straight line from start to end at mid-reach, where a hand rises over "
            "the table: the cell is upside down. The slots lie in a row with the start nearly "
            "as far from each end, so the classes in the reverse order fit about as well: are "
            f"they in the slots' order, class 0 ({ds.class_names[0]}) at the first slot "
            f"({cell.slot_names[0]})? --order gives the file's class at each slot.{instead}"
        )
    return fit


def _fit(ds: Dataset, cell: Workcell, fingertip_height: float) -> Fit:
    """:func:`fit_to_cell` up to the check of which way is up."""
    real = recordings(ds)
    if ds.n_classes != cell.n_slots:
        raise DatasetError(
            f"the file has {ds.n_classes} classes and the workcell {cell.n_slots} slots: class c "
            "is slot c, so a file for the cell has one class per slot"
        )
    ends = end_points(real)
    empty = [str(ds.class_names[c]) for c in range(ds.n_classes) if not np.isfinite(ends[c, 0])]
    if empty:
        raise DatasetError(
            f"no recording of class {', '.join(empty)}: each slot's end point is needed to find "
            "the frame"
        )
    source = np.vstack([ends, np.median(_starts(real), axis=0)])
    target = np.vstack(
        [cell.slot_positions + [0.0, 0.0, fingertip_height], np.asarray(cell.start_area.center)]
    )
    rotation, translation = kabsch(source, target)
    residual = np.linalg.norm(source @ rotation.T + translation - target, axis=1)
    slots = cell.slot_positions
    between = np.linalg.norm(slots[:, None] - slots[None], axis=2)
    limit = float(between[np.triu_indices(len(slots), 1)].min()) / 2
    names = (
        *(
            s if s == str(ds.class_names[c]) else f"{s} (class {ds.class_names[c]})"
            for c, s in enumerate(cell.slot_names)
        ),
        "the start",
    )
    fit = Fit(rotation, translation, residual, names, limit, _rise(real, rotation))
    if residual.max() > limit:
        spread = np.linalg.norm(ends - ends.mean(axis=0), axis=1).mean()
        cell_spread = np.linalg.norm(slots - slots.mean(axis=0), axis=1).mean()
        hint = (
            f" The file's end points lie {spread / cell_spread:.0f} times as far apart as the "
            "slots: is it in mm (import it with --unit mm)?"
            if spread > 5 * cell_spread
            else " Do its reaches end at their targets (trim --to-farthest where they come back), "
            "and was it recorded at this cell's layout, its classes in the slots' order?"
        )
        raise DatasetError(
            f"the file's end points and start do not fit the workcell's slots and start area: "
            f"{residuals(fit)}; over {100 * limit:.1f} cm (half the nearest slots' spacing) a "
            f"reach would end nearer another slot than its own.{hint}"
        )
    return fit


def residuals(fit: Fit) -> str:
    """Each point's residual, in cm."""
    return ", ".join(f"{n} {100 * r:.1f} cm" for n, r in zip(fit.names, fit.residual_m))


def moved(ds: Dataset, fit: Fit) -> Dataset:
    """``ds`` with every sample moved by ``fit``; labels, people, ids and copies kept."""
    return ds.with_trajectories([fit.apply(t) for t in ds.trajectories()])


def summary(name: str, fit: Fit) -> str:
    """What ``to-cell`` did, in a few lines: the motion, the residuals, the rise."""
    rows = "\n".join(
        "    [" + ", ".join(f"{v:+.4f}" for v in row) + f", {t:+.4f}]"
        for row, t in zip(fit.rotation, fit.translation)
    )
    lines = [
        f"{name} moved into the workcell's frame: a rotation of {fit.angle_deg:.1f} deg and a "
        f"shift of {np.linalg.norm(fit.translation):.2f} m (cell <- file, in m):\n{rows}",
        f"  off after the move: {residuals(fit)} (at most {100 * fit.limit_m:.1f} cm accepted)",
        f"  the reaches rise a median {100 * fit.rise_m:.1f} cm over the straight line from start "
        "to end at mid-reach",
    ]
    if fit.rise_m < FLAT_M:
        lines.append(
            "  note: the reaches barely rise over the table, which leaves which way is up to the "
            "class order alone: check that class 0 is the first slot, and the reaches in the app"
        )
    return "\n".join(lines)


def cell_middle(cell: Workcell) -> np.ndarray:
    """Between the start and the goal area's centres, where the cell's reaches lie around."""
    return (np.asarray(cell.start_area.center) + np.asarray(cell.goal_area.center)) / 2


def frame_offset(mean: np.ndarray, cell: Workcell) -> tuple[str, float] | None:
    """Where reaches lie around (``mean``, as text) and how far that is from ``cell``'s middle,
    where it is over :data:`FRAME_M`: they were recorded in another frame (None otherwise)."""
    off = float(np.linalg.norm(np.asarray(mean) - cell_middle(cell)))
    return None if off <= FRAME_M else (", ".join(f"{v:+.2f}" for v in mean), off)


def _off(ds: Dataset, cell: Workcell) -> tuple[str, float] | None:
    return frame_offset(np.nanmean(ds.positions, axis=0), cell)


def _moved_in(name: str) -> str:
    return (
        "Recorded at the cell's layout, they are moved into its frame by `python -m "
        f"hrc_viz.data to-cell {name} --out CELL.npz`"
    )


def frame_note(ds: Dataset, cell: Workcell, name: str) -> str:
    """A note where ``ds``'s samples lie around a point over :data:`FRAME_M` from ``cell``'s
    middle: recorded in another frame, which training does not mind and the app does
    (:func:`hrc_viz.intent.streaming.frame_problem`); "" otherwise."""
    if (found := _off(ds, cell)) is None:
        return ""
    return (
        f"note: the reaches lie around ({found[0]}) m, {found[1]:.2f} m from the workcell's "
        "middle: recorded in another frame (a motion-capture lab's). Training and evaluation do "
        f"not mind, but the app refuses a model of them on world positions. {_moved_in(name)}"
    )


def hand_frame_problem(ds: Dataset, cell: Workcell, name: str) -> str:
    """Why ``ds`` cannot be the worker's hand in ``cell`` (the app's replay, the benchmark's
    worker): its samples lie in another frame, so the hand would never come into the cell, and
    onset, the speed scaling and every prediction would see nothing; "" where they may."""
    if (found := _off(ds, cell)) is None:
        return ""
    return (
        f"{name}'s reaches lie around ({found[0]}) m, {found[1]:.2f} m from the workcell's "
        f"middle (more than {FRAME_M:g} m): recorded in another frame, so as the worker's hand "
        f"it would never come into the cell. {_moved_in(name)}"
    )
