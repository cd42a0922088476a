"""Import users' own recordings from CSV (``trajectory,t,x,y,z,label[,subject]``), resampled to a fixed rate.

* The header names the columns, in any order and any case: ``trajectory, t, x,
  y, z, label`` and, optionally, ``subject``.  An unknown or repeated column
  name is an error (a misspelt ``subject`` is never silently dropped).  Fields
  are separated by commas, or, where the header has none, by tabs (a TSV
  export) or semicolons (a spreadsheet set to decimal commas, whose ``0,25``
  is then read as 0.25).  A spreadsheet's UTF-8 byte-order mark is skipped.
* A file whose columns have other names (an export's ``time``, ``pos_x``,
  ``participant``) is read with ``columns``, a map from this format's names
  to the file's (``{"t": "time", ...}``).  With it, the file's other columns
  are ignored, and :func:`ignored_columns` says which.
* One row per sample; rows of a trajectory share its ``trajectory`` id (any
  text) and may come in any order of trajectories, but within one trajectory
  ``t`` must increase.  A file without a ``trajectory`` column is one
  recording.
* Several files (a lab's export of one file per trial, or a folder of them)
  are read as one dataset, in the order given; a trajectory id names a
  recording of its own file only.  A trial's ``label`` and ``subject`` can
  come from its file's path instead of columns (``name_pattern``, a regular
  expression with the named groups ``label`` and ``subject``).  ``t`` in seconds and ``x, y, z`` in metres, world frame
  (or the units given: ``t_unit``, ``unit``); an empty
  field or ``nan`` in all three marks a missing sample.
* ``label`` is a class name, or an integer class index counted from
  ``first_label`` (0 unless given: labels 1..N need ``first_label=1``, and
  their classes are named as written, "1".."N").  An integer written as a
  decimal (``3.0``, as a table with gaps writes an integer column) is that
  integer, and a note says so.  With names, classes are numbered in sorted
  order unless ``class_names`` gives the order.
* ``subject`` is the person who made the recording, the same on every row of a
  trajectory: a non-negative integer id, or a name that carries one (``P01``,
  ``S3``, ``sub-12``: the same text around one number in every name of the
  file), read as that number.  Ids are kept as written, so files of the same
  people imported separately (a training and a test file) agree.  Names
  without a number, names of different shapes (``P01`` and ``S02``) or two
  names of one number (``P1`` and ``P01``) are refused: numbering them here
  would give the same person another id in another file.
  With it, ``train`` can hold out whole people for early stopping and
  ``normalisation: auto`` can compare frames on them.
* Each trajectory is resampled linearly onto ``t0, t0 + 1/rate, ...`` up to its
  last sample, or to the grid point after it where the last sample comes at
  most a quarter period before that point (a clock's jitter, timestamps
  rounded to ms), which then takes the last sample's position.  A resampled
  point whose neighbours include a missing sample is missing too (nothing is
  invented across a gap).
* Malformed input raises :class:`~hrc_viz.data.format.DatasetError` naming the
  file and line number.
"""

from __future__ import annotations

import bisect
import csv
import datetime
import itertools
import math
import re
from collections import Counter
from pathlib import Path
from typing import TYPE_CHECKING, NamedTuple

import numpy as np

from hrc_viz.data.format import Dataset, DatasetError, from_trajectories

if TYPE_CHECKING:
    from hrc_viz.data.trial_list import TrialList

HEADER = ["trajectory", "t", "x", "y", "z", "label"]
OPTIONAL_COLUMNS = ["subject"]
# Without a trajectory column a file is one recording; label and subject can come from its name.
NEEDED = ["t", "x", "y", "z", "label"]


def _number(
    text: str, what: str, where: str, allow_missing: bool, decimal_comma: bool = False
) -> float:
    text = text.strip()
    if allow_missing and text.lower() in MISSING:
        return math.nan
    if decimal_comma and text.count(",") == 1 and "." not in text:
        text = text.replace(",", ".")
    elif decimal_comma and GROUPED.fullmatch(text):  # 1.234,5: thousands grouped by dots
        text = text.replace(".", "").replace(",", ".")
    try:
        value = float(text)
    except ValueError:
        raise DatasetError(f"{where}: {what} {text!r} is not a number") from None
    if not math.isfinite(value):
        raise DatasetError(f"{where}: {what} must be finite, got {text!r}")
    return value


# a number with its thousands grouped by dots and a decimal comma (a spreadsheet in German)
GROUPED = re.compile(r"[-+]?\d{1,3}(\.\d{3})+,\d*")
# what an empty trial id, label or subject most often means in a spreadsheet's export
FILL_DOWN = (
    ": where a spreadsheet gives it on a trial's first row only (merged cells export so), "
    "--fill-down takes each empty one from the row above"
)
# the columns --fill-down fills: those a spreadsheet merges over a trial's rows
FILLED = ("trajectory", "label", "subject")
# how exports write a sample the sensor missed: empty (pandas), NaN (MATLAB, numpy), NA (R)
MISSING = ("", "nan", "na", "n/a", "null", "none", "-")


def _clock(text: str) -> tuple[float, str] | None:
    """``text`` as a clock time in s, with what kind it is, or None: an ISO 8601 date and time
    (``2024-05-03T14:02:11.250``, ``2024-05-03 14:02:11.25+02:00``, ``...Z``), in s since
    1970 (UTC where it names a zone), or a time of day (``14:02:11.250``), in s since midnight;
    or a spreadsheet's time cell as it shows it: minutes and seconds (``mm:ss.0``,
    ``01:02.250``, which Python's ISO reader takes for hours and minutes, 62 s read as an hour
    and 2 min), or hours past 23 or of one digit (``[h]:mm:ss``, ``0:00:01.25``)."""
    if found := MINUTES_SECONDS.fullmatch(text):
        return int(found[1]) * 60.0 + float(found[2].replace(",", ".")), SPREADSHEET_TIME
    try:
        when = datetime.datetime.fromisoformat(text.replace("Z", "+00:00"))
    except ValueError:
        try:
            day = datetime.time.fromisoformat(text)
        except ValueError:
            if found := HOURS_MINUTES_SECONDS.fullmatch(text):
                hours, minutes, seconds = found.groups()
                seconds = float(seconds.replace(",", "."))
                return int(hours) * 3600.0 + int(minutes) * 60.0 + seconds, SPREADSHEET_TIME
            return None
        seconds = day.hour * 3600.0 + day.minute * 60.0 + day.second + day.microsecond * 1e-6
        return seconds, "ISO 8601"
    if when.tzinfo is not None:
        return when.timestamp(), "ISO 8601"
    return (when - datetime.datetime(1970, 1, 1)).total_seconds(), "ISO 8601"


# a spreadsheet's time cell as shown: mm:ss.0 (a fraction needed: 14:02 is a time of day), and
# [h]:mm:ss with hours ISO 8601 does not allow (one digit, or past 23)
MINUTES_SECONDS = re.compile(r"(\d+):([0-5]\d[.,]\d+)")
HOURS_MINUTES_SECONDS = re.compile(r"(\d+):([0-5]\d):([0-5]\d(?:[.,]\d+)?)")
SPREADSHEET_TIME = "as a spreadsheet shows a time cell"


def _time(
    text: str, where: str, comma: bool, units: tuple[str, str, float | None], read: _Read
) -> float:
    """A row's ``t``: a number (in ``t_unit``, or a frame), or a clock time (:func:`_clock`),
    read in s and counted in ``read.clock``; a clock time with ``--t-unit`` other than s or a
    frame rate is refused."""
    try:
        return _number(text, "t", where, allow_missing=False, decimal_comma=comma)
    except DatasetError:
        clock = _clock(text.strip())
        if clock is None:
            raise
    t_unit, _, frame_hz = units
    if t_unit != "s" or frame_hz is not None:
        option = "--frame-rate" if frame_hz is not None else f"--t-unit {t_unit}"
        raise DatasetError(f"{where}: t {text!r} is a clock time, read in s: leave out {option}")
    read.clock = read.clock or f"{clock[1]}, the first {text.strip()!r}"
    return clock[0]


# ns: ROS stamps (rostopic echo -p's %time, a bag exported to CSV), s since 1970 in ns
TIME_UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "ns": 1e-9}
ENCODING_NAMES = {"cp1252": "Windows-1252", "latin-1": "Latin-1"}
# in: electromagnetic trackers (Polhemus, Ascension trakSTAR) export inches by default
LENGTH_UNITS = {"m": 1.0, "cm": 1e-2, "mm": 1e-3, "in": 0.0254}
LONGEST_S = 60.0  # s: a reach lasts seconds; a longer trajectory means t is not in seconds
FRAME_LIKE_SAMPLES = 10  # samples: whole-number t of trajectories this long are noted as frames
END_SLACK = 0.25  # of a period: a last sample this much before the next grid point stands for it
EXACT = 1e-3  # of a period: a sample this near a grid point is on it (its neighbour not needed)
# m: a sample at exactly (0, 0, 0) with the hand this far from there just before and after is a
# marker not seen, as a Qualisys TSV, a tracker's lost frame or a zero-filled gap writes it
ZERO_JUMP_M = 0.1
JUMP_STEPS = 3  # and this many times the largest step between the recording's other samples


def read_csv(
    path: str | Path | list[str | Path],
    rate_hz: float,
    class_names: list[str] | None = None,
    t_unit: str = "s",
    unit: str = "m",
    first_label: int = 0,
    columns: dict[str, str] | None = None,
    notes: list[str] | None = None,
    frame_hz: float | None = None,
    name_pattern: str | None = None,
    header_line: int = 1,
    longest_s: float = LONGEST_S,
    trials_by: str | None = None,
    rest_labels: list[str] | None = None,
    keep: dict[str, str] | None = None,
    fill_down: bool = False,
    trial_list: TrialList | None = None,
    cut_at: str | None = None,
    keep_spikes: bool = False,
    no_header: bool = False,
) -> Dataset:
    """Read and resample a CSV of recordings, or several, into a :class:`Dataset` at ``rate_hz``.

    ``path`` is one file, or a list of files and folders (a folder stands for its ``.csv``,
    ``.tsv`` and ``.trc`` files, in sorted order, subfolders included): a lab's export of one file
    per trial.  Their recordings are joined in the order given; a trajectory id names a
    recording of its own file only, and a file without a ``trajectory`` column is one
    recording.  ``name_pattern`` is a regular expression searched in each file's path (as
    given, or under its folder) whose named groups ``label`` and ``subject`` stand for
    those columns: ``P(?P<subject>[0-9]+)_T(?P<label>[0-9]+)`` reads ``P03_T2_rep1.csv``
    as person 3 reaching for class 2.

    ``trials_by`` (``label``, ``time`` or ``label,time``) reads a file, or a trajectory, that
    holds several trials without a column saying which: a new trial starts wherever the label
    changes, or wherever ``t`` starts again (does not increase).  ``rest_labels`` label the
    rows between trials (a session's rest, labelled ``rest`` or ``0``): they end the trial
    before them, the next trial keeps those of the last :data:`REST_KEPT_S` before its first
    row (the rest the cell's onset and ``trim`` read a reach's start from), and the others are
    left out; a line in ``notes`` counts both.  Two trials in a row to the same target, with
    no rest row between, are one by the label; ``trim --split`` cuts them, and the import's
    several-reaches note says so.

    ``keep`` (a column of the file -> a value, :func:`where_map`; ``--where``) keeps only the
    rows whose columns hold those values (as text whatever the case, or as the same number):
    a file of one row per sensor or landmark and sample (a tracker's several sensors, a hand
    tracker's 21 landmarks) is read as the hand's alone.  Such a column is not refused as unknown; a
    line in ``notes`` counts the rows kept, and a file that keeps none is refused, naming the
    values the column holds.

    With ``fill_down`` (``--fill-down``), an empty trajectory id, label or subject takes the
    value of the row above it in its file (a spreadsheet's merged cells give it on a trial's
    first row only); a line in ``notes`` counts the rows filled, and an empty one with no row
    above that has it is refused.  The samples (``t``, ``x, y, z``) are never filled.

    ``trial_list`` (:class:`~hrc_viz.data.trial_list.TrialList`, ``--trial-list``) gives each
    recording's label, and its subject where the files do not say who, from a list of the
    trials kept apart from the motion files (an experiment program's trial log), by file, by
    trajectory id, or both (and by subject where the files give one); the files then have no
    label column.  A line in ``notes`` says what the list gave and counts its trials that no
    recording took.

    ``cut_at`` (``START`` or ``START,STOP``, ``--cut-at``) cuts each file, one session, into the
    trials the events its lines before the header list mark (a Qualisys TSV's ``EVENT`` lines:
    a name, a frame and a time): :func:`_cut_at_events`.  Each trial is a recording numbered
    from 1 in its file, the number a trial list's ``trajectory`` names it by; its label and
    subject are the file's (a column, ``name_pattern``) or the trial list's.

    Each recording's spikes (:func:`spikes_as_missing`: a sample or two that leave the
    hand's path and come back faster than a hand can) are read as missing, and a line in
    ``notes`` counts them, unless ``keep_spikes``.

    With ``no_header`` (``--no-header``) the files have no header (MATLAB's ``csvwrite`` and
    ``dlmwrite``, an export with its header switched off): ``header_line`` is then their first
    row of samples, and ``columns`` gives each column by its position (``t=#2``).

    ``header_line`` is the header's line (1-based): a motion-capture export's own lines
    before it are skipped.  A row right after it that gives the columns' units instead of
    numbers (``,,mm,mm,mm``) is skipped where they are the units the file is read in, and
    refused, naming the option, where they are not.  ``columns`` may give a column by its
    position in the header (``{"x": "#3"}``), for names an export repeats.

    With ``frame_hz``, ``t`` is a frame number of a recording made at ``frame_hz`` (a
    motion-capture export's ``Frame`` column; sub-frames as decimals): ``t / frame_hz`` s.
    ``t_unit`` is then left at ``s``.  Without it, a file whose own lines before the header
    give its frame rate (:func:`_stated`: Vicon, OptiTrack Motive, Qualisys) and whose ``t``
    counts frames (whole numbers in steps of 1) is read at that rate, and a line in ``notes``
    says so.  A rate or length unit those lines give that differs from ``frame_hz`` or
    ``unit`` is refused, naming the line.  Where the header line is not one this reads, the
    error names a line further down that has the columns needed, for ``header_line``.

    ``t_unit`` (s, ms, us) and ``unit`` (m, cm, mm) say what the file's ``t``
    and ``x, y, z`` are in; the dataset is in seconds and metres.  A trajectory
    lasting over ``longest_s`` (:data:`LONGEST_S`) after conversion is refused (t in ms read
    as s would otherwise be resampled into thousands of samples; a session recorded whole,
    to be cut with ``trim --split``, is read with a longer one).  Integer labels
    are class indices counted from ``first_label``.  ``columns`` maps this
    format's column names to the file's; the file's other columns are then ignored.
    Where person ids were read from names (``P01`` -> 1), a line saying so is
    appended to ``notes``.
    """
    paths = csv_files(path)
    source = str(paths[0]) if len(paths) == 1 else f"the {len(paths)} files"
    if not (rate_hz > 0 and math.isfinite(rate_hz)):
        raise DatasetError(f"rate must be a positive number of Hz, got {rate_hz}")
    if not (longest_s > 0 and math.isfinite(longest_s)):
        raise DatasetError(f"--longest must be a positive number of s, got {longest_s}")
    if frame_hz is not None and not (frame_hz > 0 and math.isfinite(frame_hz)):
        raise DatasetError(f"frame rate must be a positive number of Hz, got {frame_hz}")
    if frame_hz is not None and t_unit != "s":
        raise DatasetError(
            f"t is either frame numbers (a frame rate) or a time in {t_unit}, not both"
        )
    t_scale = 1.0 / frame_hz if frame_hz is not None else TIME_UNITS.get(t_unit)
    if t_unit not in TIME_UNITS or unit not in LENGTH_UNITS:
        raise DatasetError(
            f"units must be t in {'/'.join(TIME_UNITS)} and x,y,z in {'/'.join(LENGTH_UNITS)}, "
            f"got {t_unit!r} and {unit!r}"
        )
    if header_line < 1:
        raise DatasetError(f"the header's line counts from 1, got {header_line}")
    if no_header:
        _positions_only(columns)
    pattern = _name_pattern(name_pattern)
    by = _trials_by(trials_by)
    rest = set(rest_labels or ())
    if rest and "label" not in by:
        raise DatasetError(
            "--rest-label marks the rows between trials, so it needs --trials-by label "
            "(a new trial where the label changes)"
        )
    if trial_list is not None and pattern is not None and "label" in pattern.groupindex:
        raise DatasetError(
            "--name-pattern reads the label from the files' names and --trial-list gives it: "
            "drop one"
        )
    if trial_list is not None and by:
        raise DatasetError(
            "--trials-by finds trials without ids, which --trial-list cannot name: give the "
            "files a trajectory column, or one file per trial"
        )
    if cut_at is not None:
        cut_names = _cut_names(cut_at)
        if by:
            raise DatasetError(
                "--cut-at cuts a session at the events its file lists, --trials-by where its "
                "label or t changes: give one"
            )
        if trial_list is not None:  # (a list of times cuts a session itself: not beside it)
            trial_list.check_takes("session", "the events it lists", True, len(paths))
    if (
        trial_list is not None
        and trial_list.timed
        and len(paths) > 1
        and ("file" not in trial_list.has)
    ):
        raise DatasetError(
            f"the trial list {trial_list.name} gives its trials' times (start) and no file: "
            f"with {len(paths)} motion files, give each trial's file there (a file column), or "
            "import one session at a time"
        )
    listed_files = trial_list.files(paths) if trial_list is not None else {}
    read = _Read()
    delimiters: dict[str, list[Path]] = {}
    with_subject: dict[bool, Path] = {}
    whole_files: list[Path] = []
    stated: dict[Path, Stated] = {}
    cut_notes: list[str] = []
    for file in paths:
        named = _from_name(pattern, file) if pattern is not None else {}
        listed = (trial_list, listed_files.get(file, "")) if trial_list is not None else None
        delimiter, has_subject, whole, stated[file] = _read_file(
            file,
            columns,
            named,
            read,
            (t_unit, unit, frame_hz),
            header_line,
            by,
            rest,
            keep,
            fill_down,
            listed if cut_at is None else None,  # (with --cut-at, its trials are listed after)
            cut_at is not None and trial_list is not None,
            no_header,
        )
        if cut_at is not None:
            at_frames = frame_hz is not None or (
                t_unit == "s"
                and (
                    file in read.as_frames
                    or bool(_frames_at_stated_rate(read.samples, {file: stated[file]}))
                )
            )
            cut_notes.append(
                _cut_at_events(read, file, cut_names, at_frames, TIME_UNITS[t_unit], listed)
            )
            if at_frames and frame_hz is None:
                read.as_frames.add(file)
            has_subject = has_subject or (
                trial_list is not None and trial_list.gives_subject(has_subject)
            )
            whole = False
        delimiters.setdefault(delimiter, []).append(file)
        with_subject.setdefault(has_subject, file)
        if whole:
            whole_files.append(file)
    if len(with_subject) > 1:
        raise DatasetError(
            f"{with_subject[True]} says who made its recordings (subject) and {with_subject[False]} "
            "does not: give every file a subject column, or none"
        )
    if notes is not None:
        notes.extend(_delimiter_notes(delimiters, len(paths)))
        if len(paths) == 1 and whole_files:
            notes.append(
                f"{paths[0].name} has no trajectory column: read as one recording (a file of "
                "several needs a column saying which recording each row is, or --trials-by)"
            )
        if by:
            notes.append(_trials_note(read, paths, by))
        for file, unnamed in read.unnamed.items():
            where = ", ".join(f"#{i}" for i in unnamed)
            notes.append(
                f"{file.name}: ignored {len(unnamed)} column{'s' if len(unnamed) > 1 else ''} "
                f"without a name in the header ({where}), as pandas writes its index and a "
                "spreadsheet its empty columns"
            )
        if keep:
            said = " and ".join(f"{c} is {v}" for c, v in keep.items())
            notes.append(
                f"kept {read.where_kept} of {read.where_kept + read.where_left} rows, those where "
                f"{said} (--where)"
            )
        if read.clock:
            notes.append(
                f"t read as clock times ({read.clock}), in s: each trajectory from its first sample"
            )
        for file, encoding in read.encodings.items():
            notes.append(
                f"{file.name} is not UTF-8: read as {ENCODING_NAMES[encoding]}, as a spreadsheet "
                "on Windows saves a CSV; its numbers read the same, and the accents of its "
                "names (subjects, labels, columns) as that code page writes them"
            )
        for file, marked in read.events.items():
            if cut_at is not None:
                continue
            listed = ", ".join(f"{name} ({n})" for name, n in marked.items())
            notes.append(
                f"{file.name}'s lines before its header list events ({listed}), read whole: "
                "--cut-at START[,STOP] cuts it into the trials they mark; trim --split cuts a "
                "session at the hand's rests"
            )
        notes.extend(cut_notes)
        for file, rate in read.by_row.items():
            said = f"{rate:g} Hz, the rate its own lines give" if rate else "--frame-rate"
            notes.append(
                f"{file.name} has no t column: each row read as the next frame, at {said} (a "
                "frame the export left out would shorten the reach: check its frame count)"
            )
        for file, (line, section) in read.sections.items():
            notes.append(
                f"{file.name}: read up to line {line}, where its {section!r} section begins "
                "(the rows after it are another section's)"
            )
        if trial_list is not None:
            notes.extend(trial_list.notes(read.motion_subject))
        if read.filled:
            listed = ", ".join(f"{n} {name}" for name, n in read.filled.items())
            notes.append(
                f"filled down {listed} (--fill-down): each empty one took the value of the row "
                "above, as merged cells mean"
            )
        if read.headers:
            notes.append(
                f"left out {read.headers} line{'s' if read.headers > 1 else ''} repeating the "
                "header among the rows, as files joined end to end have"
            )
        if read.comments:
            notes.append(
                f"left out {read.comments} comment line{'s' if read.comments > 1 else ''} "
                "(beginning with '#') among the rows"
            )
        if read.repeated:
            notes.append(
                f"left out {read.repeated} row{'s' if read.repeated > 1 else ''} repeating the "
                "sample before (the same t, x, y, z), as an export writes a frame twice"
            )
        for file, ids in read.reused.items():
            shown = sorted(set(ids), key=ids.index)
            listed = ", ".join(shown[:6]) + (", ..." if len(shown) > 6 else "")
            people = len({s for (b, s) in read.person if b[0] == file and b[1] in shown})
            notes.append(
                f"{file.name}: {len(shown)} trajectory id{'s' if len(shown) > 1 else ''} "
                f"({listed}) name trials of {people} people: each person's trial is read as a "
                "recording of its own"
            )
    samples = read.samples
    if not samples:
        between = f" (only rows of --rest-label {', '.join(sorted(rest))})" if rest else ""
        raise DatasetError(f"{source}: no samples after the header{between}")
    t_scales = {file: t_scale for file in paths}
    if frame_hz is None and t_unit == "s":  # frame numbers at the rate the file's lines give
        at_rate = sorted(
            set(_frames_at_stated_rate(samples, stated)) | read.as_frames, key=paths.index
        )
        t_scales.update({file: 1.0 / stated[file].rate_hz for file in at_rate})
        if notes is not None and at_rate:
            notes.append(_stated_rate_note(at_rate, stated))
        samples_in_s = {k: v for k, v in samples.items() if k[0] not in at_rate}
    else:
        samples_in_s = samples
    if frame_hz is None and notes is not None and (frames := _frame_like(samples_in_s)):
        notes.append(
            f"note: t counts whole numbers in steps of 1 ({frames}), read as {t_unit}: at "
            f"{1 / TIME_UNITS[t_unit]:g} Hz, each trajectory resampled to {rate_hz:g} Hz along "
            "straight lines. Are they frame numbers? Give their rate: --frame-rate HZ"
        )

    has_subject = True in with_subject
    ids = _subject_ids(read.first_seen, notes) if has_subject else {}
    names, index = _classes(list(read.labels.values()), class_names, source, first_label, notes)
    trajectories, label_ids = [], []
    zeros = [0, 0]  # samples at (0, 0, 0) read as missing, and the recordings they were in
    spikes = [0, 0]  # and spikes, likewise
    for key, rows in samples.items():
        what = _recording(key)
        arr = np.array(rows) * ([t_scales[key[0]]] + [LENGTH_UNITS[unit]] * 3)
        arr[:, 1:], made = zeros_as_missing(arr[:, 1:])
        zeros[0] += made
        zeros[1] += made > 0
        if not keep_spikes:
            arr[:, 1:], made = spikes_as_missing(arr[:, 0], arr[:, 1:])
            spikes[0] += made
            spikes[1] += made > 0
        if len(arr) < 2:
            raise DatasetError(f"{what} has only {len(arr)} sample; need at least 2")
        if (lasts := arr[-1, 0] - arr[0, 0]) > longest_s:
            # the first unit finer than t's in which the recording would last a reach (ROS: ns)
            raw = lasts / t_scales[key[0]]
            finer = [u for u in ("ms", "us", "ns") if TIME_UNITS[u] < t_scales[key[0]]]
            guess = next((u for u in finer if raw * TIME_UNITS[u] <= LONGEST_S), "ms")
            raise DatasetError(
                f"{what} lasts {lasts:g} s, more than a reach ({longest_s:g} s): "
                f"is t in {guess} (--t-unit {guess}), or frame numbers (--frame-rate HZ)? A "
                "session recorded whole is read with --longest S, then cut with trim --split"
            )
        resampled = resample(arr[:, 0], arr[:, 1:], rate_hz)
        valid = int(np.isfinite(resampled[:, 0]).sum())
        if valid < 2:
            raise DatasetError(
                f"{what} has {valid} valid sample{'' if valid == 1 else 's'} "
                f"at {rate_hz:g} Hz ({int(np.isfinite(arr[:, 1]).sum())} in the file); a reach needs "
                "at least 2: leave it out of the file"
            )
        trajectories.append(resampled)
        label_ids.append(index[read.labels[key]])
    if notes is not None and zeros[0]:
        notes.append(zeros_note(*zeros))
    if notes is not None and spikes[0]:
        notes.append(spikes_note(*spikes))
    subject = [ids[read.subjects[key]] for key in samples] if has_subject else None
    try:
        return from_trajectories(trajectories, label_ids, names, rate_hz, subject=subject)
    except DatasetError as exc:
        raise DatasetError(f"{source}: {exc}") from None


def _frames_at_stated_rate(
    samples: dict[tuple[Path, str | None], list], stated: dict[Path, Stated]
) -> list[Path]:
    """The files whose own lines give a frame rate and whose ``t`` counts frames (whole
    numbers in steps of 1: :func:`_frame_like`): their ``t`` is read at that rate."""
    return [
        file
        for file, said in stated.items()
        if said.rate_hz is not None
        and _frame_like({k: v for k, v in samples.items() if k[0] == file})
    ]


def _stated_rate_note(files: list[Path], stated: dict[Path, Stated]) -> str:
    """Which rate the frame numbers of ``files`` were read at, and where the files say it."""
    if len(files) == 1:
        said = stated[files[0]]
        return (
            f"t read as frame numbers at {said.rate_hz:g} Hz, the rate line {said.rate_line} "
            f"of {files[0].name} gives"
        )
    counts: dict[float, int] = {}
    for file in files:
        counts[stated[file].rate_hz] = counts.get(stated[file].rate_hz, 0) + 1
    rates = ", ".join(f"{r:g} Hz ({n} file{'' if n == 1 else 's'})" for r, n in counts.items())
    return f"t read as frame numbers at the rate each file's own lines give: {rates}"


CSV_SUFFIXES = (".csv", ".tsv", ".trc")  # .trc: OpenSim's tab-separated markers


def csv_files(
    path: str | Path | list[str | Path], suffixes: tuple[str, ...] = CSV_SUFFIXES
) -> list[Path]:
    """The files ``read_csv`` reads for ``path``: a file, or a list of files and folders
    (each folder's ``.csv``, ``.tsv`` and ``.trc`` files, or those of ``suffixes``, subfolders included,
    in sorted order; hidden files and folders, named from a dot, left out).
    Missing files, empty folders and a file given twice are refused."""
    given = [Path(p) for p in path] if isinstance(path, (list, tuple)) else [Path(path)]
    kind = "C3D" if suffixes == (".c3d",) else "CSV"
    if not given:
        raise DatasetError(f"no {kind} file given")
    files: list[Path] = []
    for p in given:
        if p.is_dir():
            found = sorted(  # not hidden ones: a Mac's ._trial.csv, an editor's .~lock
                f
                for f in p.rglob("*")
                if f.suffix.lower() in suffixes
                and f.is_file()
                and not any(part.startswith(".") for part in f.relative_to(p).parts)
            )
            if not found:
                kinds = ", ".join(suffixes[:-1]) + " or " * bool(suffixes[1:]) + suffixes[-1]
                others = Counter(  # what it holds instead, by suffix
                    f.suffix.lower() or "(no suffix)"
                    for f in p.rglob("*")
                    if f.is_file() and not f.name.startswith(".")
                )
                held = ", ".join(f"{k} ({n})" for k, n in others.most_common())
                by_name = (  # a folder's .txt files may be notes: read where named only
                    f": text files are read where named, {p / '*.txt'}"
                    if kind == "CSV" and ".txt" in others
                    else ""
                )
                raise DatasetError(
                    f"{p} is a folder with no {kinds} file in it"
                    + (f"; it holds {held}" if held else "")
                    + by_name
                )
            files.extend(found)
        elif p.is_file():
            files.append(p)
        else:
            raise DatasetError(f"{kind} file not found: {p}")
    seen: dict[Path, Path] = {}
    for f in files:
        if (twice := seen.setdefault(f.resolve(), f)) is not f:
            same = "" if str(twice) == str(f) else f" (as {twice})"
            raise DatasetError(f"{f} is given twice{same}: its recordings would be counted twice")
    return files


NAME_FIELDS = ("label", "subject")


def _name_pattern(
    text: str | None, option: str = "--name-pattern", label: bool = False
) -> re.Pattern | None:
    """``--name-pattern`` compiled and checked: named groups are among :data:`NAME_FIELDS`,
    and with ``label`` one of them is ``label`` (``option`` names the option, for the errors:
    import-xdf's ``--label-marker`` reads a marker so)."""
    if text is None:
        return None
    try:
        pattern = re.compile(text)
    except re.error as exc:
        raise DatasetError(f"{option} {text!r} is not a regular expression: {exc}") from None
    groups = list(pattern.groupindex)
    wrong = [g for g in groups if g not in NAME_FIELDS]
    got = f"; it has (?P<{wrong[0]}>...)" if wrong else ""
    if label and (wrong or "label" not in groups):
        raise DatasetError(
            f"{option} {text!r} must read the target with (?P<label>...) (and may read who "
            f"with (?P<subject>...)){got}, e.g. 'target_(?P<label>[0-9]+)'"
        )
    if wrong or not groups:
        raise DatasetError(
            f"{option} {text!r} must name what it reads with (?P<label>...) and/or "
            f"(?P<subject>...){got}, e.g. P(?P<subject>[0-9]+)_T(?P<label>[0-9]+)"
        )
    return pattern


def _from_name(pattern: re.Pattern, path: Path) -> dict[str, str]:
    """The fields ``pattern`` reads from ``path`` as given (``label``, ``subject``)."""
    text = path.as_posix()
    match = pattern.search(text)
    if match is None:
        raise DatasetError(
            f"{path}: --name-pattern {pattern.pattern!r} does not match its path {text!r}"
        )
    fields = {name: (match[name] or "").strip() for name in pattern.groupindex}
    empty = [name for name, value in fields.items() if not value]
    if empty:
        raise DatasetError(
            f"{path}: --name-pattern {pattern.pattern!r} reads an empty {empty[0]} from {text!r}"
        )
    return fields


class _Read:
    """What the files read so far hold, by recording: ``(file, trajectory id or None)``."""

    def __init__(self) -> None:
        self.samples: dict[tuple[Path, str | None], list[tuple[float, float, float, float]]] = {}
        self.labels: dict[tuple[Path, str | None], str] = {}
        self.subjects: dict[tuple[Path, str | None], str] = {}
        self.first_seen: dict[str, str] = {}  # subject text -> where it first appears
        # --trials-by: a file's (or trajectory's) trial so far, by (file, trajectory id or None)
        self.trial: dict[tuple[Path, str | None], tuple[tuple[Path, str | None], str, float]] = {}
        # --rest-label: the rows since its trial so far (a rest), by (file, trajectory id or None)
        self.between: dict[tuple[Path, str | None], list[tuple[float, float, float, float]]] = {}
        self.rest_rows: dict[str, int] = {}  # rows of each --rest-label
        self.rest_kept = 0  # of them, kept as the start of the trial after them
        # who made each trajectory id's first trial, each person's recording of an id, the ids
        # another person's trials reuse, and the row before (its id, person and t)
        self.owner: dict[tuple[Path, str | None], str] = {}
        self.person: dict[tuple[tuple[Path, str | None], str], tuple[Path, str | None]] = {}
        self.reused: dict[Path, list[str]] = {}
        self.last: tuple[tuple[Path, str | None], str | None, float] | None = None
        self.unnamed: dict[Path, list[int]] = {}  # columns without a name, by position (1-based)
        self.repeated = 0  # rows that repeat the sample before them, t and x, y, z (left out)
        self.clock = ""  # the kind of clock time t was read as, and its first, "" where none was
        self.events: dict[Path, dict[str, int]] = {}  # EVENT lines before a header, by name
        # and each one's name, frame and time as written, and its line
        self.event_lines: dict[Path, list[tuple[str, str, str, int]]] = {}
        # files whose t counts frames at their own lines' rate whatever their length: cut at
        # their events' frames (--cut-at), or with no t column (each row a frame)
        self.as_frames: set[Path] = set()
        self.by_row: dict[Path, float | None] = {}  # files without t: the rate their lines give
        self.encodings: dict[Path, str] = {}  # files read in an 8-bit code page, not UTF
        self.where_kept = 0  # rows --where keeps
        self.where_left = 0  # and those it leaves out
        self.comments = 0  # lines after the header beginning with '#' (left out)
        self.headers = 0  # lines repeating the header (left out)
        self.sections: dict[Path, tuple[int, str]] = {}  # where a next section ends the rows
        self.filled: dict[str, int] = {}  # --fill-down: rows filled, by column
        self.motion_subject = False  # whether a file says who (a column, or its name)


def text_encoding(path: Path) -> str:
    """How the text file ``path`` is encoded: UTF-16 where it begins with that byte-order mark
    (a spreadsheet's *Unicode text*), UTF-8 (with or without its mark) where all of it
    decodes so, else Windows-1252 (a spreadsheet's *CSV* on Windows in western Europe and
    the Americas), or Latin-1 where even that does not decode: the numbers, all ASCII, read
    the same in each, and only the accents of names may differ."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DatasetError(f"{path}: cannot be read ({exc.strerror})") from None
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        return "utf-16"
    if kind := _binary_kind(path, data):
        raise DatasetError(f"{path} is not a text file of rows: it is {kind}")
    for encoding in ("utf-8-sig", "cp1252"):
        try:
            data.decode(encoding)
        except UnicodeDecodeError:
            continue
        return encoding
    return "latin-1"


def _binary_kind(path: Path, data: bytes) -> str:
    """What binary file ``data`` is, by its first bytes, with what reads it ("" where it is
    none of those known here): read as text, such a file gave a header of its bytes."""
    if data.startswith(b"PK\x03\x04"):  # a zip: a workbook, or numpy's own .npz
        if path.suffix.lower() == ".npz" or b".npy" in data[:200]:
            return "a dataset file already (numpy's .npz): see it with python -m hrc_viz.data info"
        if path.suffix.lower() == ".zip":
            return "a zip archive: unzip it, and import its files or their folder"
        return (
            "a zip file, as an Excel or LibreOffice workbook (.xlsx, .ods) is: save its sheet "
            "as CSV (UTF-8) and import that"
        )
    if data.startswith(b"\x1f\x8b"):
        return "compressed with gzip (.gz): gunzip it, and import what it holds"
    if data.startswith(b"\xd0\xcf\x11\xe0"):
        return "an old Excel workbook (.xls): save its sheet as CSV (UTF-8) and import that"
    if data.startswith(b"MATLAB"):
        return "a MATLAB file (.mat): write its trajectories as CSV from MATLAB (writetable)"
    if data.startswith(b"\x89HDF"):
        return "an HDF5 file: write its trajectories as CSV (pandas' to_csv) and import that"
    if len(data) >= 2 and data[1] == 0x50 and path.suffix.lower() == ".c3d":
        return "a C3D file: python -m hrc_viz.data import-c3d reads it"
    return ""


def _recording(key: tuple[Path, str | None]) -> str:
    path, traj = key
    return f"{path}" if traj is None else f"{path}: trajectory {traj!r}"


def _read_file(
    path: Path,
    columns: dict[str, str] | None,
    named: dict[str, str],
    read: _Read,
    units: tuple[str, str, float | None] = ("s", "m", None),
    header_line: int = 1,
    by: frozenset[str] = frozenset(),
    rest: frozenset[str] | set[str] = frozenset(),
    keep: dict[str, str] | None = None,
    fill_down: bool = False,
    trials: tuple[TrialList, str] | None = None,
    label_later: bool = False,
    no_header: bool = False,
) -> tuple[str, bool, bool, Stated]:
    """Read one file's rows into ``read``: its delimiter, whether it says who made its
    recordings, whether it has no trajectory column (the file is one recording), and what
    its own lines before the header say (:func:`_stated`).

    ``units`` are the units the file is read in (``t_unit``, ``unit``, ``frame_hz``), against
    which a row of units right after the header is checked (:func:`_units_row`);
    ``header_line`` is the header's line (the lines before it, an export's own, are skipped;
    the length unit and frame rate they give are checked against ``units``).  ``by`` and
    ``rest`` are :func:`read_csv`'s ``trials_by`` (as :func:`_trials_by` reads it) and
    ``rest_labels``, ``keep`` and ``fill_down`` its own; ``trials`` its ``trial_list``, with
    this file's name as the list writes it (:meth:`~hrc_viz.data.trial_list.TrialList.files`).
    With ``label_later`` (``--cut-at`` beside a trial list) the file needs no label: its rows
    are read as one recording of label :data:`LABEL_LATER`, and the list names its trials
    once they are cut (:func:`_cut_at_events`).  With ``no_header`` the file has no header: line
    ``header_line`` is its first row, and its columns are named by position (``#1``, ``#2``...).
    """
    listed, listed_file = trials if trials is not None else (None, "")
    given = {"label"} if listed is not None or label_later else set()
    encoding = text_encoding(path)
    if encoding not in ("utf-8-sig", "utf-16"):
        read.encodings[path] = encoding
    with path.open(newline="", encoding=encoding) as fh:
        header_line, before, sep = _to_header(fh, header_line)
        if before and not before[-1]:
            raise DatasetError(
                f"{path} has {sum(1 for b in before if b)} lines, no line {header_line} (--header-line)"
            )
        stated = _stated(before)
        _check_stated(stated, f"{path}", units)
        # Qualisys: EVENT, its name, frame and time
        counted = None  # and NO_OF_FRAMES: (the frames it says, its line)
        for line, fields in enumerate(map(_fields, before), 1):
            if len(fields) >= 2 and fields[0] == "NO_OF_FRAMES" and fields[1].isdigit():
                counted = (int(fields[1]), line)
            if len(fields) >= 2 and fields[0] == "EVENT":
                marked = read.events.setdefault(path, {})
                marked[fields[1]] = marked.get(fields[1], 0) + 1
                frame, at_s = (fields[2:4] + ["", ""])[:2]
                read.event_lines.setdefault(path, []).append((fields[1], frame, at_s, line))
        delimiter = sep or _delimiter(fh)
        reader = _reader(fh, delimiter)
        skipped = header_line - 1
        raw = next(reader, None)
        rows = reader
        if no_header and raw is not None:  # the first row is samples: its columns by position
            rows = itertools.chain([raw], reader)
            raw = [f"#{k + 1}" for k in range(len(raw))]
        chosen = _where_columns(raw, f"{path} line {header_line}", keep or {})
        rate = units[2] if units[2] is not None else stated.rate_hz  # each row a frame at it
        try:
            header = _columns(
                raw,
                f"{path} line {header_line}",
                columns,
                set(named),
                {i for i, _ in chosen},
                given,
                {"t"} if rate is not None and (columns is None or "t" not in columns) else set(),
            )
        except DatasetError as exc:
            hint = _header_hint(path, header_line, columns, set(named) | given)
            if not hint and raw and all(_is_number(c.strip(), delimiter == ";") for c in raw):
                hint = (
                    f". Line {header_line} holds numbers, not names: a file without a header is "
                    "read with --no-header, each column by its position (--columns t=#1,x=#2,...)"
                )
            elif rate is None and re.search(r"missing t\b|for t\b", str(exc)):
                hint += ". Where each row is one frame, give their rate: --frame-rate HZ"
            raise DatasetError(f"{exc}{hint}") from None
        said = {
            name: suffix[1]
            for name, column in zip(header, raw)
            if name in ("t", "x", "y", "z") and (suffix := _unit_suffix(column))
        }
        if said:  # the header's units (x (mm)) are checked as a units row's are
            _units_row(said, f"{path} line {header_line}", units, delimiter == ";", "the header")
        held: dict[int, list[str]] = {i: [] for i, _ in chosen}  # values seen, for the refusal
        again = [c.strip().lower() for c in raw]  # the header, as it may come again
        kept_before = read.where_kept
        if columns is None:  # (with --columns, the import lists every column it ignores)
            unnamed = [i + 1 for i, h in enumerate(raw) if not h.strip()]
            if unnamed:
                read.unnamed[path] = unnamed
        comma = delimiter == ";"

        def parse(text: str, where: str) -> float:
            """A trial list's time, read as this file's t is."""
            try:
                return _time(text, where, comma, units, read)
            except DatasetError:
                raise DatasetError(
                    f"{where} {text!r} is neither a number nor a clock time, as {path}'s t is read"
                ) from None

        whole = "trajectory" not in header
        by_row = "t" not in header  # (only where the rate is known: each row the next frame)
        if by_row:
            if units[0] != "s":
                raise DatasetError(
                    f"{path} has no t column, so its rows are read as frames at {rate:g} Hz: "
                    f"leave out --t-unit {units[0]}"
                )
            read.by_row[path] = None if units[2] is not None else rate
            if units[2] is None:
                read.as_frames.add(path)
            frame = 0
        timed = listed is not None and listed.timed
        if timed and not whole:
            raise DatasetError(
                f"{path}: the trial list {listed.name} cuts a session at its trials' times "
                "(start), and this file has a trajectory column: a list of times reads a file "
                "that is one recording, and a list of ids (trajectory) one of several"
            )
        motion_subject = "subject" in header or "subject" in named
        read.motion_subject |= motion_subject
        with_subject = motion_subject or (
            listed is not None and listed.gives_subject(motion_subject)
        )
        data = False  # whether a row of samples came yet (a units row comes before any)
        filled = [name for name in FILLED if fill_down and name in header]  # --fill-down's
        above: dict[str, str] = {}  # their last values in this file, for --fill-down
        hint = ": no row above it in the file has one (--fill-down)" if fill_down else FILL_DOWN
        for row in rows:
            where = f"{path} line {reader.line_num + skipped}"
            if not row or all(not c.strip() for c in row):
                continue
            if row[0].strip().lower() in VICON_SECTIONS and not any(c.strip() for c in row[1:]):
                read.sections[path] = (reader.line_num + skipped, row[0].strip())
                break  # the file's next section (Vicon: Devices, Model Outputs): not this one's
            if row[0].lstrip().startswith("#") and len(row) != len(header):
                read.comments += 1  # a logger's comment line ('# trial 3'), not a row of samples
                continue
            if row[0].strip().lower() == again[0] and [c.strip().lower() for c in row] == again:
                read.headers += 1  # the header again: files joined end to end (cat a.csv b.csv)
                data = False  # a units row may follow it, as it followed the first
                continue
            if len(row) != len(header):
                raise DatasetError(
                    f"{where}: expected {len(header)} fields ({','.join(h or '-' for h in header)}), "
                    f"got {len(row)}"
                )
            field = {name: c.strip() for name, c in zip(header, row) if name is not None}
            if not data and _units_row(field, where, units, comma):
                continue
            took = []  # --fill-down: the columns this row took from the row above
            for name in filled:  # (the row above whether --where keeps it or not)
                if field[name]:
                    above[name] = field[name]
                elif name in above:
                    field[name] = above[name]
                    took.append(name)
            if chosen:
                if not all(
                    _same(field[header[i]] if header[i] in took else row[i], value)
                    for i, value in chosen
                ):
                    read.where_left += 1
                    for i, _ in chosen:
                        if len(held[i]) < 12 and row[i].strip() not in held[i]:
                            held[i].append(row[i].strip())
                    continue
                read.where_kept += 1
            for name in took:
                read.filled[name] = read.filled.get(name, 0) + 1
            data = True
            field.update(named)
            if by_row:  # the next frame
                frame += 1
                field["t"] = str(frame)
            if label_later:
                field.setdefault("label", LABEL_LATER)
            traj = None if whole else field["trajectory"]
            if traj is not None and not traj:
                raise DatasetError(f"{where}: empty trajectory id{hint}")
            origin = f"{path} (its name)" if "subject" in named else where
            t = _time(field["t"], where, comma, units, read)
            if listed is not None:  # --trial-list: the label (and who) from the list's row
                if motion_subject and not field["subject"]:
                    raise DatasetError(f"{where}: empty subject (who made the recording){hint}")
                who = field["subject"] if motion_subject else None
                if timed:  # the trial whose times hold t, or none: left out, and counted
                    trial = listed.timed_trial(listed_file, who, t, parse, (comma, units), where)
                    if trial is None:
                        continue
                    traj = trial.trajectory or f"{trial.source.name} line {trial.line}"
                else:
                    trial = listed.trial(listed_file, who, traj, where)
                field["label"] = trial.label
                if listed.gives_subject(motion_subject):
                    field["subject"] = trial.subject
                    origin = trial.at
            label = field["label"]
            if not label:
                raise DatasetError(f"{where}: empty label{hint}")
            xyz = [
                _number(field[name], name, where, allow_missing=True, decimal_comma=comma)
                for name in "xyz"
            ]
            if any(math.isnan(v) for v in xyz) and not all(math.isnan(v) for v in xyz):
                raise DatasetError(
                    f"{where}: a missing sample needs x, y and z all missing (empty, NaN, NA)"
                )
            subject = field["subject"] if with_subject else None
            if with_subject and not subject:
                raise DatasetError(f"{where}: empty subject (who made the recording){hint}")
            base = _person_trajectory(read, (path, traj), subject, t)
            if label in rest:
                read.rest_rows[label] = read.rest_rows.get(label, 0) + 1
                read.between.setdefault(base, []).append((t, *xyz))
                continue
            key = _trial_key(read, base, label, t, by, reader.line_num + skipped)
            what = (
                f"trajectory {key[1]!r}"
                if key[1] is not None
                else "the file (no trajectory column)"
            )
            previous = read.samples.setdefault(key, [])
            if previous and t == previous[-1][0] and read.labels.get(key) == label:
                if np.array_equal(previous[-1][1:], xyz, equal_nan=True):
                    read.repeated += 1  # an export's repeated frame: the same sample again
                    continue
                raise DatasetError(
                    f"{where}: {what} has two different samples at t = {t} ({previous[-1][1:]} "
                    f"and {tuple(xyz)}): is t rounded too coarsely (--t-unit, or more decimals "
                    "in the export), or does the file hold a row per sensor or marker at each t "
                    "(--where COLUMN=VALUE keeps the hand's)?"
                )
            if previous and t <= previous[-1][0]:
                if by:  # label alone: t went back inside a run of one label
                    several_hint = ": where each trial's t starts again, --trials-by label,time"
                elif traj is None:
                    several_hint = (
                        ": a file of several recordings needs a trajectory column, or --trials-by "
                        "time where each one's t starts again"
                    )
                else:
                    several_hint = (
                        ": trial ids that start again for another person need a subject column "
                        "(each person's trial is then a recording of its own), ids that start "
                        "again for another session a column that tells the sessions apart"
                        if not with_subject
                        else ": trial ids that start again for another session of one person need "
                        "a column that tells the sessions apart (an id of both, e.g. 2_14 for "
                        "session 2, trial 14)"
                    )
                raise DatasetError(
                    f"{where}: t = {t} does not increase within {what} (previous "
                    f"{previous[-1][0]}){several_hint}"
                )
            if read.labels.setdefault(key, label) != label:
                by_label = "label,time" if by else "label"
                raise DatasetError(
                    f"{where}: {what} changes label from {read.labels[key]!r} to {label!r}: a "
                    "recording is one reach, to one target; a session of several trials needs a "
                    "column that says which trial each row is (--columns trajectory=NAME), or "
                    f"--trials-by {by_label} where a new trial starts wherever the label changes"
                )
            if with_subject:
                read.first_seen.setdefault(subject, origin)
                if read.subjects.setdefault(key, subject) != subject:
                    raise DatasetError(
                        f"{where}: {what} changes subject from {read.subjects[key]!r} to {subject!r}"
                    )
            previous.append((t, *xyz))
    if by_row and counted is not None and not chosen and frame != counted[0]:
        raise DatasetError(
            f"{path} line {counted[1]} says it holds {counted[0]} frames (NO_OF_FRAMES), and it "
            f"has {frame} rows: with no t column each row is read as the next frame, so the "
            "rows after a missing one would be read a frame early; export the take with its "
            "Frame or Time column"
        )
    if chosen and read.where_kept == kept_before:
        values = "; ".join(
            f"{raw[i].strip()!r} holds {', '.join(repr(v) for v in held[i]) or 'nothing'}"
            for i, _ in chosen
        )
        said = " and ".join(f"{raw[i].strip()} is {v}" for i, v in chosen)
        raise DatasetError(f"{path}: no row where {said} (--where); {values}")
    return delimiter, with_subject, whole and not by and not timed, stated


def _person_trajectory(
    read: _Read, base: tuple[Path, str | None], subject: str | None, t: float
) -> tuple[Path, str | None]:
    """The recording a row of trajectory ``base`` by ``subject`` belongs to: ``base``, or, where
    that id is another person's trial, this person's trial of that id, ``(file, 'ID, subject
    S')``: a file of several people often numbers each person's trials from 1.  Only a row
    right after a row of the same id by another person whose ``t`` goes on from it is that
    trial's, whose person then changes mid-trial (refused by the caller)."""
    last, read.last = read.last, (base, subject, t)
    path, traj = base
    if subject is None or traj is None:
        return base
    if (base, subject) in read.person:
        return read.person[(base, subject)]
    if base not in read.owner:
        read.owner[base] = subject
        read.person[(base, subject)] = base
        return base
    if last is not None and last[0] == base and last[1] != subject and t > last[2]:
        return base
    alias = (path, f"{traj}, subject {subject}")
    read.person[(base, subject)] = alias
    read.reused.setdefault(path, []).append(traj)
    return alias


TRIALS_BY = ("label", "time")
REST_KEPT_S = 0.5  # s of the rest rows before a trial that it keeps (--rest-label)


def _trials_by(text: str | None) -> frozenset[str]:
    """``--trials-by``'s words (``label``, ``time``, or both, comma-separated) as a set."""
    if text is None:
        return frozenset()
    words = [w.strip() for w in text.split(",")]
    bad = [w for w in words if w not in TRIALS_BY]
    if bad or not words:
        raise DatasetError(
            f"--trials-by takes label, time or label,time (a new trial where the label changes, "
            f"or where t starts again), got {text!r}"
        )
    return frozenset(words)


def _trial_key(
    read: _Read,
    base: tuple[Path, str | None],
    label: str,
    t: float,
    by: frozenset[str],
    line: int,
) -> tuple[Path, str | None]:
    """The recording a row of ``base`` (a file, or a trajectory of it) belongs to: ``base``
    itself without ``--trials-by``, else its trial so far, or a new one from ``line`` where
    the label changes (``label``), ``t`` does not increase (``time``), or a rest row came
    between (``label``).  A new trial is named after its first line, and begins with the rest
    rows of the last :data:`REST_KEPT_S` before it (those since ``t`` last started again).
    """
    if not by:
        return base
    now = read.trial.get(base)
    between = read.between.pop(base, [])
    ended = bool(between)
    if now is not None:
        key, last_label, last_t = now
        if not (
            ("label" in by and (label != last_label or ended)) or ("time" in by and t <= last_t)
        ):
            read.trial[base] = (key, last_label, t)
            return key
    path, traj = base
    name = f"trial from line {line}" if traj is None else f"{traj}, trial from line {line}"
    key = (path, name)
    read.trial[base] = (key, label, t)
    lead = 0
    while lead < len(between) and t - REST_KEPT_S <= between[-1 - lead][0] < (
        t if not lead else between[-lead][0]
    ):
        lead += 1
    if lead:
        read.samples[key] = between[len(between) - lead :]
        read.rest_kept += lead
    return key


def _trials_note(read: _Read, paths: list[Path], by: frozenset[str]) -> str:
    """What ``--trials-by`` read: how many trials from how many files, and the rows
    ``--rest-label`` marks: how many each trial kept as its start, and how many were left out."""
    why = " or ".join(
        {"label": "the label changes", "time": "t starts again"}[w] for w in TRIALS_BY if w in by
    )
    files = f"{paths[0].name}" if len(paths) == 1 else f"the {len(paths)} files"
    note = f"{files}: read as {len(read.samples)} trials, a new one where {why} (--trials-by)"
    if read.rest_rows:
        rows = sum(read.rest_rows.values())
        labels = ", ".join(repr(label) for label in sorted(read.rest_rows))
        note += (
            f"; of the {rows} rows labelled {labels} between them (--rest-label), "
            f"{read.rest_kept} were kept as the rest that begins each trial (up to "
            f"{REST_KEPT_S:g} s before it) and {rows - read.rest_kept} left out"
        )
    return note


class Stated(NamedTuple):
    """What an export's own lines before its header say: its frame rate and length unit,
    each with the line (1-based) that says it (``None`` where they say nothing)."""

    rate_hz: float | None = None
    rate_line: int = 0
    unit: str | None = None  # m, cm or mm
    unit_word: str = ""  # as the file writes it: 'Millimeters'
    unit_line: int = 0


# Keys an export writes its rate under, in the order they are taken (OptiTrack Motive's first
# line: ...,Capture Frame Rate,120.000000,Export Frame Rate,120.000000,...; Qualisys TSV: FREQUENCY)
RATE_KEYS = (  # TRC (OpenSim, Motion Analysis): DataRate on its second line, its value below
    "export frame rate", "frame rate", "frequency", "sample rate", "sampling rate", "datarate"
)  # fmt: skip
# Motive's capture rate: where it differs from the export rate, frame numbers might count either
CAPTURE_RATE_KEY = "capture frame rate"
UNIT_KEYS = ("length units", "length unit", "units")  # Motive's first line: ...,Length Units,Meters
LENGTH_WORDS = {
    **{w: "m" for w in ("m", "meter", "meters", "metre", "metres")},
    **{w: "cm" for w in ("cm", "centimeter", "centimeters", "centimetre", "centimetres")},
    **{w: "mm" for w in ("mm", "millimeter", "millimeters", "millimetre", "millimetres")},
    **{w: "in" for w in ("in", "inch", "inches")},
}
# A Vicon Nexus export: a section's name on a line of its own, then its rate on the next
VICON_SECTIONS = ("trajectories", "model outputs", "devices", "joints", "segments")


LABEL_LATER = "\x00later"  # a cut session's label until the trial list names its trials


def _cut_names(cut_at: str) -> tuple[str, str | None]:
    """``--cut-at``'s START and STOP (None where only START is given): event names."""
    names = [n.strip() for n in cut_at.split(",")]
    if len(names) not in (1, 2) or not all(names):
        raise DatasetError(f"--cut-at takes START or START,STOP (event names), got {cut_at!r}")
    return names[0], names[1] if len(names) == 2 else None


def _cut_at_events(
    read: _Read,
    path: Path,
    names: tuple[str, str | None],
    at_frames: bool,
    t_scale: float,
    trials: tuple[TrialList, str] | None,
) -> str:
    """Cut the recording ``path`` was read as (one session, no trajectory column) into the
    trials its events mark, in ``read``; a note of what was cut.

    The events are the lines before its header (a Qualisys TSV's ``EVENT``, its name, frame
    and time), by name whatever the case.  Where ``t`` counts frames (``at_frames``), an event
    is at its frame, else at its time in s (``t`` read in units of ``t_scale`` s): QTM numbers
    both as its Frame and Time columns do.  ``START`` alone: a trial from each START to the
    next (the last to the session's end); ``START,STOP``: from each START to the first STOP
    after it (its last sample the last at or before the STOP), a START whose STOP does not
    come before the next START refused.  The rows outside every trial and the events outside
    the rows are left out and counted.  The trials are numbered from 1: with a trial list
    (``trials``, the list and this file's name as it writes it), the list's row of each
    number gives its label, and its subject where the file does not say who."""
    start, stop = names
    keys = [k for k in read.samples if k[0] == path]
    if keys != [(path, None)]:
        raise DatasetError(
            f"{path}: --cut-at cuts a file that is one session, and this one has a trajectory "
            "column: its rows are several recordings already"
        )
    lines = read.event_lines.get(path, [])
    if not lines:
        raise DatasetError(
            f"{path}: --cut-at cuts at the events its lines before the header list (a Qualisys "
            "TSV's EVENT lines), and it lists none before its header line: is --header-line the "
            "column header's (the line after them)?"
        )
    if read.clock and not at_frames:
        raise DatasetError(
            f"{path}: t is read as clock times, and its events' times count s from the take's "
            "start: give t as the Frame or Time column (--columns t=Frame)"
        )
    key = (path, None)
    rows = read.samples.pop(key)
    label = read.labels.pop(key)
    subject = read.subjects.pop(key, None)
    t = [row[0] for row in rows]
    kind = "frame" if at_frames else "time"
    outside = 0

    def at(name: str) -> list[tuple[float, int]]:
        """The instants (in t's units) and lines of the events called ``name`` within the rows."""
        nonlocal outside
        found = []
        for event, frame, at_s, line in lines:
            if event.strip().lower() != name.lower():
                continue
            text = frame if at_frames else at_s
            try:
                instant = float(text) if at_frames else float(text) / t_scale
            except ValueError:
                raise DatasetError(
                    f"{path} line {line}: the event {event!r} has no {kind} (got {text!r}); an "
                    "EVENT line is its name, frame and time"
                ) from None
            if t[0] - 1e-9 <= instant <= t[-1] + 1e-9:
                found.append((instant, line))
            else:
                outside += 1
        if not found:
            listed = ", ".join(f"{n} ({c})" for n, c in read.events[path].items())
            where = "lies outside its rows" if outside else "is listed"
            raise DatasetError(
                f"{path}: no event {name!r} (--cut-at) {where}; its events: {listed}"
            )
        return sorted(found)

    starts = at(start)
    stops = at(stop) if stop is not None else []
    spans = []
    for k, (a, line) in enumerate(starts):
        nxt = starts[k + 1][0] if k + 1 < len(starts) else math.inf
        if stop is None:  # to the next START's sample (not its own), or to the end
            spans.append((a, nxt, False))
            continue
        after = [b for b, _ in stops if a < b <= nxt]
        if not after:
            raise DatasetError(
                f"{path} line {line}: the {start!r} event has no {stop!r} after it before the "
                f"next {start!r}: is a {stop!r} missing, or are they the other way round?"
            )
        spans.append((a, after[0], True))  # the STOP's sample is the trial's last
    kept = 0
    listed, listed_file = trials if trials is not None else (None, "")
    for number, (a, b, with_end) in enumerate(spans, 1):
        first = bisect.bisect_left(t, a - 1e-9)
        end = bisect.bisect_right(t, b + 1e-9) if with_end else bisect.bisect_left(t, b - 1e-9)
        trial_key = (path, f"trial {number}")
        read.samples[trial_key] = rows[first:end]
        kept += end - first
        if listed is None:
            read.labels[trial_key] = label
            if subject is not None:
                read.subjects[trial_key] = subject
            continue
        where = f"{path}: trial {number} (its {start!r} event at line {starts[number - 1][1]})"
        trial = listed.trial(listed_file, subject, str(number), where)
        read.labels[trial_key] = trial.label
        if listed.gives_subject(subject is not None):
            read.first_seen.setdefault(trial.subject, trial.at)
            read.subjects[trial_key] = trial.subject
        elif subject is not None:
            read.subjects[trial_key] = subject
    how = f"{start!r} to {stop!r}" if stop is not None else f"each {start!r} to the next"
    note = (
        f"cut {path.name} into {len(spans)} trial{'s' * (len(spans) != 1)} at its events "
        f"({how}, at their {kind}s)"
    )
    if len(rows) > kept:
        note += f"; left out {len(rows) - kept} rows outside every trial"
    if outside:
        note += f"; left out {outside} event{'s' * (outside != 1)} outside its rows"
    return note


def _fields(line: str) -> list[str]:
    """A line's fields, split as :func:`_line_delimiter` says, stripped."""
    return [f.strip() for f in next(csv.reader([line], delimiter=_line_delimiter(line)), [])]


def _stated(before: list[str]) -> Stated:
    """The frame rate and length unit an export's own lines (``before``, the lines before its
    header) give, where they give them in a way known here: OptiTrack Motive's first line of
    key, value pairs (``Export Frame Rate``, ``Length Units``), Qualisys' ``FREQUENCY``,
    Vicon Nexus' rate on the line after its section's name (``Trajectories`` then ``100``),
    and a TRC file's line of keys over a line of their values (``DataRate``, ``Units``).  Of
    Vicon's sections, the one the header is in, the last before it, gives the rate: a
    ``Devices`` section before ``Trajectories`` gives its analog rate (1000 Hz) first.

    A Motive export whose capture and export rates differ gives no rate: its frame numbers
    might count either."""
    rates: dict[str, tuple[float, int]] = {}  # key -> (rate, line)
    unit = Stated()
    previous: list[str] = []
    above: list[str] = []  # the line before's fields, as keys over this line's values

    def take(key: str, value: str, number: int) -> None:
        nonlocal unit
        key = key.lower().rstrip(":")
        if (key in RATE_KEYS or key == CAPTURE_RATE_KEY) and _positive(value):
            rates.setdefault(key, (float(value), number))
        elif key in UNIT_KEYS and value.lower() in LENGTH_WORDS and unit.unit is None:
            unit = Stated(unit=LENGTH_WORDS[value.lower()], unit_word=value, unit_line=number)

    for number, line in enumerate(before, start=1):
        fields = _fields(line)
        filled = [f for f in fields if f]
        if (
            len(filled) == 1
            and [f.lower() for f in previous] in [[s] for s in VICON_SECTIONS]
            and _positive(filled[0])
        ):
            rates["vicon"] = (float(filled[0]), number)  # the header's section: the last one
        for key, value in [*zip(fields, fields[1:]), *zip(above, fields)]:
            take(key, value, number)
        previous, above = filled, fields
    capture, export = rates.get(CAPTURE_RATE_KEY), rates.get("export frame rate")
    if capture and export and not math.isclose(capture[0], export[0], rel_tol=1e-6):
        rates = {}
    found = next(
        (rates[k] for k in (*RATE_KEYS, CAPTURE_RATE_KEY, "vicon") if k in rates), (None, 0)
    )
    return unit._replace(rate_hz=found[0], rate_line=found[1])


def _positive(text: str) -> bool:
    try:
        value = float(text)
    except ValueError:
        return False
    return value > 0 and math.isfinite(value)


def _check_stated(stated: Stated, where: str, units: tuple[str, str, float | None]) -> None:
    """Refuse a file whose own lines give another length unit than it would be read in, or
    another frame rate than ``--frame-rate``: either would scale every reach wrongly."""
    _, unit, frame_hz = units
    if stated.unit is not None and stated.unit != unit:
        raise DatasetError(
            f"{where} line {stated.unit_line}: the export gives its lengths in "
            f"{stated.unit_word!r}, but they would be read in {unit}: give --unit {stated.unit}"
        )
    if (
        stated.rate_hz is not None
        and frame_hz is not None
        and not math.isclose(stated.rate_hz, frame_hz, rel_tol=1e-6)
    ):
        raise DatasetError(
            f"{where} line {stated.rate_line}: the export gives its frame rate as "
            f"{stated.rate_hz:g} Hz, but --frame-rate says {frame_hz:g}: leave out --frame-rate "
            "to read the file's, or give the file's"
        )


HINT_LINES = 50  # lines searched for the header where the one given is not it


def _header_hint(
    path: Path, header_line: int, columns: dict[str, str] | None, named: set[str] | dict[str, str]
) -> str:
    """Where line ``header_line`` is not a header the import can read: the first line among
    the file's first :data:`HINT_LINES` that names every column needed, as a hint to give it
    with ``--header-line`` ("" where none does)."""
    wanted = [
        (columns or {}).get(name, name).strip().lower() for name in NEEDED if name not in named
    ]
    wanted = [w for w in wanted if not POSITION.fullmatch(w)]
    if not wanted:
        return ""
    after_names = False  # the line before was Qualisys' MARKER_NAMES
    with path.open(newline="", encoding=text_encoding(path)) as fh:
        for number, line in enumerate(fh, start=1):
            if number > HINT_LINES:
                break
            fields = [f.lower() for f in _fields(line)]
            if after_names and fields and _is_number(fields[0], False):
                return (
                    f". Line {number - 1} is a Qualisys TSV's MARKER_NAMES, and its rows follow "
                    "with no names of their own (exported without the column header): export "
                    "the take from QTM with the column header, or as C3D (import-c3d); rows "
                    f"that hold their frame or time read by position: --no-header --header-line "
                    f"{number} --columns t=#1,x=#3,y=#4,z=#5"
                )
            after_names = bool(fields) and fields[0] == "marker_names"
            fields += [b[0] for f in fields if (b := _unit_suffix(f))]  # t of 't [s]'
            if _aligned(line):
                fields += [f.lower() for f in line.split()]
            if number != header_line and all(w in fields for w in wanted):
                return (
                    f". Line {number} names {','.join(wanted)}: is it the header? "
                    f"Give --header-line {number}"
                )
    return ""


UNIT_WORDS = {**{u: ("t", u) for u in TIME_UNITS}, **{u: ("xyz", u) for u in LENGTH_UNITS}}
UNIT_WORDS.update(
    {"sec": ("t", "s"), "seconds": ("t", "s"), "frame": ("t", "frame"), "frames": ("t", "frame")}
)
UNIT_WORDS.update({w: ("xyz", u) for w, u in LENGTH_WORDS.items() if u == "in"})


def _units_row(
    field: dict[str, str],
    where: str,
    units: tuple[str, str, float | None],
    comma: bool,
    row: str = "this row",
) -> bool:
    """Whether ``field`` (a row right after the header) says the units of the columns, as a
    motion-capture export's second header row does (``,,mm,mm,mm``): no ``t, x, y, z`` field
    of it a number, and every one given a unit.  The units it gives must be those the file is
    read in (``t_unit``, ``unit``, frames with a frame rate), or the import is refused: a file
    in mm read as metres is a workcell 1000 times too large."""
    given = {
        name: field[name].strip("()[] ").lower() for name in ("t", "x", "y", "z") if field.get(name)
    }
    if not given or any(_is_number(v, comma) for v in given.values()):
        return False
    if any(
        word not in UNIT_WORDS or UNIT_WORDS[word][0] != ("t" if name == "t" else "xyz")
        for name, word in given.items()
    ):
        return False
    t_unit, unit, frame_hz = units
    for name, word in given.items():
        wanted = ("frame" if frame_hz is not None else t_unit) if name == "t" else unit
        said = UNIT_WORDS[word][1]
        if said != wanted:
            option = {
                "frame": "--frame-rate HZ",
                "s": "--t-unit s",
                "ms": "--t-unit ms",
                "us": "--t-unit us",
                "ns": "--t-unit ns",
            }.get(said, f"--unit {said}")
            if wanted == "frame":  # a time, read as frame numbers
                option += " and leave out --frame-rate"
            reading = "frame numbers" if wanted == "frame" else wanted
            raise DatasetError(
                f"{where}: {row} gives {name} in {field[name]!r}, but it would be read in "
                f"{reading}: give {option}"
            )
    return True


def _is_number(text: str, comma: bool) -> bool:
    """Whether ``text`` reads as a number, as :func:`_number` reads them."""
    try:
        _number(text, "", "", allow_missing=False, decimal_comma=comma)
    except DatasetError:
        return False
    return True


def _frame_like(samples: dict[str, list[tuple[float, float, float, float]]]) -> str:
    """Where every ``t`` of the file is a whole number and they step by 1 at the median, as a
    motion-capture export's frame numbers do, what they run over ("" otherwise, and for
    trajectories of fewer than :data:`FRAME_LIKE_SAMPLES` samples at the median: a few
    samples a second apart are a hand-written example, not frames)."""
    t = [np.array([row[0] for row in rows]) for rows in samples.values()]
    if not t or np.median([len(x) for x in t]) < FRAME_LIKE_SAMPLES:
        return ""
    steps = np.concatenate([np.diff(x) for x in t])
    whole = all(bool(np.all(x == np.round(x))) for x in t)
    if not whole or float(np.median(steps)) != 1.0:
        return ""
    return f"{min(x[0] for x in t):g} to {max(x[-1] for x in t):g}"


DELIMITERS = {",": "commas", "\t": "tabs", ";": "semicolons"}
# the first line Excel reads a file's separator from (and some loggers write for it): sep=;
SEP_LINE = re.compile(r"sep=(.)", re.IGNORECASE)


def _to_header(fh, header_line: int) -> tuple[int, list[str], str | None]:
    """Read ``fh`` up to its header: the header's line, the lines before it, and the separator
    an Excel ``sep=X`` first line names (None where there is none).  Such a line is no header:
    with ``header_line`` 1, the header is the line after it."""
    start = fh.tell()
    sep = SEP_LINE.fullmatch(fh.readline().rstrip("\r\n"))
    fh.seek(start)
    if sep and header_line == 1:
        header_line = 2
    before = [fh.readline() for _ in range(header_line - 1)]
    return header_line, before, sep.group(1) if sep else None


def _delimiter(fh) -> str:
    """What separates the fields: a comma, or where the header has none a tab, else a semicolon,
    else spaces (a text file of aligned columns: MATLAB's ``writetable`` with spaces, a
    tracker's own text export) where the header has words they part.

    Reads the header line and rewinds ``fh``.
    """
    start = fh.tell()
    header = fh.readline()
    fh.seek(start)
    return " " if _aligned(header) else _line_delimiter(header)


def _aligned(line: str) -> bool:
    """Whether ``line`` parts its words by spaces alone (no comma, tab or semicolon)."""
    return not any(d in line for d in DELIMITERS) and len(line.split()) > 1


def _reader(fh, delimiter: str):
    """The rows of ``fh``, split at ``delimiter``: at each run of spaces where it is one
    (aligned columns, indented or not)."""
    if delimiter == " ":
        return csv.reader((line.strip() for line in fh), delimiter=" ", skipinitialspace=True)
    return csv.reader(fh, delimiter=delimiter)


def _line_delimiter(line: str) -> str:
    """A comma, or where ``line`` has none a tab, else a semicolon (else a comma)."""
    return next((d for d in DELIMITERS if d in line), ",")


def _delimiter_notes(files: dict[str, list[Path]], count: int) -> list[str]:
    """A note for each separator but commas: the file's name, or how many of the files."""
    notes = []
    for found, these in files.items():
        if found == ",":
            continue
        decimal = ", and a decimal comma in a number read as a point" if found == ";" else ""
        where = f"{these[0].name}: " if count == 1 else f"{len(these)} of the {count} files: "
        named = DELIMITERS.get(found, "spaces" if found == " " else repr(found))
        notes.append(f"{where}fields separated by {named}{decimal}")
    return notes


def _columns(
    header: list[str] | None,
    where: str,
    mapping: dict[str, str] | None = None,
    named: set[str] = frozenset(),
    chosen: set[int] = frozenset(),
    listed: set[str] = frozenset(),
    optional: set[str] = frozenset(),
) -> list[str | None]:
    """This format's name of each of the header's columns (``None``: ignored), checked.

    Without ``mapping``: t, x, y, z, label, optionally ``trajectory`` (without it the
    file is one recording) and ``subject``, nothing else.  With it (this format's name ->
    the file's), the file's names it gives stand for this format's, and columns it does
    not name are ignored.  ``named`` are the fields the file's name gives
    (``--name-pattern``): not needed as columns, and refused as columns too.  ``chosen``
    are the positions of the columns ``--where`` reads: ignored, not refused, where they are
    not this format's.  ``listed`` are those a trial list gives (``--trial-list``: the label),
    not needed and refused as ``named`` are.  ``optional`` are not needed either, and read
    where the file has them (``t``, where each row is a frame at a known rate).
    """
    expected = (
        f"{','.join(NEEDED)} (and trajectory where a file holds more than one recording, and "
        f"optionally {','.join(OPTIONAL_COLUMNS)}), in any order"
    )
    if header is None:
        raise DatasetError(f"{where}: no header; the columns must be {expected}")
    columns = [h.strip().lower() for h in header]
    if len(columns) == 1:
        raise DatasetError(
            f"{where}: the header is one field, {header[0]!r}: the columns must be separated "
            f"by commas, tabs, semicolons or spaces, or by what a first line sep=X names "
            f"({expected})"
        )
    if mapping is not None:
        found = _mapped(columns, where, mapping, set(named) | set(listed) | set(optional))
    else:
        ours = [c if i not in chosen or c in HEADER + OPTIONAL_COLUMNS else "" for i, c in
                enumerate(columns)]  # fmt: skip
        found = _unmapped(ours, where, set(named) | set(listed) | set(optional), expected)
    if twice := next((name for name in listed if name in found), None):
        raise DatasetError(
            f"{where}: {twice} is both a column of the file and a column of the trial list "
            "(--trial-list): drop one"
        )
    twice = next((name for name in named if name in found), None)
    if twice is not None:
        raise DatasetError(
            f"{where}: {twice} is both a column of the file and a group of --name-pattern: drop one"
        )
    return found


def _unmapped(columns: list[str], where: str, named: set[str], expected: str) -> list[str | None]:
    ours = HEADER + OPTIONAL_COLUMNS
    suffixed = [_unit_suffix(c) if c not in ours else None for c in columns]
    columns = [s[0] if s is not None and s[0] in ours else c for c, s in zip(columns, suffixed)]
    problems = []
    missing = [c for c in NEEDED if c not in columns and c not in named]
    unknown = [c for c in columns if c and c not in ours]
    repeated = sorted({c for c in columns if c and columns.count(c) > 1})
    if missing:
        problems.append(f"missing {','.join(missing)}")
    if unknown:
        problems.append(f"unknown {','.join(repr(c) for c in unknown)}")
    if repeated:
        problems.append(f"repeated {','.join(repeated)}")
    if problems:
        hint = (
            " (a file with other names or more columns: --columns t=time,x=pos_x,... names "
            "yours, and the others are then ignored; a column saying which sensor or landmark "
            "each row is: --where COLUMN=VALUE keeps the hand's rows)"
            if unknown
            else ""
        )
        raise DatasetError(
            f"{where}: header must name the columns {expected}; {'; '.join(problems)}{hint}"
        )
    return [c or None for c in columns]  # a column without a name: ignored, and noted


def _mapped(
    columns: list[str], where: str, mapping: dict[str, str], from_name: set[str] = frozenset()
) -> list[str | None]:
    ours = HEADER + OPTIONAL_COLUMNS
    wrong = [name for name in mapping if name not in ours]
    if wrong:
        raise DatasetError(
            f"--columns: {wrong[0]!r} is not a column of the format ({','.join(ours)}); give "
            "FORMAT=YOURS, e.g. t=time"
        )
    index: dict[str, int] = {}  # this format's name -> the header's column it is
    bases = [b[0] if (b := _unit_suffix(c)) else None for c in columns]  # 'time' of 'Time (s)'
    for name in ours:
        their = mapping.get(name, name).strip()
        if POSITION.fullmatch(their):
            k = int(their[1:])
            if not 1 <= k <= len(columns):
                raise DatasetError(
                    f"{where}: no column {their} for {name} (--columns {name}={their}); the "
                    f"header has {len(columns)} columns, #1 to #{len(columns)}"
                )
            index[name] = k - 1
            continue
        their = their.lower()
        if columns.count(their) > 1:
            at = [f"#{i + 1}" for i, c in enumerate(columns) if c == their]
            raise DatasetError(
                f"{where}: column {their!r} ({name}) is repeated, as {', '.join(at)}: give the "
                f"one you mean by its position, e.g. --columns {name}={at[0]}"
            )
        if their not in columns and bases.count(their) == 1:  # --columns t=time for 'Time (s)'
            index[name] = bases.index(their)
        elif their in columns:
            index[name] = columns.index(their)
        elif (name in NEEDED and name not in from_name) or name in mapping:
            given = f" (--columns {name}={mapping[name]})" if name in mapping else ""
            raise DatasetError(
                f"{where}: no column {their!r} for {name}{given}; the header has "
                f"{','.join(columns)}"
            )
    if len(set(index.values())) < len(index):
        raise DatasetError("--columns: one column of the file is given for two of the format's")
    out: list[str | None] = [None] * len(columns)
    for name, i in index.items():
        out[i] = name
    return out


POSITION = re.compile(r"#[0-9]+")  # --columns x=#3: the header's third column


def _positions_only(columns: dict[str, str] | None) -> None:
    """``--no-header``'s check: ``--columns`` gives each column it reads by its position."""
    example = "--columns t=#1,x=#2,y=#3,z=#4,label=#5"
    if not columns:
        raise DatasetError(
            f"--no-header: a file without a header names no columns; give each by its position, "
            f"e.g. {example}"
        )
    named = [
        f"{ours}={theirs}" for ours, theirs in columns.items() if not POSITION.fullmatch(theirs)
    ]
    if named:
        raise DatasetError(
            f"--no-header: {', '.join(named)} names a column, and a file without a header has "
            f"none; give it by its position, e.g. {example}"
        )


UNIT_SUFFIX = re.compile(r"(?P<base>.*?\S)\s*[\[(](?P<unit>[^\])]*)[\])]")  # x (mm), t [s]


def _unit_suffix(name: str) -> tuple[str, str] | None:
    """``x (mm)``, ``t [s]``, ``Time (sec)``: a column's name with a unit known here after it, as
    ``(name, unit)`` (lower case); ``None`` where it has none."""
    found = UNIT_SUFFIX.fullmatch(name.strip().lower())
    if found is None or found["unit"].strip() not in UNIT_WORDS:
        return None
    return found["base"], found["unit"].strip()


def where_map(pairs: list[str] | None) -> dict[str, str]:
    """``--where``'s ``COLUMN=VALUE`` pairs (repeatable) as a map, checked."""
    out: dict[str, str] = {}
    for pair in pairs or []:
        column, eq, value = pair.partition("=")
        if not eq or not column.strip() or not value.strip():
            raise DatasetError(f"--where takes COLUMN=VALUE (e.g. sensor=1), got {pair!r}")
        if column.strip().lower() in out:
            raise DatasetError(f"--where gives column {column.strip()!r} twice")
        out[column.strip().lower()] = value.strip()
    return out


def _where_columns(
    header: list[str] | None, where: str, wanted: dict[str, str]
) -> list[tuple[int, str]]:
    """The position of each column ``--where`` names in ``header`` (by name, whatever the case,
    or as ``#k``), with the value it keeps."""
    if not wanted or header is None:
        return []
    names = [h.strip().lower() for h in header]
    out = []
    for column, value in wanted.items():
        if POSITION.fullmatch(column) and 1 <= int(column[1:]) <= len(names):
            out.append((int(column[1:]) - 1, value))
            continue
        at = [i for i, n in enumerate(names) if n == column]
        if not at:
            raise DatasetError(
                f"{where}: no column {column!r} (--where {column}={value}); the header has "
                f"{','.join(h.strip() for h in header)}"
            )
        if len(at) > 1:
            raise DatasetError(
                f"{where}: column {column!r} (--where) is repeated, as "
                f"{', '.join(f'#{i + 1}' for i in at)}: give the one you mean by its position"
            )
        out.append((at[0], value))
    return out


def _same(text: str, value: str) -> bool:
    """Whether a field holds ``--where``'s value: the same text whatever the case, or the same
    number (``1`` and ``1.0``)."""
    text = text.strip()
    if text.casefold() == value.casefold():
        return True
    try:
        return float(text) == float(value)
    except ValueError:
        return False


def ignored_columns(
    path: str | Path | list[str | Path],
    mapping: dict[str, str],
    name_pattern: str | None = None,
    header_line: int = 1,
    keep: dict[str, str] | None = None,
    listed: bool = False,
    no_header: bool = False,
) -> list[str]:
    """The headers' columns that ``read_csv(..., columns=mapping)`` ignores, as the files name
    them (each once, in the order first met); a column without a name by its position, ``#1``.
    Those ``keep`` reads (``--where``) are not among them; with ``listed``, a trial list gives
    the label (``--trial-list``)."""
    pattern = _name_pattern(name_pattern)
    ignored: list[str] = []
    for file in csv_files(path):
        with file.open(newline="", encoding=text_encoding(file)) as fh:
            line, _, sep = _to_header(fh, header_line)
            header = next(_reader(fh, sep or _delimiter(fh)), None)
        if no_header and header is not None:  # (its first row: columns by position)
            header = [f"#{k + 1}" for k in range(len(header))]
        named = set(_from_name(pattern, file)) if pattern is not None else set()
        columns = _columns(  # (t optional: read_csv has said whether the file needs one)
            header,
            f"{file} line {line}",
            mapping,
            named,
            listed={"label"} if listed else set(),
            optional={"t"},
        )
        chosen = {i for i, _ in _where_columns(header, f"{file} line {line}", keep or {})}
        ignored += [
            h.strip() or f"#{i + 1}"
            for i, (h, name) in enumerate(zip(header or [], columns))
            if name is None and i not in chosen
        ]
    return list(dict.fromkeys(ignored))


NAMED_ID = re.compile(r"([^0-9]*)([0-9]+)([^0-9]*)")  # text around one number: P01, sub-3, 12b
WHOLE = re.compile(r"([0-9]+)\.0*")  # 3.0: an integer id as a table with gaps writes it
SIGNED = re.compile(r"[+-][0-9.]+|[0-9]*\.[0-9]*")  # -1, +2, 2.5: numbers, not names of one


def _subject_ids(first_seen: dict[str, str], notes: list[str] | None) -> dict[str, int]:
    """Person id of each subject text (``first_seen``: text -> where it first appears).

    Integers are kept as written (``3.0`` too, as 3).  Names are read as the
    number they carry where every name has the same text around one number
    and no two names give one number, so that another file of the same
    people, named the same way, gets the same ids; anything else is refused,
    naming the line.
    """
    shapes: dict[tuple[str, str], str] = {}  # (before, after) -> the first text of that shape
    ids: dict[str, int] = {}
    for text, where in first_seen.items():
        if whole := WHOLE.fullmatch(text):
            shapes.setdefault(("", ""), text)
            ids[text] = int(whole[1])
            continue
        if SIGNED.fullmatch(text):
            raise DatasetError(
                f"{where}: subject {text!r} is not a person id (a non-negative integer: 0, 1, 2, ...)"
            )
        match = NAMED_ID.fullmatch(text)
        if match is None:
            many = re.search(r"[0-9]", text) is not None
            raise DatasetError(
                f"{where}: subject {text!r} is not a person id: a non-negative integer (0, 1, 2, "
                f"...) or a name with {'only ' if many else ''}one number in it (P01, S3), read as "
                "that number"
            )
        shapes.setdefault((match[1], match[3]), text)
        ids[text] = int(match[2])
    if len(shapes) > 1:
        one, other = list(shapes.values())[:2]
        raise DatasetError(
            f"{first_seen[other]}: subject {other!r} is not named like {one!r} "
            f"({first_seen[one]}): person ids are read from names only where every name has the "
            "same text around its number; give each person an integer id (0, 1, 2, ...)"
        )
    by_id: dict[int, str] = {}
    for text, person in ids.items():
        if by_id.setdefault(person, text) != text:
            raise DatasetError(
                f"{first_seen[text]}: subjects {by_id[person]!r} ({first_seen[by_id[person]]}) and "
                f"{text!r} both read as person {person}; give each person an integer id (0, 1, 2, ...)"
            )
    named = [text for text in ids if not text.isdigit()]
    if named and notes is not None:
        how = (
            "subject ids written as decimals read as integers"
            if all(WHOLE.fullmatch(text) for text in ids)
            else "subject names read as person ids, the number in each name"
        )
        shown = sorted(ids, key=ids.get)
        pairs = [f"{t} -> {ids[t]}" for t in (shown if len(shown) <= 6 else shown[:3] + shown[-2:])]
        if len(shown) > 6:
            pairs.insert(3, "...")
        notes.append(
            f"{how}: {', '.join(pairs)} "
            "(name a test file's people the same way and their ids agree)"
        )
    return ids


INTEGER = re.compile(r"-?[0-9]+(\.0*)?")  # 3, -1, and 3.0 as a table with gaps writes it


def _label_number(label: str) -> int | None:
    """The integer a label writes (``3``, ``-1``, also ``3.0``), or None for a name."""
    return int(label.split(".")[0]) if INTEGER.fullmatch(label) else None


def _classes(
    labels: list[str],
    class_names: list[str] | None,
    path: Path | str,
    first_label: int = 0,
    notes: list[str] | None = None,
) -> tuple[list[str], dict[str, int]]:
    numbers = {lab: _label_number(lab) for lab in labels}
    if all(n is not None for n in numbers.values()):
        decimals = sorted({lab for lab in labels if "." in lab}, key=numbers.get)
        if decimals and notes is not None:
            notes.append(
                f"labels written as decimals ({', '.join(decimals[:3])}"
                f"{', ...' if len(decimals) > 3 else ''}) read as the integers they are"
            )
        ids = sorted(set(numbers.values()))
        if ids[0] < first_label:
            counted = "" if first_label == 0 else f" (counted from --first-label {first_label})"
            raise DatasetError(
                f"{path}: integer labels must be >= {first_label}{counted}, got {ids[0]}"
            )
        names = class_names or [str(i + first_label) for i in range(ids[-1] - first_label + 1)]
        if ids[-1] - first_label >= len(names):
            raise DatasetError(
                f"{path}: label {ids[-1]} needs at least {ids[-1] - first_label + 1} class names, "
                f"got {len(names)}"
            )
        return list(names), {lab: numbers[lab] - first_label for lab in labels}
    if first_label != 0:
        name = next(lab for lab in labels if numbers[lab] is None)
        raise DatasetError(
            f"{path}: --first-label counts integer labels, but label {name!r} is a name "
            "(names need no count: leave --first-label out)"
        )
    names = class_names or sorted(set(labels))
    unknown = sorted(set(labels) - set(names))
    if unknown:
        raise DatasetError(f"{path}: label {unknown[0]!r} is not among the class names {names}")
    return list(names), {name: i for i, name in enumerate(names)}


def seen_span(xyz: np.ndarray, what: str, of: str = "frames") -> slice:
    """The samples of ``xyz`` from the first the hand is seen in to the last (those before and
    after are no part of the reach: a motion-capture take or stream begins and ends as it
    will); refused, naming ``what``, where it is seen in fewer than 2 of them."""
    seen = np.flatnonzero(np.all(np.isfinite(xyz), axis=1))
    if len(seen) < 2:
        raise DatasetError(f"{what} is seen in {len(seen)} of {len(xyz)} {of}; a reach needs 2")
    return slice(int(seen[0]), int(seen[-1]) + 1)


def zeros_as_missing(positions: np.ndarray) -> tuple[np.ndarray, int]:
    """``positions`` (n, 3) in m with each run of samples at exactly (0, 0, 0) missing (NaN)
    where the hand was far from there at the valid samples just before and after the run
    (those of them there are): over :data:`ZERO_JUMP_M`, and over :data:`JUMP_STEPS` times the
    largest step between the recording's other samples, a jump no hand makes.  Returns them,
    and how many samples that made missing.

    Exports write a marker they did not see as zeros as often as empty: a reach would then
    jump to the frame's origin and back, and every figure read from it would be wrong.  A
    recording of displacements, whose first sample is (0, 0, 0) and whose next is a step
    away, keeps it; so does a recording of under 3 samples (no step to tell a jump by)."""
    zero = np.all(positions == 0.0, axis=1)
    if not zero.any():
        return positions, 0
    valid = np.all(np.isfinite(positions), axis=1) & ~zero
    steps = np.linalg.norm(np.diff(positions[valid], axis=0), axis=1)
    if not len(steps):  # under 2 other samples: nothing to tell a jump by
        return positions, 0
    jump = max(ZERO_JUMP_M, JUMP_STEPS * float(steps.max()))
    far = np.linalg.norm(np.where(valid[:, None], positions, 0.0), axis=1) > jump
    out = positions.copy()
    made = 0
    starts = np.flatnonzero(zero & ~np.r_[False, zero[:-1]])
    for a in starts:
        b = a
        while b < len(zero) and zero[b]:
            b += 1
        beside = (
            np.flatnonzero(valid[:a])[-1:].tolist() + (b + np.flatnonzero(valid[b:]))[:1].tolist()
        )
        if beside and all(far[i] for i in beside):
            out[a:b] = np.nan
            made += int(b - a)
    return out, made


SPIKE_M = 0.02  # m: a sample this far off its neighbours' path, and ...
SPIKE_ACCEL = 150.0  # m/s^2 (15 g): ... that would take a hand this to leave it and come back
SPIKE_RUN = 2  # samples: the longest run of them read as one spike
SPIKE_WINDOW = 12  # samples: the most looked at together (spikes a few samples apart)


def spikes_as_missing(times: np.ndarray, positions: np.ndarray) -> tuple[np.ndarray, int]:
    """``positions`` (n, 3) in m at ``times`` (s) with each spike missing (NaN), and how many
    samples that made missing.

    A spike is a run of up to :data:`SPIKE_RUN` samples that lie over :data:`SPIKE_M` off the
    straight path between the valid samples before and after it, so far for so short a time
    that going there and back would take an acceleration over :data:`SPIKE_ACCEL` (``16 d /
    T**2`` for a distance ``d`` there and back in ``T``): no hand does that, a marker that
    jumped to another (a swap) or a ghost marker does.  A smooth path of acceleration ``a``
    lies ``a T**2 / 8`` off that line, so it reads as ``2 a``: a reach at 75 m/s^2, far beyond
    a person's, is kept.  The runs looked at are those of samples over :data:`SPIKE_M` from
    the median of the 5 valid samples around them (axis by axis), and a sample either side
    (a spike along the hand's way moves less from that median): a median a run of two cannot
    move, so that a spike's neighbours, which lie off the line through it, are not taken for
    one.  Of the runs there, the one farthest off its line goes first, and the rest are looked
    at again without it.  The first and last samples, with no neighbour on one side, are kept;
    a longer run (the hand itself, or a marker swapped for longer) is kept."""
    valid = np.flatnonzero(np.all(np.isfinite(positions), axis=1))
    n = len(valid)
    if n < 3:
        return positions, 0
    where, t = positions[valid], times[valid]
    padded = np.concatenate([where[:1].repeat(2, 0), where, where[-1:].repeat(2, 0)])
    around = np.median(np.lib.stride_tricks.sliding_window_view(padded, 5, axis=0), axis=-1)
    far = np.linalg.norm(where - around, axis=1) > SPIKE_M
    near = far.copy()  # and a sample either side
    near[1:] |= far[:-1]
    near[:-1] |= far[1:]
    near[[0, -1]] = False
    gone = np.zeros(n, dtype=bool)
    i = 1
    while i < n - 1:
        j = i
        while j < n - 1 and near[j]:
            j += 1
        edges = np.flatnonzero(np.diff(np.r_[0, far[i:j], 0]))  # where runs of far ones begin, end
        longest = int(np.max(edges[1::2] - edges[::2])) if j > i else 0
        if j > i and longest <= SPIKE_RUN + 2 and j - i <= SPIKE_WINDOW:
            _spikes_in(where, t, i, j, gone)  # (a longer run is the hand's own motion)
        i = j + 1
    out = positions.copy()
    out[valid[gone]] = np.nan
    return out, int(gone.sum())


def _spikes_in(where: np.ndarray, t: np.ndarray, i: int, j: int, gone: np.ndarray) -> None:
    """Mark in ``gone`` the spikes among samples ``i..j-1`` (valid samples at ``t``), worst first:
    each the run of up to :data:`SPIKE_RUN` of them farthest (over :data:`SPIKE_M`) off the line
    between its nearest samples not yet gone, of those that would need over
    :data:`SPIKE_ACCEL` to leave it and come back, until there is none."""
    while True:
        worst, run = SPIKE_M, None
        left = [k for k in range(i - 1, j + 1) if not gone[k]]
        for x in range(1, len(left) - 1):
            for length in range(1, SPIKE_RUN + 1):
                if x + length >= len(left) or left[x + length - 1] >= j:
                    break
                a, b = left[x - 1], left[x + length]
                if t[b] <= t[a]:  # (time stamps repeated: no speed to tell a spike by)
                    continue
                inner = left[x : x + length]
                share = ((t[inner] - t[a]) / (t[b] - t[a]))[:, None]
                path = where[a] + (where[b] - where[a]) * share
                d = float(np.linalg.norm(where[inner] - path, axis=1).min())
                need = 16.0 * d / (t[b] - t[a]) ** 2
                if d > worst and need > SPIKE_ACCEL:
                    worst, run = d, inner
        if run is None:
            return
        gone[run] = True


def spikes_note(made: int, recordings: int, of: str = "recording") -> str:
    """The import's line for the samples :func:`spikes_as_missing` made missing."""
    return (
        f"read {made} sample{'s' if made > 1 else ''} in {recordings} {of}"
        f"{'s' if recordings > 1 else ''} as missing spikes: each lay over {SPIKE_M * 100:g} cm "
        f"off the hand's path for at most {SPIKE_RUN} samples, which would take over "
        f"{SPIKE_ACCEL:g} m/s^2 there and back (no hand; a marker swapped or a ghost); "
        "--keep-spikes keeps them"
    )


def zeros_note(made: int, recordings: int, of: str = "recording") -> str:
    """The import's line for the samples :func:`zeros_as_missing` made missing in ``recordings``
    (each ``of``: a recording, a file's marker)."""
    return (
        f"read {made} sample{'s' if made > 1 else ''} at exactly (0, 0, 0), in {recordings} "
        f"{of}{'s' if recordings > 1 else ''}, as missing: just before and after, the hand was "
        f"over {ZERO_JUMP_M:g} m from there, and {JUMP_STEPS} times farther than it moves in a "
        "sample elsewhere, as an export writes a marker it did not see (a Qualisys TSV, a "
        "tracker's lost frame)"
    )


def resample(times: np.ndarray, positions: np.ndarray, rate_hz: float) -> np.ndarray:
    """Linear resampling of ``positions`` (n, 3) at ``times`` onto a uniform grid; gaps stay missing.

    The grid runs from the first sample to the last, and one point further
    where the last sample comes at most :data:`END_SLACK` of a period before
    it: that point takes the last sample's position.  A clock's jitter or
    timestamps rounded to ms put the last sample of a reach a hair before its
    last grid point, which would otherwise be lost.
    """
    # from the first sample: a logger's clock (s since 1970, ~1.7e9) leaves no digits for a
    # period, and a tolerance relative to t (numpy's default) would be hours wide there
    times = np.asarray(times, np.float64) - times[0]
    n = int(math.floor(times[-1] * rate_hz + END_SLACK)) + 1
    grid = np.arange(n) / rate_hz
    right = np.clip(np.searchsorted(times, grid, side="left"), 1, len(times) - 1)
    left = right - 1
    w = np.minimum((grid - times[left]) / (times[right] - times[left]), 1.0)[:, None]
    out = (1 - w) * positions[left] + w * positions[right]
    on_grid = EXACT / rate_hz  # s: a sample this near a grid point is on it
    exact_left = np.isclose(grid, times[left], rtol=0.0, atol=on_grid)[:, None]
    out = np.where(
        exact_left, positions[left], out
    )  # a sample exactly on the grid needs no neighbour
    exact_right = np.isclose(grid, times[right], rtol=0.0, atol=on_grid)[:, None]
    return np.where(exact_right, positions[right], out)


def column_map(text: str, option: str = "--columns") -> dict[str, str]:
    """``--columns``' ``FORMAT=YOURS,...`` as a map, checked (each pair once, both names given);
    ``option`` is the option's name, for the errors."""
    mapping: dict[str, str] = {}
    for pair in text.split(","):
        ours, sep, theirs = (part.strip() for part in pair.partition("="))
        if not (sep and ours and theirs):
            raise DatasetError(f"{option}: {pair.strip()!r} is not FORMAT=YOURS (e.g. t=time)")
        if ours.lower() in mapping:
            raise DatasetError(f"{option}: {ours!r} is given twice")
        mapping[ours.lower()] = theirs
    return mapping
