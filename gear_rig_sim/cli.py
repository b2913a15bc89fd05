"""``gear-rig-sim``: the command line (DESIGN.md contract).

Subcommands import their heavy modules (numba kernels, middleware, rerun) only when they run,
so ``gear-rig-sim --help`` is instant. Bad input exits with status 2 and one line naming the
problem; a failed simulation exits with status 1.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from gear_rig_sim import __version__
from gear_rig_sim.errors import ConfigError, GearRigError, SimulationError
from gear_rig_sim.params import MODELS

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
    sim.add_argument("--overwrite", action="store_true", help="replace an existing output file")
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(handler=_simulate)
    return parser


def _resolve_params(args: argparse.Namespace):  # type: ignore[no-untyped-def]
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

    from gear_rig_sim.export import write_csv, write_npz
    from gear_rig_sim.progress import ProgressBar
    from gear_rig_sim.simulator import Simulator

    sim = Simulator(params)
    steps = args.duration / params.integrator.dt
    bar = ProgressBar(f"{params.model} model", enabled=not args.quiet and (steps > 2e6 or sys.stderr.isatty()))
    block = sim.run(args.duration, progress=bar)
    suffix = out.suffix.lower()
    if suffix == ".csv":
        write_csv(out, block)
    elif suffix == ".npz":
        write_npz(out, block, {"parameters": params.to_flat(), "version": __version__})
    else:
        raise ConfigError("--out", "MCAP output needs the recorder (gear_rig_sim.recorder), not installed")
    return 0


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gear-rig-sim`` console script."""
    parser = build_parser()
    args = parser.parse_args(argv)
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
