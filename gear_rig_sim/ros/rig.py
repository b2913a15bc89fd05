"""The real-time rig: the simulator paced to the wall clock, published through a transport.

The rig node's lifecycle and its tick; the pacing (:mod:`~gear_rig_sim.ros.pacing`), the command
inbox (:mod:`~gear_rig_sim.ros.commands`) and the self-report (:mod:`~gear_rig_sim.ros.diagnostics`)
have modules of their own.

Every tick (``rig.tick_rate``, steady clock) the rig works out how many output samples the
wall clock has made due (elapsed wall time x ``rig.real_time_factor`` / sample period, counted
in whole samples, so the remainder carries over), advances the model by exactly that many in
one :meth:`Simulator.advance` call, and publishes the block's messages
(:class:`~gear_rig_sim.messages.schedule.MessageSchedule`: the per-quantity topics on the
``rig.publish_rate`` grid of simulated time, ``~/signals`` with every sample once, ``/clock``).
The same messages go to the recorder (a :class:`MessageSink`), so a live recording holds
exactly what subscribers were sent; the block goes to the other sinks (the viewer).
``/diagnostics`` goes out about once a second of wall time, to subscribers and recorder alike.
If the CPU cannot keep up, a tick advances at most
:data:`~gear_rig_sim.ros.pacing.MAX_CATCHUP_TICKS` ticks' worth of samples, the rig falls behind
and ``/diagnostics`` says so (lag, overruns, WARN level).

``~/torque_cmd`` (std_msgs/Float64, N m) sets the pinion drive torque (torque mode),
``~/speed_cmd`` (rad/s) the speed set-point (speed mode: the PI controller sets the torque),
``~/load_cmd`` (N m) the brake torque on the gear; a command that switches the drive's mode is
logged. An accepted command runs an extra tick at once (inputs are read at the start of a
tick), so the block published right away, the samples not computed before its arrival,
already feels it; non-finite and out-of-range values are refused with a warning and counted as
dropped. Every command received is counted as accepted, refused or superseded
(:class:`~gear_rig_sim.ros.commands.CommandInbox`); the subscription is reliable and keeps all
history, so none is lost in the middleware under a flood. The
kernel releases the GIL; on the ``rclpy`` side commands and parameter services are served by
the executor's thread while the timers run on the main thread, on the ``dds`` side both run on
the main thread. Refused commands, and switches of the drive's mode, are logged at most once a
second, with their count.

If the model fails in a tick (:class:`~gear_rig_sim.errors.SimulationError`: the integration
diverged, e.g. a torque too large for the bearings), the rig publishes an ERROR ``/diagnostics``
status with the error's text, logs one ERROR line and stops as it does on a signal (the blocks
before the failure published, the sinks closed, the recording finalized); :meth:`Rig.run` then
raises the error (exit status 1 from the command line).

The rig talks like a ROS node: a start line (node, backend, rates, sinks), every applied
parameter change, a status line every :data:`~gear_rig_sim.ros.diagnostics.STATUS_PERIOD` s of
wall time (simulation time, real-time factor, lag, pressure angle, contact ratio, pinion speed)
and a stop line, through
rclpy's logger on the ``rclpy`` side and Python's ``logging`` in the same words on the ``dds``
side.

Profiles (gear_rig_sim.model.torque_profile): ``profile.*`` in the parameters run from the start;
setting ``profile.*`` ROS parameters while the rig runs starts that step or ramp from the
present torque (speed mode: set-point), ``profile.start`` s later; a drive command ends a
running profile.

:meth:`Rig.request_stop` (SIGINT and SIGTERM, through :mod:`gear_rig_sim.interrupts`, from the
first instant of :func:`gear_rig_sim.cli.run.run_rig`) stops it gracefully: the last
(partial) block is published, the sinks are closed, the transport is shut down.
"""

from __future__ import annotations

import copy
import math
import threading
import time
from collections.abc import Callable, Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np

from gear_rig_sim.errors import ConfigError, GearRigError, SimulationError
from gear_rig_sim.messages import interface as msgs
from gear_rig_sim.messages.interface import TOPICS
from gear_rig_sim.messages.schedule import MessageSchedule, Outgoing, stamp_ns
from gear_rig_sim.model._jit import kernels_cached
from gear_rig_sim.model.channels import SampleBlock, samples_in
from gear_rig_sim.model.events import Event
from gear_rig_sim.model.params import LIVE_PARAMETERS, Parameters
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.ros.commands import REFUSAL_LOG_PERIOD, Command, CommandInbox, HeldBackLog
from gear_rig_sim.ros.diagnostics import (
    DIAGNOSTICS_PERIOD,
    STATUS_PERIOD,
    DiagnosticsWindow,
    RigStats,
    Snapshot,
    failure_report,
    report,
    status_line,
)
from gear_rig_sim.ros.pacing import Pacer
from gear_rig_sim.ros.transport.base import Publisher, Transport

#: Shortest wall-clock interval between two DEBUG lines about the ticks, s.
TICK_DEBUG_PERIOD = 1.0


class Sink(Protocol):
    """Something that consumes the rig's sample blocks (the Rerun viewer)."""

    def write(self, block: SampleBlock) -> None:
        """Consume one block of consecutive samples."""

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


#: What the rig feeds: blocks (:class:`Sink`) or published messages (:class:`MessageSink`).
RigSink = Sink | MessageSink

#: ``factory(params, resolve)`` makes sinks from the final parameters; ``resolve(name)`` gives a
#: topic name as the node resolves it (namespace, ``~``, remapping), for the recording.
SinkFactory = Callable[[Parameters, Callable[[str], str]], Sequence[RigSink]]


def _switches(count: int, last: str) -> str:
    return last if count == 1 else f"{count} drive mode switches (the last shown): {last}"


class Rig:
    """The live rig on one transport.

    Args:
        params: validated parameters (``rig.*`` set the pacing).
        transport: the middleware (:func:`gear_rig_sim.ros.transport.make_transport`).
        sinks: :class:`Sink` (blocks) and :class:`MessageSink` (published messages) objects.
        simulator: an existing simulator (default: a new one from ``params``).
        paused: built paused (a managed node's configuration): nothing advances or is
            published until :meth:`start`.
    """

    def __init__(
        self,
        params: Parameters,
        transport: Transport,
        sinks: Sequence[RigSink] = (),
        simulator: Simulator | None = None,
        paused: bool = False,
    ) -> None:
        self.params = params
        self.transport = transport
        self._log = transport.logger
        self.sim = simulator if simulator is not None else Simulator(params)
        cached = kernels_cached()
        if not cached:
            self._log.info("compiling the model's kernels (numba; about 20 s on a first start, cached afterwards)")
        started = time.perf_counter()
        self._schedule = MessageSchedule(params)
        self._warm_up()
        if not cached:
            self._log.info(f"kernels compiled in {time.perf_counter() - started:.1f} s")
        self.stats = RigStats()
        self._sinks = list(sinks)
        self._message_sinks = [sink for sink in self._sinks if isinstance(sink, MessageSink)]
        self._block_sinks = [sink for sink in self._sinks if not isinstance(sink, MessageSink)]
        self._period = params.sample_period
        self.pacer = Pacer(self._period, 1.0 / params.rig.tick_rate, params.rig.real_time_factor)
        self.pacer.anchor(0.0, self.sim.sample_index)
        self.inbox = CommandInbox(params, self._log)
        #: mode switches, said at most once a second (a command flood switches thousands of times)
        self._switches = HeldBackLog(lambda line: self._log.info(line), REFUSAL_LOG_PERIOD, _switches)
        self._window = DiagnosticsWindow()
        self._stopping = threading.Event()
        self._tick_lock = threading.RLock()
        self._running = False  # between run()'s start and finish(): commands trigger ticks
        self._paused = paused  # a managed node's inactive state: no ticks until start() again
        self._finished = False
        self.failure: SimulationError | None = None  #: why the simulation stopped, if it failed
        #: why a sink could not finish its file (a full disk at the end), raised by :meth:`run`
        self.sink_failure: GearRigError | None = None
        self._last_status = -math.inf
        self._last_tick_debug = -math.inf
        self._newest: np.ndarray | None = None  # the newest published sample (a column of the block)
        self._last_event: Event | None = None  # the newest event published on ~/events
        self._publishers: dict[str, Publisher] = {}
        for key, spec in TOPICS.items():
            if spec.incoming or (key == "clock" and not params.rig.publish_clock):
                continue
            self._publishers[key] = transport.create_publisher(spec)
        transport.create_subscription(TOPICS["torque_cmd"], self._on_torque_cmd)
        transport.create_subscription(TOPICS["speed_cmd"], self._on_speed_cmd)
        transport.create_subscription(TOPICS["load_cmd"], self._on_load_cmd)
        transport.on_parameter_change(self._on_parameter_change)

    def _warm_up(self) -> None:
        """Compile (or load) the kernels, then make a tick's samples and their messages on a copy
        of the simulator that is thrown away: the first tick then does not pay the first calls of
        the sensor chain, BLAS and the serializers (about 45 ms, a lag of several ticks to catch up)."""
        self.sim.advance(0)
        spare = copy.deepcopy(self.sim)
        first = spare.sample_index
        try:
            block = spare.advance(self.params.samples_per_tick)
        except SimulationError:
            return  # the first tick says so
        self._schedule.messages(block.data, first)

    # --- inputs (any thread) ----------------------------------------------------------------
    def _on_parameter_change(self, changes: dict[str, Any]) -> str | None:
        reason = self.inbox.parameter_change(changes, self.transport.now())
        shown = ", ".join(f"{k} = {v!r}" for k, v in changes.items())
        self._log.debug(f"parameter change {shown}: " + ("accepted" if reason is None else f"refused ({reason})"))
        return reason

    def _on_torque_cmd(self, msg: Any) -> None:
        self._commanded(self.inbox.torque_command(float(msg.data), self.transport.now()))

    def _on_speed_cmd(self, msg: Any) -> None:
        self._commanded(self.inbox.speed_command(float(msg.data), self.transport.now()))

    def _on_load_cmd(self, msg: Any) -> None:
        self._commanded(self.inbox.load_command(float(msg.data), self.transport.now()))

    def _commanded(self, accepted: bool) -> None:
        if accepted and self._running:
            self.tick()  # an extra tick now: its block (the samples not yet computed) feels the command

    def request_stop(self) -> None:
        """Stop at the next opportunity (safe from signal handlers and other threads)."""
        self._stopping.set()
        self.transport.request_stop()

    # --- the loop -----------------------------------------------------------------------------
    def start(self, duration: float | None = None) -> None:
        """Anchor the clock and create the timers (:meth:`run` does this before spinning)."""
        if duration is not None:
            self.pacer.limit = self.sim.sample_index + samples_in(duration, self._period)
        now = self.transport.now()
        self.pacer.anchor(now, self.sim.sample_index)
        self._window.restart(Snapshot.take(now, self.sim.sample_index, self.stats))
        # the first status line about a diagnostics period after each start (a managed node's
        # activation falls anywhere in the diagnostics timer's period)
        self._last_status = now - STATUS_PERIOD + DIAGNOSTICS_PERIOD
        self._paused = False
        self._running = True

    def pause(self) -> None:
        """Publish what the wall clock has made due, then stop advancing (a managed node's
        deactivation); the model keeps its state, and :meth:`start` resumes from it without
        catching up the paused time. Commands received meanwhile apply at the next tick."""
        with self._tick_lock:
            self._tick(final=False)
            self._publish_diagnostics()
            self._running = False
            self._paused = True

    def run(self, duration: float | None = None) -> RigStats:
        """Run until stopped (signal, :meth:`request_stop`) or ``duration`` simulated seconds.

        Raises:
            SimulationError: the model failed in a tick (the rig has stopped and closed its
                sinks; ``/diagnostics`` said so at ERROR level).
            GearRigError: a sink could not finish its file when it was closed (the others
                were closed all the same).
        """
        self.start(duration)
        self.transport.create_timer(self.pacer.tick_period, self.tick)
        self.transport.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics)
        self._log.info(self.start_line())
        try:
            if not self._stopping.is_set():
                self.transport.spin()
        finally:
            self.finish()
        if self.failure is not None:
            raise self.failure
        if self.sink_failure is not None:
            raise self.sink_failure
        return self.stats

    def start_line(self, state: str = "running") -> str:
        """The start line: node, ``state``, backend, model, rates, drive, sinks."""
        p = self.params
        node = self.transport.node_path
        sinks = [
            f"recording to {sink.path}" if hasattr(sink, "path")
            else f"viewer {getattr(sink, 'mode', type(sink).__name__)}"
            for sink in self._sinks
        ]
        return (
            f"rig {node} {state} on {self.transport.name}: {p.model} model, dt {p.integrator.dt:g} s, "
            f"{p.output.sample_rate:g} Hz output, {p.rig.tick_rate:g} Hz ticks, "
            f"{p.rig.publish_rate:g} Hz per-quantity topics, real-time factor {self.pacer.real_time_factor:g}, "
            + self._drive_text() + "".join(f"; {s}" for s in sinks)
        )

    def _drive_setting(self) -> str:
        """What the drive follows now: its speed set-point or its torque."""
        sim = self.sim
        return f"set-point {sim.speed_set_point:g} rad/s" if sim.mode == "speed" else f"drive torque {sim.torque:g} N m"

    def _drive_text(self) -> str:
        sim = self.sim
        text = ("speed mode, " if sim.mode == "speed" else "") + self._drive_setting()
        return text + (f", brake {sim.brake_torque:g} N m" if sim.brake_torque else "")

    def _apply_inputs(self) -> float | None:
        """Apply what the inbox holds; the arrival time of an applied command, if any."""
        inputs = self.inbox.take()
        if inputs.structure is not None:
            try:
                for event in self.sim.set_structure(inputs.structure):
                    self._log.info(f"structure changed at {event.describe()}")
            except ConfigError as exc:
                self._log.warning(f"structure not changed: {exc}")
        if inputs.profile is not None:
            p = inputs.profile
            self.sim.start_profile(p.type, p.torque, p.speed, p.start, p.duration)
            self._log.debug(f"profile {p.type} started at t = {self.sim.time:.6f} s ({p.start:g} s from now)")
        if inputs.real_time_factor is not None:
            self.pacer.retime(inputs.real_time_factor, self.transport.now(), self.sim.sample_index)
            self._log.debug(f"real-time factor {inputs.real_time_factor:g} from t = {self.sim.time:.6f} s")
        received = None
        for command in (inputs.load, inputs.drive):
            if command is not None and self._apply(command):
                received = command.received
        return received

    def _apply(self, command: Command) -> bool:
        """Apply one command to the model (logging a change of drive mode); whether it took."""
        mode = self.sim.mode
        try:
            if command.kind == "torque":
                self.sim.set_torque(command.value)
            elif command.kind == "speed":
                self.sim.set_speed(command.value)
            else:
                self.sim.set_brake(command.value)
        except ConfigError as exc:
            reason = f"{command.kind} {command.value!r}: {exc}"
            if command.command:
                self.inbox.refuse(self.transport.now(), reason, accepted=True)
            else:
                self._log.warning(f"parameter not applied: {reason}")
            return False
        source = TOPICS[f"{command.kind}_cmd"].name if command.command else "a parameter change"
        if self.sim.mode != mode:
            self._switches.note(
                self.transport.now(), f"drive switched from {mode} to {self.sim.mode} mode by {source}: "
                f"{self._drive_setting()}"
            )
        self._log.debug(f"{command.kind} {command.value:g} applied at t = {self.sim.time:.6f} s (from {source})")
        return True

    def tick(self, final: bool = False) -> None:
        """Advance to the wall clock and publish (the tick timer's callback; also run at once
        when a torque command arrives). Serialized: a tick from another thread waits."""
        with self._tick_lock:
            self._tick(final)

    def _tick(self, final: bool) -> None:
        if self._finished or self._paused or self.failure is not None:
            return
        start = self.transport.now()
        received = self._apply_inputs()
        n = self.pacer.samples_for_tick(start, self.sim.sample_index)
        st = self.stats
        if n > 0:
            first = self.sim.sample_index
            k0, c0 = time.perf_counter(), time.thread_time()
            try:
                block = self.sim.advance(n)
            except SimulationError as exc:
                self._fail(exc)
                return
            kernel, cpu = time.perf_counter() - k0, time.thread_time() - c0
            self._publish_block(block, first)
            st.kernel_time += kernel
            st.kernel_cpu += cpu
            st.steps += n * self.params.decimation
            st.samples += n
            if received is not None:
                st.command_latency = self.transport.now() - received
        end = self.transport.now()
        st.ticks += 1
        if end - start > self.pacer.tick_period:
            st.overruns += 1
        st.lag = self.pacer.lag(end, self.sim.sample_index)
        self._window.note_lag(st.lag)
        if end - self._last_tick_debug >= TICK_DEBUG_PERIOD:
            self._last_tick_debug = end
            self._log.debug(
                f"tick {st.ticks}: {n} samples to t = {self.sim.time:.6f} s in {1e3 * (end - start):.2f} ms, "
                f"lag {1e3 * st.lag:.1f} ms, {st.overruns} overruns so far"
            )
        if self.pacer.done(self.sim.sample_index) and not final:
            self.request_stop()

    def _fail(self, error: SimulationError) -> None:
        """The model failed: say so on ``/diagnostics`` (ERROR) and in the log, then stop."""
        self.failure = error
        self._log.error(f"simulation failed: {error}; the rig stops")
        self._publish_diagnostics()
        self.request_stop()

    def _publish(self, outgoing: Sequence[Outgoing]) -> None:
        """Publish, ``/clock`` first (a ``use_sim_time`` node is never behind a stamp the data it
        then gets carries), then hand the same messages (serialized once, in log-time order) to
        the recording sinks."""
        for item in sorted(outgoing, key=lambda item: item.key != "clock"):  # stable: the rest in order
            self._publishers[item.key].publish_cdr(item.cdr)
        for sink in self._message_sinks:
            sink.write_messages(outgoing)

    def _publish_block(self, block: SampleBlock, first: int) -> None:
        outgoing = self._schedule.messages(block.data, first)  # in log-time order already
        events = self.sim.take_events()
        if events:  # placed among the tick's messages by time (a stable sort keeps the tick's order)
            outgoing = sorted([*self._schedule.event_messages(events), *outgoing], key=lambda item: item.stamp)
            self._last_event = events[-1]
        self._publish(outgoing)
        self._newest = block.data[:, -1]
        for sink in self._block_sinks:
            sink.write(block)

    # --- diagnostics --------------------------------------------------------------------------
    def diagnostic_values(self) -> dict[str, Any]:
        """The figures ``/diagnostics`` reports (window: since the previous report)."""
        st = self.stats
        st.commands_accepted, st.commands_dropped, st.commands_superseded = self.inbox.counts()
        end = Snapshot.take(self.transport.now(), self.sim.sample_index, st)
        values = self._window.close(end, st, self._period)
        pacer = self.pacer
        values.update(
            real_time_factor_target=pacer.real_time_factor,
            drive_torque=self.sim.torque,
            sim_time=self.sim.time,
            sample_rate=self.params.output.sample_rate,
            tick_rate=1.0 / pacer.tick_period,
            anchor_unix_time=pacer.anchor_unix,
            anchor_sim_time=pacer.anchor_index * self._period,
            backend=self.transport.name,
            fault_severity=self.sim.fault_severity,
            last_event=self._last_event.describe() if self._last_event is not None else "none",
        )
        st.window = {k: v for k, v in values.items() if isinstance(v, float)}
        return values

    def publish_diagnostics(self) -> None:
        """Publish ``/diagnostics`` and, every :data:`~gear_rig_sim.ros.diagnostics.STATUS_PERIOD`
        s, log the status line (the diagnostics timer's callback; serialized with the ticks)."""
        with self._tick_lock:
            self._publish_diagnostics()

    def _publish_diagnostics(self) -> None:
        values = self.diagnostic_values()
        now = self.transport.now()
        self.inbox.refusals.flush(now)
        self._switches.flush(now)
        due = now - self._last_status >= STATUS_PERIOD - 0.5 * DIAGNOSTICS_PERIOD
        if due and self._running and self.failure is None:
            self._last_status = now
            self._log.info(status_line(values, self._newest))
        if self.failure is not None:
            level, message = failure_report(self.failure)
        else:
            level, message = report(values, self.pacer.tick_period)
        t = max(self.sim.time - self._period, 0.0)
        self._publish([Outgoing("diagnostics", msgs.diagnostics_msg(t, level, message, values), stamp_ns(t))])

    # --- stopping -----------------------------------------------------------------------------
    def finish(self) -> None:
        """Publish the last block and the last diagnostics, close the sinks and the transport;
        harmless to repeat."""
        if self._finished:
            return
        self.close()
        self.transport.shutdown()

    def close(self) -> None:
        """Publish the last block and the last diagnostics and close the sinks, leaving the
        transport up (a managed node's cleanup); harmless to repeat."""
        if self._finished:
            return
        self._running = False
        try:
            if not self._paused:  # a paused rig has published its block and diagnostics
                self.tick(final=True)
                self.publish_diagnostics()
            self.inbox.refusals.flush(math.inf)
            self._switches.flush(math.inf)
        except GearRigError as exc:
            self._log.warning(f"last block not published: {exc}")
        finally:
            self._finished = True
            st = self.stats
            st.commands_accepted, st.commands_dropped, st.commands_superseded = self.inbox.counts()
            for sink in self._sinks:
                try:
                    sink.close()
                except GearRigError as exc:  # the sink said what it kept: run() raises the first
                    self.sink_failure = self.sink_failure or exc
                except Exception as exc:  # noqa: BLE001 - one failing sink must not keep the others open
                    self._log.warning(f"closing {type(sink).__name__} failed: {exc}")
            # said while the node exists, so that /rosout carries it too; the transport's
            # shutdown then waits for reliable readers to acknowledge it
            self._log.info(
                f"rig stopped at t = {self.sim.time:.6f} s after {self.stats.samples} samples, "
                f"{self.stats.overruns} overruns, {self.stats.commands_accepted} commands accepted, "
                f"{self.stats.commands_dropped} refused, {self.stats.commands_superseded} superseded"
                + (" (simulation failed)" if self.failure is not None else "")
            )


__all__ = [
    "LIVE_PARAMETERS",
    "MessageSink",
    "Rig",
    "RigSink",
    "RigStats",
    "Sink",
    "SinkFactory",
]
