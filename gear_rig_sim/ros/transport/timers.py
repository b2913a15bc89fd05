"""Periodic callbacks on the monotonic clock, run by the thread that spins a transport.

Both sides use this schedule instead of their middleware's timers: the rig's tick and
diagnostics timers then run on the thread that calls ``spin`` (the main thread), and no
middleware thread is left holding a rig callback when the node stops.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass


@dataclass
class SteadyTimer:
    """One periodic callback (missed periods are skipped, not queued)."""

    period: float  #: s
    callback: Callable[[], None]
    due: float  #: s, monotonic clock
    cancelled: bool = False

    def cancel(self) -> None:
        """Stop calling the callback."""
        self.cancelled = True


class TimerSchedule:
    """The timers of one transport."""

    def __init__(self) -> None:
        self._timers: list[SteadyTimer] = []

    @staticmethod
    def now() -> float:
        """The monotonic clock, s."""
        return time.monotonic()

    def add(self, period: float, callback: Callable[[], None]) -> SteadyTimer:
        """Call ``callback()`` every ``period`` s, the first time ``period`` s from now."""
        if not (math.isfinite(period) and period > 0.0):
            raise ValueError(f"timer period must be positive (got {period})")
        timer = SteadyTimer(period, callback, self.now() + period)
        self._timers.append(timer)
        return timer

    def run_due(self) -> None:
        """Call every timer whose time has come (once, however many periods were missed)."""
        for timer in list(self._timers):
            now = self.now()
            if timer.cancelled or now < timer.due:
                continue
            missed = math.floor((now - timer.due) / timer.period)
            timer.due += (missed + 1) * timer.period
            timer.callback()
        self._timers = [t for t in self._timers if not t.cancelled]

    def wait_time(self, timeout: float) -> float:
        """Seconds until the next timer is due, at most ``timeout`` and at least 0."""
        now = self.now()
        deadline = min((t.due for t in self._timers), default=now + timeout)
        return min(max(deadline - now, 0.0), timeout)

    def clear(self) -> None:
        """Forget every timer."""
        for timer in self._timers:
            timer.cancel()
        self._timers.clear()


__all__ = ["SteadyTimer", "TimerSchedule"]
