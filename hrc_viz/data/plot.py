"""xy-plane plots of trajectories as PNG (drawn with OpenCV): by class like the paper's Figure 4, or per sample.

Colours are RGB tuples.  The plot keeps metres equal on both axes, draws a
0.1 m grid with tick labels, the slot positions as rings, and a legend.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from hrc_viz.data.format import Dataset

# Slot colours (RGB), distinguishable in print and for most colour-blind readers (Okabe-Ito).
CLASS_COLOURS = [
    (0, 114, 178),
    (230, 159, 0),
    (0, 158, 115),
    (204, 121, 167),
    (86, 180, 233),
    (213, 94, 0),
    (240, 228, 66),
]
GREEN, RED = (0, 158, 115), (213, 94, 0)

_W, _H, _MARGIN = 900, 800, 70


def class_colour(k: int) -> tuple[int, int, int]:
    return CLASS_COLOURS[k % len(CLASS_COLOURS)]


def plot_xy(
    trajectories: list[np.ndarray],
    colours: list[tuple[int, int, int] | np.ndarray],
    path: str | Path,
    title: str,
    legend: list[tuple[str, tuple[int, int, int]]],
    slots: np.ndarray | None = None,
) -> None:
    """Draw trajectories ``(n_j, 3)`` (x, y used; NaN samples leave gaps) and write a PNG.

    ``colours[j]`` is one RGB colour for trajectory ``j``, or an ``(n_j, 3)``
    array colouring each segment by its end sample.
    """
    points = [t[:, :2] for t in trajectories] + ([slots[:, :2]] if slots is not None else [])
    finite = np.concatenate([p[np.all(np.isfinite(p), axis=1)] for p in points])
    lo, hi = finite.min(axis=0) - 0.03, finite.max(axis=0) + 0.03
    scale = min((_W - 2 * _MARGIN) / (hi[0] - lo[0]), (_H - 2 * _MARGIN) / (hi[1] - lo[1]))

    def px(xy: np.ndarray) -> np.ndarray:
        u = _MARGIN + (xy[..., 0] - lo[0]) * scale
        v = _H - _MARGIN - (xy[..., 1] - lo[1]) * scale
        return np.stack([u, v], axis=-1)

    img = np.full((_H, _W, 3), 255, np.uint8)
    _grid(img, lo, hi, px)
    for traj, colour in zip(trajectories, colours):
        uv = px(traj[:, :2])
        per_sample = np.ndim(colour) == 2
        for i in range(1, len(traj)):
            if not (np.all(np.isfinite(uv[i - 1])) and np.all(np.isfinite(uv[i]))):
                continue
            c = tuple(int(v) for v in (colour[i] if per_sample else colour))
            a, b = tuple(np.round(uv[i - 1]).astype(int)), tuple(np.round(uv[i]).astype(int))
            cv2.line(img, a, b, c[::-1], 1, cv2.LINE_AA)
    if slots is not None:
        for k, p in enumerate(px(slots[:, :2])):
            centre = tuple(np.round(p).astype(int))
            cv2.circle(img, centre, 9, (40, 40, 40), 2, cv2.LINE_AA)
            cv2.putText(
                img,
                str(k + 1),
                (centre[0] + 11, centre[1] - 8),
                cv2.FONT_HERSHEY_SIMPLEX,
                0.5,
                (40, 40, 40),
                1,
                cv2.LINE_AA,
            )
    cv2.putText(img, title, (_MARGIN, 40), cv2.FONT_HERSHEY_SIMPLEX, 0.7, (0, 0, 0), 2, cv2.LINE_AA)
    for i, (name, colour) in enumerate(legend):
        y = _MARGIN + 10 + 24 * i
        cv2.line(img, (_W - 190, y), (_W - 160, y), tuple(colour)[::-1], 3, cv2.LINE_AA)
        cv2.putText(
            img, name, (_W - 150, y + 5), cv2.FONT_HERSHEY_SIMPLEX, 0.5, (0, 0, 0), 1, cv2.LINE_AA
        )
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    ok, buf = cv2.imencode(".png", img)
    if not ok:
        raise RuntimeError(f"could not encode {path} as PNG")
    Path(path).write_bytes(buf.tobytes())


def _grid(img: np.ndarray, lo: np.ndarray, hi: np.ndarray, px) -> None:
    font = cv2.FONT_HERSHEY_SIMPLEX
    for axis in (0, 1):
        for value in np.arange(np.ceil(lo[axis] * 10) / 10, hi[axis] + 1e-9, 0.1):
            a = np.array([value, lo[1]]) if axis == 0 else np.array([lo[0], value])
            b = np.array([value, hi[1]]) if axis == 0 else np.array([hi[0], value])
            pa, pb = (tuple(np.round(px(p)).astype(int)) for p in (a, b))
            cv2.line(img, pa, pb, (225, 225, 225), 1)
            label = f"{value:.1f}"
            where = (pa[0] - 14, _H - _MARGIN + 20) if axis == 0 else (_MARGIN - 45, pa[1] + 5)
            cv2.putText(img, label, where, font, 0.45, (90, 90, 90), 1, cv2.LINE_AA)
    cv2.putText(img, "x [m]", (_W // 2, _H - 20), font, 0.55, (0, 0, 0), 1, cv2.LINE_AA)
    cv2.putText(img, "y [m]", (8, _MARGIN - 15), font, 0.55, (0, 0, 0), 1, cv2.LINE_AA)


def plot_by_class(
    ds: Dataset, path: str | Path, title: str, slots: np.ndarray | None = None
) -> None:
    """Figure 4 style: every trajectory in its class colour."""
    legend = [(str(name), class_colour(k)) for k, name in enumerate(ds.class_names)]
    plot_xy(
        ds.trajectories(), [class_colour(int(k)) for k in ds.labels], path, title, legend, slots
    )


def lighter(colour: tuple[int, int, int], share: float = 0.65) -> tuple[int, int, int]:
    """``colour`` blended ``share`` of the way to white."""
    return tuple(int(round(c + (255 - c) * share)) for c in colour)


def plot_augmented(
    ds: Dataset, path: str | Path, title: str, slots: np.ndarray | None = None
) -> None:
    """A grown set by class: the copies light, drawn first, the originals over them in full colour."""
    if ds.augmented is None:
        raise ValueError("the dataset holds no augmented copies to draw")
    order = np.concatenate([np.flatnonzero(ds.augmented), np.flatnonzero(~ds.augmented)])
    colours = [
        lighter(class_colour(int(ds.labels[j])))
        if ds.augmented[j]
        else class_colour(int(ds.labels[j]))
        for j in order
    ]
    legend = [(str(name), class_colour(k)) for k, name in enumerate(ds.class_names)]
    legend.append(("copies (light)", lighter((0, 0, 0))))
    plot_xy([ds.trajectory(int(j)) for j in order], colours, path, title, legend, slots)
