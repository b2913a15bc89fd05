"""Test-wide set-up: every ROS/DDS process stays on this machine, in a domain of its own.

The test process and everything it starts run with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
and a ``ROS_DOMAIN_ID`` chosen from the process id (100-199; one per pytest-xdist worker), so
concurrent test runs on one host do not see each other and nothing is sent off the machine.
Settings that would change how the middleware discovers (a Cyclone or Fast DDS profile, another
RMW) are removed.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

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
