"""The rosbag2 metadata of a recording, and the run's own metadata record (ROS 2 Jazzy).

What ``ros2 bag info`` and the rosbag2 MCAP storage plugin read besides the messages:

- per channel: ``offered_qos_profiles`` (YAML, rosbag2 metadata version 9 spelling: QoS enums
  as strings) and ``topic_type_hash`` (RIHS01), see :func:`channel_metadata`;
- per file: the ``rosbag2`` metadata record's ``serialized_metadata`` (version 9: distro,
  message counts per topic, time range), see :func:`serialized_metadata`.

And what :mod:`gear_rig_sim.recording.dataset` reads back: the :data:`METADATA_NAME` record
holding the run's parameters (dotted names), labels, package version, overrides and config
file (:func:`run_metadata`, :func:`parse_run_metadata`). Times are integer nanoseconds.
"""

from __future__ import annotations

import functools
import json
from collections.abc import Iterable, Mapping, Sequence
from typing import Any, Protocol

import yaml

from gear_rig_sim import __version__
from gear_rig_sim.messages.interface import type_hash
from gear_rig_sim.model.params import SCHEMA

#: The ROS distribution the files claim (the type store's).
ROS_DISTRO = "jazzy"
#: rosbag2 metadata version of Jazzy (QoS enums spelt as strings).
ROSBAG2_VERSION = 9

#: Name of the metadata record with the run's parameters, model, version and labels.
METADATA_NAME = "gear_rig_sim"
#: Keys of that record besides the parameters' own dotted names (which it holds verbatim).
VERSION_KEY = "gear_rig_sim.version"
CHANNELS_KEY = "gear_rig_sim.channels"
OVERRIDES_KEY = "gear_rig_sim.overrides"
CONFIG_KEY = "gear_rig_sim.config_file"
LABEL_PREFIX = "label."

_INFINITE = {"sec": 9223372036, "nsec": 854775807}  # RMW_DURATION_INFINITE


class RecordedTopic(Protocol):
    """A recorded topic as the rosbag2 metadata describes it."""

    @property
    def topic(self) -> str: ...

    @property
    def msgtype(self) -> str: ...

    @property
    def qos(self) -> Sequence[Mapping[str, Any]]: ...


#: libyaml's emitter where PyYAML was built with it (the same text, about 4x faster), else PyYAML's.
_DUMPER = getattr(yaml, "CSafeDumper", yaml.SafeDumper)


def dump_yaml(value: Any) -> str:
    """YAML in block style, keys in their given order (as rosbag2 writes its metadata)."""
    return str(yaml.dump(value, Dumper=_DUMPER, sort_keys=False, default_flow_style=False))


@functools.lru_cache(maxsize=64)
def _qos_yaml(profiles: str) -> str:
    """The YAML of offered QoS profiles given as JSON (the same few for every channel and run)."""
    return dump_yaml(json.loads(profiles))


def offered_qos(reliability: str = "reliable", durability: str = "volatile") -> list[dict[str, Any]]:
    """The offered QoS of one publisher as rosbag2 records it from discovery (version 9).

    Discovery carries no history or depth, so rosbag2 records ``unknown`` / 0 there.
    """
    return [
        {
            "history": "unknown",
            "depth": 0,
            "reliability": reliability,
            "durability": durability,
            "deadline": dict(_INFINITE),
            "lifespan": dict(_INFINITE),
            "liveliness": "automatic",
            "liveliness_lease_duration": dict(_INFINITE),
            "avoid_ros_namespace_conventions": False,
        }
    ]


def channel_metadata(msgtype: str, qos: Sequence[Mapping[str, Any]]) -> dict[str, str]:
    """The metadata of an MCAP channel as rosbag2 writes it: offered QoS (YAML) and type hash."""
    return {
        "offered_qos_profiles": _qos_yaml(json.dumps([dict(p) for p in qos])),
        "topic_type_hash": type_hash(msgtype),
    }


def serialized_metadata(
    file_name: str,
    topics: Iterable[tuple[RecordedTopic, int]],
    start_ns: int | None,
    end_ns: int | None,
    custom_data: Mapping[str, str],
) -> str:
    """The ``serialized_metadata`` YAML of the ``rosbag2`` record (version 9), as rosbag2 writes
    on close.

    Args:
        file_name: the file's own name (no folder).
        topics: each recorded topic with the number of messages written on it.
        start_ns, end_ns: earliest and latest log time written, ns (``None``: no message).
        custom_data: string pairs of the bag's ``custom_data``.
    """
    counted = list(topics)
    start = start_ns or 0
    duration = (end_ns or 0) - start
    total = sum(count for _, count in counted)
    info = {
        "version": ROSBAG2_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {
                "topic_metadata": {
                    "name": t.topic,
                    "type": t.msgtype,
                    "serialization_format": "cdr",
                    "offered_qos_profiles": [dict(p) for p in t.qos],
                    "type_description_hash": type_hash(t.msgtype),
                },
                "message_count": count,
            }
            for t, count in counted
        ],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": [file_name],
        "files": [
            {
                "path": file_name,
                "starting_time": {"nanoseconds_since_epoch": start},
                "duration": {"nanoseconds": duration},
                "message_count": total,
            }
        ],
        "custom_data": dict(custom_data),
        "ros_distro": ROS_DISTRO,
    }
    return dump_yaml(info)


def run_metadata(
    flat_parameters: Mapping[str, Any],
    labels: Mapping[str, Any] | None = None,
    overrides: Mapping[str, Any] | None = None,
    config_file: str = "",
    channels: tuple[str, ...] = (),
) -> dict[str, str]:
    """The :data:`METADATA_NAME` record: one key per parameter (its dotted name, the value
    JSON-encoded unless it is a string), ``label.<name>`` per label, the package version, the
    overrides (JSON) and the config file name."""
    record = {key: _encode_value(value) for key, value in flat_parameters.items()}
    record[VERSION_KEY] = __version__
    record[CHANNELS_KEY] = ",".join(channels)
    record[OVERRIDES_KEY] = json.dumps(dict(overrides or {}), sort_keys=True)
    record[CONFIG_KEY] = config_file
    for name, value in (labels or {}).items():
        record[f"{LABEL_PREFIX}{name}"] = str(value)
    return record


def parse_run_metadata(record: Mapping[str, str]) -> tuple[dict[str, Any], dict[str, str], dict[str, str]]:
    """Split a :data:`METADATA_NAME` record into (parameters, labels, other keys)."""
    parameters: dict[str, Any] = {}
    labels: dict[str, str] = {}
    other: dict[str, str] = {}
    for key, text in record.items():
        if key.startswith(LABEL_PREFIX):
            labels[key[len(LABEL_PREFIX):]] = text
        elif key in SCHEMA:
            parameters[key] = _decode_value(text)
        else:
            other[key] = text
    return parameters, labels, other


def unflatten(flat: Mapping[str, Any]) -> dict[str, Any]:
    """Dotted names to nested mappings (the inverse of :func:`gear_rig_sim.yaml12.flatten`)."""
    tree: dict[str, Any] = {}
    for key, value in flat.items():
        node = tree
        *parents, leaf = key.split(".")
        for part in parents:
            node = node.setdefault(part, {})
        node[leaf] = value
    return tree


def _encode_value(value: Any) -> str:
    return value if isinstance(value, str) else json.dumps(value)


def _decode_value(text: str) -> Any:
    try:
        return json.loads(text)
    except ValueError:
        return text
