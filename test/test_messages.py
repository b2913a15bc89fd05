"""The message builders: layouts, units, stamps, and a CDR round trip of each message."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gear_rig_sim.messages import interface as m
from gear_rig_sim.model.channels import CHANNELS, INDEX, N_CHANNELS


def _block(n: int = 7, t0: float = 0.25, period: float = 2e-5) -> np.ndarray:
    rng = np.random.default_rng(3)
    data = rng.normal(size=(N_CHANNELS, n))
    data[0] = t0 + period * np.arange(n)
    return data


def _roundtrip(msg: object, msgtype: str) -> object:
    raw = m.TYPESTORE.serialize_cdr(msg, msgtype)
    return m.TYPESTORE.deserialize_cdr(raw, msgtype)


def test_topic_table_matches_the_design() -> None:
    names = {key: spec.name for key, spec in m.TOPICS.items()}
    assert names == {
        "signals": "~/signals",
        "pressure_angle": "~/pressure_angle",
        "contact_ratio": "~/contact_ratio",
        "mesh_deformation": "~/mesh_deformation",
        "accel": "~/accel",
        "accel_housing": "~/accel_housing",
        "joint_states": "~/joint_states",
        "clock": "/clock",
        "diagnostics": "/diagnostics",
        "torque_cmd": "~/torque_cmd",
        "speed_cmd": "~/speed_cmd",
        "load_cmd": "~/load_cmd",
        "events": "~/events",
    }
    assert all(spec.qos.reliable for spec in m.TOPICS.values())
    assert [k for k, s in m.TOPICS.items() if s.qos.transient_local] == ["events"]  # latched: a late node's history
    assert [k for k, s in m.TOPICS.items() if s.incoming] == ["torque_cmd", "speed_cmd", "load_cmd"]
    assert {s.msgtype for s in m.TOPICS.values()} <= set(m.MESSAGE_TYPES)
    for msgtype in m.MESSAGE_TYPES:
        assert msgtype in m.TYPESTORE.types


def test_signals_layout_is_channels_by_samples_row_major() -> None:
    data = _block(5)
    msg = m.signals_msg(data)
    d0, d1 = msg.layout.dim
    assert d0.label == ",".join(CHANNELS) and d0.label.split(",")[0] == "t"
    assert (d0.size, d0.stride) == (N_CHANNELS, N_CHANNELS * 5)
    assert (d1.label, d1.size, d1.stride) == ("samples", 5, 5)
    assert msg.layout.data_offset == 0
    np.testing.assert_array_equal(msg.data[:5], data[0])
    np.testing.assert_array_equal(msg.data[5 * INDEX["dtheta1"] : 5 * INDEX["dtheta1"] + 5], data[INDEX["dtheta1"]])


def test_signals_block_inverts_signals_msg_through_cdr() -> None:
    data = _block(11)
    back = _roundtrip(m.signals_msg(data), "std_msgs/msg/Float64MultiArray")
    names, again = m.signals_block(back)
    assert names == CHANNELS
    np.testing.assert_array_equal(again, data)


def test_signals_msg_rejects_a_wrong_shape() -> None:
    with pytest.raises(ValueError, match="shape"):
        m.signals_msg(np.zeros((3, 4)))


@pytest.mark.parametrize(
    ("t", "sec", "nanosec"),
    [(0.0, 0, 0), (1.5, 1, 500_000_000), (2.00002, 2, 20_000), (3.9999999999, 4, 0)],
)
def test_time_msg_rounds_to_nanoseconds(t: float, sec: int, nanosec: int) -> None:
    stamp = m.time_msg(t)
    assert (stamp.sec, stamp.nanosec) == (sec, nanosec)
    assert m.time_to_seconds(stamp) == pytest.approx(t, abs=1e-9)


def test_quantity_messages_take_one_sample() -> None:
    data = _block(4)
    out = m.quantity_messages(data, 2)
    assert set(out) == {"pressure_angle", "contact_ratio", "mesh_deformation", "accel", "accel_housing", "joint_states"}
    housing = out["accel_housing"]
    assert housing.header.frame_id == m.HOUSING_FRAME
    assert housing.linear_acceleration.x == data[INDEX["accel_housing_x"], 2]
    assert housing.linear_acceleration.y == data[INDEX["accel_housing_y"], 2]
    assert out["pressure_angle"].data == data[INDEX["pressure_angle"], 2]
    assert out["contact_ratio"].data == data[INDEX["contact_ratio"], 2]
    assert out["mesh_deformation"].data == data[INDEX["mesh_deformation"], 2]
    js = out["joint_states"]
    assert js.name == ["pinion", "gear"]
    assert m.time_to_seconds(js.header.stamp) == pytest.approx(data[0, 2], abs=1e-9)
    np.testing.assert_array_equal(js.position, data[[INDEX["theta1"], INDEX["theta2"]], 2])
    np.testing.assert_array_equal(js.velocity, data[[INDEX["dtheta1"], INDEX["dtheta2"]], 2])
    assert js.effort[0] == data[INDEX["drive_torque"], 2]
    assert js.effort[1] == data[INDEX["brake_torque"], 2]
    imu = out["accel"]
    assert imu.header.frame_id == m.SENSOR_FRAME
    assert imu.orientation_covariance[0] == -1.0
    assert imu.linear_acceleration.x == data[INDEX["accel_r"], 2]
    assert imu.linear_acceleration.y == data[INDEX["accel_t"], 2]
    assert imu.angular_velocity.z == data[INDEX["dtheta1"], 2]
    for key, msg in out.items():
        _roundtrip(msg, m.TOPICS[key].msgtype)


def test_diagnostics_values_round_trip_exactly() -> None:
    values = {"lag": 0.00123456789, "overruns": 3, "backend": "dds", "ok": True, "none": math.nan}
    msg = m.diagnostics_msg(12.5, m.WARN, "falling behind", values)
    back = _roundtrip(msg, "diagnostic_msgs/msg/DiagnosticArray")
    status = back.status[0]
    assert status.level == m.WARN and status.hardware_id == m.HARDWARE_ID
    parsed = m.diagnostic_values(back)
    assert float(parsed["lag"]) == values["lag"]
    assert parsed["overruns"] == "3" and parsed["ok"] == "true" and parsed["none"] == "nan"
    assert m.time_to_seconds(back.header.stamp) == 12.5


def test_clock_and_float64() -> None:
    clock = _roundtrip(m.clock_msg(7.25), "rosgraph_msgs/msg/Clock")
    assert m.time_to_seconds(clock.clock) == 7.25
    assert _roundtrip(m.float64_msg(-3.5), "std_msgs/msg/Float64").data == -3.5


class _Struct:
    def __init__(self, **fields: object) -> None:
        self.__dict__.update(fields)


def test_from_fields_reads_any_struct_like_value() -> None:
    stamp = _Struct(sec=3, nanosec=5)
    status = _Struct(level=b"\x01", name="n", message="m", hardware_id="h", values=[_Struct(key="k", value="v")])
    msg = m.from_fields(
        _Struct(header=_Struct(stamp=stamp, frame_id="f"), status=[status]), "diagnostic_msgs/msg/DiagnosticArray"
    )
    assert msg.status[0].level == 1 and msg.status[0].values[0].key == "k"
    assert msg.header.stamp.nanosec == 5
    imu = m.from_fields(m.imu_msg(1.0, 2.0, 3.0, 4.0), "sensor_msgs/msg/Imu")
    assert isinstance(imu.orientation_covariance, np.ndarray) and imu.orientation_covariance[0] == -1.0


def test_type_hashes_are_rihs01() -> None:
    for msgtype in m.MESSAGE_TYPES:
        assert m.type_hash(msgtype).startswith("RIHS01_") and len(m.type_hash(msgtype)) == 71


@pytest.mark.parametrize("n", [1, 37, 500])
@pytest.mark.parametrize("rows", [None, (0, 15, 23)])
def test_template_cdr_is_rosbags_byte_for_byte(n: int, rows: tuple[int, ...] | None) -> None:
    """Every per-tick message serialized from its template (gear_rig_sim.messages.cdr) has the
    bytes rosbags writes, over random values, block lengths and channel choices."""
    from gear_rig_sim.messages import cdr
    from gear_rig_sim.messages.schedule import MessageSchedule
    from gear_rig_sim.model.params import default_params

    schedule = MessageSchedule(default_params().with_overrides({"rig.publish_clock": True}))
    schedule.rows = list(rows) if rows else None
    rng = np.random.default_rng(n)
    for t0 in (0.0, 12.345678901, 4000.5):
        data = 1e3 * rng.standard_normal((N_CHANNELS, n))
        data[0] = t0 + 2e-5 * np.arange(n)
        data[1:, 0] = np.resize([np.nan, -0.0, np.inf, -np.inf], N_CHANNELS - 1)  # bits rosbags keeps too
        messages = schedule.messages(data, 0)
        assert {o.key for o in messages} >= {"signals", "accel", "accel_housing", "joint_states", "clock"}
        for out in messages:
            msgtype = m.TOPICS[out.key].msgtype
            rosbags = bytes(m.TYPESTORE.serialize_cdr(out.msg, msgtype))
            assert cdr.serialize(out.msg, msgtype) == rosbags, out.key
            assert out.cdr == rosbags, out.key  # packed from the samples (per-quantity topics, ~/signals)
        # the values made on demand are those of the message builders
        quantities = [o for o in messages if o.key in m.QUANTITY_FIELDS]
        columns = range(0, n, schedule.stride)
        built = [(key, msg) for c in columns for key, msg in m.quantity_messages(data, c).items()]
        assert [o.key for o in quantities] == [key for key, _ in built]
        for out, (_, msg) in zip(quantities, built, strict=True):
            assert bytes(m.TYPESTORE.serialize_cdr(out.msg, m.TOPICS[out.key].msgtype)) == bytes(
                m.TYPESTORE.serialize_cdr(msg, m.TOPICS[out.key].msgtype)
            ), out.key
        signals = next(o for o in messages if o.key == "signals")
        assert bytes(m.TYPESTORE.serialize_cdr(signals.msg, m.TOPICS["signals"].msgtype)) == bytes(
            m.TYPESTORE.serialize_cdr(m.signals_msg(data, schedule.rows), m.TOPICS["signals"].msgtype)
        )


def test_template_cdr_refuses_a_fixed_array_of_the_wrong_length() -> None:
    from gear_rig_sim.messages import cdr

    imu = m.imu_msg(0.5, 1.0, 2.0, 3.0)
    imu.orientation_covariance = np.zeros(8)
    with pytest.raises(ValueError, match="expected 9"):
        cdr.serialize(imu, "sensor_msgs/msg/Imu")


@pytest.mark.parametrize("rows", [None, (0, 13, 24)])
def test_a_packed_signals_message_counts_its_samples_without_its_value(rows: tuple[int, ...] | None) -> None:
    """The live recorder counts ~/signals' samples per tick from Outgoing.samples: the block's
    length, the value's own count, and no value made for it."""
    from gear_rig_sim.messages.schedule import Outgoing

    data = np.random.default_rng(5).normal(size=(N_CHANNELS, 37))
    packed = Outgoing.signals(1, *m.signals_rows(data, rows))
    assert packed.samples == 37 and packed._msg is None
    assert Outgoing("signals", packed.msg, 1).samples == 37  # from a value
    assert Outgoing("clock", m.clock_msg(1e-9), 1).samples == 0
