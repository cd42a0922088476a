"""A list of trials kept apart from the motion files (``--trial-list``): each trial's target, and
who made it.

An experiment program often logs each trial's target and person in a file of its own (its
trial log), while the motion-capture system writes the hand's samples without them.  The
import joins the two: each recording of the motion files takes its ``label`` (and its
``subject``, where the motion files do not give one) from the list's row of that trial.

* The list is a CSV (commas, tabs, semicolons, spaces or an Excel ``sep=X`` line, as the motion
  files may be) whose header names ``label`` and what names a trial: ``file`` (the motion
  file's name, with or without its suffix, or the end of its path), ``trajectory`` (the
  trial's id in the motion files), or both, and optionally ``subject``.  Other names are given
  with ``columns`` (this format's name -> the list's, ``--trial-list-columns``).  The list's
  other columns (a trial log's reaction times, its conditions) are ignored, and a note names
  them.
* ``subject`` names the trial too where the motion files say who made each recording (a
  column, or ``--name-pattern``): a lab numbers each person's trials from 1.  Where they do
  not, it is the recording's person.
* Ids are compared as text whatever the case, or as the same number (``3``, ``03`` and ``3.0``
  are one trial); file names whatever the case, ``\\`` read as ``/`` (a list written on
  Windows), and from the end of the path: a list's ``P01/trial1`` is
  ``data/P01/trial1.csv``.
* A session recorded whole (a motion file with no trajectory column) is cut at the trials'
  times where the list gives them: ``start`` and, optionally, ``end`` (without it, a trial runs
  to the next one's start), in the clock and unit of the motion file's ``t`` (a number in
  ``--t-unit``, or a clock time).  Its rows outside every trial are left out, and counted.
  ``file`` and ``subject`` then say whose session a trial is in, and ``trajectory`` names it.
* Several lists (an experiment program's data file per person), or a folder of them, are one
  list.  An offset is added to its integer ids where they count from 0 (PsychoPy's
  ``trials.thisN``) and the motion files' from 1.  A row that names no trial (its file and
  trajectory empty: a practice loop's row in PsychoPy's file) is left out, and counted.
* A recording the list does not name is refused, naming it; a trial listed twice, an empty
  label, or a file name that two motion files match is refused, naming its line.  The
  list's trials that no recording matches (a take that failed and was not exported) are
  counted in a note, with their lines.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Hashable
from pathlib import Path
from typing import NamedTuple

from hrc_viz.data.csv_import import _delimiter, _reader, _to_header, csv_files, text_encoding
from hrc_viz.data.format import DatasetError

# this format's columns of a trial list: what names a trial, and what it gives
COLUMNS = ("file", "trajectory", "subject", "label", "start", "end")
KEYS = ("file", "trajectory")
NAMING = ("file", "trajectory", "start")  # a row with none of them names no trial


class Trial(NamedTuple):
    """One row of a trial list: its file and line (1-based), and its fields as written (None:
    no column)."""

    source: Path
    line: int
    label: str
    file: str | None
    trajectory: str | None
    subject: str | None
    start: str | None = None
    end: str | None = None

    @property
    def at(self) -> str:
        return f"{self.source} line {self.line}"


def _places(trials: list[Trial], most: int = 8, short: bool = False) -> str:
    """Where ``trials`` are, by file: ``log.csv lines 2, 5; log2.csv line 3``; ``short``: by
    file name, and the lines alone where there is one file."""
    by: dict[Path, list[int]] = {}
    for trial in trials[:most]:
        by.setdefault(trial.source, []).append(trial.line)
    said = []
    for source, lines in by.items():
        where = "" if short and len(by) == 1 else f"{source.name if short else source} "
        said.append(f"{where}line{'s' if len(lines) > 1 else ''} {', '.join(map(str, lines))}")
    return "; ".join(said) + (", ..." if len(trials) > most else "")


def trial_id(text: str, offset: int = 0) -> str:
    """An id as it is compared: the same number (``03``, ``3.0`` -> ``3``), plus ``offset``
    where it is an integer, else the text whatever the case."""
    text = text.strip()
    try:
        value = float(text)
    except ValueError:
        return text.casefold()
    if math.isfinite(value) and value == int(value):
        return str(int(value) + offset)
    return repr(value) if math.isfinite(value) else text.casefold()


def _parts(name: str) -> list[str]:
    """A file name or path as compared: its parts, whatever the case, ``\\`` read as ``/``."""
    return [p for p in name.strip().replace("\\", "/").casefold().split("/") if p]


def _matches(listed: list[str], path: Path) -> int:
    """How well a list's file name (:func:`_parts`) names ``path``: 0 where it does not, else 1
    plus the number of folders above it that agree too.  Its last part is the file's name,
    or its name without the suffix (the list may name the take's C3D, ``trial1.c3d``, for a
    CSV export of it)."""
    theirs = _parts(path.as_posix())
    if not listed or not theirs:
        return 0
    last, name = listed[-1], theirs[-1]
    stem = Path(name).stem
    if last not in (name, stem) and Path(last).stem != stem:
        return 0
    agree = 1
    for a, b in zip(reversed(listed[:-1]), reversed(theirs[:-1])):
        if a != b:
            break
        agree += 1
    return agree


class TrialList:
    """A trial list read from ``path``, or from several files (one per person, as an experiment
    program writes them), as one list; the module's docstring says what it holds.

    ``columns`` maps this format's names (:data:`COLUMNS`) to the list's; ``fill_down`` gives
    an empty label or subject the value of the row above (a spreadsheet's merged cells).
    ``offset`` is added to the list's trial ids that are integers: PsychoPy's ``trials.thisN``
    counts from 0 where a motion-capture system numbers its takes from 1 (``offset=1``).  A
    row that names no trial (its file, trajectory and start empty: a practice loop's row, a
    note) is left out, and counted in :meth:`notes`."""

    def __init__(
        self,
        path: str | Path | list[str | Path],
        columns: dict[str, str] | None = None,
        fill_down: bool = False,
        offset: int = 0,
    ) -> None:
        given = [Path(p) for p in path] if isinstance(path, (list, tuple)) else [Path(path)]
        self.paths = []  # a folder stands for its CSV files
        for p in given:
            if p.is_dir():
                self.paths += csv_files(p)
            elif not p.is_file():
                raise DatasetError(f"trial list not found: {p} (--trial-list)")
            else:
                self.paths.append(p)
        self.name = (
            str(self.paths[0]) if len(self.paths) == 1 else f"the {len(self.paths)} trial lists"
        )
        self.offset = offset
        wrong = [name for name in columns or {} if name not in COLUMNS]
        if wrong:
            raise DatasetError(
                f"--trial-list-columns: {wrong[0]!r} is not a column of a trial list "
                f"({','.join(COLUMNS)}); give FORMAT=YOURS, e.g. label=target"
            )
        self.trials: list[Trial] = []
        self.used: set[tuple[Path, int]] = set()  # the trials a recording took
        self.unnamed: list[Trial] = []  # rows that name no trial, left out
        self.ignored: list[str] = []
        has: dict[frozenset[str], Path] = {}
        for source in self.paths:
            found = self._read(source, columns or {}, fill_down)
            has.setdefault(found, source)
        if len(has) > 1:
            (a, first), (b, second) = list(has.items())[:2]
            raise DatasetError(
                f"the trial lists {first} and {second} have different columns ({','.join(sorted(a))} "
                f"and {','.join(sorted(b))}): give them the same ones"
            )
        self.has = next(iter(has))
        if not self.trials:
            its = "its header" if len(self.paths) == 1 else "their headers"
            raise DatasetError(f"{self.name}: no trials after {its} (--trial-list)")
        # start (and end): the list cuts each motion file at its trials' times
        self.timed = "start" in self.has
        self.outside = 0  # rows of the motion files outside every trial (left out)
        self._spans: dict[tuple, tuple[list[float], list[float], list[Trial]]] = {}
        # the trials by what names them: (by subject, file, subject, id), or without the id
        # where the list gives times
        self._index: dict[tuple, list[Trial]] = {}
        for trial in self.trials:
            for by_subject in (True, False) if "subject" in self.has else (False,):
                key = (
                    by_subject,
                    "/".join(_parts(trial.file)) if trial.file is not None else "",
                    trial_id(trial.subject) if by_subject else "",
                    trial_id(trial.trajectory, offset) if trial.trajectory is not None else "",
                )
                if self.timed:  # a file's (and a person's) trials, told apart by their times
                    key = key[:3]
                same = self._index.setdefault(key, [])
                if same and (by_subject or "subject" not in self.has) and not self.timed:
                    raise DatasetError(
                        f"{trial.at} (--trial-list): lists the trial of "
                        f"{same[0].at if same[0].source != trial.source else f'line {same[0].line}'} again "
                        f"({self._named(trial)})"
                    )
                same.append(trial)

    def _read(self, source: Path, columns: dict[str, str], fill_down: bool) -> frozenset[str]:
        """Read one list file's trials; the columns it has, of :data:`COLUMNS`."""
        with source.open(newline="", encoding=text_encoding(source)) as fh:
            line, _, sep = _to_header(fh, 1)
            reader = _reader(fh, sep or _delimiter(fh))
            header = next(reader, None)
            at = self._header(header, f"{source} line {line} (--trial-list)", columns)
            self.ignored += [
                h.strip() or f"#{i + 1}"
                for i, h in enumerate(header)
                if i not in at.values() and (h.strip() or f"#{i + 1}") not in self.ignored
            ]
            above: dict[str, str] = {}
            for row in reader:
                number = reader.line_num + line - 1
                where = f"{source} line {number} (--trial-list)"
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) != len(header):
                    raise DatasetError(
                        f"{where}: expected {len(header)} fields, as its header has, got {len(row)}"
                    )
                field = {name: row[i].strip() for name, i in at.items()}
                if not any(field.get(k) for k in NAMING):  # a practice loop's row, a note
                    self.unnamed.append(Trial(source, number, "", None, None, None))
                    continue
                for name, value in field.items():
                    if value:
                        above[name] = value
                    elif fill_down and name in above and name not in NAMING + ("end",):
                        field[name] = above[name]
                    else:
                        hint = (
                            ": no row above it has one (--fill-down)"
                            if fill_down and name not in NAMING + ("end",)
                            else ": each row of the list is one trial, named by all of "
                            f"{', '.join(k for k in NAMING + ('end',) if k in at)}"
                            if name in NAMING + ("end",)
                            else " (where a spreadsheet gives it on a trial's first row only, "
                            "--fill-down takes it from the row above)"
                        )
                        raise DatasetError(f"{where}: empty {name}{hint}")
                self.trials.append(
                    Trial(
                        source,
                        number,
                        field["label"],
                        field.get("file"),
                        field.get("trajectory"),
                        field.get("subject"),
                        field.get("start"),
                        field.get("end"),
                    )
                )
        return frozenset(at)

    @staticmethod
    def _header(header: list[str] | None, where: str, columns: dict[str, str]) -> dict[str, int]:
        """This format's columns of the list's ``header``, each with its position."""
        if header is None:
            raise DatasetError(
                f"{where}: no header (a trial list names label, and file or trajectory)"
            )
        names = [h.strip().lower() for h in header]
        at: dict[str, int] = {}
        for name in COLUMNS:
            theirs = columns.get(name, name).strip().lower()
            if names.count(theirs) > 1:
                raise DatasetError(f"{where}: column {theirs!r} ({name}) is repeated")
            if theirs in names:
                at[name] = names.index(theirs)
            elif name in columns:
                raise DatasetError(
                    f"{where}: no column {theirs!r} for {name} (--trial-list-columns "
                    f"{name}={columns[name]}); the header has {','.join(h.strip() for h in header)}"
                )
        if len(set(at.values())) < len(at):
            raise DatasetError(f"{where}: one column is given for two of the list's")
        if "end" in at and "start" not in at:
            raise DatasetError(f"{where}: a column end needs a column start (the trial's times)")
        if "label" not in at or not any(k in at for k in NAMING):
            lacking = "label" if "label" not in at else "file or trajectory (which trial a row is)"
            raise DatasetError(
                f"{where}: no column {lacking}; a trial list names label and file or trajectory "
                f"(or start, the trial's time), and optionally subject, or gives them with "
                "--trial-list-columns, e.g. "
                f"label=target,trajectory=trial; the header has {','.join(h.strip() for h in header)}"
            )
        return at

    @staticmethod
    def _named(trial: Trial) -> str:
        said = [("file", trial.file), ("subject", trial.subject), ("trajectory", trial.trajectory)]
        return ", ".join(f"{name} {value!r}" for name, value in said if value is not None)

    def gives_subject(self, motion_subject: bool) -> bool:
        """Whether the list gives the recordings' person: it has a subject column and the motion
        files do not say who (``motion_subject``); where they do, it names the trial instead."""
        return "subject" in self.has and not motion_subject

    def check_takes(self, kind: str, cuts_at: str, cut: bool, files: int) -> None:
        """Refuse what this list cannot say of ``files`` files of ``kind`` (C3D, XDF), each one
        take, cut into trials at ``cuts_at`` where ``cut`` (``--cut-at``): times (the takes
        are cut at what they mark), trial ids without a cut, and no file column for several
        files (which file's trial 1 would a row be?)."""
        a = "an" if kind[0] in "AEFHILMNORSX" else "a"  # as the letters are said: an XDF
        if self.timed:
            raise DatasetError(
                f"the trial list {self.name} gives its trials' times (start): {a} {kind} file is "
                f"cut at {cuts_at} (--cut-at), and named in a list by file, or by file and "
                "trial number"
            )
        if "trajectory" in self.has and not cut:
            raise DatasetError(
                f"the trial list {self.name} names trials by trajectory id, and {a} {kind} file "
                f"is one trial unless cut at {cuts_at} (--cut-at), its trials then numbered "
                "from 1"
            )
        if "file" not in self.has and files > 1:
            raise DatasetError(
                f"the trial list {self.name} has no file column: with {files} {kind} files, "
                "each trial is named by its file (and its number in the file)"
            )

    def files(self, paths: list[Path]) -> dict[Path, str]:
        """Each motion file's name as the list writes it (as compared), where the list names trials
        by file: the list's name that names the file best (:func:`_matches`).  A file no name
        matches, or two names match as well, or a name that two files match, is refused."""
        if "file" not in self.has:
            return {}
        listed = {"/".join(_parts(t.file)): t for t in self.trials if t.file is not None}
        by_last: dict[str, list[str]] = {}  # the names whose last part, or its stem, is this
        for name in listed:
            last = name.split("/")[-1]
            for key in dict.fromkeys((last, Path(last).stem)):
                by_last.setdefault(key, []).append(name)
        out: dict[Path, str] = {}
        by_name: dict[str, Path] = {}
        for path in paths:
            own = path.name.casefold()
            near = dict.fromkeys(by_last.get(own, []) + by_last.get(Path(own).stem, []))
            scores = {name: _matches(name.split("/"), path) for name in near}
            best = max(scores.values(), default=0)
            if best == 0:
                shown = ", ".join(repr(t.file) for t in list(listed.values())[:4])
                raise DatasetError(
                    f"{path} is not in the trial list {self.name} (its file column names "
                    f"{len(listed)} files, e.g. {shown}, compared by name with or without its "
                    "suffix, whatever the case)"
                )
            tied = [name for name, s in scores.items() if s == best]
            if len(tied) > 1:
                raise DatasetError(
                    f"{path} matches {len(tied)} file names of the trial list ("
                    f"{_places([listed[n] for n in tied])}): give its folders there too, e.g. "
                    "P01/trial1"
                )
            name = tied[0]
            if (other := by_name.setdefault(name, path)) is not path:
                raise DatasetError(
                    f"{other} and {path} both match the trial list's file {listed[name].file!r} "
                    f"({listed[name].at}): give their folders there, e.g. "
                    "P01/trial1"
                )
            out[path] = name
        return out

    def trial(
        self, file: str | None, subject: str | None, trajectory: str | None, where: str
    ) -> Trial:
        """The list's trial of the recording read at ``where``: of ``file`` (as :meth:`files`
        gives it, where the list names files), of ``subject`` where the motion files say who
        (None where they do not) and of id ``trajectory`` (None where the file has no trajectory
        column)."""
        if "trajectory" in self.has and trajectory is None:
            raise DatasetError(
                f"{where}: the trial list {self.name} names trials by their trajectory id, and "
                "this file has none (no trajectory column): give the list a file column"
            )
        by_subject = subject is not None and "subject" in self.has
        key = (
            by_subject,
            file if "file" in self.has else "",
            trial_id(subject) if by_subject else "",
            trial_id(trajectory) if "trajectory" in self.has else "",
        )
        found = self._index.get(key, [])
        if len(found) > 1:
            raise DatasetError(
                f"{where}: the trial list lists this trial for {len(found)} people "
                f"({_places(found)}), and the motion file does not say whose it is: give it a "
                "subject column, or --name-pattern with (?P<subject>...)"
            )
        if not found:
            said = [f"trajectory {trajectory!r}"] if "trajectory" in self.has else []
            said += [f"subject {subject!r}"] if by_subject else []
            listed = dict.fromkeys(t.trajectory for t in self.trials if t.trajectory is not None)
            shown = ", ".join(repr(t) for t in list(listed)[:6])
            ids = f" (its ids include {shown}, compared as text or as the same number)" * bool(
                shown
            )
            if self.offset == 0 and "0" in {trial_id(t) for t in listed}:
                ids += (
                    "; the list counts its trials from 0, as PsychoPy's trials.thisN does: "
                    "where the files count from 1, --trial-list-offset 1 adds 1 to its ids"
                )
            raise DatasetError(
                f"{where}: {' of '.join(said) or 'this file'} is not in the trial list "
                f"{self.name}{ids}"
            )
        self.used.add((found[0].source, found[0].line))
        return found[0]

    def timed_trial(
        self,
        file: str | None,
        subject: str | None,
        t: float,
        parse: Callable[[str, str], float],
        kind: Hashable,
        where: str,
    ) -> Trial | None:
        """The list's trial whose times hold ``t``, a row of ``file`` (as :meth:`files` gives
        it) by ``subject`` (None where the motion files do not say who), or None where no
        trial does (the row is left out, and counted).  A trial runs from its ``start`` to its
        ``end``, or without that column to the next trial's start (the last one to the file's
        end).  ``parse`` reads a time as the motion file's ``t`` is read (its unit, or a clock
        time), and ``kind`` says how it reads (the times are read once for each kind)."""
        by_subject = subject is not None and "subject" in self.has
        key = (
            by_subject,
            file if "file" in self.has else "",
            trial_id(subject) if by_subject else "",
        )
        if (key, kind) not in self._spans:
            self._spans[(key, kind)] = self._times(self._index.get(key, []), parse)
        starts, ends, trials = self._spans[(key, kind)]
        if not trials:
            whose = f"subject {subject!r}" if by_subject else "this file"
            raise DatasetError(f"{where}: the trial list {self.name} has no trials of {whose}")
        k = bisect.bisect_right(starts, t) - 1
        if k < 0 or t >= ends[k]:
            self.outside += 1
            return None
        self.used.add((trials[k].source, trials[k].line))
        return trials[k]

    @staticmethod
    def _times(
        trials: list[Trial], parse: Callable[[str, str], float]
    ) -> tuple[list[float], list[float], list[Trial]]:
        """``trials``' starts and ends, in the order of their starts (an end missing: the
        next start), checked: each ends after it starts, and none begins before the one
        before it ends."""
        spans = []
        for trial in trials:
            where = f"{trial.at} (--trial-list)"
            start = parse(trial.start, f"{where}: start")
            end = parse(trial.end, f"{where}: end") if trial.end is not None else None
            if end is not None and not end > start:
                raise DatasetError(
                    f"{where}: ends at {trial.end}, not after it starts ({trial.start})"
                )
            spans.append((start, end, trial))
        spans.sort(key=lambda span: span[0])
        starts = [a for a, _, _ in spans]
        ends = [
            b if b is not None else (starts[k + 1] if k + 1 < len(spans) else math.inf)
            for k, (_, b, _) in enumerate(spans)
        ]
        for k in range(1, len(spans)):
            if starts[k] < ends[k - 1] or starts[k] == starts[k - 1]:
                raise DatasetError(
                    f"{spans[k][2].at} (--trial-list): its trial starts at {spans[k][2].start}, "
                    f"before the trial of {spans[k - 1][2].at} ends ({spans[k - 1][2].end})"
                )
        return starts, ends, [trial for _, _, trial in spans]

    def notes(self, motion_subject: bool) -> list[str]:
        """What the list gave, what of it no recording took, and the columns it ignored."""
        gave = "label and subject" if self.gives_subject(motion_subject) else "label"
        name = self.paths[0].name if len(self.paths) == 1 else self.name
        its = "its" if len(self.paths) == 1 else "their"
        note = f"{name}: gave each recording its {gave}"
        if self.timed:
            times = "start and end" if "end" in self.has else "start"
            note = (
                f"{name}: cut the motion files into {len(self.used)} trials at {its} trials' "
                f"times ({times}), and gave each its {gave}"
            )
            if self.outside:
                note += f"; left out {self.outside} rows outside every trial"
        if self.offset:
            note += f", their ids {self.offset:+d} (--trial-list-offset)"
        unused = [t for t in self.trials if (t.source, t.line) not in self.used]
        if unused:
            note += (
                f"; {len(unused)} of {its} {len(self.trials)} trials "
                f"match{'es' if len(unused) == 1 else ''} no recording ({_places(unused, short=True)})"
            )
        out = [note]
        if self.unnamed:
            out.append(
                f"{name}: left out {len(self.unnamed)} row{'s' if len(self.unnamed) > 1 else ''} "
                f"naming no trial (no {' or '.join(k for k in NAMING if k in self.has)}; another "
                f"loop's rows, or notes: {_places(self.unnamed, short=True)})"
            )
        if self.ignored:
            out.append(f"{name}: ignored {its} columns {', '.join(self.ignored)}")
        return out
