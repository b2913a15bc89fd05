"""Live and saved views in Rerun: the sink that streams sample blocks (``sink``) and the involute
outlines of the animated gear pair (``gear_profile``). rerun-sdk is imported by ``sink`` only."""
