"""Cyclone DDS configuration: ROS 2's discovery range, and the loopback-only setup of tests.

:func:`discovery_config` turns ``ROS_AUTOMATIC_DISCOVERY_RANGE`` (and the older
``ROS_LOCALHOST_ONLY``) into the configuration fragment rmw_cyclonedds_cpp (Jazzy) puts in
front of ``CYCLONEDDS_URI``: for ``LOCALHOST`` multicast off and ``localhost`` as the only
discovery peer; for ``OFF`` multicast off and a process-private domain tag.

:func:`loopback_config` is stricter, for tests and CI: the 127.0.0.1 interface only, multicast
off, 127.0.0.1 as the only peer, so that nothing is sent to any other address. An optional
domain tag keeps concurrent test runs apart even when their domain ids collide.
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from xml.sax.saxutils import quoteattr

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


def discovery_config(env: Mapping[str, str] | None = None) -> str:
    """The rmw_cyclonedds-style fragment for the discovery range ('' when none is needed)."""
    env = os.environ if env is None else env
    selected = discovery_range(env)
    if selected in ("SUBNET", "SYSTEM_DEFAULT"):
        return ""
    general = "<General><AllowMulticast>false</AllowMulticast></General>"
    if selected == "OFF":
        discovery = (
            "<Discovery><ParticipantIndex>none</ParticipantIndex>"
            f"<Tag>ros_discovery_off_{os.getpid()}</Tag></Discovery>"
        )
    else:
        discovery = (
            "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
            f"<MaxAutoParticipantIndex>{MAX_AUTO_PARTICIPANT_INDEX}</MaxAutoParticipantIndex>"
            '<Peers><Peer address="localhost"/></Peers></Discovery>'
        )
    return f"<CycloneDDS><Domain>{general}{discovery}</Domain></CycloneDDS>"


def cyclone_config(env: Mapping[str, str] | None = None) -> str:
    """The whole configuration, as rmw_cyclonedds builds it: range fragment, then CYCLONEDDS_URI."""
    env = os.environ if env is None else env
    parts = [discovery_config(env), env.get("CYCLONEDDS_URI", "")]
    return ",".join(part for part in parts if part)


def loopback_config(tag: str | None = None) -> str:
    """Cyclone DDS on 127.0.0.1 only: no multicast, 127.0.0.1 the only discovery peer."""
    tag_xml = f"<Tag>{tag}</Tag>" if tag else ""
    return (
        "<CycloneDDS><Domain>"
        "<General><Interfaces>"
        '<NetworkInterface address="127.0.0.1" multicast="false"/>'
        "</Interfaces><AllowMulticast>false</AllowMulticast></General>"
        "<Discovery><ParticipantIndex>auto</ParticipantIndex>"
        f"<MaxAutoParticipantIndex>{MAX_AUTO_PARTICIPANT_INDEX}</MaxAutoParticipantIndex>"
        f"<Peers><Peer address={quoteattr('127.0.0.1')}/></Peers>{tag_xml}</Discovery>"
        "</Domain></CycloneDDS>"
    )


def loopback_env(
    ros_domain_id: int, tag: str | None = None, base: Mapping[str, str] | None = None
) -> dict[str, str]:
    """An environment for a process that must keep its DDS traffic on loopback."""
    env = dict(os.environ if base is None else base)
    env.update(
        CYCLONEDDS_URI=loopback_config(tag),
        ROS_DOMAIN_ID=str(ros_domain_id),
        ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
    )
    env.pop("ROS_LOCALHOST_ONLY", None)
    return env


__all__ = [
    "cyclone_config",
    "discovery_config",
    "discovery_range",
    "domain_id",
    "loopback_config",
    "loopback_env",
]
