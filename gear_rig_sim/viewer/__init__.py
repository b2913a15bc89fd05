"""Live and saved views in Rerun: the sink that streams sample blocks (``sink``), what it logs
(``scene``), its modes (``modes``), the min/max reduction (``decimation``), a ``save:`` file
written under a temporary name (``rrd_file``), reading a recording back (``rrd``) on the timeline (``timeline``), the
Diagnosis tab's computations and entities (``diagnosis_views``, ``diagnosis_log``) and the
involute outlines of the gear pair (``gear_profile``). rerun-sdk is imported only when a sink,
scene or blueprint is made, or a recording read."""
