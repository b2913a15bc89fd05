"""``--ros-args`` for the ``dds`` side: the part of rcl's command-line rules the rig needs.

The ``rclpy`` side hands ``--ros-args`` to rcl itself. Without ROS 2 installed, the ``dds``
side reads the same arguments, so one command line serves both sides:

- ``-r``/``--remap``: ``__node:=NAME``, ``__ns:=/NS`` and topic remaps ``FROM:=TO`` (names
  resolved as rcl resolves them, ``~`` included; a ``node:`` prefix limits a rule to that node);
- ``-p``/``--param NAME:=VALUE`` (VALUE read as YAML 1.2);
- ``--params-file FILE``: the sections rcl applies to the node (``/**``, ``/**/NAME``,
  ``NAME``, ``/NS/NAME`` and ``*`` wildcards), in file order, then the ``-p`` values; the file
  and the ``-p`` values are read within :mod:`gear_rig_sim.yaml12`'s bounds (1 MiB, 32
  levels, 100,000 values with aliases counted at each use, no key given twice);
- ``--log-level LEVEL`` or ``--log-level NAME:=LEVEL`` (``debug``, ``info``, ``warn``,
  ``error``, ``fatal``): the node logger's level; ``--disable-rosout-logs`` /
  ``--enable-rosout-logs``: whether its lines also go to ``/rosout``; ``--enclave`` and the
  other logging flags: accepted, without effect here.

Anything else is refused, as rcl refuses it.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.ros.params_file import params_file_values
from gear_rig_sim.yaml12 import load_value, load_yaml_file

_FLAGS_WITH_VALUE = ("--log-level", "-e", "--enclave", "--log-config-file")
#: rcl's severities as Python logging levels.
LOG_LEVELS = {"debug": 10, "info": 20, "warn": 30, "warning": 30, "error": 40, "fatal": 50}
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
    log_levels: dict[str, int] = field(default_factory=dict)  #: logger name ("" for all) -> logging level
    rosout: bool = True  #: publish the node's log lines on /rosout


#: rcl's names: a node name is one token, a namespace absolute tokens, a topic relative or
#: absolute tokens (``~`` first for the node's private names); a token is a letter or ``_``
#: followed by letters, digits and ``_``.
_TOKEN = r"[A-Za-z_][A-Za-z0-9_]*"
_NAMES = {
    "node name": re.compile(_TOKEN),
    "namespace": re.compile(rf"/|(?:/{_TOKEN})+"),
    "topic name": re.compile(rf"(?:~|~/{_TOKEN}(?:/{_TOKEN})*|/?{_TOKEN}(?:/{_TOKEN})*)"),
}


def _checked(kind: str, name: str, rule: str) -> str:
    """``name`` if it is a valid ROS ``kind``; else the refusal rcl gives it, in one line."""
    if not _NAMES[kind].fullmatch(name):
        raise ConfigError("--ros-args", f"-r {rule!r}: {name!r} is not a valid {kind} (tokens of letters, digits "
                                        "and '_', not starting with a digit; a namespace starts with '/')")
    return name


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
            if word in ("--enable-rosout-logs", "--disable-rosout-logs"):
                out.rosout = word == "--enable-rosout-logs"
            continue
        if word in ("-r", "--remap", "-p", "--param", "--params-file", *_FLAGS_WITH_VALUE):
            if i >= len(words):
                raise ConfigError("--ros-args", f"{word} needs a value")
            value = words[i]
            i += 1
            if word in ("-p", "--param"):
                name, text = _rule(value, word)
                out.parameters[name] = load_value(text, f"--ros-args {word} {name}")
            elif word == "--params-file":
                out.params_files.append(value)
            elif word == "--log-level":
                name, sep, level = value.rpartition(":=")
                if level.lower() not in LOG_LEVELS:
                    levels = ", ".join(LOG_LEVELS)
                    raise ConfigError("--ros-args", f"--log-level {value!r}: the level is one of {levels}")
                out.log_levels[name if sep else ""] = LOG_LEVELS[level.lower()]
            elif word in ("-r", "--remap"):
                name, target = _rule(value, word)
                node, colon, source = name.rpartition(":")
                if colon and not node:
                    raise ConfigError("--ros-args", f"{word} {value!r}: empty node name before ':'")
                if source == "__node":
                    out.node_name = _checked("node name", target, value)
                elif source == "__ns":
                    out.namespace = _checked("namespace", target, value)
                else:
                    _checked("topic name", source, value)
                    out.remaps.append((node or None, source, _checked("topic name", target, value)))
            continue
        raise ConfigError("--ros-args", f"unknown ROS arguments [{word!r}]")
    return out


def read_params_file(path: str, node_path: str) -> dict[str, Any]:
    """The values a ROS 2 params file gives node ``node_path`` (rcl's section rules); one line
    naming the file if it cannot be read, is not a params file or is empty. Both sides read
    ``--params-file`` through this (the ``rclpy`` side checks the files before rcl, which
    takes an empty or unreadable one in silence)."""
    tree = load_yaml_file(path, "a ROS 2 params file")
    return params_file_values(tree, node_path, path)


def params_files_in(argv: Sequence[str]) -> list[str]:
    """The ``--params-file`` arguments of ``argv``'s ``--ros-args`` sections, in order."""
    found, inside = [], False
    for word, following in zip(argv, [*argv[1:], None]):
        if word in ("--ros-args", "--"):
            inside = word == "--ros-args"
        elif inside and word == "--params-file" and following is not None:
            found.append(following)
    return found


__all__ = ["RosArguments", "params_file_values", "params_files_in", "parse_ros_args", "read_params_file"]
