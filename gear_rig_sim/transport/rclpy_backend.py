"""The ``rclpy`` transport: a thin, real ``rclpy.node.Node`` named ``gear_rig``.

Named ``rclpy_backend`` rather than ``rclpy``: a module ``gear_rig_sim/transport/rclpy.py``
would be found instead of the real ``rclpy`` by any code run with this folder on ``sys.path``
(scripts, some test runners), and ``import rclpy`` inside it would import itself.

The node declares every parameter of :data:`gear_rig_sim.params.SCHEMA` under its dotted name
(so a ROS params file, ``--ros-args -p`` and ``ros2 param set`` work), validates changes in an
on-set callback, creates publishers and subscriptions with explicit QoS and runs its timers on
the steady clock. Callbacks run on a two-thread executor in two callback groups: timers in one,
subscriptions in the other, so a command is received while the model advances.

This side cannot run where ROS 2 is not installed; there its calls are type-checked against
rclpy's own sources (``rclpy-intellisense``) and its message conversion
(:mod:`.ros_convert`) is unit-tested.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import rclpy
from rcl_interfaces.msg import ParameterDescriptor, SetParametersResult
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.clock import Clock, ClockType
from rclpy.context import Context
from rclpy.executors import MultiThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.publisher import Publisher as RosPublisher
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rclpy.timer import Timer as RosTimer

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.messages import NODE_NAME, QosProfile, TopicSpec
from gear_rig_sim.params import SCHEMA, Parameters, default_params, from_flat
from gear_rig_sim.transport.base import Callback, ParameterHandler
from gear_rig_sim.transport.ros_convert import from_ros, message_class, to_ros


def ros_qos(profile: QosProfile) -> QoSProfile:
    """The rclpy QoS of a topic (the same policies the ``dds`` side sets)."""
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=profile.depth,
        reliability=ReliabilityPolicy.RELIABLE if profile.reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if profile.transient_local else DurabilityPolicy.VOLATILE,
    )


class GearRigNode(Node):
    """The ROS node: parameters from the schema, validated on set."""

    def __init__(self, node_name: str, defaults: Mapping[str, Any]) -> None:
        super().__init__(node_name)
        for key, spec in SCHEMA.items():
            unit = f" [{spec.unit}]" if spec.unit else ""
            descriptor = ParameterDescriptor(description=f"{spec.doc}{unit}", dynamic_typing=True)
            self.declare_parameter(key, defaults[key], descriptor)
        self.handler: ParameterHandler | None = None
        self.add_on_set_parameters_callback(self._on_set_parameters)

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


class RclpyPublisher:
    """Publishes rosbags message values as rclpy messages."""

    def __init__(self, publisher: RosPublisher) -> None:
        self._publisher = publisher

    def publish(self, msg: Any) -> None:
        """Convert and publish one message."""
        self._publisher.publish(to_ros(msg, message_class))


class RclpyTimer:
    """A steady-clock timer of :class:`RclpyTransport`."""

    def __init__(self, timer: RosTimer) -> None:
        self._timer = timer

    def cancel(self) -> None:
        """Stop calling the callback."""
        self._timer.cancel()


class RclpyTransport:
    """One ROS 2 node through rclpy.

    Args:
        node_name: the node's name.
        args: command-line arguments for ``rclpy.init`` (``--ros-args ...``).
        defaults: parameter defaults by dotted name (e.g. a config file with ``--set``);
            ROS parameter overrides (params file, ``-p``) win over them.
    """

    name = "rclpy"

    def __init__(
        self,
        node_name: str = NODE_NAME,
        args: Sequence[str] | None = None,
        defaults: Parameters | None = None,
    ) -> None:
        self._context = Context()
        # The rig handles SIGINT/SIGTERM itself, so that it can publish its last block.
        rclpy.init(
            args=list(args) if args is not None else None,
            context=self._context,
            signal_handler_options=SignalHandlerOptions.NO,
        )
        flat = (defaults or default_params()).to_flat()
        self._node = GearRigNode(node_name, flat)
        self._executor = MultiThreadedExecutor(num_threads=2, context=self._context)
        self._executor.add_node(self._node)
        self._timer_group = MutuallyExclusiveCallbackGroup()
        self._subscription_group = MutuallyExclusiveCallbackGroup()
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._stop = threading.Event()
        self._closed = False

    @property
    def node(self) -> GearRigNode:
        """The rclpy node."""
        return self._node

    @property
    def logger(self) -> Any:
        """The node's rcutils logger."""
        return self._node.get_logger()

    def parameters(self, defaults: Parameters) -> Parameters:
        """The node's parameters, validated (``defaults`` were given at construction)."""
        return from_flat(self._node.values())

    def on_parameter_change(self, handler: ParameterHandler) -> None:
        """Ask ``handler(changes)`` about every accepted-looking change; it returns a reason to refuse."""
        self._node.handler = handler

    def create_publisher(self, topic: TopicSpec) -> RclpyPublisher:
        """A publisher with the topic's QoS."""
        publisher = self._node.create_publisher(message_class(topic.msgtype), topic.name, ros_qos(topic.qos))
        return RclpyPublisher(publisher)

    def create_subscription(self, topic: TopicSpec, callback: Callback) -> None:
        """Call ``callback(msg)`` (a rosbags value) for every message on ``topic``."""
        msgtype = topic.msgtype

        def receive(msg: Any) -> None:
            callback(from_ros(msg, msgtype))

        self._node.create_subscription(
            message_class(msgtype), topic.name, receive, ros_qos(topic.qos),
            callback_group=self._subscription_group,
        )

    def create_timer(self, period: float, callback: Callable[[], None]) -> RclpyTimer:
        """Call ``callback()`` every ``period`` s of the steady clock."""
        timer = self._node.create_timer(period, callback, callback_group=self._timer_group, clock=self._steady)
        return RclpyTimer(timer)

    def now(self) -> float:
        """The steady clock, s."""
        return float(self._steady.now().nanoseconds) * 1e-9

    def spin(self) -> None:
        """Run callbacks until :meth:`request_stop` or the context's shutdown."""
        while not self._stop.is_set() and self._context.ok():
            self._executor.spin_once(timeout_sec=0.1)

    def request_stop(self) -> None:
        """Make :meth:`spin` return (safe from signal handlers and other threads)."""
        self._stop.set()

    def shutdown(self) -> None:
        """Destroy the node and shut the context down; harmless to repeat."""
        if self._closed:
            return
        self._closed = True
        self._stop.set()
        self._executor.shutdown()
        self._node.destroy_node()
        self._context.try_shutdown()


__all__ = ["GearRigNode", "RclpyPublisher", "RclpyTimer", "RclpyTransport", "ros_qos"]
