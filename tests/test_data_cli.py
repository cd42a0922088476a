"""``python -m hrc_viz.data`` as a user runs it: generate, info, import-csv, demo (and the shipped demo asset)."""

from __future__ import annotations

import hashlib
import re
import subprocess
import sys
from pathlib import Path

import yaml
from conftest import SMALL, START_NOTE, notes_besides_start

ROOT = Path(__file__).resolve().parent.parent


def cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, "-m", "hrc_viz.data", *args],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=300,
    )


def test_generate_then_info(tmp_path):
    small = tmp_path / "small.yaml"
    small.write_text(yaml.safe_dump(SMALL))
    proc = cli("--config", str(small), "generate", "--out", str(tmp_path / "out"), "--seed", "1")
    assert proc.returncode == 0, proc.stderr
    assert "reference (nearest class-mean prefix)" in proc.stdout and "100%:" in proc.stdout
    assert "encode + augment" in proc.stderr  # the progress bar
    proc = cli("info", str(tmp_path / "out" / "split_2" / "val.npz"))
    assert proc.returncode == 0
    assert (
        "20 trajectories" in proc.stdout
        and "class balance" in proc.stdout
        and "augmented: 12, original: 8" in proc.stdout
    )
    # each class as the models number it, then its name quoted (an import's names may be digits)
    assert re.search(r"^    0 'slot_1': \d+ \(\d+\.\d %\)$", proc.stdout, re.M), proc.stdout


def test_import_csv_and_errors(tmp_path):
    csv = tmp_path / "mine.csv"
    csv.write_text(
        "trajectory,t,x,y,z,label\nr1,0,0,0,0,left\nr1,0.5,0.1,0,0,left\nr2,0,0,0,0,right\nr2,0.4,0,0.1,0,right\n"
    )
    proc = cli("import-csv", str(csv), "--out", str(tmp_path / "mine.npz"), "--rate", "10")
    assert proc.returncode == 0, proc.stderr
    assert "2 trajectories" in proc.stdout and "0 'left': 1" in proc.stdout
    assert "subjects" not in proc.stdout
    csv.write_text(  # who made each recording, in a column of its own
        "trajectory,t,x,y,z,label,subject\nr1,0,0,0,0,left,4\nr1,0.5,0.1,0,0,left,4\n"
        "r2,0,0,0,0,right,9\nr2,0.4,0,0.1,0,right,9\n"
    )
    proc = cli("import", str(csv), "--out", str(tmp_path / "people.npz"), "--rate", "10")  # alias
    assert proc.returncode == 0, proc.stderr
    assert "subjects: 2 (4, 9)" in proc.stdout and not notes_besides_start(proc.stdout)
    assert START_NOTE in proc.stdout  # at a constant speed from the first sample: in mid-motion
    assert "how each person moves" in proc.stdout  # each person's pace, right after import
    assert "\n         9       1    0.40" in proc.stdout  # r2: 0.4 s, first to last sample
    csv.write_text(csv.read_text().replace(",4\n", ",P04\n").replace(",9\n", ",P09\n"))
    proc = cli("import", str(csv), "--out", str(tmp_path / "named.npz"), "--rate", "10")
    assert proc.returncode == 0, proc.stderr
    assert "subjects: 2 (4, 9)" in proc.stdout  # the people of the integer ids above
    assert "  subject names read as person ids, the number in each name: P04 -> 4, P09 -> 9" in (
        proc.stdout
    )
    csv.write_text("trajectory,t,x,y,z,label\nr1,0,0,0,0,left\nr1,0.5,300,0,0,left\n")  # mm
    proc = cli("import", str(csv), "--out", str(tmp_path / "mm.npz"))
    assert proc.returncode == 0 and "are x,y,z in mm? (--unit mm" in proc.stdout
    proc = cli("import", str(csv), "--out", str(tmp_path / "m.npz"), "--unit", "mm")
    assert proc.returncode == 0 and not notes_besides_start(proc.stdout)
    csv.write_text("trial,time,x,y,z,label,frame\nr1,0,0,0,0,left,1\nr1,0.5,0.1,0,0,left,2\n")
    proc = cli("import", str(csv), "--out", str(tmp_path / "export.npz"), "--rate", "10",
               "--columns", "trajectory=trial,t=time")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "1 trajectories" in proc.stdout and "  ignored columns: frame\n" in proc.stdout
    proc = cli("import", str(csv), "--out", str(tmp_path / "export.npz"))
    assert proc.returncode == 2 and "--columns t=time,x=pos_x,... names yours" in proc.stderr
    csv.write_text("trajectory,t,x,y,z,label\nr1,0,0,0,0,left\nr1,oops,0.1,0,0,left\n")
    proc = cli("import-csv", str(csv), "--out", str(tmp_path / "bad.npz"))
    assert proc.returncode == 2 and "line 3: t 'oops' is not a number" in proc.stderr
    proc = cli("info", str(tmp_path / "nope.npz"))
    assert proc.returncode == 2 and "dataset file not found" in proc.stderr


def test_import_csv_of_a_folder_of_one_file_per_trial_reads_people_and_labels_from_names(tmp_path):
    """A lab's export: sub-<k>/trial_<target>_<rep>.csv, each with its own columns (Frame, time,
    X, Y, Z in mm); --columns names them, --name-pattern reads person and target from the path."""
    from hrc_viz.data.format import load

    export = tmp_path / "export"
    for person in (1, 2):
        (export / f"sub-{person}").mkdir(parents=True)
        for target in (1, 2):
            rows = "".join(
                f"{k},{k / 20:.3f},{100 * target * k / 10:.1f},{50 * person * k / 10:.1f},0\n"
                for k in range(11)
            )
            (export / f"sub-{person}" / f"trial_{target}_1.csv").write_text(
                "Frame,time,X,Y,Z\n" + rows
            )
    out = tmp_path / "lab.npz"
    proc = cli("import-csv", str(export), "--out", str(out), "--rate", "20", "--unit", "mm",
               "--columns", "t=time,x=X,y=Y,z=Z", "--first-label", "1",
               "--name-pattern", r"sub-(?P<subject>\d+)/trial_(?P<label>\d+)_")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "4 trajectories" in proc.stdout and "subjects: 2 (1, 2)" in proc.stdout
    first, last = export / "sub-1" / "trial_1_1.csv", export / "sub-2" / "trial_2_1.csv"
    assert f"  from 4 files: {first} ... {last}\n" in proc.stdout
    assert "  ignored columns: Frame\n" in proc.stdout and not notes_besides_start(proc.stdout)
    ds = load(out)
    assert ds.subject.tolist() == [1, 1, 2, 2] and ds.labels.tolist() == [0, 1, 0, 1]
    assert abs(ds.trajectory(3)[-1, 0] - 0.2) < 1e-6 and abs(ds.trajectory(3)[-1, 1] - 0.1) < 1e-6
    proc = cli("import-csv", str(export), "--out", str(out), "--columns", "t=time,x=X,y=Y,z=Z",
               "--name-pattern", r"person(?P<subject>\d+)/trial_(?P<label>\d+)_")  # fmt: skip
    assert proc.returncode == 2 and "does not match its path" in proc.stderr
    assert "sub-1/trial_1_1.csv" in proc.stderr  # the first file it does not match, named


def test_import_csv_of_a_motion_capture_export_with_lines_before_its_header_and_a_units_row(
    tmp_path,
):
    from test_csv_import import VICON

    from hrc_viz.data.format import load

    for target in (1, 2):
        (tmp_path / f"T{target}_trial01.csv").write_text(VICON)
    files = [str(tmp_path / f"T{target}_trial01.csv") for target in (1, 2)]
    args = ["--out", str(tmp_path / "vicon.npz"), "--rate", "50", "--header-line", "4",
            "--columns", "t=Frame,x=X,y=Y,z=Z", "--frame-rate", "100", "--first-label", "1",
            "--name-pattern", r"T(?P<label>\d)_"]  # fmt: skip
    proc = cli("import-csv", *files, *args, "--unit", "mm")
    assert proc.returncode == 0, proc.stderr
    assert "2 trajectories" in proc.stdout and "  ignored columns: Sub Frame\n" in proc.stdout
    assert load(tmp_path / "vicon.npz").labels.tolist() == [0, 1]
    proc = cli("import-csv", *files, *args)  # the units row says mm
    assert proc.returncode == 2 and "line 5: this row gives x in 'mm'" in proc.stderr
    assert "give --unit mm" in proc.stderr
    at = args.index("--frame-rate")
    own_rate = args[:at] + args[at + 2 :]  # the files' line 2 gives it
    proc = cli("import-csv", *files, *own_rate, "--unit", "mm")
    assert proc.returncode == 0, proc.stderr
    assert (
        "  t read as frame numbers at the rate each file's own lines give: 100 Hz (2 files)\n"
        in (proc.stdout)
    )
    assert load(tmp_path / "vicon.npz").lengths.tolist() == [10, 10]
    at = own_rate.index("--header-line")
    proc = cli("import-csv", *files, *own_rate[:at], *own_rate[at + 2 :], "--unit", "mm")
    assert proc.returncode == 2 and "Line 4 names frame,x,y,z: is it the header? Give " \
        "--header-line 4" in proc.stderr  # fmt: skip


def test_merge_joins_one_reach_files_and_refuses_a_file_given_twice(tmp_path):
    import numpy as np

    from hrc_viz.data.format import from_trajectories, load

    names = ["slot_1", "slot_2"]
    files = []
    for k, (label, person) in enumerate([(0, 3), (1, 3), (1, 4)]):
        reach = np.linspace([0, 0, 0], [0.1 * (label + 1), 0.2, 0], 5 + k)
        files.append(str(tmp_path / f"reach_{k}.npz"))
        from_trajectories([reach], [label], names, 30.0, subject=[person]).save(files[-1])
    out = tmp_path / "mine.npz"
    proc = cli("merge", *files, "--out", str(out))
    assert proc.returncode == 0, proc.stderr
    assert "3 trajectories" in proc.stdout and "subjects: 2 (3, 4)" in proc.stdout
    assert "how each person moves" in proc.stdout
    ds = load(out)
    assert ds.lengths.tolist() == [5, 6, 7] and ds.subject.tolist() == [3, 3, 4]
    assert "note:" not in proc.stdout
    proc = cli("merge", *files[1:], "--out", str(out))  # no reach to slot_1
    assert "note: no trajectory of class 'slot_1' (no merged file has one" in proc.stdout
    proc = cli("merge", files[0], files[1], files[0], "--out", str(out))
    assert proc.returncode == 2 and "reach_0.npz is given twice" in proc.stderr
    from_trajectories([np.zeros((3, 3))], [0], names, 30.0).save(tmp_path / "nobody.npz")
    proc = cli("merge", files[0], str(tmp_path / "nobody.npz"), "--out", str(out))
    assert proc.returncode == 2 and "nobody.npz does not say who made its recordings" in proc.stderr


def test_shipped_demo_set_is_what_the_demo_command_makes(tmp_path):
    proc = cli("demo", "--out", str(tmp_path / "demo.npz"), "--seed", "0", "--per-slot", "3")
    assert proc.returncode == 0, proc.stderr
    shipped = ROOT / "assets" / "demo_recordings.npz"
    assert (
        hashlib.sha256(shipped.read_bytes()).digest()
        == hashlib.sha256((tmp_path / "demo.npz").read_bytes()).digest()
    )


def reaches(n_classes: int, per_class: int, rate: float, seed: int = 0):
    """Straight noisy reaches of varying speed to ``n_classes`` end points, by 3 subjects."""
    import numpy as np

    from hrc_viz.data.format import from_trajectories

    rng = np.random.default_rng(seed)
    trajs, labels, subjects = [], [], []
    for k in range(n_classes):
        goal = np.array([0.5, 0.1 * (k - n_classes / 2), 0.0])
        for j in range(per_class):
            n = int(rate * rng.uniform(0.8, 1.6))
            s = np.linspace(0.0, 1.0, n)[:, None] ** rng.uniform(0.8, 1.2)
            start = rng.normal(0.0, 0.02, 3)
            trajs.append(start + s * (goal - start) + rng.normal(0, 0.002, (n, 3)))
            labels.append(k)
            subjects.append(j % 3)
    names = [f"target_{k}" for k in range(n_classes)]
    return from_trajectories(trajs, labels, names, rate, subject=np.array(subjects))


def test_augment_any_dataset_keeps_sources_and_never_mixes_sets(tmp_path):
    import numpy as np

    from hrc_viz.data.format import load

    real = reaches(5, 6, 60.0)  # 5 classes at 60 Hz: nothing like the shipped cell
    real.save(tmp_path / "real.npz")
    png = tmp_path / "big.png"
    proc = cli(
        "augment", str(tmp_path / "real.npz"), "--out", str(tmp_path / "big.npz"), "--to", "200",
        "--plot", str(png),
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "encode + augment" in proc.stderr and "augmented: 170, original: 30" in proc.stdout
    # the figure: each class's originals at full strength, its copies (5 to 1) lightened
    import cv2

    from hrc_viz.data.plot import class_colour, lighter

    image = cv2.imread(str(png))[:, :, ::-1].reshape(-1, 3).astype(int)
    for k in range(5):
        full, light = (
            int((np.abs(image - c).sum(axis=1) < 30).sum())
            for c in (class_colour(k), lighter(class_colour(k)))
        )
        assert full > 50 and light > 2 * full, (k, full, light)
    big = load(tmp_path / "big.npz")
    assert len(big) == 200 and big.n_classes == 5 and big.rate_hz == 60.0
    copies = np.flatnonzero(big.augmented)
    # every copy names an original of IN and carries its label and subject
    assert set(big.recording_id[copies]) <= set(big.recording_id[~big.augmented])
    source = {int(r): j for j, r in enumerate(big.recording_id[~big.augmented])}
    for c in copies:
        j = source[int(big.recording_id[c])]
        assert big.labels[c] == big.labels[j] and big.subject[c] == big.subject[j]
    # copies are perturbed (start, end), not replayed, and end near their class's end points
    starts = np.array([big.trajectory(c)[0] for c in copies])
    src_starts = np.array([big.trajectory(source[int(big.recording_id[c])])[0] for c in copies])
    assert np.median(np.linalg.norm(starts - src_starts, axis=1)) > 0.003
    ends = np.array([big.trajectory(c)[-1] for c in copies])
    goals = np.array([[0.5, 0.1 * (k - 2.5), 0.0] for k in big.labels[copies]])
    assert np.median(np.linalg.norm(ends - goals, axis=1)) < 0.03
    # copies of copies and a shrinking --to are refused with the reason
    again = cli(
        "augment", str(tmp_path / "big.npz"), "--out", str(tmp_path / "x.npz"), "--to", "400"
    )
    assert again.returncode == 2 and "already holds 170 augmented copies" in again.stderr
    small = cli(
        "augment", str(tmp_path / "real.npz"), "--out", str(tmp_path / "x.npz"), "--to", "10"
    )
    assert small.returncode == 2 and "smaller than the dataset's 30" in small.stderr


def test_subset_cuts_by_person_with_a_seeded_class_spread_and_names_bad_input(tmp_path):
    import numpy as np

    from hrc_viz.data.format import from_trajectories, load

    rng = np.random.default_rng(0)
    trajs = [np.cumsum(rng.normal(0, 0.01, (8, 3)), axis=0) for _ in range(36)]
    labels = [(j % 12) // 4 for j in range(36)]  # each person: 4 of a, then 4 of b, then 4 of c
    subjects = [j // 12 for j in range(36)]  # three people, 12 recordings each, 4 per class
    src = tmp_path / "all.npz"
    from_trajectories(trajs, labels, ["a", "b", "c"], 30.0, subject=subjects).save(src)
    out = tmp_path / "part.npz"
    proc = cli("subset", str(src), "--out", str(out), "--subjects", "2", "0", "--per-subject", "5")
    assert proc.returncode == 0, proc.stderr
    assert "10 trajectories" in proc.stdout and "subjects: 2 (0, 2)" in proc.stdout
    part = load(out)
    for s in (0, 2):
        counts = np.bincount(part.labels[part.subject == s], minlength=3)
        assert sorted(counts.tolist()) == [1, 2, 2]  # 5 spread over 3 classes, none left out
    again = tmp_path / "again.npz"
    cli("subset", str(src), "--out", str(again), "--subjects", "2", "0", "--per-subject", "5")
    assert np.array_equal(load(again).positions, part.positions)  # seeded
    proc = cli("subset", str(src), "--out", str(out), "--subjects", "1")
    assert proc.returncode == 0 and "12 trajectories" in proc.stdout  # all of one person's
    proc = cli("subset", str(src), "--out", str(out), "--subjects", "7")
    assert proc.returncode == 2 and "no subject 7 in the dataset (it has [0, 1, 2])" in proc.stderr
    proc = cli("subset", str(src), "--out", str(out), "--subjects", "0", "--per-subject", "13")
    assert proc.returncode == 2 and "subject 0 has 12 recordings" in proc.stderr
    proc = cli("subset", str(src), "--out", str(src), "--subjects", "0")
    assert proc.returncode == 2 and "--out must be another file" in proc.stderr


def test_subset_rest_is_every_other_recording_of_the_file(tmp_path):
    import numpy as np

    from hrc_viz.data.format import from_trajectories, load

    rng = np.random.default_rng(1)
    trajs = [np.cumsum(rng.normal(0, 0.01, (6 + j % 3, 3)), axis=0) for j in range(24)]
    labels = [j % 3 for j in range(24)]
    subjects = [j // 12 for j in range(24)]  # two people, 12 recordings each
    src = tmp_path / "new.npz"
    from_trajectories(trajs, labels, ["a", "b", "c"], 30.0, subject=subjects).save(src)
    few, rest = tmp_path / "few.npz", tmp_path / "rest.npz"
    args = ("subset", str(src), "--out", str(few), "--subjects", "1", "--per-subject", "3")
    proc = cli(*args, "--rest", str(rest))
    assert proc.returncode == 0, proc.stderr
    assert "3 trajectories" in proc.stdout and "21 trajectories" in proc.stdout
    whole, a, b = load(src), load(few), load(rest)
    assert sorted(a.labels.tolist()) == [0, 1, 2]  # one per class
    # Together the two files hold each recording of IN once: no reach lost, none in both.
    rows = {
        t.tobytes(): (k, s) for t, k, s in zip(whole.trajectories(), whole.labels, whole.subject)
    }
    parts = [t.tobytes() for t in a.trajectories()] + [t.tobytes() for t in b.trajectories()]
    assert sorted(parts) == sorted(rows)
    for part in (a, b):  # each recording keeps its class and person
        for t, k, s in zip(part.trajectories(), part.labels, part.subject):
            assert rows[t.tobytes()] == (k, s)
    cli(
        "subset",
        str(src),
        "--out",
        str(tmp_path / "again.npz"),
        "--subjects",
        "1",
        "--per-subject",
        "3",
    )
    assert np.array_equal(
        load(tmp_path / "again.npz").positions, a.positions
    )  # OUT as without --rest
    proc = cli(*args, "--rest", str(few))
    assert proc.returncode == 2 and "--rest must be another file than IN and --out" in proc.stderr
    proc = cli("subset", str(src), "--out", str(few), "--subjects", "0", "1", "--rest", str(rest))
    assert proc.returncode == 2 and "nothing is left for --rest" in proc.stderr


def test_import_c3d_of_a_folder_of_trials_names_its_people_and_refuses_a_missing_marker(tmp_path):
    from hrc_viz.data.format import load

    fixtures = Path(__file__).parent / "data" / "c3d"
    for person, target in [(3, 1), (3, 2), (4, 2)]:
        (tmp_path / f"sub-0{person}").mkdir(exist_ok=True)
        (tmp_path / f"sub-0{person}" / f"T{target}_01.c3d").write_bytes(
            (fixtures / "reach_float.c3d").read_bytes()
        )
    out = tmp_path / "lab.npz"
    args = ["--out", str(out), "--name-pattern", r"sub-(?P<subject>[0-9]+)/T(?P<label>[0-9]+)_"]
    proc = cli("import-c3d", str(tmp_path), *args, "--marker", "RFIN", "--first-label", "1")
    assert proc.returncode == 0, proc.stderr
    assert "3 trajectories" in proc.stdout and "subjects: 2 (3, 4)" in proc.stdout
    assert f"  from 3 files: {tmp_path}/sub-03/T1_01.c3d ... {tmp_path}/sub-04/T2_01.c3d\n" in (
        proc.stdout
    )
    assert "  3 of the 3 files begin or end with frames where the marker is not seen" in proc.stdout
    noted = notes_besides_start(proc.stdout)  # the fixture's markers lie 0.5 m off the cell
    assert len(noted) == 1 and noted[0].startswith("note: the reaches lie around"), noted
    ds = load(out)
    assert ds.subject.tolist() == [3, 3, 4] and ds.labels.tolist() == [0, 1, 1]
    proc = cli("import-c3d", str(tmp_path), *args)
    assert proc.returncode == 2 and "has 3 markers: say which stands for the hand" in proc.stderr
    assert "P03:RFIN, P03:RWRA, P03:LFIN" in proc.stderr
