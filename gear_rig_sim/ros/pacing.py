"""Pacing: how many output samples the wall clock has made due, and how far the rig lags.

The rig anchors simulated time to the wall clock at its start (and again when the real-time
factor changes): the sample due at wall time ``w`` has the index ``anchor_index +
floor((w - anchor_wall) x real_time_factor / sample_period)``, counted in whole samples so the
remainder carries over to the next tick. A tick computes at most :data:`MAX_CATCHUP_TICKS`
ticks' worth of samples; what it leaves is the lag ``/diagnostics`` reports.
"""

from __future__ import annotations

import math
import time

#: The most ticks' worth of samples one tick may compute when catching up.
MAX_CATCHUP_TICKS = 10


class Pacer:
    """The wall-clock schedule of the output samples.

    Args:
        sample_period: output sample period, s (simulated).
        tick_period: wall-clock period of the rig's ticks, s.
        real_time_factor: simulated seconds per wall-clock second.
    """

    def __init__(self, sample_period: float, tick_period: float, real_time_factor: float) -> None:
        self.sample_period = sample_period
        self.tick_period = tick_period
        self.real_time_factor = real_time_factor
        self.limit: int | None = None  #: last sample index to make (a run of fixed duration)
        self.anchor_wall = 0.0  #: s, the transport's steady clock
        self.anchor_unix = 0.0  #: s since the epoch, at the anchor
        self.anchor_index = 0  #: sample index at the anchor

    def anchor(self, wall: float, index: int) -> None:
        """Tie sample ``index`` to wall time ``wall`` (s)."""
        self.anchor_wall = wall
        self.anchor_unix = time.time()
        self.anchor_index = index

    def retime(self, real_time_factor: float, wall: float, index: int) -> None:
        """Change the real-time factor from now on (re-anchors at ``index``)."""
        if real_time_factor != self.real_time_factor:
            self.real_time_factor = real_time_factor
            self.anchor(wall, index)

    def due(self, wall: float) -> int:
        """The index the next sample must reach so that every sample due at ``wall`` exists."""
        elapsed = max(wall - self.anchor_wall, 0.0)
        due = self.anchor_index + math.floor(elapsed * self.real_time_factor / self.sample_period + 1e-9)
        return due if self.limit is None else min(due, self.limit)

    def samples_for_tick(self, wall: float, index: int) -> int:
        """Samples to compute in a tick starting at ``wall`` from ``index`` (capped; may be 0)."""
        cap = max(1, round(MAX_CATCHUP_TICKS * self.tick_period * self.real_time_factor / self.sample_period))
        return min(self.due(wall) - index, cap)

    def lag(self, wall: float, index: int) -> float:
        """Wall time by which sample ``index`` is late at ``wall``, s (0 when on time)."""
        made = index - self.anchor_index
        return max((wall - self.anchor_wall) - made * self.sample_period / self.real_time_factor, 0.0)

    def done(self, index: int) -> bool:
        """A run of fixed duration has made its last sample."""
        return self.limit is not None and index >= self.limit
