"""The middleware seam: the small interface the rig needs, and the name -> backend table.

A transport is one ROS node on one middleware. It makes publishers and subscriptions for the
topics of :data:`gear_rig_sim.messages.interface.TOPICS`, runs timers on a steady clock and calls every
callback from :meth:`Transport.spin` (one thread). Messages in and out are the ``rosbags`` Jazzy
type store's values (:mod:`gear_rig_sim.messages.interface`); converting them to the middleware's own
types is the backend's job.

Backends are imported lazily (:data:`BACKENDS`), so the core and the batch tools run without
``rclpy`` or ``cyclonedds`` installed.
"""

from __future__ import annotations

import importlib
import time
from collections.abc import Callable, Iterable, Mapping
from typing import Any, Protocol

from gear_rig_sim.errors import TransportError
from gear_rig_sim.interrupts import interrupted
from gear_rig_sim.messages.interface import NODE_NAME, TopicSpec, resolve_topic
from gear_rig_sim.model.params import Parameters

Callback = Callable[[Any], None]

#: How long shutting a transport down waits for reliable readers to acknowledge what was
#: published last (the rig's final block), s in all.
FLUSH_TIMEOUT = 1.0

#: Parameters rcl gives every node by itself: a params file may set them for the rig's node.
RCL_NODE_PARAMETERS = ("use_sim_time", "start_type_description_service")

#: ``handler(changes)`` gets parameter changes by dotted name and returns ``None`` to accept
#: them or a reason to refuse them.
ParameterHandler = Callable[[dict[str, Any]], "str | None"]

#: ``handler(transition)`` carries out a managed node's transition (``configure``, ``activate``,
#: ``deactivate``, ``cleanup``, ``shutdown``) and returns ``None``, or a reason that fails it.
TransitionHandler = Callable[[str], "str | None"]


class Publisher(Protocol):
    """Sends messages on one topic."""

    def publish(self, msg: Any) -> None:
        """Send one message (a rosbags Jazzy message value)."""

    def publish_cdr(self, data: bytes) -> None:
        """Send one message already serialized as CDR (encapsulation header included)."""


class Timer(Protocol):
    """A periodic callback on the transport's steady clock."""

    def cancel(self) -> None:
        """Stop calling the callback."""


class Logger(Protocol):
    """The part of a logger the rig uses (rclpy's and Python's loggers both have it)."""

    def debug(self, msg: str) -> Any: ...

    def info(self, msg: str) -> Any: ...

    def warning(self, msg: str) -> Any: ...

    def error(self, msg: str) -> Any: ...


class Transport(Protocol):
    """One ROS node on one middleware."""

    #: backend name, e.g. ``dds``
    name: str

    def create_publisher(self, topic: TopicSpec) -> Publisher:
        """A publisher for ``topic`` with its QoS."""

    def create_subscription(self, topic: TopicSpec, callback: Callback) -> None:
        """Call ``callback(msg)`` from :meth:`spin` for every message received on ``topic``."""

    def create_timer(self, period: float, callback: Callable[[], None]) -> Timer:
        """Call ``callback()`` from :meth:`spin` every ``period`` seconds of the steady clock."""

    def resolve(self, topic: str) -> str:
        """A topic name as this node resolves it (namespace, ``~``, remapping)."""

    def now(self) -> float:
        """The steady (monotonic) clock, s."""

    def spin(self) -> None:
        """Run callbacks until :meth:`request_stop` (or the middleware's own shutdown)."""

    def request_stop(self) -> None:
        """Make :meth:`spin` return soon; safe from a signal handler or another thread."""

    def shutdown(self) -> None:
        """Release the middleware's resources; harmless to repeat."""

    @property
    def node_path(self) -> str:
        """The node's fully qualified name, e.g. ``/gear_rig`` (after ``__ns``/``__node``)."""

    @property
    def logger(self) -> Logger:
        """The node's logger."""

    def parameters(self, defaults: Parameters) -> Parameters:
        """The node's parameters: ``defaults`` overridden by the middleware's own (ROS params)."""

    def on_parameter_change(self, handler: ParameterHandler) -> None:
        """Have ``handler`` accept or refuse run-time parameter changes (where there are any)."""


class ManagedTransport(Transport, Protocol):
    """A transport whose node is a managed (lifecycle) node (the ``rclpy`` side)."""

    def on_transition(self, handler: TransitionHandler) -> None:
        """Have ``handler`` carry out the node's lifecycle transitions."""

    def destroy_endpoints(self) -> None:
        """Remove the publishers, subscriptions and parameter handler made so far."""


#: Backend name -> ``module:class``, imported on first use.
BACKENDS: dict[str, str] = {
    "rclpy": "gear_rig_sim.ros.transport.rclpy_backend:RclpyTransport",
    "dds": "gear_rig_sim.ros.transport.dds:DdsTransport",
}

#: What ``--backend`` accepts.
BACKEND_CHOICES: tuple[str, ...] = ("auto", *BACKENDS)


def wait_in_turn(waits: Iterable[Callable[[float], object]], timeout: float = FLUSH_TIMEOUT) -> None:
    """Call each ``wait(seconds)`` in turn with what is left of one ``timeout`` (s) for all
    (the transports' acknowledgement waits before shutdown)."""
    deadline = time.monotonic() + timeout
    for wait in waits:
        wait(max(deadline - time.monotonic(), 0.0))


def rclpy_available() -> bool:
    """Whether a working rclpy (with its message packages) can be imported."""
    try:
        importlib.import_module("rclpy.node")
        importlib.import_module("std_msgs.msg")
    except Exception:  # noqa: BLE001 - a broken ROS environment fails in many ways; all mean "no"
        return False
    return True


def resolve_backend(name: str) -> str:
    """``auto`` -> ``rclpy`` when it imports, else ``dds``; other names are checked."""
    if name == "auto":
        return "rclpy" if rclpy_available() else "dds"
    if name not in BACKENDS:
        raise TransportError(f"unknown backend {name!r}; valid: {', '.join(BACKEND_CHOICES)}")
    return name


def backend_class(name: str) -> type[Any]:
    """The transport class of a backend (importing its middleware)."""
    target = BACKENDS[resolve_backend(name)]
    module_name, _, class_name = target.partition(":")
    try:
        module = importlib.import_module(module_name)
    except ImportError as exc:
        if interrupted():  # a Ctrl-C the import turned into an error: the interruption it was
            raise
        raise TransportError(f"backend {name!r} is not usable here: {exc}") from exc
    cls: type[Any] = getattr(module, class_name)
    return cls


def make_transport(
    name: str = "auto", node_name: str = NODE_NAME, options: Mapping[str, Any] | None = None
) -> Transport:
    """Create the transport of backend ``name`` for a node called ``node_name``."""
    transport: Transport = backend_class(name)(node_name=node_name, **dict(options or {}))
    return transport


__all__ = [
    "BACKENDS",
    "BACKEND_CHOICES",
    "FLUSH_TIMEOUT",
    "RCL_NODE_PARAMETERS",
    "Callback",
    "Logger",
    "ManagedTransport",
    "ParameterHandler",
    "Publisher",
    "Timer",
    "TransitionHandler",
    "Transport",
    "backend_class",
    "make_transport",
    "rclpy_available",
    "resolve_backend",
    "resolve_topic",
    "wait_in_turn",
]
