"""``gear-rig-sim``: the command line (DESIGN.md contract).

Subcommands import their heavy modules (numba kernels, middleware, rerun) only when they run,
so ``gear-rig-sim --help`` is instant. Bad input exits with status 2 and one line naming the
problem; a failed simulation exits with status 1.
"""

from __future__ import annotations

import argparse
import logging
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

from gear_rig_sim import __version__
from gear_rig_sim.errors import ConfigError, GearRigError, SimulationError
from gear_rig_sim.params import MODELS, Parameters

if TYPE_CHECKING:
    from gear_rig_sim.interrupts import StopRequest
    from gear_rig_sim.viewer import RerunSink

PROG = "gear-rig-sim"
OUTPUT_SUFFIXES = (".csv", ".npz", ".mcap")


def _add_config_options(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--config", type=Path, help="parameter file (YAML; plain or ROS 2 params file)")
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="override one parameter by its dotted name (repeatable), e.g. --set pinion.bearing_stiffness=5e6",
    )


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of every subcommand."""
    parser = argparse.ArgumentParser(
        prog=PROG, description="Virtual spur gear test rig: simulate, run live, sweep, reproduce the paper."
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    sim = sub.add_parser("simulate", help="batch run as fast as the CPU allows, to CSV, NPZ or MCAP")
    sim.add_argument("--model", choices=MODELS, help="model (default: the config's, 'new')")
    sim.add_argument("--duration", type=float, required=True, help="simulated time, s")
    sim.add_argument("--dt", type=float, help="time step, s (integrator.dt)")
    sim.add_argument("--sample-rate", type=float, help="output sample rate, Hz (output.sample_rate)")
    _add_config_options(sim)
    sim.add_argument("--out", type=Path, required=True, help="output file: .csv, .npz or .mcap")
    sim.add_argument("--overwrite", action="store_true", help="replace an existing .csv/.npz (MCAP files are never overwritten)")
    sim.add_argument("--label", action="append", default=[], metavar="KEY=VALUE", help="a label stored in the MCAP metadata (repeatable)")
    _add_rerun_option(sim)
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(handler=_simulate)

    run = sub.add_parser("run", help="the real-time rig: ROS 2 topics, optional recording and viewer")
    add_run_options(run, default_backend="auto")

    sweep = sub.add_parser("sweep", help="a scenario's runs in parallel, one MCAP each, with a manifest")
    sweep.add_argument("scenario", type=Path, help="scenario file (YAML), e.g. config/scenarios/damping.yaml")
    sweep.add_argument("--out", required=True, help="output folder or fsspec URL, e.g. s3://bucket/runs (resumed if it holds a manifest)")
    sweep.add_argument("--workers", type=int, help="worker processes (default: one per core)")
    sweep.add_argument("--executor", choices=("local", "dask"), default="local",
                       help="local: processes on this machine (default); dask: a dask.distributed cluster")
    sweep.add_argument("--scheduler", metavar="ADDRESS", help="with --executor dask: an existing scheduler, e.g. tcp://10.0.0.5:8786 (default: a LocalCluster on 127.0.0.1)")
    sweep.set_defaults(handler=_sweep)
    _add_reproduce(sub)
    return parser


def _add_reproduce(sub: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    rep = sub.add_parser("reproduce", help="regenerate the paper's figures 5-15 (PNG) and their key numbers")
    rep.add_argument("--out", type=Path, required=True, help="output folder (created if missing)")
    rep.add_argument("--dt", type=float, help="time step, s (default 1e-6; the paper's is 1e-9, which also "
                     "reruns the numbers at 1e-6 for the convergence comparison)")
    rep.add_argument("--quick", action="store_true", help="short runs (80 ms instead of 200 ms)")
    rep.add_argument("--figures", help="comma-separated figure numbers (default: 5-15)")
    rep.add_argument("--doc", type=Path, help="also rewrite the generated block of this Markdown file")
    rep.add_argument("--quiet", action="store_true", help="no progress bar")
    rep.set_defaults(handler=_reproduce)


def _reproduce(args: argparse.Namespace) -> int:
    import math

    from gear_rig_sim import reproduce as rp

    dt = rp.DEFAULT_DT if args.dt is None else args.dt
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError("--dt", f"must be a positive number of seconds (got {args.dt})")
    figures: tuple[int, ...] = rp.FIGURES
    if args.figures:
        try:
            figures = tuple(int(f) for f in args.figures.split(","))
            rp.figure_functions(figures)
        except ValueError:
            raise ConfigError("--figures", f"{args.figures!r}: give figure numbers from 5 to 15, e.g. 5,11") from None
    if args.doc is not None and not args.doc.is_file():
        raise ConfigError("--doc", f"{args.doc}: no such file")
    settings = rp.Settings.quick(dt, not args.quiet) if args.quick else rp.Settings(dt=dt, show_progress=not args.quiet)
    result = rp.reproduce(settings, args.out, figures)
    if args.doc is not None:
        rp.update_document(args.doc, result)
    for verdict in result.verdicts:
        print(f"conclusion {verdict.number}: {'holds' if verdict.holds else 'does not hold'}: {verdict.evidence}")
    print(f"figures and key numbers in {args.out}")
    return 0


#: The middleware sides (gear_rig_sim.transport.base.BACKEND_CHOICES, kept here so that
#: building the parser imports no middleware).
BACKENDS = ("auto", "rclpy", "dds")


def add_run_options(parser: argparse.ArgumentParser, default_backend: str) -> None:
    """Options of the live rig, shared by ``gear-rig-sim run`` and ``gear_rig_node``."""
    parser.add_argument("--backend", choices=BACKENDS, default=default_backend,
                        help="middleware: rclpy, Cyclone DDS with ROS 2 naming, or auto (rclpy where "
                        "importable) (default: %(default)s)")
    _add_config_options(parser)
    parser.add_argument("--duration", type=float, metavar="S", help="stop after S simulated seconds (default: until SIGINT/SIGTERM)")
    parser.add_argument("--record", metavar="FILE.mcap", help="record every topic to a rosbag2-compatible MCAP file")
    _add_rerun_option(parser)
    parser.set_defaults(handler=_run, ros_args=[])
    parser.epilog = (
        "ROS arguments follow --ros-args (up to a lone --), on either backend: --params-file FILE, "
        "-p NAME:=VALUE, -r FROM:=TO, -r __ns:=/NS, -r __node:=NAME."
    )


def split_ros_args(argv: Sequence[str]) -> tuple[list[str], list[str]]:
    """The command line split into the program's own words and its ``--ros-args`` sections
    (each from ``--ros-args`` up to a lone ``--``, as rcl reads them)."""
    own: list[str] = []
    ros: list[str] = []
    inside = False
    for word in argv:
        if word == "--ros-args":
            inside = True
            ros.append(word)
        elif inside and word == "--":
            inside = False
            ros.append(word)
        elif inside:
            ros.append(word)
        else:
            own.append(word)
    return own, ros


class RosLogFormatter(logging.Formatter):
    """rclpy's console format, ``[INFO] [1700000000.123456] [gear_rig]: text``, for the dds side."""

    LEVELS = {"WARNING": "WARN", "CRITICAL": "FATAL"}

    def format(self, record: logging.LogRecord) -> str:
        level = self.LEVELS.get(record.levelname, record.levelname)
        return f"[{level}] [{record.created:.6f}] [{record.name}]: {record.getMessage()}"


def configure_logging() -> None:
    """INFO and above to stderr in rclpy's format, unless the program set up logging itself."""
    root = logging.getLogger()
    if not root.handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(RosLogFormatter())
        root.addHandler(handler)
        root.setLevel(logging.INFO)


def _add_rerun_option(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--rerun", metavar="MODE", help="stream to Rerun: spawn | save:FILE.rrd | connect[:URL] (default: off)")


def _viewer(params: Parameters, mode: str | None) -> RerunSink | None:
    if not mode:
        return None
    from gear_rig_sim.viewer import RerunSink

    return RerunSink(params, mode)


def _resolve_params(args: argparse.Namespace) -> Parameters:
    """Defaults, the --config file, --set overrides and the command's own options."""
    from gear_rig_sim.params import load_params, parse_overrides

    overrides = parse_overrides(args.overrides)
    if getattr(args, "model", None):
        overrides["model"] = args.model
    if getattr(args, "dt", None) is not None:
        overrides["integrator.dt"] = args.dt
    if getattr(args, "sample_rate", None) is not None:
        overrides["output.sample_rate"] = args.sample_rate
    return load_params(args.config, overrides)


def _check_output(path: Path, overwrite: bool) -> None:
    if path.suffix.lower() not in OUTPUT_SUFFIXES:
        raise ConfigError("--out", f"{path}: unknown format; use one of {', '.join(OUTPUT_SUFFIXES)}")
    if not path.parent.is_dir():
        raise ConfigError("--out", f"{path}: the folder {path.parent} does not exist")
    if path.exists() and not overwrite:
        raise ConfigError("--out", f"{path} exists (nothing was overwritten; pass --overwrite to replace it)")


def _simulate(args: argparse.Namespace) -> int:
    import math

    params = _resolve_params(args)
    if not (math.isfinite(args.duration) and args.duration > 0):
        raise ConfigError("--duration", f"must be a positive number of seconds (got {args.duration})")
    out: Path = args.out
    _check_output(out, args.overwrite)

    from gear_rig_sim.params import parse_overrides
    from gear_rig_sim.progress import ProgressBar

    steps = args.duration / params.integrator.dt
    bar = ProgressBar(f"{params.model} model", enabled=not args.quiet and (steps > 2e6 or sys.stderr.isatty()))
    viewer = _viewer(params, args.rerun)
    if out.suffix.lower() == ".mcap":
        from gear_rig_sim.recorder import record_simulation

        result = record_simulation(
            params, out, args.duration, labels=parse_overrides(args.label), overrides=parse_overrides(args.overrides),
            config_path=args.config, progress=bar, extra_sinks=[viewer] if viewer else [],
        )
        return 130 if result.interrupted else 0

    from gear_rig_sim.export import write_csv, write_npz
    from gear_rig_sim.simulator import Simulator

    try:
        block = Simulator(params).run(args.duration, progress=bar, on_block=viewer.write if viewer else None)
    finally:
        if viewer:
            viewer.close()
    if out.suffix.lower() == ".csv":
        write_csv(out, block)
    else:
        write_npz(out, block, {"parameters": params.to_flat(), "version": __version__})
    return 0


def _run(args: argparse.Namespace) -> int:
    from gear_rig_sim.interrupts import StopRequest, stop_on_signals

    stop = StopRequest()  # SIGINT/SIGTERM from here on stop the rig gracefully, even before it exists
    with stop_on_signals(stop.set):
        return _run_rig(args, stop)


def _run_rig(args: argparse.Namespace, stop: StopRequest) -> int:
    params = _resolve_params(args)
    if args.duration is not None and not (args.duration > 0 and args.duration < float("inf")):
        raise ConfigError("--duration", f"must be a positive number of seconds (got {args.duration})")
    if args.record:
        _check_output(Path(args.record), overwrite=False)
    from gear_rig_sim.node import make_sinks, run_rig

    configure_logging()
    config = str(args.config) if args.config else None
    factory = make_sinks(args.record, args.rerun, config) if (args.record or args.rerun) else None
    run_rig(params, backend=args.backend, duration=args.duration, ros_args=args.ros_args, sink_factory=factory, stop=stop)
    return 0


def _sweep(args: argparse.Namespace) -> int:
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", f"must be at least 1 (got {args.workers})")
    from gear_rig_sim.sweep import run_sweep

    result = run_sweep(args.scenario, args.out, workers=args.workers, executor=args.executor, scheduler=args.scheduler)
    return 0 if result.ok else 1


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gear-rig-sim`` console script."""
    own, ros_args = split_ros_args(sys.argv[1:] if argv is None else argv)
    parser = build_parser()
    args = parser.parse_args(own)
    if ros_args and args.command != "run":
        parser.error(f"--ros-args belong to 'run' only, not to '{args.command}'")
    args.ros_args = ros_args
    return dispatch(args)


def dispatch(args: argparse.Namespace) -> int:
    """Run a parsed command; errors become one line on stderr and the exit status."""
    try:
        return int(args.handler(args))
    except ConfigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except SimulationError as exc:
        print(f"{PROG}: simulation failed: {exc}", file=sys.stderr)
        return 1
    except GearRigError as exc:
        print(f"{PROG}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
