"""The indicator benchmark of the labelled scenarios: docs/datasets.md.

For every run of the labelled fault scenarios (:data:`SCENARIOS` in config/scenarios) and its
healthy reference (the healthy run at the same operating point, speed and load; for the
scenarios without one, the scenario's shared settings alone), each of :data:`SEEDS` noise seeds
is run in process at two difficulties:

* ``default``: the scenario as it stands (the paper's Table 1 rig with the scenario's sensor);
* ``realistic``: the same runs over ``config/realistic.yaml`` (the wheels on their shafts,
  rolling-bearing supports, bearing friction, mesh damping ratio 5 %, contact loss, background
  at 20 dB, another machine, the drive's speed wander), with its sensor chain. A run's change
  of a bearing stiffness, stated against Table 1's, becomes the same fraction of the realistic
  rig's (:data:`RELATIVE`): "the gear bearing at half its stiffness" on either rig.

The start of each record is left out: the vibration that a start from the mean steady state sets
ringing, until the slowest mode has decayed to 1 % (:func:`gear_rig_sim.model.modes.settling_time`;
at least :data:`MIN_SKIP`). On two channels, the rotating pinion sensor's ``accel_t`` and the
housing's ``accel_housing_x``, the indicators of :mod:`gear_rig_sim.diagnosis` are taken on the
band-limited TSA on θ1: RMS, FM0, FM4, NA4 (normalized by the healthy reference's residual of the
same seed: Zakrajsek's run history of two records), SER and the envelope line at the pinion's
shaft frequency around the mesh frequency. An indicator *separates* a fault when the fault's
values over the seeds all lie beyond the healthy ones, on one side; the effect size
d = |mean_f − mean_h| / √((s_f² + s_h²) / 2) says by how much.

``gear-rig-sim datasets --doc docs/datasets.md`` regenerates the tables and the figures;
``test_datasets.py`` reruns some of its rows and checks them against the document.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Iterable, Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gear_rig_sim.diagnosis.indicators import envelope_spectrum, fm0, fm4, na4, sideband_energy_ratio
from gear_rig_sim.diagnosis.synchronous import AngleResampler, difference_signal, residual_signal
from gear_rig_sim.model.channels import INDEX
from gear_rig_sim.model.modes import mesh_mode, settling_time
from gear_rig_sim.model.params import Parameters
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.reports.generated import block_of, markdown_row, replace_block
from gear_rig_sim.ros.params_file import load_params
from gear_rig_sim.share import config_file
from gear_rig_sim.sweeps.sweep import load_scenario

BEGIN = "<!-- BEGIN generated: gear-rig-sim datasets -->"
END = "<!-- END generated -->"

REALISTIC = config_file("realistic.yaml")
SCENARIOS = ("diagnosis.yaml", "speed_load.yaml", "eccentricity.yaml", "bearing_fault.yaml")
#: The seeds of each run: its own ``sensor.seed`` plus these.
SEEDS = (0, 1000, 2000, 3000)
SETTINGS = ("default", "realistic")
CHANNELS = ("accel_t", "accel_housing_x")
INDICATORS = ("RMS", "FM0", "FM4", "NA4", "SER", "ENV")
#: The least of a record left out at its start, s.
MIN_SKIP = 0.05
#: Overrides stated against Table 1 that the realistic difficulty scales to its own rig.
RELATIVE = ("pinion.bearing_stiffness", "gear.bearing_stiffness")
#: The runs whose difference signals the figure shows (healthy, cracked), seed offset 0.
EXAMPLE = ("diagnosis:healthy_45Hz_high", "diagnosis:crack50_45Hz_high")
G = 9.80665  #: m/s² per g

#: A run's overrides (dotted parameter names → values).
Overrides = Mapping[str, Any]


@dataclass(frozen=True)
class Case:
    """A labelled run and the healthy run it is told apart from."""

    scenario: str
    name: str
    label: str
    overrides: dict[str, Any]
    reference: str  #: the name of the healthy case (itself for a healthy run)
    duration: float
    labels: dict[str, str] = field(default_factory=dict)

    @property
    def operating_point(self) -> str:
        """The speed and load labels ("30 Hz, 10 N m brake (low)"; empty if the run has none)."""
        return ", ".join(self.labels[k] for k in ("speed", "load") if k in self.labels)

    @property
    def fault(self) -> str:
        return self.labels.get("fault", "healthy")

    @property
    def severity(self) -> float:
        """The severity label as a number (0 for healthy; NaN if it is not a plain number)."""
        text = self.labels.get("severity", "0").split()[0]
        try:
            return float(text)
        except ValueError:
            return math.nan


@dataclass(frozen=True)
class Cell:
    """One indicator of one case over the seeds."""

    values: tuple[float, ...]
    reference: tuple[float, ...] = ()  #: the healthy case's values (empty for a healthy case)

    @property
    def mean(self) -> float:
        return float(np.mean(self.values))

    @property
    def spread(self) -> float:
        """Seed-to-seed standard deviation."""
        return float(np.std(self.values, ddof=1)) if len(self.values) > 1 else 0.0

    @property
    def separates(self) -> bool:
        """All seeds of the fault beyond all seeds of the healthy case, on one side."""
        if not self.reference:
            return False
        return min(self.values) > max(self.reference) or max(self.values) < min(self.reference)

    @property
    def effect(self) -> float:
        """d = |mean_f − mean_h| / √((s_f² + s_h²) / 2); ∞ when neither varies."""
        pooled = math.sqrt(0.5 * (self.spread**2 + float(np.std(self.reference, ddof=1)) ** 2))
        difference = abs(self.mean - float(np.mean(self.reference)))
        if pooled == 0.0:
            return math.inf if difference > 0.0 else 0.0
        return difference / pooled


@dataclass(frozen=True)
class Level:
    """A healthy run's signal levels and its mesh mode (the signal-level table)."""

    title: str
    accel_t: float  #: RMS, m/s²
    housing: float  #: accel_housing_x RMS, m/s²
    mesh_force: float  #: mean, N
    mode_frequency: float  #: Hz
    mode_damping: float  #: ζ


@dataclass
class Benchmark:
    """The indicators of every case: ``cells[setting][channel][case name][indicator]``."""

    cases: list[Case]
    seeds: tuple[int, ...]
    cells: dict[str, dict[str, dict[str, dict[str, Cell]]]] = field(default_factory=dict)
    levels: list[Level] = field(default_factory=list)
    #: ``examples[setting][channel]`` = (healthy, cracked) difference signals of :data:`EXAMPLE`.
    examples: dict[str, dict[str, tuple[np.ndarray, np.ndarray]]] = field(default_factory=dict)


def cases(scenarios: Iterable[str] = SCENARIOS) -> list[Case]:
    """The labelled runs of ``scenarios`` (files in config/scenarios) with their references."""
    found: list[Case] = []
    for file in scenarios:
        scenario = load_scenario(config_file("scenarios", file))
        runs = list(scenario.runs)

        def point(labels: Mapping[str, str]) -> tuple[str, str]:
            return labels.get("speed", ""), labels.get("load", "")

        healthy = {point(r.labels): r.name for r in runs if r.labels.get("fault") == "healthy"}
        shared = {k: v for k, v in runs[0].overrides.items() if all(r.overrides.get(k) == v for r in runs)}
        shared.pop("sensor.seed", None)
        if any(point(r.labels) not in healthy for r in runs):  # no healthy run of its own: the shared settings
            reference = f"{scenario.name}:healthy"
            found.append(Case(scenario.name, reference, "healthy", shared, reference, runs[0].duration,
                              {"fault": "healthy"}))
        for run in runs:
            at = point(run.labels)
            own = f"{scenario.name}:{healthy[at]}" if at in healthy else f"{scenario.name}:healthy"
            name = f"{scenario.name}:{run.name}"  # run names repeat across scenarios
            reference = name if run.labels.get("fault") == "healthy" else own
            label = ", ".join(f"{k} {v}" for k, v in run.labels.items() if k not in ("dataset", "sensor", "seed"))
            found.append(Case(scenario.name, name, label, dict(run.overrides), reference, run.duration,
                              dict(run.labels)))
    return found


def case_params(case: Case, setting: str, seed_offset: int) -> Parameters:
    """The parameters of ``case`` at ``setting`` with its seed moved by ``seed_offset``; the
    realistic setting keeps the realistic set's sensor chain (the scenario's ``sensor.*`` other
    than the seed give way) and scales the :data:`RELATIVE` overrides to its own rig."""
    overrides = dict(case.overrides)
    seed = int(overrides.get("sensor.seed", 0)) + seed_offset
    if setting == "realistic":
        overrides = {k: v for k, v in overrides.items() if not k.startswith("sensor.")}
        table1, rig = load_params(None, {}).to_flat(), load_params(REALISTIC, {}).to_flat()
        for key in RELATIVE:
            if key in overrides:
                overrides[key] = float(overrides[key]) / table1[key] * rig[key]
    overrides["sensor.seed"] = seed
    return load_params(REALISTIC if setting == "realistic" else None, overrides)


def start_skip(params: Parameters) -> float:
    """The start of a record left out, s: the settling time of its slowest mode, at least
    :data:`MIN_SKIP`."""
    return max(MIN_SKIP, settling_time(params))


@dataclass(frozen=True)
class Record:
    """What the indicators need of one run after its start transient: each channel's values
    (except NA4, which needs the run's history), residual and difference signals."""

    values: dict[str, dict[str, float]]
    residuals: dict[str, np.ndarray]
    differences: dict[str, np.ndarray]


def channel_indicators(
    x: np.ndarray, resampler: AngleResampler, teeth: int, sample_rate: float, shaft: float
) -> tuple[dict[str, float], np.ndarray, np.ndarray]:
    """RMS, FM0, FM4, SER and ENV of one channel of one record (sampled at ``sample_rate`` Hz,
    the shaft turning at ``shaft`` Hz on average), its residual and difference signals (NA4 is
    normalized by the run's history: :func:`benchmark`)."""
    tsa = resampler.average(x)
    residual = residual_signal(tsa, teeth)
    difference = difference_signal(tsa, teeth)
    band = ((teeth - 6) * shaft, (teeth + 6) * shaft)
    freqs, envelope = envelope_spectrum(x, sample_rate, band)
    near = np.abs(freqs - shaft) <= 1.5 * (freqs[1] - freqs[0])
    band_rms = math.sqrt(float(np.sum(envelope**2)) / 2.0) or 1.0
    values = {
        "RMS": float(np.std(x)),
        "FM0": fm0(tsa, teeth),
        "FM4": fm4(difference),
        "SER": sideband_energy_ratio(tsa, teeth),
        "ENV": float(np.max(envelope[near])) / band_rms,
    }
    return values, residual, difference


def simulate(params: Parameters, duration: float) -> Record:
    """Run the rig, leave out its start (:func:`start_skip`) and take each channel's indicators."""
    data = Simulator(params).run(duration).data
    keep = data[INDEX["t"]] >= start_skip(params)
    theta = data[INDEX["theta1"], keep]
    resampler = AngleResampler(theta)
    rate = params.output.sample_rate
    shaft = abs(theta[-1] - theta[0]) / (2.0 * math.pi) * rate / (theta.size - 1)  # Hz
    values, residuals, differences = {}, {}, {}
    for name in CHANNELS:
        values[name], residuals[name], differences[name] = channel_indicators(
            data[INDEX[name], keep], resampler, params.pinion.teeth, rate, shaft
        )
    return Record(values, residuals, differences)


def _run_all(jobs: Sequence[tuple[Case, str, int]], workers: int,
             progress: Callable[[int, int], None] | None) -> dict[tuple[str, str, int], Record]:
    records: dict[tuple[str, str, int], Record] = {}

    def one(job: tuple[Case, str, int]) -> tuple[tuple[str, str, int], Record]:
        case, setting, offset = job
        return (case.name, setting, offset), simulate(case_params(case, setting, offset), case.duration)

    with ThreadPoolExecutor(max_workers=workers) as pool:  # the kernel releases the GIL, so does most of NumPy
        for done, (key, record) in enumerate(pool.map(one, jobs), start=1):
            records[key] = record
            if progress is not None:
                progress(done, len(jobs))
    return records


def benchmark(
    selected: Sequence[Case] | None = None,
    seeds: Sequence[int] = SEEDS,
    progress: Callable[[int, int], None] | None = None,
    workers: int | None = None,
    levels: bool = True,
    settings: Sequence[str] = SETTINGS,
) -> Benchmark:
    """Run the cases (all of them by default; their references are added) and take the
    indicators; with ``levels``, also the healthy signal levels of :func:`signal_levels`."""
    everything = {case.name: case for case in cases()}
    chosen = list(everything.values()) if selected is None else list(selected)
    for case in list(chosen):
        if case.reference not in {c.name for c in chosen}:
            chosen.append(everything[case.reference])
    jobs = [(case, setting, offset) for case in chosen for setting in settings for offset in seeds]
    records = _run_all(jobs, workers or min(2, os.cpu_count() or 1), progress)
    result = Benchmark(chosen, tuple(seeds))
    for setting in settings:
        result.cells[setting] = {}
        for channel in CHANNELS:
            per_case: dict[str, list[dict[str, float]]] = {}
            for case in chosen:
                per_case[case.name] = []
                for offset in seeds:
                    record = records[(case.name, setting, offset)]
                    healthy = records[(case.reference, setting, offset)].residuals[channel]
                    history = [] if case.reference == case.name else [healthy]
                    values = dict(record.values[channel])
                    values["NA4"] = na4(record.residuals[channel], history)
                    per_case[case.name].append(values)
            table: dict[str, dict[str, Cell]] = {}
            for case in chosen:
                reference = per_case[case.reference] if case.reference != case.name else []
                table[case.name] = {
                    key: Cell(tuple(v[key] for v in per_case[case.name]), tuple(v[key] for v in reference))
                    for key in INDICATORS
                }
            result.cells[setting][channel] = table
        if all((name, setting, seeds[0]) in records for name in EXAMPLE):
            result.examples[setting] = {
                channel: (records[(EXAMPLE[0], setting, seeds[0])].differences[channel],
                          records[(EXAMPLE[1], setting, seeds[0])].differences[channel])
                for channel in CHANNELS
            }
    if levels:
        result.levels = signal_levels()
    return result


#: The parameter sets of the signal-level table: (title, parameter file, overrides).
LEVEL_SETS: tuple[tuple[str, Path | None, dict[str, Any]], ...] = (
    ("Table 1, 45 N m drive torque (the paper's rig)", None, {"load.drive_torque": 45.0}),
    ("realistic, its default: 40 Hz, 15 N m brake", REALISTIC, {}),
    ("realistic, 30 Hz, 5 N m brake (diagnosis.yaml's lightest)", REALISTIC,
     {"drive.speed": 188.4956, "load.brake_torque": 5.0}),
    ("realistic, 45 Hz, 10 N m brake (diagnosis.yaml's heaviest)", REALISTIC,
     {"drive.speed": 282.7433, "load.brake_torque": 10.0}),
    ("realistic, 50 Hz, 15 N m brake (speed_load.yaml's heaviest)", REALISTIC,
     {"drive.speed": 314.1593, "load.brake_torque": 15.0}),
)


def signal_levels(duration: float = 0.2) -> list[Level]:
    """The RMS of accel_t and accel_housing_x (m/s²) over the last half of a healthy run of each
    of :data:`LEVEL_SETS` from the steady state, with its mean mesh force and its mesh mode."""
    rows = []
    for title, path, overrides in LEVEL_SETS:
        params = load_params(path, {"initial.state": "steady", **overrides})
        data = Simulator(params).run(duration).data
        late = data[INDEX["t"]] >= 0.5 * duration
        mode = mesh_mode(params)
        rows.append(Level(
            title, float(np.std(data[INDEX["accel_t"], late])), float(np.std(data[INDEX["accel_housing_x"], late])),
            float(np.mean(data[INDEX["mesh_force"], late])), mode.frequency, mode.damping_ratio,
        ))
    return rows


def _number(value: float) -> str:
    return f"{value:.4g}"


def _cell_text(cell: Cell) -> str:
    text = f"{_number(cell.mean)} ± {_number(cell.spread)}"
    if cell.reference:
        d = "∞" if math.isinf(cell.effect) else f"{cell.effect:.2g}"
        direction = "↑" if cell.mean > float(np.mean(cell.reference)) else "↓"
        text += f" ({direction} d {d}{', **separates**' if cell.separates else ''})"
    return text


CHANNEL_TITLES = {"accel_t": "pinion sensor, accel_t", "accel_housing_x": "housing, accel_housing_x"}


def render_markdown(result: Benchmark) -> str:
    """The generated block of docs/datasets.md."""
    offsets = ", ".join(map(str, result.seeds))
    lines = [BEGIN, "", f"Seeds per run: {len(result.seeds)} (each run's `sensor.seed` + {offsets}). "
             "Cells: mean ± seed-to-seed standard deviation; fault rows add the direction (↑ above, ↓ below "
             "their healthy reference), the effect size d against it and **separates** where every seed lies "
             "beyond every healthy seed.", ""]
    if result.levels:
        lines += ["### Signal levels (healthy, steady state)", "",
                  markdown_row(["parameter set", "accel_t RMS (m/s²)", "accel_t RMS (g)", "accel_housing_x RMS (m/s²)",
                                "accel_housing_x RMS (g)", "mean mesh force (N)", "mesh mode (Hz)", "mesh mode ζ"]),
                  markdown_row(["---"] * 8)]
        for level in result.levels:
            figures = [_number(level.accel_t), _number(level.accel_t / G), _number(level.housing),
                       _number(level.housing / G), f"{level.mesh_force:.0f}", f"{level.mode_frequency:.0f}",
                       f"{100 * level.mode_damping:.2f} %"]
            lines.append(markdown_row([level.title, *figures]))
        lines.append("")
    for setting in result.cells:
        for channel in CHANNELS:
            table = result.cells[setting][channel]
            lines += [f"### {setting}: {CHANNEL_TITLES[channel]}", "",
                      markdown_row(["run", "labels", *INDICATORS]), markdown_row(["---"] * (2 + len(INDICATORS)))]
            for case in result.cases:
                cells = table[case.name]
                lines.append(markdown_row([f"`{case.name}`", case.label, *(_cell_text(cells[k]) for k in INDICATORS)]))
            separated = {k: sum(cells[k].separates for cells in table.values()) for k in INDICATORS}
            faults = sum(1 for case in result.cases if case.reference != case.name)
            lines += ["", "Faults separated (of " + str(faults) + "): "
                      + ", ".join(f"{k} {v}" for k, v in separated.items()), ""]
    lines.append(END)
    return "\n".join(lines) + "\n"


def update_document(path: Path, result: Benchmark) -> None:
    """Replace the generated block of ``path`` (between :data:`BEGIN` and :data:`END`)."""
    replace_block(path, BEGIN, END, render_markdown(result))


def read_document(text: str) -> dict[tuple[str, str, str, str], tuple[float, float, bool]]:
    """(setting, channel, run, indicator) → (mean, spread, separates) as the generated block
    states them."""
    stated: dict[tuple[str, str, str, str], tuple[float, float, bool]] = {}
    titles = {f"### {s}: {CHANNEL_TITLES[c]}": (s, c) for s in SETTINGS for c in CHANNELS}
    where: tuple[str, str] | None = None
    for line in block_of(text, BEGIN, END).splitlines():
        if line.startswith("###"):
            where = titles.get(line.strip())
            continue
        if where is None or not line.startswith("| `"):
            continue
        cells = [cell.strip() for cell in line.strip().strip("|").split("|")]
        for key, cell in zip(INDICATORS, cells[2:], strict=True):
            mean, spread = cell.split(" (")[0].split(" ± ")
            stated[(*where, cells[0].strip("`"), key)] = (float(mean), float(spread), "**separates**" in cell)
    return stated


__all__ = ["BEGIN", "END", "Benchmark", "Case", "Cell", "Level", "benchmark", "case_params", "cases",
           "read_document", "render_markdown", "signal_levels", "start_skip", "update_document"]
