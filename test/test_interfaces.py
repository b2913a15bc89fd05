"""docs/interfaces.md states the contracts as the code defines them (its generated blocks)."""

from __future__ import annotations

from pathlib import Path

from gear_rig_sim.cli import interfaces
from gear_rig_sim.model.channels import CHANNELS
from gear_rig_sim.model.params import SCHEMA

DOC = Path(__file__).resolve().parents[1] / "docs" / "interfaces.md"


def test_the_document_states_what_the_code_defines() -> None:
    text = DOC.read_text(encoding="utf-8")
    assert interfaces.stale_blocks(text) == [], "rerun: python -m gear_rig_sim.cli.interfaces docs/interfaces.md"
    for name in CHANNELS:
        assert f"| `{name}` |" in text, name
    for key in SCHEMA:
        assert f"| `{key}` |" in text, key


def test_a_stale_block_is_found(tmp_path: Path) -> None:
    text = DOC.read_text(encoding="utf-8").replace("| `accel_t` |", "| `accel_tangential` |", 1)
    assert interfaces.stale_blocks(text) == ["channels"]
    copy = tmp_path / "interfaces.md"
    copy.write_text(text, encoding="utf-8")
    interfaces.update_document(copy)
    assert interfaces.stale_blocks(copy.read_text(encoding="utf-8")) == []
