"""A small progress bar for long runs, on standard error."""

from __future__ import annotations

import sys
import time
from typing import TextIO


class ProgressBar:
    """``bar(done, total)`` redraws one line: percentage, rate and time left.

    Silent when ``enabled`` is false; draws at most ten times a second.
    """

    def __init__(self, label: str, unit: str = "samples", enabled: bool = True, stream: TextIO | None = None) -> None:
        self.label = label
        self.unit = unit
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self._start = time.monotonic()
        self._last_draw = 0.0

    def __call__(self, done: int, total: int) -> None:
        if not self.enabled:
            return
        now = time.monotonic()
        if done < total and now - self._last_draw < 0.1:
            return
        self._last_draw = now
        elapsed = now - self._start
        frac = done / total if total else 1.0
        rate = done / elapsed if elapsed > 0 else 0.0
        left = (total - done) / rate if rate > 0 else float("inf")
        width = 30
        filled = int(round(frac * width))
        bar = "#" * filled + "-" * (width - filled)
        eta = f"{left:6.1f} s left" if left != float("inf") else "   ... s left"
        self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}% {rate:10.0f} {self.unit}/s {eta}")
        if done >= total:
            self.stream.write(f"\r{self.label} [{bar}] 100.0% done in {elapsed:.1f} s{' ' * 20}\n")
        self.stream.flush()
