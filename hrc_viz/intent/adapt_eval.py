"""How much online adaptation gains on a new worker: accuracy on a held-out person's later reaches after k of theirs.

``python -m hrc_viz.intent adaptation --loso DIR --data DATA --out OUT``
takes the fold models of ``loso`` (``DIR/subject_S/model.pt``, each trained
without subject S) and, per subject S, streams S's own recordings in their
order: the model adapts (``hrc_viz.intent.adapt``) on the first k reaches
and is scored on the same later reaches for every k (those after the
largest k), so the rows differ only in what the model has learnt.  ``k = 0``
is the trained model.  Writes ``adaptation.json``, ``adaptation.md`` and
``adaptation.png`` (accuracy at 40 % and 70 % of the motion against k).

``--compare DIR`` names another ``loso`` output (a baseline's, e.g.
``loso --arch end-point``, or another network's): its fold models are
scored, unadapted, on the same later reaches, and the table gets their row.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from hrc_viz.config import AdaptConfig
from hrc_viz.data.format import FRACTIONS, Dataset, load
from hrc_viz.intent import checkpoint
from hrc_viz.intent.evaluate import metrics, predict_any
from hrc_viz.intent.streaming import StreamingPredictor


def stream(predictor: StreamingPredictor, traj: np.ndarray) -> np.ndarray:
    """Predicted class after every sample of one reach (from a fresh ``reset``)."""
    predictor.reset()
    return np.array([int(np.argmax(predictor.update(c))) for c in traj])


def subject_curve(
    predictor: StreamingPredictor, reaches: Dataset, ks: list[int], acfg: AdaptConfig
) -> dict[int, list[float]]:
    """Accuracy at 10..100 % on the reaches after ``max(ks)``, adapted on the first k, for each k."""
    last = max(ks)
    if len(reaches) <= last:
        raise ValueError(f"a subject has {len(reaches)} reaches; need more than {last}")
    trajs = reaches.trajectories()
    test = range(last, len(reaches))
    out = {}
    for k in ks:
        predictor.disable_adaptation()
        if not predictor.enable_adaptation(acfg):
            raise ValueError("online adaptation needs a streaming LSTM model")
        for j in range(k):
            stream(predictor, trajs[j])
            predictor.learn(int(reaches.labels[j]))
        predictions = [stream(predictor, trajs[j]) for j in test]
        out[k] = metrics(predictions, reaches.labels[list(test)])["accuracy_at"]
    predictor.disable_adaptation()
    return out


def compared_curve(model_path: Path, reaches: Dataset, last: int) -> list[float]:
    """Accuracy at 10..100 % of the (unadapted) model at ``model_path`` on the reaches after ``last``."""
    model, ckpt = checkpoint.load_evaluable(model_path)
    test = reaches.subset(np.arange(last, len(reaches)))
    return metrics(predict_any(model, ckpt, test), test.labels)["accuracy_at"]


def _compare_name(compare_dir: Path) -> str:
    summary = compare_dir / "loso.json"
    arch = json.loads(summary.read_text()).get("arch") if summary.is_file() else None
    return arch or compare_dir.name


def adaptation_curve(
    loso_dir: Path, data_dir: Path, out_dir: Path, ks, acfg: AdaptConfig, compare_dir=None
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
    per_subject, compared = {}, {}
    for path in folds:
        s = int(path.parent.name.split("_")[1])
        reaches = recordings.subset(np.flatnonzero(recordings.subject == s))
        predictor = StreamingPredictor.from_checkpoint(path, recordings.n_classes)
        per_subject[s] = subject_curve(predictor, reaches, ks, acfg)
        if compare_dir is not None:
            compared[s] = compared_curve(
                compare_dir / path.parent.name / "model.pt", reaches, max(ks)
            )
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
    result = {
        "ks": ks,
        "fractions": FRACTIONS.tolist(),
        "accuracy_at_mean": mean,
        "accuracy_at_min": worst,
        "per_subject": per_subject,
        "test_reaches_per_subject": {
            s: int(np.sum(recordings.subject == s)) - max(ks) for s in per_subject
        },
        "adapt": {"steps": acfg.steps, "lr": acfg.lr, "l2": acfg.l2},
        "loso": str(loso_dir),
    }
    if compare_dir is not None:
        result["compare"] = {
            "loso": str(compare_dir),
            "name": _compare_name(compare_dir),
            "accuracy_at_mean": np.mean(list(compared.values()), axis=0).round(4).tolist(),
            "accuracy_at_min": np.min(list(compared.values()), axis=0).round(4).tolist(),
            "per_subject": compared,
        }
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    (out_dir / "adaptation.json").write_text(json.dumps(result, indent=1) + "\n")
    header = (
        "| reaches adapted on (k) | " + " | ".join(f"{int(f * 100)} %" for f in FRACTIONS) + " |"
    )
    lines = [header, "|" + "---|" * (len(FRACTIONS) + 1)]
    for k in ks:
        lines.append(f"| {k} (mean / worst) | " + " | ".join(
            f"{a:.2f} / {w:.2f}" for a, w in zip(mean[k], worst[k])) + " |")  # fmt: skip
    if compare_dir is not None:
        c = result["compare"]
        lines.append(f"| {c['name']}, same reaches, not adapted (mean / worst) | " + " | ".join(
            f"{a:.2f} / {w:.2f}" for a, w in zip(c["accuracy_at_mean"], c["accuracy_at_min"])) + " |")  # fmt: skip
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
