"""Test-wide set-up: every ROS/DDS process stays on this machine, in a domain of its own.

The test process and everything it starts run with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
and a ``ROS_DOMAIN_ID`` chosen from the process id (100-199; one per pytest-xdist worker), so
concurrent test runs on one host do not see each other and nothing is sent off the machine.
Settings that would change how the middleware discovers (a Cyclone or Fast DDS profile, another
RMW) are removed.
"""

from __future__ import annotations

import os
import signal
import sys
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

sys.path.insert(0, str(Path(__file__).resolve().parent))

from gear_rig_sim.ros.transport.discovery import localhost_env


def _test_domain() -> int:
    """This process's domain: from its id, or ``GEAR_RIG_TEST_DOMAIN``; under pytest-xdist, the
    workers of one run take consecutive domains from the controlling process's id."""
    worker = os.environ.get("PYTEST_XDIST_WORKER")  # gw0, gw1, ...
    if worker is None:
        return int(os.environ.get("GEAR_RIG_TEST_DOMAIN") or 100 + os.getpid() % 100)
    count = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "1"))
    base = int(os.environ.get("GEAR_RIG_TEST_DOMAIN") or 100 + os.getppid() % (100 // count) * count)
    return base + int(worker.removeprefix("gw"))


_domain = _test_domain()
_env = localhost_env(_domain)
for _name in set(os.environ) - set(_env):
    del os.environ[_name]
os.environ.update(_env)


import pytest
from cli_helpers import Done, run_cli


@pytest.fixture
def cli(capsys: pytest.CaptureFixture[str]) -> Callable[..., Done]:
    """``gear-rig-sim ARGS`` in this process (:func:`cli_helpers.run_cli`). The command leaves the
    working directory, the signal handlers and the root logger as it found them."""
    return lambda *args: run_cli(capsys, *args)


def pytest_collection_modifyitems(items: list[pytest.Item]) -> None:
    """The files holding integration or slow tests first: pytest-xdist's workers (``--dist
    loadfile``, scripts/test.sh) then start the long files early and the quick ones fill in behind."""
    long_files = {item.path for item in items if any(item.get_closest_marker(m) for m in ("integration", "slow"))}
    items.sort(key=lambda item: item.path not in long_files)


_STOP_SIGNALS = {signal.SIGINT, signal.SIGTERM}
_blocked_after: list[str] = []


@pytest.fixture(autouse=True)
def _stop_signals_unblocked(request: pytest.FixtureRequest) -> Iterator[None]:
    """Each test starts with SIGINT and SIGTERM unblocked in this process, so that the rigs and
    commands it starts (which inherit the signal mask) stop on them. Once, on a fresh clone, a
    test process had both blocked after some earlier test's in-process libraries, and the
    Ctrl-C and SIGTERM tests that ran after it in the same process failed; the tests after which
    that happens are named at the end of the run."""
    yield
    blocked = _STOP_SIGNALS & set(signal.pthread_sigmask(signal.SIG_BLOCK, []))
    if blocked:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, blocked)
        _blocked_after.append(f"{request.node.nodeid} ({', '.join(sorted(s.name for s in blocked))})")


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    for nodeid in _blocked_after:
        terminalreporter.write_line(f"stop signals found blocked after {nodeid}; unblocked for the next test")


def pytest_sessionfinish(session: pytest.Session) -> None:
    output = getattr(session.config, "workeroutput", None)  # a pytest-xdist worker: to the controller
    if output is not None:
        output["stop_signals_blocked_after"] = list(_blocked_after)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node: Any, error: object) -> None:
    _blocked_after.extend(getattr(node, "workeroutput", {}).get("stop_signals_blocked_after", []))
