"""``--ros-args`` for the ``dds`` side: the part of rcl's command-line rules the rig needs.

The ``rclpy`` side hands ``--ros-args`` to rcl itself. Without ROS 2 installed, the ``dds``
side reads the same arguments, so one command line serves both sides:

- ``-r``/``--remap``: ``__node:=NAME``, ``__ns:=/NS`` and topic remaps ``FROM:=TO`` (names
  resolved as rcl resolves them, ``~`` included; a ``node:`` prefix limits a rule to that node);
- ``-p``/``--param NAME:=VALUE`` (VALUE read as YAML 1.2);
- ``--params-file FILE``: the sections rcl applies to the node (``/**``, ``/**/NAME``,
  ``NAME``, ``/NS/NAME`` and ``*`` wildcards), in file order, then the ``-p`` values;
- ``--log-level``, ``--enclave``, ``--disable-*`` / ``--enable-*`` logging flags: accepted,
  without effect here.

Anything else is refused, as rcl refuses it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import yaml

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.params import Yaml12Loader, params_file_values

_FLAGS_WITH_VALUE = ("--log-level", "-e", "--enclave", "--log-config-file")
_FLAGS = ("--enable-rosout-logs", "--disable-rosout-logs", "--enable-stdout-logs", "--disable-stdout-logs",
          "--enable-external-lib-logs", "--disable-external-lib-logs")


@dataclass
class RosArguments:
    """What ``--ros-args`` asks of one node."""

    node_name: str | None = None
    namespace: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)  #: ``-p`` values, by name
    params_files: list[str] = field(default_factory=list)
    remaps: list[tuple[str | None, str, str]] = field(default_factory=list)  #: (node, from, to)


def _rule(text: str, option: str) -> tuple[str, str]:
    name, sep, value = text.partition(":=")
    if not sep or not name:
        raise ConfigError("--ros-args", f"{option} {text!r}: expected NAME:=VALUE")
    return name, value


def parse_ros_args(argv: Sequence[str]) -> RosArguments:
    """The ``--ros-args`` sections of ``argv`` (each up to ``--``); other words are ignored."""
    out = RosArguments()
    words = list(argv)
    i, inside = 0, False
    while i < len(words):
        word = words[i]
        i += 1
        if word == "--ros-args":
            inside = True
            continue
        if not inside:
            continue
        if word == "--":
            inside = False
            continue
        if word in _FLAGS:
            continue
        if word in ("-r", "--remap", "-p", "--param", "--params-file", *_FLAGS_WITH_VALUE):
            if i >= len(words):
                raise ConfigError("--ros-args", f"{word} needs a value")
            value = words[i]
            i += 1
            if word in ("-p", "--param"):
                name, text = _rule(value, word)
                try:
                    out.parameters[name] = yaml.load(text, Loader=Yaml12Loader) if text.strip() else text
                except yaml.YAMLError:
                    out.parameters[name] = text
            elif word == "--params-file":
                out.params_files.append(value)
            elif word in ("-r", "--remap"):
                name, target = _rule(value, word)
                node, colon, source = name.rpartition(":")
                if colon and not node:
                    raise ConfigError("--ros-args", f"{word} {value!r}: empty node name before ':'")
                if source == "__node":
                    out.node_name = target
                elif source == "__ns":
                    out.namespace = target
                else:
                    out.remaps.append((node or None, source, target))
            continue
        raise ConfigError("--ros-args", f"unknown ROS arguments [{word!r}]")
    return out


__all__ = ["RosArguments", "params_file_values", "parse_ros_args"]
