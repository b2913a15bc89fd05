"""Helpers of the rig tests and the benchmark: loopback-only DDS, rig processes, a recording client.

Every process started here gets :func:`loopback_env`: Cyclone DDS on 127.0.0.1 only, no
multicast, a domain id and a discovery tag unique to the calling process.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import threading
import time
import uuid
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gear_rig_sim import messages as m
from gear_rig_sim.messages import TOPICS, TopicSpec
from gear_rig_sim.transport.dds import DdsTransport
from gear_rig_sim.transport.loopback import loopback_config, loopback_env

ROOT = Path(__file__).resolve().parents[1]


def unique_domain() -> tuple[int, str]:
    """A ROS domain id and discovery tag for this process (concurrent runs stay apart)."""
    return 100 + os.getpid() % 100, f"gear_rig_test_{os.getpid()}_{uuid.uuid4().hex[:8]}"


def rig_env(domain: int, tag: str) -> dict[str, str]:
    """The environment of a rig process: loopback only, the package importable."""
    env = loopback_env(domain, tag)
    env["PYTHONPATH"] = os.pathsep.join(p for p in (str(ROOT), env.get("PYTHONPATH", "")) if p)
    return env


def start_rig(domain: int, tag: str, args: Sequence[str], log: Path) -> subprocess.Popen[bytes]:
    """``python -m gear_rig_sim.node --backend dds ARGS`` in its own process group."""
    handle = log.open("wb")
    return subprocess.Popen(
        [sys.executable, "-m", "gear_rig_sim.node", "--backend", "dds", *args],
        cwd=ROOT, env=rig_env(domain, tag), stdout=handle, stderr=subprocess.STDOUT,
        start_new_session=True,
    )


def stop_rig(proc: subprocess.Popen[bytes], timeout: float = 15.0) -> int:
    """SIGTERM, then SIGKILL if it does not exit in ``timeout`` s; the exit status."""
    if proc.poll() is None:
        proc.send_signal(signal.SIGTERM)
        try:
            proc.wait(timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(5.0)
    return int(proc.returncode)


def _remote(key: str) -> TopicSpec:
    """The rig's topic as seen from another node (its name made absolute)."""
    spec = TOPICS[key]
    name = spec.name.replace("~", f"/{m.NODE_NAME}", 1) if spec.name.startswith("~") else spec.name
    return TopicSpec(name, spec.msgtype, spec.qos, spec.rate, spec.doc, spec.incoming)


@dataclass
class Received:
    """What the client got: (client wall time, message) per topic."""

    signals: list[tuple[float, np.ndarray]] = field(default_factory=list)
    clock: list[tuple[float, float]] = field(default_factory=list)
    joint_states: list[tuple[float, Any]] = field(default_factory=list)
    diagnostics: list[tuple[float, dict[str, str]]] = field(default_factory=list)


class Client:
    """A separate ROS node on the dds side that records the rig's topics and sends commands.

    Its callbacks run on a background thread; ``lock`` guards :attr:`received`.
    """

    def __init__(self, domain: int, tag: str) -> None:
        self.transport = DdsTransport("gear_rig_test_client", ros_domain_id=domain, config=loopback_config(tag))
        self.received = Received()
        self.lock = threading.Lock()
        t = self.transport
        t.create_subscription(_remote("signals"), self._on_signals)
        t.create_subscription(_remote("clock"), self._on_clock)
        t.create_subscription(_remote("joint_states"), self._on_joint_states)
        t.create_subscription(_remote("diagnostics"), self._on_diagnostics)
        self._torque = t.create_publisher(_remote("torque_cmd"))
        self._thread = threading.Thread(target=t.spin, name="client-spin", daemon=True)
        self._thread.start()

    def _on_signals(self, msg: Any) -> None:
        now = time.time()
        _, block = m.signals_block(msg)
        with self.lock:
            self.received.signals.append((now, block.copy()))

    def _on_clock(self, msg: Any) -> None:
        now = time.time()
        with self.lock:
            self.received.clock.append((now, m.time_to_seconds(msg.clock)))

    def _on_joint_states(self, msg: Any) -> None:
        with self.lock:
            self.received.joint_states.append((time.time(), msg))

    def _on_diagnostics(self, msg: Any) -> None:
        with self.lock:
            self.received.diagnostics.append((time.time(), m.diagnostic_values(msg)))

    def send_torque(self, value: float) -> float:
        """Publish ``~/torque_cmd``; the wall time (s, Unix) it was sent."""
        sent = time.time()
        self._torque.publish(m.float64_msg(value))
        return sent

    def wait_for(self, predicate: Any, timeout: float) -> bool:
        """Poll ``predicate(received)`` under the lock until true or ``timeout`` s."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            with self.lock:
                if predicate(self.received):
                    return True
            time.sleep(0.02)
        return False

    def close(self) -> None:
        """Stop the spin thread and leave the domain."""
        self.transport.request_stop()
        self._thread.join(5.0)
        self.transport.shutdown()
