"""Networks and baselines on a user's own training and test files: one table, a verdict, a plot.

``python -m hrc_viz.intent compare --data TRAIN.npz --test TEST.npz --out DIR``
trains each model of ``--archs`` (default: the paper's LSTM and the five
baselines) on TRAIN with the config's training (early stopping, inputs),
evaluates each on TEST, and writes ``DIR/compare.{md,json,png}``.  Each model
is one task (:mod:`hrc_viz.sweep`: here, or on Ray), in ``DIR/ARCH/``; a model
already there made with the same settings is reused, one made with others is
an error that says what differs (as ``loso`` and ``benchmark-splits`` do).

The verdict says, for each network, where it falls below the best baseline:
a network that does not beat them is reported as such.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from hrc_viz.config import Config, IntentConfig
from hrc_viz.data.format import FRACTIONS, Dataset, load
from hrc_viz.data.plot import CLASS_COLOURS
from hrc_viz.intent.baselines import BASELINES
from hrc_viz.intent.report import (
    NAMES,
    Curve,
    check_done,
    evaluate_file,
    fold_settings,
    plot_accuracy,
    raise_failures,
    refresh_told,
    refuse_unlike,
    task_gpus,
)

DEFAULT_ARCHS = ["lstm", *BASELINES]


def compare(
    cfg: Config,
    icfg: IntentConfig,
    train_path: Path,
    test_path: Path,
    out_dir: Path,
    archs: list[str],
    epochs=None,
    patience=None,
    val_path: Path | None = None,
    ray: str | None = None,
) -> dict:
    """Train every model of ``archs`` on ``train_path``, evaluate it on ``test_path``; the summary."""
    from hrc_viz.sweep import Task, TaskFailure, run_tasks

    archs = list(dict.fromkeys(archs))  # each once, in the order given
    files = [Path(p) for p in (train_path, val_path, test_path) if p is not None]
    train_ds, test_ds = load(train_path), load(test_path)
    _check_alike(train_ds, train_path, test_ds, test_path)
    if val_path is not None:
        _check_alike(train_ds, train_path, load(val_path), val_path)
    out_dir.mkdir(parents=True, exist_ok=True)
    settings = {a: fold_settings(cfg, icfg, files, a, epochs, patience, 0) for a in archs}
    tasks = [
        Task(
            arch,
            _compare_task,
            (cfg, icfg, train_path, val_path, test_path, out_dir / arch, arch, epochs, patience)
            + (settings[arch],),
        )
        for arch in archs
        if not check_done(out_dir / arch, settings[arch])  # done in an earlier run
    ]
    results = run_tasks(
        tasks, ray, num_cpus=icfg.train.threads, num_gpus=task_gpus(icfg), desc="models"
    )
    failures = [r for r in results.values() if isinstance(r, TaskFailure)]
    done = [a for a in archs if (out_dir / a / "eval.json").is_file()]
    people = test_ds.subject is not None and len(set(test_ds.subject.tolist())) >= 2
    for arch in done:  # models of an earlier run: their robot-told share at today's filter
        refresh_told(out_dir / arch, out_dir / arch / "model.pt", test_path, cfg, people)
    shared = shared_people(train_ds, test_ds)
    summary = summarise(out_dir, done, train_path, test_path, test_ds.n_classes, shared, val_path)
    raise_failures(failures, len(tasks), "models", out_dir)
    return summary


def _check_alike(train: Dataset, train_path, other: Dataset, other_path) -> None:
    """Refuse, before any training, a file that no model trained on TRAIN could be evaluated on."""
    refuse_unlike(
        other,
        other_path,
        train.class_names,
        train.rate_hz,
        f"{train_path} has",
        f"{train_path} at",
        " (import both with the same --rate)",
    )


def shared_people(train: Dataset, test: Dataset) -> list[int]:
    """The people (``subject``) in both files; empty where either names none."""
    if train.subject is None or test.subject is None:
        return []
    return sorted(set(train.subject.tolist()) & set(test.subject.tolist()))


def _compare_task(
    cfg, icfg, train_path, val_path, test_path, run: Path, arch, epochs, patience, settings
) -> bool:
    """Train ``arch`` on TRAIN (validated on VAL, or a share of TRAIN) and evaluate it on TEST."""
    from hrc_viz.intent.training import train

    run.mkdir(parents=True, exist_ok=True)
    (run / "settings.json").unlink(missing_ok=True)
    val = load(val_path) if val_path is not None else None
    info = train(load(train_path), val, arch, icfg, str(run / "model.pt"), epochs, patience)
    (run / "train.json").write_text(json.dumps(info, indent=1) + "\n")
    evaluate_file(run / "model.pt", test_path, run / "eval.json", None, cfg)
    (run / "settings.json").write_text(json.dumps(settings, indent=1) + "\n")
    return True


def _same_content(a: Path, b: Path) -> bool:
    return Path(a).read_bytes() == Path(b).read_bytes()


def summarise(
    out_dir: Path,
    archs,
    train_path,
    test_path,
    classes: int,
    shared: list[int],
    val_path: Path | None = None,
) -> dict:
    """``compare.json``, ``compare.md`` and ``compare.png`` from each model's results in ``out_dir``."""
    models, n_test = {}, 0
    for arch in archs:
        result = json.loads((out_dir / arch / "eval.json").read_text())
        n_test = result["n_trajectories"]  # the same TEST for every model
        info = json.loads((out_dir / arch / "train.json").read_text())
        auto = info.get("normalisation_auto") or {}
        models[arch] = {
            "accuracy_at": result["accuracy_at"],
            "settle_median": result["settle"]["median"],
            "never_settles": result["settle"]["never"],
            "told": result.get("told"),  # absent from an evaluation made before evaluate had it
            "log_loss": result.get("log_loss"),  # None for a rule always sure
            # networks, and baselines with their p (intent.rule_probabilities)
            "told_by_threshold": result.get("told_by_threshold"),
            "rule_probabilities": result.get("rule_probabilities"),  # baselines only
            "worst_subject_at": result.get("worst_subject_at"),  # a test file of 2+ people
            "n_per_subject": result.get("n_per_subject"),
            "told_wrong_per_subject": result.get("told_wrong_per_subject"),
            "best_epoch": info.get("best_epoch") if info.get("log") else None,
            "epochs_run": info.get("epochs_run") if info.get("log") else None,
            "inputs": None
            if arch in BASELINES
            else auto.get("chosen", info.get("config", {}).get("normalisation")),
        }
    summary = {
        "train": str(train_path),
        "test": str(test_path),
        "test_trajectories": n_test,
        "people_in_both": shared,
        "classes": classes,
        "fractions": FRACTIONS.tolist(),
        "models": models,
        "verdict": verdict_lines({a: m["accuracy_at"] for a, m in models.items()})
        + told_lines({a: m["told"] for a, m in models.items()})
        + threshold_lines(models)
        + [
            f"`{a}`: its best epoch was 0, the end-point rule it starts from (its prior): "
            "no epoch of training did better on the validation reaches"
            for a, m in models.items()
            if m["best_epoch"] == 0
        ],
        "validated_on_test": val_path is not None and _same_content(val_path, test_path),
    }
    (out_dir / "compare.json").write_text(json.dumps(summary, indent=1) + "\n")
    (out_dir / "compare.md").write_text(table(summary))
    if models:
        accuracy = {a: m["accuracy_at"] for a, m in models.items()}
        worst = {
            a: [w["accuracy"] for w in m["worst_subject_at"]]
            for a, m in models.items()
            if a not in BASELINES and m["worst_subject_at"] is not None
        }
        plot_curves(accuracy, out_dir / "compare.png", summary["classes"], worst)
    return summary


def verdict_lines(accuracy: dict[str, list[float]]) -> list[str]:
    """For each network: where it is below the best baseline (named, with both figures), or that it never is.

    Ties count as level, not below.  Empty where there is no network or no baseline to compare.
    """
    networks = [a for a in accuracy if a not in BASELINES]
    baselines = [a for a in accuracy if a in BASELINES]
    if not networks or not baselines:
        return []
    lines = []
    for net in networks:
        below = []
        for i, f in enumerate(FRACTIONS):
            best = max(baselines, key=lambda b: accuracy[b][i])  # first named wins a tie
            if accuracy[net][i] < accuracy[best][i]:
                below.append(
                    f"{int(round(f * 100))} % ({accuracy[net][i]:.2f} against `{best}` "
                    f"{accuracy[best][i]:.2f})"
                )
        if not below:
            lines.append(f"`{net}`: level with or above every baseline at every cut of the motion")
        else:
            lines.append(
                f"`{net}`: below the best baseline at {len(below)} of {len(FRACTIONS)} cuts: "
                + "; ".join(below)
            )
    return lines


def told_lines(told: dict[str, dict | None]) -> list[str]:
    """For each network: whether the robot would be told a wrong slot in fewer reaches than with every
    baseline, or which baselines do better.  Empty where an evaluation has no ``told`` (made before it)."""
    if any(t is None for t in told.values()):
        return []
    networks = [a for a in told if a not in BASELINES]
    baselines = [a for a in told if a in BASELINES]
    lines = []
    for net in networks if baselines else []:
        fewer = [b for b in baselines if told[b]["wrong"] < told[net]["wrong"]]
        mine = (
            f"`{net}`: the robot would be told a wrong slot in {told[net]['wrong']:.0%} of reaches"
        )
        if not fewer:
            best = min(told[b]["wrong"] for b in baselines)
            lines.append(f"{mine}, with every baseline in more or as many ({best:.0%} the fewest)")
        else:
            lines.append(
                f"{mine}; fewer with " + ", ".join(f"`{b}` ({told[b]['wrong']:.0%})" for b in fewer)
            )
    return lines


def threshold_lines(models: dict[str, dict]) -> list[str]:
    """For each model evaluated at more than one threshold (a network, or a baseline with its p):
    what the highest would tell the robot, beside the config's."""
    lines = []
    for arch, m in models.items():
        by, own = m.get("told_by_threshold"), m.get("told")
        if not by or not own:
            continue
        top = by[max(by, key=float)]
        if top["confidence"] == own["confidence"]:
            continue
        at, was = top["right_at"]["median"], own["right_at"]["median"]
        was = "never" if was is None else f"{was:.0%}"
        right = (
            f"the right one never named ({was} at {own['confidence']:g})"
            if at is None
            else f"the right one first named after {at:.0%} of the motion ({was} at "
            f"{own['confidence']:g})"
        )
        lines.append(
            f"`{arch}` at p >= {top['confidence']:g}: the robot would be told a wrong slot in "
            f"{top['wrong']:.0%} of reaches ({own['wrong']:.0%} at {own['confidence']:g}), {right}"
        )
    return lines


def table(summary: dict) -> str:
    """Markdown: one row per model (the best of each column in bold), the verdict, and notes."""
    models = summary["models"]
    header = "| model | inputs | best epoch | " + " | ".join(
        f"{int(round(f * 100))} %" for f in FRACTIONS
    )
    lines = [
        header
        + " | right and stays right after (median) | robot told a wrong slot (first) | log loss |",
        "|" + "---|" * (len(FRACTIONS) + 6),
    ]
    best = [
        max((m["accuracy_at"][i] for m in models.values()), default=0)
        for i in range(len(FRACTIONS))
    ]
    losses = [m["log_loss"] for m in models.values() if m.get("log_loss") is not None]
    for arch, m in models.items():
        cells = " | ".join(
            f"**{v:.2f}**" if v == best[i] else f"{v:.2f}" for i, v in enumerate(m["accuracy_at"])
        )
        epoch = "fit" if m["best_epoch"] is None else f"{m['best_epoch']} of {m['epochs_run']}"
        settle = "-" if m["settle_median"] is None else f"{m['settle_median']:.2f}"
        t = m.get("told")
        told = "-" if t is None else f"{t['wrong']:.0%} ({t['first_wrong']:.0%})"
        v = m.get("log_loss")
        loss = "-" if v is None else (f"**{v:.3f}**" if v == min(losses) else f"{v:.3f}")
        lines.append(
            f"| {NAMES[arch]} | {m['inputs'] or '-'} | {epoch} | {cells} | {settle} "
            f"(never: {m['never_settles']:.0%}) | {told} | {loss} |"
        )
    n = summary["test_trajectories"]
    text = "\n".join(lines) + (
        f"\n\nTrained on {summary['train']}, tested on {summary['test']} ({n} trajectories: "
        f"one of them is {100 / max(n, 1):.1f} points): accuracy after each share of the motion. "
        "*Robot told a wrong slot*: the share of reaches in which the supervisor's filter "
        "(`supervisor.prediction_confidence`, `prediction_hold_samples`) would have named a "
        "wrong slot at some point (in brackets: the first slot it named was wrong)"
        + (f"; {rules}" if (rules := _rules_told(models).strip()) else ".")
        + " *Log loss*: the mean -log p of the true class over every sample (a uniform guess: "
        f"{np.log(summary['classes']):.3f}; lower: p that fit better, sure and unsure alike).\n"
    )
    text += worst_person_table(models)
    if summary["verdict"]:
        text += "\n" + "\n".join(f"* {line}" for line in summary["verdict"]) + "\n"
    if summary["validated_on_test"]:
        text += (
            "\nnote: the validation file is the test file, so early stopping chose each "
            "network's epoch on the test reaches: its figures are optimistic.\n"
        )
    if summary["people_in_both"]:
        text += (
            f"\nnote: people {', '.join(map(str, summary['people_in_both']))} are in both files; "
            "accuracy on people the models trained on says little about a new person "
            "(`python -m hrc_viz.data subset` cuts a file by person).\n"
        )
    return text


def _rules_told(models: dict[str, dict]) -> str:
    """What :func:`table`'s note says of how the baselines were told to the filter."""
    p = [a for a, m in models.items() if a in BASELINES and m.get("rule_probabilities")]
    sure = [a for a in models if a in BASELINES and a not in p]
    text = ""
    if p:
        text += (
            f"{'a baseline' if len(p) > 1 else 'the baseline'}'s p is the softmax of its scores "
            "(`intent.rule_probabilities`), so the threshold weighs it as a network's. "
        )
    if sure:
        which = "a baseline" if not p else "an always-sure one (" + ", ".join(sure) + ")"
        text += f"{which} names its class with certainty, so the filter hears each of its changes."
    return text


def worst_person_table(models: dict[str, dict]) -> str:
    """Markdown: each model's worst test person at each cut (who, in brackets) and the most reaches
    of one person in which the robot would be told a wrong slot; empty unless the test file names
    two or more people."""
    if not models or any(m.get("worst_subject_at") is None for m in models.values()):
        return ""
    people = len(next(iter(models.values()))["n_per_subject"])
    lines = [
        f"\n| the worst of the {people} test people | "
        + " | ".join(f"{int(round(f * 100))} %" for f in FRACTIONS)
        + " | robot told a wrong slot (the most for one person) |",
        "|" + "---|" * (len(FRACTIONS) + 2),
    ]
    best = [max(m["worst_subject_at"][i]["accuracy"] for m in models.values()) for i in
            range(len(FRACTIONS))]  # fmt: skip
    for arch, m in models.items():
        cells = " | ".join(
            ("**{:.2f}**" if w["accuracy"] == best[i] else "{:.2f}").format(w["accuracy"])
            + f" ({w['subject']})"
            for i, w in enumerate(m["worst_subject_at"])
        )
        wrong = m["told_wrong_per_subject"]
        most = max(wrong, key=wrong.get)  # first wins a tie
        lines.append(f"| {NAMES[arch]} | {cells} | {wrong[most]:.0%} ({most}) |")
    return (
        "\n".join(lines)
        + "\n\nEach cell: the accuracy of the test person for whom the model did worst at that "
        "cut, and who (their `subject`); the mean above can hide the person it fails.\n"
    )


# the class colours, then black and brown: lstm and all seven baselines each get their own
CURVE_COLOURS = (*CLASS_COLOURS, (0, 0, 0), (140, 81, 10))


def curve_colour(i: int) -> tuple[int, int, int]:
    return CURVE_COLOURS[i % len(CURVE_COLOURS)]


def plot_curves(
    accuracy: dict[str, list[float]],
    path: Path,
    classes: int,
    worst: dict[str, list[float]] | None = None,
) -> None:
    """Accuracy against the share of the motion seen: networks thick, baselines thin, chance grey;
    ``worst``, a network's worst test person at each cut, dashed in the network's colour."""
    worst = worst or {}
    colour = {a: curve_colour(i)[::-1] for i, a in enumerate(accuracy)}  # RGB -> BGR

    def name(arch):
        short = NAMES[arch].removeprefix("baseline: ").replace("nearest end point", "end point")
        short = short.replace("nearest minimum-jerk", "min-jerk")  # to fit the key
        return short.removesuffix(", 0.1 s ahead")

    curves = [
        Curve(name(a), acc, colour[a], 1 if a in BASELINES else 3) for a, acc in accuracy.items()
    ] + [Curve(name(a) + ", worst person", acc, colour[a], 2, True) for a, acc in worst.items()]
    key = "thick: networks; thin: baselines"
    key += "; dashed: a network's worst test person at each cut" if worst else ""
    plot_accuracy(
        curves, path, classes, "accuracy on the test file vs share of the motion seen", key
    )
