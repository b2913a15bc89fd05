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

The file is read linearly, one compressed chunk at a time, and nothing is used before it is
checked (:mod:`gear_rig_sim.recording.mcapfile` says what the writer stores): the footer and
summary against the footer's CRC32, each chunk's records, once decompressed, against the chunk's
CRC32, the data section against the data end's, each metadata record against its own; record
lengths must fit, and chunk headers, the chunk index and message times must agree. Files whose
writer computed no CRC (0) are read without that check.

A file that did not finish (the recording process was killed) has no summary; a damaged one
fails a check. :func:`load` raises :class:`~gear_rig_sim.errors.DatasetError` for either (for a
damaged chunk naming its byte offset and time range); ``allow_truncated=True`` reads the
complete, intact chunks and says what it could not read: :attr:`Dataset.missing` (the time
ranges whose samples were lost) and :attr:`Dataset.problems`. Samples are never returned
altered, and a damaged ``gear_rig_sim`` metadata record is always an error. Every failure of
the reader is a DatasetError naming the file, in one line.
"""

from __future__ import annotations

import bisect
import math
import os
import struct
import zlib
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import IO, Any

import numpy as np
import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Header,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

from gear_rig_sim.errors import DatasetError
from gear_rig_sim.model.params import Parameters, from_flat
from gear_rig_sim.recording.mcapfile import METADATA_CRC_KEY, metadata_crc
from gear_rig_sim.recording.rosbag2 import METADATA_NAME, parse_run_metadata
from gear_rig_sim.ros.messages import TOPICS, TYPESTORE, signals_block

SIGNALS_TYPE = TOPICS["signals"].msgtype
#: The rig's ``~/signals`` topic: any namespace, this last name.
SIGNALS_NAME = TOPICS["signals"].name.rsplit("/", 1)[-1]

_MAGIC = b"\x89MCAP0\r\n"
_RECORD = struct.Struct("<BQ")  # opcode, length of the body
_FOOTER = struct.Struct("<BQQQI")  # opcode, length, summary start, summary offset start, CRC
_DATA_END = struct.Struct("<BQI")  # opcode, length, data section CRC
_CHUNK = struct.Struct("<QQQII")  # start, end (ns), uncompressed size, CRC, compression name length
_MESSAGE = struct.Struct("<HIQQ")  # channel, sequence, log time, publish time (ns)
#: A zstd chunk's compression field (length, name), this many bytes into the chunk record.
_ZSTD_NAME = b"\x04\x00\x00\x00zstd"
_ZSTD_NAME_AT = _RECORD.size + 28
_LIMIT = 4 * 2**30  # largest record or uncompressed chunk accepted, bytes (as mcap's reader)
_SCAN_BYTES = 1 << 20  # window of the search for the next chunk after a damaged record, bytes
_NS = 1e-9  # s per ns

_Block = tuple[tuple[str, ...], np.ndarray]  # channel names, data[channel, sample]

_PARSERS: dict[int, Callable[[Any], Any]] = {
    Opcode.HEADER: Header.read,
    Opcode.SCHEMA: Schema.read,
    Opcode.CHANNEL: Channel.read,
    Opcode.MESSAGE_INDEX: MessageIndex.read,
    Opcode.METADATA: Metadata.read,
    Opcode.ATTACHMENT: Attachment.read,
    Opcode.DATA_END: DataEnd.read,
    Opcode.STATISTICS: Statistics.read,
    Opcode.CHUNK_INDEX: ChunkIndex.read,
    Opcode.ATTACHMENT_INDEX: AttachmentIndex.read,
    Opcode.METADATA_INDEX: MetadataIndex.read,
    Opcode.SUMMARY_OFFSET: SummaryOffset.read,
}
_SUMMARY_RECORDS = {
    Opcode.SCHEMA,
    Opcode.CHANNEL,
    Opcode.STATISTICS,
    Opcode.CHUNK_INDEX,
    Opcode.ATTACHMENT_INDEX,
    Opcode.METADATA_INDEX,
    Opcode.SUMMARY_OFFSET,
}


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
    """

    path: Path
    complete: bool
    parameters: dict[str, Any]
    labels: dict[str, str]
    info: dict[str, str]
    missing: list[tuple[float, float]] = field(default_factory=list)
    problems: list[str] = field(default_factory=list)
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
        reader = _Pass(self.path, allow_damage=not self.complete)
        blocks = reader.blocks(decode=True)
        while True:
            with _reading(self.path):
                block = next(blocks, None)
                if block is None and reader.missing != self.missing:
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
    with _reading(path):
        _check_file(path, allow_truncated)
        reader = _Pass(path, allow_damage=allow_truncated)
        blocks = list(reader.blocks(decode=not lazy))
        if reader.run_record is None:
            damage = f" (the file is damaged: {reader.problems[0]})" if reader.problems else ""
            raise DatasetError(
                f"{path}: no intact '{METADATA_NAME}' metadata record: not a gear_rig_sim recording{damage}"
            )
        parameters, labels, info = parse_run_metadata(reader.run_record)
        if reader.signals_id is None:
            topics = ", ".join(sorted(c.topic for c in reader.channels.values())) or "none"
            raise DatasetError(f"{path}: no ~/signals topic ({SIGNALS_TYPE}); topics: {topics}")
        dataset = Dataset(path, reader.complete, parameters, labels, info, reader.missing, reader.problems)
        if not lazy:
            dataset._samples = _join(path, blocks, reader.complete)
    return dataset


def _check_file(path: Path, allow_truncated: bool) -> bool:
    """Whether the file ends with the MCAP magic (raises if it is no MCAP file at all, or
    lacks the closing magic and ``allow_truncated`` is false)."""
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
            f"{path}: truncated MCAP file (no closing magic: the recording did not finish, or the end of the "
            "file is damaged); load(path, allow_truncated=True) reads its complete chunks"
        )
    return complete


@contextmanager
def _reading(path: Path) -> Iterator[None]:
    """Any failure inside becomes one DatasetError line naming the file."""
    try:
        yield
    except DatasetError:
        raise
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read ({exc.strerror or _line(exc)})") from None
    except Exception as exc:  # noqa: BLE001 - every failure of the reader is a DatasetError
        raise DatasetError(f"{path}: unreadable ({type(exc).__name__}: {_line(exc)})") from None


def _line(exc: BaseException) -> str:
    return _one_line(str(exc)) or type(exc).__name__


def _one_line(text: str) -> str:
    return " ".join(text.split())


def _join(path: Path, blocks: list[_Block], complete: bool) -> dict[str, np.ndarray]:
    """All the ~/signals blocks as one array per channel."""
    if not blocks:
        where = "the file" if complete else "the complete chunks of the truncated file"
        raise DatasetError(f"{path}: {where} hold no ~/signals samples")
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
        raise DatasetError(f"{path}: a ~/signals message does not decode ({_line(exc)})") from None


def _times(path: Path, block: _Block) -> np.ndarray:
    names, data = block
    if "t" not in names or data.shape[1] == 0:
        raise DatasetError(f"{path}: a ~/signals message has no 't' samples")
    return np.asarray(data[names.index("t")])


class _Damage(Exception):
    """Bytes that cannot be trusted: ``times`` is the (start, end) ns a chunk header claims."""

    def __init__(self, reason: str, times: tuple[int, int] | None = None) -> None:
        super().__init__(reason)
        self.times = times


class _Cut(Exception):
    """A record runs past the end of the file (truncated there, or its length is damaged)."""


class _Strict(ReadDataStream):
    """A record body's fields; none may run past its end."""

    def read(self, length: int) -> bytes:
        data: bytes = super().read(length)
        if len(data) != length:
            raise _Damage("a field runs past the end of its record")
        return data


def _parse(opcode: int, body: bytes) -> Any:
    """One record from its body: every field inside it, nothing left over."""
    parse = _PARSERS.get(opcode)
    if parse is None:
        raise _Damage(f"unexpected record (opcode 0x{opcode:02x})")
    name = Opcode(opcode).name.lower()
    stream = _Strict(BytesIO(body))
    try:
        record = parse(stream)
    except _Damage as exc:
        raise _Damage(f"{name} record: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - the record classes raise many kinds on bad bytes
        raise _Damage(f"{name} record does not parse ({type(exc).__name__}: {_line(exc)})") from None
    if stream.count != len(body):
        raise _Damage(f"{name} record: {len(body) - stream.count} bytes after its fields")
    if opcode == Opcode.ATTACHMENT:
        (stored,) = struct.unpack_from("<I", body, len(body) - 4)
        if stored and zlib.crc32(body[:-4]) != stored:
            raise _Damage(f"attachment {record.name!r}: CRC mismatch")
    return record


def _decompress(path: Path, compression: str, data: bytes, size: int) -> bytes:
    """A chunk's records (``size`` bytes) from its compressed data."""
    if compression == "":
        return data
    if compression == "zstd":
        try:
            declared = zstandard.frame_content_size(data)
            if declared not in (-1, size):
                raise _Damage(f"its zstd frame holds {declared} bytes, its header says {size}")
            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size, allow_extra_data=False)
        except zstandard.ZstdError as exc:
            raise _Damage(f"zstd decompression failed ({_line(exc)})") from None
    if compression == "lz4":
        raise DatasetError(f"{path}: lz4-compressed chunks are not supported (gear_rig_sim writes zstd)")
    raise _Damage(f"unknown compression {compression!r}")


@dataclass(frozen=True)
class _Summary:
    """What the checked summary says of the data section."""

    data_end: int  #: offset of the data end record
    data_crc: int  #: the data end's CRC of the data section (0: not computed)
    channels: dict[int, Channel]
    chunks: dict[int, ChunkIndex]  #: by chunk offset
    starts: list[int]  #: sorted offsets of the data section records the summary locates


class _Pass:
    """One pass over a recording: every record checked, the ~/signals blocks yielded in order.

    With ``allow_damage`` a damaged chunk is skipped and reported (:attr:`missing`,
    :attr:`problems`), else any damage raises DatasetError. A finished file whose summary is
    intact is read along its chunk index; otherwise the data section is read linearly, and
    after a damaged record the reading resumes at the next zstd chunk found.
    """

    def __init__(self, path: Path, allow_damage: bool) -> None:
        self.path = path
        self.allow = allow_damage
        self.complete = True
        self.missing: list[tuple[float, float]] = []
        self.problems: list[str] = []
        self.run_record: dict[str, str] | None = None
        self.channels: dict[int, Channel] = {}
        self.signals_id: int | None = None
        self._f: IO[bytes] | None = None
        self._size = 0
        self._finished = False  # the file ends with the closing magic
        self._signed = False  # the writer stored CRCs (of the data section or of a chunk)
        self._run_at = -1  # offset of the run's metadata record
        self._unsigned: list[tuple[int, str]] = []  # metadata records without their CRC
        self._last: bytes | None = None  # the last ~/signals message read (CDR)
        self._last_block: _Block | None = None  # ... decoded, if it was
        self._gap: tuple[float, float | None] | None = None  # open gap: (last sample, s; period, s)

    # -- the pass --------------------------------------------------------------------------

    def blocks(self, decode: bool) -> Iterator[_Block]:
        """The ~/signals blocks in file order (none unless ``decode``); the attributes are
        final once it is exhausted."""
        with self.path.open("rb") as f:
            self._f = f
            self._size = os.fstat(f.fileno()).st_size
            summary = self._summary()
            yield from self._data_section(summary, decode)
        if self._gap is not None:
            self.missing.append((self._gap[0], math.inf))
            self._gap = None
        if self._signed:
            for offset, name in self._unsigned:
                if offset == self._run_at:
                    raise DatasetError(
                        f"{self.path}: the '{METADATA_NAME}' metadata record at byte {offset} is damaged "
                        "(its CRC is missing): the run's parameters cannot be trusted"
                    )
                self._problem(offset, f"metadata record {name!r} has lost its CRC")

    def _data_section(self, summary: _Summary | None, decode: bool) -> Iterator[_Block]:
        end = summary.data_end if summary is not None else self._size
        crc = zlib.crc32(_MAGIC)
        intact = True  # every byte so far read in order (the data section CRC applies)
        visited: set[int] = set()
        pos = len(_MAGIC)
        while pos < end:
            index = summary.chunks.get(pos) if summary is not None else None
            if index is not None:
                visited.add(pos)
            gap = summary is None or index is not None  # samples may be lost with a damage here
            try:
                head, opcode, body = self._record(pos, end, summary)
            except _Cut:
                following = self._next_chunk(pos)
                if following is None and not self._finished:
                    self.complete = False  # the file did not finish: its tail is cut
                    return
                self._damaged(pos, "its length runs past the end of the file", None, gap=True)
                if following is None:
                    return
                pos, intact = following, False
                continue
            except _Damage as exc:
                self._damaged(pos, str(exc), index, gap=gap)
                pos, intact = self._resume(pos, summary), False
                continue
            before = crc
            if intact:
                crc = zlib.crc32(body, zlib.crc32(head, crc))
            if opcode == Opcode.CHUNK:
                try:
                    if summary is not None and index is None:
                        raise _Damage("a chunk the chunk index does not list")
                    items = self._chunk(pos, body, index)
                except _Damage as exc:
                    self._damaged(pos, str(exc), index, gap=gap, times=exc.times)
                    if summary is None:
                        pos, intact = self._resume(pos, summary), False
                    else:
                        pos += len(head) + len(body)
                    continue
                for item in items:
                    if isinstance(item, Channel):
                        self._channel(pos, item)
                    elif isinstance(item, tuple) and item[0] == self.signals_id:
                        block = self._signals(item[1], decode)
                        if decode and block is not None:
                            yield block
            elif opcode == Opcode.DATA_END and summary is None:
                (stored,) = struct.unpack("<I", body[:4]) if len(body) >= 4 else (0,)
                self._check_data_crc(pos, stored, before if intact and not self.problems else None)
                return
            else:
                try:
                    self._other(pos, opcode, body)
                except _Damage as exc:
                    self._damaged(pos, str(exc), index, gap=gap)
                    pos, intact = self._resume(pos, summary), False
                    continue
            pos += len(head) + len(body)
        if summary is None:
            if self._finished:
                self._problem(end, "no data end record")
            return
        self._check_data_crc(summary.data_end, summary.data_crc, crc if intact and not self.problems else None)
        for offset, index in summary.chunks.items():
            if offset not in visited:
                self._damaged(offset, "not found in the data section", index, gap=True)

    def _record(self, pos: int, end: int, summary: _Summary | None) -> tuple[bytes, int, bytes]:
        """(opcode and length bytes, opcode, body) of the record at ``pos``."""
        head = self._read(pos, _RECORD.size, exact=False)
        if len(head) < _RECORD.size:
            if summary is None:
                raise _Cut()
            raise _Damage("a record runs past the data section")
        opcode, length = _RECORD.unpack(head)
        if length > end - pos - len(head):
            if summary is None:
                raise _Cut()
            raise _Damage(f"record length {length} runs past the data section")
        if length > _LIMIT:
            raise _Damage(f"record length {length} is implausible")
        if summary is not None:
            after = bisect.bisect_right(summary.starts, pos)
            if after < len(summary.starts) and summary.starts[after] < pos + len(head) + length:
                raise _Damage(f"record length {length} runs over the record at byte {summary.starts[after]}")
        return head, opcode, self._read(pos + len(head), length)

    def _resume(self, pos: int, summary: _Summary | None) -> int:
        """Where to go on after a damaged record at ``pos``: the next record the summary
        locates, or (no summary) the next zstd chunk (the end when none is found)."""
        if summary is not None:
            after = bisect.bisect_right(summary.starts, pos)
            return summary.starts[after] if after < len(summary.starts) else summary.data_end
        following = self._next_chunk(pos)
        return self._size if following is None else following

    def _next_chunk(self, pos: int) -> int | None:
        """Offset of the next record after ``pos`` that looks like a zstd chunk (None: none)."""
        at = pos + 1 + _ZSTD_NAME_AT
        while at < self._size:
            window = self._read(at, _SCAN_BYTES + len(_ZSTD_NAME) - 1, exact=False)
            found = window.find(_ZSTD_NAME)
            while found >= 0:
                candidate = at + found - _ZSTD_NAME_AT
                if self._read(candidate, 1) == bytes([Opcode.CHUNK]):
                    return candidate
                found = window.find(_ZSTD_NAME, found + 1)
            at += _SCAN_BYTES
        return None

    # -- records -----------------------------------------------------------------------------

    def _summary(self) -> _Summary | None:
        """The summary, checked (None: the file did not finish, or the summary is damaged)."""
        size = self._size
        footer_at = size - len(_MAGIC) - _FOOTER.size
        self._finished = size >= 2 * len(_MAGIC) and self._read(size - len(_MAGIC), len(_MAGIC)) == _MAGIC
        if not self._finished:
            self.complete = False
            return None
        try:
            if footer_at < len(_MAGIC) + _DATA_END.size:
                raise _Damage("the file is too short for a footer")
            return self._read_summary(footer_at)
        except _Damage as exc:
            self._problem(footer_at, f"damaged summary or footer ({exc}); the chunks are read without the index")
            return None

    def _read_summary(self, footer_at: int) -> _Summary:
        footer = self._read(footer_at, _FOOTER.size)
        opcode, length, start, offsets_start, stored = _FOOTER.unpack(footer)
        if opcode != Opcode.FOOTER or length != _FOOTER.size - _RECORD.size:
            raise _Damage("no footer record before the closing magic")
        if start and not len(_MAGIC) + _DATA_END.size <= start <= footer_at:
            raise _Damage(f"summary start {start} out of range")
        if offsets_start and not start <= offsets_start <= footer_at:
            raise _Damage(f"summary offset start {offsets_start} out of range")
        data_end = (start or footer_at) - _DATA_END.size
        summary = self._read(start, footer_at - start) if start else b""
        if stored:
            computed = zlib.crc32(footer[:-4], zlib.crc32(summary))
            if computed != stored:
                raise _Damage(f"summary CRC mismatch (stored 0x{stored:08x}, computed 0x{computed:08x})")
        channels: dict[int, Channel] = {}
        chunks: list[ChunkIndex] = []
        starts: set[int] = {data_end}
        chunk_count: int | None = None
        pos = 0
        while pos < len(summary):
            if len(summary) - pos < _RECORD.size:
                raise _Damage("a summary record is cut short")
            opcode, length = _RECORD.unpack_from(summary, pos)
            body = summary[pos + _RECORD.size : pos + _RECORD.size + length]
            if len(body) != length or opcode not in _SUMMARY_RECORDS:
                raise _Damage(f"bad summary record at byte {start + pos}")
            record = _parse(opcode, body)
            if isinstance(record, Channel):
                channels[record.id] = record
            elif isinstance(record, ChunkIndex):
                chunks.append(record)
                starts.add(record.chunk_start_offset)
                starts.add(record.chunk_start_offset + record.chunk_length)
                starts.update(record.message_index_offsets.values())
            elif isinstance(record, MetadataIndex | AttachmentIndex):
                starts.add(record.offset)
            elif isinstance(record, Statistics):
                chunk_count = record.chunk_count
            pos += _RECORD.size + length
        if chunk_count is not None and chunk_count != len(chunks):
            raise _Damage(f"the statistics count {chunk_count} chunks, the index {len(chunks)}")
        previous = len(_MAGIC)
        for index in sorted(chunks, key=lambda c: c.chunk_start_offset):
            offset, length = index.chunk_start_offset, index.chunk_length
            if offset < previous or offset + length > data_end or index.message_start_time > index.message_end_time:
                raise _Damage(f"chunk index entry for byte {offset} out of range")
            previous = offset + length
        if any(not len(_MAGIC) <= s <= data_end for s in starts):
            raise _Damage("an index points outside the data section")
        opcode, length, data_crc = _DATA_END.unpack(self._read(data_end, _DATA_END.size))
        if opcode != Opcode.DATA_END or length != _DATA_END.size - _RECORD.size:
            raise _Damage("no data end record before the summary")
        self._signed = self._signed or data_crc != 0
        by_offset = {c.chunk_start_offset: c for c in chunks}
        for channel in channels.values():
            self._channel(start, channel)
        return _Summary(data_end, data_crc, channels, by_offset, sorted(starts))

    def _chunk(self, pos: int, body: bytes, index: ChunkIndex | None) -> list[Channel | tuple[int, bytes]]:
        """A chunk's channels and (channel, CDR) messages, in order, once every check passed."""
        if len(body) < _CHUNK.size + 8:
            raise _Damage("its header is cut short")
        start, end, size, stored, name_length = _CHUNK.unpack_from(body)
        times = (start, end)
        data_at = _CHUNK.size + name_length + 8
        if data_at > len(body):
            raise _Damage(f"compression name length {name_length} runs past the record", times)
        try:
            compression = body[_CHUNK.size : _CHUNK.size + name_length].decode("ascii")
        except UnicodeDecodeError:
            raise _Damage("its compression name is not text", times) from None
        (data_length,) = struct.unpack_from("<Q", body, data_at - 8)
        if data_at + data_length != len(body):
            raise _Damage(f"its data length {data_length} does not fit the record", times)
        if index is not None:
            if (
                index.chunk_length != _RECORD.size + len(body)
                or index.compressed_size != data_length
                or index.uncompressed_size != size
                or index.compression != compression
            ):
                raise _Damage("its header disagrees with the chunk index", times)
            if (start, end) != (index.message_start_time, index.message_end_time):
                self._problem(pos, "the chunk header's times disagree with the chunk index")
            start, end = index.message_start_time, index.message_end_time
        if size > _LIMIT or start > end:
            raise _Damage(f"implausible header (size {size} bytes, times {start} to {end} ns)", times)
        raw = _decompress(self.path, compression, body[data_at:], size)
        if len(raw) != size:
            raise _Damage(f"{len(raw)} bytes decompressed, its header says {size}", times)
        if stored:
            computed = zlib.crc32(raw)
            if computed != stored:
                raise _Damage(f"CRC mismatch (stored 0x{stored:08x}, computed 0x{computed:08x})", times)
            self._signed = True
        elif self._signed:
            raise _Damage("its CRC is missing (the file's other CRCs are there)", times)
        items: list[Channel | tuple[int, bytes]] = []
        p = 0
        while p < size:
            if size - p < _RECORD.size:
                raise _Damage(f"a record at byte {p} of its data is cut short", times)
            opcode, length = _RECORD.unpack_from(raw, p)
            body_at = p + _RECORD.size
            if length > size - body_at:
                raise _Damage(f"a record length at byte {p} of its data runs past it", times)
            if opcode == Opcode.MESSAGE:
                if length < _MESSAGE.size:
                    raise _Damage(f"a message at byte {p} of its data is too short", times)
                channel_id, _, log_ns, _ = _MESSAGE.unpack_from(raw, body_at)
                if not start <= log_ns <= end:
                    raise _Damage(f"a message logged at {log_ns * _NS:.9g} s lies outside the chunk's times", times)
                items.append((channel_id, raw[body_at + _MESSAGE.size : body_at + length]))
            elif opcode in (Opcode.SCHEMA, Opcode.CHANNEL):
                try:
                    record = _parse(opcode, raw[body_at : body_at + length])
                except _Damage as exc:
                    raise _Damage(str(exc), times) from None
                if isinstance(record, Channel):
                    items.append(record)
            else:
                raise _Damage(f"unexpected record (opcode 0x{opcode:02x}) in its data", times)
            p = body_at + length
        return items

    def _other(self, pos: int, opcode: int, body: bytes) -> None:
        """A data section record outside chunks."""
        if (opcode == Opcode.HEADER) != (pos == len(_MAGIC)):
            raise _Damage("the header must be the first record, and only it")
        if opcode not in (Opcode.HEADER, Opcode.SCHEMA, Opcode.CHANNEL, Opcode.METADATA, Opcode.ATTACHMENT,
                          Opcode.MESSAGE_INDEX):
            raise _Damage(f"unexpected record (opcode 0x{opcode:02x}) in the data section")
        record = _parse(opcode, body)
        if isinstance(record, Channel):
            self._channel(pos, record)
        elif isinstance(record, Metadata):
            self._metadata(pos, record)

    def _channel(self, pos: int, channel: Channel) -> None:
        known = self.channels.get(channel.id)
        if known is not None:
            if known != channel:
                self._problem(pos, f"channel {channel.id} is recorded twice, differently")
            return
        self.channels[channel.id] = channel
        if self.signals_id is None and channel.topic.rsplit("/", 1)[-1] == SIGNALS_NAME:
            self.signals_id = channel.id

    def _metadata(self, pos: int, record: Metadata) -> None:
        pairs = dict(record.metadata)
        stored = pairs.pop(METADATA_CRC_KEY, None)
        run = record.name == METADATA_NAME and self.run_record is None
        if stored is not None and stored != metadata_crc(record.name, pairs):
            if run:
                raise DatasetError(
                    f"{self.path}: the '{METADATA_NAME}' metadata record at byte {pos} is damaged "
                    "(CRC mismatch): the run's parameters cannot be trusted"
                )
            self._problem(pos, f"metadata record {record.name!r}: CRC mismatch")
            return
        if stored is None:
            self._unsigned.append((pos, record.name))
        if run:
            self.run_record, self._run_at = pairs, pos

    def _signals(self, data: bytes, decode: bool) -> _Block | None:
        """A ~/signals message of an intact chunk: decoded if asked, or if it ends a gap."""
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

    def _check_data_crc(self, pos: int, stored: int, computed: int | None) -> None:
        if stored:
            self._signed = True
        if stored and computed is not None and computed != stored:
            self._problem(pos, f"data section CRC mismatch (stored 0x{stored:08x}, computed 0x{computed:08x})")

    # -- damage ------------------------------------------------------------------------------

    def _problem(self, pos: int, what: str) -> None:
        """Damage that costs no samples: an error, or (allowed) a line of :attr:`problems`."""
        what = f"byte {pos}: {_one_line(what)}"
        if not self.allow:
            raise DatasetError(
                f"{self.path}: corrupt MCAP file at {what}; load(path, allow_truncated=True) reads what is intact"
            )
        self.problems.append(what)
        self.complete = False

    def _damaged(
        self,
        pos: int,
        reason: str,
        index: ChunkIndex | None,
        *,
        gap: bool,
        times: tuple[int, int] | None = None,
    ) -> None:
        """A damaged record at ``pos``, a chunk if ``index`` or ``times`` say so; ``gap``: the
        samples after the last one read may be lost with it."""
        if index is not None:
            times = (index.message_start_time, index.message_end_time)
        if times is not None:
            claim = "" if index is not None else "its header says "
            where = f"chunk at byte {pos} ({claim}t = {times[0] * _NS:.9g} s to {times[1] * _NS:.9g} s)"
        else:
            where = f"record at byte {pos}"
        what = f"damaged {where}: {_one_line(reason)}"
        if not self.allow:
            raise DatasetError(
                f"{self.path}: corrupt MCAP file: {what}; load(path, allow_truncated=True) reads the intact chunks"
            )
        self.problems.append(what)
        self.complete = False
        if gap and self._gap is None:
            self._gap = self._last_sample()

    def _last_sample(self) -> tuple[float, float | None]:
        """(time of the last sample read, s (-inf: none); the sample period, s (None: unknown))."""
        if self._last is None:
            return -math.inf, None
        block = self._last_block if self._last_block is not None else _decode_signals(self.path, self._last)
        t = _times(self.path, block)
        return float(t[-1]), float(t[-1] - t[-2]) if len(t) > 1 else None

    # -- bytes -------------------------------------------------------------------------------

    def _read(self, offset: int, length: int, exact: bool = True) -> bytes:
        assert self._f is not None
        self._f.seek(offset)
        data = self._f.read(length)
        if exact and len(data) != length:
            raise _Damage(f"the file ends within {length} bytes at byte {offset}")
        return data
