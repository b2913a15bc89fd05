"""The managed node (``--lifecycle``), driven from a separate real rclpy client through the
``lifecycle_msgs`` services: data flow only while active (judged from the DDS source timestamps,
the rig's own publication times, against the times the client asked for each transition), the
model's state kept across a deactivation, the recording finalized on cleanup and a fresh one on
the next configure, a failed transition leaving the state as it was, shutdown and SIGTERM
ending the process with exit status 0."""

from __future__ import annotations

import threading
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from mcap.reader import make_reader
from rig_helpers import HAVE_RCLPY, SpunNode, remote, start_rig, stop_rig, unique_domain, wait_until

from gear_rig_sim.messages.interface import TYPESTORE
from gear_rig_sim.recording.dataset import load

pytestmark = [
    pytest.mark.integration,
    pytest.mark.skipif(not HAVE_RCLPY, reason="needs rclpy (the ROS 2 Jazzy wheels) for the client node"),
]


class LifecycleClient(SpunNode):
    """An rclpy node with the rig's ``change_state``/``get_state`` clients and a ``~/signals`` and
    ``/clock`` subscription noting each message's DDS source timestamp (Unix s)."""

    def __init__(self, domain: int) -> None:
        from lifecycle_msgs.srv import ChangeState, GetState

        from gear_rig_sim.ros.transport.rclpy_backend import message_class, ros_qos

        super().__init__(domain, "lifecycle_client")
        self.lock = threading.Lock()
        self.blocks: list[tuple[float, np.ndarray]] = []  #: (published, samples: rows t, ...)
        self.clock: list[float] = []  #: publication times of /clock
        for key in ("signals", "clock"):
            spec = remote(key)

            def receive(data: bytes, info: dict[str, int], key: str = key, msgtype: str = spec.msgtype) -> None:
                if not data:
                    return
                published = info["source_timestamp"] * 1e-9
                with self.lock:
                    if key == "clock":
                        self.clock.append(published)
                    else:
                        msg = TYPESTORE.deserialize_cdr(data, msgtype)
                        rows, cols = (d.size for d in msg.layout.dim)
                        self.blocks.append((published, np.asarray(msg.data).reshape(rows, cols)))

            self.node.create_subscription(message_class(spec.msgtype), spec.name, receive, ros_qos(spec.qos), raw=True)
        self._change = self.node.create_client(ChangeState, "/gear_rig/change_state")
        self._get = self.node.create_client(GetState, "/gear_rig/get_state")
        self.start()
        assert self._change.wait_for_service(timeout_sec=60.0), "no /gear_rig/change_state service"

    def _call(self, client: Any, request: Any) -> Any:
        future = client.call_async(request)
        assert wait_until(future.done, 120.0), "service call timed out"
        return future.result()

    def state(self) -> str:
        """The node's lifecycle state label (``unconfigured``, ``inactive``, ``active``, ...)."""
        from lifecycle_msgs.srv import GetState

        return str(self._call(self._get, GetState.Request()).current_state.label)

    def change(self, transition: str) -> tuple[bool, float, float]:
        """Ask for a transition by label; (success, Unix time asked, Unix time answered)."""
        from lifecycle_msgs.msg import Transition
        from lifecycle_msgs.srv import ChangeState

        ids = {
            "configure": Transition.TRANSITION_CONFIGURE, "activate": Transition.TRANSITION_ACTIVATE,
            "deactivate": Transition.TRANSITION_DEACTIVATE, "cleanup": Transition.TRANSITION_CLEANUP,
            "shutdown_active": Transition.TRANSITION_ACTIVE_SHUTDOWN,
        }
        asked = time.time()
        response = self._call(self._change, ChangeState.Request(transition=Transition(id=ids[transition])))
        return bool(response.success), asked, time.time()

    def published(self) -> list[float]:
        """The publication times of every ``~/signals`` and ``/clock`` message so far."""
        with self.lock:
            return [t for t, _ in self.blocks] + list(self.clock)

    def samples(self) -> np.ndarray:
        """Every ``~/signals`` sample so far, in order (rows: channels, first ``t``)."""
        with self.lock:
            return np.concatenate([block for _, block in self.blocks], axis=1)

    def sim_time(self) -> float:
        with self.lock:
            return float(self.blocks[-1][1][0, -1]) if self.blocks else -1.0


@pytest.fixture
def managed(tmp_path: Path) -> Iterator[tuple[Any, LifecycleClient, Path]]:
    """A ``--lifecycle --record run.mcap`` rig and a lifecycle client on their own domain."""
    domain = unique_domain()
    log = tmp_path / "rig.log"
    proc = start_rig(domain, ["--lifecycle", "--record", str(tmp_path / "run.mcap")], log, backend="rclpy")
    client = LifecycleClient(domain)
    try:
        yield proc, client, log
    finally:
        client.close()
        stop_rig(proc)


def _outside(times: list[float], start: float, end: float) -> bool:
    return not any(start < t < end for t in times)


def test_transitions_from_a_client_and_data_only_while_active(
    managed: tuple[Any, LifecycleClient, Path], tmp_path: Path
) -> None:
    proc, client, log = managed
    assert client.state() == "unconfigured"
    configured = client.change("configure")
    assert configured[0] and client.state() == "inactive", log.read_text()
    time.sleep(0.5)  # a chance for data that should not flow
    first = client.change("activate")
    assert first[0] and client.state() == "active"
    assert wait_until(lambda: client.sim_time() >= 0.2, 60.0), log.read_text()
    paused = client.change("deactivate")
    assert paused[0] and client.state() == "inactive"
    time.sleep(1.0)
    second = client.change("activate")
    assert second[0]
    resumed_from = client.sim_time()
    assert wait_until(lambda: client.sim_time() >= resumed_from + 0.2, 60.0), log.read_text()
    assert client.change("deactivate")[0] and client.change("cleanup")[0]
    assert client.state() == "unconfigured"

    # data flowed only while active: nothing published before the first activation was asked
    # for, nor between the deactivation's answer and the second activation's request
    published = client.published()
    assert published and min(published) > first[1]
    assert _outside(published, paused[2], second[1])
    # the state was kept: one unbroken series of samples across the pause (no gap, no repeat)
    samples = client.samples()
    period = 1.0 / 50_000
    assert np.allclose(np.diff(samples[0]), period, rtol=0, atol=1e-9)
    # the cleanup finalized a recording of exactly what was published
    assert wait_until(lambda: client.samples().shape[1] == load(tmp_path / "run.mcap").samples["t"].size, 30.0)
    recording = load(tmp_path / "run.mcap")
    assert recording.complete
    assert np.array_equal(recording.samples["t"], client.samples()[0])

    # configured again: a fresh model, recorded to run-2.mcap; shutdown from active ends the process
    before = client.samples().shape[1]
    assert client.change("configure")[0] and client.change("activate")[0]
    assert wait_until(lambda: client.samples().shape[1] > before + 1000, 60.0)
    assert client.change("shutdown_active")[0]
    assert proc.wait(60.0) == 0, log.read_text()
    assert client.samples()[0, before] == 0.0  # the new model's first sample
    assert load(tmp_path / "run-2.mcap").complete
    text = log.read_text()
    assert "unconfigured; configure and activate it through /gear_rig/change_state" in text
    assert "recording to " + str(tmp_path / "run-2.mcap") in text
    assert "Traceback" not in text


def test_a_failed_configure_leaves_it_unconfigured_and_sigterm_ends_it(tmp_path: Path) -> None:
    domain = unique_domain()
    log = tmp_path / "rig.log"
    folder = tmp_path / "out"
    folder.mkdir()
    proc = start_rig(domain, ["--lifecycle", "--record", str(folder / "run.mcap")], log, backend="rclpy")
    client = LifecycleClient(domain)
    try:
        folder.rmdir()  # the recording cannot be opened now
        ok, _, _ = client.change("configure")
        assert not ok and client.state() == "unconfigured"
        assert wait_until(lambda: "[gear_rig]: configure failed: " in log.read_text(), 30.0), log.read_text()
        folder.mkdir()
        assert client.change("configure")[0] and client.state() == "inactive"
    finally:
        client.close()
        code = stop_rig(proc)  # SIGTERM while inactive
    assert code == 0, log.read_text()
    # finalized (a summary with its statistics), with no data: the rig never was active
    with (folder / "run.mcap").open("rb") as f:
        summary = make_reader(f).get_summary()
    assert summary is not None and summary.statistics is not None
    topics = {channel.id: channel.topic for channel in summary.channels.values()}
    counts = {topics[i]: n for i, n in summary.statistics.channel_message_counts.items()}
    assert counts.get("/gear_rig/signals", 0) == 0 and counts.get("/clock", 0) == 0
    assert "/gear_rig/signals" in topics.values()
