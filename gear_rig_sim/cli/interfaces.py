"""docs/interfaces.md's generated blocks: the contracts users and the code rely on, read off the
code that defines them: the command line (each subcommand's usage), the output channels
(:data:`~gear_rig_sim.model.channels.CHANNEL_TABLE`), the parameters
(:data:`~gear_rig_sim.model.params.SCHEMA`) and the ROS topics
(:data:`~gear_rig_sim.messages.interface.TOPICS`).

``python -m gear_rig_sim.cli.interfaces docs/interfaces.md`` rewrites the blocks; the test
fails when the document and the code part.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable
from pathlib import Path

from gear_rig_sim.reports.generated import block_of, markdown_row, replace_block

#: Each block's name (its ``<!-- BEGIN generated: interfaces NAME -->`` marker).
BLOCKS = ("commands", "channels", "parameters", "topics")
END = "<!-- END generated -->"


def begin(name: str) -> str:
    return f"<!-- BEGIN generated: interfaces {name} -->"


def _cell(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def commands() -> list[str]:
    """Every subcommand's usage, as ``gear-rig-sim SUB --help`` prints it."""
    from gear_rig_sim.cli.main import build_parser

    parser = build_parser()
    subs = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    lines = ["```"]
    for sub in subs.choices.values():
        usage = " ".join(sub.format_usage().split()).removeprefix("usage: ")
        lines.append(usage.replace(parser.prog, "gear-rig-sim", 1))
    lines.append("```")
    return lines


def channels() -> list[str]:
    from gear_rig_sim.model.channels import CHANNEL_TABLE, CONTRACT_CHANNELS

    lines = [markdown_row(["#", "channel", "unit", "meaning"]), markdown_row(["---"] * 4)]
    for row, (name, unit, meaning) in enumerate(CHANNEL_TABLE):
        lines.append(markdown_row([str(row), f"`{name}`", unit or "1", _cell(meaning)]))
    lines += ["", f"The first {CONTRACT_CHANNELS} are `output.channels: contract`."]
    return lines


def parameters() -> list[str]:
    from gear_rig_sim.model.params import SCHEMA

    lines = [markdown_row(["parameter", "default", "unit", "meaning"]), markdown_row(["---"] * 4)]
    for key, spec in SCHEMA.items():
        default = spec.default
        text = str(default).lower() if isinstance(default, bool) else f"{default:g}" if isinstance(default, float) \
            else str(default)
        doc = spec.doc + (f" ({' | '.join(spec.choices)})" if spec.choices and " | " not in spec.doc else "")
        lines.append(markdown_row([f"`{key}`", f"`{text}`", spec.unit or "1", _cell(doc)]))
    return lines


def topics() -> list[str]:
    from gear_rig_sim.messages.interface import TOPICS

    lines = [markdown_row(["topic", "type", "direction", "QoS", "when", "what"]), markdown_row(["---"] * 6)]
    for spec in TOPICS.values():
        q = spec.qos
        qos = ", ".join([
            "reliable" if q.reliable else "best effort", "transient local" if q.transient_local else "volatile",
            "keep all" if q.keep_all else f"keep last {q.depth}",
        ])
        direction = "in" if spec.incoming else "out"
        lines.append(markdown_row([f"`{spec.name}`", f"`{spec.msgtype}`", direction, qos, _cell(spec.rate),
                                   _cell(spec.doc)]))
    return lines


RENDERERS: dict[str, Callable[[], list[str]]] = {
    "commands": commands, "channels": channels, "parameters": parameters, "topics": topics,
}


def render(name: str) -> str:
    """The generated block ``name``, markers included."""
    return "\n".join([begin(name), "", *RENDERERS[name](), "", END]) + "\n"


def stale_blocks(text: str) -> list[str]:
    """The blocks of ``text`` that differ from what the code gives now (missing ones included)."""
    return [name for name in BLOCKS if block_of(text, begin(name), END) + END + "\n" != render(name)]


def update_document(path: Path) -> None:
    for name in BLOCKS:
        replace_block(path, begin(name), END, render(name))


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    if len(args) != 1 or not Path(args[0]).is_file():
        print("usage: python -m gear_rig_sim.cli.interfaces docs/interfaces.md", file=sys.stderr)
        return 2
    update_document(Path(args[0]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())


__all__ = ["BLOCKS", "render", "stale_blocks", "update_document"]
