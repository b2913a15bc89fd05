"""The one progress bar of long runs (batch simulations, the paper's figures, sweeps), on stderr.

On a terminal the line is redrawn in place at most ten times a second; elsewhere (a log, CI)
a line is written at most every :data:`LOG_INTERVAL` seconds, so logs stay short. The last
state is always written, ending the line.
"""

from __future__ import annotations

import sys
import time
from typing import IO

#: Seconds between two lines when the stream is not a terminal.
LOG_INTERVAL = 5.0
#: Seconds between two redraws on a terminal.
TTY_INTERVAL = 0.1
WIDTH = 30


class ProgressBar:
    """``bar(done, total)`` shows ``label [####------] ...``.

    Args:
        label: what is running.
        unit: what ``done`` and ``total`` count (``samples``, ``runs``).
        enabled: draw at all.
        stream: where to draw (default: standard error).
        counts: show ``done/total unit`` and the elapsed time (for a few slow items such as a
            sweep's runs) instead of a percentage, a rate and the time left.
    """

    def __init__(
        self,
        label: str,
        unit: str = "samples",
        enabled: bool = True,
        stream: IO[str] | None = None,
        *,
        counts: bool = False,
    ) -> None:
        self.label = label
        self.unit = unit
        self.enabled = enabled
        self.stream = stream if stream is not None else sys.stderr
        self.counts = counts
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._start = time.monotonic()
        self._last_draw = -float("inf")
        self._width_drawn = 0

    def __call__(self, done: int, total: int, note: str = "") -> None:
        """Show ``done`` of ``total`` (``note`` is appended, e.g. ``, 2 failed``)."""
        if not self.enabled:
            return
        now = time.monotonic()
        if done < total and now - self._last_draw < (TTY_INTERVAL if self.tty else LOG_INTERVAL):
            return
        self._draw(done, total, note, final=done >= total)

    def finish(self, done: int, total: int, note: str = "") -> None:
        """Write the last state and end the line (also when ``done < total``: stopped early)."""
        if self.enabled:
            self._draw(done, total, note, final=True)

    def _draw(self, done: int, total: int, note: str, final: bool) -> None:
        now = time.monotonic()
        self._last_draw = now
        elapsed = now - self._start
        frac = min(done / total, 1.0) if total else 1.0
        filled = int(round(frac * WIDTH))
        bar = "#" * filled + "-" * (WIDTH - filled)
        if self.counts:
            text = f"{self.label} [{bar}] {done}/{total} {self.unit}{note}, {elapsed:.0f} s"
        elif final and done >= total:
            text = f"{self.label} [{bar}] 100.0% done in {elapsed:.1f} s{note}"
        else:
            rate = done / elapsed if elapsed > 0 else 0.0
            left = (total - done) / rate if rate > 0 else float("inf")
            eta = f"{left:6.1f} s left" if left != float("inf") else "   ... s left"
            text = f"{self.label} [{bar}] {100 * frac:5.1f}% {rate:10.0f} {self.unit}/s {eta}{note}"
        if self.tty:
            pad = " " * max(self._width_drawn - len(text), 0)
            self._width_drawn = len(text)
            self.stream.write("\r" + text + pad + ("\n" if final else ""))
        else:
            self.stream.write(text + "\n")
        self.stream.flush()


__all__ = ["LOG_INTERVAL", "ProgressBar"]
