"""``train --watch FILE``: what training does to people it does not see, epoch by epoch.

Early stopping chooses the epoch on the validation reaches, which are the
training people's own where TRAIN names fewer than three people.  A watched
file (a new person's recordings) is scored after every epoch as well, and
never used to choose: the summary and the plot put the two side by side, so
a user sees whether the epochs that help the trained people hurt a new one
(README, *Watching a new person while training*).
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hrc_viz.data.format import FRACTIONS

CUTS = (0.4, 0.7, 1.0)  # the shares of the motion the summary reports
PLOT_CUTS = ((0.4, (200, 120, 40)), (0.7, (40, 40, 200)))  # and the plot, with BGR colours


def _at(entry: dict, key: str, cut: float) -> float:
    return entry[key][int(np.argmin(np.abs(FRACTIONS - cut)))]


def summary(info: dict, path) -> str:
    """Lines for the terminal: the watched file at the kept epoch, at epoch 0 where there is one,
    and at the epoch with the lowest loss on it."""
    log = info["log"]
    kept = next(e for e in log if e["epoch"] == info["best_epoch"])
    lowest = min(log, key=lambda e: e["watch_loss"])
    cuts = " / ".join(f"{int(round(c * 100))}" for c in CUTS)

    def row(e: dict) -> str:
        return " / ".join(f"{_at(e, 'watch_accuracy_at', c):.2f}" for c in CUTS)

    lines = [
        f"watched {path} ({info['watched']['trajectories']} trajectories; never used to choose "
        f"the epoch): accuracy at {cuts} %",
        f"  kept epoch {kept['epoch']}: {row(kept)} (validation: "
        + " / ".join(f"{_at(kept, 'val_accuracy_at', c):.2f}" for c in CUTS)
        + ")",
    ]
    prior = log[0]["epoch"] == 0 and kept["epoch"] != 0
    if prior:
        also = "; also the lowest loss on it" if lowest["epoch"] == 0 else ""
        lines.append(f"  epoch 0 (the prior alone{also}): {row(log[0])}")
    if lowest["epoch"] != kept["epoch"] and not (prior and lowest["epoch"] == 0):
        lines.append(f"  epoch {lowest['epoch']}, the lowest loss on it: {row(lowest)}")
    return "\n".join(lines)


def plot(info: dict, path: Path, watched_name: str) -> None:
    """Accuracy at 40 % and 70 % of the motion against the epoch: the watched file solid, the
    validation reaches dashed, the kept epoch a grey line."""
    log = info["log"]
    epochs = [e["epoch"] for e in log]
    w, h, left, right, top, bottom = 760, 420, 55, 230, 50, 45
    img = np.full((h, w, 3), 255, np.uint8)
    span = max(1, epochs[-1] - epochs[0])
    x = lambda ep: int(round(left + (ep - epochs[0]) / span * (w - left - right)))  # noqa: E731
    y = lambda a: int(round(h - bottom - a * (h - top - bottom)))  # noqa: E731
    font, grey = cv2.FONT_HERSHEY_SIMPLEX, (80, 80, 80)
    for a in np.linspace(0, 1, 6):
        cv2.line(img, (left, y(a)), (w - right, y(a)), (225, 225, 225), 1)
        cv2.putText(img, f"{a:.1f}", (left - 35, y(a) + 4), font, 0.4, grey, 1)
    for ep in range(epochs[0], epochs[-1] + 1, -(-span // 8)):  # at most 9 ticks, evenly spaced
        cv2.putText(img, f"{int(ep)}", (x(ep) - 6, h - bottom + 18), font, 0.4, grey, 1,
                    cv2.LINE_AA)  # fmt: skip
    cv2.putText(img, "epoch", (w - right - 40, h - 8), font, 0.4, grey, 1, cv2.LINE_AA)
    kx = x(info["best_epoch"])
    cv2.line(img, (kx, top), (kx, h - bottom), (160, 160, 160), 1)
    tx = kx + 4 if kx < w - right - 40 else kx - 32  # the label inside the plot
    cv2.putText(img, "kept", (tx, top + 12), font, 0.38, grey, 1, cv2.LINE_AA)
    legend = 0
    for cut, colour in PLOT_CUTS:
        for key, dashed, name in (
            ("watch_accuracy_at", False, watched_name),
            ("val_accuracy_at", True, "validation"),
        ):
            points = [(x(e["epoch"]), y(_at(e, key, cut))) for e in log]
            for p, q in zip(points, points[1:]):
                if not dashed:
                    cv2.line(img, p, q, colour, 2, cv2.LINE_AA)
                    continue
                for t in np.arange(0.0, 1.0, 0.5):  # two dashes per segment
                    a = np.add(p, np.subtract(q, p) * t).astype(int)
                    b = np.add(p, np.subtract(q, p) * (t + 0.3)).astype(int)
                    cv2.line(img, tuple(map(int, a)), tuple(map(int, b)), colour, 1, cv2.LINE_AA)
            for p in points:
                cv2.circle(img, p, 1 if dashed else 3, colour, -1)
            ly = top + 10 + 22 * legend
            legend += 1
            lx = w - right + 15
            if dashed:
                for xa in range(lx, lx + 30, 10):
                    cv2.line(img, (xa, ly), (xa + 5, ly), colour, 1)
            else:
                cv2.line(img, (lx, ly), (lx + 30, ly), colour, 2, cv2.LINE_AA)
            label = f"{int(round(cut * 100))} %: {name}"
            cv2.putText(img, label[:24], (lx + 37, ly + 4), font, 0.4, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "accuracy at 40 % and 70 % of the motion, epoch by epoch", (left, 22), font,
                0.5, (0, 0, 0), 1, cv2.LINE_AA)  # fmt: skip
    cv2.putText(img, "solid: the watched file (not used to stop); dashed: validation", (left, 38),
                font, 0.38, (90, 90, 90), 1, cv2.LINE_AA)  # fmt: skip
    ok, buf = cv2.imencode(".png", img)
    path.write_bytes(buf.tobytes())
