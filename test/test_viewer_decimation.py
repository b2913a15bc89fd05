"""Tests of the viewer's min/max decimation against a per-bucket Python loop."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_rig_sim.viewer.decimation import bucket_extrema


def _loop_extrema(values: np.ndarray, bucket: int) -> list[list[int]]:
    """Per bucket: the first smallest and first largest non-NaN sample, time-ordered, once if
    they are the same sample; the first sample of an all-NaN bucket."""
    out = []
    for start in range(0, values.size, bucket):
        lo = hi = None
        for i in range(start, min(start + bucket, values.size)):
            v = values[i]
            if math.isnan(v):
                continue
            if lo is None or v < values[lo]:
                lo = i
            if hi is None or v > values[hi]:
                hi = i
        out.append([start] if lo is None or hi is None else sorted({lo, hi}))
    return out


def _pairs(index: np.ndarray, keep: np.ndarray, row: int) -> list[list[int]]:
    return [[int(i) for i in pair[k]] for pair, k in zip(index[row], keep[row])]


@pytest.mark.parametrize(("n", "bucket"), [(100, 25), (103, 25), (7, 1), (30, 50), (1000, 7), (999, 50), (1, 3)])
def test_bucket_extrema_matches_a_naive_reference(n: int, bucket: int) -> None:
    rng = np.random.default_rng(5)
    data = rng.normal(size=(3, n))
    data[1, : min(n, bucket)] = 2.5  # a constant bucket gives one point
    rows = np.array([0, 1, 2])
    index, keep = bucket_extrema(data, rows, bucket)
    assert index.shape == keep.shape == (3, -(-n // bucket), 2)
    assert index.dtype == np.int64 and keep.dtype == np.bool_
    for r in rows:
        assert _pairs(index, keep, r) == _loop_extrema(data[r], bucket)


@pytest.mark.parametrize("bucket", [1, 2, 5, 13, 50])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_bucket_extrema_with_nans_ties_and_a_short_last_bucket(bucket: int, seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = bucket * int(rng.integers(3, 40)) + int(rng.integers(0, bucket))  # odd bucket counts, partial tail
    data = rng.integers(-3, 4, size=(6, n)).astype(np.float64)  # few values: ties in every bucket
    data[rng.random(data.shape) < 0.2] = np.nan
    data[2, : 2 * bucket] = np.nan  # all-NaN buckets
    data[3, -1] = np.nan  # the short last bucket ends in NaN
    data[4, bucket : 2 * bucket] = 7.0  # a constant bucket
    data[5] = np.nan  # a row of NaN only
    rows = np.array([5, 0, 2, 3, 4, 1])
    before = data.copy()
    index, keep = bucket_extrema(data, rows, bucket)
    np.testing.assert_array_equal(data, before)  # the input is left as it was
    for k, r in enumerate(rows):
        assert _pairs(index, keep, k) == _loop_extrema(data[r], bucket), (k, r)
    assert np.all(keep[..., 0])
    assert np.all(np.diff(index, axis=2) >= 0)


@pytest.mark.parametrize(("used", "bucket"), [(60, 20), (61, 20), (0, 20), (5, 1)])
def test_bucket_extrema_reduces_the_used_samples_only(used: int, bucket: int) -> None:
    rng = np.random.default_rng(9)
    data = rng.normal(size=(4, 100))
    data[:, used:] = 1e9  # never picked: beyond ``used``
    rows = np.array([3, 1])
    index, keep = bucket_extrema(data, rows, bucket, used)
    assert index.shape == (2, -(-used // bucket), 2)
    for k, r in enumerate(rows):
        assert _pairs(index, keep, k) == _loop_extrema(data[r, :used], bucket)
