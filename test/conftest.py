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
_changed_by: list[str] = []


def _restore_stop_signals() -> list[str]:
    """SIGINT and SIGTERM unblocked and not ignored in this thread and process; what was not."""
    blocked = _STOP_SIGNALS & set(signal.pthread_sigmask(signal.SIG_BLOCK, []))
    if blocked:
        signal.pthread_sigmask(signal.SIG_UNBLOCK, blocked)
    ignored = {sig for sig in _STOP_SIGNALS if signal.getsignal(sig) == signal.SIG_IGN}
    for sig in ignored:
        signal.signal(sig, signal.default_int_handler if sig == signal.SIGINT else signal.SIG_DFL)
    return [f"{s.name} blocked" for s in sorted(blocked)] + [f"{s.name} ignored" for s in sorted(ignored)]


@pytest.fixture(autouse=True)
def _stop_signals_restored(request: pytest.FixtureRequest) -> Iterator[None]:
    """Each test runs with SIGINT and SIGTERM neither blocked nor ignored, so that the rigs and
    commands it starts stop on them: a child inherits an ignored signal and the signal mask, and a
    suite started as a background job of a non-interactive shell (``cmd &`` in a script) has
    SIGINT ignored in every process (POSIX), where the Ctrl-C tests of a command's start-up and a
    served rig's SIGTERM failed. A test that leaves them changed is named at the end of the run."""
    _restore_stop_signals()
    yield
    changed = _restore_stop_signals()
    if changed:
        _changed_by.append(f"{request.node.nodeid} ({', '.join(changed)})")


def pytest_terminal_summary(terminalreporter: pytest.TerminalReporter) -> None:
    for nodeid in _changed_by:
        terminalreporter.write_line(f"stop signals left changed by {nodeid}; restored for the next test")


def pytest_sessionfinish(session: pytest.Session) -> None:
    output = getattr(session.config, "workeroutput", None)  # a pytest-xdist worker: to the controller
    if output is not None:
        output["stop_signals_changed_by"] = list(_changed_by)


@pytest.hookimpl(optionalhook=True)
def pytest_testnodedown(node: Any, error: object) -> None:
    _changed_by.extend(getattr(node, "workeroutput", {}).get("stop_signals_changed_by", []))
