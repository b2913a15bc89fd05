"""Helpers of the rig tests and the benchmarks: rig processes and client nodes on both sides.

Every process started here runs with :func:`localhost_env`: ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` and the ``ROS_DOMAIN_ID`` of this test process (``conftest.py`` sets both for the
test process itself), and nothing else, as a user would set them. Clients:

- :class:`RclpyClient`: a real rclpy node (Fast DDS) in its own context;
- :class:`DdsClient`: a node on the project's Cyclone DDS side.

Both record the rig's topics on a background thread, send commands and read the ROS graph.
Both note the rig's own publication time of each ``/clock`` (the DDS source timestamp), so a
test can set the rig's figures (lag, real-time factor) against what the rig did when, whatever
the delivery delay or the client's backlog on a busy host. A client's readers may keep a deeper
history than the topic's (``depth``): what a test then measures is what the rig published, not
how fast this Python process took it in.
"""

from __future__ import annotations

import math
import os
import signal
import subprocess
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gear_rig_sim.messages import interface as m
from gear_rig_sim.messages.interface import TOPICS, TYPESTORE, QosProfile, TopicSpec
from gear_rig_sim.ros.transport.base import rclpy_available
from gear_rig_sim.ros.transport.discovery import localhost_env

ROOT = Path(__file__).resolve().parents[1]

#: The client sides the tests pair with the rig.
CLIENT_KINDS = ("rclpy", "dds")


def unique_domain() -> int:
    """The ROS domain id of this test process (``ROS_DOMAIN_ID``, set by ``conftest.py``)."""
    return int(os.environ.get("ROS_DOMAIN_ID") or 100 + os.getpid() % 100)


def rig_env(domain: int) -> dict[str, str]:
    """The environment of a rig process: localhost discovery, its domain, the package importable."""
    env = localhost_env(domain)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    return env


def start_rig(
    domain: int, args: Sequence[str], log: Path, backend: str = "dds", command: Sequence[str] | None = None
) -> subprocess.Popen[bytes]:
    """``python -m gear_rig_sim.cli.run --backend BACKEND ARGS`` in its own process group."""
    handle = log.open("wb")
    argv = list(command) if command is not None else [sys.executable, "-m", "gear_rig_sim.cli.run"]
    return subprocess.Popen(
        [*argv, "--backend", backend, *args],
        cwd=ROOT, env=rig_env(domain), stdout=handle, stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def stop_rig(proc: subprocess.Popen[bytes], timeout: float = 60.0, signum: int = signal.SIGTERM) -> int:
    """``signum`` (SIGTERM), then SIGKILL if it does not exit in ``timeout`` s; the exit status."""
    if proc.poll() is None:
        proc.send_signal(signum)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5.0)
    return int(proc.returncode)


def remote(key: str, node: str = m.NODE_NAME, depth: int | None = None) -> TopicSpec:
    """The rig's topic as seen from another node (its name made absolute); ``node`` is the
    rig's node path without the leading slash (``lab/gear_rig`` under ``__ns:=/lab``); ``depth``:
    a keep-last history at least that deep (history is no matched policy: it still matches)."""
    spec = TOPICS[key]
    name = spec.name.replace("~", f"/{node}", 1) if spec.name.startswith("~") else spec.name
    qos = spec.qos
    if depth is not None and not qos.keep_all and qos.depth < depth:
        qos = QosProfile(depth, qos.reliable, qos.transient_local, qos.keep_all)
    return TopicSpec(name, spec.msgtype, qos, spec.rate, spec.doc, spec.incoming)


def wait_until(condition: Callable[[], bool], timeout: float, proc: subprocess.Popen[bytes] | None = None) -> bool:
    """Poll ``condition()`` until true or ``timeout`` s (a deadline, not an expectation: the
    tests give generous ones), or, with ``proc``, until that process has exited."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return True
        if proc is not None and proc.poll() is not None:
            return condition()
        time.sleep(0.02)
    return condition()


def catches(pid: int, *signums: int) -> bool:
    """Whether process ``pid`` has a handler installed for each of ``signums`` (``SigCgt`` in
    ``/proc``); False once the process is gone."""
    try:
        text = Path(f"/proc/{pid}/status").read_text()
    except (FileNotFoundError, ProcessLookupError):
        return False
    for line in text.splitlines():
        if line.startswith("SigCgt:"):
            caught = int(line.split()[1], 16)
            return all(caught & (1 << (signum - 1)) for signum in signums)
    return False


@dataclass
class Received:
    """What the client got: (client wall time, message) per topic."""

    signals: list[tuple[float, np.ndarray]] = field(default_factory=list)
    clock: list[tuple[float, float]] = field(default_factory=list)
    joint_states: list[tuple[float, Any]] = field(default_factory=list)
    diagnostics: list[tuple[float, dict[str, str]]] = field(default_factory=list)
    statuses: list[tuple[float, int, str]] = field(default_factory=list)  #: the rig's (level, message)
    events: list[tuple[float, list[Any]]] = field(default_factory=list)  #: ~/events (model Event lists)
    #: (the rig's publication time: the DDS source timestamp, Unix s; the /clock value, s)
    clock_sources: list[tuple[float, float]] = field(default_factory=list)

    def sim_time(self) -> float:
        """The newest simulated time received: the last sample of ``~/signals``, else ``/clock``
        (``-inf`` before any)."""
        if self.signals:
            return float(self.signals[-1][1][0, -1])
        return self.clock[-1][1] if self.clock else -math.inf


#: topic key -> Received attribute, for the topics a client records.
RECORDED = ("signals", "clock", "joint_states", "diagnostics")
#: The rig's command topics a client can publish.
COMMANDS = ("torque_cmd", "speed_cmd", "load_cmd")


class _Recording:
    """The message handlers and waiting shared by both clients."""

    def __init__(self) -> None:
        self.received = Received()
        self.lock = threading.Lock()

    def handle(self, key: str, msg: Any) -> None:
        now = time.time()
        if key == "signals":
            value: Any = m.signals_block(msg)[1].copy()
        elif key == "clock":
            value = m.time_to_seconds(msg.clock)
        elif key == "events":
            value = m.events_of(msg)
        elif key == "diagnostics":
            value = m.diagnostic_values(msg)
            status = [(now, int(s.level), str(s.message)) for s in msg.status if s.hardware_id == m.HARDWARE_ID]
        else:
            value = msg
        with self.lock:
            getattr(self.received, key).append((now, value))
            if key == "diagnostics":
                self.received.statuses.extend(status)

    def graph(self) -> dict[str, Any]:
        raise NotImplementedError

    def command_subscribers(self) -> int:
        """How many subscriptions the client's ``~/torque_cmd`` publisher has matched."""
        raise NotImplementedError

    def wait_for_command_subscriber(self, timeout: float = 60.0, settle: float = 0.5) -> None:
        """Wait until the rig's ``~/torque_cmd`` subscription has matched the client's publisher,
        then ``settle`` s more (the reader side matches the writer a moment later: a test that
        must not lose its first command sends a harmless one until the rig has counted it)."""
        end = time.monotonic() + timeout
        while self.command_subscribers() < 1:
            assert time.monotonic() < end, "the rig's ~/torque_cmd subscription never matched"
            time.sleep(0.05)
        time.sleep(settle)

    def graph_of(self, node: str, topic: str, timeout: float = 60.0) -> dict[str, Any]:
        """The graph, once ``node`` is in it publishing ``topic`` (or after ``timeout`` s)."""
        end = time.monotonic() + timeout
        graph = self.graph()
        while topic not in graph.get(node, {}) and time.monotonic() < end:
            time.sleep(0.2)
            graph = self.graph()
        return graph

    def wait_for(
        self, predicate: Callable[[Received], bool], timeout: float, proc: subprocess.Popen[bytes] | None = None
    ) -> bool:
        """Poll ``predicate(received)`` under the lock until true or ``timeout`` s, or, with
        ``proc``, until that process (the rig) has exited."""

        def holds() -> bool:
            with self.lock:
                return predicate(self.received)

        return wait_until(holds, timeout, proc)

    def note_source(self, source_ns: int, clock: float) -> None:
        """The rig published ``/clock`` = ``clock`` at ``source_ns`` (its DDS source timestamp, ns)."""
        with self.lock:
            self.received.clock_sources.append((source_ns * 1e-9, clock))


class DdsClient(_Recording):
    """A separate ROS node on the project's dds side (Cyclone DDS)."""

    kind = "dds"

    def __init__(
        self, domain: int, rig: str = m.NODE_NAME, topics: Sequence[str] = RECORDED, depth: int | None = None
    ) -> None:
        from gear_rig_sim.ros.transport.dds import DdsTransport

        super().__init__()
        self.transport = DdsTransport("gear_rig_test_client", ros_domain_id=domain)
        t = self.transport
        for key in topics:
            t.create_subscription(remote(key, rig, depth), self._handler(key))
        self._commands = {key: t.create_publisher(remote(key, rig)) for key in COMMANDS}
        self._torque = self._commands["torque_cmd"]
        self._stop = threading.Event()
        self._threads = [threading.Thread(target=t.spin, name="client-spin", daemon=True)]
        if "clock" in topics:  # a plain reader beside the node's: the transport passes no sample info
            self._threads.append(threading.Thread(
                target=self._clock_sources, args=(remote("clock", rig, depth),), name="client-clock", daemon=True))
        for thread in self._threads:
            thread.start()

    def _handler(self, key: str) -> Callable[[Any], None]:
        return lambda msg: self.handle(key, msg)

    def _clock_sources(self, spec: TopicSpec) -> None:
        """Take ``/clock`` with its sample info (the source timestamps) until :meth:`close`."""
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        from gear_rig_sim.ros.transport import dds

        topic = Topic(self.transport.participant, dds.dds_topic_name(spec.name), dds.Clock)
        reader = DataReader(self.transport.participant, topic, qos=dds.endpoint_qos(spec.qos, spec.msgtype))
        while not self._stop.is_set():
            samples = reader.take(N=256)
            for sample in samples:
                if sample.sample_info.valid_data:
                    self.note_source(int(sample.sample_info.source_timestamp),
                                     m.time_to_seconds(sample.clock))
            if not samples:
                time.sleep(0.005)

    def send(self, key: str, value: float, timeout: float = 60.0) -> float:
        """Publish the command topic ``key`` (``torque_cmd``, ``speed_cmd``, ``load_cmd``); the
        wall time (s, Unix) it was sent. A write the middleware refuses (a keep-all writer whose
        reader has not acknowledged enough within its blocking time, on a busy host) sent nothing:
        it is written again, for up to ``timeout`` s."""
        handle = self._commands[key]
        end = time.monotonic() + timeout
        while True:
            failures = handle.failures
            sent = time.time()
            handle.publish(m.float64_msg(value))
            if handle.failures == failures:
                return sent
            assert time.monotonic() < end, f"the middleware refused every write of {key} for {timeout} s"

    def send_torque(self, value: float) -> float:
        """Publish ``~/torque_cmd``; the wall time (s, Unix) it was sent."""
        return self.send("torque_cmd", value)

    def command_subscribers(self) -> int:
        """Matched subscriptions of the ``~/torque_cmd`` writer."""
        return len(self._torque._writer.get_matched_subscriptions())

    def graph(self) -> dict[str, Any]:
        """Nodes (``/ns/name``) and their published topics ``{name: type}``, from DDS discovery
        and ``ros_discovery_info`` (what ``ros2 node info`` reads)."""
        from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
        from cyclonedds.core import Qos
        from cyclonedds.qos import Policy
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        from gear_rig_sim.ros.transport import dds

        participant = self.transport.participant
        topic = Topic(participant, dds.DISCOVERY_TOPIC, dds.ParticipantEntitiesInfo)
        qos = Qos(Policy.Reliability.Reliable(0), Policy.Durability.TransientLocal, Policy.History.KeepLast(1))
        info = DataReader(participant, topic, qos=qos)
        writers = BuiltinDataReader(participant, BuiltinTopicDcpsPublication)
        time.sleep(0.5)
        by_gid: dict[bytes, tuple[str, str]] = {}
        for sample in writers.read(N=1000):
            name = sample.topic_name
            if name.startswith("rt/"):
                type_name = sample.type_name.replace("::dds_::", "::").rstrip("_").replace("::", "/")
                by_gid[sample.key.bytes] = (name[2:], type_name)
        nodes: dict[str, dict[str, str]] = {}
        for sample in info.read(N=100):
            for node in sample.node_entities_info_seq:
                path = f"{node.node_namespace.rstrip('/')}/{node.node_name}"
                topics = nodes.setdefault(path, {})
                for gid in node.writer_gid_seq:
                    if bytes(gid.data) in by_gid:
                        name, type_name = by_gid[bytes(gid.data)]
                        topics[name] = type_name
        return nodes

    def close(self) -> None:
        """Stop the spin thread and leave the domain."""
        self._stop.set()
        self.transport.request_stop()
        for thread in self._threads:
            thread.join(5.0)
        self.transport.shutdown()


class SpunNode:
    """A real rclpy node (Fast DDS) in a context of its own, spun on a thread of its own once
    :meth:`start` is called (after its endpoints are made); :meth:`close` undoes it all."""

    def __init__(self, domain: int, name: str, use_sim_time: bool = False) -> None:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.node import Node
        from rclpy.parameter import Parameter
        from rclpy.signals import SignalHandlerOptions

        self.context = Context()
        rclpy.init(context=self.context, domain_id=domain, signal_handler_options=SignalHandlerOptions.NO)
        overrides = [Parameter("use_sim_time", Parameter.Type.BOOL, True)] if use_sim_time else []
        self.node = Node(name, context=self.context, parameter_overrides=overrides)
        self.executor = SingleThreadedExecutor(context=self.context)
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._spin, name=f"{name}-spin", daemon=True)

    def start(self) -> None:
        """Spin the node on its thread."""
        self.executor.add_node(self.node)
        self._thread.start()

    def _spin(self) -> None:
        while not self._stop.is_set() and self.context.ok():
            self.executor.spin_once(timeout_sec=0.05)

    def close(self) -> None:
        """Stop the executor thread, destroy the node, shut the context down."""
        self._stop.set()
        self.executor.wake()
        self._thread.join(5.0)
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()


class RclpyClient(_Recording, SpunNode):
    """A separate, real rclpy node (Fast DDS), in a context of its own."""

    kind = "rclpy"

    def __init__(
        self, domain: int, rig: str = m.NODE_NAME, topics: Sequence[str] = RECORDED, depth: int | None = None
    ) -> None:
        from gear_rig_sim.ros.transport.rclpy_backend import message_class, ros_qos

        _Recording.__init__(self)
        SpunNode.__init__(self, domain, "gear_rig_test_client")
        self.empty = 0  #: empty samples Fast DDS delivered (counted, not decoded)
        for key in topics:
            spec = remote(key, rig, depth)

            # two parameters: rclpy then passes the message info (source and reception timestamps)
            def receive(data: bytes, info: dict[str, int], key: str = key, msgtype: str = spec.msgtype) -> None:
                if not data:  # Fast DDS hands over empty samples from a flooded Cyclone writer
                    with self.lock:
                        self.empty += 1
                    return
                msg = TYPESTORE.deserialize_cdr(data, msgtype)
                if key == "clock":
                    self.note_source(int(info["source_timestamp"]), m.time_to_seconds(msg.clock))
                self.handle(key, msg)

            self.node.create_subscription(message_class(spec.msgtype), spec.name, receive, ros_qos(spec.qos), raw=True)
        self._float64 = message_class("std_msgs/msg/Float64")
        self._commands = {
            key: self.node.create_publisher(self._float64, remote(key, rig).name, ros_qos(remote(key, rig).qos))
            for key in COMMANDS
        }
        self._torque = self._commands["torque_cmd"]
        self.start()

    def send(self, key: str, value: float) -> float:
        """Publish the command topic ``key`` (an rclpy message); the wall time (s, Unix) it was sent."""
        sent = time.time()
        self._commands[key].publish(self._float64(data=float(value)))
        return sent

    def send_torque(self, value: float) -> float:
        """Publish ``~/torque_cmd`` (an rclpy message); the wall time (s, Unix) it was sent."""
        return self.send("torque_cmd", value)

    def command_subscribers(self) -> int:
        """Matched subscriptions of the ``~/torque_cmd`` publisher."""
        return int(self._torque.get_subscription_count())

    def graph(self) -> dict[str, Any]:
        """Nodes (``/ns/name``) and their published topics ``{name: type}``, from rclpy's graph."""
        nodes: dict[str, dict[str, str]] = {}
        for name, namespace in self.node.get_node_names_and_namespaces():
            topics = self.node.get_publisher_names_and_types_by_node(name, namespace)
            nodes[f"{namespace.rstrip('/')}/{name}"] = {t: types[0] for t, types in topics}
        return nodes

    def call(self, future: Any, timeout: float = 60.0) -> Any:
        """Wait (while the executor thread spins) for a service future's result."""
        end = time.monotonic() + timeout
        while not future.done() and time.monotonic() < end:
            time.sleep(0.01)
        assert future.done(), "service call timed out"
        return future.result()

    def parameters(self, node: str = f"/{m.NODE_NAME}") -> Any:
        """An rclpy parameter client of ``node`` (list, get, describe, set)."""
        from rclpy.parameter_client import AsyncParameterClient

        client = AsyncParameterClient(self.node, node)
        assert client.wait_for_services(timeout_sec=60.0), f"no parameter services of {node}"
        return client


def make_client(
    kind: str, domain: int, topics: Sequence[str] = RECORDED, depth: int | None = None
) -> DdsClient | RclpyClient:
    """A client node of ``kind`` (``rclpy`` or ``dds``) recording ``topics`` (keys of :data:`RECORDED`),
    its readers keeping at least ``depth`` messages (default: each topic's own history)."""
    if kind == "rclpy":
        return RclpyClient(domain, topics=topics, depth=depth)
    return DdsClient(domain, topics=topics, depth=depth)


#: Whether the real-rclpy tests can run here (the ROS 2 Jazzy wheels installed).
HAVE_RCLPY = rclpy_available()


#: Deadline of each wait of :func:`change_live`, wall s: reached only by a rig or middleware that hangs.
LIVE_DEADLINE = 120.0


def change_live(
    folder: Path,
    change: Sequence[Any],
    topics: Sequence[str],
    healthy: float,
    done: Callable[[Any], bool],
    also: Callable[[Any], Any] | None = None,
) -> dict[str, Any]:
    """A steady rclpy rig recording to ``folder``/rig.mcap, changed live after ``healthy``
    simulated s by one atomic ``set_parameters`` call of the rclpy ``Parameter`` list ``change``
    from a separate real rclpy node recording ``topics``; ``also(client, parameter_client)`` runs
    right after (its result is ``"also"``). The rig stops once the change's event arrived and
    ``done(received)`` holds.

    Returns: ``answers`` (the set call's), ``also``, ``received``, ``status`` (the rig's exit
    status), ``log`` (its text) and ``recording`` (the path)."""
    log, recording = folder / "rig.log", folder / "rig.mcap"
    proc = start_rig(unique_domain(), ["--set", "initial.state=steady", "--duration", "40", "--record", str(recording)],
                     log, backend="rclpy")
    client = RclpyClient(unique_domain(), topics=topics)

    def wait(condition: Callable[[Received], bool]) -> None:
        assert client.wait_for(condition, LIVE_DEADLINE, proc), log.read_text(errors="replace")

    try:
        wait(lambda r: len(r.signals) >= 5)
        params = client.parameters()
        wait(lambda r: r.sim_time() >= healthy)
        answers = client.call(params.set_parameters_atomically(list(change)))
        extra = also(client, params) if also is not None else None
        wait(lambda r: len(r.events) >= 1)
        wait(done)
        status = stop_rig(proc)
        with client.lock:
            received = client.received
        return {"answers": answers, "also": extra, "received": received, "status": status,
                "log": log.read_text(errors="replace"), "recording": recording}
    finally:
        client.close()
        if proc.poll() is None:
            stop_rig(proc, 2.0)
