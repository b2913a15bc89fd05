"""``gear-rig-sim simulate``: one batch run as fast as the CPU allows, to CSV, NPZ or MCAP."""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Callable
from pathlib import Path
from types import SimpleNamespace
from typing import TYPE_CHECKING

from gear_rig_sim import __version__
from gear_rig_sim.cli.options import (
    add_config_options,
    add_rerun_option,
    check_duration,
    check_output,
    check_rerun,
    resolve_params,
)
from gear_rig_sim.errors import ConfigError
from gear_rig_sim.model.sections import MODELS

if TYPE_CHECKING:
    from gear_rig_sim.model.channels import SampleBlock
    from gear_rig_sim.model.params import Parameters
    from gear_rig_sim.progress import ProgressBar
    from gear_rig_sim.viewer.sink import RerunSink

#: Largest NPZ output, bytes of float64 arrays (the file is assembled in memory).
NPZ_MAX_BYTES = 4 * 2**30


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``simulate`` subcommand (docs/interfaces.md)."""
    sim = sub.add_parser("simulate", help="batch run as fast as the CPU allows, to CSV, NPZ or MCAP")
    sim.add_argument("--model", choices=MODELS, help="model (default: the config's, 'new')")
    sim.add_argument("--duration", type=float, required=True, help="simulated time, s")
    sim.add_argument("--dt", type=float, help="time step, s (integrator.dt)")
    sim.add_argument("--sample-rate", type=float, help="output sample rate, Hz (output.sample_rate)")
    add_config_options(sim)
    sim.add_argument("--out", type=Path, required=True, help="output file: .csv, .npz or .mcap")
    sim.add_argument("--overwrite", action="store_true",
        help="replace an existing .csv/.npz (MCAP files are never overwritten)")
    sim.add_argument("--label", action="append", default=[], metavar="KEY=VALUE",
        help="a label stored in the MCAP metadata (repeatable)")
    add_rerun_option(sim)
    sim.add_argument("--quiet", action="store_true", help="no progress bar")
    sim.set_defaults(handler=simulate)


def simulate(args: argparse.Namespace) -> int:
    """Run the model for ``--duration`` s and write ``--out``."""
    params = resolve_params(args)
    samples = check_duration(args.duration, params)
    out: Path = args.out
    mcap = out.suffix.lower() == ".mcap"
    check_output(out, args.overwrite, overwrite_option=None if mcap else "--overwrite")
    if mcap and args.overwrite and out.exists():
        raise ConfigError("--out", f"{out} exists: MCAP recordings are never overwritten (choose another name)")
    check_rerun(args.rerun)
    if not mcap:
        check_tabular_size(out, samples)

    from gear_rig_sim.model.params import parse_overrides
    from gear_rig_sim.progress import ProgressBar

    steps = args.duration / params.integrator.dt
    bar = ProgressBar(f"{params.model} model", enabled=not args.quiet and (steps > 2e6 or sys.stderr.isatty()))
    viewer = None
    if args.rerun:
        from gear_rig_sim.viewer.sink import RerunSink

        viewer = RerunSink(params, args.rerun, drop_views=False)  # a batch run: every diagnosis update
    if mcap:
        from gear_rig_sim.recording.batch import record_simulation

        # the recording closes its sinks at the end; a served viewer is closed after the wait for Ctrl-C
        extra = [SimpleNamespace(write=viewer.write, close=viewer.flush)] if viewer else []
        try:
            result = record_simulation(
                params, out, args.duration, labels=parse_overrides(args.label),
                overrides=parse_overrides(args.overrides), config_path=args.config, progress=bar, extra_sinks=extra,
            )
            if not result.interrupted:
                _keep_serving(viewer)
        finally:
            if viewer:
                viewer.close()
        return 130 if result.interrupted else 0

    from gear_rig_sim.interrupts import interrupt, stop_on_signals

    # SIGTERM and SIGHUP end the run as Ctrl-C does: the temporary file is removed, status 130
    with stop_on_signals(interrupt):
        _write_tabular(args, params, bar, viewer)
    return 0


def _write_tabular(args: argparse.Namespace, params: Parameters, bar: ProgressBar, viewer: RerunSink | None) -> None:
    """The run into ``--out`` (.csv streamed, .npz whole; ``output.channels`` only), then a
    served viewer's wait."""
    from gear_rig_sim.model.params import signal_rows
    from gear_rig_sim.model.simulator import Simulator
    from gear_rig_sim.recording.export import CsvWriter, write_npz

    out: Path = args.out
    sim = Simulator(params)
    rows = signal_rows(params)
    try:
        if out.suffix.lower() == ".csv":
            with CsvWriter(out, rows) as csv:  # streamed: memory stays bounded however long the run
                sim.run(args.duration, progress=bar, on_block=lambda b: _both(b, csv.write, viewer), keep=False)
        else:
            block = sim.run(args.duration, progress=bar, on_block=viewer.write if viewer else None)
            write_npz(out, block, {"parameters": params.to_flat(), "version": __version__}, rows)
        _keep_serving(viewer)
    finally:
        if viewer:
            viewer.close()


def _keep_serving(viewer: RerunSink | None) -> None:
    """``--rerun serve``: the page stays until Ctrl-C (or SIGTERM) after the run."""
    if viewer is None or viewer.page_url is None:
        return
    from gear_rig_sim.interrupts import StopRequest, stop_on_signals

    stop = StopRequest()
    with stop_on_signals(stop.set):  # before the line that invites the Ctrl-C, which then cannot miss them
        print(f"gear-rig-sim: the run is done; the web viewer stays at {viewer.page_url} until Ctrl-C",
              file=sys.stderr, flush=True)
        while not stop.is_set():
            time.sleep(0.1)


def _both(block: SampleBlock, write: Callable[[SampleBlock], None], viewer: RerunSink | None) -> None:
    write(block)
    if viewer is not None:
        viewer.write(block)


def check_tabular_size(out: Path, samples: int) -> None:
    """Refuse an NPZ run that would not fit in memory (it is assembled whole; CSV is streamed)."""
    from gear_rig_sim.model.channels import N_CHANNELS

    size = samples * N_CHANNELS * 8
    if out.suffix.lower() == ".npz" and size > NPZ_MAX_BYTES:
        raise ConfigError(
            "--duration",
            f"{samples} samples make {size / 2**30:.1f} GiB of NPZ arrays, built in memory (at most "
            f"{NPZ_MAX_BYTES / 2**30:.0f} GiB): shorten the run, lower output.sample_rate, or write .csv or .mcap",
        )


__all__ = ["add_parser", "simulate"]
