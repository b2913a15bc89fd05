"""The command line: ``gear-rig-sim`` (``main``: ``simulate``, ``run``, ``sweep``,
``reproduce``, ``datasets``, one module each; ``options``: what they share), ``gear_rig_node``
(``node``), what both do around their parser (``command_line``), and the contracts
document built from the commands and the layers below (``interfaces``: docs/interfaces.md)."""

import sys

#: The command's name (here, so that a Ctrl-C while the command line loads can say it).
PROG = "gear-rig-sim"


def interrupted_status() -> int:
    """Say on stderr that a command was interrupted; its exit status, 130 (as a shell gives)."""
    print(f"{PROG}: interrupted", file=sys.stderr)
    return 130
