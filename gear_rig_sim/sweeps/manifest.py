"""A sweep's manifest: ``manifest.json`` and ``manifest.csv`` in its output, one row per run.

The sweep (the client) is its only writer (:func:`write_manifest`, each file atomically). On
resume it reads the previous one back with :func:`previous_rows`, which refuses a manifest that
does not read as one, or that belongs to another scenario: such a file is never replaced.
:func:`read_manifest` is the lenient reader for callers that only look.
"""

from __future__ import annotations

import csv
import io
import json
from pathlib import Path
from typing import Any

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.sweeps.runs import COLUMNS, Row
from gear_rig_sim.sweeps.storage import Location

MANIFEST_JSON = "manifest.json"
MANIFEST_CSV = "manifest.csv"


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
    except (ValueError, RecursionError):
        return []
    return [r for r in rows if isinstance(r, dict) and isinstance(r.get("name"), str)] if isinstance(rows, list) else []


def previous_rows(out: Location, scenario: str) -> dict[str, Row]:
    """The rows of the output's manifest by run name; none without a manifest.

    Raises:
        ConfigError: ``manifest.json`` is not a file, cannot be read, is not JSON or not a list
            of rows with names, or its rows name another scenario than ``scenario`` (rows of
            an older version, without a scenario, count as this one's).
    """
    where = out.url(MANIFEST_JSON)
    kind = out.kind(MANIFEST_JSON)
    if kind is None:
        return {}
    hint = "move it away (the sweep then rebuilds it from the run files it verifies) or repair it"
    if kind != "file":
        raise ConfigError(where, f"is a {kind}, not a manifest; {hint}")
    text = out.read_text(MANIFEST_JSON)
    if text is None:
        raise ConfigError(where, f"cannot be read as UTF-8 text; {hint}")
    try:
        rows = json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise ConfigError(where, f"is not JSON ({' '.join(str(exc).split())}); {hint}") from None
    if not isinstance(rows, list) or not all(isinstance(r, dict) and isinstance(r.get("name"), str) for r in rows):
        raise ConfigError(where, f"is not a sweep manifest (a list of rows, each with a name); {hint}")
    others = sorted({str(r["scenario"]) for r in rows if r.get("scenario") not in (None, "", scenario)})
    if others:
        raise ConfigError(
            out.target,
            f"holds the sweep of another scenario ({others[0]!r}, in {MANIFEST_JSON}); give scenario {scenario!r} "
            "its own --out (one output holds one scenario: its manifest and run names are the scenario's)",
        )
    return {row["name"]: row for row in rows}


__all__ = ["MANIFEST_CSV", "MANIFEST_JSON", "previous_rows", "read_manifest", "write_manifest"]
