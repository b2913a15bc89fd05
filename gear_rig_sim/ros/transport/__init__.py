"""The middleware seam: one small interface (:mod:`.base`), two sides.

- ``rclpy`` (:mod:`.rclpy_backend`): a real ``rclpy.node.Node``, used when ROS 2 is installed.
- ``dds`` (:mod:`.dds`): Cyclone DDS with ROS 2's naming, types, QoS and discovery data, for
  machines without ROS 2; a ROS 2 Jazzy graph on rmw_cyclonedds_cpp sees it as a ROS node.

Nothing here imports a middleware: :func:`make_transport` imports the chosen backend.
"""

from gear_rig_sim.ros.transport.base import (
    BACKEND_CHOICES,
    BACKENDS,
    Publisher,
    Timer,
    Transport,
    backend_class,
    make_transport,
    rclpy_available,
    resolve_backend,
    resolve_topic,
)

__all__ = [
    "BACKENDS",
    "BACKEND_CHOICES",
    "Publisher",
    "Timer",
    "Transport",
    "backend_class",
    "make_transport",
    "rclpy_available",
    "resolve_backend",
    "resolve_topic",
]
