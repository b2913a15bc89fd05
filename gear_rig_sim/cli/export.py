"""``gear-rig-sim export``: a sweep's verified runs as one Parquet or HDF5 file (docs/catalogue.md)."""

from __future__ import annotations

import argparse
import importlib.util
import sys
from pathlib import Path
from typing import Any

from gear_rig_sim.cli.options import PROG
from gear_rig_sim.errors import ConfigError

#: The Python packages each format needs (the ``datasets`` extra).
NEEDS = {"parquet": ("pyarrow",), "hdf5": ("h5py",)}


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``export`` subcommand."""
    cmd = sub.add_parser("export", help="a sweep's verified runs as one Parquet or HDF5 file, labels included")
    cmd.add_argument("sweep", help="the sweep's output folder or fsspec URL (it holds manifest.json)")
    cmd.add_argument("--format", required=True, choices=tuple(NEEDS), help="parquet (.parquet) or hdf5 (.h5, .hdf5)")
    cmd.add_argument("--out", required=True, type=Path, help="the file to write, e.g. sweep.parquet")
    cmd.add_argument("--channels", help="comma-separated channels (default: every channel the runs share)")
    cmd.add_argument("--window", nargs=2, type=int, metavar=("LENGTH", "HOP"),
                     help="parquet: one row per window of LENGTH samples, HOP apart (default: one row per sample)")
    cmd.add_argument("--gzip", type=int, default=0, metavar="LEVEL",
                     help="hdf5: gzip level 1-9 (default 0: uncompressed, several times faster)")
    cmd.add_argument("--overwrite", action="store_true", help="replace --out if it exists")
    cmd.add_argument("--storage-option", dest="storage_options", action="append", default=[], metavar="KEY=VALUE",
                     help="fsspec option of a URL sweep (repeatable), e.g. endpoint_url=http://127.0.0.1:9000")
    cmd.add_argument("--quiet", action="store_true", help="no progress bar")
    cmd.set_defaults(handler=export_command)


def export_command(args: argparse.Namespace) -> int:
    """Check everything, read the catalogue, write the file; runs that are not data are named
    on stderr and left out."""
    from gear_rig_sim.cli.options import check_output
    from gear_rig_sim.recording import tabular

    check_output(args.out, args.overwrite, suffixes=tabular.FORMATS[args.format])
    window = (args.window[0], args.window[1]) if args.window else None
    if window is not None and (args.format != "parquet" or min(window) < 1):
        raise ConfigError("--window", "LENGTH and HOP must be at least 1, and windows go to parquet only")
    if not 0 <= args.gzip <= 9 or (args.gzip and args.format != "hdf5"):
        raise ConfigError("--gzip", f"a level from 0 to 9, for hdf5 only (got {args.gzip} for {args.format})")
    missing = [name for name in NEEDS[args.format] if importlib.util.find_spec(name) is None]
    if missing:
        raise ConfigError("--format", f"{args.format} needs {missing[0]} (pip install 'gear_rig_sim[datasets]')")
    channels = [c.strip() for c in args.channels.split(",") if c.strip()] if args.channels else None
    if args.channels is not None and not channels:
        raise ConfigError("--channels", "names no channel")
    from gear_rig_sim.interrupts import interrupt, stop_on_signals
    from gear_rig_sim.sweeps.storage import parse_storage_options

    options = parse_storage_options(args.storage_options)
    # SIGTERM and SIGHUP stop it as Ctrl-C does: the temporary file and downloads removed, status 130
    with stop_on_signals(interrupt):
        _export(args, options, channels, window)
    return 0


def _export(
    args: argparse.Namespace, options: dict[str, Any], channels: list[str] | None, window: tuple[int, int] | None
) -> None:
    """Open the catalogue and write the file (the arguments checked)."""
    from gear_rig_sim.progress import ProgressBar
    from gear_rig_sim.recording import tabular
    from gear_rig_sim.recording.catalogue import open_sweep

    with open_sweep(args.sweep, options) as sweep:
        if not sweep.runs:
            raise ConfigError(args.sweep, "no run of the sweep is data: " + "; ".join(sweep.problems.values()))
        try:
            chosen = tabular.channels_of(sweep, channels)
            tabular.check_columns(sweep, chosen, window is not None)
        except (KeyError, ValueError) as exc:
            raise ConfigError("--channels", str(exc.args[0])) from None
        for problem in sweep.problems.values():
            print(f"{PROG}: export: left out: {problem}", file=sys.stderr)
        bar = ProgressBar("export", "samples", enabled=not args.quiet)
        if args.format == "parquet":
            rows = tabular.write_parquet(sweep, args.out, chosen, window, bar)
            what = f"{rows} {'windows' if window else 'samples'}"
        else:
            what = f"{tabular.write_hdf5(sweep, args.out, chosen, bar, args.gzip)} samples"
    print(f"{what} of {len(sweep.runs)} runs ({len(chosen)} channels) written to {args.out}")


__all__ = ["add_parser", "export_command"]
