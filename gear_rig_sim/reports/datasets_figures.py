"""The figures of docs/datasets.md, drawn from a :class:`~gear_rig_sim.reports.datasets.Benchmark`:

* ``datasets_indicators.png``: FM4 and NA4 of the crack runs of ``diagnosis.yaml`` against the
  crack's severity, one line per operating point with the seed-to-seed spread as bars, on both
  channels, at both difficulties;
* ``datasets_difference.png``: one averaged revolution of the healthy and the cracked
  difference signal (FM4's input) of :data:`~gear_rig_sim.reports.datasets.EXAMPLE`, with the
  mesh cycle in which the cracked tooth enters marked.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gear_rig_sim.plotting import pyplot, save
from gear_rig_sim.reports.datasets import CHANNEL_TITLES, CHANNELS, EXAMPLE, Benchmark, Case

INDICATORS_FIGURE = "datasets_indicators.png"
DIFFERENCE_FIGURE = "datasets_difference.png"
#: The scenario whose crack runs the indicator figure follows.
SCENARIO = "diagnosis"


def _crack_series(result: Benchmark) -> dict[str, list[Case]]:
    """Operating point → its healthy and crack cases of :data:`SCENARIO`, by severity."""
    series: dict[str, list[Case]] = {}
    for case in result.cases:
        if case.scenario == SCENARIO and case.fault in ("healthy", "crack"):
            series.setdefault(case.operating_point, []).append(case)
    return {point: sorted(found, key=lambda c: c.severity) for point, found in series.items()}


def indicator_figure(result: Benchmark, out: Path) -> None:
    """FM4 and NA4 against crack severity (rows: indicator × channel; columns: difficulty)."""
    plt = pyplot()
    series = _crack_series(result)
    settings = list(result.cells)
    rows = [(key, channel) for channel in CHANNELS for key in ("FM4", "NA4")]
    fig, axes = plt.subplots(len(rows), len(settings), figsize=(4.2 * len(settings), 2.4 * len(rows)),
                             squeeze=False, sharex=True)
    for col, setting in enumerate(settings):
        for row, (key, channel) in enumerate(rows):
            ax = axes[row][col]
            for point, found in series.items():
                cells = [result.cells[setting][channel][case.name][key] for case in found]
                severity = [case.severity for case in found]
                means = np.array([cell.mean for cell in cells])
                low = means - np.array([min(cell.values) for cell in cells])
                high = np.array([max(cell.values) for cell in cells]) - means
                ax.errorbar(severity, means, yerr=[low, high], marker="o", ms=3, capsize=2, lw=1, label=point)
            ax.set_title(f"{setting}: {key}, {CHANNEL_TITLES[channel]}", fontsize=9)
            ax.axhline(3.0, color="0.6", lw=0.6, ls=":")
            if row == len(rows) - 1:
                ax.set_xlabel("crack severity (fraction of the depth to the centre line)")
    axes[0][0].legend(fontsize=7, title="operating point (bars: min-max of the seeds)", title_fontsize=7)
    fig.suptitle("diagnosis.yaml: FM4 and NA4 against the crack on pinion tooth 3 (3: Gaussian)", fontsize=10)
    save(fig, out, INDICATORS_FIGURE)


def difference_figure(result: Benchmark, out: Path, teeth: int = 20, tooth: int = 3) -> None:
    """One revolution of the healthy and cracked difference signals (rows: channel; columns:
    difficulty), the mesh cycle in which ``tooth`` enters shaded."""
    if not result.examples:
        return
    plt = pyplot()
    settings = list(result.examples)
    fig, axes = plt.subplots(len(CHANNELS), len(settings), figsize=(4.6 * len(settings), 2.6 * len(CHANNELS)),
                             squeeze=False, sharex=True)
    for col, setting in enumerate(settings):
        for row, channel in enumerate(CHANNELS):
            ax = axes[row][col]
            healthy, cracked = result.examples[setting][channel]
            angle = 360.0 * np.arange(healthy.size) / healthy.size
            ax.plot(angle, cracked, lw=0.6, color="C3", label=EXAMPLE[1])
            ax.plot(angle, healthy, lw=0.6, color="C0", label=EXAMPLE[0])
            start = 360.0 * tooth / teeth
            ax.axvspan(start, start + 360.0 / teeth, color="0.85", zorder=0)
            ax.set_title(f"{setting}: {CHANNEL_TITLES[channel]}", fontsize=9)
            ax.set_ylabel("m/s²")
            if row == len(CHANNELS) - 1:
                ax.set_xlabel("pinion angle θ1 (degrees from a whole revolution)")
    axes[0][0].legend(fontsize=7, loc="upper right")
    fig.suptitle(f"difference signal, one averaged revolution (shaded: mesh cycle {tooth}, where tooth {tooth} "
                 "enters; the sensor chain lags by 14 samples)", fontsize=9)
    save(fig, out, DIFFERENCE_FIGURE)


def draw(result: Benchmark, out: Path) -> list[Path]:
    """Both figures into the folder ``out`` (created); the files written."""
    out.mkdir(parents=True, exist_ok=True)
    written = []
    if any(_crack_series(result).values()):
        indicator_figure(result, out)
        written.append(out / INDICATORS_FIGURE)
    if result.examples:
        difference_figure(result, out)
        written.append(out / DIFFERENCE_FIGURE)
    return written


__all__ = ["DIFFERENCE_FIGURE", "INDICATORS_FIGURE", "difference_figure", "draw", "indicator_figure"]
