"""The dataset format: variable-length 3D hand trajectories in one ``.npz`` file, validated at load.

Fields (``np.load(..., allow_pickle=False)``):

==============  ========  ======  =============================================
key             dtype     shape   meaning
==============  ========  ======  =============================================
positions       float32   (N, 3)  hand positions, metres, world frame; a row of
                                  three NaN is a missing sample (lost detection)
offsets         int64     (M+1,)  trajectory j is ``positions[offsets[j]:offsets[j+1]]``
labels          int64     (M,)    class (slot) index in ``0 .. m-1``
class_names     str       (m,)    one name per class
rate_hz         float64   ()      sampling rate, Hz
subject         int64     (M,)    optional: who performed it (augmented copies keep it)
recording_id    int64     (M,)    optional: the recording a trajectory is, or derives from
augmented       bool      (M,)    optional: True for a DMP-augmented copy
==============  ========  ======  =============================================

NaN policy: a sample is either fully finite or fully NaN (missing); a
trajectory needs at least 2 finite samples, and its first and last samples are
allowed to be missing.  ``inf`` is never allowed.

Files are written byte-for-byte deterministically (fixed zip timestamps), so
the same data gives the same file hash.
"""

from __future__ import annotations

import io
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

OPTIONAL = ("subject", "recording_id", "augmented")
REQUIRED = ("positions", "offsets", "labels", "class_names", "rate_hz")


class DatasetError(ValueError):
    """A dataset file or array that breaks the format; the message names the file and trajectory."""


@dataclass
class Dataset:
    """M trajectories of 3D positions, flat ``positions`` with ``offsets``; see the module docstring."""

    positions: np.ndarray
    offsets: np.ndarray
    labels: np.ndarray
    class_names: np.ndarray
    rate_hz: float
    subject: np.ndarray | None = None
    recording_id: np.ndarray | None = None
    augmented: np.ndarray | None = field(default=None)

    def __post_init__(self) -> None:
        validate(self)

    # ------------------------------------------------------------------ access

    def __len__(self) -> int:
        return len(self.labels)

    @property
    def n_classes(self) -> int:
        return len(self.class_names)

    @property
    def lengths(self) -> np.ndarray:
        return np.diff(self.offsets)

    def trajectory(self, j: int) -> np.ndarray:
        """Trajectory ``j`` as a float64 ``(n, 3)`` array (a copy)."""
        if not 0 <= j < len(self):
            raise IndexError(f"trajectory {j} out of range 0..{len(self) - 1}")
        return self.positions[self.offsets[j] : self.offsets[j + 1]].astype(np.float64)

    def trajectories(self) -> list[np.ndarray]:
        return [self.trajectory(j) for j in range(len(self))]

    def subset(self, indices: np.ndarray | list[int]) -> Dataset:
        """The trajectories at ``indices``, in that order."""
        idx = np.asarray(indices, dtype=np.int64)
        trajs = [self.positions[self.offsets[j] : self.offsets[j + 1]] for j in idx]
        return from_trajectories(
            trajs,
            self.labels[idx],
            self.class_names,
            self.rate_hz,
            subject=None if self.subject is None else self.subject[idx],
            recording_id=None if self.recording_id is None else self.recording_id[idx],
            augmented=None if self.augmented is None else self.augmented[idx],
        )

    def with_trajectories(
        self,
        trajectories: list[np.ndarray],
        labels: np.ndarray | None = None,
        class_names: np.ndarray | list[str] | None = None,
    ) -> Dataset:
        """The same recordings (people, ids, copies kept) with new ``trajectories``, one per
        trajectory of this dataset in its order, and new ``labels`` and ``class_names`` where
        given."""
        if len(trajectories) != len(self):
            raise ValueError(f"{len(trajectories)} trajectories for a dataset of {len(self)}")
        return from_trajectories(
            trajectories,
            self.labels if labels is None else labels,
            self.class_names if class_names is None else class_names,
            self.rate_hz,
            subject=self.subject,
            recording_id=self.recording_id,
            augmented=self.augmented,
        )

    # ------------------------------------------------------------------ io

    def save(self, path: str | Path) -> None:
        """Write the ``.npz`` deterministically (same data, same bytes)."""
        arrays = {
            "positions": self.positions,
            "offsets": self.offsets,
            "labels": self.labels,
            "class_names": self.class_names,
            "rate_hz": np.float64(self.rate_hz),
        }
        for key in OPTIONAL:
            if getattr(self, key) is not None:
                arrays[key] = getattr(self, key)
        save_npz(path, arrays)


def from_trajectories(
    trajectories: list[np.ndarray],
    labels: np.ndarray | list[int],
    class_names: np.ndarray | list[str],
    rate_hz: float,
    **optional: np.ndarray | list | None,
) -> Dataset:
    """Build a :class:`Dataset` from a list of ``(n_j, 3)`` arrays."""
    lengths = [len(t) for t in trajectories]
    offsets = np.concatenate([[0], np.cumsum(lengths)]).astype(np.int64)
    positions = (
        np.concatenate([np.asarray(t, dtype=np.float32).reshape(-1, 3) for t in trajectories])
        if trajectories
        else np.zeros((0, 3), np.float32)
    )
    dtypes = {"subject": np.int64, "recording_id": np.int64, "augmented": bool}
    extra = {
        k: (None if v is None else np.asarray(v, dtype=dtypes[k])) for k, v in optional.items()
    }
    return Dataset(
        positions=positions,
        offsets=offsets,
        labels=np.asarray(labels, dtype=np.int64),
        class_names=np.asarray(class_names, dtype=str),
        rate_hz=float(rate_hz),
        **extra,
    )


def merge(named: list[tuple[str, Dataset]]) -> Dataset:
    """Join datasets from separate files (``(name, dataset)`` pairs) into one, or say why not.

    They must have the same classes, in the same order, and the same rate.
    ``subject`` is kept where every file names its people and refused where
    only some do (the others' recordings would lose whose they are).
    ``recording_id`` is kept as written where every file has it (ids name
    recordings across files, as augmented copies name their source); where
    only some have it, the others' recordings get new ids above them.
    ``augmented`` is False for the recordings of files that do not say.
    """
    if not named:
        raise DatasetError("nothing to merge")
    first_name, first = named[0]
    for name, ds in named[1:]:
        if list(ds.class_names) != list(first.class_names):
            raise DatasetError(
                f"{name}: classes {list(map(str, ds.class_names))} are not {first_name}'s "
                f"{list(map(str, first.class_names))}: merged files need the same classes in the "
                "same order (import-csv --class-names gives the order)"
            )
        if not np.isclose(ds.rate_hz, first.rate_hz, rtol=1e-9, atol=0.0):
            raise DatasetError(
                f"{name}: {ds.rate_hz:g} Hz, where {first_name} is at {first.rate_hz:g} Hz: merged "
                "files need one rate (import-csv --rate and perception track --rate resample)"
            )
    named_people = [name for name, ds in named if ds.subject is not None]
    if named_people and len(named_people) < len(named):
        nobody = next(name for name, ds in named if ds.subject is None)
        raise DatasetError(
            f"{nobody} does not say who made its recordings (no subject), and {named_people[0]} "
            "does: merged, they would lose whose they are (perception track --subject and a CSV's "
            "subject column name them)"
        )
    ids = None
    if any(ds.recording_id is not None for _, ds in named):
        given = [ds.recording_id for _, ds in named if ds.recording_id is not None]
        start = 1 + max((int(g.max()) for g in given if len(g)), default=-1)
        parts = []
        for _, ds in named:
            if ds.recording_id is None:
                parts.append(np.arange(start, start + len(ds)))
                start += len(ds)
            else:
                parts.append(ds.recording_id)
        ids = np.concatenate(parts)
    augmented = None
    if any(ds.augmented is not None for _, ds in named):
        augmented = np.concatenate(
            [np.zeros(len(ds), bool) if ds.augmented is None else ds.augmented for _, ds in named]
        )
    trajs = [
        ds.positions[ds.offsets[j] : ds.offsets[j + 1]] for _, ds in named for j in range(len(ds))
    ]
    return from_trajectories(
        trajs,
        np.concatenate([ds.labels for _, ds in named]),
        first.class_names,
        first.rate_hz,
        subject=np.concatenate([ds.subject for _, ds in named]) if named_people else None,
        recording_id=ids,
        augmented=augmented,
    )


def empty_classes(ds: Dataset) -> tuple[list[int], str]:
    """The classes with no trajectory in ``ds``, and a hint on why they may be empty ("" if none)."""
    empty = [k for k in range(ds.n_classes) if not np.any(ds.labels == k)]
    if not empty:
        return [], ""
    if all(str(n).isdigit() for n in ds.class_names):
        if empty[0] == 0:
            return empty, (
                "integer labels are class indices counted from 0, so labels 1..N leave class 0 "
                "empty: import them with --first-label 1, or write them as names (e.g. slot_1)"
            )
        return empty, (
            f"integer labels are class indices, so a number no label uses ({empty[0]}) is an "
            "empty class: renumber them without gaps, or write them as names"
        )
    return empty, "--class-names names a class this file lacks; training needs every class"


def no_training_trajectory(ds: Dataset, k: int) -> str:
    """The error for training on ``ds`` whose class ``k`` has no (valid) trajectory."""
    hint = empty_classes(ds)[1]
    return f"class '{ds.class_names[k]}' has no training trajectory" + (
        f" ({hint})" if hint else ""
    )


def save_npz(path: str | Path, arrays: dict[str, np.ndarray], level: int | None = None) -> None:
    """``np.savez`` with fixed zip timestamps and order, so equal arrays give equal bytes.

    ``level``: zlib's compression level (default 6); 1 writes camera frames
    about 4x faster at the same size (measured on noisy frames).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as zf:
        for key in sorted(arrays):
            buf = io.BytesIO()
            np.lib.format.write_array(buf, np.asanyarray(arrays[key]), allow_pickle=False)
            info = zipfile.ZipInfo(f"{key}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            info.external_attr = 0o644 << 16
            zf.writestr(info, buf.getvalue(), compresslevel=level)


def load(path: str | Path) -> Dataset:
    """Load and validate a dataset file; errors name the file, the field and the trajectory."""
    path = Path(path)
    if not path.is_file():
        raise DatasetError(f"dataset file not found: {path}")
    try:
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, zipfile.BadZipFile) as exc:
        raise DatasetError(f"{path}: not a readable .npz dataset ({exc})") from None
    missing = [k for k in REQUIRED if k not in data]
    if missing:
        raise DatasetError(
            f"{path}: missing field {missing[0]!r} (a dataset needs {', '.join(REQUIRED)})"
        )
    unknown = sorted(set(data) - set(REQUIRED) - set(OPTIONAL))
    if unknown:
        raise DatasetError(
            f"{path}: unknown field {unknown[0]!r}; allowed: {', '.join(REQUIRED + OPTIONAL)}"
        )
    try:
        rate = data["rate_hz"]
        if rate.shape != ():
            raise DatasetError(f"rate_hz must be a scalar, got shape {rate.shape}")
        return Dataset(
            positions=data["positions"],
            offsets=data["offsets"],
            labels=data["labels"],
            class_names=data["class_names"],
            rate_hz=float(rate),
            **{k: data.get(k) for k in OPTIONAL},
        )
    except DatasetError as exc:
        raise DatasetError(f"{path}: {exc}") from None


def validate(ds: Dataset) -> None:
    """Check shapes, dtypes, offsets, labels and the NaN policy; raise :class:`DatasetError` naming the problem."""
    p, off, lab, names = ds.positions, ds.offsets, ds.labels, ds.class_names
    if p.dtype != np.float32 or p.ndim != 2 or p.shape[1] != 3:
        raise DatasetError(f"positions must be float32 with shape (N, 3), got {p.dtype} {p.shape}")
    if off.dtype != np.int64 or off.ndim != 1 or off.size < 1:
        raise DatasetError(f"offsets must be int64 with shape (M+1,), got {off.dtype} {off.shape}")
    if lab.dtype != np.int64 or lab.shape != (off.size - 1,):
        raise DatasetError(
            f"labels must be int64 with shape ({off.size - 1},) to match offsets, got {lab.dtype} {lab.shape}"
        )
    if names.dtype.kind != "U" or names.ndim != 1 or names.size < 1:
        raise DatasetError(
            f"class_names must be a 1-D array of strings, got {names.dtype} {names.shape}"
        )
    if not (np.isfinite(ds.rate_hz) and ds.rate_hz > 0):
        raise DatasetError(f"rate_hz must be a positive number, got {ds.rate_hz}")
    if off[0] != 0 or off[-1] != len(p):
        raise DatasetError(
            f"offsets must start at 0 and end at len(positions) = {len(p)}, got {off[0]} .. {off[-1]}"
        )
    steps = np.diff(off)
    if np.any(steps < 1):
        j = int(np.flatnonzero(steps < 1)[0])
        raise DatasetError(
            f"trajectory {j}: offsets must increase (empty or negative length {steps[j]})"
        )
    if lab.size and (lab.min() < 0 or lab.max() >= names.size):
        j = int(np.flatnonzero((lab < 0) | (lab >= names.size))[0])
        raise DatasetError(f"trajectory {j}: label {lab[j]} out of range 0..{names.size - 1}")
    if np.any(np.isinf(p)):
        raise DatasetError(
            f"trajectory {_owner(off, np.flatnonzero(np.isinf(p).any(axis=1))[0])}: infinite position"
        )
    nan = np.isnan(p)
    partial = nan.any(axis=1) & ~nan.all(axis=1)
    if partial.any():
        row = int(np.flatnonzero(partial)[0])
        raise DatasetError(
            f"trajectory {_owner(off, row)}: sample {row - off[_owner(off, row)]} is partly NaN "
            "(a missing sample must be NaN in all of x, y, z)"
        )
    finite_per_traj = (
        np.add.reduceat((~nan[:, 0]).astype(np.int64), off[:-1]) if len(p) else np.zeros(0)
    )
    if np.any(finite_per_traj < 2):
        j = int(np.flatnonzero(finite_per_traj < 2)[0])
        raise DatasetError(
            f"trajectory {j}: needs at least 2 valid (non-NaN) samples, has {finite_per_traj[j]}"
        )
    m = lab.size
    for key, kind in (("subject", "i"), ("recording_id", "i"), ("augmented", "b")):
        value = getattr(ds, key)
        if value is not None and (value.shape != (m,) or value.dtype.kind != kind):
            raise DatasetError(
                f"{key} must have shape ({m},) and dtype {'int64' if kind == 'i' else 'bool'}, "
                f"got {value.dtype} {value.shape}"
            )


def _owner(offsets: np.ndarray, row: int) -> int:
    return int(np.searchsorted(offsets, row, side="right") - 1)


def fill_missing(trajectory: np.ndarray) -> np.ndarray:
    """Replace missing (NaN) samples by linear interpolation in time; missing ends take the nearest valid sample."""
    traj = np.asarray(trajectory, dtype=np.float64)
    valid = ~np.isnan(traj[:, 0])
    if valid.all():
        return traj.copy()
    if valid.sum() == 0:
        raise ValueError("a trajectory with no valid sample cannot be filled")
    idx = np.arange(len(traj))
    return np.stack([np.interp(idx, idx[valid], traj[valid, k]) for k in range(3)], axis=1)


FRACTIONS = np.round(np.arange(1, 11) / 10.0, 2)  # 10 %, 20 %, ..., 100 % of a trajectory


def prefix_length(length: int, fraction: float) -> int:
    """Samples in the first ``fraction`` of a trajectory of ``length`` samples: ``ceil(fraction * length)``, >= 1."""
    return max(1, int(np.ceil(fraction * length - 1e-9)))
