"""Where a sweep's runs execute: behind one small protocol, a name → executor table.

An :class:`Executor` is a context manager (enter: start workers; exit: stop them, at once if
an exception is leaving) whose :meth:`Executor.run` takes the runs still to do and yields one
manifest row per run as runs finish, in any order. Rows only; the manifest, resumption and
progress bar stay with :func:`gear_rig_sim.sweep.run_sweep`, the only writer of the manifest.

- ``local`` (:class:`LocalExecutor`): ``spawn`` worker processes on this machine.
- ``dask`` (:class:`gear_rig_sim.dask_executor.DaskExecutor`): one task per run on a
  dask.distributed cluster (needs the ``dask`` extra).

Every worker warms up once (:func:`gear_rig_sim.sweep.warm_up`: numba kernels, serializers)
before its first run.
"""

from __future__ import annotations

import multiprocessing
import signal
from collections.abc import Callable, Iterator, Sequence
from types import TracebackType
from typing import Any, Protocol, runtime_checkable

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.storage import Location
from gear_rig_sim.sweep import RunSpec, run_at, warm_up

Row = dict[str, Any]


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


def _pool_init() -> None:
    """Pool workers leave SIGINT to the parent (which stops the sweep) and warm up once."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    warm_up()


def _run_packed(args: tuple[RunSpec, Location]) -> Row:
    return run_at(*args)


class LocalExecutor:
    """``workers`` spawn processes on this machine (:mod:`multiprocessing`)."""

    name = "local"

    def __init__(self, workers: int = 1) -> None:
        if workers < 1:
            raise ConfigError("workers", f"must be at least 1 (got {workers})")
        self.workers = workers
        self._pool: Any = None

    def __enter__(self) -> LocalExecutor:
        self._pool = multiprocessing.get_context("spawn").Pool(self.workers, initializer=_pool_init)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self._pool is None:
            return
        if exc is None:
            self._pool.close()
        else:
            self._pool.terminate()
        self._pool.join()
        self._pool = None

    def run(self, specs: Sequence[RunSpec], location: Location) -> Iterator[Row]:
        """Runs in the pool, rows as they finish."""
        if self._pool is None:
            raise RuntimeError("LocalExecutor.run outside 'with'")
        yield from self._pool.imap_unordered(_run_packed, [(spec, location) for spec in specs])


def _dask(workers: int, scheduler: str | None, retries: int) -> Executor:
    try:
        from gear_rig_sim.dask_executor import DaskExecutor
    except ImportError as exc:
        raise ConfigError(
            "--executor dask", f"needs dask.distributed ({exc}); install it with pip install 'gear_rig_sim[dask]'"
        ) from None
    return DaskExecutor(scheduler=scheduler, workers=workers, retries=retries)


#: Executor name → factory(workers, scheduler, retries).
EXECUTORS: dict[str, Callable[[int, str | None, int], Executor]] = {
    "local": lambda workers, scheduler, retries: LocalExecutor(workers),
    "dask": _dask,
}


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
    if executor not in EXECUTORS:
        raise ConfigError("--executor", f"unknown executor {executor!r}; valid: {', '.join(EXECUTORS)}")
    if scheduler and executor != "dask":
        raise ConfigError("--scheduler", "a scheduler address needs --executor dask")
    if retries < 0:
        raise ConfigError("retries", f"must be 0 or more (got {retries})")
    return EXECUTORS[executor](workers, scheduler, retries)


__all__ = ["EXECUTORS", "Executor", "LocalExecutor", "Row", "make_executor"]
