"""Conversion between the rosbags message values and rclpy's generated message classes.

Kept apart from :mod:`.rclpy_backend` so that it imports (and is tested) without ROS 2: the
message classes come from a ``resolve(msgtype)`` function, and their field types from the
generated classes' ``get_fields_and_field_types()`` (rosidl's type strings such as ``double``,
``octet``, ``double[9]``, ``sequence<double>``, ``std_msgs/Header``).
"""

from __future__ import annotations

import array
import importlib
import re
from collections.abc import Callable
from typing import Any

import numpy as np

from gear_rig_sim.messages import from_fields

Resolver = Callable[[str], Any]

#: rosidl primitive type -> (numpy dtype, array.array typecode).
_PRIMITIVES: dict[str, tuple[Any, str]] = {
    "double": (np.float64, "d"),
    "float": (np.float32, "f"),
    "int8": (np.int8, "b"),
    "uint8": (np.uint8, "B"),
    "int16": (np.int16, "h"),
    "uint16": (np.uint16, "H"),
    "int32": (np.int32, "i"),
    "uint32": (np.uint32, "I"),
    "int64": (np.int64, "q"),
    "uint64": (np.uint64, "Q"),
}
_STRING = re.compile(r"^w?string(<=\d+)?$")
_SEQUENCE = re.compile(r"^sequence<([^,>]+)(, *\d+)?>$")
_ARRAY = re.compile(r"^(.+)\[(\d+)\]$")


def message_class(msgtype: str) -> Any:
    """The generated rclpy class of ``pkg/msg/Name`` (imports ``pkg.msg``)."""
    package, kind, name = msgtype.split("/")
    return getattr(importlib.import_module(f"{package}.{kind}"), name)


def _scalar(value: Any, field_type: str) -> Any:
    if field_type in ("octet", "byte"):
        return bytes([int(value)])
    if field_type == "char":
        return str(value) if isinstance(value, str) else chr(int(value))
    if field_type == "boolean":
        return bool(value)
    if field_type in ("double", "float"):
        return float(value)
    if _STRING.match(field_type):
        return str(value)
    return int(value)


def _convert(value: Any, field_type: str, resolve: Resolver) -> Any:
    sequence = _SEQUENCE.match(field_type)
    fixed = None if sequence else _ARRAY.match(field_type)
    if sequence or fixed:
        inner = (sequence or fixed).group(1)  # type: ignore[union-attr]
        if inner in _PRIMITIVES:
            dtype, code = _PRIMITIVES[inner]
            values = np.asarray(value, dtype=dtype)
            return values if fixed else array.array(code, values.tobytes())
        if inner in ("octet", "byte"):
            return bytes(np.asarray(value, dtype=np.uint8).tobytes())
        if "/" in inner:
            return [to_ros(item, resolve) for item in value]
        return [_scalar(item, inner) for item in value]
    if "/" in field_type:
        return to_ros(value, resolve)
    return _scalar(value, field_type)


def to_ros(msg: Any, resolve: Resolver = message_class) -> Any:
    """A rosbags Jazzy message value as an instance of its rclpy class.

    Fixed-size numeric arrays become numpy arrays, numeric sequences ``array.array`` (what the
    generated setters accept without a per-element check), ``byte`` fields 1-byte ``bytes``.
    """
    cls = resolve(msg.__msgtype__)
    out = cls()
    for name, field_type in cls.get_fields_and_field_types().items():
        setattr(out, name, _convert(getattr(msg, name), field_type, resolve))
    return out


def from_ros(msg: Any, msgtype: str) -> Any:
    """An rclpy message as the rosbags Jazzy value."""
    return from_fields(msg, msgtype)


__all__ = ["from_ros", "message_class", "to_ros"]
