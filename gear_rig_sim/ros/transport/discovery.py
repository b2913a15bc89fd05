"""Cyclone DDS configuration from ROS 2's discovery settings, and the environment of tests.

:func:`discovery_config` turns ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (and the older
``ROS_LOCALHOST_ONLY=1``) into the configuration fragment put in front of ``CYCLONEDDS_URI``:

- ``LOCALHOST``: the 127.0.0.1 interface only, multicast off, 127.0.0.1 the only discovery
  peer. Binding to loopback matters for interoperation: a Fast DDS participant (rclpy's default
  RMW) under ``LOCALHOST`` announces only 127.0.0.1 locators and sends discovery to 127.0.0.1
  only, so a Cyclone participant must listen there; nothing leaves the machine.
- ``OFF``: multicast off and a process-private domain tag.
- ``SUBNET`` (the default) and ``SYSTEM_DEFAULT``: Cyclone's own defaults.

:func:`localhost_env` is the environment of every ROS or DDS process a test starts: its own
``ROS_DOMAIN_ID`` and ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST``, nothing else, so that the
rig is tested under exactly what a user sets.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from pathlib import Path

from gear_rig_sim.errors import TransportError

#: How many participants per host unicast discovery probes (rmw_cyclonedds uses 32).
MAX_AUTO_PARTICIPANT_INDEX = 32

_RANGES = ("SUBNET", "LOCALHOST", "OFF", "SYSTEM_DEFAULT")


def discovery_range(env: Mapping[str, str] | None = None) -> str:
    """The ROS 2 automatic discovery range: SUBNET (default), LOCALHOST, OFF or SYSTEM_DEFAULT.

    ``ROS_LOCALHOST_ONLY=1`` wins, as in rcl; an unknown value means LOCALHOST, as in rcl.
    """
    env = os.environ if env is None else env
    if env.get("ROS_LOCALHOST_ONLY", "") == "1":
        return "LOCALHOST"
    value = env.get("ROS_AUTOMATIC_DISCOVERY_RANGE", "").strip().upper()
    if not value:
        return "SUBNET"
    return value if value in _RANGES else "LOCALHOST"


def domain_id(env: Mapping[str, str] | None = None) -> int:
    """``ROS_DOMAIN_ID`` (default 0)."""
    env = os.environ if env is None else env
    text = env.get("ROS_DOMAIN_ID", "").strip()
    if not text:
        return 0
    try:
        value = int(text)
    except ValueError:
        raise TransportError(f"ROS_DOMAIN_ID must be an integer (got {text!r})") from None
    if not 0 <= value <= 232:
        raise TransportError(f"ROS_DOMAIN_ID must lie in 0..232 (got {value})")
    return value


def loopback_config(select_interface: bool = True) -> str:
    """Cyclone DDS on 127.0.0.1 only: no multicast, 127.0.0.1 the only discovery peer; with
    ``select_interface`` False the interface is left to the user's configuration (Cyclone
    refuses an interface selected twice)."""
    interfaces = (
        '<Interfaces><NetworkInterface address="127.0.0.1" multicast="false"/></Interfaces>'
        if select_interface else ""
    )
    return (
        "<CycloneDDS><Domain>"
        f"<General>{interfaces}<AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        f"<MaxAutoParticipantIndex>{MAX_AUTO_PARTICIPANT_INDEX}</MaxAutoParticipantIndex>"
        '<Peers><Peer address="127.0.0.1"/></Peers></Discovery>'
        "</Domain></CycloneDDS>"
    )


def selects_interfaces(uri: str) -> bool:
    """Whether a ``CYCLONEDDS_URI`` (inline XML and file URIs or paths, comma separated) selects
    network interfaces itself (``General/Interfaces`` or the older ``NetworkInterfaceAddress``)."""
    for part in (piece.strip() for piece in uri.split(",")):
        text = part
        if part and not part.startswith("<"):
            try:
                text = Path(part.removeprefix("file://")).read_text(encoding="utf-8", errors="replace")
            except OSError:
                continue  # Cyclone itself reports a file it cannot read
        if "<Interfaces" in text or "NetworkInterfaceAddress" in text:
            return True
    return False


def discovery_config(env: Mapping[str, str] | None = None) -> str:
    """The fragment for the discovery range ('' when Cyclone's defaults apply). Under
    ``LOCALHOST`` a ``CYCLONEDDS_URI`` that selects interfaces itself (the loopback, a common
    recipe) keeps its selection; the fragment then only turns multicast off and names
    127.0.0.1 as the discovery peer."""
    env = os.environ if env is None else env
    selected = discovery_range(env)
    if selected == "LOCALHOST":
        return loopback_config(select_interface=not selects_interfaces(env.get("CYCLONEDDS_URI", "")))
    if selected == "OFF":
        return (
            "<CycloneDDS><Domain><General><AllowMulticast>false</AllowMulticast></General>"
            "<Discovery><ParticipantIndex>none</ParticipantIndex>"
            f"<Tag>ros_discovery_off_{os.getpid()}</Tag></Discovery></Domain></CycloneDDS>"
        )
    return ""


def cyclone_config(env: Mapping[str, str] | None = None) -> str:
    """The whole configuration: range fragment, then ``CYCLONEDDS_URI`` (which may refine it)."""
    env = os.environ if env is None else env
    parts = [discovery_config(env), env.get("CYCLONEDDS_URI", "")]
    return ",".join(part for part in parts if part)


def localhost_env(ros_domain_id: int, base: Mapping[str, str] | None = None) -> dict[str, str]:
    """The environment of a process whose ROS/DDS traffic must stay on this machine."""
    env = dict(os.environ if base is None else base)
    for name in ("CYCLONEDDS_URI", "ROS_LOCALHOST_ONLY", "FASTRTPS_DEFAULT_PROFILES_FILE", "RMW_IMPLEMENTATION"):
        env.pop(name, None)
    env.update(ROS_DOMAIN_ID=str(ros_domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    return env


__all__ = [
    "cyclone_config",
    "discovery_config",
    "discovery_range",
    "domain_id",
    "localhost_env",
    "loopback_config",
    "selects_interfaces",
]
