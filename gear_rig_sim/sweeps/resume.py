"""Resuming a sweep: what becomes of each run's file found in the output.

:func:`plan_resume` looks at every run's final name before the sweep changes anything. Something
there that is not a file (a folder, a FIFO) is refused: it is not the sweep's to remove. A file is
kept only once it is verified (:func:`check_file`): read back in full (a URL's file downloaded
first), it must be a complete recording of that run's own parameters and labels (as its
metadata record holds them, compared in their recorded form), with the sample count of the
run's manifest row, or, without a row, the count its parameters give and the overrides of its
spec. Any other file is recorded again, with a note that says why; a file whose run has another
spec in the manifest (the scenario changed) is recorded again without one.
"""

from __future__ import annotations

import contextlib
import json
import math
import tempfile
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gear_rig_sim.errors import ConfigError, DatasetError
from gear_rig_sim.sweeps.runs import DONE, PENDING, Row, RunSpec, manifest_row
from gear_rig_sim.sweeps.storage import Location


@dataclass(frozen=True)
class Found:
    """A recording read back in full: its sample count and metadata record."""

    samples: int
    parameters: dict[str, Any]  #: flat dotted names, as :func:`gear_rig_sim.recording.dataset.load` gives them
    labels: dict[str, str]
    info: dict[str, str]  #: the other keys (version, overrides, config file)


@dataclass
class Plan:
    """What a resumed sweep does: ``rows`` in scenario order (kept runs ``done``, the rest
    ``pending``), ``todo`` the runs to record, ``remove`` the final names to remove first,
    ``redone`` why a run is recorded again (name → its manifest message), ``notes`` what to say."""

    rows: list[Row] = field(default_factory=list)
    todo: list[RunSpec] = field(default_factory=list)
    remove: list[str] = field(default_factory=list)
    redone: dict[str, str] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    @property
    def skipped(self) -> int:
        """Runs kept as they are."""
        return len(self.rows) - len(self.todo)


def _number(value: Any) -> float:
    """A manifest figure as a number (0 for anything else)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        return 0.0
    return float(value)


def _expected(spec: RunSpec) -> tuple[int, dict[str, str]] | str:
    """(samples the run records, its metadata record as the recorder writes it), or why its
    parameters do not load."""
    from gear_rig_sim.model.channels import samples_in
    from gear_rig_sim.recording.rosbag2 import run_metadata
    from gear_rig_sim.ros.params_file import load_params

    try:
        params = load_params(spec.base, spec.overrides)
        return samples_in(spec.duration, params.sample_period), run_metadata(params.to_flat(), spec.labels)
    except Exception as exc:  # noqa: BLE001 - whatever stops the parameters stops the run too
        return f"its parameters do not load ({exc})"


def _read_recording(path: Path) -> Found | str:
    """The recording read back in full, or what is wrong with it."""
    from gear_rig_sim.recording import dataset

    try:
        ds = dataset.load(path, lazy=True)
        count = sum(len(next(iter(block.values()))) for block in ds.iter_blocks(1 << 20))
    except DatasetError as exc:
        return str(exc).removeprefix(f"{path}: ")
    except Exception as exc:  # noqa: BLE001 - a damaged file fails in many ways
        return f"unreadable ({type(exc).__name__}: {exc})"
    return Found(count, ds.parameters, ds.labels, ds.info)


def _inspect(out: Location, name: str) -> Found | str:
    """:func:`_read_recording` of ``name`` in the output (a URL's file is downloaded first).

    Raises:
        ConfigError: a URL's file cannot be downloaded (nothing is removed for that).
    """
    folder = out.local_folder
    if folder is not None:
        return _read_recording(folder / name)
    with tempfile.TemporaryDirectory(prefix="gear_rig_sim-check-") as scratch:
        local = Path(scratch) / name
        try:
            out.fetch(name, local)
        except Exception as exc:  # noqa: BLE001 - fsspec backends raise many kinds
            from gear_rig_sim.recording.mcapread import exc_line

            why = f"{type(exc).__name__}: {exc_line(exc)}"
            raise ConfigError(out.url(name), f"cannot download it to check it ({why}); nothing was changed") from None
        return _read_recording(local)


def _another_run(record: Mapping[str, str], found: Found) -> str:
    """How a recording's parameters or labels differ from the run's ``record``; "" if they do not."""
    from gear_rig_sim.recording.rosbag2 import (
        CHANNELS_KEY,
        CONFIG_KEY,
        LABEL_PREFIX,
        OVERRIDES_KEY,
        VERSION_KEY,
        run_metadata,
    )

    got = run_metadata(found.parameters, found.labels)
    skip = {CHANNELS_KEY, CONFIG_KEY, OVERRIDES_KEY, VERSION_KEY}
    for key in [*record, *(k for k in got if k not in record)]:
        if key in skip or record.get(key) == got.get(key):
            continue
        if key.startswith(LABEL_PREFIX):
            label = key.removeprefix(LABEL_PREFIX)

            def shown(text: str | None) -> str:
                return "absent" if text is None else repr(text)

            return f"label {label!r} is {shown(got.get(key))} in it, {shown(record.get(key))} for this run"
        return f"{key} is {got.get(key, 'absent')} in it, {record.get(key, 'absent')} for this run"
    return ""


def check_file(out: Location, spec: RunSpec, old: Row | None) -> tuple[Row | None, str]:
    """The row of a run whose final file is there and is its sound recording, or (None, what
    the file is instead: ``damaged (…)``, ``another run's recording (…)``, ``unusable (…)``).

    Raises:
        ConfigError: a URL's file cannot be downloaded.
    """
    expected = _expected(spec)
    if isinstance(expected, str):
        return None, f"unusable ({expected})"
    computed, record = expected
    found = _inspect(out, spec.file)
    if isinstance(found, str):
        return None, f"damaged ({found})"
    other = _another_run(record, found)
    if other:
        return None, f"another run's recording ({other})"
    done = old is not None and old.get("status") == DONE and _number(old.get("samples")) > 0
    wanted = int(_number(old.get("samples"))) if done and old is not None else computed
    if found.samples != wanted:
        return None, f"damaged (it holds {found.samples} samples, not {wanted})"
    if old is None:
        recorded = found.info.get("gear_rig_sim.overrides", "")
        overrides = json.loads(json.dumps(spec.overrides, default=str))
        with contextlib.suppress(ValueError):
            recorded = json.loads(recorded)
        if recorded != overrides:
            return None, "another run's recording (it was recorded with other overrides)"
    message = str(old.get("message") or "") if done and old is not None else "complete file found on resume"
    wall = _number(old.get("wall_time")) if done and old is not None else 0.0
    return manifest_row(spec, DONE, message, found.samples, wall), ""


def plan_resume(out: Location, specs: Sequence[RunSpec], previous: Mapping[str, Row]) -> Plan:
    """What to do with each run (see the module docstring); changes nothing.

    Raises:
        ConfigError: something other than a file where a run's file should be, or a URL's file
            that cannot be downloaded to check it.
    """
    entries = out.entries()
    kinds = {spec.name: entries.get(spec.file) for spec in specs}
    for spec in specs:
        kind = kinds[spec.name]
        if kind not in (None, "file"):
            raise ConfigError(
                out.url(spec.file), f"is a {kind} where run {spec.name}'s recording should be; move it away "
                "(nothing was changed)",
            )
    plan = Plan()
    for spec in specs:
        old = previous.get(spec.name)
        if kinds[spec.name] is not None:
            if old is None or old.get("key") == spec.key:
                row, why = check_file(out, spec, old)
                if row is not None:
                    plan.rows.append(row)
                    continue
                plan.redone[spec.name] = f"recorded again: the file found on resume was {why}"
                plan.notes.append(f"{out.url(spec.file)} is {why}; the run is recorded again")
            plan.remove.append(spec.file)  # not this run's sound file, or from another version of the scenario
        plan.rows.append(manifest_row(spec, PENDING, plan.redone.get(spec.name, "")))
        plan.todo.append(spec)
    return plan


__all__ = ["Found", "Plan", "check_file", "plan_resume"]
