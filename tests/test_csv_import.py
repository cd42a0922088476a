"""CSV import of users' recordings: resampling, labels, subjects, missing samples, errors with line numbers."""

from __future__ import annotations

import numpy as np
import pytest
from c3d_writer import write_c3d

from hrc_viz.data.c3d import read_c3d
from hrc_viz.data.csv_import import (
    column_map,
    ignored_columns,
    read_csv,
    spikes_as_missing,
    where_map,
)
from hrc_viz.data.format import DatasetError
from hrc_viz.data.trial_list import TrialList

HEADER = "trajectory,t,x,y,z,label\n"


def write(tmp_path, body: str):
    p = tmp_path / "rec.csv"
    p.write_text(HEADER + body)
    return p


def test_resamples_to_the_rate_and_keeps_class_names(tmp_path):
    body = "".join(f"a,{t:.2f},{t},{2 * t},0,slot_2\n" for t in np.arange(0, 1.01, 0.05))
    body += "b,0,0,0,0,slot_1\nb,0.5,1,1,1,slot_1\n"
    ds = read_csv(write(tmp_path, body), rate_hz=10.0)
    assert list(ds.class_names) == ["slot_1", "slot_2"]
    assert ds.labels.tolist() == [1, 0]
    np.testing.assert_allclose(ds.trajectory(0)[:, 0], np.arange(0, 1.01, 0.1), atol=1e-6)
    np.testing.assert_allclose(ds.trajectory(1)[:, 2], np.arange(0, 0.51, 0.1) * 2, atol=1e-6)


def test_integer_labels_and_given_names(tmp_path):
    body = "1,0,0,0,0,2\n1,1,1,1,1,2\n2,0,0,0,0,0\n2,1,0,0,0,0\n"
    ds = read_csv(write(tmp_path, body), 5.0, class_names=["p", "q", "r"])
    assert ds.labels.tolist() == [2, 0] and list(ds.class_names) == ["p", "q", "r"]


def test_labels_counted_from_one(tmp_path):
    """Labels 1..3 with first_label=1 are classes 0..2, named as written; 0 and names are refused."""
    body = "a,0,0,0,0,3\na,1,1,1,1,3\nb,0,0,0,0,1\nb,1,0,0,0,1\nc,0,0,0,0,2\nc,1,0,0,0,2\n"
    ds = read_csv(write(tmp_path, body), 5.0, first_label=1)
    assert ds.labels.tolist() == [2, 0, 1] and list(ds.class_names) == ["1", "2", "3"]
    ds = read_csv(write(tmp_path, body), 5.0, class_names=["p", "q", "r"], first_label=1)
    assert ds.labels.tolist() == [2, 0, 1] and list(ds.class_names) == ["p", "q", "r"]
    with pytest.raises(
        DatasetError, match=r"integer labels must be >= 1 \(counted from --first-label 1\), got 0"
    ):
        read_csv(write(tmp_path, body + "d,0,0,0,0,0\nd,1,0,0,0,0\n"), 5.0, first_label=1)
    with pytest.raises(DatasetError, match="label 3 needs at least 3 class names, got 2"):
        read_csv(write(tmp_path, body), 5.0, class_names=["p", "q"], first_label=1)
    with pytest.raises(
        DatasetError, match="--first-label counts integer labels, but label 'x' is a name"
    ):
        read_csv(write(tmp_path, "a,0,0,0,0,x\na,1,1,1,1,x\n"), 5.0, first_label=1)


def test_integer_labels_written_as_decimals_are_those_integers_and_a_note_says_so(tmp_path):
    """1.0..12.0 (a table with gaps writes an integer column so) were names sorted as text."""
    body = "".join(f"t{k},0,0,0,0,{k}.0\nt{k},1,1,1,1,{k}.0\n" for k in (2, 12, 1, 10))
    notes: list[str] = []
    ds = read_csv(write(tmp_path, body), 5.0, first_label=1, notes=notes)
    assert list(ds.class_names) == [str(k) for k in range(1, 13)]
    assert ds.labels.tolist() == [1, 11, 0, 9]  # slot k is class k - 1, as for 1..12 written so
    assert notes == [
        "labels written as decimals (1.0, 2.0, 10.0, ...) read as the integers they are"
    ]
    same = read_csv(write(tmp_path, body.replace(".0", "")), 5.0, first_label=1)
    assert same.labels.tolist() == ds.labels.tolist()
    assert list(same.class_names) == list(ds.class_names)
    mixed = read_csv(write(tmp_path, body.replace("2.0", "2")), 5.0, first_label=1)
    assert mixed.labels.tolist() == ds.labels.tolist()  # 2 and 12.0 beside each other: one count
    with pytest.raises(DatasetError, match="integer labels must be >= 1 .* got 0"):
        read_csv(write(tmp_path, body + "z,0,0,0,0,0.0\nz,1,0,0,0,0.0\n"), 5.0, first_label=1)
    named = read_csv(
        write(tmp_path, "a,0,0,0,0,2.5\na,1,1,1,1,2.5\nb,0,0,0,0,1.0\nb,1,0,0,0,1.0\n"), 5.0
    )
    assert list(named.class_names) == ["1.0", "2.5"]  # 2.5 is no class index: the labels are names


def test_missing_samples_stay_missing(tmp_path):
    body = "a,0,0,0,0,x\na,0.1,,,,x\na,0.2,2,2,2,x\na,0.3,3,3,3,x\n"
    ds = read_csv(write(tmp_path, body), 20.0)
    traj = ds.trajectory(0)
    assert np.isnan(traj[1:4, 0]).all()  # 0.05 .. 0.15 touch the gap
    np.testing.assert_allclose(traj[[0, 4, 6]], [[0, 0, 0], [2, 2, 2], [3, 3, 3]])
    # as MATLAB, R and others write a missed sample: the same trajectory
    for token in ("NaN", "NA", "N/A", "null", "None", "-"):
        other = read_csv(write(tmp_path, body.replace(",,,,", f",{token},{token},{token},")), 20.0)
        np.testing.assert_array_equal(other.positions, ds.positions)
    with pytest.raises(DatasetError, match=r"x 'missing' is not a number"):
        read_csv(write(tmp_path, body.replace(",,,,", ",missing,1,1,")), 20.0)


def test_a_last_sample_a_hair_early_keeps_its_grid_point(tmp_path):
    """Timestamps rounded to ms (120 Hz) or a clock's jitter end a reach just before its last grid point."""
    t = np.round(np.arange(181) / 120.0, 3)  # 0 .. 1.5 s, written in ms
    t[-1] = 1.499  # the last one 1 ms early: 0.12 of a period
    body = "".join(f"a,{ti},{ti},0,0,x\n" for ti in t)
    body += "b,0,0,0,0,x\nb,0.11,1,1,1,x\nb,0.16,2,2,2,x\n"  # 0.4 periods short at 10 Hz
    a = read_csv(write(tmp_path, body), 120.0).trajectory(0)
    assert len(a) == 181  # 1.5 s at 120 Hz, as recorded: the last sample's grid point is kept
    assert a[-1, 0] == pytest.approx(1.499)  # it takes the last sample's position, not a guess
    np.testing.assert_allclose(a[:-1, 0], np.arange(180) / 120.0, atol=1e-9)
    ds = read_csv(write(tmp_path, body), 10.0)
    assert len(ds.trajectory(0)) == 16 and ds.trajectory(0)[-1, 0] == pytest.approx(1.499)
    b = ds.trajectory(1)  # ends at 0.16 s, 0.4 periods before 0.2 s: not extended
    np.testing.assert_allclose(b[:, 0], [0, 10 / 11])


@pytest.mark.parametrize(
    "body, message",
    [
        ("a,0,0,0,0,x\na,zero,1,1,1,x\n", r"line 3: t 'zero' is not a number"),
        ("a,0,0,0,0,x\na,1,1,1\n", r"line 3: expected 6 fields"),
        (
            "a,0,0,0,0,x\na,0,1,1,1,x\n",
            r"line 3: trajectory 'a' has two different samples at t = 0",
        ),
        ("a,0.5,0,0,0,x\na,0,1,1,1,x\n", r"line 3: t = 0.0 does not increase"),
        ("a,0,0,0,0,x\na,1,1,1,1,y\n", r"line 3: trajectory 'a' changes label"),
        ("a,0,0,,0,x\na,1,1,1,1,x\n", r"line 2: a missing sample needs x, y and z"),
        ("a,0,0,0,0,x\n", r"trajectory 'a' has only 1 sample"),
        (
            "a,0,0,0,0,x\na,1,1,1,1,x\nt7,0,,,,x\nt7,1,0,0,0,x\n",  # the hand seen once
            r"trajectory 't7' has 1 valid sample at 30 Hz \(1 in the file\); a reach needs at least 2",
        ),
        (
            "a,0,0,0,0,\n",
            r"line 2: empty label: where a spreadsheet gives it on a trial's first "
            r"row only \(merged cells export so\), --fill-down takes each empty one from the row above",
        ),
        ("a,0,inf,0,0,x\n", r"line 2: x must be finite"),
    ],
)
def test_malformed_rows_name_the_line(tmp_path, body, message):
    with pytest.raises(DatasetError, match=message):
        read_csv(write(tmp_path, body), 30.0)


def test_bad_header_and_unknown_class(tmp_path):
    p = tmp_path / "h.csv"
    for header, problem in [
        ("id,t,x,y,z,label", "unknown 'id'"),  # trajectory is optional: a file of one recording
        ("trajectory,t,x,y,z", "missing label"),
        (
            "trajectory,t,x,y,z,label,subjet",
            "unknown 'subjet'",
        ),  # a misspelt subject is not dropped
        ("trajectory,t,x,y,z,label,t", "repeated t"),
        ("trajectory|t|x|y|z|label", "semicolons or spaces, or by what a first line sep=X names"),
    ]:
        p.write_text(header + "\n")
        with pytest.raises(DatasetError, match="line 1: ") as err:
            read_csv(p, 30.0)
        assert problem in str(err.value)
    with pytest.raises(DatasetError, match="label 'z' is not among the class names"):
        read_csv(write(tmp_path, "a,0,0,0,0,z\na,1,0,0,0,z\n"), 30.0, class_names=["x", "y"])


def test_subjects_are_read_per_trajectory_in_any_column_order(tmp_path):
    """Person ids come through as written (two files of the same people agree), columns by name."""
    p = tmp_path / "people.csv"
    p.write_text(
        "subject,label,trajectory,t,x,y,z\n"
        "7,x,a,0,0,0,0\n7,x,a,1,1,1,1\n"
        "2,y,b,0,0,0,0\n2,y,b,1,0,2,0\n"
        "7,y,c,0,0,0,0\n7,y,c,1,0,0,3\n"
    )
    ds = read_csv(p, 2.0)
    assert ds.subject.tolist() == [7, 2, 7]
    assert ds.labels.tolist() == [0, 1, 1]
    np.testing.assert_allclose(ds.trajectory(1)[-1], [0, 2, 0])
    np.testing.assert_allclose(ds.trajectory(2)[-1], [0, 0, 3])
    assert read_csv(write(tmp_path, "a,0,0,0,0,x\na,1,1,1,1,x\n"), 2.0).subject is None


def people(tmp_path, *subjects: str):
    """A CSV of one two-sample reach per entry of ``subjects``, as written in its subject column."""
    p = tmp_path / "people.csv"
    p.write_text(
        "trajectory,t,x,y,z,label,subject\n"
        + "".join(f"r{i},0,0,0,0,x,{s}\nr{i},1,1,1,1,x,{s}\n" for i, s in enumerate(subjects))
    )
    return p


def test_subject_names_are_read_as_the_number_they_carry_and_say_so(tmp_path):
    """P01 -> 1 in every file named that way, so a training and a test file of the same people agree."""
    notes: list[str] = []
    train = read_csv(people(tmp_path, "P03", "P12", "P03", "P07"), 2.0, notes=notes)
    assert train.subject.tolist() == [3, 12, 3, 7]
    assert notes == [
        "subject names read as person ids, the number in each name: P03 -> 3, P07 -> 7, "
        "P12 -> 12 (name a test file's people the same way and their ids agree)"
    ]
    test = read_csv(people(tmp_path, "P12", "P07"), 2.0)
    assert test.subject.tolist() == [12, 7]
    assert read_csv(people(tmp_path, "sub-07", "sub-12"), 2.0).subject.tolist() == [7, 12]
    integers: list[str] = []
    assert read_csv(people(tmp_path, "3", "7"), 2.0, notes=integers).subject.tolist() == [3, 7]
    assert integers == []  # integers need no note
    decimals: list[str] = []  # a table with gaps writes its integer column as 3.0
    assert read_csv(people(tmp_path, "3.0", "12.0"), 2.0, notes=decimals).subject.tolist() == [
        3,
        12,
    ]
    assert decimals[0].startswith(
        "subject ids written as decimals read as integers: 3.0 -> 3, 12.0"
    )
    many: list[str] = []
    read_csv(people(tmp_path, *(f"S{i:02d}" for i in range(9))), 2.0, notes=many)
    assert "S02 -> 2, ..., S07 -> 7, S08 -> 8 (" in many[0]


@pytest.mark.parametrize(
    "body, message",
    [
        ("a,0,0,0,0,x,alice\na,1,1,1,1,x,alice\n", r"line 2: subject 'alice' is not a person id"),
        ("a,0,0,0,0,x,P01_s2\na,1,1,1,1,x,P01_s2\n", r"'P01_s2' .* only one number"),
        ("a,0,0,0,0,x,-1\na,1,1,1,1,x,-1\n", r"line 2: subject '-1' is not a person id"),
        ("a,0,0,0,0,x,2.5\na,1,1,1,1,x,2.5\n", r"line 2: subject '2.5' is not a person id"),
        (
            "a,0,0,0,0,x,3\na,1,0,0,0,x,3\nb,0,0,0,0,x,3.0\nb,1,0,0,0,x,3.0\n",
            r"both read as person 3",
        ),
        ("a,0,0,0,0,x,1\na,1,1,1,1,x,\n", r"line 3: empty subject"),
        (
            "a,0,0,0,0,x,1\na,1,1,1,1,x,2\n",
            r"line 3: trajectory 'a' changes subject from '1' to '2'",
        ),
        (
            "a,0,0,0,0,x,P01\na,1,1,1,1,x,P01\nb,0,0,0,0,x,S02\nb,1,1,1,1,x,S02\n",
            r"line 4: subject 'S02' is not named like 'P01' \(.*line 2\)",
        ),
        (
            "a,0,0,0,0,x,P1\na,1,1,1,1,x,P1\nb,0,0,0,0,x,P01\nb,1,1,1,1,x,P01\n",
            r"line 4: subjects 'P1' \(.*line 2\) and 'P01' both read as person 1",
        ),
        (
            "a,0,0,0,0,x,07\na,1,0,0,0,x,07\nb,0,0,0,0,x,7\nb,1,0,0,0,x,7\n",
            r"line 4: subjects '07' .* both read as person 7",
        ),
        (
            "a,0,0,0,0,x,1\na,1,0,0,0,x,1\nb,0,0,0,0,x,P2\nb,1,0,0,0,x,P2\n",
            r"line 4: subject 'P2' is not named like '1'",
        ),
    ],
)
def test_bad_subjects_name_the_line(tmp_path, body, message):
    p = tmp_path / "people.csv"
    p.write_text("trajectory,t,x,y,z,label,subject\n" + body)
    with pytest.raises(DatasetError, match=message):
        read_csv(p, 30.0)


def test_tab_and_semicolon_separated_files_read_as_the_comma_file_and_say_so(tmp_path):
    """A TSV export, and a spreadsheet's semicolons with decimal commas (0,25 is 0.25)."""
    rows = [("a", "0", "0", "0.1", "0.2", "x", "3"), ("a", "0.5", "0.25", "0.1", "1.5", "x", "3")]
    rows += [("b", "0", "-0.5", "0", "0", "y", "4"), ("b", "0.5", "", "", "", "y", "4")]
    rows += [("b", "1", "0.5", "0", "0", "y", "4")]  # b's middle sample missing
    header = ("trajectory", "t", "x", "y", "z", "label", "subject")
    files = {}
    for name, sep in (("comma", ","), ("tab", "\t"), ("semicolon", ";")):
        lines = [header] + [
            tuple(f.replace(".", ",") if sep == ";" else f for f in r) for r in rows
        ]
        files[name] = tmp_path / f"{name}.csv"
        files[name].write_text("".join(sep.join(r) + "\n" for r in lines))
    assert "0,25" in files["semicolon"].read_text()
    notes: dict[str, list[str]] = {name: [] for name in files}
    read = {name: read_csv(f, 4.0, notes=notes[name]) for name, f in files.items()}
    for name in ("tab", "semicolon"):
        np.testing.assert_array_equal(read[name].positions, read["comma"].positions)
        assert read[name].subject.tolist() == [3, 4]
        assert read[name].labels.tolist() == read["comma"].labels.tolist()
    np.testing.assert_allclose(read["comma"].trajectory(0)[-1], [0.25, 0.1, 1.5])
    assert np.isnan(read["semicolon"].trajectory(1)[1:4]).all()  # touching the gap
    assert notes == {
        "comma": [],
        "tab": ["tab.csv: fields separated by tabs"],
        "semicolon": [
            "semicolon.csv: fields separated by semicolons, and a decimal comma in a number "
            "read as a point"
        ],
    }
    with pytest.raises(DatasetError, match=r"line 2: x '0,25' is not a number"):
        files["comma"].write_text("trajectory\tt\tx\ty\tz\tlabel\na\t0\t0,25\t0\t0\tx\n")
        read_csv(files["comma"], 4.0)  # decimal commas only where semicolons separate
    # thousands grouped by dots beside a decimal comma (German), and a dot alone a decimal point
    files["semicolon"].write_text("trajectory;t;x;y;z;label\na;0;1.234,5;0.125;-2.000,25;x\n"
                                  "a;0,5;1.234,5;0.125;-2.000,25;x\n")  # fmt: skip
    grouped = read_csv(files["semicolon"], 2.0, unit="mm")
    np.testing.assert_allclose(grouped.trajectory(0)[0], [1.2345, 0.000125, -2.00025])


def test_a_text_file_of_aligned_columns_reads_as_the_comma_file_and_says_so(tmp_path):
    """A text file whose columns are parted by runs of spaces, indented or not (MATLAB's save
    -ascii with a header, a tracker's own text export), with NaN for a sample not seen and a
    quoted label holding a space, reads as the comma file, and the import says so."""
    comma = tmp_path / "comma.csv"
    comma.write_text(
        "trajectory,t,x,y,z,label\na,0,0.1,0.2,0.3,slot 1\na,0.5,,,,slot 1\na,1,0.3,0.2,0.1,slot 1\n"
        "b,0,1,1,1,slot 2\nb,0.5,2,2,2,slot 2\n"
    )
    aligned = tmp_path / "aligned.txt"
    aligned.write_text(
        "  trajectory     t      x      y      z   label\n"
        "  a            0.0    0.1    0.2    0.3   'slot 1'\n".replace("'", '"')
        + '  a            0.5    NaN    NaN    NaN   "slot 1"\n'
        + 'a 1.0 0.3 0.2 0.1 "slot 1"   \n'
        + '  b            0.0      1      1      1   "slot 2"\n\n'
        + '  b            0.5      2      2      2   "slot 2"\n'
    )
    notes: list[str] = []
    ds, want = read_csv(aligned, 2.0, notes=notes), read_csv(comma, 2.0)
    np.testing.assert_array_equal(ds.positions, want.positions)
    assert list(ds.class_names) == ["slot 1", "slot 2"] and ds.labels.tolist() == [0, 1]
    assert notes == ["aligned.txt: fields separated by spaces"]
    assert ignored_columns(aligned, column_map("t=t")) == []
    aligned.write_text("Polhemus export\nsensor 2\n" + aligned.read_text())  # own lines first
    with pytest.raises(DatasetError, match=r"Line 3 names t,x,y,z,label: is it the header\? Give "
                       r"--header-line 3"):  # fmt: skip
        read_csv(aligned, 2.0)
    np.testing.assert_array_equal(read_csv(aligned, 2.0, header_line=3).positions, want.positions)
    with pytest.raises(DatasetError, match=r"aligned.txt line 3: expected 6 fields"):
        aligned.write_text("trajectory t x y z label\na 0 0 0 0 x\na 0.5 0 0 x\n")
        read_csv(aligned, 2.0)
    with pytest.raises(DatasetError, match=r"line 1: the header is one field, 'time': the columns "
                       r"must be separated by commas, tabs, semicolons or spaces"):  # fmt: skip
        aligned.write_text("time\n0\n")
        read_csv(aligned, 2.0)


def test_an_excel_sep_first_line_gives_the_separator_and_the_header_is_the_line_after(tmp_path):
    """A file whose first line is Excel's ``sep=;`` (a logger's way of making Excel split
    its columns) reads as the file without it, separated by what that line names (also a
    separator known nowhere else: '|'); the lines are still numbered as in the file, and
    --columns lists its ignored columns from the header after it."""
    plain, marked = tmp_path / "plain.csv", tmp_path / "sep.csv"
    plain.write_text("trajectory;t;x;y;z;label\na;0;0,5;0;0;x\na;1;1,5;0;0;x\n")
    marked.write_bytes(b"\xef\xbb\xbfsep=;\r\n" + plain.read_bytes())
    notes: list[str] = []
    ds = read_csv(marked, 1.0, notes=notes)
    np.testing.assert_array_equal(ds.positions, read_csv(plain, 1.0).positions)
    assert notes == [
        "sep.csv: fields separated by semicolons, and a decimal comma in a number read as a point"
    ]
    pipes = tmp_path / "pipes.csv"
    pipes.write_text("SEP=|\ntrajectory|t|x|y|z|label|Frame\na|0|0.5|0|0|x|1\na|1|1.5|0|0|x|2\n")
    notes = []
    cols = column_map("t=t")
    np.testing.assert_array_equal(read_csv(pipes, 1.0, columns=cols, notes=notes).positions,
                                  ds.positions)  # fmt: skip
    assert notes == ["pipes.csv: fields separated by '|'"]
    assert ignored_columns(pipes, cols) == ["Frame"]
    marked.write_text("sep=;\ntrajectory;t;x;y;z;label\na;0;0,5;0;0;x\na;one;1,5;0;0;x\n")
    with pytest.raises(DatasetError, match=r"sep.csv line 4: t 'one' is not a number"):
        read_csv(marked, 1.0)
    marked.write_text("sep=,\n# exported by a logger\ntrajectory,t,x,y,z,label\na,0,0,0,0,x\n"
                      "a,1,1,0,0,x\n")  # fmt: skip
    assert len(read_csv(marked, 1.0, header_line=3).positions) == 2


def test_a_spreadsheets_csv_with_a_byte_order_mark_and_capitalised_columns(tmp_path):
    p = tmp_path / "excel.csv"
    p.write_bytes(
        "\ufeffTrajectory,T,X,Y,Z,Label,Subject\r\na,0,0,0,0,x,3\r\na,1,1,1,1,x,3\r\n".encode()
    )
    ds = read_csv(p, 1.0)
    assert ds.subject.tolist() == [3] and list(ds.class_names) == ["x"]
    np.testing.assert_allclose(ds.trajectory(0), [[0, 0, 0], [1, 1, 1]])


def test_units_of_time_and_length_are_converted_and_milliseconds_read_as_seconds_refused(tmp_path):
    p = tmp_path / "ms.csv"
    p.write_text(HEADER + "a,0,0,0,0,x\na,500,100,200,300,x\na,1000,200,400,600,x\n")
    ds = read_csv(p, 4.0, t_unit="ms", unit="mm")
    np.testing.assert_allclose(ds.trajectory(0)[[0, 2, 4]], [[0, 0, 0], [0.1, 0.2, 0.3],
                                                             [0.2, 0.4, 0.6]], atol=1e-6)  # fmt: skip
    assert len(ds.trajectory(0)) == 5  # 1 s at 4 Hz
    with pytest.raises(DatasetError, match=r"trajectory 'a' lasts 1000 s, .*\(--t-unit ms\)"):
        read_csv(p, 4.0)
    p.write_text(HEADER + "a,0,0,0,0,x\na,1,1,1,1,y\n")
    with pytest.raises(DatasetError, match=r"line 3: trajectory 'a' changes label from 'x' to 'y'"
                       r": .* \(--columns trajectory=NAME\)"):  # fmt: skip
        read_csv(p, 4.0)
    p.write_text(HEADER + "a,0,0,0,0,x\na,500,100,200,300,x\na,1000,200,400,600,x\n")
    # a session recorded whole is read with a longer limit (``--longest``), to be cut later
    assert len(read_csv(p, 0.1, longest_s=1200).trajectory(0)) == 101
    with pytest.raises(DatasetError, match=r"more than a reach \(900 s\).* --longest S"):
        read_csv(p, 0.1, longest_s=900)
    with pytest.raises(DatasetError, match="units must be"):
        read_csv(p, 4.0, unit="inch")
    # a ROS bag's stamps (rostopic echo -p: %time in ns since 1970), and the refusal names ns
    t0 = 1734000000123456789
    rows = ["%time,field.pose.position.x,field.pose.position.y,field.pose.position.z,label"]
    rows += [f"{t0 + k * 33333333},{0.5 + 0.01 * k},0.2,0.9,slot_1" for k in range(31)]
    (tmp_path / "ros.csv").write_text("\n".join(rows) + "\n")
    ros = column_map("t=%time,x=field.pose.position.x,y=field.pose.position.y,"
                     "z=field.pose.position.z")  # fmt: skip
    got = read_csv(tmp_path / "ros.csv", 30.0, columns=ros, t_unit="ns").trajectory(0)
    assert len(got) == 31
    np.testing.assert_allclose(got[:, 0], 0.5 + 0.01 * np.arange(31), atol=1e-6)
    for t_unit in ("s", "ms"):
        with pytest.raises(DatasetError, match=r"lasts .* s, more than a reach \(60 s\): is t in "
                           r"ns \(--t-unit ns\)"):  # fmt: skip
            read_csv(tmp_path / "ros.csv", 30.0, columns=ros, t_unit=t_unit)
    # an electromagnetic tracker's inches (Polhemus, trakSTAR), also as its units row says them
    p.write_text(HEADER + "a,0,0,0,0,x\na,0.5,10,20,-5,x\n")
    want = [[0, 0, 0], [0.254, 0.508, -0.127]]
    np.testing.assert_allclose(read_csv(p, 2.0, unit="in").trajectory(0), want, atol=1e-6)
    p.write_text("t,x,y,z,label\ns,in,in,in,\n0,0,0,0,a\n0.5,10,20,-5,a\n")
    np.testing.assert_allclose(read_csv(p, 2.0, unit="in").trajectory(0), want, atol=1e-6)
    with pytest.raises(DatasetError, match=r"this row gives x in 'in', but it would be read in m: "
                       r"give --unit in"):  # fmt: skip
        read_csv(p, 2.0)


def test_frame_numbers_are_read_at_the_frame_rate_and_noted_where_no_rate_is_given(tmp_path):
    """A motion-capture export's Frame column at 120 Hz reads as the same reach in seconds; without
    --frame-rate a long trial is refused with the option named, and a short one, which passes
    for a 1 Hz recording, gets a note that names it."""
    rng = np.random.default_rng(0)
    path = 0.1 * np.cumsum(rng.random((168, 3)), axis=0)  # 1.4 s of motion at 120 Hz
    frames, secs = tmp_path / "frames.csv", tmp_path / "secs.csv"
    frames.write_text(
        HEADER + "".join(f"a,{100 + i},{x},{y},{z},s\n" for i, (x, y, z) in enumerate(path))
    )
    secs.write_text(
        HEADER
        + "".join(f"a,{(100 + i) / 120!r},{x},{y},{z},s\n" for i, (x, y, z) in enumerate(path))
    )
    by_frame, notes = read_csv(frames, 30.0, frame_hz=120.0, notes=[]), []
    np.testing.assert_allclose(by_frame.positions, read_csv(secs, 30.0).positions, atol=1e-9)
    assert len(by_frame.trajectory(0)) == 43  # 1.39 s at 30 Hz: the last frame stands for 1.40 s
    with pytest.raises(DatasetError, match=r"lasts 167 s, .*\(--frame-rate HZ\)"):
        read_csv(frames, 30.0)
    short = tmp_path / "short.csv"  # 45 frames at 30 Hz: 44 "s", under a minute
    short.write_text(HEADER + "".join(f"a,{i},{0.01 * i},0,0,s\n" for i in range(45)))
    read_csv(short, 30.0, notes=notes)
    assert notes == [
        "note: t counts whole numbers in steps of 1 (0 to 44), read as s: at 1 Hz, each trajectory "
        "resampled to 30 Hz along straight lines. Are they frame numbers? Give their rate: "
        "--frame-rate HZ"
    ]
    notes = []
    read_csv(short, 30.0, frame_hz=30.0, notes=notes)  # given: no note
    read_csv(secs, 30.0, notes=notes)  # seconds: no note
    assert notes == []
    with pytest.raises(DatasetError, match="either frame numbers .* or a time in ms, not both"):
        read_csv(frames, 30.0, t_unit="ms", frame_hz=120.0)
    with pytest.raises(DatasetError, match="frame rate must be a positive number of Hz, got 0"):
        read_csv(frames, 30.0, frame_hz=0.0)


def test_an_exports_own_column_names_are_mapped_and_its_other_columns_ignored_and_named(tmp_path):
    rows = [(f"r{k}", t, 0.1 * t, k, 0.0, f"slot_{k}", 7 - k) for k in (1, 2) for t in range(4)]
    plain = tmp_path / "plain.csv"
    plain.write_text(
        "trajectory,t,x,y,z,label,subject\n" + "".join(",".join(map(str, r)) + "\n" for r in rows)
    )
    export = tmp_path / "export.csv"  # other names, other order, two columns more
    export.write_text(
        "Frame,Participant,Trial,Time,pos_x,pos_y,pos_z,Target,Confidence\n"
        + "".join(
            f"{i},{r[6]},{r[0]},{r[1]},{r[2]},{r[3]},{r[4]},{r[5]},0.9\n"
            for i, r in enumerate(rows)
        )
    )
    mapping = column_map(
        "trajectory=Trial,t=Time,x=pos_x,y=pos_y,z=pos_z,label=Target,subject=Participant"
    )
    a, b = read_csv(plain, 2.0), read_csv(export, 2.0, columns=mapping)
    np.testing.assert_array_equal(a.positions, b.positions)
    assert a.labels.tolist() == b.labels.tolist() and a.subject.tolist() == b.subject.tolist() == [
        6,
        5,
    ]
    assert list(a.class_names) == list(b.class_names)
    assert ignored_columns(export, mapping) == ["Frame", "Confidence"]
    with pytest.raises(
        DatasetError,
        match=r"unknown 'frame',.*\(a file with other names or more columns: --columns",
    ):
        read_csv(export, 2.0)
    no_subject = dict(mapping)
    del no_subject["subject"]  # an optional column not named: Participant is ignored, not guessed
    assert read_csv(export, 2.0, columns=no_subject).subject is None
    assert ignored_columns(export, no_subject) == ["Frame", "Participant", "Confidence"]


@pytest.mark.parametrize(
    "text, message",
    [
        ("time=t", r"'time' is not a column of the format"),
        ("t=Time,x=nope", r"no column 'nope' for x \(--columns x=nope\); the header has"),
        ("t=Time,x=Time", r"column of the file is given for two"),
        ("t=Time,y", r"'y' is not FORMAT=YOURS"),
        ("t=Time,T=Time", r"'T' is given twice"),
    ],
)
def test_bad_column_maps_are_refused_with_the_reason(tmp_path, text, message):
    export = tmp_path / "e.csv"
    export.write_text("trajectory,Time,x,y,z,label\na,0,0,0,0,p\na,1,1,1,1,p\n")
    with pytest.raises(DatasetError, match=message):
        read_csv(export, 2.0, columns=column_map(text))


def _trial(t, start, end):
    """One reach's rows, t,x,y,z: straight from start to end."""
    return [(ti, *(np.asarray(start) + (np.asarray(end) - start) * ti / t[-1])) for ti in t]


def test_a_folder_of_one_file_per_trial_reads_as_the_one_file_of_all_with_labels_and_people_from_names(
    tmp_path,
):
    """A lab's export: P<person>/T<target>_rep<k>.csv with t,x,y,z only; the same recordings in one
    file with trajectory, label and subject columns give the same dataset."""
    trials = [(3, 2, 1), (3, 1, 1), (12, 2, 1), (12, 2, 2), (3, 3, 2)]  # person, target, rep
    one = ["trajectory,t,x,y,z,label,subject\n"]
    for person, target, rep in trials:
        t = np.linspace(0, 0.4 + 0.1 * target, 21 + 5 * target)  # to a grid point at 10 Hz
        rows = _trial(t, [0, 0, 0], [0.1 * target, 0.05 * rep, 0.01 * person])
        folder = tmp_path / "export" / f"P{person:02d}"
        folder.mkdir(parents=True, exist_ok=True)
        (folder / f"T{target}_rep{rep}.csv").write_text(
            "t,x,y,z\n" + "".join(",".join(f"{v:.4f}" for v in r) + "\n" for r in rows)
        )
        one += [f"P{person:02d}/T{target}_rep{rep},{r[0]:.4f},{r[1]:.4f},{r[2]:.4f},{r[3]:.4f},"
                f"{target},{person}\n" for r in rows]  # fmt: skip
    (tmp_path / "all.csv").write_text("".join(one))
    (tmp_path / "export" / "readme.txt").write_text("not a recording")  # not read: not .csv/.tsv
    (tmp_path / "export" / "P03" / "._T1_rep1.csv").write_bytes(b"\x00\x05")  # a Mac's, hidden
    notes: list[str] = []
    ds = read_csv(tmp_path / "export", 10.0, first_label=1, notes=notes,
                  name_pattern=r"P(?P<subject>[0-9]+)/T(?P<label>[0-9]+)_")  # fmt: skip
    # the folder's files in sorted order: P03/T1, P03/T2, P03/T3, P12/T2 rep1, P12/T2 rep2
    order = sorted(trials, key=lambda p: (f"P{p[0]:02d}", f"T{p[1]}_rep{p[2]}"))
    assert ds.subject.tolist() == [p for p, _, _ in order]
    assert ds.labels.tolist() == [t - 1 for _, t, _ in order] and list(ds.class_names) == [
        "1",
        "2",
        "3",
    ]
    assert notes == []  # integer person ids as the pattern reads them, no note needed
    joined = read_csv(tmp_path / "all.csv", 10.0, first_label=1)  # trajectory ids sort the same
    by_id = {k: joined.trajectory(k) for k in range(len(joined))}
    for k, (person, target, rep) in enumerate(order):
        j = trials.index((person, target, rep))
        np.testing.assert_array_equal(ds.trajectory(k), by_id[j])
        np.testing.assert_allclose(
            ds.trajectory(k)[-1], [0.1 * target, 0.05 * rep, 0.01 * person], atol=1e-3
        )
    # listed files instead of the folder: read in the order given
    files = [
        tmp_path / "export" / "P12" / "T2_rep2.csv",
        tmp_path / "export" / "P03" / "T3_rep2.csv",
    ]
    ds = read_csv(files, 10.0, first_label=1, name_pattern=r"P(?P<subject>\d+)/T(?P<label>\d+)")
    assert ds.subject.tolist() == [12, 3] and ds.labels.tolist() == [1, 2]


def test_trajectory_ids_are_per_file_and_a_file_without_the_column_is_one_recording(tmp_path):
    """Two sessions' files both numbering their trials from 1 keep four recordings, not two."""
    for session, (a, b) in enumerate([("x", "y"), ("y", "x")]):
        (tmp_path / f"s{session}.csv").write_text(
            f"trajectory,t,x,y,z,label\n1,0,0,0,0,{a}\n1,1,1,0,0,{a}\n2,0,0,0,0,{b}\n2,1,0,1,0,{b}\n"
        )
    ds = read_csv([tmp_path / "s0.csv", tmp_path / "s1.csv"], 2.0)
    assert len(ds) == 4 and ds.labels.tolist() == [0, 1, 1, 0]
    assert ds.lengths.tolist() == [3, 3, 3, 3]
    single = tmp_path / "one.csv"
    single.write_text("t,x,y,z,label\n0,0,0,0,x\n0.5,1,0,0,x\n")
    notes: list[str] = []
    ds = read_csv(single, 2.0, notes=notes)
    assert len(ds) == 1 and ds.lengths.tolist() == [2]
    assert notes == [
        "one.csv has no trajectory column: read as one recording (a file of several needs a "
        "column saying which recording each row is, or --trials-by)"
    ]
    single.write_text("t,x,y,z,label\n0,0,0,0,x\n0.5,1,0,0,x\n0,0,0,0,x\n0.5,0,1,0,x\n")
    with pytest.raises(
        DatasetError,
        match=r"one.csv line 4: t = 0.0 does not increase within the file \(no trajectory "
        r"column\) \(previous 0.5\): a file of several recordings needs a trajectory column",
    ):
        read_csv(single, 2.0)


def _rows(t0: float, points, label: str, rate: float = 10.0) -> list[str]:
    """CSV rows t,x,y,z,label of ``points`` from ``t0`` at ``rate``."""
    return [f"{t0 + i / rate:.3f},{x},{y},{z},{label}" for i, (x, y, z) in enumerate(points)]


def test_a_session_whose_label_marks_its_trials_and_its_rest_is_read_trial_by_trial(tmp_path):
    """t,x,y,z,label rows of one session, 2 s of rest (label 0) between three reaches: with
    --trials-by label --rest-label 0 each reach is a recording of its own that begins with the
    last 0.5 s of the rest before it, and a note counts the rows kept and left out; two reaches
    to one target with rest between stay two."""
    rest = [(0.0, 0.0, 0.0)] * 20
    out = [(0.1 * i, 0.02 * i, 0.0) for i in range(6)]
    back = out[::-1]
    rows, t = ["t,x,y,z,target"], 0.0
    for target in (2, 3, 3):
        rows += _rows(t, rest, "0")
        t += 2.0
        rows += _rows(t, [(x * target, y, z) for x, y, z in out], str(target))
        t += 0.6
        rows += _rows(t, [(x * target, y, z) for x, y, z in back], "0")  # the way back, rest too
        t += 0.6
    path = tmp_path / "session.csv"
    path.write_text("\n".join(rows) + "\n")
    notes: list[str] = []
    ds = read_csv(path, 10.0, columns={"label": "target"}, first_label=2, notes=notes,
                  trials_by="label", rest_labels=["0"])  # fmt: skip
    assert ds.labels.tolist() == [0, 1, 1] and list(ds.class_names) == ["2", "3"]
    # 0.5 s of rest (t - 0.5 <= rest < t: 5 samples at 10 Hz), then the reach; none of the way
    # back before the rest, nor the other label's rows
    assert ds.lengths.tolist() == [5 + 6] * 3
    for k, target in enumerate((2, 3, 3)):
        np.testing.assert_allclose(ds.trajectory(k)[:5], 0.0, atol=1e-6)
        np.testing.assert_allclose(ds.trajectory(k)[5:, 0], [0.1 * i * target for i in range(6)])
    assert notes == [
        "session.csv: read as 3 trials, a new one where the label changes (--trials-by); of the "
        "78 rows labelled '0' between them (--rest-label), 15 were kept as the rest that begins "
        "each trial (up to 0.5 s before it) and 63 left out"
    ]
    # without the rest label, the rest is a class of its own, each run of it a trial
    ds = read_csv(path, 10.0, columns={"label": "target"}, trials_by="label")
    assert ds.labels.tolist() == [0, 2, 0, 3, 0, 3, 0]  # the way back and the rest: one run
    # and the file read as one recording names the option
    with pytest.raises(DatasetError, match=r"line 22: the file \(no trajectory column\) changes "
                       r"label from '0' to '2'.*or --trials-by label where a new trial starts"):  # fmt: skip
        read_csv(path, 10.0, columns={"label": "target"})


def test_trials_by_time_starts_a_trial_where_t_starts_again_within_a_file_or_a_trajectory(
    tmp_path,
):
    """Trials exported one after another, each with its t from 0: one recording each, also
    inside a trajectory column's recordings (named by their first line); by label alone, t
    that starts again within one label's run is refused, naming label,time."""
    single = tmp_path / "one.csv"
    single.write_text(
        "t,x,y,z,label\n0,0,0,0,x\n0.5,1,0,0,x\n0,0,0,0,x\n0.5,0,1,0,x\n0,0,0,0,y\n0.5,0,0,1,y\n"
    )
    notes: list[str] = []
    ds = read_csv(single, 2.0, trials_by="time", notes=notes)
    assert ds.labels.tolist() == [0, 0, 1] and ds.lengths.tolist() == [2, 2, 2]
    np.testing.assert_allclose([ds.trajectory(k)[-1] for k in range(3)], np.eye(3))
    assert notes == ["one.csv: read as 3 trials, a new one where t starts again (--trials-by)"]
    ds = read_csv(single, 2.0, trials_by="label,time")
    assert ds.labels.tolist() == [0, 0, 1]
    with pytest.raises(DatasetError, match=r"one.csv line 4: t = 0.0 does not increase within "
                       r"trajectory 'trial from line 2'.*--trials-by label,time"):  # fmt: skip
        read_csv(single, 2.0, trials_by="label")
    mixed = tmp_path / "mixed.csv"  # a label that changes inside a trial told by its time
    mixed.write_text("t,x,y,z,label\n0,0,0,0,x\n0.5,1,0,0,x\n1,0,0,0,y\n")
    with pytest.raises(DatasetError, match=r"line 4: trajectory 'trial from line 2' changes "
                       r"label from 'x' to 'y'.*--trials-by label,time where"):  # fmt: skip
        read_csv(mixed, 2.0, trials_by="time")
    two = tmp_path / "two.csv"
    two.write_text(
        "trajectory,t,x,y,z,label\na,0,0,0,0,x\na,1,1,0,0,x\na,0,0,0,0,x\na,1,0,1,0,x\n"
        "b,0,0,0,0,x\nb,1,0,0,1,x\n"
    )
    ds = read_csv(two, 2.0, trials_by="time")
    assert len(ds) == 3 and ds.lengths.tolist() == [3, 3, 3]
    np.testing.assert_allclose([ds.trajectory(k)[-1] for k in range(3)], np.eye(3))
    with pytest.raises(DatasetError, match=r"trajectory 'a, trial from line 4' has only 1 sample"):
        two.write_text("trajectory,t,x,y,z,label\na,0,0,0,0,x\na,1,1,0,0,x\na,0,0,0,0,x\n")
        read_csv(two, 2.0, trials_by="time")


@pytest.mark.parametrize(
    "options, message",
    [
        ({"trials_by": "rows"}, r"--trials-by takes label, time or label,time .*got 'rows'"),
        ({"trials_by": "label,"}, r"--trials-by takes label, time or label,time"),
        ({"rest_labels": ["0"]}, r"--rest-label marks the rows between trials, so it needs "
                                 r"--trials-by label"),
        ({"trials_by": "time", "rest_labels": ["0"]}, r"--rest-label .* needs --trials-by label"),
        ({"trials_by": "label", "rest_labels": ["x"]},
         r"no samples after the header \(only rows of --rest-label x\)"),
    ],
)  # fmt: skip
def test_bad_trial_options_are_refused_naming_them(tmp_path, options, message):
    with pytest.raises(DatasetError, match=message):
        read_csv(write(tmp_path, "a,0,0,0,0,x\na,1,1,1,1,x\n"), 2.0, **options)


def test_trial_ids_that_each_person_counts_from_1_name_each_persons_own_trials(tmp_path):
    """A file of two people whose trials are both numbered 1, 2: four recordings, each of its
    person, with t starting again per trial or running on through the session, and a note;
    a trial whose person changes mid-trial (the next row, t going on) is still refused, and
    ids that start again without a subject column name it."""
    path = tmp_path / "people.csv"

    def rows(clock: bool) -> str:
        out, t0 = ["subject,trajectory,t,x,y,z,label"], 0.0
        for person in ("P1", "P2"):
            for trial, label in (("1", "a"), ("2", "b")):
                out += [f"{person},{trial},{t0 + 0.5 * i},{i},{trial},{person[1]},{label}"
                        for i in range(3)]  # fmt: skip
                t0 = t0 + 2.0 if clock else 0.0
        return "\n".join(out) + "\n"

    for clock in (False, True):
        path.write_text(rows(clock))
        notes: list[str] = []
        ds = read_csv(path, 2.0, notes=notes)
        assert ds.subject.tolist() == [1, 1, 2, 2] and ds.labels.tolist() == [0, 1, 0, 1]
        assert ds.lengths.tolist() == [3] * 4
        np.testing.assert_allclose([ds.trajectory(k)[-1] for k in range(4)],
                                   [[2, 1, 1], [2, 2, 1], [2, 1, 2], [2, 2, 2]])  # fmt: skip
        assert any("people.csv: 2 trajectory ids (1, 2) name trials of 2 people: each " in n
                   for n in notes), notes  # fmt: skip
    path.write_text("subject,trajectory,t,x,y,z,label\nP1,1,0,0,0,0,a\nP2,1,0.5,1,0,0,a\n")
    with pytest.raises(DatasetError, match=r"line 3: trajectory '1' changes subject from 'P1'"):
        read_csv(path, 2.0)
    path.write_text(
        "subject,trajectory,t,x,y,z,label\nP1,1,0,0,0,0,a\nP1,1,1,1,0,0,a\nP1,1,0,0,0,0,a\n"
    )
    with pytest.raises(DatasetError, match=r"line 4: .*for another session of one person need a "
                       r"column that tells the sessions apart"):  # fmt: skip
        read_csv(path, 2.0)
    path.write_text("trajectory,t,x,y,z,label\n1,0,0,0,0,a\n1,1,1,0,0,a\n1,0,0,1,0,a\n")
    with pytest.raises(DatasetError, match=r"line 4: t = 0.0 does not increase within trajectory "
                       r"'1' \(previous 1.0\): trial ids that start again for another person need "
                       r"a subject column"):  # fmt: skip
        read_csv(path, 2.0)


def test_unnamed_columns_are_ignored_and_a_repeated_frame_left_out_both_said(tmp_path):
    """pandas' index (a first column without a name) and a spreadsheet's empty trailing
    columns are ignored, and noted; a row repeating the sample before it (an export's frame
    written twice) is left out, and noted; two different samples at one t are refused."""
    body = "a,0,0,0,0,x\na,0.5,1,1,1,x\nb,0,0,0,0,y\nb,0.5,0,1,0,y\n"
    plain = read_csv(write(tmp_path, body), 2.0)
    rows = body.splitlines()
    index = tmp_path / "index.csv"
    index.write_text(
        ",trajectory,t,x,y,z,label\n" + "".join(f"{i},{r}\n" for i, r in enumerate(rows))
    )
    trailing = tmp_path / "sheet.csv"
    trailing.write_text("trajectory,t,x,y,z,label,,\n" + "".join(f"{r},,\n" for r in rows))
    for path, said in ((index, "1 column without a name in the header (#1)"),
                       (trailing, "2 columns without a name in the header (#7, #8)")):  # fmt: skip
        notes: list[str] = []
        ds = read_csv(path, 2.0, notes=notes)
        np.testing.assert_array_equal(ds.positions, plain.positions)
        assert any(f"{path.name}: ignored {said}" in n for n in notes), notes
    twice = body.replace("a,0.5,1,1,1,x\n", "a,0.5,1,1,1,x\na,0.5,1,1,1,x\n")
    notes = []
    ds = read_csv(write(tmp_path, twice), 2.0, notes=notes)
    np.testing.assert_array_equal(ds.positions, plain.positions)
    assert any("left out 1 row repeating the sample before" in n for n in notes), notes
    other = body.replace("a,0.5,1,1,1,x\n", "a,0.5,1,1,1,x\na,0.5,1,1,2,x\n")
    with pytest.raises(DatasetError, match=r"line 4: trajectory 'a' has two different samples at "
                       r"t = 0.5 .*is t rounded too coarsely"):  # fmt: skip
        read_csv(write(tmp_path, other), 2.0)


def test_clock_times_are_read_as_seconds_and_said(tmp_path):
    """t written as ISO 8601 date-times (a logger's, to ms, one with a zone) or times of day
    reads as the same recording as t in s, and is noted; with --t-unit ms it is refused, and
    text that is no time is still not a number."""
    body = "a,0,0,0,0,x\na,0.25,1,1,1,x\na,0.5,2,2,2,x\nb,0,0,0,0,y\nb,0.5,0,1,0,y\n"
    plain = read_csv(write(tmp_path, body), 4.0)
    for a, b, c in (("2024-05-03T23:59:59.750", "2024-05-04 00:00:00.000",
                     "2024-05-04T00:00:00.25"),  # over midnight, to ms
                    ("2024-05-03T14:02:11.250+02:00", "2024-05-03T12:02:11.500Z",
                     "2024-05-03T12:02:11.750+00:00"),  # zones
                    ("14:02:11.250", "14:02:11.500", "14:02:11.750")):  # fmt: skip
        clock = body.replace("a,0,", f"a,{a},").replace("a,0.25,", f"a,{b},")
        clock = clock.replace("a,0.5,", f"a,{c},")
        notes: list[str] = []
        ds = read_csv(write(tmp_path, clock), 4.0, notes=notes)
        np.testing.assert_allclose(ds.positions, plain.positions, atol=1e-6)
        assert any(f"t read as clock times (ISO 8601, the first {a!r}), in s" in n for n in notes)
    # and t in s since 1970 (a logger's clock), where numpy's default tolerance, relative to t,
    # was 4.7 hours wide: every grid point took the sample after it
    epoch = body.replace("a,0,", "a,1714780800,").replace("a,0.25,", "a,1714780800.25,")
    epoch = epoch.replace("a,0.5,", "a,1714780800.5,").replace("b,0,", "b,1714780801,")
    epoch = epoch.replace("b,0.5,", "b,1714780801.5,")
    np.testing.assert_allclose(read_csv(write(tmp_path, epoch), 4.0).positions, plain.positions)
    with pytest.raises(DatasetError, match=r"t '14:02:11.250' is a clock time, read in s: leave "
                       r"out --t-unit ms"):  # fmt: skip
        read_csv(write(tmp_path, clock), 4.0, t_unit="ms")
    with pytest.raises(DatasetError, match=r"line 2: t '14h02' is not a number"):
        read_csv(write(tmp_path, body.replace("a,0,", "a,14h02,")), 4.0)


def test_a_spreadsheets_time_cells_read_as_the_minutes_and_seconds_they_show(tmp_path):
    """t exported as a spreadsheet shows a time cell: mm:ss.0 (which Python's ISO reader takes
    for hours and minutes: 00:59.750 as 59 min 0.75 s), [h]:mm:ss with one digit of hours, and
    a decimal comma in a semicolon file: each reads as t in s does, across a minute, and is
    noted as such."""
    body = "a,0,0,0,0,x\na,0.25,1,1,1,x\na,0.5,2,2,2,x\nb,0,0,0,0,y\nb,0.5,0,1,0,y\n"
    plain = read_csv(write(tmp_path, body), 4.0)
    for times in (("00:59.750", "01:00.000", "01:00.250", "12:00.5", "12:01.0"),
                  ("0:00:59.75", "0:01:00", "0:01:00.25", "9:59:59.5", "10:00:00")):  # fmt: skip
        rows = body.split("\n")
        clock = "\n".join(
            f"{r.split(',')[0]},{t},{','.join(r.split(',')[2:])}" for r, t in zip(rows, times)
        )
        notes: list[str] = []
        ds = read_csv(write(tmp_path, clock + "\n"), 4.0, notes=notes)
        np.testing.assert_allclose(ds.positions, plain.positions, atol=1e-6)
        assert any(
            f"t read as clock times (as a spreadsheet shows a time cell, the first {times[0]!r})"
            in n
            for n in notes
        )
    semicolons = tmp_path / "comma.csv"
    semicolons.write_text("trajectory;t;x;y;z;label\n" + body.replace(",", ";")
                          .replace(";0;", ";00:59,750;", 1).replace(";0.25;", ";01:00,000;")
                          .replace(";0.5;", ";01:00,250;", 1))  # fmt: skip
    assert "00:59,750" in semicolons.read_text()
    np.testing.assert_allclose(read_csv(semicolons, 4.0).positions, plain.positions, atol=1e-6)


def test_several_files_note_their_separators_once_with_a_count(tmp_path):
    body = ["t", "x", "y", "z", "label"], ["0", "0", "0", "0", "x"], ["1", "1", "0", "0", "x"]
    for name, sep in (("a", ","), ("b", "\t"), ("c", "\t")):
        (tmp_path / f"{name}.tsv").write_text("".join(sep.join(r) + "\n" for r in body))
    notes: list[str] = []
    ds = read_csv(tmp_path, 2.0, notes=notes)
    assert len(ds) == 3 and notes == ["2 of the 3 files: fields separated by tabs"]


@pytest.mark.parametrize(
    "files, pattern, message",
    [
        (["P1_T1.csv", "P2-T1.csv"], r"P(?P<subject>\d+)_T(?P<label>\d+)",
         r"P2-T1.csv: --name-pattern .* does not match its path"),
        (["P1_T1.csv"], r"P(?P<person>\d+)", r"must name what it reads with \(\?P<label>...\) and/or "
         r"\(\?P<subject>...\); it has \(\?P<person>...\)"),
        (["P1_T1.csv"], r"P(\d+)", r"must name what it reads with"),
        (["P1_T1.csv"], r"P(?P<label>\d+", r"is not a regular expression"),
        (["P1_T1.csv"], r"(?P<subject>[a-z]*)_T", r"P1_T1.csv: --name-pattern .* reads an empty subject"),
        (["L_T1.csv"], r"T(?P<label>\d+)", r"L_T1.csv line 1: label is both a column of the file and a "
         r"group of --name-pattern: drop one"),
        (["P1_T1.csv", "S_T2.csv"], r"T(?P<label>\d+)", r"S_T2.csv says who made its recordings "
         r"\(subject\) and .*P1_T1.csv does not: give every file a subject column, or none"),
    ],
)  # fmt: skip
def test_bad_file_names_and_patterns_are_refused_with_the_reason(tmp_path, files, pattern, message):
    headers = {"L_T1.csv": "t,x,y,z,label", "S_T2.csv": "t,x,y,z,subject"}
    rows = {"L_T1.csv": ",x", "S_T2.csv": ",4"}
    for name in files:
        tail = rows.get(name, "")
        (tmp_path / name).write_text(
            f"{headers.get(name, 't,x,y,z')}\n0,0,0,0{tail}\n1,1,0,0{tail}\n"
        )
    with pytest.raises(DatasetError, match=message):
        read_csv([tmp_path / name for name in files], 2.0, name_pattern=pattern)


def test_missing_files_empty_folders_and_a_file_given_twice_are_refused(tmp_path):
    p = tmp_path / "a.csv"
    p.write_text("t,x,y,z,label\n0,0,0,0,x\n1,1,0,0,x\n")
    (tmp_path / "empty").mkdir()
    with pytest.raises(DatasetError, match="empty is a folder with no .csv, .tsv or .trc file"):
        read_csv([p, tmp_path / "empty"], 2.0)
    for name in ("a.xlsx", "b.xlsx", "notes.txt"):
        (tmp_path / "empty" / name).write_bytes(b"PK\x03\x04")
    with pytest.raises(DatasetError, match=r"empty is a folder with no .csv, .tsv or .trc file in "
                       r"it; it holds .xlsx \(2\), .txt \(1\): text files are read where "
                       r"named, .*empty/\*\.txt$"):  # fmt: skip
        read_csv(tmp_path / "empty", 2.0)
    with pytest.raises(DatasetError, match="CSV file not found: .*b.csv"):
        read_csv([p, tmp_path / "b.csv"], 2.0)
    with pytest.raises(
        DatasetError, match="a.csv is given twice: its recordings would be counted twice"
    ):
        read_csv([p, tmp_path], 2.0)  # once by name and once in its folder
    with pytest.raises(DatasetError, match=r"\.\./a.csv is given twice \(as .*/a.csv\)"):
        read_csv([p, tmp_path / "empty" / ".." / "a.csv"], 2.0)


VICON = (  # a motion-capture export: its own lines, the header on line 4, then a row of units
    "Trajectories\n100\n,,RFIN,,\nFrame,Sub Frame,X,Y,Z\n,,mm,mm,mm\n"
    + "".join(f"{k},0,{10 * k},{20 * k},{300 + k}\n" for k in range(1, 21))
)


def test_a_vicon_export_of_several_sections_reads_its_trajectories_at_their_own_rate(tmp_path):
    """Nexus writes a take's sections one after another (Devices at the analog rate, then
    Trajectories): the header's section gives the rate (100 Hz, not the Devices' 1000 Hz, which
    read the reach 10 times too fast), and a section after the trajectories ends their rows."""
    dev = "Devices\n1000\n,,Force Plate,,\nFrame,Sub Frame,Fx,Fy,Fz\n,,N,N,N\n"
    dev += "".join(f"{k},{s},0,0,0\n" for k in range(1, 4) for s in range(10)) + "\n"
    (tmp_path / "T3_alone.csv").write_text(VICON)
    (tmp_path / "T3_first.csv").write_text(dev + VICON)
    (tmp_path / "T3_after.csv").write_text(VICON + "\n" + dev)
    read = dict(columns=column_map("t=Frame,x=X,y=Y,z=Z"), unit="mm",
                name_pattern=r"T(?P<label>\d)_")  # fmt: skip
    want = read_csv(tmp_path / "T3_alone.csv", 50.0, header_line=4, **read)
    notes: list[str] = []
    first = read_csv(tmp_path / "T3_first.csv", 50.0, header_line=dev.count("\n") + 4,
                     notes=notes, **read)  # fmt: skip
    np.testing.assert_array_equal(first.positions, want.positions)
    assert "t read as frame numbers at 100 Hz, the rate line 38 of T3_first.csv gives" in notes
    notes = []
    after = read_csv(tmp_path / "T3_after.csv", 50.0, header_line=4, notes=notes, **read)
    np.testing.assert_array_equal(after.positions, want.positions)
    assert "T3_after.csv: read up to line 27, where its 'Devices' section begins (the rows " \
        "after it are another section's)" in notes  # fmt: skip


def test_an_exports_own_lines_before_the_header_and_its_units_row_are_skipped_and_checked(tmp_path):
    """Line 4 is the header; line 5 gives the units (mm), which must be those the file is read in:
    read as metres it is refused, naming --unit mm.  Lines are counted as the file has them."""
    p = tmp_path / "T3_trial01.csv"
    p.write_text(VICON)
    cols = column_map("t=Frame,x=X,y=Y,z=Z")
    read = dict(columns=cols, frame_hz=100.0, header_line=4, name_pattern=r"T(?P<label>\d)_")
    ds = read_csv(p, 50.0, unit="mm", first_label=1, **read)
    assert list(ds.class_names) == ["1", "2", "3"] and ds.labels.tolist() == [2]
    np.testing.assert_allclose(ds.trajectory(0)[0], [0.01, 0.02, 0.301], atol=1e-6)
    np.testing.assert_allclose(ds.trajectory(0)[-1], [0.19, 0.38, 0.319], atol=1e-6)
    assert len(ds.trajectory(0)) == 10  # frames 1..20 at 100 Hz: 0.19 s at 50 Hz
    assert ignored_columns(p, cols, read["name_pattern"], header_line=4) == ["Sub Frame"]
    with pytest.raises(
        DatasetError, match=r"T3_trial01.csv line 5: this row gives x in 'mm', but it would be "
        r"read in m: give --unit mm",
    ):  # fmt: skip
        read_csv(p, 50.0, first_label=1, **read)
    with pytest.raises(DatasetError, match="line 3: no column 'frame' for t"):
        read_csv(p, 50.0, unit="mm", first_label=1, **{**read, "header_line": 3})
    p.write_text(VICON.replace("11,0,110", "11,0,oops"))
    with pytest.raises(
        DatasetError, match=r"line 16: x 'oops' is not a number"
    ):  # as the file counts
        read_csv(p, 50.0, unit="mm", first_label=1, **read)
    with pytest.raises(DatasetError, match=r"has 25 lines, no line 41 \(--header-line\)"):
        read_csv(p, 50.0, unit="mm", first_label=1, **{**read, "header_line": 41})
    p.write_text("t,x,y,z,label\ns,mm,mm,mm,\n0,0,0,0,a\n1,1000,0,0,a\n")  # a units row for t too
    np.testing.assert_allclose(read_csv(p, 1.0, unit="mm").trajectory(0)[-1], [1, 0, 0])
    with pytest.raises(
        DatasetError,
        match=r"line 2: this row gives t in 's', but it would be read in ms: give --t-unit s",
    ):
        read_csv(p, 1.0, unit="mm", t_unit="ms")
    with pytest.raises(
        DatasetError,
        match=r"line 2: this row gives t in 's', but it would be "
        r"read in frame numbers: give --t-unit s and leave out --frame-rate",
    ):
        read_csv(p, 1.0, unit="mm", frame_hz=100.0)
    p.write_text("t,x,y,z,label\nnone,a,b,c,a\n0,0,0,0,a\n")  # words, not units: not skipped
    with pytest.raises(DatasetError, match=r"line 2: t 'none' is not a number"):
        read_csv(p, 1.0)


MOTIVE = (  # OptiTrack Motive's first line of key, value pairs, then its header on line 5
    "Format Version,1.23,Take Name,Take 1,Capture Frame Rate,{capture},Export Frame Rate,120.0,"
    "Length Units,Millimeters,Coordinate Space,Global\n\n,,Rigid Body,Rigid Body,Rigid Body\n"
    "Name,,hand,hand,hand\nFrame,Time (Seconds),X,Y,Z\n"
    + "".join(f"{k},{k / 120:.6f},{10 * k},{20 * k},0\n" for k in range(25))
)


def test_the_frame_rate_an_exports_own_lines_give_reads_its_frame_numbers(tmp_path):
    """Vicon's rate on line 2 reads its frames as --frame-rate 100 does; another --frame-rate is
    refused, naming the line; Motive's Export Frame Rate reads its Frame column, and a take whose
    capture rate differs gives no rate (its frames might count either)."""
    p = tmp_path / "T3_trial01.csv"
    p.write_text(VICON)
    read = dict(columns=column_map("t=Frame,x=X,y=Y,z=Z"), header_line=4, unit="mm", first_label=1)
    read["name_pattern"] = r"T(?P<label>\d)_"
    notes: list[str] = []
    ds = read_csv(p, 50.0, notes=notes, **read)
    given = read_csv(p, 50.0, frame_hz=100.0, **read)
    np.testing.assert_array_equal(ds.positions, given.positions)
    assert len(ds.trajectory(0)) == 10  # frames 1..20 at 100 Hz: 0.19 s at 50 Hz
    assert "t read as frame numbers at 100 Hz, the rate line 2 of T3_trial01.csv gives" in notes
    assert not any("Are they frame numbers?" in n for n in notes)
    with pytest.raises(
        DatasetError, match=r"T3_trial01.csv line 2: the export gives its frame rate as 100 Hz, "
        r"but --frame-rate says 120: leave out --frame-rate",
    ):  # fmt: skip
        read_csv(p, 50.0, frame_hz=120.0, **read)
    m = tmp_path / "motive.csv"
    m.write_text(MOTIVE.format(capture="120.000000"))
    frames = dict(columns=column_map("t=Frame,x=X,y=Y,z=Z"), header_line=5, unit="mm")
    frames["name_pattern"] = "(?P<label>motive)"
    by_frame = read_csv(m, 30.0, **frames)
    by_time = read_csv(m, 30.0, **{**frames, "columns": column_map("t=Time (Seconds),x=X,y=Y,z=Z")})
    np.testing.assert_allclose(by_frame.positions, by_time.positions, atol=1e-9)
    assert len(by_frame.trajectory(0)) == 7  # 24 frames at 120 Hz: 0.2 s at 30 Hz
    m.write_text(MOTIVE.format(capture="240.000000"))
    notes = []
    ds = read_csv(m, 30.0, notes=notes, **frames)  # frames read as seconds, and said so
    assert len(ds.trajectory(0)) == 24 * 30 + 1
    assert any("Are they frame numbers? Give their rate: --frame-rate HZ" in n for n in notes)


def test_several_files_read_their_frames_at_each_ones_rate_and_a_qualisys_frequency(tmp_path):
    """One trial exported at 100 Hz, one at 200 Hz (Vicon), one Qualisys TSV at 50 Hz: each
    file's frames at its own rate, so all three reaches last 0.19 s."""
    (tmp_path / "T1_a.csv").write_text(VICON)
    fast = VICON.replace("\n100\n", "\n200\n", 1).split("\n")[:5]
    fast += [f"{k},0,{5 * k},{10 * k},{300 + k / 2}" for k in range(2, 41)]
    (tmp_path / "T2_b.csv").write_text("\n".join(fast) + "\n")
    tsv = ["NO_OF_FRAMES\t10", "FREQUENCY\t50", "MARKER_NAMES\tRFIN", "Frame\tX\tY\tZ"]
    tsv += [f"{k}\t{20 * k - 10}\t{40 * k - 20}\t{300 + 2 * k - 1}" for k in range(1, 11)]
    (tmp_path / "T3_c.tsv").write_text("\n".join(tsv) + "\n")
    notes: list[str] = []
    ds = read_csv(
        [tmp_path / "T1_a.csv", tmp_path / "T2_b.csv"], 50.0, unit="mm", first_label=1,
        columns=column_map("t=Frame,x=X,y=Y,z=Z"), header_line=4, notes=notes,
        name_pattern=r"T(?P<label>\d)_",
    )  # fmt: skip
    assert ds.lengths.tolist() == [10, 10]
    np.testing.assert_allclose(ds.trajectory(1), ds.trajectory(0), atol=1e-9)
    assert "t read as frame numbers at the rate each file's own lines give: 100 Hz (1 file), " \
        "200 Hz (1 file)" in notes  # fmt: skip
    qualisys = read_csv(
        tmp_path / "T3_c.tsv", 50.0, unit="mm", first_label=1, header_line=4,
        columns=column_map("t=Frame,x=X,y=Y,z=Z"), name_pattern=r"T(?P<label>\d)_",
    )  # fmt: skip
    np.testing.assert_allclose(qualisys.trajectory(0), ds.trajectory(0), atol=1e-9)


def test_a_qualisys_tsv_that_lists_events_is_read_whole_and_says_what_cuts_at_them(tmp_path):
    """QTM writes a take's events before the header (EVENT, name, frame, time): the import
    reads the file whole, as before, and says where they are cut at (the take's C3D)."""
    tsv = ["NO_OF_FRAMES\t10", "FREQUENCY\t50", "EVENT\tStart\t2\t0.02",
           "EVENT\tStop\t9\t0.16", "EVENT\tStart\t10\t0.18", "MARKER_NAMES\tRFIN",
           "Frame\tX\tY\tZ"]  # fmt: skip
    tsv += [f"{k}\t{20 * k - 10}\t{40 * k - 20}\t{300 + 2 * k - 1}" for k in range(1, 11)]
    (tmp_path / "T3_c.tsv").write_text("\n".join(tsv) + "\n")
    notes: list[str] = []
    ds = read_csv(
        tmp_path / "T3_c.tsv", 50.0, unit="mm", first_label=1, header_line=7, notes=notes,
        columns=column_map("t=Frame,x=X,y=Y,z=Z"), name_pattern=r"T(?P<label>\d)_",
    )  # fmt: skip
    assert ds.lengths.tolist() == [10]
    assert "T3_c.tsv's lines before its header list events (Start (2), Stop (1)), read whole: " \
        "--cut-at START[,STOP] cuts it into the trials they mark; trim --split cuts a session " \
        "at the hand's rests" in notes  # fmt: skip
    (tmp_path / "T3_c.tsv").write_text("\n".join(tsv[:2] + tsv[5:]) + "\n")
    notes = []
    read_csv(
        tmp_path / "T3_c.tsv", 50.0, unit="mm", first_label=1, header_line=4, notes=notes,
        columns=column_map("t=Frame,x=X,y=Y,z=Z"), name_pattern=r"T(?P<label>\d)_",
    )  # fmt: skip
    assert not any("list events" in n for n in notes)
    # exported without its column header (an older QTM's default): the rows follow MARKER_NAMES
    bare = ["NO_OF_FRAMES\t10", "FREQUENCY\t50", "MARKER_NAMES\tRFIN"]
    bare += [f"{20 * k - 10}\t{40 * k - 20}\t{300 + 2 * k - 1}" for k in range(1, 11)]
    (tmp_path / "T3_c.tsv").write_text("\n".join(bare) + "\n")
    for line in (1, 3):
        with pytest.raises(DatasetError, match=r"Line 3 is a Qualisys TSV's MARKER_NAMES, and its "
                           r"rows follow with no names of their own .*or as C3D \(import-c3d\)"):  # fmt: skip
            read_csv(tmp_path / "T3_c.tsv", 50.0, unit="mm", header_line=line)


QTM_HEAD = [
    "NO_OF_FRAMES\t60", "NO_OF_CAMERAS\t8", "NO_OF_MARKERS\t1", "FREQUENCY\t50",
    "NO_OF_ANALOG\t0", "ANALOG_FREQUENCY\t0", "DESCRIPTION\t--",
    "TIME_STAMP\t2026-12-01, 10:00:00.000\t12.5", "DATA_INCLUDED\t3D",
]  # fmt: skip


def _qtm_session(path, events: list[tuple[str, int]], frames: int = 60) -> list[tuple]:
    """A Qualisys TSV of one session at 50 Hz, ``events`` (name, frame) listed before its
    header as QTM writes them (the frame, and its time from frame 1); its rows (frame, x, y, z
    in mm) returned."""
    rows = [(f, 10.0 * f + 3.0 * (f % 7), 400.0 - 2.0 * f, 300.0 + 0.5 * f * f / 10) for f in
            range(1, frames + 1)]  # fmt: skip
    lines = QTM_HEAD + [f"EVENT\t{n}\t{f}\t{(f - 1) / 50:.3f}" for n, f in events]
    lines += [
        "MARKER_NAMES\tRFIN",
        "TRAJECTORY_TYPES\tMeasured",
        "Frame\tTime\tRFIN X\tRFIN Y\tRFIN Z",
    ]
    lines += [f"{f}\t{(f - 1) / 50:.3f}\t{x:.3f}\t{y:.3f}\t{z:.3f}" for f, x, y, z in rows]
    path.write_text("\n".join(lines) + "\n")
    return rows


def _trials_csv(path, rows, spans: list[tuple[int, int, str]]) -> None:
    """The rows of frames ``a..b`` (both kept) of each span as a CSV with its own trajectory
    and label: what a cut must read."""
    out = ["trajectory,t,x,y,z,label"]
    for k, (a, b, label) in enumerate(spans, 1):
        out += [f"{k},{f / 50},{x / 1e3},{y / 1e3},{z / 1e3},{label}" for f, x, y, z in rows
                if a <= f <= b]  # fmt: skip
    path.write_text("\n".join(out) + "\n")


def test_a_qualisys_session_is_cut_at_its_events_by_frame_or_by_time(tmp_path):
    """A QTM session's Start and Stop events cut it into the trials they mark, each from its
    Start's frame to its Stop's, both kept, read the same by the Frame column and by the Time
    column, and exactly as a file of those rows with a trajectory column; their labels from
    the file's name, or from a trial list by their number in the file.  START alone runs each
    trial to the next START.  An event outside the rows (a cropped export) is left out and
    counted."""
    tsv = tmp_path / "P02_left.tsv"
    rows = _qtm_session(
        tsv, [("Start", 5), ("Stop", 20), ("start", 31), ("Stop", 52), ("Stop", 80)]
    )
    ref = tmp_path / "ref.csv"
    _trials_csv(ref, rows, [(5, 20, "left"), (31, 52, "left")])
    expected = read_csv(ref, 50.0)
    read = dict(header_line=17, unit="mm", cut_at="Start,Stop", name_pattern=r"_(?P<label>[a-z]+)")
    for t in ("Frame", "Time"):
        notes: list[str] = []
        ds = read_csv(tsv, 50.0, notes=notes, columns=column_map(f"t={t},x=RFIN X,y=RFIN Y,"
                      "z=RFIN Z"), **read)  # fmt: skip
        assert ds.lengths.tolist() == expected.lengths.tolist() == [16, 22]
        np.testing.assert_allclose(ds.positions, expected.positions, atol=1e-12)
        kind = "frames" if t == "Frame" else "times"
        assert f"cut P02_left.tsv into 2 trials at its events ('Start' to 'Stop', at their " \
            f"{kind}); left out 22 rows outside every trial; left out 1 event outside its " \
            "rows" in notes  # fmt: skip
        assert not any("read whole" in n for n in notes)
    columns = column_map("t=Frame,x=RFIN X,y=RFIN Y,z=RFIN Z")
    log = tmp_path / "log.csv"
    log.write_text("trial,target\n2,right\n1,left\n")
    listed = TrialList(log, {"trajectory": "trial", "label": "target"})
    ds = read_csv(tsv, 50.0, columns=columns, header_line=17, unit="mm", cut_at="Start,Stop",
                  trial_list=listed)  # fmt: skip
    assert [ds.class_names[c] for c in ds.labels] == ["left", "right"]
    np.testing.assert_allclose(ds.positions, expected.positions, atol=1e-12)
    _trials_csv(ref, rows, [(5, 30, "left"), (31, 60, "left")])  # START alone: to the next
    ds = read_csv(tsv, 50.0, columns=columns, **{**read, "cut_at": "START"})
    np.testing.assert_allclose(ds.positions, read_csv(ref, 50.0).positions, atol=1e-12)
    assert ds.lengths.tolist() == [26, 30]


def test_a_qualisys_cut_that_cannot_be_made_is_refused_naming_why(tmp_path):
    tsv = tmp_path / "P02_left.tsv"
    _qtm_session(tsv, [("Start", 5), ("Stop", 20), ("Start", 31), ("Start", 40), ("Stop", 52)])
    read = dict(columns=column_map("t=Frame,x=RFIN X,y=RFIN Y,z=RFIN Z"), unit="mm",
                name_pattern=r"_(?P<label>[a-z]+)", header_line=17)  # fmt: skip
    with pytest.raises(DatasetError, match=r"P02_left.tsv line 12: the 'Start' event has no "
                       r"'Stop' after it before the next 'Start'"):  # fmt: skip
        read_csv(tsv, 50.0, cut_at="Start,Stop", **read)
    with pytest.raises(DatasetError, match=r"no event 'Go' \(--cut-at\) is listed; its events: "
                       r"Start \(3\), Stop \(2\)"):  # fmt: skip
        read_csv(tsv, 50.0, cut_at="Go", **read)
    with pytest.raises(DatasetError, match=r"lists none before its header line: is --header-line"):
        _qtm_session(tmp_path / "P03_left.tsv", [])  # exported without its events
        read_csv(tmp_path / "P03_left.tsv", 50.0, cut_at="Start", **{**read, "header_line": 12})
    with pytest.raises(DatasetError, match=r"--cut-at takes START or START,STOP"):
        read_csv(tsv, 50.0, cut_at="Start,Stop,End", **read)
    with pytest.raises(DatasetError, match=r"--cut-at cuts a session at the events .*--trials-by"):
        read_csv(tsv, 50.0, cut_at="Start", trials_by="time", **read)
    text = tsv.read_text().replace("EVENT\tStop\t20\t0.380", "EVENT\tStop\t\t")
    tsv.write_text(text)
    with pytest.raises(DatasetError, match=r"line 11: the event 'Stop' has no frame \(got ''\)"):
        read_csv(tsv, 50.0, cut_at="Start,Stop", **read)
    log = tmp_path / "log.csv"
    log.write_text("trial,target\n1,left\n2,right\n")
    listed = TrialList(log, {"trajectory": "trial", "label": "target"})
    tsv.write_text(text.replace("EVENT\tStop\t\t", "EVENT\tStop\t20\t0.380"))
    (tmp_path / "P03_left.tsv").write_text(tsv.read_text())
    with pytest.raises(DatasetError, match=r"log.csv has no file column: with 2 session files, each "
                       r"trial is named by its file \(and its number in the file\)"):  # fmt: skip
        read_csv([tsv, tmp_path / "P03_left.tsv"], 50.0, cut_at="Start", trial_list=listed,
                 **{k: v for k, v in read.items() if k != "name_pattern"})  # fmt: skip
    csv = tmp_path / "ab.csv"
    csv.write_text("trajectory,t,x,y,z,label\n1,0,0,0,0,a\n1,0.1,0,0,1,a\n")
    with pytest.raises(DatasetError, match=r"ab.csv: --cut-at cuts a file that is one session, "
                       r"and this one has a trajectory column"):  # fmt: skip
        read_csv(csv, 50.0, cut_at="Start")


def _reach(rate: float, seconds: float, length: float = 0.4, noise: float = 5e-4, seed: int = 0):
    """A minimum-jerk reach of ``length`` m in ``seconds`` at ``rate`` Hz, with 0.5 mm of
    sensor noise, between 0.2 s of rest at each end: times and positions (m)."""
    t = np.arange(0.0, seconds + 0.4, 1.0 / rate)
    s = np.clip((t - 0.2) / seconds, 0.0, 1.0)
    s = 10 * s**3 - 15 * s**4 + 6 * s**5
    xyz = np.column_stack([length * s, 0.25 * length * np.sin(np.pi * s), 0.1 * length * s])
    return t, xyz + np.random.default_rng(seed).normal(0.0, noise, xyz.shape)


def test_spikes_are_read_as_missing_and_a_hands_own_motion_is_kept():
    """A sample, or two, far off the hand's path and back faster than a hand can move (a marker
    swapped for a frame, a ghost) is missing; a reach of a person's, the fastest too, keeps every
    sample, at 30 to 240 Hz; so do a longer excursion, the first and last samples, and a spike's
    neighbours.  Each of these makes the test fail (each tried): runs found from the line through
    a sample's neighbours instead of their median (a spike's neighbours go too); the run that
    needs the largest acceleration taken first instead of the one farthest off; no sample
    looked at beside those off the median; spikes a sample apart looked at apart; d / T**2 for
    the acceleration."""
    for rate in (30.0, 100.0, 240.0):
        for seconds in (0.6, 0.3):  # 0.3 s: 2.5 m/s and 26 m/s^2 at their peaks, a fast reach
            t, xyz = _reach(rate, seconds)
            assert spikes_as_missing(t, xyz)[1] == 0, (rate, seconds)
    t, xyz = _reach(100.0, 0.8)
    spiked = xyz.copy()
    spiked[10] += [0.05, 0.0, 0.0]  # at rest: a ghost 5 cm away
    spiked[30:32] += [0.0, 0.04, 0.0]  # in motion: two samples 4 cm off
    spiked[49:52] = np.nan  # lost for 3 samples, then off for one
    spiked[52] += [0.0, 0.0, -0.06]
    spiked[70:73] += [0.05, 0.0, 0.0]  # three samples: not a spike (kept)
    spiked[0] += [0.05, 0.0, 0.0]  # the first sample: no neighbour before it (kept)
    out, made = spikes_as_missing(t, spiked)
    gone = np.flatnonzero(np.isnan(out[:, 0]) & ~np.isnan(spiked[:, 0]))
    assert gone.tolist() == [10, 30, 31, 52] and made == 4
    np.testing.assert_array_equal(out[~np.isnan(out[:, 0])], spiked[~np.isnan(out[:, 0])])
    t, xyz = _reach(100.0, 0.6)
    spiked = xyz.copy()
    spiked[40] += [0.0, 0.06, 0.0]  # two spikes with one sample between them
    spiked[42] += [0.0, -0.09, 0.03]
    out, made = spikes_as_missing(t, spiked)
    assert np.flatnonzero(np.isnan(out[:, 0])).tolist() == [40, 42]
    t, xyz = _reach(60.0, 0.6)
    for back in (0.06, 0.08):  # two samples back along the hand's way, at its fastest
        spiked = xyz.copy()
        spiked[30:32] -= [back, 0.0, 0.0]
        out, made = spikes_as_missing(t, spiked)
        assert np.flatnonzero(np.isnan(out[:, 0])).tolist() == [30, 31], back
    t, xyz = _reach(30.0, 0.8)
    spiked = xyz.copy()
    spiked[12] += [0.0, 0.05, 0.0]  # at 30 Hz: 5 cm for a sample needs 180 m/s^2 (missing)
    spiked[20:22] += [0.0, 0.05, 0.0]  # two samples 5 cm off: 80 m/s^2, a hand's (kept)
    out, made = spikes_as_missing(t, spiked)
    assert np.flatnonzero(np.isnan(out[:, 0])).tolist() == [12] and made == 1
    t[11:14] = t[11]  # time stamps repeated (a stream's bad stamps): no division by no time
    with np.errstate(all="raise"):
        spikes_as_missing(t, spiked)


def test_an_import_reads_spikes_as_missing_and_says_so_unless_kept(tmp_path):
    t, xyz = _reach(100.0, 0.6)
    xyz[40] += [0.08, 0.0, 0.0]
    rows = ["trajectory,t,x,y,z,label"] + [f"1,{a:.4f},{x:.6f},{y:.6f},{z:.6f},left" for a, (x, y, z)
                                           in zip(t, xyz)]  # fmt: skip
    (tmp_path / "a.csv").write_text("\n".join(rows) + "\n")
    notes: list[str] = []
    ds = read_csv(tmp_path / "a.csv", 100.0, notes=notes)
    assert np.flatnonzero(np.isnan(ds.positions[:, 0])).tolist() == [40]
    assert "read 1 sample in 1 recording as missing spikes: each lay over 2 cm off the hand's " \
        "path for at most 2 samples, which would take over 150 m/s^2 there and back (no hand; a " \
        "marker swapped or a ghost); --keep-spikes keeps them" in notes  # fmt: skip
    notes = []
    kept = read_csv(tmp_path / "a.csv", 100.0, notes=notes, keep_spikes=True)
    assert not np.isnan(kept.positions).any() and not any("spike" in n for n in notes)
    points = np.stack([xyz * 1e3, xyz * 1e3 + 50.0], axis=1)  # two markers, in mm
    write_c3d(tmp_path / "T1_a.c3d", points, ["RFIN", "RWRA"], rate=100.0)
    notes = []
    ds = read_c3d(tmp_path / "T1_a.c3d", 100.0, "RFIN", r"T(?P<label>\d)_", notes=notes)
    assert np.flatnonzero(np.isnan(ds.positions[:, 0])).tolist() == [40]
    assert any(n.startswith("read 1 sample in 1 marker as missing spikes") for n in notes), notes
    kept = read_c3d(tmp_path / "T1_a.c3d", 100.0, "RFIN", r"T(?P<label>\d)_", keep_spikes=True)
    assert not np.isnan(kept.positions).any()


def test_a_file_without_a_header_reads_its_columns_by_position(tmp_path):
    """MATLAB's csvwrite writes no header: with --no-header and each column by its position, the
    rows read exactly as the same file with a header, its first row kept; the columns not given
    are the ignored ones, by position.  A QTM take exported without its column header, its rows
    holding their frame after MARKER_NAMES, reads at its FREQUENCY as with the header.  Without
    positions it is refused, and a header line of numbers names --no-header.  Reading the first
    row as a header (dropped) makes the test fail (tried)."""
    rows = [f"{k // 12 + 1},{(k % 12) / 50:.2f},{0.01 * k:.4f},{0.002 * k * k:.4f},0.3,"
            f"{2 - k // 12},{k}" for k in range(24)]  # fmt: skip
    (tmp_path / "named.csv").write_text("trajectory,t,x,y,z,label,n\n" + "\n".join(rows) + "\n")
    (tmp_path / "bare.csv").write_text("\n".join(rows) + "\n")
    columns = column_map("trajectory=#1,t=#2,x=#3,y=#4,z=#5,label=#6")
    named = read_csv(tmp_path / "named.csv", 50.0, columns=column_map("t=t,x=x,y=y,z=z"))
    bare = read_csv(tmp_path / "bare.csv", 50.0, columns=columns, no_header=True)
    assert bare.lengths.tolist() == named.lengths.tolist() == [12, 12]
    np.testing.assert_array_equal(bare.positions, named.positions)
    assert bare.labels.tolist() == named.labels.tolist()
    assert ignored_columns(tmp_path / "bare.csv", columns, no_header=True) == ["#7"]
    with pytest.raises(DatasetError, match=r"--no-header: a file without a header names no "
                       r"columns; give each by its position"):  # fmt: skip
        read_csv(tmp_path / "bare.csv", 50.0, no_header=True)
    with pytest.raises(DatasetError, match=r"--no-header: t=time names a column"):
        read_csv(tmp_path / "bare.csv", 50.0, no_header=True, columns=column_map("t=time,x=#3"))
    with pytest.raises(DatasetError, match=r"Line 1 holds numbers, not names: a file without a "
                       r"header is read with --no-header"):  # fmt: skip
        read_csv(tmp_path / "bare.csv", 50.0)
    tsv = QTM_HEAD + ["MARKER_NAMES\tRFIN", "Frame\tTime\tRFIN X\tRFIN Y\tRFIN Z"]
    tsv += [f"{f}\t{(f - 1) / 50:.3f}\t{3.0 * f}\t{400.0 - f * f / 5}\t300" for f in range(1, 21)]
    (tmp_path / "T1_with.tsv").write_text("\n".join(tsv) + "\n")
    (tmp_path / "T1_bare.tsv").write_text("\n".join(tsv[:10] + tsv[11:]) + "\n")
    read = dict(unit="mm", name_pattern=r"T(?P<label>\d)_")
    notes: list[str] = []
    ds = read_csv(tmp_path / "T1_bare.tsv", 50.0, header_line=11, no_header=True, notes=notes,
                  columns=column_map("t=#1,x=#3,y=#4,z=#5"), **read)  # fmt: skip
    want = read_csv(tmp_path / "T1_with.tsv", 50.0, header_line=11,
                    columns=column_map("t=Frame,x=RFIN X,y=RFIN Y,z=RFIN Z"), **read)  # fmt: skip
    np.testing.assert_array_equal(ds.positions, want.positions)
    assert "t read as frame numbers at 50 Hz, the rate line 4 of T1_bare.tsv gives" in notes
    with pytest.raises(DatasetError, match=r"rows that hold their frame or time read by "
                       r"position: --no-header --header-line 11 --columns t=#1"):  # fmt: skip
        read_csv(tmp_path / "T1_bare.tsv", 50.0, header_line=10, **read)


def test_a_qualisys_tsv_without_frame_or_time_reads_each_row_as_the_next_frame(tmp_path):
    """QTM's TSV export without its time data has no Frame or Time column: at the FREQUENCY its
    lines give, each row is the next frame, and the take reads, and cuts at its events, exactly
    as with its Frame column; with its column header left out too (--no-header), the same.  A
    file of 8 rows, too short to tell frames by, still reads them so.  NO_OF_FRAMES other than
    the rows is refused (a frame left out would move the rest); so is --t-unit.  The 8-row file
    read as seconds (each row a frame only where t looks like frames) fails the test (tried)."""
    tsv = tmp_path / "P02_left.tsv"
    _qtm_session(tsv, [("Start", 5), ("Stop", 20), ("Start", 31), ("Stop", 52)])
    lines = tsv.read_text().splitlines()
    plain = lines[:15] + ["RFIN X\tRFIN Y\tRFIN Z"] + ["\t".join(r.split("\t")[2:]) for r in
                                                        lines[16:]]  # fmt: skip
    (tmp_path / "P02_plain.tsv").write_text("\n".join(plain) + "\n")
    (tmp_path / "P02_bare.tsv").write_text("\n".join(plain[:15] + plain[16:]) + "\n")
    read = dict(header_line=16, unit="mm", name_pattern=r"_(?P<label>[a-z]+)")
    framed = column_map("t=Frame,x=RFIN X,y=RFIN Y,z=RFIN Z")
    named = column_map("x=RFIN X,y=RFIN Y,z=RFIN Z")
    for cut in (None, "Start,Stop"):
        want = read_csv(tsv, 50.0, columns=framed, cut_at=cut, **read)
        notes: list[str] = []
        ds = read_csv(tmp_path / "P02_plain.tsv", 50.0, columns=named, cut_at=cut, notes=notes,
                      **read)  # fmt: skip
        np.testing.assert_array_equal(ds.positions, want.positions)
        assert ds.lengths.tolist() == want.lengths.tolist()
        assert any(n.startswith("P02_plain.tsv has no t column: each row read as the next frame, "
                                "at 50 Hz, the rate its own lines give") for n in notes)  # fmt: skip
        bare = read_csv(tmp_path / "P02_bare.tsv", 50.0, no_header=True, cut_at=cut,
                        columns=column_map("x=#1,y=#2,z=#3"), **read)  # fmt: skip
        np.testing.assert_array_equal(bare.positions, want.positions)
    short = plain[:16] + plain[16:24]
    short[0] = "NO_OF_FRAMES\t8"
    (tmp_path / "P02_short.tsv").write_text("\n".join(short) + "\n")
    ds = read_csv(tmp_path / "P02_short.tsv", 50.0, columns=named, **read)
    assert ds.lengths.tolist() == [8]  # 8 frames at 50 Hz, resampled at 50 Hz
    (tmp_path / "P02_gap.tsv").write_text("\n".join(plain[:30] + plain[31:]) + "\n")
    with pytest.raises(DatasetError, match=r"P02_gap.tsv line 1 says it holds 60 frames "
                       r"\(NO_OF_FRAMES\), and it has 59 rows"):  # fmt: skip
        read_csv(tmp_path / "P02_gap.tsv", 50.0, columns=named, **read)
    (tmp_path / "pos.csv").write_text("x,y,z,label\n" + "0.1,0.2,0.3,a\n" * 12)
    with pytest.raises(DatasetError, match=r"missing t\. Where each row is one frame, give their "
                       r"rate: --frame-rate HZ"):  # fmt: skip
        read_csv(tmp_path / "pos.csv", 50.0)
    assert read_csv(tmp_path / "pos.csv", 50.0, frame_hz=50.0).lengths.tolist() == [12]
    with pytest.raises(DatasetError, match=r"has no t column, so its rows are read as frames at "
                       r"50 Hz: leave out --t-unit ms"):  # fmt: skip
        read_csv(tmp_path / "P02_plain.tsv", 50.0, columns=named, t_unit="ms",
                 **read)  # fmt: skip


def test_a_spreadsheets_encodings_read_as_utf_8_does(tmp_path):
    """Windows-1252 (a spreadsheet's CSV on Windows) and UTF-16 with its mark (its Unicode text,
    tab-separated) give what UTF-8 gives, accents in names included; the 8-bit one is noted.
    Before, both stopped with a bare codec error that named no file."""
    text = "trajectory,t,x,y,z,label,subject\n" + "".join(
        f"{j},{k / 10},{0.1 * k},{0.2 * j},0.3,{name},P0{j}\n"
        for j, name in [(1, "Schüssel"), (2, "Gießform")] for k in range(4)
    )  # fmt: skip
    (tmp_path / "utf8.csv").write_text(text, encoding="utf-8")
    (tmp_path / "win.csv").write_bytes(text.encode("cp1252"))
    (tmp_path / "u16.csv").write_bytes(text.replace(",", "\t").encode("utf-16"))
    want = read_csv(tmp_path / "utf8.csv", 10.0, notes=(plain := []))
    for name in ("win.csv", "u16.csv"):
        notes: list[str] = []
        got = read_csv(tmp_path / name, 10.0, notes=notes)
        assert list(got.class_names) == ["Gießform", "Schüssel"] == list(want.class_names)
        assert got.labels.tolist() == want.labels.tolist()
        assert got.subject.tolist() == want.subject.tolist() == [1, 2]
        np.testing.assert_array_equal(got.positions, want.positions)
        noted = [n for n in notes if "is not UTF-8" in n]
        assert noted == (
            ["win.csv is not UTF-8: read as Windows-1252, as a spreadsheet on Windows saves a CSV; "
             "its numbers read the same, and the accents of its names (subjects, labels, "
             "columns) as that code page writes them"] if name == "win.csv" else []
        )  # fmt: skip
    assert not any("UTF-8" in n for n in plain)


def test_where_keeps_the_hands_rows_of_a_file_of_one_row_per_sensor(tmp_path):
    """An electromagnetic tracker's export, a row per sensor and sample (sensor 2 on the hand,
    1 on the forearm), in inches: --where sensor=2 reads the hand's rows alone, as a file of
    them gives, and says how many it kept; without it, the two sensors' rows at one t are
    refused, naming --where.  A hand tracker's 21 landmarks a frame: landmark=8 (a column of
    the format too: --where reads the file's column, whatever --columns maps)."""
    hand = [(k / 10, 10 + k, 20 - k, 5.0) for k in range(6)]
    arm = [(t, x - 8, y + 3, z - 2) for t, x, y, z in hand]
    rows = ["Sensor,t,x,y,z,label"]
    for a, b in zip(arm, hand):
        rows += [f"1,{a[0]},{a[1]},{a[2]},{a[3]},slot_1", f"2,{b[0]},{b[1]},{b[2]},{b[3]},slot_1"]
    (tmp_path / "liberty.csv").write_text("\n".join(rows) + "\n")
    alone = ["t,x,y,z,label"] + [f"{t},{x},{y},{z},slot_1" for t, x, y, z in hand]
    (tmp_path / "hand.csv").write_text("\n".join(alone) + "\n")
    notes: list[str] = []
    ds = read_csv(tmp_path / "liberty.csv", 10.0, unit="in", keep=where_map(["sensor=2.0"]),
                  notes=notes)  # fmt: skip
    want = read_csv(tmp_path / "hand.csv", 10.0, unit="in")
    np.testing.assert_array_equal(ds.positions, want.positions)
    assert "kept 6 of 12 rows, those where sensor is 2.0 (--where)" in notes
    with pytest.raises(DatasetError, match=r"header must name the columns .*unknown 'sensor'"):
        read_csv(tmp_path / "liberty.csv", 10.0, unit="in")
    with pytest.raises(DatasetError, match=r"line 3: the file \(no trajectory column\) has two "
                       r"different samples at t = 0.0 .*--where COLUMN=VALUE keeps the hand's"):  # fmt: skip
        read_csv(tmp_path / "liberty.csv", 10.0, unit="in", columns=column_map("t=t"))
    with pytest.raises(DatasetError, match=r"liberty.csv: no row where Sensor is 3 \(--where\); "
                       r"'Sensor' holds '1', '2'"):  # fmt: skip
        read_csv(tmp_path / "liberty.csv", 10.0, keep=where_map(["Sensor=3"]))
    with pytest.raises(DatasetError, match=r"no column 'marker' \(--where marker=2\); the header "
                       r"has Sensor,t,x,y,z,label"):  # fmt: skip
        read_csv(tmp_path / "liberty.csv", 10.0, keep=where_map(["marker=2"]))
    for bad in (["sensor"], ["=2"], ["sensor=2", "SENSOR=1"]):
        with pytest.raises(DatasetError, match=r"--where (takes COLUMN=VALUE|gives column)"):
            where_map(bad)
    # landmarks: the label column is the format's and a --where column at once
    lm = ["frame,landmark,x,y,z,label"]
    lm += [f"{f},{k},{0.1 * k + 0.01 * f},0.2,0.3,{'slot_2' if k == 8 else 'none'}"
           for f in range(4) for k in range(21)]  # fmt: skip
    (tmp_path / "landmarks.csv").write_text("\n".join(lm) + "\n")
    for keep in (["landmark=8"], ["label=SLOT_2"]):
        tip = read_csv(tmp_path / "landmarks.csv", 2.0, frame_hz=2.0, keep=where_map(keep),
                       columns=column_map("t=frame"))  # fmt: skip
        np.testing.assert_allclose(tip.trajectory(0)[:, 0], [0.8, 0.81, 0.82, 0.83], atol=1e-6)
        assert list(tip.class_names) == ["slot_2"]
    assert ignored_columns(tmp_path / "landmarks.csv", column_map("t=frame"),
                           keep=where_map(["landmark=8"])) == []  # fmt: skip


def test_fill_down_reads_a_spreadsheets_merged_cells_as_the_file_with_every_row_filled(tmp_path):
    """A sheet whose trial, target and person cells are merged over each trial's rows exports
    them on the trial's first row only: refused, naming --fill-down; with it, read as the same
    file with every row filled, a note counting each column's filled rows, and --where
    reading a filled column's values.  The samples are never filled, an empty cell with no row
    above is still refused, and one file's values do not fill the next."""
    rows = [(f"r{k}", t / 10, 0.1 * t, 0.05 * k, 0.3, f"slot_{k}", f"P0{k % 2 + 1}")
            for k in (1, 2, 3) for t in range(5)]  # fmt: skip
    head = "trajectory,t,x,y,z,label,subject\n"
    full, merged = tmp_path / "full.csv", tmp_path / "merged.csv"
    full.write_text(head + "".join(",".join(map(str, r)) + "\n" for r in rows))
    merged.write_text(
        head
        + "".join(
            ",".join(map(str, r if r[1] == 0 else ("",) + r[1:5] + ("", ""))) + "\n" for r in rows
        )
    )
    with pytest.raises(DatasetError, match=r"merged.csv line 3: empty trajectory id: .*merged "
                       r"cells export so\), --fill-down takes each empty one from the row above"):  # fmt: skip
        read_csv(merged, 10.0)
    notes: list[str] = []
    ds, want = read_csv(merged, 10.0, fill_down=True, notes=notes), read_csv(full, 10.0)
    np.testing.assert_array_equal(ds.positions, want.positions)
    assert ds.labels.tolist() == want.labels.tolist() == [0, 1, 2]
    assert ds.subject.tolist() == want.subject.tolist() == [2, 1, 2]
    assert (
        "filled down 12 trajectory, 12 label, 12 subject (--fill-down): each empty one took the "
        "value of the row above, as merged cells mean" in notes
    )
    one = read_csv(merged, 10.0, fill_down=True, keep=where_map(["subject=P01"]))
    np.testing.assert_array_equal(one.positions, want.positions[want.offsets[1] : want.offsets[2]])
    unfilled = tmp_path / "samples.csv"  # an empty t is no value to fill from above
    unfilled.write_text(head + "a,0,0,0,0,x,1\n,,0.1,0,0,,\n")
    with pytest.raises(DatasetError, match=r"samples.csv line 3: t '' is not a number"):
        read_csv(unfilled, 10.0, fill_down=True)
    unfilled.write_text(head + "a,0,0,0,0,x,1\n,0.1,,,,,\n,0.2,1,0,0,,\n")  # missing stays so
    assert np.isnan(read_csv(unfilled, 10.0, fill_down=True).positions).sum() == 3
    first = tmp_path / "first.csv"
    first.write_text(head + ",0,0,0,0,x,1\n")
    with pytest.raises(DatasetError, match=r"first.csv line 2: empty trajectory id: no row above "
                       r"it in the file has one \(--fill-down\)"):  # fmt: skip
        read_csv(first, 10.0, fill_down=True)
    second = tmp_path / "second.csv"
    second.write_text(head + ",0.5,0,0,0,,\n")
    with pytest.raises(DatasetError, match=r"second.csv line 2: empty trajectory id: no row above"):
        read_csv([full, second], 10.0, fill_down=True)


def test_units_in_the_headers_names_are_read_and_checked_and_comment_lines_left_out(tmp_path):
    """``t [s], x (mm)``: a column named with its unit is the format's column, found by
    --columns by its name alone too, and the unit is checked as a units row's is (read in m,
    mm is refused naming --unit mm).  A logger's ``# ...`` lines among the rows, and the
    header repeated where two exports were joined end to end, are left out and counted."""
    rows = ["0,100,200,300,a", "# trial 1 paused", "0.1,110,200,300,a", "0.2,120,200,300,a"]
    (tmp_path / "u.csv").write_text("\n".join(["t [s],x (mm),y (mm),z (mm),label"] + rows) + "\n")
    plain = ["t,x,y,z,label"] + [r for r in rows if not r.startswith("#")]
    (tmp_path / "p.csv").write_text("\n".join(plain) + "\n")
    notes: list[str] = []
    got = read_csv(tmp_path / "u.csv", 10.0, unit="mm", notes=notes)
    want = read_csv(tmp_path / "p.csv", 10.0, unit="mm")
    np.testing.assert_array_equal(got.positions, want.positions)
    assert "left out 1 comment line (beginning with '#') among the rows" in notes
    with pytest.raises(DatasetError, match=r"u.csv line 1: the header gives x in 'mm', but it "
                       r"would be read in m: give --unit mm"):  # fmt: skip
        read_csv(tmp_path / "u.csv", 10.0)
    with pytest.raises(DatasetError, match=r"the header gives t in 's', .* in ms: give --t-unit s"):
        read_csv(tmp_path / "u.csv", 10.0, unit="mm", t_unit="ms")
    (tmp_path / "e.csv").write_text("\n".join(["Frame,Time (sec),X [mm],Y [mm],Z [mm],Target"]
                                              + [f"{k},{r}" for k, r in enumerate(plain[1:])]))  # fmt: skip
    mapped = read_csv(tmp_path / "e.csv", 10.0, unit="mm",
                      columns=column_map("t=time,x=X,y=y,z=z,label=target"))  # fmt: skip
    np.testing.assert_array_equal(mapped.positions, want.positions)
    assert ignored_columns(tmp_path / "e.csv", column_map("t=time,x=X,y=y,z=z,label=target")) == [
        "Frame"
    ]
    # two exports joined end to end (cat a.csv b.csv): the second header, and its units row, left out
    one = "trajectory,t,x,y,z,label\n,s,mm,mm,mm,\n"
    a = one + "1,0,100,200,300,a\n1,0.1,110,200,300,a\n"
    b = one + "2,0,100,200,300,b\n2,0.1,120,200,300,b\n"
    (tmp_path / "ab.csv").write_text(a + b)
    notes = []
    ab = read_csv(tmp_path / "ab.csv", 10.0, unit="mm", notes=notes)
    assert ab.lengths.tolist() == [2, 2] and list(ab.class_names) == ["a", "b"]
    np.testing.assert_allclose(ab.trajectory(1)[-1], [0.12, 0.2, 0.3])
    assert "left out 1 line repeating the header among the rows, as files joined end to end " \
        "have" in notes  # fmt: skip


def test_a_binary_file_given_as_a_csv_is_refused_saying_what_it_is_and_what_reads_it(tmp_path):
    """Read as text, a workbook, a MATLAB or HDF5 file, a C3D file or a dataset file gave a
    "header" of its bytes; now each is named, with what reads it."""
    import gzip
    import zipfile

    with zipfile.ZipFile(tmp_path / "book.xlsx", "w") as z:
        z.writestr("xl/workbook.xml", "<workbook/>")
    with zipfile.ZipFile(tmp_path / "trials.zip", "w") as z:
        z.writestr("trial_1.csv", HEADER + "a,0,0,0,0,x\n")
    (tmp_path / "s.csv.gz").write_bytes(gzip.compress((HEADER + "a,0,0,0,0,x\n").encode()))
    (tmp_path / "old.xls").write_bytes(b"\xd0\xcf\x11\xe0\xa1\xb1\x1a\xe1" + bytes(100))
    (tmp_path / "m.mat").write_bytes(b"MATLAB 5.0 MAT-file, Platform: GLNXA64" + bytes(100))
    (tmp_path / "d.h5").write_bytes(b"\x89HDF\r\n\x1a\n" + bytes(100))
    c3d = write_c3d(tmp_path / "t.c3d", np.zeros((5, 1, 3)), ["RFIN"])
    npz = tmp_path / "d.npz"
    np.savez(npz, a=np.zeros(3))
    for path, said in [
        (tmp_path / "book.xlsx", r"a zip file, as an Excel or LibreOffice workbook .* save its "
                                 r"sheet as CSV \(UTF-8\)"),
        (tmp_path / "old.xls", r"an old Excel workbook \(.xls\)"),
        (tmp_path / "trials.zip", r"a zip archive: unzip it"),
        (tmp_path / "s.csv.gz", r"compressed with gzip \(.gz\): gunzip it"),
        (tmp_path / "m.mat", r"a MATLAB file \(.mat\)"),
        (tmp_path / "d.h5", r"an HDF5 file"),
        (c3d, r"a C3D file: python -m hrc_viz.data import-c3d reads it"),
        (npz, r"a dataset file already \(numpy's .npz\)"),
    ]:  # fmt: skip
        with pytest.raises(DatasetError, match=rf"{path.name} is not a text file of rows: it is "
                           + said):  # fmt: skip
            read_csv(path, 30.0)


def _reach_rows(xyz, blank: set[int], cell: str) -> str:
    """``t,x,y,z,label`` rows of a reach at 50 Hz in mm, the rows in ``blank`` written as
    ``cell`` in x, y and z (a marker not seen)."""
    rows = ["t,x,y,z,label"]
    for k, (x, y, z) in enumerate(xyz):
        v = (cell,) * 3 if k in blank else (f"{x:.3f}", f"{y:.3f}", f"{z:.3f}")
        rows.append(f"{k / 50:.2f},{','.join(v)},slot_1")
    return "\n".join(rows) + "\n"


def test_samples_at_exactly_zero_beside_a_far_hand_are_a_marker_not_seen(tmp_path):
    """An export that writes a marker it did not see as 0, 0, 0 (a Qualisys TSV, a tracker's
    lost frame) reads as one that leaves the cells empty: in the middle of a reach and at both
    ends, in a motion-capture frame in mm, with a note.  A recording of displacements from its
    start, whose first sample is (0, 0, 0), keeps it."""
    s = np.linspace(0, 1, 40)[:, None]
    reach = np.array([600.0, 1100.0, 900.0]) + s * np.array([400.0, 200.0, 0.0])
    blank = {0, 17, 18, 19, 38, 39}
    (tmp_path / "z.csv").write_text(_reach_rows(reach, blank, "0"))
    (tmp_path / "e.csv").write_text(_reach_rows(reach, blank, ""))
    (tmp_path / "d.csv").write_text(_reach_rows(reach - reach[0], set(), "0"))
    notes: list[str] = []
    zeros = read_csv(tmp_path / "z.csv", 50.0, unit="mm", notes=notes)
    empty = read_csv(tmp_path / "e.csv", 50.0, unit="mm")
    np.testing.assert_array_equal(zeros.trajectory(0), empty.trajectory(0))
    assert np.isnan(zeros.trajectory(0)[[0, 17, 18, 19]]).all()
    assert (
        "read 6 samples at exactly (0, 0, 0), in 1 recording, as missing: just before and "
        "after, the hand was over 0.1 m from there, and 3 times farther than it moves in a sample "
        "elsewhere, as an export writes a marker it did not see (a Qualisys TSV, a tracker's lost "
        "frame)" in notes
    )  # fmt: skip
    notes = []
    moved = read_csv(tmp_path / "d.csv", 50.0, unit="mm", notes=notes)
    np.testing.assert_allclose(moved.trajectory(0)[0], 0.0)
    assert not any("exactly (0, 0, 0)" in n for n in notes)
    # its steps over 0.1 m (a coarse rate): (0, 0, 0) is not 3 steps from the next, so it stays
    (tmp_path / "c.csv").write_text(_reach_rows((reach - reach[0])[::10], set(), "0"))
    coarse = read_csv(tmp_path / "c.csv", 50.0, unit="mm")
    assert np.linalg.norm(coarse.trajectory(0)[1]) > 0.1
    np.testing.assert_allclose(coarse.trajectory(0)[0], 0.0)


TRC = (  # OpenSim's TRC: keys over their values on lines 2 and 3, markers on 4, X1.. on 5
    "PathFileType\t4\t(X/Y/Z)\tT2_reach.trc\n"
    "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\n"
    "60.00\t60.00\t19\t2\tmm\t60.00\n"
    "Frame#\tTime\tLFIN\t\t\tRFIN\t\t\n"
    "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n"
    + "".join(f"{k}\t{(k - 1) / 60:.5f}\t0\t0\t0\t{20 * k}\t{10 * k}\t500\n" for k in range(1, 20))
)


def test_a_trc_file_gives_its_rate_and_unit_on_a_line_of_keys_over_their_values(tmp_path):
    """Its Time column and its Frame# column at DataRate read the same reach; its Units (mm) is
    checked against --unit."""
    p = tmp_path / "T2_reach.trc"
    p.write_text(TRC)
    read = dict(header_line=5, name_pattern=r"T(?P<label>\d)_", unit="mm")
    by_time = read_csv(p, 30.0, columns=column_map("t=#2,x=X2,y=Y2,z=Z2"), **read)
    notes: list[str] = []
    by_frame = read_csv(p, 30.0, columns=column_map("t=#1,x=X2,y=Y2,z=Z2"), notes=notes, **read)
    np.testing.assert_allclose(
        by_frame.positions, by_time.positions, atol=1e-5
    )  # Time has 5 decimals
    np.testing.assert_allclose(
        by_time.trajectory(0)[[0, -1]], [[0.02, 0.01, 0.5], [0.38, 0.19, 0.5]], atol=1e-5
    )
    assert "t read as frame numbers at 60 Hz, the rate line 3 of T2_reach.trc gives" in notes
    assert ignored_columns(p, column_map("t=#2,x=X2,y=Y2,z=Z2"), r"T(?P<label>\d)_", 5) == [
        "#1", "X1", "Y1", "Z1"
    ]  # fmt: skip
    with pytest.raises(
        DatasetError, match=r"T2_reach.trc line 3: the export gives its lengths in 'mm', but they "
        r"would be read in m: give --unit mm",
    ):  # fmt: skip
        read_csv(p, 30.0, columns=column_map("t=#2,x=X2,y=Y2,z=Z2"), **{**read, "unit": "m"})


def test_a_length_unit_an_exports_own_lines_give_is_checked_and_a_header_further_down_hinted(
    tmp_path,
):
    m = tmp_path / "motive.csv"
    m.write_text(MOTIVE.format(capture="120.0"))
    read = dict(columns=column_map("t=Time (Seconds),x=X,y=Y,z=Z"), name_pattern="(?P<label>m)o")
    with pytest.raises(
        DatasetError, match=r"motive.csv line 1: the export gives its lengths in 'Millimeters', "
        r"but they would be read in m: give --unit mm",
    ):  # fmt: skip
        read_csv(m, 30.0, header_line=5, **read)
    ds = read_csv(m, 30.0, header_line=5, unit="mm", **read)
    np.testing.assert_allclose(ds.trajectory(0)[-1], [0.24, 0.48, 0.0], atol=1e-9)
    with pytest.raises(
        DatasetError, match=r"motive.csv line 1: .* Line 5 names time \(seconds\),x,y,z: is it "
        r"the header\? Give --header-line 5",
    ):  # fmt: skip
        read_csv(m, 30.0, unit="mm", **read)
    p = tmp_path / "vicon.csv"
    p.write_text(VICON)
    with pytest.raises(
        DatasetError, match=r"line 3: no column 'frame' for t.* Give --header-line 4"
    ):
        read_csv(p, 50.0, unit="mm", header_line=3, columns=column_map("t=Frame,x=X,y=Y,z=Z"),
                 name_pattern=r"(?P<label>v)icon")  # fmt: skip
    with pytest.raises(DatasetError, match=r"line 1: .*subject\)") as refused:
        read_csv(p, 50.0)  # no line names t,x,y,z,label: no hint
    assert "--header-line" not in str(refused.value)


def test_a_repeated_column_name_is_given_by_its_position(tmp_path):
    """An export with a rotation's X,Y,Z and then the position's X,Y,Z: x=X is refused, naming
    the positions; x=#6 takes the position."""
    p = tmp_path / "rigid.csv"
    rows = [("Frame", "Time", "X", "Y", "Z", "X", "Y", "Z", "Trial", "Target")]
    rows += [
        (str(k), f"{k / 10}", "0.1", "0.2", "0.3", f"{k}", f"{2 * k}", "0", "a", "t1")
        for k in range(4)
    ]
    p.write_text("".join(",".join(r) + "\n" for r in rows))
    with pytest.raises(
        DatasetError, match=r"line 1: column 'x' \(x\) is repeated, as #3, #6: give the one you "
        r"mean by its position, e.g. --columns x=#3",
    ):  # fmt: skip
        read_csv(p, 10.0, columns=column_map("t=Time,x=X,y=Y,z=Z,trajectory=Trial,label=Target"))
    cols = column_map("t=Time,x=#6,y=#7,z=#8,trajectory=Trial,label=Target")
    ds = read_csv(p, 10.0, columns=cols)
    np.testing.assert_allclose(ds.trajectory(0)[:, 0], [0, 1, 2, 3])
    np.testing.assert_allclose(ds.trajectory(0)[:, 1], [0, 2, 4, 6])
    assert ignored_columns(p, cols) == ["Frame", "X", "Y", "Z"]
    with pytest.raises(
        DatasetError, match=r"no column #11 for x \(--columns x=#11\); the header has 10 columns"
    ):
        read_csv(p, 10.0, columns={**cols, "x": "#11"})
    with pytest.raises(DatasetError, match="one column of the file is given for two"):
        read_csv(p, 10.0, columns={**cols, "y": "#6"})
