"""Random splits of recordings into train / validation / test, with test subsets disjoint across splits."""

from __future__ import annotations

import numpy as np


def make_splits(
    n_recordings: int, n_splits: int, n_val: int, n_test: int, seed: int
) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """``n_splits`` triples ``(train, val, test)`` of sorted recording indices.

    Within a split the three never overlap; the test subsets of different
    splits never overlap either (each is its own slice of one permutation, as
    in the paper's protocol).  Validation is drawn at random from the rest.
    """
    if n_splits * n_test > n_recordings:
        raise ValueError(
            f"{n_splits} disjoint test subsets of {n_test} need {n_splits * n_test} recordings, have {n_recordings}"
        )
    if n_val + n_test >= n_recordings:
        raise ValueError(
            f"{n_val} val + {n_test} test recordings leave none of {n_recordings} for training"
        )
    rng = np.random.default_rng([seed, 0x5B1])
    order = rng.permutation(n_recordings)
    splits = []
    for i in range(n_splits):
        test = order[i * n_test : (i + 1) * n_test]
        rest = np.setdiff1d(np.arange(n_recordings), test)
        val = rng.choice(rest, size=n_val, replace=False)
        train = np.setdiff1d(rest, val)
        splits.append((np.sort(train), np.sort(val), np.sort(test)))
    return splits
