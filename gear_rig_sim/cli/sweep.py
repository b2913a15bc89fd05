"""``gear-rig-sim sweep``: a scenario's runs in parallel, one MCAP each, with a manifest."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gear_rig_sim.cli.options import PROG
from gear_rig_sim.errors import ConfigError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``sweep`` subcommand."""
    sweep = sub.add_parser("sweep", help="a scenario's runs in parallel, one MCAP each, with a manifest")
    sweep.add_argument("scenario", type=Path, help="scenario file (YAML), e.g. config/scenarios/damping.yaml")
    sweep.add_argument("--out", required=True,
        help="output folder or fsspec URL, e.g. s3://bucket/runs (resumed if it holds a manifest)")
    sweep.add_argument("--workers", type=int, help="worker processes (default: one per core)")
    sweep.add_argument("--executor", choices=("local", "dask"), default="local",
                       help="local: processes on this machine (default); dask: a dask.distributed cluster")
    sweep.add_argument("--scheduler", metavar="ADDRESS",
        help="with --executor dask: an existing scheduler, e.g. tcp://10.0.0.5:8786 "
        "(default: a LocalCluster on 127.0.0.1)")
    sweep.add_argument("--storage-option", dest="storage_options", action="append", default=[],
        metavar="KEY=VALUE",
        help="fsspec option of a URL --out (repeatable; dotted keys nest), e.g. "
        "--storage-option endpoint_url=http://127.0.0.1:9000")
    sweep.set_defaults(handler=sweep_command)


def sweep_command(args: argparse.Namespace) -> int:
    """Run (or resume) the sweep; exit 1 if a run failed or the output failed while runs went
    (one line; what it holds is kept)."""
    if args.workers is not None and args.workers < 1:
        raise ConfigError("--workers", f"must be at least 1 (got {args.workers})")
    from gear_rig_sim.sweeps.storage import OutputError, parse_storage_options
    from gear_rig_sim.sweeps.sweep import run_sweep

    options = parse_storage_options(args.storage_options)
    try:
        result = run_sweep(
            args.scenario, args.out, workers=args.workers, executor=args.executor, scheduler=args.scheduler,
            storage_options=options, progress=sys.stderr,
        )
    except OutputError as exc:
        print(f"{PROG}: sweep stopped: {exc}", file=sys.stderr)
        return 1
    return 0 if result.ok else 1


__all__ = ["add_parser", "sweep_command"]
