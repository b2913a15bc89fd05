"""Recording integrity: CRCs written and checked, damaged bytes never read back as samples,
write failures never leave a partial file under the final name."""

from __future__ import annotations

import builtins
import errno
import os
import struct
import zlib
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import zstandard
from mcap.reader import NonSeekingReader, make_reader
from mcap.records import Chunk, DataEnd
from mcap.stream_reader import CRCValidationError, StreamReader
from mcap.writer import Writer

from gear_rig_sim.errors import DatasetError, RecorderError
from gear_rig_sim.model.params import default_params
from gear_rig_sim.recording import dataset
from gear_rig_sim.recording import recorder as recorder_module
from gear_rig_sim.recording.batch import record_simulation
from gear_rig_sim.recording.mcapfile import METADATA_CRC_KEY
from gear_rig_sim.recording.recorder import ChunkPolicy

DURATION = 0.4  # s: four chunks of 0.1 s
CHUNKS = ChunkPolicy(span_ns=100_000_000, wall_s=60.0)  # chunks by simulated time only


class _Layout:
    """Where the records of the good file lie (byte offsets)."""

    def __init__(self, path: Path) -> None:
        self.size = path.stat().st_size
        with path.open("rb") as f:
            summary = make_reader(f).get_summary()
        self.chunks = sorted(summary.chunk_indexes, key=lambda c: c.chunk_start_offset)
        self.metadata = {m.name: m for m in summary.metadata_indexes}
        data = path.read_bytes()
        self.footer = self.size - 8 - 29
        (self.summary_start,) = struct.unpack_from("<Q", data, self.footer + 9)
        self.data_end = self.summary_start - 13


@pytest.fixture(scope="module")
def good(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dataset.Dataset, _Layout]:
    path = tmp_path_factory.mktemp("integrity") / "good.mcap"
    record_simulation(default_params(), path, DURATION, chunks=CHUNKS, catch_signals=False)
    layout = _Layout(path)
    assert len(layout.chunks) >= 4
    return path, dataset.load(path), layout


def _damaged(
    tmp_path: Path, good_path: Path, edits: list[tuple[int, bytes | None, int]], cut: int | None = None
) -> Path:
    """A copy of the good file with ``(offset, replacement or None to flip, length)`` edits."""
    data = bytearray(good_path.read_bytes())
    for offset, replacement, length in edits:
        if replacement is None:
            data[offset : offset + length] = bytes(b ^ 0xFF for b in data[offset : offset + length])
        else:
            data[offset : offset + length] = replacement * length
    path = tmp_path / "damaged.mcap"
    path.write_bytes(bytes(data[:cut]) if cut is not None else bytes(data))
    return path


def _check_never_altered(path: Path, good: dataset.Dataset, truncated: bool = False) -> dataset.Dataset | None:
    """The invariants: a strict load raises DatasetError; an allowed one raises DatasetError or
    returns good samples only, every sample it lacks inside a reported missing range (or, in a
    ``truncated`` file, after the last sample read)."""
    with pytest.raises(DatasetError) as strict:
        dataset.load(path)
    assert "\n" not in str(strict.value) and str(path) in str(strict.value)
    try:
        ds = dataset.load(path, allow_truncated=True)
    except DatasetError as exc:
        assert "\n" not in str(exc) and str(path) in str(exc)
        return None
    assert not ds.complete
    assert ds.parameters == good.parameters and ds.labels == good.labels
    good_t, t = good["t"], ds["t"]
    where = np.searchsorted(good_t, t)
    assert np.all(where < len(good_t)) and np.array_equal(good_t[where], t)
    for name in good.channels:
        assert np.array_equal(ds[name], good[name][where], equal_nan=True), name
    lost = np.ones(len(good_t), dtype=bool)
    lost[where] = False
    inside = np.zeros(len(good_t), dtype=bool)
    for a, b in ds.missing:
        inside |= (good_t > a) & (good_t < b)
    if truncated:
        lost &= good_t < t[-1]
    assert not np.any(lost & ~inside), "samples lost without a missing range"
    assert not np.any(inside[where]), "a missing range covers samples that were read"
    if ds.missing:
        assert ds.problems
    return ds


def test_a_good_file_is_complete_and_undamaged(good: tuple[Path, dataset.Dataset, _Layout]) -> None:
    path, ds, _ = good
    assert ds.complete and ds.missing == [] and ds.problems == []
    assert len(ds) == round(DURATION * 50_000)
    assert "gear_rig_sim.crc32" not in ds.info
    lazy = dataset.load(path, lazy=True)
    assert lazy.complete and np.array_equal(lazy["dx1"], ds["dx1"])


def test_the_stock_mcap_reader_reads_and_checks_our_crcs(good: tuple[Path, dataset.Dataset, _Layout]) -> None:
    path, _, _ = good
    with path.open("rb") as f:
        messages = list(make_reader(f, validate_crcs=True).iter_messages())
    with path.open("rb") as f:
        assert len(list(NonSeekingReader(f, validate_crcs=True).iter_messages())) == len(messages)
    with path.open("rb") as f:
        records = list(StreamReader(f, emit_chunks=True).records)
    chunks = [r for r in records if isinstance(r, Chunk)]
    assert len(chunks) >= 4
    for chunk in chunks:
        raw = zstandard.ZstdDecompressor().decompress(chunk.data)
        assert chunk.uncompressed_crc != 0 and chunk.uncompressed_crc == zlib.crc32(raw)
    data = path.read_bytes()
    (data_end,) = [r for r in records if isinstance(r, DataEnd)]
    assert data_end.data_section_crc != 0
    assert data_end.data_section_crc == zlib.crc32(data[: data.rindex(b"\x0f\x04\x00\x00\x00\x00\x00\x00\x00")])


def test_files_without_crcs_are_still_read(good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path) -> None:
    path, ds, _ = good
    copy = tmp_path / "no_crcs.mcap"
    with path.open("rb") as f, copy.open("wb") as out:
        reader = make_reader(f)
        writer = Writer(out, enable_crcs=False)
        writer.start("ros2", "another writer")
        summary = reader.get_summary()
        schemas = {s.id: writer.register_schema(s.name, s.encoding, s.data) for s in summary.schemas.values()}
        channels = {
            c.id: writer.register_channel(c.topic, c.message_encoding, schemas[c.schema_id], c.metadata)
            for c in summary.channels.values()
        }
        for record in reader.iter_metadata():
            writer.add_metadata(record.name, {k: v for k, v in record.metadata.items() if k != METADATA_CRC_KEY})
        for _, channel, message in reader.iter_messages(log_time_order=False):
            writer.add_message(channels[channel.id], message.log_time, message.data, message.publish_time)
        writer.finish()
    again = dataset.load(copy)
    assert again.complete and again.problems == [] and again.parameters == ds.parameters
    assert np.array_equal(again["accel_r"], ds["accel_r"])


def test_the_stock_reader_rejects_a_damaged_chunk(good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path) -> None:
    path, _, layout = good
    chunk = layout.chunks[1]
    damaged = _damaged(tmp_path, path, [(chunk.chunk_start_offset + chunk.chunk_length // 2, None, 1)])
    with damaged.open("rb") as f, pytest.raises((CRCValidationError, zstandard.ZstdError)):
        list(make_reader(f, validate_crcs=True).iter_messages())


def test_flipped_chunk_data_is_an_error_naming_offset_and_times(
    good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path
) -> None:
    path, ds, layout = good
    chunk = layout.chunks[1]
    offset = chunk.chunk_start_offset
    damaged = _damaged(tmp_path, path, [(offset + chunk.chunk_length // 2, None, 100)])
    with pytest.raises(DatasetError, match=rf"damaged chunk at byte {offset} \(t = 0\.\d+ s to 0\.\d+ s\)"):
        dataset.load(damaged)
    partial = _check_never_altered(damaged, ds)
    assert partial is not None
    assert len(partial.missing) == 1
    a, b = partial.missing[0]
    assert a < chunk.message_start_time * 1e-9 and b > chunk.message_end_time * 1e-9
    assert len(partial) < len(ds)


def _offsets(layout: _Layout) -> dict[str, int]:
    first, middle, last = layout.chunks[0], layout.chunks[1], layout.chunks[-1]
    return {
        "schemas": 100,
        "run metadata": layout.metadata["gear_rig_sim"].offset + 40,
        "first chunk data": first.chunk_start_offset + first.chunk_length // 3,
        "chunk opcode": middle.chunk_start_offset,
        "chunk length": middle.chunk_start_offset + 3,
        "chunk times": middle.chunk_start_offset + 12,
        "chunk sizes": middle.chunk_start_offset + 27,
        "chunk crc": middle.chunk_start_offset + 34,
        "chunk compression": middle.chunk_start_offset + 40,
        "chunk data start": middle.chunk_start_offset + 60,
        "chunk data end": middle.chunk_start_offset + middle.chunk_length - 3,
        "message index": middle.chunk_start_offset + middle.chunk_length + 12,
        "last chunk data": last.chunk_start_offset + last.chunk_length // 2,
        "rosbag2 metadata": layout.metadata["rosbag2"].offset + 30,
        "data end": layout.data_end + 10,
        "summary": layout.summary_start + 30,
        "chunk index": layout.summary_start + (layout.footer - layout.summary_start) // 2,
        "footer": layout.footer + 12,
        "footer crc": layout.footer + 26,
        "closing magic": layout.size - 4,
    }


@pytest.mark.parametrize("length", [1, 100])
def test_flipped_bytes_anywhere_are_errors_or_reported_gaps(
    good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path, length: int
) -> None:
    path, ds, layout = good
    for where, offset in _offsets(layout).items():
        size = min(length, layout.size - offset)
        damaged = _damaged(tmp_path, path, [(offset, None, size)])
        try:
            _check_never_altered(damaged, ds)
        except AssertionError as exc:
            raise AssertionError(f"{size} bytes flipped at {where} (byte {offset}): {exc}") from exc


@pytest.mark.parametrize("length", [8, 4096, 300_000])
def test_zeroed_ranges_are_errors_or_reported_gaps(
    good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path, length: int
) -> None:
    path, ds, layout = good
    for where, offset in _offsets(layout).items():
        size = min(length, layout.size - offset)
        damaged = _damaged(tmp_path, path, [(offset, b"\x00", size)])
        try:
            _check_never_altered(damaged, ds)
        except AssertionError as exc:
            raise AssertionError(f"{size} bytes zeroed at {where} (byte {offset}): {exc}") from exc


def test_evenly_spread_flips_never_alter_samples(good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path) -> None:
    path, ds, layout = good
    for offset in np.linspace(8, layout.size - 9, 23).astype(int):
        damaged = _damaged(tmp_path, path, [(int(offset), None, 8)])
        try:
            _check_never_altered(damaged, ds)
        except AssertionError as exc:
            raise AssertionError(f"8 bytes flipped at byte {offset}: {exc}") from exc


def test_a_chunk_damaged_in_a_truncated_file_is_reported(
    good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path
) -> None:
    path, ds, layout = good
    middle, last = layout.chunks[1], layout.chunks[-1]
    start = middle.chunk_start_offset
    edits: list[tuple[int, bytes | None, int]] = [
        (start + 5000, None, 100),  # chunk data
        (start + 3, None, 8),  # chunk length
        (start + 5000, b"\x00", 4096),
        (start - 500, b"\x00", 1000),  # the message indexes before, the chunk header
    ]
    for edit in edits:
        damaged = _damaged(tmp_path, path, [edit], cut=last.chunk_start_offset + 1000)
        partial = _check_never_altered(damaged, ds, truncated=True)
        assert partial is not None and len(partial.missing) == 1
        assert partial["t"][-1] < last.message_start_time * 1e-9  # the cut chunk is not read
        assert partial.missing[0][1] < partial["t"][-1]  # the chunk after the damaged one is read


def test_damaged_summary_and_chunk_are_read_without_the_index(
    good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path
) -> None:
    path, ds, layout = good
    middle = layout.chunks[1]
    damaged = _damaged(
        tmp_path, path, [(layout.summary_start + 40, b"\x00", 64), (middle.chunk_start_offset + 9000, None, 4)]
    )
    partial = _check_never_altered(damaged, ds)
    assert partial is not None and len(partial.missing) == 1
    assert any("summary" in p for p in partial.problems)


def test_a_file_with_a_damaged_end_is_read_linearly(
    good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path
) -> None:
    path, ds, layout = good
    for offset, error in [(layout.footer + 12, "damaged summary or footer"), (layout.size - 4, "truncated MCAP")]:
        damaged = _damaged(tmp_path, path, [(offset, None, 4)])
        with pytest.raises(DatasetError, match=error):
            dataset.load(damaged)
        partial = dataset.load(damaged, allow_truncated=True)
        assert not partial.complete and partial.missing == []
        assert [error in p for p in partial.problems] == ([True] if error.startswith("damaged") else [])
        assert np.array_equal(partial["x1"], ds["x1"])


def test_a_lazy_dataset_reports_damage_at_load(good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path) -> None:
    path, _, layout = good
    chunk = layout.chunks[2]
    damaged = _damaged(tmp_path, path, [(chunk.chunk_start_offset + 7000, b"\x00", 64)])
    lazy = dataset.load(damaged, lazy=True, allow_truncated=True)
    assert not lazy.complete and len(lazy.missing) == 1
    eager = dataset.load(damaged, allow_truncated=True)
    assert lazy.missing == eager.missing
    assert np.array_equal(np.concatenate([b["x1"] for b in lazy.iter_blocks(7000)]), eager["x1"])


# -- write failures -----------------------------------------------------------------------


class _FillingFile:
    """A new file that takes ``room`` bytes, then fails as a full disk does (ENOSPC)."""

    def __init__(self, path: Any, room: int) -> None:
        self._file = builtins.open(path, "xb")  # noqa: SIM115 - closed by close()
        self._room = room

    def write(self, data: bytes | memoryview) -> int:
        if len(data) > self._room:
            self._file.write(bytes(data[: self._room]))
            self._room = 0
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))
        self._room -= len(data)
        return self._file.write(data)

    def flush(self) -> None:
        self._file.flush()

    def close(self) -> None:
        self._file.close()


def _fill_after(monkeypatch: pytest.MonkeyPatch, room: int) -> None:
    monkeypatch.setattr(recorder_module, "open", lambda path, mode: _FillingFile(path, room), raising=False)


@pytest.mark.parametrize("where", ["in a chunk", "while finishing"])
def test_a_write_failure_moves_the_partial_file_aside(
    good: tuple[Path, dataset.Dataset, _Layout], tmp_path: Path, monkeypatch: pytest.MonkeyPatch, where: str
) -> None:
    _, ds, layout = good
    room = layout.chunks[2].chunk_start_offset + 5000 if where == "in a chunk" else layout.data_end + 100
    _fill_after(monkeypatch, room)
    path = tmp_path / "run.mcap"
    (tmp_path / "run.mcap.incomplete").write_bytes(b"an earlier one")
    with pytest.raises(RecorderError) as failure:
        record_simulation(default_params(), path, DURATION, chunks=CHUNKS, catch_signals=False)
    aside = tmp_path / "run.mcap.incomplete.1"
    message = str(failure.value)
    assert str(path) in message and str(aside) in message and "No space left" in message
    assert not path.exists() and aside.exists()
    assert (tmp_path / "run.mcap.incomplete").read_bytes() == b"an earlier one"  # never overwritten
    with pytest.raises(DatasetError, match="truncated"):
        dataset.load(aside)
    partial = dataset.load(aside, allow_truncated=True)
    assert not partial.complete and partial.missing == []
    n = len(partial)
    assert n >= (2 if where == "in a chunk" else len(layout.chunks)) * 5000
    assert np.array_equal(partial["dx1"], ds["dx1"][:n])
    assert np.array_equal(partial["t"], ds["t"][:n])


def test_an_atomic_recording_that_fails_leaves_no_file(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    _fill_after(monkeypatch, 1_000_000)
    with pytest.raises(RecorderError, match="writing failed"):
        record_simulation(default_params(), tmp_path / "run.mcap", DURATION, chunks=CHUNKS, atomic=True,
                          catch_signals=False)
    assert list(tmp_path.iterdir()) == []
