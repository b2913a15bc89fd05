"""One background thread that runs jobs in order and relays its first failure to the caller.

The recorder (serializing and compressing MCAP chunks) and the Rerun sink (sending batches)
both hand work to a thread so the numba kernel, which releases the GIL, keeps stepping. Both
need the same things: a bounded queue (back-pressure instead of unbounded memory), jobs run in
submission order, a way to wait for a result, and the worker's exception raised on the caller's
thread at its next call instead of being lost in a log. :class:`Worker` is that mechanism, once.
"""

from __future__ import annotations

import queue
import threading
from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")

_POLL_S = 0.1  # how often a blocked caller checks whether the worker has died


class WorkerError(RuntimeError):
    """The worker thread failed; ``__cause__`` is its exception."""


class _Stop:
    """Queue sentinel: run nothing more, end the thread."""


class Worker:
    """A single background thread fed through a bounded queue.

    Args:
        name: the thread's name (shown by debuggers and py-spy).
        depth: jobs queued before :meth:`submit` blocks.
        idle_timeout: ``idle_timeout()`` is how long the thread may wait for the next job, s
            (``None``: for ever); when it passes without one, ``on_idle()`` runs on the thread.
        on_idle: see ``idle_timeout``.

    A job that raises stops the worker: later jobs are dropped and every later
    :meth:`submit`, :meth:`call`, :meth:`join` or :meth:`close` raises :class:`WorkerError`
    from the job's exception.
    """

    def __init__(
        self,
        name: str,
        depth: int,
        *,
        idle_timeout: Callable[[], float | None] | None = None,
        on_idle: Callable[[], None] | None = None,
    ) -> None:
        self._queue: queue.Queue[Any] = queue.Queue(maxsize=depth)
        self._idle_timeout = idle_timeout
        self._on_idle = on_idle
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    @property
    def alive(self) -> bool:
        """The thread is running (neither closed nor failed)."""
        return self._thread.is_alive() and self.error is None

    def submit(self, job: Callable[[], object]) -> None:
        """Queue ``job``; blocks while the queue is full."""
        self.check()
        while True:
            try:
                self._queue.put(job, timeout=_POLL_S)
                return
            except queue.Full:
                self.check()

    def call(self, job: Callable[[], T]) -> T:
        """Run ``job`` on the thread after everything queued before it; returns its result."""
        box: list[T] = []
        done = threading.Event()

        def run() -> None:
            try:
                box.append(job())
            finally:
                done.set()

        self.submit(run)
        while not done.wait(_POLL_S):
            self.check()
        self.check()
        return box[0]

    def join(self) -> None:
        """Wait until every queued job has run."""
        self.call(lambda: None)

    def close(self, *, discard: bool = False) -> None:
        """Run what is queued (nothing more when ``discard``), end the thread, relay a failure."""
        if self._thread.is_alive():
            if discard:
                self.error = self.error or WorkerError("discarded")
                self._drain()
            self._put_stop()
            self._thread.join()
        if not discard:
            self._raise_error()

    def check(self) -> None:
        """Raise :class:`WorkerError` if a job has failed."""
        self._raise_error()
        if not self._thread.is_alive():
            raise WorkerError("the worker thread has stopped")

    def _raise_error(self) -> None:
        if self.error is not None:
            raise WorkerError(str(self.error)) from self.error

    def _put_stop(self) -> None:
        while self._thread.is_alive():
            try:
                self._queue.put(_Stop(), timeout=_POLL_S)
                return
            except queue.Full:
                continue

    def _drain(self) -> None:
        while True:
            try:
                self._queue.get_nowait()
            except queue.Empty:
                return

    def _run(self) -> None:
        try:
            while True:
                timeout = self._idle_timeout() if self._idle_timeout is not None else None
                try:
                    job = self._queue.get(timeout=timeout)
                except queue.Empty:
                    if self._on_idle is not None:
                        self._on_idle()
                    continue
                if isinstance(job, _Stop):
                    return
                job()
        except BaseException as exc:  # noqa: BLE001 - relayed to the caller's thread by check()
            self.error = exc
            self._drain()
