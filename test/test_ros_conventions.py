"""ROS 2 conventions, checked from separate real rclpy client nodes: QoS overrides, the latched
``~/events``, parameter descriptors, logging (levels, ``/rosout``), ``/clock`` before the data."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest
from rig_helpers import SpunNode, start_rig, stop_rig, unique_domain, wait_until

from gear_rig_sim.messages import interface as m
from gear_rig_sim.ros.transport.base import rclpy_available

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(not rclpy_available(), reason="needs rclpy (the ROS 2 Jazzy wheels) for the client node"),
]
BACKENDS = ("rclpy", "dds")
TOPIC = "/gear_rig/signals"


class Client(SpunNode):
    """A bare rclpy node in its own context, spun on a thread; ``use_sim_time`` on request."""

    def __init__(self, domain: int, use_sim_time: bool = False) -> None:
        super().__init__(domain, "conventions_client", use_sim_time)
        self.lock = threading.Lock()
        self.start()

    def subscribe(self, topic: str, msgtype: str, qos: Any, received: list[Any], stamp: bool = False) -> Any:
        """Append each message to ``received``; with ``stamp``, as (the node's clock when it took
        the message, ns; the publisher's DDS source timestamp, ns; the message)."""
        from gear_rig_sim.ros.transport.rclpy_backend import message_class

        def receive(msg: Any) -> None:
            with self.lock:
                received.append(msg)

        # two parameters: rclpy then passes the message info (source and reception timestamps)
        def receive_stamped(msg: Any, info: dict[str, int]) -> None:
            with self.lock:
                received.append((self.node.get_clock().now().nanoseconds, int(info["source_timestamp"]), msg))

        return self.node.create_subscription(message_class(msgtype), topic, receive_stamped if stamp else receive, qos)


@pytest.fixture
def client() -> Iterator[Client]:
    node = Client(unique_domain())
    yield node
    node.close()


def _rig(tmp_path: Path, backend: str, *ros_args: str, duration: float = 30.0) -> tuple[Any, Path]:
    log = tmp_path / f"rig-{backend}.log"
    args = ["--duration", str(duration), *(["--ros-args", *ros_args] if ros_args else [])]
    return start_rig(unique_domain(), args, log, backend=backend), log


def _offers(client: Client, topic: str, wanted: Any, timeout: float = 60.0) -> bool:
    """Whether, within ``timeout`` s, the graph shows a single publisher of ``topic`` whose QoS
    satisfies ``wanted(qos)`` (a rig stopped just before may linger in the graph a while)."""

    def seen() -> bool:
        found = client.node.get_publishers_info_by_topic(topic)
        return len(found) == 1 and bool(wanted(found[0].qos_profile))

    return wait_until(seen, timeout)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_qos_override_from_the_command_line_and_from_a_params_file(
    tmp_path: Path, client: Client, backend: str
) -> None:
    from rclpy.qos import DurabilityPolicy, ReliabilityPolicy

    proc, log = _rig(tmp_path, backend, "-p", f"qos_overrides.{TOPIC}.publisher.reliability:=best_effort")
    try:
        assert _offers(client, TOPIC, lambda q: q.reliability == ReliabilityPolicy.BEST_EFFORT), log.read_text()
    finally:
        stop_rig(proc)
    params = tmp_path / "qos.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    qos_overrides:\n      /gear_rig/signals:\n        publisher:\n"
        "          durability: transient_local\n          depth: 7\n",
        encoding="utf-8",
    )
    proc, log = _rig(tmp_path, backend, "--params-file", str(params))
    try:
        def wanted(qos: Any) -> bool:
            durable = qos.durability == DurabilityPolicy.TRANSIENT_LOCAL
            return bool(durable and qos.reliability == ReliabilityPolicy.RELIABLE)

        assert _offers(client, TOPIC, wanted), log.read_text()
    finally:
        stop_rig(proc)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_qos_override_of_a_topic_the_rig_lacks_is_refused_in_one_line(tmp_path: Path, backend: str) -> None:
    proc, log = _rig(tmp_path, backend, "-p", "qos_overrides./gear_rig/nothing.publisher.depth:=5")
    assert proc.wait(120) == 2
    text = log.read_text()
    assert "qos_overrides./gear_rig/nothing.publisher.depth" in text and "no publisher on /gear_rig/nothing" in text
    assert "Traceback" not in text


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_late_transient_local_subscriber_receives_the_runs_events(
    tmp_path: Path, client: Client, backend: str
) -> None:
    """A fault growth's onset at 0.2 s of simulated time is an event; a diagnosis node that
    subscribes a second later, transient local, still receives it."""
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    proc, log = _rig(
        tmp_path, backend, "-p", "fault.type:=crack", "-p", "fault.growth:=step", "-p", "fault.onset:=0.2",
        "-p", "fault.final_severity:=0.5",
    )
    try:
        clock: list[Any] = []
        client.subscribe("/clock", "rosgraph_msgs/msg/Clock", QoSProfile(depth=10), clock)
        assert wait_until(lambda: bool(clock) and m.time_to_seconds(clock[-1].clock) > 1.2, 120, proc), log.read_text()
        events: list[Any] = []
        late = QoSProfile(
            depth=100, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
        )
        client.subscribe("/gear_rig/events", "diagnostic_msgs/msg/DiagnosticArray", late, events)
        assert wait_until(lambda: bool(events), 60, proc), log.read_text()
        values = {kv.key: kv.value for kv in events[0].status[0].values}
        assert values["parameter"] == "fault.severity" and values["to"] == "0.5" and "onset" in values["cause"]
    finally:
        stop_rig(proc)


def test_parameter_descriptors_say_read_only_and_range(tmp_path: Path, client: Client) -> None:
    from rclpy.parameter_client import AsyncParameterClient

    proc, log = _rig(tmp_path, "rclpy")
    try:
        parameters = AsyncParameterClient(client.node, "/gear_rig")
        assert parameters.wait_for_services(timeout_sec=60.0), log.read_text()
        future = parameters.describe_parameters(["pinion.mass", "load.drive_torque", "sensor.oversampling"])
        assert wait_until(future.done, 60)
        mass, torque, oversampling = future.result().descriptors
        assert mass.read_only and "kg" in mass.description and mass.additional_constraints == "positive"
        assert not torque.read_only
        assert (torque.floating_point_range[0].from_value, torque.floating_point_range[0].to_value) == (-200.0, 200.0)
        assert oversampling.integer_range[0].from_value == 1 and oversampling.integer_range[0].to_value == 1024
    finally:
        stop_rig(proc)


@pytest.mark.parametrize("backend", BACKENDS)
def test_debug_lines_at_log_level_debug_and_info_lines_on_rosout(
    tmp_path: Path, client: Client, backend: str
) -> None:
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    rosout: list[Any] = []
    latched = QoSProfile(
        depth=1000, reliability=ReliabilityPolicy.RELIABLE, durability=DurabilityPolicy.TRANSIENT_LOCAL
    )
    client.subscribe("/rosout", "rcl_interfaces/msg/Log", latched, rosout)
    proc, log = _rig(tmp_path, backend, "--log-level", "debug")

    def ours() -> list[Any]:
        with client.lock:
            return [msg for msg in rosout if msg.name.endswith("gear_rig") and msg.level == 20]

    try:
        assert wait_until(lambda: any("running on" in msg.msg for msg in ours()), 60, proc), log.read_text()
    finally:
        assert stop_rig(proc) == 0, log.read_text()
    assert wait_until(lambda: any("rig stopped" in msg.msg for msg in ours()), 30), [x.msg for x in rosout]
    debug = [line for line in log.read_text().splitlines() if line.startswith("[DEBUG]") and "[gear_rig]" in line]
    assert any("tick" in line for line in debug), log.read_text()


@pytest.mark.parametrize("backend", BACKENDS)
def test_each_ticks_clock_goes_out_before_its_data_and_a_sim_time_node_keeps_to_it(
    tmp_path: Path, backend: str
) -> None:
    """Each tick's ``/clock`` (the time of its newest sample) is published before the tick's
    data, judged on the rig's own publication times (the DDS source timestamps a reader gets
    with each message). The order a node takes two topics in is not the rig's to give: DDS
    orders each topic only, and a busy reader can take a block before its ``/clock``
    (docs/ros_interface.md). A real ``use_sim_time`` node's clock is the rig's: it never goes
    back, it is simulation time, and it ends at the last ``/clock``."""
    from rclpy.qos import QoSProfile

    proc, log = _rig(tmp_path, backend, duration=3.0)
    node = Client(unique_domain(), use_sim_time=True)
    try:
        clocks: list[Any] = []
        blocks: list[Any] = []
        node.subscribe("/clock", "rosgraph_msgs/msg/Clock", QoSProfile(depth=1000), clocks, stamp=True)
        node.subscribe(TOPIC, "std_msgs/msg/Float64MultiArray", QoSProfile(depth=1000), blocks, stamp=True)
        assert proc.wait(120) == 0, log.read_text()
        time.sleep(1.0)
        with node.lock:
            # a sample's source timestamp is 0 where the reader did not get one (seen once on a
            # busy host, for an early block the dds side wrote): not judged
            sent = sorted((source, m.time_to_seconds(msg.clock)) for _, source, msg in clocks if source)
            taken = [(now, source, msg.data[msg.layout.dim[1].size - 1]) for now, source, msg in blocks]
            final = node.node.get_clock().now().nanoseconds
    finally:
        node.close()
    assert len(taken) > 20 and len(sent) > 20
    checked = 0
    for _, source, newest in taken:
        # the tick's own /clock: the time of its newest sample (a reader may have missed it)
        own = [s for s, value in sent if abs(value - newest) <= 1e-9]
        if own and source:
            checked += 1
            assert own[0] <= source, (own[0], source, newest)
    assert checked > 20
    nows = [now for now, _, _ in taken]
    assert nows == sorted(nows)  # the node's clock never went back
    assert nows[-1] * 1e-9 <= sent[-1][1] + 1e-9  # the rig's simulation time, not the wall's
    # it ends at the last /clock, or the one before: rclpy's time source takes /clock best effort
    assert sent[-2][1] - 1e-9 <= final * 1e-9 <= sent[-1][1] + 1e-9


def test_a_user_cyclone_configuration_selecting_the_loopback_is_merged_not_refused(
    tmp_path: Path, client: Client
) -> None:
    """A common recipe: CYCLONEDDS_URI selects ``lo``. Under LOCALHOST the rig keeps that
    selection (Cyclone refuses an interface chosen twice) and is seen by an rclpy node."""
    import os
    import subprocess
    import sys

    from rig_helpers import ROOT, rig_env

    config = tmp_path / "cyclone.xml"
    config.write_text(
        "<CycloneDDS><Domain><General><Interfaces><NetworkInterface name=\"lo\"/></Interfaces></General>"
        "</Domain></CycloneDDS>", encoding="utf-8",
    )
    env = rig_env(unique_domain())
    env["CYCLONEDDS_URI"] = f"file://{config}"
    log = tmp_path / "rig.log"
    with log.open("wb") as handle:
        proc = subprocess.Popen(
            [sys.executable, "-m", "gear_rig_sim.cli.run", "--backend", "dds", "--duration", "30"],
            cwd=ROOT, env=env, stdout=handle, stderr=subprocess.STDOUT, start_new_session=True,
        )
    try:
        assert _offers(client, TOPIC, lambda qos: True), log.read_text()
    finally:
        assert stop_rig(proc) == 0, log.read_text()
    assert "same interface" not in log.read_text() and os.environ.get("CYCLONEDDS_URI") is None


def test_under_localhost_the_dds_side_sends_and_announces_on_the_loopback_only(tmp_path: Path) -> None:
    """What Cyclone DDS 11.0.1 allows: its transmit socket is bound to 127.0.0.1 and it announces
    only 127.0.0.1 locators, but it binds the unicast receive sockets to 0.0.0.0 whatever the
    interface selection (ddsi_udp.c binds DDSI_TRAN_QOS_RECV_UC to INADDR_ANY), so a host that
    must not listen on the network needs a firewall rule (docs/ros_interface.md)."""
    import shutil
    import subprocess

    if shutil.which("ss") is None:
        pytest.skip("needs ss (iproute2) to list the rig's sockets")
    proc, log = _rig(tmp_path, "dds")
    try:
        sockets: list[str] = []

        def listed() -> bool:
            out = subprocess.run(["ss", "-uanp"], capture_output=True, text=True, check=True).stdout
            sockets[:] = [line.split()[3] for line in out.splitlines() if f"pid={proc.pid}," in line]
            return len(sockets) >= 3

        assert wait_until(listed, 60, proc), log.read_text()
        local = [address for address in sockets if address.startswith("127.0.0.1:")]
        wildcard = [address for address in sockets if address.startswith("0.0.0.0:")]
        assert local, sockets  # the transmit socket
        assert len(local) + len(wildcard) == len(sockets), sockets  # no other interface's address
    finally:
        stop_rig(proc)
