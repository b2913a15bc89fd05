"""A lean MCAP container writer for the recorder's hot path.

The records are encoded with the ``mcap`` package's own record classes; what differs from
:class:`mcap.writer.Writer` is the chunk path, which a 50 kHz recording (≈ 9 MB of samples per
simulated second) makes the bottleneck there:

- message records of the open chunk are kept as a list of byte strings and joined once when
  the chunk closes (no per-message stream writes);
- the zstd level is chosen here (:data:`ZSTD_LEVEL`);
- schemas and channels go to the data section *outside* chunks, as soon as they are
  registered, so a file cut short (the process killed) still describes every chunk it holds.

The file is a standard MCAP v0 file: header, data section (schemas, channels, metadata,
attachments, chunks each followed by their message indexes), data end, summary (schemas,
channels, statistics, chunk/attachment/metadata indexes, summary offsets), footer. Times are
integer nanoseconds. One thread owns an instance.

Integrity (what :mod:`gear_rig_sim.recording.mcapread` checks): each chunk carries the CRC32 of
its uncompressed records (``uncompressed_crc``), the data end the CRC32 of the data section
(every byte from the leading magic to the data end record), the footer the CRC32 of the summary
and footer (the MCAP spec's definitions, which ``mcap``'s readers check with
``validate_crcs=True``), each attachment its own CRC32, and each metadata record the CRC32 of its
name and pairs under :data:`METADATA_CRC_KEY` (:func:`metadata_crc`), since MCAP gives metadata none.
"""

from __future__ import annotations

import struct
import zlib
from collections.abc import Mapping
from typing import IO

import zstandard
from mcap.data_stream import RecordBuilder
from mcap.opcode import Opcode
from mcap.records import (
    Attachment,
    AttachmentIndex,
    Channel,
    ChunkIndex,
    DataEnd,
    Footer,
    Header,
    McapRecord,
    MessageIndex,
    Metadata,
    MetadataIndex,
    Schema,
    Statistics,
    SummaryOffset,
)

MAGIC = b"\x89MCAP0\r\n"
#: zstd level of the chunks. -1 (zstd's first "fast" level) compresses the samples to ≈ 0.89
#: of their size for a third of level 1's CPU time (≈ 0.83) and a quarter of level 3's (≈ 0.76):
#: full-precision samples hardly compress, and the recorder's cost matters more.
ZSTD_LEVEL = -1

#: Metadata key under which each metadata record carries its :func:`metadata_crc`.
METADATA_CRC_KEY = "gear_rig_sim.crc32"

_MESSAGE_HEADER = struct.Struct("<BQHIQQ")  # opcode, length, channel, sequence, log, publish
_CHUNK_HEADER = struct.Struct("<BQQQQI")  # opcode, length, start, end, uncompressed size, crc


def metadata_crc(name: str, pairs: Mapping[str, str]) -> str:
    """CRC32 (decimal) of a metadata record: its name, then its pairs other than
    :data:`METADATA_CRC_KEY` sorted by key, each string UTF-8 after its 4-byte little-endian
    length (MCAP's encoding)."""
    texts = [name]
    for key in sorted(pairs):
        if key != METADATA_CRC_KEY:
            texts += (key, pairs[key])
    crc = 0
    for text in texts:
        data = text.encode()
        crc = zlib.crc32(data, zlib.crc32(struct.pack("<I", len(data)), crc))
    return str(crc)


class McapFileWriter:
    """Writes one MCAP file to a binary stream (which it does not close).

    Args:
        stream: a writable binary stream positioned at its start.
        zstd_level: compression level of the chunks.
    """

    def __init__(self, stream: IO[bytes], zstd_level: int = ZSTD_LEVEL) -> None:
        self._stream = stream
        self._offset = 0
        self._compressor = zstandard.ZstdCompressor(level=zstd_level)
        self._schemas: list[Schema] = []
        self._channels: list[Channel] = []
        self._chunk_indexes: list[ChunkIndex] = []
        self._attachment_indexes: list[AttachmentIndex] = []
        self._metadata_indexes: list[MetadataIndex] = []
        self._counts: dict[int, int] = {}
        self._start_ns: int | None = None
        self._end_ns = 0
        self._parts: list[bytes] = []
        self._chunk_size = 0
        self._chunk_start_ns = 0
        self._chunk_end_ns = 0
        self._chunk_index: dict[int, list[tuple[int, int]]] = {}
        self._finished = False
        self._data_crc = 0

    @property
    def chunk_bytes(self) -> int:
        """Uncompressed size of the open chunk, bytes (0: no chunk open)."""
        return self._chunk_size

    @property
    def chunk_start_ns(self) -> int:
        """Earliest log time in the open chunk, ns."""
        return self._chunk_start_ns

    def _emit(self, data: bytes | memoryview) -> None:
        self._stream.write(data)
        self._offset += len(data)
        self._data_crc = zlib.crc32(data, self._data_crc)

    def _emit_record(self, record: McapRecord) -> tuple[int, int]:
        """Write one record; returns its (offset, length)."""
        builder = RecordBuilder()
        record.write(builder)
        data = builder.end()
        offset = self._offset
        self._emit(data)
        return offset, len(data)

    def start(self, profile: str, library: str) -> None:
        """Write the magic and the header."""
        self._emit(MAGIC)
        self._emit_record(Header(profile=profile, library=library))

    def add_schema(self, name: str, encoding: str, data: bytes) -> int:
        """Register a schema (written at once, outside chunks); returns its id (from 1)."""
        schema = Schema(id=len(self._schemas) + 1, name=name, encoding=encoding, data=data)
        self._schemas.append(schema)
        self._emit_record(schema)
        return schema.id

    def add_channel(self, topic: str, encoding: str, schema_id: int, metadata: Mapping[str, str]) -> int:
        """Register a channel (written at once, outside chunks); returns its id (from 1)."""
        channel = Channel(
            id=len(self._channels) + 1,
            topic=topic,
            message_encoding=encoding,
            schema_id=schema_id,
            metadata=dict(metadata),
        )
        self._channels.append(channel)
        self._emit_record(channel)
        return channel.id

    def add_message(self, channel_id: int, log_ns: int, publish_ns: int, data: bytes | memoryview) -> None:
        """Append a message to the open chunk (opening one if needed)."""
        size = len(data)
        header = _MESSAGE_HEADER.pack(Opcode.MESSAGE, 22 + size, channel_id, 0, log_ns, publish_ns)
        if not self._parts:
            self._chunk_start_ns = self._chunk_end_ns = log_ns
        elif log_ns < self._chunk_start_ns:
            self._chunk_start_ns = log_ns
        if log_ns > self._chunk_end_ns:
            self._chunk_end_ns = log_ns
        index = self._chunk_index.get(channel_id)
        if index is None:
            index = self._chunk_index[channel_id] = []
        index.append((log_ns, self._chunk_size))
        self._parts.append(header)
        self._parts.append(bytes(data) if isinstance(data, memoryview) else data)
        self._chunk_size += len(header) + size
        self._counts[channel_id] = self._counts.get(channel_id, 0) + 1
        if self._start_ns is None or log_ns < self._start_ns:
            self._start_ns = log_ns
        if log_ns > self._end_ns:
            self._end_ns = log_ns

    def close_chunk(self) -> None:
        """Compress and write the open chunk and its message indexes (nothing if none)."""
        if not self._parts:
            return
        raw = b"".join(self._parts)
        compressed = self._compressor.compress(raw)
        compression = b"zstd"
        body = _CHUNK_HEADER.size - 9 + 4 + len(compression) + 8 + len(compressed)
        start = self._offset
        self._emit(
            _CHUNK_HEADER.pack(
                Opcode.CHUNK, body, self._chunk_start_ns, self._chunk_end_ns, len(raw), zlib.crc32(raw)
            )
            + struct.pack("<I", len(compression))
            + compression
            + struct.pack("<Q", len(compressed))
        )
        self._emit(compressed)
        chunk_length = self._offset - start
        offsets: dict[int, int] = {}
        index_start = self._offset
        for channel_id, records in self._chunk_index.items():
            offsets[channel_id] = self._offset
            self._emit_record(MessageIndex(channel_id=channel_id, records=records))
        self._chunk_indexes.append(
            ChunkIndex(
                message_start_time=self._chunk_start_ns,
                message_end_time=self._chunk_end_ns,
                chunk_start_offset=start,
                chunk_length=chunk_length,
                message_index_offsets=offsets,
                message_index_length=self._offset - index_start,
                compression="zstd",
                compressed_size=len(compressed),
                uncompressed_size=len(raw),
            )
        )
        self._parts = []
        self._chunk_index = {}
        self._chunk_size = 0
        self._stream.flush()

    def add_metadata(self, name: str, data: Mapping[str, str]) -> None:
        """Write a metadata record (outside chunks), with its :data:`METADATA_CRC_KEY`."""
        pairs = {key: value for key, value in data.items() if key != METADATA_CRC_KEY}
        pairs[METADATA_CRC_KEY] = metadata_crc(name, pairs)
        offset, length = self._emit_record(Metadata(name=name, metadata=pairs))
        self._metadata_indexes.append(MetadataIndex(offset=offset, length=length, name=name))

    def add_attachment(self, log_ns: int, create_ns: int, name: str, media_type: str, data: bytes) -> None:
        """Write an attachment record (outside chunks)."""
        record = Attachment(
            log_time=log_ns, create_time=create_ns, name=name, media_type=media_type, data=data
        )
        offset, length = self._emit_record(record)
        self._attachment_indexes.append(
            AttachmentIndex(
                offset=offset,
                length=length,
                log_time=log_ns,
                create_time=create_ns,
                data_size=len(data),
                name=name,
                media_type=media_type,
            )
        )

    def finish(self) -> None:
        """Close the open chunk, write data end, summary, footer and magic; safe to repeat."""
        if self._finished:
            return
        self._finished = True
        self.close_chunk()
        self._emit_record(DataEnd(data_section_crc=self._data_crc))
        summary_start = self._offset
        builder = RecordBuilder()
        offsets: list[SummaryOffset] = []
        stats = Statistics(
            message_count=sum(self._counts.values()),
            schema_count=len(self._schemas),
            channel_count=len(self._channels),
            attachment_count=len(self._attachment_indexes),
            metadata_count=len(self._metadata_indexes),
            chunk_count=len(self._chunk_indexes),
            message_start_time=self._start_ns or 0,
            message_end_time=self._end_ns,
            channel_message_counts=dict(self._counts),
        )
        groups: list[tuple[Opcode, list[McapRecord]]] = [
            (Opcode.SCHEMA, list(self._schemas)),
            (Opcode.CHANNEL, list(self._channels)),
            (Opcode.STATISTICS, [stats]),
            (Opcode.CHUNK_INDEX, list(self._chunk_indexes)),
            (Opcode.ATTACHMENT_INDEX, list(self._attachment_indexes)),
            (Opcode.METADATA_INDEX, list(self._metadata_indexes)),
        ]
        for opcode, records in groups:
            if not records:
                continue
            group_start = builder.count
            for record in records:
                record.write(builder)
            offsets.append(SummaryOffset(opcode, summary_start + group_start, builder.count - group_start))
        summary_offset_start = summary_start + builder.count
        for offset in offsets:
            offset.write(builder)
        summary = builder.end()
        crc = zlib.crc32(summary)
        crc = zlib.crc32(
            struct.pack("<BQQQ", Opcode.FOOTER, 20, summary_start, summary_offset_start), crc
        )
        self._emit(summary)
        self._emit_record(
            Footer(summary_start=summary_start, summary_offset_start=summary_offset_start, summary_crc=crc)
        )
        self._emit(MAGIC)
        self._stream.flush()
