"""What both command lines (``gear-rig-sim``, ``gear_rig_node``) do around their parser: parse,
run the command, and answer a Ctrl-C that comes before the command has its own handlers.

Light on purpose, as :mod:`gear_rig_sim.interrupts` is: it is imported before anything heavy.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse
    from collections.abc import Callable, Sequence

from gear_rig_sim.cli import interrupted_status
from gear_rig_sim.interrupts import interrupted, interrupting_sigint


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
            return interrupted_status()
        except KeyboardInterrupt:
            return interrupted_status()
        return dispatch(args)


__all__ = ["command_line"]
