"""Reproduction of the paper's section 4: Figs. 5-15 regenerated, their numbers measured
(:mod:`.figures` over the cases of :mod:`.cases`), the verdicts on its conclusions
(:mod:`.conclusions`); :mod:`gear_rig_sim.reports.reproduction` writes them into
docs/reproduction.md."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from gear_rig_sim.paper.cases import DEFAULT_DT, FIGURES, Numbers, RunCache, Settings, physical_params
from gear_rig_sim.paper.conclusions import Verdict, conclusions
from gear_rig_sim.paper.figures import FIGURE_FUNCTIONS, convergence


@dataclass
class Reproduction:
    """Numbers of every figure made, in the paper's sign at the settings' step (and at the
    default step when the settings' step differs: the convergence comparison), and in the
    physical sign at the default step."""

    settings: Settings
    numbers: Numbers
    verdicts: list[Verdict]
    default_step_numbers: Numbers | None = None
    #: The same numbers and verdicts with the physical sign of eq. 5 (the product's default;
    #: docs/model.md), at the default step.
    physical_numbers: Numbers | None = None
    physical_verdicts: list[Verdict] = field(default_factory=list)


def figure_functions(figures: Iterable[int]) -> list[Callable[[RunCache, Path | None], Numbers]]:
    """The distinct functions that make ``figures``, in figure order."""
    chosen: list[Callable[[RunCache, Path | None], Numbers]] = []
    for fig in sorted(set(figures)):
        if fig not in FIGURE_FUNCTIONS:
            raise ValueError(f"no figure {fig}; the paper's figures 5-15 are reproduced")
        func = FIGURE_FUNCTIONS[fig]
        if func not in chosen:
            chosen.append(func)
    return chosen


def measure(
    settings: Settings, figures: Iterable[int] = FIGURES, out: Path | None = None, runs: RunCache | None = None
) -> Numbers:
    """Run the cases of ``figures`` and return their numbers (drawing them into ``out`` if given)."""
    runs = RunCache(settings) if runs is None else runs
    numbers: Numbers = {}
    for func in figure_functions(figures):
        numbers.update(func(runs, out))
    return numbers


def reproduce(settings: Settings, out: Path | None, figures: Iterable[int] = FIGURES) -> Reproduction:
    """The reproduction: figures into ``out``, numbers, verdicts, and the convergence comparison
    at the default step when ``settings.dt`` is not the default."""
    figures = tuple(figures)
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
    fine = RunCache(settings)
    numbers = measure(settings, figures, out, fine)
    verdicts = conclusions(numbers) if set(figures) == set(FIGURES) else []
    coarse = None
    if settings.dt != DEFAULT_DT:
        coarse_runs = RunCache(Settings(DEFAULT_DT, settings.duration, settings.window, settings.show_progress))
        coarse = measure(coarse_runs.settings, figures, None, coarse_runs)
        numbers.update(convergence(fine, coarse_runs, out))
    physical_runs = RunCache(
        Settings(DEFAULT_DT, settings.duration, settings.window, settings.show_progress), base=physical_params()
    )
    physical = measure(physical_runs.settings, figures, None, physical_runs)
    physical_verdicts = conclusions(physical) if set(figures) == set(FIGURES) else []
    return Reproduction(settings, numbers, verdicts, coarse, physical, physical_verdicts)


__all__ = ["Reproduction", "figure_functions", "measure", "reproduce"]
