"""docs/reproduction.md's generated block: the reproduction's numbers against the paper's and
the verdicts as Markdown tables between :data:`BEGIN` and :data:`END`, and the same read back
(the test compares a rerun with what the document states)."""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gear_rig_sim.paper.cases import DEFAULT_DT, PAPER, Numbers
from gear_rig_sim.paper.reproduce import Reproduction
from gear_rig_sim.reports.generated import block_of, markdown_row, replace_block

#: Markers of the generated block in docs/reproduction.md.
BEGIN = "<!-- BEGIN generated: gear-rig-sim reproduce -->"
END = "<!-- END generated -->"


#: Column titles of the generated block's number table (read back by :func:`read_document`).
VALUE, STATED, COARSE, DIFFERENCE, PHYSICAL = (
    "value", "paper", f"at dt = {DEFAULT_DT:g} s", "relative difference", f"physical sign, dt = {DEFAULT_DT:g} s"
)
#: Column titles of its verdict table.
HOLDS, EVIDENCE, HOLDS_PHYSICAL, EVIDENCE_PHYSICAL = (
    "holds in the model", "evidence", "holds with the physical sign", "evidence, physical sign"
)


def render_markdown(result: Reproduction) -> str:
    """The generated block of docs/reproduction.md: every number, in the paper's sign (with the
    default step beside it when the block's step differs) and in the physical sign, and the
    verdicts in both signs."""
    s = result.settings
    coarse = result.default_step_numbers
    physical = result.physical_numbers
    lines = [BEGIN, "", f"Runs of {s.duration:g} s from rest at dt = {s.dt:g} s in the paper's sign of eq. 5 "
             f"(the figures'); steady values over the last {s.window:g} s. Paper: the value section 4 states. "
             "Physical sign: the same case with the mesh force that separates the wheels (the product's "
             "default, docs/model.md).", ""]
    columns = ["key", VALUE, STATED] + ([COARSE, DIFFERENCE] if coarse is not None else [])
    columns += [PHYSICAL] if physical is not None else []
    lines += [markdown_row(columns), markdown_row("---" for _ in columns)]
    for key, value in result.numbers.items():
        cells = [f"`{key}`", f"{value:.6g}", f"{PAPER[key]:g}" if key in PAPER else ""]
        if coarse is not None:
            if key in coarse:
                other = coarse[key]
                diff = abs(other - value) / abs(value) if value else abs(other)
                cells += [f"{other:.6g}", f"{diff:.1e}"]
            else:
                cells += ["", ""]
        if physical is not None:
            cells.append(f"{physical[key]:.6g}" if key in physical else "")
        lines.append(markdown_row(cells))
    if result.verdicts:
        both = len(result.physical_verdicts) == len(result.verdicts)
        titles = ["conclusion", "claim", HOLDS, EVIDENCE] + ([HOLDS_PHYSICAL, EVIDENCE_PHYSICAL] if both else [])
        lines += ["", markdown_row(titles), markdown_row("---" for _ in titles)]
        for i, v in enumerate(result.verdicts):
            cells = [str(v.number), v.claim, "yes" if v.holds else "no", v.evidence]
            if both:
                w = result.physical_verdicts[i]
                cells += ["yes" if w.holds else "no", w.evidence]
            lines.append(markdown_row(cells))
    lines += ["", END]
    return "\n".join(lines) + "\n"


def update_document(path: Path, result: Reproduction) -> None:
    """Replace the generated block of ``path`` (between :data:`BEGIN` and :data:`END`)."""
    replace_block(path, BEGIN, END, render_markdown(result))


@dataclass(frozen=True)
class Stated:
    """What the generated block of docs/reproduction.md states."""

    numbers: Numbers
    default_step_numbers: Numbers
    verdicts: dict[int, bool]
    physical_numbers: Numbers = field(default_factory=dict)
    physical_verdicts: dict[int, bool] = field(default_factory=dict)


def read_document(text: str) -> Stated:
    """The numbers (at the block's step, at the default step where given, and in the physical
    sign) and the verdicts (both signs) of the generated block of docs/reproduction.md, by
    the titles of its table columns."""
    stated = Stated({}, {}, {})
    columns: list[str] = []
    for line in block_of(text, BEGIN, END).splitlines():
        if not line.startswith("|"):
            continue
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        if cells[0] in ("key", "conclusion"):
            columns = cells
            continue
        row = dict(zip(columns, cells, strict=False))
        if cells[0].startswith("`"):
            key = cells[0].strip("`")
            for title, into in ((VALUE, stated.numbers), (COARSE, stated.default_step_numbers),
                                (PHYSICAL, stated.physical_numbers)):
                if row.get(title):
                    into[key] = float(row[title])
        elif cells[0].isdigit():
            for title, verdicts in ((HOLDS, stated.verdicts), (HOLDS_PHYSICAL, stated.physical_verdicts)):
                if row.get(title) in ("yes", "no"):
                    verdicts[int(cells[0])] = row[title] == "yes"
    return stated


def as_json(result: Reproduction) -> dict[str, Any]:
    return {
        "settings": {"dt": result.settings.dt, "duration": result.settings.duration, "window": result.settings.window},
        "numbers": result.numbers,
        "default_step_numbers": result.default_step_numbers,
        "conclusions": [{"number": v.number, "claim": v.claim, "holds": v.holds, "evidence": v.evidence}
                        for v in result.verdicts],
        "physical_sign_numbers": result.physical_numbers,
        "physical_sign_conclusions": [{"number": v.number, "holds": v.holds, "evidence": v.evidence}
                                      for v in result.physical_verdicts],
    }


def write_key_numbers(result: Reproduction, out: Path) -> None:
    """``key_numbers.json`` and ``key_numbers.md`` (the generated block alone) into the folder ``out``."""
    (out / "key_numbers.json").write_text(json.dumps(as_json(result), indent=1) + "\n", encoding="utf-8")
    (out / "key_numbers.md").write_text(render_markdown(result), encoding="utf-8")


__all__ = [
    "BEGIN", "COARSE", "DIFFERENCE", "END", "EVIDENCE", "EVIDENCE_PHYSICAL", "HOLDS", "HOLDS_PHYSICAL",
    "PHYSICAL", "STATED", "VALUE", "Stated", "as_json", "read_document", "render_markdown", "update_document",
    "write_key_numbers",
]
