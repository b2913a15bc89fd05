"""One run of a sweep: its spec, its manifest row and how a worker records it.

Shared by the sweep (the client, :mod:`gear_rig_sim.sweeps.sweep`) and the executors that run
the runs (:mod:`gear_rig_sim.sweeps.executors`, :mod:`gear_rig_sim.sweeps.dask_executor`),
which therefore do not import each other.
"""

from __future__ import annotations

import hashlib
import json
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gear_rig_sim.errors import ConfigError, GearRigError
from gear_rig_sim.sweeps.storage import Location

#: Manifest columns, in order.
COLUMNS = (
    "name", "file", "status", "message", "labels", "overrides", "duration", "samples", "wall_time", "key",
    "scenario",
)
DONE, FAILED, PENDING, INTERRUPTED = "done", "failed", "pending", "interrupted"

#: A manifest row (:data:`COLUMNS` → value), as :func:`manifest_row` makes it.
Row = dict[str, Any]


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep."""

    name: str
    overrides: dict[str, Any]
    labels: dict[str, str]
    duration: float  #: simulated time, s
    base: str | None  #: the base parameter file, or None for the defaults
    scenario: str = ""  #: the name of the scenario it belongs to (one per output folder)

    @property
    def key(self) -> str:
        """A digest of what the run computes (to notice a changed scenario on resume)."""
        text = json.dumps([self.overrides, self.duration, self.base], sort_keys=True, default=str)
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    @property
    def file(self) -> str:
        """The run's file name inside the output folder."""
        return f"{self.name}.mcap"


def manifest_row(spec: RunSpec, status: str, message: str = "", samples: int = 0, wall: float = 0.0) -> dict[str, Any]:
    """The manifest row of a run (see :data:`COLUMNS`)."""
    return {
        "name": spec.name,
        "file": spec.file,
        "status": status,
        "message": message,
        "labels": dict(spec.labels),
        "overrides": dict(spec.overrides),
        "duration": spec.duration,
        "samples": samples,
        "wall_time": round(wall, 3),
        "key": spec.key,
        "scenario": spec.scenario,
    }


def run_one(spec: RunSpec, out_dir: str | Path) -> dict[str, Any]:
    """Record one run to ``out_dir/<name>.mcap`` (atomically); returns its manifest row.

    Never raises for a problem of the run itself: a bad override, a failed integration or a
    write error gives a ``failed`` row with the reason.
    """
    from gear_rig_sim.recording.batch import record_simulation
    from gear_rig_sim.ros.params_file import load_params

    started = time.perf_counter()
    try:
        params = load_params(spec.base, spec.overrides)
    except ConfigError as exc:
        return manifest_row(spec, FAILED, f"bad parameter or override: {exc}", wall=time.perf_counter() - started)
    except Exception as exc:  # noqa: BLE001 - a base file that changed since the sweep checked it
        why = f"unreadable parameters ({type(exc).__name__}: {exc})"
        return manifest_row(spec, FAILED, why, wall=time.perf_counter() - started)
    try:
        result = record_simulation(
            params,
            Path(out_dir) / spec.file,
            spec.duration,
            labels=spec.labels,
            overrides=spec.overrides,
            config_path=spec.base,
            atomic=True,
            catch_signals=False,
        )
    except GearRigError as exc:
        return manifest_row(spec, FAILED, f"{type(exc).__name__}: {exc}", wall=time.perf_counter() - started)
    except Exception as exc:  # noqa: BLE001 - one run's crash must not end the sweep
        return manifest_row(spec, FAILED, f"unexpected {type(exc).__name__}: {exc}", wall=time.perf_counter() - started)
    return manifest_row(spec, DONE, "", result.samples, result.wall_time)


def run_at(spec: RunSpec, location: Location) -> dict[str, Any]:
    """Record one run into a sweep's location (what an executor runs); returns its row.

    A folder gets the file directly (:func:`run_one`). For an fsspec URL the run records into
    a local temporary folder (MCAP needs an ordinary file) and the finished file is uploaded
    under a temporary name, then moved to its final name (:meth:`Location.publish`).
    """
    if not location.is_url:
        return run_one(spec, location.folder)
    with tempfile.TemporaryDirectory(prefix="gear_rig_sim-run-") as scratch:
        row = run_one(spec, scratch)
        if row["status"] != DONE:
            return row
        try:
            location.publish(Path(scratch) / spec.file, spec.file)
        except Exception as exc:  # noqa: BLE001 - fsspec backends raise many kinds
            where = location.url(spec.file)
            return {**row, "status": FAILED, "message": f"cannot upload to {where} ({type(exc).__name__}: {exc})"}
    return row


def warm_up() -> float:
    """Compile (or load from numba's cache) the kernels and prime the serializers by recording
    a 1 ms run into a temporary folder; returns the seconds it took. Executors call this once
    per worker process, so no run pays it."""
    from gear_rig_sim.recording.batch import record_simulation
    from gear_rig_sim.ros.params_file import load_params

    started = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="gear_rig_sim-warm-") as scratch:
        record_simulation(load_params(None, {}), Path(scratch) / "warm.mcap", 1e-3, catch_signals=False)
    return time.perf_counter() - started


__all__ = [
    "COLUMNS",
    "DONE",
    "FAILED",
    "INTERRUPTED",
    "PENDING",
    "Row",
    "RunSpec",
    "manifest_row",
    "run_at",
    "run_one",
    "warm_up",
]
