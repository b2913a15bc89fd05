"""Tabular sinks: a run's samples as CSV or NPZ (the DESIGN.md column contract).

Files are written under a temporary name and renamed when complete, so an interrupted run
never leaves a half-written file under the final name.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np

from gear_rig_sim.model.channels import CHANNELS, SampleBlock

TABULAR_SUFFIXES = (".csv", ".npz")


@contextmanager
def atomic_path(path: Path) -> Iterator[Path]:
    """A temporary path beside ``path`` that replaces it only if the block succeeds."""
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".part", dir=path.parent)
    os.close(fd)
    tmp_path = Path(tmp)
    try:
        yield tmp_path
        os.replace(tmp_path, path)
    finally:
        tmp_path.unlink(missing_ok=True)


def write_csv(path: Path, block: SampleBlock) -> None:
    """One row per sample, the header of :data:`CHANNELS`, full double precision."""
    with atomic_path(path) as tmp:
        np.savetxt(tmp, block.data.T, delimiter=",", header=",".join(CHANNELS), comments="", fmt="%.17g")


def write_npz(path: Path, block: SampleBlock, metadata: dict[str, Any]) -> None:
    """One array per channel (keys = :data:`CHANNELS`) plus ``metadata`` as a JSON string."""
    arrays = {name: block.data[i] for i, name in enumerate(CHANNELS)}
    with atomic_path(path) as tmp, open(tmp, "wb") as fh:
        np.savez_compressed(fh, **arrays, metadata=np.array(json.dumps(metadata)))
