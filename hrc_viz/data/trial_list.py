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
* A recording the list does not name is refused, naming it; a trial listed twice, an empty
  label or id, or a file name that two motion files match is refused, naming its line.  The
  list's trials that no recording matches (a take that failed and was not exported) are
  counted in a note, with their lines.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import NamedTuple

from hrc_viz.data.csv_import import _delimiter, _reader, _to_header, text_encoding
from hrc_viz.data.format import DatasetError

# this format's columns of a trial list: what names a trial, and what it gives
COLUMNS = ("file", "trajectory", "subject", "label")
KEYS = ("file", "trajectory")


class Trial(NamedTuple):
    """One row of a trial list: its line (1-based), and its fields as written (None: no column)."""

    line: int
    label: str
    file: str | None
    trajectory: str | None
    subject: str | None


def trial_id(text: str) -> str:
    """An id as it is compared: the same number (``03``, ``3.0`` -> ``3``), else the text
    whatever the case."""
    text = text.strip()
    try:
        value = float(text)
    except ValueError:
        return text.casefold()
    if math.isfinite(value) and value == int(value):
        return str(int(value))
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
    """A trial list read from ``path`` (the module's docstring says what it holds).

    ``columns`` maps this format's names (:data:`COLUMNS`) to the list's; ``fill_down`` gives
    an empty field the value of the row above (a spreadsheet's merged cells)."""

    def __init__(
        self, path: str | Path, columns: dict[str, str] | None = None, fill_down: bool = False
    ) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise DatasetError(f"trial list not found: {self.path} (--trial-list)")
        wrong = [name for name in columns or {} if name not in COLUMNS]
        if wrong:
            raise DatasetError(
                f"--trial-list-columns: {wrong[0]!r} is not a column of a trial list "
                f"({','.join(COLUMNS)}); give FORMAT=YOURS, e.g. label=target"
            )
        self.trials: list[Trial] = []
        self.used: set[int] = set()  # the lines of the trials a recording took
        with self.path.open(newline="", encoding=text_encoding(self.path)) as fh:
            line, _, sep = _to_header(fh, 1)
            reader = _reader(fh, sep or _delimiter(fh))
            header = next(reader, None)
            where = f"{self.path} line {line} (--trial-list)"
            at = self._header(header, where, columns or {})
            self.has = frozenset(at)
            self.ignored = [
                h.strip() or f"#{i + 1}" for i, h in enumerate(header) if i not in at.values()
            ]
            above: dict[str, str] = {}
            for row in reader:
                number = reader.line_num + line - 1
                where = f"{self.path} line {number} (--trial-list)"
                if not row or all(not c.strip() for c in row):
                    continue
                if len(row) != len(header):
                    raise DatasetError(
                        f"{where}: expected {len(header)} fields, as its header has, got {len(row)}"
                    )
                field = {name: row[i].strip() for name, i in at.items()}
                for name, value in field.items():
                    if value:
                        above[name] = value
                    elif fill_down and name in above:
                        field[name] = above[name]
                    else:
                        hint = (
                            ": no row above it has one (--fill-down)"
                            if fill_down
                            else " (where a spreadsheet gives it on a trial's first row only, "
                            "--fill-down takes it from the row above)"
                        )
                        raise DatasetError(f"{where}: empty {name}{hint}")
                self.trials.append(
                    Trial(
                        number,
                        field["label"],
                        field.get("file"),
                        field.get("trajectory"),
                        field.get("subject"),
                    )
                )
        if not self.trials:
            raise DatasetError(f"{self.path}: no trials after its header (--trial-list)")
        self._index: dict[tuple[bool, str, str, str], list[Trial]] = {}
        for trial in self.trials:
            for by_subject in (True, False) if "subject" in self.has else (False,):
                key = (
                    by_subject,
                    "/".join(_parts(trial.file)) if trial.file is not None else "",
                    trial_id(trial.subject) if by_subject else "",
                    trial_id(trial.trajectory) if trial.trajectory is not None else "",
                )
                same = self._index.setdefault(key, [])
                if same and (by_subject or "subject" not in self.has):
                    raise DatasetError(
                        f"{self.path} line {trial.line} (--trial-list): lists the trial of line "
                        f"{same[0].line} again ({self._named(trial)})"
                    )
                same.append(trial)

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
        if "label" not in at or not any(k in at for k in KEYS):
            lacking = "label" if "label" not in at else "file or trajectory (which trial a row is)"
            raise DatasetError(
                f"{where}: no column {lacking}; a trial list names label and file or trajectory "
                f"(and optionally subject), or gives them with --trial-list-columns, e.g. "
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
                    f"{path} is not in the trial list {self.path} (its file column names "
                    f"{len(listed)} files, e.g. {shown}, compared by name with or without its "
                    "suffix, whatever the case)"
                )
            tied = [name for name, s in scores.items() if s == best]
            if len(tied) > 1:
                lines = ", ".join(str(listed[n].line) for n in tied[:4])
                raise DatasetError(
                    f"{path} matches {len(tied)} file names of the trial list {self.path} (lines "
                    f"{lines}): give its folders there too, e.g. P01/trial1"
                )
            name = tied[0]
            if (other := by_name.setdefault(name, path)) is not path:
                raise DatasetError(
                    f"{other} and {path} both match the trial list's file {listed[name].file!r} "
                    f"({self.path} line {listed[name].line}): give their folders there, e.g. "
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
                f"{where}: the trial list {self.path} names trials by their trajectory id, and "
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
            lines = ", ".join(str(t.line) for t in found[:4])
            raise DatasetError(
                f"{where}: the trial list {self.path} lists this trial for {len(found)} people "
                f"(lines {lines}), and the motion file does not say whose it is: give it a "
                "subject column, or --name-pattern with (?P<subject>...)"
            )
        if not found:
            said = [f"trajectory {trajectory!r}"] if "trajectory" in self.has else []
            said += [f"subject {subject!r}"] if by_subject else []
            ids = dict.fromkeys(t.trajectory for t in self.trials if t.trajectory is not None)
            shown = ", ".join(repr(t) for t in list(ids)[:6])
            ids = f" (its ids include {shown}, compared as text or as the same number)" * bool(
                shown
            )
            raise DatasetError(
                f"{where}: {' of '.join(said) or 'this file'} is not in the trial list "
                f"{self.path}{ids}"
            )
        self.used.add(found[0].line)
        return found[0]

    def notes(self, motion_subject: bool) -> list[str]:
        """What the list gave, what of it no recording took, and the columns it ignored."""
        gave = "label and subject" if self.gives_subject(motion_subject) else "label"
        note = f"{self.path.name}: took each recording's {gave} from its trial list"
        unused = [t.line for t in self.trials if t.line not in self.used]
        if unused:
            lines = ", ".join(map(str, unused[:8])) + (", ..." if len(unused) > 8 else "")
            note += (
                f"; {len(unused)} of its {len(self.trials)} trials "
                f"match{'es' if len(unused) == 1 else ''} no recording "
                f"(line{'s' if len(unused) > 1 else ''} {lines})"
            )
        out = [note]
        if self.ignored:
            out.append(f"{self.path.name}: ignored its columns {', '.join(self.ignored)}")
        return out
