"""The ``dds`` side: wire format against rosbags' CDR, ROS 2 naming, QoS, USER_DATA, loopback.

Every DDS participant made here uses the configuration ``ROS_AUTOMATIC_DISCOVERY_RANGE=
LOCALHOST`` gives (127.0.0.1 only, no multicast) and the domain id of this test process. The
tests that run participants (``integration``) wait for discovery and delivery with generous
deadlines; the rest are the wire format and configuration, in this process only.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

pytest.importorskip("cyclonedds", reason="the dds side needs the cyclonedds package")

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsParticipant, BuiltinTopicDcpsPublication
from cyclonedds.domain import DomainParticipant
from cyclonedds.qos import Policy

from gear_rig_sim.messages import interface as m
from gear_rig_sim.messages.interface import TOPICS, TYPESTORE, TopicSpec
from gear_rig_sim.model.channels import N_CHANNELS
from gear_rig_sim.ros.transport import dds
from gear_rig_sim.ros.transport.base import resolve_backend, resolve_topic
from gear_rig_sim.ros.transport.discovery import (
    cyclone_config,
    discovery_config,
    discovery_range,
    domain_id,
    localhost_env,
    loopback_config,
)

#: RIHS01 hashes of the Jazzy packages' own type descriptions (share/<pkg>/msg/<T>.json of a
#: Jazzy install), independent of the rosbags implementation.
JAZZY_GOLDEN_HASHES = {
    "builtin_interfaces/msg/Time": "RIHS01_b106235e25a4c5ed35098aa0a61a3ee9c9b18d197f398b0e4206cea9acf9c197",
    "std_msgs/msg/Header": "RIHS01_f49fb3ae2cf070f793645ff749683ac6b06203e41c891e17701b1cb597ce6a01",
    "geometry_msgs/msg/Quaternion": "RIHS01_8a765f66778c8ff7c8ab94afcc590a2ed5325a1d9a076ffff38fbce36f458684",
    "geometry_msgs/msg/Vector3": "RIHS01_cc12fe83e4c02719f1ce8070bfd14aecd40f75a96696a67a2a1f37f7dbb0765d",
    "sensor_msgs/msg/Imu": "RIHS01_7d9a00ff131080897a5ec7e26e315954b8eae3353c3f995c55faf71574000b5b",
    "rosgraph_msgs/msg/Clock": "RIHS01_692f7a66e93a3c83e71765d033b60349ba68023a8c689a79e48078bcb5c58564",
}

DOMAIN = int(os.environ["ROS_DOMAIN_ID"])
#: Deadline of each wait, wall s: generous, reached only by a middleware that hangs.
DEADLINE = 60.0


def _samples() -> dict[str, list[object]]:
    """One or more values of every message type the rig sends or receives."""
    rng = np.random.default_rng(5)
    block = rng.normal(size=(N_CHANNELS, 9))
    block[0] = 1.0 + 2e-5 * np.arange(9)
    quantities = m.quantity_messages(block, 4)
    diag = m.diagnostics_msg(3.25, m.OK, "running in real time", {"lag": 0.001, "overruns": 0, "backend": "dds"})
    empty_diag = m.diagnostics_msg(0.0, m.ERROR, "", {})
    return {
        "builtin_interfaces/msg/Time": [m.time_msg(1.000000001)],
        "std_msgs/msg/Header": [m.header(2.5, "frame")],
        "std_msgs/msg/Float64": [m.float64_msg(-1.25), m.float64_msg(float("nan"))],
        "std_msgs/msg/MultiArrayDimension": [m.signals_msg(block).layout.dim[0]],
        "std_msgs/msg/MultiArrayLayout": [m.signals_msg(block).layout],
        "std_msgs/msg/Float64MultiArray": [m.signals_msg(block), m.signals_msg(block[:, :0])],
        "geometry_msgs/msg/Quaternion": [quantities["accel"].orientation],
        "geometry_msgs/msg/Vector3": [quantities["accel"].linear_acceleration],
        "sensor_msgs/msg/Imu": [quantities["accel"]],
        "sensor_msgs/msg/JointState": [quantities["joint_states"]],
        "rosgraph_msgs/msg/Clock": [m.clock_msg(12.75)],
        "diagnostic_msgs/msg/KeyValue": [diag.status[0].values[0]],
        "diagnostic_msgs/msg/DiagnosticStatus": [diag.status[0]],
        "diagnostic_msgs/msg/DiagnosticArray": [diag, empty_diag],
    }


@pytest.mark.parametrize("msgtype", m.MESSAGE_TYPES)
def test_dds_bytes_equal_rosbags_cdr(msgtype: str) -> None:
    for value in _samples()[msgtype]:
        ours = dds.to_idl(value, msgtype).serialize()
        reference = bytes(TYPESTORE.serialize_cdr(value, msgtype))
        assert ours == reference, msgtype
        assert ours[:4] == b"\x00\x01\x00\x00"  # CDR_LE, plain (XCDR1) encapsulation


@pytest.mark.parametrize("msgtype", m.MESSAGE_TYPES)
def test_published_bytes_equal_the_idl_structs(msgtype: str) -> None:
    for value in _samples()[msgtype]:
        idl = dds.to_idl(value, msgtype).serialize()
        assert dds.encode(value, msgtype) == idl.ljust((len(idl) + 3) & ~3, b"\0")  # DataWriter.write pads
        back = dds.decode(dds.encode(value, msgtype), msgtype)
        assert bytes(TYPESTORE.serialize_cdr(back, msgtype)) == bytes(TYPESTORE.serialize_cdr(value, msgtype))


@pytest.mark.parametrize("msgtype", m.MESSAGE_TYPES)
def test_dds_decodes_rosbags_cdr(msgtype: str) -> None:
    for value in _samples()[msgtype]:
        raw = bytes(TYPESTORE.serialize_cdr(value, msgtype))
        back = dds.from_idl(dds.IDL_TYPES[msgtype].deserialize(raw), msgtype)
        assert bytes(TYPESTORE.serialize_cdr(back, msgtype)) == raw


def test_discovery_info_bytes_equal_rosbags_cdr() -> None:
    msgtype = dds.DISCOVERY_TYPE
    gid = dds.Gid(list(range(16)))
    node = dds.NodeEntitiesInfo("/", "gear_rig", [gid], [gid, dds.Gid([7] * 16)])
    info = dds.ParticipantEntitiesInfo(gid, [node])
    value = dds.from_idl(info, msgtype)
    assert info.serialize() == bytes(TYPESTORE.serialize_cdr(value, msgtype))


def test_idl_structs_follow_the_jazzy_field_order() -> None:
    for msgtype, cls in dds.IDL_TYPES.items():
        fields = [name for name, _ in TYPESTORE.fielddefs[msgtype][1]]
        assert list(cls.__dataclass_fields__) == fields, msgtype
        assert cls.__idl_typename__ == dds.dds_type_name(msgtype)
        cls.__idl__.populate()
        assert cls.__idl__.keyless, msgtype
        assert cls.__idl_annotations__["extensibility"] == "final", msgtype


def test_type_names_and_hashes() -> None:
    assert dds.dds_type_name("std_msgs/msg/Float64MultiArray") == "std_msgs::msg::dds_::Float64MultiArray_"
    for msgtype, golden in JAZZY_GOLDEN_HASHES.items():
        assert m.type_hash(msgtype) == golden
        assert dds.user_data(msgtype) == f"typehash={golden};".encode()


@pytest.mark.parametrize(
    ("name", "node", "ns", "expected"),
    [
        ("~/signals", "gear_rig", "/", "rt/gear_rig/signals"),
        ("/clock", "gear_rig", "/", "rt/clock"),
        ("/diagnostics", "gear_rig", "/lab", "rt/diagnostics"),
        ("~/torque_cmd", "gear_rig", "/lab/", "rt/lab/gear_rig/torque_cmd"),
        ("cmd", "gear_rig", "/lab", "rt/lab/cmd"),
    ],
)
def test_topic_names(name: str, node: str, ns: str, expected: str) -> None:
    assert dds.dds_topic_name(name, node, ns) == expected
    assert "rt" + resolve_topic(name, node, ns) == expected


def test_qos_is_reliable_volatile_keep_last_xcdr1_with_type_hash() -> None:
    qos = dds.endpoint_qos(TOPICS["signals"].qos, "std_msgs/msg/Float64MultiArray")
    assert qos[Policy.History] == Policy.History.KeepLast(depth=100)
    assert qos[Policy.Durability] == Policy.Durability.Volatile
    assert isinstance(qos[Policy.Reliability], Policy.Reliability.Reliable)
    assert qos[Policy.DataRepresentation] == Policy.DataRepresentation(use_cdrv0_representation=True)
    assert qos[Policy.Userdata].data.startswith(b"typehash=RIHS01_")


def test_discovery_range_follows_rcl() -> None:
    assert discovery_range({}) == "SUBNET"
    assert discovery_range({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}) == "LOCALHOST"
    assert discovery_range({"ROS_AUTOMATIC_DISCOVERY_RANGE": "off"}) == "OFF"
    assert discovery_range({"ROS_AUTOMATIC_DISCOVERY_RANGE": "bogus"}) == "LOCALHOST"
    assert discovery_range({"ROS_LOCALHOST_ONLY": "1", "ROS_AUTOMATIC_DISCOVERY_RANGE": "SUBNET"}) == "LOCALHOST"
    local = discovery_config({"ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"})
    assert local == loopback_config() == discovery_config({"ROS_LOCALHOST_ONLY": "1"})
    assert "<Tag>ros_discovery_off_" in discovery_config({"ROS_AUTOMATIC_DISCOVERY_RANGE": "OFF"})
    assert discovery_config({}) == ""
    env = {"ROS_LOCALHOST_ONLY": "1", "CYCLONEDDS_URI": "file:///x.xml"}
    assert cyclone_config(env) == discovery_config(env) + ",file:///x.xml"
    assert domain_id({"ROS_DOMAIN_ID": "42"}) == 42 and domain_id({}) == 0


def test_localhost_binds_to_127_0_0_1_only() -> None:
    """LOCALHOST: the loopback interface (where Fast DDS under LOCALHOST announces its
    locators), no multicast, 127.0.0.1 the only peer; tests set nothing else."""
    xml = loopback_config()
    assert '<NetworkInterface address="127.0.0.1" multicast="false"/>' in xml
    assert "<AllowMulticast>false</AllowMulticast>" in xml
    assert "<Peer address=\"127.0.0.1\"/>" in xml and "<Tag>" not in xml
    env = localhost_env(17, base={"ROS_LOCALHOST_ONLY": "0", "CYCLONEDDS_URI": "x", "PATH": "/bin"})
    assert env == {"ROS_DOMAIN_ID": "17", "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST", "PATH": "/bin"}


def test_auto_backend_falls_back_to_dds_without_rclpy() -> None:
    assert resolve_backend("dds") == "dds"
    assert resolve_backend("auto") in ("rclpy", "dds")


@pytest.fixture
def pair() -> tuple[dds.DdsTransport, dds.DdsTransport]:
    config = loopback_config()
    rig = dds.DdsTransport("gear_rig", ros_domain_id=DOMAIN, config=config)
    client = dds.DdsTransport("client", ros_domain_id=DOMAIN, config=config)
    yield rig, client
    client.shutdown()
    rig.shutdown()
    rig.shutdown()  # harmless to repeat


def _spin_until(transport: dds.DdsTransport, done: object, timeout: float = DEADLINE) -> None:
    end = time.monotonic() + timeout
    while not done() and time.monotonic() < end:  # type: ignore[operator]
        transport.spin_once(0.02)


@pytest.mark.integration
def test_publish_subscribe_in_process(pair: tuple[dds.DdsTransport, dds.DdsTransport]) -> None:
    rig, client = pair
    got: list[object] = []
    commands: list[float] = []
    spec = TOPICS["signals"]
    client.create_subscription(TopicSpec("/gear_rig/signals", spec.msgtype, spec.qos, "", ""), got.append)
    cmd_spec = TOPICS["torque_cmd"]
    cmd_pub = client.create_publisher(TopicSpec("/gear_rig/torque_cmd", cmd_spec.msgtype, cmd_spec.qos, "", ""))
    rig.create_subscription(cmd_spec, lambda msg: commands.append(msg.data))
    pub = rig.create_publisher(spec)
    data = np.arange(N_CHANNELS * 40, dtype=float).reshape(N_CHANNELS, 40)
    deadline = time.monotonic() + DEADLINE
    while not got and time.monotonic() < deadline:
        pub.publish(m.signals_msg(data))
        _spin_until(client, lambda: bool(got), 0.2)
    _names, block = m.signals_block(got[0])
    np.testing.assert_array_equal(block, data)
    while not commands and time.monotonic() < deadline:
        cmd_pub.publish(m.float64_msg(20.0))
        _spin_until(rig, lambda: bool(commands), 0.2)
    assert commands and commands[0] == 20.0


@pytest.mark.integration
def test_samples_that_arrive_during_a_callback_are_taken_after_it(
    pair: tuple[dds.DdsTransport, dds.DdsTransport],
) -> None:
    """spin takes from the readers only after a wait that did not time out: a command that
    arrives while a timer's callback runs (no wait in progress) still reaches its callback, at
    the next turn of the loop."""
    rig, client = pair
    spec = TOPICS["torque_cmd"]
    publisher = client.create_publisher(TopicSpec("/gear_rig/torque_cmd", spec.msgtype, spec.qos, "", ""))
    sent: list[float] = []  # the commands written, one a tick (those before discovery matched are lost)
    taken: list[tuple[float, int]] = []  # each command taken, and how many had been written then
    rig.create_subscription(spec, lambda msg: (taken.append((msg.data, len(sent))), rig.request_stop()))

    def busy_tick() -> None:  # a long tick: the command is written while no wait is in progress
        sent.append(20.0 + len(sent))
        publisher.publish(m.float64_msg(sent[-1]))
        time.sleep(0.05)

    rig.create_timer(0.1, busy_tick)
    rig.create_timer(DEADLINE, rig.request_stop)
    rig.spin()
    assert taken, "no command reached the rig"
    value, written = taken[0]
    assert value == sent[written - 1]  # the tick's own command, taken before the next tick wrote one


@pytest.mark.integration
def test_timers_run_from_spin(pair: tuple[dds.DdsTransport, dds.DdsTransport]) -> None:
    rig, _ = pair
    calls: list[float] = []
    created = rig.now()

    def tick() -> None:
        calls.append(rig.now())
        if len(calls) == 5:
            rig.request_stop()

    timer = rig.create_timer(0.01, tick)
    rig.create_timer(DEADLINE, rig.request_stop)  # a second timer: the deadline
    rig.spin()
    assert len(calls) == 5  # spin ran the timer until it stopped the loop
    # never early: the k-th call comes at least k periods after the timer was made (a loaded
    # machine may skip periods, as rcl timers do, but never adds any)
    assert all(t >= created + k * 0.01 for k, t in enumerate(calls, start=1))
    timer.cancel()
    with pytest.raises(ValueError, match="positive"):
        rig.create_timer(0.0, lambda: None)


@pytest.mark.integration
def test_graph_sees_ros_names_types_and_hashes(pair: tuple[dds.DdsTransport, dds.DdsTransport]) -> None:
    rig, client = pair
    rig.create_publisher(TOPICS["joint_states"])
    rig.create_publisher(TOPICS["clock"])
    reader = BuiltinDataReader(client.participant, BuiltinTopicDcpsPublication)
    participants = BuiltinDataReader(client.participant, BuiltinTopicDcpsParticipant)
    seen: dict[str, object] = {}
    deadline = time.monotonic() + DEADLINE
    while len(seen) < 3 and time.monotonic() < deadline:
        for sample in reader.take(N=100):
            if getattr(sample, "participant_key", None) == rig.participant.guid:
                seen[sample.topic_name] = sample
        time.sleep(0.05)
    joint = seen["rt/gear_rig/joint_states"]
    assert joint.type_name == "sensor_msgs::msg::dds_::JointState_"  # type: ignore[attr-defined]
    assert joint.qos[Policy.Userdata].data == f"typehash={m.type_hash('sensor_msgs/msg/JointState')};".encode()  # type: ignore[attr-defined]
    clock = seen["rt/clock"]
    assert clock.qos[Policy.Userdata].data == f"typehash={JAZZY_GOLDEN_HASHES['rosgraph_msgs/msg/Clock']};".encode()  # type: ignore[attr-defined]
    assert dds.DISCOVERY_TOPIC in seen
    enclave = [p for p in participants.take(N=100) if getattr(p, "key", None) == rig.participant.guid]
    assert enclave and enclave[0].qos[Policy.Userdata].data == b"enclave=/;"


@pytest.mark.integration
def test_a_second_domain_config_in_one_process_is_refused(pair: tuple[dds.DdsTransport, dds.DdsTransport]) -> None:
    with pytest.raises(dds.TransportError, match="another configuration"):
        other = loopback_config().replace("<Domain>", "<Domain><General/>", 1)
        dds.DdsTransport("other", ros_domain_id=DOMAIN, config=other)
    assert isinstance(pair[0].participant, DomainParticipant)


@pytest.mark.integration
def test_fast_path_interoperates_with_cyclonedds_own_serializer(
    pair: tuple[dds.DdsTransport, dds.DdsTransport],
) -> None:
    """Our writer -> a plain cyclonedds reader of the IDL struct, and the reverse."""
    from cyclonedds.pub import DataWriter
    from cyclonedds.sub import DataReader
    from cyclonedds.topic import Topic

    rig, client = pair
    spec = TOPICS["joint_states"]
    topic = Topic(client.participant, "rt/gear_rig/joint_states", dds.JointState)
    qos = dds.endpoint_qos(spec.qos, spec.msgtype)
    plain_reader = DataReader(client.participant, topic, qos=qos)
    plain_writer = DataWriter(client.participant, topic, qos=qos)
    ours: list[object] = []
    rig.create_subscription(spec, ours.append)
    pub = rig.create_publisher(spec)
    value = m.joint_state_msg(1.5, (1.0, -2.0), (3.0, -4.0), (20.0, -1.0))
    deadline = time.monotonic() + DEADLINE
    plain: list[object] = []
    while (not plain or not ours) and time.monotonic() < deadline:
        pub.publish(value)
        plain_writer.write(dds.to_idl(value, spec.msgtype))
        time.sleep(0.05)
        plain.extend(plain_reader.take(N=10))
        rig.spin_once(0.0)
    assert plain and list(plain[0].velocity) == [3.0, -4.0]  # type: ignore[attr-defined]
    assert ours and list(ours[0].effort) == [20.0, -1.0]  # type: ignore[attr-defined]
