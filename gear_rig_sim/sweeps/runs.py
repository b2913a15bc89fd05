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
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from gear_rig_sim.errors import ConfigError, GearRigError
from gear_rig_sim.sweeps.storage import Location

if TYPE_CHECKING:
    from gear_rig_sim.model.params import Parameters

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


def _load(spec: RunSpec) -> Parameters | Row:
    """The run's parameters, or its ``failed`` row."""
    from gear_rig_sim.ros.params_file import load_params

    started = time.perf_counter()
    try:
        return load_params(spec.base, spec.overrides)
    except ConfigError as exc:
        return manifest_row(spec, FAILED, f"bad parameter or override: {exc}", wall=time.perf_counter() - started)
    except Exception as exc:  # noqa: BLE001 - a base file that changed since the sweep checked it
        why = f"unreadable parameters ({type(exc).__name__}: {exc})"
        return manifest_row(spec, FAILED, why, wall=time.perf_counter() - started)


def run_one(spec: RunSpec, out_dir: str | Path) -> dict[str, Any]:
    """Record one run to ``out_dir/<name>.mcap`` (atomically); returns its manifest row.

    Never raises for a problem of the run itself: a bad override, a failed integration or a
    write error gives a ``failed`` row with the reason.
    """
    return run_group([spec], out_dir)[0]


def run_group(specs: Sequence[RunSpec], out_dir: str | Path) -> list[Row]:
    """Record the runs ``specs`` to ``out_dir`` (atomically), those of one shape together in
    lock step (:func:`gear_rig_sim.recording.batch.record_simulations`: each file as the run
    alone writes it); returns their manifest rows, in order. Never raises for a problem of a
    run (its ``failed`` row has the reason), and one run's problem fails no other."""
    from gear_rig_sim.recording.batch import Recording, record_simulations

    started = time.perf_counter()
    rows: dict[int, Row] = {}
    recordings: dict[int, Recording] = {}
    for i, spec in enumerate(specs):
        params = _load(spec)
        if isinstance(params, dict):
            rows[i] = params
        else:
            recordings[i] = Recording(params, Path(out_dir) / spec.file, spec.duration, labels=spec.labels,
                                      overrides=spec.overrides, config_path=spec.base)
    try:
        results = dict(zip(recordings, record_simulations(list(recordings.values())), strict=True))
    except Exception as exc:  # noqa: BLE001 - a crash must not end the sweep: the group's runs fail
        wall = time.perf_counter() - started
        results = {}
        for i in recordings:
            rows[i] = manifest_row(specs[i], FAILED, f"unexpected {type(exc).__name__}: {exc}", wall=wall)
    for i, result in results.items():
        if isinstance(result, GearRigError):
            rows[i] = manifest_row(specs[i], FAILED, f"{type(result).__name__}: {result}",
                                   wall=time.perf_counter() - started)
        else:
            rows[i] = manifest_row(specs[i], DONE, "", result.samples, result.wall_time)
    return [rows[i] for i in range(len(specs))]


#: The most runs of one group (the lock step's lanes, gear_rig_sim.model.lockstep.LANES).
GROUP_RUNS = 8


def groups_of(specs: Sequence[RunSpec], workers: int) -> list[list[RunSpec]]:
    """The runs ``specs`` cut into the groups an executor's tasks record together: consecutive
    runs of one base file and duration (the runs of one shape, in a sweep's usual order), 8 a
    group where the sweep has at least 32 a worker, 4 where it has 16 (the lane loop's vector
    width), else one a task (a small sweep keeps every worker busy to its end)."""
    size = GROUP_RUNS if len(specs) >= 4 * GROUP_RUNS * workers else 4 if len(specs) >= 16 * workers else 1
    groups: list[list[RunSpec]] = []
    for spec in specs:
        last = groups[-1] if groups else None
        if last and len(last) < size and (last[0].base, last[0].duration) == (spec.base, spec.duration):
            last.append(spec)
        else:
            groups.append([spec])
    return groups


def run_at(spec: RunSpec, location: Location) -> dict[str, Any]:
    """Record one run into a sweep's location; returns its row (:func:`run_group_at`)."""
    return run_group_at([spec], location)[0]


def run_group_at(specs: Sequence[RunSpec], location: Location) -> list[Row]:
    """Record a group of runs into a sweep's location (what an executor's task runs); returns
    their rows.

    A folder gets the files directly (:func:`run_group`). For an fsspec URL the runs record
    into a local temporary folder (MCAP needs an ordinary file) and each finished file is
    uploaded under a temporary name, then moved to its final name (:meth:`Location.publish`).
    """
    if not location.is_url:
        return run_group(specs, location.folder)
    with tempfile.TemporaryDirectory(prefix="gear_rig_sim-run-") as scratch:
        rows = run_group(specs, scratch)
        for i, (spec, row) in enumerate(zip(specs, rows, strict=True)):
            if row["status"] != DONE:
                continue
            try:
                location.publish(Path(scratch) / spec.file, spec.file)
            except Exception as exc:  # noqa: BLE001 - fsspec backends raise many kinds
                where = location.url(spec.file)
                rows[i] = {**row, "status": FAILED,
                           "message": f"cannot upload to {where} ({type(exc).__name__}: {exc})"}
    return rows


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
    "GROUP_RUNS",
    "INTERRUPTED",
    "PENDING",
    "Row",
    "RunSpec",
    "groups_of",
    "manifest_row",
    "run_at",
    "run_group",
    "run_group_at",
    "run_one",
    "warm_up",
]
