"""The ROS 2 message types the rig uses, defined once for every sink.

Message values are instances of the ``rosbags`` ROS 2 Jazzy type store's classes
(:data:`TYPESTORE`): the recorder serializes them with ``TYPESTORE.serialize_cdr``, the DDS
transport converts them to its IDL structs and the rclpy transport to the real message classes.
The builders here only need numbers and arrays, so every sink (live topics, MCAP, tests) gets
exactly the same values.

:data:`TOPICS` is the rig's ROS interface: name, type, QoS and rate of each topic. Names that
start with ``~/`` are private to the node ``gear_rig`` (``~/signals`` is ``/gear_rig/signals``).

Conventions: SI units, angles in radians (REP 103); header stamps are simulation time (the time
of the sample the message describes), the same time ``/clock`` publishes.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from rosbags.typesys import Stores, get_typestore

from gear_rig_sim.model.channels import CHANNELS, INDEX, N_CHANNELS
from gear_rig_sim.model.events import Event

#: The ROS 2 Jazzy type store (message classes, definitions, RIHS01 hashes, CDR serializer).
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)

#: The node's name (and so the prefix of its private topics).
NODE_NAME = "gear_rig"

#: Frame of ``~/accel``: fixed to the pinion at the sensor point, x radial (outwards from the
#: pinion centre), y tangential (direction of positive theta1), z along the pinion axis.
SENSOR_FRAME = "gear_rig_accelerometer"
#: Frame of ``~/accel_housing``: fixed to the pinion bearing's housing, axes those of x1, y1.
HOUSING_FRAME = "gear_rig_housing"

#: ``~/joint_states`` joint names, in order.
JOINT_NAMES = ("pinion", "gear")

#: Hardware id of the ``/diagnostics`` status.
HARDWARE_ID = "gear_rig_sim"

#: Label of ``~/signals`` dim[1].
SAMPLES_LABEL = "samples"

#: ``~/signals`` dim[0] label: the channel names joined with ','.
CHANNELS_LABEL = ",".join(CHANNELS)

_Time = TYPESTORE.types["builtin_interfaces/msg/Time"]
_Header = TYPESTORE.types["std_msgs/msg/Header"]
_Float64 = TYPESTORE.types["std_msgs/msg/Float64"]
_Dim = TYPESTORE.types["std_msgs/msg/MultiArrayDimension"]
_Layout = TYPESTORE.types["std_msgs/msg/MultiArrayLayout"]
_Float64MultiArray = TYPESTORE.types["std_msgs/msg/Float64MultiArray"]
_Quaternion = TYPESTORE.types["geometry_msgs/msg/Quaternion"]
_Vector3 = TYPESTORE.types["geometry_msgs/msg/Vector3"]
_Imu = TYPESTORE.types["sensor_msgs/msg/Imu"]
_JointState = TYPESTORE.types["sensor_msgs/msg/JointState"]
_Clock = TYPESTORE.types["rosgraph_msgs/msg/Clock"]
_KeyValue = TYPESTORE.types["diagnostic_msgs/msg/KeyValue"]
_DiagnosticStatus = TYPESTORE.types["diagnostic_msgs/msg/DiagnosticStatus"]
_DiagnosticArray = TYPESTORE.types["diagnostic_msgs/msg/DiagnosticArray"]

#: DiagnosticStatus levels.
OK, WARN, ERROR = 0, 1, 2


@dataclass(frozen=True)
class QosProfile:
    """The QoS of one topic, the same on both transports (rclpy and Cyclone DDS)."""

    depth: int  #: keep-last history depth (unused with ``keep_all``)
    reliable: bool = True  #: reliable (True) or best effort
    transient_local: bool = False  #: transient-local (True) or volatile durability
    keep_all: bool = False  #: keep-all history (True) or keep-last ``depth``


@dataclass(frozen=True)
class TopicSpec:
    """One topic of the rig's ROS interface."""

    name: str  #: ROS name; ``~/x`` is private to the node
    msgtype: str  #: ROS 2 type name, e.g. ``std_msgs/msg/Float64``
    qos: QosProfile
    rate: str  #: when it is published (or ``in`` for a subscription)
    doc: str
    incoming: bool = False  #: the rig subscribes to it


_RELIABLE_10 = QosProfile(depth=10)
#: Events ``~/events`` keeps for a late (transient-local) subscriber: a long run's fault history.
EVENT_HISTORY = 1000

#: The rig's topics by short key. ``~/signals`` keeps a deeper history (1 s of blocks at the
#: default tick rate) so that a momentarily slow reliable subscriber loses nothing.
#: ``~/events`` is transient local, as ROS 2 latches what a late subscriber needs (the fault
#: history of the run). ``~/torque_cmd`` is reliable keep-all: a flood of commands is held back by the middleware's
#: flow control instead of being overwritten unseen in the rig's queue. History is no matched
#: policy, so any reliable publisher matches (a default rclpy one: reliable, keep last 10).
TOPICS: dict[str, TopicSpec] = {
    "signals": TopicSpec(
        "~/signals", "std_msgs/msg/Float64MultiArray", QosProfile(depth=100), "every tick (rig.tick_rate)",
        "every output sample, lossless: dim[0] the channels (label: names joined with ','), "
        "dim[1] the samples; data row-major channels x samples",
    ),
    "pressure_angle": TopicSpec(
        "~/pressure_angle", "std_msgs/msg/Float64", _RELIABLE_10, "rig.publish_rate",
        "pressure angle alpha, rad",
    ),
    "contact_ratio": TopicSpec(
        "~/contact_ratio", "std_msgs/msg/Float64", _RELIABLE_10, "rig.publish_rate",
        "contact ratio m_p (eq. 6), dimensionless",
    ),
    "mesh_deformation": TopicSpec(
        "~/mesh_deformation", "std_msgs/msg/Float64", _RELIABLE_10, "rig.publish_rate",
        "mesh deformation delta, m",
    ),
    "accel": TopicSpec(
        "~/accel", "sensor_msgs/msg/Imu", _RELIABLE_10, "rig.publish_rate",
        f"acceleration of the sensor point in frame {SENSOR_FRAME} (x radial, y tangential), "
        "m/s^2; angular velocity of the pinion, rad/s; orientation unknown",
    ),
    "accel_housing": TopicSpec(
        "~/accel_housing", "sensor_msgs/msg/Imu", _RELIABLE_10, "rig.publish_rate",
        f"acceleration of the pinion bearing's housing in frame {HOUSING_FRAME} (x, y of the pinion "
        "centre), m/s^2 (housing.*: a damped single-degree-of-freedom mode); orientation unknown",
    ),
    "joint_states": TopicSpec(
        "~/joint_states", "sensor_msgs/msg/JointState", _RELIABLE_10, "rig.publish_rate",
        "pinion and gear: angle (rad), speed (rad/s), torque (N m: the drive torque applied to the "
        "pinion, the brake torque on the gear)",
    ),
    "clock": TopicSpec(
        "/clock", "rosgraph_msgs/msg/Clock", _RELIABLE_10, "every tick (if rig.publish_clock)",
        "simulation time: the time of the newest published sample",
    ),
    "diagnostics": TopicSpec(
        "/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", _RELIABLE_10, "about 1 Hz (wall clock)",
        "real-time factor achieved, lag, kernel cost per step, overruns, dropped commands",
    ),
    "events": TopicSpec(
        "~/events", "diagnostic_msgs/msg/DiagnosticArray", QosProfile(depth=EVENT_HISTORY, transient_local=True),
        "at each event (transient local: a subscriber that joins later gets the run's history)",
        "labelled changes of the rig's physics (a fault set while running, a growth's onset and end): "
        "header.stamp the simulated time it took effect, one status per change with the keys "
        "time, parameter, from, to, cause",
    ),
    "torque_cmd": TopicSpec(
        "~/torque_cmd", "std_msgs/msg/Float64", QosProfile(depth=1000, keep_all=True), "in",
        "pinion drive torque M, N m (switches the drive to torque mode); non-finite or "
        "|M| > load.max_torque refused",
        incoming=True,
    ),
    "speed_cmd": TopicSpec(
        "~/speed_cmd", "std_msgs/msg/Float64", QosProfile(depth=1000, keep_all=True), "in",
        "pinion speed set-point, rad/s (switches the drive to speed mode: the PI controller sets M); "
        "non-finite or |value| > 1e4 rad/s refused",
        incoming=True,
    ),
    "load_cmd": TopicSpec(
        "~/load_cmd", "std_msgs/msg/Float64", QosProfile(depth=1000, keep_all=True), "in",
        "brake torque on the gear, N m, against its rotation; non-finite, negative or > 1e4 N m refused",
        incoming=True,
    ),
}

#: Every message type the rig sends or receives, with its nested types.
MESSAGE_TYPES: tuple[str, ...] = (
    "builtin_interfaces/msg/Time",
    "std_msgs/msg/Header",
    "std_msgs/msg/Float64",
    "std_msgs/msg/MultiArrayDimension",
    "std_msgs/msg/MultiArrayLayout",
    "std_msgs/msg/Float64MultiArray",
    "geometry_msgs/msg/Quaternion",
    "geometry_msgs/msg/Vector3",
    "sensor_msgs/msg/Imu",
    "sensor_msgs/msg/JointState",
    "rosgraph_msgs/msg/Clock",
    "diagnostic_msgs/msg/KeyValue",
    "diagnostic_msgs/msg/DiagnosticStatus",
    "diagnostic_msgs/msg/DiagnosticArray",
)


@functools.lru_cache(maxsize=64)
def type_hash(msgtype: str) -> str:
    """RIHS01 type hash (``RIHS01_<64 hex>``) of a Jazzy message type (worked out once per
    process: every recording's channels and every DDS topic ask)."""
    return str(TYPESTORE.hash_rihs01(msgtype))


@functools.lru_cache(maxsize=64)
def message_definition(msgtype: str) -> str:
    """The ``ros2msg`` definition text of a Jazzy message type, its dependencies appended (an
    MCAP schema's data, as rosbag2 writes it); once per process."""
    text, _ = TYPESTORE.generate_msgdef(msgtype, ros_version=2)
    return str(text)


def time_msg(t: float) -> Any:
    """builtin_interfaces/Time of ``t`` seconds (rounded to the nearest nanosecond)."""
    ns = round(t * 1e9)
    sec, nanosec = divmod(ns, 1_000_000_000)
    return _Time(sec=int(sec), nanosec=int(nanosec))


def time_to_seconds(stamp: Any) -> float:
    """Seconds of a builtin_interfaces/Time."""
    return float(stamp.sec) + float(stamp.nanosec) * 1e-9


def header(t: float, frame_id: str = "") -> Any:
    """std_msgs/Header stamped ``t`` (simulation time, s)."""
    return _Header(stamp=time_msg(t), frame_id=frame_id)


def float64_msg(value: float) -> Any:
    """std_msgs/Float64."""
    return _Float64(data=float(value))


def signals_rows(data: np.ndarray, rows: Sequence[int] | None = None) -> tuple[str, np.ndarray]:
    """``~/signals``' label and C-contiguous float64 block of a sample block ``data[channel,
    sample]`` (rows in CHANNELS order), only its ``rows`` if given (``output.channels``)."""
    if data.ndim != 2 or data.shape[0] != N_CHANNELS:
        raise ValueError(f"a sample block must have shape ({N_CHANNELS}, n), not {data.shape}")
    if rows is None:
        return CHANNELS_LABEL, np.ascontiguousarray(data, dtype=np.float64)
    return ",".join(CHANNELS[r] for r in rows), np.ascontiguousarray(data[list(rows)], dtype=np.float64)


def signals_array_msg(label: str, block: np.ndarray) -> Any:
    """``~/signals`` of a C-contiguous block ``[channel, sample]`` whose channels ``label`` names."""
    count, n = block.shape
    layout = _Layout(
        dim=[
            _Dim(label=label, size=count, stride=count * n),
            _Dim(label=SAMPLES_LABEL, size=n, stride=n),
        ],
        data_offset=0,
    )
    return _Float64MultiArray(layout=layout, data=block.reshape(-1))


def signals_msg(data: np.ndarray, rows: Sequence[int] | None = None) -> Any:
    """``~/signals``: a block ``data[channel, sample]`` (rows in CHANNELS order) as Float64MultiArray,
    only its ``rows`` if given (``output.channels``; the label names them)."""
    return signals_array_msg(*signals_rows(data, rows))


def signals_block(msg: Any) -> tuple[tuple[str, ...], np.ndarray]:
    """Channel names and ``data[channel, sample]`` of a ``~/signals`` message (a copy-free view)."""
    dims = msg.layout.dim
    if len(dims) != 2:
        raise ValueError(f"~/signals needs two dimensions, got {len(dims)}")
    names = tuple(dims[0].label.split(","))
    rows, cols = int(dims[0].size), int(dims[1].size)
    data = np.asarray(msg.data, dtype=np.float64)
    offset = int(msg.layout.data_offset)
    if len(names) != rows or data.size < offset + rows * cols:
        raise ValueError("~/signals layout does not match its label or data length")
    return names, data[offset : offset + rows * cols].reshape(rows, cols)


def imu_msg(
    t: float, accel_radial: float, accel_tangential: float, speed: float, frame: str = SENSOR_FRAME
) -> Any:
    """``~/accel``: the sensor point's acceleration (m/s^2) in :data:`SENSOR_FRAME` (or
    ``~/accel_housing``: the housing's in :data:`HOUSING_FRAME`, x and y, speed 0).

    The rotating sensor frame turns with the pinion, so its angular velocity is the pinion
    speed (rad/s) about z. The orientation is not estimated: orientation_covariance[0] = -1
    (the sensor_msgs/Imu convention for "no orientation"). Covariances of zero mean unknown.
    The model has no gravity, so none is included.
    """
    unknown = np.zeros(9)
    no_orientation = np.zeros(9)
    no_orientation[0] = -1.0
    return _Imu(
        header=header(t, frame),
        orientation=_Quaternion(x=0.0, y=0.0, z=0.0, w=1.0),
        orientation_covariance=no_orientation,
        angular_velocity=_Vector3(x=0.0, y=0.0, z=float(speed)),
        angular_velocity_covariance=unknown,
        linear_acceleration=_Vector3(x=float(accel_radial), y=float(accel_tangential), z=0.0),
        linear_acceleration_covariance=unknown.copy(),
    )


def joint_state_msg(
    t: float, position: Sequence[float], velocity: Sequence[float], effort: Sequence[float]
) -> Any:
    """``~/joint_states`` of (pinion, gear): rad, rad/s, N m."""
    return _JointState(
        header=header(t),
        name=list(JOINT_NAMES),
        position=np.asarray(position, dtype=np.float64),
        velocity=np.asarray(velocity, dtype=np.float64),
        effort=np.asarray(effort, dtype=np.float64),
    )


def clock_msg(t: float) -> Any:
    """``/clock`` at simulation time ``t`` (s)."""
    return _Clock(clock=time_msg(t))


def _format(value: Any) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, float):
        return repr(value) if math.isfinite(value) else str(value)
    return str(value)


def diagnostics_msg(t: float, level: int, message: str, values: Mapping[str, Any]) -> Any:
    """``/diagnostics``: one status named ``gear_rig: real time`` with key/value pairs.

    Floats are written with ``repr`` (round-trip exact), so a client can parse them back.
    """
    status = _DiagnosticStatus(
        level=int(level),
        name=f"{NODE_NAME}: real time",
        message=message,
        hardware_id=HARDWARE_ID,
        values=[_KeyValue(key=key, value=_format(value)) for key, value in values.items()],
    )
    return _DiagnosticArray(header=header(t), status=[status])


def events_msg(event: Event) -> Any:
    """``~/events``: one labelled change (gear_rig_sim.model.events.Event), stamped with its time."""
    values = {"time": repr(event.time), "parameter": event.parameter, "from": event.before, "to": event.after,
              "cause": event.cause}
    status = _DiagnosticStatus(
        level=OK, name=f"{NODE_NAME}: event",
        message=f"{event.parameter} {event.before} -> {event.after} ({event.cause})",
        hardware_id=HARDWARE_ID, values=[_KeyValue(key=k, value=v) for k, v in values.items()],
    )
    return _DiagnosticArray(header=header(event.time), status=[status])


def events_of(msg: Any) -> list[Event]:
    """The events an ``~/events`` message carries."""
    found = []
    for status in msg.status:
        v = {kv.key: kv.value for kv in status.values}
        found.append(Event(float(v["time"]), v["parameter"], v["from"], v["to"], v["cause"]))
    return found


def diagnostic_values(msg: Any) -> dict[str, str]:
    """The key/value pairs of the rig's status in a ``/diagnostics`` message."""
    for status in msg.status:
        if status.hardware_id == HARDWARE_ID:
            return {kv.key: kv.value for kv in status.values}
    return {}


_NUMPY_TYPES: dict[str, Any] = {
    "float32": np.float32, "float64": np.float64, "int8": np.int8, "uint8": np.uint8,
    "byte": np.uint8, "char": np.uint8, "int16": np.int16, "uint16": np.uint16,
    "int32": np.int32, "uint32": np.uint32, "int64": np.int64, "uint64": np.uint64, "bool": np.bool_,
}
_NAME, _ARRAY, _SEQUENCE = 2, 3, 4  # rosbags Nodetype values of a field definition


def _base_value(value: Any) -> Any:
    if isinstance(value, (bytes, bytearray)):  # rclpy gives ``byte`` fields as 1-byte bytes
        return int.from_bytes(value, "little")
    if isinstance(value, np.generic):
        return value.item()
    return value


def from_fields(obj: Any, msgtype: str) -> Any:
    """Any struct-like message (an IDL struct, an rclpy message) as the rosbags Jazzy value.

    Fields are read by name in the order of the Jazzy definition; numeric arrays and sequences
    become numpy arrays, as the rosbags deserializer gives them.
    """
    kwargs: dict[str, Any] = {}
    for name, (nodetype, detail) in TYPESTORE.fielddefs[msgtype][1]:
        value = getattr(obj, name)
        kind = int(nodetype)
        if kind == _NAME:
            kwargs[name] = from_fields(value, str(detail))
        elif kind in (_ARRAY, _SEQUENCE):
            inner_kind, inner = int(detail[0][0]), detail[0][1]
            if inner_kind == _NAME:
                kwargs[name] = [from_fields(item, str(inner)) for item in value]
            elif inner[0] in ("string", "wstring"):
                kwargs[name] = [str(item) for item in value]
            elif isinstance(value, (bytes, bytearray)):
                kwargs[name] = np.frombuffer(bytes(value), dtype=np.uint8).copy()
            else:
                kwargs[name] = np.asarray(value, dtype=_NUMPY_TYPES.get(inner[0], np.float64))
        else:
            kwargs[name] = _base_value(value)
    return TYPESTORE.types[msgtype](**kwargs)


#: The per-quantity topics and, after the sample's time ``t``, the channels each one's message
#: carries, in the order :func:`quantity_message` takes them.
QUANTITY_FIELDS: dict[str, tuple[str, ...]] = {
    "pressure_angle": ("pressure_angle",),
    "contact_ratio": ("contact_ratio",),
    "mesh_deformation": ("mesh_deformation",),
    "accel": ("accel_r", "accel_t", "dtheta1"),
    "accel_housing": ("accel_housing_x", "accel_housing_y"),
    "joint_states": ("theta1", "theta2", "dtheta1", "dtheta2", "drive_torque", "brake_torque"),
}

#: The rows :func:`quantity_messages` reads.
QUANTITY_ROWS: tuple[int, ...] = tuple(dict.fromkeys(
    INDEX[name] for name in ("t", *(field for fields in QUANTITY_FIELDS.values() for field in fields))
))


def quantity_message(key: str, t: float, values: Sequence[float]) -> Any:
    """The message of the per-quantity topic ``key`` for a sample at ``t`` (s) whose channels
    :data:`QUANTITY_FIELDS` names have ``values``; ``~/joint_states``' effort is the drive
    torque on the pinion and the brake torque on the gear."""
    if key == "accel":
        return imu_msg(t, values[0], values[1], values[2])
    if key == "accel_housing":
        return imu_msg(t, values[0], values[1], 0.0, HOUSING_FRAME)
    if key == "joint_states":
        return joint_state_msg(t, values[0:2], values[2:4], values[4:6])
    return float64_msg(values[0])


def quantity_messages(data: np.ndarray, column: int) -> dict[str, Any]:
    """The per-quantity topics' messages for one sample (``data[:, column]``) of a sample block
    ``data[channel, sample]``."""
    s = data[:, column]
    t = float(s[INDEX["t"]])
    return {
        key: quantity_message(key, t, [s[INDEX[name]] for name in fields]) for key, fields in QUANTITY_FIELDS.items()
    }


def resolve_topic(name: str, node_name: str = NODE_NAME, namespace: str = "/") -> str:
    """A ROS topic name made absolute: ``~/x`` -> ``/<ns>/<node>/x``, ``x`` -> ``/<ns>/x``."""
    ns = "/" + namespace.strip("/") if namespace.strip("/") else ""
    if name.startswith("~"):
        rest = name[1:].lstrip("/")
        return f"{ns}/{node_name}/{rest}" if rest else f"{ns}/{node_name}"
    if name.startswith("/"):
        return name
    return f"{ns}/{name}"


__all__ = [
    "CHANNELS_LABEL",
    "ERROR",
    "HARDWARE_ID",
    "JOINT_NAMES",
    "MESSAGE_TYPES",
    "NODE_NAME",
    "OK",
    "QUANTITY_FIELDS",
    "QUANTITY_ROWS",
    "SAMPLES_LABEL",
    "SENSOR_FRAME",
    "TOPICS",
    "TYPESTORE",
    "WARN",
    "QosProfile",
    "TopicSpec",
    "clock_msg",
    "diagnostic_values",
    "diagnostics_msg",
    "events_msg",
    "events_of",
    "float64_msg",
    "from_fields",
    "header",
    "imu_msg",
    "joint_state_msg",
    "message_definition",
    "quantity_message",
    "quantity_messages",
    "resolve_topic",
    "signals_array_msg",
    "signals_block",
    "signals_msg",
    "signals_rows",
    "time_msg",
    "time_to_seconds",
    "type_hash",
]
