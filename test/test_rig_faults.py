"""The rig under hostile input, across real processes: a flood of commands, a diverging command.

A flood: every command the rig receives is counted once (accepted, refused or superseded),
none is lost in the middleware, and the warnings about the refused ones stay throttled. A
valid command that makes the model diverge: an ERROR on ``/diagnostics``, one ERROR line in the
log, a complete recording and a non-zero exit with one error line and no traceback.

Both wait on what the rig has counted or done, with generous deadlines: a loaded host works the
flood off later, it does not change the counts.
"""

from __future__ import annotations

import math
import re
import time
from itertools import pairwise
from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader

pytest.importorskip("cyclonedds", reason="the cross-process tests use the dds side")

from rig_helpers import HAVE_RCLPY, SpunNode, make_client, start_rig, stop_rig, unique_domain, wait_until

from gear_rig_sim.messages import interface as m
from gear_rig_sim.recording.dataset import load

pytestmark = pytest.mark.integration
needs_rclpy = pytest.mark.skipif(not HAVE_RCLPY, reason="the ROS 2 Jazzy wheels are not installed")
#: Deadline of each wait, wall s: generous, reached only by a rig or middleware that hangs.
DEADLINE = 120.0

#: Commands in the flood.
N = 2000

#: The flooded rig runs at a quarter of real time: the kernel then leaves the shared cores to
#: the middleware, and the flood is worked off sooner (every accepted command runs a tick).
FLOOD_RIG = ["--set", "initial.state=steady", "--set", "rig.real_time_factor=0.25"]


def _flood() -> list[float]:
    """N commands: valid torques (10-59 N m) mixed with NaN, infinite and too large ones."""
    values: list[float] = []
    for k in range(N - 1):
        if k % 5 == 1:
            values.append(math.nan)
        elif k % 11 == 3:
            values.append(500.0 if k % 2 else -math.inf)  # beyond load.max_torque = 200 N m
        else:
            values.append(10.0 + k % 50)
    return [*values, 20.0]


def _invalid(values: list[float]) -> int:
    return sum(1 for v in values if not (math.isfinite(v) and abs(v) <= 200.0))


def _counts(diagnostics: dict[str, str]) -> tuple[int, int, int]:
    return (
        int(diagnostics["accepted_commands"]),
        int(diagnostics["dropped_commands"]),
        int(diagnostics["superseded_commands"]),
    )


@pytest.mark.parametrize(
    "pairing",
    [pytest.param(p, id=f"rig-{p[0]}-client-{p[1]}", marks=needs_rclpy)
     for p in (("rclpy", "rclpy"), ("dds", "rclpy"), ("rclpy", "dds"))],
)
def test_a_command_flood_is_counted_in_full(pairing: tuple[str, str], tmp_path: Path) -> None:
    rig_side, client_side = pairing
    domain = unique_domain()
    log = tmp_path / "rig.log"
    proc = start_rig(domain, [*FLOOD_RIG, "--duration", "60"], log, backend=rig_side)
    client = make_client(client_side, domain, topics=("diagnostics",))
    values = _flood()
    try:
        assert client.wait_for(lambda r: len(r.diagnostics) >= 1, DEADLINE, proc), log.read_text(errors="replace")
        client.wait_for_command_subscriber()
        # one command first, until the rig has counted it: a reader matches a writer a moment
        # after the writer matches the reader, and what arrives in between is not delivered
        primed = time.monotonic()
        while not client.wait_for(lambda r: bool(r.diagnostics) and sum(_counts(r.diagnostics[-1][1])) >= 1, 3.0):
            assert time.monotonic() - primed < DEADLINE, "the rig never counted a command"
            client.send_torque(20.0)
        with client.lock:
            before = sum(_counts(client.received.diagnostics[-1][1]))
        t0 = time.monotonic()
        for value in values:
            client.send_torque(value)
        sent = time.monotonic() - t0

        def counted(r: Any) -> bool:
            return bool(r.diagnostics) and sum(_counts(r.diagnostics[-1][1])) >= before + N

        client.wait_for(counted, DEADLINE, proc)
        with client.lock:
            last = client.received.diagnostics[-1][1]
        status = stop_rig(proc)
    finally:
        client.close()
        if proc.poll() is None:
            stop_rig(proc, 2.0)
    text = log.read_text(errors="replace")
    accepted, refused, superseded = _counts(last)
    assert accepted + refused + superseded == before + N, (accepted, refused, superseded, f"sent in {sent:.2f} s")
    assert refused == _invalid(values)
    assert status == 0, text
    warnings = [line for line in text.splitlines() if "refused" in line and line.startswith("[WARN]")]
    # throttled: at most one line a second (the last, at the stop, may come sooner), each with its count
    stamps = [float(line.split("] [")[1]) for line in warnings]  # [WARN] [unix time] [node]: ...
    assert warnings and all(b - a > 0.5 for a, b in pairwise(stamps[:-1])), warnings
    assert len(warnings) <= stamps[-1] - stamps[0] + 2, warnings
    held = [int(w.group(1)) if (w := re.search(r"(\d+) commands refused", line)) else 1 for line in warnings]
    assert sum(held) == refused
    stop = re.search(r"(\d+) commands accepted, (\d+) refused, (\d+) superseded", text)
    assert stop is not None and sum(int(g) for g in stop.groups()) == before + N, text


#: Soft bearings and a torque limit that lets a 5000 N m command through: the bearings give way
#: (SimulationError, "base radii") within 1 ms of simulated time after it.
DIVERGING = ["--set", "pinion.bearing_stiffness=5e5", "--set", "load.max_torque=5000",
             "--set", "mesh.sign_convention=paper"]  # eq. 5's sign pulls the centres together


@pytest.mark.parametrize("rig_side", [pytest.param("rclpy", marks=needs_rclpy), pytest.param("dds", marks=needs_rclpy)])
def test_a_diverging_command_ends_the_run_with_an_error(rig_side: str, tmp_path: Path) -> None:
    domain = unique_domain()
    log, record = tmp_path / "rig.log", tmp_path / "rig.mcap"
    args = ["--set", "initial.state=steady", *DIVERGING, "--duration", "60", "--record", str(record)]
    proc = start_rig(domain, args, log, backend=rig_side)
    client = make_client("rclpy", domain, topics=("clock", "diagnostics"))
    try:
        assert client.wait_for(lambda r: len(r.clock) >= 5, DEADLINE, proc), log.read_text(errors="replace")
        # a publisher with rclpy's default QoS (reliable, keep last 10) matches the keep-all subscription
        from gear_rig_sim.ros.transport.rclpy_backend import message_class

        float64 = message_class("std_msgs/msg/Float64")
        publisher = client.node.create_publisher(float64, f"/{m.NODE_NAME}/torque_cmd", 10)
        assert wait_until(lambda: publisher.get_subscription_count() >= 1, DEADLINE, proc)
        # sent until the rig stops: the first that reaches it (its reader matches a moment after
        # this writer) makes the model diverge; the rig computes nothing after that
        end = time.monotonic() + DEADLINE
        while True:
            publisher.publish(float64(data=5000.0))
            if wait_until(lambda: proc.poll() is not None, 1.0):
                break
            assert time.monotonic() < end, log.read_text(errors="replace")
        status = proc.wait()
        client.wait_for(lambda r: any(level == m.ERROR for _, level, _ in r.statuses), 30.0)
        with client.lock:
            errors = [message for _, level, message in client.received.statuses if level == m.ERROR]
    finally:
        client.close()
        if proc.poll() is None:
            stop_rig(proc, 2.0)
    text = log.read_text(errors="replace")
    assert status == 1, text
    assert errors and errors[0].startswith("simulation failed: ") and "base radii" in errors[0], errors
    assert "Traceback" not in text, text
    assert len([line for line in text.splitlines() if line.startswith("[ERROR]")]) == 1, text
    cli = [line for line in text.splitlines() if line.startswith("gear-rig-sim:")]
    assert len(cli) == 1 and cli[0].startswith("gear-rig-sim: simulation failed: ") and "base radii" in cli[0], text
    dataset = load(record)
    assert dataset.complete and len(dataset) > 0
    with AnyReader([record], default_typestore=m.TYPESTORE) as reader:
        connections = [c for c in reader.connections if c.topic == "/diagnostics"]
        recorded = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=connections)]
    assert recorded[-1].status[0].level == m.ERROR and recorded[-1].status[0].message == errors[0]


#: Publishers that publish once each, and the pause the dds side needs after the match
#: (docs/ros_interface.md: Cyclone takes a Fast DDS writer's data only once it has processed the
#: writer's discovery message; 0.1 s was enough in every try, this leaves room for a loaded host).
ONCE, PAUSE_S = 5, 1.0


@needs_rclpy
@pytest.mark.parametrize("backend", ["rclpy", "dds"])
def test_commands_published_once_each_arrive(tmp_path: Path, backend: str) -> None:
    """What ``ros2 topic pub --once`` does, five times: a reliable publisher waits for the match,
    publishes one torque command and lingers; on the dds side after the documented pause. The
    rig counts every one."""
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from std_msgs.msg import Float64

    domain = unique_domain()
    log = tmp_path / "rig.log"
    proc = start_rig(domain, ["--duration", "600"], log, backend=backend)
    client = SpunNode(domain, "once_publisher")
    client.start()
    try:
        assert wait_until(lambda: "real-time factor" in log.read_text(errors="replace"), DEADLINE, proc), \
            log.read_text(errors="replace")
        for i in range(ONCE):
            pub = client.node.create_publisher(Float64, "/gear_rig/torque_cmd",
                                               QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE))
            assert wait_until(lambda pub=pub: pub.get_subscription_count() >= 1, DEADLINE, proc)
            if backend == "dds":
                time.sleep(PAUSE_S)
            pub.publish(Float64(data=20.0 + i))
            time.sleep(0.5)
            client.node.destroy_publisher(pub)
    finally:
        client.close()
    assert stop_rig(proc) == 0
    stop = re.search(r"(\d+) commands accepted, (\d+) refused, (\d+) superseded", log.read_text(errors="replace"))
    assert stop is not None and sum(int(g) for g in stop.groups()) == ONCE, log.read_text(errors="replace")
