"""XDF import (``hrc_viz/data/xdf.py``): LabRecorder's files of Lab Streaming Layer streams,
written by the tests' own writer after the format's specification (``tests/xdf_writer.py``):
every channel format, time stamps left out, clock offsets, a session cut at its markers,
and what is refused."""

from __future__ import annotations

import gzip

import numpy as np
import pytest
from xdf_writer import DTYPES, XdfStream, write_xdf

from hrc_viz.data.__main__ import main
from hrc_viz.data.csv_import import read_csv
from hrc_viz.data.format import DatasetError, load
from hrc_viz.data.trial_list import TrialList
from hrc_viz.data.xdf import clock_line, read_recording, read_xdf, synced

TARGETS = ("left", "right", "top")


@pytest.mark.parametrize("fmt", ["int8", "int16", "int32", "int64", "float32", "double64"])
def test_every_channel_format_and_its_time_stamps_read_as_written(tmp_path, fmt):
    """Values exactly; a sample written without a time stamp comes 1 / nominal rate after the
    one before, across chunks; a string stream beside it, chunks interleaved."""
    rng = np.random.default_rng(1)
    n = 70
    if fmt in ("float32", "double64"):
        values = rng.normal(0, 100, (n, 4))
    else:
        info = np.iinfo(DTYPES[fmt])
        values = rng.integers(info.min, info.max, (n, 4), endpoint=True).astype(DTYPES[fmt])
    stamps = 1000.5 + np.arange(n) / 50.0 + rng.normal(0, 1e-4, n)
    stamped = rng.random(n) < 0.5
    stamped[0] = True
    texts = [f"marker {k} é" for k in range(9)]
    path = write_xdf(tmp_path / "a.xdf", [
        XdfStream(3, "Numbers", "MoCap", fmt, 50.0, values, stamps, stamped=stamped),
        XdfStream(7, "Words", "Markers", "string", 0.0, texts, np.sort(rng.uniform(1000, 1001, 9))),
    ])  # fmt: skip
    rec = read_recording(path)
    numbers, words = rec.streams[3], rec.streams[7]
    assert (numbers.name, numbers.type, numbers.channels, numbers.rate_hz) == (
        "Numbers",
        "MoCap",
        4,
        50.0,
    )
    assert numbers.values.dtype == np.dtype(DTYPES[fmt])
    np.testing.assert_array_equal(numbers.values, values.astype(DTYPES[fmt]))
    deduced = stamps.copy()
    for k in range(1, n):
        if not stamped[k]:
            deduced[k] = deduced[k - 1] + 1 / 50.0
    np.testing.assert_array_equal(numbers.stamps, deduced)
    assert [w[0] for w in words.values] == texts and rec.cut_short_at is None


def test_x_y_z_channels_of_one_name_are_found_for_the_hint():
    from hrc_viz.data.xdf import _triples

    labels = ["Frame", "RFIN.x", "RFIN.y", "RFIN.z", "hand X", "hand Y", "hand Z", "Wrist_X"]
    assert _triples(labels) == [("RFIN.x", "RFIN.y", "RFIN.z"), ("hand X", "hand Y", "hand Z")]


def test_cut_at_parts_start_and_stop_at_a_comma_outside_brackets():
    from hrc_viz.data.xdf import cut_patterns

    start, stop = cut_patterns(r"trial_start_(?P<label>[a-z,]{1,8}),trial_end")
    assert start.pattern == r"trial_start_(?P<label>[a-z,]{1,8})" and stop.pattern == "trial_end"
    assert cut_patterns("trial_start")[1] is None
    with pytest.raises(DatasetError, match="--cut-at takes START or START,STOP"):
        cut_patterns("a,b,c")


def test_clock_offsets_move_a_stream_into_the_recorders_clock():
    """A drifting offset is a line; a measurement the network delayed is left out."""
    t = np.linspace(0, 600, 61)
    offsets = list(zip(t, -3.2 + 2e-6 * t))
    offsets[20] = (t[20], -3.2 + 0.05)  # one measurement far off
    a, b = clock_line(offsets)
    assert abs(a + 3.2) < 1e-9 and abs(b - 2e-6) < 1e-12
    assert clock_line([(5.0, 0.25)]) == (0.25, 0.0) and clock_line([]) == (0.0, 0.0)


def _session(tmp_path, rng, order, name="P04_session.xdf", offset=-3.2, no_end=None, apart=False,
             reset=False):  # fmt: skip
    """A mocap stream at 120 Hz (jittered stamps; hand, elbow in mm; the hand lost for a few
    frames, and once streamed as 0, 0, 0) and a marker stream from another computer, whose
    clock plus ``offset`` is the recorder's: ``trial_start_<target>`` at each reach's first
    frame, ``trial_end`` at its last; returns the path, the mocap rows (t in the recorder's
    clock, x, y, z in mm) and each reach's first and last row."""
    home = np.array([600.0, 1100.0, 900.0])
    ends = {"left": (400, 200, 0), "right": (400, -200, 0), "top": (300, 0, 200)}
    rows, spans = [], []
    for c in order:
        for _ in range(40):  # rest
            rows.append(home + rng.normal(0, 0.3, 3))
        tau = np.linspace(0, 1, 121)[:, None]  # 1 s, minimum jerk
        path = home + (10 * tau**3 - 15 * tau**4 + 6 * tau**5) * np.array(ends[TARGETS[c]])
        spans.append((len(rows), len(rows) + len(path) - 1))
        rows += list(path)
    rows += [home] * 40
    xyz = np.array(rows)
    lost = spans[1 % len(spans)][0]
    xyz[lost + 10 : lost + 14] = np.nan  # lost for 4 frames inside reach 2 (or the only one)
    xyz[spans[0][0] + 20] = 0.0  # streamed as the origin
    n = len(xyz)
    t = 52000.0 + np.arange(n) / 120.0 + rng.normal(0, 2e-4, n)
    values = np.column_stack([xyz, xyz * 0.9])
    labels = ["Hand_X", "Hand_Y", "Hand_Z", "Elbow_X", "Elbow_Y", "Elbow_Z"]
    marks, mark_t = [], []
    for k, (c, (a, b)) in enumerate(zip(order, spans)):
        marks += [f"trial_start_{TARGETS[c]}", "trial_end", "fixation"]
        mark_t += [t[a] - 1e-5 - offset, t[b] + 1e-5 - offset, t[b] + 0.1 - offset]
        if apart:  # the target in a marker of its own, just after a bare start
            marks[-3:-2] = ["trial_start", f"target_{TARGETS[c]}"]
            mark_t[-3:-2] = [mark_t[-3], mark_t[-3] + 0.05]
            if k == 0:  # and, in the first trial, a later one that names another target
                marks.insert(-2, "target_bottom")
                mark_t.insert(-2, mark_t[-4] + 0.5)
        if k == no_end:  # the experiment program missed this trial's end marker
            del marks[-2], mark_t[-2]
    mocap_offsets = [(52000.0, 0.0), (52100.0, 0.0)]
    stamps = t.copy()
    if reset:  # the mocap computer restarts between reaches 2 and 3: its clock begins at 7 s
        r, shift = spans[2][0] - 20, 52000.0 - 7.0
        stamps[r:] -= shift
        mocap_offsets = [(52000.0, 0.0), (t[r - 1], 0.0), (t[r] - shift + 0.5, shift),
                         (t[-1] - shift, shift)]  # fmt: skip
    mocap = XdfStream(1, "Mocap", "MoCap", "float32", 120.0, values, stamps, labels,
                      ["millimeters"] * 6, offsets=mocap_offsets)  # fmt: skip
    markers = XdfStream(2, "PsychoPyMarkers", "Markers", "string", 0.0, marks, np.array(mark_t),
                        offsets=[(52000.0, offset), (52050.0, offset), (52100.0, offset)])  # fmt: skip
    path = write_xdf(tmp_path / name, [mocap, markers])
    stamps = synced(read_recording(path).streams[1])  # as stored, in the recorder's clock
    stored = read_recording(path).streams[1].values[:, :3].astype(float)
    return path, np.column_stack([stamps, stored]), spans


def _reference(tmp_path, rows, spans, order):
    """The same reaches, as a CSV of their rows, read by import-csv."""
    path = tmp_path / "reference.csv"
    lines = ["trajectory,t,x,y,z,label"]
    for k, (a, b) in enumerate(spans):
        lines += [
            f"{k},{','.join(repr(float(v)) for v in r)},{TARGETS[order[k]]}"
            for r in rows[a : b + 1]
        ]
    path.write_text("\n".join(lines) + "\n")
    return read_csv(path, 30.0, unit="mm")


def test_a_session_is_cut_at_its_markers_in_the_recorders_clock(tmp_path):
    """Each trial from its start marker to its end marker, the markers' computer 3.2 s behind
    the recorder's: the same reaches, to 1e-9, as their rows imported from a CSV, labelled by
    the start markers' text; the rest between and the fixation markers left out."""
    rng = np.random.default_rng(5)
    order = [0, 2, 1, 1, 0]
    path, rows, spans = _session(tmp_path, rng, order)
    notes: list[str] = []
    ds = read_xdf(path, 30.0, "Mocap", "hand_x,HAND_Y,Hand_Z", None,
                  r"trial_start_(?P<label>\w+),trial_end", r"P(?P<subject>[0-9]+)_", notes=notes)  # fmt: skip
    want = _reference(tmp_path, rows, spans, order)
    assert len(ds) == 5 and list(ds.class_names) == list(want.class_names)
    assert ds.labels.tolist() == want.labels.tolist() and ds.subject.tolist() == [4] * 5
    for k in range(5):
        np.testing.assert_allclose(ds.trajectory(k), want.trajectory(k), atol=1e-9)
    assert np.isnan(ds.trajectory(1)).any() and np.isnan(ds.trajectory(0)).any()  # lost, origin
    cut = f"{path}: cut at the markers (trial_start_(?P<label>\\w+),trial_end) into 5 trials; "
    assert any(n.startswith(cut) for n in notes)
    assert any(
        "the hand from channels Hand_X, Hand_Y, Hand_Z of stream 'Mocap', cut at 5 markers of "
        "stream 'PsychoPyMarkers'; clocks moved into the recorder's: 'Mocap' +0.0000 s, "
        "'PsychoPyMarkers' -3.2000 s" in n
        for n in notes
    )
    # without the clock offsets, the markers land 3.2 s off and cut other samples
    rec = read_recording(path)
    assert abs(synced(rec.streams[2])[0] - rec.streams[2].stamps[0] + 3.2) < 1e-9
    # a start without its end (the next start first) is left out, and counted
    path, _, _ = _session(tmp_path, rng, order, name="P04_b.xdf", no_end=2)
    notes = []
    lost = read_xdf(path, 30.0, "Mocap", "Hand_X,Hand_Y,Hand_Z", None,
                    r"trial_start_(?P<label>\w+),trial_end", notes=notes)  # fmt: skip
    assert len(lost) == 4 and [lost.class_names[k] for k in lost.labels] == [
        TARGETS[c] for k, c in enumerate(order) if k != 2
    ]
    assert any(n.endswith("; 1 start marker had no stop before the next start, left out")
               for n in notes)  # fmt: skip
    with pytest.raises(DatasetError, match=r"no trial has its start \('trial_start_.*'\) and its "
                       r"stop \('never'\)"):  # fmt: skip
        read_xdf(path, 30.0, "Mocap", "#1,#2,#3", None, r"trial_start_(?P<label>\w+),never")
    ds_to_next = read_xdf(path, 30.0, "Mocap", "#1,#2,#3", None, r"trial_start_(?P<label>\w+)")
    assert len(ds_to_next) == 5 and len(ds_to_next.trajectory(0)) > len(ds.trajectory(0))


def test_a_target_in_a_marker_of_its_own_inside_each_trial_labels_it(tmp_path):
    """A program that sends trial_start, then target_<slot>: --label-marker reads the target
    from the first marker inside each trial that matches, the same trials as a start marker
    that carries it (the first trial's later target_bottom does not change it); a trial
    without one is refused with the markers it has."""
    order = [1, 0, 2]
    together, _, _ = _session(tmp_path, np.random.default_rng(9), order, name="P01_a.xdf")
    apart, _, _ = _session(tmp_path, np.random.default_rng(9), order, name="P01_b.xdf", apart=True)
    hand = "Hand_X,Hand_Y,Hand_Z"
    want = read_xdf(together, 30.0, "Mocap", hand, None, r"trial_start_(?P<label>\w+),trial_end")
    got = read_xdf(apart, 30.0, "Mocap", hand, None, "trial_start,trial_end",
                   label_marker=r"target_(?P<label>\w+)")  # fmt: skip
    assert [got.class_names[k] for k in got.labels] == [TARGETS[c] for c in order]
    for k in range(3):
        np.testing.assert_array_equal(got.trajectory(k), want.trajectory(k))
    with pytest.raises(DatasetError, match=r"trial 1 \(from .*\): no marker of stream "
                       r"'PsychoPyMarkers' inside it matches --label-marker 'goal_\(\?P<label>.\+\)'"
                       r"; its markers there: 'trial_start', 'target_right', 'target_bottom'$"):  # fmt: skip
        read_xdf(apart, 30.0, "Mocap", hand, None, "trial_start,trial_end",
                 label_marker="goal_(?P<label>.+)")  # fmt: skip
    with pytest.raises(DatasetError, match=r"--label-marker both give it"):
        read_xdf(together, 30.0, "Mocap", hand, None, r"trial_start_(?P<label>\w+)",
                 label_marker="target_(?P<label>.+)")  # fmt: skip
    with pytest.raises(DatasetError, match=r"--label-marker 'target_.+' must read the target"):
        read_xdf(apart, 30.0, "Mocap", hand, None, "trial_start", label_marker="target_.+")


def test_files_of_one_trial_each_by_name_or_trial_list_and_a_file_cut_short(tmp_path):
    rng = np.random.default_rng(6)
    path, rows, spans = _session(tmp_path, rng, [2], name="P07_T2.xdf")
    ds = read_xdf(path, 30.0, "MoCap", "Hand_X,Hand_Y,Hand_Z", None, None,
                  r"P(?P<subject>[0-9]+)_T(?P<label>[0-9]+)")  # fmt: skip
    assert ds.subject.tolist() == [7] and len(ds) == 1 and ds.class_names[ds.labels[0]] == "2"
    # a trial list by file and trial number labels the trials of a session cut at its markers
    session, session_rows, _ = _session(tmp_path, rng, [0, 1], name="P05_s.xdf")
    log = tmp_path / "log.csv"
    log.write_text("file,trajectory,label\nP05_s,1,one\nP05_s,2,two\n")
    notes: list[str] = []
    ds = read_xdf(session, 30.0, "Mocap", "Hand_X,Hand_Y,Hand_Z", "PsychoPyMarkers",
                  "trial_start_.*,trial_end", trial_list=TrialList(log), notes=notes)  # fmt: skip
    assert [ds.class_names[k] for k in ds.labels] == ["one", "two"]
    assert "log.csv: gave each recording its label" in notes
    # a file cut short is read up to its last whole chunk, and said
    raw = session.read_bytes()
    cut = tmp_path / "P05_cut.xdf"
    cut.write_bytes(raw[: len(raw) - 900])
    rec = read_recording(cut)
    assert rec.cut_short_at is not None and 0 < len(rec.streams[1].stamps) < len(session_rows)
    notes = []
    read_xdf(cut, 30.0, "Mocap", "Hand_X,Hand_Y,Hand_Z", None, r"trial_start_(?P<label>\w+)",
             notes=notes)  # fmt: skip
    assert any(f"ends inside a chunk at byte {rec.cut_short_at}" in n for n in notes)


def test_what_an_xdf_import_refuses_names_the_problem(tmp_path):
    rng = np.random.default_rng(7)
    path, _, _ = _session(tmp_path, rng, [0])
    hand = "Hand_X,Hand_Y,Hand_Z"
    label = r"trial_start_(?P<label>\w+)"
    for kwargs, match in [
        ({"stream": "Kinect", "channels": hand, "cut_at": label},
         r"no stream named 'Kinect': give the hand's stream with --stream NAME .* it holds #1 "
         r"'Mocap' \(type MoCap, 6 float32 channels, at 120 Hz, \d+ samples\); #2 "
         r"'PsychoPyMarkers' \(type Markers, 1 string channel, irregular"),
        ({"stream": "Mocap", "cut_at": label}, r"stream 'Mocap' has 6 channels; give the hand's "
         r"x, y, z with --channels X,Y,Z \(labels or #positions\), e.g. --channels "
         r"Hand_X,Hand_Y,Hand_Z: #1 Hand_X, #2 Hand_Y"),
        ({"stream": "Mocap", "channels": "Hand_X,Hand_Y,Wrist_Z", "cut_at": label},
         r"no channel labelled 'Wrist_Z' \(--channels\)"),
        ({"stream": "PsychoPyMarkers", "channels": hand, "cut_at": label},
         r"stream 'PsychoPyMarkers' .* is of strings, not the hand's stream \(--stream\)"),
        ({"stream": "Mocap", "channels": hand, "cut_at": "start_(?P<label>.+)"},
         r"no marker of stream 'PsychoPyMarkers' matches 'start_\(\?P<label>\.\+\)' .*its "
         r"markers: 'trial_start_left' \(1\), 'trial_end' \(1\), 'fixation' \(1\)"),
        ({"stream": "Mocap", "channels": hand, "cut_at": "trial_start_.*"},
         r"does not say which target each reach went to: give it with one of --cut-at"),
        ({"stream": "Mocap", "channels": hand, "cut_at": "trial_(?P<target>.*)"},
         r"names a group \(\?P<target>...\): a start marker's groups label and subject"),
        ({"stream": "Mocap", "channels": hand, "cut_at": label, "unit": "m"},
         r"its channels are in 'millimeters', but --unit says m"),
    ]:  # fmt: skip
        with pytest.raises(DatasetError, match=match):
            read_xdf(path, 30.0, **kwargs)
    # compressed (.xdfz), as pyxdf reads it too
    (tmp_path / "P04_session.xdfz").write_bytes(gzip.compress(path.read_bytes()))
    for name in ("P04_session.xdf", "P04_session.xdfz"):
        ds = read_xdf(tmp_path / name, 30.0, "Mocap", hand, None, label)
        assert [ds.class_names[k] for k in ds.labels] == ["left"]
    (tmp_path / "damaged.xdfz").write_bytes(gzip.compress(path.read_bytes())[:-30])
    with pytest.raises(DatasetError, match=r"damaged.xdfz: compressed with gzip, and damaged"):
        read_xdf(tmp_path / "damaged.xdfz", 30.0, cut_at=label)
    log = tmp_path / "log.csv"
    log.write_text("trajectory,label\n1,left\n")
    with pytest.raises(DatasetError, match=r"names trials by trajectory id, and an XDF file is one "
                       r"trial unless cut at its markers \(--cut-at\)"):  # fmt: skip
        read_xdf(path, 30.0, "Mocap", hand, trial_list=TrialList(log))
    (tmp_path / "not.xdf").write_bytes(b"XDG:....")
    with pytest.raises(DatasetError, match=r"not.xdf is not an XDF file"):
        read_xdf(tmp_path / "not.xdf", 30.0, cut_at=label)


def test_the_cli_imports_an_xdf_session_as_the_readme_shows(tmp_path, capsys):
    rng = np.random.default_rng(8)
    path, _, _ = _session(tmp_path, rng, [1, 0, 2], name="P02_session.xdf")
    out = tmp_path / "lab.npz"
    argv = ["import-xdf", str(path), "--out", str(out), "--stream", "Mocap", "--channels",
            "Hand_X,Hand_Y,Hand_Z", "--cut-at", "trial_start_(?P<label>.+),trial_end",
            "--name-pattern", "P(?P<subject>[0-9]+)_"]  # fmt: skip
    assert main(argv) == 0
    printed = capsys.readouterr().out
    assert "cut at the markers (trial_start_(?P<label>.+),trial_end) into 3 trials" in printed
    ds = load(out)
    assert [ds.class_names[k] for k in ds.labels] == ["right", "left", "top"]
    assert ds.subject.tolist() == [2, 2, 2]
    # people named in the start markers (P01-like), their note said once
    notes: list[str] = []
    ds = read_xdf(path, 30.0, "Mocap", "Hand_X,Hand_Y,Hand_Z", None,
                  r"trial_start_(?P<label>.+),trial_end", r"(?P<subject>P[0-9]+)_", notes=notes)  # fmt: skip
    assert ds.subject.tolist() == [2, 2, 2]
    assert sum("subject names read as person ids" in n for n in notes) == 1
    assert main(argv[:5] + ["Kinect"] + argv[6:]) != 0  # a stream not in it: the error lists them
    assert "it holds #1 'Mocap'" in capsys.readouterr().err


def test_a_streams_spikes_are_read_as_missing_unless_kept(tmp_path):
    """A sample of the hand 8 cm off its path and back (a marker swapped for a frame) is
    missing, and a note counts it; with keep_spikes it is kept."""
    t = np.arange(0.0, 1.0, 0.01)
    s = 10 * t**3 - 15 * t**4 + 6 * t**5
    xyz = np.column_stack([400 * s, 100 * np.sin(np.pi * s), 40 * s])  # mm
    xyz[40] += [80.0, 0.0, 0.0]
    labels, units = ["Hand_X", "Hand_Y", "Hand_Z"], ["millimeters"] * 3
    path = write_xdf(tmp_path / "T1_reach.xdf", [
        XdfStream(1, "Mocap", "MoCap", "float32", 100.0, xyz, 2000.0 + t, labels, units),
    ])  # fmt: skip
    read = (path, 100.0, "Mocap", "Hand_X,Hand_Y,Hand_Z", None, None, r"T(?P<label>\d)_")
    notes: list[str] = []
    ds = read_xdf(*read, notes=notes)
    assert np.flatnonzero(np.isnan(ds.positions[:, 0])).tolist() == [40]
    assert any(n.startswith("read 1 sample in 1 stream as missing spikes") for n in notes), notes
    assert not np.isnan(read_xdf(*read, keep_spikes=True).positions).any()


def test_a_stream_whose_clock_began_again_is_moved_part_by_part(tmp_path):
    """The mocap computer restarts mid-session (its time stamps go back from 52,0xx s to 7 s,
    and its clock offsets with them): each part is moved by its own offsets, and the session
    cuts into the same reaches, to 1e-9, as the one without the restart.  Moved by one line
    through all the offsets, the import fails: the first trial finds no samples of the hand
    between its markers (tried).  Offsets that do not begin again with the samples are
    refused."""
    order = [0, 2, 1, 1, 0]
    read = ("Mocap", "Hand_X,Hand_Y,Hand_Z", None, r"trial_start_(?P<label>\w+),trial_end")
    path, rows, spans = _session(tmp_path, np.random.default_rng(5), order)
    plain = read_xdf(path, 30.0, *read)
    path, rows, spans = _session(
        tmp_path, np.random.default_rng(5), order, name="r.xdf", reset=True
    )
    notes: list[str] = []
    ds = read_xdf(path, 30.0, *read, notes=notes)
    assert ds.lengths.tolist() == plain.lengths.tolist()
    np.testing.assert_allclose(ds.positions, plain.positions, atol=1e-9, equal_nan=True)
    assert any("'Mocap' +0.0000 s, then +51993.0000 s (its clock began again 1 time(s))" in n
               for n in notes), notes  # fmt: skip
    rec = read_recording(path)
    rec.streams[1].offsets = rec.streams[1].offsets[:2]  # none measured after the restart
    with pytest.raises(DatasetError, match=r"stream 'Mocap''s time stamps begin again 1 time\(s\) "
                       r"\(its computer's clock was reset, e.g. restarted\), and its clock offsets "
                       r"0 time\(s\)"):  # fmt: skip
        synced(rec.streams[1])
