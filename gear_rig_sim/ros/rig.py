"""The real-time rig: the simulator paced to the wall clock, published through a transport.

Every tick (``rig.tick_rate``, steady clock) the rig works out how many output samples the
wall clock has made due (elapsed wall time x ``rig.real_time_factor`` / sample period, counted
in whole samples, so the remainder carries over), advances the model by exactly that many in
one :meth:`Simulator.advance` call, and publishes the block's messages
(:class:`~gear_rig_sim.ros.schedule.MessageSchedule`: the per-quantity topics on the
``rig.publish_rate`` grid of simulated time, ``~/signals`` with every sample once, ``/clock``).
The same messages go to the recorder (a :class:`MessageSink`), so a live recording holds
exactly what subscribers were sent; the block goes to the other sinks (the viewer).
``/diagnostics`` goes out about once a second of wall time, to subscribers and recorder alike.
If the CPU cannot keep up, a tick advances at most :data:`MAX_CATCHUP_TICKS` ticks' worth of
samples, the rig falls behind and ``/diagnostics`` says so (lag, overruns, WARN level).

``~/torque_cmd`` (std_msgs/Float64, N m) sets the pinion drive torque: an accepted command
runs an extra tick at once (inputs are read at the start of a tick), so the block published
right away, the samples not computed before its arrival, already feels it; non-finite values
and values beyond ``load.max_torque`` are refused with a warning and counted as dropped. The
kernel releases the GIL; on the ``rclpy`` side commands and parameter services are served by
the executor's thread while the timers run on the main thread, on the ``dds`` side both run on
the main thread. Refused commands are logged at most once a second, with their count.

The rig talks like a ROS node: a start line (node, backend, rates, sinks), every applied
parameter change, a status line every :data:`STATUS_PERIOD` s of wall time (simulation time,
real-time factor, lag, pressure angle, contact ratio, pinion speed) and a stop line, through
rclpy's logger on the ``rclpy`` side and Python's ``logging`` in the same words on the ``dds``
side.

Torque profiles (gear_rig_sim.model.profiles): ``profile.*`` in the parameters run from the start;
setting ``profile.*`` ROS parameters while the rig runs starts that step or ramp from the
present torque, ``profile.start`` s later; a torque command ends a running profile.

:meth:`Rig.request_stop` (SIGINT and SIGTERM, through :mod:`gear_rig_sim.interrupts`, from the
first instant of :func:`gear_rig_sim.cli.run.run_rig`) stops it gracefully: the last
(partial) block is published, the sinks are closed, the transport is shut down.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol, runtime_checkable

import numpy as np

from gear_rig_sim.errors import ConfigError, GearRigError
from gear_rig_sim.model.params import Parameters, Profile
from gear_rig_sim.model.signals import INDEX, SampleBlock
from gear_rig_sim.model.simulator import Simulator, samples_in
from gear_rig_sim.ros import messages as msgs
from gear_rig_sim.ros.messages import TOPICS
from gear_rig_sim.ros.schedule import MessageSchedule, Outgoing, stamp_ns
from gear_rig_sim.ros.transport.base import Publisher, Transport

#: The most ticks' worth of samples one tick may compute when catching up.
MAX_CATCHUP_TICKS = 10

#: Wall-clock period of ``/diagnostics``, s.
DIAGNOSTICS_PERIOD = 1.0

#: Wall-clock period of the status line in the log, s.
STATUS_PERIOD = 5.0

#: Shortest wall-clock interval between two warnings about refused commands, s.
REFUSAL_LOG_PERIOD = 1.0

#: Parameters that may change while the rig runs (through ROS parameters). Setting any
#: ``profile.*`` starts that torque profile (gear_rig_sim.model.profiles) from the present torque,
#: ``profile.start`` seconds of simulated time after the change.
PROFILE_PARAMETERS = ("profile.type", "profile.start", "profile.duration", "profile.torque")
LIVE_PARAMETERS = ("load.drive_torque", "rig.real_time_factor", *PROFILE_PARAMETERS)


class Sink(Protocol):
    """Something that consumes the rig's sample blocks (the Rerun viewer, the MCAP recorder)."""

    def write(self, block: SampleBlock, torque: float) -> None:
        """Consume one block of consecutive samples; ``torque`` is the drive torque in force
        during the block, N m."""

    def close(self) -> None:
        """Finish (flush, finalize files); called once when the rig stops."""


@runtime_checkable
class MessageSink(Protocol):
    """A sink that takes the messages the rig published instead of its blocks (the MCAP
    recorder of a live run: the recording then holds exactly what subscribers were sent)."""

    def write_messages(self, messages: Sequence[Outgoing]) -> None:
        """Record messages in the order they were published."""

    def close(self) -> None:
        """Finish; called once when the rig stops."""


#: ``factory(params, resolve)`` makes sinks from the final parameters; ``resolve(name)`` gives a
#: topic name as the node resolves it (namespace, ``~``, remapping), for the recording.
SinkFactory = Callable[[Parameters, Callable[[str], str]], Sequence[Sink]]


@dataclass
class RigStats:
    """Counters of the running rig (totals since the start)."""

    ticks: int = 0
    samples: int = 0  #: samples published
    overruns: int = 0  #: ticks whose work took longer than the tick period
    commands_accepted: int = 0
    commands_dropped: int = 0
    kernel_time: float = 0.0  #: s of wall time inside Simulator.advance
    steps: int = 0  #: integrator steps taken
    lag: float = 0.0  #: s (wall) the newest sample is behind its due time, at the last tick
    command_latency: float = math.nan  #: s from receiving the last applied command to its block's publication
    window: dict[str, float] = field(default_factory=dict)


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


class Rig:
    """The live rig on one transport.

    Args:
        params: validated parameters (``rig.*`` set the pacing).
        transport: the middleware (:func:`gear_rig_sim.ros.transport.make_transport`).
        sinks: objects with ``write(block)`` and ``close()``.
        simulator: an existing simulator (default: a new one from ``params``).
    """

    def __init__(
        self,
        params: Parameters,
        transport: Transport,
        sinks: Sequence[Sink] = (),
        simulator: Simulator | None = None,
    ) -> None:
        self.params = params
        self.transport = transport
        self.sim = simulator if simulator is not None else Simulator(params)
        self.sim.advance(0)  # compile (or load) the kernel before the clock starts
        self.stats = RigStats()
        self._sinks = list(sinks)
        self._message_sinks = [sink for sink in self._sinks if isinstance(sink, MessageSink)]
        self._block_sinks = [sink for sink in self._sinks if not isinstance(sink, MessageSink)]
        self._schedule = MessageSchedule(params)
        self._log = transport.logger
        self._period = params.sample_period
        self._tick_period = 1.0 / params.rig.tick_rate
        self._rtf = params.rig.real_time_factor
        self._limit: int | None = None
        self._lock = threading.Lock()
        self._pending_torque: tuple[float, float] | None = None  # (value, wall time received)
        self._pending_rtf: float | None = None
        self._pending_profile: Profile | None = None
        self._stopping = threading.Event()
        self._tick_lock = threading.RLock()
        self._running = False  # between run()'s start and finish(): commands trigger ticks
        self._finished = False
        self._anchor_wall = 0.0
        self._anchor_unix = 0.0
        self._anchor_index = self.sim.sample_index
        self._window_start = (0.0, 0, 0.0, 0, 0.0, 0)
        self._lag_max = 0.0
        self._refusals = RefusalLog(self._log, REFUSAL_LOG_PERIOD)
        self._last_status = -math.inf
        self._newest: np.ndarray | None = None  # the newest published sample (a column of the block)
        self._publishers: dict[str, Publisher] = {}
        for key, spec in TOPICS.items():
            if spec.incoming or (key == "clock" and not params.rig.publish_clock):
                continue
            self._publishers[key] = transport.create_publisher(spec)
        transport.create_subscription(TOPICS["torque_cmd"], self._on_torque_cmd)
        transport.on_parameter_change(self._on_parameters)

    # --- inputs (any thread) ----------------------------------------------------------------
    def _on_torque_cmd(self, msg: Any) -> None:
        value = float(msg.data)
        limit = self.params.load.max_torque
        if not math.isfinite(value) or abs(value) > limit:
            with self._lock:
                self.stats.commands_dropped += 1
            self._refusals.refused(
                self.transport.now(),
                f"torque command {value!r} N m: it must be finite and within +/-{limit:g} N m (load.max_torque)",
            )
            return
        with self._lock:
            self._pending_torque = (value, self.transport.now())
            self.stats.commands_accepted += 1
        if self._running:
            self.tick()  # an extra tick now: its block (the samples not yet computed) feels the command

    def _on_parameters(self, changes: dict[str, Any]) -> str | None:
        fixed = sorted(set(changes) - set(LIVE_PARAMETERS))
        if fixed:
            live = ", ".join(LIVE_PARAMETERS)
            return f"{', '.join(fixed)} cannot change while the rig runs (restart it); live: {live}"
        with self._lock:
            if "load.drive_torque" in changes:
                self._pending_torque = (float(changes["load.drive_torque"]), self.transport.now())
            if "rig.real_time_factor" in changes:
                self._pending_rtf = float(changes["rig.real_time_factor"])
            profile = {k: changes[k] for k in PROFILE_PARAMETERS if k in changes}
            if profile:
                try:
                    self.params = self.params.with_overrides(profile)
                except ConfigError as exc:
                    return str(exc)
                self._pending_profile = self.params.profile
        applied = ", ".join(f"{key} = {value!r}" for key, value in sorted(changes.items()))
        self._log.info(f"parameters set: {applied}")
        return None

    def request_stop(self) -> None:
        """Stop at the next opportunity (safe from signal handlers and other threads)."""
        self._stopping.set()
        self.transport.request_stop()

    # --- the loop -----------------------------------------------------------------------------
    def run(self, duration: float | None = None) -> RigStats:
        """Run until stopped (signal, :meth:`request_stop`) or ``duration`` simulated seconds."""
        if duration is not None:
            self._limit = self.sim.sample_index + samples_in(duration, self._period)
        self._anchor(self.transport.now())
        self._window_start = self._window_now()
        self._running = True
        self.transport.create_timer(self._tick_period, self.tick)
        self.transport.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics)
        self._log.info(self._start_line())
        try:
            if not self._stopping.is_set():
                self.transport.spin()
        finally:
            self.finish()
        return self.stats

    def _start_line(self) -> str:
        p = self.params
        node = self.transport.node_path
        sinks = [
            f"recording to {sink.path}" if hasattr(sink, "path")
            else f"viewer {getattr(sink, 'mode', type(sink).__name__)}"
            for sink in self._sinks
        ]
        return (
            f"rig {node} running on {self.transport.name}: {p.model} model, dt {p.integrator.dt:g} s, "
            f"{p.output.sample_rate:g} Hz output, {1.0 / self._tick_period:g} Hz ticks, "
            f"{p.rig.publish_rate:g} Hz per-quantity topics, real-time factor {self._rtf:g}, "
            f"drive torque {self.sim.torque:g} N m" + "".join(f"; {s}" for s in sinks)
        )

    def _anchor(self, wall: float) -> None:
        self._anchor_wall = wall
        self._anchor_unix = time.time()
        self._anchor_index = self.sim.sample_index

    def _due(self, wall: float) -> int:
        """Absolute index the next sample must reach so that every due sample exists."""
        elapsed = max(wall - self._anchor_wall, 0.0)
        due = self._anchor_index + math.floor(elapsed * self._rtf / self._period + 1e-9)
        return due if self._limit is None else min(due, self._limit)

    def _apply_inputs(self) -> float | None:
        with self._lock:
            torque, self._pending_torque = self._pending_torque, None
            rtf, self._pending_rtf = self._pending_rtf, None
            profile, self._pending_profile = self._pending_profile, None
        if profile is not None:
            self.sim.start_torque_profile(profile.type, profile.torque, profile.start, profile.duration)
        if rtf is not None and rtf != self._rtf:
            self._rtf = rtf
            self._anchor(self.transport.now())
        if torque is None:
            return None
        try:
            self.sim.set_torque(torque[0])
        except ConfigError as exc:
            with self._lock:
                self.stats.commands_dropped += 1
            self._refusals.refused(self.transport.now(), f"torque {torque[0]!r} N m: {exc}")
            return None
        return torque[1]

    def tick(self, final: bool = False) -> None:
        """Advance to the wall clock and publish (the tick timer's callback; also run at once
        when a torque command arrives). Serialized: a tick from another thread waits."""
        with self._tick_lock:
            self._tick(final)

    def _tick(self, final: bool) -> None:
        if self._finished:
            return
        start = self.transport.now()
        received = self._apply_inputs()
        cap = max(1, round(MAX_CATCHUP_TICKS * self._tick_period * self._rtf / self._period))
        n = min(self._due(start) - self.sim.sample_index, cap)
        if n > 0:
            first = self.sim.sample_index
            torque = self.sim.torque
            k0 = time.perf_counter()
            block = self.sim.advance(n)
            kernel = time.perf_counter() - k0
            self._publish_block(block, first, torque)
            st = self.stats
            st.kernel_time += kernel
            st.steps += n * self.params.decimation
            st.samples += n
            if received is not None:
                st.command_latency = self.transport.now() - received
        end = self.transport.now()
        self.stats.ticks += 1
        if end - start > self._tick_period:
            self.stats.overruns += 1
        made = self.sim.sample_index - self._anchor_index
        self.stats.lag = max((end - self._anchor_wall) - made * self._period / self._rtf, 0.0)
        self._lag_max = max(self._lag_max, self.stats.lag)
        if self._limit is not None and self.sim.sample_index >= self._limit and not final:
            self.request_stop()

    def _publish(self, outgoing: Sequence[Outgoing]) -> None:
        """Publish, then hand the same messages (serialized once) to the recording sinks."""
        for item in outgoing:
            self._publishers[item.key].publish_cdr(item.cdr)
        for sink in self._message_sinks:
            sink.write_messages(outgoing)

    def _publish_block(self, block: SampleBlock, first: int, torque: float) -> None:
        self._publish(self._schedule.messages(block.data, first, torque))
        self._newest = block.data[:, -1]
        for sink in self._block_sinks:
            sink.write(block, torque)

    # --- diagnostics --------------------------------------------------------------------------
    def _window_now(self) -> tuple[float, int, float, int, float, int]:
        st = self.stats
        return (self.transport.now(), self.sim.sample_index, st.kernel_time, st.steps, time.process_time(), st.overruns)

    def diagnostic_values(self) -> dict[str, Any]:
        """The figures ``/diagnostics`` reports (window: since the previous report)."""
        wall0, index0, kernel0, steps0, cpu0, overruns0 = self._window_start
        wall1, index1, kernel1, steps1, cpu1, overruns1 = now = self._window_now()
        self._window_start = now
        span = max(wall1 - wall0, 1e-9)
        steps = steps1 - steps0
        st = self.stats
        with self._lock:
            accepted, dropped = st.commands_accepted, st.commands_dropped
        lag_max, self._lag_max = self._lag_max, st.lag
        values: dict[str, Any] = {
            "real_time_factor": (index1 - index0) * self._period / span,
            "real_time_factor_target": self._rtf,
            "lag": st.lag,
            "lag_max": lag_max,
            "kernel_time_per_step": (kernel1 - kernel0) / steps if steps else math.nan,
            "kernel_share": (kernel1 - kernel0) / span,
            "cpu_share": (cpu1 - cpu0) / span,
            "overruns": st.overruns,
            "overruns_window": overruns1 - overruns0,
            "dropped_commands": dropped,
            "accepted_commands": accepted,
            "command_latency": st.command_latency,
            "drive_torque": self.sim.torque,
            "sim_time": self.sim.time,
            "samples": st.samples,
            "ticks": st.ticks,
            "sample_rate": self.params.output.sample_rate,
            "tick_rate": 1.0 / self._tick_period,
            "anchor_unix_time": self._anchor_unix,
            "anchor_sim_time": self._anchor_index * self._period,
            "backend": self.transport.name,
        }
        st.window = {k: v for k, v in values.items() if isinstance(v, float)}
        return values

    def publish_diagnostics(self) -> None:
        """Publish ``/diagnostics`` and, every :data:`STATUS_PERIOD` s, log the status line (the
        diagnostics timer's callback; serialized with the ticks)."""
        with self._tick_lock:
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        values = self.diagnostic_values()
        now = self.transport.now()
        self._refusals.flush(now)
        if now - self._last_status >= STATUS_PERIOD - 0.5 * DIAGNOSTICS_PERIOD and self._running:
            self._last_status = now
            self._log.info(self._status_line(values))
        behind = values["lag"] > 2.0 * self._tick_period or values["overruns_window"] > 0
        level = msgs.WARN if behind else msgs.OK
        message = (
            f"falling behind: lag {values['lag'] * 1e3:.1f} ms, {values['overruns_window']} overruns"
            if behind
            else "running in real time"
        )
        t = self.sim.time - self._period
        t = max(t, 0.0)
        self._publish([Outgoing("diagnostics", msgs.diagnostics_msg(t, level, message, values), stamp_ns(t))])

    def _status_line(self, values: dict[str, Any]) -> str:
        line = (
            f"t = {values['sim_time']:.3f} s, real-time factor {values['real_time_factor']:.3f}, "
            f"lag {values['lag'] * 1e3:.1f} ms"
        )
        if self._newest is not None:
            col = self._newest
            alpha = float(col[INDEX["pressure_angle"]])
            line += (
                f", pressure angle {alpha:.5f} rad ({math.degrees(alpha):.3f} deg), "
                f"contact ratio {float(col[INDEX['contact_ratio']]):.4f}, "
                f"pinion speed {float(col[INDEX['dtheta1']]):.2f} rad/s"
            )
        return line + f", drive torque {values['drive_torque']:g} N m"

    # --- stopping -----------------------------------------------------------------------------
    def finish(self) -> None:
        """Publish the last block and the last diagnostics, close the sinks and the transport."""
        if self._finished:
            return
        self._running = False
        try:
            self.tick(final=True)
            self.publish_diagnostics()
            self._refusals.flush(math.inf)
        except GearRigError as exc:
            self._log.warning(f"last block not published: {exc}")
        finally:
            self._finished = True
            for sink in self._sinks:
                try:
                    sink.close()
                except Exception as exc:  # noqa: BLE001 - one failing sink must not keep the others open
                    self._log.warning(f"closing {type(sink).__name__} failed: {exc}")
            self.transport.shutdown()
        self._log.info(
            f"rig stopped at t = {self.sim.time:.6f} s after {self.stats.samples} samples, "
            f"{self.stats.overruns} overruns, {self.stats.commands_accepted} commands accepted, "
            f"{self.stats.commands_dropped} refused"
        )


__all__ = [
    "LIVE_PARAMETERS",
    "MAX_CATCHUP_TICKS",
    "STATUS_PERIOD",
    "MessageSink",
    "RefusalLog",
    "Rig",
    "RigStats",
    "Sink",
    "SinkFactory",
]

