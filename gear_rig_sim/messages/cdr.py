"""CDR of the rig's per-tick messages without walking each message field by field.

Every tick the rig serializes the same few message types (``std_msgs/Float64``,
``sensor_msgs/Imu``, ``sensor_msgs/JointState``, ``std_msgs/Float64MultiArray``,
``rosgraph_msgs/Clock``), and apart from the numbers their bytes never change: the frame ids,
joint names and ``~/signals`` labels are fixed, so the strings, sequence lengths and alignment
padding are too. :func:`serialize` keeps one CDR *template* per such shape, made once by the
rosbags serializer (:data:`gear_rig_sim.messages.interface.TYPESTORE`), and writes a message's numbers
into a copy of it with precompiled :mod:`struct` formats (``~/signals``: the template's prefix
and the block's bytes). The bytes are rosbags' own, byte for byte (``test_messages.py`` compares
them on random values); any other type goes through rosbags.

The live rig's per-quantity topics skip the message values altogether: :func:`quantity_cdr`
packs a sample's numbers between the fixed bytes of its topic's template in one
:meth:`struct.Struct.pack` call (the value is only made where a reader asks for it,
:class:`~gear_rig_sim.messages.schedule.Outgoing`), and :func:`signals_cdr` joins the
``~/signals`` prefix and a block's bytes (:func:`clock_cdr`: ``/clock``).

CDR (OMG DDS-XTypes 1.3, 7.4.1; little-endian, encapsulation ``00 01 00 00``): a primitive is
aligned to its size from the end of the encapsulation header, a string is a uint32 length
(with its NUL) and the bytes, a sequence a uint32 count and the elements.
"""

from __future__ import annotations

import struct
from collections.abc import Sequence
from typing import Any

import numpy as np

from gear_rig_sim.messages import interface as msgs
from gear_rig_sim.messages.interface import TYPESTORE

_ENCAPSULATION = b"\x00\x01\x00\x00"  # CDR, little-endian
_STAMP = struct.Struct("<iI")  # builtin_interfaces/Time: sec, nanosec
_DOUBLE = struct.Struct("<d")
_CLOCK = struct.Struct("<4siI")  # rosgraph_msgs/Clock after the encapsulation header
_VECTOR = struct.Struct("<3d")
_QUATERNION = struct.Struct("<4d")
_HEADER_AT = 4  # a message's first field follows the 4-byte encapsulation header
_IMU_DOUBLES = 8 * 37  # bytes: orientation 4, its covariance 9, ω 3, 9, a 3, 9 (the message's end)

#: Templates kept at most (a few shapes per rig; the ``~/signals`` block length may vary).
MAX_TEMPLATES = 256
_templates: dict[tuple[Any, ...], bytes] = {}


def _template(key: tuple[Any, ...], msg: Any, msgtype: str, tail: int = 0) -> bytes:
    """The rosbags CDR of ``msg`` without its last ``tail`` bytes, kept as the template of its
    shape ``key``."""
    found = _templates.get(key)
    if found is None:
        if len(_templates) >= MAX_TEMPLATES:
            _templates.clear()
        whole = _rosbags(msg, msgtype)
        found = _templates[key] = whole[: len(whole) - tail]
    return found


def _rosbags(msg: Any, msgtype: str) -> bytes:
    """The rosbags serializer's CDR (a shape without a template)."""
    return bytes(TYPESTORE.serialize_cdr(msg, msgtype))


def _doubles(values: Any, n: int) -> bytes:
    """``n`` float64 as little-endian bytes (ValueError if there are not ``n``)."""
    data = np.asarray(values, dtype="<f8")
    if data.shape != (n,):
        raise ValueError(f"expected {n} float64 values, got shape {data.shape}")
    return data.tobytes()


def _imu(msg: Any) -> bytes:
    stamp = msg.header.stamp
    buffer = bytearray(_template(("imu", msg.header.frame_id), msg, "sensor_msgs/msg/Imu"))
    _STAMP.pack_into(buffer, _HEADER_AT, stamp.sec, stamp.nanosec)
    at = len(buffer) - _IMU_DOUBLES  # the doubles end the message
    o, w, a = msg.orientation, msg.angular_velocity, msg.linear_acceleration
    _QUATERNION.pack_into(buffer, at, o.x, o.y, o.z, o.w)
    buffer[at + 32 : at + 104] = _doubles(msg.orientation_covariance, 9)
    _VECTOR.pack_into(buffer, at + 104, w.x, w.y, w.z)
    buffer[at + 128 : at + 200] = _doubles(msg.angular_velocity_covariance, 9)
    _VECTOR.pack_into(buffer, at + 200, a.x, a.y, a.z)
    buffer[at + 224 : at + 296] = _doubles(msg.linear_acceleration_covariance, 9)
    return bytes(buffer)


def _joint_state(msg: Any) -> bytes:
    n = len(msg.name)
    if n == 0 or not (len(msg.position) == len(msg.velocity) == len(msg.effort) == n):
        return _rosbags(msg, "sensor_msgs/msg/JointState")
    buffer = bytearray(_template(("joints", msg.header.frame_id, tuple(msg.name)), msg, "sensor_msgs/msg/JointState"))
    stamp = msg.header.stamp
    _STAMP.pack_into(buffer, _HEADER_AT, stamp.sec, stamp.nanosec)
    # Three float64 sequences of n end the message. Each but the first starts where the one
    # before ends, 8-aligned, so its count takes 4 bytes and the padding to its doubles 4 more.
    size = 8 * n
    end = len(buffer)
    for values in (msg.effort, msg.velocity, msg.position):
        buffer[end - size : end] = _doubles(values, n)
        end -= size + 8
    return bytes(buffer)


def _signals(msg: Any) -> bytes:
    data = np.ascontiguousarray(msg.data, dtype="<f8")
    shape = ("signals", tuple((d.label, d.size, d.stride) for d in msg.layout.dim), msg.layout.data_offset, data.size)
    prefix = _template(shape, msg, "std_msgs/msg/Float64MultiArray", 8 * data.size)
    return b"".join((prefix, data.data.cast("B")))  # one copy of the block


class _Packer:
    """One per-quantity topic's CDR as ``struct`` fields: the stamp and the sample's numbers
    between the template's fixed bytes (the frame id, the names, the constant fields)."""

    def __init__(self, key: str) -> None:
        msg = msgs.quantity_message(key, 0.0, [0.0] * len(msgs.QUANTITY_FIELDS[key]))
        whole = _rosbags(msg, msgs.TOPICS[key].msgtype)
        self.fixed: tuple[bytes, ...]
        if key == "accel" or key == "accel_housing":
            at = len(whole) - _IMU_DOUBLES  # the doubles end the message (see _imu)
            # the stamp, ω.z (the pinion speed; 0 on the housing, kept fixed), a.x, a.y
            self.fixed = (whole[_HEADER_AT + 8 : at + 120], whole[at + 128 : at + 200], whole[at + 216 :])
            self.speed = key == "accel"
            layout = f"{len(self.fixed[0])}sd{len(self.fixed[1])}s2d{len(self.fixed[2])}s"
        elif key == "joint_states":
            end = len(whole)  # position, velocity, effort: 2 doubles each, 8 bytes between (see _joint_state)
            self.fixed = (whole[_HEADER_AT + 8 : end - 64], whole[end - 48 : end - 40], whole[end - 24 : end - 16])
            layout = f"{len(self.fixed[0])}s2d8s2d8s2d"
        else:  # std_msgs/Float64
            self.fixed = ()
            layout = "d"
        self.struct = struct.Struct(f"<4s{'iI' if self.fixed else ''}{layout}")
        self.key = key

    def pack(self, stamp: int, values: Sequence[float]) -> bytes:
        """The CDR of the message of a sample stamped ``stamp`` (ns) with ``values`` (floats in
        the order of :data:`~gear_rig_sim.messages.interface.QUANTITY_FIELDS`)."""
        if not self.fixed:
            return self.struct.pack(_ENCAPSULATION, values[0])
        sec, nanosec = divmod(stamp, 1_000_000_000)
        a = self.fixed
        if self.key == "joint_states":
            p1, p2, v1, v2, e1, e2 = values
            return self.struct.pack(_ENCAPSULATION, sec, nanosec, a[0], p1, p2, a[1], v1, v2, a[2], e1, e2)
        return self.struct.pack(
            _ENCAPSULATION, sec, nanosec, a[0], values[2] if self.speed else 0.0, a[1], values[0], values[1], a[2]
        )


_packers: dict[str, _Packer] = {}


def quantity_cdr(key: str, stamp: int, values: Sequence[float]) -> bytes:
    """``serialize(quantity_message(key, stamp / 1e9, values))`` without the message value:
    the per-quantity topic ``key``'s CDR for a sample stamped ``stamp`` ns (the stamp's
    ``time_msg``) whose channels have ``values`` (Python floats)."""
    packer = _packers.get(key)
    if packer is None:
        packer = _packers[key] = _Packer(key)
    return packer.pack(stamp, values)


def clock_cdr(stamp: int) -> bytes:
    """``serialize(clock_msg(stamp / 1e9))``: ``/clock`` at ``stamp`` ns."""
    return _CLOCK.pack(_ENCAPSULATION, *divmod(stamp, 1_000_000_000))


def signals_cdr(label: str, block: np.ndarray) -> bytes:
    """``serialize(signals_msg(...))`` of a C-contiguous float64 block ``[channel, sample]``
    whose channels ``label`` names, without the message value."""
    count, n = block.shape
    key = ("signals", ((label, count, count * n), (msgs.SAMPLES_LABEL, n, n)), 0, count * n)
    prefix = _templates.get(key)
    if prefix is None:
        prefix = _template(key, msgs.signals_array_msg(label, block), "std_msgs/msg/Float64MultiArray", 8 * block.size)
    return b"".join((prefix, block.data.cast("B")))


def serialize(msg: Any, msgtype: str) -> bytes:
    """``TYPESTORE.serialize_cdr(msg, msgtype)``, from a template where the type allows."""
    if msgtype == "std_msgs/msg/Float64":
        return _ENCAPSULATION + _DOUBLE.pack(msg.data)
    if msgtype == "sensor_msgs/msg/Imu":
        return _imu(msg)
    if msgtype == "std_msgs/msg/Float64MultiArray":
        return _signals(msg)
    if msgtype == "sensor_msgs/msg/JointState":
        return _joint_state(msg)
    if msgtype == "rosgraph_msgs/msg/Clock":
        return _ENCAPSULATION + _STAMP.pack(msg.clock.sec, msg.clock.nanosec)
    return _rosbags(msg, msgtype)


__all__ = ["clock_cdr", "quantity_cdr", "serialize", "signals_cdr"]
