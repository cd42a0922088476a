"""A reference classifier that measures how hard a dataset is: nearest class-mean prefix.

No training beyond class means.  Each training trajectory is resampled to
``K`` points over its own normalised time ``[0, 1]`` and the means are taken
per class.  A test prefix holding the first fraction ``f`` of a trajectory is
resampled to ``round(K f)`` points over ``[0, f]`` (the trajectory's total
length is known here, as in the evaluation protocol that cuts at 10 %, 20 %,
...) and gets the class whose mean over ``[0, f]`` is nearest in mean squared
distance, in world coordinates.  Missing samples are interpolated first.  It sees only positions,
no velocities, no learning: a network should beat it.
"""

from __future__ import annotations

import numpy as np

from hrc_viz.data.format import FRACTIONS, Dataset, fill_missing, prefix_length

K = 100  # points of a resampled trajectory


def _resample(traj: np.ndarray, n_points: int, t_end: float) -> np.ndarray:
    """``traj`` sampled at normalised times ``linspace(0, t_end, n_points)`` (times of the samples: ``i/(L-1)``)."""
    length = len(traj)
    t = np.linspace(0.0, 1.0, length) if length > 1 else np.zeros(1)
    grid = np.linspace(0.0, t_end, n_points)
    return np.stack([np.interp(grid, t, traj[:, k]) for k in range(3)], axis=1)


class NearestMeanPrefix:
    """Nearest class-mean prefix classifier; fit on a dataset, predict from a prefix and the full length."""

    def fit(self, ds: Dataset) -> NearestMeanPrefix:
        curves = np.array([_resample(fill_missing(t), K, 1.0) for t in ds.trajectories()])
        self.means_ = np.array([curves[ds.labels == c].mean(axis=0) for c in range(ds.n_classes)])
        return self

    def predict(self, prefix: np.ndarray, full_length: int) -> int:
        n = len(prefix)
        f = (n - 1) / (full_length - 1) if full_length > 1 else 1.0
        points = max(2, int(round(K * max(f, 1.0 / K))))
        x = _resample(fill_missing(prefix), points, 1.0)
        means = np.array(
            [_resample(m, points, f) if f > 0 else np.repeat(m[:1], points, 0) for m in self.means_]
        )
        return int(np.argmin(np.mean(np.sum((means - x) ** 2, axis=2), axis=1)))


def accuracy_at(
    model: NearestMeanPrefix, ds: Dataset, fractions: np.ndarray = FRACTIONS
) -> np.ndarray:
    """Accuracy of ``model`` on the first 10 %, 20 %, ..., 100 % of each trajectory of ``ds``."""
    correct = np.zeros(len(fractions))
    for j, traj in enumerate(ds.trajectories()):
        for i, f in enumerate(fractions):
            n = prefix_length(len(traj), f)
            correct[i] += model.predict(traj[:n], len(traj)) == ds.labels[j]
    return correct / len(ds)
