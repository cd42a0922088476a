"""``python -m hrc_viz.intent`` on small generated data (full-size models, one epoch).

``train`` then ``evaluate`` run as a user runs them, each in a process of its own; the other
commands run in this process (``conftest.run_cli``), their output and exit status as a process's.
"""

from __future__ import annotations

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import cv2
import numpy as np
import pytest
import torch
import yaml
from conftest import SMALL, notes_besides_start, run_cli

from hrc_viz.config import load_config
from hrc_viz.data.format import load
from hrc_viz.intent import baselines
from hrc_viz.intent.evaluate import log_loss, metrics, outputs_any, told
from hrc_viz.intent.report import evaluate_file

ROOT = Path(__file__).resolve().parent.parent


def cli(*args: str, module: str = "hrc_viz.intent") -> subprocess.CompletedProcess:
    """``python -m MODULE ARGS``, run in this process (``conftest.run_cli``)."""
    return run_cli(module, *args)


def in_a_process(*args: str, module: str = "hrc_viz.intent") -> subprocess.CompletedProcess:
    """``python -m MODULE ARGS`` as a user runs it, in a process of its own."""
    return subprocess.run(
        [sys.executable, "-m", module, *args], cwd=ROOT, capture_output=True, text=True, timeout=600
    )


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("intent")
    small = root / "small.yaml"
    small.write_text(yaml.safe_dump(SMALL))
    proc = cli(
        "--config",
        str(small),
        "generate",
        "--out",
        str(root / "data"),
        "--seed",
        "2",
        module="hrc_viz.data",
    )
    assert proc.returncode == 0, proc.stderr
    return root / "data"


def test_train_then_evaluate(data, tmp_path):
    model = tmp_path / "m.pt"
    proc = in_a_process(
        "train",
        "--data",
        str(data / "split_1" / "train.npz"),
        "--arch",
        "lstm-noprep",
        "--out",
        str(model),
        "--epochs",
        "2",
    )
    assert proc.returncode == 0, proc.stderr
    assert "best epoch" in proc.stdout and "budget 2 epochs" in proc.stdout
    assert "train lstm-noprep" in proc.stderr  # the progress bar
    log = json.loads(model.with_suffix(".json").read_text())
    assert log["val_held_out_from_train"] and log["epochs_run"] == 2
    out = tmp_path / "eval.json"
    proc = in_a_process(
        "evaluate",
        "--model",
        str(model),
        "--data",
        str(data / "split_1" / "test.npz"),
        "--json",
        str(out),
        "--plot",
        str(tmp_path / "xy.png"),
    )
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert len(result["accuracy_at"]) == 10 and all(0.0 <= a <= 1.0 for a in result["accuracy_at"])
    assert set(result["settle"]) == {"q1", "median", "q3", "never"}
    assert len(result["confidence_at"]) == 10 and "confidence at 10 %..100 %" in proc.stdout
    assert result["log_loss"] > 0 and f"{result['log_loss']:.3f} (a uniform guess" in proc.stdout
    told = result["told"]
    assert told["confidence"] == 0.5 and told["hold_samples"] == 2  # the shipped config's filter
    assert 0.0 <= told["first_wrong"] <= told["wrong"] <= 1.0
    assert "the robot would be told (p >= 0.5 for 2 samples)" in proc.stdout
    # ... and at the other default thresholds, the config's own among them, one line each
    by = result["told_by_threshold"]
    assert list(by) == ["0.5", "0.7", "0.9"] and by["0.5"] == told
    assert [t["confidence"] for t in by.values()] == [0.5, 0.7, 0.9]
    assert by["0.9"]["wrong"] <= by["0.7"]["wrong"] <= by["0.5"]["wrong"]
    assert "with another supervisor.prediction_confidence" in proc.stdout
    assert "  the robot would be told (p >= 0.7 for 2 samples)" in proc.stdout
    assert "  the robot would be told (p >= 0.9 for 2 samples)" in proc.stdout
    assert (tmp_path / "xy.png").stat().st_size > 5000


def test_a_command_run_here_says_and_exits_what_it_does_in_a_process_of_its_own(
    tmp_path, monkeypatch
):
    """What the other tests check of ``cli`` holds of the command a user runs: the same output and
    status for a known error (2), an argument argparse refuses (2), and ``--help`` (0)."""
    monkeypatch.setenv("COLUMNS", "100")  # argparse's width, in both: not this terminal's
    missing = ("train", "--data", str(tmp_path / "none.npz"), "--arch", "lstm", "--out",
               str(tmp_path / "m.pt"))  # fmt: skip
    for args in (missing, ("train", "--arch", "no-such-model"), ("--help",)):
        here, there = cli(*args), in_a_process(*args)
        assert (here.returncode, here.stdout, here.stderr) == (
            there.returncode, there.stdout, there.stderr
        ), args  # fmt: skip
    assert here.returncode == 0 and "usage: python -m hrc_viz.intent" in here.stdout


def test_clear_errors(data, tmp_path):
    proc = cli(
        "evaluate",
        "--model",
        str(tmp_path / "none.pt"),
        "--data",
        str(data / "split_1" / "test.npz"),
        "--json",
        str(tmp_path / "o.json"),
    )
    assert proc.returncode == 2 and "model file not found" in proc.stderr
    proc = cli("evaluate", "--model", str(tmp_path / "none.pt"), "--data", str(tmp_path / "x.npz"),
               "--json", str(tmp_path / "o.json"), "--thresholds", "0.7", "1.5")  # fmt: skip
    assert proc.returncode == 2 and "a threshold is a probability, 0 to 1; got 1.5" in proc.stderr
    proc = cli(
        "train",
        "--data",
        str(tmp_path / "none.npz"),
        "--arch",
        "lstm",
        "--out",
        str(tmp_path / "m.pt"),
    )
    assert proc.returncode == 2 and "dataset file not found" in proc.stderr
    if not torch.cuda.is_available():  # on a GPU machine test_devices trains on it instead
        proc = cli(
            "train",
            "--data",
            str(data / "split_1" / "train.npz"),
            "--arch",
            "lstm",
            "--out",
            str(tmp_path / "m.pt"),
            "--device",
            "cuda",
        )
        assert proc.returncode == 2 and "sees no CUDA GPU" in proc.stderr, proc.stderr
        assert not (tmp_path / "m.pt").exists()
    # validation recordings at another rate: early stopping would judge reaches at another speed
    val = load(data / "split_1" / "val.npz")
    dataclasses.replace(val, rate_hz=2 * val.rate_hz).save(tmp_path / "val60.npz")
    proc = cli("train", "--data", str(data / "split_1" / "train.npz"), "--val",
               str(tmp_path / "val60.npz"), "--arch", "lstm", "--out", str(tmp_path / "m.pt"))  # fmt: skip
    assert proc.returncode == 2 and not (tmp_path / "m.pt").exists()
    assert (
        "the validation recordings are sampled at 60 Hz and the training recordings at 30 Hz"
        in proc.stderr
    )


def test_benchmark_splits_is_resumable(data, tmp_path):
    out = tmp_path / "bench"
    args = (
        "benchmark-splits",
        "--data",
        str(data),
        "--out",
        str(out),
        "--archs",
        "lstm-noprep",
        "pf",
        "--splits",
        "1",
        "2",
        "--epochs",
        "1",
        "--prefixes",
        "2",
    )
    proc = cli(*args)
    assert proc.returncode == 0, proc.stderr
    assert "| LSTM w/o prep. | 2 |" in proc.stdout and "| P&F (2023) | 2 |" in proc.stdout
    assert "max_epochs': 1" in proc.stdout  # the table states its budget
    stamp = (out / "split_1" / "pf" / "model.pt").stat().st_mtime_ns
    proc = cli(*args)
    assert proc.returncode == 0
    assert (out / "split_1" / "pf" / "model.pt").stat().st_mtime_ns == stamp  # nothing retrained
    # a result of other settings is not mixed into the table: the run says what differs
    proc = cli(*args[:-3], "2", *args[-2:])
    assert args[-3] == "1" and proc.returncode == 2 and "epochs was 1, now 2" in proc.stderr
    assert (out / "split_1" / "pf" / "model.pt").stat().st_mtime_ns == stamp
    assert (
        (out / "fig5a.png").is_file()
        and (out / "fig5b.png").is_file()
        and (out / "table.md").is_file()
    )


def test_loso_holds_each_subject_out_and_resumes(tmp_path, small_cfg, monkeypatch):
    """Each fold trains on the other subjects only (augmented copies included) and tests on the held-out one."""
    from hrc_viz.data.synthetic import generate_recordings
    from hrc_viz.intent import training
    from hrc_viz.intent.report import leave_one_subject_out
    from hrc_viz.workcell import Workcell

    cfg = dataclasses.replace(
        small_cfg,
        synthetic=dataclasses.replace(small_cfg.synthetic, n_recordings=24, n_subjects=3),
        augment=dataclasses.replace(small_cfg.augment, train=30, val=10),
    )
    data = tmp_path / "data"
    data.mkdir()
    generate_recordings(
        Workcell.from_config(cfg.workcell), cfg.synthetic, cfg.camera.rate_hz, seed=4
    ).save(data / "recordings.npz")
    seen = {}
    real_train = training.train

    def spy(train_ds, val_ds, arch, icfg, out, epochs, patience):
        seen[Path(out).parent.name] = set(train_ds.subject.tolist())
        return real_train(train_ds, val_ds, arch, icfg, out, epochs, patience)

    monkeypatch.setattr(training, "train", spy)
    out = tmp_path / "loso"
    icfg = dataclasses.replace(
        cfg.intent, train=dataclasses.replace(cfg.intent.train, prefixes_per_trajectory=2)
    )
    summary = leave_one_subject_out(cfg, icfg, data, out, "lstm-noprep", 1, 1)
    assert set(summary["per_subject"]) == {0, 1, 2}
    for s in range(3):
        assert seen[f"subject_{s}"] == {0, 1, 2} - {s}  # the held-out subject never trains
        assert set(load(out / f"subject_{s}" / "test.npz").subject.tolist()) == {s}
    assert (
        summary["budget"]["max_epochs"] == 1
        and summary["budget"]["prefixes_per_trajectory"] == "all"
    )
    assert len(summary["accuracy_at_mean"]) == 10 and set(summary["settle_median_per_subject"]) == {
        0,
        1,
        2,
    }
    # What the robot would be told at other thresholds: each fold's own, and the table's line
    by = summary["told_wrong_by_threshold"]
    assert list(by) == ["0.5", "0.7", "0.9"] and by["0.5"] == summary["told_wrong_per_subject"]
    for c in ("0.7", "0.9"):
        for s in range(3):
            ev = json.loads((out / f"subject_{s}" / "eval.json").read_text())
            assert by[c][s] == ev["told_by_threshold"][c]["wrong"]
        mean, worst = np.mean(list(by[c].values())), max(by[c].values())
        assert f"{c}: {mean:.0%} / {worst:.0%}" in (out / "loso.md").read_text()
    assert "worst person): 0.7: " in (out / "loso.md").read_text()  # 0.5 is the column already
    assert cv2.imread(str(out / "loso.png")).shape == (420, 760, 3)  # each person, the mean
    # Resumable: with the same settings every fold is found done and only re-summarised ...
    stamp = (out / "subject_0" / "model.pt").stat().st_mtime_ns
    again = leave_one_subject_out(cfg, icfg, data, out, "lstm-noprep", 1, 1)
    assert (out / "subject_0" / "model.pt").stat().st_mtime_ns == stamp
    assert again["accuracy_at_mean"] == summary["accuracy_at_mean"]
    # ... a fold evaluated with another filter is evaluated again (not trained), so the table's
    # robot-told share is the config's threshold's ...
    sure = dataclasses.replace(
        cfg, supervisor=dataclasses.replace(cfg.supervisor, prediction_confidence=0.999)
    )
    leave_one_subject_out(sure, icfg, data, out, "lstm-noprep", 1, 1)
    assert (out / "subject_0" / "model.pt").stat().st_mtime_ns == stamp
    for s in range(3):
        ev = json.loads((out / f"subject_{s}" / "eval.json").read_text())
        assert ev["told"]["confidence"] == 0.999 and "0.999" in ev["told_by_threshold"]
    back = leave_one_subject_out(cfg, icfg, data, out, "lstm-noprep", 1, 1)
    assert back["told_wrong_per_subject"] == summary["told_wrong_per_subject"]
    # ... and with others (the command's: the shipped config, no epoch limit) it says what differs
    proc = cli("loso", "--data", str(data), "--out", str(out), "--arch", "lstm-noprep")
    assert proc.returncode == 2, proc.stderr
    for differs in (
        "augment was 40, now 1190",
        "epochs was 1, now None",
        "prefixes_per_trajectory",
    ):
        assert differs in proc.stderr
    assert (out / "subject_0" / "model.pt").stat().st_mtime_ns == stamp
    # Online adaptation on each held-out subject, from the fold models just trained
    proc = cli("adaptation", "--loso", str(out), "--data", str(data), "--out",
               str(tmp_path / "adapt"), "--ks", "0", "2")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    result = json.loads((tmp_path / "adapt" / "adaptation.json").read_text())
    assert set(result["per_subject"]) == {"0", "1", "2"} and result["ks"] == [0, 2]
    assert (tmp_path / "adapt" / "adaptation.png").stat().st_size > 3000
    assert "| 2 (mean / worst) |" in proc.stdout
    # ... beside a baseline's fold models on the same later reaches (--compare)
    rule = tmp_path / "rule"
    assert (
        cli("loso", "--data", str(data), "--out", str(rule), "--arch", "end-point").returncode == 0
    )
    proc = cli("adaptation", "--loso", str(out), "--data", str(data), "--out",
               str(tmp_path / "adapt"), "--ks", "0", "2", "--compare", str(rule))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "| end-point, same reaches, not adapted (mean / worst) |" in proc.stdout
    assert "| robot told a wrong slot |" in proc.stdout
    adapted = json.loads((tmp_path / "adapt" / "adaptation.json").read_text())
    compare = adapted["compare"]
    recordings = load(data / "recordings.npz")
    for s in range(3):  # the row is the baseline's accuracy on each subject's reaches after the 2nd
        later = recordings.subset(np.flatnonzero(recordings.subject == s)[2:])
        fit = baselines.from_dict(torch.load(rule / f"subject_{s}" / "model.pt", weights_only=True))
        want = metrics([fit.predict_sequence(t) for t in later.trajectories()], later.labels)
        assert compare["per_subject"][str(s)] == want["accuracy_at"]
        # what the robot would be told on those reaches: k = 0 (the fold model, streamed) and the
        # baseline say what `evaluate` (batch outputs) says of the same models on the same reaches
        later.save(tmp_path / f"later_{s}.npz")
        for model, told_there in (
            (out, adapted["told_per_subject"][str(s)]["0"]),
            (rule, compare["told_per_subject"][str(s)]),
        ):
            ev = evaluate_file(model / f"subject_{s}" / "model.pt", tmp_path / f"later_{s}.npz",
                               tmp_path / "ev.json", None, small_cfg)  # fmt: skip
            assert told_there == ev["told"], (s, model.name)
    for k in ("0", "2"):
        wrong = [adapted["told_per_subject"][s][k]["wrong"] for s in ("0", "1", "2")]
        assert adapted["told_wrong_mean"][k] == round(float(np.mean(wrong)), 4)
        assert adapted["told_wrong_max"][k] == max(wrong)
    proc = cli("adaptation", "--loso", str(out), "--data", str(data), "--out",
               str(tmp_path / "adapt"), "--compare", str(tmp_path / "nowhere"))  # fmt: skip
    assert proc.returncode == 2 and "no subject_0/model.pt" in proc.stderr
    # A rule's fold models adapt too: k = 0 is the compare row above, k = 2 the rule adapted
    # on each person's first two reaches (its end points moved towards where they ended)
    proc = cli("adaptation", "--loso", str(rule), "--data", str(data), "--out",
               str(tmp_path / "adapt_rule"), "--ks", "0", "2")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    ruled = json.loads((tmp_path / "adapt_rule" / "adaptation.json").read_text())
    assert ruled["name"] == "end-point" and ruled["rule_probabilities"] is True
    for s in range(3):
        assert ruled["per_subject"][str(s)]["0"] == compare["per_subject"][str(s)]
        mine = recordings.subset(np.flatnonzero(recordings.subject == s))
        fit = baselines.from_dict(torch.load(rule / f"subject_{s}" / "model.pt", weights_only=True))
        moved = baselines.adapted(fit, mine.trajectories()[:2], mine.labels[:2],
                                  small_cfg.intent.adapt.rule_prior)  # fmt: skip
        later = mine.subset(np.arange(2, len(mine)))
        want = metrics([moved.predict_sequence(t) for t in later.trajectories()], later.labels)
        assert ruled["per_subject"][str(s)]["2"] == want["accuracy_at"]
    # Both side by side: each as on its own, in a folder of its own, and one table and plot
    both = tmp_path / "adapt_both"
    proc = cli("adaptation", "--loso", str(out), str(rule), "--data", str(data), "--out",
               str(both), "--ks", "0", "2")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    for name, alone in (("lstm-noprep", result), ("end-point", ruled)):
        mine = json.loads((both / name / "adaptation.json").read_text())
        assert mine["per_subject"] == alone["per_subject"], name
        for k in ("0", "2"):
            row = f"| {name} | {k} | " + " | ".join(
                f"{mine['accuracy_at_mean'][k][i]:.2f}" for i in (3, 4, 6, 9)
            )
            assert row in (both / "adaptation.md").read_text(), row  # fmt: skip
    assert cv2.imread(str(both / "adaptation.png")).shape == (400, 720, 3)
    proc = cli("adaptation", "--loso", str(rule), str(rule), "--data", str(data), "--out",
               str(both))  # fmt: skip
    assert proc.returncode == 2 and "two folders named rule" in proc.stderr


def test_loso_takes_a_dataset_file_with_or_without_copies_and_refuses_stale_folds(data, tmp_path):
    """A user's own file (import-csv, subset) is held out person by person; --augment 0 trains on
    the recordings as they are; a fold made with another model or file is never reused."""
    recordings = load(data / "recordings.npz")
    mine = tmp_path / "mine.npz"
    people = (3, 4, 5)  # any two of them have reaches to every slot
    recordings.subset(np.flatnonzero(np.isin(recordings.subject, people))).save(mine)
    mine_ds = load(mine)
    out = tmp_path / "nn"
    proc = cli("loso", "--data", str(mine), "--out", str(out), "--arch", "nearest-neighbour",
               "--augment", "0")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    table = (out / "loso.md").read_text()
    assert proc.stdout.startswith(table) and "over 3 subjects" in proc.stdout
    losses = []
    for s in people:
        fit = baselines.from_dict(torch.load(out / f"subject_{s}" / "model.pt", weights_only=True))
        others = mine_ds.subset(np.flatnonzero(mine_ds.subject != s))
        assert len(fit.curves) == len(others)  # the others' recordings, no copies, nobody else
        test = mine_ds.subset(np.flatnonzero(mine_ds.subject == s))
        want = metrics([fit.predict_sequence(t) for t in test.trajectories()], test.labels)
        p = outputs_any(fit, {}, test, rule_probabilities=True)[0]
        wrong = told(p, test.labels, 0.5, 2)["wrong"]
        row = f"| subject {s} | {len(test)} | " + " | ".join(
            f"{v:.2f}" for v in want["accuracy_at"]
        )
        assert f"{row} | {wrong:.0%} | {log_loss(p, test.labels):.3f} |" in table
        losses.append(log_loss(p, test.labels))
    assert f"| **mean** | {len(mine_ds)} |" in table and "no copies" in table
    mean_row = next(r for r in table.splitlines() if r.startswith("| **mean** |"))
    assert mean_row.endswith(f"| {np.mean(losses):.3f} |")
    assert "told with its p (the softmax of its scores" in table
    # with copies: each fold grows the others' recordings to N (the copies name their people)
    grown = tmp_path / "nn_grown"
    proc = cli("loso", "--data", str(mine), "--out", str(grown), "--arch", "nearest-neighbour",
               "--augment", "30")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    fit = baselines.from_dict(torch.load(grown / "subject_4" / "model.pt", weights_only=True))
    assert len(fit.curves) == 30 and "grown to 30 with DMP copies" in proc.stdout
    # stale folds: another model, or the same name on other recordings, is refused, not reused
    proc = cli(
        "loso", "--data", str(mine), "--out", str(out), "--arch", "end-point", "--augment", "0"
    )
    assert proc.returncode == 2 and "arch was 'nearest-neighbour', now 'end-point'" in proc.stderr
    # no warp is recorded as folds made before intent.train.time_warp existed; a warp is not
    assert "time_warp" not in json.loads((out / "subject_3" / "settings.json").read_text())["train"]
    proc = cli("loso", "--data", str(mine), "--out", str(out), "--arch", "nearest-neighbour",
               "--augment", "0", "--time-warp", "2")  # fmt: skip
    assert proc.returncode == 2 and "train.time_warp was None, now 2.0" in proc.stderr
    settings = json.loads((out / "subject_3" / "settings.json").read_text())["train"]
    assert "residual_l2" not in settings  # so for the penalty
    proc = cli("loso", "--data", str(mine), "--out", str(out), "--arch", "nearest-neighbour",
               "--augment", "0", "--residual-l2", "0.5")  # fmt: skip
    assert proc.returncode == 2 and "train.residual_l2 was None, now 0.5" in proc.stderr
    recordings.subset(np.flatnonzero(np.isin(recordings.subject, (*people, 6)))).save(mine)
    proc = cli("loso", "--data", str(mine), "--out", str(out), "--arch", "nearest-neighbour",
               "--augment", "0")  # fmt: skip
    assert proc.returncode == 2 and "data_sha256 was other data" in proc.stderr
    # bad input, each named
    for args, says in (
        (("--data", str(tmp_path / "nowhere.npz")), "no such file or directory"),
        (("--data", str(tmp_path)), "has no recordings.npz"),
        (("--data", str(mine), "--augment", "5"), "--augment 5: a fold trains on up to"),
    ):
        proc = cli("loso", *args, "--out", str(tmp_path / "x"), "--arch", "end-point")
        assert proc.returncode == 2 and says in proc.stderr, proc.stderr
    one = tmp_path / "one.npz"
    recordings.subset(np.flatnonzero(recordings.subject == 3)).save(one)
    dataclasses.replace(load(one), subject=None).save(tmp_path / "nobody.npz")
    for path, says in (
        (one, "names one subject (3)"),
        (tmp_path / "nobody.npz", "names no subjects"),
    ):
        proc = cli("loso", "--data", str(path), "--out", str(tmp_path / "x"), "--arch", "end-point")
        assert proc.returncode == 2 and says in proc.stderr, proc.stderr


def test_train_augments_its_training_set_on_request_and_validates_on_real_recordings(
    data, tmp_path
):
    model = tmp_path / "m.pt"
    proc = cli(
        "train", "--data", str(data / "recordings.npz"), "--arch", "lstm-noprep",
        "--out", str(model), "--epochs", "1", "--augment", "150",
    )  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    assert "augment TRAIN" in proc.stderr
    log = json.loads(model.with_suffix(".json").read_text())
    recordings = load(data / "recordings.npz")  # whole people held out first, the rest grown
    held = [s for s in log["val_subjects"]]
    assert log["train_trajectories"] == 150 and held
    assert log["val_trajectories"] == int(sum((recordings.subject == s).sum() for s in held))
    # held out of TRAIN by person before the copies were made, and the log and the output say so
    assert log["val_held_out_from_train"] and log["val_held_out_by"] == "subject"
    people = ", ".join(str(s) for s in held)
    assert (
        f"early stopping on {log['val_trajectories']} trajectories of held-out people "
        f"(subject {people})" in proc.stdout
    ), proc.stdout


def test_a_baseline_is_trained_and_evaluated_by_the_same_commands(data, tmp_path):
    """A rule is fit by ``train`` (its p's scale across the file's people) and evaluated by
    ``evaluate``: by default with its p, as the cell runs it (``intent.rule_probabilities``), so
    its confidence is below 1 early in the reach and other thresholds tell the robot otherwise;
    always sure with the key false.  Its accuracy is its own class either way."""
    model = tmp_path / "b.pt"
    proc = cli("train", "--data", str(data / "split_1" / "train.npz"), "--arch", "end-point",
               "--out", str(model))  # fmt: skip
    assert proc.returncode == 0 and "end-point fit on" in proc.stdout, proc.stderr
    people = len(set(load(data / "split_1" / "train.npz").subject.tolist()))
    assert f"fit across {people} people, each held out in turn and scored by the rule fit" in (
        proc.stdout
    )
    log = json.loads(model.with_suffix(".json").read_text())
    assert log["scale_people"] == people and len(log["scale"]) == 2
    test = data / "split_1" / "test.npz"
    out = tmp_path / "b.json"
    proc = cli("evaluate", "--model", str(model), "--data", str(test), "--json", str(out))
    assert proc.returncode == 0, proc.stderr
    result = json.loads(out.read_text())
    assert result["arch"] == "end-point" and result["train_budget"] == "none (fit)"
    assert result["rule_probabilities"] and result["scale_people"] == people
    assert result["accuracy_at"][-1] > 0.5  # at the end the hand is at its slot
    assert max(result["confidence_at"]) <= 1.0 and result["confidence_at"][0] < 0.9
    assert "its p is the softmax of its scores" in proc.stdout
    by = result["told_by_threshold"]
    assert list(by) == ["0.5", "0.7", "0.9"] and by["0.5"] == result["told"]
    fit = baselines.from_dict(torch.load(model, weights_only=True))
    reaches = load(test)
    expected = told([fit.probabilities(t) for t in reaches.trajectories()], reaches.labels,
                    0.9, load_config(None).supervisor.prediction_hold_samples)  # fmt: skip
    assert by["0.9"] == expected
    loss = np.mean(np.concatenate([-np.log(np.maximum(fit.probabilities(t)[:, y], 1e-300))
                                   for t, y in zip(reaches.trajectories(), reaches.labels)]))  # fmt: skip
    assert result["log_loss"] == pytest.approx(loss, abs=1e-4)
    assert result["log_loss"] < result["log_loss_uniform"] == round(np.log(reaches.n_classes), 4)
    assert f"log-loss (mean -log p of the true class, every sample): {result['log_loss']:.3f}" in (
        proc.stdout
    )
    # always sure: p is 1 for the named class, so another threshold would tell the same
    sure_cfg = tmp_path / "sure.yaml"
    sure_cfg.write_text("intent:\n  rule_probabilities: false\n")
    sure = tmp_path / "sure.json"
    proc = cli("--config", str(sure_cfg), "evaluate", "--model", str(model), "--data", str(test),
               "--json", str(sure))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    always = json.loads(sure.read_text())
    assert always["confidence_at"] == [1.0] * 10 and not always["rule_probabilities"]
    assert always["log_loss"] is None and "log-loss" not in proc.stdout
    assert always["accuracy_at"] == result["accuracy_at"]
    assert "a baseline always sure names one class" in proc.stdout
    assert "told_by_threshold" not in always and "prediction_confidence" not in proc.stdout
    # a rule file of before the scale: refused where its p is asked for, with the fix
    old = {k: v for k, v in torch.load(model, weights_only=True).items() if k != "scale"}
    torch.save(old, tmp_path / "old.pt")
    proc = cli("evaluate", "--model", str(tmp_path / "old.pt"), "--data", str(test),
               "--json", str(tmp_path / "old.json"))  # fmt: skip
    assert proc.returncode == 2 and "fit it again, python -m hrc_viz.intent train" in proc.stderr
    assert "intent.rule_probabilities: false" in proc.stderr


def test_a_test_csv_missing_a_class_is_refused_with_the_fix_then_evaluates(tmp_path):
    """A user's own CSVs end to end: a test person who never reached one class gets other class
    numbers, so evaluate names the classes and the --class-names that makes them agree."""
    ends = {"a": (0.3, 0.0), "b": (0.0, 0.3), "c": (-0.3, 0.0)}

    def write(path, classes, subject):
        rows = ["trajectory,t,x,y,z,label,subject"]
        for k, name in enumerate(classes):
            for r in range(3):
                for i, s in enumerate(np.linspace(0.0, 1.0, 12)):
                    x, y = (s * e + 0.01 * r for e in ends[name])
                    rows.append(f"{name}{k}{r},{i / 30:.4f},{x:.4f},{y:.4f},0,{name},{subject}")
        path.write_text("\n".join(rows) + "\n")

    write(tmp_path / "train.csv", "abc", 0)
    write(tmp_path / "test.csv", "ab", 1)  # this person never reached c
    for name in ("train", "test"):
        proc = cli("import-csv", str(tmp_path / f"{name}.csv"), "--out", str(tmp_path / f"{name}.npz"),
                   module="hrc_viz.data")  # fmt: skip
        assert proc.returncode == 0, proc.stderr
    model = tmp_path / "m.pt"
    proc = cli("train", "--data", str(tmp_path / "train.npz"), "--arch", "end-point",
               "--out", str(model))  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    evaluate = ("evaluate", "--model", str(model), "--data", str(tmp_path / "test.npz"),
                "--json", str(tmp_path / "r.json"))  # fmt: skip
    proc = cli(*evaluate)
    assert proc.returncode == 2
    assert "has classes ['a', 'b'], the model was trained on ['a', 'b', 'c']" in proc.stderr
    assert "import it with --class-names a,b,c" in proc.stderr
    proc = cli("train", "--data", str(tmp_path / "train.npz"), "--val", str(tmp_path / "test.npz"),
               "--arch", "lstm", "--out", str(tmp_path / "v.pt"))  # fmt: skip
    assert proc.returncode == 2 and "validation classes ['a', 'b'] differ" in proc.stderr
    assert "the same --class-names" in proc.stderr
    proc = cli("import-csv", str(tmp_path / "test.csv"), "--out", str(tmp_path / "test.npz"),
               "--class-names", "a,b,c", module="hrc_viz.data")  # fmt: skip
    assert proc.returncode == 0, proc.stderr
    proc = cli(*evaluate)
    assert proc.returncode == 0, proc.stderr
    assert json.loads((tmp_path / "r.json").read_text())["accuracy_at"][-1] == 1.0


def test_integer_labels_from_1_are_flagged_at_import_and_refused_by_train_with_the_reason(tmp_path):
    """Labels 1..3 are class indices, so class 0 is empty: said at import, and train says why;
    ``--first-label 1`` imports them as classes 0..2."""
    rows = ["trajectory,t,x,y,z,label"]
    for k in (1, 2, 3):
        for r in range(3):
            rows += [
                f"r{k}{r},{i / 30:.4f},{0.1 * k * i - 0.75:.3f},{0.01 * r:.3f},0,{k}"
                for i in range(8)  # about the workcell's middle, so in its frame
            ]
    (tmp_path / "one_based.csv").write_text("\n".join(rows) + "\n")
    data = str(tmp_path / "one_based.npz")
    proc = cli("import", str(tmp_path / "one_based.csv"), "--out", data, module="hrc_viz.data")
    assert proc.returncode == 0, proc.stderr
    assert "note: no trajectory of class '0' (integer labels are class indices counted from 0" in (
        proc.stdout
    )
    assert "import them with --first-label 1" in proc.stdout
    for arch in ("end-point", "lstm"):
        proc = cli("train", "--data", data, "--arch", arch, "--out", str(tmp_path / "m.pt"))
        assert proc.returncode == 2, proc.stdout
        assert "class '0' has no training trajectory (integer labels are class indices" in (
            proc.stderr
        )
    proc = cli(
        "import",
        str(tmp_path / "one_based.csv"),
        "--out",
        data,
        "--first-label",
        "1",
        module="hrc_viz.data",
    )
    assert proc.returncode == 0 and not notes_besides_start(proc.stdout), proc.stdout + proc.stderr
    proc = cli("train", "--data", data, "--arch", "end-point", "--out", str(tmp_path / "m.pt"))
    assert proc.returncode == 0, proc.stderr
    gap = [rows[0]] + [
        r[: r.rindex(",")] + {"1": ",0", "2": ",1", "3": ",3"}[r[-1]] for r in rows[1:]
    ]
    (tmp_path / "gap.csv").write_text("\n".join(gap) + "\n")  # labels 0, 1, 3: class 2 is empty
    proc = cli("import", str(tmp_path / "gap.csv"), "--out", data, module="hrc_viz.data")
    assert "a number no label uses (2) is an empty class" in proc.stdout
