"""``gear-rig-sim``: the command line (docs/interfaces.md), one module per subcommand.

Subcommands import their heavy modules (numba kernels, middleware, rerun) only when they run,
so ``gear-rig-sim --help`` is instant. Bad input exits with status 2 and one line naming the
problem; a failed simulation exits with status 1.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse
    from collections.abc import Sequence

from gear_rig_sim.cli import PROG
from gear_rig_sim.cli.command_line import command_line


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand (their modules imported here: importing this
    one stays light, so that even a Ctrl-C while it loads is answered by :func:`main`)."""
    from gear_rig_sim import __version__
    from gear_rig_sim.cli import datasets, export, reproduce, run, simulate, sweep
    from gear_rig_sim.cli.options import OneLineParser

    parser = OneLineParser(
        prog=PROG, description="Virtual spur gear test rig: simulate, run live, sweep, export, reproduce the paper."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    simulate.add_parser(sub)
    run.add_parser(sub)
    sweep.add_parser(sub)
    reproduce.add_parser(sub)
    datasets.add_parser(sub)
    export.add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gear-rig-sim`` console script
    (:func:`~gear_rig_sim.cli.command_line.command_line`)."""
    return command_line(sys.argv[1:] if argv is None else argv, build_parser)


__all__ = ["build_parser", "main"]
