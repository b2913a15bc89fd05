"""Reading a saved ``.rrd`` recording back, through Rerun's own reader (which needs only pyarrow)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from gear_rig_sim.viewer.timeline import TIMELINE


def read_rrd(path: str | Path) -> dict[str, dict[str, Sequence[Any]]]:
    """Read a recording back: entity → column name → values.

    Every non-static chunk of the first recording is converted to Arrow; columns of one entity
    are concatenated over its chunks (each chunk of an entity carries the same components, as
    the sink logs them), sorted by ``sim_time`` (nanoseconds as int).
    """
    from rerun.chunk import RrdReader

    out: dict[str, dict[str, list[Any]]] = {}
    for chunk in RrdReader(str(path)).stream():
        if chunk.is_static or TIMELINE not in chunk.timeline_names:
            continue
        table = chunk.to_record_batch()
        columns = out.setdefault(chunk.entity_path.lstrip("/"), {})
        for name in table.schema.names:
            if name == "rerun.controls.RowId" or name == "log_time":
                continue
            values = table.column(name)
            if name == TIMELINE:
                columns.setdefault(name, []).extend(values.cast("int64").to_pylist())
            else:
                columns.setdefault(name, []).extend(values.to_pylist())
    for columns in out.values():
        order = np.argsort(np.asarray(columns[TIMELINE]), kind="stable")
        for name in list(columns):
            columns[name] = [columns[name][i] for i in order]
    return out  # type: ignore[return-value]


__all__ = ["read_rrd"]
