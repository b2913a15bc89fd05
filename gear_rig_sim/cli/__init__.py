"""The command line: ``gear-rig-sim`` (``main``: ``simulate``, ``run``, ``sweep``,
``reproduce``, ``datasets``, one module each; ``options``: what they share), ``gear_rig_node``
(``node``), what both do around their parser (``command_line``), and the contracts
document built from the commands and the layers below (``interfaces``: docs/interfaces.md)."""

#: The command's name (here, so that a Ctrl-C while the command line loads can say it).
PROG = "gear-rig-sim"
