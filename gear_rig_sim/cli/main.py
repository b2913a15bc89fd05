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
    from collections.abc import Callable, Sequence

from gear_rig_sim.cli import PROG
from gear_rig_sim.interrupts import interrupted, interrupting_sigint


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
    """Entry point of the ``gear-rig-sim`` console script (:func:`command_line`)."""
    return command_line(sys.argv[1:] if argv is None else argv, build_parser)


def command_line(argv: Sequence[str], build: Callable[[], argparse.ArgumentParser]) -> int:
    """Parse ``argv`` with the parser ``build()`` makes and run its command (``--ros-args`` for
    ``run`` or a parser without subcommands only). A Ctrl-C before the command has its own
    handlers (while the modules load, the standard library's among them) is one line and exit
    status 130, whichever error it caused where it landed."""
    with interrupting_sigint():
        try:
            from gear_rig_sim.cli.options import dispatch, split_ros_args

            own, ros_args = split_ros_args(argv)
            parser = build()
            args = parser.parse_args(own)
            command = getattr(args, "command", None)
            if ros_args and command not in (None, "run"):
                parser.error(f"--ros-args belong to 'run' only, not to '{command}'")
            args.ros_args = ros_args
        except Exception:
            if not interrupted():
                raise
            return _interrupted()
        except KeyboardInterrupt:
            return _interrupted()
        return dispatch(args)


def _interrupted() -> int:
    print(f"{PROG}: interrupted", file=sys.stderr)
    return 130


__all__ = ["build_parser", "command_line", "main"]
