"""Import recordings from C3D files: the binary format motion-capture systems (Vicon, Qualisys,
OptiTrack, Motion Analysis, ...) write, and most public sets of human motion are shared in.

A C3D file holds one trial: the 3-D positions of its markers ("points") frame by frame, at the
rate it names (``POINT:RATE``), in the unit it names (``POINT:UNITS``), with each marker's label
(``POINT:LABELS``).  One file is read as one recording of one reach: the marker (or the mean of
several) that stands for the hand, its frames where a marker was not seen (a negative residual)
missing, resampled to the dataset's rate as :func:`~hrc_viz.data.csv_import.read_csv` resamples.
A C3D file says nothing of the reach's target or its person: they come from each file's path
(``name_pattern``, as for one CSV file per trial).  A session's file whose events mark each
trial is read as those trials with ``cut_at`` (:func:`event_spans`): the events of its ``EVENT``
group, or, in a file without one (as older software wrote them), the up to 18 of its header.

Read here with numpy alone, after the C3D format's own description (c3d.org): a 512-byte header
block, the parameter blocks, then the frames, each the points' ``x, y, z, residual`` words and
the analog channels' samples.  The words are 32-bit floats where the point scale is negative,
else 16-bit integers times the scale; the parameter section's fourth byte names the processor
that wrote them: 84 Intel (little-endian IEEE floats), 85 DEC (little-endian words, VAX floats),
86 MIPS (big-endian).  Malformed input raises :class:`~hrc_viz.data.format.DatasetError` naming
the file and what is wrong.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from hrc_viz.data.csv_import import (
    LENGTH_UNITS,
    LENGTH_WORDS,
    LONGEST_S,
    _classes,
    _from_name,
    _name_pattern,
    _subject_ids,
    csv_files,
    resample,
    seen_span,
    spikes_as_missing,
    spikes_note,
    zeros_as_missing,
    zeros_note,
)
from hrc_viz.data.format import Dataset, DatasetError, from_trajectories

if TYPE_CHECKING:
    from hrc_viz.data.trial_list import TrialList

BLOCK = 512  # bytes: C3D counts its sections in blocks
KEY = 0x50  # the header's second byte in every C3D file
# The header's events (c3d.org's header description; ezc3d and py-c3d read them at the same
# bytes): their count, a word at byte 300; 18 times in s (floats) from byte 304; 18 labels of
# 4 characters from byte 396.  Their display flags (bytes 376-393) do not change what they mark.
HEADER_EVENTS = 300
HEADER_EVENT_TIMES = 304
HEADER_EVENT_LABELS = 396
HEADER_EVENTS_MAX = 18
PROCESSORS = {84: "Intel", 85: "DEC", 86: "MIPS"}
C3D_SUFFIXES = (".c3d",)


@dataclass(frozen=True)
class Event:
    """One event a C3D file marks (its ``EVENT`` group, or its header's): ``label`` as the file
    writes it (``Foot Strike``, ``Event``, a lab's own ``Reach``), its ``context`` (``General``,
    ``Left``, ``Right``; empty for the header's) and ``time`` in s from the take's first frame."""

    label: str
    context: str
    time: float

    @property
    def name(self) -> str:
        """``Context:Label`` as ``--cut-at`` matches it (the label alone where no context)."""
        return f"{self.context}:{self.label}" if self.context else self.label


@dataclass(frozen=True)
class Points:
    """One C3D file's 3-D points: ``xyz`` (frames, points, 3) in the file's ``unit``, NaN where a
    marker was not seen; ``labels`` the markers' names; ``first_frame`` the first frame's
    number in the take; ``events`` the events it marks, in time order (``events_from`` says
    where they were read: ``EVENT group``, ``header``, or "" where it marks none)."""

    labels: list[str]
    rate_hz: float
    unit: str
    xyz: np.ndarray
    first_frame: int
    processor: str
    events: tuple[Event, ...] = ()
    event_problem: str = ""  # what is wrong with its EVENT group ("" where nothing is)
    events_from: str = ""

    def frame_of(self, event: Event) -> int:
        """The index in ``xyz`` of the frame at ``event``: an event's time counts from the take's
        frame 1 (time 0), and the file's frames begin at ``first_frame`` (a trial cropped in the
        capture software keeps its events' times)."""
        return int(round(event.time * self.rate_hz)) + 1 - self.first_frame


def _dec_floats(raw: np.ndarray) -> np.ndarray:
    """DEC (VAX F) floats, as 4 bytes each in ``raw`` (uint8), to float64: the two 16-bit
    halves swapped give an IEEE float four times the value."""
    b = raw.reshape(-1, 4)
    ieee = np.ascontiguousarray(b[:, [2, 3, 0, 1]]).view("<f4").ravel()
    return ieee.astype(np.float64) / 4.0


class _Reader:
    """The bytes of one C3D file, and how its processor writes numbers."""

    def __init__(self, path: Path) -> None:
        self.path = path
        try:
            self.data = path.read_bytes()
        except OSError as exc:
            raise DatasetError(f"{path}: cannot be read ({exc.strerror})") from None
        if len(self.data) < 2 * BLOCK or self.data[1] != KEY:
            raise DatasetError(
                f"{path} is not a C3D file (its header has no C3D key, 0x50, in its second byte)"
            )
        self.parameters_at = (self.data[0] - 1) * BLOCK
        if not 0 <= self.parameters_at <= len(self.data) - 4:
            raise DatasetError(f"{path}: its header puts the parameters past the file's end")
        code = self.data[self.parameters_at + 3]
        if code not in PROCESSORS:
            raise DatasetError(
                f"{path}: processor type {code} is not one C3D knows (84 Intel, 85 DEC, 86 MIPS)"
            )
        self.processor = PROCESSORS[code]
        self.order = ">" if self.processor == "MIPS" else "<"

    def unpack(self, fmt: str, at: int) -> tuple:
        try:
            return struct.unpack_from(self.order + fmt, self.data, at)
        except struct.error:
            raise DatasetError(f"{self.path}: the file ends inside its parameters") from None

    def floats(self, raw: bytes) -> np.ndarray:
        if self.processor == "DEC":
            return _dec_floats(np.frombuffer(raw, np.uint8))
        return np.frombuffer(raw, self.order + "f4").astype(np.float64)

    def parameters(self) -> dict[str, tuple[int, list[int], bytes]]:
        """``GROUP:NAME`` -> (element size, dimensions, bytes): size -1 is text, 1 a byte,
        2 a 16-bit integer, 4 a float."""
        start = self.parameters_at
        end = min(len(self.data), start + BLOCK * max(1, self.data[start + 2]))
        groups: dict[int, str] = {}
        found: dict[tuple[int, str], tuple[int, list[int], bytes]] = {}
        at = start + 4
        while at + 2 <= end:
            chars, group = self.unpack("bb", at)
            if chars == 0 or group == 0:
                break
            name = self.data[at + 2 : at + 2 + abs(chars)].decode("latin-1").strip().upper()
            at += 2 + abs(chars)
            (offset,) = self.unpack("h", at)
            body = self.data[at + 2 : (at + offset) if offset > 0 else end]
            if group < 0:
                groups[-group] = name
            elif len(body) >= 2:
                size, n_dims = struct.unpack_from("bB", body)
                dims = list(body[2 : 2 + n_dims])
                count = abs(size) * math.prod(dims)
                found[(group, name)] = (size, dims, body[2 + n_dims : 2 + n_dims + count])
            if offset <= 0:
                break
            at += offset
        return {f"{groups.get(g, g)}:{n}": v for (g, n), v in found.items()}

    def number(self, value: tuple[int, list[int], bytes]) -> float:
        size, _, raw = value
        if size == 4 and len(raw) >= 4:
            return float(self.floats(raw[:4])[0])
        if size == 2 and len(raw) >= 2:
            return float(struct.unpack(self.order + "H", raw[:2])[0])  # counts: unsigned
        if size == 1 and len(raw) >= 1:
            return float(raw[0])
        raise DatasetError(f"{self.path}: a parameter that should be a number is not")

    @staticmethod
    def texts(value: tuple[int, list[int], bytes]) -> list[str]:
        size, dims, raw = value
        if size != -1:
            return []
        if len(dims) < 2:
            return [raw.decode("latin-1").strip()]
        width = dims[0]
        return [raw[i : i + width].decode("latin-1").strip() for i in range(0, len(raw), width)]


def read_points(path: str | Path) -> Points:
    """The 3-D points of the C3D file ``path`` (its analog channels are left out)."""
    path = Path(path)
    r = _Reader(path)
    n_points, analog_words, first, last, _, scale_raw, data_block, analog_per_frame = r.unpack(
        "HHHHH4sHH", 2
    )
    (rate_raw,) = r.unpack("4s", 20)
    params = r.parameters()

    def param(name: str, default: float) -> float:
        return r.number(params[name]) if name in params else default

    scale = param("POINT:SCALE", float(r.floats(scale_raw)[0]))
    rate = param("POINT:RATE", float(r.floats(rate_raw)[0]))
    n_points = int(param("POINT:USED", n_points))
    data_block = int(param("POINT:DATA_START", data_block))
    # the frames stored: POINT:FRAMES (LONG_FRAMES past 65535); the header's range is that of
    # the raw data and may not have changed with the file (c3d.org, reading the frame count)
    frames = int(param("POINT:FRAMES", last - first + 1 if last >= first else 0))
    if frames == 65535 and "POINT:LONG_FRAMES" in params:
        frames = int(param("POINT:LONG_FRAMES", frames))
    if "ANALOG:USED" in params:
        analog_words = int(param("ANALOG:USED", 0)) * analog_per_frame
    if not (rate > 0 and math.isfinite(rate)):
        raise DatasetError(f"{path}: its point rate is {rate:g} Hz, not a rate")
    if n_points == 0 or frames == 0:
        raise DatasetError(f"{path}: no 3-D points ({n_points} markers, {frames} frames)")
    labels = [t for name in ("POINT:LABELS", "POINT:LABELS2", "POINT:LABELS3") if name in params
              for t in r.texts(params[name])]  # fmt: skip
    labels = (labels + [f"#{k + 1}" for k in range(len(labels), n_points)])[:n_points]
    units = r.texts(params["POINT:UNITS"]) if "POINT:UNITS" in params else []
    unit = units[0] if units else ""

    is_float = scale < 0
    word = 4 if is_float else 2
    per_frame = 4 * n_points + analog_words
    start = (data_block - 1) * BLOCK
    needed = start + frames * per_frame * word
    if start < 0 or needed > len(r.data):
        whole = max(0, (len(r.data) - start) // (per_frame * word))
        raise DatasetError(
            f"{path}: the file ends after {whole} of its {frames} frames: is it cut short?"
        )
    raw = r.data[start:needed]
    if is_float:
        values = r.floats(raw)
    else:
        values = np.frombuffer(raw, r.order + "i2").astype(np.float64)
    words = values.reshape(frames, per_frame)[:, : 4 * n_points].reshape(frames, n_points, 4)
    xyz = words[..., :3] * (1.0 if is_float else abs(scale))
    seen = (words[..., 3] >= 0) & np.all(np.isfinite(xyz), axis=-1)  # residual -1: not seen
    xyz[~seen] = np.nan
    try:
        events, problem = _events(r, params), ""
    except DatasetError as exc:  # refused only where the events are asked for (--cut-at)
        events, problem = (), str(exc)
    first = _first_frame(r, params, int(first))
    where = "EVENT group" if events else ""
    if not events and not problem and "EVENT:USED" not in params:  # no EVENT group at all
        events = _header_events(r)
        where = "header" if events else ""
    return Points(labels, rate, unit, xyz, first, r.processor, events, problem, where)


def _first_frame(r: _Reader, params: dict, header_first: int) -> int:
    """The file's first frame's number in the take: ``TRIAL:ACTUAL_START_FIELD`` where the file
    has it, two unsigned 16-bit words, the low one first (c3d.org's TRIAL group; Mokka's
    reader joins them so), else the header's 16-bit word.  A session cropped to begin past
    frame 65535 (over 11 minutes at 100 Hz) has only the TRIAL group's right, and its events
    would be cut that many frames off."""
    value = params.get("TRIAL:ACTUAL_START_FIELD")
    if value is None or value[0] != 2 or len(value[2]) < 4:
        return header_first
    low, high = struct.unpack(r.order + "HH", value[2][:4])
    return (low | high << 16) or header_first


def _events(r: _Reader, params: dict) -> tuple[Event, ...]:
    """The events of the ``EVENT`` group, in time order: ``USED`` of them, each its time from
    ``TIMES`` (minutes and seconds, a pair per event, as C3D stores it), its ``LABELS`` and
    ``CONTEXTS``."""
    if "EVENT:TIMES" not in params:
        return ()
    size, dims, raw = params["EVENT:TIMES"]
    if size != 4 or len(dims) != 2 or dims[0] != 2:
        raise DatasetError(
            f"{r.path}: EVENT:TIMES is not a pair of numbers (minutes, seconds) per event"
        )
    pairs = r.floats(raw).reshape(-1, 2)
    used = int(r.number(params["EVENT:USED"])) if "EVENT:USED" in params else len(pairs)
    if used > len(pairs):
        raise DatasetError(f"{r.path}: EVENT:USED says {used} events, EVENT:TIMES has {len(pairs)}")
    labels = r.texts(params["EVENT:LABELS"]) if "EVENT:LABELS" in params else []
    contexts = r.texts(params["EVENT:CONTEXTS"]) if "EVENT:CONTEXTS" in params else []
    labels += [""] * (used - len(labels))
    contexts += [""] * (used - len(contexts))
    events = [
        Event(labels[k], contexts[k], float(60.0 * pairs[k, 0] + pairs[k, 1])) for k in range(used)
    ]
    return tuple(sorted(events, key=lambda e: e.time))


def _header_events(r: _Reader) -> tuple[Event, ...]:
    """The events of the file's header, in time order: the count at :data:`HEADER_EVENTS`
    (0 in most files; more than 18 is not a count, and reads as none), each its time in s and
    its label of up to 4 characters.  As the ``EVENT`` group's, their times count from the
    take's frame 1."""
    (count,) = r.unpack("H", HEADER_EVENTS)
    if not 0 < count <= HEADER_EVENTS_MAX:
        return ()
    raw = r.data[HEADER_EVENT_TIMES : HEADER_EVENT_TIMES + 4 * count]
    times = r.floats(raw)
    labels = r.data[HEADER_EVENT_LABELS : HEADER_EVENT_LABELS + 4 * count]
    events = [
        Event(labels[4 * k : 4 * k + 4].decode("latin-1").strip(" \x00"), "", float(times[k]))
        for k in range(count)
        if math.isfinite(times[k])
    ]
    return tuple(sorted(events, key=lambda e: e.time))


def event_counts(events) -> str:
    """``General:Event (14), Left:Foot Strike (3)``: each event name with how many there are."""
    counts: dict[str, int] = {}
    for e in events:
        counts[e.name] = counts.get(e.name, 0) + 1
    return ", ".join(f"{name} ({n})" for name, n in counts.items())


def matches(event: Event, name: str) -> bool:
    """Whether ``--cut-at``'s ``name`` names ``event``: ``Context:Label``, or the label alone
    (either whatever the case)."""
    key = name.strip().lower()
    return key in (event.name.lower(), event.label.lower())


def event_spans(points: Points, cut_at: str, where: str) -> tuple[list[tuple[int, int]], int]:
    """The frames ``[a, b)`` of each trial ``cut_at`` marks in ``points``, and how many of its
    events lay outside the file's frames (left out).  ``START`` alone: each trial runs from a
    START event to the next (the last to the file's end); ``START,STOP``: from each START to
    the first STOP after it (a START with no STOP before the next START is refused)."""
    names = [n.strip() for n in cut_at.split(",")]
    if len(names) not in (1, 2) or not all(names):
        raise DatasetError(f"--cut-at takes START or START,STOP (event names), got {cut_at!r}")
    if points.event_problem:
        raise DatasetError(points.event_problem)
    frames = len(points.xyz)
    outside = 0

    def at(name: str) -> list[int]:
        nonlocal outside
        found = [points.frame_of(e) for e in points.events if matches(e, name)]
        inside = [f for f in found if 0 <= f < frames]
        outside += len(found) - len(inside)
        if not found:
            listed = event_counts(points.events) or "none"
            raise DatasetError(f"{where} has no event {name!r} (--cut-at); its events: {listed}")
        return inside

    starts = at(names[0])
    if not starts:
        raise DatasetError(
            f"{where}: every {names[0]!r} event lies outside its frames "
            f"({points.first_frame}-{points.first_frame + frames - 1}): was the file cropped "
            "after the events were placed?"
        )
    if len(names) == 1:
        ends = starts[1:] + [frames]
        return [(a, b) for a, b in zip(starts, ends) if b > a], outside
    stops = at(names[1])
    spans = []
    for k, a in enumerate(starts):
        nxt = starts[k + 1] if k + 1 < len(starts) else frames
        after = [b for b in stops if a < b <= nxt]
        if not after:
            raise DatasetError(
                f"{where}: the {names[0]!r} event at {a / points.rate_hz:.2f} s (frame "
                f"{a + points.first_frame}) has no {names[1]!r} after it before the next "
                f"{names[0]!r}: is a {names[1]!r} missing, or are they the other way round?"
            )
        spans.append((a, after[0] + 1))  # the STOP frame is the trial's last
    return spans, outside


def marker_columns(labels: list[str], marker: str | None, where: str) -> list[int]:
    """Which of ``labels`` the ``marker`` option names: a label, or a comma-separated list of
    them (their mean stands for the hand), matched whatever the case, and with or without the
    subject's prefix a Vicon label carries (``Subject:RFIN`` is ``RFIN``)."""
    listed = ", ".join(labels[:30]) + (
        f" (and {len(labels) - 30} more)" if len(labels) > 30 else ""
    )
    if marker is None:
        if len(labels) == 1:
            return [0]
        raise DatasetError(
            f"{where} has {len(labels)} markers: say which stands for the hand with --marker "
            f"NAME (or NAME,NAME for their mean): {listed}"
        )
    out = []
    for name in (n.strip() for n in marker.split(",")):
        key = name.lower()
        exact = [i for i, label in enumerate(labels) if label.lower() == key]
        bare = [i for i, label in enumerate(labels) if label.lower().rsplit(":", 1)[-1] == key]
        found = exact or bare
        if not found:
            raise DatasetError(f"{where} has no marker {name!r} (--marker); its markers: {listed}")
        if len(found) > 1:
            raise DatasetError(
                f"{where} has {len(found)} markers named {name!r}: "
                f"{', '.join(labels[i] for i in found)}; give one in full"
            )
        out.append(found[0])
    return out


def read_c3d(
    path: str | Path | list[str | Path],
    rate_hz: float,
    marker: str | None,
    name_pattern: str | None,
    class_names: list[str] | None = None,
    first_label: int = 0,
    unit: str | None = None,
    notes: list[str] | None = None,
    longest_s: float = LONGEST_S,
    cut_at: str | None = None,
    trial_list: TrialList | None = None,
    keep_spikes: bool = False,
) -> Dataset:
    """C3D files (or folders of them, subfolders included, in sorted order), one reach each,
    as a :class:`Dataset` at ``rate_hz``.

    ``marker`` names the marker that stands for the hand (or several, comma-separated: their
    mean, missing where one is); ``name_pattern`` reads each file's ``label`` (needed) and
    ``subject`` from its path, as for CSV files.  Lengths are read in the unit each file
    names; ``unit`` is needed only where a file names none, and is refused where a file names
    another.  Frames before the marker is first seen and after it is last seen are left out,
    and a line in ``notes`` says in how many files.  A file lasting over ``longest_s`` is
    refused (a session recorded whole is read with a longer one, then cut by ``trim --split``).

    ``cut_at`` (``START`` or ``START,STOP``, event names as :func:`matches` reads them) reads
    each file as the trials its events mark (:func:`event_spans`; its ``EVENT`` group's, or
    its header's where it has no such group), each a recording with the
    file's label and subject; frames outside every trial are left out, and the unseen frames
    at each trial's ends as at a file's.  Where files mark events and ``cut_at`` is not given,
    a line in ``notes`` names them.

    ``trial_list`` (:class:`~hrc_viz.data.trial_list.TrialList`, ``--trial-list``) gives each
    file's label instead of its name, and its subject where the name does not; by file, and
    with ``cut_at`` by trial too (``trajectory``: the trial's number in its file, from 1).
    """
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise DatasetError(f"rate must be a positive number of Hz, got {rate_hz}")
    if not (longest_s > 0 and math.isfinite(longest_s)):
        raise DatasetError(f"--longest must be a positive number of s, got {longest_s}")
    if unit is not None and unit not in LENGTH_UNITS:
        raise DatasetError(f"--unit must be one of {'/'.join(LENGTH_UNITS)}, got {unit!r}")
    paths = csv_files(path, C3D_SUFFIXES)
    pattern = _name_pattern(name_pattern)
    if trial_list is not None:
        if pattern is not None and "label" in pattern.groupindex:
            raise DatasetError(
                "--name-pattern reads the label from the files' names and --trial-list gives "
                "it: drop one"
            )
        trial_list.check_takes("C3D", "the events it marks", cut_at is not None, len(paths))
    elif pattern is None or "label" not in pattern.groupindex:
        raise DatasetError(
            "a C3D file does not say which target its reach went to: give --name-pattern with "
            "(?P<label>...) (and (?P<subject>...) for who made it), e.g. "
            "'P(?P<subject>[0-9]+)_T(?P<label>[0-9]+)' for P03_T2_rep1.c3d, or a list of the "
            "trials that gives each file's label (--trial-list)"
        )
    trajectories, labels, subjects = [], [], []
    first_seen: dict[str, str] = {}
    trimmed = 0
    marked: list[Event] = []  # the events of the files, where cut_at is not given
    in_header = 0  # of those files, how many mark them in the header (no EVENT group)
    zeros = [0, 0]  # samples at (0, 0, 0) read as missing, and the markers of files they were in
    spikes = [0, 0]  # and spikes, likewise
    outside = 0
    listed_files = trial_list.files(paths) if trial_list is not None else {}
    for file in paths:
        named = _from_name(pattern, file) if pattern is not None else {}
        points = read_points(file)
        columns = marker_columns(points.labels, marker, str(file))
        file_unit = LENGTH_WORDS.get(points.unit.lower())
        if points.unit and file_unit is None:
            raise DatasetError(f"{file}: its points are in {points.unit!r}, a unit not known here")
        if file_unit is not None and unit is not None and file_unit != unit:
            raise DatasetError(
                f"{file}: its points are in {points.unit!r} (POINT:UNITS), but --unit says {unit}"
            )
        if file_unit is None and unit is None:
            raise DatasetError(f"{file} does not say its points' unit (POINT:UNITS): give --unit")
        scale = LENGTH_UNITS[file_unit or unit]
        each = []  # each marker in m, its samples at (0, 0, 0) beside far ones missing
        for c in columns:
            xyz, made = zeros_as_missing(points.xyz[:, c, :] * scale)
            zeros[0] += made
            zeros[1] += made > 0
            if not keep_spikes:  # (and its spikes: a marker swapped for a frame, a ghost)
                xyz, made = spikes_as_missing(np.arange(len(xyz)) / points.rate_hz, xyz)
                spikes[0] += made
                spikes[1] += made > 0
            each.append(xyz)
        whole = np.mean(each, axis=0)
        marker_name = f"marker {', '.join(points.labels[c] for c in columns)}"
        if cut_at is None:
            spans = [(0, len(whole))]
            marked += points.events
            in_header += points.events_from == "header"
        else:
            spans, off = event_spans(points, cut_at, str(file))
            outside += off
        for k, (a, b) in enumerate(spans):
            hand = whole[a:b]
            what = (
                f"{file}: {marker_name}"
                if cut_at is None
                else f"{file}: trial {k + 1} (frames {a + points.first_frame}-"
                f"{b - 1 + points.first_frame}), {marker_name}"
            )
            span = seen_span(hand, what)
            trimmed += span.start > 0 or span.stop < len(hand)
            hand = hand[span]
            t = np.arange(len(hand)) / points.rate_hz
            if t[-1] > longest_s:
                cut = (
                    f", or cut at the events it marks ({event_counts(points.events)}) with "
                    "--cut-at NAME"
                    if cut_at is None and points.events
                    else ""
                )
                raise DatasetError(
                    f"{what} lasts {t[-1]:g} s, more than a reach ({longest_s:g} s): each "
                    f"{'file' if cut_at is None else 'trial'} is read as one reach. A session "
                    f"recorded whole is read with --longest S, then cut into its reaches with "
                    f"trim --split{cut}"
                )
            resampled = resample(t, hand, rate_hz)
            if int(np.isfinite(resampled[:, 0]).sum()) < 2:
                raise DatasetError(f"{what} has fewer than 2 valid samples at {rate_hz:g} Hz")
            trajectories.append(resampled)
            if trial_list is not None:  # the label (and who, where the name does not say)
                trial = trial_list.trial(
                    listed_files.get(file, ""),
                    named.get("subject"),
                    str(k + 1) if cut_at is not None else None,
                    what,
                )
                labels.append(trial.label)
                if trial_list.gives_subject("subject" in named):
                    first_seen.setdefault(trial.subject, trial.at)
                    subjects.append(trial.subject)
            else:
                labels.append(named["label"])
            if "subject" in named:
                first_seen.setdefault(named["subject"], f"{file} (its name)")
                subjects.append(named["subject"])
    source = str(paths[0]) if len(paths) == 1 else f"the {len(paths)} files"
    names, index = _classes(labels, class_names, source, first_label, notes)
    subject = None
    if subjects:
        ids = _subject_ids(first_seen, notes)
        subject = [ids[s] for s in subjects]
    if notes is not None and zeros[0]:
        notes.append(zeros_note(*zeros, of="marker"))
    if notes is not None and spikes[0]:
        notes.append(spikes_note(*spikes, of="marker"))
    if notes is not None and trial_list is not None:
        notes.extend(trial_list.notes(pattern is not None and "subject" in pattern.groupindex))
    if notes is not None and trimmed:
        of = f"the {len(paths)} files" if cut_at is None else f"the {len(trajectories)} trials"
        notes.append(
            f"{trimmed} of {of} begin or end with frames where the marker is "
            "not seen: those frames are left out"
        )
    if notes is not None and cut_at is not None:
        off = f"; {outside} of their events lay outside the files' frames" if outside else ""
        notes.append(
            f"{source}: cut at its events ({cut_at}) into {len(trajectories)} trials, each a "
            f"recording{off}"
        )
    if notes is not None and marked:
        header = (
            ""
            if not in_header
            else " in its header"
            if len(paths) == 1
            else f"; {in_header} of the files in their headers"
        )
        notes.append(
            f"{source} mark{'s' if len(paths) == 1 else ''} events ({event_counts(marked)}"
            f"{header}), read as no cut: --cut-at NAME reads each trial from one NAME event to "
            "the next, --cut-at START,STOP from each START to its STOP"
        )
    try:
        return from_trajectories(
            trajectories, [index[label] for label in labels], names, rate_hz, subject=subject
        )
    except DatasetError as exc:
        raise DatasetError(f"{source}: {exc}") from None
