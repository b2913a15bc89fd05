"""What several commands share: parameter options, output checks, ``--ros-args`` splitting and
the dispatch that turns errors into one line and an exit status."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path

from gear_rig_sim.errors import ConfigError, GearRigError, SimulationError
from gear_rig_sim.model.params import Parameters

PROG = "gear-rig-sim"
OUTPUT_SUFFIXES = (".csv", ".npz", ".mcap")


def add_config_options(parser: argparse.ArgumentParser) -> None:
    """``--config FILE`` and ``--set KEY=VALUE``."""
    parser.add_argument("--config", type=Path, help="parameter file (YAML; plain or ROS 2 params file)")
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
        help="override one parameter by its dotted name (repeatable), e.g. --set pinion.bearing_stiffness=5e6",
    )


def add_rerun_option(parser: argparse.ArgumentParser) -> None:
    """``--rerun MODE``."""
    parser.add_argument("--rerun", metavar="MODE",
        help="stream to Rerun: spawn | save:FILE.rrd | connect[:URL] (default: off)")


def resolve_params(args: argparse.Namespace) -> Parameters:
    """Defaults, the --config file, --set overrides and the command's own options."""
    from gear_rig_sim.model.params import load_params, parse_overrides

    overrides = parse_overrides(args.overrides)
    if getattr(args, "model", None):
        overrides["model"] = args.model
    if getattr(args, "dt", None) is not None:
        overrides["integrator.dt"] = args.dt
    if getattr(args, "sample_rate", None) is not None:
        overrides["output.sample_rate"] = args.sample_rate
    return load_params(args.config, overrides)


def check_output(path: Path, overwrite: bool) -> None:
    """Refuse an output path of an unknown format, in a missing folder, or existing."""
    if path.suffix.lower() not in OUTPUT_SUFFIXES:
        raise ConfigError("--out", f"{path}: unknown format; use one of {', '.join(OUTPUT_SUFFIXES)}")
    if not path.parent.is_dir():
        raise ConfigError("--out", f"{path}: the folder {path.parent} does not exist")
    if path.exists() and not overwrite:
        raise ConfigError("--out", f"{path} exists (nothing was overwritten; pass --overwrite to replace it)")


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


__all__ = [
    "OUTPUT_SUFFIXES",
    "PROG",
    "add_config_options",
    "add_rerun_option",
    "check_output",
    "dispatch",
    "resolve_params",
    "split_ros_args",
]
