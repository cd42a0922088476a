"""A trial list kept apart from the motion files (``--trial-list``, ``hrc_viz/data/trial_list.py``):
each recording's label, and its person, joined by trajectory id, file and subject; what it
refuses, and the same join for C3D files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from c3d_writer import write_c3d

from hrc_viz.data.__main__ import main
from hrc_viz.data.c3d import read_c3d
from hrc_viz.data.csv_import import ignored_columns, read_csv
from hrc_viz.data.format import DatasetError, load
from hrc_viz.data.trial_list import TrialList, trial_id

FIXTURES = Path(__file__).parent / "data" / "c3d"

TARGETS = ("left", "right", "top", "bottom")


def _recordings(seed: int = 3, people: int = 3, per_person: int = 5):
    """Reaches of ``people`` people, each numbering their trials from 1: (person, trial, target,
    rows of t, x, y, z), a reach of 0.4-0.7 s at 50 Hz towards the target's side."""
    rng = np.random.default_rng(seed)
    ends = {"left": (0, 0.3), "right": (0, -0.3), "top": (0.3, 0), "bottom": (-0.3, 0)}
    out = []
    for person in range(1, people + 1):
        for trial in range(1, per_person + 1):
            target = TARGETS[rng.integers(len(TARGETS))]
            n = int(rng.integers(20, 36))
            s = np.linspace(0, 1, n)[:, None]
            xy = np.array(ends[target]) * (3 * s**2 - 2 * s**3) + rng.normal(0, 0.002, (n, 2))
            rows = np.column_stack([np.arange(n) / 50.0, xy, np.full(n, 0.9)])
            out.append((person, trial, target, rows))
    return out


def _lines(rows) -> list[str]:
    return [f"{t:.3f},{x:.5f},{y:.5f},{z:.5f}" for t, x, y, z in rows]


def _motion(path, recordings, header: str = "subject,trajectory", person: str = "P{:02d}"):
    """The recordings' samples without their targets, a row per sample: ``header``'s two
    columns (the person, written as ``person`` formats it, and the trial), then t, x, y, z."""
    body = [f"{header},t,x,y,z"]
    for who, trial, _, rows in recordings:
        body += [f"{person.format(who)},{trial},{line}" for line in _lines(rows)]
    path.write_text("\n".join(body) + "\n")
    return path


def _reference(tmp_path, recordings):
    """The same recordings in one file with their labels and people in columns."""
    path = tmp_path / "reference.csv"
    body = ["trajectory,subject,t,x,y,z,label"]
    for person, trial, target, rows in recordings:
        body += [f"{trial},P{person:02d},{line},{target}" for line in _lines(rows)]
    path.write_text("\n".join(body) + "\n")
    return read_csv(path, 50.0)


def _same(a, b) -> None:
    assert len(a) == len(b) and list(a.class_names) == list(b.class_names)
    assert a.labels.tolist() == b.labels.tolist() and a.subject.tolist() == b.subject.tolist()
    for k in range(len(a)):
        np.testing.assert_array_equal(a.trajectory(k), b.trajectory(k))


def test_ids_compare_as_the_same_number_or_as_text_whatever_the_case():
    assert trial_id("03") == trial_id("3.0") == trial_id(" 3 ") == "3"
    assert trial_id("T3") == trial_id("t3") != trial_id("3")
    assert trial_id("2.5") != trial_id("2")


def test_a_session_file_takes_labels_from_its_trial_log_by_person_and_trial(tmp_path):
    """A motion file of three people's trials, each numbered from 1, without targets, and an
    experiment program's trial log in its own order, ids written 03 and 3.0, with columns of
    its own and a trial that was not recorded: read exactly as the file with the labels in it,
    and the note says what the list gave, what it left, and what it ignored."""
    recordings = _recordings()
    motion = _motion(tmp_path / "session.csv", recordings, "participant,trial")
    log = tmp_path / "trials.csv"
    rows = ["participant;trials.thisN;target;rt;condition"]
    order = np.random.default_rng(0).permutation(len(recordings))
    for k in order:
        person, trial, target, _ = recordings[k]
        written = f"{trial:02d}" if k % 3 == 0 else f"{trial}.0" if k % 3 == 1 else str(trial)
        rows.append(f"P{person:02d};{written};{target};0,{k};A")
    rows.append("P03;6;left;0,5;B")  # a take that failed: listed, never recorded
    log.write_text("\n".join(rows) + "\n")
    listed = TrialList(
        log, {"subject": "participant", "trajectory": "trials.thisN", "label": "target"}
    )
    notes: list[str] = []
    columns = {"trajectory": "trial", "subject": "participant"}
    ds = read_csv(motion, 50.0, columns=columns, notes=notes, trial_list=listed)
    _same(ds, _reference(tmp_path, recordings))
    assert (
        "trials.csv: gave each recording its label; 1 of its 16 trials "
        "matches no recording (line 17)" in notes
    )
    assert "trials.csv: ignored its columns rt, condition" in notes
    assert ignored_columns(motion, columns, listed=True) == []  # --columns: none ignored
    # the same person's trial in two rows of the list is refused, naming both lines
    log.write_text("\n".join(rows + ["P01;1.0;top;0,1;A"]) + "\n")
    with pytest.raises(DatasetError, match=r"trials.csv line 18 \(--trial-list\): lists the "
                       r"trial of line \d+ again \(subject 'P01', trajectory '1.0'\)"):  # fmt: skip
        TrialList(log, {"subject": "participant", "trajectory": "trials.thisN", "label": "target"})


def test_one_psychopy_data_file_per_person_counting_trials_from_0(tmp_path):
    """PsychoPy writes a data file per person: the practice loop's rows first (their
    trials.thisN empty), then trials.thisN from 0, while the motion file counts takes from 1.
    A folder of such files is one list: with --trial-list-offset 1 the session reads exactly
    as the file with the labels in it, and the practice rows are left out and counted; without
    it, the refusal names the offset."""
    recordings = _recordings(seed=6, people=2, per_person=4)
    motion = _motion(tmp_path / "session.csv", recordings)
    logs = tmp_path / "psychopy"
    logs.mkdir()
    for person in (1, 2):
        rows = ["practice.thisN,trials.thisN,target,participant,key_resp.rt"]
        rows += [f"{k},,left,P{person:02d},0.5" for k in range(2)]  # the practice loop
        rows += [
            f",{trial - 1},{target},P{person:02d},0.4"
            for p, trial, target, _ in recordings
            if p == person
        ]
        (logs / f"P{person:02d}_reach_2026-12-01.csv").write_text("\n".join(rows) + "\n")
    columns = {"trajectory": "trials.thisN", "label": "target", "subject": "participant"}
    notes: list[str] = []
    ds = read_csv(motion, 50.0, notes=notes, trial_list=TrialList(logs, columns, offset=1))
    _same(ds, _reference(tmp_path, recordings))
    assert notes[:3] == [
        "the 2 trial lists: gave each recording its label, their ids +1 (--trial-list-offset)",
        "the 2 trial lists: left out 4 rows naming no trial (no trajectory; another loop's rows, "
        "or notes: P01_reach_2026-12-01.csv lines 2, 3; P02_reach_2026-12-01.csv lines 2, 3)",
        "the 2 trial lists: ignored their columns practice.thisN, key_resp.rt",
    ]
    with pytest.raises(DatasetError, match=r"trajectory '4' of subject 'P01' is not in the trial "
                       r"list the 2 trial lists .*the list counts its trials from 0, as PsychoPy's "
                       r"trials.thisN does: .* --trial-list-offset 1 adds 1"):  # fmt: skip
        read_csv(motion, 50.0, trial_list=TrialList(logs, columns))
    (logs / "P03.csv").write_text("trials.thisN,target\n0,left\n")
    with pytest.raises(DatasetError, match=r"P03.csv line 1 \(--trial-list\): no column "
                       r"'participant' for subject \(--trial-list-columns subject=participant\)"):  # fmt: skip
        TrialList(logs, columns)
    (tmp_path / "a.csv").write_text("trajectory,label,subject\n1,left,1\n")
    (tmp_path / "b.csv").write_text("trajectory,label\n2,left\n")
    with pytest.raises(DatasetError, match=r"a.csv and .*b.csv have different columns "
                       r"\(label,subject,trajectory and label,trajectory\)"):  # fmt: skip
        TrialList([tmp_path / "a.csv", tmp_path / "b.csv"])


def _session(recordings, rest: int = 15):
    """The recordings of one person as one continuous session at 50 Hz, each after ``rest``
    samples of the hand still at its start, t in ms from 1000: the session's rows, and each
    reach's rows with its first and last t."""
    rows, spans = [], []
    t = 1000.0
    for _, _, _, reach in recordings:
        for _ in range(rest):
            rows.append((t, *reach[0, 1:]))
            t += 20.0
        first = t
        for sample in reach:
            rows.append((t, *sample[1:]))
            t += 20.0
        spans.append((first, t - 20.0))
    return rows, spans


def _write_rows(path, header: str, rows) -> None:
    lines = [f"{t:.0f},{x:.5f},{y:.5f},{z:.5f}" for t, x, y, z in rows]
    path.write_text(header + "\n" + "\n".join(lines) + "\n")


def test_a_continuous_session_is_cut_at_the_times_its_trial_log_gives(tmp_path):
    """A session recorded whole (t in ms), with a trial log giving each trial's onset and
    offset in the same clock: each trial is the rows from its start to its end, read exactly
    as those rows written with their labels, and the rest between is left out and counted;
    without an end column a trial runs to the next one's start."""
    recordings = _recordings(seed=9, people=1, per_person=5)
    rows, spans = _session(recordings)
    motion = tmp_path / "stream.csv"
    _write_rows(motion, "t,x,y,z", rows)
    log = tmp_path / "log.csv"
    log.write_text("onset,offset,target\n" + "".join(
        f"{a:.0f},{b + 10:.0f},{g}\n" for (a, b), (_, _, g, _) in zip(spans, recordings)))  # fmt: skip
    columns = {"start": "onset", "end": "offset", "label": "target"}
    reference = tmp_path / "reference.csv"
    body = ["trajectory,t,x,y,z,label"]
    for k, ((a, b), (_, _, g, _)) in enumerate(zip(spans, recordings)):
        body += [f"{k},{t:.0f},{x:.5f},{y:.5f},{z:.5f},{g}" for t, x, y, z in rows if a <= t <= b]
    reference.write_text("\n".join(body) + "\n")
    notes: list[str] = []
    ds = read_csv(motion, 50.0, t_unit="ms", notes=notes, trial_list=TrialList(log, columns))
    want = read_csv(reference, 50.0, t_unit="ms")
    assert len(ds) == 5 and [ds.class_names[k] for k in ds.labels] == [
        g for _, _, g, _ in recordings
    ]
    for k in range(5):
        np.testing.assert_array_equal(ds.trajectory(k), want.trajectory(k))
    assert notes[0] == (
        "log.csv: cut the motion files into 5 trials at its trials' times (start and end), and "
        "gave each its label; left out 75 rows outside every trial"
    )
    # without an end, each trial runs to the next start, the last to the file's end
    log.write_text("onset,target\n" + "".join(
        f"{a:.0f},{g}\n" for (a, _), (_, _, g, _) in zip(spans, recordings)))  # fmt: skip
    ds = read_csv(
        motion,
        50.0,
        t_unit="ms",
        trial_list=TrialList(log, {"start": "onset", "label": "target"}),
    )
    ends = [a for a, _ in spans[1:]] + [rows[-1][0] + 20]
    assert [len(ds.trajectory(k)) for k in range(5)] == [
        round((e - a) / 20) for (a, _), e in zip(spans, ends)
    ]
    # the times' refusals: overlapping trials, an end before the start, a time not a number
    for text, match in [
        ("onset,offset,target\n1000,1500,a\n1400,1800,b\n", r"log.csv line 3 \(--trial-list\): "
         r"its trial starts at 1400, before the trial of .*log.csv line 2 ends \(1500\)"),
        ("onset,offset,target\n1000,900,a\n", r"line 2 \(--trial-list\): ends at 900, not after "
         r"it starts \(1000\)"),
        ("onset,offset,target\nsoon,1500,a\n", r"line 2 \(--trial-list\): start 'soon' is "
         r"neither a number nor a clock time, as .*stream.csv's t is read"),
    ]:  # fmt: skip
        log.write_text(text)
        with pytest.raises(DatasetError, match=match):
            read_csv(motion, 50.0, t_unit="ms", trial_list=TrialList(log, columns))
    log.write_text("onset,offset,target\n1000,1500,a\n")
    second = tmp_path / "stream2.csv"
    second.write_text(motion.read_text())
    with pytest.raises(DatasetError, match=r"gives its trials' times \(start\) and no file: with "
                       r"2 motion files, give each trial's file there"):  # fmt: skip
        read_csv([motion, second], 50.0, t_unit="ms", trial_list=TrialList(log, columns))
    second.write_text("trajectory,t,x,y,z\n1,1000,0,0,0\n1,1020,0,0,0\n")
    with pytest.raises(DatasetError, match=r"stream2.csv: the trial list .* cuts a session at "
                       r"its trials' times \(start\), and this file has a trajectory column"):  # fmt: skip
        read_csv(second, 50.0, t_unit="ms", trial_list=TrialList(log, columns))
    with pytest.raises(DatasetError, match=r"gives its trials' times \(start\): a C3D file is cut "
                       r"at the events it marks \(--cut-at\)"):  # fmt: skip
        read_c3d(
            FIXTURES / "reach_float.c3d", 50.0, "RFIN", None, trial_list=TrialList(log, columns)
        )


def test_sessions_of_several_people_are_cut_at_each_persons_trial_times(tmp_path):
    """Two people's sessions, one file each, and one log naming each trial's file, its person
    and its times as clock times: each person's trials from their own file, read exactly as
    the reference of their rows."""
    recordings = _recordings(seed=10, people=2, per_person=3)
    log_rows = ["file,participant,onset,offset,target"]
    body = ["trajectory,subject,t,x,y,z,label"]
    files = []
    for person in (1, 2):
        mine = [r for r in recordings if r[0] == person]
        rows, spans = _session(mine)
        path = tmp_path / f"P{person}_stream.csv"
        clock = lambda ms: f"2026-12-01T10:{int(ms // 60000):02d}:{ms % 60000 / 1000:06.3f}"  # noqa: E731
        path.write_text("time,x,y,z\n" + "".join(
            f"{clock(t)},{x:.5f},{y:.5f},{z:.5f}\n" for t, x, y, z in rows))  # fmt: skip
        files.append(path)
        for (a, b), (_, trial, g, _) in zip(spans, mine):
            log_rows.append(f"P{person}_stream.csv,P0{person},{clock(a)},{clock(b + 10)},{g}")
            body += [f"{trial},P0{person},{t / 1000:.3f},{x:.5f},{y:.5f},{z:.5f},{g}"
                     for t, x, y, z in rows if a <= t <= b]  # fmt: skip
    log = tmp_path / "log.csv"
    log.write_text("\n".join(log_rows[:1] + log_rows[:0:-1]) + "\n")  # in another order
    reference = tmp_path / "reference.csv"
    reference.write_text("\n".join(body) + "\n")
    columns = {"subject": "participant", "start": "onset", "end": "offset", "label": "target"}
    ds = read_csv(files, 50.0, columns={"t": "time"}, trial_list=TrialList(log, columns))
    _same(ds, read_csv(reference, 50.0))


def test_a_folder_of_one_file_per_trial_takes_label_and_person_from_a_list_of_file_names(tmp_path):
    """One file per trial in a folder per person (each person's trial1.csv, ...), and a list
    written on Windows naming each take's C3D by its full path, in its own order, with who made
    it: each file is matched by its name without the suffix and the folders above it, and
    reads exactly as the file with labels and people in columns."""
    recordings = _recordings(seed=5, people=2, per_person=4)
    for person, trial, _, rows in recordings:
        folder = tmp_path / "export" / f"P{person:02d}"
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"trial{trial}.csv").write_text("t,x,y,z\n" + "\n".join(_lines(rows)) + "\n")
    log = tmp_path / "log.csv"
    entries = [
        f"C:\\Lab\\Takes\\p{person:02d}\\Trial{trial}.c3d,P{person:02d},{target}"
        for person, trial, target, _ in recordings
    ]
    log.write_text("file,subject,label\n" + "\n".join(reversed(entries)) + "\n")
    notes: list[str] = []
    files = sorted((tmp_path / "export").rglob("*.csv"))  # P01's, then P02's, as recorded
    ds = read_csv(files, 50.0, notes=notes, trial_list=TrialList(log))
    _same(ds, _reference(tmp_path, recordings))
    assert "log.csv: gave each recording its label and subject" in notes
    # without the folders, P01's trial1 and P02's trial1 are one name: refused, not guessed
    log.write_text("file,label\n" + "\n".join(f"trial{t}.c3d,{g}" for _, t, g, _ in recordings))
    with pytest.raises(DatasetError, match=r"log.csv line 6 \(--trial-list\): lists the trial "
                       r"of line 2 again \(file 'trial1.c3d'\)"):  # fmt: skip
        TrialList(log)
    log.write_text("file,label\n" + "\n".join(f"trial{t}.c3d,{g}" for _, t, g, _ in recordings[:4]))
    with pytest.raises(DatasetError, match=r"P02/trial1.csv both match the trial list's file "
                       r"'trial1.c3d' \(.*log.csv line 2\): give their folders there"):  # fmt: skip
        read_csv(files, 50.0, trial_list=TrialList(log))


def test_a_trial_list_that_does_not_fit_the_files_is_refused_saying_why(tmp_path):
    motion = tmp_path / "m.csv"
    motion.write_text(
        "trajectory,subject,t,x,y,z\n1,1,0,0,0,0\n1,1,0.1,0.1,0,0\n2,1,0,0,0,0\n2,1,0.1,0,0.1,0\n"
    )
    log = tmp_path / "log.csv"

    def refused(list_text: str, match: str, **kwargs) -> None:
        log.write_text(list_text)
        with pytest.raises(DatasetError, match=match):
            read_csv(motion, 10.0, trial_list=TrialList(log), **kwargs)

    # a recording the list does not name, by its id and person
    refused(
        "trajectory,subject,label\n1,1,a\n1,2,b\n",
        r"m.csv line 4: trajectory '2' of subject '1' is not in the trial list .*log.csv "
        r"\(its ids include '1', compared as text or as the same number\)",
    )
    # an empty label, with the merged-cells hint; with --fill-down it comes from the row above
    refused("trajectory,subject,label\n1,1,a\n2,1,\n", r"log.csv line 3 \(--trial-list\): "
            r"empty label \(where a spreadsheet .* --fill-down takes it from the row above\)")  # fmt: skip
    filled = read_csv(motion, 10.0, trial_list=TrialList(log, fill_down=True))
    assert filled.labels.tolist() == [0, 0] and list(filled.class_names) == ["a"]
    # a label in both, or named by --name-pattern too; trials found without ids
    motion.write_text("trajectory,t,x,y,z,label\n1,0,0,0,0,a\n1,0.1,0.1,0,0,a\n")
    refused("trajectory,label\n1,a\n", r"line 1: label is both a column of the file and a "
            r"column of the trial list \(--trial-list\): drop one")  # fmt: skip
    refused("trajectory,label\n1,a\n", "--name-pattern reads the label",
            name_pattern=r"(?P<label>m)")  # fmt: skip
    refused("trajectory,label\n1,a\n", "--trials-by finds trials without ids", trials_by="time")
    # a list for two people, and a file that does not say whose
    motion.write_text("trajectory,t,x,y,z\n1,0,0,0,0\n1,0.1,0.1,0,0\n")
    refused(
        "trajectory,subject,label\n1,1,a\n1,2,b\n",
        r"m.csv line 2: the trial list lists this trial for 2 people \(.*log.csv lines 2, 3\), and the "
        "motion file does not say whose it is: give it a subject column",
    )
    # a file with no trajectory column, and a list of ids
    motion.write_text("t,x,y,z\n0,0,0,0\n0.1,0.1,0,0\n")
    refused("trajectory,label\n1,a\n", r"names trials by their trajectory id, and this file has "
            r"none \(no trajectory column\): give the list a file column")  # fmt: skip
    refused("file,label\nother.csv,a\n", r"m.csv is not in the trial list .*log.csv \(its file "
            r"column names 1 files, e.g. 'other.csv'")  # fmt: skip
    # the list's own header
    for text, match in [
        ("trial,label\n1,a\n", r"log.csv line 1 \(--trial-list\): no column file or trajectory"),
        ("file,target\nm.csv,a\n", r"no column label; a trial list names label and file"),
        ("file,label\n", r"no trials after its header"),
        ("file,label\nm.csv,a,3\n", r"line 2 \(--trial-list\): expected 2 fields"),
    ]:
        log.write_text(text)
        with pytest.raises(DatasetError, match=match):
            TrialList(log)
    with pytest.raises(DatasetError, match=r"no column 'goal' for label \(--trial-list-columns "):
        TrialList(log, {"label": "goal"})
    with pytest.raises(DatasetError, match=r"'t' is not a column of a trial list"):
        TrialList(log, {"t": "time"})
    with pytest.raises(DatasetError, match="trial list not found"):
        TrialList(tmp_path / "none.csv")


def test_c3d_files_and_a_sessions_trials_take_their_labels_from_a_trial_list(tmp_path):
    """Each C3D file's label from the list's row of its name (the person still from its
    name); a session cut at its events, each trial by its number in the file."""
    from test_c3d import _session_c3d

    rng = np.random.default_rng(4)
    order = [2, 0, 3, 1]
    path, traj, spans, _ = _session_c3d(tmp_path, rng, order, stops=True)
    log = tmp_path / "log.csv"
    log.write_text("file,trajectory,label\n" + "".join(
        f"P02_session,{k + 1},{TARGETS[c]}\n" for k, c in enumerate(order)))  # fmt: skip
    notes: list[str] = []
    ds = read_c3d(path, 30.0, "RFIN", r"P(?P<subject>[0-9]+)_", notes=notes, cut_at="Start,Stop",
                  trial_list=TrialList(log))  # fmt: skip
    assert [ds.class_names[k] for k in ds.labels] == [TARGETS[c] for c in order]
    assert ds.subject.tolist() == [2] * 4
    for k, (a, b) in enumerate(spans):
        np.testing.assert_allclose(ds.trajectory(k), traj[a:b], atol=1e-5)
    assert "log.csv: gave each recording its label" in notes
    with pytest.raises(DatasetError, match=r"names trials by trajectory id, and a C3D file is one "
                       r"trial unless cut at the events it marks \(--cut-at\)"):  # fmt: skip
        read_c3d(path, 30.0, "RFIN", None, trial_list=TrialList(log))
    # one file per trial, its label and person from the list by file name
    xyz = np.linspace([0, 0, 0], [300, 100, 0], 20)[:, None]
    (tmp_path / "takes").mkdir()
    for name in ("a1.c3d", "a2.c3d"):
        write_c3d(tmp_path / "takes" / name, xyz, ["RFIN"], rate=100.0)
    log.write_text("file,label,subject\na2,right,7\na1,left,5\n")
    ds = read_c3d(tmp_path / "takes", 50.0, "RFIN", None, trial_list=TrialList(log))
    assert [ds.class_names[k] for k in ds.labels] == ["left", "right"]
    assert ds.subject.tolist() == [5, 7]
    with pytest.raises(DatasetError, match=r"does not say which target .* or a list of the "
                       r"trials that gives each file's label \(--trial-list\)"):  # fmt: skip
        read_c3d(tmp_path / "takes", 50.0, "RFIN", r"a(?P<subject>[0-9])")
    # one session and a list of its trials' numbers alone; with two files, whose trial 1?
    log.write_text("trajectory,label\n" + "".join(f"{k + 1},{TARGETS[c]}\n" for k, c in
                                                  enumerate(order)))  # fmt: skip
    ds = read_c3d(path, 30.0, "RFIN", None, cut_at="Start,Stop", trial_list=TrialList(log))
    assert [ds.class_names[k] for k in ds.labels] == [TARGETS[c] for c in order]
    with pytest.raises(DatasetError, match=r"log.csv has no file column: with 2 C3D files, each "
                       r"trial is named by its file"):  # fmt: skip
        read_c3d(tmp_path / "takes", 30.0, "RFIN", None, cut_at="Start", trial_list=TrialList(log))


def test_the_cli_reads_a_trial_list_as_the_readme_shows(tmp_path, capsys):
    recordings = _recordings(seed=8, people=2, per_person=3)
    motion = _motion(tmp_path / "motion.csv", recordings, person="{}")
    log = tmp_path / "trials.csv"
    log.write_text("participant,trial,target\n" + "".join(
        f"{p},{t},{g}\n" for p, t, g, _ in recordings))  # fmt: skip
    out = tmp_path / "lab.npz"
    argv = ["import-csv", str(motion), "--out", str(out), "--rate", "50", "--trial-list",
            str(log), "--trial-list-columns", "subject=participant,trajectory=trial,label=target"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "trials.csv: gave each recording its label" in printed
    ds = load(out)
    assert [ds.class_names[k] for k in ds.labels] == [g for _, _, g, _ in recordings]
    assert main(argv[:-2] + ["--trial-list-columns", "goal=target"]) != 0
    assert "--trial-list-columns: 'goal' is not a column of a trial list" in capsys.readouterr().err
