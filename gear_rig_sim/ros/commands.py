"""The rig's command inbox: torque commands and live parameter changes, from any thread.

``~/torque_cmd`` and the parameter services arrive on the middleware's threads; the rig reads
what they left at the start of its next tick (:meth:`CommandInbox.take`). A torque command must
be finite and within ``load.max_torque``; refusals are counted and logged at most once a
:data:`REFUSAL_LOG_PERIOD`, with their count. Only :data:`LIVE_PARAMETERS` may change while
the rig runs.

Every torque command received is counted once, at once: *accepted* (valid; applied by a tick,
or waiting for the next one), *refused* (invalid, or refused by the model when applied) or
*superseded* (valid, but replaced by a newer command or ``load.drive_torque`` change before a
tick applied it). So accepted + refused + superseded is always the number received.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass
from typing import Any

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.params import Parameters, TorqueProfileSettings

#: Shortest wall-clock interval between two warnings about refused commands, s.
REFUSAL_LOG_PERIOD = 1.0

#: Parameters that may change while the rig runs (through ROS parameters). Setting any
#: ``profile.*`` starts that torque profile (gear_rig_sim.model.torque_profile) from the present torque,
#: ``profile.start`` seconds of simulated time after the change.
PROFILE_PARAMETERS = ("profile.type", "profile.start", "profile.duration", "profile.torque")
LIVE_PARAMETERS = ("load.drive_torque", "rig.real_time_factor", *PROFILE_PARAMETERS)


class RefusalLog:
    """Warnings about refused commands, at most one per ``period`` s, each with its count."""

    def __init__(self, log: Any, period: float) -> None:
        self._log = log
        self._period = period
        self._lock = threading.Lock()
        self._last = -math.inf
        self._pending = 0
        self._reason = ""

    def refused(self, now: float, reason: str) -> None:
        """One refused command, ``reason`` naming it; logged now or folded into the next line."""
        with self._lock:
            self._pending += 1
            self._reason = reason
        self.flush(now)

    def flush(self, now: float) -> None:
        """Log the refusals held back, if a period has passed since the last line."""
        with self._lock:
            if not self._pending or now - self._last < self._period:
                return
            count, reason = self._pending, self._reason
            self._pending, self._last = 0, now
        what = "command refused" if count == 1 else f"{count} commands refused (the last shown)"
        self._log.warning(f"{what}: {reason}; the rig runs on")


@dataclass(frozen=True)
class Inputs:
    """What arrived since the previous tick (``None``: nothing of that kind)."""

    torque: float | None = None  #: N m
    received: float | None = None  #: s (transport clock) the torque arrived
    command: bool = False  #: the torque came from ``~/torque_cmd`` (not a parameter change)
    real_time_factor: float | None = None
    profile: TorqueProfileSettings | None = None


class CommandInbox:
    """Thread-safe mailbox between the middleware's callbacks and the rig's ticks.

    Args:
        params: the run's parameters (``load.max_torque``; ``profile.*`` changes are validated
            against them, and :attr:`params` follows accepted changes).
        log: the node's logger.
    """

    def __init__(self, params: Parameters, log: Any) -> None:
        self.params = params
        self.accepted = 0  #: torque commands accepted (applied, or waiting for a tick)
        self.dropped = 0  #: torque commands refused
        self.superseded = 0  #: torque commands replaced by a newer torque before a tick applied them
        self.refusals = RefusalLog(log, REFUSAL_LOG_PERIOD)
        self._log = log
        self._lock = threading.Lock()
        self._torque: tuple[float, float, bool] | None = None  # (N m, time received, from a command)
        self._rtf: float | None = None
        self._profile: TorqueProfileSettings | None = None

    def torque_command(self, value: float, now: float) -> bool:
        """A ``~/torque_cmd`` of ``value`` N m at ``now``; whether it was accepted."""
        limit = self.params.load.max_torque
        if not math.isfinite(value) or abs(value) > limit:
            self.refuse(
                now, f"torque command {value!r} N m: it must be finite and within +/-{limit:g} N m (load.max_torque)"
            )
            return False
        with self._lock:
            self._replace_torque((value, now, True))
            self.accepted += 1
        return True

    def _replace_torque(self, torque: tuple[float, float, bool]) -> None:
        """Hold ``torque`` for the next tick; a command held before is superseded (lock held)."""
        if self._torque is not None and self._torque[2]:
            self.accepted -= 1
            self.superseded += 1
        self._torque = torque

    def refuse(self, now: float, reason: str, accepted: bool = False) -> None:
        """Count and log one refused command; ``accepted``: it had been counted as accepted
        (the model refused it when a tick applied it)."""
        with self._lock:
            self.dropped += 1
            if accepted:
                self.accepted -= 1
        self.refusals.refused(now, reason)

    def parameter_change(self, changes: dict[str, Any], now: float) -> str | None:
        """Apply a ``set_parameters`` request; the reason it is refused, or ``None``."""
        fixed = sorted(set(changes) - set(LIVE_PARAMETERS))
        if fixed:
            live = ", ".join(LIVE_PARAMETERS)
            return f"{', '.join(fixed)} cannot change while the rig runs (restart it); live: {live}"
        with self._lock:
            if "load.drive_torque" in changes:
                self._replace_torque((float(changes["load.drive_torque"]), now, False))
            if "rig.real_time_factor" in changes:
                self._rtf = float(changes["rig.real_time_factor"])
            profile = {k: changes[k] for k in PROFILE_PARAMETERS if k in changes}
            if profile:
                try:
                    self.params = self.params.with_overrides(profile)
                except ConfigError as exc:
                    return str(exc)
                self._profile = self.params.profile
        applied = ", ".join(f"{key} = {value!r}" for key, value in sorted(changes.items()))
        self._log.info(f"parameters set: {applied}")
        return None

    def counts(self) -> tuple[int, int, int]:
        """(accepted, refused, superseded) torque commands so far."""
        with self._lock:
            return self.accepted, self.dropped, self.superseded

    def take(self) -> Inputs:
        """Everything that arrived since the last call, emptying the inbox."""
        with self._lock:
            torque, self._torque = self._torque, None
            rtf, self._rtf = self._rtf, None
            profile, self._profile = self._profile, None
        if torque is None:
            return Inputs(real_time_factor=rtf, profile=profile)
        value, received, command = torque
        return Inputs(value, received, command, real_time_factor=rtf, profile=profile)
