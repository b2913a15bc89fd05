"""``gear_rig_node``: the rig on rclpy (``--backend dds`` for machines without ROS 2), with
``gear-rig-sim run``'s options.

Light on purpose, as :mod:`gear_rig_sim.cli.main` is: the options' module loads under the
command line's handler (:func:`~gear_rig_sim.cli.command_line.command_line`), so a Ctrl-C
while it loads is one line.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    import argparse
    from collections.abc import Sequence

from gear_rig_sim.cli.command_line import command_line


def _build() -> argparse.ArgumentParser:
    from gear_rig_sim.cli.run import build_node_parser

    return build_node_parser()


def node_main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gear_rig_node`` console script."""
    return command_line(sys.argv[1:] if argv is None else argv, _build)


__all__ = ["node_main"]
