"""The intention models shipped in the repository's ``models/`` folder: their names and files, in one place."""

from __future__ import annotations

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
SHIPPED = ("lstm", "transformer", "pf")  # the networks trained on split 1, as models/NAME.pt
# Today's default config trained on six people of the diverse population, for people the split-1
# models never saw (models/README.md says how it was made and what it does on two others).
FOR_NEW_PEOPLE = ("lstm-people",)
ALL = (*SHIPPED, *FOR_NEW_PEOPLE)


def model_file(name: str, models_dir: Path = MODELS_DIR) -> Path:
    """Where the shipped model ``name`` lives under ``models_dir``."""
    if name not in ALL:
        raise ValueError(f"unknown shipped model {name!r}; choose from {', '.join(ALL)}")
    return Path(models_dir) / f"{name}.pt"


def shipped_models(models_dir: Path = MODELS_DIR) -> dict[str, Path]:
    """The shipped models present under ``models_dir``: name -> file, in the order of ``ALL``."""
    files = {name: model_file(name, models_dir) for name in ALL}
    return {name: path for name, path in files.items() if path.is_file()}
