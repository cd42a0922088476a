"""CLI: ``python -m hrc_viz.data {generate,import-csv,import-c3d,import-xdf,merge,augment,subset,info,trim,
to-cell,demo,drags}``.

generate    --out DIR --seed S    recordings, their xy figure, split_{1..5}/{train,val,test}.npz, reference.json
import-csv  IN.csv --out OUT.npz  (or import) your recordings (trajectory,t,x,y,z,label[,subject]), resampled
            [--cut-at START[,STOP]]  a session (a Qualisys TSV) cut at the events listed before its header
import-c3d  IN.c3d --out OUT.npz --marker M --name-pattern RE [--cut-at E]   motion-capture C3D files, one reach each
import-xdf  IN.xdf --out OUT.npz --stream S --channels X,Y,Z --cut-at START[,STOP]   LSL recordings (LabRecorder)
merge       A.npz B.npz ... --out OUT.npz   dataset files (e.g. perception track's, one reach each) as one
augment     IN.npz --out OUT.npz --to N [--seed S] [--plot PNG]   any dataset grown to N by DMP copies
subset      IN.npz --out OUT.npz --subjects S.. [--per-subject N --seed S]   some people, N recordings each
            [--rest REST.npz]                 and every other recording of IN
info        FILE [OTHER ...]      counts, lengths, class balance, each person's pace and place;
                                  how OTHER's people differ from FILE's
trim        IN.npz --out OUT.npz [--share F] [--keep K]   each recording cut to the hand's motion
            [--to-farthest]       (the rest before and after it, as a lab's trials have;
                                  and a return after its farthest point)
            [--split [--label-by REF.npz]]    a session cut into its reaches first (labelled
                                  by where REF's reaches of each class end)
to-cell     IN.npz --out OUT.npz  a lab's recordings at the cell's layout moved into the workcell's frame
demo        --out FILE --seed S   a few recordings per slot (the app's replay demo)
drags       --out FILE --seed S   scripted mouse drags of the app's hand to each slot (data/drags.py)
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from hrc_viz.cli import run_command
from hrc_viz.config import ConfigError, load_config
from hrc_viz.data.csv_import import (
    LENGTH_UNITS,
    LONGEST_S,
    REST_KEPT_S,
    SPIKE_ACCEL,
    SPIKE_M,
    TIME_UNITS,
)
from hrc_viz.data.format import FRACTIONS, Dataset, DatasetError, empty_classes, load, merge


def _report_import(ds: Dataset, out: str, files: list[Path], lines: list[str], cell) -> None:
    """Save an imported dataset and say what it holds: counts, the files read (to check a
    folder's), ``lines`` (what the import noticed), each person, and notes on its size, its
    frame (against the :class:`~hrc_viz.workcell.Workcell` ``cell``), its reaches' rests and
    empty classes."""
    ds.save(out)
    print(info(ds, out))
    if len(files) > 1:
        print(f"  from {len(files)} files: {files[0]} ... {files[-1]}")
    for line in lines:
        print(f"  {line}")
    if ds.subject is not None:
        from hrc_viz.data.describe import people_lines

        print("\n".join(people_lines(ds)))
    span = float(np.nanmax(np.nanmax(ds.positions, 0) - np.nanmin(ds.positions, 0)))
    if span > 5.0:  # m: a workcell is about one
        print(
            f"note: the positions span {span:g} m, more than a workcell: are x,y,z in mm? "
            "(--unit mm; training and evaluation do not mind, the app's workcell does)"
        )
    else:
        from hrc_viz.data.cell_frame import frame_note

        if note := frame_note(ds, cell, out):
            print(note)
    from hrc_viz.data.trim import notes

    for note in notes(ds, out):
        print(note)
    if note := empty_note(ds):
        print(note)


def _cell(cfg):
    from hrc_viz.workcell import Workcell

    return Workcell.from_config(cfg.workcell)


def empty_note(ds: Dataset, why: str = "") -> str:
    """A note naming the classes without a trajectory and why they may be empty ("" if none)."""
    empty, hint = empty_classes(ds)
    if not empty:
        return ""
    names = ", ".join(repr(str(ds.class_names[k])) for k in empty)
    return f"note: no trajectory of class {names} ({why or hint})"


def info(ds: Dataset, name: str) -> str:
    if not len(ds):
        return f"{name}: 0 trajectories at {ds.rate_hz:g} Hz, {ds.n_classes} classes"
    seconds = (ds.lengths - 1) / ds.rate_hz  # first to last sample
    missing = int(np.isnan(ds.positions[:, 0]).sum())
    lines = [
        f"{name}: {len(ds)} trajectories, {len(ds.positions)} samples at {ds.rate_hz:g} Hz, {ds.n_classes} classes",
        f"  length: {ds.lengths.min()} / {int(np.median(ds.lengths))} / {ds.lengths.max()} samples "
        "(min / median / max), "
        f"{seconds.min():.2f} / {np.median(seconds):.2f} / {seconds.max():.2f} s",
        f"  missing samples (NaN): {missing} ({100.0 * missing / max(len(ds.positions), 1):.2f} %)",
        "  class balance:",
    ]
    for k, cname in enumerate(ds.class_names):
        count = int(np.sum(ds.labels == k))
        # the index the models use, then the name in quotes: an import's "1".."4" read as "0 1: 3"
        lines.append(f"    {k} {str(cname)!r}: {count} ({100.0 * count / max(len(ds), 1):.1f} %)")
    if ds.subject is not None:
        lines.append(
            f"  subjects: {len(np.unique(ds.subject))} ({', '.join(map(str, np.unique(ds.subject)))})"
        )
    if ds.augmented is not None:
        lines.append(
            f"  augmented: {int(ds.augmented.sum())}, original: {int((~ds.augmented).sum())}"
        )
    if ds.recording_id is not None:
        lines.append(f"  source recordings: {len(np.unique(ds.recording_id))}")
    return "\n".join(lines)


def subset_people(
    ds: Dataset, subjects: list[int], per_subject: int | None = None, seed: int = 0
) -> Dataset:
    """The recordings of ``subjects``; with ``per_subject``, a seeded ``per_subject`` of each person's
    (spread over the classes: each class in turn, in a seeded order), kept in file order."""
    return ds.subset(subset_indices(ds, subjects, per_subject, seed))


def subset_indices(
    ds: Dataset, subjects: list[int], per_subject: int | None = None, seed: int = 0
) -> np.ndarray:
    """The sorted indices of :func:`subset_people`'s recordings in ``ds``."""
    if ds.subject is None:
        raise DatasetError(
            "the dataset names no subject per trajectory, so it cannot be cut by person"
        )
    known = set(np.unique(ds.subject).tolist())
    unknown = sorted(set(subjects) - known)
    if unknown:
        raise DatasetError(f"no subject {unknown[0]} in the dataset (it has {sorted(known)})")
    if per_subject is not None and per_subject < 1:
        raise DatasetError(f"--per-subject must be >= 1, got {per_subject}")
    rng = np.random.default_rng([seed, 0x5E7])
    keep = []
    for s in dict.fromkeys(subjects):
        mine = np.flatnonzero(ds.subject == s)
        if per_subject is None:
            keep.extend(mine.tolist())
            continue
        if per_subject > len(mine):
            raise DatasetError(
                f"subject {s} has {len(mine)} recordings, fewer than --per-subject {per_subject}"
            )
        by_class = [
            rng.permutation(mine[ds.labels[mine] == k]).tolist() for k in range(ds.n_classes)
        ]
        chosen = []
        for k in rng.permutation(ds.n_classes).tolist() * len(mine):  # round robin over the classes
            if len(chosen) == per_subject:
                break
            if by_class[k]:
                chosen.append(by_class[k].pop())
        keep.extend(chosen)
    return np.sort(np.array(keep, dtype=np.int64))


def _longest_argument(p) -> None:
    """import-csv's and import-c3d's --longest."""
    p.add_argument(
        "--longest",
        type=float,
        default=LONGEST_S,
        metavar="S",
        help=f"the longest a recording may last, in s (default {LONGEST_S:g}: a longer one is taken for a "
        "wrong unit of t). A session recorded whole, the hand out and back to its start for each "
        "reach, is read with a longer one, then cut into its reaches with trim --split",
    )


def _rate_and_class_arguments(p) -> None:
    """The imports' --rate, --class-names, --first-label and --keep-spikes."""
    p.add_argument(
        "--keep-spikes",
        action="store_true",
        help="keep the samples read as spikes (by default missing, and counted in a note: a "
        f"sample or two over {SPIKE_M * 100:g} cm off the hand's path and back, which would take "
        f"over {SPIKE_ACCEL:g} m/s^2, as a marker swapped or a ghost gives)",
    )
    p.add_argument("--rate", type=float, help="resampling rate in Hz (default: camera.rate_hz)")
    p.add_argument("--class-names", help="comma-separated class names, in class-index order")
    p.add_argument(
        "--first-label",
        type=int,
        default=0,
        metavar="N",
        help="integer labels count from N (default 0; 1 for labels 1..N, named as written)",
    )


def _trial_list_arguments(p) -> None:
    """import-csv's and import-c3d's --trial-list and --trial-list-columns."""
    p.add_argument(
        "--trial-list",
        nargs="+",
        metavar="FILE",
        help="a CSV of the trials, kept apart from the motion files (an experiment program's "
        "trial log), or several (one per person), or a folder of them: each trial's label, and "
        "subject where the motion files do not say who, by file (the motion file's name, with "
        "or without its suffix), by trajectory id, or both (and by subject where the motion "
        "files give one); or a session recorded whole cut at each trial's start (and end) in "
        "the clock of t; its other columns are ignored, and its rows that name no trial",
    )
    p.add_argument(
        "--trial-list-offset",
        type=int,
        default=0,
        metavar="N",
        help="add N to the trial list's integer trial ids: 1 where it counts from 0 (PsychoPy's "
        "trials.thisN) and the motion files from 1",
    )
    p.add_argument(
        "--trial-list-columns",
        metavar="FORMAT=YOURS,...",
        help="the trial list's names for its columns file, trajectory, subject, label, start and "
        "end, e.g. trajectory=trial,label=target,subject=participant or start=onset,end=offset "
        "(those not given keep their names)",
    )


def _trial_list(args):
    """The trial list the arguments name, read, or None."""
    if args.trial_list is None:
        if args.trial_list_columns is not None or args.trial_list_offset:
            raise DatasetError(
                "--trial-list-columns and --trial-list-offset are a --trial-list's: give one"
            )
        return None
    from hrc_viz.data.csv_import import column_map
    from hrc_viz.data.trial_list import TrialList

    text = args.trial_list_columns
    columns = column_map(text, "--trial-list-columns") if text is not None else None
    return TrialList(
        args.trial_list, columns, getattr(args, "fill_down", False), args.trial_list_offset
    )


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        prog="python -m hrc_viz.data",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--config", metavar="FILE", help="YAML laid over the shipped config.yaml")
    sub = parser.add_subparsers(dest="command", required=True)
    gen = sub.add_parser("generate", help="synthetic recordings and the five augmented splits")
    gen.add_argument("--out", required=True, metavar="DIR")
    gen.add_argument("--seed", type=int, default=0)
    imp = sub.add_parser(
        "import-csv",
        aliases=["import"],
        help="convert a CSV of recordings to the dataset format (also: import)",
        description="One row per sample, the columns named in the header in any order "
        "(separated by commas, or tabs, or semicolons with decimal commas): "
        "trajectory,t,x,y,z,label (t in s, x,y,z in m; empty, NaN or NA x,y,z marks a missing sample) and, "
        "optionally, subject (who made the recording, an integer person id or a name with one "
        "number, P01 read as 1: with it, train holds out whole people for early stopping). A file "
        "with other column names or more columns: --columns. Several files, or folders of them (a "
        "lab's export of one file per trial), are read as one dataset; a file with no trajectory "
        "column is one recording (or several, --trials-by), and --name-pattern reads its label "
        "and subject from its name; --trial-list reads them from a list of the trials. Each "
        "trajectory is resampled to --rate.",
    )
    imp.add_argument(
        "csv",
        nargs="+",
        metavar="IN.csv",
        help="a CSV file, or several, or a folder (its .csv, .tsv and .trc files, subfolders included)",
    )
    imp.add_argument("--out", required=True, metavar="OUT.npz")
    _rate_and_class_arguments(imp)
    imp.add_argument(
        "--columns",
        metavar="FORMAT=YOURS,...",
        help="your file's names for the columns, e.g. trajectory=trial,t=time,x=pos_x,label=target,"
        "subject=participant (those not given keep their names), or their positions, x=#3 for the "
        "header's third column (for names a file repeats); other columns are then ignored",
    )
    imp.add_argument(
        "--header-line",
        type=int,
        default=1,
        metavar="N",
        help="the header is line N (default 1): the export's own lines before it are skipped, "
        "and the frame rate and length unit they give (Vicon, OptiTrack Motive, Qualisys) are "
        "checked against --frame-rate and --unit. A row of units right after it (,,mm,mm,mm) "
        "is checked against --unit, --t-unit and --frame-rate, and skipped",
    )
    imp.add_argument(
        "--no-header",
        action="store_true",
        help="the files have no header (MATLAB's csvwrite or dlmwrite, an export with its header "
        "switched off): --header-line is their first row of samples, and --columns gives each "
        "column by its position, e.g. --columns trajectory=#1,t=#2,x=#3,y=#4,z=#5,label=#6",
    )
    imp.add_argument(
        "--name-pattern",
        metavar="REGEX",
        help="read each file's label and/or subject from its path, with the named groups "
        "(?P<label>...) and (?P<subject>...): e.g. 'P(?P<subject>[0-9]+)_T(?P<label>[0-9]+)' "
        "reads P03_T2_rep1.csv as person 3, label 2 (searched in the path as given or found)",
    )
    imp.add_argument("--t-unit", choices=TIME_UNITS, default="s", help="unit of t (default s)")
    imp.add_argument(
        "--frame-rate",
        type=float,
        metavar="HZ",
        help="t is a frame number of a recording made at HZ (a motion-capture export's Frame "
        "column, e.g. --columns t=Frame --frame-rate 120), read as frame / HZ s. Not needed "
        "where the export's own lines before its header give the rate (--header-line)",
    )
    imp.add_argument(
        "--unit", choices=LENGTH_UNITS, default="m", help="unit of x, y, z (default m)"
    )
    imp.add_argument(
        "--trials-by",
        metavar="label|time|label,time",
        help="a file (or trajectory) of several trials without a column saying which: a new "
        "trial starts wherever the label changes (label), or where t starts again (time)",
    )
    imp.add_argument(
        "--rest-label",
        action="append",
        metavar="LABEL",
        help="the label of the rows between trials (a session's rest, e.g. 0; repeat for several): "
        f"they end the trial before them, the next trial keeps their last {REST_KEPT_S:g} s as its "
        "start, the others are left out, and a note counts both. Needs --trials-by label",
    )
    imp.add_argument(
        "--where",
        action="append",
        metavar="COLUMN=VALUE",
        help="keep only the rows whose COLUMN holds VALUE (repeat for several, all kept): a file "
        "of one row per sensor or landmark and sample read as the hand's alone, e.g. sensor=2 "
        "(a tracker's several sensors) or landmark=8 (a hand tracker's index fingertip); a "
        "note counts the rows kept",
    )
    imp.add_argument(
        "--fill-down",
        action="store_true",
        help="an empty trajectory id, label or subject takes the value of the row above (a "
        "spreadsheet's merged cells give it on a trial's first row only); a note counts the rows "
        "filled. t, x, y, z are never filled",
    )
    imp.add_argument(
        "--cut-at",
        metavar="START[,STOP]",
        help="cut each file, one session, into the trials the events its lines before the header "
        "list mark (a Qualisys TSV's EVENT lines: name, frame, time; --header-line the column "
        "header's): START alone from each START event to the next, START,STOP from each START "
        "to its STOP. The trials are numbered from 1 in their file (a trial list's trajectory), "
        "with the file's label and subject, or the trial list's",
    )
    _trial_list_arguments(imp)
    _longest_argument(imp)
    c3d = sub.add_parser(
        "import-c3d",
        help="convert motion-capture C3D files, one reach each, to the dataset format",
        description="Each C3D file is one reach (or, with --cut-at, each trial its events "
        "mark): the marker --marker names (or the mean of "
        "several) is the hand, in the unit and at the rate the file gives, its frames where the "
        "marker was not seen missing. The reach's target and person come from the file's path "
        "(--name-pattern), or from a list of the trials (--trial-list). Several files, or "
        "folders of them (subfolders included, in sorted order), are read as one dataset, each "
        "reach resampled to --rate.",
    )
    c3d.add_argument(
        "c3d", nargs="+", metavar="IN.c3d", help="a C3D file, or several, or a folder of them"
    )
    c3d.add_argument("--out", required=True, metavar="OUT.npz")
    c3d.add_argument(
        "--marker",
        metavar="NAME[,NAME...]",
        help="the marker that stands for the hand, as labelled in the files (a Vicon label's "
        "subject prefix may be left out: RFIN for P03:RFIN), or several, comma-separated, for "
        "their mean; needed where a file has more than one marker",
    )
    c3d.add_argument(
        "--name-pattern",
        metavar="REGEX",
        help="read each file's label (needed, unless --trial-list gives it) and subject from its "
        "path, with the named groups "
        "(?P<label>...) and (?P<subject>...): e.g. 'P(?P<subject>[0-9]+)_T(?P<label>[0-9]+)' "
        "reads P03_T2_rep1.c3d as person 3, label 2",
    )
    _rate_and_class_arguments(c3d)
    c3d.add_argument(
        "--unit",
        choices=LENGTH_UNITS,
        help="unit of the points where a file does not give one (POINT:UNITS); refused where "
        "it gives another",
    )
    c3d.add_argument(
        "--cut-at",
        metavar="START[,STOP]",
        help="read each file as the trials its events mark (the EVENT group, as Vicon Nexus, "
        "Qualisys and Mokka write it; else the header's, as older software did), each a "
        "recording with the file's label and subject: "
        "START alone from each START event to the next, START,STOP from each START to its STOP. "
        "Events are named Context:Label (General:Reach) or by the label alone",
    )
    _trial_list_arguments(c3d)
    _longest_argument(c3d)
    xdf = sub.add_parser(
        "import-xdf",
        help="convert Lab Streaming Layer recordings (LabRecorder's XDF files) to the dataset format",
        description="The hand is three channels (--channels) of a numeric stream (--stream: a "
        "motion-capture system's or a hand tracker's LSL stream), in the unit its description "
        "gives (or --unit), its time stamps in the recorder's clock (each stream's clock "
        "offsets applied). Each file is one reach, or with --cut-at the trials a string stream's "
        "markers mark (--markers: an experiment program's), from each START marker to the next "
        "or to its STOP. The target comes from the START marker's text, with (?P<label>...) in "
        "START, from the file's path (--name-pattern), or from a list of the trials "
        "(--trial-list). Without --stream or --channels where they are needed, the error lists "
        "the file's streams or the stream's channels.",
    )
    xdf.add_argument(
        "xdf",
        nargs="+",
        metavar="IN.xdf",
        help="an XDF file (also compressed, .xdfz), or several, or a folder of them",
    )
    xdf.add_argument("--out", required=True, metavar="OUT.npz")
    xdf.add_argument(
        "--stream",
        metavar="NAME",
        help="the stream the hand is in: its name or type, or #ID (default: the file's only "
        "numeric stream)",
    )
    xdf.add_argument(
        "--channels",
        metavar="X,Y,Z",
        help="the hand's x, y, z channels, by their labels (Hand_X,Hand_Y,Hand_Z) or positions "
        "(#1,#2,#3) (default: the stream's three, where it has three)",
    )
    xdf.add_argument(
        "--markers",
        metavar="NAME",
        help="the marker stream --cut-at reads: its name or type, or #ID (default: the file's only "
        "string stream)",
    )
    xdf.add_argument(
        "--cut-at",
        metavar="START[,STOP]",
        help="cut the session at its markers: regular expressions matching a whole marker text, "
        "each trial from a START marker to the next, or to the first STOP after it; "
        "(?P<label>...) in START reads the trial's target from the marker, e.g. "
        "'trial_start_(?P<label>[0-9]+),trial_end'",
    )
    xdf.add_argument(
        "--label-marker",
        metavar="REGEX",
        help="read each trial's target from a marker of its own inside the trial, the first "
        "that matches from its start to its end, with (?P<label>...) (and (?P<subject>...)): "
        "e.g. 'target_(?P<label>[0-9]+)' where the program sends trial_start, then target_3",
    )
    xdf.add_argument(
        "--name-pattern",
        metavar="REGEX",
        help="read each file's label and/or subject from its path, with the named groups "
        "(?P<label>...) and (?P<subject>...)",
    )
    _rate_and_class_arguments(xdf)
    xdf.add_argument(
        "--unit",
        choices=LENGTH_UNITS,
        help="unit of the hand's channels, where the stream's description gives none",
    )
    _trial_list_arguments(xdf)
    _longest_argument(xdf)
    mer = sub.add_parser(
        "merge",
        help="join dataset files into one (e.g. perception track's, one reach each)",
        description="Join dataset files with the same classes and rate into one, in the order "
        "given: perception track's one-reach files, or imports of several sessions. Who made "
        "each recording (subject) is kept where every file says, and refused where only some do.",
    )
    mer.add_argument("inputs", nargs="+", metavar="IN.npz")
    mer.add_argument("--out", required=True, metavar="OUT.npz")
    aug = sub.add_parser(
        "augment",
        help="grow any dataset (your own recordings) to N trajectories with DMP copies",
        description="Every recording is encoded as a DMP; copies perturb its start, goal and "
        "duration with spreads estimated from this dataset (scaled by augment.* in config.yaml), "
        "blend in the path shape of another person's recording of the same class "
        "(augment.shape_mix; 0 keeps the source's shape, as the paper does), and keep the "
        "source's label, subject and recording_id. Augment the training set only: "
        "validation and test sets stay real.",
    )
    aug.add_argument("input", metavar="IN.npz")
    aug.add_argument("--out", required=True, metavar="OUT.npz")
    aug.add_argument(
        "--to", required=True, type=int, metavar="N", help="trajectories in OUT, originals included"
    )
    aug.add_argument("--seed", type=int, default=0)
    aug.add_argument(
        "--plot", metavar="FILE.png", help="also draw OUT in the xy plane, the copies light"
    )
    sub_ = sub.add_parser(
        "subset",
        help="some people's recordings, e.g. to train on a few people and test on others",
    )
    sub_.add_argument("input", metavar="IN.npz")
    sub_.add_argument("--out", required=True, metavar="OUT.npz")
    sub_.add_argument("--subjects", required=True, type=int, nargs="+", metavar="S")
    sub_.add_argument(
        "--per-subject",
        type=int,
        metavar="N",
        help="N recordings of each person, spread over the classes (default: all)",
    )
    sub_.add_argument("--seed", type=int, default=0)
    sub_.add_argument(
        "--rest",
        metavar="REST.npz",
        help="also write every recording of IN that is not in OUT (e.g. a new person's other "
        "reaches, beside a few of them in OUT)",
    )
    inf = sub.add_parser(
        "info",
        help="describe a dataset file (and how other files' people differ from its)",
        description="Counts, lengths, class balance and, per person, the median reach time, "
        "start-to-end distance and start point. With further files (e.g. a few recordings of the people "
        "to be recognised), how their reaches differ from FILE's in pace and in place, with "
        "the train option that answers each difference.",
    )
    inf.add_argument("file", metavar="FILE")
    inf.add_argument("others", nargs="*", metavar="OTHER")
    trm = sub.add_parser(
        "trim",
        help="cut each recording to the hand's motion (the rest before and after it)",
        description="A lab's trials often run from a start signal to a stop signal, so each "
        "reach begins and ends with the hand still; in the cell a reach runs from onset to "
        "cessation. The motion starts where the hand is first further than --share of the "
        "start-to-end distance from where it rested and ends where it last was that far from "
        "where it came to rest, with --keep samples either side (as onset keeps 3). Labels, "
        "people, recording ids and copies are kept; a recording that reached nowhere is kept "
        "whole and counted. With --to-farthest, each recording first ends where the hand left "
        "its farthest distance from where it began (trials recorded until the hand came back).",
    )
    trm.add_argument("input", metavar="IN.npz")
    trm.add_argument("--out", required=True, metavar="OUT.npz")
    trm.add_argument(
        "--share",
        type=float,
        default=0.01,
        metavar="F",
        help="the narrowest band around a rest, as a share of the start-to-end distance (default "
        "0.01); a noisy sensor widens it by itself, to 2.5 times the noise read from the data",
    )
    trm.add_argument(
        "--keep", type=int, default=3, metavar="K", help="samples kept either side (default 3)"
    )
    trm.add_argument(
        "--to-farthest",
        action="store_true",
        help="first end each recording where the hand leaves its farthest point from where it "
        "began (trials recorded until the hand came back, which the import notes)",
    )
    trm.add_argument(
        "--split",
        action="store_true",
        help="cut each recording into its reaches first: a session recorded whole, the hand out "
        "to a target and back to its start each time (which the import notes); each reach is "
        "then cut as with --to-farthest and keeps its recording's label and person",
    )
    trm.add_argument(
        "--label-by",
        metavar="REF.npz",
        help="with --split: label each reach with the class of REF.npz (reaches in the same "
        "frame whose targets are known) whose reaches end nearest where it ends",
    )
    cel = sub.add_parser(
        "to-cell",
        help="move a lab's recordings, made at the cell's layout, into the workcell's frame",
        description="A motion-capture lab records in its own frame (its origin a metre away, "
        "y up), so a model trained there is refused in the cell. Where the recordings were made "
        "at the cell's layout, class c going to slot c, the rigid motion that takes each class's "
        "end point to its slot (raised by --fingertip-height) and the recordings' start to the "
        "start area's centre moves every sample. Refused where those points do not fit (over "
        "half the nearest slots' spacing) or where the reaches would dip below their straight "
        "line instead of rising over the table (the classes in the reverse order).",
    )
    cel.add_argument("input", metavar="IN.npz")
    cel.add_argument("--out", required=True, metavar="OUT.npz")
    cel.add_argument(
        "--order",
        metavar="C,C,...",
        help="the file's class at each slot, in the slots' order (default 0,1,2,...): e.g. "
        "3,2,1,0 where its classes count the slots the other way; OUT's classes are then the "
        "slots'",
    )
    cel.add_argument(
        "--fingertip-height",
        type=float,
        metavar="M",
        help="how far above its slot the hand ends a reach, m (default: the config's "
        "synthetic.fingertip_height, which the synthetic reaches end at)",
    )
    demo = sub.add_parser("demo", help="a few recordings per slot for replay")
    demo.add_argument("--out", required=True, metavar="FILE")
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--per-slot", type=int, default=3)
    drags = sub.add_parser(
        "drags", help="scripted mouse drags of the web app's hand, to evaluate a model on"
    )
    drags.add_argument("--out", required=True, metavar="FILE")
    drags.add_argument("--seed", type=int, default=0, help="the pointer's jitter (default 0)")
    args = parser.parse_args(argv)

    def command() -> None:
        cfg = load_config(args.config)
        if args.command == "generate":
            from hrc_viz.data.generate import generate

            start = time.perf_counter()
            report = generate(cfg, args.out, args.seed, progress=True)
            elapsed = time.perf_counter() - start
            print(f"wrote {args.out} in {elapsed:.1f} s")
            print(
                "reference (nearest class-mean prefix) accuracy on held-out test recordings, mean of the splits:"
            )
            print(
                "  "
                + "  ".join(
                    f"{int(f * 100)}%: {a:.2f}"
                    for f, a in zip(FRACTIONS, report["accuracy_at_mean"])
                )
            )
        elif args.command in ("import-csv", "import"):
            from hrc_viz.data.csv_import import (
                column_map,
                csv_files,
                ignored_columns,
                read_csv,
                where_map,
            )

            names = args.class_names.split(",") if args.class_names else None
            columns = column_map(args.columns) if args.columns is not None else None
            notes: list[str] = []
            ds = read_csv(
                args.csv,
                args.rate or cfg.camera.rate_hz,
                names,
                args.t_unit,
                args.unit,
                args.first_label,
                columns,
                notes,
                args.frame_rate,
                args.name_pattern,
                args.header_line,
                args.longest,
                args.trials_by,
                args.rest_label,
                where_map(args.where),
                args.fill_down,
                _trial_list(args),
                args.cut_at,
                args.keep_spikes,
                args.no_header,
            )
            ignored = (
                ignored_columns(
                    args.csv,
                    columns,
                    args.name_pattern,
                    args.header_line,
                    where_map(args.where),
                    args.trial_list is not None,
                    args.no_header,
                )
                if columns is not None
                else []
            )
            lines = [f"ignored columns: {', '.join(ignored)}"] if ignored else []
            _report_import(ds, args.out, csv_files(args.csv), lines + notes, _cell(cfg))
        elif args.command == "import-c3d":
            from hrc_viz.data.c3d import C3D_SUFFIXES, read_c3d
            from hrc_viz.data.csv_import import csv_files

            names = args.class_names.split(",") if args.class_names else None
            notes = []
            ds = read_c3d(
                args.c3d,
                args.rate or cfg.camera.rate_hz,
                args.marker,
                args.name_pattern,
                names,
                args.first_label,
                args.unit,
                notes,
                args.longest,
                args.cut_at,
                _trial_list(args),
                args.keep_spikes,
            )
            _report_import(ds, args.out, csv_files(args.c3d, C3D_SUFFIXES), notes, _cell(cfg))
        elif args.command == "import-xdf":
            from hrc_viz.data.csv_import import csv_files
            from hrc_viz.data.xdf import XDF_SUFFIXES, read_xdf

            names = args.class_names.split(",") if args.class_names else None
            notes = []
            ds = read_xdf(
                args.xdf,
                args.rate or cfg.camera.rate_hz,
                args.stream,
                args.channels,
                args.markers,
                args.cut_at,
                args.name_pattern,
                _trial_list(args),
                names,
                args.first_label,
                args.unit,
                notes,
                args.longest,
                args.label_marker,
                args.keep_spikes,
            )
            _report_import(ds, args.out, csv_files(args.xdf, XDF_SUFFIXES), notes, _cell(cfg))
        elif args.command == "merge":
            resolved = [Path(name).resolve() for name in args.inputs]
            twice = next((n for n, r in zip(args.inputs, resolved) if resolved.count(r) > 1), None)
            if twice is not None:
                raise DatasetError(f"{twice} is given twice: its recordings would be counted twice")
            ds = merge([(name, load(name)) for name in args.inputs])
            ds.save(args.out)
            print(info(ds, args.out))
            if ds.subject is not None:
                from hrc_viz.data.describe import people_lines

                print("\n".join(people_lines(ds)))
            if note := empty_note(ds, "no merged file has one; training needs every class"):
                print(note)
        elif args.command == "augment":
            from tqdm import tqdm

            from hrc_viz.data.augment import augment_dataset

            ds = load(args.input)
            if Path(args.out).resolve() == Path(args.input).resolve():
                raise DatasetError("--out must be another file than IN (IN is kept as it is)")
            with tqdm(total=args.to, desc="encode + augment", unit="traj") as bar:
                grown = augment_dataset(
                    ds, args.to, cfg.augment, cfg.dmp, np.random.default_rng(args.seed), bar
                )
            grown.save(args.out)
            print(info(grown, args.out))
            if args.plot:
                from hrc_viz.data.plot import plot_augmented

                title = f"{Path(args.out).name}: shape_mix {cfg.augment.shape_mix:g}"
                plot_augmented(grown, args.plot, title)
                print(f"drew {args.plot}")
        elif args.command == "subset":
            paths = {"--out": Path(args.out).resolve(), "IN": Path(args.input).resolve()}
            if paths["--out"] == paths["IN"]:
                raise DatasetError("--out must be another file than IN (IN is kept as it is)")
            if args.rest is not None and Path(args.rest).resolve() in paths.values():
                raise DatasetError("--rest must be another file than IN and --out")
            ds = load(args.input)
            keep = subset_indices(ds, args.subjects, args.per_subject, args.seed)
            rest = np.setdiff1d(np.arange(len(ds)), keep)
            if args.rest is not None and len(rest) < 1:
                raise DatasetError(
                    f"nothing is left for --rest: OUT takes all {len(ds)} recordings of IN"
                )
            part = ds.subset(keep)
            part.save(args.out)
            print(info(part, args.out))
            if args.rest is not None:
                others = ds.subset(rest)
                others.save(args.rest)
                print(info(others, args.rest))
        elif args.command == "info":
            from hrc_viz.data.cell_frame import frame_note
            from hrc_viz.data.describe import comparison_lines, people_lines
            from hrc_viz.data.trim import notes

            cell = _cell(cfg)
            ref = load(args.file)
            print(info(ref, args.file))
            print("\n".join(people_lines(ref)))
            for note in [frame_note(ref, cell, args.file), *notes(ref, args.file)]:
                if note:
                    print(note)
            for name in args.others:
                other = load(name)
                print(info(other, name))
                print("\n".join(people_lines(other)))
                for note in [frame_note(other, cell, name), *notes(other, name)]:
                    if note:
                        print(note)
                print("\n".join(comparison_lines(ref, args.file, other, name)))
        elif args.command == "trim":
            from hrc_viz.data.trim import summary, trim

            if Path(args.out).resolve() == Path(args.input).resolve():
                raise DatasetError("--out must be another file than IN (IN is kept as it is)")
            if args.label_by is not None and not args.split:
                raise DatasetError("--label-by labels the reaches --split cuts: give --split too")
            if args.split:
                from hrc_viz.data.trim import (
                    label_by_end,
                    label_summary,
                    notes,
                    split,
                    split_summary,
                )

                ref = None if args.label_by is None else load(args.label_by)
                cut = split(load(args.input), args.share, args.keep, ref)
                result, out = cut.trimmed, cut.trimmed.dataset
                print(split_summary(args.input, cut))
                if ref is not None:
                    labelled = label_by_end(out, ref)
                    out = labelled.dataset
                    print(label_summary(args.label_by, labelled))
            else:
                result = trim(load(args.input), args.share, args.keep, args.to_farthest)
                out = result.dataset
            out.save(args.out)
            print(summary(args.input, result))
            print(info(out, args.out))
            if args.split:
                for note in notes(out, args.out):
                    print(note)
        elif args.command == "to-cell":
            from hrc_viz.data.cell_frame import fit_to_cell, moved, reordered
            from hrc_viz.data.cell_frame import summary as fit_summary

            if Path(args.out).resolve() == Path(args.input).resolve():
                raise DatasetError("--out must be another file than IN (IN is kept as it is)")
            height = args.fingertip_height
            if height is None:
                height = cfg.synthetic.fingertip_height
            if not 0.0 <= height <= 1.0:
                raise DatasetError(
                    f"--fingertip-height must be 0 to 1 m above the slot, got {height}"
                )
            ds = load(args.input)
            if args.order is not None:
                try:
                    order = [int(c) for c in args.order.split(",")]
                except ValueError:
                    raise DatasetError(
                        f"--order takes class indices, comma-separated (3,2,1,0); got {args.order!r}"
                    ) from None
                ds = reordered(ds, order)
            fit = fit_to_cell(ds, _cell(cfg), height)
            out = moved(ds, fit)
            out.save(args.out)
            print(fit_summary(args.input, fit))
            print(info(out, args.out))
        elif args.command == "demo":
            from hrc_viz.data.generate import demo_set

            if args.per_slot < 1:
                raise DatasetError(f"--per-slot must be >= 1, got {args.per_slot}")
            ds = demo_set(cfg, args.seed, args.per_slot)
            ds.save(args.out)
            print(info(ds, args.out))
        elif args.command == "drags":
            from hrc_viz.data.drags import mouse_drags

            ds = mouse_drags(cfg.workcell, cfg.camera.rate_hz, args.seed)
            ds.save(args.out)
            print(info(ds, args.out))

    # ValueError: a dataset augment cannot grow (already augmented, too few samples, --to too small)
    return run_command(command, ConfigError, DatasetError, ValueError)


if __name__ == "__main__":
    raise SystemExit(main())
