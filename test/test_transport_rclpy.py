"""The ``rclpy`` side for real: ROS 2 Jazzy from its wheels, rclpy on Fast DDS.

- Parameter services of a running rig, from a separate rclpy client node: list, get,
  describe, live changes, refusals with reasons, overrides and remapping at start.
- ``--ros-args`` errors as the CLI's one-line error.
- SIGINT and SIGTERM at start-up and while running, on both sides: exit 0, the rig's own log
  lines only, the recording complete.
- The module type-checks against rclpy's own (typed) sources.

Every process runs with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and this test run's
``ROS_DOMAIN_ID`` (``conftest.py``).
"""

from __future__ import annotations

import importlib.util
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rig_helpers import HAVE_RCLPY, ROOT, RclpyClient, rig_env, start_rig, stop_rig, unique_domain

pytestmark = pytest.mark.skipif(
    not HAVE_RCLPY, reason="the ROS 2 Jazzy wheels (setup.py extra 'ros') are not installed"
)

STEADY_20 = 20.0 / (0.1 + 0.1 * (0.0188 / 0.0282) ** 2)  # 138.46 rad/s

#: A line the rig itself logs: rclpy's console format, on either side.
LOG_LINE = re.compile(r"^\[(INFO|WARN|ERROR)\] \[\d+\.\d+\] \[[\w.]+\]: ")


def _speed(client: RclpyClient, since: float) -> float:
    """Mean pinion speed (rad/s) of the ``~/signals`` samples received after ``since`` (Unix s)."""
    with client.lock:
        blocks = [b for t, b in client.received.signals if t > since]
    return float(np.concatenate([b[9] for b in blocks]).mean())


@pytest.fixture(scope="module")
def rig(tmp_path_factory: pytest.TempPathFactory) -> Any:
    """A rig on rclpy started with a params file, an override and remapping; a client node."""
    domain = unique_domain()
    log = tmp_path_factory.mktemp("rclpy") / "rig.log"
    args = [
        "--duration", "60", "--ros-args", "--params-file", "config/gear_rig.yaml",
        "-p", "load.drive_torque:=20", "-p", "initial.state:=steady", "-r", "__ns:=/lab",
    ]
    proc = start_rig(domain, args, log, backend="rclpy")
    client = RclpyClient(domain, rig="lab/gear_rig")
    try:
        params = client.parameters("/lab/gear_rig")
        yield proc, client, params, log
    finally:
        client.close()
        stop_rig(proc, 5.0)


def test_namespace_and_start_overrides(rig: Any) -> None:
    _proc, client, params, _ = rig
    graph = client.graph_of("/lab/gear_rig", "/lab/gear_rig/signals")
    assert "/lab/gear_rig" in graph and "/lab/gear_rig/signals" in graph["/lab/gear_rig"]
    value = client.call(params.get_parameters(["load.drive_torque", "initial.state", "pinion.teeth"]))
    assert [v.double_value for v in value.values[:1]] == [20.0]  # -p ...:=20 (an integer) as a double
    assert value.values[1].string_value == "steady" and value.values[2].integer_value == 20


def test_list_and_describe(rig: Any) -> None:
    from gear_rig_sim.model.params import SCHEMA

    _, client, params, _ = rig
    listed = client.call(params.list_parameters()).result.names
    assert set(SCHEMA) <= set(listed)
    described = client.call(params.describe_parameters(["pinion.bearing_stiffness", "model"])).descriptors
    assert "bearing stiffness" in described[0].description and "[N/m]" in described[0].description
    assert described[0].type == 3 and described[1].type == 4  # DOUBLE, STRING
    assert described[0].additional_constraints == "positive"


def test_live_torque_changes_the_speed_and_bad_changes_are_refused(rig: Any) -> None:
    from rclpy.parameter import Parameter

    proc, client, params, log = rig
    assert client.wait_for(lambda r: len(r.signals) > 20, 30.0)
    assert _speed(client, time.time() - 0.3) == pytest.approx(STEADY_20, rel=0.01)
    # an INTEGER for a double parameter (what `ros2 param set ... 30` sends) is that double
    result = client.call(params.set_parameters([Parameter("load.drive_torque", Parameter.Type.INTEGER, 30)]))
    assert result.results[0].successful, result.results[0].reason
    set_at = time.time()
    assert client.wait_for(lambda r: r.signals[-1][0] > set_at + 1.0, 10.0)
    assert _speed(client, set_at + 0.5) == pytest.approx(1.5 * STEADY_20, rel=0.01)
    refused = {
        "negative mass": (Parameter("pinion.mass", Parameter.Type.DOUBLE, -1.0), "must be positive"),
        "string for a number": (Parameter("pinion.mass", Parameter.Type.STRING, "heavy"), "type"),
        "torque out of range": (Parameter("load.drive_torque", Parameter.Type.DOUBLE, 500.0), "max_torque"),
        "not live": (Parameter("pinion.mass", Parameter.Type.DOUBLE, 0.1), "cannot change while the rig runs"),
    }
    for what, (parameter, reason) in refused.items():
        answer = client.call(params.set_parameters([parameter])).results[0]
        assert not answer.successful, what
        assert reason in answer.reason, (what, answer.reason)
    assert proc.poll() is None  # the rig runs on
    after = time.time()
    assert client.wait_for(lambda r: r.signals[-1][0] > after + 0.5, 10.0)
    value = client.call(params.get_parameters(["pinion.mass", "load.drive_torque"])).values
    assert value[0].double_value == 0.0784 and value[1].double_value == 30.0
    assert "parameters set: load.drive_torque = 30.0" in log.read_text(errors="replace")


def _run_cli(*args: str, timeout: float = 60.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gear_rig_sim.cli", "run", *args], cwd=ROOT, env=rig_env(unique_domain()),
        capture_output=True, text=True, timeout=timeout, check=False,
    )


@pytest.mark.parametrize(
    ("ros_args", "message"),
    [
        (["--bogus"], "unknown ROS arguments ['--bogus']"),
        (["--params-file", "/nonexistent/params.yaml"], "Couldn't parse params file"),
        (["-p", "pinion.mass:=-1"], "pinion.mass: must be positive"),
        (["-p", "pinion.mas:=1"], "pinion.mas: unknown parameter"),
        (["-p", "pinion.teeth:=twenty"], "pinion.teeth"),
    ],
)
@pytest.mark.parametrize("backend", ["rclpy", "dds"])
def test_ros_args_errors_are_one_line(backend: str, ros_args: list[str], message: str) -> None:
    if backend == "dds" and "Couldn't parse" in message:
        message = "does not exist (expected a ROS 2 params file)"
    result = _run_cli("--backend", backend, "--duration", "1", "--ros-args", *ros_args)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gear-rig-sim: error: "), result.stderr
    assert message in lines[0], lines[0]
    assert result.stdout == ""


def _catches_sigterm(pid: int) -> bool:
    """Whether process ``pid`` has a handler for SIGTERM installed."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("SigCgt:"):
            return bool(int(line.split()[1], 16) & (1 << (signal.SIGTERM - 1)))
    return False


@pytest.mark.parametrize("backend", ["rclpy", "dds"])
@pytest.mark.parametrize("when", ["start-up", "running"])
@pytest.mark.parametrize("signum", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_signals_stop_cleanly(tmp_path: Path, backend: str, when: str, signum: int) -> None:
    from gear_rig_sim.recording.dataset import load

    record = tmp_path / "run.mcap"
    log = tmp_path / "rig.log"
    proc = start_rig(
        unique_domain(), ["--record", str(record)], log, backend=backend,
        command=[sys.executable, "-m", "gear_rig_sim.cli", "run"],
    )
    if when == "start-up":
        # the moment the command has installed its SIGTERM handler (SigCgt in /proc): the
        # middleware and the kernel are still loading then (a signal before the interpreter
        # runs any code of ours kills any Python program)
        deadline = time.monotonic() + 30.0
        while not _catches_sigterm(proc.pid) and time.monotonic() < deadline:
            time.sleep(0.005)
    else:
        deadline = time.monotonic() + 60.0
        while "running on" not in log.read_text(errors="replace") and time.monotonic() < deadline:
            time.sleep(0.1)
        time.sleep(1.5)
    status = stop_rig(proc, 30.0, signum)
    text = log.read_text(errors="replace")
    assert status == 0, text
    stray = [line for line in text.splitlines() if not LOG_LINE.match(line)]
    assert not stray, text
    assert "rig stopped" in text or when == "start-up"
    if when == "start-up":
        assert "]: t = " not in text  # stopped before its first status line
    if record.exists() or when == "running":
        data = load(record)
        assert data.complete
        if when == "running":
            assert data.samples["t"].size > 50_000


def test_rclpy_side_type_checks_against_rclpy_sources(tmp_path: Path) -> None:
    """mypy (a test dependency: no skipping) reads rclpy's own typed sources (py.typed)."""
    assert importlib.util.find_spec("mypy") is not None, "mypy is a test dependency"
    bad = tmp_path / "bad_call.py"
    bad.write_text(
        "from rclpy.node import Node\n\n\ndef f(node: Node) -> None:\n"
        "    node.create_timer(0.1, lambda: None, callback_groupp=None)\n",
        encoding="utf-8",
    )
    ini = tmp_path / "mypy.ini"
    ini.write_text(
        "[mypy]\ndisallow_untyped_defs = True\nwarn_return_any = True\nwarn_unused_ignores = True\n"
        f"cache_dir = {tmp_path / 'cache'}\n"
        "[mypy-gear_rig_sim.*]\nfollow_imports = silent\n"
        "[mypy-rcl_interfaces.*,rpyutils.*,builtin_interfaces.*,unique_identifier_msgs.*,action_msgs.*,"
        "lifecycle_msgs.*,rosgraph_msgs.*,type_description_interfaces.*,service_msgs.*,std_msgs.*,"
        "rosidl_runtime_py.*,rosidl_parser.*,rclpy.*._rclpy_pybind11]\nignore_missing_imports = True\n",
        encoding="utf-8",
    )
    result = subprocess.run(
        [sys.executable, "-m", "mypy", "--config-file", str(ini), "gear_rig_sim/ros/transport/rclpy_backend.py",
         str(bad)],
        cwd=ROOT, capture_output=True, text=True, timeout=300, check=False,
    )
    lines = [line for line in result.stdout.splitlines() if ": error:" in line]
    ours = [line for line in lines if "bad_call.py" not in line]
    assert not ours, result.stdout
    # the negative control proves rclpy's signatures were really read (not taken as Any)
    assert any("callback_groupp" in line for line in lines), result.stdout
