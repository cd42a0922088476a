"""What the networks see: missing samples filled causally, then a stored normalisation.

NaN policy (training, evaluation and streaming alike): a missing sample
repeats the last valid one (forward fill: causal, so streaming can do the
same); missing samples before the first valid one are dropped, and until a
first valid sample arrives the prediction is uniform.

Normalisation, ``mode``:

* ``world``: ``(c - mean) / std`` per axis, with the training set's mean and
  std.  The slot positions are fixed in the world, so absolute position is
  what separates slots late in a reach.
* ``start``: ``(c - c_first) / std``: displacement from where the reach began,
  which removes where a worker habitually starts (different for every person)
  at the cost of the absolute position.
* ``both``: the two side by side, 6 channels: where the hand is in the cell
  and how far it has come, so the network can use whichever holds across
  people.
* ``velocity``: ``world`` and, beside it, the hand's velocity: its mean
  displacement per sample over the last ``VELOCITY_WINDOW`` samples (fewer at
  the start of a reach, 0 at its first sample), over its training std.  6
  channels: where the hand is and where it is going, which is what the
  end-point baseline uses and what does not depend on where a person starts.
* ``start-velocity``: ``start`` and, beside it, the velocity: how far the
  hand has come and where it is going, 6 channels, with nothing that depends
  on where in the frame a person works.  For sets where a new person's whole
  reach is shifted (they sit elsewhere, the camera moved), where ``world``
  and ``velocity`` put a new person's end points at the wrong slots; the
  end-point prior then works on displacements (README, "Where a person
  works").
* ``start-velocity-world``: ``start-velocity`` and, beside it, ``world``: 9
  channels, the network sees both frames and the end-point prior, which reads
  the first six, works on displacements.
* ``goals``: ``velocity`` and, beside it, for each class, the distance from
  the hand moved ``VELOCITY_WINDOW`` samples ahead at that velocity to the
  class's mean end point in the training set, over the std of those
  distances: the end-point baseline's own evidence, as inputs.  ``6 + m``
  channels for ``m`` classes; fitting needs the training labels.

The mode and its statistics are stored in the checkpoint; README ("Input
representation") reports which generalises better to unseen workers.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

MODES = ("world", "start", "both", "velocity", "start-velocity", "start-velocity-world", "goals")
# auto: training chooses velocity or start-velocity-world (training.choose_frame)
CHOICES = MODES + ("auto",)
VELOCITY_WINDOW = 3  # samples (0.1 s at 30 Hz)


def forward_fill(traj: np.ndarray) -> tuple[np.ndarray, int]:
    """``(filled, lead)``: missing samples repeat the last valid one; the ``lead`` leading missing ones are dropped."""
    traj = np.asarray(traj, dtype=np.float64)
    valid = ~np.isnan(traj[:, 0])
    if not valid.any():
        return np.zeros((0, 3)), len(traj)
    lead = int(np.argmax(valid))
    t = traj[lead:]
    v = valid[lead:]
    idx = np.where(v, np.arange(len(t)), 0)
    np.maximum.accumulate(idx, out=idx)
    return t[idx], lead


@dataclass(frozen=True)
class Normalizer:
    """A fitted input normalisation (see the module docstring)."""

    mode: str
    # 3 values each (6 for both: world, then start; for velocity: world, then velocity; for
    # start-velocity: start, then velocity; 9 for start-velocity-world: start, velocity, world;
    # 6 + m for goals: world, velocity, then the distance to each class's end point)
    mean: tuple[float, ...]
    std: tuple[float, ...]
    end_points: tuple[tuple[float, float, float], ...] = ()  # goals: per class, m (world)

    @property
    def channels(self) -> int:
        """Network input channels: 3; 6 for both, velocity, start-velocity; 9 for start-velocity-world; 6 + m goals."""
        if self.mode == "goals":
            return 6 + len(self.end_points)
        if self.mode == "start-velocity-world":
            return 9
        return 6 if self.mode in ("both", "velocity", "start-velocity") else 3

    @property
    def relative(self) -> bool:
        """Whether the first three channels are displacements from the reach's start (start-velocity modes),
        so that the end-point prior's end points are mean displacements."""
        return self.mode.startswith("start-velocity")

    @property
    def shiftable(self) -> int | None:
        """First of the world-position channels that training may move by where a person works
        (``intent.train.workplace_shift``): 6 for ``start-velocity-world``, whose end-point prior
        reads the displacements; ``None`` for the other modes, where the world frame is what the
        inputs, the rule or the goals are built on, where there is no world position (``start``,
        ``start-velocity``), or, for ``both``, a representation kept as compared in the README."""
        return 6 if self.mode == "start-velocity-world" else None

    @property
    def world_mean(self) -> np.ndarray | None:
        """The training reaches' mean world position (m), where the inputs hold one (``None`` for
        ``start`` and ``start-velocity``, which see displacements only)."""
        at = {"world": 0, "both": 0, "velocity": 0, "goals": 0, "start-velocity-world": 6}.get(
            self.mode
        )
        return None if at is None else np.asarray(self.mean[at : at + 3], dtype=float)

    @classmethod
    def fit(cls, trajectories: list[np.ndarray], mode: str = "world", labels=None) -> Normalizer:
        """Statistics of ``trajectories``; ``labels`` (class per trajectory) are needed by ``goals`` only."""
        if mode not in MODES:
            raise ValueError(f"normalisation mode must be one of {', '.join(MODES)}, got {mode!r}")
        if mode == "goals" and labels is None:
            raise ValueError("normalisation goals needs the training labels (class end points)")
        pairs = [(forward_fill(t)[0], j) for j, t in enumerate(trajectories)]
        pairs = [(f, j) for f, j in pairs if len(f)]
        filled = [f for f, _ in pairs]
        if not filled:
            raise ValueError("no valid samples to fit the normalisation on")
        world = np.concatenate(filled)
        start = np.concatenate([f - f[0] for f in filled])
        w_mean, w_std = world.mean(axis=0), np.maximum(world.std(axis=0), 1e-6)
        s_mean, s_std = np.zeros(3), np.maximum(start.std(axis=0), 1e-6)
        v_std = np.maximum(np.concatenate([velocity(f) for f in filled]).std(axis=0), 1e-9)
        mean, std = {
            "world": (w_mean, w_std),
            "start": (s_mean, s_std),
            "both": (np.r_[w_mean, s_mean], np.r_[w_std, s_std]),
            "velocity": (np.r_[w_mean, np.zeros(3)], np.r_[w_std, v_std]),
            "start-velocity": (np.zeros(6), np.r_[s_std, v_std]),
            "start-velocity-world": (np.r_[np.zeros(6), w_mean], np.r_[s_std, v_std, w_std]),
        }["velocity" if mode == "goals" else mode]  # goals: velocity's, then the distances
        if mode != "goals":
            return cls(mode, tuple(map(float, mean)), tuple(map(float, std)))
        labels = np.asarray(labels)
        if len(labels) != len(trajectories):
            raise ValueError(f"{len(labels)} labels for {len(trajectories)} trajectories")
        classes = np.unique(labels)
        if not np.array_equal(classes, np.arange(len(classes))):
            raise ValueError(
                f"labels must be 0..m-1 with every class present, got {classes.tolist()}"
            )
        ends = class_end_points(filled, labels[[j for _, j in pairs]], len(classes))
        d = np.concatenate([_goal_distances(f, velocity(f), ends) for f in filled])
        d_mean, d_std = d.mean(axis=0), np.maximum(d.std(axis=0), 1e-6)
        return cls(
            mode,
            tuple(map(float, np.r_[mean, d_mean])),
            tuple(map(float, np.r_[std, d_std])),
            tuple(tuple(map(float, e)) for e in ends),
        )

    def apply(
        self,
        filled: np.ndarray,
        first: np.ndarray | None = None,
        before: np.ndarray | None = None,
    ) -> np.ndarray:
        """Normalise forward-filled samples ``(n, 3)`` of a reach.

        ``first``: the reach's first valid sample (default ``filled[0]``); ``before``: the reach's
        filled samples just before ``filled`` (at least ``VELOCITY_WINDOW`` where it has them; the
        ``velocity`` mode's first rows need them; default none: ``filled`` starts the reach).
        """
        start = filled[0] if first is None else first
        if self.mode == "world":
            x = filled - np.asarray(self.mean)
        elif self.mode == "start":
            x = filled - start
        elif self.mode in ("velocity", "start-velocity", "start-velocity-world", "goals"):
            history = filled if before is None or not len(before) else np.r_[before, filled]
            v = velocity(history)[len(history) - len(filled) :]
            parts = [filled - start if self.relative else filled - np.asarray(self.mean[:3]), v]
            if self.mode == "start-velocity-world":
                parts.append(filled - np.asarray(self.mean[6:9]))
            if self.mode == "goals":
                d = _goal_distances(filled, v, np.asarray(self.end_points))
                parts.append(d - np.asarray(self.mean[6:]))
            x = np.concatenate(parts, axis=1)
        else:
            x = np.concatenate([filled - np.asarray(self.mean[:3]), filled - start], axis=1)
        return (x / np.asarray(self.std)).astype(np.float32)

    def prepare(self, traj: np.ndarray) -> tuple[np.ndarray, int]:
        """A raw trajectory (NaN allowed) -> (network input ``(n - lead, channels)`` float32, ``lead``)."""
        filled, lead = forward_fill(traj)
        if not len(filled):
            return np.zeros((0, self.channels), np.float32), lead
        return self.apply(filled), lead

    def as_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict) -> Normalizer:
        ends = tuple(tuple(map(float, e)) for e in d.get("end_points", ()))
        return cls(d["mode"], tuple(d["mean"]), tuple(d["std"]), ends)


def class_end_points(filled: list[np.ndarray], labels, n_classes: int) -> np.ndarray:
    """``(m, 3)``: each class's mean last sample over the forward-filled reaches ``filled`` (empty ones
    skipped): the end points of the end-point baseline, the ``goals`` inputs and the end-point prior."""
    labels = np.asarray(labels)
    ends = []
    for c in range(n_classes):
        mine = [f[-1] for f, k in zip(filled, labels) if k == c and len(f)]
        if not mine:
            raise ValueError(f"class {c} has no reach with a valid sample")
        ends.append(np.mean(mine, axis=0))
    return np.array(ends)


def velocity(filled: np.ndarray) -> np.ndarray:
    """Causal velocity ``(n, 3)`` of a reach's filled samples: mean displacement per sample over the last
    ``VELOCITY_WINDOW`` samples (over those there are, early in the reach; 0 at its first sample)."""
    n = np.arange(len(filled))
    back = np.maximum(n - VELOCITY_WINDOW, 0)
    return (filled - filled[back]) / np.maximum(n - back, 1)[:, None]


def _goal_distances(filled: np.ndarray, v: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """``(n, m)``: from each sample moved ``VELOCITY_WINDOW`` samples ahead at velocity ``v`` to each end point."""
    ahead = filled + VELOCITY_WINDOW * v
    return np.linalg.norm(ahead[:, None, :] - ends[None], axis=2)


def gamma(L: int, alpha: float) -> np.ndarray:
    """Loss weights of the prefixes n = 1..L (section 3.2): ``1 / (1 + exp(-alpha (n-1)/(L-1) + 0.5))``."""
    ratio = np.arange(L) / (L - 1) if L > 1 else np.ones(1)
    return 1.0 / (1.0 + np.exp(-alpha * ratio + 0.5))
