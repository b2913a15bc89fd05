"""Scenario sweeps: one scenario file → many recorded runs, in parallel, resumable.

A scenario file (YAML) names a base parameter file, the simulated duration, overrides common
to every run, and the runs: a list (each with a name, labels and overrides) and/or a grid
(every combination of the listed values, crossed with each listed run)::

    name: bearing_stiffness
    description: paper Figs. 11-13
    base: ../gear_rig.yaml        # relative to this file; optional (the paper's Table 1)
    duration: 0.2                 # s simulated per run
    set: {model: new}             # optional, every run
    labels: {figure: "11-13"}     # optional, every run
    runs:
      - name: kb_1e6
        labels: {bearing_stiffness: "1e6 N/m"}
        set: {pinion.bearing_stiffness: 1.0e+6, gear.bearing_stiffness: 1.0e+6}
    grid:                         # optional
      load.drive_torque: [20.0, 45.0]

:func:`run_sweep` records each run to ``DIR/<name>.mcap`` (see :mod:`gear_rig_sim.recording.recorder`)
in worker processes (one per core by default) and keeps ``DIR/manifest.json`` and
``DIR/manifest.csv`` (one row per run: file, labels, overrides, duration, status, message,
samples, wall time), rewritten atomically after every run. A run is written under a temporary
name and renamed when complete, so a final name always holds a complete file; restarting a
sweep skips the runs whose file exists (and whose spec is unchanged) and removes stale
temporary files. A run whose overrides are invalid fails alone, with the reason in the manifest.

Where the runs execute is an executor (:mod:`gear_rig_sim.sweeps.executors`): ``local`` (the process
pool above, the default) or ``dask`` (one task per run on a dask.distributed cluster,
:mod:`gear_rig_sim.sweeps.dask_executor`); the output may also be an fsspec URL
(:mod:`gear_rig_sim.sweeps.storage`). Either way the manifest is written here, by the client only.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import os
import re
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

import yaml

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.interrupts import interrupt, stop_on_signals
from gear_rig_sim.progress import ProgressBar
from gear_rig_sim.sweeps.executors import Executor, make_executor
from gear_rig_sim.sweeps.runs import COLUMNS, DONE, FAILED, INTERRUPTED, PENDING, RunSpec, manifest_row
from gear_rig_sim.sweeps.storage import Location

MANIFEST_JSON = "manifest.json"
MANIFEST_CSV = "manifest.csv"

_NAME = re.compile(r"^[A-Za-z0-9_.+-]+$")
_SCENARIO_KEYS = {"name", "description", "base", "duration", "set", "labels", "runs", "grid"}
_RUN_KEYS = {"name", "labels", "set"}


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file."""

    name: str
    description: str
    path: Path
    runs: tuple[RunSpec, ...]


@dataclass
class SweepResult:
    """What :func:`run_sweep` did; ``rows`` is the manifest (one dict per run)."""

    out_dir: Path | str  #: the output folder, or its fsspec URL
    rows: list[dict[str, Any]] = field(default_factory=list)
    skipped: int = 0  #: runs already done before this call

    def count(self, status: str) -> int:
        """Runs with that status."""
        return sum(1 for row in self.rows if row["status"] == status)

    @property
    def ok(self) -> bool:
        """Every run is done."""
        return all(row["status"] == DONE for row in self.rows)


def _mapping(value: Any, where: str) -> dict[str, Any]:
    if value is None:
        return {}
    if not isinstance(value, Mapping):
        raise ConfigError(where, "must be a mapping of names to values")
    return {str(k): v for k, v in value.items()}


def _slug(value: Any) -> str:
    text = re.sub(r"[^A-Za-z0-9_.+-]+", "-", str(value)).strip("-")
    return text or "x"


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file (names, shape); the overrides are checked per run.

    Raises:
        ConfigError: the file is missing, not YAML, or malformed (the message names the key).
    """
    path = Path(path)
    try:
        tree = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ConfigError(str(path), f"cannot read the scenario file ({exc.strerror})") from None
    except yaml.YAMLError as exc:
        raise ConfigError(str(path), f"not valid YAML ({exc})") from None
    if not isinstance(tree, Mapping):
        raise ConfigError(str(path), "a scenario file must hold a mapping")
    unknown = set(map(str, tree)) - _SCENARIO_KEYS
    if unknown:
        valid = ", ".join(sorted(_SCENARIO_KEYS))
        raise ConfigError(f"{path}: {sorted(unknown)[0]}", f"unknown scenario key; valid: {valid}")
    name = str(tree.get("name") or path.stem)
    base_text = tree.get("base")
    base = str((path.parent / str(base_text)).resolve()) if base_text else None
    if base is not None and not Path(base).is_file():
        raise ConfigError(f"{path}: base", f"the base parameter file {base} does not exist")
    try:
        duration = float(tree.get("duration", 0.1))
    except (TypeError, ValueError):
        raise ConfigError(f"{path}: duration", f"must be a number of seconds (got {tree.get('duration')!r})") from None
    if not duration > 0.0:
        raise ConfigError(f"{path}: duration", f"must be positive (got {duration})")
    common = _mapping(tree.get("set"), f"{path}: set")
    common_labels = _mapping(tree.get("labels"), f"{path}: labels")
    listed = tree.get("runs") or [{"name": name}]
    if not isinstance(listed, list):
        raise ConfigError(f"{path}: runs", "must be a list of runs")
    grid = _mapping(tree.get("grid"), f"{path}: grid")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{path}: grid.{key}", "must be a non-empty list of values")
    points = [dict(zip(grid, combo)) for combo in itertools.product(*grid.values())]
    runs: list[RunSpec] = []
    for i, entry in enumerate(listed):
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{path}: runs[{i}]", "must be a mapping (name, labels, set)")
        extra = set(map(str, entry)) - _RUN_KEYS
        if extra:
            raise ConfigError(f"{path}: runs[{i}].{sorted(extra)[0]}", "unknown run key; valid: name, labels, set")
        run_name = str(entry.get("name") or f"run{i:03d}")
        for point in points:
            full = run_name
            if point:
                full += "_" + "_".join(f"{k.rsplit('.', 1)[-1]}-{_slug(v)}" for k, v in point.items())
            if not _NAME.match(full):
                raise ConfigError(f"{path}: runs[{i}].name", f"{full!r} may only hold letters, digits and _.+-")
            overrides = {**common, **_mapping(entry.get("set"), f"{path}: runs[{i}].set"), **point}
            labels = {**common_labels, **_mapping(entry.get("labels"), f"{path}: runs[{i}].labels")}
            labels.update({k: v for k, v in point.items()})
            runs.append(RunSpec(full, overrides, {k: str(v) for k, v in labels.items()}, duration, base))
    names = [r.name for r in runs]
    duplicates = sorted({n for n in names if names.count(n) > 1})
    if duplicates:
        raise ConfigError(f"{path}: runs", f"run names must be unique (repeated: {', '.join(duplicates)})")
    return Scenario(name, str(tree.get("description") or ""), path, tuple(runs))


# -- the sweep (parent process) --------------------------------------------------------------


def write_manifest(out: str | Path | Location, rows: list[dict[str, Any]]) -> None:
    """Write ``manifest.json`` and ``manifest.csv`` (labels and overrides as JSON), atomically."""
    location = Location.of(out)
    location.write_text(MANIFEST_JSON, json.dumps(rows, indent=2, sort_keys=False) + "\n")
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=COLUMNS, lineterminator="\n")
    writer.writeheader()
    for row in rows:
        flat = dict(row)
        flat["labels"] = json.dumps(row["labels"], sort_keys=True)
        flat["overrides"] = json.dumps(row["overrides"], sort_keys=True)
        writer.writerow(flat)
    location.write_text(MANIFEST_CSV, buffer.getvalue())


def read_manifest(out: str | Path | Location) -> list[dict[str, Any]]:
    """The rows of ``manifest.json`` (empty if there is none or it is unreadable)."""
    text = Location.of(out).read_text(MANIFEST_JSON)
    try:
        rows = json.loads(text) if text is not None else []
    except ValueError:
        return []
    return [r for r in rows if isinstance(r, dict) and "name" in r] if isinstance(rows, list) else []


def run_sweep(
    scenario_path: str | Path,
    out_dir: str | Path,
    workers: int | None = None,
    *,
    executor: str | Executor = "local",
    scheduler: str | None = None,
    retries: int = 2,
    progress: IO[str] | None = sys.stderr,
) -> SweepResult:
    """Run (or resume) every run of a scenario on an executor.

    Args:
        scenario_path: the scenario YAML file.
        out_dir: the output folder (created if needed), or an fsspec URL (``s3://bucket/runs``).
        workers: parallel runs: worker processes of ``local``, or of the ``dask``
            ``LocalCluster`` (default: one per core, at most one per run; ignored with
            ``scheduler``).
        executor: ``local`` (processes on this machine), ``dask`` (a dask.distributed
            cluster), or an :class:`~gear_rig_sim.sweeps.executors.Executor` instance.
        scheduler: with ``dask``: the address of an existing scheduler (default: a
            ``LocalCluster`` on 127.0.0.1).
        retries: with ``dask``: how many times a run whose worker died is submitted again.
        progress: where the progress bar goes (None: no bar).

    Returns:
        The manifest rows; failed runs carry their reason in ``message``.

    Raises:
        ConfigError: the scenario file is malformed, or the executor is unknown or unavailable.
        KeyboardInterrupt: SIGINT/SIGTERM stopped the sweep (the manifest says what is done;
            run again to finish).
    """

    scenario = load_scenario(scenario_path)
    out = Location.of(out_dir)
    out.prepare()
    out.remove_partials()
    previous = {row["name"]: row for row in read_manifest(out)}
    result = SweepResult(out.target if out.is_url else out.folder)
    todo: list[RunSpec] = []
    for spec in scenario.runs:
        old = previous.get(spec.name)
        final = out.exists(spec.file)
        if final and (old is None or old.get("key") == spec.key):
            if old is not None and old.get("status") == DONE:
                row = old
            else:
                row = manifest_row(spec, DONE, "complete file found on resume")
            result.rows.append(row)
            result.skipped += 1
            continue
        if final:
            out.remove(spec.file)  # recorded from another version of the scenario
        result.rows.append(manifest_row(spec, PENDING))
        todo.append(spec)
    write_manifest(out, result.rows)
    position = {row["name"]: i for i, row in enumerate(result.rows)}
    total = len(result.rows)
    bar = ProgressBar(f"sweep {scenario.name}", "runs", enabled=progress is not None, stream=progress, counts=True)

    def failed() -> str:
        count = result.count(FAILED)
        return f", {count} failed" if count else ""

    bar(result.skipped, total)
    if not todo:
        return result
    count = max(1, min(workers or os.cpu_count() or 1, len(todo)))
    runner = make_executor(executor, workers=count, scheduler=scheduler, retries=retries)
    try:
        with stop_on_signals(interrupt), runner:  # SIGTERM ends the sweep like Ctrl-C
            for row in runner.run(todo, out):
                result.rows[position[row["name"]]] = row
                write_manifest(out, result.rows)
                bar(total - result.count(PENDING), total, failed())
    except KeyboardInterrupt:
        out.remove_partials()
        for i, row in enumerate(result.rows):
            if row["status"] == PENDING:
                result.rows[i] = {**row, "status": INTERRUPTED, "message": "sweep interrupted; run it again"}
        write_manifest(out, result.rows)
        bar.finish(total - result.count(INTERRUPTED), total, failed())
        raise
    out.remove_partials()  # what workers that died mid-run left (their runs were redone)
    return result


__all__ = [
    "Scenario",
    "SweepResult",
    "load_scenario",
    "read_manifest",
    "run_sweep",
    "write_manifest",
]
