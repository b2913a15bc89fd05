"""The paper itself: its section 4 regenerated: the cases (``cases``), what the figures measure
(``measures``), Figs. 5-15 (``figures``), the verdicts on its conclusions (``conclusions``) and
the whole reproduction (``reproduce``)."""
