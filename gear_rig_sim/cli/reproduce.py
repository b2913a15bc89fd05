"""``gear-rig-sim reproduce``: the paper's figures 5-15 and key numbers regenerated."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from gear_rig_sim.cli.options import check_creatable, check_document, check_name
from gear_rig_sim.errors import ConfigError, GearRigError


def add_parser(sub: argparse._SubParsersAction) -> None:
    """The ``reproduce`` subcommand."""
    rep = sub.add_parser("reproduce", help="regenerate the paper's figures 5-15 (PNG) and their key numbers")
    rep.add_argument("--out", type=Path, required=True, help="output folder (created if missing)")
    rep.add_argument("--dt", type=float, help="time step, s (default 1e-6; the paper's is 1e-9, which also "
                     "reruns the numbers at 1e-6 for the convergence comparison)")
    rep.add_argument("--quick", action="store_true", help="short runs (80 ms instead of 200 ms)")
    rep.add_argument("--figures", help="comma-separated figure numbers (default: 5-15)")
    rep.add_argument("--doc", type=Path, help="also rewrite the generated block of this Markdown file")
    rep.add_argument("--quiet", action="store_true", help="no progress bar")
    rep.set_defaults(handler=reproduce_command)


def reproduce_command(args: argparse.Namespace) -> int:
    """Draw the figures, print the verdicts on the paper's conclusions."""
    from gear_rig_sim.paper import cases
    from gear_rig_sim.paper import reproduce as rp
    from gear_rig_sim.reports import reproduction

    dt = cases.DEFAULT_DT if args.dt is None else args.dt
    if not (math.isfinite(dt) and dt > 0):
        raise ConfigError("--dt", f"must be a positive number of seconds (got {args.dt})")
    figures: tuple[int, ...] = cases.FIGURES
    if args.figures:
        try:
            figures = tuple(int(f) for f in args.figures.split(","))
            rp.figure_functions(figures)
        except ValueError:
            raise ConfigError("--figures", f"{args.figures!r}: give figure numbers from 5 to 15, e.g. 5,11") from None
    out: Path = args.out
    check_name(out, "--out")
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", f"{out} is a file; reproduce writes its figures into a folder")
    check_creatable(out, "--out")
    if args.doc is not None:
        check_document(args.doc, reproduction.BEGIN, reproduction.END)
    show = not args.quiet
    settings = cases.Settings.quick(dt, show) if args.quick else cases.Settings(dt=dt, show_progress=show)
    result = rp.reproduce(settings, args.out, figures)
    reproduction.write_key_numbers(result, args.out)
    if args.doc is not None:
        try:
            reproduction.update_document(args.doc, result)
        except (OSError, ValueError) as exc:  # the file changed since the check before the runs
            reason = getattr(exc, "strerror", None) or exc
            raise GearRigError(f"--doc: {args.doc}: its generated block could not be rewritten ({reason}); the "
                               f"figures and key numbers are in {args.out}") from None
    for verdict in result.verdicts:
        print(f"conclusion {verdict.number}: {'holds' if verdict.holds else 'does not hold'}: {verdict.evidence}")
    for verdict in result.physical_verdicts:
        print(f"conclusion {verdict.number}, physical sign: {'holds' if verdict.holds else 'does not hold'}: "
              f"{verdict.evidence}")
    print(f"figures and key numbers in {args.out}")
    return 0


__all__ = ["add_parser", "reproduce_command"]
