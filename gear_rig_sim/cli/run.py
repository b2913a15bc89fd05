"""``gear-rig-sim run`` and ``gear_rig_node``: the live rig's options, sinks and start-up.

Both commands take the same options (``gear_rig_node`` defaults to ``--backend rclpy``, ``run``
to ``auto``) and ``--ros-args``. SIGINT/SIGTERM are turned into a stop request as soon as the
options are read, before the middleware and the kernel load (:mod:`gear_rig_sim.interrupts`).

Exit status: 0 after a signal or ``--duration``; 1 when the model fails while the rig runs (a
torque the bearings cannot carry, a diverging integration: ``/diagnostics`` has said so at
ERROR level, the recording is finalized), with the one line ``gear-rig-sim: simulation failed:
...`` on stderr; 2 for bad options, parameters or middleware.
"""

from __future__ import annotations

import argparse
import contextlib
import itertools
import logging
import os
import re
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any, ClassVar, cast

from gear_rig_sim.cli.command_line import command_line
from gear_rig_sim.cli.options import (
    OneLineParser,
    add_config_options,
    add_rerun_option,
    check_duration,
    check_output,
    check_rerun,
    resolve_params,
)
from gear_rig_sim.errors import ConfigError
from gear_rig_sim.interrupts import StopRequest, stop_on_signals

if TYPE_CHECKING:
    from gear_rig_sim.model.params import Parameters
    from gear_rig_sim.ros.rig import RigSink, RigStats, SinkFactory

#: The middleware sides (gear_rig_sim.ros.transport.base.BACKEND_CHOICES, kept here so that
#: building the parser imports no middleware).
BACKENDS = ("auto", "rclpy", "dds")
#: What ``--record`` writes: MCAP alone.
RECORD_SUFFIXES = (".mcap",)

ROS_ARGS_HELP = (
    "ROS arguments follow --ros-args (up to a lone --), on either backend: --params-file FILE, "
    "-p NAME:=VALUE, -r FROM:=TO, -r __ns:=/NS, -r __node:=NAME."
)


def add_run_options(parser: argparse.ArgumentParser, default_backend: str) -> None:
    """Options of the live rig, shared by ``gear-rig-sim run`` and ``gear_rig_node``."""
    parser.add_argument("--backend", choices=BACKENDS, default=default_backend,
                        help="middleware: rclpy, Cyclone DDS with ROS 2 naming, or auto (rclpy where "
                        "importable) (default: %(default)s)")
    add_config_options(parser)
    parser.add_argument("--duration", type=float, metavar="S",
        help="stop after S simulated seconds (default: until SIGINT/SIGTERM)")
    parser.add_argument("--record", metavar="FILE.mcap", help="record every topic to a rosbag2-compatible MCAP file")
    add_rerun_option(parser)
    parser.add_argument("--lifecycle", action="store_true",
        help="a managed node (rclpy only): starts unconfigured; configure, activate, deactivate, cleanup "
        "and shutdown through the lifecycle_msgs services; data flow only while active")
    parser.set_defaults(handler=run_command, ros_args=[])
    parser.epilog = ROS_ARGS_HELP


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``run`` subcommand."""
    run = sub.add_parser("run", help="the real-time rig: ROS 2 topics, optional recording and viewer")
    add_run_options(run, default_backend="auto")


class RosLogFormatter(logging.Formatter):
    """rcutils' console format for the dds side: ``RCUTILS_CONSOLE_OUTPUT_FORMAT`` if set, else
    rclpy's default ``[{severity}] [{time}] [{name}]: {message}`` (``[INFO] [1700000000.123456789]
    [gear_rig]: text``), with rcutils' tokens severity, name, message, function_name, file_name,
    line_number, time, time_as_nanoseconds and date_time_with_ms."""

    LEVELS: ClassVar[dict[str, str]] = {"WARNING": "WARN", "CRITICAL": "FATAL"}
    DEFAULT = "[{severity}] [{time}] [{name}]: {message}"
    TOKENS = re.compile(r"\{(severity|name|message|function_name|file_name|line_number|time|time_as_nanoseconds|"
                        r"date_time_with_ms)\}")

    def __init__(self, template: str | None = None) -> None:
        super().__init__()
        given = os.environ.get("RCUTILS_CONSOLE_OUTPUT_FORMAT") if template is None else template
        self.template = given or self.DEFAULT

    def format(self, record: logging.LogRecord) -> str:
        seconds = int(record.created)
        nanoseconds = int(round((record.created - seconds) * 1e9))
        local = time.localtime(record.created)
        values = {
            "severity": self.LEVELS.get(record.levelname, record.levelname), "name": record.name,
            "message": record.getMessage(), "function_name": record.funcName, "file_name": record.pathname,
            "line_number": str(record.lineno), "time": f"{seconds}.{nanoseconds:09d}",
            "time_as_nanoseconds": str(seconds * 1_000_000_000 + nanoseconds),
            "date_time_with_ms": time.strftime("%Y-%m-%d %H:%M:%S", local) + f".{nanoseconds // 1_000_000:03d}",
        }
        return self.TOKENS.sub(lambda m: values[m.group(1)], self.template)


def configure_logging() -> None:
    """INFO and above to stderr in rclpy's format, unless the program set up logging itself."""
    root = logging.getLogger()
    if not root.handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(RosLogFormatter())
        root.addHandler(handler)
        root.setLevel(logging.INFO)


def run_command(args: argparse.Namespace) -> int:
    """The live rig until SIGINT/SIGTERM or ``--duration``; a failed simulation raises
    :class:`~gear_rig_sim.errors.SimulationError` (exit status 1 through the dispatch)."""
    stop = StopRequest()  # SIGINT/SIGTERM from here on stop the rig gracefully, even before it exists
    with stop_on_signals(stop.set):
        params = resolve_params(args)
        if args.duration is not None:
            check_duration(args.duration, params)
        if args.record:
            check_output(Path(args.record), overwrite=False, option="--record", overwrite_option=None,
                         suffixes=RECORD_SUFFIXES)
        check_rerun(args.rerun)
        configure_logging()
        config = str(args.config) if args.config else None
        factory = make_sinks(args.record, args.rerun, config) if (args.record or args.rerun) else None
        run_rig(params, backend=args.backend, duration=args.duration, ros_args=args.ros_args,
                sink_factory=factory, stop=stop, lifecycle=args.lifecycle)
    return 0


def run_rig(
    params: Parameters,
    backend: str = "auto",
    duration: float | None = None,
    sinks: Sequence[RigSink] = (),
    ros_args: Sequence[str] | None = None,
    transport_options: dict[str, Any] | None = None,
    sink_factory: SinkFactory | None = None,
    stop: StopRequest | None = None,
    lifecycle: bool = False,
) -> RigStats:
    """Run the live rig until SIGINT/SIGTERM or ``duration`` simulated seconds.

    The signal handlers are in place before anything else happens (or earlier: the caller's
    ``stop``, whose handlers the caller installed): a signal while the middleware or the
    kernel is still starting stops the rig as soon as it exists, with its sinks closed and
    nothing lost.

    Args:
        params: the parameters (config file and ``--set`` already applied).
        backend: ``auto`` (rclpy when it imports, else dds), ``rclpy`` or ``dds``.
        duration: stop after this many simulated seconds (``None``: run until a signal).
        sinks: recorder/viewer sinks (opened), closed when the rig stops.
        sink_factory: makes more sinks from the final parameters (ROS parameter overrides
            may change them), e.g. :func:`make_sinks`.
        ros_args: ``--ros-args ...`` (params file, ``-p``, remapping, ``__ns``, ``__node``).
        transport_options: extra keyword arguments of the transport class.
        stop: a stop request whose signal handlers are already installed (default: install
            them here).
        lifecycle: a managed node (:mod:`gear_rig_sim.ros.lifecycle`; ``rclpy`` only): the rig
            is built on configure, runs while active; ``sinks`` are not allowed then (each
            configuration makes its own through ``sink_factory``).

    Raises:
        ConfigError: bad parameters (including ROS parameter overrides and ``--ros-args``),
            ``lifecycle`` on the ``dds`` side.
        TransportError: the middleware cannot be used.
        SimulationError: the model failed in a tick; the rig stopped first, its sinks closed.
    """
    from gear_rig_sim.ros.rig import Rig
    from gear_rig_sim.ros.transport.base import make_transport, resolve_backend

    own_handlers = stop is None
    request = StopRequest() if stop is None else stop
    with stop_on_signals(request.set) if own_handlers else contextlib.nullcontext():
        resolved = resolve_backend(backend)
        options = dict(transport_options or {})
        options.setdefault("args", ["gear_rig_node", *(ros_args or ())])
        options.setdefault("defaults", params)
        if lifecycle:
            return _run_managed(params, resolved, options, duration, sinks, sink_factory, request)
        transport = make_transport(resolved, options=options)
        every: list[RigSink] = list(sinks)
        try:
            params = transport.parameters(params)
            if sink_factory is not None:
                every.extend(sink_factory(params, transport.resolve))
            rig = Rig(params, transport, every)
        except BaseException:
            for sink in every:
                sink.close()
            transport.shutdown()
            raise
        request.attach(rig)
        return rig.run(duration)


def _run_managed(
    params: Parameters,
    backend: str,
    options: dict[str, Any],
    duration: float | None,
    sinks: Sequence[RigSink],
    sink_factory: SinkFactory | None,
    request: StopRequest,
) -> RigStats:
    """:func:`run_rig` as a managed node."""
    from gear_rig_sim.ros.lifecycle import ManagedRig
    from gear_rig_sim.ros.transport.base import ManagedTransport, make_transport

    if backend != "rclpy":
        raise ConfigError("--lifecycle", f"a managed node needs the rclpy backend (lifecycle_msgs services); "
                          f"the {backend} side has none")
    if sinks:
        raise ConfigError("--lifecycle", "a managed node makes its sinks on each configure: give a sink factory")
    transport = cast(ManagedTransport, make_transport(backend, options={**options, "lifecycle": True}))
    try:
        managed = ManagedRig(params, transport, sink_factory, duration)
    except BaseException:
        transport.shutdown()
        raise
    request.attach(managed)
    return managed.run()


def free_name(path: Path) -> Path:
    """``path`` if no such file exists, else the first free ``STEM-2.SUFFIX``, ``STEM-3.SUFFIX``, ..."""
    candidates = (path.with_name(f"{path.stem}-{n}{path.suffix}") for n in itertools.count(2))
    return path if not path.exists() else next(c for c in candidates if not c.exists())


def make_sinks(record: str | None = None, rerun: str | None = None, config: str | None = None) -> SinkFactory:
    """A sink factory for ``--record FILE.mcap`` (MCAP recorder) and ``--rerun MODE`` (viewer).

    The recording goes to ``FILE.mcap`` or, where that exists (a managed node configured again
    after a cleanup), to the first free ``FILE-2.mcap``, ``FILE-3.mcap``, ...: nothing recorded
    is replaced."""

    def build(params: Parameters, resolve: Callable[[str], str]) -> list[RigSink]:
        made: list[RigSink] = []
        try:
            if record:
                from gear_rig_sim.recording.sink import RecorderSink

                path = free_name(Path(record))
                recorder = RecorderSink(path, params, config_path=config, resolve=resolve)
                recorder.open()
                made.append(recorder)
            if rerun:
                from gear_rig_sim.viewer.sink import RerunSink

                made.append(RerunSink(params, rerun))
        except BaseException:
            for sink in made:
                sink.close()
            raise
        return made

    return build


def build_node_parser(prog: str = "gear_rig_node", default_backend: str = "rclpy") -> argparse.ArgumentParser:
    """Options of the node's command line (``gear_rig_node``, ``python -m gear_rig_sim.cli.run``):
    those of ``gear-rig-sim run``, rclpy by default."""
    parser = OneLineParser(
        prog=prog,
        description="The real-time gear rig: the Newmark gear model paced to the wall clock, on ROS 2 topics.",
    )
    add_run_options(parser, default_backend)
    return parser


__all__ = [
    "BACKENDS",
    "RECORD_SUFFIXES",
    "RosLogFormatter",
    "add_parser",
    "add_run_options",
    "build_node_parser",
    "configure_logging",
    "free_name",
    "make_sinks",
    "run_command",
    "run_rig",
]

if __name__ == "__main__":  # python -m gear_rig_sim.cli.run: gear_rig_node
    sys.exit(command_line(sys.argv[1:], build_node_parser))
