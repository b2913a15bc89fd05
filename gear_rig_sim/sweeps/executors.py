"""Where a sweep's runs execute: behind one small protocol, a name → executor table.

An :class:`Executor` is a context manager (enter: start workers; exit: stop them, at once if
an exception is leaving) whose :meth:`Executor.run` takes the runs still to do and yields one
manifest row per run as runs finish, in any order. Rows only; the manifest, resumption and
progress bar stay with :func:`gear_rig_sim.sweeps.sweep.run_sweep`, the only writer of the manifest.

- ``local`` (:class:`LocalExecutor`): ``spawn`` worker processes on this machine.
- ``dask`` (:class:`gear_rig_sim.sweeps.dask_executor.DaskExecutor`): one task per group of runs
  on a dask.distributed cluster (needs the ``dask`` extra).

Both give a task a group of runs (:func:`gear_rig_sim.sweeps.runs.groups_of`), which the worker
records together, the runs of one shape in lock step
(:func:`gear_rig_sim.recording.batch.record_simulations`).

Every worker warms up once (:func:`gear_rig_sim.sweeps.runs.warm_up`: numba kernels, serializers)
before its first run. An executor whose workers run inside the sweep's own process (threads)
says so with ``in_process = True``; only those may write to a per-process URL (``memory://``).

Workers of ``local`` die with their sweep process, however it ends (SIGKILL included):
:func:`die_with_parent` sets Linux's parent-death signal and starts a thread that watches the
parent pid (the portable fallback). dask.distributed's worker processes do the same by
themselves (their nanny's pipe closes).
"""

from __future__ import annotations

import ctypes
import importlib
import importlib.util
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from types import ModuleType, TracebackType
from typing import Protocol, runtime_checkable

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.interrupts import interrupted
from gear_rig_sim.sweeps.runs import FAILED, Row, RunSpec, groups_of, manifest_row, run_group_at, warm_up
from gear_rig_sim.sweeps.storage import Location


@runtime_checkable
class Executor(Protocol):
    """Runs a sweep's runs; see the module docstring."""

    name: str

    def __enter__(self) -> Executor: ...

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None: ...

    def run(self, specs: Sequence[RunSpec], location: Location) -> Iterator[Row]:
        """Run every spec into ``location``; yield each run's manifest row when it finishes."""
        ...


#: Linux prctl option: the signal a process gets when its parent dies.
PR_SET_PDEATHSIG = 1

#: How often a worker's watchdog checks that its sweep process still runs, s.
WATCH_PERIOD = 0.5


def _watch_parent(parent: int, period: float) -> None:
    while True:
        time.sleep(period)
        if os.getppid() != parent:
            os._exit(1)  # the sweep process is gone: nobody will read this run's row


def die_with_parent(parent: int, period: float = WATCH_PERIOD) -> None:
    """End this process when process ``parent`` (the sweep) dies: SIGKILL from the kernel on
    Linux (``PR_SET_PDEATHSIG``), and a daemon thread that checks the parent pid every
    ``period`` s everywhere."""
    if sys.platform.startswith("linux"):
        try:
            libc = ctypes.CDLL(None, use_errno=True)  # this process: libc among its libraries
            libc.prctl(PR_SET_PDEATHSIG, int(signal.SIGKILL), 0, 0, 0)
        except (OSError, AttributeError):
            pass  # the watchdog below still ends this process
    if os.getppid() != parent:  # the parent died before the signal was armed
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent, period), name="parent-watch", daemon=True).start()


def _pool_init(parent: int) -> None:
    """Pool workers die with the sweep process, leave SIGINT to it (it stops the sweep) and warm
    up once."""
    die_with_parent(parent)
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up()


def _noted(row: Row, attempt: int) -> Row:
    """A finished run's row, noting a retry after a lost worker."""
    if not attempt:
        return row
    note = f"done on attempt {attempt + 1}, after a worker process died"
    return {**row, "message": f"{row['message']}; {note}" if row["message"] else note}


class LocalExecutor:
    """``workers`` spawn processes on this machine (:mod:`concurrent.futures`).

    A worker that dies (killed, out of memory) breaks the pool; the runs that had not
    finished then go again on a fresh pool, each at most ``retries`` more times, and a run
    done after such a loss says so in its message, as with ``dask``.
    """

    name = "local"
    in_process = False

    def __init__(self, workers: int = 1, retries: int = 2) -> None:
        if workers < 1:
            raise ConfigError("workers", f"must be at least 1 (got {workers})")
        self.workers = workers
        self.retries = retries
        self._pool: ProcessPoolExecutor | None = None

    def _start(self) -> ProcessPoolExecutor:
        context = multiprocessing.get_context("spawn")
        return ProcessPoolExecutor(
            self.workers, mp_context=context, initializer=_pool_init, initargs=(os.getpid(),)
        )

    def __enter__(self) -> LocalExecutor:
        self._pool = self._start()
        return self

    def _stop(self, at_once: bool) -> None:
        pool, self._pool = self._pool, None
        if pool is None:
            return
        if at_once:  # an exception (SIGINT/SIGTERM) is leaving: do not wait for running runs
            for process in list(getattr(pool, "_processes", {}).values()):
                process.terminate()
        pool.shutdown(wait=True, cancel_futures=at_once)

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._stop(at_once=exc is not None)

    def run(self, specs: Sequence[RunSpec], location: Location) -> Iterator[Row]:
        """Runs in the pool, a group a task (:func:`~gear_rig_sim.sweeps.runs.groups_of`), rows
        as they finish (the runs of a group lost with a dead worker go again)."""
        if self._pool is None:
            raise RuntimeError("LocalExecutor.run outside 'with'")
        pending = {self._pool.submit(run_group_at, group, location): (group, 0)
                   for group in groups_of(specs, self.workers)}
        while pending:
            done, _ = wait(pending, return_when=FIRST_COMPLETED)
            lost: list[tuple[list[RunSpec], int]] = []
            for future in done:
                group, attempt = pending.pop(future)
                error = future.exception()
                if isinstance(error, BrokenProcessPool):
                    lost.append((group, attempt))
                elif error is not None:  # outside the runs themselves (e.g. pickling)
                    for spec in group:
                        yield manifest_row(spec, FAILED, f"task error {type(error).__name__}: {error}")
                else:
                    for row in future.result():
                        yield _noted(row, attempt)
            if not lost:
                continue
            # The pool is broken: every group not finished by now fails with it.
            for future in list(pending):
                group, attempt = pending.pop(future)
                if future.done() and future.exception() is None:
                    for row in future.result():
                        yield _noted(row, attempt)
                else:
                    lost.append((group, attempt))
            self._stop(at_once=True)
            self._pool = self._start()
            for group, attempt in lost:
                if attempt < self.retries:
                    pending[self._pool.submit(run_group_at, group, location)] = (group, attempt + 1)
                else:
                    for spec in group:
                        yield manifest_row(spec, FAILED, f"its worker process died {attempt + 1} times")


def _dask_module() -> ModuleType:
    try:  # by name, as the transports are: the dask module builds on this one
        return importlib.import_module("gear_rig_sim.sweeps.dask_executor")
    except ImportError as exc:
        if interrupted():  # a Ctrl-C the import turned into an error: the interruption it was
            raise
        raise ConfigError(
            "--executor dask", f"needs dask.distributed ({exc}); install it with pip install 'gear_rig_sim[dask]'"
        ) from None


def _dask(workers: int, scheduler: str | None, retries: int) -> Executor:
    made: Executor = _dask_module().DaskExecutor(scheduler=scheduler, workers=workers, retries=retries)
    return made


#: Executor name → factory(workers, scheduler, retries).
EXECUTORS: dict[str, Callable[[int, str | None, int], Executor]] = {
    "local": lambda workers, scheduler, retries: LocalExecutor(workers, retries),
    "dask": _dask,
}


def check_executor(executor: str | Executor, scheduler: str | None = None, retries: int = 2) -> None:
    """Check an executor choice without starting anything (see :func:`make_executor`); an
    existing scheduler must answer (:func:`gear_rig_sim.sweeps.dask_executor.check_scheduler`)."""
    _check_choice(executor, scheduler, retries)
    if executor == "dask" and scheduler:
        _dask_module().check_scheduler(scheduler)


def _check_choice(executor: str | Executor, scheduler: str | None, retries: int) -> None:
    """The checks of :func:`check_executor` that reach nothing."""
    if not isinstance(executor, str):
        return
    if executor not in EXECUTORS:
        raise ConfigError("--executor", f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    if scheduler and executor != "dask":
        raise ConfigError("--scheduler", "a scheduler address needs --executor dask")
    if retries < 0:
        raise ConfigError("retries", f"must be 0 or more (got {retries})")
    if executor == "dask" and importlib.util.find_spec("distributed") is None:
        raise ConfigError(
            "--executor dask", "needs dask.distributed; install it with pip install 'gear_rig_sim[dask]'"
        )


def shares_process(executor: str | Executor) -> bool:
    """Whether the executor's workers run inside this process (executors by name never do)."""
    return not isinstance(executor, str) and bool(getattr(executor, "in_process", False))


def make_executor(
    executor: str | Executor, *, workers: int = 1, scheduler: str | None = None, retries: int = 2
) -> Executor:
    """The executor of that name (an :class:`Executor` instance is returned as it is).

    Raises:
        ConfigError: unknown name (the message lists the valid ones), a scheduler address
            without ``dask``, negative retries, or dask not installed.
    """
    if not isinstance(executor, str):
        return executor
    _check_choice(executor, scheduler, retries)
    return EXECUTORS[executor](workers, scheduler, retries)


__all__ = [
    "EXECUTORS",
    "Executor",
    "LocalExecutor",
    "check_executor",
    "die_with_parent",
    "make_executor",
    "shares_process",
]
