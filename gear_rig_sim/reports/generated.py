"""The generated blocks of the documents (docs/reproduction.md, docs/datasets.md): the text
between a ``<!-- BEGIN generated: ... -->`` line and the ``<!-- END generated -->`` after it,
rewritten by a command and read back by its test."""

from __future__ import annotations

import stat
from collections.abc import Iterable
from pathlib import Path

from gear_rig_sim.recording.export import atomic_path


def markdown_row(cells: Iterable[str]) -> str:
    """One row of a Markdown table."""
    return "| " + " | ".join(cells) + " |"


def block_of(text: str, begin: str, end: str) -> str:
    """The generated block of ``text`` (from ``begin`` to the first ``end`` after it; empty if none)."""
    start = text.find(begin)
    stop = text.find(end, start) if start >= 0 else -1
    return text[start:stop] if stop >= 0 else ""


def replace_block(path: Path, begin: str, end: str, block: str) -> None:
    """Replace the generated block of the file ``path`` by ``block`` (which starts with
    ``begin`` and ends with ``end``). The new text goes to a temporary file beside it that
    replaces it whole, keeping its permissions: a failed write leaves the document as it was."""
    text = path.read_text(encoding="utf-8")
    start = text.find(begin)
    stop = text.find(end, start) if start >= 0 else -1
    if stop < 0:
        raise ValueError(f"{path}: no generated block ({begin} ... {end})")
    with atomic_path(path, stat.S_IMODE(path.stat().st_mode)) as tmp:
        tmp.write_text(text[:start] + block.rstrip("\n") + text[stop + len(end) :], encoding="utf-8")


__all__ = ["block_of", "markdown_row", "replace_block"]
