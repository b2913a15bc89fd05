"""docs/datasets.md: its indicator table is what the benchmark computes (a rerun of rows), and
what the benchmark tells a diagnosis researcher holds: operating points like a rig's, sensor
levels like a measured rig's, and which indicators see a crack on which sensor."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from gear_rig_sim.diagnosis.synchronous import AngleResampler, order_amplitudes, residual_signal
from gear_rig_sim.model.channels import INDEX
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.reports import datasets as bm
from gear_rig_sim.ros.params_file import load_params

DOC = Path(__file__).resolve().parents[1] / "docs" / "datasets.md"
#: The rows rerun: 45 Hz / 10 N m healthy, crack 50 % and eccentric gear (their healthy reference is in).
ROWS = ("diagnosis:healthy_45Hz_high", "diagnosis:crack50_45Hz_high", "diagnosis:eccentric_gear_45Hz_high")
#: Two operating points of diagnosis.yaml whose whole crack series is rerun at the realistic difficulty.
POINTS = ("30Hz_low", "45Hz_high")
SEVERITIES = ("healthy", "crack25", "crack50", "crack75")
G = 9.80665


@pytest.fixture(scope="module")
def rerun() -> bm.Benchmark:
    chosen = [case for case in bm.cases() if case.name in ROWS]
    return bm.benchmark(chosen, levels=False)


@pytest.fixture(scope="module")
def cracks() -> bm.Benchmark:
    names = {f"diagnosis:{fault}_{point}" for point in POINTS for fault in SEVERITIES}
    return bm.benchmark([case for case in bm.cases() if case.name in names], levels=False, settings=("realistic",))


@pytest.mark.slow  # the benchmark's rerun
def test_the_documented_rows_are_reproduced(rerun: bm.Benchmark) -> None:
    stated = bm.read_document(DOC.read_text(encoding="utf-8"))
    checked = 0
    for setting in bm.SETTINGS:
        for channel in bm.CHANNELS:
            for name in ROWS:
                for key in bm.INDICATORS:
                    cell = rerun.cells[setting][channel][name][key]
                    mean, spread, separates = stated[(setting, channel, name, key)]
                    where = f"{setting} {channel} {name} {key}"
                    assert cell.mean == pytest.approx(mean, rel=1e-3), where
                    assert cell.spread == pytest.approx(spread, rel=0.02, abs=1e-9 + 1e-3 * abs(mean)), where
                    assert cell.separates == separates, where
                    checked += 1
    assert checked == len(bm.SETTINGS) * len(bm.CHANNELS) * len(ROWS) * len(bm.INDICATORS)


@pytest.mark.slow  # the benchmark's rerun
def test_the_realistic_difficulty_spreads_the_seeds_and_the_default_hardly(rerun: bm.Benchmark) -> None:
    """The seed-to-seed spread of the healthy run's indicators on the pinion sensor: tiny at
    the default (its noise is 70 dB below the signal), at least 0.1 % at the realistic 20 dB."""
    default = rerun.cells["default"]["accel_t"][ROWS[0]]
    realistic = rerun.cells["realistic"]["accel_t"][ROWS[0]]
    for key in ("RMS", "FM0", "NA4"):
        relative = default[key].spread / default[key].mean, realistic[key].spread / realistic[key].mean
        assert relative[0] < 1e-3 < relative[1], key
        assert relative[1] > 10 * relative[0], key


def _series(result: bm.Benchmark, channel: str, key: str, point: str) -> list[bm.Cell]:
    return [result.cells["realistic"][channel][f"diagnosis:{fault}_{point}"][key] for fault in SEVERITIES]


@pytest.mark.slow  # the benchmark's rerun
def test_at_the_realistic_difficulty_fm4_separates_every_crack_on_both_sensors(cracks: bm.Benchmark) -> None:
    for point in POINTS:
        for channel in bm.CHANNELS:
            healthy, *faulty = _series(cracks, channel, "FM4", point)
            assert 2.5 < healthy.mean < 3.6, (point, channel)  # a healthy pair's difference signal: noise
            for cell in faulty:
                assert cell.separates and cell.mean > healthy.mean, (point, channel, cell)


@pytest.mark.slow  # the benchmark's rerun
def test_at_the_realistic_difficulty_na4_separates_every_crack_on_the_housing_and_grows_with_it(
    cracks: bm.Benchmark,
) -> None:
    for point in POINTS:
        healthy, *faulty = _series(cracks, "accel_housing_x", "NA4", point)
        assert all(cell.separates for cell in faulty), point
        means = [healthy.mean, *(cell.mean for cell in faulty)]
        assert all(b > a for a, b in itertools.pairwise(means)), (point, means)


@pytest.mark.slow  # the benchmark's rerun
def test_on_the_rotating_sensor_na4_is_blind_to_the_crack_through_the_rotating_frame_sidebands(
    cracks: bm.Benchmark,
) -> None:
    """What the physics gives on the pinion sensor: its residual signal (the TSA without the shaft
    order and the mesh harmonics, NA4's input) is almost all first-order sidebands kN ± 1, the
    pinion centre's translational vibration at the mesh harmonics seen from the rotating frame;
    the crack's impulse is a few per cent of it, so NA4 stays at the sidebands' kurtosis. The
    same record's difference signal, without those sidebands, shows the crack (FM4 above)."""
    for point in POINTS:
        healthy, *faulty = _series(cracks, "accel_t", "NA4", point)
        for cell in faulty:
            assert abs(cell.mean - healthy.mean) < 0.1, (point, cell)
    case = next(c for c in bm.cases() if c.name == f"diagnosis:crack50_{POINTS[1]}")
    params = bm.case_params(case, "realistic", 0)
    data = Simulator(params).run(case.duration).data
    keep = data[INDEX["t"]] >= bm.start_skip(params)
    resampler = AngleResampler(data[INDEX["theta1"], keep])
    teeth = params.pinion.teeth
    for channel, share in (("accel_t", 0.95), ("accel_housing_x", 0.5)):
        amplitudes = order_amplitudes(residual_signal(resampler.average(data[INDEX[channel], keep]), teeth))
        sidebands = [k + s for k in range(teeth, amplitudes.size, teeth) for s in (-1, 1) if k + s < amplitudes.size]
        fraction = float(np.sum(amplitudes[sidebands] ** 2) / np.sum(amplitudes**2))
        assert (fraction > share) if channel == "accel_t" else (fraction < share), (channel, fraction)


def test_every_documented_crack_separates_on_fm4_at_the_realistic_difficulty() -> None:
    """The document's rows for every operating point (the rerun above checks its numbers)."""
    stated = bm.read_document(DOC.read_text(encoding="utf-8"))
    rows = [name for (setting, channel, name, key) in stated
            if setting == "realistic" and channel == "accel_t" and key == "FM4" and "crack" in name]
    assert len(rows) == 12 + 9  # diagnosis.yaml's 3 depths at 4 points, speed_load.yaml's 50 % at 9
    for name in rows:
        assert stated[("realistic", "accel_t", name, "FM4")][2], name
        if name.startswith("diagnosis:"):
            assert stated[("realistic", "accel_housing_x", name, "NA4")][2], name


def test_two_healthy_runs_at_one_speed_and_different_brakes_turn_alike() -> None:
    """diagnosis.yaml's operating points set speed and load apart: the motor holds the speed."""
    cases = {case.name: case for case in bm.cases(["diagnosis.yaml"])}
    for setting in bm.SETTINGS:
        speeds = []
        for load in ("low", "high"):
            case = cases[f"diagnosis:healthy_30Hz_{load}"]
            params = bm.case_params(case, setting, 0)
            data = Simulator(params).run(case.duration).data
            keep = data[INDEX["t"]] >= bm.start_skip(params)
            speeds.append(float(np.mean(data[INDEX["dtheta1"], keep])))
            torque = float(np.mean(data[INDEX["drive_torque"], keep]))
            assert torque > params.pinion.base_radius / params.gear.base_radius * params.load.brake_torque
        assert speeds[1] == pytest.approx(speeds[0], rel=0.005), setting
        assert speeds[0] == pytest.approx(2 * math.pi * 30.0, rel=0.005), setting


def test_the_realistic_rig_reads_like_a_measured_one() -> None:
    """config/realistic.yaml at its default operating point: both accelerometers within
    1-20 g RMS on a healthy run (Table 1's pinion sensor reads over 1000 g)."""
    params = load_params(bm.REALISTIC, {"initial.state": "steady"})
    assert params.drive.mode == "speed" and params.load.brake_torque > 0.0
    data = Simulator(params).run(0.2).data
    late = data[INDEX["t"]] >= 0.1
    for channel in ("accel_t", "accel_housing_x"):
        level = float(np.std(data[INDEX[channel], late])) / G
        assert 1.0 <= level <= 20.0, (channel, level)
    table1 = Simulator(load_params(None, {"initial.state": "steady"})).run(0.05).column("accel_t")
    assert float(np.std(table1[table1.size // 2 :])) / G > 1000.0


def test_separation_is_all_seeds_beyond_all_healthy_seeds() -> None:
    assert bm.Cell((3.0, 3.1), (1.0, 2.9)).separates
    assert bm.Cell((0.5, 0.9), (1.0, 2.0)).separates
    assert not bm.Cell((3.0, 1.5), (1.0, 2.0)).separates
    assert not bm.Cell((3.0, 3.0)).separates  # a healthy cell has nothing to separate from
    assert bm.Cell((2.0, 4.0), (0.0, 2.0)).effect == pytest.approx(2.0 / math.sqrt(2.0))


def test_a_bearing_stiffness_stated_against_table_1_is_scaled_to_the_realistic_rig() -> None:
    case = next(c for c in bm.cases() if c.name == "diagnosis:soft_bearing_30Hz_low")
    assert bm.case_params(case, "default", 0).gear.bearing_stiffness == 5.0e5
    rig = load_params(bm.REALISTIC, {}).gear.bearing_stiffness
    assert bm.case_params(case, "realistic", 0).gear.bearing_stiffness == pytest.approx(0.5 * rig)


def test_the_command_refuses_a_missing_document_and_a_figures_path_that_is_a_file(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    from gear_rig_sim.cli.main import main

    assert main(["datasets", "--doc", str(tmp_path / "missing.md"), "--quiet"]) == 2
    assert "--doc" in capsys.readouterr().err
    taken = tmp_path / "figures"
    taken.write_text("a file", encoding="utf-8")
    assert main(["datasets", "--figures", str(taken), "--quiet"]) == 2
    assert "--figures" in capsys.readouterr().err and taken.read_text(encoding="utf-8") == "a file"


@pytest.mark.slow  # the benchmark's rerun
def test_the_figures_are_drawn_from_a_benchmark(rerun: bm.Benchmark, tmp_path: Path) -> None:
    from gear_rig_sim.reports import datasets_figures

    written = datasets_figures.draw(rerun, tmp_path / "figures")
    assert [p.name for p in written] == [datasets_figures.INDICATORS_FIGURE, datasets_figures.DIFFERENCE_FIGURE]
    for path in written:
        assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and path.stat().st_size > 10_000
