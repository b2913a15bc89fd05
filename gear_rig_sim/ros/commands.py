"""The rig's command inbox: drive and load commands and live parameter changes, from any thread.

``~/torque_cmd``, ``~/speed_cmd``, ``~/load_cmd`` and the parameter services arrive on the
middleware's threads; the rig reads what they left at the start of its next tick
(:meth:`CommandInbox.take`). A torque command must be finite and within ``load.max_torque``,
a speed command finite and within ±1e4 rad/s, a load (brake) command finite and in
[0, 1e4] N m; refusals are counted and logged at most once a :data:`REFUSAL_LOG_PERIOD`, with
their count. Only :data:`LIVE_PARAMETERS` may change while the rig runs.

The drive takes one command at a time: a torque command (torque mode) or a speed command
(speed mode, the PI controller of gear_rig_sim.model.drive); the newer replaces the older,
whichever its kind. The brake has its own slot.

Every command received is counted once, at once: *accepted* (valid; applied by a tick, or
waiting for the next one), *refused* (invalid, or refused by the model when applied) or
*superseded* (valid, but replaced by a newer command or parameter change of its slot before a
tick applied it). So accepted + refused + superseded is always the number received.
"""

from __future__ import annotations

import math
import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.params import LIVE_PARAMETERS, PROFILE_PARAMETERS, STRUCTURE_PARAMETERS, Parameters
from gear_rig_sim.model.sections import BRAKE_LIMIT, SPEED_LIMIT, TorqueProfileSettings

#: Shortest wall-clock interval between two warnings about refused commands (and between two
#: lines about the drive's mode switches), s.
REFUSAL_LOG_PERIOD = 1.0



@dataclass(frozen=True)
class Command:
    """One drive or load command waiting for a tick."""

    kind: str  #: ``torque`` (N m), ``speed`` (rad/s) or ``load`` (brake torque, N m)
    value: float
    received: float  #: s (transport clock)
    command: bool  #: from a command topic (counted), not a parameter change


class HeldBackLog:
    """Log lines of one kind at most once per ``period`` s: a line due while another was said
    less than ``period`` ago is held back and counted, and the next line says how many.

    Args:
        emit: calls the logger's method (``log.warning``, ``log.info``), each from a line of
            its own (rclpy's logger refuses one call site with two severities).
        period: the shortest interval between two lines, s (the transport's clock).
        say: ``say(count, last)`` the line for ``count`` occurrences, the newest ``last``.
    """

    def __init__(self, emit: Callable[[str], Any], period: float, say: Callable[[int, str], str]) -> None:
        self._emit = emit
        self._period = period
        self._say = say
        self._lock = threading.Lock()
        self._last = -math.inf
        self._pending = 0
        self._text = ""

    def note(self, now: float, text: str) -> None:
        """One occurrence, ``text`` describing it; logged now or folded into the next line."""
        with self._lock:
            self._pending += 1
            self._text = text
        self.flush(now)

    def flush(self, now: float) -> None:
        """Log what was held back, if a period has passed since the last line."""
        with self._lock:
            if not self._pending or now - self._last < self._period:
                return
            count, text = self._pending, self._text
            self._pending, self._last = 0, now
        self._emit(self._say(count, text))


def _refusals(count: int, reason: str) -> str:
    what = "command refused" if count == 1 else f"{count} commands refused (the last shown)"
    return f"{what}: {reason}; the rig runs on"


@dataclass(frozen=True)
class Inputs:
    """What arrived since the previous tick (``None``: nothing of that kind)."""

    drive: Command | None = None  #: a torque or speed command
    load: Command | None = None  #: a brake command
    real_time_factor: float | None = None
    profile: TorqueProfileSettings | None = None
    structure: dict[str, Any] | None = None  #: STRUCTURE_PARAMETERS → their new values


class CommandInbox:
    """Thread-safe mailbox between the middleware's callbacks and the rig's ticks.

    Args:
        params: the run's parameters (the limits; live changes are validated against them, and
            :attr:`params` follows accepted changes).
        log: the node's logger.
    """

    def __init__(self, params: Parameters, log: Any) -> None:
        self.params = params
        self.accepted = 0  #: commands accepted (applied, or waiting for a tick)
        self.dropped = 0  #: commands refused
        self.superseded = 0  #: commands replaced by a newer one of their slot before a tick applied them
        # a call site of its own: rclpy's logger refuses one site with two severities
        self.refusals = HeldBackLog(lambda line: log.warning(line), REFUSAL_LOG_PERIOD, _refusals)
        self._log = log
        self._lock = threading.Lock()
        self._slots: dict[str, Command | None] = {"drive": None, "load": None}
        self._rtf: float | None = None
        self._profile: TorqueProfileSettings | None = None
        self._structure: dict[str, Any] | None = None

    def torque_command(self, value: float, now: float) -> bool:
        """A ``~/torque_cmd`` of ``value`` N m at ``now``; whether it was accepted."""
        limit = self.params.load.max_torque
        if not math.isfinite(value) or abs(value) > limit:
            return self._refused(
                now, f"torque command {value!r} N m: it must be finite and within +/-{limit:g} N m (load.max_torque)"
            )
        return self._accept("drive", Command("torque", value, now, True))

    def speed_command(self, value: float, now: float) -> bool:
        """A ``~/speed_cmd`` of ``value`` rad/s at ``now``; whether it was accepted."""
        if not math.isfinite(value) or abs(value) > SPEED_LIMIT:
            return self._refused(
                now, f"speed command {value!r} rad/s: it must be finite and within +/-{SPEED_LIMIT:g} rad/s"
            )
        return self._accept("drive", Command("speed", value, now, True))

    def load_command(self, value: float, now: float) -> bool:
        """A ``~/load_cmd`` (brake torque) of ``value`` N m at ``now``; whether it was accepted."""
        if not (math.isfinite(value) and 0.0 <= value <= BRAKE_LIMIT):
            return self._refused(
                now, f"load command {value!r} N m: the brake torque must be finite and in [0, {BRAKE_LIMIT:g}] N m"
            )
        return self._accept("load", Command("load", value, now, True))

    def _refused(self, now: float, reason: str) -> bool:
        self.refuse(now, reason)
        return False

    def _accept(self, slot: str, command: Command) -> bool:
        with self._lock:
            self._replace(slot, command)
        return True

    def _replace(self, slot: str, command: Command) -> None:
        """Hold ``command`` for the next tick; a command held before in ``slot`` is superseded
        (lock held). Commands from topics are counted; parameter changes are not."""
        held = self._slots[slot]
        if held is not None and held.command:
            self.accepted -= 1
            self.superseded += 1
        if command.command:
            self.accepted += 1
        self._slots[slot] = command

    def refuse(self, now: float, reason: str, accepted: bool = False) -> None:
        """Count and log one refused command; ``accepted``: it had been counted as accepted
        (the model refused it when a tick applied it)."""
        with self._lock:
            self.dropped += 1
            if accepted:
                self.accepted -= 1
        self.refusals.note(now, reason)

    def parameter_change(self, changes: dict[str, Any], now: float) -> str | None:
        """Apply a ``set_parameters`` request; the reason it is refused, or ``None``."""
        fixed = sorted(set(changes) - set(LIVE_PARAMETERS))
        if fixed:
            live = ", ".join(LIVE_PARAMETERS)
            return f"{', '.join(fixed)} cannot change while the rig runs (restart it); live: {live}"
        with self._lock:
            try:
                params = self.params.with_overrides(changes)
            except ConfigError as exc:
                return str(exc)
            self.params = params
            if "load.brake_torque" in changes:
                self._replace("load", Command("load", params.load.brake_torque, now, False))
            if "drive.mode" in changes:
                kind = params.drive.mode
                value = params.drive.speed if kind == "speed" else params.load.drive_torque
                self._replace("drive", Command(kind, value, now, False))
            elif "drive.speed" in changes:
                self._replace("drive", Command("speed", params.drive.speed, now, False))
            elif "load.drive_torque" in changes:
                self._replace("drive", Command("torque", params.load.drive_torque, now, False))
            if "rig.real_time_factor" in changes:
                self._rtf = params.rig.real_time_factor
            if any(k in changes for k in PROFILE_PARAMETERS):
                self._profile = params.profile
            if any(k in changes for k in STRUCTURE_PARAMETERS):
                flat = params.to_flat()
                self._structure = {k: flat[k] for k in STRUCTURE_PARAMETERS}
        applied = ", ".join(f"{key} = {value!r}" for key, value in sorted(changes.items()))
        self._log.info(f"parameters set: {applied}")
        return None

    def counts(self) -> tuple[int, int, int]:
        """(accepted, refused, superseded) commands so far."""
        with self._lock:
            return self.accepted, self.dropped, self.superseded

    def take(self) -> Inputs:
        """Everything that arrived since the last call, emptying the inbox."""
        with self._lock:
            drive, load = self._slots["drive"], self._slots["load"]
            self._slots = {"drive": None, "load": None}
            rtf, self._rtf = self._rtf, None
            profile, self._profile = self._profile, None
            structure, self._structure = self._structure, None
        return Inputs(drive, load, rtf, profile, structure)
