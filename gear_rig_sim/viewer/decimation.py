"""Min/max decimation of sample rows: per bucket of samples, the smallest and the largest.

The viewer logs each bucket's two extremes at their own times, so peaks survive the reduction
and every logged point is a simulator sample. Plain NumPy: the samples are viewed as
(rows, buckets, bucket) and reduced along the last axis; ``argmin``/``argmax`` land on a NaN
exactly in the buckets that hold one, and only those go through ``nanargmin``/``nanargmax``.
"""

from __future__ import annotations

import numpy as np


def bucket_extrema(
    data: np.ndarray, rows: np.ndarray, bucket: int, used: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """Min/max decimation: per row and bucket, the indices of the smallest and largest sample.

    Args:
        data: shape (channels, n), float64.
        rows: the channel rows to reduce.
        bucket: samples per bucket (1: every sample); the last bucket may be shorter.
        used: reduce the first ``used`` samples only (default all).

    Returns:
        ``index`` of shape (len(rows), buckets, 2), time-ordered (earlier of the two first), and
        ``keep`` of the same shape, False for the second index where it repeats the first (a
        constant bucket). The first of equal extremes is picked; NaN samples are passed over,
        and a bucket of NaN only gives its first sample.
    """
    data = np.asarray(data, dtype=np.float64)
    rows = np.asarray(rows, dtype=np.int64)
    n = data.shape[1] if used is None else int(used)
    bucket = int(bucket)
    buckets = -(-n // bucket)
    keep = np.ones((rows.size, buckets, 2), dtype=np.bool_)
    if bucket == 1:  # every sample is its own bucket
        index = np.broadcast_to(np.arange(n, dtype=np.int64)[None, :, None], keep.shape).copy()
        keep[..., 1] = False
        return index, keep
    span = buckets * bucket
    if span == n:
        values = data[rows, :n]
    else:  # a short last bucket: NaN padding, passed over like any NaN
        values = np.full((rows.size, span), np.nan)
        values[:, :n] = data[rows, :n]
    values = values.reshape(rows.size, buckets, bucket)
    lo = values.argmin(axis=2)
    hi = values.argmax(axis=2)
    with_nan = np.isnan(np.take_along_axis(values, lo[..., None], axis=2)[..., 0])
    if with_nan.any():
        part = values[with_nan]
        part[np.isnan(part).all(axis=1), 0] = 0.0  # nanargmin refuses a bucket of NaN: its first sample
        lo[with_nan] = np.nanargmin(part, axis=1)
        hi[with_nan] = np.nanargmax(part, axis=1)
    start = np.arange(0, span, bucket, dtype=np.int64)[None, :]
    index = np.stack((np.minimum(lo, hi) + start, np.maximum(lo, hi) + start), axis=2)
    keep[..., 1] = lo != hi
    return index, keep


__all__ = ["bucket_extrema"]
