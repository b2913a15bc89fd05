"""The ``rclpy`` transport: a real ``rclpy.node.Node`` named ``gear_rig`` (ROS 2 Jazzy).

Named ``rclpy_backend`` rather than ``rclpy``: a module named ``rclpy`` in this folder
would be found instead of the real ``rclpy`` by any code run with this folder on ``sys.path``.

- **Context.** The node lives in a private :class:`rclpy.context.Context`, initialised with
  the node's ``--ros-args`` (params file, ``-p``, remapping, ``__ns``, ``__node``) and without
  rclpy's signal handlers: the rig stops itself on SIGINT/SIGTERM, publishing its last block.
  Errors of ``rclpy.init`` and of the parameter overrides become a :class:`ConfigError`.
- **Parameters.** Every entry of :data:`gear_rig_sim.model.params.SCHEMA` is declared under its
  dotted name with the type of its default; ``ros2 param describe`` shows unit, source and rule,
  the range the schema bounds give (``floating_point_range``/``integer_range``; the drive
  torques within ±``load.max_torque``), and ``read_only`` for what cannot change while the rig
  runs (everything but :data:`~gear_rig_sim.model.params.LIVE_PARAMETERS`). An integer given for
  a floating-point parameter (``-p load.drive_torque:=20``, ``ros2 param set ... 25``) is taken
  as that double. A change is validated as a whole parameter set, then offered to the rig.
- **QoS overrides.** Every publisher and subscription takes ROS 2's
  ``qos_overrides.<topic>.<publisher|subscription>.<reliability|durability|history|depth>``
  (rclpy's ``QoSOverridingOptions``), checked first by :mod:`gear_rig_sim.ros.qos_overrides`.
- **Messages.** Publishers send the CDR bytes of the rosbags Jazzy type store (the same bytes
  the ``dds`` side and the recorder write); subscriptions are raw and decoded by rosbags. No
  conversion to rclpy's message classes happens on the hot path.
- **Managed node.** With ``lifecycle=True`` the node is an rclpy ``LifecycleNode``
  (:class:`GearRigLifecycleNode`, the ``lifecycle_msgs`` services ``~/change_state``,
  ``~/get_state``, ...); its transitions are handed to the handler of :meth:`RclpyTransport.on_transition`
  (:class:`gear_rig_sim.ros.lifecycle.ManagedRig`), and :meth:`RclpyTransport.destroy_endpoints`
  removes the publishers and subscriptions again on cleanup.
- **Threads.** :meth:`RclpyTransport.spin` runs the timers on the calling thread (the steady
  clock, :mod:`.timers`) while a single-threaded executor on a second thread serves the
  subscriptions and the parameter services; :meth:`spin` joins that thread before it returns,
  so the rig's last tick and diagnostics never race an executor callback, and the node is
  destroyed with no callback in flight.
"""

from __future__ import annotations

import os
import tempfile
import threading
from collections.abc import Callable, Iterator, Mapping, Sequence
from contextlib import contextmanager, suppress
from typing import Any

import rclpy
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult
from rclpy.context import Context
from rclpy.duration import Duration
from rclpy.exceptions import ParameterException, ROSInterruptException
from rclpy.executors import (
    ConditionReachedException,
    ExternalShutdownException,
    ShutdownException,
    SingleThreadedExecutor,
    TimeoutException,
)
from rclpy.lifecycle import LifecycleNodeMixin, LifecycleState, TransitionCallbackReturn
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher as RosPublisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.qos_overriding_options import QoSOverridingOptions, QoSPolicyKind
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription as RosSubscription

from gear_rig_sim.errors import ConfigError, TransportError
from gear_rig_sim.messages.interface import NODE_NAME, TOPICS, TYPESTORE, QosProfile, TopicSpec
from gear_rig_sim.model.params import LIVE_PARAMETERS, SCHEMA, Parameters, check_names, default_params, from_flat
from gear_rig_sim.model.schema import Spec
from gear_rig_sim.ros import qos_overrides
from gear_rig_sim.ros.transport.base import (
    RCL_NODE_PARAMETERS,
    Callback,
    ParameterHandler,
    TransitionHandler,
    wait_in_turn,
)
from gear_rig_sim.ros.transport.ros_args import params_files_in, read_params_file
from gear_rig_sim.ros.transport.timers import SteadyTimer, TimerSchedule


def ros_qos(profile: QosProfile) -> QoSProfile:
    """The rclpy QoS of a topic (the same policies the ``dds`` side sets)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_ALL if profile.keep_all else HistoryPolicy.KEEP_LAST,
        depth=profile.depth,
        reliability=ReliabilityPolicy.RELIABLE if profile.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if profile.transient_local else DurabilityPolicy.VOLATILE,
    )


def message_class(msgtype: str) -> Any:
    """The generated rclpy class of ``pkg/msg/Name`` (imports ``pkg.msg``)."""
    package, kind, name = msgtype.split("/")
    module = __import__(f"{package}.{kind}", fromlist=[name])
    return getattr(module, name)


@contextmanager
def _stderr_held_back() -> Iterator[None]:
    """Hold back what C code writes to stderr in the block (rcl logs an ERROR line of its own
    before it fails): written out if the block succeeds, dropped if it raises, since the
    caller then reports the failure in its own words."""
    saved = os.dup(2)
    with tempfile.TemporaryFile() as held:
        os.dup2(held.fileno(), 2)
        try:
            yield
        finally:
            os.dup2(saved, 2)
            os.close(saved)
        held.seek(0)
        os.write(2, held.read())


#: The QoS policies every endpoint lets ``qos_overrides.*`` change.
OVERRIDABLE = QoSOverridingOptions(
    policy_kinds=(QoSPolicyKind.RELIABILITY, QoSPolicyKind.DURABILITY, QoSPolicyKind.HISTORY, QoSPolicyKind.DEPTH)
)
#: The torques bounded by ``load.max_torque`` (their range is ± its value at start).
_TORQUES = ("load.drive_torque", "profile.torque")
#: Longest wait of the executor thread for work, s. A stop ends the wait at once
#: (:meth:`RclpyTransport.request_stop`, a context shut down); an idle ``spin_once`` costs
#: about 1 ms of CPU (its wait set is rebuilt), so waking ten times a second took 1 % of a core.
EXECUTOR_WAIT = 1.0
_FLOAT_MAX = 1.7976931348623157e308
_INT_MAX = 2**63 - 1


def descriptor(key: str, spec: Spec, max_torque: float) -> ParameterDescriptor:
    """The ROS descriptor of one schema entry: description with unit and source, the rule,
    the range of its bounds, read-only unless it may change while the rig runs."""
    unit = f" [{spec.unit}]" if spec.unit else ""
    live = key in LIVE_PARAMETERS
    note = "" if live else "; read-only while the rig runs (restart it to change)"
    found = ParameterDescriptor(
        name=key, description=f"{spec.doc}{unit}{note}", additional_constraints=spec.rule, read_only=not live
    )
    if isinstance(spec.default, (bool, str)):
        return found
    if isinstance(spec.default, int):
        first = int(spec.rule.partition(">=")[2]) if spec.rule.startswith("int>=") else -_INT_MAX
        last = int(spec.maximum) if spec.maximum is not None else _INT_MAX
        found.integer_range = [IntegerRange(from_value=first, to_value=last, step=1)]
        return found
    low: float = -_FLOAT_MAX
    high: float = _FLOAT_MAX
    if spec.rule in ("positive", "nonnegative", "fraction"):
        low = 0.0
    if spec.rule == "fraction":
        high = 1.0
    if spec.minimum is not None:
        low = max(low, spec.minimum)
    if spec.maximum is not None:
        high = min(high, spec.maximum)
    if key in _TORQUES:
        low, high = -max_torque, max_torque
    if (low, high) != (-_FLOAT_MAX, _FLOAT_MAX):
        found.floating_point_range = [FloatingPointRange(from_value=float(low), to_value=float(high), step=0.0)]
    return found


def _as_double(parameter: Parameter) -> Parameter:
    """An INTEGER value for a floating-point parameter, as the DOUBLE it means."""
    spec = SCHEMA.get(parameter.name)
    if spec is not None and isinstance(spec.default, float) and parameter.type_ == Parameter.Type.INTEGER:
        return Parameter(parameter.name, Parameter.Type.DOUBLE, float(parameter.value))
    return parameter


class GearRigNode(Node):
    """The ROS node: the schema's parameters, typed, described and validated on set."""

    def __init__(self, node_name: str, defaults: Mapping[str, Any], context: Context) -> None:
        super().__init__(node_name, context=context)
        # Overrides (params file, -p) are held by rclpy until declaration; integers meant as
        # doubles are fixed before the declared types are checked against them.
        overrides: dict[str, Parameter] = self._parameter_overrides
        for name, parameter in list(overrides.items()):
            overrides[name] = _as_double(parameter)
        qos = {name: p.value for name, p in overrides.items() if qos_overrides.is_override(name)}
        qos_overrides.check(qos, self.endpoints())
        unknown = {
            name: None for name in overrides if name not in RCL_NODE_PARAMETERS and not qos_overrides.is_override(name)
        }
        check_names(unknown, f"ROS parameter of node {self.get_fully_qualified_name()}")
        # the schema's own words for a bad override, before rclpy's range check at declaration
        from_flat({**defaults, **{name: p.value for name, p in overrides.items() if name in SCHEMA}})
        given = overrides.get("load.max_torque")
        max_torque = given.value if given is not None else defaults["load.max_torque"]
        for key, spec in SCHEMA.items():
            self.declare_parameter(key, defaults[key], descriptor(key, spec, float(max_torque)))
        self.handler: ParameterHandler | None = None
        self.add_pre_set_parameters_callback(lambda params: [_as_double(p) for p in params])
        self.add_on_set_parameters_callback(self._on_set_parameters)

    def endpoints(self) -> list[tuple[str, str]]:
        """(resolved topic, ``publisher`` | ``subscription``) of each of the rig's endpoints."""
        return [(self.resolve_topic_name(spec.name), "subscription" if spec.incoming else "publisher")
                for spec in TOPICS.values()]

    def values(self) -> dict[str, Any]:
        """The current parameter values by dotted name."""
        return {key: self.get_parameter(key).value for key in SCHEMA}

    def _on_set_parameters(self, parameters: list[Parameter]) -> SetParametersResult:
        changes = {p.name: p.value for p in parameters if p.name in SCHEMA}
        flat = self.values()
        flat.update(changes)
        try:
            from_flat(flat)
        except ConfigError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        reason = self.handler(changes) if self.handler is not None and changes else None
        return SetParametersResult(successful=reason is None, reason=reason or "")


class GearRigLifecycleNode(LifecycleNodeMixin, GearRigNode):
    """The managed node: :class:`GearRigNode` with rclpy's lifecycle state machine; each
    transition is handed to :attr:`transitions` (a refusal's reason fails the transition,
    which then leaves the node in the state it came from)."""

    def __init__(self, node_name: str, defaults: Mapping[str, Any], context: Context) -> None:
        GearRigNode.__init__(self, node_name, defaults, context)
        LifecycleNodeMixin.__init__(self)
        self.transitions: TransitionHandler | None = None

    def _transition(self, name: str) -> TransitionCallbackReturn:
        reason = self.transitions(name) if self.transitions is not None else None
        if reason is None:
            return TransitionCallbackReturn.SUCCESS
        self.get_logger().error(f"{name} failed: {reason}")
        return TransitionCallbackReturn.FAILURE

    def on_configure(self, state: LifecycleState) -> TransitionCallbackReturn:
        """unconfigured -> inactive."""
        return self._transition("configure")

    def on_activate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """inactive -> active."""
        return self._transition("activate")

    def on_deactivate(self, state: LifecycleState) -> TransitionCallbackReturn:
        """active -> inactive."""
        return self._transition("deactivate")

    def on_cleanup(self, state: LifecycleState) -> TransitionCallbackReturn:
        """inactive -> unconfigured."""
        return self._transition("cleanup")

    def on_shutdown(self, state: LifecycleState) -> TransitionCallbackReturn:
        """any primary state -> finalized."""
        return self._transition("shutdown")


class RclpyPublisher:
    """Publishes rosbags message values as their CDR bytes.

    The bytes go to the rcl publisher's ``publish_raw`` directly: rclpy's ``Publisher.publish``
    around it (its type checks and the handle's in-use guard) cost as much as the call itself,
    eight times a tick. The guard is not needed: the rig publishes under its tick lock, and
    :meth:`RclpyTransport.destroy_endpoints` runs only after the rig is closed.
    """

    def __init__(self, publisher: RosPublisher, msgtype: str) -> None:
        self._msgtype = msgtype
        self._publish_raw = publisher.handle.publish_raw

    def publish(self, msg: Any) -> None:
        """Serialize (rosbags) and publish one message."""
        self.publish_cdr(bytes(TYPESTORE.serialize_cdr(msg, self._msgtype)))

    def publish_cdr(self, data: bytes) -> None:
        """Publish one message already serialized as CDR."""
        self._publish_raw(data)


class RclpyTransport:
    """One ROS 2 node through rclpy.

    Args:
        node_name: the node's name (``--ros-args -r __node:=...`` renames it).
        args: the process's command line for ``rclpy.init`` (``[prog, '--ros-args', ...]``).
        defaults: parameter defaults by dotted name (e.g. a config file with ``--set``);
            ROS parameter overrides (params file, ``-p``) win over them.
        lifecycle: make the node a managed (lifecycle) node.

    Raises:
        ConfigError: bad ``--ros-args`` or parameter overrides.
    """

    name = "rclpy"

    def __init__(
        self,
        node_name: str = NODE_NAME,
        args: Sequence[str] | None = None,
        defaults: Parameters | None = None,
        lifecycle: bool = False,
    ) -> None:
        self._context = Context()
        argv = list(args) if args is not None else ["gear_rig_node"]
        for path in params_files_in(argv):  # the dds side's rules: rcl takes an empty file in silence
            read_params_file(path, f"/{node_name}")
        try:
            with _stderr_held_back():
                rclpy.init(args=argv, context=self._context, signal_handler_options=SignalHandlerOptions.NO)
        except Exception as exc:  # noqa: BLE001 - rclpy's RCLError family lives in its C extension
            self._context.try_shutdown()
            raise ConfigError("--ros-args", _init_error(exc)) from None
        flat = (defaults or default_params()).to_flat()
        try:
            node_class = GearRigLifecycleNode if lifecycle else GearRigNode
            self._node: GearRigNode = node_class(node_name, flat, self._context)
        except ParameterException as exc:
            self._context.try_shutdown()
            raise ConfigError("--ros-args", f"parameter override refused: {exc}") from None
        except BaseException:
            self._context.try_shutdown()
            raise
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self._node)
        self._timers = TimerSchedule()
        self._stop = threading.Event()
        # spin's wait between timers: an acquire with a timeout of a lock held until a stop
        # releases it (half the CPU of an Event's wait, once a tick)
        self._wake = threading.Lock()
        self._wake.acquire()
        self._closed = False
        self._executor_error: BaseException | None = None
        self._publishers: list[RosPublisher] = []
        self._subscriptions: list[RosSubscription] = []

    @property
    def node(self) -> GearRigNode:
        """The rclpy node."""
        return self._node

    @property
    def logger(self) -> Any:
        """The node's rcutils logger (``[INFO] [time] [gear_rig]: ...``, and ``/rosout``)."""
        return self._node.get_logger()

    @property
    def node_path(self) -> str:
        """The node's fully qualified name, e.g. ``/gear_rig``."""
        return str(self._node.get_fully_qualified_name())

    def resolve(self, topic: str) -> str:
        """A topic name as this node resolves it (namespace, ``~``, remapping)."""
        return str(self._node.resolve_topic_name(topic))

    def parameters(self, defaults: Parameters) -> Parameters:
        """The node's parameters, validated (``defaults`` were given at construction)."""
        return from_flat(self._node.values())

    def on_parameter_change(self, handler: ParameterHandler) -> None:
        """Ask ``handler(changes)`` about every valid change; it returns a reason to refuse."""
        self._node.handler = handler

    def create_publisher(self, topic: TopicSpec) -> RclpyPublisher:
        """A publisher with the topic's QoS."""
        publisher = self._node.create_publisher(
            message_class(topic.msgtype), topic.name, ros_qos(topic.qos), qos_overriding_options=OVERRIDABLE
        )
        self._publishers.append(publisher)
        return RclpyPublisher(publisher, topic.msgtype)

    def create_subscription(self, topic: TopicSpec, callback: Callback) -> None:
        """Call ``callback(msg)`` (a rosbags value) for every message on ``topic``."""
        msgtype = topic.msgtype

        def receive(data: bytes) -> None:
            if len(data) >= 4:  # Fast DDS can hand over empty samples from a flooded foreign writer
                callback(TYPESTORE.deserialize_cdr(data, msgtype))

        self._subscriptions.append(self._node.create_subscription(
            message_class(msgtype), topic.name, receive, ros_qos(topic.qos), raw=True,
            qos_overriding_options=OVERRIDABLE,
        ))

    def on_transition(self, handler: TransitionHandler) -> None:
        """Have ``handler(name)`` carry out the managed node's transitions (``configure``,
        ``activate``, ``deactivate``, ``cleanup``, ``shutdown``; it returns a reason to fail one).

        Raises:
            TransportError: the node is not a managed node.
        """
        if not isinstance(self._node, GearRigLifecycleNode):
            raise TransportError("the node is not a managed node (the transport was made without lifecycle=True)")
        self._node.transitions = handler

    def destroy_endpoints(self) -> None:
        """Remove every publisher (once reliable readers acknowledged what it sent) and
        subscription, and the parameter handler: the node as it was before the rig used it."""
        wait_in_turn(_acknowledged(publisher) for publisher in self._publishers)
        for publisher in self._publishers:
            self._node.destroy_publisher(publisher)
        for subscription in self._subscriptions:
            self._node.destroy_subscription(subscription)
        self._publishers.clear()
        self._subscriptions.clear()
        self._node.handler = None

    def create_timer(self, period: float, callback: Callable[[], None]) -> SteadyTimer:
        """Call ``callback()`` every ``period`` s of the steady clock, from :meth:`spin`."""
        return self._timers.add(period, callback)

    def now(self) -> float:
        """The steady clock, s."""
        return self._timers.now()

    def _serve(self) -> None:
        """The executor thread: subscriptions and parameter services until the stop. Its wait
        for work has the stop as its condition, so the wake-up of :meth:`request_stop` ends it
        (``spin_once`` would wait again after a wake-up, to the end of its timeout)."""
        try:
            while not self._stop.is_set() and self._context.ok():
                try:
                    handler, _, _ = self._executor.wait_for_ready_callbacks(
                        timeout_sec=EXECUTOR_WAIT, condition=self._stop.is_set
                    )
                except (TimeoutException, ConditionReachedException):
                    continue
                handler()
                error = handler.exception()
                if error is not None:  # what the callback raised
                    raise error
        except (ExternalShutdownException, ROSInterruptException, ShutdownException):
            pass
        except BaseException as exc:  # noqa: BLE001 - handed to the spinning thread, which raises it
            self._executor_error = exc
        finally:  # a stop, an error, or the context shut down (by rclpy, or by rcl alone): spin ends too
            self._end_spin()

    def spin(self) -> None:
        """Run the timers here and the node's callbacks on an executor thread, until
        :meth:`request_stop`; the executor thread has ended when this returns."""
        server = threading.Thread(target=self._serve, name="gear_rig-executor", daemon=True)
        server.start()
        try:
            while not self._stop.is_set():
                self._timers.run_due()
                wait = self._timers.wait_time(0.1)
                if wait > 0.0:
                    self._wake.acquire(timeout=wait)  # True once a stop released it
        finally:
            self._stop.set()
            self._executor.wake()
            server.join()
        if self._executor_error is not None:
            raise TransportError(f"rclpy executor failed: {self._executor_error}") from self._executor_error

    def request_stop(self) -> None:
        """Make :meth:`spin` return (safe from signal handlers and other threads)."""
        self._end_spin()
        self._executor.wake()

    def _end_spin(self) -> None:
        """End :meth:`spin`'s loop: the stop set, its wait woken (the executor thread watches
        the context itself)."""
        self._stop.set()
        with suppress(RuntimeError):  # released by an earlier stop
            self._wake.release()

    def shutdown(self) -> None:
        """Wait (at most :data:`FLUSH_TIMEOUT` s) until reliable readers have acknowledged what
        was published, then destroy the node and shut the context down; harmless to repeat."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._timers.clear()
        wait_in_turn(_acknowledged(publisher) for publisher in self._publishers)
        self._executor.shutdown()
        self._node.destroy_node()
        self._context.try_shutdown()


def _acknowledged(publisher: RosPublisher) -> Callable[[float], bool]:
    """``wait(seconds)`` for ``publisher``'s reliable readers to acknowledge all it sent."""
    return lambda seconds: bool(publisher.wait_for_all_acked(Duration(nanoseconds=int(seconds * 1e9))))


def _init_error(exc: BaseException) -> str:
    """rclpy.init's error in one line, without rcl's source locations."""
    text = " ".join(str(exc).split())
    if type(exc).__name__ == "UnknownROSArgsError":
        return f"unknown ROS arguments {text}"
    return text.split(", at /")[0].removeprefix("failed to initialize rcl: ")


__all__ = ["GearRigLifecycleNode", "GearRigNode", "RclpyPublisher", "RclpyTransport", "message_class", "ros_qos"]
