"""``python -m hrc_viz.intent compare``: networks beside the baselines on a user's own train and
test files, one table, a verdict that says where a network is below the best baseline, a plot."""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml
from conftest import START_NOTE, run_cli

from hrc_viz.data import from_trajectories
from hrc_viz.data.plot import class_colour
from hrc_viz.intent.compare import (
    plot_curves,
    summarise,
    table,
    threshold_lines,
    told_lines,
    verdict_lines,
)

ROOT = Path(__file__).resolve().parent.parent
ENDS = [(0.3, 0.2, 0.0), (0.4, 0.0, 0.0), (0.3, -0.2, 0.0)]


def reaches(people, per_class=3, names=("a", "b", "c"), seed=0):
    """Straight reaches of 20-30 samples to three end points, ``per_class`` per class and person."""
    rng = np.random.default_rng(seed)
    trajs, labels, subject = [], [], []
    for person in people:
        for k, end in enumerate(ENDS):
            for _ in range(per_class):
                s = np.linspace(0.0, 1.0, int(rng.integers(20, 31)))[:, None]
                start = rng.normal(0.0, 0.01, 3)
                trajs.append(start + s * (np.array(end) + rng.normal(0.0, 0.01, 3) - start))
                labels.append(k)
                subject.append(person)
    return from_trajectories(trajs, labels, list(names), 30.0, subject=subject)


def cli(tmp_path, *args, supervisor=None, rules_p=True):
    small = tmp_path / "small.yaml"  # a tiny network: the command, not the network, is tested
    config = {"intent": {"model": {"d_model": 16, "lstm_layers": 1}, "train": {"threads": 1}}}
    config["intent"]["rule_probabilities"] = rules_p
    small.write_text(yaml.safe_dump(config | ({"supervisor": supervisor} if supervisor else {})))
    return run_cli("hrc_viz.intent", "--config", str(small), "compare", *args)


def test_compare_trains_each_model_once_tables_them_and_refuses_other_settings(tmp_path):
    reaches([0, 1, 2]).save(tmp_path / "train.npz")
    reaches([3], seed=1).save(tmp_path / "test.npz")
    out = tmp_path / "cmp"
    args = ["--data", str(tmp_path / "train.npz"), "--test", str(tmp_path / "test.npz")]
    args += ["--out", str(out), "--archs", "lstm-noprep", "end-point", "heading", "--epochs", "1"]
    proc = cli(tmp_path, *args)
    assert proc.returncode == 0, proc.stderr
    summary = json.loads((out / "compare.json").read_text())
    assert list(summary["models"]) == ["lstm-noprep", "end-point", "heading"]
    lowest = min(
        json.loads((out / a / "eval.json").read_text())["log_loss"] for a in summary["models"]
    )
    for arch, m in summary["models"].items():  # each row is that model's own evaluation
        own = json.loads((out / arch / "eval.json").read_text())
        assert m["accuracy_at"] == own["accuracy_at"] and m["told"] == own["told"]
        t, loss = m["told"], own["log_loss"]
        shown = f"**{loss:.3f}**" if loss == lowest else f"{loss:.3f}"
        assert f"| {t['wrong']:.0%} ({t['first_wrong']:.0%}) | {shown} |" in proc.stdout
    assert (
        "*Log loss*: the mean -log p of the true class over every sample (a uniform guess: 1.099"
        in (proc.stdout)
    )
    told = {a: m["told"]["wrong"] for a, m in summary["models"].items()}
    line = next(v for v in summary["verdict"] if "would be told a wrong slot" in v)
    assert line.startswith(
        f"`lstm-noprep`: the robot would be told a wrong slot in {told['lstm-noprep']:.0%}"
    )
    fewer = [b for b in ("end-point", "heading") if told[b] < told["lstm-noprep"]]
    assert all(f"`{b}` (" in line for b in fewer) and (bool(fewer) != ("every baseline" in line))
    assert summary["people_in_both"] == [] and "note: people" not in proc.stdout
    assert "(9 trajectories: one of them is 11.1 points)" in proc.stdout
    assert "validation file is the test file" not in proc.stdout
    for name in ("LSTM w/o prep.", "baseline: nearest end point, 0.1 s ahead", "baseline: heading"):
        assert f"| {name}" in proc.stdout
    assert summary["verdict"] and summary["verdict"][0].startswith("`lstm-noprep`: ")
    assert any(v.startswith("`lstm-noprep` at p >= 0.9: ") for v in summary["verdict"])
    assert f"* {summary['verdict'][0]}" in proc.stdout
    assert cv2.imread(str(out / "compare.png")).shape == (420, 760, 3)

    trained = (out / "lstm-noprep" / "model.pt").stat().st_mtime_ns
    table = (out / "compare.md").read_text()
    assert table in proc.stdout
    again = cli(tmp_path, *args)  # the same settings: every model reused
    assert again.returncode == 0, again.stderr
    assert (out / "lstm-noprep" / "model.pt").stat().st_mtime_ns == trained
    assert (out / "compare.md").read_text() == table and again.stdout.startswith(table)

    # Another filter: the models are reused, but what the robot would be told is evaluated again,
    # at the config's threshold, not read from the earlier run's evaluation.
    sure = cli(tmp_path, *args, supervisor={"prediction_confidence": 0.999})
    assert sure.returncode == 0, sure.stderr
    assert (out / "lstm-noprep" / "model.pt").stat().st_mtime_ns == trained
    assert "evaluated with another filter (p >= 0.5 for 2 samples" in sure.stderr
    for arch in ("lstm-noprep", "end-point"):
        own = json.loads((out / arch / "eval.json").read_text())
        assert own["told"]["confidence"] == 0.999
        assert json.loads((out / "compare.json").read_text())["models"][arch]["told"] == own["told"]
    network = json.loads((out / "lstm-noprep" / "eval.json").read_text())
    assert list(network["told_by_threshold"]) == ["0.5", "0.7", "0.9", "0.999"]
    again = cli(tmp_path, *args)  # back to the shipped filter: evaluated again, the same table
    assert "evaluated with another filter (p >= 0.999" in again.stderr
    assert (out / "compare.md").read_text() == table

    # The rules as told to the filter: with their p by default, threshold lines of their own;
    # always sure, re-evaluated (not re-fit), the same at every threshold, and the note says so.
    assert "a baseline's p is the softmax of its scores" in table and "certainty" not in table
    assert any(v.startswith("`heading` at p >= 0.9: ") for v in summary["verdict"])
    fitted = (out / "heading" / "model.pt").stat().st_mtime_ns
    sure = cli(tmp_path, *args, rules_p=False)
    assert sure.returncode == 0, sure.stderr
    said = sure.stderr.replace(str(out) + "/", "")
    assert "heading: evaluated with the rule with its p, the softmax of its scores " in said
    assert "(intent.rule_probabilities is now false)" in said
    assert "lstm-noprep: evaluated" not in said
    assert (out / "heading" / "model.pt").stat().st_mtime_ns == fitted
    always = json.loads((out / "compare.json").read_text())
    assert always["models"]["heading"]["told_by_threshold"] is None
    assert not any(v.startswith("`heading` at p >= ") for v in always["verdict"])
    assert "a baseline names its class with certainty" in sure.stdout
    assert always["models"]["heading"]["log_loss"] is None  # p = 0 where it is wrong
    row = next(r for r in sure.stdout.splitlines() if r.startswith("| baseline: heading"))
    assert row.endswith("| - |")
    assert always["models"]["heading"]["accuracy_at"] == summary["models"]["heading"]["accuracy_at"]
    again = cli(tmp_path, *args)  # with p again: the same table as at first
    assert (
        "evaluated with the rule always sure (intent.rule_probabilities is now true)"
        in again.stderr
    )
    assert (out / "compare.md").read_text() == table

    other = cli(tmp_path, *[a if a != "1" else "2" for a in args])  # --epochs 2
    assert other.returncode == 2
    assert "was made with other settings (epochs was 1, now 2)" in other.stderr


def test_files_no_model_could_be_evaluated_on_are_refused_before_training(tmp_path):
    reaches([0, 1]).save(tmp_path / "train.npz")
    reaches([2], names=("a", "b", "x")).save(tmp_path / "test.npz")
    out = tmp_path / "cmp"
    proc = cli(tmp_path, "--data", str(tmp_path / "train.npz"), "--test", str(tmp_path / "test.npz"),
               "--out", str(out), "--archs", "lstm-noprep", "--epochs", "1")  # fmt: skip
    assert proc.returncode == 2
    assert "has classes ['a', 'b', 'x']" in proc.stderr and "--class-names a,b,c" in proc.stderr
    assert not (out / "lstm-noprep").exists()  # nothing was trained first


def test_people_in_both_files_are_noted(tmp_path):
    reaches([0, 1]).save(tmp_path / "train.npz")
    reaches([1, 2], seed=1).save(tmp_path / "test.npz")
    proc = cli(tmp_path, "--data", str(tmp_path / "train.npz"), "--test", str(tmp_path / "test.npz"),
               "--out", str(tmp_path / "cmp"), "--archs", "end-point")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "note: people 1 are in both files" in proc.stdout


def test_the_verdict_names_the_best_baseline_at_each_cut_where_a_network_is_below_it():
    net = [0.5] * 10
    # the second baseline is the best at 40 % (0.6 > 0.5), the first at 70 % ties the network
    acc = {
        "lstm": net,
        "end-point": [0.2, 0.2, 0.2, 0.3, 0.2, 0.2, 0.5, 0.2, 0.2, 0.2],
        "heading": [0.1, 0.1, 0.1, 0.6, 0.1, 0.1, 0.1, 0.1, 0.1, 0.1],
    }
    assert verdict_lines(acc) == [
        "`lstm`: below the best baseline at 1 of 10 cuts: 40 % (0.50 against `heading` 0.60)"
    ]
    acc["heading"][3] = 0.5  # a tie is level, not below
    assert verdict_lines(acc) == [
        "`lstm`: level with or above every baseline at every cut of the motion"
    ]
    assert verdict_lines({"lstm": net}) == [] and verdict_lines({"heading": net}) == []


def test_the_verdict_says_what_the_highest_threshold_would_tell_the_robot():
    def t(c, wrong, median):
        return {"confidence": c, "wrong": wrong, "right_at": {"median": median}}

    models = {
        "lstm": {"told": t(0.5, 0.49, 0.71), "told_by_threshold": {"0.5": t(0.5, 0.49, 0.71),
                 "0.7": t(0.7, 0.13, 0.74), "0.9": t(0.9, 0.0, 0.76)}},
        "end-point": {"told": t(0.5, 1.0, 0.39), "told_by_threshold": None},  # a baseline
        "lstm-noprep": {"told": t(0.9, 0.2, None), "told_by_threshold": {"0.5": t(0.5, 0.4, 0.5),
                        "0.9": t(0.9, 0.2, None)}},  # the config's is the highest: nothing to add
    }  # fmt: skip
    assert threshold_lines(models) == [
        "`lstm` at p >= 0.9: the robot would be told a wrong slot in 0% of reaches (49% at 0.5), "
        "the right one first named after 76% of the motion (71% at 0.5)"
    ]
    models["lstm"]["told_by_threshold"]["0.95"] = t(0.95, 0.0, None)
    assert threshold_lines(models)[0].endswith("the right one never named (71% at 0.5)")
    assert threshold_lines({"lstm": {"told": None, "told_by_threshold": None}}) == []  # older


def test_the_verdict_names_the_baselines_with_which_the_robot_is_told_fewer_wrong_slots():
    told = {"lstm": {"wrong": 0.2}, "end-point": {"wrong": 0.9}, "heading": {"wrong": 0.1}}
    assert told_lines(told) == [
        "`lstm`: the robot would be told a wrong slot in 20% of reaches; fewer with `heading` (10%)"
    ]
    told["heading"]["wrong"] = 0.2  # as many is not fewer
    assert told_lines(told) == [
        "`lstm`: the robot would be told a wrong slot in 20% of reaches, with every baseline in "
        "more or as many (20% the fewest)"
    ]
    assert told_lines({"lstm": None, "heading": {"wrong": 0.1}}) == []  # an older evaluation
    assert told_lines({"lstm": {"wrong": 0.2}}) == []  # no baseline to compare


def test_the_plot_draws_networks_thick_and_baselines_thin_at_their_accuracy(tmp_path):
    path = tmp_path / "c.png"
    plot_curves({"lstm": [0.8] * 10, "end-point": [0.4] * 10}, path, 4)
    img = cv2.imread(str(path))
    x = 300  # mid-plot; y of accuracy a: 420 - 45 - a * (420 - 45 - 45)
    column = img[:, x].astype(int)

    def rows_of(k):  # rows of column x in the colour of the k-th model
        return np.flatnonzero(np.abs(column - class_colour(k)[::-1]).sum(axis=1) < 30)

    net, base = rows_of(0), rows_of(1)
    assert abs(net.mean() - (375 - 0.8 * 330)) <= 2 and len(net) >= 3
    assert abs(base.mean() - (375 - 0.4 * 330)) <= 2 and 1 <= len(base) <= 2

    # a network's worst test person: dashed at its accuracy, in the network's colour
    plot_curves({"lstm": [0.8] * 10, "end-point": [0.4] * 10}, path, 4, {"lstm": [0.6] * 10})
    img = cv2.imread(str(path)).astype(int)
    row = 375 - round(0.6 * 330)
    drawn = np.abs(img[row - 1 : row + 2, 60:500] - class_colour(0)[::-1]).sum(axis=2).min(axis=0)
    drawn = drawn < 30  # along the dashed line, which columns have the network's colour
    assert 0.4 < drawn.mean() < 0.9  # dashes and gaps (a solid line: 1)
    assert np.count_nonzero(np.diff(drawn.astype(int)) == 1) >= 25  # many separate dashes


def test_a_network_kept_at_epoch_0_and_validation_on_the_test_file_are_said(tmp_path):
    reaches([0]).save(tmp_path / "train.npz")
    reaches([1], seed=1).save(tmp_path / "test.npz")
    reaches([1], seed=1).save(tmp_path / "val.npz")  # the same reaches under another name
    for arch, best in (("lstm", 0), ("transformer", 3), ("end-point", None)):
        (tmp_path / arch).mkdir()
        settle = {"median": 0.5, "never": 0.0}
        (tmp_path / arch / "eval.json").write_text(
            json.dumps({"accuracy_at": [0.5] * 10, "settle": settle, "n_trajectories": 9})
        )
        log = [] if best is None else [{"epoch": 0}, {"epoch": 1}]
        (tmp_path / arch / "train.json").write_text(
            json.dumps({"best_epoch": best, "epochs_run": 4, "log": log, "config": {}})
        )
    files = (tmp_path / "train.npz", tmp_path / "test.npz")
    summary = summarise(
        tmp_path, ["lstm", "transformer", "end-point"], *files, 3, [], tmp_path / "val.npz"
    )
    epoch0 = [line for line in summary["verdict"] if "best epoch was 0" in line]
    assert len(epoch0) == 1 and epoch0[0].startswith("`lstm`: ")
    assert "validation file is the test file" in table(summary)
    reaches([1], seed=2).save(tmp_path / "val.npz")  # other reaches of the same person
    summary = summarise(tmp_path, ["lstm", "end-point"], *files, 3, [], tmp_path / "val.npz")
    assert "validation file is the test file" not in table(summary)


def test_a_model_that_fails_is_named_after_the_others_are_tabled(tmp_path, monkeypatch, small_cfg):
    from hrc_viz.intent import training
    from hrc_viz.intent.compare import compare

    reaches([0, 1]).save(tmp_path / "train.npz")
    reaches([2], seed=1).save(tmp_path / "test.npz")
    real = training.train

    def train(train_ds, val_ds, arch, *rest, **kw):
        if arch == "heading":
            raise RuntimeError("boom")
        return real(train_ds, val_ds, arch, *rest, **kw)

    monkeypatch.setattr(training, "train", train)
    out = tmp_path / "cmp"
    files = (tmp_path / "train.npz", tmp_path / "test.npz", out)
    with pytest.raises(
        ValueError, match=r"1 of 2 models failed: heading: RuntimeError: boom \(the others"
    ):
        compare(small_cfg, small_cfg.intent, *files, ["end-point", "heading"])
    assert list(json.loads((out / "compare.json").read_text())["models"]) == ["end-point"]


def two_new_people():
    """Person 3 reaches as the training people do; person 4 ends each reach at the next class's end
    point (its labels shifted by one), so a rule of end points is right for one and wrong for the other."""
    ours, theirs = reaches([3], seed=1), reaches([4], seed=2)
    trajs = ours.trajectories() + theirs.trajectories()
    labels = list(ours.labels) + [(k + 1) % 3 for k in theirs.labels]
    subject = list(ours.subject) + list(theirs.subject)
    return from_trajectories(trajs, labels, ["a", "b", "c"], 30.0, subject=subject)


def fit_end_point(tmp_path):
    reaches([0, 1, 2]).save(tmp_path / "train.npz")
    proc = run_cli("hrc_viz.intent", "train", "--data", str(tmp_path / "train.npz"),
                   "--arch", "end-point", "--out", str(tmp_path / "m.pt"))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    return tmp_path / "m.pt"


def test_evaluate_gives_each_test_persons_accuracy_and_the_worst_at_each_cut(tmp_path, small_cfg):
    from hrc_viz.intent.report import evaluate_file

    model = fit_end_point(tmp_path)
    test = two_new_people()
    test.save(tmp_path / "test.npz")
    proc = run_cli("hrc_viz.intent", "evaluate", "--model", str(model), "--data",
                   str(tmp_path / "test.npz"), "--json", str(tmp_path / "e.json"))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    result = json.loads((tmp_path / "e.json").read_text())
    assert list(result["per_subject"]) == ["3", "4"] and result["n_per_subject"] == {"3": 9, "4": 9}
    for person in (3, 4):  # each person's row is that person's own evaluation
        alone = test.subset(np.flatnonzero(test.subject == person))
        alone.save(tmp_path / f"p{person}.npz")
        own = evaluate_file(
            model, tmp_path / f"p{person}.npz", tmp_path / "o.json", None, small_cfg
        )
        assert "per_subject" not in own  # one person: the file's figures are theirs
        assert result["per_subject"][str(person)] == own["accuracy_at"]
        assert result["told_wrong_per_subject"][str(person)] == own["told"]["wrong"]
        line = f"  person {person} (9): " + " ".join(f"{a:.2f}" for a in own["accuracy_at"])
        assert line + f"; {own['told']['wrong']:.0%}" in proc.stdout
    ours, theirs = result["per_subject"]["3"], result["per_subject"]["4"]
    assert ours[-1] == 1.0 and theirs[-1] == 0.0  # the end point names the shifted class
    assert result["accuracy_at"][-1] == 0.5  # the mean of the two, which hides person 4
    worst = result["worst_subject_at"]
    assert worst[-1] == {"subject": "4", "accuracy": 0.0}
    assert [w["accuracy"] for w in worst] == [min(a, b) for a, b in zip(ours, theirs)]
    assert "each of the 2 people (their reaches)" in proc.stdout
    *lines, note = proc.stdout.rstrip().splitlines()  # the toy reaches begin at their top speed
    assert START_NOTE in note and lines[-1].endswith("0.00 (4)")  # the worst person at 100 %


def test_compare_tables_the_worst_test_person_and_refreshes_evaluations_without_them(tmp_path):
    reaches([0, 1, 2]).save(tmp_path / "train.npz")
    two_new_people().save(tmp_path / "test.npz")
    out = tmp_path / "cmp"
    args = ["--data", str(tmp_path / "train.npz"), "--test", str(tmp_path / "test.npz")]
    args += ["--out", str(out), "--archs", "end-point", "class-mean"]
    proc = cli(tmp_path, *args)
    assert proc.returncode == 0, proc.stderr
    assert "| the worst of the 2 test people | 10 % |" in proc.stdout
    for arch, name in (("end-point", "baseline: nearest end point, 0.1 s ahead"),
                       ("class-mean", "baseline: nearest class mean")):  # fmt: skip
        own = json.loads((out / arch / "eval.json").read_text())
        worst = proc.stdout.split("| the worst of")[1].splitlines()
        row = next(r for r in worst if r.startswith(f"| {name} | "))
        cells = [c.strip().replace("*", "") for c in row.split("|")[2:-1]]
        assert cells[:10] == [
            f"{w['accuracy']:.2f} ({w['subject']})" for w in own["worst_subject_at"]
        ]
        wrong = own["told_wrong_per_subject"]
        most = max(wrong, key=wrong.get)
        assert cells[10] == f"{wrong[most]:.0%} ({most})"

    own = json.loads((out / "end-point" / "eval.json").read_text())
    for key in ("per_subject", "n_per_subject", "told_wrong_per_subject", "worst_subject_at"):
        del own[key]  # an evaluation made before evaluate gave each person's accuracy
    (out / "end-point" / "eval.json").write_text(json.dumps(own))
    again = cli(tmp_path, *args)
    assert again.returncode == 0, again.stderr
    assert "evaluated before evaluate gave each person's accuracy" in again.stderr
    assert again.stdout.startswith((out / "compare.md").read_text()) and again.stdout == proc.stdout
    own = json.loads((out / "class-mean" / "eval.json").read_text())
    del own["log_loss"]  # an evaluation made before evaluate gave the log loss
    (out / "class-mean" / "eval.json").write_text(json.dumps(own))
    again = cli(tmp_path, *args)
    assert "class-mean: evaluated before evaluate gave the log loss" in again.stderr.replace(
        str(out) + "/", ""
    )
    assert "end-point: evaluated" not in again.stderr.replace(str(out) + "/", "")
    assert again.stdout == proc.stdout

    reaches([3], seed=1).save(tmp_path / "test.npz")  # one test person: no such table
    proc = cli(tmp_path, *args[:-3], "--out", str(tmp_path / "one"), "--archs", "end-point")
    assert proc.returncode == 0, proc.stderr
    assert "worst of" not in proc.stdout


def test_the_loso_plot_draws_each_person_thin_their_mean_thick_and_the_worst_dashed(tmp_path):
    from hrc_viz.intent.report import MEAN, plot_loso

    path = tmp_path / "loso.png"
    summary = {
        "arch": "lstm",
        "per_subject": {"0": [0.2] * 10, "1": [0.8] * 10},
        "accuracy_at_mean": [0.5] * 10,
        "accuracy_at_min": [0.2] * 10,
    }
    plot_loso(summary, 4, path)
    img = cv2.imread(str(path)).astype(int)

    def drawn(colour, a, lo=60, hi=500):  # which columns of the row of accuracy a have the colour
        row = 375 - round(a * 330)
        near = np.abs(img[row - 1 : row + 2, lo:hi] - np.array(colour)).sum(axis=2).min(axis=0)
        return near < 30

    assert drawn(MEAN, 0.5).mean() > 0.95  # the mean: solid
    assert 0.4 < drawn(MEAN, 0.2).mean() < 0.9  # the worst: dashed, on person 0's thin line
    assert drawn(class_colour(1)[::-1], 0.8).mean() > 0.95  # person 1, alone at 0.8
    assert drawn(MEAN, 0.8).mean() < 0.05


def test_every_default_model_has_a_colour_of_its_own_in_the_plot():
    from hrc_viz.intent.compare import DEFAULT_ARCHS, curve_colour

    colours = [curve_colour(i) for i in range(len(DEFAULT_ARCHS))]
    assert len(set(colours)) == len(DEFAULT_ARCHS) == 8  # lstm and the seven baselines
    assert (128, 128, 128) not in colours  # chance is drawn grey
