"""The rig: pacing, commands, publishing and stopping.

First in-process against a fake transport with a hand-driven clock (exact sample counts),
then across real processes on this host (``integration``): a rig process (the real simulator)
on either side of the middleware seam, and this test process as a separate ROS node (a real
rclpy node, or the project's dds side) that watches it and sends commands.

The cross-process tests judge simulated time (sample times, stamps, /clock values), order and
counts, and the rig's reported figures against the rig's own publication times (the DDS source
timestamps the client receives); they wait on conditions with generous deadlines. Nothing in
them depends on how fast or how loaded the host is: a slow host makes a slow rig, whose figures
must still agree with what its clients see.
"""

from __future__ import annotations

import importlib.util
import logging
import math
import time
from collections.abc import Callable
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from gear_rig_sim.cli.run import build_node_parser as build_parser
from gear_rig_sim.errors import GearRigError, SimulationError
from gear_rig_sim.messages import interface as m
from gear_rig_sim.messages.interface import TopicSpec
from gear_rig_sim.model.channels import INDEX
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.ros.diagnostics import DIAGNOSTICS_PERIOD
from gear_rig_sim.ros.pacing import MAX_CATCHUP_TICKS
from gear_rig_sim.ros.params_file import load_params
from gear_rig_sim.ros.rig import Rig

RATE = 50_000.0
STEADY_20 = 20.0 / (0.1 + 0.1 * (0.0188 / 0.0282) ** 2)  # 138.46 rad/s


class FakeTimer:
    def __init__(self) -> None:
        self.cancelled = False

    def cancel(self) -> None:
        self.cancelled = True


class FakePublisher:
    def __init__(self, log: list[tuple[str, Any]], name: str, msgtype: str) -> None:
        self.log, self.name, self.msgtype = log, name, msgtype

    def publish(self, msg: Any) -> None:
        self.log.append((self.name, msg))

    def publish_cdr(self, data: bytes) -> None:
        self.publish(m.TYPESTORE.deserialize_cdr(data, self.msgtype))


class FakeTransport:
    """A transport whose clock the test sets; records what is published."""

    name = "fake"
    node_path = "/gear_rig"

    def __init__(self) -> None:
        self.time = 100.0
        self.published: list[tuple[str, Any]] = []
        self.subscriptions: dict[str, Callable[[Any], None]] = {}
        self.timers: list[tuple[float, Callable[[], None]]] = []
        self.stop_requested = False
        self.shut = 0
        self.handler: Any = None
        self.logger = logging.getLogger("fake_rig")

    def create_publisher(self, topic: TopicSpec) -> FakePublisher:
        return FakePublisher(self.published, topic.name, topic.msgtype)

    def create_subscription(self, topic: TopicSpec, callback: Callable[[Any], None]) -> None:
        self.subscriptions[topic.name] = callback

    def create_timer(self, period: float, callback: Callable[[], None]) -> FakeTimer:
        self.timers.append((period, callback))
        return FakeTimer()

    def now(self) -> float:
        return self.time

    def spin(self) -> None:
        pass

    def request_stop(self) -> None:
        self.stop_requested = True

    def shutdown(self) -> None:
        self.shut += 1

    def parameters(self, defaults: Parameters) -> Parameters:
        return defaults

    def on_parameter_change(self, handler: Any) -> None:
        self.handler = handler

    def of(self, name: str) -> list[Any]:
        return [msg for topic, msg in self.published if topic == name]


class RecordingSink:
    def __init__(self) -> None:
        self.blocks: list[np.ndarray] = []
        self.torques: list[float] = []
        self.closed = 0

    def write(self, block: Any) -> None:
        self.blocks.append(block.data.copy())
        self.torques.append(float(block.data[INDEX["drive_torque"], 0]))  # the torque leading to the block

    def close(self) -> None:
        self.closed += 1


def _rig(**overrides: Any) -> tuple[Rig, FakeTransport, RecordingSink]:
    params = load_params(overrides={"initial.state": "steady", **overrides})
    transport = FakeTransport()
    sink = RecordingSink()
    rig = Rig(params, transport, [sink])
    rig.start()  # what run() does before spinning
    return rig, transport, sink


def _times(transport: FakeTransport) -> np.ndarray:
    return np.concatenate([m.signals_block(msg)[1][0] for msg in transport.of("~/signals")])


def test_each_tick_emits_the_samples_the_wall_clock_made_due() -> None:
    rig, transport, sink = _rig()
    walls = [0.0101, 0.0203, 0.0299, 0.0400, 0.05555]
    for wall in walls:
        transport.time = 100.0 + wall
        rig.tick()
    counts = [m.signals_block(msg)[1].shape[1] for msg in transport.of("~/signals")]
    expected = np.diff([0, *[math.floor(w * RATE + 1e-9) for w in walls]])
    assert counts == list(expected)
    t = _times(transport)
    np.testing.assert_allclose(np.diff(t), 1.0 / RATE, rtol=1e-9)
    assert t[0] == 0.0 and len(t) == math.floor(walls[-1] * RATE + 1e-9)
    clocks = [m.time_to_seconds(c.clock) for c in transport.of("/clock")]
    assert clocks == pytest.approx([m.signals_block(s)[1][0, -1] for s in transport.of("~/signals")], abs=1e-9)
    assert len(sink.blocks) == len(walls) and sink.torques[0] == 45.0


def test_the_warm_up_before_the_clock_leaves_the_model_and_the_topics_untouched() -> None:
    """Rig.__init__ makes a tick's samples on a copy of its simulator (the first calls of the
    sensor chain and serializers, before the clock starts): nothing is published before the first
    tick, and the first block is a fresh simulator's, bit for bit, noise and crack included."""
    rig, transport, sink = _rig(**{"fault.type": "crack", "fault.severity": 0.5, "sensor.noise_density": 0.05})
    assert transport.published == []
    transport.time += 0.0101
    rig.tick()
    expected = Simulator(rig.params).advance(sink.blocks[0].shape[1]).data
    np.testing.assert_array_equal(sink.blocks[0], expected)


def test_real_time_factor_scales_simulated_time() -> None:
    rig, transport, _ = _rig(**{"rig.real_time_factor": 0.5})
    transport.time += 0.1
    rig.tick()
    assert len(_times(transport)) == round(0.05 * RATE)


def test_catching_up_is_capped_and_reported_as_lag() -> None:
    rig, transport, _ = _rig()
    transport.time += 1.0
    rig.tick()
    cap = MAX_CATCHUP_TICKS * round(RATE / 100.0)
    assert len(_times(transport)) == cap
    assert rig.stats.lag == pytest.approx(1.0 - cap / RATE)
    values = rig.diagnostic_values()
    assert values["lag"] == pytest.approx(rig.stats.lag)
    rig.publish_diagnostics()
    status = transport.of("/diagnostics")[-1].status[0]
    assert status.level == m.WARN and "behind" in status.message


def test_diagnostics_say_the_kernels_cpu_share_apart_from_its_wall_share() -> None:
    rig, transport, _ = _rig()
    rig.diagnostic_values()  # a window from here
    transport.time += 0.1
    rig.tick()
    values = rig.diagnostic_values()
    assert 0.0 < values["kernel_cpu_share"] <= values["cpu_share"]
    assert values["kernel_cpu_share"] <= values["kernel_share"] * 1.05  # CPU never beyond the wall time spent


def test_per_quantity_topics_follow_the_publish_rate_grid() -> None:
    rig, transport, _ = _rig(**{"rig.publish_rate": 1000.0})
    transport.time += 0.0105
    rig.tick()
    stamps = [m.time_to_seconds(js.header.stamp) for js in transport.of("~/joint_states")]
    assert stamps == pytest.approx([k * 1e-3 for k in range(11)], abs=1e-9)
    for name in ("~/pressure_angle", "~/contact_ratio", "~/mesh_deformation", "~/accel"):
        assert len(transport.of(name)) == 11
    js = transport.of("~/joint_states")[0]
    assert js.effort[0] == 45.0


def test_commands_are_checked_applied_at_once_and_counted() -> None:
    rig, transport, sink = _rig()
    command = transport.subscriptions["~/torque_cmd"]
    for bad in (float("nan"), float("inf"), 250.0, -201.0):
        command(m.float64_msg(bad))
    assert rig.inbox.dropped == 4 and rig.sim.torque == 45.0
    transport.time += 0.005
    command(m.float64_msg(20.0))  # runs a tick at once, whose block already feels the command
    assert rig.sim.torque == 20.0 and rig.inbox.accepted == 1
    assert len(transport.of("~/signals")) == 1 and transport.of("~/joint_states")[-1].effort[0] == 20.0
    transport.time += 0.01
    rig.tick()
    assert transport.of("~/joint_states")[-1].effort[0] == 20.0 and sink.torques[-1] == 20.0
    values = rig.diagnostic_values()
    assert values["dropped_commands"] == 4 and values["accepted_commands"] == 1
    assert values["superseded_commands"] == 0


def test_a_command_replaced_before_a_tick_is_counted_as_superseded() -> None:
    params = load_params(overrides={"initial.state": "steady"})
    transport = FakeTransport()
    rig = Rig(params, transport)  # not started: commands wait for the first tick
    command = transport.subscriptions["~/torque_cmd"]
    for value in (10.0, float("nan"), 20.0, 30.0):
        command(m.float64_msg(value))
    assert rig.inbox.counts() == (1, 1, 2)  # 10 and 20 superseded; 30 accepted, waiting
    assert transport.handler({"load.drive_torque": 40.0}) is None  # a parameter change supersedes 30
    assert rig.inbox.counts() == (0, 1, 3)
    command(m.float64_msg(25.0))  # replaces the parameter's torque: no command superseded
    rig.start()
    transport.time += 0.01
    rig.tick()
    assert rig.sim.torque == 25.0 and rig.inbox.counts() == (1, 1, 3)
    rig.finish()
    assert (rig.stats.commands_accepted, rig.stats.commands_dropped, rig.stats.commands_superseded) == (1, 1, 3)
    assert rig.diagnostic_values()["superseded_commands"] == 3


def test_a_diverging_tick_reports_an_error_and_stops(caplog: pytest.LogCaptureFixture) -> None:
    rig, transport, sink = _rig(**{"pinion.bearing_stiffness": 5e5, "load.max_torque": 5000.0,
                                   "mesh.sign_convention": "paper"})  # eq. 5's sign: d' falls to R1 + R2
    transport.time += 0.01
    rig.tick()
    with caplog.at_level(logging.INFO, logger="fake_rig"):
        transport.time += 0.001
        transport.subscriptions["~/torque_cmd"](m.float64_msg(5000.0))  # its tick diverges
        assert rig.failure is not None and "base radii" in str(rig.failure)
        assert transport.stop_requested
        status = transport.of("/diagnostics")[-1].status[0]
        assert status.level == m.ERROR and status.message == f"simulation failed: {rig.failure}"
        published = len(transport.of("~/signals"))
        transport.time += 0.01
        rig.tick()  # nothing more is computed
        assert len(transport.of("~/signals")) == published
        rig.finish()
    errors = [r for r in caplog.records if r.levelno == logging.ERROR]
    assert len(errors) == 1 and errors[0].getMessage().startswith("simulation failed: ")
    assert sink.closed == 1 and transport.shut == 1
    assert transport.of("/diagnostics")[-1].status[0].level == m.ERROR
    assert "(simulation failed)" in caplog.records[-1].getMessage()


def test_run_raises_the_simulation_error_after_stopping() -> None:
    params = load_params(overrides={"initial.state": "steady", "pinion.bearing_stiffness": 5e5,
                                    "mesh.sign_convention": "paper",
                                    "load.max_torque": 5000.0, "load.drive_torque": 5000.0})
    transport = FakeTransport()

    def spin() -> None:
        transport.time += 0.01
        transport.timers[0][1]()  # the tick timer: the first block diverges

    transport.spin = spin  # type: ignore[method-assign]
    sink = RecordingSink()
    rig = Rig(params, transport, [sink])
    with pytest.raises(SimulationError, match="base radii"):
        rig.run()
    assert sink.closed == 1 and transport.shut == 1
    assert transport.of("/diagnostics")[-1].status[0].level == m.ERROR


def test_refused_commands_are_logged_once_a_second_with_their_count(caplog: pytest.LogCaptureFixture) -> None:
    rig, transport, _ = _rig()
    command = transport.subscriptions["~/torque_cmd"]
    with caplog.at_level(logging.WARNING, logger="fake_rig"):
        for _ in range(50):
            command(m.float64_msg(float("nan")))
            transport.time += 0.01  # 50 refusals over 0.5 s: one line now, the rest held
        assert [r.getMessage().split(":")[0] for r in caplog.records] == ["command refused"]
        transport.time += 0.6
        rig.publish_diagnostics()  # the diagnostics timer flushes what was held
        assert caplog.records[-1].getMessage().startswith("49 commands refused (the last shown): torque command nan")
        rig.publish_diagnostics()
        assert len(caplog.records) == 2
    assert rig.inbox.dropped == 50


def test_mode_switches_are_logged_once_a_second_with_their_count(caplog: pytest.LogCaptureFixture) -> None:
    """A flood of alternating torque and speed commands (issue 32: 6,916 INFO lines in 2 s)."""
    rig, transport, _ = _rig()
    torque, speed = transport.subscriptions["~/torque_cmd"], transport.subscriptions["~/speed_cmd"]
    with caplog.at_level(logging.INFO, logger="fake_rig"):
        caplog.clear()
        for i in range(100):
            (speed if i % 2 == 0 else torque)(m.float64_msg(200.0 if i % 2 == 0 else 30.0))
            transport.time += 0.005  # each command ticks at once: 100 switches over 0.5 s
        switches = [r.getMessage() for r in caplog.records if "switch" in r.getMessage()]
        assert switches == ["drive switched from torque to speed mode by ~/speed_cmd: set-point 200 rad/s"]
        transport.time += 0.6
        rig.publish_diagnostics()
        switches = [r.getMessage() for r in caplog.records if "switch" in r.getMessage()]
        assert switches[1:] == [
            "99 drive mode switches (the last shown): drive switched from speed to torque mode by ~/torque_cmd: "
            "drive torque 30 N m"
        ]
    assert rig.inbox.accepted == 100


def test_status_line_names_the_state(caplog: pytest.LogCaptureFixture) -> None:
    rig, transport, _ = _rig()
    transport.time += 0.02
    rig.tick()
    with caplog.at_level(logging.INFO, logger="fake_rig"):
        rig.publish_diagnostics()  # 20 ms after the start: no status line yet
        assert not [r for r in caplog.records if "real-time factor" in r.getMessage()]
        transport.time += DIAGNOSTICS_PERIOD
        rig.tick()
        rig.publish_diagnostics()
    line = caplog.records[-1].getMessage()
    for part in ("t = ", "real-time factor", "lag", "pressure angle", "rad (", "contact ratio", "pinion speed"):
        assert part in line, line
    speed = float(line.split("pinion speed ")[1].split(" ")[0])
    assert speed == pytest.approx(45.0 / 20.0 * STEADY_20, rel=0.02)


def test_parameter_changes_only_for_live_parameters() -> None:
    rig, transport, _ = _rig()
    assert "cannot change" in transport.handler({"pinion.mass": 1.0})
    assert transport.handler({"load.drive_torque": 30.0, "rig.real_time_factor": 2.0}) is None
    transport.time += 0.01
    rig.tick()
    assert rig.sim.torque == 30.0 and rig.pacer.real_time_factor == 2.0


def test_duration_gives_exactly_that_many_samples_and_finish_closes_once() -> None:
    rig, transport, sink = _rig()
    rig.pacer.limit = rig.sim.sample_index + 700
    for _ in range(5):
        transport.time += 0.01
        rig.tick()
    assert len(_times(transport)) == 700 and transport.stop_requested
    rig.finish()
    rig.finish()
    assert sink.closed == 1 and transport.shut == 1
    assert transport.of("/diagnostics")


class FailingSink(RecordingSink):
    """A sink whose file cannot be finished (a disk full at the end)."""

    def close(self) -> None:
        super().close()
        raise GearRigError("run.rrd: writing the recording failed (No space left on device)")


def test_a_sink_that_cannot_finish_its_file_fails_the_run_after_the_others_closed() -> None:
    params = load_params(overrides={"initial.state": "steady"})
    transport = FakeTransport()
    transport.spin = lambda: None  # type: ignore[method-assign]  # stopped at once
    failing, other = FailingSink(), RecordingSink()
    rig = Rig(params, transport, [failing, other])
    with pytest.raises(GearRigError, match="No space left on device"):
        rig.run()
    assert failing.closed == 1 and other.closed == 1 and transport.shut == 1


def test_parser_has_the_run_options() -> None:
    args = build_parser().parse_args(["--backend", "dds", "--set", "a=1", "--set", "b=2", "--duration", "3"])
    assert (args.backend, args.overrides, args.duration) == ("dds", ["a=1", "b=2"], 3.0)


def test_launch_file_compiles_and_declares_its_arguments() -> None:
    path = Path(__file__).resolve().parents[1] / "launch" / "gear_rig.launch.py"
    source = path.read_text(encoding="utf-8")
    compile(source, str(path), "exec")
    for argument in ("params_file", "record", "rerun", "namespace", "lifecycle"):
        assert f'DeclareLaunchArgument("{argument}"' in source
    assert 'executable="gear_rig_node"' in source
    assert '"--lifecycle"' in source and "LifecycleNode if managed" in source


# --- across processes --------------------------------------------------------------------------

from rig_helpers import HAVE_RCLPY, make_client, start_rig, stop_rig, unique_domain

HAVE_CYCLONEDDS = importlib.util.find_spec("cyclonedds") is not None
#: The cross-process tests: a rig process and a client node in this one.
integration = pytest.mark.integration


def _pairing(rig_side: str, client_side: str) -> Any:
    sides = {rig_side, client_side}
    return pytest.param((rig_side, client_side), id=f"rig-{rig_side}-client-{client_side}", marks=[
        pytest.mark.skipif("rclpy" in sides and not HAVE_RCLPY, reason="the ROS 2 Jazzy wheels are not installed"),
        pytest.mark.skipif("dds" in sides and not HAVE_CYCLONEDDS,
                           reason="the dds side needs the cyclonedds package, which is not installed"),
    ])


#: (rig side, client side): the rig on rclpy watched by a real rclpy node, the dds side
#: watched by a real rclpy node (Fast DDS, only ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST set),
#: and the rig on rclpy watched by the project's dds side.
PAIRINGS = [_pairing(*pair) for pair in (("rclpy", "rclpy"), ("dds", "rclpy"), ("rclpy", "dds"))]

#: Every topic the rig publishes, by its absolute name, with its type.
PUBLISHED = {
    ("/gear_rig/" + spec.name[2:] if spec.name.startswith("~/") else spec.name): spec.msgtype
    for spec in m.TOPICS.values() if not spec.incoming
}

#: Simulated seconds each pairing is watched, from the watch's start: a NaN command at 1.5 s, 20 N m
#: at 2.5 s (by the newest sample time the client has received), at least 2 s after 20 N m applies.
WATCH = 5.0
#: Deadline of each wait, wall s: generous, reached only by a rig or middleware that hangs.
DEADLINE = 120.0
#: The client's reader histories: deep, so that a test sees what the rig published, whatever the
#: client's own backlog on a busy host (the rig's writers keep their own, documented depths).
DEPTH = 1000
PERIOD = 1.0 / RATE
TICK = 0.01  #: s, the default rig.tick_rate of 100 Hz
PUBLISH_PERIOD = 0.01  #: s, the default rig.publish_rate of 100 Hz
#: The most simulated time one tick computes (pacing.MAX_CATCHUP_TICKS ticks' worth).
MAX_BLOCK = MAX_CATCHUP_TICKS * TICK
#: Tolerance between the rig's steady clock (its anchor taken with the Unix time) and the DDS
#: source timestamps (the Unix time), s.
EPS = 1e-3


def _counted(key: str, at_least: int) -> Callable[[Any], bool]:
    """Whether a received /diagnostics report counts ``at_least`` commands ``key`` (e.g. ``accepted_commands``)."""
    return lambda r: any(int(d.get(key, 0)) >= at_least for _, d in r.diagnostics)


def _applied(channel: str, value: float) -> Callable[[Any], bool]:
    """Whether a received ~/signals block shows ``channel`` at ``value`` (a command took effect)."""
    return lambda r: any(bool(np.any(block[INDEX[channel]] == value)) for _, block in r.signals)


def _advance_to(client: Any, sim: float, proc: Any, log: Path) -> float:
    """Wait until the client has received samples up to simulated time ``sim``; the newest it has."""
    assert client.wait_for(lambda r: r.sim_time() >= sim, DEADLINE, proc), log.read_text(errors="replace")
    with client.lock:
        return float(client.received.sim_time())


@pytest.fixture(scope="module", params=PAIRINGS)
def session(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory) -> dict[str, Any]:
    """One rig process watched for :data:`WATCH` simulated s by a client node in another process,
    with a NaN and a 20 N m command; then SIGTERM. ``events`` holds the simulated time the client
    had received when it sent each command and the SIGTERM."""
    rig_side, client_side = request.param
    domain = unique_domain()
    folder = tmp_path_factory.mktemp("rig")
    log, record = folder / "rig.log", folder / "rig.mcap"
    proc = start_rig(domain, ["--set", "initial.state=steady", "--duration", "60", "--record", str(record)], log,
                     backend=rig_side)
    client = make_client(client_side, domain, depth=DEPTH)
    try:
        started = client.wait_for(lambda r: len(r.clock) >= 5 and len(r.signals) >= 5, DEADLINE, proc)
        assert started, f"no data from the rig: {log.read_text(errors='replace')}"
        graph = client.graph_of("/gear_rig", "/gear_rig/signals")
        client.wait_for_command_subscriber()
        # the torque it has (45 N m), until the rig has counted one: from then on no command is
        # lost to the matching of the rig's reader (it matches a moment after the client's writer)
        end = time.monotonic() + DEADLINE
        while True:
            client.send_torque(45.0)
            if client.wait_for(_counted("accepted_commands", 1), 3.0, proc):
                break
            assert proc.poll() is None and time.monotonic() < end, log.read_text(errors="replace")
        start = _advance_to(client, -math.inf, proc, log)
        events: dict[str, float] = {"start": start}
        events["nan"] = _advance_to(client, start + 1.5, proc, log)
        client.send_torque(float("nan"))
        assert client.wait_for(_counted("dropped_commands", 1), DEADLINE, proc), log.read_text(errors="replace")
        events["cmd"] = _advance_to(client, start + 2.5, proc, log)
        client.send_torque(20.0)
        assert client.wait_for(_applied("drive_torque", 20.0), DEADLINE, proc), log.read_text(errors="replace")
        with client.lock:
            data = np.concatenate([block for _, block in client.received.signals], axis=1)
        applied = float(data[INDEX["t"]][np.argmax(data[INDEX["drive_torque"]] == 20.0)])
        events["term"] = _advance_to(client, max(start + WATCH, applied + 2.0), proc, log)
        status = stop_rig(proc)
        recorded = _recorded(record)
        last = m.signals_block(recorded["/gear_rig/signals"][-1])[1]
        # the block the rig published at the stop reaches the client (reliable, and the rig waits)
        client.wait_for(lambda r: r.sim_time() >= last[0, -1], 30.0)
        with client.lock:
            received = client.received
        return {
            "received": received, "events": events, "status": status, "log": log, "graph": graph,
            "pairing": request.param, "recorded": recorded, "empty": getattr(client, "empty", 0),
        }
    finally:
        client.close()
        if proc.poll() is None:
            stop_rig(proc, 2.0)


def _recorded(path: Path) -> dict[str, list[Any]]:
    from rosbags.highlevel import AnyReader

    out: dict[str, list[Any]] = {}
    with AnyReader([path], default_typestore=m.TYPESTORE) as reader:
        for connection, _, raw in reader.messages():
            out.setdefault(connection.topic, []).append(reader.deserialize(raw, connection.msgtype))
    return out


def _tail_match(received: list[Any], recorded: list[Any], key: Any) -> list[Any]:
    """The recorded messages from the first one the client received on (it joined late)."""
    first = key(received[0])
    starts = [i for i, msg in enumerate(recorded) if key(msg) == first]
    assert starts, "the client's first message is not in the recording"
    return recorded[starts[0]:]


def _assert_subsequence(received: list[Any], recorded: list[Any], max_run: int) -> None:
    """``received`` is ``recorded`` from its first element on, in order, message for message, with
    at most ``max_run`` consecutive messages missing anywhere, the end included (the per-quantity
    topics, /clock and /diagnostics are reliable keep-last 10 at the rig: a writer overwrites what
    a reader has not yet acknowledged; ``max_run`` is ten times that depth)."""
    assert received, "nothing received"
    position = recorded.index(received[0])
    lost = []
    for item in received[1:]:
        following = recorded.index(item, position + 1) if item in recorded[position + 1:] else -1
        assert following > position, "not an ordered subsequence of the recording"
        lost.append(following - position - 1)
        position = following
    lost.append(len(recorded) - 1 - position)
    assert max(lost) <= max_run, (max(lost), len(received), len(recorded))


@integration
def test_the_live_recording_holds_what_the_client_received(session: dict[str, Any]) -> None:
    """Message for message from the watch's start (by simulated time: the client had its first
    messages, the graph and a counted command by then) to the block of the stop: ~/signals
    blocks bit for bit and none missing, joint states, /diagnostics, /clock."""
    recorded, got, settled = session["recorded"], session["received"], session["events"]["start"]
    mine = [block for _, block in got.signals if block[0, 0] >= settled]
    signals = [m.signals_block(msg)[1] for msg in recorded["/gear_rig/signals"]]
    tail = _tail_match(mine, signals, lambda block: float(block[0, 0]))
    assert len(tail) == len(mine)
    for a, b in zip(mine, tail):
        np.testing.assert_array_equal(a, b)
    # one block a tick, a tick at most MAX_BLOCK of simulated time (fewer, larger ones on a slow host)
    assert len(mine) >= (mine[-1][0, -1] - mine[0][0, 0]) / MAX_BLOCK
    recorded_states = [list(js.position) + list(js.effort) for js in recorded["/gear_rig/joint_states"]]
    _assert_subsequence([list(js.position) + list(js.effort) for _, js in got.joint_states
                         if m.time_to_seconds(js.header.stamp) >= settled], recorded_states, 100)
    diagnostics = [m.diagnostic_values(msg) for msg in recorded["/diagnostics"]]
    assert all(d.get("backend") == session["pairing"][0] for d in diagnostics)  # the live rig's own, none invented
    _assert_subsequence([d for _, d in got.diagnostics if float(d["sim_time"]) >= settled], diagnostics, 100)
    clocks = [m.time_to_seconds(msg.clock) for msg in recorded["/clock"]]
    _assert_subsequence([c for _, c in got.clock if c >= settled], clocks, 100)


@integration
def test_the_client_sees_the_rig_node_with_every_topic(session: dict[str, Any]) -> None:
    graph = session["graph"]
    assert "/gear_rig" in graph, graph
    topics = graph["/gear_rig"]
    assert {name: topics.get(name) for name in PUBLISHED} == PUBLISHED


def _signals(session: dict[str, Any]) -> np.ndarray:
    return np.concatenate([block for _, block in session["received"].signals], axis=1)


@integration
def test_signals_arrive_without_gaps(session: dict[str, Any]) -> None:
    # a sample Fast DDS hands over empty (from a Cyclone writer that bursts after a stall) is a
    # block lost between the middlewares, not by the rig: said as such
    assert session["empty"] == 0, f"{session['empty']} empty samples delivered by the client's middleware"
    data = _signals(session)
    t = data[INDEX["t"]]
    assert t[-1] - t[0] >= WATCH
    steps = np.diff(t)
    np.testing.assert_allclose(steps, 1.0 / RATE, rtol=1e-6, atol=1e-12)


@integration
def test_clock_is_monotonic_and_joint_states_flow(session: dict[str, Any]) -> None:
    clock = np.array([c for _, c in session["received"].clock])
    assert np.all(np.diff(clock) > 0) and clock[-1] - clock[0] >= WATCH  # covering the watched simulated time
    # one /clock per tick (100 Hz when the host keeps up; a slow host makes fewer, larger ticks),
    # a tick at most MAX_BLOCK of simulated time: the recording holds every one
    ticks = np.diff([m.time_to_seconds(msg.clock) for msg in session["recorded"]["/clock"]])
    assert np.all(ticks > 0) and np.all(ticks <= MAX_BLOCK + 1e-9), (ticks.min(), ticks.max())
    # the joint states: on the publish_rate grid of simulated time, not one per tick
    recorded = [m.time_to_seconds(js.header.stamp) for js in session["recorded"]["/gear_rig/joint_states"]]
    np.testing.assert_allclose(np.diff(recorded), PUBLISH_PERIOD, rtol=0, atol=1e-9)
    states = session["received"].joint_states
    stamps = np.array([m.time_to_seconds(js.header.stamp) for _, js in states])
    np.testing.assert_allclose(stamps / PUBLISH_PERIOD, np.round(stamps / PUBLISH_PERIOD), rtol=0, atol=1e-6)
    assert np.all(np.diff(stamps) > 0) and stamps[-1] - stamps[0] >= WATCH
    assert list(states[-1][1].name) == ["pinion", "gear"]


def _reports(session: dict[str, Any]) -> list[dict[str, str]]:
    return [d for _, d in session["received"].diagnostics]


@integration
def test_a_nan_command_is_refused_and_the_rig_runs_on(session: dict[str, Any]) -> None:
    sent, applied_20 = session["events"]["nan"], _applied_at(session, 20.0)
    # by the simulated time of each report (its newest sample): none counted before the client
    # had seen the sample it sent the NaN after, exactly one from some report on, to the end
    dropped = [(float(d["sim_time"]) - PERIOD, int(d["dropped_commands"])) for d in _reports(session)]
    assert all(n == 0 for t, n in dropped if t < sent), dropped
    first = next(t for t, n in dropped if n == 1)
    assert first >= sent and all(n == 1 for t, n in dropped if t >= first), dropped
    data = _signals(session)
    t, torque = data[INDEX["t"]], data[INDEX["drive_torque"]]
    assert np.all(torque[(t >= sent) & (t < applied_20)] == 45.0)  # refused: the torque it had
    assert t[-1] - first >= 2.0  # the rig ran on (without gaps: test_signals_arrive_without_gaps)
    assert "refused" in session["log"].read_text(errors="replace")


def _applied_at(session: dict[str, Any], torque: float) -> float:
    """The simulated time of the first sample at drive torque ``torque``."""
    data = _signals(session)
    hits = np.flatnonzero(data[INDEX["drive_torque"]] == torque)
    assert hits.size, f"no sample at {torque} N m"
    return float(data[INDEX["t"]][hits[0]])


@integration
def test_the_speed_settles_at_the_commanded_torque(session: dict[str, Any]) -> None:
    received, sent = session["received"], session["events"]["cmd"]
    applied = _applied_at(session, 20.0)
    assert applied > sent  # applied by the rig after the client sent it, at a sample not yet computed
    data = _signals(session)
    t, torque = data[INDEX["t"]], data[INDEX["drive_torque"]]
    assert np.all(torque[t < applied] == 45.0) and np.all(torque[t >= applied] == 20.0)
    before = [js for _, js in received.joint_states if m.time_to_seconds(js.header.stamp) < applied]
    assert before[-1].velocity[0] == pytest.approx(45.0 / 20.0 * STEADY_20, rel=0.05)  # started steady
    settled = t > applied + 1.0  # 1 s of simulated time after the step
    assert t[-1] - (applied + 1.0) >= 0.9
    assert data[INDEX["dtheta1"]][settled].mean() == pytest.approx(STEADY_20, rel=0.01)
    after = [js for _, js in received.joint_states if m.time_to_seconds(js.header.stamp) > applied + 1.0]
    assert after and all(js.effort[0] == 20.0 for js in after)


def _pacing(session: dict[str, Any]) -> tuple[float, float, float]:
    """(anchor Unix time, anchor simulated time, real-time factor target) of the run: the same in
    every report (nothing re-anchored it)."""
    reports = _reports(session)
    anchors = {(d["anchor_unix_time"], d["anchor_sim_time"], d["real_time_factor_target"]) for d in reports}
    assert len(anchors) == 1, anchors
    unix, sim, target = (float(v) for v in anchors.pop())
    assert target == 1.0
    return unix, sim, target


def _published(session: dict[str, Any]) -> tuple[np.ndarray, np.ndarray]:
    """(the rig's publication time of each /clock received, Unix s; its value, s), by value."""
    sources = np.array(sorted(session["received"].clock_sources, key=lambda item: item[1]))
    assert len(sources) > 0 and np.all(np.diff(sources[:, 1]) > 0)
    return sources[:, 0], sources[:, 1]


def _due(session: dict[str, Any], clock: np.ndarray | float) -> Any:
    """The Unix time at which the rig's schedule makes the sample after ``clock`` due: a sample
    exists once its time plus one period has passed on the anchored clock."""
    unix, sim, rtf = _pacing(session)
    return unix + (np.asarray(clock) + PERIOD - sim) / rtf


@integration
def test_sim_time_tracks_the_wall_clock(session: dict[str, Any]) -> None:
    """The rig publishes a sample only once the wall clock has made it due, by its own
    publication time of each /clock: simulated time never runs ahead of the anchored wall clock
    (how far behind it falls on a slow host, the rig reports: the next tests)."""
    published, clock = _published(session)
    assert clock[-1] - clock[0] >= WATCH
    early = published - _due(session, clock)
    assert early.min() >= -EPS, early.min()


def _next_published(published: np.ndarray, clock: np.ndarray, sim: float) -> tuple[float, float] | None:
    """(publication of the /clock ``sim``, of the one after it), if the client received both."""
    i = int(np.searchsorted(clock, sim - 0.5 * PERIOD))
    if i + 1 >= len(clock) or abs(clock[i] - sim) > 0.5 * PERIOD:
        return None
    return float(published[i]), float(published[i + 1])


@integration
def test_reported_lag_agrees_with_the_clients(session: dict[str, Any]) -> None:
    """Each report's lag is that of the rig's last tick before it: the tick that published the
    report's newest sample (or a tick after it that computed nothing). It ended after that
    /clock went out and before the next one did, so the lag the client measures from the
    /clock's publication time is at most the reported one, by at most the time to the next /clock."""
    published, clock = _published(session)
    checked = 0
    for d in _reports(session):
        newest = float(d["sim_time"]) - PERIOD
        pair = _next_published(published, clock, newest)
        if pair is None:
            continue  # its /clock, or the next one, not received (joined later, or the last report)
        measured = pair[0] - float(_due(session, newest))
        reported = float(d["lag"])
        assert -EPS <= reported - measured <= pair[1] - pair[0] + EPS, (newest, reported, measured, pair)
        checked += 1
    assert checked >= 3


@integration
def test_reported_real_time_factor_agrees_with_the_clients(session: dict[str, Any]) -> None:
    """A report's real-time factor is the simulated time since the previous report over the
    wall time between them. Each report came after its newest /clock went out and before the
    next one did: the wall time the factor implies lies between the spans those publication
    times bracket."""
    published, clock = _published(session)
    reports = [m.diagnostic_values(msg) for msg in session["recorded"]["/diagnostics"]]  # every one, in order
    checked = 0
    for a, b in pairwise(reports):
        rtf = float(b["real_time_factor"])
        span_a = _next_published(published, clock, float(a["sim_time"]) - PERIOD)
        span_b = _next_published(published, clock, float(b["sim_time"]) - PERIOD)
        if span_a is None or span_b is None or rtf <= 0.0:
            continue
        wall = (float(b["sim_time"]) - float(a["sim_time"])) / rtf
        assert span_b[0] - span_a[1] - EPS <= wall <= span_b[1] - span_a[0] + EPS, (a["sim_time"], wall, span_a, span_b)
        checked += 1
    assert checked >= 3


@integration
def test_sigterm_publishes_the_last_block_and_exits_zero(session: dict[str, Any]) -> None:
    assert session["status"] == 0, session["log"].read_text(errors="replace")
    text = session["log"].read_text(errors="replace")
    # the block of the stop: made after the SIGTERM, recorded, received, and the last one
    last = m.signals_block(session["recorded"]["/gear_rig/signals"][-1])[1]
    mine = session["received"].signals[-1][1]
    np.testing.assert_array_equal(mine, last)
    assert last[0, -1] >= session["events"]["term"]
    stopped = [line for line in text.splitlines() if "rig stopped" in line]
    assert len(stopped) == 1 and f"rig stopped at t = {last[0, -1] + PERIOD:.6f} s" in stopped[0], stopped
    samples = sum(m.signals_block(msg)[1].shape[1] for msg in session["recorded"]["/gear_rig/signals"])
    assert f"after {samples} samples" in stopped[0]
    assert "Traceback" not in text and "exception" not in text.lower()
