"""The rig as a managed (lifecycle) node: ``--lifecycle`` on the ``rclpy`` side.

The node starts *unconfigured* with its parameters declared (params file, ``-p``) and nothing
else; the ``lifecycle_msgs`` services (``/gear_rig/change_state``, ``/gear_rig/get_state``, ...)
move it through ROS 2's node lifecycle:

- **configure** (unconfigured -> inactive): the parameters read and validated, the sinks made
  (the recording opened; after a cleanup, the next configuration records to ``FILE-2.mcap``,
  ``FILE-3.mcap``, ...), the rig built: its publishers and subscriptions created, the model's
  kernels compiled or loaded. Nothing is published yet.
- **activate** (inactive -> active): the clock anchored at the present; the rig ticks, publishes
  and records, ``/diagnostics`` included.
- **deactivate** (active -> inactive): the block due so far and one ``/diagnostics`` published,
  then nothing; the model keeps its state and its simulated time stands still (``/clock``
  too), so activating again resumes from it without catching up the paused wall time.
  Commands received meanwhile apply at the first tick after the activation.
- **cleanup** (inactive -> unconfigured): the recording finalized, the sinks closed, the
  publishers and subscriptions removed.
- **shutdown** (from any primary state): a cleanup if configured, then the process ends
  (exit status 0), as it does on SIGINT/SIGTERM in any state.

``--duration`` counts active simulated time; reaching it ends the process, as without
``--lifecycle``. A transition that fails (a recording that cannot be opened) is logged at
ERROR level and leaves the node in the state it came from. The simulation failing while
active ends the process with exit status 1, as without ``--lifecycle``.

Transitions run on the executor's thread, ticks on the spinning thread; one lock serializes
them, so a tick never sees a half-built or half-closed rig.
"""

from __future__ import annotations

import threading
from collections.abc import Callable

from gear_rig_sim.errors import GearRigError, SimulationError
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.ros.diagnostics import DIAGNOSTICS_PERIOD, RigStats
from gear_rig_sim.ros.rig import Rig, RigSink, SinkFactory
from gear_rig_sim.ros.transport.base import ManagedTransport

#: The transitions a managed rig carries out, as ``lifecycle_msgs`` labels them.
TRANSITIONS = ("configure", "activate", "deactivate", "cleanup", "shutdown")


class ManagedRig:
    """The rig inside a managed node: built on configure, paced while active.

    Args:
        defaults: the parameters before the node's own (config file, ``--set``).
        transport: a transport whose node is a lifecycle node (``lifecycle=True``).
        sink_factory: makes the sinks of each configuration (:func:`gear_rig_sim.cli.run.make_sinks`).
        duration: active simulated seconds after which the process ends (``None``: no limit).
    """

    def __init__(
        self,
        defaults: Parameters,
        transport: ManagedTransport,
        sink_factory: SinkFactory | None = None,
        duration: float | None = None,
    ) -> None:
        self.defaults = defaults
        self.transport = transport
        self._factory = sink_factory
        self._duration = duration
        self._log = transport.logger
        self._lock = threading.Lock()
        self._stopping = threading.Event()
        self.rig: Rig | None = None  #: the configured rig (``None`` while unconfigured)
        self.active = False
        self.stats = RigStats()  #: the figures of the newest rig
        self.failure: SimulationError | None = None
        self._activated = False  # the duration is set on the first activation of a rig
        self._actions: dict[str, Callable[[], None]] = {
            "configure": self._configure,
            "activate": self._activate,
            "deactivate": self._deactivate,
            "cleanup": self._cleanup,
            "shutdown": self._shutdown,
        }
        transport.on_transition(self.transition)

    # --- transitions (the executor's thread) -------------------------------------------------
    def transition(self, name: str) -> str | None:
        """Carry out transition ``name``; ``None``, or the reason it failed."""
        with self._lock:
            try:
                self._actions[name]()
            except GearRigError as exc:
                return str(exc)
        return None

    def _configure(self) -> None:
        params = self.transport.parameters(self.defaults)
        sinks: list[RigSink] = []
        try:
            if self._factory is not None:
                sinks.extend(self._factory(params, self.transport.resolve))
            self.rig = Rig(params, self.transport, sinks, paused=True)
        except BaseException:
            for sink in sinks:
                sink.close()
            self.transport.destroy_endpoints()
            raise
        self._activated = False
        self._log.info(self.rig.start_line("configured"))

    def _activate(self) -> None:
        rig = self._configured()
        rig.start(None if self._activated else self._duration)
        self._activated = True
        self.active = True
        self._log.info(f"rig active from t = {rig.sim.time:.6f} s")

    def _deactivate(self) -> None:
        rig = self._configured()
        self.active = False
        rig.pause()
        self._log.info(f"rig inactive at t = {rig.sim.time:.6f} s (state kept)")

    def _cleanup(self) -> None:
        rig = self._configured()
        self.active = False
        self.rig = None
        rig.close()
        self.stats = rig.stats
        self.failure = self.failure or rig.failure
        if rig.sink_failure is not None:  # a later configuration records anew: say it, go on
            self._log.error(str(rig.sink_failure))
        self.transport.destroy_endpoints()

    def _shutdown(self) -> None:
        if self.rig is not None:
            self._cleanup()
        self.request_stop()

    def _configured(self) -> Rig:
        if self.rig is None:  # rclpy's state machine allows no such transition; kept as a guard
            raise GearRigError("the rig is not configured")
        return self.rig

    # --- timers (the spinning thread) --------------------------------------------------------
    def tick(self) -> None:
        """The tick timer: advance and publish while active."""
        with self._lock:
            if self.active and self.rig is not None:
                self.rig.tick()

    def publish_diagnostics(self) -> None:
        """The diagnostics timer: ``/diagnostics`` while active."""
        with self._lock:
            if self.active and self.rig is not None:
                self.rig.publish_diagnostics()

    # --- running ------------------------------------------------------------------------------
    def request_stop(self) -> None:
        """End the process at the next opportunity (safe from signal handlers and other threads)."""
        self._stopping.set()
        self.transport.request_stop()

    def run(self) -> RigStats:
        """Serve the lifecycle until shutdown, a signal, ``duration`` or a failure.

        Raises:
            SimulationError: the model failed while active (the rig closed its sinks first).
        """
        params = self.transport.parameters(self.defaults)  # the tick rate is read-only: fixed now
        self.transport.create_timer(1.0 / params.rig.tick_rate, self.tick)
        self.transport.create_timer(DIAGNOSTICS_PERIOD, self.publish_diagnostics)
        node = self.transport.node_path
        self._log.info(
            f"managed rig {node} on {self.transport.name}: unconfigured; "
            f"configure and activate it through {node}/change_state"
        )
        try:
            if not self._stopping.is_set():
                self.transport.spin()
        finally:
            with self._lock:
                if self.rig is not None:
                    self._cleanup()
            self.transport.shutdown()
        if self.failure is not None:
            raise self.failure
        return self.stats


__all__ = ["TRANSITIONS", "ManagedRig"]
