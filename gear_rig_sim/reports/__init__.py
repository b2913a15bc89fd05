"""The generated reports: the diagnosis benchmark of the labelled scenarios and its figures
(``datasets``, ``datasets_figures``: docs/datasets.md), the document of the paper's reproduction
(``reproduction``: docs/reproduction.md), the contracts (``interfaces``: docs/interfaces.md) and
the generated blocks they rewrite (``generated``)."""
