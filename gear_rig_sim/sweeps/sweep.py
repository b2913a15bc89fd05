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

Everything is checked before a run starts (:func:`load_scenario`): the scenario file and the
base parameter file must be small UTF-8 YAML files of bounded nesting, the base file must be a
parameter file with known names, the duration a number of seconds up to
:data:`~gear_rig_sim.model.sections.TIME_LIMIT`, ``runs`` (if given) a non-empty list; a problem
is one :class:`~gear_rig_sim.errors.ConfigError` naming the file. Grid runs are named
``<run>_<key>-<value>``: signs and dots kept, other characters as ``_``, and values that would
still spell alike told apart by a digest, so names stay file-safe and unique (also ignoring case).

:func:`run_sweep` records each run to ``DIR/<name>.mcap`` (see :mod:`gear_rig_sim.recording.recorder`)
in worker processes (one per core by default) and keeps ``DIR/manifest.json`` and
``DIR/manifest.csv`` (:mod:`gear_rig_sim.sweeps.manifest`; one row per run: file, labels,
overrides, duration, status, message, samples, wall time, key, scenario), rewritten atomically
after a run once 1/:data:`MANIFEST_SHARE` times the last rewrite's time has passed since it,
and at the end: after every run of a small sweep, less often in a large one (each rewrite writes
every row, 30 ms at 1,000 rows: one per run made the client's work grow with the square of the
runs). A run finished since the last rewrite is found complete on resume and kept. A run is
written under a temporary name and renamed when complete, so a final name always holds a
complete file. A sweep holds a
lock on its output (:mod:`gear_rig_sim.sweeps.lock`) from before it touches a file, so a second
sweep there is refused, and an output holds one scenario (a manifest of another is refused, as
is one that does not read as a manifest: it is never replaced). Restarting a sweep checks every
run's file before it changes anything (a folder or FIFO where a run's file should be is refused),
then removes stale temporary files and skips the runs whose file exists (and whose spec is
unchanged) once the file is verified: it must read back as a complete recording of that run's
own parameters and labels, with the manifest's sample count (:mod:`gear_rig_sim.sweeps.resume`);
any other file runs again, with a note. A run whose overrides are invalid fails alone, with the
reason in the manifest. When the output fails while runs are going (an object store gone), the
sweep stops with :class:`~gear_rig_sim.sweeps.storage.OutputError`; what it holds stays.

Where the runs execute is an executor (:mod:`gear_rig_sim.sweeps.executors`): ``local`` (the process
pool above, the default) or ``dask`` (a dask.distributed cluster,
:mod:`gear_rig_sim.sweeps.dask_executor`), each task a group of runs recorded together (up to 8
of one shape in lock step); the output may also be an fsspec URL
(:mod:`gear_rig_sim.sweeps.storage`). Either way the manifest is written here, by the client only.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import os
import re
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Any

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.interrupts import interrupt, stop_on_signals
from gear_rig_sim.progress import ProgressBar
from gear_rig_sim.sweeps.executors import Executor, check_executor, make_executor, shares_process
from gear_rig_sim.sweeps.lock import OutputLock
from gear_rig_sim.sweeps.manifest import MANIFEST_CSV, MANIFEST_JSON, previous_rows, read_manifest, write_manifest
from gear_rig_sim.sweeps.resume import Plan, plan_resume
from gear_rig_sim.sweeps.runs import DONE, FAILED, INTERRUPTED, PENDING, Row, RunSpec
from gear_rig_sim.sweeps.storage import PROCESS_LOCAL_SCHEMES, Location, OutputError
from gear_rig_sim.yaml12 import MAX_YAML_BYTES, MAX_YAML_DEPTH, load_yaml_file

#: Deepest nesting of a scenario or base parameter file (the YAML reader's bound; its other
#: bounds, :mod:`gear_rig_sim.yaml12`'s, apply too).
MAX_DEPTH = MAX_YAML_DEPTH
#: While runs finish, rewriting the manifest takes at most this share of the client's time.
MANIFEST_SHARE = 0.05
#: Largest scenario file, bytes (a base parameter file: any parameter file's, ``MAX_YAML_BYTES``).
MAX_SCENARIO_BYTES = 16 * 2**20
#: Most runs in one scenario.
MAX_RUNS = 100_000
#: Longest run name, characters (its file name stays within the common 255-byte limit).
MAX_NAME = 200

_NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.+-]*$")
_UNSAFE = re.compile(r"[^A-Za-z0-9_.+-]+")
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
    notes: list[str] = field(default_factory=list)  #: what the sweep said besides its progress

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


def _check_ros_parameters(tree: Any, key: str, subject: str) -> None:
    """In a parameter file every ``ros__parameters`` is a mapping (the tree is bounded already:
    :func:`~gear_rig_sim.yaml12.load_yaml_file` counted its values, aliases at each use)."""
    stack: list[Any] = [tree]
    while stack:
        node = stack.pop()
        if isinstance(node, Mapping):
            if "ros__parameters" in node and not isinstance(node["ros__parameters"], Mapping):
                value = node["ros__parameters"]
                got = "null" if value is None else f"a {type(value).__name__}"
                raise ConfigError(key, f"{subject}: ros__parameters must be a mapping of names to values (got {got})")
            stack.extend(node.values())
        elif isinstance(node, list):
            stack.extend(node)


def _yaml_file(path: Path, key: str, what: str, limit: int) -> Any:
    """The YAML tree of a small UTF-8 file, within :mod:`gear_rig_sim.yaml12`'s bounds
    (:func:`~gear_rig_sim.yaml12.load_yaml_file`); any other file is a ConfigError (``key``: problem)."""
    try:
        return load_yaml_file(path, what, limit)
    except ConfigError as exc:
        raise ConfigError(key, exc.problem if key == str(path) else str(exc)) from None


def _check_base(base: Path, key: str) -> None:
    """The base parameter file must read as parameters with known names (values are checked per
    run, with the run's overrides)."""
    from gear_rig_sim.model.params import check_names
    from gear_rig_sim.ros.params_file import yaml_values

    subject = f"the base parameter file {base}"
    tree = _yaml_file(base, key, "the base parameter file", MAX_YAML_BYTES)
    _check_ros_parameters(tree, key, subject)
    if tree is not None and not isinstance(tree, Mapping):
        raise ConfigError(key, f"{subject} must hold a mapping of names to values")
    try:
        check_names(yaml_values(tree, str(base)), f"in {base}")
    except ConfigError as exc:
        raise ConfigError(key, str(exc)) from None
    except Exception as exc:  # noqa: BLE001 - the reader's own failures, said in one line
        raise ConfigError(key, f"{subject} is not a parameter file ({type(exc).__name__}: {exc})") from None


def _digest(text: str, size: int) -> str:
    return hashlib.sha256(text.encode()).hexdigest()[:size]


def _identity(value: Any) -> str:
    return f"{type(value).__name__}:{json.dumps(value, sort_keys=True, default=repr)}"


def _slugs(values: list[Any]) -> list[str]:
    """File-safe spellings of one grid key's values: letters, digits and ``_.+-`` kept (so
    ``-5`` and ``5`` differ), other characters as ``_``; distinct values that still spell alike
    (ignoring case) get a digest each."""
    plain = [_UNSAFE.sub("_", str(value)) or "_" for value in values]
    spelled: dict[str, set[str]] = {}
    for value, slug in zip(values, plain):
        spelled.setdefault(slug.casefold(), set()).add(_identity(value))
    return [
        slug if len(spelled[slug.casefold()]) == 1 else f"{slug}.{_digest(_identity(value), 6)}"
        for value, slug in zip(values, plain)
    ]


def _duration(value: Any, key: str) -> float:
    """A scenario's simulated time per run, s: a positive number up to
    :data:`~gear_rig_sim.model.sections.TIME_LIMIT` (the bound of ``--duration``)."""
    from gear_rig_sim.model.sections import TIME_LIMIT

    if isinstance(value, bool) or not isinstance(value, (int, float)):
        quoted = " (write it without quotes)" if isinstance(value, str) else ""
        raise ConfigError(key, f"must be a number of seconds (got {value!r}){quoted}")
    try:
        duration = float(value)
    except OverflowError:  # an integer beyond any float
        duration = math.inf
    if not (math.isfinite(duration) and duration > 0.0):
        raise ConfigError(key, f"must be a positive, finite number of seconds (got {duration})")
    if duration > TIME_LIMIT:
        raise ConfigError(key, f"{duration:g} s is more than {TIME_LIMIT:g} s (115 days) of simulated time")
    return duration


def load_scenario(path: str | Path) -> Scenario:
    """Read and check a scenario file and its base parameter file; the overrides are checked
    per run.

    Raises:
        ConfigError: either file is missing, a folder, not UTF-8, not YAML, too large or too
            deeply nested, or malformed (the message names the file and the key).
    """
    path = Path(path)
    tree = _yaml_file(path, str(path), "a scenario file", MAX_SCENARIO_BYTES)
    if not isinstance(tree, Mapping):
        raise ConfigError(str(path), "a scenario file must hold a mapping")
    unknown = set(map(str, tree)) - _SCENARIO_KEYS
    if unknown:
        valid = ", ".join(sorted(_SCENARIO_KEYS))
        raise ConfigError(f"{path}: {sorted(unknown)[0]}", f"unknown scenario key; valid: {valid}")
    name = str(tree.get("name") or path.stem)
    base_text = tree.get("base")
    base: str | None = None
    if base_text:
        if not isinstance(base_text, str):
            raise ConfigError(f"{path}: base", f"must be the name of a parameter file (got {base_text!r})")
        try:
            base_path = (path.parent / base_text).resolve()
        except (OSError, RuntimeError, ValueError) as exc:
            raise ConfigError(f"{path}: base", f"{base_text!r} is not a usable file name ({exc})") from None
        _check_base(base_path, f"{path}: base")
        base = str(base_path)
    duration = _duration(tree.get("duration", 0.1), f"{path}: duration")
    common = _mapping(tree.get("set"), f"{path}: set")
    common_labels = _mapping(tree.get("labels"), f"{path}: labels")
    listed = tree.get("runs")
    if listed is None:
        listed = [{"name": name}]
    elif not isinstance(listed, list):
        raise ConfigError(f"{path}: runs", "must be a list of runs")
    elif not listed:
        raise ConfigError(f"{path}: runs", "is empty: list the runs, or leave the key out for one run of the scenario")
    grid = _mapping(tree.get("grid"), f"{path}: grid")
    for key, values in grid.items():
        if not isinstance(values, list) or not values:
            raise ConfigError(f"{path}: grid.{key}", "must be a non-empty list of values")
    total = len(listed) * math.prod(len(values) for values in grid.values())
    if total > MAX_RUNS:
        raise ConfigError(f"{path}: grid", f"makes {total} runs (at most {MAX_RUNS})")
    slugs = {key: _slugs(values) for key, values in grid.items()}
    keys = {key: _UNSAFE.sub("_", key.rsplit(".", 1)[-1]) or "_" for key in grid}
    points: list[tuple[dict[str, Any], str]] = []
    for index in itertools.product(*(range(len(values)) for values in grid.values())):
        point = {key: grid[key][j] for key, j in zip(grid, index)}
        points.append((point, "_".join(f"{keys[key]}-{slugs[key][j]}" for key, j in zip(grid, index))))
    runs: list[RunSpec] = []
    for i, entry in enumerate(listed):
        if not isinstance(entry, Mapping):
            raise ConfigError(f"{path}: runs[{i}]", "must be a mapping (name, labels, set)")
        extra = set(map(str, entry)) - _RUN_KEYS
        if extra:
            raise ConfigError(f"{path}: runs[{i}].{sorted(extra)[0]}", "unknown run key; valid: name, labels, set")
        run_name = str(entry.get("name") or f"run{i:03d}")
        if not _NAME.match(run_name) or len(run_name) > MAX_NAME:
            raise ConfigError(
                f"{path}: runs[{i}].name",
                f"{run_name!r} may only hold letters, digits and _.+- (not first: . or -), at most {MAX_NAME}",
            )
        run_set = _mapping(entry.get("set"), f"{path}: runs[{i}].set")
        run_labels = _mapping(entry.get("labels"), f"{path}: runs[{i}].labels")
        for point, suffix in points:
            full = f"{run_name}_{suffix}" if suffix else run_name
            if len(full) > MAX_NAME:
                full = f"{full[: MAX_NAME - 9]}.{_digest(full, 8)}"
            labels = {**common_labels, **run_labels, **point}
            runs.append(RunSpec(
                full, {**common, **run_set, **point}, {k: str(v) for k, v in labels.items()}, duration, base, name
            ))
    seen: dict[str, str] = {}
    repeated: set[str] = set()
    for run in runs:
        folded = run.name.casefold()
        if folded in seen:
            repeated.update((seen[folded], run.name))
        seen.setdefault(folded, run.name)
    if repeated:
        raise ConfigError(
            f"{path}: runs", f"run names must be unique, also ignoring case (repeated: {', '.join(sorted(repeated))})"
        )
    return Scenario(name, str(tree.get("description") or ""), path, tuple(runs))


# -- the sweep (parent process) --------------------------------------------------------------


def _with_note(row: Row, note: str) -> Row:
    return {**row, "message": f"{note}; {row['message']}" if row["message"] else note}


def _output(out_dir: str | Path, storage_options: Mapping[str, Any] | None, executor: str | Executor) -> Location:
    """The output location, checked against the executor, and created."""
    out = Location.of(out_dir, storage_options)
    if storage_options and not out.is_url:
        raise ConfigError("--storage-option", f"needs an fsspec URL as --out (got the folder {out.target})")
    if out.scheme in PROCESS_LOCAL_SCHEMES and not shares_process(executor):
        name = executor if isinstance(executor, str) else getattr(executor, "name", type(executor).__name__)
        raise ConfigError(
            "--out",
            f"{out.target}: a {out.scheme}:// URL exists only inside this process and the {name} executor's "
            "workers are other processes, so its files would be lost; use a folder or a shared URL (file://, s3://)",
        )
    try:
        out.prepare()
    except ConfigError:
        raise
    except (FileExistsError, NotADirectoryError):
        raise ConfigError("--out", f"{out.target} is a file, not a folder") from None
    except OSError as exc:
        raise ConfigError("--out", f"cannot create {out.target} ({exc.strerror or exc})") from None
    except Exception as exc:  # noqa: BLE001 - a URL: a missing backend, credentials, the network
        raise ConfigError("--out", f"cannot use {out.target} ({_line(exc)})") from None
    return out


def _line(exc: BaseException) -> str:
    """An exception as ``Type: message``, on one line."""
    from gear_rig_sim.recording.mcapread import exc_line

    return f"{type(exc).__name__}: {exc_line(exc)}"


def _lock(out: Location) -> OutputLock:
    """The output's lock, taken."""
    lock = OutputLock(out)
    try:
        return lock.acquire()
    except ConfigError:
        raise
    except OSError as exc:
        raise ConfigError("--out", f"cannot write the lock {lock.where} ({exc.strerror or exc})") from None
    except Exception as exc:  # noqa: BLE001 - a URL: credentials, the network
        raise ConfigError("--out", f"cannot write the lock {lock.where} ({_line(exc)})") from None


def _remove(out: Location, name: str) -> None:
    try:
        out.remove(name)
    except Exception as exc:  # noqa: BLE001 - OSError for a folder, many kinds for a URL
        raise ConfigError(out.url(name), f"cannot remove it to record the run again ({exc}); move it away") from None


def run_sweep(
    scenario_path: str | Path,
    out_dir: str | Path,
    workers: int | None = None,
    *,
    executor: str | Executor = "local",
    scheduler: str | None = None,
    retries: int = 2,
    storage_options: Mapping[str, Any] | None = None,
    progress: IO[str] | None = sys.stderr,
) -> SweepResult:
    """Run (or resume) every run of a scenario on an executor.

    Everything is checked before the first run starts and before anything is written: the
    scenario and its base file, the executor (an existing scheduler must answer), then the
    output (created, then locked against other sweeps) and, on resume, its manifest and every
    final file found there.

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
        retries: how many times a run whose worker died is submitted again.
        storage_options: fsspec options of a URL ``out_dir`` (e.g. ``endpoint_url``); the
            workers get them too.
        progress: where the progress bar and notes go (None: nowhere).

    Returns:
        The manifest rows; failed runs carry their reason in ``message``.

    Raises:
        ConfigError: the scenario or base file is malformed, the executor is unknown or
            unavailable, the output cannot be used, another sweep or scenario holds it, its
            manifest is not one, or something other than a file is where a run's file should be.
        OutputError: the output failed while runs went (what it holds is kept).
        KeyboardInterrupt: SIGINT/SIGTERM stopped the sweep (the manifest says what is done;
            run again to finish).
    """
    scenario = load_scenario(scenario_path)
    check_executor(executor, scheduler, retries)
    out = _output(out_dir, storage_options, executor)
    lock = _lock(out)
    try:
        result = SweepResult(out.target if out.is_url else out.folder)

        def say(note: str) -> None:
            result.notes.append(note)
            if progress is not None:
                print(f"sweep {scenario.name}: {note}", file=progress, flush=True)

        for note in lock.notes:
            say(note)
        return _sweep(scenario, out, result, say, workers, executor, scheduler, retries, progress)
    finally:
        lock.release()


def _plan(scenario: Scenario, out: Location) -> Plan:
    """The resume plan (:mod:`gear_rig_sim.sweeps.resume`); a URL that fails here is refused."""
    try:
        return plan_resume(out, scenario.runs, previous_rows(out, scenario.name))
    except ConfigError:
        raise
    except Exception as exc:  # noqa: BLE001 - a URL: credentials, the network
        raise ConfigError("--out", f"cannot read {out.target} ({_line(exc)})") from None


def _stored(out: Location, action: Callable[[], object], what: str) -> None:
    """Do ``action`` on the output while runs go; a failure stops the sweep (OutputError)."""
    try:
        action()
    except Exception as exc:  # noqa: BLE001 - OSError for a folder, many kinds for a URL
        raise OutputError(
            f"cannot {what} in {out.target} ({_line(exc)}); what it holds is kept: run the same command again "
            "to resume"
        ) from None


def _sweep(
    scenario: Scenario,
    out: Location,
    result: SweepResult,
    say: Callable[[str], None],
    workers: int | None,
    executor: str | Executor,
    scheduler: str | None,
    retries: int,
    progress: IO[str] | None,
) -> SweepResult:
    """The sweep proper, with the output locked: resume plan (every check before any change),
    runs, manifest."""
    plan = _plan(scenario, out)
    for name in plan.remove:
        _remove(out, name)
    for note in plan.notes:
        say(note)
    result.rows, result.skipped, todo, redone = plan.rows, plan.skipped, plan.todo, plan.redone

    saved = cost = 0.0  # when the manifest was last written, and how long that took (s)

    def save() -> None:
        nonlocal saved, cost
        start = time.monotonic()
        _stored(out, lambda: write_manifest(out, result.rows), f"write {MANIFEST_JSON}")
        saved = time.monotonic()
        cost = saved - start

    _stored(out, out.remove_partials, "remove stale temporary files")
    save()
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
                if row["name"] in redone:
                    row = _with_note(row, redone[row["name"]])
                result.rows[position[row["name"]]] = row
                if time.monotonic() - saved >= cost / MANIFEST_SHARE:
                    save()
                bar(total - result.count(PENDING), total, failed())
    except KeyboardInterrupt:
        _stored(out, out.remove_partials, "remove temporary files")
        for i, row in enumerate(result.rows):
            if row["status"] == PENDING:
                result.rows[i] = {**row, "status": INTERRUPTED, "message": "sweep interrupted; run it again"}
        save()
        bar.finish(total - result.count(INTERRUPTED), total, failed())
        raise
    save()
    # what workers that died mid-run left (their runs were redone)
    _stored(out, out.remove_partials, "remove temporary files")
    return result


__all__ = [
    "MANIFEST_CSV",
    "MANIFEST_JSON",
    "MANIFEST_SHARE",
    "MAX_DEPTH",
    "MAX_NAME",
    "MAX_RUNS",
    "Scenario",
    "SweepResult",
    "load_scenario",
    "read_manifest",
    "run_sweep",
    "write_manifest",
]
