"""The intention models shipped in the repository's ``models/`` folder: their names and files, in one place."""

from __future__ import annotations

from pathlib import Path

MODELS_DIR = Path(__file__).resolve().parents[2] / "models"
SHIPPED = ("lstm", "transformer", "pf")  # the networks trained on split 1, as models/NAME.pt


def model_file(name: str, models_dir: Path = MODELS_DIR) -> Path:
    """Where the shipped model ``name`` lives under ``models_dir``."""
    if name not in SHIPPED:
        raise ValueError(f"unknown shipped model {name!r}; choose from {', '.join(SHIPPED)}")
    return Path(models_dir) / f"{name}.pt"


def shipped_models(models_dir: Path = MODELS_DIR) -> dict[str, Path]:
    """The shipped models present under ``models_dir``: name -> file, in the order of ``SHIPPED``."""
    files = {name: model_file(name, models_dir) for name in SHIPPED}
    return {name: path for name, path in files.items() if path.is_file()}
