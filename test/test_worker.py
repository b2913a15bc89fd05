"""The background worker: order, back-pressure, results, and failures relayed to the caller.

Each test waits on events and conditions (with generous deadlines), never on a sleep standing
in for "the other thread has got there by now".
"""

from __future__ import annotations

import threading
import time

import pytest

from gear_rig_sim.worker import Worker, WorkerError

#: Deadline of each wait, s: generous, reached only by a worker that hangs.
DEADLINE = 60.0


class ObservedWorker(Worker):
    """A worker that says when :meth:`close` has dropped its queue (``drained``)."""

    def __init__(self, name: str, depth: int) -> None:
        self.drained = threading.Event()
        super().__init__(name, depth)

    def _drain(self) -> None:
        super()._drain()
        self.drained.set()


def test_jobs_run_in_order_and_call_returns_after_them() -> None:
    seen: list[int] = []
    worker = Worker("test", depth=2)
    for i in range(20):
        worker.submit(lambda i=i: seen.append(i))
    assert worker.call(lambda: len(seen)) == 20
    worker.close()
    assert seen == list(range(20))
    assert threading.current_thread().name != "test"


def test_a_full_queue_blocks_the_caller() -> None:
    gate = threading.Event()
    worker = Worker("test", depth=1)
    worker.submit(gate.wait)  # taken by the thread, which then waits
    worker.submit(lambda: None)  # fills the queue
    returned = threading.Event()

    def submit() -> None:
        worker.submit(lambda: None)
        returned.set()

    blocked = threading.Thread(target=submit)
    blocked.start()
    assert not returned.wait(0.3)  # it cannot return while the queue is full (however long one waits)
    gate.set()
    assert returned.wait(DEADLINE)
    blocked.join(DEADLINE)
    worker.close()


def test_a_failure_reaches_the_next_call_and_later_jobs_are_dropped() -> None:
    ran: list[str] = []
    worker = Worker("test", depth=4)

    def fail() -> None:
        raise OSError("disk full")

    worker.submit(fail)
    end = time.monotonic() + DEADLINE
    with pytest.raises(WorkerError, match="disk full") as info:
        while time.monotonic() < end:  # until the failure reaches a submit
            worker.submit(lambda: ran.append("late"))
            time.sleep(0.01)
    assert isinstance(info.value.__cause__, OSError)
    assert not worker.alive
    with pytest.raises(WorkerError, match="disk full"):
        worker.close()
    assert ran == []  # every later job dropped: none ran after the failure


def test_call_relays_the_job_exception() -> None:
    def boom() -> int:
        raise ValueError("boom")

    worker = Worker("test", depth=4)
    with pytest.raises(WorkerError, match="boom"):
        worker.call(boom)
    worker.close(discard=True)


def test_idle_callback_runs_when_no_job_arrives() -> None:
    idle = threading.Event()
    worker = Worker("test", depth=4, idle_timeout=lambda: 0.05, on_idle=idle.set)
    assert idle.wait(DEADLINE)
    worker.close()


def test_discard_drops_queued_jobs() -> None:
    gate = threading.Event()
    ran: list[int] = []
    worker = ObservedWorker("test", depth=8)
    worker.submit(gate.wait)
    for i in range(5):
        worker.submit(lambda i=i: ran.append(i))
    closer = threading.Thread(target=worker.close, kwargs={"discard": True})
    closer.start()
    assert worker.drained.wait(DEADLINE)  # the queue dropped while the first job still runs
    gate.set()
    closer.join(DEADLINE)
    assert not closer.is_alive() and not worker.alive
    assert ran == []
