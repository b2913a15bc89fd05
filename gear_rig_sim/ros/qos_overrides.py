"""QoS overrides as ROS 2 spells them, on both sides of the middleware seam.

A ROS 2 node that allows it (rclpy's ``QoSOverridingOptions``) takes parameters named
``qos_overrides.<topic>.<publisher|subscription>.<policy>``, ``<topic>`` the fully resolved
name (``/gear_rig/signals``), from ``-p`` or a params file, read once when the endpoint is made:

    --ros-args -p qos_overrides./gear_rig/signals.publisher.reliability:=best_effort

The rig allows :data:`POLICIES` on every publisher and subscription. The rclpy side hands the
names to rclpy (which declares them as read-only parameters); the dds side reads the same names
at start and applies them to its endpoints' QoS. Both refuse, with one line naming it, an
override for a topic or entity the rig does not have, an unknown policy or a value out of
range, where rclpy alone would ignore the first and fail obscurely on the last.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from dataclasses import replace
from typing import Any

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.messages.interface import QosProfile

PREFIX = "qos_overrides."
ENTITIES = ("publisher", "subscription")
#: The policies a user may override, with the values each takes.
POLICIES: dict[str, tuple[str, ...]] = {
    "reliability": ("reliable", "best_effort"),
    "durability": ("volatile", "transient_local"),
    "history": ("keep_last", "keep_all"),
    "depth": (),  # a positive integer
}
#: Largest history depth accepted.
MAX_DEPTH = 1_000_000


def is_override(name: str) -> bool:
    """``name`` is a QoS override parameter (``qos_overrides.…``)."""
    return name.startswith(PREFIX)


def _parse(name: str) -> tuple[str, str, str]:
    """(topic, entity, policy) of an override's name."""
    body = name[len(PREFIX) :]
    topic, _, rest = body.rpartition(".")
    policy = rest
    topic, _, entity = topic.rpartition(".")
    if not topic.startswith("/") or entity not in ENTITIES or policy not in POLICIES:
        raise ConfigError(
            name, "a QoS override is qos_overrides.<resolved topic>.<publisher|subscription>.<policy>, "
            f"policy one of {', '.join(POLICIES)}",
        )
    return topic, entity, policy


def _value(name: str, policy: str, value: Any) -> Any:
    if policy == "depth":
        if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_DEPTH:
            raise ConfigError(name, f"the depth must be an integer in 1 … {MAX_DEPTH} (got {value!r})")
        return value
    text = str(value).strip().lower()
    if text not in POLICIES[policy]:
        raise ConfigError(name, f"must be one of {', '.join(POLICIES[policy])} (got {value!r})")
    return text


def check(overrides: Mapping[str, Any], endpoints: Iterable[tuple[str, str]]) -> dict[str, Any]:
    """The overrides with their values normalized, if each names one of ``endpoints`` ((resolved
    topic, ``publisher`` | ``subscription``) pairs of the rig) and a valid policy and value.

    Raises:
        ConfigError: naming the first override that does not apply.
    """
    known = set(endpoints)
    checked: dict[str, Any] = {}
    for name, value in overrides.items():
        topic, entity, policy = _parse(name)
        if (topic, entity) not in known:
            have = ", ".join(sorted(f"{t} ({e})" for t, e in known))
            raise ConfigError(name, f"the rig has no {entity} on {topic}; it has: {have}")
        checked[name] = _value(name, policy, value)
    return checked


def applied(profile: QosProfile, overrides: Mapping[str, Any], topic: str, entity: str) -> QosProfile:
    """``profile`` with the (checked) overrides of ``topic``'s ``entity`` applied."""
    changes: dict[str, Any] = {}
    for name, value in overrides.items():
        where, kind, policy = _parse(name)
        if (where, kind) != (topic, entity):
            continue
        if policy == "reliability":
            changes["reliable"] = value == "reliable"
        elif policy == "durability":
            changes["transient_local"] = value == "transient_local"
        elif policy == "history":
            changes["keep_all"] = value == "keep_all"
        else:
            changes["depth"] = int(value)
    return replace(profile, **changes) if changes else profile


__all__ = ["ENTITIES", "POLICIES", "PREFIX", "applied", "check", "is_override"]
