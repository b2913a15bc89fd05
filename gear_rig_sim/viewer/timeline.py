"""The timeline every viewer entity is logged on: simulated time (s), the same time base as the
rig's stamps and ``/clock``; a recording is read back on it (:mod:`gear_rig_sim.viewer.rrd`)."""

from __future__ import annotations

#: Name of the viewer's timeline: simulated time.
TIMELINE = "sim_time"

__all__ = ["TIMELINE"]
