"""A sweep as ML users load it: the catalogue of its runs, labelled windows, a split by run.

:func:`open_sweep` reads a sweep's output (a folder or an fsspec URL) as
:func:`gear_rig_sim.sweeps.sweep.run_sweep` left it::

    sweep = open_sweep("runs/")                # or "s3://bucket/runs", storage_options={...}
    sweep.table                                # pandas: one row per run, labels as columns
    train, test = sweep.split(0.25, seed=0)    # run names: no run on both sides
    for w in sweep.windows(["accel_x", "accel_y"], length=1024, hop=512, runs=train):
        w.data, w.labels, w.severity           # (2, 1024) float64, the run's labels

A run's file is data only once it is verified as the sweep's resume verifies it
(:func:`gear_rig_sim.sweeps.resume.check_file`): read back in full, a complete recording of
that run's own parameters, labels, overrides and sample count (the manifest row's). Anything
else is reported, never returned: :attr:`Sweep.problems` (run name or file → why), and the
table's ``status`` (``ok``, ``missing``, ``damaged``, ``foreign``, ``unverified``, or the
manifest's ``failed`` / ``pending`` / ``interrupted``). An ``.mcap`` file the manifest does not
name is ``foreign``. A URL's files are downloaded once into a temporary folder that
:meth:`Sweep.close` (or ``with``) removes. pandas is imported only by :attr:`Sweep.table`.
"""

from __future__ import annotations

import math
import tempfile
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import TYPE_CHECKING, Any

import numpy as np

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.events import Event
from gear_rig_sim.recording.dataset import Dataset, load

if TYPE_CHECKING:
    import pandas

    from gear_rig_sim.sweeps.runs import Row, RunSpec
    from gear_rig_sim.sweeps.storage import Location

#: The channel that holds the fault's severity in force, sample by sample.
SEVERITY = "fault_severity"
#: The table's columns of the parameters that vary (labels keep their own names).
PARAMETER_PREFIX = "param."
#: Samples read from a recording at a time (memory stays bounded by this, not by a run).
BLOCK_SAMPLES = 16384


@dataclass(frozen=True)
class Run:
    """One verified run of a sweep: its recording (samples read on demand) and manifest row."""

    name: str
    file: str
    dataset: Dataset  #: lazily read (:func:`gear_rig_sim.recording.dataset.load`)
    row: Mapping[str, Any]  #: the manifest row, as the check gives it (samples: the file's)

    @property
    def labels(self) -> dict[str, str]:
        return dict(self.dataset.labels)

    @property
    def samples(self) -> int:
        """The sample count (verified against the manifest)."""
        return int(self.row["samples"])

    @property
    def sample_rate(self) -> float:
        """Hz."""
        return float(self.dataset.parameters["output.sample_rate"])

    @property
    def events(self) -> list[Event]:
        return list(self.dataset.events)


@dataclass(frozen=True)
class Window:
    """``length`` consecutive samples of the chosen channels of one run, from sample ``offset``.

    ``severity`` is the fault's severity in force at the window's last sample (the
    ``fault_severity`` channel where recorded, else the run's ``fault.severity``; None for a
    run without a fault).
    """

    run: str
    offset: int  #: index of the first sample in the run
    data: np.ndarray  #: (channels, length), float64, SI units
    labels: Mapping[str, str]
    severity: float | None


@dataclass
class Sweep:
    """The runs of a sweep that are data, and what is wrong with the others (see the module)."""

    location: str  #: the folder or URL, as given
    runs: dict[str, Run]  #: name → verified run, in manifest order
    problems: dict[str, str]  #: run name (or unlisted file) → why it is not data
    statuses: dict[str, str]  #: every manifest run (and unlisted file) → its status
    rows: list[Row]  #: the manifest rows
    _scratch: tempfile.TemporaryDirectory[str] | None = field(default=None, repr=False)

    def __enter__(self) -> Sweep:
        return self

    def __exit__(self, kind: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Remove the downloaded copies of a URL's files (a folder's are read in place)."""
        if self._scratch is not None:
            self._scratch.cleanup()
            self._scratch = None

    @property
    def varying(self) -> list[str]:
        """The parameters (dotted names) whose values differ between the verified runs."""
        runs = list(self.runs.values())
        if len(runs) < 2:
            return []
        names = sorted(set().union(*(r.dataset.parameters for r in runs)))
        return [n for n in names if len({repr(r.dataset.parameters.get(n)) for r in runs}) > 1]

    @property
    def table(self) -> pandas.DataFrame:
        """One row per run: name, file, status, message, every label, the varying parameters
        (``param.<dotted name>``),
        sample_rate (Hz), duration (s), samples and events (a list of
        :class:`~gear_rig_sim.model.events.Event`); a run that is not data has no figures."""
        import pandas as pd

        labels = sorted({k for row in self.rows for k in _labels_of(row)})
        varying = self.varying
        records = []
        for name, status in self.statuses.items():
            row = next((r for r in self.rows if r.get("name") == name), {})
            run = self.runs.get(name)
            record: dict[str, Any] = {
                "name": name, "file": row.get("file", name), "status": status, "message": self.problems.get(name, ""),
            }
            record.update({k: _labels_of(row).get(k) for k in labels})
            for key in varying:
                record[PARAMETER_PREFIX + key] = run.dataset.parameters.get(key) if run else None
            record["sample_rate"] = run.sample_rate if run else math.nan
            record["duration"] = float(run.row["duration"]) if run else math.nan
            record["samples"] = run.samples if run else 0
            record["events"] = run.events if run else []
            records.append(record)
        parameters = [PARAMETER_PREFIX + k for k in varying]
        columns = ["name", "file", "status", "message", *labels, *parameters, "sample_rate", "duration", "samples",
                   "events"]
        return pd.DataFrame.from_records(records, columns=columns)

    def split(
        self, test: float = 0.25, seed: int = 0, runs: Iterable[str] | None = None
    ) -> tuple[list[str], list[str]]:
        """(train, test) run names: a seeded shuffle of the verified runs (or ``runs``), the
        first ``round(test * n)`` (at least one, at most n - 1 of two or more) to test. A run
        is never on both sides, so no window of it leaks between them."""
        if not 0.0 < test < 1.0:
            raise ValueError(f"test must be a fraction between 0 and 1 (got {test})")
        names = self._chosen(runs)
        order = [names[i] for i in np.random.default_rng(seed).permutation(len(names))]
        count = min(max(1, round(test * len(order))), max(len(order) - 1, 0)) if len(order) > 1 else 0
        return sorted(order[count:]), sorted(order[:count])

    def count_windows(self, length: int, hop: int, runs: Iterable[str] | None = None, skip: int = 0) -> int:
        """How many windows :meth:`windows` yields: Σ floor((n − skip − length) / hop) + 1 over
        the runs long enough."""
        _check_window(length, hop, skip)
        counts = (self.runs[name].samples - skip for name in self._chosen(runs))
        return sum((n - length) // hop + 1 for n in counts if n >= length)

    def windows(
        self, channels: Sequence[str], length: int, hop: int, runs: Iterable[str] | None = None, skip: int = 0
    ) -> Iterator[Window]:
        """Every window of ``length`` samples, ``hop`` apart, of each run (all verified runs, or
        ``runs`` in that order), after its first ``skip`` samples; lazily, one block of the file
        at a time (memory: a block and a window, whatever the sweep's size).

        Raises:
            ValueError: length or hop below 1, skip below 0.
            KeyError: a run that is not data, or a channel the recording does not hold.
        """
        _check_window(length, hop, skip)
        for name in self._chosen(runs):
            yield from _run_windows(self.runs[name], list(channels), length, hop, skip)

    def _chosen(self, runs: Iterable[str] | None) -> list[str]:
        names = list(self.runs) if runs is None else list(runs)
        for name in names:
            if name not in self.runs:
                why = self.problems.get(name, "no run of that name in the sweep")
                raise KeyError(f"run {name!r} is not data: {why}")
        return names


def _labels_of(row: Mapping[str, Any]) -> dict[str, str]:
    labels = row.get("labels")
    return {str(k): str(v) for k, v in labels.items()} if isinstance(labels, dict) else {}


def _check_window(length: int, hop: int, skip: int) -> None:
    if length < 1 or hop < 1 or skip < 0:
        raise ValueError(f"length and hop must be at least 1 and skip at least 0 (got {length}, {hop}, {skip})")


def _run_windows(run: Run, channels: list[str], length: int, hop: int, skip: int) -> Iterator[Window]:
    """The windows of one run, from a rolling buffer of the chosen channels (and the severity)."""
    fallback = run.dataset.parameters.get("fault.severity") if run.dataset.parameters.get("fault.type") not in (
        None, "", "none") else None
    labels = run.labels
    buffer = np.empty((len(channels), 0))
    severity = np.empty(0)
    start = 0  # index in the run of buffer[:, 0]
    offset = skip  # the next window's first sample
    for block in run.dataset.iter_blocks(BLOCK_SAMPLES):
        missing = [c for c in channels if c not in block]
        if missing:
            raise KeyError(f"run {run.name!r} has no channel {missing[0]!r}; channels: {', '.join(block)}")
        buffer = np.concatenate([buffer, np.stack([block[c] for c in channels])], axis=1)
        if SEVERITY in block:
            severity = np.concatenate([severity, block[SEVERITY]])
        while offset + length <= start + buffer.shape[1]:
            at = offset - start
            level = float(severity[at + length - 1]) if severity.size else fallback
            yield Window(run.name, offset, buffer[:, at : at + length].copy(), labels, level)
            offset += hop
        drop = min(offset - start, buffer.shape[1])
        buffer, start = buffer[:, drop:], start + drop
        if severity.size:
            severity = severity[drop:]


def _manifest(location: Location) -> list[Row]:
    """The manifest rows, checked as a resumed sweep checks them (one scenario, a list of rows)."""
    from gear_rig_sim.sweeps.manifest import MANIFEST_JSON, previous_rows, read_manifest

    if location.kind(MANIFEST_JSON) is None:
        raise ConfigError(str(location.target), f"holds no {MANIFEST_JSON}: not the output of a sweep")
    first = next((str(r.get("scenario") or "") for r in read_manifest(location)), "")
    return list(previous_rows(location, first).values())


def _spec(row: Row, config_file: str) -> RunSpec:
    """The run's spec from its manifest row, with the base file its recording names."""
    from gear_rig_sim.sweeps.runs import RunSpec

    return RunSpec(
        str(row["name"]), dict(row.get("overrides") or {}), _labels_of(row), float(row.get("duration") or 0.0),
        config_file or None, str(row.get("scenario") or ""),
    )


def _status(why: str) -> str:
    return "damaged" if why.startswith("damaged") else "foreign" if why.startswith("another run") else "unverified"


def open_sweep(target: str | Path, storage_options: Mapping[str, Any] | None = None) -> Sweep:
    """The catalogue of the sweep in ``target`` (a folder or fsspec URL; see the module).

    Raises:
        ConfigError: no manifest there, or a manifest that does not read as a sweep's, or a
            URL's file that cannot be downloaded.
    """
    from gear_rig_sim.recording.rosbag2 import CONFIG_KEY
    from gear_rig_sim.sweeps.resume import check_file
    from gear_rig_sim.sweeps.storage import Location

    location = Location.of(target, storage_options)
    rows = _manifest(location)
    entries = location.entries()
    folder = location.local_folder  # a plain path's, or a file:// URL's: read in place
    scratch = None
    if folder is None:  # another URL's files are downloaded here
        scratch = tempfile.TemporaryDirectory(prefix="gear_rig_sim-sweep-")
        folder = Path(scratch.name)
    sweep = Sweep(str(target), {}, {}, {}, rows, scratch)
    local = Location.of(folder)
    try:
        for row in rows:
            name, file = str(row["name"]), str(row.get("file") or f"{row['name']}.mcap")
            kind = entries.get(file)
            if kind != "file":
                status = "missing" if row.get("status") == "done" else str(row.get("status") or "missing")
                sweep.statuses[name] = status
                sweep.problems[name] = f"{location.url(file)} is {'missing' if kind is None else f'a {kind}'}" + (
                    f" (the run is {status}: {row.get('message') or 'no message'})" if status != "missing" else "")
                continue
            if scratch is not None:
                _download(location, file, folder / file)
            found = _verify(local, row, file, CONFIG_KEY, check_file)
            if isinstance(found, str):
                sweep.statuses[name], sweep.problems[name] = _status(found), f"{location.url(file)} is {found}"
                continue
            sweep.runs[name] = Run(name, file, *found)
            sweep.statuses[name] = "ok"
        listed = {str(r.get("file") or "") for r in rows}
        for file, kind in sorted(entries.items()):
            if file.endswith(".mcap") and not file.startswith(".") and file not in listed:
                sweep.statuses[file] = "foreign"
                sweep.problems[file] = f"{location.url(file)} is a {kind} the manifest names no run for"
    except BaseException:
        sweep.close()
        raise
    return sweep


def _verify(local: Location, row: Row, file: str, config_key: str, check_file: Any) -> tuple[Dataset, Row] | str:
    """The run's file (in a local folder), lazily loaded, and its row as the check gives it
    (the file's sample count), once verified as its sound recording; or why it is not."""
    from gear_rig_sim.errors import DatasetError

    path = local.folder / file
    try:
        found = load(path, lazy=True)
    except DatasetError as exc:
        return f"damaged ({str(exc).removeprefix(f'{path}: ')})"
    try:
        spec = _spec(row, found.info.get(config_key, ""))
    except (TypeError, ValueError):
        return "unusable (its manifest row does not read as a run's: overrides, labels or duration)"
    if spec.key != row.get("key"):
        return "another run's recording (its settings are not those of its manifest row)"
    if spec.file != file:
        return f"another run's file (the manifest names {file} for run {spec.name})"
    verified, why = check_file(local, spec, row)
    return (found, verified) if verified is not None else str(why)


def _download(location: Location, name: str, local: Path) -> None:
    try:
        location.fetch(name, local)
    except Exception as exc:  # noqa: BLE001 - fsspec backends raise many kinds
        from gear_rig_sim.recording.mcapread import exc_line

        raise ConfigError(location.url(name), f"cannot download it ({type(exc).__name__}: {exc_line(exc)})") from None


__all__ = ["BLOCK_SAMPLES", "PARAMETER_PREFIX", "SEVERITY", "Run", "Sweep", "Window", "open_sweep"]
