"""Checked reading of MCAP files: one pass that uses nothing before it is checked.

The counterpart of the writer :mod:`gear_rig_sim.recording.mcapfile` (which says what it
stores). :class:`McapFileReader` reads a file linearly, one compressed chunk at a time, and
yields the messages of the intact chunks in file order (:class:`Message`: channel id, log time
in ns, payload), with a :class:`Lost` marker where damaged records may have held messages. It
checks the footer and summary against the footer's CRC32, each chunk's records, once
decompressed, against the chunk's CRC32, the data section against the data end's, each
attachment and metadata record against its own; record lengths must fit, and chunk headers,
the chunk index and message times must agree. Files whose writer computed no CRC (0) are read
without that check. The caller checks the leading magic.

Damage raises :class:`~gear_rig_sim.errors.DatasetError`, or with ``allow_damage`` is reported
as data: :attr:`McapFileReader.problems`, :attr:`McapFileReader.complete` and the
:class:`Lost` markers. A file that did not finish has no summary: its data section is read
linearly, and after a damaged record the reading resumes at the next zstd chunk found. Every
other failure inside :func:`reading` becomes one DatasetError line naming the file.
"""

from __future__ import annotations

import bisect
import os
import struct
import zlib
from collections.abc import Callable, Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from io import BytesIO
from pathlib import Path
from typing import IO, Any, NamedTuple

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
from gear_rig_sim.recording.mcapfile import MAGIC, METADATA_CRC_KEY, metadata_crc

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


class Message(NamedTuple):
    """A message of an intact chunk."""

    channel: int  #: the channel id
    log_ns: int  #: log time, ns
    data: bytes  #: the payload (CDR for ROS 2 channels)


@dataclass(frozen=True)
class Lost:
    """Damage at byte ``offset`` of the file: messages may be missing here."""

    offset: int


@contextmanager
def reading(path: Path) -> Iterator[None]:
    """Any failure inside becomes one DatasetError line naming the file."""
    try:
        yield
    except DatasetError:
        raise
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read ({exc.strerror or exc_line(exc)})") from None
    except Exception as exc:  # noqa: BLE001 - every failure of the reader is a DatasetError
        raise DatasetError(f"{path}: unreadable ({type(exc).__name__}: {exc_line(exc)})") from None


def exc_line(exc: BaseException) -> str:
    """The exception's message on one line (its type name when it has none)."""
    return _one_line(str(exc)) or type(exc).__name__


def _one_line(text: str) -> str:
    return " ".join(text.split())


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
        raise _Damage(f"{name} record does not parse ({type(exc).__name__}: {exc_line(exc)})") from None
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
            raise _Damage(f"zstd decompression failed ({exc_line(exc)})") from None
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


class McapFileReader:
    """One checked pass over an MCAP file (an instance reads it once, by :meth:`messages`).

    Args:
        path: the file.
        allow_damage: skip and report damaged records, else any damage raises DatasetError.
        vital: metadata record names whose first record must be intact even with
            ``allow_damage``, each with what it holds (for the error message).

    The attributes are final once :meth:`messages` is exhausted:

    Attributes:
        complete: True only for a finished file that passed every check.
        problems: one line per damage found (byte offset, what); empty for an intact file.
        channels: the channels by id, in the order they were found.
        metadata: by name, the pairs of the first metadata record of that name whose CRC
            matches or is absent (the :data:`~gear_rig_sim.recording.mcapfile.METADATA_CRC_KEY`
            pair removed).
    """

    def __init__(self, path: Path, *, allow_damage: bool, vital: Mapping[str, str] | None = None) -> None:
        self.path = path
        self._allow = allow_damage
        self.complete = True
        self.problems: list[str] = []
        self.channels: dict[int, Channel] = {}
        self.metadata: dict[str, dict[str, str]] = {}
        self._vital = dict(vital or {})
        self._f: IO[bytes] | None = None
        self._size = 0
        self._finished = False  # the file ends with the closing magic
        self._signed = False  # the writer stored CRCs (of the data section or of a chunk)
        self._kept_at: dict[str, int] = {}  # offset of each record of :attr:`metadata`
        self._unsigned: list[tuple[int, str]] = []  # metadata records without their CRC

    def messages(self) -> Iterator[Message | Lost]:
        """The messages of the intact chunks in file order, and a :class:`Lost` after each
        damage that may have cost messages."""
        with self.path.open("rb") as f:
            self._f = f
            self._size = os.fstat(f.fileno()).st_size
            summary = self._summary()
            yield from self._data_section(summary)
        if self._signed:
            for offset, name in self._unsigned:
                if name in self._vital and self._kept_at[name] == offset:
                    raise self._vital_damage(offset, name, "its CRC is missing")
                self._problem(offset, f"metadata record {name!r} has lost its CRC")

    # -- the pass --------------------------------------------------------------------------

    def _data_section(self, summary: _Summary | None) -> Iterator[Message | Lost]:
        end = summary.data_end if summary is not None else self._size
        crc = zlib.crc32(MAGIC)
        intact = True  # every byte so far read in order (the data section CRC applies)
        visited: set[int] = set()
        pos = len(MAGIC)
        while pos < end:
            index = summary.chunks.get(pos) if summary is not None else None
            if index is not None:
                visited.add(pos)
            gap = summary is None or index is not None  # messages may be lost with a damage here
            try:
                head, opcode, body = self._record(pos, end, summary)
            except _Cut:
                following = self._next_chunk(pos)
                if following is None and not self._finished:
                    self.complete = False  # the file did not finish: its tail is cut
                    return
                yield from self._damaged(pos, "its length runs past the end of the file", None, gap=True)
                if following is None:
                    return
                pos, intact = following, False
                continue
            except _Damage as exc:
                yield from self._damaged(pos, str(exc), index, gap=gap)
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
                    yield from self._damaged(pos, str(exc), index, gap=gap, times=exc.times)
                    if summary is None:
                        pos, intact = self._resume(pos, summary), False
                    else:
                        pos += len(head) + len(body)
                    continue
                for item in items:
                    if isinstance(item, Channel):
                        self._channel(pos, item)
                    else:
                        yield item
            elif opcode == Opcode.DATA_END and summary is None:
                (stored,) = struct.unpack("<I", body[:4]) if len(body) >= 4 else (0,)
                self._check_data_crc(pos, stored, before if intact and not self.problems else None)
                return
            else:
                try:
                    self._other(pos, opcode, body)
                except _Damage as exc:
                    yield from self._damaged(pos, str(exc), index, gap=gap)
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
                yield from self._damaged(offset, "not found in the data section", index, gap=True)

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
        footer_at = size - len(MAGIC) - _FOOTER.size
        self._finished = size >= 2 * len(MAGIC) and self._read(size - len(MAGIC), len(MAGIC)) == MAGIC
        if not self._finished:
            self.complete = False
            return None
        try:
            if footer_at < len(MAGIC) + _DATA_END.size:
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
        if start and not len(MAGIC) + _DATA_END.size <= start <= footer_at:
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
        previous = len(MAGIC)
        for index in sorted(chunks, key=lambda c: c.chunk_start_offset):
            offset, length = index.chunk_start_offset, index.chunk_length
            if offset < previous or offset + length > data_end or index.message_start_time > index.message_end_time:
                raise _Damage(f"chunk index entry for byte {offset} out of range")
            previous = offset + length
        if any(not len(MAGIC) <= s <= data_end for s in starts):
            raise _Damage("an index points outside the data section")
        opcode, length, data_crc = _DATA_END.unpack(self._read(data_end, _DATA_END.size))
        if opcode != Opcode.DATA_END or length != _DATA_END.size - _RECORD.size:
            if not stored:
                raise _Damage("no data end record before the summary")
            # The summary's own CRC vouches for it and its index: only the data section's CRC is lost.
            self._problem(data_end, "damaged data end record (the data section's CRC cannot be checked)")
            data_crc = 0
        self._signed = self._signed or data_crc != 0
        by_offset = {c.chunk_start_offset: c for c in chunks}
        for channel in channels.values():
            self._channel(start, channel)
        return _Summary(data_end, data_crc, channels, by_offset, sorted(starts))

    def _chunk(self, pos: int, body: bytes, index: ChunkIndex | None) -> list[Channel | Message]:
        """A chunk's channels and messages, in order, once every check passed."""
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
        items: list[Channel | Message] = []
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
                items.append(Message(channel_id, log_ns, raw[body_at + _MESSAGE.size : body_at + length]))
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
        if (opcode == Opcode.HEADER) != (pos == len(MAGIC)):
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

    def _metadata(self, pos: int, record: Metadata) -> None:
        pairs = dict(record.metadata)
        stored = pairs.pop(METADATA_CRC_KEY, None)
        first = record.name not in self.metadata
        if stored is not None and stored != metadata_crc(record.name, pairs):
            if first and record.name in self._vital:
                raise self._vital_damage(pos, record.name, "CRC mismatch")
            self._problem(pos, f"metadata record {record.name!r}: CRC mismatch")
            return
        if stored is None:
            self._unsigned.append((pos, record.name))
        if first:
            self.metadata[record.name], self._kept_at[record.name] = pairs, pos

    def _check_data_crc(self, pos: int, stored: int, computed: int | None) -> None:
        if stored:
            self._signed = True
        if stored and computed is not None and computed != stored:
            self._problem(pos, f"data section CRC mismatch (stored 0x{stored:08x}, computed 0x{computed:08x})")

    # -- damage ------------------------------------------------------------------------------

    def _problem(self, pos: int, what: str) -> None:
        """Damage that costs no messages: an error, or (allowed) a line of :attr:`problems`."""
        what = f"byte {pos}: {_one_line(what)}"
        self._report(what, f"corrupt MCAP file at {what}; load(path, allow_truncated=True) reads what is intact")

    def _damaged(
        self,
        pos: int,
        reason: str,
        index: ChunkIndex | None,
        *,
        gap: bool,
        times: tuple[int, int] | None = None,
    ) -> Iterator[Lost]:
        """A damaged record at ``pos``, a chunk if ``index`` or ``times`` say so; ``gap``:
        messages may be lost with it (then yields a :class:`Lost`)."""
        if index is not None:
            times = (index.message_start_time, index.message_end_time)
        if times is not None:
            claim = "" if index is not None else "its header says "
            where = f"chunk at byte {pos} ({claim}t = {times[0] * _NS:.9g} s to {times[1] * _NS:.9g} s)"
        else:
            where = f"record at byte {pos}"
        what = f"damaged {where}: {_one_line(reason)}"
        self._report(what, f"corrupt MCAP file: {what}; load(path, allow_truncated=True) reads the intact chunks")
        if gap:
            yield Lost(pos)

    def _report(self, what: str, error: str) -> None:
        """Damage: ``what`` a line of :attr:`problems` if allowed, else ``error`` raised."""
        if not self._allow:
            raise DatasetError(f"{self.path}: {error}")
        self.problems.append(what)
        self.complete = False

    def _vital_damage(self, pos: int, name: str, why: str) -> DatasetError:
        return DatasetError(
            f"{self.path}: the '{name}' metadata record at byte {pos} is damaged ({why}): "
            f"{self._vital[name]} cannot be trusted"
        )

    # -- bytes -------------------------------------------------------------------------------

    def _read(self, offset: int, length: int, exact: bool = True) -> bytes:
        assert self._f is not None
        self._f.seek(offset)
        data = self._f.read(length)
        if exact and len(data) != length:
            raise _Damage(f"the file ends within {length} bytes at byte {offset}")
        return data
