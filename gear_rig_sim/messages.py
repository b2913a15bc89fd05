"""The ROS 2 message types the rig uses, defined once for every sink.

Message values are instances of the ``rosbags`` ROS 2 Jazzy type store's classes: the recorder
serializes them with the store's CDR serializer, the DDS transport converts them to its IDL
structs and the rclpy transport to the real message classes.
"""

from __future__ import annotations

from rosbags.typesys import Stores, get_typestore

#: The ROS 2 Jazzy type store (message classes, definitions, RIHS01 hashes, CDR serializer).
TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
