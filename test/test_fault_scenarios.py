"""The fault scenario files parse with the sweep's reader and every run simulates."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from gear_rig_sim.model.params import load_params
from gear_rig_sim.model.simulator import Simulator
from gear_rig_sim.recording.dataset import load
from gear_rig_sim.sweeps.runs import run_one
from gear_rig_sim.sweeps.sweep import load_scenario

SCENARIOS = Path(__file__).resolve().parents[1] / "config" / "scenarios"


@pytest.mark.parametrize("name", ["diagnosis", "eccentricity", "bearing_fault", "torque_profiles"])
def test_every_run_is_valid_and_simulates(name: str) -> None:
    scenario = load_scenario(SCENARIOS / f"{name}.yaml")
    assert scenario.runs
    for run in scenario.runs:
        sim = Simulator(load_params(run.base, run.overrides))
        assert len(sim.run(0.002)) == 100


def test_diagnosis_runs_carry_the_labels_and_distinct_seeds() -> None:
    runs = load_scenario(SCENARIOS / "diagnosis.yaml").runs
    assert len(runs) == 18
    for run in runs:
        assert {"fault", "tooth", "severity", "seed", "load"} <= set(run.labels)
        assert run.labels["seed"] == str(run.overrides["sensor.seed"])
    assert len({run.overrides["sensor.seed"] for run in runs}) == len(runs)
    faults = {run.labels["fault"] for run in runs}
    assert faults == {"healthy", "crack", "eccentricity", "bearing"}


def test_a_recorded_diagnosis_run_keeps_labels_channels_and_parameters(tmp_path: Path) -> None:
    run = load_scenario(SCENARIOS / "diagnosis.yaml").runs[3]
    row = run_one(dataclasses.replace(run, duration=0.005), tmp_path)
    assert row["status"] == "done", row["message"]
    recording = load(tmp_path / run.file)
    assert recording.labels["fault"] == "crack" and recording.labels["seed"] == "104"
    assert recording.parameters["fault.severity"] == 0.75
    assert np.all(np.isin(recording["tachometer"], (0.0, 1.0)))
    assert np.all(recording["contact_state"] == 1.0)
