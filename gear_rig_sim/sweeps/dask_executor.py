"""The ``dask`` executor: one dask.distributed task per run.

The client connects to the scheduler at ``scheduler`` (``tcp://host:8786``), or starts a
``LocalCluster`` bound to 127.0.0.1 (no dashboard, one thread per worker process). An existing
scheduler is checked before the sweep touches its output (:func:`check_scheduler`): the address
must parse, something must accept a TCP connection there (dask itself would retry a refused one
until its timeout), and the peer must answer as a Dask scheduler within dask's
``distributed.comm.timeouts.connect`` (connection, handshake and reply together; a peer that
accepts and never answers is refused when it runs out). Every group of
runs (:func:`gear_rig_sim.sweeps.runs.groups_of`: up to 8 of one shape, recorded in lock step) is
one task, :func:`gear_rig_sim.sweeps.runs.run_group_at`; the task writes its MCAP files itself (so
the output location must be reachable from the workers: a shared folder or an fsspec URL) and
returns only their manifest rows, which the client writes (the manifest has one writer).

Worker deaths: the scheduler reports a task whose worker died as ``KilledWorker``; the client
then submits the group again, at most ``retries`` times, after which its runs are ``failed`` with
the reason. The ``LocalCluster`` started here sets ``distributed.scheduler.allowed-failures``
to 0 so that ``retries`` is the only bound; an existing scheduler also applies its own
(default 3) before reporting ``KilledWorker``. A dead attempt's temporary file is never
renamed; the client removes such files when the sweep ends.

Warm-up: :class:`WarmUp`, a worker plugin registered once per sweep (idempotent, so a
cluster's workers keep it across sweeps and restarted workers get it again), runs
:func:`gear_rig_sim.sweeps.runs.warm_up` in each worker when the worker starts or joins.
"""

from __future__ import annotations

import asyncio
import logging
import socket
import uuid
from collections.abc import Iterator, Sequence
from concurrent.futures import ThreadPoolExecutor
from types import TracebackType
from typing import Any

import dask
from dask.utils import parse_timedelta
from distributed import Client, Future, LocalCluster, as_completed
from distributed.comm import connect
from distributed.comm.addressing import parse_address, parse_host_port
from distributed.comm.registry import get_backend
from distributed.core import send_recv
from distributed.diagnostics.plugin import WorkerPlugin
from distributed.scheduler import KilledWorker
from distributed.security import Security

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.sweeps.runs import FAILED, Row, RunSpec, groups_of, manifest_row, run_group_at, warm_up
from gear_rig_sim.sweeps.storage import Location

#: LocalCluster options that keep the scheduler, the workers and their HTTP servers (the
#: scheduler's health and metrics routes; the dashboard if bokeh is installed) on 127.0.0.1.
LOOPBACK: dict[str, Any] = {"host": "127.0.0.1", "scheduler_port": 0, "dashboard_address": "127.0.0.1:0"}

#: Name of the warm-up plugin on the workers.
WARM_UP_PLUGIN = "gear_rig_sim-warm-up"


def connect_timeout() -> float:
    """How long the client waits for a scheduler, s: dask's ``distributed.comm.timeouts.connect``."""
    return float(parse_timedelta(dask.config.get("distributed.comm.timeouts.connect"), default="seconds"))


def _endpoint(address: str) -> tuple[str, int] | None:
    """(host, port) of a TCP address (``tcp://``, ``tls://``, or none), None for the other
    schemes; refuses an address dask cannot connect to: an unknown scheme, a missing or bad port."""
    try:
        scheme, location = parse_address(address)
        get_backend(scheme)
        if scheme not in ("tcp", "tls"):
            return None
        host, port = parse_host_port(location)
        if not 0 < port < 65536:
            raise ValueError(f"port {port} is not between 1 and 65535")
    except ValueError as exc:
        raise ConfigError(
            "--scheduler", f"{address!r} is not a scheduler address ({exc}); e.g. tcp://10.0.0.5:8786"
        ) from None
    return host, port


async def _identity(address: str, timeout: float) -> object:
    """The peer's answer to ``identity``; connection, handshake and reply within ``timeout`` s."""

    async def ask() -> object:
        comm = await connect(address, timeout=timeout, **Security().get_connection_args("client"))
        try:
            return await send_recv(comm, op="identity")
        finally:
            comm.abort()

    return await asyncio.wait_for(ask(), timeout)


def check_scheduler(address: str, timeout: float | None = None) -> None:
    """Refuse, before any work, a scheduler address that does not parse, or whose peer does not
    answer as a Dask scheduler within ``timeout`` s (default: :func:`connect_timeout`).

    Raises:
        ConfigError: one line naming the address and what went wrong.
    """
    endpoint = _endpoint(address)
    seconds = connect_timeout() if timeout is None else timeout
    if endpoint is not None:  # dask retries a refused connection until its timeout: tell that case apart
        try:
            socket.create_connection(endpoint, timeout=seconds).close()
        except OSError as exc:
            raise ConfigError("--scheduler", f"cannot connect to {address} ({exc.strerror or exc})") from None
    try:
        with ThreadPoolExecutor(1) as pool:  # an event loop of its own, whatever this thread runs
            answer = pool.submit(asyncio.run, _identity(address, seconds)).result()
    except TimeoutError:  # before OSError: a timeout is one
        raise ConfigError(
            "--scheduler", f"{address} accepted the connection but did not answer as a Dask scheduler within "
            f"{seconds:g} s (distributed.comm.timeouts.connect); is it one?"
        ) from None
    except OSError as exc:
        raise ConfigError("--scheduler", f"cannot connect to {address} ({exc})") from None
    except Exception as exc:  # noqa: BLE001 - a peer speaking another protocol fails in many ways
        raise ConfigError(
            "--scheduler", f"{address} is not a Dask scheduler (its answer: {type(exc).__name__}: {exc})"
        ) from None
    kind = answer.get("type") if isinstance(answer, dict) else None
    if kind != "Scheduler":
        raise ConfigError("--scheduler", f"{address} is not a Dask scheduler (it says it is {kind or 'unknown'})")


class WarmUp(WorkerPlugin):
    """Runs :func:`~gear_rig_sim.sweeps.runs.warm_up` once per worker (off the worker's event loop);
    ``seconds`` is what it took there."""

    name = WARM_UP_PLUGIN
    idempotent = True

    def __init__(self) -> None:
        self.seconds: float | None = None

    async def setup(self, worker: Any) -> None:
        """Warm the worker's process up before it takes a run."""
        self.seconds = await asyncio.to_thread(warm_up)


class DaskExecutor:
    """Runs on a dask.distributed cluster.

    Args:
        scheduler: address of an existing scheduler; None starts a ``LocalCluster``.
        workers: worker processes of that ``LocalCluster`` (one thread each).
        retries: how many times a run whose worker died is submitted again.
        processes: ``LocalCluster`` workers as processes (False: threads of this process,
            talking in-process; for tests of ``memory://`` outputs).
    """

    name = "dask"

    def __init__(
        self, scheduler: str | None = None, workers: int = 2, retries: int = 2, *, processes: bool = True
    ) -> None:
        self.scheduler = scheduler
        self.workers = workers
        self.retries = retries
        self.processes = processes
        self.client: Client | None = None
        self.cluster: LocalCluster | None = None
        self._token = uuid.uuid4().hex[:8]
        self._running: dict[str, tuple[Future, list[RunSpec], int, str]] = {}

    @property
    def in_process(self) -> bool:
        """Whether the workers are threads of this process (a ``LocalCluster`` without processes)."""
        return self.scheduler is None and not self.processes

    def __enter__(self) -> DaskExecutor:
        try:
            if self.scheduler:
                self.client = Client(self.scheduler, timeout=connect_timeout())
            else:
                with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
                    self.cluster = LocalCluster(
                        n_workers=self.workers,
                        threads_per_worker=1,
                        processes=self.processes,
                        silence_logs=logging.ERROR,
                        **(LOOPBACK if self.processes else {}),
                    )
                self.client = Client(self.cluster)
        except OSError as exc:  # TimeoutError included
            self.__exit__(type(exc), exc, None)
            where = self.scheduler or "a LocalCluster on 127.0.0.1"
            raise ConfigError("--scheduler", f"cannot connect to {where} ({exc})") from None
        self.client.register_plugin(WarmUp())
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        if self.client is not None:
            if self._running:
                self.client.cancel([entry[0] for entry in self._running.values()])
            self.client.close()
            self.client = None
        if self.cluster is not None:
            self.cluster.close()
            self.cluster = None
        self._running = {}

    @property
    def address(self) -> str:
        """The scheduler's address."""
        if self.client is None:
            raise RuntimeError("DaskExecutor is not started (use 'with')")
        scheduler = self.client.scheduler
        assert scheduler is not None, "a started client has a scheduler"
        return str(scheduler.address)

    def _submit(self, group: list[RunSpec], location: Location, attempt: int, lost: str = "") -> Future:
        """Submit one attempt of a group of runs; ``lost`` says why earlier attempts were lost."""
        assert self.client is not None
        key = f"gear_rig_sim-run-{group[0].name}-{len(group)}-{self._token}-{attempt}"
        future = self.client.submit(run_group_at, group, location, key=key, pure=False)
        self._running[key] = (future, group, attempt, lost)
        return future

    def _workers(self) -> int:
        """The cluster's workers now (at least 1)."""
        assert self.client is not None
        try:
            return max(1, len(self.client.scheduler_info().get("workers", {})))
        except Exception:  # noqa: BLE001 - the count only sizes the groups
            return max(1, self.workers)

    def run(self, specs: Sequence[RunSpec], location: Location) -> Iterator[Row]:
        """One task per group of runs (:func:`~gear_rig_sim.sweeps.runs.groups_of`); rows as
        tasks finish (the runs of a task whose worker died go again)."""
        if self.client is None:
            raise RuntimeError("DaskExecutor.run outside 'with'")
        groups = groups_of(specs, self._workers())
        finished = as_completed([self._submit(group, location, 0) for group in groups])
        for future in finished:
            _, group, attempt, lost = self._running.pop(future.key)
            try:
                rows: list[Row] = future.result()
            except KilledWorker as exc:
                lost = f"{lost}; {exc}" if lost else str(exc)
                if attempt < self.retries:
                    finished.add(self._submit(group, location, attempt + 1, lost))
                    continue
                rows = [manifest_row(spec, FAILED, f"its worker died {attempt + 1} times ({lost})") for spec in group]
            except Exception as exc:  # noqa: BLE001 - a task error outside the runs (e.g. unpickling)
                rows = [manifest_row(spec, FAILED, f"task error {type(exc).__name__}: {exc}") for spec in group]
            else:
                if attempt:
                    note = f"done on attempt {attempt + 1}, after its worker died ({lost})"
                    rows = [{**row, "message": f"{row['message']}; {note}" if row["message"] else note} for row in rows]
            future.release()
            yield from rows


__all__ = ["LOOPBACK", "WARM_UP_PLUGIN", "DaskExecutor", "WarmUp", "check_scheduler", "connect_timeout"]
