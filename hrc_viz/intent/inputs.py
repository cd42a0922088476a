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

The mode and its statistics are stored in the checkpoint; README ("Input
representation") reports which generalises better to unseen workers.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

MODES = ("world", "start", "both", "velocity")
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
    # 3 values each (6 for both: world, then start; for velocity: world, then velocity)
    mean: tuple[float, ...]
    std: tuple[float, ...]

    @property
    def channels(self) -> int:
        """Input channels of the network: 3, or 6 for ``both`` and ``velocity``."""
        return 6 if self.mode in ("both", "velocity") else 3

    @classmethod
    def fit(cls, trajectories: list[np.ndarray], mode: str = "world") -> Normalizer:
        if mode not in MODES:
            raise ValueError(f"normalisation mode must be one of {', '.join(MODES)}, got {mode!r}")
        filled = [forward_fill(t)[0] for t in trajectories]
        filled = [f for f in filled if len(f)]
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
        }[mode]
        return cls(mode, tuple(map(float, mean)), tuple(map(float, std)))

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
        elif self.mode == "velocity":
            history = filled if before is None or not len(before) else np.r_[before, filled]
            v = velocity(history)[len(history) - len(filled) :]
            x = np.concatenate([filled - np.asarray(self.mean[:3]), v], axis=1)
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
        return cls(d["mode"], tuple(d["mean"]), tuple(d["std"]))


def velocity(filled: np.ndarray) -> np.ndarray:
    """Causal velocity ``(n, 3)`` of a reach's filled samples: mean displacement per sample over the last
    ``VELOCITY_WINDOW`` samples (over those there are, early in the reach; 0 at its first sample)."""
    n = np.arange(len(filled))
    back = np.maximum(n - VELOCITY_WINDOW, 0)
    return (filled - filled[back]) / np.maximum(n - back, 1)[:, None]


def gamma(L: int, alpha: float) -> np.ndarray:
    """Loss weights of the prefixes n = 1..L (section 3.2): ``1 / (1 + exp(-alpha (n-1)/(L-1) + 0.5))``."""
    ratio = np.arange(L) / (L - 1) if L > 1 else np.ones(1)
    return 1.0 / (1.0 + np.exp(-alpha * ratio + 0.5))
