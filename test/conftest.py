"""Test-wide set-up: every ROS/DDS process stays on this machine, in a domain of its own.

The test process and everything it starts run with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``
and a ``ROS_DOMAIN_ID`` chosen from the process id (100-199), so concurrent test runs on one
host do not see each other and nothing is sent off the machine. Settings that would change how
the middleware discovers (a Cyclone or Fast DDS profile, another RMW) are removed.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from gear_rig_sim.ros.transport.discovery import localhost_env

_domain = int(os.environ.get("GEAR_RIG_TEST_DOMAIN") or 100 + os.getpid() % 100)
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
