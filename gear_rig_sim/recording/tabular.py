"""A sweep's verified runs as one Parquet file or one HDF5 file (``gear-rig-sim export``).

Parquet (pyarrow, zstd): one row per sample (``run``, ``sample`` index, the channels, one
column per label) or, with ``window=(length, hop)``, one row per window (``run``, ``offset``,
``window_severity`` (the window's severity), each channel a list of ``length`` values, the
labels): readable by pyarrow, pandas and DuckDB (``SELECT fault, count(*) FROM 'sweep.parquet' GROUP BY fault``).

HDF5 (h5py): one dataset per run, ``/runs/<name>``, shape (samples, channels), float64 (chunked;
uncompressed unless a gzip level is given), with
the channel names (attribute ``channels``), every label (its own attribute), the sample rate
(``sample_rate``, Hz) and the manifest file name as attributes.

Both read the runs one block at a time (memory stays bounded by a block, not the sweep) and
write under a temporary name beside the output, renamed when complete
(:func:`~gear_rig_sim.recording.export.atomic_path`): nothing partial under the final name.
Only the runs of :attr:`Sweep.runs <gear_rig_sim.recording.catalogue.Sweep.runs>` are exported.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gear_rig_sim.recording.catalogue import BLOCK_SAMPLES, Run, Sweep, Window
from gear_rig_sim.recording.export import atomic_path

#: ``progress(done, total)``, in samples.
Progress = Callable[[int, int], None]
#: Names the exporters use themselves, beside the channels (Parquet columns, HDF5 attributes).
RESERVED = ("run", "channels", "sample_rate", "file")
SAMPLE_COLUMNS = ("sample",)
WINDOW_COLUMNS = ("offset", "window_severity")
#: Samples per Parquet row group of a per-sample export.
ROW_GROUP = 131072
FORMATS = {"parquet": (".parquet",), "hdf5": (".h5", ".hdf5")}


def channels_of(sweep: Sweep, channels: Sequence[str] | None) -> list[str]:
    """The channels to export: ``channels`` (each in every run's recording), or every channel
    the runs share, in file order.

    Raises:
        KeyError: a channel some run does not hold.
    """
    recorded = [run.dataset.info.get("gear_rig_sim.channels", "") for run in sweep.runs.values()]
    shared: list[str] | None = None
    for run, text in zip(sweep.runs.values(), recorded, strict=True):
        names = [n for n in text.split(",") if n] or _first_block_channels(run)
        shared = names if shared is None else [n for n in shared if n in names]
        for name in channels or ():
            if name not in names:
                raise KeyError(f"run {run.name!r} has no channel {name!r}; it has {', '.join(names)}")
    return list(channels) if channels else list(shared or [])


def check_columns(sweep: Sweep, channels: Sequence[str], window: bool = False) -> None:
    """Refuse a label whose name is a column (or attribute) of the export already.

    Raises:
        ValueError: naming the label.
    """
    taken = {*channels, *RESERVED, *(WINDOW_COLUMNS if window else SAMPLE_COLUMNS)}
    clash = sorted(set(_labels(sweep)) & taken)
    if clash:
        raise ValueError(f"label {clash[0]!r} has the name of a column of the export; rename the label or leave "
                         "that channel out")


def _first_block_channels(run: Run) -> list[str]:
    return list(next(run.dataset.iter_blocks(1)))


def _labels(sweep: Sweep) -> list[str]:
    return sorted({k for run in sweep.runs.values() for k in run.labels})


def total_samples(sweep: Sweep) -> int:
    """Samples in the verified runs (what a per-sample export writes, per channel)."""
    return sum(run.samples for run in sweep.runs.values())


def write_parquet(
    sweep: Sweep, path: Path, channels: Sequence[str], window: tuple[int, int] | None = None,
    progress: Progress | None = None,
) -> int:
    """The runs as ``path`` (see the module); returns the rows written."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    labels = _labels(sweep)
    label_fields = [pa.field(k, pa.string()) for k in labels]
    if window is None:
        head = [pa.field("run", pa.string()), pa.field("sample", pa.int64())]
        values = [pa.field(c, pa.float64()) for c in channels]
    else:
        head = [pa.field("run", pa.string()), pa.field("offset", pa.int64()),
                pa.field("window_severity", pa.float64())]
        values = [pa.field(c, pa.list_(pa.float64(), window[0])) for c in channels]
    schema = pa.schema([*head, *values, *label_fields])
    total, finished, rows = total_samples(sweep), 0, 0
    shown = _Shown(progress, total)
    with atomic_path(path) as tmp, pq.ParquetWriter(
        tmp, schema, compression="zstd", use_dictionary=["run", *labels]  # on the floats it costs 5x, gains little
    ) as writer:
        for run in sweep.runs.values():
            for columns, count, position in _parquet_batches(sweep, run, channels, window):
                for k in labels:
                    columns[k] = pa.repeat(pa.scalar(run.labels.get(k), pa.string()), count)
                writer.write_table(pa.Table.from_pydict(columns, schema=schema))
                rows += count
                shown(finished + position)
            finished += run.samples
            shown(finished)
    return rows


class _Shown:
    """``progress`` called only when the count grows (each call at the total draws a line)."""

    def __init__(self, progress: Progress | None, total: int) -> None:
        self.progress, self.total, self.done = progress, total, -1

    def __call__(self, done: int) -> None:
        if self.progress is not None and done > self.done:
            self.done = done
            self.progress(done, self.total)


def _parquet_batches(
    sweep: Sweep, run: Run, channels: Sequence[str], window: tuple[int, int] | None
) -> Iterator[tuple[dict[str, Any], int, int]]:
    """(columns, rows, samples of the run read so far) per batch of the run."""
    import pyarrow as pa

    if window is None:
        start = 0
        for block in run.dataset.iter_blocks(ROW_GROUP):
            count = len(next(iter(block.values())))
            columns: dict[str, Any] = {"run": pa.repeat(pa.scalar(run.name, pa.string()), count),
                                       "sample": pa.array(np.arange(start, start + count), pa.int64())}
            columns.update({c: pa.array(block[c]) for c in channels})
            start += count
            yield columns, count, start
        return
    length, hop = window
    batch: list[Window] = []
    for item in sweep.windows(channels, length, hop, runs=[run.name]):
        batch.append(item)
        if len(batch) * length >= ROW_GROUP:
            yield _window_columns(batch, channels, length), len(batch), item.offset + length
            batch = []
    if batch:
        yield _window_columns(batch, channels, length), len(batch), batch[-1].offset + length


def _window_columns(batch: list[Window], channels: Sequence[str], length: int) -> dict[str, Any]:
    import pyarrow as pa

    columns: dict[str, Any] = {
        "run": pa.array([w.run for w in batch], pa.string()),
        "offset": pa.array([w.offset for w in batch], pa.int64()),
        "window_severity": pa.array([w.severity for w in batch], pa.float64()),
    }
    for i, c in enumerate(channels):
        flat = pa.array(np.concatenate([w.data[i] for w in batch]) if batch else np.empty(0))
        columns[c] = pa.FixedSizeListArray.from_arrays(flat, length)
    return columns


def write_hdf5(
    sweep: Sweep, path: Path, channels: Sequence[str], progress: Progress | None = None, gzip: int = 0
) -> int:
    """The runs as ``path`` (see the module), gzip-compressed at level ``gzip`` (0: none, the
    fastest by far); returns the samples written per channel."""
    import h5py

    total, done = total_samples(sweep), 0
    with atomic_path(path) as tmp, h5py.File(tmp, "w") as h5:
        h5.attrs["location"] = sweep.location
        group = h5.create_group("runs")
        for run in sweep.runs.values():
            data = group.create_dataset(
                run.name, shape=(run.samples, len(channels)), dtype="f8", compression="gzip" if gzip else None,
                compression_opts=gzip or None,
                chunks=(min(max(run.samples, 1), 16384), len(channels)) if channels else None,
            )
            data.attrs["channels"] = list(channels)
            data.attrs["sample_rate"] = run.sample_rate
            data.attrs["file"] = run.file
            for key, value in run.labels.items():
                data.attrs[key] = value
            start = 0
            for block in run.dataset.iter_blocks(BLOCK_SAMPLES):
                count = len(next(iter(block.values())))
                data[start : start + count] = np.stack([block[c] for c in channels], axis=1)
                start += count
                done += count
                if progress is not None:
                    progress(done, total)
    return done


__all__ = ["FORMATS", "RESERVED", "channels_of", "check_columns", "total_samples", "write_hdf5", "write_parquet"]
