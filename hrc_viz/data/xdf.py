"""Read XDF files (Lab Streaming Layer recordings, LabRecorder's ``.xdf``) with numpy alone.

A lab that streams its motion capture through LSL (OptiTrack's, Vicon's and Qualisys' LSL
apps, a hand tracker's) records it with LabRecorder beside the experiment program's marker
stream (PsychoPy's, a script's ``trial_start`` strings), both in one file and one clock.
``import-xdf`` reads the hand from the motion stream and cuts the session at the markers.

The format, after its specification (the ``sccn/xdf`` wiki's *Specifications*): the magic
``XDF:``, then chunks, each ``[NumLengthBytes][Length][Tag][Content]``: a length of 1, 4 or 8
bytes (``Length`` counts the tag and the content), a 16-bit tag, and for tags 2, 3, 4 and 6 a
32-bit stream id first in the content.  All numbers are little-endian.

* 1 FileHeader (XML), 5 Boundary (16 bytes), 6 StreamFooter (XML): not needed here.
* 2 StreamHeader: the stream's ``<info>`` XML: ``name``, ``type``, ``channel_count``,
  ``nominal_srate`` (0: irregular, as a marker stream is), ``channel_format`` (``int8`` ...
  ``int64``, ``float32``, ``double64``, ``string``) and ``desc/channels/channel`` with each
  channel's ``label`` and ``unit``.
* 3 Samples: a variable-length count (a byte 1, 4 or 8, then the count in that many bytes),
  then each sample: a byte 0 or 8, and after an 8 a time stamp (a double, in s of the
  recording computer's LSL clock); a sample without one comes ``1 / nominal_srate`` after the
  one before.  Then its values: numbers, or for strings each channel's variable-length size
  and its UTF-8 bytes.
* 4 ClockOffset: when it was measured and the offset (two doubles): the stream's clock plus
  the offset is the recorder's.  Each stream's time stamps are moved into the recorder's
  clock by a straight line fitted to its offsets (:func:`clock_line`), as the reference
  importer does (its fit is robust; here offsets farther than 5 median deviations from the
  median are left out).  Where a stream's time stamps go back (its computer's clock began
  again: a restart), each part between is moved by the offsets measured in it
  (:func:`synced`).
* A file cut short (a recorder that stopped mid-chunk) is read up to its last whole chunk,
  and a note says so.
"""

from __future__ import annotations

import gzip
import math
import re
import struct
import xml.etree.ElementTree as ElementTree
import zlib
from collections import Counter
from dataclasses import dataclass, field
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

MAGIC = b"XDF:"
XDF_SUFFIXES = (".xdf", ".xdfz")
FORMATS = {
    "int8": "<i1",
    "int16": "<i2",
    "int32": "<i4",
    "int64": "<i8",
    "float32": "<f4",
    "double64": "<f8",
}
OUTLIER_MADS = 5.0  # clock offsets this many median deviations from their median: left out
RESET_S = 1.0  # s: a stream's time stamps going back this far: its computer's clock began again


@dataclass
class Stream:
    """One stream of an XDF file: its header's fields, its samples and its clock offsets."""

    id: int
    name: str
    type: str
    channels: int
    rate_hz: float  # nominal; 0: irregular (a marker stream)
    fmt: str
    labels: list[str]
    units: list[str]
    stamps: np.ndarray = field(default_factory=lambda: np.zeros(0))
    values: np.ndarray | list[list[str]] = field(default_factory=list)
    offsets: list[tuple[float, float]] = field(default_factory=list)

    def describe(self) -> str:
        rate = f"at {self.rate_hz:g} Hz" if self.rate_hz > 0 else "irregular"
        kind = "string" if self.fmt == "string" else self.fmt
        return (
            f"{self.name!r} (type {self.type or '-'}, {self.channels} {kind} "
            f"channel{'s' if self.channels != 1 else ''}, {rate}, {len(self.stamps)} samples)"
        )


@dataclass
class Recording:
    """An XDF file's streams, by id, and where it was cut short (None: it was not)."""

    path: Path
    streams: dict[int, Stream]
    cut_short_at: int | None = None


def _varlen(data: memoryview, pos: int, where: str) -> tuple[int, int]:
    """A variable-length integer at ``pos``: its value, and the position after it."""
    size = data[pos]
    if size not in (1, 4, 8):
        raise DatasetError(f"{where}: a length of {size} bytes, where XDF writes 1, 4 or 8")
    value = int.from_bytes(data[pos + 1 : pos + 1 + size], "little")
    if pos + 1 + size > len(data):
        raise IndexError
    return value, pos + 1 + size


def _text(info: ElementTree.Element, name: str) -> str:
    found = info.find(name)
    return (found.text or "").strip() if found is not None else ""


def _header(stream_id: int, xml: bytes, where: str) -> Stream:
    """A stream from its StreamHeader's XML."""
    try:
        info = ElementTree.fromstring(xml.decode("utf-8", errors="replace"))
    except ElementTree.ParseError as exc:
        raise DatasetError(f"{where}: stream {stream_id}'s header is not XML ({exc})") from None
    try:
        channels = int(_text(info, "channel_count"))
        rate = float(_text(info, "nominal_srate") or 0)
    except ValueError:
        raise DatasetError(
            f"{where}: stream {stream_id}'s header gives no channel_count or nominal_srate"
        ) from None
    fmt = _text(info, "channel_format")
    if fmt not in FORMATS and fmt != "string":
        raise DatasetError(f"{where}: stream {stream_id}'s channel_format {fmt!r} is not XDF's")
    if channels < 1 or not math.isfinite(rate) or rate < 0:
        raise DatasetError(f"{where}: stream {stream_id} has {channels} channels at {rate} Hz")
    described = info.findall("desc/channels/channel")
    labels = [_text(c, "label") for c in described]
    units = [_text(c, "unit") for c in described]
    if len(labels) != channels:  # no description, or not one of every channel
        labels, units = [""] * channels, [""] * channels
    return Stream(stream_id, _text(info, "name"), _text(info, "type"), channels, rate, fmt,
                  labels, units)  # fmt: skip


def _samples(stream: Stream, data: memoryview, pos: int, end: int, last: float, where: str):
    """A Samples chunk's time stamps and values (from ``pos`` to ``end``), the last time stamp
    (``last`` the one before the chunk)."""
    count, pos = _varlen(data, pos, where)
    step = 1.0 / stream.rate_hz if stream.rate_hz > 0 else 0.0
    stamps = np.empty(count)
    if stream.fmt == "string":
        values: list = []
    else:
        width = stream.channels * np.dtype(FORMATS[stream.fmt]).itemsize
        blocks = []
    for k in range(count):
        flag = data[pos]
        if flag == 8:
            last = struct.unpack_from("<d", data, pos + 1)[0]
            pos += 9
        elif flag == 0:
            last += step
            pos += 1
        else:
            raise DatasetError(f"{where}: a sample's time stamp flag is {flag}, not 0 or 8")
        stamps[k] = last
        if stream.fmt == "string":
            sample = []
            for _ in range(stream.channels):
                size, pos = _varlen(data, pos, where)
                sample.append(bytes(data[pos : pos + size]).decode("utf-8", errors="replace"))
                pos += size
            values.append(sample)
        else:
            blocks.append(data[pos : pos + width])
            pos += width
        if pos > end:
            raise DatasetError(f"{where}: its samples run past the chunk's end (a damaged file)")
    if stream.fmt != "string":
        raw = b"".join(blocks)
        values = np.frombuffer(raw, dtype=FORMATS[stream.fmt]).reshape(count, stream.channels)
    return stamps, values, last


def read_recording(path: str | Path) -> Recording:
    """An XDF file's streams (:class:`Recording`), their time stamps as written."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise DatasetError(f"{path}: cannot be read ({exc.strerror})") from None
    if raw.startswith(b"\x1f\x8b"):  # .xdfz, .xdf.gz: an XDF file compressed with gzip
        try:
            raw = gzip.decompress(raw)
        except (OSError, EOFError, zlib.error) as exc:
            raise DatasetError(f"{path}: compressed with gzip, and damaged ({exc})") from None
    if not raw.startswith(MAGIC):
        raise DatasetError(f"{path} is not an XDF file (it does not begin with 'XDF:')")
    data = memoryview(raw)
    streams: dict[int, Stream] = {}
    stamps: dict[int, list[np.ndarray]] = {}
    values: dict[int, list] = {}
    last: dict[int, float] = {}
    cut_short_at = None
    pos = len(MAGIC)
    while pos < len(data):
        start = pos
        where = f"{path}: the chunk at byte {start}"
        try:
            length, pos = _varlen(data, pos, where)
            end = pos + length
            if end > len(data) or length < 2:
                raise IndexError
            tag = struct.unpack_from("<H", data, pos)[0]
            pos += 2
            sid = struct.unpack_from("<I", data, pos)[0] if tag in (2, 3, 4, 6) else None
            if tag == 2:
                if sid in streams:
                    raise DatasetError(f"{where}: stream {sid} has a second header")
                streams[sid] = _header(sid, bytes(data[pos + 4 : end]), where)
                stamps[sid], values[sid], last[sid] = [], [], 0.0
            elif tag in (3, 4) and sid not in streams:
                raise DatasetError(f"{where}: samples of stream {sid}, which has no header before")
            elif tag == 3:
                s, v, last[sid] = _samples(streams[sid], data, pos + 4, end, last[sid], where)
                stamps[sid].append(s)
                values[sid].append(v)
            elif tag == 4:
                streams[sid].offsets.append(struct.unpack_from("<dd", data, pos + 4))
        except (IndexError, struct.error):
            cut_short_at = start  # the file ends inside this chunk
            break
        pos = end
    for sid, stream in streams.items():
        stream.stamps = np.concatenate(stamps[sid]) if stamps[sid] else np.zeros(0)
        if stream.fmt == "string":
            stream.values = [sample for chunk in values[sid] for sample in chunk]
        elif values[sid]:
            stream.values = np.concatenate(values[sid])
        else:
            stream.values = np.zeros((0, stream.channels))
    return Recording(path, streams, cut_short_at)


def clock_line(offsets: list[tuple[float, float]]) -> tuple[float, float]:
    """The line ``offset = a + b * t`` through a stream's clock offsets (measured at ``t``),
    fitted by least squares to those within :data:`OUTLIER_MADS` median deviations of their
    median (a measurement delayed by the network is far off the others); one offset, or all
    at one time: ``(offset, 0)``."""
    if not offsets:
        return 0.0, 0.0
    t, v = np.array(offsets, dtype=float).T
    median = np.median(v)
    mad = np.median(np.abs(v - median))
    keep = np.abs(v - median) <= OUTLIER_MADS * mad + 1e-9
    t, v = t[keep], v[keep]
    if len(t) < 2 or np.ptp(t) == 0:
        return float(np.mean(v)), 0.0
    b, a = np.polyfit(t - t[0], v, 1)
    return float(a - b * t[0]), float(b)


def clock_parts(times: np.ndarray) -> list[slice]:
    """The runs of ``times`` (a stream's time stamps, or its clock offsets' times, in the
    order recorded) between the places where they go back by over :data:`RESET_S`: where its
    computer's clock began again (a restart), as LSL's clock counts from the computer's start."""
    back = np.flatnonzero(np.diff(times) < -RESET_S) + 1
    edges = [0, *back.tolist(), len(times)]
    return [slice(a, b) for a, b in zip(edges[:-1], edges[1:])]


def synced(stream: Stream) -> np.ndarray:
    """``stream``'s time stamps in the recorder's clock (:func:`clock_line`).  Where its clock
    began again (:func:`clock_parts`), each part of its samples is moved by the offsets of the
    same part of its offsets (the offsets are measured in the stream's clock, so they begin
    again with it); a stream with more parts of samples than of offsets is refused."""
    parts = clock_parts(stream.stamps)
    if len(parts) == 1 or not stream.offsets:
        a, b = clock_line(stream.offsets)
        return stream.stamps + a + b * stream.stamps
    offsets = np.array(stream.offsets, dtype=float)
    measured = clock_parts(offsets[:, 0])
    if len(measured) != len(parts):
        raise DatasetError(
            f"stream {stream.name!r}'s time stamps begin again {len(parts) - 1} time(s) (its "
            f"computer's clock was reset, e.g. restarted), and its clock offsets "
            f"{len(measured) - 1} time(s): which offsets move which samples cannot be told; "
            "import the recording's parts one at a time, or read it with pyxdf"
        )
    out = np.empty_like(stream.stamps)
    for part, offs in zip(parts, measured):
        a, b = clock_line([tuple(row) for row in offsets[offs]])
        out[part] = stream.stamps[part] + a + b * stream.stamps[part]
    return out


def _moved(stream: Stream) -> str:
    """How far :func:`synced` moves ``stream``'s first time stamp (and that of each part after
    its clock began again), in s."""
    if not len(stream.stamps):
        return f"{clock_line(stream.offsets)[0]:+.4f} s"
    moved = synced(stream) - stream.stamps
    parts = clock_parts(stream.stamps)
    said = ", then ".join(f"{moved[p.start]:+.4f} s" for p in parts)
    again = f" (its clock began again {len(parts) - 1} time(s))" if len(parts) > 1 else ""
    return said + again


def _pick(recording: Recording, wanted: str | None, numeric: bool, what: str) -> Stream:
    """The stream ``wanted`` names (its name or type, whatever the case, or ``#ID``), or the
    only one of its kind where it is None; refused with the streams the file holds."""
    kind = [s for s in recording.streams.values() if (s.fmt != "string") == numeric]
    if wanted is not None:
        text = wanted.strip()
        found = [
            s
            for s in recording.streams.values()
            if text.casefold() in (s.name.casefold(), s.type.casefold()) or text == f"#{s.id}"
        ]
        by_name = [s for s in found if s.name.casefold() == text.casefold()]
        found = by_name or found
    else:
        found = kind
    held = "; ".join(f"#{s.id} {s.describe()}" for s in recording.streams.values()) or "none"
    option = "--stream" if numeric else "--markers"
    if len(found) != 1:
        said = (
            f"no stream named {wanted!r}"
            if wanted is not None and not found
            else f"{len(found)} streams named {wanted!r}"
            if wanted is not None
            else f"{len(found)} {'numeric' if numeric else 'string'} streams"
        )
        raise DatasetError(
            f"{recording.path} has {said}: give the {what} with {option} NAME (a stream's name "
            f"or type, or #ID); it holds {held}"
        )
    if (found[0].fmt != "string") != numeric:
        raise DatasetError(
            f"{recording.path}: stream {found[0].describe()} is "
            f"{'of strings' if numeric else 'of numbers'}, not the {what} ({option})"
        )
    return found[0]


def _triples(labels: list[str]) -> list[tuple[str, str, str]]:
    """The labels that come as x, y, z of one name (``Hand_X``, ``Hand_Y``, ``Hand_Z``;
    ``RFIN.x``; ``hand x``), in the order of their first."""
    found: dict[str, dict[str, str]] = {}
    for label in labels:
        if m := re.fullmatch(r"(.*?)[\s._:-]*([xyzXYZ])", label.strip()):
            found.setdefault(m[1].casefold(), {}).setdefault(m[2].lower(), label)
    return [(d["x"], d["y"], d["z"]) for d in found.values() if len(d) == 3]


def _channels(stream: Stream, wanted: str | None, where: str) -> list[int]:
    """The positions of the hand's x, y, z channels: named (a label, whatever the case) or
    ``#k`` (1-based) in ``wanted``, or the stream's three channels where it has three."""
    listed = ", ".join(f"#{k + 1} {label or '(no label)'}" for k, label in
                       enumerate(stream.labels[:24]))  # fmt: skip
    more = ", ..." if stream.channels > 24 else ""
    if wanted is None:
        if stream.channels == 3:
            return [0, 1, 2]
        triples = _triples(stream.labels)
        example = f", e.g. --channels {','.join(triples[0])}" if triples else ""
        raise DatasetError(
            f"{where}: stream {stream.name!r} has {stream.channels} channels; give the hand's "
            f"x, y, z with --channels X,Y,Z (labels or #positions){example}: {listed}{more}"
        )
    names = [c.strip() for c in wanted.split(",")]
    if len(names) != 3:
        raise DatasetError(f"--channels takes the hand's x, y, z: three, got {wanted!r}")
    out = []
    for name in names:
        if re.fullmatch(r"#[0-9]+", name) and 1 <= int(name[1:]) <= stream.channels:
            out.append(int(name[1:]) - 1)
            continue
        at = [k for k, label in enumerate(stream.labels) if label.casefold() == name.casefold()]
        if len(at) != 1:
            said = "no channel" if not at else f"{len(at)} channels"
            raise DatasetError(
                f"{where}: stream {stream.name!r} has {said} labelled {name!r} (--channels): "
                f"{listed}{more}"
            )
        out.append(at[0])
    return out


def _unit(stream: Stream, columns: list[int], unit: str | None, where: str) -> str:
    """The length unit of the chosen channels: as their description gives it, checked
    against ``unit`` (``--unit``), which is needed where it gives none."""
    given = {stream.units[k].strip().lower() for k in columns} - {""}
    if len(given) > 1:
        raise DatasetError(f"{where}: the channels chosen are in different units ({given})")
    if given:
        word = given.pop()
        if word not in LENGTH_WORDS:
            raise DatasetError(f"{where}: its channels are in {word!r}, a unit not known here")
        if unit is not None and LENGTH_WORDS[word] != unit:
            raise DatasetError(f"{where}: its channels are in {word!r}, but --unit says {unit}")
        return LENGTH_WORDS[word]
    if unit is None:
        raise DatasetError(
            f"{where}: stream {stream.name!r} does not say its channels' unit: give --unit"
        )
    return unit


def _top_level_split(text: str) -> list[str]:
    """``text`` split at its commas outside ``()``, ``[]`` and ``{}`` (and not escaped)."""
    parts, depth, escaped, start = [], 0, False, 0
    for k, char in enumerate(text):
        if escaped:
            escaped = False
        elif char == "\\":
            escaped = True
        elif char in "([{":
            depth += 1
        elif char in ")]}":
            depth = max(0, depth - 1)
        elif char == "," and depth == 0:
            parts.append(text[start:k])
            start = k + 1
    return parts + [text[start:]]


def cut_patterns(cut_at: str) -> tuple[re.Pattern, re.Pattern | None]:
    """``--cut-at``'s START and STOP (None where it gives none), compiled: regular expressions
    that match a whole marker text; START's groups ``label`` and ``subject`` label a trial.
    Named groups other than those are refused, as a misspelt one would label nothing.  The
    comma that parts them is one outside brackets (``[a-z]{1,8}`` keeps its own)."""
    parts = [p.strip() for p in _top_level_split(cut_at)]
    if len(parts) not in (1, 2) or not all(parts):
        raise DatasetError(f"--cut-at takes START or START,STOP, got {cut_at!r}")
    try:
        compiled = [re.compile(p) for p in parts]
    except re.error as exc:
        raise DatasetError(f"--cut-at {cut_at!r} is not a regular expression: {exc}") from None
    wrong = [g for g in compiled[0].groupindex if g not in ("label", "subject")]
    if wrong:
        raise DatasetError(
            f"--cut-at {parts[0]!r} names a group (?P<{wrong[0]}>...): a start marker's groups "
            "label and subject say which target and who"
        )
    return compiled[0], compiled[1] if len(compiled) == 2 else None


def _carried(
    pattern: re.Pattern, markers: Stream, times: np.ndarray, t0: float, t1: float, what: str
) -> dict:
    """The groups of the first marker from ``t0`` to ``t1`` that ``pattern`` matches (whole),
    refused where none does (``times``: the markers' times in the recorder's clock)."""
    order = np.argsort(times, kind="stable")
    for k in order:
        if t0 <= times[k] < t1 and (found := pattern.fullmatch(markers.values[k][0].strip())):
            return {g: v for g, v in found.groupdict().items() if v}
    inside = [markers.values[k][0] for k in order if t0 <= times[k] < t1][:6]
    raise DatasetError(
        f"{what}: no marker of stream {markers.name!r} inside it matches --label-marker "
        f"{pattern.pattern!r}; its markers there: {', '.join(map(repr, inside)) or 'none'}"
    )


def _cuts(markers: Stream, times: np.ndarray, cut_at: str, where: str):
    """The trials the markers mark: ``(start, end, start marker's match)``, each from a START
    marker (:func:`cut_patterns`) to the next, or with ``START,STOP`` to the first STOP after
    it (before the next START); and how many STARTs had no STOP."""
    start_re, stop_re = cut_patterns(cut_at)
    texts = [sample[0].strip() for sample in markers.values]
    order = np.argsort(times, kind="stable")
    starts = [(times[k], m) for k in order if (m := start_re.fullmatch(texts[k]))]
    stops = [times[k] for k in order if stop_re is not None and stop_re.fullmatch(texts[k])]
    if not starts:
        common = Counter(texts).most_common(8)
        held = ", ".join(f"{t!r} ({n})" for t, n in common) or "none"
        raise DatasetError(
            f"{where}: no marker of stream {markers.name!r} matches {start_re.pattern!r} "
            f"(--cut-at, a regular expression for the whole marker); its markers: {held}"
        )
    trials, unstopped = [], 0
    for k, (t0, match) in enumerate(starts):
        after = starts[k + 1][0] if k + 1 < len(starts) else math.inf
        if stop_re is None:
            trials.append((t0, after, match))
            continue
        stop = next((t for t in stops if t0 < t < after), None)
        if stop is None:
            unstopped += 1
            continue
        trials.append((t0, stop, match))
    if not trials:
        raise DatasetError(
            f"{where}: no trial has its start ({start_re.pattern!r}) and its stop "
            f"({stop_re.pattern!r}) before the next start, among the markers of stream "
            f"{markers.name!r}"
        )
    return trials, unstopped


def read_xdf(
    path: str | Path | list[str | Path],
    rate_hz: float,
    stream: str | None = None,
    channels: str | None = None,
    markers: str | None = None,
    cut_at: str | None = None,
    name_pattern: str | None = None,
    trial_list: TrialList | None = None,
    class_names: list[str] | None = None,
    first_label: int = 0,
    unit: str | None = None,
    notes: list[str] | None = None,
    longest_s: float = LONGEST_S,
    label_marker: str | None = None,
    keep_spikes: bool = False,
) -> Dataset:
    """XDF files (or folders of them) as a :class:`Dataset` at ``rate_hz``: the hand's x, y, z
    from channels ``channels`` of the numeric stream ``stream`` (:func:`_pick`,
    :func:`_channels`), in the unit its description gives (or ``unit``), its time stamps in
    the recorder's clock; each file one recording, or with ``cut_at`` the trials the string
    stream ``markers`` marks (:func:`_cuts`).

    A trial's label (and person) comes from the named groups ``label`` and ``subject`` of
    ``cut_at``'s START expression (``start_(?P<label>[0-9]+)`` for a marker ``start_3``), or
    from each file's path (``name_pattern``), or from ``trial_list`` (by file, and with
    ``cut_at`` by the trial's number in its file, from 1), or from ``label_marker``, a
    regular expression with those groups for a marker of its own inside the trial (the
    first that matches from its start to its end: ``target_(?P<label>.+)`` where a program
    sends ``trial_start`` and then ``target_3``): one of them gives the label.
    Samples where a channel is NaN, or the hand is at exactly 0, 0, 0 beside far samples (as
    a tracker streams a marker it lost), are missing; those before the hand is first seen and
    after it is last seen in a recording are left out.
    """
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise DatasetError(f"rate must be a positive number of Hz, got {rate_hz}")
    if not (longest_s > 0 and math.isfinite(longest_s)):
        raise DatasetError(f"--longest must be a positive number of s, got {longest_s}")
    if unit is not None and unit not in LENGTH_UNITS:
        raise DatasetError(f"--unit must be one of {'/'.join(LENGTH_UNITS)}, got {unit!r}")
    paths = csv_files(path, XDF_SUFFIXES)
    pattern = _name_pattern(name_pattern)
    start_groups = set(cut_patterns(cut_at)[0].groupindex) if cut_at is not None else set()
    carrier = _name_pattern(label_marker, "--label-marker", label=True)
    givers = [
        g
        for g, gives in [
            ("the --cut-at START expression's (?P<label>...)", "label" in start_groups),
            ("--label-marker", carrier is not None),
            ("--name-pattern", pattern is not None and "label" in pattern.groupindex),
            ("--trial-list", trial_list is not None),
        ]
        if gives
    ]
    if len(givers) != 1:
        raise DatasetError(
            "an XDF recording does not say which target each reach went to: give it with one of "
            "--cut-at 'START(?P<label>...)' (from the start marker's text, e.g. "
            "'trial_start_(?P<label>[0-9]+)'), --label-marker 'target_(?P<label>...)' (from a "
            "marker of its own inside each trial), --name-pattern with (?P<label>...), or "
            "--trial-list" + (f"; {' and '.join(givers)} both give it" if givers else "")
        )
    if trial_list is not None:
        trial_list.check_takes("XDF", "its markers", cut_at is not None, len(paths))
    listed_files = trial_list.files(paths) if trial_list is not None else {}
    trajectories, labels, subjects = [], [], []
    first_seen: dict[str, str] = {}
    zeros, trimmed, unstopped, outside = [0, 0], 0, 0, 0
    spikes = [0, 0]  # spikes read as missing, and the streams of files they were in

    said: list[str] = []
    for file in paths:
        recording = read_recording(file)
        named = _from_name(pattern, file) if pattern is not None else {}
        hand = _pick(recording, stream, True, "hand's stream")
        columns = _channels(hand, channels, str(file))
        scale = LENGTH_UNITS[_unit(hand, columns, unit, str(file))]
        if not len(hand.stamps):
            raise DatasetError(f"{file}: stream {hand.name!r} has no samples")
        times = synced(hand)
        order = np.argsort(times, kind="stable")  # a stream's chunks are in order; be sure
        times = times[order]
        xyz, made = zeros_as_missing(
            np.asarray(hand.values, dtype=float)[order][:, columns] * scale
        )
        zeros[0] += made
        zeros[1] += made > 0
        if not keep_spikes:  # a marker swapped for a sample or two, a ghost
            xyz, made = spikes_as_missing(times, xyz)
            spikes[0] += made
            spikes[1] += made > 0
        line = (
            f"{file.name}: the hand from channels "
            f"{', '.join(hand.labels[k] or f'#{k + 1}' for k in columns)} of stream {hand.name!r}"
        )
        moved = [hand]
        if cut_at is not None or carrier is not None:
            marks = _pick(recording, markers, False, "marker stream")
            mark_times = synced(marks)
            moved.append(marks)
        if cut_at is None:
            spans = [(times[0], math.inf, None)]
        else:
            spans, missed = _cuts(marks, mark_times, cut_at, str(file))
            unstopped += missed
            inside = np.zeros(len(times), bool)
            for t0, t1, _ in spans:
                inside |= (times >= t0) & (times < t1)
            outside += int((~inside).sum())
            line += f", cut at {len(spans)} markers of stream {marks.name!r}"
        clocks = [f"{s.name!r} {_moved(s)}" for s in moved if s.offsets]
        if clocks:
            line += f"; clocks moved into the recorder's: {', '.join(clocks)}"
        said.append(line)
        if recording.cut_short_at is not None:
            said.append(
                f"{file.name} ends inside a chunk at byte {recording.cut_short_at} (a recording "
                "cut short): read up to there"
            )
        for k, (t0, t1, match) in enumerate(spans):
            take = (times >= t0) & (times < t1)
            what = f"{file}: trial {k + 1} (from {t0:.3f} s)" if cut_at else f"{file}"
            t, reach = times[take], xyz[take]
            if not len(t):
                raise DatasetError(
                    f"{what}: stream {hand.name!r} has no samples between the trial's markers "
                    f"({t0:.3f} to {t1:.3f} s; the stream runs from {times[0]:.3f} to "
                    f"{times[-1]:.3f} s): are the streams' clocks apart, their clock offsets "
                    "lost?"
                )
            span = seen_span(reach, f"{what}: the hand", "samples")
            trimmed += span.start > 0 or span.stop < len(reach)
            t, reach = t[span], reach[span]
            if t[-1] - t[0] > longest_s:
                hint = " or cut at its markers with --cut-at START" if cut_at is None else ""
                raise DatasetError(
                    f"{what} lasts {t[-1] - t[0]:g} s, more than a reach ({longest_s:g} s): a "
                    f"session recorded whole is read with --longest S, then cut with trim "
                    f"--split{hint}"
                )
            resampled = resample(t - t[0], reach, rate_hz)
            if int(np.isfinite(resampled[:, 0]).sum()) < 2:
                raise DatasetError(f"{what} has fewer than 2 valid samples at {rate_hz:g} Hz")
            fields = dict(named)
            if match is not None:
                fields.update({g: v for g, v in match.groupdict().items() if v})
            if carrier is not None:  # the first marker of its own inside the trial
                since = t0 if cut_at is not None else -math.inf  # a file's own: any of its markers
                fields.update(_carried(carrier, marks, mark_times, since, t1, what))
            if trial_list is not None:
                trial = trial_list.trial(
                    listed_files.get(file, ""),
                    fields.get("subject"),
                    str(k + 1) if cut_at is not None else None,
                    what,
                )
                fields["label"] = trial.label
                if trial_list.gives_subject("subject" in fields):
                    fields["subject"] = trial.subject
                    first_seen.setdefault(trial.subject, trial.at)
            if not fields.get("label"):
                raise DatasetError(f"{what}: its start marker gives no label")
            trajectories.append(resampled)
            labels.append(fields["label"])
            if "subject" in fields:
                first_seen.setdefault(fields["subject"], f"{file}")
                subjects.append(fields["subject"])
    if subjects and len(subjects) != len(labels):
        raise DatasetError("some trials say who made them and others do not: give every one")
    source = str(paths[0]) if len(paths) == 1 else f"the {len(paths)} files"
    names, index = _classes(labels, class_names, source, first_label, notes)
    ids = _subject_ids(first_seen, notes) if subjects else {}
    subject = [ids[s] for s in subjects] if subjects else None
    if notes is not None:
        notes.extend(said)
        if zeros[0]:
            notes.append(zeros_note(*zeros, of="stream"))
        if spikes[0]:
            notes.append(spikes_note(*spikes, of="stream"))
        if trimmed:
            notes.append(
                f"{trimmed} of the {len(trajectories)} recordings begin or end with samples where "
                "the hand is not seen: those samples are left out"
            )
        if cut_at is not None:
            notes.append(
                f"{source}: cut at the markers ({cut_at}) into {len(trajectories)} trials; "
                f"{outside} samples outside every trial left out"
                + (
                    f"; {unstopped} start marker{'s' if unstopped > 1 else ''} had no stop before "
                    "the next start, left out"
                    if unstopped
                    else ""
                )
            )
        if trial_list is not None:
            by_name = pattern is not None and "subject" in pattern.groupindex
            notes.extend(trial_list.notes(by_name or "subject" in start_groups))
    try:
        return from_trajectories(
            trajectories, [index[label] for label in labels], names, rate_hz, subject=subject
        )
    except DatasetError as exc:
        raise DatasetError(f"{source}: {exc}") from None
