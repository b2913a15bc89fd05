"""The ``dds`` transport: Cyclone DDS (the ``cyclonedds`` package) with ROS 2's conventions.

What a ROS 2 Jazzy graph on rmw_cyclonedds_cpp expects, and what this module does:

- topic ``/a/b`` is the DDS topic ``rt/a/b``; ``~/x`` is the node's private ``/<node>/x``;
- type ``pkg/msg/T`` is the DDS type ``pkg::msg::dds_::T_``: a keyless, final struct with the
  fields of the Jazzy ``.msg`` file in their order (the IDL structs below), sent as XCDR1
  (plain CDR, encapsulation ``CDR_LE``);
- QoS as the rclpy side asks for (reliable, volatile, keep-last with the topic's depth, or
  keep-all for ``~/torque_cmd``);
- participant USER_DATA ``enclave=/;`` and endpoint USER_DATA ``typehash=RIHS01_<hex>;``
  (the RIHS01 hash of the Jazzy definition, from the rosbags type store), and the node's
  entities announced on ``ros_discovery_info``, so ``ros2 node list`` shows the node;
- domain from ``ROS_DOMAIN_ID``; ``ROS_AUTOMATIC_DISCOVERY_RANGE`` / ``ROS_LOCALHOST_ONLY``
  as rmw_cyclonedds applies them (:mod:`gear_rig_sim.ros.transport.discovery`).

Callbacks run on the thread that calls :meth:`DdsTransport.spin`: timers on the monotonic
clock and subscriptions through one wait set.

This module must not use ``from __future__ import annotations``: cyclonedds reads the IDL
structs' annotations at run time.
"""

import logging
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Optional

import numpy as np
from cyclonedds._clayer import ddspy_take, ddspy_write
from cyclonedds.core import DDSException, GuardCondition, InstanceState, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import Domain, DomainParticipant
from cyclonedds.idl import IdlStruct
from cyclonedds.idl.annotations import final
from cyclonedds.idl.types import array, byte, float64, int32, sequence, uint8, uint32
from cyclonedds.pub import DataWriter
from cyclonedds.pub import Publisher as DdsPublisher
from cyclonedds.qos import Policy, Qos
from cyclonedds.sub import DataReader, Subscriber
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from gear_rig_sim.errors import TransportError
from gear_rig_sim.messages.interface import NODE_NAME, TOPICS, TYPESTORE, QosProfile, TopicSpec, from_fields, type_hash
from gear_rig_sim.model.params import Parameters, check_names
from gear_rig_sim.ros import qos_overrides
from gear_rig_sim.ros.transport.base import (
    RCL_NODE_PARAMETERS,
    Callback,
    ParameterHandler,
    resolve_topic,
    wait_in_turn,
)
from gear_rig_sim.ros.transport.discovery import cyclone_config, domain_id
from gear_rig_sim.ros.transport.ros_args import parse_ros_args, read_params_file
from gear_rig_sim.ros.transport.timers import SteadyTimer, TimerSchedule

# --- IDL structs: the Jazzy .msg files, field for field --------------------------------------


@final
@dataclass
class Time(IdlStruct, typename="builtin_interfaces::msg::dds_::Time_"):
    sec: int32 = 0
    nanosec: uint32 = 0


@final
@dataclass
class Header(IdlStruct, typename="std_msgs::msg::dds_::Header_"):
    stamp: Time = field(default_factory=Time)
    frame_id: str = ""


@final
@dataclass
class Float64(IdlStruct, typename="std_msgs::msg::dds_::Float64_"):
    data: float64 = 0.0


@final
@dataclass
class MultiArrayDimension(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayDimension_"):
    label: str = ""
    size: uint32 = 0
    stride: uint32 = 0


@final
@dataclass
class MultiArrayLayout(IdlStruct, typename="std_msgs::msg::dds_::MultiArrayLayout_"):
    dim: sequence[MultiArrayDimension] = field(default_factory=list)
    data_offset: uint32 = 0


@final
@dataclass
class Float64MultiArray(IdlStruct, typename="std_msgs::msg::dds_::Float64MultiArray_"):
    layout: MultiArrayLayout = field(default_factory=MultiArrayLayout)
    data: sequence[float64] = field(default_factory=list)


@final
@dataclass
class Quaternion(IdlStruct, typename="geometry_msgs::msg::dds_::Quaternion_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0
    w: float64 = 1.0


@final
@dataclass
class Vector3(IdlStruct, typename="geometry_msgs::msg::dds_::Vector3_"):
    x: float64 = 0.0
    y: float64 = 0.0
    z: float64 = 0.0


@final
@dataclass
class Imu(IdlStruct, typename="sensor_msgs::msg::dds_::Imu_"):
    header: Header = field(default_factory=Header)
    orientation: Quaternion = field(default_factory=Quaternion)
    orientation_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)
    angular_velocity: Vector3 = field(default_factory=Vector3)
    angular_velocity_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)
    linear_acceleration: Vector3 = field(default_factory=Vector3)
    linear_acceleration_covariance: array[float64, 9] = field(default_factory=lambda: [0.0] * 9)


@final
@dataclass
class JointState(IdlStruct, typename="sensor_msgs::msg::dds_::JointState_"):
    header: Header = field(default_factory=Header)
    name: sequence[str] = field(default_factory=list)
    position: sequence[float64] = field(default_factory=list)
    velocity: sequence[float64] = field(default_factory=list)
    effort: sequence[float64] = field(default_factory=list)


@final
@dataclass
class Clock(IdlStruct, typename="rosgraph_msgs::msg::dds_::Clock_"):
    clock: Time = field(default_factory=Time)


@final
@dataclass
class KeyValue(IdlStruct, typename="diagnostic_msgs::msg::dds_::KeyValue_"):
    key: str = ""
    value: str = ""


@final
@dataclass
class DiagnosticStatus(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticStatus_"):
    level: byte = 0
    name: str = ""
    message: str = ""
    hardware_id: str = ""
    values: sequence[KeyValue] = field(default_factory=list)


@final
@dataclass
class DiagnosticArray(IdlStruct, typename="diagnostic_msgs::msg::dds_::DiagnosticArray_"):
    header: Header = field(default_factory=Header)
    status: sequence[DiagnosticStatus] = field(default_factory=list)


@final
@dataclass
class Gid(IdlStruct, typename="rmw_dds_common::msg::dds_::Gid_"):
    data: array[uint8, 16] = field(default_factory=lambda: [0] * 16)


@final
@dataclass
class NodeEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::NodeEntitiesInfo_"):
    node_namespace: str = ""
    node_name: str = ""
    reader_gid_seq: sequence[Gid] = field(default_factory=list)
    writer_gid_seq: sequence[Gid] = field(default_factory=list)


@final
@dataclass
class ParticipantEntitiesInfo(IdlStruct, typename="rmw_dds_common::msg::dds_::ParticipantEntitiesInfo_"):
    gid: Gid = field(default_factory=Gid)
    node_entities_info_seq: sequence[NodeEntitiesInfo] = field(default_factory=list)


@final
@dataclass
class Log(IdlStruct, typename="rcl_interfaces::msg::dds_::Log_"):
    stamp: Time = field(default_factory=Time)
    level: uint8 = 0
    name: str = ""
    msg: str = ""
    file: str = ""
    function: str = ""
    line: uint32 = 0


#: ROS 2 type name -> IDL struct.
IDL_TYPES: dict[str, type[IdlStruct]] = {
    "builtin_interfaces/msg/Time": Time,
    "std_msgs/msg/Header": Header,
    "std_msgs/msg/Float64": Float64,
    "std_msgs/msg/MultiArrayDimension": MultiArrayDimension,
    "std_msgs/msg/MultiArrayLayout": MultiArrayLayout,
    "std_msgs/msg/Float64MultiArray": Float64MultiArray,
    "geometry_msgs/msg/Quaternion": Quaternion,
    "geometry_msgs/msg/Vector3": Vector3,
    "sensor_msgs/msg/Imu": Imu,
    "sensor_msgs/msg/JointState": JointState,
    "rosgraph_msgs/msg/Clock": Clock,
    "diagnostic_msgs/msg/KeyValue": KeyValue,
    "diagnostic_msgs/msg/DiagnosticStatus": DiagnosticStatus,
    "diagnostic_msgs/msg/DiagnosticArray": DiagnosticArray,
    "rmw_dds_common/msg/Gid": Gid,
    "rmw_dds_common/msg/NodeEntitiesInfo": NodeEntitiesInfo,
    "rmw_dds_common/msg/ParticipantEntitiesInfo": ParticipantEntitiesInfo,
    "rcl_interfaces/msg/Log": Log,
}

DISCOVERY_TOPIC = "ros_discovery_info"
DISCOVERY_TYPE = "rmw_dds_common/msg/ParticipantEntitiesInfo"
#: ``/rosout``: what rcl publishes a node's log lines on, with rcl's QoS (reliable, transient
#: local, keep last 1000; the 10 s lifespan is left out: Cyclone's Python API has no writer
#: lifespan that rmw_cyclonedds matches on).
ROSOUT_TOPIC = "rt/rosout"
ROSOUT_TYPE = "rcl_interfaces/msg/Log"
ROSOUT_QOS = QosProfile(depth=1000, transient_local=True)


def dds_type_name(msgtype: str) -> str:
    """``pkg/msg/T`` -> ``pkg::msg::dds_::T_`` (ROS 2's DDS type name)."""
    package, kind, name = msgtype.split("/")
    return f"{package}::{kind}::dds_::{name}_"


def dds_topic_name(ros_name: str, node_name: str = NODE_NAME, namespace: str = "/") -> str:
    """A ROS topic name as its DDS topic: ``~/x`` -> ``rt/<ns>/<node>/x``."""
    return "rt" + resolve_topic(ros_name, node_name, namespace)


# --- conversion between rosbags values and IDL structs ---------------------------------------

_NODETYPE_BASE, _NODETYPE_NAME, _NODETYPE_ARRAY, _NODETYPE_SEQUENCE = 1, 2, 3, 4
_FLOAT_TYPES = ("float32", "float64")


def _fields(msgtype: str) -> list[tuple[str, int, Any]]:
    """(name, node type, detail) of each field of a type store definition, in order."""
    return [(name, int(desc[0]), desc[1]) for name, desc in TYPESTORE.fielddefs[msgtype][1]]


def _plain(value: Any, basetype: str) -> Any:
    if basetype in _FLOAT_TYPES:
        return float(value)
    if basetype in ("string", "wstring"):
        return str(value)
    if basetype == "bool":
        return bool(value)
    return int(value)


def _list_to_idl(values: Any, inner: tuple[int, Any]) -> list[Any]:
    kind, detail = int(inner[0]), inner[1]
    if kind == _NODETYPE_NAME:
        return [to_idl(item, detail) for item in values]
    basetype = detail[0]
    if isinstance(values, np.ndarray):
        return list(values.tolist())  # numpy scalars are not accepted by the IDL serializer
    return [_plain(item, basetype) for item in values]


def to_idl(msg: Any, msgtype: str) -> IdlStruct:
    """A rosbags Jazzy message value as the matching IDL struct (numpy arrays -> lists)."""
    kwargs: dict[str, Any] = {}
    for name, kind, detail in _fields(msgtype):
        value = getattr(msg, name)
        if kind == _NODETYPE_BASE:
            kwargs[name] = _plain(value, detail[0])
        elif kind == _NODETYPE_NAME:
            kwargs[name] = to_idl(value, detail)
        else:
            kwargs[name] = _list_to_idl(value, detail[0])
    return IDL_TYPES[msgtype](**kwargs)


def from_idl(obj: Any, msgtype: str) -> Any:
    """An IDL struct as the rosbags Jazzy message value (numeric sequences -> numpy arrays)."""
    return from_fields(obj, msgtype)


def encode(msg: Any, msgtype: str) -> bytes:
    """The sample bytes the DDS writer sends: CDR of ``msg``, padded to 4 bytes as cyclonedds pads.

    rosbags' serializer writes numpy arrays with one copy; the wire tests check that its bytes
    equal those of the IDL struct (:func:`to_idl`) for every type, so either may produce them.
    """
    return padded(bytes(TYPESTORE.serialize_cdr(msg, msgtype)))


def padded(data: bytes) -> bytes:
    """CDR bytes padded to a multiple of 4 bytes, as cyclonedds pads a sample."""
    return data.ljust((len(data) + 3) & ~3, b"\0")


def decode(data: bytes, msgtype: str) -> Any:
    """A received sample's bytes as the rosbags value (numeric sequences as numpy arrays)."""
    return TYPESTORE.deserialize_cdr(data, msgtype)


# --- QoS ---------------------------------------------------------------------------------------


def user_data(msgtype: str) -> bytes:
    """Endpoint USER_DATA as rmw_cyclonedds (Jazzy) writes it: ``typehash=RIHS01_<hex>;``."""
    return f"typehash={type_hash(msgtype)};".encode("ascii")


def endpoint_qos(profile: QosProfile, msgtype: str) -> Qos:
    """The DDS QoS of a ROS publisher or subscription with ``profile``."""
    reliability = (
        Policy.Reliability.Reliable(max_blocking_time=duration(milliseconds=100))
        if profile.reliable
        else Policy.Reliability.BestEffort
    )
    durability = Policy.Durability.TransientLocal if profile.transient_local else Policy.Durability.Volatile
    history = Policy.History.KeepAll if profile.keep_all else Policy.History.KeepLast(depth=profile.depth)
    policies = [
        reliability,
        durability,
        history,
        Policy.DataRepresentation(use_cdrv0_representation=True),
        Policy.Userdata(data=user_data(msgtype)),
    ]
    if profile.transient_local:
        # what a late-joining reader gets is the durability service's history (Cyclone keeps
        # only the last sample by default): the topic's own, as rmw_cyclonedds sets it
        policies.append(Policy.DurabilityService(
            cleanup_delay=0, history=history, max_samples=-1, max_instances=-1, max_samples_per_instance=-1,
        ))
    return Qos(*policies)


# --- domains are per process and per id, like rmw_cyclonedds' -------------------------------

_DOMAINS: dict[int, tuple[Domain, str, int]] = {}
_DOMAINS_LOCK = threading.Lock()


def _acquire_domain(did: int, config: str) -> None:
    with _DOMAINS_LOCK:
        if did in _DOMAINS:
            domain, existing, count = _DOMAINS[did]
            if existing != config:
                raise TransportError(
                    f"DDS domain {did} already exists in this process with another configuration"
                )
            _DOMAINS[did] = (domain, existing, count + 1)
            return
        try:
            domain = Domain(did, config or None)
        except DDSException as exc:
            raise TransportError(f"cannot create DDS domain {did}: {exc}") from exc
        _DOMAINS[did] = (domain, config, 1)


def _release_domain(did: int) -> None:
    with _DOMAINS_LOCK:
        if did not in _DOMAINS:
            return
        domain, config, count = _DOMAINS[did]
        if count > 1:
            _DOMAINS[did] = (domain, config, count - 1)
        else:
            del _DOMAINS[did]
            domain.__del__()


# --- the transport -----------------------------------------------------------------------------


class RosoutHandler(logging.Handler):
    """Publishes the node logger's records on ``/rosout`` as rcl_interfaces/msg/Log, as rcl does
    for a ROS 2 node (a write that fails is dropped, not logged: that would recurse)."""

    def __init__(self, writer: DataWriter) -> None:
        super().__init__()
        self._writer = writer
        self._log = TYPESTORE.types[ROSOUT_TYPE]
        self._time = TYPESTORE.types["builtin_interfaces/msg/Time"]

    def emit(self, record: logging.LogRecord) -> None:
        try:
            seconds = int(record.created)
            msg = self._log(
                stamp=self._time(sec=seconds, nanosec=int((record.created - seconds) * 1e9)),
                level=min(max(record.levelno // 10 * 10, 10), 50), name=record.name, msg=record.getMessage(),
                file=record.pathname, function=record.funcName, line=record.lineno,
            )
            ddspy_write(self._writer._ref, padded(bytes(TYPESTORE.serialize_cdr(msg, ROSOUT_TYPE))))
        except Exception:  # noqa: BLE001 - a log line must never take the rig down
            self.handleError(record)


class DdsPublisherHandle:
    """Publishes rosbags message values on one DDS writer."""

    def __init__(self, writer: DataWriter, msgtype: str, logger: logging.Logger) -> None:
        self._writer = writer
        self._msgtype = msgtype
        self._logger = logger
        self.failures = 0  #: writes the middleware refused (logged)

    def wait_for_acks(self, timeout: float) -> bool:
        """Wait up to ``timeout`` s until every reliable reader has acknowledged the writes."""
        try:
            return bool(self._writer.wait_for_acks(duration(seconds=timeout)))
        except (DDSException, AttributeError):
            # cyclonedds 11.0.1 raises AttributeError (Exception.DDS_RETCODE_TIMEOUT) on a timeout
            return False

    def publish(self, msg: Any) -> None:
        """Serialize and write one message (what ``DataWriter.write`` does, minus its slow
        per-element serializer for long arrays)."""
        self.publish_cdr(bytes(TYPESTORE.serialize_cdr(msg, self._msgtype)))

    def publish_cdr(self, data: bytes) -> None:
        """Write one message already serialized as CDR."""
        ret = ddspy_write(self._writer._ref, padded(data))
        if ret < 0:
            self.failures += 1
            exc = DDSException(ret, "write")
            self._logger.warning(f"DDS write on {self._writer.topic.name} failed: {exc}")


@dataclass
class _Subscription:
    reader: DataReader
    condition: ReadCondition
    msgtype: str
    callback: Callback


class DdsTransport:
    """One ROS 2 node on Cyclone DDS.

    Args:
        node_name: the node's name (private topics ``~/x`` live under it).
        namespace: the node's namespace.
        ros_domain_id: the DDS domain; default ``ROS_DOMAIN_ID`` (0 if unset).
        config: Cyclone DDS configuration (XML or URIs, comma separated); default the discovery
            range fragment followed by ``CYCLONEDDS_URI``, as rmw_cyclonedds builds it.
        announce: publish the node's entities on ``ros_discovery_info``.
        args: the process's command line; its ``--ros-args`` (:mod:`.ros_args`) rename the
            node, set its namespace, remap topics and override parameters, as rcl does.
        defaults: accepted for the rclpy side's signature (parameters come from
            :meth:`parameters`).
    """

    name = "dds"

    def __init__(
        self,
        node_name: str = NODE_NAME,
        namespace: str = "/",
        ros_domain_id: Optional[int] = None,
        config: Optional[str] = None,
        announce: bool = True,
        args: Optional[Sequence[str]] = None,
        defaults: Optional[Parameters] = None,
    ) -> None:
        self._ros_args = parse_ros_args(args or ())
        self.node_name = self._ros_args.node_name or node_name
        self.namespace = self._ros_args.namespace or namespace
        given = self._ros_parameter_values()
        endpoints = [(self.resolve(spec.name), "subscription" if spec.incoming else "publisher")
                     for spec in TOPICS.values()]
        self._qos_overrides = qos_overrides.check(
            {name: value for name, value in given.items() if qos_overrides.is_override(name)}, endpoints
        )
        self.domain_id = domain_id() if ros_domain_id is None else ros_domain_id
        self._config = cyclone_config() if config is None else config
        self._logger = logging.getLogger(self.node_name)
        level = self._ros_args.log_levels.get(self.node_name, self._ros_args.log_levels.get(""))
        if level is not None:
            self._logger.setLevel(level)
        _acquire_domain(self.domain_id, self._config)
        self._closed = False
        try:
            self._participant = DomainParticipant(
                self.domain_id, qos=Qos(Policy.Userdata(data=b"enclave=/;"))
            )
        except DDSException as exc:
            _release_domain(self.domain_id)
            raise TransportError(f"cannot join DDS domain {self.domain_id}: {exc}") from exc
        self._publisher = DdsPublisher(self._participant)
        self._subscriber = Subscriber(self._participant)
        self._topics: dict[str, Topic] = {}
        self._waitset = WaitSet(self._participant)
        self._guard = GuardCondition(self._participant)
        self._waitset.attach(self._guard)
        self._stop = threading.Event()
        self._timers = TimerSchedule()
        self._pending = True  # whether a reader may hold samples (the last wait was not a timeout)
        self._subscriptions: list[_Subscription] = []
        self._publishers: list[DdsPublisherHandle] = []
        self._writer_gids: list[bytes] = []
        self._reader_gids: list[bytes] = []
        self._discovery: Optional[DataWriter] = None
        self._rosout: Optional[RosoutHandler] = None
        if announce:
            self._discovery = self._writer(DISCOVERY_TOPIC, DISCOVERY_TYPE, QosProfile(depth=1, transient_local=True))
            if self._ros_args.rosout:
                rosout = self._writer(ROSOUT_TOPIC, ROSOUT_TYPE, ROSOUT_QOS)
                self._writer_gids.append(rosout.guid.bytes)
                self._rosout = RosoutHandler(rosout)
                self._logger.addHandler(self._rosout)
            self._announce()

    # --- endpoints --------------------------------------------------------------------------
    @property
    def logger(self) -> logging.Logger:
        """The node's logger (``gear_rig_sim.<node>``)."""
        return self._logger

    @property
    def participant(self) -> DomainParticipant:
        """The DDS participant (for tests and tools)."""
        return self._participant

    def _topic(self, dds_name: str, msgtype: str) -> Topic:
        if dds_name not in self._topics:
            self._topics[dds_name] = Topic(self._participant, dds_name, IDL_TYPES[msgtype])
        return self._topics[dds_name]

    def _qos(self, topic: TopicSpec, entity: str) -> QosProfile:
        """The topic's QoS with this node's ``qos_overrides.*`` for ``entity`` applied."""
        return qos_overrides.applied(topic.qos, self._qos_overrides, self.resolve(topic.name), entity)

    def _writer(self, dds_name: str, msgtype: str, profile: QosProfile) -> DataWriter:
        writer = DataWriter(self._publisher, self._topic(dds_name, msgtype), qos=endpoint_qos(profile, msgtype))
        return writer

    @property
    def node_path(self) -> str:
        """The node's fully qualified name, e.g. ``/gear_rig``."""
        return resolve_topic("~", self.node_name, self.namespace)

    def resolve(self, ros_name: str) -> str:
        """A topic name as rcl resolves it for this node (namespace, ``~``, ``--ros-args -r``)."""
        resolved = resolve_topic(ros_name, self.node_name, self.namespace)
        for node, source, target in self._ros_args.remaps:
            if node in (None, self.node_name) and resolve_topic(source, self.node_name, self.namespace) == resolved:
                return resolve_topic(target, self.node_name, self.namespace)
        return resolved

    def topic_name(self, ros_name: str) -> str:
        """The DDS topic of a ROS topic name of this node."""
        return "rt" + self.resolve(ros_name)

    def create_publisher(self, topic: TopicSpec) -> DdsPublisherHandle:
        """A publisher for ``topic`` with its QoS and type hash."""
        writer = self._writer(self.topic_name(topic.name), topic.msgtype, self._qos(topic, "publisher"))
        self._writer_gids.append(writer.guid.bytes)
        self._announce()
        handle = DdsPublisherHandle(writer, topic.msgtype, self._logger)
        self._publishers.append(handle)  # the node owns its publishers, as in rclpy
        return handle

    def create_subscription(self, topic: TopicSpec, callback: Callback) -> None:
        """Call ``callback(msg)`` (a rosbags value) from :meth:`spin` for each sample received."""
        dds_topic = self._topic(self.topic_name(topic.name), topic.msgtype)
        qos = endpoint_qos(self._qos(topic, "subscription"), topic.msgtype)
        reader = DataReader(self._subscriber, dds_topic, qos=qos)
        condition = ReadCondition(reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        self._waitset.attach(condition)
        self._subscriptions.append(_Subscription(reader, condition, topic.msgtype, callback))
        self._pending = True
        self._reader_gids.append(reader.guid.bytes)
        self._announce()

    def _announce(self) -> None:
        """Tell ROS 2 graphs which node owns this participant's endpoints."""
        if self._discovery is None:
            return
        node = NodeEntitiesInfo(
            node_namespace=self.namespace,
            node_name=self.node_name,
            reader_gid_seq=[Gid(list(gid)) for gid in self._reader_gids],
            writer_gid_seq=[Gid(list(gid)) for gid in self._writer_gids],
        )
        info = ParticipantEntitiesInfo(gid=Gid(list(self._participant.guid.bytes)), node_entities_info_seq=[node])
        self._discovery.write(info)

    def _ros_parameter_values(self) -> dict[str, Any]:
        """The ``--ros-args`` params files' values for this node, then the ``-p`` values."""
        values: dict[str, Any] = {}
        for path in self._ros_args.params_files:
            values.update(read_params_file(path, self.node_path))
        values.update(self._ros_args.parameters)
        return values

    def parameters(self, defaults: Parameters) -> Parameters:
        """``defaults`` with the ``--ros-args`` params files and ``-p`` values applied (plain DDS
        has no parameter services, so they do not change while the node runs; the QoS
        overrides among them were applied to the endpoints)."""
        overrides = {name: value for name, value in self._ros_parameter_values().items()
                     if not qos_overrides.is_override(name) and name not in RCL_NODE_PARAMETERS}
        check_names(overrides, f"ROS parameter of node {self.node_path}")
        return defaults.with_overrides(overrides) if overrides else defaults

    def on_parameter_change(self, handler: ParameterHandler) -> None:
        """Nothing changes parameters at run time on this side."""

    # --- timers and the loop ----------------------------------------------------------------
    def now(self) -> float:
        """The monotonic clock, s."""
        return time.monotonic()

    def create_timer(self, period: float, callback: Callable[[], None]) -> SteadyTimer:
        """Call ``callback()`` every ``period`` s from :meth:`spin`."""
        return self._timers.add(period, callback)

    def _take_all(self) -> None:
        mask = SampleState.Any | ViewState.Any | InstanceState.Any
        for sub in self._subscriptions:
            while True:
                samples = ddspy_take(sub.reader._ref, mask, 64)  # (bytes, info) pairs, as DataReader.take
                if isinstance(samples, int):
                    raise TransportError(f"DDS take on {sub.reader.topic.name} failed: {DDSException(samples, 'take')}")
                if not samples:
                    break
                for data, info in samples:
                    if info.valid_data:
                        sub.callback(decode(data, sub.msgtype))

    def spin_once(self, timeout: float) -> None:
        """Run due timers and received messages, waiting up to ``timeout`` s for work."""
        self._timers.run_due()
        if self._pending:
            self._take_all()
        wait = self._timers.wait_time(timeout)
        if wait > 0.0 and not self._stop.is_set():
            # the guard, once set by a stop, stays set: no reset; a reader's condition stays
            # triggered while it holds samples, so a timeout means there is nothing to take
            self._pending = self._waitset.wait(int(wait * 1e9)) > 0
        else:
            self._pending = True

    def spin(self) -> None:
        """Run callbacks until :meth:`request_stop`."""
        while not self._stop.is_set():
            self.spin_once(0.1)

    def request_stop(self) -> None:
        """Make :meth:`spin` return (safe from signal handlers and other threads)."""
        self._stop.set()
        self._guard.set(True)

    @property
    def stopping(self) -> bool:
        """Whether a stop was requested."""
        return self._stop.is_set()

    def shutdown(self) -> None:
        """Wait (at most :data:`FLUSH_TIMEOUT` s) until reliable readers have acknowledged what
        was published, then delete the participant (and with it every endpoint); harmless to
        repeat."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        if self._rosout is not None:
            self._logger.removeHandler(self._rosout)
        wait_in_turn(handle.wait_for_acks for handle in self._publishers)
        self._timers.clear()
        self._subscriptions.clear()
        self._publishers.clear()
        self._participant.__del__()  # cyclonedds has no public delete; this deletes the tree
        _release_domain(self.domain_id)

    def __enter__(self) -> "DdsTransport":
        return self

    def __exit__(self, *exc: object) -> None:
        self.shutdown()


__all__ = [
    "IDL_TYPES",
    "DdsPublisherHandle",
    "DdsTransport",
    "dds_topic_name",
    "dds_type_name",
    "decode",
    "encode",
    "endpoint_qos",
    "from_idl",
    "to_idl",
    "user_data",
]
