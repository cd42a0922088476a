"""The shared workcell: start and goal areas, the casting model's slots, the robot's base and loading area."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hrc_viz.config import BoxConfig, WorkcellConfig


@dataclass(frozen=True)
class Box:
    """An axis-aligned box: ``center`` and full edge lengths ``size``, metres, world frame."""

    center: np.ndarray
    size: np.ndarray

    @classmethod
    def from_config(cls, cfg: BoxConfig) -> Box:
        return cls(np.array(cfg.center, dtype=float), np.array(cfg.size, dtype=float))

    @property
    def lower(self) -> np.ndarray:
        return self.center - 0.5 * self.size

    @property
    def upper(self) -> np.ndarray:
        return self.center + 0.5 * self.size

    def contains(self, points: np.ndarray) -> np.ndarray | bool:
        """Whether points ``(..., 3)`` lie inside (boundary included); a point with NaN is never inside."""
        p = np.asarray(points, dtype=float)
        if p.shape[-1:] != (3,):
            raise ValueError(f"points must have shape (..., 3), got {p.shape}")
        inside = np.all((p >= self.lower) & (p <= self.upper), axis=-1)
        return bool(inside) if inside.ndim == 0 else inside


@dataclass(frozen=True)
class Workcell:
    """Geometry of the cell, built from :class:`~hrc_viz.config.WorkcellConfig`.

    Slots are indexed ``0 .. m-1`` in config order; slots ``i`` and ``i +- 1``
    are adjacent.
    """

    table_height: float
    start_area: Box
    goal_area: Box
    slot_names: tuple[str, ...]
    slot_positions: np.ndarray  # (m, 3) metres
    robot_base: np.ndarray  # (4, 4) homogeneous transform world <- base
    loading_area: Box

    @classmethod
    def from_config(cls, cfg: WorkcellConfig) -> Workcell:
        yaw = cfg.robot_base.yaw
        base = np.eye(4)
        base[:3, :3] = [
            [np.cos(yaw), -np.sin(yaw), 0.0],
            [np.sin(yaw), np.cos(yaw), 0.0],
            [0.0, 0.0, 1.0],
        ]
        base[:3, 3] = cfg.robot_base.position
        return cls(
            table_height=cfg.table_height,
            start_area=Box.from_config(cfg.start_area),
            goal_area=Box.from_config(cfg.goal_area),
            slot_names=tuple(s.name for s in cfg.slots),
            slot_positions=np.array([s.position for s in cfg.slots], dtype=float),
            robot_base=base,
            loading_area=Box.from_config(cfg.loading_area),
        )

    @property
    def n_slots(self) -> int:
        return len(self.slot_names)

    def adjacent(self, i: int, j: int) -> bool:
        """Whether slots ``i`` and ``j`` are neighbours in the configured order."""
        self._check_slot(i)
        self._check_slot(j)
        return abs(i - j) == 1

    def nearest_slot(self, point: np.ndarray) -> int:
        """Index of the slot closest to ``point`` (3,)."""
        point = np.asarray(point, dtype=float)
        if point.shape != (3,) or not np.all(np.isfinite(point)):
            raise ValueError(f"point must be a finite (3,) position, got {point!r}")
        return int(np.argmin(np.linalg.norm(self.slot_positions - point, axis=1)))

    def _check_slot(self, i: int) -> None:
        if not 0 <= i < self.n_slots:
            raise ValueError(f"slot index {i} out of range 0..{self.n_slots - 1}")


def slot_order_problem(names, slots, what: str, model: bool = False) -> str:
    """Why ``what``'s classes ``names`` cannot be taken as the workcell's ``slots`` ("" where they
    can): they are the slots' own names in another order.  A class is taken as the slot of its
    index, so its class 0 would stand for the first slot while it is named after another, and
    every prediction, placement and adaptation would name the wrong slot.  ``model``: ``what``
    is a model file (the remedy is then to train it again), not a dataset file."""
    names, slots = [str(n) for n in names], [str(s) for s in slots]
    if names == slots or sorted(names) != sorted(slots):
        return ""
    return (
        f"{what} has the workcell's slots as its classes in another order ({', '.join(names)}; "
        f"the workcell's: {', '.join(slots)}), and a class is taken as the slot of its index, "
        f"so it would name the wrong slots. {'Train it again on recordings imported' if model else 'Import it again'} "
        f"with --class-names {','.join(slots)}"
    )


def slot_names_note(names, slots, what: str) -> str:
    """A note where ``what``'s classes are not named after the workcell's ``slots`` (as many of
    them, in any order: :func:`slot_order_problem` refuses another order): each is then taken as
    the slot of its index, which the note spells out ("" where they are the slots' names)."""
    names, slots = [str(n) for n in names], [str(s) for s in slots]
    if sorted(names) == sorted(slots) or len(names) != len(slots):
        return ""
    pairs = ", ".join(f"{n} -> {s}" for n, s in zip(names, slots))
    return (
        f"note: {what}'s classes are not named after the workcell's slots, so each is taken as "
        f"the slot of its index: {pairs}"
    )
