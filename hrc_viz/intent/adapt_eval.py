"""How much online adaptation gains on a new worker: accuracy on a held-out person's later reaches after k of theirs.

``python -m hrc_viz.intent adaptation --loso DIR --data DATA --out OUT``
takes the fold models of ``loso`` (``DIR/subject_S/model.pt``, each trained
without subject S: an LSTM's, or a fitted rule's, ``loso --arch end-point``,
told with its p where ``intent.rule_probabilities``) and, per subject S,
streams S's own recordings in their
order: the model adapts (``hrc_viz.intent.adapt``) on the first k reaches
and is scored on the same later reaches for every k (those after the
largest k), so the rows differ only in what the model has learnt.  ``k = 0``
is the trained model.  Writes ``adaptation.json``, ``adaptation.md`` and
``adaptation.png`` (accuracy at 40 % and 70 % of the motion against k).
Beside the accuracy, each row says in what share of those reaches the
supervisor's filter (``prediction_confidence``, ``prediction_hold_samples``)
would have told the robot a wrong slot at some point (``evaluate``'s
``told``), mean and worst person.

Several ``--loso`` folders (an LSTM's and rules', say) are each adapted in
``OUT/ARCH/`` as one is in ``OUT``, and ``OUT/adaptation.md`` and
``adaptation.png`` put them side by side (:func:`adaptation_models`).

``--compare DIR`` names another ``loso`` output (a baseline's, e.g.
``loso --arch end-point``, or another network's): its fold models are
scored, unadapted, on the same later reaches, and the table gets their row
(a baseline's with its p where ``intent.rule_probabilities``, as the cell
would run it).
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from hrc_viz.config import AdaptConfig, SupervisorConfig
from hrc_viz.data.format import FRACTIONS, Dataset, load
from hrc_viz.intent import checkpoint
from hrc_viz.intent.evaluate import classes_of, metrics, outputs_any, told
from hrc_viz.intent.streaming import BaselineStream, StreamingPredictor, open_model


def stream(predictor: StreamingPredictor, traj: np.ndarray) -> np.ndarray:
    """p(class) after every sample of one reach (from a fresh ``reset``), (n, m)."""
    predictor.reset()
    return np.array([predictor.update(c) for c in traj])


def subject_curve(
    predictor: StreamingPredictor,
    reaches: Dataset,
    ks: list[int],
    acfg: AdaptConfig,
    tell: SupervisorConfig,
) -> tuple[dict[int, list[float]], dict[int, dict]]:
    """Accuracy at 10..100 % on the reaches after ``max(ks)``, adapted on the first k, and ``told`` on them, per k."""
    last = max(ks)
    if len(reaches) <= last:
        raise ValueError(f"a subject has {len(reaches)} reaches; need more than {last}")
    trajs = reaches.trajectories()
    test = range(last, len(reaches))
    labels = reaches.labels[list(test)]
    accuracy, what_told = {}, {}
    predictor.disable_adaptation()
    if not predictor.enable_adaptation(acfg):
        raise ValueError(
            "online adaptation needs a streaming LSTM or a fitted rule, not a transformer"
        )
    learnt = 0  # each k goes on from the one before: scoring the later reaches learns nothing
    for k in sorted(ks):
        for j in range(learnt, k):
            stream(predictor, trajs[j])
            predictor.learn(int(reaches.labels[j]))
        learnt = k
        probabilities = [stream(predictor, trajs[j]) for j in test]
        if isinstance(predictor, BaselineStream):  # a rule's own class, as evaluate scores it
            classes = [predictor.baseline.predict_sequence(trajs[j]) for j in test]
        else:
            classes = classes_of(probabilities)
        accuracy[k] = metrics(classes, labels)["accuracy_at"]
        what_told[k] = told(
            probabilities, labels, tell.prediction_confidence, tell.prediction_hold_samples
        )
    predictor.disable_adaptation()
    return accuracy, what_told


def compared_curve(
    model_path: Path,
    reaches: Dataset,
    last: int,
    tell: SupervisorConfig,
    rule_probabilities: bool = False,
) -> tuple[list[float], dict]:
    """Accuracy at 10..100 % and ``told`` of the (unadapted) model at ``model_path`` on the
    reaches after ``last`` (a baseline with its p where ``rule_probabilities``, else always sure)."""
    model, ckpt = checkpoint.load_evaluable(model_path)
    test = reaches.subset(np.arange(last, len(reaches)))
    probabilities, classes = outputs_any(model, ckpt, test, rule_probabilities=rule_probabilities)
    return (
        metrics(classes, test.labels)["accuracy_at"],
        told(probabilities, test.labels, tell.prediction_confidence, tell.prediction_hold_samples),
    )


def _compare_name(compare_dir: Path) -> str:
    summary = compare_dir / "loso.json"
    arch = json.loads(summary.read_text()).get("arch") if summary.is_file() else None
    return arch or compare_dir.name


def _wrong(per_subject: dict) -> tuple[float, float]:
    """Mean and worst share of reaches told a wrong slot, over the subjects' ``told``."""
    wrong = [t["wrong"] for t in per_subject.values()]
    return round(float(np.mean(wrong)), 4), round(float(np.max(wrong)), 4)


def adaptation_curve(
    loso_dir: Path,
    data_dir: Path,
    out_dir: Path,
    ks,
    acfg: AdaptConfig,
    tell: SupervisorConfig,
    compare_dir=None,
    rule_probabilities: bool = False,
) -> dict:
    from hrc_viz.intent.report import recordings_file

    path = recordings_file(data_dir)
    recordings = load(path)
    if recordings.subject is None:
        raise ValueError(f"{path} names no subjects")
    folds = sorted(Path(loso_dir).glob("subject_*/model.pt"))
    if not folds:
        raise ValueError(
            f"{loso_dir}: no subject_*/model.pt (run python -m hrc_viz.intent loso first)"
        )
    ks = sorted(set(int(k) for k in ks))
    if compare_dir is not None:
        compare_dir = Path(compare_dir)
        missing = [
            p.parent.name for p in folds if not (compare_dir / p.parent.name / "model.pt").is_file()
        ]
        if missing:
            raise ValueError(
                f"--compare {compare_dir}: no {missing[0]}/model.pt (run its loso first)"
            )
    per_subject, told_per_subject, compared, compared_told = {}, {}, {}, {}
    for path in folds:
        s = int(path.parent.name.split("_")[1])
        reaches = recordings.subset(np.flatnonzero(recordings.subject == s))
        predictor = open_model(path, recordings.n_classes, probabilities=rule_probabilities)
        per_subject[s], told_per_subject[s] = subject_curve(predictor, reaches, ks, acfg, tell)
        if compare_dir is not None:
            compared[s], compared_told[s] = compared_curve(
                compare_dir / path.parent.name / "model.pt", reaches, max(ks), tell,
                rule_probabilities,
            )  # fmt: skip
        print(
            f"subject {s}: "
            + "  ".join(f"k={k}: {per_subject[s][k][3]:.2f}" for k in ks)
            + " at 40 %"
        )
    mean = {
        k: np.mean([per_subject[s][k] for s in per_subject], axis=0).round(4).tolist() for k in ks
    }
    worst = {
        k: np.min([per_subject[s][k] for s in per_subject], axis=0).round(4).tolist() for k in ks
    }
    wrong = {k: _wrong({s: t[k] for s, t in told_per_subject.items()}) for k in ks}
    result = {
        "ks": ks,
        "fractions": FRACTIONS.tolist(),
        "accuracy_at_mean": mean,
        "accuracy_at_min": worst,
        "per_subject": per_subject,
        "told": {
            "confidence": tell.prediction_confidence,
            "hold_samples": tell.prediction_hold_samples,
        },
        "told_wrong_mean": {k: wrong[k][0] for k in ks},
        "told_wrong_max": {k: wrong[k][1] for k in ks},
        "told_per_subject": told_per_subject,
        "test_reaches_per_subject": {
            s: int(np.sum(recordings.subject == s)) - max(ks) for s in per_subject
        },
        "adapt": {
            "steps": acfg.steps,
            "lr": acfg.lr,
            "l2": acfg.l2,
            "rule_prior": acfg.rule_prior,
            "prior_end_points": acfg.prior_end_points,
        },
        "rule_probabilities": bool(rule_probabilities),
        "loso": str(loso_dir),
        "name": _compare_name(Path(loso_dir)),
    }
    if compare_dir is not None:
        result["compare"] = {
            "loso": str(compare_dir),
            "name": _compare_name(compare_dir),
            "accuracy_at_mean": np.mean(list(compared.values()), axis=0).round(4).tolist(),
            "accuracy_at_min": np.min(list(compared.values()), axis=0).round(4).tolist(),
            "per_subject": compared,
            **dict(zip(("told_wrong_mean", "told_wrong_max"), _wrong(compared_told))),
            "told_per_subject": compared_told,
        }
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "adaptation.json").write_text(json.dumps(result, indent=1) + "\n")
    header = (
        "| reaches adapted on (k) | "
        + " | ".join(f"{int(f * 100)} %" for f in FRACTIONS)
        + " | robot told a wrong slot |"
    )
    lines = [header, "|" + "---|" * (len(FRACTIONS) + 2)]
    pct = lambda mean_, worst_: f"{mean_:.0%} / {worst_:.0%}"  # noqa: E731
    for k in ks:
        lines.append(f"| {k} (mean / worst) | " + " | ".join(
            f"{a:.2f} / {w:.2f}" for a, w in zip(mean[k], worst[k]))
            + f" | {pct(result['told_wrong_mean'][k], result['told_wrong_max'][k])} |")  # fmt: skip
    if compare_dir is not None:
        c = result["compare"]
        lines.append(f"| {c['name']}, same reaches, not adapted (mean / worst) | " + " | ".join(
            f"{a:.2f} / {w:.2f}" for a, w in zip(c["accuracy_at_mean"], c["accuracy_at_min"]))
            + f" | {pct(c['told_wrong_mean'], c['told_wrong_max'])} |")  # fmt: skip
    lines.append(
        "\n*Robot told a wrong slot*: the share of a person's scored reaches in which the "
        f"supervisor's filter (p >= {tell.prediction_confidence}, held "
        f"{tell.prediction_hold_samples} samples) would have "
        "named a wrong slot at some point; mean and worst person."
    )
    table = "\n".join(lines)
    (out_dir / "adaptation.md").write_text(table + "\n")
    _plot(ks, mean, worst, out_dir / "adaptation.png")
    return result


def _plot(ks, mean, worst, path: Path) -> None:
    """Accuracy at 40 % and 70 % of the motion against k: mean (solid) and worst subject (thin)."""
    w, h, pad = 560, 360, 50
    img = np.full((h, w, 3), 255, np.uint8)
    x = lambda k: int(pad + (w - 2 * pad) * k / max(ks[-1], 1))  # noqa: E731
    y = lambda a: int(h - pad - (h - 2 * pad) * a)  # noqa: E731
    for a in np.linspace(0, 1, 6):
        cv2.line(img, (pad, y(a)), (w - pad, y(a)), (225, 225, 225), 1)
        cv2.putText(img, f"{a:.1f}", (8, y(a) + 4), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 80), 1)
    for k in ks:
        cv2.putText(
            img, str(k), (x(k) - 5, h - pad + 18), cv2.FONT_HERSHEY_SIMPLEX, 0.4, (80, 80, 80), 1
        )
    for i, colour, name in ((3, (200, 90, 30), "40 %"), (6, (40, 140, 40), "70 %")):
        for curve, thick in ((mean, 2), (worst, 1)):
            pts = [(x(k), y(curve[k][i])) for k in ks]
            for p, q in zip(pts, pts[1:]):
                cv2.line(img, p, q, colour, thick, cv2.LINE_AA)
            for p in pts:
                cv2.circle(img, p, 3, colour, -1)
        cv2.putText(img, f"at {name} of the motion", (w - pad - 150, y(mean[ks[-1]][i]) - 8),
                    cv2.FONT_HERSHEY_SIMPLEX, 0.42, colour, 1, cv2.LINE_AA)  # fmt: skip
    cv2.putText(img, "accuracy on a new worker's later reaches vs reaches adapted on (k)",
                (pad, 25), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (0, 0, 0), 1, cv2.LINE_AA)  # fmt: skip
    cv2.putText(img, "thick: mean of subjects; thin: worst subject", (pad, 42),
                cv2.FONT_HERSHEY_SIMPLEX, 0.38, (90, 90, 90), 1, cv2.LINE_AA)  # fmt: skip
    cv2.imwrite(str(path), img)


# several models side by side (``adaptation --loso DIR DIR ...``)
COLOURS = [(0, 0, 0), (200, 90, 30), (40, 140, 40), (30, 30, 200), (160, 60, 160),
           (0, 150, 200), (120, 120, 120), (90, 60, 20)]  # fmt: skip


def adaptation_models(
    loso_dirs: list[Path],
    data_dir: Path,
    out_dir: Path,
    ks,
    acfg: AdaptConfig,
    tell: SupervisorConfig,
    compare_dir=None,
    rule_probabilities: bool = False,
) -> dict:
    """:func:`adaptation_curve` for each of several ``loso`` outputs (an LSTM's, rules'), each
    in ``out_dir/NAME/`` (NAME its arch, or its folder's name where two share one), and
    ``out_dir/adaptation.md``, a row per model and k (mean accuracy at 40 / 50 / 70 / 100 %, the
    share of reaches told a wrong slot), and ``adaptation.png``, accuracy at 70 % against k, a
    line per model.  Returns each model's result by name."""
    names = [_compare_name(Path(d)) for d in loso_dirs]
    names = [Path(d).name if names.count(n) > 1 else n for n, d in zip(names, loso_dirs)]
    twice = next((n for n in names if names.count(n) > 1), None)
    if twice is not None:
        raise ValueError(f"--loso: two folders named {twice}: name each model's folder apart")
    if len(names) > len(COLOURS):
        raise ValueError(f"--loso: at most {len(COLOURS)} models side by side, got {len(names)}")
    out_dir = Path(out_dir)
    results = {}
    for name, d in zip(names, loso_dirs):
        print(f"{name} ({d}):")
        results[name] = adaptation_curve(
            Path(d), data_dir, out_dir / name, ks, acfg, tell, compare_dir, rule_probabilities
        )
    ks = results[names[0]]["ks"]
    cut = [int(np.argmin(np.abs(FRACTIONS - f))) for f in (0.4, 0.5, 0.7, 1.0)]
    lines = [
        "| model | reaches adapted on (k) | 40 % | 50 % | 70 % | 100 % | robot told a wrong slot |",
        "|---|---|---|---|---|---|---|",
    ]
    for name, r in results.items():
        for k in ks:
            acc = r["accuracy_at_mean"][k]
            lines.append(
                f"| {name} | {k} | " + " | ".join(f"{acc[i]:.2f}" for i in cut)
                + f" | {r['told_wrong_mean'][k]:.0%} / {r['told_wrong_max'][k]:.0%} |"
            )  # fmt: skip
    c = results[names[0]].get("compare")
    if c is not None:
        lines.append(
            f"| {c['name']}, not adapted | | "
            + " | ".join(f"{c['accuracy_at_mean'][i]:.2f}" for i in cut)
            + f" | {c['told_wrong_mean']:.0%} / {c['told_wrong_max']:.0%} |"
        )
    lines.append(
        "\nMean accuracy over the people on each person's reaches after the largest k; "
        "*robot told a wrong slot*: mean / worst person (each model's own table in its folder)."
    )
    (out_dir / "adaptation.md").write_text("\n".join(lines) + "\n")
    _plot_models(
        ks, {n: r["accuracy_at_mean"] for n, r in results.items()}, out_dir / "adaptation.png"
    )
    return results


def _plot_models(ks, means: dict, path: Path, at: float = 0.7) -> None:
    """Mean accuracy at ``at`` of the motion against k, a line per model (the first thick)."""
    i = int(np.argmin(np.abs(FRACTIONS - at)))
    w, h, pad, right = 720, 400, 50, 200
    img = np.full((h, w, 3), 255, np.uint8)
    x = lambda k: int(pad + (w - pad - right) * k / max(ks[-1], 1))  # noqa: E731
    y = lambda a: int(h - pad - (h - 2 * pad) * a)  # noqa: E731
    font = cv2.FONT_HERSHEY_SIMPLEX
    for a in np.linspace(0, 1, 6):
        cv2.line(img, (pad, y(a)), (w - right, y(a)), (225, 225, 225), 1)
        cv2.putText(img, f"{a:.1f}", (12, y(a) + 4), font, 0.4, (80, 80, 80), 1)
    for k in ks:
        cv2.putText(img, str(k), (x(k) - 5, h - pad + 18), font, 0.4, (80, 80, 80), 1)
    cv2.putText(img, "reaches adapted on (k)", (x(ks[-1] / 2) - 70, h - 12), font, 0.42,
                (60, 60, 60), 1, cv2.LINE_AA)  # fmt: skip
    for j, (name, mean) in enumerate(means.items()):
        colour, thick = COLOURS[j], 3 if j == 0 else 2
        pts = [(x(k), y(mean[k][i])) for k in ks]
        for p, q in zip(pts, pts[1:]):
            cv2.line(img, p, q, colour, thick, cv2.LINE_AA)
        for p in pts:
            cv2.circle(img, p, 4, colour, -1, cv2.LINE_AA)
        ly = pad + 14 + 22 * j
        cv2.line(
            img, (w - right + 15, ly - 4), (w - right + 40, ly - 4), colour, thick, cv2.LINE_AA
        )
        cv2.putText(img, name[:22], (w - right + 46, ly), font, 0.42, colour, 1, cv2.LINE_AA)
    cv2.putText(img, f"accuracy at {at:.0%} of the motion on each person's later reaches",
                (pad, 22), font, 0.45, (0, 0, 0), 1, cv2.LINE_AA)  # fmt: skip
    cv2.putText(img, "mean of the people held out, against the reaches adapted on", (pad, 40),
                font, 0.38, (90, 90, 90), 1, cv2.LINE_AA)  # fmt: skip
    cv2.imwrite(str(path), img)
