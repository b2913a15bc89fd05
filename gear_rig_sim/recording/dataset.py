"""Reading recorded datasets back: ``load(path)`` → the samples as NumPy arrays.

A recording (:mod:`gear_rig_sim.recording.recorder`) carries every output sample on the rig's
``~/signals`` topic (std_msgs/msg/Float64MultiArray: dim[0] the channels, its label the channel
names; dim[1] the samples; data row-major channels × samples), plus a metadata record with the
resolved parameters and labels. :func:`load` gives them back keyed by the CSV column names
(:data:`gear_rig_sim.model.channels.CHANNELS`), in SI units and radians::

    ds = load("run.mcap")
    ds["t"], ds["pressure_angle"]          # whole arrays (read on first use)
    ds.parameters["pinion.bearing_stiffness"], ds.labels
    for block in ds.iter_blocks(100_000):  # bounded memory, for files larger than RAM
        ...

The file is read linearly, one compressed chunk at a time. A file that did not finish (the
recording process was killed) has no summary; ``allow_truncated=True`` reads its complete
chunks. Every problem raises :class:`~gear_rig_sim.errors.DatasetError` naming the file.
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata
from mcap.stream_reader import StreamReader

from gear_rig_sim.errors import DatasetError
from gear_rig_sim.model.params import Parameters, from_flat
from gear_rig_sim.recording.rosbag2 import METADATA_NAME, parse_run_metadata
from gear_rig_sim.ros.messages import TOPICS, TYPESTORE, signals_block

SIGNALS_TYPE = TOPICS["signals"].msgtype
#: The rig's ``~/signals`` topic: any namespace, this last name.
SIGNALS_NAME = TOPICS["signals"].name.rsplit("/", 1)[-1]

_MAGIC = b"\x89MCAP0\r\n"
_READ_ERRORS = (McapError, EOFError, struct.error, ValueError, OSError)


@dataclass
class Dataset:
    """One recording: its samples (lazily read), parameters and labels.

    Attributes:
        path: the file.
        complete: False when the file did not finish (read with ``allow_truncated``).
        parameters: the resolved parameters as flat dotted names (SI units).
        labels: the scenario labels (empty outside sweeps).
        info: the other keys of the metadata record (package version, overrides, config file).
    """

    path: Path
    complete: bool
    parameters: dict[str, Any]
    labels: dict[str, str]
    info: dict[str, str]
    _samples: dict[str, np.ndarray] | None = field(default=None, repr=False)

    @property
    def model(self) -> str:
        """The model that was run (new | previous | torsional)."""
        return str(self.parameters.get("model", ""))

    @property
    def package_version(self) -> str:
        """The gear_rig_sim version that wrote the file."""
        return self.info.get("gear_rig_sim.version", "")

    def to_parameters(self) -> Parameters:
        """The parameters as a validated :class:`~gear_rig_sim.model.params.Parameters`."""
        return from_flat(self.parameters)

    @property
    def samples(self) -> dict[str, np.ndarray]:
        """Every sample, keyed by channel name (read on first use, then kept)."""
        if self._samples is None:
            blocks = list(_iter_signal_arrays(self.path, self.complete))
            if not blocks:
                where = "the file" if self.complete else "the complete chunks of the truncated file"
                raise DatasetError(f"{self.path}: {where} hold no ~/signals samples")
            names = blocks[0][0]
            data = np.concatenate([b[1] for b in blocks], axis=1)
            self._samples = {name: data[i] for i, name in enumerate(names)}
        return self._samples

    @property
    def channels(self) -> tuple[str, ...]:
        """The channel names, in file order (``t`` first)."""
        return tuple(self.samples)

    def __getitem__(self, name: str) -> np.ndarray:
        try:
            return self.samples[name]
        except KeyError:
            raise KeyError(f"no channel {name!r}; channels: {', '.join(self.samples)}") from None

    def __len__(self) -> int:
        return int(self.samples["t"].shape[0]) if "t" in self.samples else 0

    def iter_blocks(self, max_samples: int = 65536) -> Iterator[dict[str, np.ndarray]]:
        """Yield the samples in consecutive blocks of at most ``max_samples`` samples each,
        reading one chunk of the file at a time (memory stays bounded)."""
        if max_samples < 1:
            raise ValueError("max_samples must be at least 1")
        pending: list[np.ndarray] = []
        count = 0
        names: tuple[str, ...] = ()
        for names, array in _iter_signal_arrays(self.path, self.complete):
            pending.append(array)
            count += array.shape[1]
            while count >= max_samples:
                joined = np.concatenate(pending, axis=1)
                yield {name: joined[i, :max_samples] for i, name in enumerate(names)}
                rest = joined[:, max_samples:]
                pending, count = ([rest], rest.shape[1]) if rest.shape[1] else ([], 0)
        if count:
            joined = np.concatenate(pending, axis=1)
            yield {name: joined[i] for i, name in enumerate(names)}


def load(path: str | Path, *, lazy: bool = False, allow_truncated: bool = False) -> Dataset:
    """Open a recording made by gear_rig_sim.

    Args:
        path: an ``.mcap`` file.
        lazy: leave the samples on disk until :attr:`Dataset.samples` or
            :meth:`Dataset.iter_blocks` asks for them.
        allow_truncated: accept a file that did not finish (its complete chunks are read).

    Raises:
        DatasetError: missing, not MCAP, truncated (unless allowed), corrupt, or without the
            ``~/signals`` topic.
    """
    path = Path(path)
    complete = _check_file(path, allow_truncated)
    record = _run_record(path, complete)
    parameters, labels, info = parse_run_metadata(record)
    dataset = Dataset(path, complete, parameters, labels, info)
    if not lazy:
        _ = dataset.samples
    return dataset


def _check_file(path: Path, allow_truncated: bool) -> bool:
    """Whether the file is a complete MCAP file (raises if it is no MCAP file at all)."""
    try:
        size = path.stat().st_size
        with path.open("rb") as f:
            head = f.read(len(_MAGIC))
            f.seek(max(0, size - len(_MAGIC)))
            tail = f.read(len(_MAGIC))
    except FileNotFoundError:
        raise DatasetError(f"{path}: no such file") from None
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read ({exc.strerror})") from None
    if head != _MAGIC:
        raise DatasetError(f"{path}: not an MCAP file (no MCAP magic at the start)")
    complete = size >= 2 * len(_MAGIC) and tail == _MAGIC
    if not complete and not allow_truncated:
        raise DatasetError(
            f"{path}: truncated MCAP file (no footer: the recording did not finish); "
            "load(path, allow_truncated=True) reads its complete chunks"
        )
    return complete


def _records(path: Path, complete: bool) -> Iterator[Any]:
    """The file's records in order, chunks opened; a truncated tail ends the iteration."""
    with path.open("rb") as f:
        reader = StreamReader(f)
        try:
            yield from reader.records
        except _READ_ERRORS as exc:
            if complete:
                raise DatasetError(f"{path}: corrupt MCAP file ({exc})") from None


def _run_record(path: Path, complete: bool) -> dict[str, str]:
    """The gear_rig_sim metadata record (written at the start of the file)."""
    for record in _records(path, complete):
        if isinstance(record, Metadata) and record.name == METADATA_NAME:
            return dict(record.metadata)
        if isinstance(record, Message):
            break
    raise DatasetError(f"{path}: no '{METADATA_NAME}' metadata record: not a gear_rig_sim recording")


def _iter_signal_arrays(path: Path, complete: bool) -> Iterator[tuple[tuple[str, ...], np.ndarray]]:
    """(channel names, data[channel, sample]) for each ~/signals message, in file order."""
    channels: dict[int, Channel] = {}
    signals_id: int | None = None
    names: tuple[str, ...] | None = None
    for record in _records(path, complete):
        if isinstance(record, Channel):
            channels[record.id] = record
            if signals_id is None and record.topic.rsplit("/", 1)[-1] == SIGNALS_NAME:
                signals_id = record.id
        elif isinstance(record, Message) and record.channel_id == signals_id:
            block_names, array = _decode_signals(path, record.data)
            if names is None:
                names = block_names
            elif block_names != names:
                raise DatasetError(f"{path}: the ~/signals channels change within the file")
            yield names, array
    if signals_id is None:
        topics = ", ".join(sorted(c.topic for c in channels.values())) or "none"
        raise DatasetError(f"{path}: no ~/signals topic ({SIGNALS_TYPE}); topics: {topics}")


def _decode_signals(path: Path, data: bytes) -> tuple[tuple[str, ...], np.ndarray]:
    try:
        return signals_block(TYPESTORE.deserialize_cdr(data, SIGNALS_TYPE))
    except Exception as exc:  # noqa: BLE001 - the deserializer raises many kinds
        raise DatasetError(f"{path}: a ~/signals message does not decode ({exc})") from None
