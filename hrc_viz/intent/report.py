"""Evaluation reports: one model on one file, the five-split protocol, leave-one-subject-out, and their plots."""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

import cv2
import numpy as np
from tqdm import tqdm

from hrc_viz.config import Config, IntentConfig
from hrc_viz.data.augment import augment_dataset
from hrc_viz.data.format import FRACTIONS, Dataset, load
from hrc_viz.data.plot import CLASS_COLOURS, GREEN, RED, class_colour, plot_xy
from hrc_viz.intent import checkpoint
from hrc_viz.intent.baselines import BASELINES, SCALE_FIT, Baseline, unscaled
from hrc_viz.intent.evaluate import (
    THRESHOLDS,
    by_subject,
    confidence_at,
    log_loss,
    metrics,
    outputs_any,
    told_by_threshold,
)
from hrc_viz.workcell import Workcell

NAMES = {
    "lstm": "LSTM",
    "transformer": "Transformer",
    "pf": "P&F (2023)",
    "lstm-noprep": "LSTM w/o prep.",
    "transformer-noprep": "Transformer w/o prep.",
    "nearest-neighbour": "baseline: nearest neighbour",
    "class-mean": "baseline: nearest class mean",
    "end-point": "baseline: nearest end point, 0.1 s ahead",
    "end-point-start": "baseline: nearest end point from the start, 0.1 s ahead",
    "heading": "baseline: heading from the start",
    "minimum-jerk": "baseline: nearest minimum-jerk end point",
    "minimum-jerk-start": "baseline: nearest minimum-jerk end point from the start",
}


def evaluate_file(
    model_path, data_path, json_path, plot_path, cfg: Config, thresholds=THRESHOLDS
) -> dict:
    """Evaluate ``model_path`` on ``data_path``; write every number to ``json_path`` (and a Figure 6-style plot).

    ``told`` is also given at each of ``thresholds`` and the config's own
    (``told_by_threshold``), except for a baseline that is always sure
    (``intent.rule_probabilities: false``): the same at every threshold."""
    model, ckpt = checkpoint.load_evaluable(model_path)
    ds = load(data_path)
    refuse_unlike(
        ds,
        data_path,
        ckpt["class_names"],
        ckpt["rate_hz"],
        "the model was trained on",
        "the model was trained at",
    )
    baseline = isinstance(model, Baseline)
    rules_p = cfg.intent.rule_probabilities
    if baseline and rules_p and model.scale is None:
        raise ValueError(
            f"{model_path}: {unscaled(model.kind)} (or set intent.rule_probabilities: false)"
        )
    with tqdm(total=len(ds), desc="evaluate", unit="traj") as bar:
        probabilities, predictions = outputs_any(
            model, ckpt, ds, progress=bar, rule_probabilities=rules_p
        )
    arch = model.kind if baseline else ckpt["model_config"].arch
    sup = cfg.supervisor
    # an always-sure baseline's p is 1 for its class: every threshold tells the same, so only
    # the config's
    sure = baseline and not rules_p
    by = told_by_threshold(
        probabilities,
        ds.labels,
        [sup.prediction_confidence] + ([] if sure else list(thresholds)),
        sup.prediction_hold_samples,
    )
    result = metrics(predictions, ds.labels) | {
        "confidence_at": confidence_at(probabilities),
        "log_loss": None if sure else log_loss(probabilities, ds.labels),
        "log_loss_uniform": round(float(np.log(ds.n_classes)), 4),
        "told": by[f"{sup.prediction_confidence:g}"],
    }
    result |= by_subject(
        predictions,
        probabilities,
        ds.labels,
        ds.subject,
        sup.prediction_confidence,
        sup.prediction_hold_samples,
    )
    if not sure:
        result["told_by_threshold"] = by
    if baseline:  # whether its p was the softmax of its scores (else 1 for its class)
        result |= {"rule_probabilities": rules_p, "scale_people": model.scale_people}
    result |= {
        "model": str(model_path),
        "data": str(data_path),
        "arch": arch,
        "train_budget": "none (fit)" if baseline else ckpt["train"].get("budget"),
        "epochs_run": 0 if baseline else ckpt["train"].get("epochs_run"),
    }
    Path(json_path).parent.mkdir(parents=True, exist_ok=True)
    Path(json_path).write_text(json.dumps(result, indent=1) + "\n")
    if plot_path:
        plot_correctness(
            ds,
            predictions,
            plot_path,
            f"{NAMES[arch]}: right (green) / wrong (red)",
            Workcell.from_config(cfg.workcell).slot_positions,
        )
    return result


def refuse_unlike(
    ds: Dataset,
    path,
    class_names,
    rate_hz: float,
    classes_of: str,
    rate_of: str,
    rate_hint: str = "",
) -> None:
    """Refuse ``ds`` (read from ``path``) where a model of ``class_names`` at ``rate_hz`` cannot be
    evaluated on it; ``classes_of`` and ``rate_of`` say in the error what those came from."""
    if list(ds.class_names) != list(class_names):
        names = [str(c) for c in class_names]
        raise ValueError(
            f"{path} has classes {[str(c) for c in ds.class_names]}, {classes_of} {names} (a CSV "
            f"in which some class never occurs: import it with --class-names {','.join(names)})"
        )
    if abs(ds.rate_hz - rate_hz) > 1e-9:
        raise ValueError(
            f"{path} is sampled at {ds.rate_hz:g} Hz, {rate_of} {rate_hz:g} Hz{rate_hint}"
        )


CHANCE = (150, 150, 150)  # BGR, the accuracy plots' chance line


@dataclasses.dataclass(frozen=True)
class Curve:
    """One line of :func:`plot_accuracy`: its legend ``label``, accuracy at each cut of
    ``FRACTIONS``, BGR ``colour``, line ``thick``-ness, whether it is ``dashed``, and whether
    the ``legend`` names it."""

    label: str
    accuracy: list[float]
    colour: tuple[int, int, int]
    thick: int = 1
    dashed: bool = False
    legend: bool = True


def plot_accuracy(curves: list[Curve], path: Path, classes: int, title: str, key: str) -> None:
    """Accuracy against the share of the motion seen, one line per curve, chance dashed grey,
    the legend right of the plot (``compare.png``, ``loso.png``)."""
    w, h, left, right, top, bottom = 760, 420, 55, 250, 45, 45
    img = np.full((h, w, 3), 255, np.uint8)
    x = lambda f: int(round(left + (f - 0.1) / 0.9 * (w - left - right)))  # noqa: E731
    y = lambda a: int(round(h - bottom - a * (h - top - bottom)))  # noqa: E731
    font = cv2.FONT_HERSHEY_SIMPLEX
    for a in np.linspace(0, 1, 6):
        cv2.line(img, (left, y(a)), (w - right, y(a)), (225, 225, 225), 1)
        cv2.putText(img, f"{a:.1f}", (left - 35, y(a) + 4), font, 0.4, (80, 80, 80), 1)
    for f in FRACTIONS:
        cv2.putText(img, f"{int(round(f * 100))}%", (x(f) - 12, h - bottom + 18), font, 0.4,
                    (80, 80, 80), 1, cv2.LINE_AA)  # fmt: skip

    def dashed(p, q, colour, thick, dash=6):
        length = float(np.hypot(q[0] - p[0], q[1] - p[1]))
        for a in np.arange(0.0, length, 2 * dash):
            b = min(a + dash, length)
            ends = [(round(p[0] + (q[0] - p[0]) * t / length), round(p[1] + (q[1] - p[1]) * t / length))
                    for t in (a, b)]  # fmt: skip
            cv2.line(img, ends[0], ends[1], colour, thick, cv2.LINE_AA)

    chance = 1.0 / classes
    dashed((left, y(chance)), (w - right, y(chance)), CHANCE, 1)
    cv2.putText(img, f"chance (1/{classes})", (w - right - 95, y(chance) - 6), font, 0.38, CHANCE,
                1, cv2.LINE_AA)  # fmt: skip
    for c in curves:
        points = [(x(f), y(a)) for f, a in zip(FRACTIONS, c.accuracy)]
        for p, q in zip(points, points[1:]):
            if c.dashed:
                dashed(p, q, c.colour, c.thick)
            else:
                cv2.line(img, p, q, c.colour, c.thick, cv2.LINE_AA)
        if not c.dashed:
            for p in points:
                cv2.circle(img, p, c.thick + 1, c.colour, -1)
    for i, c in enumerate([c for c in curves if c.legend]):  # right of the plot
        ly, lx = top + 10 + 22 * i, w - right + 15
        if c.dashed:
            dashed((lx, ly), (lx + 30, ly), c.colour, c.thick, dash=5)
        else:
            cv2.line(img, (lx, ly), (lx + 30, ly), c.colour, c.thick, cv2.LINE_AA)
        cv2.putText(img, c.label, (lx + 37, ly + 4), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, title, (left, 22), font, 0.5, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, key, (left, 38), font, 0.38, (90, 90, 90), 1, cv2.LINE_AA)
    ok, buf = cv2.imencode(".png", img)
    Path(path).write_bytes(buf.tobytes())


def plot_correctness(
    ds: Dataset, predictions: list[np.ndarray], path, title: str, slots=None
) -> None:
    """Figure 6: each trajectory's segments green where the prediction after that sample was right."""
    colours = [
        np.where((p == k)[:, None], np.array(GREEN), np.array(RED))
        for p, k in zip(predictions, ds.labels)
    ]
    plot_xy(ds.trajectories(), colours, path, title, [("right", GREEN), ("wrong", RED)], slots)


# --------------------------------------------------------------------------- the protocol


def benchmark_splits(
    cfg: Config,
    icfg: IntentConfig,
    data_dir: Path,
    out_dir: Path,
    archs,
    splits,
    epochs,
    patience,
    ray: str | None = None,
) -> str:
    """Train and evaluate every architecture on every split; skip what is already done (resumable).

    Each (split, architecture) is one task (:mod:`hrc_viz.sweep`): here one
    after the other, or Ray tasks of ``intent.train.threads`` CPUs each with
    ``ray``.  A task that fails is reported with its split and architecture
    after the others have run and been summarised.
    """
    from hrc_viz.sweep import Task, TaskFailure, run_tasks

    out_dir.mkdir(parents=True, exist_ok=True)
    files = {s: _split_files(data_dir, s) for s in splits}
    settings = {
        (s, arch): fold_settings(cfg, icfg, files[s], arch, epochs, patience, 0)
        for s in splits
        for arch in archs
    }
    tasks = [
        Task(
            f"split {s} / {arch}",
            _protocol_task,
            (cfg, icfg, data_dir, out_dir, s, arch, epochs, patience, settings[s, arch]),
        )
        for s in splits
        for arch in archs
        if not check_done(out_dir / f"split_{s}" / arch, settings[s, arch])  # done earlier
    ]
    results = run_tasks(
        tasks,
        ray,
        num_cpus=icfg.train.threads,
        num_gpus=task_gpus(icfg),
        desc="protocol",
        local_cpus=None,
    )
    failures = [r for r in results.values() if isinstance(r, TaskFailure)]
    table = summarise(out_dir, archs, splits)
    raise_failures(failures, len(tasks), "protocol tasks", out_dir)
    return table


def raise_failures(failures: list, total: int, what: str, out_dir: Path) -> None:
    """After a resumable sweep has summarised what did run: its failed tasks, if any, as one error."""
    if failures:
        listed = "; ".join(str(f) for f in failures)
        raise ValueError(
            f"{len(failures)} of {total} {what} failed: {listed} "
            f"(the others' results are in {out_dir}; run again to retry the failed ones)"
        )


def task_gpus(icfg: IntentConfig) -> float:
    """GPUs a training task asks of Ray: one with ``device: cuda``; none otherwise.

    With ``auto`` a task asks none, and Ray then hides the node's GPUs from it
    (it trains on CPU); ask for ``cuda`` to have Ray place tasks on GPUs.
    """
    return 1.0 if icfg.train.device == "cuda" else 0.0


def _split_files(data_dir: Path, s: int) -> list[Path]:
    split = data_dir / f"split_{s}"
    files = [split / f"{part}.npz" for part in ("train", "val", "test")]
    for path in files:
        if not path.is_file():
            raise ValueError(
                f"{split}: no {path.name}; run python -m hrc_viz.data generate --out {data_dir}"
            )
    return files


def _protocol_task(
    cfg, icfg, data_dir: Path, out_dir: Path, s: int, arch: str, epochs, patience, settings
) -> bool:
    """Train ``arch`` on split ``s`` and evaluate it on the split's test set (files under ``out_dir``)."""
    from hrc_viz.intent.training import train

    run = out_dir / f"split_{s}" / arch
    run.mkdir(parents=True, exist_ok=True)
    (run / "settings.json").unlink(missing_ok=True)
    split = data_dir / f"split_{s}"
    info = train(
        load(split / "train.npz"),
        load(split / "val.npz"),
        arch,
        icfg,
        str(run / "model.pt"),
        epochs,
        patience,
    )
    (run / "train.json").write_text(json.dumps(info, indent=1) + "\n")
    evaluate_file(
        run / "model.pt",
        split / "test.npz",
        run / "eval.json",
        run / "test_xy.png" if s == 1 else None,
        cfg,
    )
    (run / "settings.json").write_text(json.dumps(settings, indent=1) + "\n")
    return True


def summarise(out_dir: Path, archs, splits) -> str:
    """Markdown table of mean accuracy per architecture, the plots, and ``summary.json``."""
    results, budgets = {}, {}
    for arch in archs:
        rows = []
        for s in splits:
            path = out_dir / f"split_{s}" / arch / "eval.json"
            if path.is_file():
                r = json.loads(path.read_text())
                rows.append(r["accuracy_at"])
                budgets[arch] = r.get("train_budget")
        if rows:
            results[arch] = np.array(rows)
    header = "| model | splits | " + " | ".join(f"{int(f * 100)} %" for f in FRACTIONS) + " |"
    lines = [header, "|" + "---|" * (len(FRACTIONS) + 2)]
    for arch, rows in results.items():
        lines.append(
            f"| {NAMES[arch]} | {len(rows)} | "
            + " | ".join(f"{v:.2f}" for v in rows.mean(axis=0))
            + " |"
        )
    budget_line = "; ".join(f"{NAMES[a]}: {b}" for a, b in budgets.items())
    table = (
        "\n".join(lines)
        + f"\n\nMean test accuracy over the splits. Training budget: {budget_line}."
    )
    (out_dir / "table.md").write_text(table + "\n")
    (out_dir / "summary.json").write_text(
        json.dumps({a: r.tolist() for a, r in results.items()} | {"budgets": budgets}, indent=1)
        + "\n"
    )
    for name, group in (
        ("fig5a.png", ["pf", "transformer", "lstm"]),
        ("fig5b.png", ["lstm-noprep", "lstm", "transformer-noprep", "transformer"]),
    ):
        present = {a: results[a] for a in group if a in results}
        if present:
            box_plot(
                present,
                out_dir / name,
                "Accuracy vs. motion seen (bars: mean; boxes: Q1-Q3; whiskers: 5-95 %)",
            )
    return table


def box_plot(results: dict[str, np.ndarray], path, title: str) -> None:
    """Figure 5 style: per fraction, a bar of the mean and a box-and-whisker plot over splits per model."""
    W, H, left, bottom, top = 1100, 560, 70, 60, 70
    img = np.full((H, W, 3), 255, np.uint8)
    plot_w, plot_h = W - left - 30, H - bottom - top
    y_of = lambda v: int(round(H - bottom - v * plot_h))  # noqa: E731
    for v in np.linspace(0, 1, 6):
        cv2.line(img, (left, y_of(v)), (W - 30, y_of(v)), (225, 225, 225), 1)
        cv2.putText(
            img,
            f"{v:.1f}",
            (left - 40, y_of(v) + 5),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            (90, 90, 90),
            1,
            cv2.LINE_AA,
        )
    group_w = plot_w / len(FRACTIONS)
    n = len(results)
    bar_w = group_w * 0.8 / n
    for gi, f in enumerate(FRACTIONS):
        x0 = left + gi * group_w + group_w * 0.1
        cv2.putText(
            img,
            f"{int(f * 100)}%",
            (int(x0 + group_w * 0.25), H - bottom + 22),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
        for mi, rows in enumerate(results.values()):
            vals = rows[:, gi]
            colour = class_colour(mi)[::-1]
            xa, xb = int(x0 + mi * bar_w), int(x0 + (mi + 1) * bar_w) - 2
            light = tuple(int(255 - (255 - c) * 0.35) for c in colour)
            cv2.rectangle(img, (xa, y_of(vals.mean())), (xb, y_of(0)), light, -1)
            q1, med, q3 = np.percentile(vals, [25, 50, 75])
            p5, p95 = np.percentile(vals, [5, 95])
            xm = (xa + xb) // 2
            cv2.line(img, (xm, y_of(p5)), (xm, y_of(p95)), colour, 1)
            cv2.rectangle(img, (xa + 2, y_of(q3)), (xb - 2, y_of(q1)), colour, 1)
            cv2.line(img, (xa + 2, y_of(med)), (xb - 2, y_of(med)), (0, 0, 0), 2)
    cv2.putText(img, title, (left, 30), cv2.FONT_HERSHEY_SIMPLEX, 0.6, (0, 0, 0), 1, cv2.LINE_AA)
    x = left + 40  # the legend in one row above the plot, clear of the bars that reach 1.0
    for mi, arch in enumerate(results):
        cv2.rectangle(img, (x, 38), (x + 18, 52), class_colour(mi)[::-1], -1)
        cv2.putText(
            img,
            NAMES[arch],
            (x + 24, 51),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.45,
            (0, 0, 0),
            1,
            cv2.LINE_AA,
        )
        x += 24 + cv2.getTextSize(NAMES[arch], cv2.FONT_HERSHEY_SIMPLEX, 0.45, 1)[0][0] + 30
    cv2.putText(img, "accuracy", (5, 51), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)
    ok, buf = cv2.imencode(".png", img)
    Path(path).write_bytes(buf.tobytes())


# --------------------------------------------------------------------------- leave one subject out


def recordings_file(data: Path) -> Path:
    """The recordings behind ``--data``: a directory of ``generate`` (its ``recordings.npz``) or a dataset file."""
    data = Path(data)
    if data.is_dir():
        path = data / "recordings.npz"
        if not path.is_file():
            raise ValueError(
                f"{data} has no recordings.npz: give a directory of python -m hrc_viz.data "
                "generate, or a dataset file (import-csv, subset)"
            )
        return path
    if not data.is_file():
        raise ValueError(f"{data}: no such file or directory")
    return data


def _subjects_of(recordings: Dataset, path: Path) -> list[int]:
    if recordings.subject is None:
        raise ValueError(
            f"{path} names no subjects: leave-one-subject-out needs who made each recording "
            "(import-csv takes a subject column)"
        )
    subjects = [int(s) for s in np.unique(recordings.subject)]
    if len(subjects) < 2:
        raise ValueError(f"{path} names one subject ({subjects[0]}): nobody is left to hold out")
    return subjects


def _loso_size(cfg: Config, recordings: Dataset, subjects, augment: int | None) -> int:
    """Trajectories each fold trains on: ``augment`` (default: ``augment.train + augment.val``; 0: the recordings)."""
    size = cfg.augment.train + cfg.augment.val if augment is None else int(augment)
    largest = max(int(np.sum(recordings.subject != s)) for s in subjects)
    if size < 0 or 0 < size < largest:
        raise ValueError(
            f"--augment {size}: a fold trains on up to {largest} recordings; give 0 (no copies) "
            f"or at least {largest}"
        )
    return size


def fold_settings(cfg: Config, icfg: IntentConfig, files, arch, epochs, patience, size):
    """Everything that shapes a task's result (a fold's, a split's), as plain JSON: the content of
    its data ``files``, the model and how it is trained, and ``size`` for DMP copies made on the
    way (0: none).  Not threads or device, which only change where and how fast it runs.  A task
    done with other settings is not reused (:func:`check_done`)."""
    import hashlib

    digest = hashlib.sha256()
    for path in files:
        digest.update(hashlib.sha256(Path(path).read_bytes()).digest())
    train = dataclasses.asdict(icfg.train)
    for key in ("threads", "device"):
        train.pop(key)
    if train["time_warp"] == 1.0:  # off: recorded as by tasks made before the warp existed
        train.pop("time_warp")
    if train["residual_l2"] == 0.0:  # off: likewise, as before the penalty existed
        train.pop("residual_l2")
    return {
        "data_sha256": digest.hexdigest(),
        "arch": arch,
        "epochs": epochs,
        "patience": patience,
        "augment": size,
        "normalisation": icfg.normalisation,
        "prep_mode": icfg.prep_mode,
        "tf_attention": icfg.tf_attention,
        "model": dataclasses.asdict(icfg.model),
        "train": train,
        "augment_config": dataclasses.asdict(cfg.augment) if size else None,
        "dmp": dataclasses.asdict(cfg.dmp) if size else None,
        # a baseline's p: fit as now (a fold of a rule fit otherwise is not reused)
        **({"rule_scale": SCALE_FIT} if arch in BASELINES else {}),
    }


def _differences(old: dict, new: dict, prefix: str = "") -> list[str]:
    out = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _differences(a, b, f"{prefix}{key}.")
        elif a != b:
            shown = "other data" if key == "data_sha256" else f"{a!r}, now {b!r}"
            out.append(f"{prefix}{key} was {shown}")
    return out


def check_done(fold: Path, settings: dict) -> bool:
    """Whether ``fold`` holds a result of these ``settings`` (then it is skipped); a result of
    others, or of unknown ones, is an error that says what differs."""
    if not (fold / "eval.json").is_file():
        return False
    recorded = fold / "settings.json"
    if not recorded.is_file():
        raise ValueError(
            f"{fold} holds a result without the settings it was made with; give another --out, "
            "or remove it to run again"
        )
    diff = _differences(json.loads(recorded.read_text()), settings)
    if diff:
        raise ValueError(
            f"{fold} was made with other settings ({'; '.join(diff)}); give another --out, "
            "or remove it to run again"
        )
    return True


def refresh_told(
    fold: Path, model_path: Path, test_path: Path, cfg: Config, people: bool = False
) -> bool:
    """Re-evaluate a reused ``fold`` whose evaluation's filter is not the config's (or predates
    ``told``), so that a table never shows what another ``supervisor.prediction_confidence`` or
    ``prediction_hold_samples`` would have told the robot; a baseline's also where its p was
    not as ``intent.rule_probabilities`` says (evaluations before the key: always sure); with
    ``people`` (a test file of two or more people), also one that predates ``per_subject``.
    The model is not trained again (neither shapes training).  Whether it re-evaluated."""
    result = json.loads((fold / "eval.json").read_text())
    sup = cfg.supervisor
    t = result.get("told")
    same = t and (t["confidence"], t["hold_samples"]) == (
        sup.prediction_confidence,
        sup.prediction_hold_samples,
    )
    rules_p = cfg.intent.rule_probabilities
    other_p = result.get("arch") in BASELINES and result.get("rule_probabilities", False) != rules_p
    lossless = "log_loss" not in result  # evaluated before evaluate gave it
    if same and not other_p and not lossless and (not people or "per_subject" in result):
        return False
    if same and lossless:
        why = "evaluated before evaluate gave the log loss"
    elif same and other_p:
        was = "always sure" if rules_p else "with its p, the softmax of its scores"
        why = f"evaluated with the rule {was} (intent.rule_probabilities is now {str(rules_p).lower()})"
    elif same:
        why = "evaluated before evaluate gave each person's accuracy"
    else:
        was = "no told" if not t else f"p >= {t['confidence']:g} for {t['hold_samples']} samples"
        why = (
            f"evaluated with another filter ({was}; the config's is p >= "
            f"{sup.prediction_confidence:g} for {sup.prediction_hold_samples} samples)"
        )
    print(f"{fold}: {why}: evaluating its model again", file=sys.stderr)
    evaluate_file(model_path, test_path, fold / "eval.json", None, cfg)
    return True


def leave_one_subject_out(
    cfg: Config,
    icfg: IntentConfig,
    data: Path,
    out_dir: Path,
    arch: str,
    epochs,
    patience,
    ray: str | None = None,
    augment: int | None = None,
) -> dict:
    """Train on every subject but one, test on that subject's recordings; once per subject.

    ``data`` is a directory of ``generate`` or a dataset file naming its
    subjects.  Each fold grows the others' recordings to ``augment``
    trajectories with DMP copies (default ``augment.train + augment.val``, as
    the splits are; 0: trains on the recordings as they are).  One task per
    held-out subject (:mod:`hrc_viz.sweep`): here, or Ray tasks with ``ray``;
    folds done in an earlier run with the same settings are skipped, and one
    done with others is an error.  Writes ``loso.json`` and ``loso.md``.
    """
    from hrc_viz.sweep import Task, TaskFailure, run_tasks

    path = recordings_file(data)
    recordings = load(path)
    subjects = _subjects_of(recordings, path)
    size = _loso_size(cfg, recordings, subjects, augment)
    settings = fold_settings(cfg, icfg, [path], arch, epochs, patience, size)
    out_dir.mkdir(parents=True, exist_ok=True)
    args = (cfg, icfg, path, out_dir, arch, epochs, patience, size, settings)
    tasks = [
        Task(f"subject {s}", _loso_fold, (*args, s))
        for s in subjects
        if not check_done(out_dir / f"subject_{s}", settings)
    ]
    failures = [
        r
        for r in run_tasks(
            tasks, ray, num_cpus=icfg.train.threads, num_gpus=task_gpus(icfg), desc="folds"
        ).values()
        if isinstance(r, TaskFailure)
    ]
    if failures:
        listed = "; ".join(str(f) for f in failures)
        raise ValueError(f"{len(failures)} of {len(tasks)} folds failed: {listed}")
    for s in subjects:  # folds of an earlier run: their robot-told share at today's filter
        fold = out_dir / f"subject_{s}"
        refresh_told(fold, fold / "model.pt", fold / "test.npz", cfg)
    per_subject, settle, inputs, budget, told_wrong, loss = {}, {}, {}, None, {}, {}
    by_threshold: dict[str, dict] = {}  # threshold -> subject -> share told a wrong slot
    for s in subjects:
        result = json.loads((out_dir / f"subject_{s}" / "eval.json").read_text())
        per_subject[s] = result["accuracy_at"]
        settle[s] = result["settle"]["median"]
        # absent from a fold evaluated before evaluate had it
        told_wrong[s] = result["told"]["wrong"] if "told" in result else None
        loss[s] = result.get("log_loss")  # None for a rule always sure
        for c, t in (result.get("told_by_threshold") or {}).items():  # networks
            by_threshold.setdefault(c, {})[s] = t["wrong"]
        if arch not in BASELINES:
            info = json.loads((out_dir / f"subject_{s}" / "train.json").read_text())
            auto = info.get("normalisation_auto") or {}
            inputs[s] = auto.get("chosen", info["config"]["normalisation"])
        # as trained, prefix count included (also for folds of an earlier run)
        budget = result.get("train_budget")
    acc = np.array(list(per_subject.values()))
    summary = {
        "arch": arch,
        "normalisation": icfg.normalisation,
        "data": str(path),
        "augment": size,
        "fractions": FRACTIONS.tolist(),
        "accuracy_at_mean": acc.mean(axis=0).round(4).tolist(),
        "accuracy_at_min": acc.min(axis=0).round(4).tolist(),
        "settle_median_per_subject": settle,
        "told_wrong_per_subject": told_wrong,
        "log_loss_per_subject": loss,
        "told_confidence": cfg.supervisor.prediction_confidence,
        # the same at other thresholds, where every fold has it
        "told_wrong_by_threshold": {
            c: v for c, v in by_threshold.items() if len(v) == len(subjects)
        }
        or None,
        "inputs_per_subject": inputs or None,
        # a baseline: told with its p (the softmax of its scores), or always sure
        "rule_probabilities": cfg.intent.rule_probabilities if arch in BASELINES else None,
        "per_subject": per_subject,
        "budget": budget,
    }
    (out_dir / "loso.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out_dir / "loso.md").write_text(loso_table(summary, recordings))
    plot_loso(summary, recordings.n_classes, out_dir / "loso.png")
    return summary


MEAN = (40, 40, 40)  # BGR, the mean and the worst person in loso.png
LEGEND_ROWS = 14  # lines the plots' legend has room for


def plot_loso(summary: dict, classes: int, path: Path) -> None:
    """``loso.png``: each held-out person's accuracy thin, their mean thick, the worst at each cut
    dashed (the legend names each person where there is room)."""
    people = summary["per_subject"]
    named = len(people) + 2 <= LEGEND_ROWS

    def colour(i):  # the palette's 7 colours, then darker for the next 7, and so on
        shade = 0.55 ** ((i // len(CLASS_COLOURS)) % 2)
        return tuple(int(v * shade) for v in class_colour(i)[::-1])

    curves = [
        Curve(f"subject {s}", acc, colour(i), 1, legend=named)
        for i, (s, acc) in enumerate(people.items())
    ] + [
        Curve("mean", summary["accuracy_at_mean"], MEAN, 3),
        Curve("worst at each cut", summary["accuracy_at_min"], MEAN, 2, dashed=True),
    ]
    plot_accuracy(
        curves,
        path,
        classes,
        f"{NAMES[summary['arch']]}: each person held out in turn",
        f"thin: each of the {len(people)} people; thick: their mean; dashed: the worst at each cut",
    )


def loso_table(summary: dict, recordings: Dataset) -> str:
    """Markdown: one row per held-out subject (with their count of reaches), the mean and the worst."""
    cells = lambda row: " | ".join(f"{v:.2f}" for v in row)  # noqa: E731
    share = lambda v: "-" if v is None else f"{v:.0%}"  # noqa: E731
    loss = lambda v: "-" if v is None else f"{v:.3f}"  # noqa: E731
    header = "| held out | reaches | " + " | ".join(f"{int(f * 100)} %" for f in FRACTIONS)
    lines = [
        header + " | robot told a wrong slot | log loss |",
        "|" + "---|" * (len(FRACTIONS) + 4),
    ]
    wrong = summary.get("told_wrong_per_subject") or {}
    losses = summary.get("log_loss_per_subject") or {}
    for s, row in summary["per_subject"].items():
        lines.append(
            f"| subject {s} | {int(np.sum(recordings.subject == int(s)))} | {cells(row)} "
            f"| {share(wrong.get(s))} | {loss(losses.get(s))} |"
        )

    def mean_worst(values: dict) -> tuple:  # over every person, or (None, None)
        known = [v for v in values.values() if v is not None]
        if not known or len(known) < len(summary["per_subject"]):
            return None, None
        return float(np.mean(known)), max(known)

    mean, worst = mean_worst(wrong)
    loss_mean, loss_worst = mean_worst(losses)
    lines.append(
        f"| **mean** | {len(recordings)} | {cells(summary['accuracy_at_mean'])} | {share(mean)} "
        f"| {loss(loss_mean)} |"
    )
    lines.append(
        f"| **worst** | | {cells(summary['accuracy_at_min'])} | {share(worst)} "
        f"| {loss(loss_worst)} |"
    )
    others = {
        c: list(v.values())
        for c, v in (summary.get("told_wrong_by_threshold") or {}).items()
        if float(c) != summary.get("told_confidence")
    }
    if others:
        lines.append(
            "\nRobot told a wrong slot at other thresholds (`supervisor.prediction_confidence`; "
            "mean / worst person): "
            + "; ".join(
                f"{c}: {share(float(np.mean(v)))} / {share(max(v))}" for c, v in others.items()
            )
        )
    grown = f"grown to {summary['augment']} with DMP copies" if summary["augment"] else "no copies"
    note = f"{NAMES[summary['arch']]}, {summary['data']}"
    if summary.get("rule_probabilities") is not None:
        note += (
            ", told with its p (the softmax of its scores)"
            if summary["rule_probabilities"]
            else ", always sure (p = 1 for its class)"
        )
    chosen = summary["inputs_per_subject"]
    if chosen:
        counts = {
            m: sum(1 for v in chosen.values() if v == m) for m in dict.fromkeys(chosen.values())
        }
        picked = ", ".join(f"{m} in {n} of {len(chosen)} folds" for m, n in counts.items())
        note += f", inputs {summary['normalisation']}" + (
            f" ({picked})" if summary["normalisation"] == "auto" else ""
        )
    return (
        "\n".join(lines)
        + f"\n\n{note}; each fold trains on the other subjects' recordings ({grown}). "
        "*Robot told a wrong slot*: the share of the held-out person's reaches in which the "
        "supervisor's filter would have named a wrong slot at some point (`evaluate`'s `told`). "
        "*Log loss*: the mean -log p of the true class over every sample of the person's "
        f"reaches (a uniform guess: {np.log(recordings.n_classes):.3f}; none for a rule always "
        "sure).\n"
    )


def _loso_fold(
    cfg, icfg, path: Path, out_dir: Path, arch: str, epochs, patience, size, settings, s: int
) -> bool:
    """Hold subject ``s`` out: the others' recordings (grown to ``size``), train, evaluate on ``s``'s own."""
    from hrc_viz.intent.training import train

    recordings = load(path)
    others = recordings.subset(np.flatnonzero(recordings.subject != s))
    if size:
        others = augment_dataset(
            others, size, cfg.augment, cfg.dmp, np.random.default_rng([int(s), 0x1050])
        )
    fold = out_dir / f"subject_{s}"
    (fold / "settings.json").unlink(missing_ok=True)
    model_path = fold / "model.pt"
    info = train(others, None, arch, icfg, str(model_path), epochs, patience)
    (fold / "train.json").write_text(json.dumps(info, indent=1) + "\n")
    test = recordings.subset(np.flatnonzero(recordings.subject == s))
    evaluate_file(model_path, _save(test, fold / "test.npz"), fold / "eval.json", None, cfg)
    (fold / "settings.json").write_text(json.dumps(settings, indent=1) + "\n")
    return True


def _save(ds: Dataset, path: Path) -> Path:
    ds.save(path)
    return path
