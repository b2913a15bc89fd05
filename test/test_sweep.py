"""Sweeps: scenario files, parallel runs, manifest, bad overrides, interruption and resume."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from gear_rig_sim.errors import ConfigError
from gear_rig_sim.recording import dataset
from gear_rig_sim.ros.params_file import load_params
from gear_rig_sim.sweeps.runs import DONE, FAILED, INTERRUPTED
from gear_rig_sim.sweeps.sweep import (
    MANIFEST_CSV,
    MANIFEST_JSON,
    load_scenario,
    read_manifest,
    run_sweep,
)

ROOT = Path(__file__).resolve().parents[1]
SCENARIOS = ROOT / "config" / "scenarios"


@pytest.mark.parametrize(
    ("file", "runs"),
    [("bearing_stiffness.yaml", 3), ("damping.yaml", 4), ("mesh_stiffness.yaml", 3)],
)
def test_shipped_scenarios_hold_the_papers_cases(file: str, runs: int) -> None:
    scenario = load_scenario(SCENARIOS / file)
    assert len(scenario.runs) == runs
    for run in scenario.runs:
        load_params(run.base, run.overrides)  # every override is valid
    if file == "bearing_stiffness.yaml":
        values = [r.overrides["pinion.bearing_stiffness"] for r in scenario.runs]
        assert values == [1e6, 5e6, 1e7]


def _scenario(tmp_path: Path, body: str) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(textwrap.dedent(body))
    return path


def test_grid_and_common_settings(tmp_path: Path) -> None:
    path = _scenario(
        tmp_path,
        """
        name: g
        duration: 0.01
        set: {output.sample_rate: 10000.0}
        labels: {study: grid}
        runs: [{name: a, set: {mesh.damping: 0.0}}, {name: b}]
        grid: {load.drive_torque: [20.0, 45.0]}
        """,
    )
    runs = load_scenario(path).runs
    assert [r.name for r in runs] == [
        "a_drive_torque-20.0", "a_drive_torque-45.0", "b_drive_torque-20.0", "b_drive_torque-45.0",
    ]
    assert runs[0].overrides == {"output.sample_rate": 10000.0, "mesh.damping": 0.0, "load.drive_torque": 20.0}
    assert runs[3].labels == {"study": "grid", "load.drive_torque": "45.0"}


@pytest.mark.parametrize(
    ("body", "match"),
    [
        ("duration: -1\n", "duration"),
        ("runs: [{name: a}, {name: a}]\n", "unique"),
        ("colour: red\n", "unknown scenario key"),
        ("base: nowhere.yaml\n", "does not exist"),
        ("runs: [{name: 'a b'}]\n", "letters, digits"),
    ],
)
def test_malformed_scenarios_are_refused(tmp_path: Path, body: str, match: str) -> None:
    with pytest.raises(ConfigError, match=match):
        load_scenario(_scenario(tmp_path, body))


@pytest.mark.integration
def test_a_bad_override_fails_that_run_only(tmp_path: Path) -> None:
    path = _scenario(
        tmp_path,
        """
        name: mixed
        duration: 0.02
        runs:
          - {name: good1, set: {pinion.bearing_stiffness: 5.0e+6}}
          - {name: typo, set: {pinion.bearing_stifness: 5.0e+6}}
          - {name: good2, labels: {case: two}, set: {mesh.damping: 0.0}}
        """,
    )
    out = tmp_path / "out"
    result = run_sweep(path, out, workers=2, progress=None)
    status = {row["name"]: row for row in result.rows}
    assert status["good1"]["status"] == DONE and status["good2"]["status"] == DONE
    assert status["typo"]["status"] == FAILED
    assert "pinion.bearing_stifness" in status["typo"]["message"]
    assert "did you mean pinion.bearing_stiffness" in status["typo"]["message"]
    assert not (out / "typo.mcap").exists()
    assert dataset.load(out / "good2.mcap").labels == {"case": "two"}
    with (out / MANIFEST_CSV).open() as f:
        rows = list(csv.DictReader(f))
    assert [r["name"] for r in rows] == ["good1", "typo", "good2"]
    assert json.loads(rows[0]["overrides"]) == {"pinion.bearing_stiffness": 5.0e6}
    assert rows[0]["file"] == "good1.mcap" and float(rows[0]["duration"]) == 0.02
    assert not result.ok



@pytest.mark.integration
def test_a_slow_manifest_is_rewritten_less_often_than_runs_finish(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Each rewrite writes every row, so one per run would make a large sweep's client quadratic:
    while runs finish, rewriting takes at most MANIFEST_SHARE of the client's time. Here a
    rewrite takes 40 ms and 24 runs of 1 ms finish ~20 ms apart: a handful of rewrites, the
    last one with every run done."""
    from gear_rig_sim.sweeps import sweep

    writes: list[int] = []
    real = sweep.write_manifest

    def slow(out: object, rows: list[dict[str, object]]) -> None:
        time.sleep(0.04)
        writes.append(sum(row["status"] == DONE for row in rows))
        real(out, rows)  # type: ignore[arg-type]

    monkeypatch.setattr(sweep, "write_manifest", slow)
    body = "name: many\nduration: 0.001\ngrid:\n  load.drive_torque: [" + ", ".join(
        f"{20 + i}.0" for i in range(24)
    ) + "]\n"
    result = run_sweep(_scenario(tmp_path, body), tmp_path / "out", workers=1, progress=None)
    assert result.ok and len(result.rows) == 24
    assert 2 <= len(writes) <= 12, writes  # one per run would be 26 (the start, each run, the end)
    assert writes[-1] == 24
    assert [row["status"] for row in read_manifest(tmp_path / "out")] == [DONE] * 24


_SWEEP_SCRIPT = textwrap.dedent(
    """
    import sys
    from gear_rig_sim.sweeps.sweep import run_sweep
    try:
        run_sweep(sys.argv[1], sys.argv[2], workers=1, progress=None)
    except KeyboardInterrupt:
        sys.exit(130)
    """
)


def _long_scenario(tmp_path: Path, runs: int = 5) -> Path:
    """``runs`` runs of 0.3 s at a 50 ns step, each about half a second of compute, so the runs
    after the first are still going when a test acts on the first one's being done (at the
    default step they all finish within 0.2 s of it)."""
    body = "name: slow\nduration: 0.3\nset: {output.sample_rate: 5000.0, integrator.dt: 5.0e-8}\nruns:\n"
    body += "".join(f"  - {{name: r{i}, set: {{load.drive_torque: {20 + i}.0}}}}\n" for i in range(runs))
    return _scenario(tmp_path, body)


def _start_sweep(scenario: Path, out: Path) -> subprocess.Popen[bytes]:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.Popen(
        [sys.executable, "-c", _SWEEP_SCRIPT, str(scenario), str(out)],
        cwd=ROOT, env=env, start_new_session=True, stderr=subprocess.PIPE,
    )


def _wait_done(proc: subprocess.Popen[bytes], out: Path, count: int, timeout: float = 60.0) -> None:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if sum(row["status"] == DONE for row in read_manifest(out)) >= count:
            return
        assert proc.poll() is None, proc.stderr.read() if proc.stderr else ""
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGKILL)
    pytest.fail("the sweep made no progress")


@pytest.mark.integration
def test_killed_sweep_resumes_without_redoing_finished_runs(tmp_path: Path) -> None:
    scenario = _long_scenario(tmp_path)
    out = tmp_path / "out"
    proc = _start_sweep(scenario, out)
    _wait_done(proc, out, 1)
    os.killpg(proc.pid, signal.SIGKILL)  # the parent and its workers, mid-run
    proc.wait(timeout=10)
    time.sleep(0.2)
    finished = {p.name: (p.stat().st_ino, p.stat().st_mtime_ns) for p in out.glob("*.mcap")}
    assert finished  # at least one run was complete before the kill
    for name in finished:
        assert dataset.load(out / name).complete  # final names only ever hold complete files
    result = run_sweep(scenario, out, workers=2, progress=None)
    assert result.ok and result.skipped >= len(finished)
    for name, stamp in finished.items():
        p = out / name
        assert (p.stat().st_ino, p.stat().st_mtime_ns) == stamp  # not redone
    assert sorted(p.name for p in out.glob("*.mcap")) == [f"r{i}.mcap" for i in range(5)]
    assert not list(out.glob(".*.part"))
    for i in range(5):
        assert dataset.load(out / f"r{i}.mcap").parameters["load.drive_torque"] == 20.0 + i


@pytest.mark.integration
def test_sigterm_stops_a_sweep_and_marks_the_rest_interrupted(tmp_path: Path) -> None:
    scenario = _long_scenario(tmp_path, runs=4)
    out = tmp_path / "out"
    proc = _start_sweep(scenario, out)
    _wait_done(proc, out, 1)
    proc.send_signal(signal.SIGTERM)
    assert proc.wait(timeout=30) == 130
    rows = read_manifest(out)
    assert {row["status"] for row in rows} <= {DONE, INTERRUPTED}
    assert any(row["status"] == INTERRUPTED for row in rows)
    assert not list(out.glob(".*.part"))
    assert (out / MANIFEST_JSON).exists()


@pytest.mark.integration
def test_a_killed_worker_process_does_not_hang_the_local_sweep(tmp_path: Path) -> None:
    """The run whose worker dies goes again on a fresh pool; the others are kept."""
    import os
    import signal
    import threading
    import time

    scenario = tmp_path / "kill.yaml"
    scenario.write_text(
        "name: kill\nduration: 0.2\nset: {output.sample_rate: 5000.0}\nruns:\n"
        "  - {name: long, set: {integrator.dt: 5.0e-8}}\n  - {name: short}\n"
    )
    out = tmp_path / "out"
    killed: list[int] = []
    stop = threading.Event()

    def kill_the_long_run() -> None:  # its recorder's temporary file names the worker's pid
        while not stop.is_set() and not killed:
            for part in out.glob(".long.mcap.*.part"):
                pid = int(part.name.rsplit(".", 2)[-2])
                os.kill(pid, signal.SIGKILL)
                killed.append(pid)
                break
            time.sleep(0.01)

    killer = threading.Thread(target=kill_the_long_run, daemon=True)
    killer.start()
    try:
        result = run_sweep(scenario, out, workers=2, progress=None)
    finally:
        stop.set()
        killer.join(timeout=5)
    assert killed, "the long run finished before its worker could be killed"
    rows = {row["name"]: row for row in read_manifest(out)}
    assert result.ok and all(row["status"] == DONE for row in rows.values()), rows
    assert "attempt 2" in rows["long"]["message"]
    assert not list(out.glob(".*.part"))
