"""The dataset format: round trip, deterministic bytes, and validation errors that name the trajectory."""

from __future__ import annotations

import dataclasses
import hashlib

import numpy as np
import pytest

from hrc_viz.data.format import (
    Dataset,
    DatasetError,
    fill_missing,
    from_trajectories,
    load,
    merge,
    prefix_length,
    save_npz,
)


def small() -> Dataset:
    trajs = [np.zeros((4, 3)), np.ones((3, 3)), np.arange(15.0).reshape(5, 3)]
    return from_trajectories(trajs, [0, 1, 1], ["a", "b"], 30.0, subject=[0, 0, 1])


def test_round_trip_keeps_everything(tmp_path):
    ds = small()
    ds.save(tmp_path / "d.npz")
    back = load(tmp_path / "d.npz")
    np.testing.assert_array_equal(back.positions, ds.positions)
    np.testing.assert_array_equal(back.offsets, [0, 4, 7, 12])
    assert back.positions.dtype == np.float32 and back.offsets.dtype == np.int64
    assert list(back.class_names) == ["a", "b"] and back.rate_hz == 30.0
    np.testing.assert_array_equal(back.subject, [0, 0, 1])
    assert back.recording_id is None
    np.testing.assert_array_equal(back.trajectory(2), np.arange(15.0).reshape(5, 3))


def test_same_data_same_bytes(tmp_path):
    small().save(tmp_path / "a.npz")
    small().save(tmp_path / "b.npz")
    digest = [hashlib.sha256((tmp_path / n).read_bytes()).hexdigest() for n in ("a.npz", "b.npz")]
    assert digest[0] == digest[1]


def test_loads_with_allow_pickle_false(tmp_path):
    small().save(tmp_path / "d.npz")
    with np.load(tmp_path / "d.npz", allow_pickle=False) as npz:
        assert set(npz.files) == {
            "positions",
            "offsets",
            "labels",
            "class_names",
            "rate_hz",
            "subject",
        }


def write(tmp_path, **changes):
    ds = small()
    arrays = {
        "positions": ds.positions,
        "offsets": ds.offsets,
        "labels": ds.labels,
        "class_names": ds.class_names,
        "rate_hz": np.float64(30.0),
    }
    arrays.update(changes)
    arrays = {k: v for k, v in arrays.items() if v is not None}
    save_npz(tmp_path / "bad.npz", arrays)
    return tmp_path / "bad.npz"


@pytest.mark.parametrize(
    "changes, message",
    [
        ({"labels": np.array([0, 2, 1])}, r"trajectory 1: label 2 out of range 0..1"),
        ({"offsets": np.array([0, 4, 4, 12])}, r"trajectory 1: offsets must increase"),
        ({"offsets": np.array([0, 4, 7, 11])}, r"end at len\(positions\) = 12"),
        ({"positions": np.zeros((12, 3))}, r"positions must be float32"),
        ({"labels": None}, r"missing field 'labels'"),
        ({"extra": np.zeros(3)}, r"unknown field 'extra'"),
        ({"rate_hz": np.float64(-1.0)}, r"rate_hz must be a positive number"),
        ({"labels": np.array([0, 1])}, r"labels must be int64 with shape \(3,\)"),
    ],
)
def test_validation_names_the_problem(tmp_path, changes, message):
    with pytest.raises(DatasetError, match=message) as err:
        load(write(tmp_path, **changes))
    assert "bad.npz" in str(err.value)


def test_nan_policy(tmp_path):
    p = small().positions.copy()
    p[8] = np.nan  # a whole missing sample in trajectory 2: allowed
    load(write(tmp_path, positions=p))
    p[9, 0] = np.nan  # partly NaN: not allowed
    with pytest.raises(DatasetError, match=r"trajectory 2: sample 2 is partly NaN"):
        load(write(tmp_path, positions=p))
    q = small().positions.copy()
    q[4:6] = np.nan  # trajectory 1 keeps 1 valid sample
    with pytest.raises(DatasetError, match=r"trajectory 1: needs at least 2 valid"):
        load(write(tmp_path, positions=q))
    r = small().positions.copy()
    r[0, 0] = np.inf
    with pytest.raises(DatasetError, match=r"trajectory 0: infinite position"):
        load(write(tmp_path, positions=r))


def test_not_a_dataset(tmp_path):
    (tmp_path / "x.npz").write_text("hello")
    with pytest.raises(DatasetError, match="not a readable .npz"):
        load(tmp_path / "x.npz")
    with pytest.raises(DatasetError, match="not found"):
        load(tmp_path / "missing.npz")


def test_subset():
    ds = small()
    sub = ds.subset([2, 0])
    np.testing.assert_array_equal(sub.labels, [1, 0])
    np.testing.assert_array_equal(sub.trajectory(0), ds.trajectory(2))
    assert sub.subject.tolist() == [1, 0]


def test_with_trajectories_keeps_people_ids_and_copies():
    ds = small()
    ds = dataclasses.replace(
        ds, recording_id=np.array([7, 8, 7]), augmented=np.array([0, 0, 1], bool)
    )
    moved = ds.with_trajectories([t + 1.0 for t in ds.trajectories()])
    np.testing.assert_array_equal(moved.positions, ds.positions + 1.0)
    assert moved.subject.tolist() == [0, 0, 1] and moved.recording_id.tolist() == [7, 8, 7]
    assert moved.augmented.tolist() == [False, False, True] and moved.labels.tolist() == [0, 1, 1]
    named = ds.with_trajectories(ds.trajectories()[::-1], [1, 1, 0], ["x", "y"])
    assert named.class_names.tolist() == ["x", "y"] and named.lengths.tolist() == [5, 3, 4]
    with pytest.raises(ValueError, match="2 trajectories for a dataset of 3"):
        ds.with_trajectories(ds.trajectories()[:2])


def test_merge_joins_files_in_order_and_keeps_whose_and_which_recording():
    ds = small()  # names its people, no recording ids
    other = from_trajectories(
        [np.full((2, 3), 7.0), np.full((6, 3), 8.0)],
        [1, 0],
        ["a", "b"],
        30.0,
        subject=[5, 5],
        recording_id=[3, 9],
        augmented=[False, True],
    )
    both = merge([("ds.npz", ds), ("other.npz", other)])
    assert both.labels.tolist() == [0, 1, 1, 1, 0] and both.lengths.tolist() == [4, 3, 5, 2, 6]
    np.testing.assert_array_equal(both.trajectory(4), other.trajectory(1))
    assert both.subject.tolist() == [0, 0, 1, 5, 5]
    # other's ids as written; ds's recordings get new ones above them, never one of other's
    assert both.recording_id.tolist() == [10, 11, 12, 3, 9]
    assert both.augmented.tolist() == [False, False, False, False, True]
    plain = merge([("x.npz", ds), ("y.npz", ds.subset([1]))])
    assert plain.recording_id is None and plain.augmented is None


@pytest.mark.parametrize(
    "change, message",
    [
        (
            dict(class_names=np.array(["b", "a"])),
            r"y.npz: classes \['b', 'a'\] are not x.npz's \['a', 'b'\]",
        ),
        (dict(rate_hz=29.97), r"y.npz: 29.97 Hz, where x.npz is at 30 Hz"),
        (dict(subject=None), r"y.npz does not say who made its recordings .* x.npz does"),
    ],
)
def test_merge_refuses_files_that_do_not_fit_together(change, message):
    ds = small()
    with pytest.raises(DatasetError, match=message):
        merge([("x.npz", ds), ("y.npz", dataclasses.replace(ds, **change))])


def test_fill_missing_and_prefix_length():
    t = np.array([[0.0, 0, 0], [np.nan] * 3, [2.0, 2, 2], [np.nan] * 3])
    np.testing.assert_array_equal(fill_missing(t), [[0, 0, 0], [1, 1, 1], [2, 2, 2], [2, 2, 2]])
    assert [prefix_length(50, f) for f in (0.1, 0.4, 1.0)] == [5, 20, 50]
    assert prefix_length(3, 0.1) == 1
