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

The file is read by :class:`~gear_rig_sim.recording.mcapread.McapFileReader`, one chunk at a
time, and nothing is used before it is checked (CRCs, record lengths, chunk index).

A file that did not finish (the recording process was killed) has no summary; a damaged one
fails a check. :func:`load` raises :class:`~gear_rig_sim.errors.DatasetError` for either (for a
damaged chunk naming its byte offset and time range); ``allow_truncated=True`` reads the
complete, intact chunks and says what it could not read: :attr:`Dataset.missing` (the time
ranges whose samples were lost) and :attr:`Dataset.problems`. Samples are never returned
altered, and a damaged ``gear_rig_sim`` metadata record is always an error. Every failure of
the reader is a DatasetError naming the file, in one line.
"""

from __future__ import annotations

import math
import stat
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gear_rig_sim.errors import DatasetError
from gear_rig_sim.messages.interface import TOPICS, TYPESTORE, events_of, signals_block
from gear_rig_sim.model.events import Event
from gear_rig_sim.model.params import Parameters, from_flat
from gear_rig_sim.recording.mcapfile import MAGIC
from gear_rig_sim.recording.mcapread import Lost, McapFileReader, exc_line, reading
from gear_rig_sim.recording.rosbag2 import METADATA_NAME, parse_run_metadata

SIGNALS_TYPE = TOPICS["signals"].msgtype
#: The rig's ``~/signals`` topic: any namespace, this last name.
SIGNALS_NAME = TOPICS["signals"].name.rsplit("/", 1)[-1]
EVENTS_TYPE = TOPICS["events"].msgtype
EVENTS_NAME = TOPICS["events"].name.rsplit("/", 1)[-1]

#: Metadata records that must be intact, with what they hold.
_VITAL = {METADATA_NAME: "the run's parameters"}

_Block = tuple[tuple[str, ...], np.ndarray]  # channel names, data[channel, sample]


@dataclass
class Dataset:
    """One recording: its samples (lazily read), parameters and labels.

    Attributes:
        path: the file.
        complete: True only for a finished file that passed every check; False when it did
            not finish or is damaged (read with ``allow_truncated``).
        parameters: the resolved parameters as flat dotted names (SI units).
        labels: the scenario labels (empty outside sweeps).
        info: the other keys of the metadata record (package version, overrides, config file).
        missing: the time ranges whose samples could not be read because chunks are damaged,
            s: each ``(a, b)`` an open interval between the samples read on either side (``a``
            is ``-inf`` before the first sample read, ``b`` ``inf`` after the last). The end of
            a file that did not finish is not listed.
        problems: one line per damage found (where, what); empty for an intact file.
        events: the ``~/events`` of the run, a table in time order: each row a
            :class:`~gear_rig_sim.model.events.Event` (time s, parameter, before, after, cause):
            the ground truth of a fault's onset and growth.
    """

    path: Path
    complete: bool
    parameters: dict[str, Any]
    labels: dict[str, str]
    info: dict[str, str]
    missing: list[tuple[float, float]] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
    events: list[Event] = field(default_factory=list)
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
            self._samples = _join(self.path, list(self._blocks()), self.complete)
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
        names: tuple[str, ...] | None = None
        for block_names, array in self._blocks():
            names = _same_names(self.path, names, block_names)
            pending.append(array)
            count += array.shape[1]
            while count >= max_samples:
                joined = np.concatenate(pending, axis=1)
                yield {name: joined[i, :max_samples] for i, name in enumerate(names)}
                rest = joined[:, max_samples:]
                pending, count = ([rest], rest.shape[1]) if rest.shape[1] else ([], 0)
        if count and names is not None:
            joined = np.concatenate(pending, axis=1)
            yield {name: joined[i] for i, name in enumerate(names)}

    def _blocks(self) -> Iterator[_Block]:
        """The ~/signals blocks, from a new pass that checks the file again (and that it still
        reads as it did when loaded)."""
        signals = _Signals(self.path, allow_damage=not self.complete)
        blocks = signals.blocks(decode=True)
        while True:
            with reading(self.path):
                block = next(blocks, None)
                if block is None and signals.missing != self.missing:
                    raise DatasetError(f"{self.path}: the file has changed since it was loaded")
            if block is None:
                return
            yield block


def load(path: str | Path, *, lazy: bool = False, allow_truncated: bool = False) -> Dataset:
    """Open a recording made by gear_rig_sim, checking all of it.

    Args:
        path: an ``.mcap`` file.
        lazy: leave the samples on disk until :attr:`Dataset.samples` or
            :meth:`Dataset.iter_blocks` asks for them (the file is still read once to check it,
            one chunk at a time).
        allow_truncated: accept a file that did not finish or is damaged: its complete, intact
            chunks are read, and :attr:`Dataset.missing` and :attr:`Dataset.problems` say what
            could not be.

    Raises:
        DatasetError: missing, not MCAP, truncated or damaged (unless allowed), without an
            intact ``gear_rig_sim`` metadata record, or without the ``~/signals`` topic.
    """
    path = Path(path)
    with reading(path):
        _check_file(path, allow_truncated)
        signals = _Signals(path, allow_damage=allow_truncated)
        blocks = list(signals.blocks(decode=not lazy))
        reader = signals.reader
        run_record = reader.metadata.get(METADATA_NAME)
        if run_record is None:
            damage = f" (the file is damaged: {reader.problems[0]})" if reader.problems else ""
            raise DatasetError(
                f"{path}: no intact '{METADATA_NAME}' metadata record: not a gear_rig_sim recording{damage}"
            )
        parameters, labels, info = parse_run_metadata(run_record)
        if signals.channel_id() is None:
            topics = ", ".join(sorted(c.topic for c in reader.channels.values())) or "none"
            raise DatasetError(f"{path}: no ~/signals topic ({SIGNALS_TYPE}); topics: {topics}")
        dataset = Dataset(
            path, reader.complete, parameters, labels, info, signals.missing, reader.problems,
            sorted(signals.events, key=lambda e: e.time),
        )
        if not lazy:
            dataset._samples = _join(path, blocks, reader.complete)
    return dataset


def _check_file(path: Path, allow_truncated: bool) -> bool:
    """Whether the file ends with the MCAP magic (raises if it is no MCAP file at all, or
    lacks the closing magic and ``allow_truncated`` is false)."""
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):  # a FIFO would block the read until a writer came
            mode = info.st_mode
            kind = "a folder" if stat.S_ISDIR(mode) else "a FIFO" if stat.S_ISFIFO(mode) else "a device or socket"
            raise DatasetError(f"{path}: not a regular file ({kind})")
        size = info.st_size
        with path.open("rb") as f:
            head = f.read(len(MAGIC))
            f.seek(max(0, size - len(MAGIC)))
            tail = f.read(len(MAGIC))
    except FileNotFoundError:
        raise DatasetError(f"{path}: no such file") from None
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read ({exc.strerror or exc_line(exc)})") from None
    if head != MAGIC:
        raise DatasetError(f"{path}: not an MCAP file (no MCAP magic at the start)")
    complete = size >= 2 * len(MAGIC) and tail == MAGIC
    if not complete and not allow_truncated:
        raise DatasetError(
            f"{path}: truncated MCAP file (no closing magic: the recording did not finish, or the end of the "
            "file is damaged); load(path, allow_truncated=True) reads its complete chunks"
        )
    return complete


def _join(path: Path, blocks: list[_Block], complete: bool) -> dict[str, np.ndarray]:
    """All the ~/signals blocks as one array per channel."""
    if not blocks:
        where = "the file holds" if complete else "the complete chunks of the truncated file hold"
        raise DatasetError(f"{path}: {where} no ~/signals samples")
    names: tuple[str, ...] | None = None
    for block_names, _ in blocks:
        names = _same_names(path, names, block_names)
    data = np.concatenate([b[1] for b in blocks], axis=1)
    return {name: data[i] for i, name in enumerate(blocks[0][0])}


def _same_names(path: Path, names: tuple[str, ...] | None, block_names: tuple[str, ...]) -> tuple[str, ...]:
    if names is not None and block_names != names:
        raise DatasetError(f"{path}: the ~/signals channels change within the file")
    return block_names


def _decode_signals(path: Path, data: bytes) -> _Block:
    try:
        return signals_block(TYPESTORE.deserialize_cdr(data, SIGNALS_TYPE))
    except Exception as exc:  # noqa: BLE001 - the deserializer raises many kinds
        raise DatasetError(f"{path}: a ~/signals message does not decode ({exc_line(exc)})") from None


def _decode_events(path: Path, data: bytes) -> list[Event]:
    try:
        return events_of(TYPESTORE.deserialize_cdr(data, EVENTS_TYPE))
    except Exception as exc:  # noqa: BLE001 - the deserializer raises many kinds
        raise DatasetError(f"{path}: a ~/events message does not decode ({exc_line(exc)})") from None


def _times(path: Path, block: _Block) -> np.ndarray:
    names, data = block
    if "t" not in names or data.shape[1] == 0:
        raise DatasetError(f"{path}: a ~/signals message has no 't' samples")
    return np.asarray(data[names.index("t")])


class _Signals:
    """The ~/signals blocks of one checked pass, and the time ranges whose samples were lost.

    :attr:`missing` is final once :meth:`blocks` is exhausted: each ``(a, b)`` an open
    interval, s, between the samples read on either side of damage.
    """

    def __init__(self, path: Path, allow_damage: bool) -> None:
        self.path = path
        self.reader = McapFileReader(path, allow_damage=allow_damage, vital=_VITAL)
        self.missing: list[tuple[float, float]] = []
        self._id: int | None = None
        self.events: list[Event] = []  #: the ~/events read
        self._last: bytes | None = None  # the last ~/signals message read (CDR)
        self._last_block: _Block | None = None  # ... decoded, if it was
        self._gap: tuple[float, float | None] | None = None  # open gap: (last sample, s; period, s)

    def channel_id(self) -> int | None:
        """The id of the first ~/signals channel found so far (None: none yet)."""
        if self._id is None:
            found = (c.id for c in self.reader.channels.values() if c.topic.rsplit("/", 1)[-1] == SIGNALS_NAME)
            self._id = next(found, None)
        return self._id

    def _is_events(self, channel: int) -> bool:
        found = self.reader.channels.get(channel)
        return found is not None and found.topic.rsplit("/", 1)[-1] == EVENTS_NAME

    def blocks(self, decode: bool) -> Iterator[_Block]:
        """The ~/signals blocks in file order (none unless ``decode``)."""
        for item in self.reader.messages():
            if isinstance(item, Lost):
                if self._gap is None:
                    self._gap = self._last_sample()
            elif item.channel == self.channel_id():
                block = self._signals(item.data, decode)
                if decode and block is not None:
                    yield block
            elif self._is_events(item.channel):
                self.events.extend(_decode_events(self.path, item.data))
        if self._gap is not None:
            self.missing.append((self._gap[0], math.inf))
            self._gap = None

    def _signals(self, data: bytes, decode: bool) -> _Block | None:
        """A ~/signals message: decoded if asked, or if it ends a gap."""
        block = _decode_signals(self.path, data) if decode or self._gap is not None else None
        if self._gap is not None and block is not None:
            last, period = self._gap
            t = _times(self.path, block)
            if period is None and len(t) > 1:
                period = float(t[1] - t[0])
            first = float(t[0])
            self._gap = None
            if math.isinf(last):
                if first > 0.0:  # recordings start at t = 0 s
                    self.missing.append((last, first))
            elif period is None or first - last > 1.5 * period:
                self.missing.append((last, first))
        self._last, self._last_block = data, block
        return block

    def _last_sample(self) -> tuple[float, float | None]:
        """(time of the last sample read, s (-inf: none); the sample period, s (None: unknown))."""
        if self._last is None:
            return -math.inf, None
        block = self._last_block if self._last_block is not None else _decode_signals(self.path, self._last)
        t = _times(self.path, block)
        return float(t[-1]), float(t[-1] - t[-2]) if len(t) > 1 else None
