"""Many position DMPs integrated at once (eqs. 2-6, vectorised): the same Euler scheme as ``CartesianDMP.step``.

Used where thousands of rollouts are needed (data augmentation); orientation is
not integrated.  ``tests/test_dmp.py::test_batch_rollout_equals_repeated_steps`` pins it
to ``CartesianDMP.step`` (1e-12 m).
"""

from __future__ import annotations

import math

import numpy as np

from hrc_viz.dmp.cartesian import CartesianDMP


def rollout_positions(
    dmps: list[CartesianDMP], sample_dt: float, n_samples: np.ndarray | list[int], substeps: int = 1
) -> list[np.ndarray]:
    """Positions of each DMP at ``0, sample_dt, ...``: ``n_samples[b]`` samples for ``dmps[b]``.

    Each sample interval is integrated in ``substeps`` Euler steps.  All DMPs
    must share the parameters ``K_p``, ``alpha_x`` and the basis (same config).
    """
    if not dmps:
        return []
    first = dmps[0]
    for d in dmps[1:]:
        if d.params != first.params:
            raise ValueError("rollout_positions needs DMPs fitted with the same parameters")
    counts = np.asarray(n_samples, dtype=int)
    if counts.shape != (len(dmps),) or np.any(counts < 1):
        raise ValueError("n_samples needs one positive count per DMP")
    weights = np.stack([d.weights_[:, :3] for d in dmps])  # (B, M, 3)
    tau = np.array([d.tau_ for d in dmps])[:, None]  # (B, 1)
    y0 = np.stack([d.y0_ for d in dmps])
    g = np.stack([d.g_ for d in dmps])
    y, v, r = y0.copy(), np.zeros_like(y0), g.copy()
    x = np.ones((len(dmps), 1))
    K, D, H, alpha = first.K_p, first.D_p, first.H_p, first.params.alpha_x
    h = (sample_dt / substeps) / tau  # (B, 1)
    decay_r, decay_x = np.exp(-H * h), np.exp(-alpha * h)
    out = np.empty((counts.max(), len(dmps), 3))
    for i in range(counts.max()):
        out[i] = y
        for _ in range(substeps):
            psi = np.exp(-first.widths_ * (x - first.centres_) ** 2)  # (B, M)
            f = (x / np.maximum(psi.sum(axis=1, keepdims=True), 1e-300)) * np.einsum(
                "bm,bmk->bk", psi, weights
            )
            acc = K * (r - y) - D * v - x * K * (r - y0) + K * f
            y = y + h * v
            v = v + h * acc
            r = g + (r - g) * decay_r
            x = x * decay_x
    return [out[: counts[b], b].copy() for b in range(len(dmps))]


def samples_for(duration: float, rate_hz: float) -> int:
    """Samples ``0, 1/rate, ..., duration`` (inclusive, rounded)."""
    return int(math.floor(duration * rate_hz + 1e-9)) + 1
