"""SIGINT, SIGTERM and SIGHUP (a closed terminal or ssh session) as a request to stop, from
the first instant of a command.

Light on purpose (no numba, no middleware): the command line installs the handlers before it
imports or starts anything heavy, and hands the request to the rig once the rig exists.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from types import FrameType
from typing import NoReturn, Protocol


class Stoppable(Protocol):
    """Something that stops at its next opportunity when asked (the live rig)."""

    def request_stop(self) -> None: ...


class StopRequest:
    """A stop asked for (by a signal) before or after the thing to stop exists."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self._target: Stoppable | None = None

    def set(self) -> None:
        """Ask for the stop; the target, once attached, stops at its next opportunity."""
        self._event.set()
        if self._target is not None:
            self._target.request_stop()

    def is_set(self) -> bool:
        """Whether a stop was asked for."""
        return self._event.is_set()

    def attach(self, target: Stoppable) -> None:
        """Hand the stop to ``target`` (at once if it was asked for already)."""
        self._target = target
        if self._event.is_set():
            target.request_stop()


#: The signals that stop a command gracefully (its files finished, nothing lost).
STOP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


@contextmanager
def stop_on_signals(on_signal: Callable[[], None]) -> Iterator[None]:
    """:data:`STOP_SIGNALS` call ``on_signal()`` (main thread only; restored afterwards)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        on_signal()

    previous = {sig: signal.signal(sig, handler) for sig in STOP_SIGNALS}
    try:
        yield
    finally:
        for sig, old in previous.items():
            signal.signal(sig, old)


_interrupted = threading.Event()


def interrupt() -> NoReturn:
    """Raise :class:`KeyboardInterrupt` (a signal handler that makes SIGTERM act as Ctrl-C),
    noted for :func:`interrupted`."""
    _interrupted.set()
    raise KeyboardInterrupt


def interrupted() -> bool:
    """Whether :func:`interrupt` has raised in the command line now running
    (:func:`interrupting_sigint`, on the main thread).

    The exception it raises need not arrive as itself: an extension module whose import it
    interrupts (numpy's core, whose start-up imports ``datetime``) turns it into an
    :class:`ImportError`, which the command line then reports as the interruption it was."""
    return _interrupted.is_set()


@contextmanager
def interrupting_sigint() -> Iterator[None]:
    """SIGINT raises :class:`KeyboardInterrupt`, as Python's own handler does, through
    :func:`interrupt`: the command line's handler until a command installs its own, and the
    scope of :func:`interrupted`, which starts and ends clear. Main thread only (elsewhere it
    changes nothing: signals reach the main thread alone)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def handler(signum: int, frame: FrameType | None) -> None:
        interrupt()

    _interrupted.clear()
    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield
    finally:
        try:
            signal.signal(signal.SIGINT, previous)
        finally:
            _interrupted.clear()  # the next command line in this process starts afresh


__all__ = [
    "STOP_SIGNALS", "StopRequest", "Stoppable", "interrupt", "interrupted", "interrupting_sigint", "stop_on_signals",
]
