"""A sweep's runs recorded in groups, those of one shape in lock step: each file carries the
messages its run records on its own (read back with rosbags), a bad run fails alone."""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Any

import pytest
from rosbags.highlevel import AnyReader

from gear_rig_sim.messages.interface import TYPESTORE
from gear_rig_sim.model.lockstep import LANES
from gear_rig_sim.recording.batch import record_simulation
from gear_rig_sim.ros.params_file import load_params
from gear_rig_sim.sweeps.runs import DONE, FAILED, GROUP_RUNS, RunSpec, groups_of, run_group
from gear_rig_sim.sweeps.sweep import load_scenario, run_sweep

pytestmark = pytest.mark.slow  # the lane kernels' first compilation takes about 40 s

REALISTIC = str(Path(__file__).resolve().parents[1] / "config" / "realistic.yaml")


def messages(path: Path) -> list[tuple[str, int, bytes]]:
    """Every message but the diagnostics (which carry wall-clock figures): topic, time, CDR."""
    with AnyReader([path], default_typestore=TYPESTORE) as reader:
        return [(c.topic, t, bytes(raw)) for c, t, raw in reader.messages() if not c.topic.endswith("diagnostics")]


def spec(name: str, overrides: dict[str, Any], base: str | None = REALISTIC, duration: float = 0.02) -> RunSpec:
    return RunSpec(name, overrides, {"case": name}, duration, base)


def alone(run: RunSpec, folder: Path) -> Path:
    """The run recorded on its own (record_simulation, as ``simulate --out`` does)."""
    folder.mkdir(exist_ok=True)
    path = folder / run.file
    record_simulation(load_params(run.base, run.overrides), path, run.duration, labels=run.labels,
                      overrides=run.overrides, config_path=run.base, catch_signals=False)
    return path


def test_groups_follow_the_sweeps_size_and_its_runs_of_one_base_and_duration() -> None:
    def sizes(count: int, workers: int, **kwargs: Any) -> list[int]:
        runs = [spec(f"r{i}", {}, **kwargs) for i in range(count)]
        return [len(group) for group in groups_of(runs, workers)]

    assert sizes(15, 1) == [1] * 15  # a small sweep: every worker busy to its end
    assert sizes(16, 1) == [4] * 4
    assert sizes(40, 2) == [4] * 10
    assert GROUP_RUNS == LANES  # a group fills the lock step's lanes
    assert sizes(70, 2) == [GROUP_RUNS] * 8 + [6]
    mixed = [spec(f"a{i}", {}) for i in range(10)] + [spec(f"b{i}", {}, duration=0.01) for i in range(6)]
    assert [len(group) for group in groups_of(mixed, 1)] == [4, 4, 2, 4, 2]


def test_a_group_records_each_run_as_alone_and_a_bad_run_fails_alone(tmp_path: Path) -> None:
    runs = [
        spec("slow", {"drive.speed": 200.0, "sensor.seed": 1}),
        spec("typo", {"drive.sped": 200.0}),
        spec("cracked", {"fault.type": "crack", "fault.tooth": 4, "fault.severity": 0.4, "sensor.seed": 2}),
        spec("stuck", {"integrator.max_iterations": 1}),
        spec("table1", {"sensor.seed": 3}, base=None),  # another shape: its own batch
        spec("beta", {"integrator.beta": 0.3, "integrator.gamma": 0.6, "sensor.seed": 5}),  # another again
        spec("fast", {"drive.speed": 300.0, "sensor.seed": 4}),
    ]
    (tmp_path / "together").mkdir()
    rows = run_group(runs, tmp_path / "together")
    status = {row["name"]: row for row in rows}
    assert [row["name"] for row in rows] == [run.name for run in runs]
    assert status["typo"]["status"] == FAILED and "drive.sped" in status["typo"]["message"]
    assert status["stuck"]["status"] == FAILED and "did not converge" in status["stuck"]["message"]
    assert not (tmp_path / "together" / "stuck.mcap").exists()
    for run in runs:
        if run.name in ("typo", "stuck"):
            continue
        assert status[run.name]["status"] == DONE, status[run.name]
        assert status[run.name]["samples"] > 0
        got = messages(tmp_path / "together" / run.file)
        assert {topic for topic, _, _ in got} >= {"/gear_rig/signals", "/gear_rig/accel"}
        assert got == messages(alone(run, tmp_path / "alone")), run.name


@pytest.mark.integration
def test_a_sweep_of_many_runs_records_them_in_groups_as_alone(tmp_path: Path) -> None:
    """16 runs on one worker: 4 groups of 4 in lock step; every file as its run alone writes it."""
    scenario = tmp_path / "scenario.yaml"
    scenario.write_text(textwrap.dedent(f"""
        name: groups
        base: {REALISTIC}
        duration: 0.01
        grid: {{drive.speed: [200.0, 230.0, 260.0, 290.0], sensor.seed: [1, 2, 3, 4]}}
        """))
    result = run_sweep(scenario, tmp_path / "out", workers=1, progress=None)
    assert len(result.rows) == 16 and all(row["status"] == DONE for row in result.rows)
    runs = load_scenario(scenario).runs
    assert [len(group) for group in groups_of(runs, 1)] == [4] * 4
    for run in (runs[0], runs[7], runs[15]):
        assert messages(tmp_path / "out" / run.file) == messages(alone(run, tmp_path / "alone")), run.name
