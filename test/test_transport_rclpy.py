"""The ``rclpy`` side for real: ROS 2 Jazzy from its wheels, rclpy on Fast DDS.

- Parameter services of a running rig, from a separate rclpy client node: list, get,
  describe, live changes, refusals with reasons, overrides and remapping at start.
- ``--ros-args`` errors as the CLI's one-line error.
- SIGINT, SIGTERM and SIGHUP at start-up and while running, on both sides: exit 0, the rig's own log
  lines only, the recording complete.
- A stop wakes the executor thread at once (it waits up to EXECUTOR_WAIT s for work).
- The module type-checks against rclpy's own (typed) sources.

The rig's responses are judged by simulated time (the sample times and the drive torque on
``~/signals``, the ``t = `` of its status line) and waited for with generous deadlines, so
a slow or loaded host changes how long the tests take, not what they see.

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
from rig_helpers import HAVE_RCLPY, ROOT, RclpyClient, catches, rig_env, start_rig, stop_rig, unique_domain, wait_until

from gear_rig_sim.model.channels import INDEX

pytestmark = pytest.mark.skipif(
    not HAVE_RCLPY, reason="the ROS 2 Jazzy wheels (setup.py extra 'ros') are not installed"
)

STEADY_20 = 20.0 / (0.1 + 0.1 * (0.0188 / 0.0282) ** 2)  # 138.46 rad/s
RATE = 50_000.0
#: Deadline of each wait, wall s: generous, reached only by a rig or middleware that hangs.
DEADLINE = 120.0

#: A line the rig itself logs: rclpy's console format, on either side.
LOG_LINE = re.compile(r"^\[(INFO|WARN|ERROR)\] \[\d+\.\d+\] \[[\w.]+\]: ")


def _samples(client: RclpyClient) -> np.ndarray:
    """Every ``~/signals`` sample received so far (channels x samples)."""
    with client.lock:
        return np.concatenate([block for _, block in client.received.signals], axis=1)


def _speed(client: RclpyClient, start: float, end: float = np.inf) -> float:
    """Mean pinion speed (rad/s) of the samples received with simulated time in [start, end)."""
    data = _samples(client)
    t = data[INDEX["t"]]
    speed = data[INDEX["dtheta1"]][(t >= start) & (t < end)]
    assert speed.size, f"no samples in [{start}, {end})"
    return float(speed.mean())


def _sim(client: RclpyClient) -> float:
    with client.lock:
        return float(client.received.sim_time())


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


@pytest.mark.integration
def test_namespace_and_start_overrides(rig: Any) -> None:
    _proc, client, params, _ = rig
    graph = client.graph_of("/lab/gear_rig", "/lab/gear_rig/signals")
    assert "/lab/gear_rig" in graph and "/lab/gear_rig/signals" in graph["/lab/gear_rig"]
    value = client.call(params.get_parameters(["load.drive_torque", "initial.state", "pinion.teeth"]))
    assert [v.double_value for v in value.values[:1]] == [20.0]  # -p ...:=20 (an integer) as a double
    assert value.values[1].string_value == "steady" and value.values[2].integer_value == 20


@pytest.mark.integration
def test_list_and_describe(rig: Any) -> None:
    from gear_rig_sim.model.params import SCHEMA

    _, client, params, _ = rig
    listed = client.call(params.list_parameters()).result.names
    assert set(SCHEMA) <= set(listed)
    described = client.call(params.describe_parameters(["pinion.bearing_stiffness", "model"])).descriptors
    assert "bearing stiffness" in described[0].description and "[N/m]" in described[0].description
    assert described[0].type == 3 and described[1].type == 4  # DOUBLE, STRING
    assert described[0].additional_constraints == "positive"


@pytest.mark.integration
def test_live_torque_changes_the_speed_and_bad_changes_are_refused(rig: Any) -> None:
    from rclpy.parameter import Parameter

    proc, client, params, log = rig
    assert client.wait_for(lambda r: len(r.signals) > 20 and r.sim_time() >= 0.3, DEADLINE, proc)
    data = _samples(client)
    assert np.all(data[INDEX["drive_torque"]] == 20.0)  # -p load.drive_torque:=20 from the start
    assert _speed(client, data[INDEX["t"], -1] - 0.3) == pytest.approx(STEADY_20, rel=0.01)  # started steady
    # an INTEGER for a double parameter (what `ros2 param set ... 30` sends) is that double
    asked = _sim(client)
    result = client.call(params.set_parameters([Parameter("load.drive_torque", Parameter.Type.INTEGER, 30)]))
    assert result.results[0].successful, result.results[0].reason
    # the change takes effect at a sample: found by simulated time; 0.5 s later the speed has settled
    assert client.wait_for(lambda r: bool(np.any(r.signals[-1][1][INDEX["drive_torque"]] == 30.0)), DEADLINE, proc)
    data = _samples(client)
    changed = data[INDEX["t"], np.flatnonzero(data[INDEX["drive_torque"]] == 30.0)[0]]
    assert changed > asked and np.all(data[INDEX["drive_torque"]][data[INDEX["t"]] >= changed] == 30.0)
    assert client.wait_for(lambda r: r.sim_time() >= changed + 1.0, DEADLINE, proc)
    assert _speed(client, changed + 0.5) == pytest.approx(1.5 * STEADY_20, rel=0.01)
    refused = {
        "no such tooth": (Parameter("fault.tooth", Parameter.Type.INTEGER, 50), "not a tooth of the pinion"),
        "string for a number": (Parameter("load.drive_torque", Parameter.Type.STRING, "heavy"), "type"),
        "torque out of range": (Parameter("load.drive_torque", Parameter.Type.DOUBLE, 500.0), "out of range"),
        "not live": (Parameter("pinion.mass", Parameter.Type.DOUBLE, 0.1), "read-only"),
    }
    for what, (parameter, reason) in refused.items():
        answer = client.call(params.set_parameters([parameter])).results[0]
        assert not answer.successful, what
        assert reason in answer.reason, (what, answer.reason)
    assert proc.poll() is None  # the rig runs on
    after = _sim(client)
    assert client.wait_for(lambda r: r.sim_time() >= after + 0.5, DEADLINE, proc)
    assert np.all(_samples(client)[INDEX["drive_torque"]][-1000:] == 30.0)  # none of the refused took
    value = client.call(params.get_parameters(["pinion.mass", "load.drive_torque"])).values
    assert value[0].double_value == 0.0784 and value[1].double_value == 30.0
    assert "parameters set: load.drive_torque = 30.0" in log.read_text(errors="replace")


def _run_cli(*args: str, timeout: float = DEADLINE) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [sys.executable, "-m", "gear_rig_sim.cli", "run", *args], cwd=ROOT, env=rig_env(unique_domain()),
        capture_output=True, text=True, timeout=timeout, check=False,
    )


@pytest.mark.integration
@pytest.mark.parametrize(
    ("ros_args", "message"),
    [
        (["--bogus"], "unknown ROS arguments ['--bogus']"),
        (["--params-file", "/nonexistent/params.yaml"], "does not exist (expected a ROS 2 params file)"),
        (["-p", "pinion.mass:=-1"], "pinion.mass: must be positive"),
        (["-p", "pinion.mas:=1"], "pinion.mas: unknown parameter"),
        (["-p", "pinion.teeth:=twenty"], "pinion.teeth"),
    ],
)
@pytest.mark.parametrize("backend", ["rclpy", "dds"])
def test_ros_args_errors_are_one_line(backend: str, ros_args: list[str], message: str) -> None:
    result = _run_cli("--backend", backend, "--duration", "1", "--ros-args", *ros_args)
    assert result.returncode == 2, result.stderr
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("gear-rig-sim: error: "), result.stderr
    assert message in lines[0], lines[0]
    assert result.stdout == ""


#: The rig's status line: ``[INFO] [...] [gear_rig]: t = 1.003 s, real-time factor ...``.
STATUS = re.compile(r"\]: t = (\d+\.\d+) s, real-time factor")
#: The rig's last line: the simulated time it stopped at and the samples it published.
STOPPED = re.compile(r"rig stopped at t = (\d+\.\d+) s after (\d+) samples")


@pytest.mark.integration
@pytest.mark.parametrize("backend", ["rclpy", "dds"])
@pytest.mark.parametrize("when", ["start-up", "running"])
@pytest.mark.parametrize(
    "signum", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=["SIGINT", "SIGTERM", "SIGHUP"]
)
def test_signals_stop_cleanly(tmp_path: Path, backend: str, when: str, signum: int) -> None:
    from gear_rig_sim.recording.dataset import load

    record = tmp_path / "run.mcap"
    log = tmp_path / "rig.log"
    proc = start_rig(
        unique_domain(), ["--record", str(record)], log, backend=backend,
        command=[sys.executable, "-m", "gear_rig_sim.cli", "run"],
    )
    if when == "start-up":
        # the moment the command has installed its handlers (SigCgt in /proc; SIGTERM's and
        # SIGHUP's, the last it installs, since the interpreter catches SIGINT from its own
        # start, before any code of ours runs, and a SIGINT then kills any Python program): the
        # middleware and the kernel are still loading
        deadline = time.monotonic() + DEADLINE
        while not catches(proc.pid, signal.SIGTERM, signal.SIGHUP) and time.monotonic() < deadline:
            time.sleep(0.005)
    else:
        # running: it has logged its first status line (its first /diagnostics, a second in),
        # so it has computed and recorded samples up to the simulated time that line names
        assert wait_until(lambda: STATUS.search(log.read_text(errors="replace")) is not None, DEADLINE, proc), \
            log.read_text(errors="replace")
    status = stop_rig(proc, 60.0, signum)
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
            # everything the rig says it published is in the recording, up to where it stopped
            status_line, stopped = STATUS.search(text), STOPPED.search(text)
            assert status_line is not None and stopped is not None, text
            t = data.samples["t"]
            assert t.size == int(stopped.group(2)) > 0
            assert f"{t[-1] + 1.0 / RATE:.6f}" == stopped.group(1)
            assert t[-1] >= float(status_line.group(1)) - 1.0 / RATE - 1e-3  # the status line's t, rounded to ms


@pytest.mark.integration
def test_a_stop_wakes_the_executor_thread_at_once(monkeypatch: pytest.MonkeyPatch) -> None:
    """The executor thread waits long for work (an idle spin costs CPU), so the stop must wake
    it: with its wait made 60 s, spin() still returns within seconds of request_stop()."""
    import threading

    from gear_rig_sim.ros.transport import rclpy_backend

    monkeypatch.setattr(rclpy_backend, "EXECUTOR_WAIT", 60.0)
    transport = rclpy_backend.RclpyTransport("wake_probe")
    returned = threading.Event()
    spinner = threading.Thread(target=lambda: (transport.spin(), returned.set()), daemon=True)
    try:
        spinner.start()
        time.sleep(1.0)  # the executor thread is in its wait by now
        assert not returned.is_set()
        stopped = time.monotonic()
        transport.request_stop()
        assert returned.wait(20.0), "spin() waited out the executor's wait"
        assert time.monotonic() - stopped < 20.0
    finally:
        transport.request_stop()
        spinner.join(70.0)
        transport.shutdown()


@pytest.mark.integration
def test_a_shutdown_of_the_nodes_context_ends_spin() -> None:
    """spin()'s loop watches no context: a shutdown of the node's context from elsewhere
    (``rclpy.shutdown(context=...)``) ends it all the same, when the executor thread ends."""
    import threading

    import rclpy

    from gear_rig_sim.ros.transport import rclpy_backend

    transport = rclpy_backend.RclpyTransport("shutdown_probe")
    returned = threading.Event()
    spinner = threading.Thread(target=lambda: (transport.spin(), returned.set()), daemon=True)
    try:
        spinner.start()
        time.sleep(0.5)
        assert not returned.is_set()
        rclpy.shutdown(context=transport.node.context)
        assert returned.wait(20.0), "spin() went on after its context was shut down"
    finally:
        transport.request_stop()
        spinner.join(30.0)
        transport.shutdown()


EMBEDDED = """
import os, signal, threading, time
import rclpy
from gear_rig_sim.ros.transport.rclpy_backend import RclpyTransport
signal.signal(signal.SIGINT, lambda signum, frame: None)  # the program's own: no KeyboardInterrupt
rclpy.init()  # and its own rclpy, whose SIGINT handler shuts every context down before calling that one
transport = RclpyTransport("embedded_probe")
transport.create_timer(60.0, transport.request_stop)
threading.Timer(1.0, lambda: os.kill(os.getpid(), signal.SIGINT)).start()
start = time.monotonic()
transport.spin()
print(f"spin returned after {time.monotonic() - start:.2f} s")
transport.shutdown()
"""


@pytest.mark.integration
def test_rclpys_own_sigint_handler_ends_spin(tmp_path: Path) -> None:
    """In a program that runs rclpy's own signal handler (``rclpy.init()`` with its defaults), a
    SIGINT shuts the transport's context down at the rcl level, without the context's Python
    callbacks: spin() ends all the same, once the executor thread sees the context gone."""
    result = subprocess.run(
        [sys.executable, "-c", EMBEDDED], cwd=ROOT, env=rig_env(unique_domain()), capture_output=True, text=True,
        timeout=60,
    )
    assert result.returncode == 0, result.stderr
    seconds = float(re.search(r"spin returned after ([\d.]+) s", result.stdout).group(1))  # type: ignore[union-attr]
    assert seconds < 10.0  # the executor's wait (EXECUTOR_WAIT, 1 s) and the start, not the 60 s timer


@pytest.mark.linter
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
