"""Checkpoints: a plain dict carrying everything needed to rebuild the model from the file alone."""

from __future__ import annotations

from pathlib import Path

import torch

from hrc_viz.intent import baselines
from hrc_viz.intent.inputs import Normalizer
from hrc_viz.intent.models import ModelConfig, build_model

FORMAT = "hrc_viz.intent/1"


class CheckpointError(ValueError):
    """A model file that cannot be used; the message says why."""


def save(
    path: str | Path,
    model: torch.nn.Module,
    cfg: ModelConfig,
    normalizer: Normalizer,
    class_names: list[str],
    rate_hz: float,
    train_info: dict,
) -> None:
    """Write ``{format, model_config, normalizer, class_names, rate_hz, train, state_dict}``."""
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    torch.save(
        {
            "format": FORMAT,
            "model_config": cfg.as_dict(),
            "normalizer": normalizer.as_dict(),
            "class_names": [str(c) for c in class_names],
            "rate_hz": float(rate_hz),
            "train": train_info,
            "state_dict": {k: v.detach().clone() for k, v in model.state_dict().items()},
        },
        path,
    )


def read(path: str | Path) -> dict:
    """The checkpoint dict of ``path`` (a network's or a baseline's), or a clear error."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"model file not found: {path}")
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # torch raises many kinds for a foreign or corrupt file
        raise CheckpointError(
            f"{path}: not a readable hrc_viz model checkpoint ({type(exc).__name__}: {exc})"
        ) from None
    if not isinstance(ckpt, dict) or ckpt.get("format") not in (FORMAT, baselines.FORMAT):
        found = ckpt.get("format") if isinstance(ckpt, dict) else type(ckpt).__name__
        raise CheckpointError(
            f"{path}: not an hrc_viz model checkpoint (format {found!r}, expected {FORMAT!r})"
        )
    return ckpt


def load_evaluable(path: str | Path):
    """A network (as :func:`load`) or a fitted baseline, with its checkpoint dict: what ``evaluate`` takes."""
    ckpt = read(path)
    if ckpt["format"] == baselines.FORMAT:
        return baselines.from_dict(ckpt), ckpt
    return load(path)


def _an(word: str) -> str:
    """``word`` after its indefinite article: an end-point, a heading."""
    return f"{'an' if word[:1] in 'aeiou' else 'a'} {word}"


def load(path: str | Path, arch: str | None = None) -> tuple[torch.nn.Module, dict]:
    """Rebuild the network of a checkpoint (eval mode) and return it with the checkpoint dict."""
    path = Path(path)
    ckpt = read(path)
    if ckpt["format"] == baselines.FORMAT:
        raise CheckpointError(
            f"{path}: {_an(str(ckpt.get('kind')))} baseline, not a network: "
            "checkpoint.load_evaluable reads it for evaluate, and "
            "hrc_viz.intent.streaming.open_model streams it in the app and the benchmark"
        )
    try:
        cfg = ModelConfig.from_dict(ckpt["model_config"])
    except (KeyError, TypeError, ValueError) as exc:
        raise CheckpointError(f"{path}: bad model_config: {exc}") from None
    if arch is not None and cfg.arch != arch:
        raise CheckpointError(f"{path}: holds a {cfg.arch!r} model, expected {arch!r}")
    model = build_model(cfg)
    try:
        model.load_state_dict(ckpt["state_dict"], strict=True)
    except RuntimeError as exc:
        first = str(exc).splitlines()[0:3]
        raise CheckpointError(
            f"{path}: weights do not fit a {cfg.arch!r} model of this config: {' '.join(first)}"
        ) from None
    model.eval()
    ckpt["model_config"] = cfg
    ckpt["normalizer"] = Normalizer.from_dict(ckpt["normalizer"])
    return model, ckpt
