"""Tabular sinks: a run's samples as CSV or NPZ (the column contract of docs/interfaces.md).

Files are written under a temporary name and renamed when complete, so an interrupted or
failed run never leaves a half-written file under the final name; the final file gets the
mode the umask gives new files. CSV is streamed block by block; NPZ is assembled whole.
Write failures are :class:`~gear_rig_sim.errors.GearRigError` naming the file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from pathlib import Path
from types import TracebackType
from typing import IO, Any

import numpy as np

from gear_rig_sim.errors import GearRigError
from gear_rig_sim.model.channels import CHANNELS, SampleBlock

TABULAR_SUFFIXES = (".csv", ".npz")


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _write_failed(path: Path, exc: OSError, existed: bool) -> GearRigError:
    """The error of a failed write to ``path``'s temporary file: what is under ``path`` now
    (the file that was there, untouched, or nothing)."""
    left = "the old file is intact" if existed else "nothing was left under that name"
    return GearRigError(f"{path}: writing failed ({exc.strerror or exc}); {left}")


@contextmanager
def atomic_path(path: Path, mode: int | None = None) -> Iterator[Path]:
    """A temporary path beside ``path`` that replaces it only if the block succeeds, with the
    permission bits ``mode`` (by default those a new file gets from the umask)."""
    existed = os.path.lexists(path)
    try:
        fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    except OSError as exc:
        raise GearRigError(f"{path}: cannot create a file there ({exc.strerror})") from None
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.chmod(tmp_path, 0o666 & ~_umask() if mode is None else mode)  # mkstemp makes 0600
        os.replace(tmp_path, path)
    except OSError as exc:
        raise _write_failed(path, exc, existed) from None
    finally:
        tmp_path.unlink(missing_ok=True)


class CsvWriter:
    """A CSV file written block by block: one row per sample, the header of :data:`CHANNELS`
    (those of ``rows``, the ``output.channels`` selection: :func:`~gear_rig_sim.model.params.signal_rows`),
    full double precision; the file appears under its name when closed without error."""

    def __init__(self, path: Path, rows: Sequence[int] | None = None) -> None:
        self.path = path
        self._rows = list(rows) if rows is not None else list(range(len(CHANNELS)))
        self._existed = os.path.lexists(path)
        self._atomic = atomic_path(path)
        self._handle: IO[str] | None = None

    def __enter__(self) -> CsvWriter:
        tmp = self._atomic.__enter__()
        self._handle = open(tmp, "w", encoding="ascii")
        self._handle.write(",".join(CHANNELS[r] for r in self._rows) + "\n")
        return self

    def write(self, block: SampleBlock) -> None:
        """Append the samples of ``block``."""
        assert self._handle is not None, "use CsvWriter in a with statement"
        try:
            np.savetxt(self._handle, block.data[self._rows].T, delimiter=",", fmt="%.17g")
        except OSError as exc:
            raise _write_failed(self.path, exc, self._existed) from None

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        assert self._handle is not None
        try:
            self._handle.close()
        except OSError as error:
            if exc is None:
                exc_type, exc, tb = type(error), error, error.__traceback__
        self._atomic.__exit__(exc_type, exc, tb)


def write_csv(path: Path, block: SampleBlock, rows: Sequence[int] | None = None) -> None:
    """The samples of ``block`` as a CSV file (see :class:`CsvWriter`)."""
    with CsvWriter(path, rows) as csv:
        csv.write(block)


def write_npz(path: Path, block: SampleBlock, metadata: dict[str, Any], rows: Sequence[int] | None = None) -> None:
    """One array per channel (keys = :data:`CHANNELS`; those of ``rows`` only, as
    :class:`CsvWriter`) plus ``metadata`` as a JSON string."""
    kept = rows if rows is not None else range(len(CHANNELS))
    arrays = {CHANNELS[i]: block.data[i] for i in kept}
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays, metadata=np.array(json.dumps(metadata)))
