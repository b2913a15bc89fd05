"""The command line: ``gear-rig-sim`` (``main``: ``simulate``, ``run``, ``sweep``,
``reproduce``, ``datasets``, one module each; ``options``: what they share), ``gear_rig_node``
(``run.node_main``), and the contracts document built from the commands and the layers below
(``interfaces``: docs/interfaces.md)."""
