"""``~/speed_cmd`` and ``~/load_cmd`` across processes: a rig process on each middleware side
driven by a client node in another process (real rclpy on Fast DDS, or the project's dds side).

Each command is sent once the previous one has taken effect, and each effect is found where the
rig applied it: at the first sample (by its simulated time) that shows it. The windows the tests
judge are simulated time from there, so a slow or loaded host changes how long the test takes,
not what it sees.

Every process runs with ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and this test run's
``ROS_DOMAIN_ID`` (``conftest.py``).
"""

from __future__ import annotations

import importlib.util
import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest
from rig_helpers import HAVE_RCLPY, Received, make_client, start_rig, stop_rig, unique_domain

from gear_rig_sim.messages import interface as m
from gear_rig_sim.model.channels import INDEX

pytestmark = pytest.mark.integration

HAVE_CYCLONEDDS = importlib.util.find_spec("cyclonedds") is not None
PAIRINGS = [
    pytest.param(pair, id=f"rig-{pair[0]}-client-{pair[1]}", marks=[
        pytest.mark.skipif(not HAVE_RCLPY, reason="the ROS 2 Jazzy wheels are not installed"),
        pytest.mark.skipif("dds" in pair and not HAVE_CYCLONEDDS,
                           reason="the dds side needs the cyclonedds package, which is not installed"),
    ])
    for pair in (("rclpy", "rclpy"), ("dds", "rclpy"), ("rclpy", "dds"))
]
#: Deadline of each wait, wall s: generous, reached only by a rig or middleware that hangs.
DEADLINE = 120.0
#: Simulated seconds the tests leave the drive to settle after each change before they judge it.
SETTLE = 0.6
#: Simulated seconds the drive runs after settling, before the next command.
HOLD = 0.6
RATIO = 0.0188 / 0.0282


def _signals(received: Received) -> np.ndarray:
    return np.concatenate([block for _, block in received.signals], axis=1)


def _first(received: Received, channel: str, where: Callable[[np.ndarray], np.ndarray]) -> float | None:
    """The simulated time of the first sample received whose ``channel`` satisfies ``where``."""
    for _, block in received.signals:
        hits = np.flatnonzero(where(block[INDEX[channel]]))
        if hits.size:
            return float(block[INDEX["t"], hits[0]])
    return None


@pytest.fixture(scope="module", params=PAIRINGS)
def driven(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """The script: 200 rad/s (speed mode), sent until it takes effect; once settled a refused
    NaN speed and a refused -3 N m brake, until counted; a 20 N m brake (the controller holds the
    speed against it); 30 N m (back to torque mode). ``applied``: the simulated time each effect
    began; ``sent``: the newest simulated time the client had received when it sent each."""
    rig_side, client_side = request.param
    domain = unique_domain()
    log = tmp_path_factory.mktemp("drive") / "rig.log"
    proc = start_rig(domain, ["--set", "initial.state=steady", "--duration", "60"], log, backend=rig_side)
    client = make_client(client_side, domain, depth=1000)

    def text() -> str:
        return log.read_text(errors="replace")

    def until(predicate: Callable[[Received], bool], timeout: float = DEADLINE) -> bool:
        return client.wait_for(predicate, timeout, proc)

    def now() -> float:
        with client.lock:
            return float(client.received.sim_time())

    def effect(channel: str, where: Callable[[np.ndarray], np.ndarray], after: float) -> float:
        assert until(lambda r: (_first(r, channel, where) or -math.inf) > after), text()
        with client.lock:
            found = _first(client.received, channel, where)
        assert found is not None
        return found

    try:
        assert until(lambda r: len(r.signals) >= 5), text()
        client.wait_for_command_subscriber()
        sent: dict[str, float] = {}
        applied: dict[str, float] = {}
        # speed mode: the drive torque leaves the 45 N m it had; sent again until it does (the
        # rig's reader matches a moment after the client's writer; a set-point repeated is the same)
        end = time.monotonic() + DEADLINE
        sent["speed"] = now()
        while True:
            client.send("speed_cmd", 200.0)
            if until(lambda r: _first(r, "drive_torque", lambda v: v != 45.0) is not None, 3.0):
                break
            assert proc.poll() is None and time.monotonic() < end, text()
        applied["speed"] = effect("drive_torque", lambda v: v != 45.0, -math.inf)
        assert until(lambda r: r.sim_time() >= applied["speed"] + SETTLE + HOLD), text()
        sent["refused"] = now()
        client.send("speed_cmd", math.nan)
        client.send("load_cmd", -3.0)
        assert until(lambda r: any(int(d["dropped_commands"]) >= 2 for _, d in r.diagnostics)), text()
        sent["brake"] = now()
        client.send("load_cmd", 20.0)
        applied["brake"] = effect("brake_torque", lambda v: v == 20.0, sent["brake"])
        assert until(lambda r: r.sim_time() >= applied["brake"] + SETTLE + HOLD), text()
        sent["torque"] = now()
        client.send("torque_cmd", 30.0)
        applied["torque"] = effect("drive_torque", lambda v: v == 30.0, sent["torque"])
        assert until(lambda r: r.sim_time() >= applied["torque"] + SETTLE + HOLD), text()
        status = stop_rig(proc)
        client.wait_for(lambda r: False, 0.5)
        with client.lock:
            received = client.received
        return {"received": received, "sent": sent, "applied": applied, "status": status, "log": text()}
    finally:
        client.close()
        if proc.poll() is None:
            stop_rig(proc, 2.0)


def _between(driven: dict[str, Any], start: float, end: float, channel: str) -> np.ndarray:
    """The samples of ``channel`` with ``start <= t < end`` (simulated s)."""
    data = _signals(driven["received"])
    t = data[INDEX["t"]]
    values = data[INDEX[channel]][(t >= start) & (t < end)]
    assert values.size, f"no samples in [{start}, {end})"
    return values


def test_each_command_took_effect_after_it_was_sent_in_order(driven: dict[str, Any]) -> None:
    sent, applied = driven["sent"], driven["applied"]
    assert sent["speed"] < applied["speed"] < sent["refused"] <= sent["brake"] < applied["brake"]
    assert applied["brake"] < sent["torque"] < applied["torque"]


def test_speed_command_switches_to_speed_mode_and_holds_it_against_the_brake(driven: dict[str, Any]) -> None:
    applied = driven["applied"]
    speed = _between(driven, applied["speed"] + SETTLE, applied["brake"], "dtheta1")
    assert speed.mean() == pytest.approx(200.0, rel=2e-3)
    assert np.all(_between(driven, applied["speed"], applied["brake"], "brake_torque") == 0.0)
    braked = _between(driven, applied["brake"] + SETTLE, applied["torque"], "dtheta1")
    assert braked.mean() == pytest.approx(200.0, rel=2e-3)
    torque = _between(driven, applied["brake"] + SETTLE, applied["torque"], "drive_torque")
    assert torque.mean() == pytest.approx(0.1 * 200.0 + RATIO * (0.1 * 200.0 * RATIO + 20.0), rel=5e-3)
    states = [js for _, js in driven["received"].joint_states
              if applied["brake"] <= m.time_to_seconds(js.header.stamp) < applied["torque"]]
    assert states and all(js.effort[1] == pytest.approx(20.0) for js in states)  # the brake is the gear's effort


def test_torque_command_switches_back_and_bad_commands_are_refused(driven: dict[str, Any]) -> None:
    received, applied, log = driven["received"], driven["applied"], driven["log"]
    torque = _between(driven, applied["torque"], math.inf, "drive_torque")
    assert np.all(torque == 30.0) and torque.size >= (SETTLE + HOLD) * 50_000
    assert np.all(_between(driven, applied["torque"], math.inf, "brake_torque") == 20.0)  # the brake stays
    assert "drive switched from torque to speed mode by ~/speed_cmd: set-point 200 rad/s" in log
    assert "drive switched from speed to torque mode by ~/torque_cmd: drive torque 30 N m" in log
    assert "speed command nan rad/s" in log and "load command -3.0 N m" in log
    dropped = [int(d["dropped_commands"]) for _, d in received.diagnostics]
    assert dropped[-1] == 2 and dropped == sorted(dropped)  # the two, counted once each
    assert driven["status"] == 0
